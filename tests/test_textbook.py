"""casice.analysis.textbook: the TU Delft lecture-notes 4x4 models, and casice's clean modes against
them.

References: the Ce500 lecture-notes example (shared/reference/aircraft/cessna_ce500_citation_i.toml,
block [computed_here]: the textbook 4x4 equations evaluated with the table's derivatives, mu_c =
102.7, mu_b = 15.5; symmetric values also [quoted_eigenvalues]); the Citation II handout
derivatives as shipped in casice/data/aircraft/citation2.toml; the flight-test eigenmotions in
casice/data/validation/citation2_flight_test.toml (from shared/reference/aircraft/
citation_ii_ph-lab.toml).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from oracles import CE500_ASYMMETRIC_COMPUTED, CE500_SYMMETRIC_COMPUTED

from casice.analysis.textbook import (
    AsymmetricDerivatives,
    SymmetricDerivatives,
    TextbookCondition,
    TextbookModel,
    emergent_model,
    flight_test_data,
    handout_derivatives,
    handout_model,
    lateral_to_casice,
    longitudinal_to_casice,
    nominal_modes,
)
from casice.linear.linearize import linearize
from casice.trimming.api import Trimmer

# Ce500 [computed_here]: lambda_c (V/c) and lambda_b (V/b)
CE500_SYM, CE500_ASYM = CE500_SYMMETRIC_COMPUTED, CE500_ASYMMETRIC_COMPUTED
#: Modal quantities compared between two models of the same equations.
QUANTITIES = {"short_period": ("wn_rad_s", "zeta"), "phugoid": ("wn_rad_s", "zeta"),
              "dutch_roll": ("wn_rad_s", "zeta"), "roll": ("tau_s",), "spiral": ("tau_s",)}


def _ce500_textbook():
    """The Ce500 lecture-notes condition exactly as printed (mu_c 102.7, mu_b 15.5, CL 1.136)."""
    d = handout_derivatives("ce500")
    m, S, c, b, V = 4547.8, 24.2, 2.022, 13.36, 59.9
    cond = TextbookCondition(V, m / (102.7 * S * c), m, S, c, b, 0.012, 0.980, 0.037, 0.002)
    sym = SymmetricDerivatives(0.0, d["CXu"], d["CXa"], d["CXq"], -1.136, d["CZu"], d["CZa"],
                               d["CZadot"], d["CZq"], d["Cmu"], d["Cma"], d["Cmadot"], d["Cmq"])
    asym = AsymmetricDerivatives(1.136, d["CYb"], d["CYp"], d["CYr"], d["Clb"], d["Clp"],
                                 d["Clr"], d["Cnb"], d["Cnp"], d["Cnr"])
    # the asymmetric reference uses the printed mu_b = 15.5 (mu_c c/b = 15.543): density for it
    cond_b = replace(cond, rho_kg_m3=m / (15.5 * S * b))
    return TextbookModel(cond, sym, asym), TextbookModel(cond_b, sym, asym)


def _closest(eigs, ref):
    return eigs[np.argmin(np.abs(eigs - ref))]


def test_builders_reproduce_the_lecture_notes_ce500_eigenvalues():
    """The matrices as printed in the lecture notes give the reference to its printed digits:
    protects the builders' signs and factors (Dc, Db, the 2 mu and 4 mu terms, K's)."""
    sym_model, asym_model = _ce500_textbook()
    V, c, b = 59.9, 2.022, 13.36
    eig_c = np.linalg.eigvals(sym_model.A_sym) * c / V
    eig_b = np.linalg.eigvals(asym_model.A_asym) * b / V
    for refs, eigs in ((CE500_SYM, eig_c), (CE500_ASYM, eig_b)):
        for name, ref in refs.items():
            got = _closest(eigs, ref)
            # 6 printed digits: 5e-7 absolute on the real and imaginary part each
            assert abs(got.real - ref.real) < 1e-6, (name, got, ref)
            assert abs(got.imag - ref.imag) < 1e-6, (name, got, ref)
    assert asym_model.condition.mu_b == pytest.approx(15.5)
    assert sym_model.condition.mu_c == pytest.approx(102.7)


def test_state_transformation_keeps_the_eigenvalues():
    sym_model, asym_model = _ce500_textbook()
    for A_t, A_c in ((sym_model.A_sym, sym_model.A_lon), (asym_model.A_asym, asym_model.A_lat)):
        np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(A_t)),
                                   np.sort_complex(np.linalg.eigvals(A_c)), rtol=1e-12)
    # casice order: (V, alpha, q, theta) and (beta, p, r, phi); theta_dot = q, phi_dot = p
    np.testing.assert_allclose(sym_model.A_lon[3], [0, 0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(asym_model.A_lat[3], [0, 1, 0, 0], atol=1e-12)
    assert longitudinal_to_casice(np.eye(4), 10.0, 2.0) == pytest.approx(np.eye(4))
    assert lateral_to_casice(np.eye(4), 10.0, 2.0) == pytest.approx(np.eye(4))


@pytest.fixture(scope="module")
def clean():
    import casice

    model = casice.build_model("citation2", icing="nominal")
    r = Trimmer(model).solve(4450.0, 125.0, 0.0)
    lm = linearize(model, r)
    exact = {**casice.longitudinal_modes(lm.A_lon, V_ref_m_s=125.0),
             **casice.lateral_modes(lm.A_lat)}
    return model, r, exact


def _rel_diffs(a, b, modes):
    out = {}
    for name in modes:
        for q in QUANTITIES[name]:
            va, vb = getattr(a[name], q), getattr(b[name], q)
            out[(name, q)] = (vb - va) / abs(va)
    return out


def test_citation_lateral_modes_equal_the_textbook_model_of_the_handout_derivatives(clean):
    """Fidelity 6c (i): casice's exact lateral modes vs the lecture-notes asymmetric 4x4 with the
    handout derivatives, the trim's weight term and casice's inertia in stability axes.

    The brief's tolerance is 1 % in wn, zeta and the roll and spiral time constants; the two are
    the same equations, so they must agree to rounding, and the test holds them to 1e-8: the old
    side-force convention (Fy = -D sin(beta) + Y) moved zeta_DR by only 0.9 %, inside 1 %."""
    model, r, exact = clean
    tb = handout_model(model, r).modes()
    diffs = _rel_diffs(exact, tb, ("dutch_roll", "roll", "spiral"))
    for k, v in diffs.items():
        assert abs(v) < 0.01, (k, v)
        assert abs(v) < 1e-8, (k, v)


def test_handout_inertia_is_read_as_stability_axes_and_the_textbook_model_agrees(clean, tmp_path):
    """Fidelity 6c (i) with the handout's own inertia: the lecture notes' asymmetric equations
    use K_X^2, K_Z^2, K_XZ in stability axes, so citation2.toml declares them stability-axis
    values at the reference trim alpha (3.13 deg) and casice rotates them to body axes at load.
    The textbook 4x4 built from the handout derivatives AND the handout K's then agrees with
    casice within 1 % in wn and zeta (measured: about 1e-4, from 3.13 deg against the trim's
    3.134 deg). Read as body-axis values (casice before), KXZ falls to 0.00073 in stability
    axes at the trim and the Dutch-roll damping is 8 % higher than the textbook's."""
    import casice

    model, r, exact = clean
    stab = handout_model(model, r)
    hand = handout_model(model, r, inertia="handout")
    assert stab.condition.KXZ == pytest.approx(0.002, abs=2e-6)
    assert hand.condition.KXZ == 0.002
    d = _rel_diffs(exact, hand.modes(), ("dutch_roll", "roll", "spiral"))
    for k, v in d.items():
        assert abs(v) < 0.01, (k, v)
    # the old reading, body-axis K's, for comparison: a copy of the file with that one change
    text = open(model.aircraft.source_file, encoding="utf-8").read()
    assert 'inertia_axes = "stability"' in text
    body = tmp_path / "citation2_body_inertia.toml"
    body.write_text(text.replace('inertia_axes = "stability"', 'inertia_axes = "body"')
                    .replace("inertia_alpha_deg = 3.13", ""), encoding="utf-8")
    mb = casice.build_model(str(body), icing="nominal")
    rb = Trimmer(mb).solve(4450.0, 125.0, 0.0)
    zb = casice.lateral_modes(linearize(mb, rb).A_lat)["dutch_roll"].zeta
    assert 0.07 < zb / exact["dutch_roll"].zeta - 1 < 0.09


