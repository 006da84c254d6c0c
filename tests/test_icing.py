"""Icing factors against the specification (docs/model.md; icing-model spec sections 1-4)."""

from __future__ import annotations

import numpy as np
import pytest

from casice.model.icing import (
    CHANNEL_OF,
    PRESETS,
    IcingDataError,
    IcingModel,
    load_icing_params,
    resolve_channels,
)

# Spec 2.1: change at 5 min (thesis 5.1 wording) -- copied here, not read from the data file.
SPEC_LINEAR_AT_5 = {"Cma": -0.099, "CYb": -0.20, "Clb": +0.10, "Clp": -0.10, "Cnb": -0.20,
                    "Cnr": -0.061, "Cmde": -0.10, "Clda": -0.10, "Cndr": -0.10}
# Spec 2.2 / 2.3 tables, copied from the specification.
LIFT_ALPHA = [-5, 0, 2, 4, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 20, 25, 30]
LIFT_T = [0.0, 1.0, 2.5, 5.0]
LIFT = [
    [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.999, 0.993, 0.960, 0.850, 0.713, 0.635,
     0.592, 0.533, 0.431, 0.361],
    [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.999, 0.991, 0.956, 0.860, 0.738, 0.655, 0.605,
     0.570, 0.514, 0.415, 0.348],
    [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.996, 0.977, 0.921, 0.822, 0.723, 0.651, 0.602,
     0.565, 0.534, 0.482, 0.389, 0.327],
    [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.992, 0.960, 0.890, 0.795, 0.708, 0.642, 0.592, 0.554,
     0.521, 0.493, 0.446, 0.360, 0.302],
]
MOM_ALPHA = [0, 6, 7, 8, 9, 10, 12, 16, 30]
MOM = [
    [1.000, 1.000, 1.000, 1.000, 1.000, 1.000, 0.950, 0.850, 0.75],
    [1.000, 1.000, 1.000, 1.000, 0.95, 0.95, 0.75, 0.75, 0.75],
    [1.000, 1.000, 0.95, 0.95, 0.85, 0.75, 0.75, 0.75, 0.75],
    [1.000, 0.95, 0.95, 0.85, 0.75, 0.75, 0.75, 0.75, 0.75],
]


def _factors(model: IcingModel, alpha_deg: float, t: float) -> dict[str, float]:
    f = model.factors(np.radians(alpha_deg), t)
    return {k: float(v) for k, v in f.items()}


@pytest.fixture(scope="module")
def full():
    return IcingModel(load_icing_params("cunningham2012"), resolve_channels("all", True))


@pytest.mark.parametrize("preset", list(PRESETS))
@pytest.mark.parametrize("alpha_deg", [-3.0, 0.0, 3.2, 8.0, 12.0, 20.0])
def test_all_factors_exactly_one_at_t0(preset, alpha_deg):
    m = IcingModel(load_icing_params("cunningham2012"), resolve_channels(preset, True))
    f = _factors(m, alpha_deg, 0.0)
    for k, v in f.items():
        if k in ("F_L", "F_m"):  # the stall tables: at t = 0 they are the clean row
            continue
        assert v == 1.0, (k, v)


def test_linear_factors_at_5_min(full):
    f = _factors(full, 4.0, 5.0)
    for k, c in SPEC_LINEAR_AT_5.items():
        assert f[k] == pytest.approx(1.0 + c, abs=1e-14), k
    assert f["CLa"] == pytest.approx(0.90, abs=1e-14)  # kL = 1 - 0.02 t


def _s_spec(alpha_deg: float) -> float:
    """Spec 2.4 (revised): s = a^2 on 0-8 deg, its tangent 64 + 16 (a - 8) above, 0 below 0."""
    if alpha_deg <= 0.0:
        return 0.0
    if alpha_deg <= 8.0:
        return alpha_deg**2
    return 64.0 + 16.0 * (alpha_deg - 8.0)


def _kD_spec(alpha_deg: float, t: float) -> float:
    return 1 + 0.4375 * min(t, 5.0) * (1 + 0.047 * _s_spec(alpha_deg))


@pytest.mark.parametrize("alpha_deg", [-3.0, 3.0, 4.0, 5.0, 11.0, 25.0, 60.0])
@pytest.mark.parametrize("t", [0.0, 1.0, 3.0, 5.0, 8.0])
def test_kD_and_kL_formulas(full, alpha_deg, t):
    # at least 3 deg (12 corner widths) from the corners at 0 and 8 deg, the softplus-rounded
    # shape equals the piecewise spec to 1e-6 relative; beyond 5 min every effect is held
    f = _factors(full, alpha_deg, t)
    assert f["CD0"] == pytest.approx(_kD_spec(alpha_deg, t), rel=1e-6)
    assert f["CLa"] == pytest.approx(1 - 0.02 * min(t, 5.0), abs=1e-14)


