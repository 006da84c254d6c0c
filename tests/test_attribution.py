"""Attribution of the icing change of the modes to the channels (casice.analysis.attribution)."""

from __future__ import annotations

import contextlib
import io
import json
import math

import numpy as np
import pytest

import casice
from casice.analysis.attribution import (
    CHANNELS,
    EIGENVALUE_QUANTITIES,
    MODES,
    QUANTITIES,
    Attributor,
    attribute,
)
from casice.cli import main
from casice.linear.modal import modal_point
from casice.trimming.api import trim

_OSC = ("short_period", "phugoid", "dutch_roll")
_LON_KEYS = [q.key for q in QUANTITIES if q.mode in ("short_period", "phugoid")]


def _lam(v, mode: str) -> complex:
    return complex(v.values[f"{mode}.real_1_s"],
                   v.values[f"{mode}.imag_rad_s"] if mode in _OSC else 0.0)


@pytest.fixture(scope="module")
def attributor(citation):
    return Attributor(citation)


@pytest.fixture(scope="module")
def results(attributor):
    return {t: attributor.attribute(t) for t in (1.0, 3.0, 5.0)}


def test_aero_blend_is_aero_when_iced_and_nominal_when_clean(citation):
    nominal = casice.build_model("citation2", icing="nominal")
    x, u = citation.x(alpha=0.07, q=0.01, theta=0.05), citation.u(de=-0.01, thr=0.6)
    p = citation.p(t_ice_min=3.0)
    n = len(citation.factor_names)
    iced = [float(v) for v in citation.aero(x, u, p, 0.02, 0.003)]
    clean = [float(v) for v in nominal.aero(x, u, nominal.p(), 0.02, 0.003)]
    assert [float(v) for v in citation.aero_blend(x, u, p, np.ones(n), 0.02, 0.003)] == iced
    assert [float(v) for v in citation.aero_blend(x, u, p, np.zeros(n), 0.02, 0.003)] == clean


@pytest.mark.parametrize("t_ice, at", [(3.0, "midpoint"), (5.0, "clean")])
def test_eigenvalue_sensitivities_match_central_differences_of_the_retrimmed_modes(
        attributor, results, t_ice, at):
    """The exact dlambda/ds_i (trim shift included) against central differences of the
    eigenvalues of re-trimmed, re-linearized variants, s_i +/- 1e-3.

    The 1e-5 relative tolerance is four orders above what the check reaches (about 1e-8: the
    O(h^2) truncation and trim rounding) and orders below the errors it protects against: a
    missing or wrong trim-shift term (the frozen-trim derivative is off by O(1), asserted
    below), left eigenvectors without the w^H v normalisation, a mis-matched eigenvalue.
    """
    r = results[t_ice]
    sens = r.sensitivities[at]
    s0, h = sens.point.s, 1e-3
    worst = worst_frozen = 0.0
    for i, name in enumerate(r.factor_names):
        plus, minus = (attributor.variant("fd", t_ice, s0 + sg * h * np.eye(len(s0))[i],
                                          r.gamma_rad)[0] for sg in (1, -1))
        for mode in MODES:
            fd = (_lam(plus, mode) - _lam(minus, mode)) / (2 * h)
            # floor: a derivative below 1e-8 1/s per unit s moves no eigenvalue visibly (the
            # spiral root passes near 0 on the 5-minute descent)
            scale = max(abs(fd), 1e-6 * abs(_lam(sens.point, mode)), 1e-8)
            err = abs(sens.eigenvalues[mode][i] - fd) / scale
            assert err < 1e-5, (name, mode, sens.eigenvalues[mode][i], fd)
            worst = max(worst, err)
            worst_frozen = max(worst_frozen,
                               abs(sens.eigenvalues_frozen_trim[mode][i] - fd) / scale)
    assert worst < 1e-5
    assert worst_frozen > 1e-2  # the trim shift matters: without it the check would fail


@pytest.mark.parametrize("t_ice", [1.0, 3.0, 5.0])
def test_first_order_sum_reproduces_the_actual_change_of_every_eigenvalue(results, t_ice):
    """Midpoint sensitivities summed over the channels vs the actual clean-to-iced change, real
    and imaginary parts separately, within 10 %. Floor: a change below 1e-4 |lambda_clean|
    would count as negligible (compared with that floor) -- none is at these times, which is
    asserted, so the 10 % applies to every part."""
    r = results[t_ice]
    for key in EIGENVALUE_QUANTITIES:
        mode = key.split(".")[0]
        act = r.actual(key)
        floor = 1e-4 * abs(_lam(r.clean, mode))
        assert abs(act) > floor, key
        fo = sum(r.first_order(key, "midpoint").values())
        assert abs(fo - act) <= 0.10 * max(abs(act), floor), (key, fo, act)
    assert max(r.eigenvalue_agreement("midpoint").values()) < 0.10


def test_iced_and_clean_variants_are_the_library_trim_and_modes(citation, results):
    """The all-on and all-off variants at 1 min are the regular pipeline's (casice.trim +
    modal_point) of the iced model and of the nominal model, so the attributed total is the
    change the modal study reports."""
    r = results[1.0]
    nominal = casice.build_model("citation2", icing="nominal")
    for var, model, t in ((r.iced, citation, 1.0), (r.clean, nominal, 0.0)):
        mp = modal_point(model, trim(model, t_ice_min=t))
        assert var.throttle == pytest.approx(mp.trim.throttle[0], abs=1e-9)
        assert var.values["short_period.cap"] == pytest.approx(mp.cap, rel=1e-9)
        for mode in MODES:
            assert _lam(var, mode) == pytest.approx(mp.modes[mode].eigenvalues[0], abs=1e-9)


