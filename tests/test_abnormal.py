"""Scenario tables for disturbances and failures; wind, engine lag, failures, sensors, ice mass
and the ice detector in the closed loop (Python; the generated C is in test_live_controls.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from casice.simulation.abnormal import EngineSpec
from casice.simulation.scenarios import ScenarioError, load_scenario, parse_scenario
from casice.simulation.simulate import build_closed_loop, simulate
from casice.trimming.api import trim

IC = {"altitude_m": 4450.0, "speed_m_s": 125.0}


def _sc(duration=20.0, ap=None, **tables):
    d = {"title": "t", "duration_s": duration, "linearize_every_s": 0.0, "initial": dict(IC),
         **tables}
    if ap:
        d["autopilot"] = {k: True for k in ap}
    return d


def _run(citation, d):
    sc = parse_scenario(d)
    cl = build_closed_loop(citation, sc)
    return simulate(citation, sc, closed_loop=cl), cl


def _col(cl, res, name):
    return res.z[:, cl.z_names.index(name)]


# --------------------------------------------------------------------------- parsing
def test_tables_parse_into_extensions():
    sc = parse_scenario(_sc(
        wind={"speed_m_s": 15.0, "from_deg": 250.0, "shear_m_s_per_m": 0.002},
        turbulence={"intensity": "severe", "seed": 7, "components": ["w_g", "q_g"]},
        gust={"w_m_s": 5.0, "length_m": 120.0, "start_s": 3.0},
        engines={"tau_up_s": 2.0},
        failures=[{"kind": "surface_jam", "surface": "de", "deflection_deg": -2.0,
                   "at_ice_min": 0.1},
                  {"kind": "engine_out", "engine": "right", "trigger": "external"},
                  {"kind": "sensor", "sensor": "alpha", "bias_deg": 1.5, "start_s": 1.0,
                   "name": "vane"}],
        ice_mass={"kg_per_min": 20.0}, ice_detector={"threshold": 0.08}))
    e = sc.ext
    assert e.active and e.wind.speed_m_s == 15.0 and e.turbulence.components == ("w_g", "q_g")
    assert e.engines == EngineSpec(True, 2.0, 5.0 / math.log(20.0))
    f = e.failures
    assert f[0].deflection_rad == pytest.approx(math.radians(-2.0)) and f[0].at_ice_min == 0.1
    assert f[1].label == "engine_out:right" and f[1].start_s is None and f[1].at_ice_min is None
    assert f[2].label == "vane" and f[2].bias == pytest.approx(math.radians(1.5))
    assert "alpha sensor bias +1.5 deg at t = 1 s" in e.describe()
    assert not parse_scenario(_sc()).ext.active
    assert e.turbulence.probability is None
    pr = parse_scenario(_sc(turbulence={"probability": "1e-3"})).ext.turbulence
    assert pr.probability == "1e-3"
    assert "exceedance 1e-3" in str(parse_scenario(
        _sc(turbulence={"probability": "1e-3"})).ext.describe())


@pytest.mark.parametrize("tables, msg", [
    ({"turbulance": {}}, "'turbulance' is unknown (did you mean 'turbulence'?)"),
    ({"turbulence": {"intensity": "extreme"}}, "must be one of light, moderate, severe"),
    ({"turbulence": {"seed": 1.5}}, "'turbulence.seed' must be a whole number"),
    ({"turbulence": {"probability": "1e-7"}}, "must be one of 2e-1, 1e-1, 1e-2"),
    ({"turbulence": {"components": ["x_g"]}}, "components[0]' must be one of u_g"),
    ({"wind": {"speed_m_s": -3.0}}, "'wind.speed_m_s' must be in [0, 100]"),
    ({"gust": {"w_m_s": 3.0}}, "'gust' needs one of start_s or at_ice_min"),
    ({"failures": [{"kind": "engine_out", "engine": "left"}]},
     "'failures[0]' needs one of start_s or at_ice_min"),
    ({"failures": [{"kind": "engine_out", "engine": "left", "start_s": 1, "at_ice_min": 1}]},
     "are both given"),
    ({"failures": [{"kind": "engine_out", "engine": "left", "trigger": "external",
                    "start_s": 1}]}, "takes no start_s or at_ice_min"),
    ({"failures": [{"kind": "engine_out", "surface": "de_L", "start_s": 1}]},
     "kind 'engine_out' takes engine"),
    ({"failures": [{"kind": "sensor", "sensor": "alpha", "bias_m_s": 3, "start_s": 1}]},
     "does not apply to the alpha sensor; use 'bias_deg'"),
    ({"failures": [{"kind": "sensor", "sensor": "airspeed", "start_s": 1}]},
     "'failures[0].bias_m_s' is missing"),
    ({"failures": [{"kind": "engine_out", "engine": "left", "start_s": 1}] * 2},
     "repeats the failure name"),
])
def test_bad_tables_are_one_line_errors(tables, msg):
    with pytest.raises(ScenarioError) as e:
        parse_scenario(_sc(**tables), name="x")
    assert msg in str(e.value) and "\n" not in str(e.value)


def test_the_shipped_scenarios_load():
    for name in ("turbulence_clean", "turbulence_ice_3min", "elevator_jam_icing",
                 "engine_failure_ice_2min", "piloted_icing"):
        assert load_scenario(name).ext.active


# --------------------------------------------------------------------------- graph
def test_without_tables_the_closed_loop_is_unchanged(citation):
    cl = build_closed_loop(citation, parse_scenario(_sc(ap=["altitude_hold", "speed_hold"])))
    assert cl.piloted is None and cl.outputs is None and cl.extension is None
    assert cl.z_names[13:] == ("int_e_h", "int_e_V")
    pl = build_closed_loop(citation, parse_scenario(_sc(ap=["altitude_hold", "speed_hold"])),
                           piloted=True)
    assert pl.z_names == cl.z_names  # a pilot adds inputs, no states
    z = cl.z0 + 1e-3
    for k in (0.0, 7.0):
        a, b = cl.step(z, k), pl.step(z, k)
        # the 5 pilot increments and the two ice-protection switches (issue 24), all off
        assert pl.extension.control_names[5:] == ("switch:anti_ice", "switch:boot_inflate")
        c = pl.piloted(z, k, np.zeros(7))
        for i in range(2):
            assert np.array_equal(np.asarray(a[i]), np.asarray(b[i]))
            assert np.array_equal(np.asarray(a[i]), np.asarray(c[i]))


# --------------------------------------------------------------------------- wind
def test_trimmed_flight_drifts_with_a_steady_wind_and_flies_the_same_through_the_air(citation):
    """A west wind of 20 m/s: the air track is the no-wind run's, the ground track moves east
    at 20 m/s; airspeed, angles, rates and altitude are unaffected."""
    calm, _ = _run(citation, _sc(60.0))
    windy, _ = _run(citation, _sc(60.0, wind={"speed_m_s": 20.0, "from_deg": 270.0}))
    np.testing.assert_allclose(windy.xs[:, :9], calm.xs[:, :9], rtol=0, atol=1e-12)
    np.testing.assert_allclose(windy.xs[:, 11], calm.xs[:, 11], rtol=0, atol=1e-9)
    np.testing.assert_allclose(windy.xs[:, 9], calm.xs[:, 9], rtol=0, atol=1e-8)
    np.testing.assert_allclose(windy.xs[:, 10] - calm.xs[:, 10], 20.0 * windy.t, atol=1e-8)
    # the heading is north and the wind crosses from the left: the ground track is about
    # atan(20 / 125) = 9.1 deg right of the air track (which is the heading)
    dx, dy = windy.xs[-1, 9:11] - windy.xs[0, 9:11]
    ax, ay = calm.xs[-1, 9:11] - calm.xs[0, 9:11]
    assert abs(math.atan2(ay, ax)) < 1e-9
    assert math.degrees(math.atan2(dy, dx)) == pytest.approx(
        math.degrees(math.atan2(20.0 * 60.0, ax)), abs=1e-9)
    assert math.degrees(math.atan2(dy, dx)) == pytest.approx(9.1, abs=0.1)


# --------------------------------------------------------------------------- engines
def test_a_throttle_step_follows_the_documented_time_constants(citation):
    """+0.2 throttle at 1 s: 63.2 % of the step after tau_up; -0.2 at 20 s with tau_down."""
    d = _sc(40.0, engines={"tau_up_s": 1.6, "tau_down_s": 0.8},
            inputs=[{"target": "thr", "shape": "pulse", "start_s": 1.0, "amplitude": 0.2,
                     "duration_s": 19.0}])
    res, cl = _run(citation, d)
    T = _col(cl, res, "eng_T_L")
    T0 = T[0]
    k_up = int(round((1.0 + 1.6) / 0.02))
    k_dn = int(round((20.0 + 0.8) / 0.02))
    assert (T[k_up] - T0) / 0.2 == pytest.approx(1 - math.exp(-1), abs=2e-6)
    top = T[int(round(20.0 / 0.02))]
    assert (top - T[k_dn]) / (top - T0) == pytest.approx(1 - math.exp(-1), abs=2e-5)
    # the actuators apply the lagged fraction; the thrust follows it
    np.testing.assert_array_equal(res.u[:, 5], T[:-1] if res.u.shape[0] < T.size else T)
    thrust = res.outputs["thrust_N"]
    assert thrust[k_up] > thrust[0] and abs(thrust[1] - thrust[0]) < 1e-6 * thrust[0]


def test_the_default_lag_reaches_95_percent_in_5_s(citation):
    """The documented default, tau = 5 / ln 20 = 1.67 s both ways (14 CFR 33.73(b)'s 5 s to
    95 %): 95 % of a +0.2 step after 5 s, and of the -0.2 step back."""
    d = _sc(30.0, engines={"lag": True},
            inputs=[{"target": "thr", "shape": "pulse", "start_s": 1.0, "amplitude": 0.2,
                     "duration_s": 14.0}])
    res, cl = _run(citation, d)
    T = _col(cl, res, "eng_T_L")
    assert (T[int(round(6.0 / 0.02))] - T[0]) / 0.2 == pytest.approx(0.95, abs=2e-6)
    top = T[int(round(15.0 / 0.02))]
    assert (top - T[int(round(20.0 / 0.02))]) / (top - T[0]) == pytest.approx(0.95, abs=2e-5)


def test_the_lag_does_not_move_the_trim(citation):
    a, _ = _run(citation, _sc(10.0))
    b, _ = _run(citation, _sc(10.0, engines={"lag": True}))
    np.testing.assert_allclose(b.xs, a.xs, rtol=0, atol=1e-10)


# --------------------------------------------------------------------------- failures
def test_engine_failure_settles_on_the_engine_out_trim(citation):
    """The left engine fails at 5 s (clean, 4450 m, 125 m/s); the autopilot holds altitude,
    speed, zero sideslip and the engine-out trim's bank: after 400 s the state and the inputs
    are casice.trimming.api.trim(..., maneuver="engine-out")'s."""
    tr = trim(citation, 4450.0, 125.0, 0.0, "engine-out", failed_engine="left",
              sideslip_deg=0.0)
    d = _sc(400.0, ap=["altitude_hold", "speed_hold", "roll_hold"], ice_counter="frozen",
            engines={"lag": True},
            inputs=[{"target": "phi_ref", "shape": "step", "start_s": 5.0,
                     "amplitude_deg": math.degrees(tr.x[6])}],
            failures=[{"kind": "engine_out", "engine": "left", "start_s": 5.0}])
    res, cl = _run(citation, d)
    assert res.completed
    np.testing.assert_allclose(res.xs[-1, :8], tr.x[:8], rtol=0, atol=2e-6)
    np.testing.assert_allclose(res.u[-1], tr.u, rtol=0, atol=2e-6)
    assert res.u[-1, 5] < 1e-30 and _col(cl, res, "eng_T_L")[-1] < 1e-30  # spooled down