@pytest.mark.parametrize("alpha_deg", [-0.5, 0.0, 0.5, 7.5, 8.0, 8.5])
def test_kD_rounded_corners_stay_near_the_spec(full, alpha_deg):
    # near the corners the rounding (width 0.25 deg) changes s by at most 2*0.25*ln2*|a| + its
    # square, i.e. 3 deg^2 at 8 deg: kD stays within that band of the piecewise spec
    f = _factors(full, alpha_deg, 5.0)["CD0"]
    ds = 2 * 0.25 * np.log(2) * max(abs(alpha_deg), 1.0) + (0.25 * np.log(2)) ** 2
    lo = 1 + 0.4375 * 5 * (1 + 0.047 * max(_s_spec(alpha_deg) - ds, 0.0))
    hi = 1 + 0.4375 * 5 * (1 + 0.047 * (_s_spec(alpha_deg) + ds))
    assert lo <= f <= hi


def test_kD_value_and_slope_continuous_across_8_deg(full):
    # the revision: the alpha term continues along its tangent at 8 deg (no flat clip): value
    # and slope are continuous, and the slope past 8 deg is the tangent's 2*8 deg^2/deg
    import casadi as ca

    a = ca.SX.sym("a")
    kd = full.factors(a * np.pi / 180, 5.0)["CD0"]
    f = ca.Function("kd", [a], [kd, ca.jacobian(kd, a)])
    slope_tangent = 0.4375 * 5 * 0.047 * 16.0  # d kD / d alpha_deg above 8 deg
    for a0 in (7.0, 7.9, 8.0, 8.1, 9.0):
        v_lo, s_lo = (float(z) for z in f(a0 - 1e-6))
        v_hi, s_hi = (float(z) for z in f(a0 + 1e-6))
        assert v_hi - v_lo == pytest.approx(2e-6 * s_lo, abs=1e-9)  # no jump: slope x 2e-6
        assert s_hi == pytest.approx(s_lo, rel=1e-5)
    for a0 in (11.0, 15.0, 30.0):
        assert float(f(a0)[1]) == pytest.approx(slope_tangent, rel=1e-5)  # softplus tail e^-12
    # the old clip made the slope vanish above 8 deg: it must not
    assert float(f(12.0)[1]) > 0.9 * slope_tangent


def test_t_model_max_holds_the_effects(full):
    assert _factors(full, 4.0, 14.0) == pytest.approx(_factors(full, 4.0, 10.0), abs=0)


@pytest.mark.parametrize("alpha_deg", [-3.0, 4.0, 12.0])
def test_every_effect_held_beyond_5_min_by_default(full, alpha_deg):
    # icing spec 1 (revised): the data end at 5 min; by default every effect is held there
    at5 = _factors(full, alpha_deg, 5.0)
    for t in (5.5, 7.0, 10.0):
        assert _factors(full, alpha_deg, t) == pytest.approx(at5, abs=0), t


def test_extrapolate_option_continues_the_linear_factors():
    ext = IcingModel(load_icing_params("cunningham2012"), resolve_channels("all", True),
                     beyond_severe="extrapolate")
    assert ext.extrapolated
    f10 = _factors(ext, 4.0, 10.0)
    for k, c in SPEC_LINEAR_AT_5.items():
        assert f10[k] == pytest.approx(1.0 + 2 * c, abs=1e-14), k
    assert f10["CLa"] == pytest.approx(0.80, abs=1e-14)
    assert f10["CD0"] == pytest.approx(1 + 0.4375 * 10 * (1 + 0.047 * 16), rel=1e-6)
    # the tables hold their 5-minute rows either way
    f5 = _factors(ext, 4.0, 5.0)
    assert f10["F_L"] == f5["F_L"] and f10["F_m"] == f5["F_m"]


def test_beyond_severe_is_validated():
    with pytest.raises(IcingDataError, match="beyond_severe"):
        IcingModel(load_icing_params("cunningham2012"), resolve_channels("all", True),
                   beyond_severe="extend")


def test_stall_tables_never_zero_over_the_whole_alpha_range(full):
    # the audit: the smooth clip of alpha rounded to 30.000000000000007, outside the grid,
    # where the bspline returns 0 (F_L = 0 at 1.6 % of angles above 59 deg)
    import casadi as ca

    a, t = ca.SX.sym("a"), ca.SX.sym("t")
    fac = full.factors(a, t)
    fn = ca.Function("F", [a, t], [fac["F_L"], fac["F_m"]]).map(20001)
    alphas = np.radians(np.linspace(-90.0, 90.0, 20001))
    for tv in (0.0, 0.3, 1.0, 2.5, 4.0, 5.0, 7.5, 10.0):
        FL, Fm = (np.asarray(v).ravel() for v in fn(alphas, np.full(alphas.size, tv)))
        assert FL.min() >= 0.3 and Fm.min() >= 0.74, tv


