"""casice explore without a browser: validation, Level regions, scenario export, the CLI."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from casice.explore.config import ConfigError, ExploreConfig, parse_config

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

KEYS = ["citation2", "ce500", "learjet24"]


def test_config_defaults_and_validation():
    cfg = parse_config({}, KEYS)
    assert cfg == ExploreConfig()
    assert cfg.preset == "all" and cfg.control_icing
    nominal = parse_config({"channels": [], "control_icing": True}, KEYS)
    assert nominal.preset == "nominal" and not nominal.control_icing  # the box is greyed
    sub = parse_config({"channels": ["moment", "lift", "lateral"]}, KEYS)
    assert sub.channels == ("lift", "moment", "lateral") and sub.preset is None
    fb = parse_config({"fallback": "full-throttle-descent"}, KEYS)
    assert fb.fallback == "full-throttle-descent" and fb.key() != cfg.key()
    bad = [({"speed_m_s": "fast"}, "speed must be a number"),
           ({"speed_m_s": 1e9}, "speed must be within"),
           ({"altitude_m": float("nan")}, "altitude must be within"),
           ({"aircraft": "/etc/passwd"}, "aircraft must be one of"),
           ({"channels": ["ice"]}, "unknown icing channel"),
           ({"maneuver": "climb", "gamma_deg": 0}, "non-zero flight-path angle"),
           ({"maneuver": "turn", "bank_deg": 89}, "bank angle must be within"),
           ({"aircraft_class": "V"}, "class must be one of"),
           ({"control_icing": "yes"}, "true or false"),
           ({"hack": 1}, "unknown Setup field"),
           ({"fallback": "climb"}, "past the loss of trim must be one of")]
    for data, msg in bad:
        with pytest.raises(ConfigError, match=msg):
            parse_config(data, KEYS)


def test_level_regions_match_hq_grade():
    from casice.explore.regions import cap_level_grid, mode_level_grid
    from casice.hq.grading import CATEGORIES, CLASSES, Mode, grade

    rng = np.random.default_rng(7)
    spans = {"short_period": (-6, 1, 8), "phugoid": (-0.1, 0.05, 0.3),
             "dutch_roll": (-2, 0.3, 4), "roll": (-5, 0.5, 0), "spiral": (-0.3, 0.3, 0)}
    for cls in CLASSES:
        for cat in CATEGORIES:
            for mode, (lo, hi, whi) in spans.items():
                for _ in range(30):
                    s, w = rng.uniform(lo, hi), (rng.uniform(0.01, whi) if whi else 0.0)
                    na, pb = rng.uniform(3, 40), rng.uniform(0.1, 5)
                    m = Mode.from_eigenvalues(mode, (complex(s, w),), phi_beta=pb)
                    kw = {"n_alpha": na} if mode == "short_period" else {}
                    if mode == "dutch_roll":
                        kw = {"phi_beta": pb}
                    ref = grade({mode: m}, cls, cat, **kw).levels.get(mode)
                    assert int(mode_level_grid(mode, s, w, cls, cat, **kw)) == ref, \
                        (cls, cat, mode, s, w)
            # the CAP chart's regions are the short period's frequency requirements
            na, wn = rng.uniform(2, 60), rng.uniform(0.3, 12)
            sp = Mode.from_eigenvalues("short_period", (complex(-0.6 * wn, 0.8 * wn),))
            g = grade({"short_period": sp}, cls, cat, n_alpha=na)
            freq = [r.level for r in g.requirements if r.quantity in ("cap", "wn", "n_alpha")
                    and r.level is not None]
            assert int(cap_level_grid(na, wn, cls, cat)) == max(freq)


def test_fly_scenario_toml_round_trip():
    from casice.explore.fly import (
        FlyError,
        parse_fly_request,
        scenario_dict,
        scenario_toml,
    )
    from casice.simulation.scenarios import parse_scenario

    cfg = ExploreConfig(maneuver="turn", bank_deg=20.0)
    req = parse_fly_request({"pilot_input": "rudder_doublet", "amplitude_deg": 3,
                             "live_ice": True})
    d = scenario_dict(cfg, 1.5, req, "citation2")
    text = scenario_toml(d)
    sc = parse_scenario(tomllib.loads(text), name="x")
    assert sc == parse_scenario(d, name="x")
    assert sc.initial.maneuver == "turn" and sc.initial.bank_deg == 20.0
    assert sc.initial.t_ice_min == 1.5 and sc.ice_counter == "live"
    assert sc.inputs[0].target == "dr" and sc.inputs[0].shape == "doublet"
    with pytest.raises(FlyError, match="engine-out"):
        scenario_dict(ExploreConfig(maneuver="engine-out"), 0.0, req, "citation2")
    with pytest.raises(FlyError, match="no preset"):
        scenario_dict(ExploreConfig(channels=("lift", "moment")), 0.0, req, "citation2")
    # flown in the app (its own model of the subset), never exported
    d = scenario_dict(ExploreConfig(channels=("lift", "moment")), 0.0, req, "citation2",
                      for_export=False)
    assert parse_scenario(d).initial.t_ice_min == 0.0
    for bad in ({"pilot_input": "scenario:../../etc"}, {"duration_s": -1},
                {"amplitude_deg": "x"}, {"live_ice": "on"}):
        with pytest.raises(FlyError):
            parse_fly_request(bad)


def test_channel_subset_model_matches_preset(citation):
    """A subset built by the explore engine is the preset's model where one exists, and a
    channel that is off is exactly clean."""
    from casice.explore.engine import build_channel_model
    from casice.model.symbolic_model import build_model

    x = citation.x(V=125.0, alpha=0.06, theta=0.06, q=0.01)
    u = citation.u(de=-0.01, thr=0.6)
    p = citation.p(t_ice_min=4.0)
    sub = build_channel_model("citation2", frozenset({"lift", "moment", "lateral"}), True,
                              "cunningham2012")
    ld = build_model("citation2", icing="lift+drag+moment", control_icing=True)
    ldm = build_channel_model("citation2", frozenset({"lift", "drag", "moment"}), True,
                              "cunningham2012")
    assert np.array_equal(np.asarray(ldm.f(x, u, p)), np.asarray(ld.f(x, u, p)))
    # drag off: the drag factor is clean, so CD equals that of a model without drag icing
    # but with lift icing (same CL, hence the same induced drag)
    lift = build_model("citation2", icing="lift", control_icing=True)
    cd_sub = sub.outputs(x, u, p)["CD"]
    assert cd_sub == pytest.approx(lift.outputs(x, u, p)["CD"], rel=1e-12)
    assert cd_sub < citation.outputs(x, u, p)["CD"]


def test_cli_without_the_extra(monkeypatch, capsys):
    import casice.explore
    from casice.cli import main

    monkeypatch.setattr(casice.explore, "extra_missing", lambda: "dash")
    assert main(["explore"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install 'casice[explore]'" in err[0]


def test_cli_does_not_import_dash():
    """The other commands (casice report among them) never load the web stack."""
    code = ("import sys; from casice.cli import _parser; _parser(); "
            "import casice.commands.report; print('dash' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "False"


@pytest.mark.explore
def test_cli_prints_url_and_warns_off_loopback(monkeypatch, capsys):
    """The command prints its URL; a non-loopback --host gets a warning (servers stubbed)."""
    import casice.explore.server as server
    from casice.cli import main

    calls = []
    monkeypatch.setattr(server, "build", lambda files, shared=False: ("app", "engine"))
    monkeypatch.setattr(server, "warm", lambda engine, envelope=True: None)
    monkeypatch.setattr(server, "run_dev", lambda *a, **k: calls.append(("dev", a, k)))
    monkeypatch.setattr(server, "run_gunicorn", lambda *a, **k: calls.append(("gunicorn", a, k)))
    assert main(["explore", "--port", "8123"]) == 0
    cap = capsys.readouterr()
    assert "http://127.0.0.1:8123/" in cap.out and "warning" not in cap.err
    assert main(["explore", "--host", "192.0.2.1", "--port", "8124", "--serve"]) == 0
    cap = capsys.readouterr()
    assert "warning: binding 192.0.2.1, not loopback" in cap.err
    assert [c[0] for c in calls] == ["dev", "gunicorn"]
    assert calls[1][2]["workers"] == 4