def test_elevator_jam_settles_on_the_trim_with_the_other_half(citation):
    """The left half jams 1 deg below the trim deflection: the right half ends at
    2 de_trim - de_jam (the model's elevator acts through the mean), the state at the trim."""
    tr = trim(citation, 4450.0, 125.0, 0.0)
    jam = math.degrees(tr.u[0]) - 1.0
    d = _sc(200.0, ap=["altitude_hold", "speed_hold", "roll_hold"], ice_counter="frozen",
            failures=[{"kind": "surface_jam", "surface": "de_L", "start_s": 5.0,
                       "deflection_deg": jam}])
    res, _ = _run(citation, d)
    assert res.completed
    np.testing.assert_allclose(res.xs[-1, :8], tr.x[:8], rtol=0, atol=5e-5)
    assert res.u[-1, 0] == pytest.approx(math.radians(jam), abs=1e-15)
    assert res.u[-1, 1] == pytest.approx(2 * tr.u[0] - math.radians(jam), abs=1e-6)


def test_jam_at_the_current_deflection_and_ice_time_trigger(citation):
    d = _sc(30.0, ice_counter="live", initial={**IC, "t_ice_min": 0.0},
            ap=["altitude_hold", "speed_hold"],
            inputs=[{"target": "de", "shape": "doublet", "start_s": 2.0, "amplitude_deg": 1.0,
                     "duration_s": 4.0}],
            failures=[{"kind": "surface_jam", "surface": "dr", "at_ice_min": 0.05},
                      {"kind": "surface_jam", "surface": "de_L", "start_s": 3.0}])
    res, cl = _run(citation, d)
    k = int(round(3.0 / 0.02))
    assert np.all(res.u[k:, 0] == res.u[k, 0]) and res.u[k, 0] != res.u[k - 1, 0]
    assert not np.all(res.u[k:, 1] == res.u[k, 1])
    fired = _col(cl, res, "fail_0_s")[-1]
    assert fired == pytest.approx(0.05 * 60, abs=0.021)  # the counter reaches 0.05 min at 3 s


