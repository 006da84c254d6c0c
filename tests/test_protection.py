"""Iced-stall protection: the alpha limiter in the closed loop, iced against clean reference."""

from __future__ import annotations

import dataclasses
import math
import shutil

import numpy as np
import pytest

from casice.simulation.scenarios import ScenarioError, load_scenario, parse_scenario
from casice.simulation.simulate import build_closed_loop, model_for_scenario, simulate


@pytest.fixture(scope="module")
def model():
    return model_for_scenario(load_scenario("level_flight_icing"))


def _run(model, name, **kw):
    return simulate(model, load_scenario(name), linearize_every_s=0.0, margins_every_s=None,
                    **kw)


def _excess_deg(res):
    """alpha minus (iced stall angle - margin) [deg] at every sample."""
    m = res.scenario.protection.margin_deg
    return np.degrees(res.xs[:, 1] - res.outputs["alpha_stall"]) + m


@pytest.mark.parametrize("name", ["level_flight_icing_protected", "turn_icing_protected"])
def test_iced_limiter_keeps_alpha_below_the_iced_stall_angle_minus_margin(model, name):
    res = _run(model, name)
    assert res.completed, res.stop_reason
    assert res.xs[-1, 12] > 5.0  # the ice reached its full effect
    assert np.max(_excess_deg(res)) < 0.0
    # the limiter acted: alpha was brought close to its limit
    assert np.max(_excess_deg(res)) > -0.5
    # the price: altitude (the speed hold cannot help: the throttle is at its limit)
    assert res.summary["altitude_lost_m"] > 500.0


def test_clean_limiter_does_not_prevent_the_stall(model):
    res = _run(model, "level_flight_icing_clean_limiter")
    assert res.stop_reason.startswith("stall"), res.stop_reason
    assert np.max(_excess_deg(res)) > 2.0  # beyond the iced stall angle itself
    unprotected = _run(model, "level_flight_icing")
    assert unprotected.stop_reason.startswith("stall")
    # the clean limit (11.95 deg) lies above the iced stall angle when the stall comes: the
    # clean-limited run stalls within seconds of the unprotected one
    assert abs(res.t[-1] - unprotected.t[-1]) < 10.0


def test_clean_limiter_in_the_turn_flies_beyond_the_iced_stall_angle(model):
    res = _run(model, "turn_icing_clean_limiter")
    a_st = np.degrees(res.outputs["alpha_stall"])
    assert np.max(np.degrees(res.xs[:, 1]) - a_st) > 0.0  # stalled (the stop may come later)


def test_limiter_off_is_the_old_closed_loop(model):
    sc = load_scenario("level_flight_icing")
    cl = build_closed_loop(model, sc)
    assert "int_e_alpha" not in cl.z_names
    on = build_closed_loop(model, load_scenario("level_flight_icing_protected"))
    assert on.z_names[-1] == "int_e_alpha" and len(on.z_names) == len(cl.z_names) + 1


@pytest.mark.parametrize("table, needle", [
    ({"alpha_limiter": "stall"}, "alpha_limiter"),
    ({"alpha_limiter": "iced", "margin_deg": -1.0}, "margin_deg"),
    ({"alpha_limiter": "iced", "margin": 2.0}, "margin"),
    ({"alpha_limiter": "iced", "gains": {"k_alfa": 1.0}}, "k_alfa"),
])
def test_bad_protection_tables_name_the_key(table, needle):
    data = {"duration_s": 10.0, "protection": table}
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(data, name="bad")
    msg = str(exc.value)
    assert needle in msg and "\n" not in msg


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                    reason="needs a C compiler")
def test_protected_closed_loop_in_c_equals_python(model, tmp_path_factory):
    from casice import codegen as cg

    sc = load_scenario("level_flight_icing_protected")
    # start at 3 min of ice so that the limiter captures within a short run
    sc = dataclasses.replace(sc, duration_s=150.0, linearize_every_s=0.0,
                             initial=dataclasses.replace(sc.initial, t_ice_min=3.0))
    cl = build_closed_loop(model, sc)
    res = cg.build_cached(model, extra=[cl.step], dt=cl.dt,
                          cache_dir=tmp_path_factory.mktemp("prot_cache"))
    Z, U = cg.CompiledModel(res).closed_loop_run(cl.z0, cl.n_steps)
    py = simulate(model, sc, closed_loop=cl, margins_every_s=None)
    assert py.completed and Z.shape == py.z.shape
    i_lim = cl.z_names.index("int_e_alpha")
    assert np.any(py.z[:, i_lim] != 0.0)  # the limiter acted in this run
    err = np.abs(Z - py.z) / np.maximum(np.abs(py.z), 1.0)
    print("protected closed loop, C vs Python max error:", float(err.max()))
    assert err.max() <= 1e-12
    np.testing.assert_allclose(U[:-1], py.u[:-2], rtol=1e-12, atol=1e-14)
    assert math.isfinite(float(Z[-1, 0]))
