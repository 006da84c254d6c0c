"""The ice counter: grows at 1 min/min in the band, melts outside, never below 0 (spec 1)."""

from __future__ import annotations

import numpy as np
import pytest

from casice.simulation.simulate import augmented_dynamics, plant_step
from casice.trimming.api import trim


@pytest.fixture(scope="module")
def trimmed(citation):
    return trim(citation, 4450.0, 125.0, 0.0)


def _rate(F, tr, h, t_ice, p):
    xs = np.r_[tr.x, t_ice]
    xs[11] = h
    return float(np.asarray(F(xs, tr.u, p))[12, 0]) * 60.0  # min per min


def test_rate_inside_and_outside_band(citation, trimmed):
    F = augmented_dynamics(citation)
    p = citation.p()
    assert _rate(F, trimmed, 4450.0, 1.0, p) == pytest.approx(1.0)
    assert _rate(F, trimmed, 200.0, 1.0, p) == pytest.approx(1.0)  # band edges included
    assert _rate(F, trimmed, 5000.0, 1.0, p) == pytest.approx(1.0)
    assert _rate(F, trimmed, 150.0, 1.0, p) == pytest.approx(-1.0)
    assert _rate(F, trimmed, 5100.0, 1.0, p) == pytest.approx(-1.0)
    assert _rate(F, trimmed, 5100.0, 0.0, p) == 0.0  # nothing left to melt


def test_band_and_melt_rate_from_parameters(citation, trimmed):
    F = augmented_dynamics(citation)
    p = citation.p(h_ice_min_m=1000.0, h_ice_max_m=3000.0, melt_rate=0.25)
    assert _rate(F, trimmed, 2000.0, 2.0, p) == pytest.approx(1.0)
    assert _rate(F, trimmed, 4450.0, 2.0, p) == pytest.approx(-0.25)  # default band would grow
    assert _rate(F, trimmed, 500.0, 2.0, p) == pytest.approx(-0.25)


def test_counter_over_steps_grows_melts_and_stops_at_zero(citation, trimmed):
    dt = 0.02
    step = plant_step(citation, dt)
    run = step.mapaccum("run", 3000)  # 60 s
    xs0 = np.r_[trimmed.x, 0.0]
    X = np.asarray(run(xs0, trimmed.u, citation.p()))
    assert X[12, -1] == pytest.approx(1.0, abs=1e-9)  # 60 s in the band: 1 min
    # same state above the band with 0.5 min of ice and melt rate 1: gone after 30 s, then 0
    xs1 = xs0.copy()
    xs1[12] = 0.5
    p = citation.p(h_ice_max_m=4000.0)
    X = np.asarray(run(xs1, trimmed.u, p))
    t = (np.arange(3000) + 1) * dt
    assert X[12, int(round(15.0 / dt)) - 1] == pytest.approx(0.25, abs=1e-9)
    assert np.all(X[12] >= 0.0)
    assert np.all(X[12, t >= 30.0 + dt] == 0.0)
