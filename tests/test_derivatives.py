"""casice.linear.derivatives: AD derivatives vs the data file, the gradient method vs its step
size."""

from __future__ import annotations

import numpy as np
import pytest

from casice.linear.derivatives import (
    COEFFICIENTS,
    DERIVATIVES,
    GRADIENT_STEPS,
    VARIABLES,
    derivative_table,
    perturbation_point,
    stability_coefficients,
)
from casice.trimming.api import Trimmer


@pytest.fixture(scope="module")
def trims(citation):
    tr = Trimmer(citation)
    return {t: tr.solve(4450.0, 125.0, t) for t in (0.0, 2.0)}


@pytest.fixture(scope="module")
def tables(citation, trims):
    return {t: derivative_table(citation, r) for t, r in trims.items()}


# TU Delft-convention values of casice/data/aircraft/citation2.toml (Cit_par.py handout and the
# ref_2023 flight test, see the file's [sources]); per-side control derivatives are half of them.
FILE_VALUES = {
    "CZ_q": -5.66290, "CX_q": -0.28170, "Cm_q": -8.79415, "CZ_alphadot": -0.00350,
    "CX_alphadot": 0.08330, "Cm_alphadot": 0.17800, "Cl_beta": -0.10260, "Cn_beta": 0.1348,
    "CY_p": -0.0304, "Cl_p": -0.71085, "Cn_p": -0.0602, "CY_r": 0.8495, "Cl_r": 0.23760,
    "Cn_r": -0.2061, "CY_dr": 0.2300, "Cl_dr": 0.03440, "Cn_dr": -0.0939,
}
FILE_CONTROLS = {"CZ_de": -0.69612, "CX_de": -0.03728, "Cm_de": -1.208}
# aileron: the file's deflection is right trailing edge down (rolls left); casice's inputs are
# each surface trailing edge down, so d/d(da_L) - d/d(da_R) = -(file value).
FILE_AILERON = {"CY_da": -0.0400, "Cl_da": -0.23088, "Cn_da": -0.0120}


def test_ad_equals_the_data_file_at_the_reference_condition(tables):
    tab = tables[0.0]
    for name, val in FILE_VALUES.items():
        assert tab[name].ad == pytest.approx(val, rel=1e-9, abs=1e-12), name
    for name, val in FILE_CONTROLS.items():
        assert tab[f"{name}_L"].ad + tab[f"{name}_R"].ad == pytest.approx(val, rel=1e-9), name
        assert tab[f"{name}_L"].ad == pytest.approx(tab[f"{name}_R"].ad, rel=1e-12)
    for name, val in FILE_AILERON.items():
        assert tab[f"{name}_L"].ad - tab[f"{name}_R"].ad == pytest.approx(-val, rel=1e-9), name
    assert tab["Cm_alpha"].ad == pytest.approx(-0.542, rel=1e-8)  # F_m = 1 at cruise alpha


@pytest.mark.parametrize("t_ice", [0.0, 2.0])
def test_ad_equals_lookup_where_the_build_up_uses_the_derivative(tables, t_ice):
    """With ice, the lookup column is data x icing factor: AD of the graph must agree."""
    n = 0
    for r in tables[t_ice].rows:
        if r.note.startswith("direct") and r.name != "Cm_alpha":
            assert r.ad == pytest.approx(r.lookup, rel=1e-9, abs=1e-12), r.name
            n += 1
    assert n >= 30
    if t_ice > 0:  # the icing factors really act: Cl_p and Cm_de differ from the clean values
        assert tables[t_ice]["Cl_p"].ad != pytest.approx(tables[0.0]["Cl_p"].ad, rel=1e-3)
        assert tables[t_ice]["Cm_de_L"].ad != pytest.approx(tables[0.0]["Cm_de_L"].ad, rel=1e-3)


