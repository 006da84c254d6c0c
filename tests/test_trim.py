"""Trim: exact equilibria of the full nonlinear model, limits named, bad input rejected."""

from __future__ import annotations

import json
import math

import casadi as ca
import numpy as np
import pytest

from casice.cli import main
from casice.trimming.api import TrimError, Trimmer, max_exposure, trim, trim_sweep


@pytest.fixture(scope="module")
def trimmer(citation):
    return Trimmer(citation)


def _zero_rows(model, r):
    """State derivatives that must vanish: V, alpha, beta, p, q, r, phi, theta; h_dot - V sin g;
    psi_dot - turn rate."""
    xd = np.asarray(model.f(r.x, r.u, r.p)).ravel()
    return np.r_[xd[:8], xd[8] - r.turn_rate_rad_s, xd[11] - r.x[0] * math.sin(r.gamma_rad)]


@pytest.mark.parametrize("t", [0.0, 1.0, 2.0, 3.0])
@pytest.mark.parametrize("case", ["level", "turn30", "climb3"])
def test_trim_satisfies_the_nonlinear_equations(citation, trimmer, t, case):
    kw = {"level": {}, "turn30": {"maneuver": "turn", "bank_deg": 30.0},
          "climb3": {"maneuver": "climb", "gamma_deg": 3.0}}[case]
    # at the thesis condition a 30 deg turn or a 3 deg climb needs more than full thrust by
    # 3 min of ice: those cases fly lower (still in the icing band), where the engines give more
    h = 4450.0 if case == "level" or t < 3.0 else 2000.0
    r = trimmer.solve(h, 110.0 if case == "climb3" else 125.0, t, **kw)
    res = _zero_rows(citation, r)
    assert np.linalg.norm(res) < 1e-9
    assert r.residual < 1e-9
    if case == "climb3":
        assert r.theta_deg - r.alpha_deg == pytest.approx(3.0, abs=1e-9)  # wings level, beta 0


def test_turn_load_factor(trimmer):
    for bank in (15.0, 30.0, 45.0):
        r = trimmer.solve(4450.0, 125.0, 1.0, "turn", bank_deg=bank)
        assert r.load_factor == pytest.approx(1.0 / math.cos(math.radians(bank)), abs=1e-6)
        assert abs(r.beta_deg) < 1e-12
        assert r.turn_rate_rad_s == pytest.approx(9.80665 * math.tan(math.radians(bank)) / 125.0)
    r = trimmer.solve(4450.0, 125.0, 0.0, "turn", load_factor=1.5)
    assert r.load_factor == pytest.approx(1.5, abs=1e-6)


def test_trim_holds_in_simulation(citation, trimmer):
    """60 s of the nonlinear model from the trim point with the trimmed inputs (cvodes)."""
    r = trimmer.solve(4450.0, 125.0, 2.0)
    x = ca.SX.sym("x", 12)
    dae = {"x": x, "ode": citation.f(x, r.u, r.p)}
    F = ca.integrator("hold", "cvodes", dae, 0.0, np.linspace(0, 60, 61),
                      {"abstol": 1e-12, "reltol": 1e-12})
    X = np.asarray(F(x0=r.x)["xf"])
    assert np.abs(X[0] - r.x[0]).max() < 0.1
    assert np.abs(X[11] - r.x[11]).max() < 1.0
    assert np.abs(X[3:6]).max() < 1e-4


def test_throttle_rises_monotonically_to_its_limit(citation, trimmer):
    times = np.arange(0.0, 6.01, 0.25)
    res = trim_sweep(trimmer, "t_ice_min", times)
    feasible = [r for r in res if not isinstance(r, TrimError)]
    thr = [r.throttle[0] for r in feasible]
    assert len(feasible) >= 4 and np.all(np.diff(thr) > 0)
    assert all(isinstance(r, TrimError) and r.binding == "throttle" for r in res[len(feasible):])
    exp = max_exposure(trimmer)
    assert exp.binding == "throttle"
    assert times[len(feasible) - 1] <= exp.t_max_min < times[len(feasible)]
    # just below the limit the throttle is (nearly) full; just above, trim is lost
    assert exp.last_trim.throttle[0] == pytest.approx(1.0, abs=2e-3)
    with pytest.raises(TrimError, match=r"throttle at its 1\.0 limit.*not sustainable with "
                                        r"t_ice = "):
        trimmer.solve(4450.0, 125.0, exp.t_max_min + 0.01)


def test_cli_reports_infeasible_points_with_binding(capsys):
    assert main(["trim", "--ice-times", "0:6:1", "--json"]) == 0
    pts = json.loads(capsys.readouterr().out)
    assert [p["t_ice_min"] for p in pts] == [0, 1, 2, 3, 4, 5, 6]
    for p in pts:
        assert set(p) >= {"t_ice_min", "feasible", "alpha_deg", "theta_deg", "elevator_deg",
                          "aileron_deg", "rudder_deg", "throttle", "speed_m_s", "residual",
                          "binding"}
    assert all(p["feasible"] for p in pts[:4]) and not any(p["feasible"] for p in pts[4:])
    assert all(p["binding"] == "throttle" for p in pts[4:])
    assert all(p["binding"] is None and len(p["throttle"]) == 2 for p in pts[:4])


