"""casice.linear.small_perturbation: the thesis's gradient-derivative pipeline beside the exact
linearization."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from casice.linear.small_perturbation import (
    EXACT,
    VARIANTS,
    SmallPerturbationOptions,
    compare_methods,
    dimensional_derivatives,
    stability_axis_inertia,
    term_decomposition,
    thrust_speed_derivative,
    trend_attribution,
)
from casice.trimming.api import Trimmer


@pytest.fixture(scope="module")
def comparison(citation):
    # 3.3 min is past the loss of trim (throttle saturates at 3.14 min)
    return compare_methods(citation, [0.0, 1.0, 2.0, 3.0, 3.3])


@pytest.fixture(scope="module")
def trims(citation):
    tr = Trimmer(citation)
    return {t: tr.solve(4450.0, 125.0, t) for t in (0.0, 2.0)}


def _pt(cmp, method, t):
    return next(p for p in cmp.of(method) if p.t_ice_min == t)


def test_complete_form_with_ad_derivatives_is_the_exact_linearization(comparison):
    """The small-perturbation equations with every term, AD derivatives, thrust lapse,
    flight-path gravity and stability-axis inertia are the linearization of casice's equations:
    the eigenvalues agree to rounding, real and imaginary parts separately. Protects the
    dimensional-derivative formulas (a missing q̄ or inertia term shows at 1e-3 and more)."""
    for t in (0.0, 1.0, 2.0, 3.0):
        ex, sp = _pt(comparison, EXACT, t), _pt(comparison, "exact_form", t)
        for a, b in ((ex.eigenvalues_lon, sp.eigenvalues_lon),
                     (ex.eigenvalues_lat, sp.eigenvalues_lat)):
            a, b = np.array(a), np.array(b)
            scale = np.abs(a).max()
            assert np.abs(a.real - b.real).max() < 1e-10 * scale, (t, a, b)
            assert np.abs(a.imag - b.imag).max() < 1e-10 * scale, (t, a, b)
        assert sp.levels == ex.levels
        assert sp.cap == pytest.approx(ex.cap, rel=1e-9)


def test_thesis_pipeline_modes_are_close_to_exact(comparison):
    """Gradient derivatives and the textbook form (X_q, X_alphadot neglected, constant thrust)
    change wn and zeta by less than 1 % at every trimmable point: the one-sided truncation error
    of CX_alpha (3 %) and the dropped X_q move the phugoid damping by at most 0.4 %."""
    for t in (0.0, 1.0, 2.0, 3.0):
        ex, th = _pt(comparison, EXACT, t), _pt(comparison, "thesis", t)
        for mode in ("short_period", "phugoid", "dutch_roll"):
            for q in ("wn_rad_s", "zeta"):
                a, b = getattr(ex.modes[mode], q), getattr(th.modes[mode], q)
                assert b == pytest.approx(a, rel=0.01), (t, mode, q)
        for mode in ("roll", "spiral"):
            assert th.modes[mode].tau_s == pytest.approx(ex.modes[mode].tau_s, rel=0.01)
        assert th.levels == ex.levels


def test_dimensional_derivatives_follow_the_textbook_formulas(citation, trims):
    r = trims[0.0]
    y = citation.outputs(r.x, r.u, r.p)
    ac = citation.aircraft
    V, m = r.x[0], r.p[1]
    qS = y["qbar_Pa"] * ac.S_m2
    dd = dimensional_derivatives(citation, r, "exact_form")
    # X_u = -(CD_u + 2 CD) q̄S/(mV) with CD_u = 0; Z_u = -(CL_u + 2 CL) q̄S/(mV), CL_u = 0
    assert dd.X_u == pytest.approx(-2 * y["CD"] * qS / (m * V), rel=1e-9)
    assert dd.Z_u == pytest.approx(-2 * y["CL"] * qS / (m * V), rel=1e-9)
    # Y_beta = q̄S CY_beta/m with CY_beta the data value (side force along body y)
    assert dd.Y_beta == pytest.approx(qS * -0.75 / m, rel=1e-9)
    # primed derivatives: L' = (L + Ixz/Ix N)/D with stability-axis inertia
    ixx, _, izz, ixz = stability_axis_inertia(citation, r)
    Lb = qS * ac.b_m * -0.1026 / ixx
    Nb = qS * ac.b_m * 0.1348 / izz
    assert dd.Lp_beta == pytest.approx((Lb + ixz / ixx * Nb) / (1 - ixz**2 / (ixx * izz)),
                                       rel=1e-9)
    # thrust: dT/dV of T = thr T_sls sigma^n (1 + a1 M + a2 M^2) at fixed throttle and altitude
    a1, a2 = ac.engines[0].lapse_mach
    M = y["mach"]
    tv = thrust_speed_derivative(citation, r)
    assert tv == pytest.approx(y["thrust_N"] * (a1 + 2 * a2 * M) / (1 + a1 * M + a2 * M**2)
                               / (V / M), rel=1e-9)
    assert dd.X_Tu == pytest.approx(np.cos(r.x[1]) * tv / m, rel=1e-12)
    thesis = dimensional_derivatives(citation, r, "thesis")
    assert thesis.X_Tu == 0.0 and thesis.X_q == 0.0 and thesis.X_alphadot == 0.0
    # body-axis inertia: the unrotated tensor
    assert stability_axis_inertia(citation, r, "body") == pytest.approx(
        tuple(v * r.p[1] / ac.mass_kg for v in ac.inertia_kgm2))


def test_without_the_2c_terms_the_speed_derivatives_vanish(citation, trims, comparison):
    """casice's coefficients have no speed dependence of their own (CD_u = CL_u = Cm_u = 0), so
    a pipeline that differentiates the coefficient instead of the force (no 2 CD, 2 CL) gets
    X_u = Z_u = 0 to the gradient's rounding: the phugoid is no longer an oscillation."""
    r = trims[2.0]
    full = dimensional_derivatives(citation, r, "thesis")
    no2c = dimensional_derivatives(citation, r, "thesis_no_2C")
    assert abs(no2c.X_u) < 1e-9 * abs(full.X_u) and abs(no2c.Z_u) < 1e-9 * abs(full.Z_u)
    ad = dimensional_derivatives(citation, r, replace(VARIANTS["thesis_no_2C"], derivatives="ad"))
    assert abs(ad.X_u) < 1e-12 and abs(ad.Z_u) < 1e-12
    for t in (0.0, 2.0):
        assert _pt(comparison, "thesis_no_2C", t).modes["phugoid"].kind == "real"