def test_citation_longitudinal_modes_equal_the_textbook_model_of_the_emergent_derivatives(clean):
    """Fidelity 6c (ii): the lecture-notes symmetric 4x4 with casice's own AD derivatives (CXu,
    CXa, CZu, CZa, Cmu, ... from derivative_table, thrust speed terms added).

    As printed (no CXadot term) within 1 % in wn and zeta (measured: 1e-5; CXadot = 0.083 is in
    the Cit_par data but not in the lecture notes' matrix); with CXadot the form is complete and
    agrees to rounding (1e-8). Without the thrust term the phugoid moves by 5e-4."""
    model, r, exact = clean
    printed = emergent_model(model, r, cx_alphadot=False).modes()
    for k, v in _rel_diffs(exact, printed, ("short_period", "phugoid")).items():
        assert abs(v) < 0.01, (k, v)
        assert abs(v) < 1e-4, (k, v)
    full = emergent_model(model, r).modes()
    for k, v in _rel_diffs(exact, full, ("short_period", "phugoid")).items():
        assert abs(v) < 1e-8, (k, v)
    nothrust = emergent_model(model, r, thrust=False).modes()
    d = _rel_diffs(exact, nothrust, ("phugoid",))
    assert 1e-4 < max(abs(v) for v in d.values()) < 1e-2