def test_blend_interpolates_between_clean_and_iced(full):
    a = np.radians(12.0)
    iced, clean = full.factors(a, 4.0), full.factors(a, 0.0)
    names = full.factor_names
    assert set(names) == set(iced)
    half = full.factors(a, 4.0, {n: 0.5 for n in names})
    for n in names:
        assert float(half[n]) == pytest.approx(0.5 * (float(iced[n]) + float(clean[n])),
                                               rel=1e-12), n
    zero = full.factors(a, 4.0, {n: 0.0 for n in names})
    assert {n: float(v) for n, v in zero.items()} == pytest.approx(
        {n: float(v) for n, v in clean.items()}, abs=1e-15)


def test_old_drag_clip_keys_are_rejected(tmp_path):
    src = load_icing_params("cunningham2012").source_file
    text = open(src, encoding="utf-8").read().replace(
        "alpha_knee_deg = 8.0", "alpha_clip_deg = [0.0, 8.0]")
    p = tmp_path / "old.toml"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(IcingDataError, match="alpha_clip_deg"):
        load_icing_params(str(p))


def test_stall_tables_reproduce_every_entry(full):
    for key, alpha, vals in (("F_L", LIFT_ALPHA, LIFT), ("F_m", MOM_ALPHA, MOM)):
        table = full.tables[key]
        for i, t in enumerate(LIFT_T):
            for j, a in enumerate(alpha):
                assert table.raw(a, t) == pytest.approx(vals[i][j], abs=1e-3), (key, a, t)


def test_stall_tables_do_not_overshoot(full):
    # Between grid points the spline stays within the table's range (within 0.01).
    for key, alpha, vals in (("F_L", LIFT_ALPHA, LIFT), ("F_m", MOM_ALPHA, MOM)):
        lo, hi = np.min(vals), np.max(vals)
        table = full.tables[key]
        for a in np.linspace(alpha[0], alpha[-1], 351):
            for t in np.linspace(0, 5, 21):
                v = table.raw(a, t)
                assert lo - 0.01 <= v <= hi + 0.01, (key, a, t, v)


def test_stall_tables_clamped_outside_grid(full):
    # A CasADi bspline returns 0 outside its grid: the model must clamp its inputs.
    f = _factors(full, 40.0, 12.0)
    assert f["F_L"] == pytest.approx(LIFT[-1][-1], abs=2e-3)
    assert f["F_m"] == pytest.approx(0.75, abs=2e-3)
    f = _factors(full, -10.0, 0.0)
    assert f["F_L"] == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("preset", list(PRESETS))
@pytest.mark.parametrize("controls", [True, False])
def test_presets_switch_on_exactly_their_factors(preset, controls):
    m = IcingModel(load_icing_params("cunningham2012"), resolve_channels(preset, controls))
    iced = _factors(m, 12.0, 5.0)
    clean = _factors(m, 12.0, 0.0)
    expected = set(PRESETS[preset]) | ({"controls"} if controls and preset != "nominal" else set())
    for k in iced:
        changed = abs(iced[k] - clean[k]) > 1e-6
        assert changed == (CHANNEL_OF[k] in expected), (preset, controls, k)


def test_unknown_preset_is_one_line_error():
    with pytest.raises(IcingDataError, match=r"unknown icing preset 'wings'; valid presets: "):
        resolve_channels("wings")


def test_bragg_eta_k_model():
    params = load_icing_params("bragg2000")
    m = IcingModel(params, resolve_channels("all", True))
    # UIUC all-ice k' (FGDATA TwinOtterAllIce/aircraft.dat), eta_final 0.0675 reached at 5 min
    k_all = {"CLa": -1.48148, "CD0": 6.52696, "Cma": -1.46667, "Cmde": -1.48148,
             "CYb": -2.96296, "Clb": -1.48148, "Cnb": -2.96296, "Cnr": -0.88889}
    for t, eta in ((0.0, 0.0), (2.5, 0.03375), (5.0, 0.0675), (9.0, 0.0675)):
        f = _factors(m, 4.0, t)
        for k, kp in k_all.items():
            assert f[k] == pytest.approx(1 + eta * kp, abs=1e-12), (t, k)
    # thesis-vs-Bragg note of the spec: at eta = 0.0675 the Cl_beta magnitude falls by 10 %
    assert _factors(m, 4.0, 5.0)["Clb"] == pytest.approx(0.90, abs=1e-4)
    wing = IcingModel(params, resolve_channels("all", True), k_set="wing")
    assert _factors(wing, 4.0, 5.0)["CD0"] == pytest.approx(1 + 0.0675 * 2.64444, abs=1e-12)
    with pytest.raises(IcingDataError, match="unknown k' set 'body'"):
        IcingModel(params, resolve_channels("all", True), k_set="body")
