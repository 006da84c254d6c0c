"""Closed-loop simulation: accuracy vs cvodes, the thesis's level-flight and doublet results,
the step-Function contract, ice-time triggers, safety stops and online linearization."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.signal import find_peaks

from casice.hq.grading import lateral_modes, longitudinal_modes
from casice.simulation.scenarios import parse_scenario
from casice.simulation.simulate import (
    build_closed_loop,
    integrate_cvodes,
    modal_history,
    simulate,
)
from casice.trimming.api import max_exposure

DOUBLET = {"duration_s": 60.0, "inputs": [
    {"target": "de", "shape": "doublet", "amplitude_deg": 2.0, "start_s": 1.0, "duration_s": 2.0},
    {"target": "dr", "shape": "doublet", "amplitude_deg": 4.0, "start_s": 20.0,
     "duration_s": 2.0}]}


def _sc(d, name="t"):
    return parse_scenario(d, name=name)


def test_rk4_matches_cvodes_over_60s_doublet(citation):
    res = simulate(citation, _sc(DOUBLET), linearize_every_s=0)
    cl = build_closed_loop(citation, _sc(DOUBLET))
    grid = np.arange(0.0, 60.0 + 1e-9, 0.1)  # the doublet switches on this grid
    ref = integrate_cvodes(citation, res.xs[0], None, cl.p, grid,
                           u_of_t=lambda t0, t1: res.u[int(round(t0 / 0.02))])
    i = np.round(grid / 0.02).astype(int)
    for j in (0, 11):  # speed, altitude
        rel = np.max(np.abs(res.xs[i, j] - ref[:, j]) / np.abs(ref[:, j]))
        assert rel < 1e-3, (j, rel)
    # and far tighter in fact: RK4 at 50 Hz is accurate to ~1e-8 on this response
    assert np.max(np.abs(res.xs[i, 4] - ref[:, 4])) < 1e-5


def test_step_function_contract(citation):
    sc = _sc({**DOUBLET, "autopilot": {"altitude_hold": True, "speed_hold": True},
              "inputs": [{"target": "dr", "shape": "pulse", "amplitude_deg": 1.0,
                          "at_ice_min": 0.05, "duration_s": 1.0}]})
    cl = build_closed_loop(citation, sc)
    f = cl.step
    assert f.name() == "casice_closed_loop_step"
    assert f.name_in() == ["z", "k"] and f.name_out() == ["z_next", "u"]
    assert f.size1_in(0) == cl.z0.size == len(cl.z_names) and f.size1_out(1) == 7
    assert cl.z_names[:13][-1] == "t_ice_min" and cl.n_steps == 3000 and cl.p.size == 5
    # mapaccum == a Python loop over the same Function
    Z, U = cl.step.mapaccum("r", 50)(cl.z0, np.arange(50.0)[None, :])
    z = ca.DM(cl.z0)
    for k in range(50):
        z, _ = f(z, float(k))
    assert np.allclose(np.asarray(Z)[:, -1], np.asarray(z).ravel(), rtol=0, atol=1e-12)


def test_ice_time_trigger_is_a_latch(citation):
    # rudder pulse when t_ice reaches 0.05 min = 3 s after the start in the band
    sc = _sc({"duration_s": 6.0, "linearize_every_s": 0, "inputs": [
        {"target": "dr", "shape": "pulse", "amplitude_deg": 1.0, "at_ice_min": 0.05,
         "duration_s": 1.0}]})
    res = simulate(citation, sc)
    dr = res.u[:, 4] - res.u[0, 4]
    on = res.t[np.abs(dr) > 1e-6]
    assert on[0] == pytest.approx(3.0, abs=0.021) and on[-1] == pytest.approx(4.0, abs=0.021)
    # no ice growth (counter frozen): the trigger never fires
    res = simulate(citation, parse_scenario({**sc_dict(sc), "ice_counter": "frozen"}))
    assert np.allclose(res.u[:, 4], res.u[0, 4])


def sc_dict(sc):
    return {"duration_s": sc.duration_s, "linearize_every_s": 0, "inputs": [
        {"target": "dr", "shape": "pulse", "amplitude_deg": 1.0, "at_ice_min": 0.05,
         "duration_s": 1.0}]}


def test_level_flight_saturates_at_max_exposure_then_loses_speed(citation):
    res = simulate(citation, "level_flight_icing")
    s = res.summary
    t_lost = max_exposure(citation, altitude_m=4450.0, speed_m_s=125.0).t_max_min
    # the speed loop's integrator lags the ramp in required throttle by under ~1 s of ice time
    assert t_lost <= s["throttle_saturated_t_ice_min"] <= t_lost + 0.05
    assert s["throttle_saturated_t_s"] == pytest.approx(60.0 * s["throttle_saturated_t_ice_min"],
                                                        abs=0.05)
    # before saturation: speed and altitude held
    pre = res.t < s["throttle_saturated_t_s"]
    assert np.max(np.abs(res.xs[pre, 0] - 125.0)) < 1.0
    assert np.max(np.abs(res.xs[pre, 11] - 4450.0)) < 2.0
    # after: the aircraft slows down and climbs in alpha towards the (shrinking) stall angle
    assert s["V_min_m_s"] < 100.0 and s["V_min_t_s"] > s["throttle_saturated_t_s"]
    assert s["altitude_lost_m"] > 5.0
    assert s["stop_reason"].startswith("stall") and not res.completed
    assert s["alpha_max_deg"] > s["alpha_stall_at_alpha_max_deg"]


def _dutch_roll_from_peaks(res, t0):
    """Damping ratio and period from successive yaw-rate peaks (log decrement)."""
    m = res.t > t0
    t, r = res.t[m], res.xs[m, 5] - res.xs[0, 5]
    ip, _ = find_peaks(r)
    ineg, _ = find_peaks(-r)
    pk = np.sort(np.r_[ip, ineg])[:6]  # alternating extrema while the response is large
    amp = np.abs(r[pk])
    delta = np.mean(np.log(amp[:-1] / amp[1:]))  # half-period decrement
    zeta = delta / math.sqrt(math.pi**2 + delta**2)
    period = 2.0 * np.mean(np.diff(t[pk]))
    return zeta, period


@pytest.mark.parametrize("t_ice", [0.0, 2.0, 6.0])
def test_dutch_roll_damping_matches_linear_model(citation, t_ice):
    gamma = {0.0: 0.0, 2.0: 0.0, 6.0: -9.0}[t_ice]
    sc = _sc({"duration_s": 20.0, "ice_counter": "frozen", "linearize_every_s": 0,
              "initial": {"t_ice_min": t_ice, "gamma_deg": gamma},
              "inputs": [{"target": "dr", "shape": "doublet", "amplitude_deg": 2.0,
                          "start_s": 1.0, "duration_s": 2.0}]})
    res = simulate(citation, sc)
    zeta_sim, period_sim = _dutch_roll_from_peaks(res, 3.0)
    rec = modal_history(citation, res, every_s=100.0)[0]  # at the trim point
    dr = rec.modes["dutch_roll"]
    assert zeta_sim == pytest.approx(dr.zeta, rel=0.10)
    assert period_sim == pytest.approx(dr.period_s, rel=0.05)


def test_doublet_responses_change_with_ice_as_the_linear_model_predicts(citation):
    # iced runs: the Dutch roll is less damped and slower (Cn_beta, Cn_r down), the roll
    # response to the left aileron is weaker per degree (Cl_da down) -- as the linear model says
    peak_p, zetas = {}, {}
    for t_ice, gamma in ((0.0, 0.0), (6.0, -9.0)):
        sc = _sc({"duration_s": 12.0, "ice_counter": "frozen", "linearize_every_s": 0,
                  "initial": {"t_ice_min": t_ice, "gamma_deg": gamma},
                  "inputs": [{"target": "da_L", "shape": "pulse", "amplitude_deg": 2.0,
                              "start_s": 1.0, "duration_s": 0.5}]})
        res = simulate(citation, sc)
        peak_p[t_ice] = np.max(np.abs(res.xs[:, 3]))
        zetas[t_ice] = modal_history(citation, res, 100.0)[0].modes["dutch_roll"].zeta
    # effects are held at their 5-minute values (Cl_da -10 %, partly offset by Cl_p -10 %)
    assert peak_p[6.0] < 0.99 * peak_p[0.0]
    assert zetas[6.0] < zetas[0.0]


def test_online_modes_at_trim_equal_trim_linearization(citation):
    sc = _sc({"duration_s": 20.0, "linearize_every_s": 10.0})
    res = simulate(citation, sc)
    assert [r.t_s for r in res.modal] == [0.0, 10.0, 20.0]
    cl = build_closed_loop(citation, sc)
    x, u, p = ca.SX.sym("x", 12), ca.SX.sym("u", 7), ca.SX.sym("p", 5)
    A = np.asarray(ca.Function("J", [x, u, p], [ca.jacobian(citation.f(x, u, p), x)])(
        cl.trim.x, cl.trim.u, cl.trim.p))
    lon = longitudinal_modes(A[np.ix_([0, 1, 4, 7], [0, 1, 4, 7])])
    lat = lateral_modes(A[np.ix_([2, 3, 5, 6], [2, 3, 5, 6])])
    m0 = res.modal[0].modes
    assert m0["short_period"].wn_rad_s == pytest.approx(lon["short_period"].wn_rad_s, rel=1e-9)
    assert m0["dutch_roll"].zeta == pytest.approx(lat["dutch_roll"].zeta, rel=1e-9)
    assert res.modal[2].t_ice_min == pytest.approx(20.0 / 60.0)


def test_safety_stops_and_truncates(citation):
    # a big elevator-up step stalls the clean aircraft
    sc = _sc({"duration_s": 30.0, "linearize_every_s": 0, "model": {"icing": "nominal"},
              "inputs": [{"target": "de", "shape": "step", "amplitude_deg": -12.0,
                          "start_s": 1.0}]})
    res = simulate(citation, sc)
    assert res.stop_reason.startswith(("stall", "departure")), res.stop_reason
    assert res.t[-1] < 30.0 and res.xs.shape[0] == res.t.size == res.u.shape[0]
    assert np.all(np.isfinite(res.xs))
    # ground contact (a raised floor)
    sc = _sc({"duration_s": 30.0, "linearize_every_s": 0, "safety": {"min_altitude_m": 4449.9},
              "inputs": [{"target": "de", "shape": "step", "amplitude_deg": 1.0,
                          "start_s": 0.0}]})
    res = simulate(citation, sc)
    assert res.stop_reason.startswith("ground contact")
    assert res.xs[-1, 11] <= 4449.9 < res.xs[-2, 11]


def test_turn_holds_bank_coordinated(citation):
    sc = _sc({"duration_s": 60.0, "linearize_every_s": 0, "ice_counter": "frozen",
              "autopilot": {"altitude_hold": True, "speed_hold": True, "roll_hold": True},
              "inputs": [{"target": "phi_ref", "shape": "ramp", "amplitude_deg": 30.0,
                          "start_s": 2.0, "duration_s": 6.0}]})
    res = simulate(citation, sc)
    late = res.t > 40.0
    assert np.degrees(res.xs[late, 6]) == pytest.approx(30.0, abs=0.3)
    assert np.max(np.abs(np.degrees(res.xs[late, 2]))) < 0.1  # coordinated
    assert np.max(np.abs(res.xs[late, 11] - 4450.0)) < 5.0
    assert res.outputs["n_z"][-1] == pytest.approx(1.0 / math.cos(math.radians(30.0)), rel=0.01)


def test_thesis_doublet_run_fires_every_doublet_at_its_ice_time(citation):
    # doublets_thesis: one continuous run, live ice, doublets at 2, 4 and 6 min of ice; the
    # holding commands keep it flying (speed within 2 m/s, throttle within its limit) past the
    # loss of level trim, and it stays inside the icing band
    res = simulate(citation, "doublets_thesis")
    assert res.stop_reason == "completed"
    t_ice = res.xs[:, 12]
    de = 0.5 * (res.u[:, 0] + res.u[:, 1])
    de_trim = de[0]
    for t0 in (2.0, 4.0, 6.0):
        i0 = int(np.argmax(t_ice >= t0 - 1e-9))
        # the +2 deg half of the elevator doublet starts within one step of the trigger
        assert de[i0 + 1] - de_trim == pytest.approx(math.radians(2.0), abs=math.radians(0.5))
        j = int(np.argmax(t_ice >= t0 + 0.25 - 1e-9))
        assert np.max(np.abs(res.u[j:j + 60, 2] - res.u[j - 5, 2])) >= math.radians(4.5)
    assert np.all(np.abs(res.xs[:, 0] - 125.0) < 2.0)
    assert res.xs[-1, 11] > citation.p()[2]  # still inside the band (above 200 m)
    assert t_ice[-1] == pytest.approx(7.0, abs=1e-6)


def test_phugoid_response_covers_three_periods_at_the_linear_period(citation):
    res = simulate(citation, "phugoid_response")
    rec = modal_history(citation, res, every_s=1000.0)[0]  # at the 3-minute trim
    ph = rec.modes["phugoid"]
    assert res.t[-1] >= 3 * ph.period_s
    # the simulated period (speed peaks after the pulse has died out) is the linear one of the
    # longitudinal block WITH altitude (V, alpha, q, theta, h): the density gradient shortens
    # the phugoid by about 4 % against the 4x4 block, which neglects it (62.35 s vs 64.9 s)
    from casice.linear.linearize import linearize
    from casice.trimming.api import trim

    V = res.xs[:, 0]
    k0 = int(np.argmax(res.t >= 30.0))
    peaks, _ = find_peaks(V[k0:])
    period = float(np.mean(np.diff(res.t[k0:][peaks])))
    A = linearize(citation, trim(citation, t_ice_min=3.0)).A
    i5 = [0, 1, 4, 7, 11]
    eig = np.linalg.eigvals(A[np.ix_(i5, i5)])
    slow = eig[np.argmin(np.where(np.abs(eig.imag) > 1e-6, np.abs(eig), np.inf))]
    assert period == pytest.approx(2 * np.pi / abs(slow.imag), rel=0.005)
    assert period < 0.98 * ph.period_s  # the 4x4 period is measurably longer


def test_summary_is_typed_and_the_time_history_is_csv(citation):
    from casice.simulation.simulate import TIME_HISTORY_COLUMNS, SimSummary

    sc = _sc({"duration_s": 2.0, "linearize_every_s": 0})
    res = simulate(citation, sc)
    s = res.summary
    assert isinstance(s, SimSummary)
    d = s.to_dict()
    assert list(d) == [
        "scenario", "stop_reason", "duration_s", "throttle_saturated_t_s",
        "throttle_saturated_t_ice_min", "V_initial_m_s", "V_min_m_s", "V_min_t_s",
        "h_initial_m", "altitude_lost_m", "h_min_t_s", "alpha_max_deg", "alpha_max_t_s",
        "alpha_stall_at_alpha_max_deg", "stall_margin_min_deg", "t_ice_max_min",
        "t_ice_final_min", "notes"]
    assert d["notes"] == [] and s["duration_s"] == s.duration_s == pytest.approx(2.0)
    assert s.get("no_such_key", 7) == 7
    lines = res.to_csv().splitlines()
    assert lines[0].split(",") == list(TIME_HISTORY_COLUMNS) and len(lines) == res.t.size + 1
    row = np.array(lines[-1].split(","), float)
    assert row[TIME_HISTORY_COLUMNS.index("alpha_deg")] == pytest.approx(
        math.degrees(res.xs[-1, 1]), rel=1e-7)


def test_sim_settings_replace_the_keyword_options(citation):
    from casice.simulation.simulate import SimSettings

    sc = _sc({"duration_s": 4.0, "linearize_every_s": 0})
    a = simulate(citation, sc, dt=0.01, chunk_s=1.0)
    b = simulate(citation, sc, settings=SimSettings(dt_s=0.01, chunk_s=1.0))
    assert np.array_equal(a.xs, b.xs) and a.t[1] == pytest.approx(0.01)