def test_handout_longitudinal_derivatives_are_not_casices(clean):
    """The handout's own CXu, CZu, CZa (check values) are not what casice's polar gives at the
    thesis condition (CZu = -0.376 vs -2 CL = -0.658; CZa = -5.74 vs -(4.55 + CD)): the textbook
    model with them has a 26 % faster phugoid. Documents why (ii) uses the emergent set."""
    model, r, exact = clean
    tb = handout_model(model, r).modes()
    d = _rel_diffs(exact, tb, ("phugoid",))
    assert 0.2 < d[("phugoid", "wn_rad_s")] < 0.35


def test_nominal_modes_table_and_flight_test(clean):
    """Fidelity 6c (iii): plausibility against the 2023 reference flight (conditions not printed;
    casice at the 2020 reference flight's start condition of each motion). Periods within 20 %;
    the decays are not reproduced (the handout data damp the Dutch roll twice as fast as the
    aircraft did, and the phugoid half as fast) and are only checked for sign."""
    model, _, exact = clean
    nm = nominal_modes(model)
    assert set(nm.columns) == {"exact", "textbook_emergent", "textbook_handout",
                               "textbook_handout_K"}
    ag = nm.agreement("exact", "textbook_emergent")
    assert max(abs(v) for d in ag.values() for v in d.values()) < 1e-8
    rows = {(r["mode"], r["quantity"]): r for r in nm.flight_test}
    for key in (("phugoid", "period [s]"), ("dutch_roll", "period [s]")):
        r = rows[key]
        assert r["casice"] == pytest.approx(r["measured"], rel=0.20), key
    assert rows[("spiral", "time constant [s]")]["casice"] < 0 > rows[
        ("spiral", "time constant [s]")]["measured"]
    for key in (("phugoid", "time to half [s]"), ("dutch_roll", "time to half [s]")):
        assert rows[key]["casice"] > 0
    assert "1799 m, 88.1 m/s, 6264 kg" in rows[("phugoid", "period [s]")]["condition"]
    md = nm.to_markdown()
    assert "| dutch roll | zeta [-] |" in md and "Flight test" in md
    assert flight_test_data()["measured"]["phugoid_P_s"] == 41.0


def test_handout_derivatives_need_a_tudelft_file():
    assert handout_derivatives("citation2")["CXu"] == -0.095
    with pytest.raises(ValueError, match="TU Delft"):
        handout_derivatives("learjet24")
