"""Live envelope margins (casice.trimming.margins) against independent computations with
casice.trim."""

from __future__ import annotations

import math

import numpy as np
import pytest

from casice import build_model
from casice.trimming.api import TrimError, Trimmer, max_exposure
from casice.trimming.envelope import speed_envelope
from casice.trimming.margins import MARGIN_NAMES, level_margins, margins, margins_dict


@pytest.fixture(scope="module")
def model():
    return build_model("citation2", icing="all")


@pytest.fixture(scope="module")
def trimmer(model):
    return Trimmer(model)


def _m(model, V, h, t, alpha=0.05, **p):
    x = model.x(V=V, alpha=alpha, theta=alpha, h=h)
    return margins_dict(margins(model)(x, model.u(), model.p(t_ice_min=t, **p)))


def test_stall_angle_and_alpha_margin_are_the_tables(model):
    for t in (0.0, 0.7, 2.5, 4.1, 7.0):
        m = _m(model, 125.0, 4450.0, t, alpha=0.08)
        assert m["alpha_stall"] == pytest.approx(model.alpha_stall_rad(t), abs=1e-12)
        assert m["stall_margin"] == pytest.approx(model.alpha_stall_rad(t) - 0.08, abs=1e-12)


@pytest.mark.parametrize("h, t", [(4450.0, 0.0), (4450.0, 1.3), (1000.0, 2.6)])
def test_stall_speed_equals_the_trim_at_the_stall_angle(model, trimmer, h, t):
    # the trim with alpha fixed at the stall angle and the speed free (throttle within limits
    # at these points: stall-limited)
    r = trimmer.solve(h, None, t, alpha_deg=math.degrees(model.alpha_cap_rad(t)))
    m = _m(model, 125.0, h, t)
    assert m["V_stall_1g_m_s"] == pytest.approx(r.speed_m_s, abs=1e-4)


@pytest.mark.parametrize("h, t", [(4450.0, 0.0), (4450.0, 1.3), (4450.0, 2.7), (3100.0, 3.3),
                                  (6500.0, 0.6)])
def test_level_speed_range_equals_the_trim_envelope(model, trimmer, h, t):
    e = speed_envelope(trimmer, h, [t])[0]
    m = _m(model, 125.0, h, t)
    assert m["V_min_level_m_s"] == pytest.approx(e.v_min_m_s, abs=0.02)
    assert m["V_max_level_m_s"] == pytest.approx(e.v_max_m_s, abs=0.02)
    assert m["V_min_level_m_s"] <= m["V_best_level_m_s"] <= m["V_max_level_m_s"]
    assert m["throttle_best_level"] < 1.0
    if e.v_min_limit == "stall":
        assert m["V_min_level_m_s"] == pytest.approx(m["V_stall_1g_m_s"], abs=1e-9)
    else:
        assert m["V_min_level_m_s"] > m["V_stall_1g_m_s"] + 1.0


def test_lost_level_flight_collapses_the_range(model, trimmer):
    m = _m(model, 125.0, 4450.0, 4.5)
    assert m["throttle_best_level"] > 1.0
    assert m["V_min_level_m_s"] == pytest.approx(m["V_max_level_m_s"], abs=1e-9)
    assert m["V_min_level_m_s"] == pytest.approx(m["V_best_level_m_s"], abs=1e-9)
    with pytest.raises(TrimError):
        trimmer.solve(4450.0, m["V_best_level_m_s"], 4.5)
    assert m["bank_max_rad"] == 0.0 and m["n_max_g"] < 1.0
    assert m["time_to_level_loss_s"] == 0.0


def _bank_trim(trimmer, h, V, t, tol_deg=1e-4):
    lo, hi = 0.0, 79.0
    while hi - lo > tol_deg:
        mid = 0.5 * (lo + hi)
        try:
            trimmer.solve(h, V, t, "turn", bank_deg=max(mid, 1e-3))
            lo = mid
        except TrimError:
            hi = mid
    return lo


@pytest.mark.parametrize("h, V, t", [(4450.0, 125.0, 0.0), (4450.0, 125.0, 2.7),
                                     (4450.0, 90.0, 1.0), (3000.0, 180.0, 0.5)])
def test_max_bank_equals_the_turn_trim(model, trimmer, h, V, t):
    m = _m(model, V, h, t)
    # the turn trim includes the gyroscopic pitch moment the local solve leaves out
    assert math.degrees(m["bank_max_rad"]) == pytest.approx(_bank_trim(trimmer, h, V, t),
                                                            abs=0.01)


@pytest.mark.parametrize("h, V", [(4450.0, 125.0), (4450.0, 95.0), (2500.0, 150.0)])
def test_loss_ice_time_equals_max_exposure(model, trimmer, h, V):
    ex = max_exposure(trimmer, altitude_m=h, speed_m_s=V, tol_min=1e-4)
    for t in (0.0, 1.0):
        m = _m(model, V, h, t)
        assert m["t_ice_level_loss_min"] == pytest.approx(ex.t_max_min, abs=2e-4)
        if t < ex.t_max_min:  # inside the band: the counter grows at 1 min/min
            assert m["time_to_level_loss_s"] == pytest.approx(
                60.0 * (m["t_ice_level_loss_min"] - t), rel=1e-12)