def test_frozen_speed_damping_reverses_the_phugoid_damping_trend(comparison):
    """With X_u held at its clean value the phugoid damping falls with ice (the iced-drag alpha
    slope makes X_alpha negative) instead of rising 2.6-fold, and the phugoid drops to Level 2:
    the only variant that makes the phugoid the most degraded damping ratio."""
    c0 = _pt(comparison, "thesis_frozen_XV", 0.0).derivatives
    c3 = _pt(comparison, "thesis_frozen_XV", 3.0).derivatives
    assert c3.X_u == c0.X_u
    assert _pt(comparison, "thesis", 3.0).derivatives.X_u < 2 * c0.X_u  # iced drag, unfrozen
    z = [_pt(comparison, "thesis_frozen_XV", t).modes["phugoid"].zeta for t in (0, 1, 2, 3)]
    assert all(b < a for a, b in zip(z, z[1:], strict=False))
    ze = [_pt(comparison, EXACT, t).modes["phugoid"].zeta for t in (0, 1, 2, 3)]
    assert all(b > a for a, b in zip(ze, ze[1:], strict=False))
    worst = comparison.most_degraded_damping()
    assert worst[EXACT][0] == "dutch_roll" and worst["thesis"][0] == "dutch_roll"
    assert worst["thesis_frozen_XV"][0] == "phugoid"
    assert comparison.level_changes()["thesis_frozen_XV"] == {"phugoid": (1, 2)}
    assert comparison.level_changes()[EXACT] == {}