def test_shipped_failure_scenarios_run(citation):
    for name, stop_t in (("elevator_jam_icing", (280.0, 300.0)),
                         ("engine_failure_ice_2min", (150.0, 240.0))):
        sc = load_scenario(name)
        cl = build_closed_loop(citation, sc)
        res = simulate(citation, sc, closed_loop=cl)
        assert stop_t[0] < res.t[-1] <= stop_t[1], (name, res.stop_reason)
        t_f = _col(cl, res, "fail_0_s")[-1]
        assert t_f == pytest.approx(60.0 * sc.ext.failures[0].at_ice_min, abs=0.03)


# --------------------------------------------------------------------------- sensors
def test_the_autopilot_flies_on_the_sensed_airspeed(citation):
    """An airspeed reading 10 m/s low: the speed hold settles 10 m/s fast."""
    d = _sc(300.0, ap=["altitude_hold", "speed_hold"], ice_counter="frozen",
            failures=[{"kind": "sensor", "sensor": "airspeed", "bias_m_s": -10.0,
                       "start_s": 5.0}])
    res, _ = _run(citation, d)
    assert res.xs[-1, 0] == pytest.approx(135.0, abs=0.05)
    assert res.xs[-1, 11] == pytest.approx(4450.0, abs=0.5)


def test_stuck_alpha_vane_and_the_ice_detector(citation):
    """Clean, the detector stays quiet; iced (counter from 0) it trips; an alpha vane reading
    1.5 deg high makes it trip sooner."""
    base = dict(ap=["altitude_hold", "speed_hold"], ice_detector={})
    clean, cl = _run(citation, _sc(120.0, ice_counter="frozen", **base))
    assert _col(cl, clean, "icedet_s")[-1] == -1.0
    assert abs(_col(cl, clean, "icedet_ratio")[-1] - 1.0) < 0.01
    iced, cl = _run(citation, _sc(180.0, **base))
    t_ice = _col(cl, iced, "icedet_s")[-1]
    assert 0 < t_ice < 180.0
    biased, cl2 = _run(citation, _sc(180.0, failures=[
        {"kind": "sensor", "sensor": "alpha", "bias_deg": 1.5, "start_s": 0.0}], **base))
    assert 0 < _col(cl2, biased, "icedet_s")[-1] < t_ice
    stuck, cl3 = _run(citation, _sc(20.0, ap=["altitude_hold", "speed_hold"], failures=[
        {"kind": "sensor", "sensor": "alpha", "mode": "stuck", "start_s": 2.0}]))
    held = _col(cl3, stuck, "fail_0_held_0")
    assert held[-1] == pytest.approx(stuck.xs[100, 1], abs=1e-12)


