"""The live loop in a weather (issue 24): the scenario's weather drives the counter in the
generated C, and the ``--commands`` anti-ice and boot switches act on it."""

from __future__ import annotations

import queue
import shutil

import numpy as np
import pytest

from casice.codegen.realtime import run_piloted_realtime
from casice.simulation.scenarios import parse_scenario
from casice.simulation.simulate import model_for_scenario, simulate

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                                reason="needs a C compiler")

_SC = {
    "title": "live loop in the freezing-level weather",
    "duration_s": 10.0,
    "linearize_every_s": 0.0,
    "initial": {"altitude_m": 4450.0, "speed_m_s": 125.0, "t_ice_min": 1.0},
    "autopilot": {"altitude_hold": True, "speed_hold": True},
    "weather": {"file": "freezing_level_2000m"},
}


@pytest.fixture(scope="module")
def sc():
    return parse_scenario(_SC, "realtime_ice")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("rt_ice_cache")


def _fly(sc, cache, *cmds: str):
    q: queue.SimpleQueue = queue.SimpleQueue()
    for c in cmds:
        q.put(c)
    return run_piloted_realtime(sc, paced=False, commands=q, cache_dir=cache)


def test_the_scenario_weather_drives_the_counter_in_c(sc, cache):
    m = model_for_scenario(sc)
    assert m.weather.name == "freezing_level_2000m"
    rep = _fly(sc, cache)
    z = rep.z_log
    # the counter's rate along the held level flight is the weather's accretion at the
    # flown altitude and speed (casice.model.accretion through Model.ice_rate), not the thesis
    # band's 1 min per minute
    rate = np.array([60.0 * float(m.ice_rate(r[11], r[0], r[12], m.default_params))
                     for r in z[:-1]])
    grown = z[-1, 12] - z[0, 12]
    assert grown == pytest.approx(np.sum(rate) * 0.02 / 60.0, rel=1e-3)  # RK4 vs Euler sum
    assert abs(rate.mean() - 1.0) > 0.05


def test_anti_ice_command_stops_the_growth_and_replays_offline(sc, cache):
    rep = _fly(sc, cache, "anti-ice on")
    assert any("anti-ice on" in e for e in rep.events)
    z = rep.z_log
    # in the cloud below 0 C with anti-ice on nothing grows and nothing melts
    assert np.all(z[:, 12] == 1.0)
    i = rep.control_names.index("switch:anti_ice")
    assert np.all(rep.c_log[:, i] == 1.0)
    # the same inputs through the Python closed loop (the switch is an input of both)
    res = simulate(model_for_scenario(sc), sc, pilot=rep.c_log)
    assert np.max(np.abs(res.xs[-1] - z[-1, :13])) < 1e-9


def test_anti_ice_bleed_is_the_throttle_times_one_minus_b(cache):
    # above the cloud (no growth to stop) the switch is exactly a throttle cut of b thr:
    # thrust is linear in the throttle; the run against the same pilot inputs with the
    # throttles reduced by b times the trimmed throttle, anti-ice off, in Python (no autopilot:
    # the throttle stays at its trim)
    d = {**_SC, "initial": {"altitude_m": 6000.0, "speed_m_s": 125.0, "t_ice_min": 1.0},
         "autopilot": {}, "weather": {"file": "severe_reference"}}
    sc2 = parse_scenario(d, "realtime_ice_clear")
    rep = _fly(sc2, cache, "anti-ice on")
    m = model_for_scenario(sc2)
    b = m.aircraft.anti_ice_bleed
    from casice.simulation.simulate import build_closed_loop

    cl = build_closed_loop(m, sc2, piloted=True)
    c = np.zeros_like(rep.c_log)
    c[:, 3:5] = -b * cl.u_trim[5:7]
    res = simulate(m, sc2, pilot=c, closed_loop=cl)
    assert np.max(np.abs(res.xs[-1, :12] - rep.z_log[-1, :12])) < 1e-9
    assert rep.z_log[-1, 0] < rep.z_log[0, 0] - 0.05  # it does slow down: 3 % less thrust


def test_boots_command_sheds_to_the_residual(sc, cache):
    plain = _fly(sc, cache)
    rep = _fly(sc, cache, "boots", "sideways")
    assert any("boots inflated" in e for e in rep.events)
    assert any("unknown command 'sideways'" in e and "anti-ice on" in e for e in rep.events)
    # one inflation in the first frame: the counter after it is 0.2 (the default residual) of
    # what it would have been, then grows again
    assert rep.z_log[1, 12] == pytest.approx(0.2 * plain.z_log[1, 12], rel=1e-12)
    assert np.all(np.diff(rep.z_log[1:, 12]) > 0)
    i = rep.control_names.index("switch:boot_inflate")
    assert rep.c_log[0, i] == 1.0 and np.all(rep.c_log[1:, i] == 0.0)