def test_emerging_derivatives(citation, trims, tables):
    tab = tables[0.0]
    y = citation.outputs(trims[0.0].x, trims[0.0].u, trims[0.0].p)
    ac = citation.aircraft
    # CZ_alpha = -(CL_alpha + CD): the lift-curve slope rotated into frozen stability axes
    assert tab["CZ_alpha"].ad == pytest.approx(-(ac.CLa + y["CD"]), rel=1e-6)
    assert tab["CZ_alpha"].note.startswith("emerges")
    # CY_beta is the data value: the side force is along body y, with no drag projection
    # (Stevens & Lewis body-axis build-up; TU Delft/Roskam stability-axis CY data)
    assert tab["CY_beta"].ad == pytest.approx(-0.75, rel=1e-9)
    # speed derivatives from the dynamic pressure: CZ_u = -2 CL (CLu = 0 for this data set)
    assert tab["CZ_u"].ad == pytest.approx(-2 * y["CL"], rel=1e-9)
    assert tab["CX_u"].ad == pytest.approx(-2 * y["CD"], rel=1e-9)


# d(variable)/d(normalised variable), TU Delft: u = dV/V, q c/V, alpha_dot c/V, p b/2V, r b/2V,
# beta_dot b/V; angles and controls per rad.
NORMALISATION = {
    "V": lambda V, c, b: V, "q": lambda V, c, b: V / c, "alpha_dot": lambda V, c, b: V / c,
    "p": lambda V, c, b: 2 * V / b, "r": lambda V, c, b: 2 * V / b,
    "beta_dot": lambda V, c, b: V / b,
    **{k: (lambda V, c, b: 1.0) for k in ("alpha", "beta", "de_L", "de_R", "da_L", "da_R", "dr")},
}


@pytest.mark.parametrize("t_ice", [0.0, 2.0])
def test_gradient_method_error_is_its_truncation_error(citation, trims, tables, t_ice):
    """One-sided differences: error = h/2 C''(xi) for some xi in [x, x + h] (Taylor, Lagrange
    remainder); C'' sampled on that interval by central second differences."""
    r = trims[t_ice]
    x, u, p = r.x, r.u, r.p
    C = stability_coefficients(citation)
    d0 = perturbation_point(citation, x, u, p)

    def c(dd):
        return C(dd, x, u, p).full().ravel()

    for row in tables[t_ice].rows:
        i, j = COEFFICIENTS.index(row.coefficient), VARIABLES.index(row.variable)
        h = row.step
        e = np.zeros(len(VARIABLES))
        e[j] = 1.0
        k = h / 4
        c2 = [(c(d0 + (s + k) * e)[i] - 2 * c(d0 + s * e)[i] + c(d0 + (s - k) * e)[i]) / k**2
              for s in np.linspace(0.0, h, 9)]
        norm = NORMALISATION[row.variable](x[0], citation.aircraft.c_m, citation.aircraft.b_m)
        lo, hi = (0.5 * h * norm * v for v in (min(c2), max(c2)))
        err = row.gradient - row.ad
        slack = 0.02 * max(abs(lo), abs(hi)) + 1e-9 * max(1.0, abs(row.ad))
        assert lo - slack <= err <= hi + slack, (row.name, err, lo, hi)


def test_gradient_steps_are_the_thesis_control_step(tables):
    assert GRADIENT_STEPS["de_L"] == 0.0017  # 0.1 deg, the thesis's control step
    assert tables[0.0]["CX_u"].step == pytest.approx(0.0017 * 125.0)


def test_table_outputs(tables):
    tab = tables[0.0]
    assert tab.names == tuple(d[0] for d in DERIVATIVES)
    for need in ("CZ_alpha", "Cm_alpha", "CZ_q", "Cm_q", "CZ_de_L", "CZ_de_R", "Cm_de_L",
                 "Cm_de_R", "CY_beta", "Cl_beta", "Cn_beta", "Cl_p", "Cn_r", "Cl_da_L", "Cn_dr"):
        assert need in tab.names
    csv = tab.to_csv().splitlines()
    assert csv[0].startswith("name,group,per,lookup,ad,gradient")
    assert len(csv) == 1 + len(tab.rows)
    md = tab.to_markdown()
    assert "| Cm_q | per q c/V |" in md and "emerges" in md
    with pytest.raises(KeyError):
        tab["Cm_beta_typo"]


def test_bad_steps_raise(citation, trims):
    with pytest.raises(ValueError, match="unknown step"):
        derivative_table(citation, trims[0.0], steps={"gamma": 0.1})
    with pytest.raises(ValueError, match="positive"):
        derivative_table(citation, trims[0.0], steps={"alpha": -1.0})