@pytest.mark.parametrize("channel", ["lift", "drag", "moment", "lateral"])
def test_one_channel_variant_is_the_single_channel_preset(results, channel):
    """Blending one channel on is the model built with only that channel iced."""
    r = results[1.0]
    model = casice.build_model("citation2", icing=channel, control_icing=False)
    mp = modal_point(model, trim(model, t_ice_min=1.0))
    for mode in MODES:
        assert _lam(r.single[channel], mode) == pytest.approx(mp.modes[mode].eigenvalues[0],
                                                              abs=1e-9)


@pytest.mark.parametrize("t_ice", [1.0, 5.0])
def test_one_at_a_time_changes_plus_interaction_are_the_all_on_change(results, t_ice):
    r = results[t_ice]
    for q in QUANTITIES:
        act = r.actual(q.key)
        if not math.isfinite(act):
            continue
        total = sum(r.one_at_a_time(q.key).values()) + r.interaction(q.key)
        assert total == pytest.approx(act, rel=1e-12, abs=1e-15), q.key
        # and the first-order split adds up to its own total
        assert sum(r.first_order(q.key).values()) == pytest.approx(
            r.first_order_total(q.key), rel=1e-12, abs=1e-15)


def test_channels_without_an_effect_contribute_nothing(results):
    """By symmetry of the wings-level trim, the lateral factors enter neither the longitudinal
    block nor the trim: they move no longitudinal mode, to first order or finitely. The aileron
    and rudder power factors multiply deflections that are zero at that trim: they move no
    eigenvalue at all."""
    r = results[3.0]
    for key in _LON_KEYS:
        for at in r.sensitivities:
            assert abs(r.first_order(key, at)["lateral"]) < 1e-12, (key, at)
        assert abs(r.one_at_a_time(key)["lateral"]) < 1e-12, key
    i_da, i_dr = r.factor_names.index("Clda"), r.factor_names.index("Cndr")
    for sens in r.sensitivities.values():
        for mode in MODES:
            assert abs(sens.eigenvalues[mode][i_da]) < 1e-13
            assert abs(sens.eigenvalues[mode][i_dr]) < 1e-13
    # ... while the lateral channel is what moves the Dutch roll
    fo = r.first_order("dutch_roll.zeta")
    assert abs(fo["lateral"]) > 5 * max(abs(v) for c, v in fo.items() if c != "lateral")


def test_flight_condition_is_level_or_the_iced_full_throttle_descent(citation, results):
    assert results[1.0].flight_condition == "level" and results[1.0].gamma_rad == 0.0
    r5 = results[5.0]
    assert r5.flight_condition == "full-throttle descent" and r5.gamma_rad < 0
    assert r5.iced.throttle == pytest.approx(1.0, abs=1e-12)
    tr = trim(citation, t_ice_min=5.0, gamma_deg=math.degrees(r5.gamma_rad))
    assert tr.throttle[0] == pytest.approx(1.0, abs=1e-6)
    assert tr.alpha_deg == pytest.approx(math.degrees(r5.iced.alpha_rad), abs=1e-6)
    # every variant flies the same path, the clean one needs (relaxed) less than idle here
    assert r5.clean.throttle < r5.iced.throttle
    assert any("relaxed" in w for w in r5.warnings)


def test_tables_and_errors(results, attributor):
    r = results[3.0]
    csv = r.to_csv().splitlines()
    assert len(csv) == 1 + len(QUANTITIES)
    assert all(f"one_at_a_time.{c}" in csv[0] for c in CHANNELS)
    md = r.to_markdown()
    assert "dutch_roll.zeta" in md and "interaction" in md and "gamma = +0.000 deg" in md
    assert len(r.to_csv("factors").splitlines()) == 1 + len(QUANTITIES) * 13 * 2
    with pytest.raises(ValueError, match="t_ice_min = 12"):
        attributor.attribute(12.0)
    with pytest.raises(ValueError, match="'somewhere'"):
        attributor.attribute(1.0, evaluate_at=("somewhere",))


def test_cli_attribution_prints_tables_json_and_writes_files(tmp_path):
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["modes", "--attribution", "--ice-time", "1",
                   "--attribution-out", str(tmp_path)])
    assert rc == 0
    out = buf.getvalue()
    assert "t_ice = 1 min" in out and "| dutch_roll.zeta |" in out
    for name in ("attribution.csv", "attribution_factors.csv", "attribution.md",
                 "attribution.png"):
        assert (tmp_path / name).stat().st_size > 0
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["modes", "--attribution", "--ice-time", "1", "--json"])
    assert rc == 0
    d = json.loads(buf.getvalue())
    (res,) = d["results"]
    assert res["flight_condition"] == "level"
    q = res["quantities"]["phugoid.zeta"]
    assert q["one_at_a_time"]["drag"] > 0 and set(q["first_order"]) == {"midpoint", "clean"}


def test_study_defaults_to_1_3_5_min(citation):
    st = attribute(citation)
    assert [r.t_ice_min for r in st.results] == [1.0, 3.0, 5.0]
    assert len(st.to_csv().splitlines()) == 1 + 3 * len(QUANTITIES)
