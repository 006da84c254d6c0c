"""Trim envelope: speed limits consistent with point trims; the trim study writes its outputs."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from casice.analysis.trim_study import run_trim_study
from casice.trimming.api import TrimError, Trimmer
from casice.trimming.envelope import required_throttle, speed_envelope


@pytest.fixture(scope="module")
def trimmer(citation):
    return Trimmer(citation)


def test_envelope_limits_agree_with_point_trims(trimmer):
    env = speed_envelope(trimmer, 4450.0, [0.0, 2.0], v_grid=np.arange(50.0, 260.01, 10.0))
    for pt in env:
        assert pt.v_min_m_s < 125.0 < pt.v_max_m_s
        # just inside the envelope a level trim exists; just outside the top, throttle binds
        trimmer.solve(4450.0, pt.v_max_m_s - 1.0, pt.t_ice_min)
        with pytest.raises(TrimError) as exc:
            trimmer.solve(4450.0, pt.v_max_m_s + 1.0, pt.t_ice_min)
        assert exc.value.binding == "throttle"
        assert pt.v_min_limit == "stall"
        r = trimmer.solve(4450.0, pt.v_min_m_s + 0.5, pt.t_ice_min)
        assert r.alpha_deg < pt.alpha_stall_deg
    assert env[1].v_max_m_s < env[0].v_max_m_s and env[1].v_min_m_s > env[0].v_min_m_s


def test_required_throttle_matches_trim(trimmer):
    need = required_throttle(trimmer, 4450.0, [125.0, 200.0], 1.0)
    r = trimmer.solve(4450.0, 125.0, 1.0)
    assert need[0] == pytest.approx(r.throttle[0], rel=1e-9)
    assert need[1] > 1.0  # 200 m/s with 1 min of ice needs more than full throttle


def test_trim_study_writes_figures_and_tables(citation, tmp_path):
    s = run_trim_study(citation, tmp_path, quick=True, other_altitudes_m=(1500.0,),
                       log=lambda _m: None)
    for f in s["files"].values():
        assert (tmp_path / f).stat().st_size > 0
    assert s["binding"] == "throttle" and 3.0 < s["t_trim_lost_min"] < 3.5
    with open(tmp_path / "trim_vs_ice.csv") as f:
        rows = list(csv.DictReader(f))
    thr = [float(r["throttle"]) for r in rows if r["feasible"] == "True"]
    assert np.all(np.diff(thr) > 0)
    assert not math.isnan(float(rows[0]["alpha_deg"]))
