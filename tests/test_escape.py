"""Optimal icing escape: constraints at every node, re-simulation, naive strategies, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from casice import build_model
from casice.simulation.escape import (
    EscapeError,
    EscapeRequest,
    constraint_violations,
    escape_start,
    smooth_ice_rate,
    solve_escape,
)


@pytest.fixture(scope="module")
def model():
    return build_model("citation2", icing="all")


@pytest.fixture(scope="module")
def start(model):
    return escape_start(model, 2.5)  # the level-flight run at 2.5 min of ice, 4450 m


@pytest.fixture(scope="module")
def min_ice(model, start):
    return solve_escape(model, EscapeRequest(objective="min-ice"), start)


def test_start_is_the_simulated_iced_state(start):
    assert start["xs"][12] == pytest.approx(2.5, abs=1e-9)
    assert start["xs"][11] == pytest.approx(4450.0, abs=1.0)
    assert float(start["t_s"]) == pytest.approx(150.0, abs=0.05)


def test_smooth_counter_equals_the_switched_one_away_from_the_edges(model):
    for h, t in ((3000.0, 1.0), (4900.0, 2.0), (6000.0, 1.0), (100.0, 3.0), (6000.0, 0.0)):
        sw = float(model.icing.ice_rate(h, t, 200.0, 5000.0, 1.0))
        sm = float(smooth_ice_rate(h, t, 200.0, 5000.0, 1.0))
        assert sm == pytest.approx(sw, abs=1e-6 / 60.0)


def test_min_ice_escape_meets_every_constraint_at_every_node(model, min_ice):
    viol = constraint_violations(model, min_ice)
    tol = {"V_low_m_s": 1e-6, "V_high_m_s": 1e-6, "h_floor_m": 1e-3, "terminal_m": 1e-3}
    for k, v in viol.items():
        assert v <= tol.get(k, 1e-7), (k, v)
    o = min_ice.optimal
    assert o.t_s.size == 301 and o.t_s[-1] == pytest.approx(300.0)
    assert min_ice.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def test_min_ice_escape_resimulates_to_integrator_accuracy(min_ice):
    e = min_ice.resim_error
    # the collocation's own error (third-degree Radau over 1 s) on the push-over transients
    assert e["V_m_s"] < 0.02 and e["alpha_deg"] < 0.1 and e["h_m"] < 0.5
    # the smoothed counter (5 m band edges) against the switched one: well below a second
    assert e["t_ice_min"] < 0.005 and e["t_ice_min_smooth"] < 1e-4
    assert e["lateral_max_rad"] < 1e-12  # symmetric flight stays symmetric in the 13-state plant
    r = min_ice.resim
    assert r.exit_t_s == pytest.approx(min_ice.optimal.exit_t_s, abs=1.0)


def test_min_ice_escape_beats_the_naive_strategies(min_ice):
    o = min_ice.optimal
    climb, descent = min_ice.naive
    assert o.exit_t_s is not None
    assert climb.exit_t_s is None  # a full-throttle climb at 2.5 min cannot leave the band
    assert descent.exit_t_s is not None and o.t_ice_exit_min < descent.t_ice_exit_min
    assert o.t_ice_min[-1] < min(climb.t_ice_min[-1], descent.t_ice_min[-1])
    assert o.stall_margin_min_deg >= 2.0 - 1e-6


def test_climb_out_is_impossible_from_this_start_and_says_so(model, start):
    with pytest.raises(EscapeError) as exc:
        solve_escape(model, EscapeRequest(objective="climb"), start, naive=False)
    msg = str(exc.value)
    assert "cannot leave the band upwards" in msg and "highest altitude" in msg
    assert "\n" not in msg


def test_climb_from_near_the_band_top(model):
    st = escape_start(model, 1.0, "exit_icing_climb")  # 4800 m, 1 min of ice
    res = solve_escape(model, EscapeRequest(objective="climb", horizon_s=120.0), st,
                       naive=False)
    viol = constraint_violations(model, res)
    assert viol["terminal_m"] <= 1e-3 and viol["stall_margin_rad"] <= 1e-7
    assert res.duration_s < 120.0 and res.optimal.h_m[-1] >= 5020.0 - 1e-3
    assert res.resim_error["h_m"] < 0.5


@pytest.mark.parametrize("change, needle", [
    ({"objective": "sideways"}, "unknown objective"),
    ({"stall_margin_deg": 12.0}, "already below the required stall_margin_deg"),
    ({"n_min_g": 2.0, "n_max_g": 1.0}, "leave nothing between them"),
    ({"horizon_s": 0.5}, "at least two nodes"),
    ({"horizon_s": 100.5}, "whole number"),
    ({"objective": "descend", "horizon_s": 60.0}, "cannot leave the band downwards"),
    ({"V_max_m_s": 100.0}, "outside the speed bounds"),
])
def test_bad_requests_are_one_line_errors(model, start, change, needle):
    with pytest.raises(EscapeError) as exc:
        solve_escape(model, EscapeRequest(**change), start, naive=False)
    assert needle in str(exc.value) and "\n" not in str(exc.value)


def test_start_outside_the_band_is_refused(model, start):
    above = {k: np.array(v, float) for k, v in start.items()}
    above["xs"][11] = 5600.0
    with pytest.raises(EscapeError, match="outside the icing band 200-5000 m"):
        solve_escape(model, EscapeRequest(), above, naive=False)


def test_ipopt_failure_is_translated(model, start):
    # an iteration limit too small for the full solve: IPOPT's status in plain words
    with pytest.raises(EscapeError) as exc:
        solve_escape(model, EscapeRequest(objective="descend", max_iter=3), start, naive=False)
    msg = str(exc.value)
    assert "no solution within the iteration limit" in msg and "IPOPT:" in msg
    assert "\n" not in msg


def test_cli_escape_error_is_one_line(capsys):
    from casice.cli import main

    assert main(["escape", "--objective", "climb", "--no-plots", "--out", "/nonexistent"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "cannot leave the band upwards" in err[-1]  # progress + error
    assert math.isfinite(1.0)


# --------------------------------------------------------------------------- with a weather
@pytest.fixture(scope="module")
def freezing():
    """The descent in the shipped weather with its freezing level at 2000 m (issue 24)."""
    m = build_model("citation2", icing="all", weather="freezing_level_2000m")
    st = escape_start(m, 2.5)  # the level-flight run in that weather, 4450 m
    return m, st, solve_escape(m, EscapeRequest(objective="descend"), st)


def test_escape_with_the_weather_stops_below_the_freezing_level_not_at_the_floor(freezing):
    from casice.simulation.escape import icing_layer

    m, st, res = freezing
    fl = m.weather.freezing_level_m()
    assert abs(fl - 2000.0) < 1.0  # ISA - 2 K: 0 C at 2000 m (geopotential: 2000.6 m)
    lo, hi = icing_layer(m, st)
    # the exits: the ice goes away below the freezing level (the 1 cm bisection), stops
    # growing at the cloud top
    assert abs(lo - fl) < 0.05 and abs(hi - 5000.0) < 0.05
    o = res.optimal
    h_end = o.h_m[-1]
    # ends within the melting layer, 20 m (exit_margin_m) under the freezing level ...
    assert fl - 20.0 - 1e-3 <= h_end < fl
    rate = float(m.ice_rate(h_end, o.V_m_s[-1], o.t_ice_min[-1], st["p"]))
    assert rate < 0.0  # ... where the ice melts
    # ... and does not dive: the thesis band's descent goes to 180 m, this one stays 1800 m up
    assert o.h_m.min() >= h_end - 1e-3 and h_end > res.request.h_floor_m + 1800.0
    viol = constraint_violations(m, res)
    assert viol["terminal_m"] <= 1e-3 and viol["stall_margin_rad"] <= 1e-7


def test_escape_with_the_weather_resimulates_within_the_collocation_error(freezing):
    # the RK4 plant (0.02 s, switched counter and cloud edges) against the collocation: the
    # same bounds as the thesis band's escape (integrator and smoothing errors)
    e = freezing[2].resim_error
    assert e["V_m_s"] < 0.02 and e["alpha_deg"] < 0.1 and e["h_m"] < 0.5
    assert e["t_ice_min"] < 0.005 and e["lateral_max_rad"] < 1e-12


def test_anti_ice_strategy_pays_the_bleed_as_an_independent_trim_says(freezing):
    from casice.simulation.escape import anti_ice_model
    from casice.trimming.api import trim

    m, st, res = freezing
    ai = res.naive[-1]
    assert ai.name.startswith("anti-ice on, level")
    # no growth with anti-ice on (in the cloud below 0 C nothing melts either), level flight
    assert abs(ai.t_ice_min[-1] - st["xs"][12]) < 1e-12
    assert abs(ai.h_m[-1] - ai.h_m[0]) < 2.0
    # the throttle it flies is the bled aircraft's level trim at the start (IPOPT, thrust
    # x (1 - b)): the name rounds it to 3 decimals, and the start's autothrottle lags the
    # trim by about 1e-4
    need = float(ai.name.split("throttle ")[1].rstrip(")"))
    tr = trim(anti_ice_model(m), altitude_m=float(st["xs"][11]), speed_m_s=float(st["xs"][0]),
              t_ice_min=float(st["xs"][12]))
    assert abs(float(tr.u[5]) - need) < 1e-3


def test_cli_escape_bad_weather_is_one_line(capsys):
    from casice.cli import main

    assert main(["escape", "--weather", "no_such_weather", "--no-plots"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].count("--weather") == 1 and "no_such_weather" in err[0]
