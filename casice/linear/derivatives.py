"""Non-dimensional stability and control derivatives at a trim point, computed three ways.

The derivatives are those of the aerodynamic force and moment coefficients (thrust and gravity
excluded) in the TU Delft presentation: forces ``CX``, ``CY``, ``CZ`` and moments ``Cl``, ``Cm``,
``Cn`` in the stability axes frozen at the trim point (x along the trim airspeed projected on the
plane of symmetry), normalised with the trim dynamic pressure; rates ``q c/V``, ``alpha_dot c/V``,
``p b/2V``, ``r b/2V`` (stability-axis p and r), ``beta_dot b/V``; speed ``u = dV/V``; controls
per rad of each casice input (``de_L``, ``de_R``, ``da_L``, ``da_R`` trailing edge down positive,
``dr`` trailing edge left positive). Three columns:

``lookup``
    The aircraft file's derivative times the icing factor of the build-up at the trim point (the
    thesis's "lookup table"); for derivatives that emerge from the nonlinear model instead of
    being used directly, the textbook formula from the data (the row's note says which).
``ad``
    Exact, by CasADi AD of the model's coefficients.
``gradient``
    The thesis's gradient method (its eq. 1-4): one-sided differences ``(C(x + dx) - C(x))/dx``
    with the steps of :data:`GRADIENT_STEPS`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..model.symbolic_model import Model, body_force_coefficients
from ..trimming.api import TrimResult

__all__ = [
    "COEFFICIENTS",
    "DERIVATIVES",
    "DerivativeRow",
    "DerivativeTable",
    "GRADIENT_STEPS",
    "VARIABLES",
    "derivative_table",
    "perturbation_point",
    "stability_coefficients",
]

#: Coefficients, in the output order of :func:`stability_coefficients`.
COEFFICIENTS: tuple[str, ...] = ("CX", "CY", "CZ", "Cl", "Cm", "Cn")
#: Variables of the perturbation vector (physical units: m/s, rad, rad/s), in order.
VARIABLES: tuple[str, ...] = ("V", "alpha", "beta", "p", "q", "r", "alpha_dot", "beta_dot",
                              "de_L", "de_R", "da_L", "da_R", "dr")
_VAR_UNITS = ("m/s", "rad", "rad", "rad/s", "rad/s", "rad/s", "rad/s", "rad/s",
              "rad", "rad", "rad", "rad", "rad")
#: Variable -> name suffix in the derivative names and normalisation (text).
_SUFFIX = {"V": ("u", "per dV/V"), "alpha": ("alpha", "per rad"), "beta": ("beta", "per rad"),
           "p": ("p", "per p b/2V"), "q": ("q", "per q c/V"), "r": ("r", "per r b/2V"),
           "alpha_dot": ("alphadot", "per alpha_dot c/V"),
           "beta_dot": ("betadot", "per beta_dot b/V"),
           "de_L": ("de_L", "per rad"), "de_R": ("de_R", "per rad"),
           "da_L": ("da_L", "per rad"), "da_R": ("da_R", "per rad"), "dr": ("dr", "per rad")}

#: Steps of the gradient method, in the physical variable (m/s, rad, rad/s). The thesis keeps
#: 0.0017 rad (0.1 deg) for the controls; its state steps (eq. 4) are lost: casice uses the same
#: 0.0017 for the angles [rad], the rates [rad/s] and the angle rates [rad/s], and 0.0017 V for
#: the speed [m/s] (a 0.17 % change, 0.21 m/s at 125 m/s).
GRADIENT_STEPS: dict[str, float] = {
    "V": 0.0017, "alpha": 0.0017, "beta": 0.0017, "p": 0.0017, "q": 0.0017, "r": 0.0017,
    "alpha_dot": 0.0017, "beta_dot": 0.0017, "de_L": 0.0017, "de_R": 0.0017, "da_L": 0.0017,
    "da_R": 0.0017, "dr": 0.0017,
}
_RELATIVE_STEP = {"V"}  # the V step is relative: dV = 0.0017 V

_LON = (("CX", "CZ", "Cm"), ("V", "alpha", "alpha_dot", "q", "de_L", "de_R"))
_LAT = (("CY", "Cl", "Cn"), ("beta", "beta_dot", "p", "r", "da_L", "da_R", "dr"))
#: Derivative names in table order: (name, coefficient, variable, group).
DERIVATIVES: tuple[tuple[str, str, str, str], ...] = tuple(
    (f"{c}_{_SUFFIX[v][0]}", c, v, grp)
    for grp, (coefs, vars_) in (("longitudinal", _LON), ("lateral", _LAT))
    for v in vars_ for c in coefs
)


def _sym_coefficients(model: Model) -> ca.Function:
    d = ca.SX.sym("d", len(VARIABLES))
    x0, u0, p0 = ca.SX.sym("x0", 12), ca.SX.sym("u0", 7), ca.SX.sym("p0", 5)
    V, alpha, beta, ps, q, rs, ad, bd = (d[i] for i in range(8))
    a0 = x0[1]
    # stability-axis rates (frozen axes at the trim alpha) to body rates
    p = ps * ca.cos(a0) - rs * ca.sin(a0)
    r = ps * ca.sin(a0) + rs * ca.cos(a0)
    x = ca.vertcat(V, alpha, beta, p, q, r, x0[6:])
    u = ca.vertcat(d[8:13], u0[5:])
    CL, CD, CY, Cl_s, Cm, Cn_s = model.aero(x, u, p0, ad, bd)
    ca_, sa = ca.cos(alpha), ca.sin(alpha)
    # aerodynamic force in body axes over qbar S, exactly as the model applies it
    fx, fy, fz = body_force_coefficients(CL, CD, CY, alpha)
    # moments: model stability axes (at the current alpha) -> body -> frozen stability axes
    Lb, Nb = Cl_s * ca_ - Cn_s * sa, Cl_s * sa + Cn_s * ca_
    c0, s0 = ca.cos(a0), ca.sin(a0)
    scale = (V / x0[0]) ** 2  # normalised with the trim dynamic pressure (altitude fixed)
    C = scale * ca.vertcat(fx * c0 + fz * s0, fy, -fx * s0 + fz * c0,
                           Lb * c0 + Nb * s0, Cm, -Lb * s0 + Nb * c0)
    return ca.Function("casice_stability_coefficients", [d, x0, u0, p0], [C],
                       ["d", "x0", "u0", "p0"], ["C"])


class _Cache:
    def __init__(self, model: Model):
        self.coef = _sym_coefficients(model)
        d, x0, u0, p0 = (ca.SX.sym(n, s) for n, s in (("d", 13), ("x0", 12), ("u0", 7),
                                                       ("p0", 5)))
        C = self.coef(d, x0, u0, p0)
        self.jac = ca.Function("casice_stability_jacobian", [d, x0, u0, p0],
                               [ca.densify(ca.jacobian(C, d))], ["d", "x0", "u0", "p0"], ["dC_dd"])


def _cache(model: Model) -> _Cache:
    return model.cached("derivatives._Cache", lambda: _Cache(model))


def stability_coefficients(model: Model) -> ca.Function:
    """``casice_stability_coefficients(d, x0, u0, p0) -> C``: coefficients vs perturbations.

    ``d`` holds :data:`VARIABLES` (V [m/s], alpha, beta [rad], stability-axis p, q, r [rad/s],
    alpha_dot, beta_dot [rad/s], de_L, de_R, da_L, da_R, dr [rad]); the other states, the
    throttles and ``p0`` come from the trim point ``(x0, u0, p0)``, which also fixes the
    stability axes and the reference dynamic pressure. ``C`` is (CX, CY, CZ, Cl, Cm, Cn).
    """
    return _cache(model).coef


def perturbation_point(model: Model, x: Any, u: Any, p: Any) -> np.ndarray:
    """The perturbation vector ``d`` (:data:`VARIABLES`) of the point (x, u, p) itself.

    alpha_dot and beta_dot are the model's at the point (zero at a trim).
    """
    x, u, p = (np.asarray(v, dtype=float).ravel() for v in (x, u, p))
    a = x[1]
    ps = x[3] * math.cos(a) + x[5] * math.sin(a)
    rs = -x[3] * math.sin(a) + x[5] * math.cos(a)
    xd = np.asarray(model.f(x, u, p)).ravel()
    return np.r_[x[0], x[1], x[2], ps, x[4], rs, xd[1], xd[2], u[:5]]


def _normaliser(model: Model, V: float) -> dict[str, float]:
    """d(variable)/d(normalised variable) for each variable."""
    b, c = model.aircraft.b_m, model.aircraft.c_m
    return {"V": V, "alpha": 1.0, "beta": 1.0, "p": 2 * V / b, "q": V / c, "r": 2 * V / b,
            "alpha_dot": V / c, "beta_dot": V / b, "de_L": 1.0, "de_R": 1.0, "da_L": 1.0,
            "da_R": 1.0, "dr": 1.0}


@dataclass(frozen=True)
class DerivativeRow:
    """One derivative, three ways.

    Attributes
    ----------
    name : str
        E.g. "Cm_alpha", "CZ_de_L", "Cl_p".
    group : str
        "longitudinal" or "lateral".
    coefficient, variable : str
        Which coefficient (:data:`COEFFICIENTS`) and variable (:data:`VARIABLES`).
    per : str
        Normalisation of the variable ("per rad", "per q c/V", ...).
    lookup, ad, gradient : float
        From the aircraft data (with the icing factors), by AD, by the one-sided gradient.
    step : float
        Step of the gradient method in the physical variable (m/s, rad, rad/s).
    note : str
        "direct" (the build-up uses the data derivative as is) or how the derivative emerges.
    """

    name: str
    group: str
    coefficient: str
    variable: str
    per: str
    lookup: float
    ad: float
    gradient: float
    step: float
    note: str


@dataclass(frozen=True)
class DerivativeTable:
    """Stability and control derivatives at one trim point (the thesis's Table 2, extended)."""

    rows: tuple[DerivativeRow, ...]
    t_ice_min: float
    altitude_m: float
    speed_m_s: float
    alpha_rad: float

    def __getitem__(self, name: str) -> DerivativeRow:
        for r in self.rows:
            if r.name == name:
                return r
        raise KeyError(f"no derivative {name!r}; valid: {', '.join(r.name for r in self.rows)}")

    @property
    def names(self) -> tuple[str, ...]:
        """Derivative names, in table order."""
        return tuple(r.name for r in self.rows)

    def to_csv(self) -> str:
        """CSV text: name, group, per, lookup, ad, gradient, gradient_rel_error, step, note."""
        lines = ["name,group,per,lookup,ad,gradient,gradient_rel_error,step,note"]
        for r in self.rows:
            lines.append(f"{r.name},{r.group},{r.per},{r.lookup:.10g},{r.ad:.10g},"
                         f"{r.gradient:.10g},{_rel(r.gradient, r.ad):.3g},{r.step:g},"
                         f"\"{r.note}\"")
        return "\n".join(lines) + "\n"

    def to_markdown(self) -> str:
        """Markdown table with a one-line heading of the condition."""
        head = (f"Stability and control derivatives at t_ice = {self.t_ice_min:.4g} min, "
                f"{self.altitude_m:g} m, {self.speed_m_s:g} m/s, alpha "
                f"{math.degrees(self.alpha_rad):.3f} deg (TU Delft axes and normalisation; "
                "aerodynamic only)\n\n")
        lines = ["| derivative | per | lookup (data) | AD (exact) | gradient (one-sided) "
                 "| gradient rel. error | note |", "|---|---|---:|---:|---:|---:|---|"]
        for r in self.rows:
            lines.append(f"| {r.name} | {r.per} | {r.lookup:.6g} | {r.ad:.6g} | "
                         f"{r.gradient:.6g} | {_rel(r.gradient, r.ad):.2g} | {r.note} |")
        return head + "\n".join(lines) + "\n"


def _rel(a: float, b: float) -> float:
    """Relative difference, with an absolute floor of 1e-9 (derivatives that vanish at trim)."""
    return abs(a - b) / max(abs(b), 1e-9)


def _lookup(model: Model, x: np.ndarray, u: np.ndarray, p: np.ndarray
            ) -> dict[str, tuple[float, str]]:
    """Data-file values with the build-up's icing factors, and a note per derivative."""
    ac = model.aircraft
    d = ac.derivatives
    fac = model.icing.factors(float(x[1]), float(p[0]))

    def k(n: str) -> float:
        return float(fac.get(n, 1.0))

    y = model.outputs(x, u, p)
    CL, CD, Cm = y["CL"], y["CD"], y["Cm"]
    cla = k("CLa") * ac.CLa
    CL_lin = cla * (x[1] - ac.alpha0_rad)
    dr, em = "direct", "emerges: "
    out: dict[str, tuple[float, str]] = {
        "CX_u": (-2 * CD - d["CDu"], em + "-2 CD - CD_u (dynamic pressure; thrust excluded)"),
        "CZ_u": (-2 * CL - d["CLu"], em + "-2 CL - CL_u (dynamic pressure)"),
        "Cm_u": (2 * Cm + d["Cmu"], em + "2 Cm + Cm_u (dynamic pressure)"),
        "CX_alpha": (CL - 2 * ac.K_induced * CL_lin * cla,
                     em + "CL - 2 K CL CLa k (axis rotation, induced drag; the alpha slopes of "
                          "the iced-drag factor and the stall table enter AD only)"),
        "CZ_alpha": (-(k("F_L") * cla + CD),
                     em + "-(CLa k F_L + CD) (axis rotation; the stall-table slope dF_L/dalpha "
                          "enters AD only)"),
        "Cm_alpha": (k("Cma") * k("F_m") * d["Cma"],
                     "direct x stall-table factor F_m (its slope dF_m/dalpha enters AD only)"),
        "CX_alphadot": (-d["CDadot"] / 2, dr), "CZ_alphadot": (-d["CLadot"] / 2, dr),
        "Cm_alphadot": (d["Cmadot"] / 2, dr),
        "CX_q": (-d["CDq"] / 2, dr), "CZ_q": (-k("CLq") * d["CLq"] / 2, dr),
        "Cm_q": (k("Cmq") * d["Cmq"] / 2, dr),
        "CY_beta": (k("CYb") * d["CYb"], dr + " (body-axis side force, no drag projection)"),
        "Cl_beta": (k("Clb") * d["Clb"], dr), "Cn_beta": (k("Cnb") * d["Cnb"], dr),
        "CY_betadot": (d["CYbdot"] / 2, dr), "Cl_betadot": (0.0, "not modelled (0)"),
        "Cn_betadot": (d["Cnbdot"] / 2, dr),
        "CY_p": (d["CYp"], dr), "Cl_p": (k("Clp") * d["Clp"], dr), "Cn_p": (d["Cnp"], dr),
        "CY_r": (d["CYr"], dr), "Cl_r": (d["Clr"], dr), "Cn_r": (k("Cnr") * d["Cnr"], dr),
        "CY_dr": (k("CYdr") * d["CYdr"], dr), "Cl_dr": (k("Cldr") * d["Cldr"], dr),
        "Cn_dr": (k("Cndr") * d["Cndr"], dr),
    }
    half = "direct: half the data value (de = (de_L + de_R)/2)"
    for side in ("L", "R"):
        out[f"CX_de_{side}"] = (-d["CDde"] / 2, half)
        out[f"CZ_de_{side}"] = (-k("CLde") * d["CLde"] / 2, half)
        out[f"Cm_de_{side}"] = (k("Cmde") * d["Cmde"] / 2, half)
    for side, sgn in (("L", 1.0), ("R", -1.0)):
        note = f"direct: {'+' if sgn > 0 else '-'}half the data value (da = (da_L - da_R)/2)"
        out[f"CY_da_{side}"] = (sgn * d["CYda"] / 2, note)
        out[f"Cl_da_{side}"] = (sgn * k("Clda") * d["Clda"] / 2, note)
        out[f"Cn_da_{side}"] = (sgn * d["Cnda"] / 2, note)
    return out


def derivative_table(model: Model, trim_point: TrimResult | tuple[Any, Any, Any], *,
                     steps: Mapping[str, float] | None = None) -> DerivativeTable:
    """Stability and control derivatives at a trim point: data, AD and gradient method.

    Parameters
    ----------
    model
        The casice model.
    trim_point
        A :class:`~casice.trimming.api.TrimResult` or an ``(x, u, p)`` tuple (SI, rad).
    steps
        Override :data:`GRADIENT_STEPS` (variable -> step; the V step is relative to V).

    Returns
    -------
    DerivativeTable
        Rows in the order of :data:`DERIVATIVES`.
    """
    x, u, p = model.point(trim_point)
    st = dict(GRADIENT_STEPS)
    for key, val in (steps or {}).items():
        if key not in st:
            raise ValueError(f"unknown step {key!r}; valid: {', '.join(VARIABLES)}")
        if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
            raise ValueError(f"step {key!r} must be a positive number, got {val!r}")
        st[key] = float(val)
    c = _cache(model)
    d0 = perturbation_point(model, x, u, p)
    J = c.jac(d0, x, u, p).full()
    C0 = c.coef(d0, x, u, p).full().ravel()
    V = float(x[0])
    norm = _normaliser(model, V)
    look = _lookup(model, x, u, p)
    rows = []
    for name, coef, var, grp in DERIVATIVES:
        i, j = COEFFICIENTS.index(coef), VARIABLES.index(var)
        h = st[var] * (V if var in _RELATIVE_STEP else 1.0)
        dd = d0.copy()
        dd[j] += h
        grad = (c.coef(dd, x, u, p).full().ravel()[i] - C0[i]) / h * norm[var]
        lk, note = look[name]
        rows.append(DerivativeRow(name, grp, coef, var, _SUFFIX[var][1], float(lk),
                                  float(J[i, j] * norm[var]), float(grad), h, note))
    return DerivativeTable(tuple(rows), float(p[0]), float(x[11]), V, float(x[1]))
