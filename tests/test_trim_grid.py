"""Trim maps: every point equals its single trim (values to 1e-9, binding limits and messages
identical), the table round-trips, Ctrl-C keeps finished blocks, the CLI writes it."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from casice.analysis.modes_study import modes_vs_ice
from casice.cli import main
from casice.trimming.api import TrimError, Trimmer, TrimResult
from casice.trimming.grid import GRID_VARIABLES, TrimGrid, trim_grid


@pytest.fixture(scope="module")
def trimmer(citation):
    return Trimmer(citation)


def _single(tr: Trimmer, grid: TrimGrid, i: int, kw: dict) -> TrimResult | TrimError:
    k = {"altitude_m": 4450.0, "speed_m_s": 125.0, "t_ice_min": 0.0, "maneuver": "level",
         **kw, **grid.point(i)}
    pos = [k.pop(a) for a in ("altitude_m", "speed_m_s", "t_ice_min", "maneuver")]
    fallback = k.pop("fallback", "none")
    try:
        return tr.solve_or_fallback(*pos, fallback=fallback, **k)
    except TrimError as exc:
        return exc


def _assert_grid_equals_single_trims(tr: Trimmer, grid: TrimGrid, kw: dict) -> dict:
    counts = {"feasible": 0, "infeasible": 0, "fallback": 0}
    for i in range(grid.size):
        ref, got = _single(tr, grid, i, kw), grid.result(i)
        assert type(ref) is type(got), grid.point(i)
        if isinstance(ref, TrimError):
            counts["infeasible"] += 1
            assert got.binding == ref.binding and str(got) == str(ref), grid.point(i)
            if kw.get("fallback", "none") == "none":
                assert grid.data["binding"].flat[i] == (ref.binding or "none")
                if ref.limit is not None:
                    req = next(iter(ref.required.values()))
                    assert grid.data["required"].flat[i] == pytest.approx(req, abs=1e-9)
                    assert grid.data["limit"].flat[i] == pytest.approx(ref.limit, abs=1e-12)
                    assert grid.data["exceedance"].flat[i] == pytest.approx(ref.exceedance,
                                                                            abs=1e-9)
            continue
        counts["fallback" if ref.fallback else "feasible"] += 1
        for a, b in ((got.x, ref.x), (got.u, ref.u), ([got.gamma_rad, got.turn_rate_rad_s],
                                                      [ref.gamma_rad, ref.turn_rate_rad_s])):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)
        assert got.load_factor == pytest.approx(ref.load_factor, abs=1e-9)
        assert got.residual < 1e-9
        assert (got.kind, got.fallback, got.fallback_binding, got.fallback_reason) == (
            ref.kind, ref.fallback, ref.fallback_binding, ref.fallback_reason)
        assert got.active_bounds == ref.active_bounds
        np.testing.assert_allclose(grid.data["x"].reshape(-1, 12)[i], ref.x, atol=1e-9)
        assert bool(grid.data["trimmed"].flat[i])
    return counts


def test_level_map_equals_single_trims(trimmer, citation):
    """Ice x speed x altitude within and past the envelope: thrust- and stall-limited points."""
    g = trim_grid(trimmer, {"t_ice_min": [0.0, 1.5, 3.0, 4.5, 6.0],
                            "speed_m_s": [58.0, 70.0, 100.0, 140.0, 180.0, 230.0],
                            "altitude_m": [0.0, 3000.0, 6000.0]})
    assert g.shape == (5, 6, 3) and g.complete and g.data["solved"].all()
    c = _assert_grid_equals_single_trims(trimmer, g, {})
    assert c["feasible"] >= 20 and c["infeasible"] >= 20
    assert set(np.unique(g["binding"])) >= {"", "throttle", "stall"}
    assert np.array_equal(g["feasible"], g["binding"] == "")
    assert np.all(np.isnan(g["alpha_deg"][~g["feasible"]]))
    assert np.all(g["exceedance"][g["binding"] == "throttle"] > 0)


@pytest.mark.parametrize("case", ["turn", "climb-mass", "engine-out", "fallback",
                                  "free-gamma"])
def test_manoeuvre_maps_equal_single_trims(trimmer, citation, case):
    m0 = citation.aircraft.mass_kg
    grid, kw = {
        "turn": ({"t_ice_min": [0.0, 2.0, 4.0], "bank_deg": [15.0, 30.0, 45.0]},
                 {"maneuver": "turn", "altitude_m": 3000.0, "speed_m_s": 130.0}),
        "climb-mass": ({"gamma_deg": [-3.0, 0.0, 2.5], "mass_kg": [0.85 * m0, m0],
                        "t_ice_min": [0.0, 3.0]}, {"speed_m_s": 115.0}),
        "engine-out": ({"t_ice_min": [0.0, 1.0, 2.0, 4.0], "speed_m_s": [110.0, 140.0]},
                       {"maneuver": "engine-out", "failed_engine": "right",
                        "altitude_m": 1000.0}),
        "fallback": ({"t_ice_min": np.arange(0.0, 10.01, 1.0)},
                     {"fallback": "full-throttle-descent"}),
        "free-gamma": ({"t_ice_min": [0.0, 3.0, 6.0], "speed_m_s": [110.0, 150.0]},
                       {"gamma_deg": None, "throttle": 0.8}),
    }[case]
    maneuver = kw.pop("maneuver", "level")
    g = trim_grid(trimmer, grid, maneuver=maneuver, **kw)
    c = _assert_grid_equals_single_trims(trimmer, g, {"maneuver": maneuver, **kw})
    assert c["feasible"] + c["fallback"] >= 3
    if case == "fallback":
        assert c["fallback"] >= 5 and g["fallback"].sum() == c["fallback"]
        assert np.all(g["gamma_deg"][g["fallback"]] < 0)
        assert np.all(g["binding"][g["fallback"]] == "throttle")


def test_block_nlp_alone_gives_the_same_map(trimmer):
    """Without the Newton presolve every point goes through the block IPOPT NLP."""
    grid = {"t_ice_min": [0.0, 2.0, 4.0], "speed_m_s": [100.0, 150.0, 220.0]}
    a = trim_grid(trimmer, grid, presolve=False)
    b = trim_grid(trimmer, grid)
    assert set(np.unique(a["solver"][a["feasible"]])) <= {"ipopt", "single"}
    assert np.array_equal(a["binding"], b["binding"])
    np.testing.assert_allclose(a["x"], b["x"], atol=1e-9)
    np.testing.assert_allclose(a["required"], b["required"], atol=1e-9)


def test_blocks_and_interrupt_keep_finished_points(trimmer):
    grid = {"t_ice_min": np.linspace(0.0, 6.0, 7), "speed_m_s": [100.0, 130.0, 160.0]}
    full = trim_grid(trimmer, grid)
    small = trim_grid(trimmer, grid, block_size=4)
    assert np.array_equal(full["binding"], small["binding"])
    np.testing.assert_allclose(full["x"], small["x"], atol=1e-12)
    calls = []

    def stop_after_two(done: int, total: int) -> None:
        calls.append((done, total))
        if done == 2:
            raise KeyboardInterrupt

    part = trim_grid(trimmer, grid, block_size=4, progress=stop_after_two)
    assert not part.complete and calls[-1] == (2, 6)
    assert part["solved"].sum() == 8
    done = part["solved"]
    np.testing.assert_allclose(part["x"][done], full["x"][done], atol=1e-12)
    assert np.all(part["binding"][~done] == "")
    with pytest.raises(RuntimeError, match="not solved"):
        part.result(20)


def test_table_round_trips(trimmer, tmp_path):
    g = trim_grid(trimmer, {"t_ice_min": [0.0, 3.0, 5.0], "speed_m_s": [110.0, 200.0]})
    npz, meta = g.save(tmp_path / "map")
    assert npz.name == "map.npz" and meta.name == "map.json"
    back = TrimGrid.load(tmp_path / "map")
    assert back.dims == g.dims and back.shape == g.shape
    for k in GRID_VARIABLES:
        a, b = g[k], back[k]
        if a.dtype.kind == "f":
            np.testing.assert_array_equal(a, b)
        else:
            assert np.array_equal(a, b), k
    info = json.loads(meta.read_text())
    assert info["units"]["t_ice_min"] == "min" and info["units"]["alpha_deg"] == "deg"
    assert info["condition"]["maneuver"] == "level"
    with pytest.raises(RuntimeError, match="needs the grid's solver"):
        back.result(0)
    path = g.to_csv(tmp_path / "map.csv")
    rows = list(csv.DictReader(path.open()))
    assert len(rows) == 6 and rows[0]["t_ice_min [min]"] == "0.0"
    assert {r["binding"] for r in rows} == {"", "throttle"}
    try:
        import xarray  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="optional xarray"):
            g.to_xarray()
    else:
        ds = g.to_xarray()
        assert ds["alpha_deg"].dims == g.dims


def test_bad_grids_are_one_line_errors(trimmer):
    for grid, pattern in (({"ice": [0.0]}, "unknown grid axis 'ice'"),
                          ({"t_ice_min": [0.0, 12.0]}, "ice time 12.0 min is outside"),
                          ({"speed_m_s": [-5.0]}, "speed must be positive"),
                          ({"t_ice_min": []}, "non-empty")):
        with pytest.raises(ValueError, match=pattern) as exc:
            trim_grid(trimmer, grid)
        assert "\n" not in str(exc.value)


def test_modal_study_on_the_grid_equals_the_warm_chain(citation):
    a = modes_vs_ice(citation, step_s=60.0)
    b = modes_vs_ice(citation, step_s=60.0, warm_chain=True)
    assert len(a.points) == len(b.points)
    for p, q in zip(a.points, b.points, strict=True):
        assert (p.t_ice_min, p.feasible, p.binding, p.message, p.fallback_binding,
                p.trim_kind, p.levels) == (q.t_ice_min, q.feasible, q.binding, q.message,
                                           q.fallback_binding, q.trim_kind, q.levels)
        np.testing.assert_allclose(p.trim.x, q.trim.x, atol=1e-9)
        np.testing.assert_allclose(p.trim.u, q.trim.u, atol=1e-9)
        np.testing.assert_allclose(p.linear.A, q.linear.A, atol=1e-7)


def test_cli_envelope_writes_the_table(tmp_path, capsys):
    out = tmp_path / "env"
    assert main(["envelope", "--ice-times", "0:4:2", "--speeds", "110,200", "--altitudes",
                 "4450", "--out", str(out), "--json", "--no-progress"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["points"] == 6 and res["complete"] and res["solved"] == 6
    assert (tmp_path / "env.npz").exists() and (tmp_path / "env.json").exists()
    rows = list(csv.DictReader((tmp_path / "env.csv").open()))
    assert len(rows) == 6
    g = TrimGrid.load(out)
    assert g.dims == ("t_ice_min", "speed_m_s", "altitude_m")
    assert main(["envelope", "--speeds", "1:x", "--out", str(out)]) == 2
    assert "--speeds must be START:STOP:STEP" in capsys.readouterr().err


def test_cli_envelope_interrupted_keeps_finished_blocks(tmp_path, capsys, monkeypatch):
    import casice.commands.envelope as env

    class Stop:
        """Stands in for the progress bar (same signature): a Ctrl-C after the first block,
        at a known point; tests/test_interrupt.py sends real signals."""

        def __init__(self, enabled: bool):
            self.enabled = enabled

        def __call__(self, done: int, total: int) -> None:
            if done == 1:
                raise KeyboardInterrupt  # Ctrl-C during the second block

    monkeypatch.setattr(env, "_Bar", Stop)
    out = tmp_path / "cut"
    assert main(["envelope", "--ice-times", "0:5:1", "--speeds", "110,160", "--block-size",
                 "4", "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert "interrupted: kept the 4 points of the finished blocks" in err
    g = TrimGrid.load(out)
    assert not g.complete and int(g["solved"].sum()) == 4
    rows = list(csv.DictReader((tmp_path / "cut.csv").open()))
    assert sum(r["solved"] == "True" for r in rows) == 4 and len(rows) == 12