def test_past_the_loss_of_trim_every_method_uses_the_fallback_trim(comparison):
    """At 3.3 min the level trim is lost (throttle); the modal study's full-throttle descent
    stands in for every method, labelled, and the complete form still equals the exact model."""
    for meth in comparison.methods:
        p = _pt(comparison, meth, 3.3)
        assert not p.feasible and p.graded and p.binding == "throttle"
        assert p.trim_kind == "fallback-descent" and p.trim.gamma_deg < 0
    ex, sp = _pt(comparison, EXACT, 3.3), _pt(comparison, "exact_form", 3.3)
    np.testing.assert_allclose(np.array(sp.eigenvalues_lon), np.array(ex.eigenvalues_lon),
                               rtol=0, atol=1e-10 * np.abs(ex.eigenvalues_lon).max())
    np.testing.assert_allclose(np.array(sp.eigenvalues_lat), np.array(ex.eigenvalues_lat),
                               rtol=0, atol=1e-10 * np.abs(ex.eigenvalues_lat).max())
    # trends: to the last level trim (3 min) by default, to the last graded point on request
    assert {r["t1_min"] for r in comparison.trends()} == {3.0}
    assert {r["t1_min"] for r in comparison.trends("graded")} == {3.3}
    md = comparison.to_markdown()
    assert "| 3.3 | descent -" in md and "fallback trims included" in md
    csv = comparison.to_csv().splitlines()
    assert csv[0].startswith("t_ice_min,method,feasible,trim_kind,gamma_deg,mode,eig_re,eig_im")
    assert any(line.startswith("3.3,thesis,False,fallback-descent,-") for line in csv)
    t, v = comparison.series("thesis", "phugoid", "zeta")
    assert list(t) == [0.0, 1.0, 2.0, 3.0, 3.3] and np.all(np.isfinite(v))
    _, v2 = comparison.series("thesis_no_2C", "phugoid", "zeta", identified_only=True)
    assert np.all(np.isnan(v2))


def test_without_a_fallback_points_past_the_loss_of_trim_are_labelled(citation):
    cmp = compare_methods(citation, [0.0, 3.3], ["thesis"], fallback="none")
    for meth in cmp.methods:
        p = _pt(cmp, meth, 3.3)
        assert not p.graded and p.binding == "throttle" and p.trim_kind == "infeasible"
        assert p.modes == {}
    csv = cmp.to_csv().splitlines()
    assert sum(1 for line in csv if line.startswith("3.3,") and ",infeasible," in line) == 2
    md = cmp.to_markdown()
    assert "| 3.3 | none (throttle) | no trim | no trim |" in md
    _, v = cmp.series("thesis", "phugoid", "zeta")
    assert np.isnan(v[-1]) and np.isfinite(v[0])


def test_term_decomposition_names_the_terms_that_move_the_trends(comparison):
    """Swapping X_u alone from the frozen variant into the exact form reverses the phugoid
    damping trend (-200 percentage points); the thesis pipeline's own differences from exact
    (gradient CX_alpha, dropped X_q) each move it by about 2 points."""
    td = term_decomposition(comparison, "thesis_frozen_XV")
    top = td.dominant("phugoid", "zeta", 1)[0]
    assert top.term == "X_u" and top.trend_shift < -1.5
    th = term_decomposition(comparison, "thesis")
    assert {e.term for e in th.dominant("phugoid", "zeta", 2)} == {"X_q", "X_alpha"}
    assert all(abs(e.trend_shift) < 0.05 for e in th.dominant("phugoid", "zeta", 5))
    assert "X_u" in td.to_markdown() and td.to_csv().startswith("term,mode,parameter")
    # attribution: the exact phugoid damping trend comes from X_u (drag), opposed by X_alpha
    at = trend_attribution(comparison)
    shifts = {e.term: e.trend_shift for e in at.effects
              if e.mode == "phugoid" and e.parameter == "zeta"}
    assert shifts["X_u"] < -1.5 and shifts["X_alpha"] > 0.3
    assert at.kind == "freeze" and "held alone at its clean value" in at.to_markdown()


def test_figure_draws_every_method(comparison):
    from casice.plots.thesis_method import fig_methods_vs_ice

    fig = fig_methods_vs_ice(comparison, "test")
    axes = fig.axes
    assert len(axes) == 6
    assert axes[-1].get_xlabel() == "time in icing t_ice [min]"
    assert "[rad/s]" in axes[0].get_ylabel() and "[-]" in axes[1].get_ylabel()
    # exact + 6 variants per panel (the no-2C phugoid is NaN but still a line)
    assert len(axes[0].lines) >= len(comparison.methods)
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_options_are_validated(citation, trims):
    with pytest.raises(ValueError, match="speed_terms"):
        SmallPerturbationOptions(speed_terms="half")
    with pytest.raises(ValueError, match="frozen"):
        SmallPerturbationOptions(frozen=("X_v",))
    with pytest.raises(ValueError, match="clean"):
        dimensional_derivatives(citation, trims[0.0], "thesis_frozen_XV")
    with pytest.raises(ValueError, match="unknown variant"):
        compare_methods(citation, [0.0], ["thesis_typo"])