def test_time_to_loss_outside_the_band_and_never(model):
    above = _m(model, 125.0, 5600.0, 1.0)  # above the band: the ice melts
    assert above["time_to_level_loss_s"] == math.inf
    assert math.isfinite(above["t_ice_level_loss_min"])
    slow_clean = _m(model, 100.0, 1000.0, 0.0)  # holds level flight at every ice time
    assert slow_clean["t_ice_level_loss_min"] == math.inf
    assert slow_clean["time_to_level_loss_s"] == math.inf


def test_margins_depend_on_mass(model, trimmer):
    heavy = _m(model, 125.0, 4450.0, 1.0, mass_kg=6500.0)
    light = _m(model, 125.0, 4450.0, 1.0, mass_kg=5000.0)
    assert heavy["V_stall_1g_m_s"] > light["V_stall_1g_m_s"]
    r = trimmer.solve(4450.0, None, 1.0, alpha_deg=math.degrees(model.alpha_cap_rad(1.0)),
                      mass_kg=6500.0)
    assert heavy["V_stall_1g_m_s"] == pytest.approx(r.speed_m_s, abs=1e-4)


def test_margins_are_finite_or_inf_everywhere(model):
    rng = np.random.default_rng(3)
    n = 200
    X = np.zeros((12, n))
    X[0] = rng.uniform(40, 300, n)
    X[1] = rng.uniform(-0.2, 0.4, n)
    X[11] = rng.uniform(0, 11000, n)
    P = np.tile(model.p()[:, None], (1, n))
    P[0] = rng.uniform(0, model.t_model_max_min, n)
    P[1] = rng.uniform(4000, 7000, n)
    M = np.asarray(margins(model).map(n)(X, np.zeros((7, n)), P))
    assert M.shape == (len(MARGIN_NAMES), n)
    finite = [MARGIN_NAMES.index(k) for k in MARGIN_NAMES
              if k not in ("t_ice_level_loss_min", "time_to_level_loss_s")]
    assert np.all(np.isfinite(M[finite]))
    assert not np.any(np.isnan(M))
    vmin, vmax = M[MARGIN_NAMES.index("V_min_level_m_s")], M[MARGIN_NAMES.index("V_max_level_m_s")]
    assert np.all(vmin <= vmax + 1e-9)


def test_level_margins_from_a_grading(model):
    from casice.linear.modal import modal_point
    from casice.trimming.api import trim

    pt = modal_point(model, trim(model, 4450.0, 125.0, 1.0))
    lm = level_margins(pt.grading)
    assert set(lm) == set(pt.grading.levels)
    sp = [r for r in pt.grading.requirements if r.mode == "short_period"]
    expect = min(math.log(r.value / r.limit) for r in sp)  # minima, all met at Level 1
    assert lm["short_period"] == (1, pytest.approx(expect, rel=1e-12))
    roll = next(r for r in pt.grading.requirements if r.mode == "roll")
    assert lm["roll"][1] == pytest.approx(math.log(roll.limit / roll.value), rel=1e-12)


@pytest.mark.skipif(__import__("shutil").which("cc") is None
                    and __import__("shutil").which("gcc") is None, reason="needs a C compiler")
def test_margins_in_generated_c_equal_casadi(model, tmp_path):
    from casice import codegen as cg

    F = margins(model)
    res = cg.generate(model, tmp_path / "gen", extra=[F])
    cm = cg.CompiledModel(res)
    rng = np.random.default_rng(5)
    worst = 0.0
    for _ in range(40):
        x = model.x(V=rng.uniform(60, 220), alpha=rng.uniform(-0.1, 0.3),
                    h=rng.uniform(0, 9000))
        p = model.p(t_ice_min=rng.uniform(0, model.t_model_max_min),
                    mass_kg=rng.uniform(4500, 6500))
        ref = np.asarray(F(x, model.u(), p)).ravel()
        got = cm.call("casice_margins", x, model.u(), p)[0].ravel()
        same_inf = np.isinf(ref) & (got == ref)
        fin = ~same_inf
        assert np.all(np.isfinite(got[fin]))
        worst = max(worst, float(np.max(np.abs(got[fin] - ref[fin])
                                        / np.maximum(np.abs(ref[fin]), 1.0))))
    print("casice_margins, C vs CasADi max error:", worst)
    assert worst <= 1e-12


@pytest.mark.skipif(__import__("shutil").which("cc") is None
                    and __import__("shutil").which("gcc") is None, reason="needs a C compiler")
def test_realtime_stream_carries_the_margins(tmp_path):
    import dataclasses

    from casice.codegen.realtime import run_scenario_realtime
    from casice.simulation.scenarios import load_scenario
    from casice.simulation.simulate import model_for_scenario, simulate

    sc = dataclasses.replace(load_scenario("level_flight_icing"), duration_s=2.0,
                             linearize_every_s=0.0)
    rep = run_scenario_realtime(sc, paced=False, margins=True, cache_dir=tmp_path)
    assert rep.stop_reason == "completed" and set(rep.margins) == set(MARGIN_NAMES)
    m = model_for_scenario(sc)
    py = simulate(m, sc, margins_every_s=None)
    k = py.t.size - 2  # the last frame's state (the run ends after it)
    p = m.p(t_ice_min=py.xs[k, 12])
    ref = margins_dict(margins(m)(py.xs[k, :12], py.u[k], p))
    for name, v in ref.items():
        assert rep.margins[name] == pytest.approx(v, rel=1e-9, abs=1e-9), name