# --------------------------------------------------------------------------- ice mass, gust
def test_ice_mass_is_carried_by_more_lift(citation):
    """After 3 min at 10 kg/min the aircraft is 30 kg heavier: the settled lift coefficient
    grows by the mass ratio; the initial trim includes the ice's mass."""
    d = dict(ap=["altitude_hold", "speed_hold"], ice_counter="frozen",
             initial={**IC, "t_ice_min": 3.0})
    a, _ = _run(citation, _sc(150.0, **d))
    b, _ = _run(citation, _sc(150.0, ice_mass={"kg_per_min": 10.0}, **d))
    m0 = citation.aircraft.mass_kg
    ratio = (b.outputs["CL"][-1] * b.outputs["qbar_Pa"][-1]) / (
        a.outputs["CL"][-1] * a.outputs["qbar_Pa"][-1])
    assert ratio == pytest.approx((m0 + 30.0) / m0, rel=2e-4)
    assert abs(b.xs[5, 1] - b.xs[0, 1]) < 1e-4  # trimmed with the mass from the start


def test_a_vertical_gust_changes_the_angle_the_wing_sees(citation):
    res, _ = _run(citation, _sc(6.0, gust={"w_m_s": -5.0, "length_m": 125.0, "start_s": 1.0}))
    k = int(round((1.0 + 1.0) / 0.02))  # the peak: 125 m at 125 m/s after the start
    V, a = res.xs[k, 0], res.xs[k, 1]
    expect = math.atan2(V * math.sin(a) + 5.0, V * math.cos(a))  # an updraft: more alpha
    assert res.outputs["alpha"][k] == pytest.approx(expect, abs=1e-4)
    assert res.outputs["alpha"][0] == res.xs[0, 1]


def test_turbulence_same_seed_same_run(citation):
    d = _sc(10.0, ap=["altitude_hold"], turbulence={"intensity": "moderate", "seed": 9})
    a, _ = _run(citation, d)
    b, _ = _run(citation, d)
    np.testing.assert_array_equal(a.z, b.z)
    c, _ = _run(citation, {**d, "turbulence": {"intensity": "moderate", "seed": 10}})
    assert not np.allclose(a.xs[:, 1], c.xs[:, 1])
    assert np.std(a.outputs["n_z"]) > 0.05