def test_engine_out_trim(trimmer):
    r = trimmer.solve(4450.0, 125.0, 0.0, "engine-out", failed_engine="left")
    assert r.residual < 1e-9
    assert r.throttle[0] == 0.0 and 0 < r.throttle[1] <= 1
    assert r.rudder_deg < -0.1  # live right engine yaws left; rudder TE left... opposes it
    assert abs(r.beta_deg) < 1e-12
    r2 = trimmer.solve(4450.0, 125.0, 0.0, "engine-out", failed_engine="right")
    assert r2.rudder_deg == pytest.approx(-r.rudder_deg, rel=1e-6)  # mirror image
    assert r2.aileron_deg == pytest.approx(-r.aileron_deg, rel=1e-6)


def test_fixed_throttle_free_speed(trimmer):
    r = trimmer.solve(4450.0, None, 0.0, throttle=0.5)
    assert r.throttle == (0.5, 0.5)
    assert 125.0 < r.speed_m_s < 250.0  # more throttle than the 0.37 needed at 125 m/s
    assert r.residual < 1e-9


def test_other_aircraft_trim():
    import casice

    for name in ("ce500", "learjet24"):
        m = casice.build_model(name)
        ref = m.aircraft.reference
        r = trim(m, ref.get("h_m", 3000.0), ref["V_m_s"], 0.0)
        assert r.residual < 1e-9


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"speed_m_s": -5.0}, r"speed must be positive, got -5\.0 m/s"),
        ({"altitude_m": -10.0}, r"altitude -10\.0 m is outside the model range 0-20000 m"),
        ({"altitude_m": 30000.0}, r"altitude 30000\.0 m is outside the model range"),
        ({"t_ice_min": -1.0}, r"ice time -1\.0 min is outside the model range 0-10 min"),
        ({"t_ice_min": 12.0}, r"ice time 12\.0 min is outside the model range 0-10 min"),
        ({"maneuver": "barrel-roll"}, r"unknown maneuver 'barrel-roll'; valid: level, climb"),
        ({"maneuver": "turn"}, r"a turn needs bank_deg or load_factor"),
    ],
)
def test_bad_input_is_one_line(trimmer, kwargs, pattern):
    base = {"altitude_m": 4450.0, "speed_m_s": 125.0, "t_ice_min": 0.0, "maneuver": "level"}
    base.update(kwargs)
    with pytest.raises(ValueError, match=pattern) as exc:
        trimmer.solve(base.pop("altitude_m"), base.pop("speed_m_s"), base.pop("t_ice_min"),
                      base.pop("maneuver"))
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize(
    "argv",
    [["trim", "--speed", "-3"], ["trim", "--altitude", "-1"], ["trim", "--ice-time", "11"],
     ["trim", "--maneuver", "loop"], ["trim", "--ice-times", "0:x"], ["trim", "--icing", "wet"]],
)
def test_cli_bad_arguments_exit_2(capsys, argv):
    try:
        code = main(argv)
    except SystemExit as e:  # argparse's own errors (a choice that does not exist)
        code = e.code
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "error" in err


def test_sweeps_over_other_parameters(citation, trimmer):
    m0 = citation.aircraft.mass_kg
    res = trim_sweep(trimmer, "mass_kg", [0.8 * m0, m0, 1.1 * m0], t_ice_min=1.0)
    alphas = [r.alpha_deg for r in res]
    assert np.all(np.diff(alphas) > 0)  # heavier needs more lift
    res = trim_sweep(trimmer, "speed_m_s", [110.0, 125.0, 140.0], t_ice_min=0.0)
    assert np.all(np.diff([r.alpha_deg for r in res]) < 0)
    res = trim_sweep(trimmer, "altitude_m", [1000.0, 4450.0], t_ice_min=0.0)
    assert res[1].alpha_deg > res[0].alpha_deg
    for r in res:
        assert r.residual < 1e-9


def test_jit_compiled_trim_gives_the_same_point(citation, trimmer):
    """TrimSettings(jit=True) compiles the NLP with the system compiler: same trim, to rounding."""
    from casice.trimming.api import TrimSettings

    tj = Trimmer(citation, TrimSettings(jit=True))
    a, b = tj.solve(4450.0, 125.0, 2.0), trimmer.solve(4450.0, 125.0, 2.0)
    assert np.allclose(a.x, b.x, rtol=0, atol=1e-10) and np.allclose(a.u, b.u, atol=1e-10)
    assert a.residual < 1e-9
