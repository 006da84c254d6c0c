"""The thesis's linearization method: gradient derivatives in the textbook small-perturbation model.

The thesis (its section 4.2-4.3) linearizes in two steps: (1) stability and control derivatives of
the force and moment coefficients by one-sided differences (its eq. 1-4; casice's
:func:`casice.linear.derivatives.derivative_table`, ``gradient`` column), (2) the derivatives put
into
the textbook small-perturbation equations of motion (its eq. 5-25, non-dimensional after its
reference [15], then dimensional), written as a longitudinal and a lateral 4x4 state matrix with
the coupling terms neglected (its eq. 26-77). The equations themselves are lost in the thesis text
(only their numbers survive); this module uses the US dimensional stability-derivative form of
Roskam (Airplane Flight Dynamics and Automatic Flight Controls, Part I, ch. 5: the perturbed
longitudinal and lateral-directional equations in stability axes and the tables of dimensional
derivatives) and Napolitano (Aircraft Dynamics: From Modeling to Simulation, Wiley 2012), the
natural choice for a WVU thesis of 2012 (Napolitano sat on the committee). The thesis's own
nomenclature (eta, xi, zeta for the control perturbations, A-F for the inertias, mu, t*, l for
the non-dimensionalisation) is the British one; for these states the forms are equivalent.

Form (stability axes frozen at the trim point, x along the trim airspeed; perturbations u [m/s]
of the speed, alpha, q, theta [rad, rad/s]; beta, p, r, phi with stability-axis p and r)::

    u_dot        = (X_u + X_Tu) u + X_alpha alpha + X_alphadot alpha_dot + X_q q - g cos(th0) theta
    (V - Z_alphadot) alpha_dot
                 = (Z_u + Z_Tu) u + Z_alpha alpha + (V + Z_q) q - g sin(th0) theta
    q_dot        = (M_u + M_Tu) u + M_alpha alpha + M_alphadot alpha_dot + M_q q
    theta_dot    = q

    (V - Y_betadot) beta_dot = Y_beta beta + Y_p p + (Y_r - V) r + g cos(th0) phi
    p_dot        = L'_beta beta + L'_betadot beta_dot + L'_p p + L'_r r
    r_dot        = N'_beta beta + N'_betadot beta_dot + N'_p p + N'_r r
    phi_dot      = p + tan(th0) r

with (q̄ S = qbar S at the trim, m mass, V trim speed, c chord, b span; the non-dimensional
derivatives are the TU Delft-normalised ones of :mod:`casice.linear.derivatives`)::

    X_u = q̄S CX_u/(m V)     X_alpha = q̄S CX_alpha/m     X_alphadot, X_q = q̄S c CX_.../(m V)
    Z_u = q̄S CZ_u/(m V)     Z_alpha = q̄S CZ_alpha/m     Z_alphadot, Z_q = q̄S c CZ_.../(m V)
    M_u = q̄S c Cm_u/(Iy V)  M_alpha = q̄S c Cm_alpha/Iy  M_alphadot, M_q = q̄S c^2 Cm_.../(Iy V)
    X_Tu = cos(alpha0) T_V/m, Z_Tu = -sin(alpha0) T_V/m, M_Tu = z_T T_V/Iy   (T_V = dT/dV)
    Y_beta = q̄S CY_beta/m, Y_betadot = q̄S b CY_betadot/(m V), Y_p, Y_r = q̄S b CY_.../(2 m V)
    L_beta = q̄S b Cl_beta/Ix, L_betadot = q̄S b^2 Cl_betadot/(Ix V),
    L_p, L_r = q̄S b^2 Cl_.../(2 Ix V)
    (N likewise with Iz);  L' = (L + Ixz/Ix N)/D,  N' = (N + Ixz/Iz L)/D,  D = 1 - Ixz^2/(Ix Iz)

In US notation ``CX_u = -(CD_u + 2 CD)``, ``CZ_u = -(CL_u + 2 CL)``, ``Cm_u = Cm_u + 2 Cm``,
``CX_alpha = CL - CD_alpha``, ``CZ_alpha = -(CL_alpha + CD)``, ``CZ_q (per qc/V) = -CL_q/2 (per
qc/2V)``: the table's speed derivatives are derivatives of the force, normalised with the trim
dynamic pressure, so they contain the dynamic-pressure terms 2 CD, 2 CL, 2 Cm.

Assumptions, each an option of :class:`SmallPerturbationOptions` (defaults = the "thesis" variant):

* ``derivatives``: which column of the derivative table: "gradient" (the thesis's one-sided
  differences, :data:`casice.linear.derivatives.GRADIENT_STEPS`), "ad" (exact) or "lookup" (the data
  file with the icing factors).
* ``speed_terms``: "full" (the force derivative, with 2 CD, 2 CL, 2 Cm) or "no_2C" (the
  coefficient's own speed derivative only, as a gradient of a coefficient normalised with its own
  dynamic pressure gives: X_u = -q̄S CD_u/(m V) etc.; for casice's data CD_u = CL_u = Cm_u = 0).
* ``thrust_speed_term``: include T_V = dT/dV of the model's thrust lapse (Mach terms) at fixed
  throttle, or not (the textbook jet: thrust independent of speed). The 2 CT term of the US form
  (X_Tu = q̄S (CTx_u + 2 CTx)/(m V)) is T_V expressed as a coefficient, not an extra term.
* ``rate_terms``: "textbook" neglects X_alphadot, X_q, Y_betadot, L_betadot, N_betadot (Roskam's
  and Napolitano's standard form lists only X_u, X_alpha; Z_u, Z_alpha, Z_alphadot, Z_q; M_u,
  M_alpha, M_alphadot, M_q; Y_beta, Y_p, Y_r; L, N in beta, p, r); "all" keeps them.
* ``gravity_angle``: "flight_path" (stability axes: th0 = gamma0, 0 in level flight) or "pitch"
  (th0 = the body pitch angle theta0 = alpha0 + gamma0, the thesis's "initial pitch angle", a
  body-axis value put in stability-axis equations).
* ``inertia_axes``: "stability" (the model's body-axis tensor rotated by alpha0) or "body" (the
  body-axis Ix, Iz, Ixz used with stability-axis derivatives).
* ``frozen``: dimensional derivatives held at their clean (t_ice = 0) values, e.g. ``("X_u",)``
  for a speed damping taken from the clean lookup tables instead of the iced model.

Coupling between the longitudinal and lateral blocks is neglected (thesis eq. 77), as are the
altitude (density gradient) and heading states. With ``derivatives="ad"``, ``speed_terms="full"``,
``thrust_speed_term=True``, ``rate_terms="all"``, flight-path gravity and stability-axis inertia
(the :data:`VARIANTS` entry "exact_form") the form is the exact linearization of casice's
equations, and its eigenvalues equal those of :mod:`casice.linear.linearize`'s 4x4 blocks to
rounding
(the states differ: u and stability-axis p, r instead of V and body p, r).

Modes and MIL-F-8785C levels: :func:`casice.hq.grading.longitudinal_modes` (V_ref = trim speed),
:func:`casice.hq.grading.lateral_modes` and :func:`casice.hq.grading.grade` with n/alpha = q̄S
CL_alpha/W,
CL_alpha = -CZ_alpha - CD from the same derivative column, and the Dutch-roll |phi/beta| of the
eigenvector, exactly as :func:`casice.linear.linearize.modal_point` grades the exact model.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

import casadi as ca
import numpy as np

from ..analysis.modes_study import modes_vs_ice
from ..hq.grading import Grading, Mode, grade, lateral_modes, longitudinal_modes, n_alpha_g_per_rad
from ..model.atmosphere import G0_M_S2
from ..model.symbolic_model import OUTPUT_NAMES, Model
from ..trimming.api import TrimError, Trimmer, TrimResult
from .derivatives import (
    DerivativeTable,
    derivative_table,
    perturbation_point,
    stability_coefficients,
)
from .modal import MODAL_PARAMETERS, ModalPoint

__all__ = [
    "DEFAULT_VARIANTS",
    "DERIVATIVE_SOURCES",
    "EXACT",
    "LAT_TERMS",
    "LON_TERMS",
    "MethodComparison",
    "MethodPoint",
    "SPEED_TERMS",
    "SmallPerturbationOptions",
    "TermDecomposition",
    "TermEffect",
    "VARIANTS",
    "DimensionalDerivatives",
    "compare_methods",
    "dimensional_derivatives",
    "modal_parameter",
    "small_perturbation_point",
    "stability_axis_inertia",
    "term_decomposition",
    "thrust_speed_derivative",
    "trend_attribution",
]

#: Derivative-table columns the pipeline can use.
DERIVATIVE_SOURCES: tuple[str, ...] = ("gradient", "ad", "lookup")
#: Speed-derivative conventions: with or without the dynamic-pressure (2 C) terms.
SPEED_TERMS: tuple[str, ...] = ("full", "no_2C")
_RATE_TERMS = ("textbook", "all")
_GRAVITY = ("flight_path", "pitch")
_INERTIA = ("stability", "body")
#: Method name of the exact AD linearization (casice.linearize) in a comparison.
EXACT = "exact"

#: Longitudinal dimensional derivatives (field names of DimensionalDerivatives) and units.
LON_TERMS: tuple[tuple[str, str], ...] = (
    ("X_u", "1/s"), ("X_Tu", "1/s"), ("X_alpha", "m/s^2/rad"), ("X_alphadot", "m/s/rad"),
    ("X_q", "m/s/rad"), ("Z_u", "1/s"), ("Z_Tu", "1/s"), ("Z_alpha", "m/s^2/rad"),
    ("Z_alphadot", "m/s/rad"), ("Z_q", "m/s/rad"), ("M_u", "1/(m s)"), ("M_Tu", "1/(m s)"),
    ("M_alpha", "1/s^2"), ("M_alphadot", "1/s"), ("M_q", "1/s"), ("theta0_rad", "rad"),
)
#: Lateral dimensional derivatives (primed L', N' include the product of inertia) and units.
LAT_TERMS: tuple[tuple[str, str], ...] = (
    ("Y_beta", "m/s^2/rad"), ("Y_betadot", "m/s/rad"), ("Y_p", "m/s/rad"), ("Y_r", "m/s/rad"),
    ("Lp_beta", "1/s^2"), ("Lp_betadot", "1/s"), ("Lp_p", "1/s"), ("Lp_r", "1/s"),
    ("Np_beta", "1/s^2"), ("Np_betadot", "1/s"), ("Np_p", "1/s"), ("Np_r", "1/s"),
)


@dataclass(frozen=True)
class SmallPerturbationOptions:
    """How the small-perturbation model is built (see the module docstring for each choice).

    Attributes
    ----------
    derivatives : str
        Derivative-table column, one of :data:`DERIVATIVE_SOURCES`.
    speed_terms : str
        One of :data:`SPEED_TERMS`.
    thrust_speed_term : bool
        Include dT/dV of the model's thrust lapse.
    rate_terms : str
        "textbook" (X_alphadot, X_q, Y_betadot, L_betadot, N_betadot neglected) or "all".
    gravity_angle : str
        "flight_path" (th0 = gamma0) or "pitch" (th0 = body pitch angle).
    inertia_axes : str
        "stability" or "body".
    frozen : tuple of str
        Dimensional derivatives (:data:`LON_TERMS`, :data:`LAT_TERMS` names) held at their clean
        (t_ice = 0) values.
    label : str
        Plain-words description for tables and legends.
    """

    derivatives: str = "gradient"
    speed_terms: str = "full"
    thrust_speed_term: bool = False
    rate_terms: str = "textbook"
    gravity_angle: str = "flight_path"
    inertia_axes: str = "stability"
    frozen: tuple[str, ...] = ()
    label: str = ""

    def __post_init__(self) -> None:
        for name, val, ok in (("derivatives", self.derivatives, DERIVATIVE_SOURCES),
                              ("speed_terms", self.speed_terms, SPEED_TERMS),
                              ("rate_terms", self.rate_terms, _RATE_TERMS),
                              ("gravity_angle", self.gravity_angle, _GRAVITY),
                              ("inertia_axes", self.inertia_axes, _INERTIA)):
            if val not in ok:
                raise ValueError(f"{name} = {val!r}; valid: {', '.join(ok)}")
        names = {n for n, _ in LON_TERMS + LAT_TERMS}
        bad = [f for f in self.frozen if f not in names]
        if bad:
            raise ValueError(f"frozen: unknown derivative(s) {', '.join(bad)}; valid: "
                             f"{', '.join(sorted(names))}")
        object.__setattr__(self, "frozen", tuple(self.frozen))


_THESIS = SmallPerturbationOptions(label="thesis pipeline: gradient derivatives, textbook form, "
                                         "2C terms kept, constant thrust")
#: Named variants. "exact_form" is the complete form with AD derivatives (reproduces the exact
#: linearization); "thesis" is the thesis pipeline as casice reads it; the others change one
#: assumption of "thesis" each.
VARIANTS: dict[str, SmallPerturbationOptions] = {
    "exact_form": SmallPerturbationOptions(
        derivatives="ad", thrust_speed_term=True, rate_terms="all",
        label="complete small-perturbation form, AD derivatives (check: = exact)"),
    "thesis": _THESIS,
    "thesis_no_2C": replace(_THESIS, speed_terms="no_2C",
                            label="thesis, speed derivatives without the 2C terms"),
    "thesis_frozen_XV": replace(_THESIS, frozen=("X_u",),
                                label="thesis, speed damping X_u frozen at its clean value"),
    "thesis_pitch_gravity": replace(_THESIS, gravity_angle="pitch",
                                    label="thesis, gravity terms with the body pitch angle"),
    "thesis_body_inertia": replace(_THESIS, inertia_axes="body",
                                   label="thesis, body-axis inertia with stability derivatives"),
}
#: Variants run by :func:`compare_methods` by default.
DEFAULT_VARIANTS: tuple[str, ...] = tuple(VARIANTS)


# --------------------------------------------------------------------------- trim-point glue
class _Glue:
    """Per-model CasADi functions: dT/dV at fixed throttle and altitude."""

    def __init__(self, model: Model):
        x, u, p = ca.SX.sym("x", 12), ca.SX.sym("u", 7), ca.SX.sym("p", 5)
        T = model.out(x, u, p)[OUTPUT_NAMES.index("thrust_N")]
        self.thrust_V = ca.Function("casice_thrust_speed_derivative", [x, u, p],
                                    [ca.jacobian(T, x[0])], ["x", "u", "p"], ["dT_dV"])


def _glue(model: Model) -> _Glue:
    return model.cached("small_perturbation._Glue", lambda: _Glue(model))


def thrust_speed_derivative(model: Model, point: TrimResult | tuple[Any, Any, Any]) -> float:
    """dT/dV of the total thrust at fixed throttle and altitude [N/(m/s)] (AD of the model).

    Parameters
    ----------
    model
        The casice model.
    point
        A trim result or an ``(x, u, p)`` tuple (SI, rad).
    """
    x, u, p = model.point(point)
    return float(_glue(model).thrust_V(x, u, p))


def stability_axis_inertia(model: Model, point: TrimResult | tuple[Any, Any, Any],
                           axes: str = "stability") -> tuple[float, float, float, float]:
    """Inertias (Ixx, Iyy, Izz, Ixz) [kg m^2] at the point's mass, in stability or body axes.

    The model's body-axis tensor ``[[Ixx, 0, -Ixz], [0, Iyy, 0], [-Ixz, 0, Izz]]`` (scaled with
    the mass parameter, radii of gyration kept) rotated by the trim alpha about y:
    ``I_s = R I_b R^T`` with ``x_s = cos(alpha) x_b + sin(alpha) z_b``.

    Parameters
    ----------
    model
        The casice model.
    point
        A trim result or an ``(x, u, p)`` tuple; its alpha and mass are used.
    axes
        "stability" or "body".
    """
    if axes not in _INERTIA:
        raise ValueError(f"axes = {axes!r}; valid: {', '.join(_INERTIA)}")
    x, _, p = model.point(point)
    ac = model.aircraft
    ixx, iyy, izz, ixz = (v * float(p[1]) / ac.mass_kg for v in ac.inertia_kgm2)
    if axes == "body":
        return ixx, iyy, izz, ixz
    a = float(x[1])
    Ib = np.array([[ixx, 0.0, -ixz], [0.0, iyy, 0.0], [-ixz, 0.0, izz]])
    R = np.array([[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0],
                  [-math.sin(a), 0.0, math.cos(a)]])
    Is = R @ Ib @ R.T
    return float(Is[0, 0]), float(Is[1, 1]), float(Is[2, 2]), float(-Is[0, 2])


# --------------------------------------------------------------------------- the model
@dataclass(frozen=True)
class DimensionalDerivatives:
    """Dimensional stability derivatives of one trim point (units in :data:`LON_TERMS`,
    :data:`LAT_TERMS`; SI, rad) and the two 4x4 state matrices they make.

    Every assumption of :class:`SmallPerturbationOptions` is already in the values (a neglected
    term is 0, ``theta0_rad`` is the gravity angle used, L' and N' carry the inertia axes), so
    swapping one field between two sets swaps exactly one term of the equations.

    Attributes
    ----------
    t_ice_min, V_m_s : float
        Ice time [min], trim speed [m/s].
    g_m_s2 : float
        Gravity [m/s^2].
    n_alpha_g_per_rad : float or None
        q̄S CL_alpha / W [g/rad] from the same derivative column (None if CL_alpha <= 0).
    X_u ... Np_r : float
        See :data:`LON_TERMS` and :data:`LAT_TERMS`.
    """

    t_ice_min: float
    V_m_s: float
    g_m_s2: float
    n_alpha_g_per_rad: float | None
    X_u: float
    X_Tu: float
    X_alpha: float
    X_alphadot: float
    X_q: float
    Z_u: float
    Z_Tu: float
    Z_alpha: float
    Z_alphadot: float
    Z_q: float
    M_u: float
    M_Tu: float
    M_alpha: float
    M_alphadot: float
    M_q: float
    theta0_rad: float
    Y_beta: float
    Y_betadot: float
    Y_p: float
    Y_r: float
    Lp_beta: float
    Lp_betadot: float
    Lp_p: float
    Lp_r: float
    Np_beta: float
    Np_betadot: float
    Np_p: float
    Np_r: float

    @property
    def A_lon(self) -> np.ndarray:
        """Longitudinal state matrix [1/s]; states u [m/s], alpha [rad], q [rad/s], theta [rad]."""
        V, g, th = self.V_m_s, self.g_m_s2, self.theta0_rad
        den = V - self.Z_alphadot
        a_row = np.array([self.Z_u + self.Z_Tu, self.Z_alpha, V + self.Z_q,
                          -g * math.sin(th)]) / den
        u_row = np.array([self.X_u + self.X_Tu, self.X_alpha, self.X_q, -g * math.cos(th)])
        q_row = np.array([self.M_u + self.M_Tu, self.M_alpha, self.M_q, 0.0])
        return np.array([u_row + self.X_alphadot * a_row, a_row,
                         q_row + self.M_alphadot * a_row, [0.0, 0.0, 1.0, 0.0]])

    @property
    def A_lat(self) -> np.ndarray:
        """Lateral state matrix [1/s]; states beta [rad], p, r [rad/s] (stability), phi [rad]."""
        V, g, th = self.V_m_s, self.g_m_s2, self.theta0_rad
        b_row = np.array([self.Y_beta, self.Y_p, self.Y_r - V, g * math.cos(th)]) / (
            V - self.Y_betadot)
        p_row = np.array([self.Lp_beta, self.Lp_p, self.Lp_r, 0.0])
        r_row = np.array([self.Np_beta, self.Np_p, self.Np_r, 0.0])
        return np.array([b_row, p_row + self.Lp_betadot * b_row, r_row + self.Np_betadot * b_row,
                         [0.0, 1.0, math.tan(th), 0.0]])

    def terms(self) -> dict[str, float]:
        """The dimensional derivatives by name (:data:`LON_TERMS` then :data:`LAT_TERMS`)."""
        return {n: getattr(self, n) for n, _ in LON_TERMS + LAT_TERMS}


def dimensional_derivatives(model: Model, trim_point: TrimResult | tuple[Any, Any, Any],
                            options: SmallPerturbationOptions | str = "thesis", *,
                            table: DerivativeTable | None = None,
                            clean: DimensionalDerivatives | None = None
                            ) -> DimensionalDerivatives:
    """Dimensional derivatives of the small-perturbation model at one trim point.

    Parameters
    ----------
    model
        The casice model.
    trim_point
        A :class:`~casice.trimming.api.TrimResult` or an ``(x, u, p)`` tuple (SI, rad).
    options
        A :class:`SmallPerturbationOptions` or a :data:`VARIANTS` name.
    table
        The point's derivative table, if already computed (else computed here).
    clean
        The clean-point derivatives of the same options without ``frozen``; required when
        ``options.frozen`` is not empty.

    Returns
    -------
    DimensionalDerivatives
    """
    opt = VARIANTS[options] if isinstance(options, str) else options
    if opt.frozen and clean is None:
        raise ValueError("options.frozen needs the clean-point derivatives (clean=...)")
    x, u, p = model.point(trim_point)
    tab = table if table is not None else derivative_table(model, (x, u, p))
    col = opt.derivatives
    ac = model.aircraft
    V, alpha0, mass = float(x[0]), float(x[1]), float(p[1])
    y = model.outputs(x, u, p)
    qS = y["qbar_Pa"] * ac.S_m2
    c, b = ac.c_m, ac.b_m
    ixx, iyy, izz, ixz = stability_axis_inertia(model, (x, u, p), opt.inertia_axes)
    C0 = np.asarray(stability_coefficients(model)(perturbation_point(model, x, u, p), x, u, p)
                    ).ravel()  # CX, CY, CZ, Cl, Cm, Cn at the trim (aerodynamic, stability axes)
    C0d = {"CX": C0[0], "CZ": C0[2], "Cm": C0[4]}

    def d(name: str) -> float:
        return float(getattr(tab[name], col))

    def speed(coef: str) -> float:
        row = tab[f"{coef}_u"]
        full = float(getattr(row, col))
        if opt.speed_terms == "full":
            return full
        if col != "gradient":
            return full - 2.0 * C0d[coef]
        h = row.step / V  # relative step
        c_own = (C0d[coef] + full * h) / (1.0 + h) ** 2  # coefficient at V + dV, own q̄
        return (c_own - C0d[coef]) / h

    rates = opt.rate_terms == "all"
    T_V = thrust_speed_derivative(model, (x, u, p)) if opt.thrust_speed_term else 0.0
    thr = np.array([u[5], u[6]])
    z_T = float(np.dot(thr, [e.z_m for e in ac.engines]) / thr.sum()) if thr.sum() > 0 else 0.0
    gamma0 = float(y["gamma"])
    th0 = gamma0 if opt.gravity_angle == "flight_path" else float(x[7])
    CD = -float(C0[0])
    CL_alpha = -d("CZ_alpha") - CD
    W = mass * G0_M_S2
    n_alpha = n_alpha_g_per_rad(y["qbar_Pa"], ac.S_m2, CL_alpha, W) if CL_alpha > 0 else None
    # lateral, unprimed
    Lb = qS * b / ixx
    Nb = qS * b / izz
    L = {"beta": Lb * d("Cl_beta"), "betadot": Lb * b / V * d("Cl_betadot") if rates else 0.0,
         "p": Lb * b / (2 * V) * d("Cl_p"), "r": Lb * b / (2 * V) * d("Cl_r")}
    N = {"beta": Nb * d("Cn_beta"), "betadot": Nb * b / V * d("Cn_betadot") if rates else 0.0,
         "p": Nb * b / (2 * V) * d("Cn_p"), "r": Nb * b / (2 * V) * d("Cn_r")}
    D = 1.0 - ixz**2 / (ixx * izz)
    Lp = {k: (L[k] + ixz / ixx * N[k]) / D for k in L}
    Np = {k: (N[k] + ixz / izz * L[k]) / D for k in N}
    dd = DimensionalDerivatives(
        t_ice_min=float(p[0]), V_m_s=V, g_m_s2=G0_M_S2, n_alpha_g_per_rad=n_alpha,
        X_u=qS * speed("CX") / (mass * V), X_Tu=math.cos(alpha0) * T_V / mass,
        X_alpha=qS * d("CX_alpha") / mass,
        X_alphadot=qS * c * d("CX_alphadot") / (mass * V) if rates else 0.0,
        X_q=qS * c * d("CX_q") / (mass * V) if rates else 0.0,
        Z_u=qS * speed("CZ") / (mass * V), Z_Tu=-math.sin(alpha0) * T_V / mass,
        Z_alpha=qS * d("CZ_alpha") / mass, Z_alphadot=qS * c * d("CZ_alphadot") / (mass * V),
        Z_q=qS * c * d("CZ_q") / (mass * V),
        M_u=qS * c * speed("Cm") / (iyy * V), M_Tu=z_T * T_V / iyy,
        M_alpha=qS * c * d("Cm_alpha") / iyy, M_alphadot=qS * c**2 * d("Cm_alphadot") / (iyy * V),
        M_q=qS * c**2 * d("Cm_q") / (iyy * V), theta0_rad=th0,
        Y_beta=qS * d("CY_beta") / mass,
        Y_betadot=qS * b * d("CY_betadot") / (mass * V) if rates else 0.0,
        Y_p=qS * b * d("CY_p") / (2 * mass * V), Y_r=qS * b * d("CY_r") / (2 * mass * V),
        Lp_beta=Lp["beta"], Lp_betadot=Lp["betadot"], Lp_p=Lp["p"], Lp_r=Lp["r"],
        Np_beta=Np["beta"], Np_betadot=Np["betadot"], Np_p=Np["p"], Np_r=Np["r"],
    )
    if opt.frozen:
        assert clean is not None
        dd = replace(dd, **{k: getattr(clean, k) for k in opt.frozen})
    return dd


# --------------------------------------------------------------------------- modes
@dataclass(frozen=True)
class MethodPoint:
    """Modes and MIL-F-8785C levels of one method at one ice time.

    Attributes
    ----------
    t_ice_min : float
        Ice time [min].
    method : str
        :data:`EXACT` or a variant name.
    feasible : bool
        True if the *requested* trim (e.g. level flight) exists. A point on the modal study's
        fallback trim (past the loss of trim) has ``feasible=False`` but modes and levels
        (:attr:`graded`; :attr:`trim_kind` says which trim).
    modes : dict of str to Mode
        Short period, phugoid, Dutch roll, roll, spiral (or roll_spiral).
    grading : Grading or None
    n_alpha_g_per_rad, cap : float or None
        Load-factor sensitivity [g/rad] and CAP [(rad/s)^2/(g/rad)].
    eigenvalues_lon, eigenvalues_lat : tuple of complex
        Eigenvalues of the 4x4 blocks [1/s].
    A_lon, A_lat : ndarray or None
        The 4x4 state matrices (exact: states V, alpha, q, theta and beta, p, r, phi in body
        axes; variants: u, alpha, q, theta and beta, stability-axis p, r, phi).
    derivatives : DimensionalDerivatives or None
        The variant's dimensional derivatives (None for the exact method).
    trim : TrimResult or None
        The trim linearized (requested or fallback).
    binding, message : str or None
        Why the requested trim does not exist.
    trim_kind : str
        "level" (or the requested manoeuvre), "fallback-descent" / "fallback-climb", or
        "infeasible" (no trim at all).
    """

    t_ice_min: float
    method: str
    feasible: bool
    modes: dict[str, Mode] = field(default_factory=dict)
    grading: Grading | None = None
    n_alpha_g_per_rad: float | None = None
    cap: float | None = None
    eigenvalues_lon: tuple[complex, ...] = ()
    eigenvalues_lat: tuple[complex, ...] = ()
    A_lon: np.ndarray | None = field(default=None, repr=False, compare=False)
    A_lat: np.ndarray | None = field(default=None, repr=False, compare=False)
    derivatives: DimensionalDerivatives | None = field(default=None, repr=False)
    trim: TrimResult | None = field(default=None, repr=False, compare=False)
    binding: str | None = None
    message: str | None = None
    trim_kind: str = "level"

    @property
    def graded(self) -> bool:
        """True if the point has modes and levels (requested or fallback trim)."""
        return self.grading is not None

    @property
    def levels(self) -> dict[str, int]:
        """Worst MIL-F-8785C level per mode (empty if not graded)."""
        return dict(self.grading.levels) if self.grading else {}


def _eig(A: np.ndarray) -> tuple[complex, ...]:
    lam = np.linalg.eigvals(A)
    return tuple(complex(v) for v in sorted(lam, key=lambda z: (z.real, z.imag)))


def _graded(t: float, method: str, A_lon: np.ndarray, A_lat: np.ndarray, V: float,
            n_alpha: float | None, aircraft_class: str, category: str, **extra: Any
            ) -> MethodPoint:
    modes = {**longitudinal_modes(A_lon, V_ref_m_s=V), **lateral_modes(A_lat)}
    dr = modes.get("dutch_roll")
    g = grade(modes, aircraft_class, category, n_alpha=n_alpha,
              phi_beta=dr.phi_beta if dr is not None else None)
    sp = modes["short_period"]
    cap_v = sp.wn_rad_s**2 / n_alpha if (n_alpha and sp.wn_rad_s is not None) else None
    return MethodPoint(t, method, True, modes, g, n_alpha, cap_v, _eig(A_lon), _eig(A_lat),
                       A_lon, A_lat, **extra)


def small_perturbation_point(dd: DimensionalDerivatives, method: str = "thesis",
                             aircraft_class: str = "II-L", category: str = "B",
                             trim: TrimResult | None = None, **labels: Any) -> MethodPoint:
    """Modes and levels of a small-perturbation model.

    Parameters
    ----------
    dd
        The dimensional derivatives.
    method
        Name stored in the result.
    aircraft_class, category
        MIL-F-8785C class and flight-phase category.
    trim
        Stored in the result.
    labels
        ``feasible``, ``binding``, ``message``, ``trim_kind`` of the result (default: a
        requested trim).

    Returns
    -------
    MethodPoint
    """
    feasible = labels.pop("feasible", True)
    pt = _graded(dd.t_ice_min, method, dd.A_lon, dd.A_lat, dd.V_m_s, dd.n_alpha_g_per_rad,
                 aircraft_class, category, derivatives=dd, trim=trim, **labels)
    return replace(pt, feasible=feasible)


def _kind(pt: ModalPoint) -> str:
    return "infeasible" if pt.trim is None else pt.trim.kind


def _from_modal_point(pt: ModalPoint) -> MethodPoint:
    if not pt.graded:
        return MethodPoint(pt.t_ice_min, EXACT, False, binding=pt.binding, message=pt.message,
                           trim_kind="infeasible")
    assert pt.linear is not None
    return MethodPoint(pt.t_ice_min, EXACT, pt.feasible, dict(pt.modes), pt.grading,
                       pt.n_alpha_g_per_rad, pt.cap, _eig(pt.linear.A_lon),
                       _eig(pt.linear.A_lat), pt.linear.A_lon, pt.linear.A_lat, trim=pt.trim,
                       binding=pt.binding, message=pt.message, trim_kind=_kind(pt))


def modal_parameter(pt: MethodPoint, mode: str, attr: str) -> float | None:
    """A modal parameter of a point (``attr`` of :class:`~casice.hq.grading.Mode`), None if
    absent."""
    m = pt.modes.get(mode)
    return None if m is None else getattr(m, attr)


# --------------------------------------------------------------------------- comparison
def _fmt(v: Any, spec: str = ".6g") -> str:
    return "" if v is None else format(v, spec)


@dataclass(frozen=True)
class MethodComparison:
    """The exact linearization and the small-perturbation variants side by side.

    Attributes
    ----------
    points : tuple of MethodPoint
        Every (ice time, method), ice-time major, :attr:`methods` order within.
    methods : tuple of str
        :data:`EXACT` first, then the variant names.
    options : dict of str to SmallPerturbationOptions
        The variants.
    condition : dict
        Aircraft, altitude, speed, manoeuvre, class, category.
    """

    points: tuple[MethodPoint, ...]
    methods: tuple[str, ...]
    options: dict[str, SmallPerturbationOptions]
    condition: dict[str, Any]

    @property
    def ice_times_min(self) -> tuple[float, ...]:
        """The ice times [min], in order."""
        out: list[float] = []
        for p in self.points:
            if not out or out[-1] != p.t_ice_min:
                out.append(p.t_ice_min)
        return tuple(out)

    def of(self, method: str) -> tuple[MethodPoint, ...]:
        """All points of one method, in ice-time order."""
        if method not in self.methods:
            raise KeyError(f"no method {method!r}; valid: {', '.join(self.methods)}")
        return tuple(p for p in self.points if p.method == method)

    def series(self, method: str, mode: str, attr: str, identified_only: bool = False
               ) -> tuple[np.ndarray, np.ndarray]:
        """Ice times [min] and values of one modal parameter (NaN where absent or ungraded;
        fallback points included; with ``identified_only`` also where the mode was not
        identified, e.g. a phugoid of two real roots)."""
        pts = self.of(method)
        vals = [modal_parameter(p, mode, attr)
                if p.graded and (not identified_only or (mode in p.modes
                                                         and p.modes[mode].identified))
                else None for p in pts]
        return (np.array([p.t_ice_min for p in pts]),
                np.array([np.nan if v is None else v for v in vals], dtype=float))

    def _window(self, method: str, last: str) -> list[MethodPoint]:
        if last not in ("requested", "graded"):
            raise ValueError(f"last = {last!r}; valid: requested, graded")
        pts = [p for p in self.of(method) if p.graded]
        if last == "requested":
            pts = [p for p in pts if p.feasible]
        return pts

    def trends(self, last: str = "requested") -> list[dict[str, Any]]:
        """Relative change of each modal parameter, first to last point, per method.

        Parameters
        ----------
        last
            "requested": the last point where the requested trim exists; "graded": the last
            graded point (fallback trims included).

        Returns
        -------
        list of dict
            Keys ``method``, ``mode``, ``parameter``, ``label``, ``unit``, ``t0_min``,
            ``t1_min``, ``clean``, ``last``, ``relative_change``, ``level_clean``, ``level_last``.
        """
        rows = []
        for meth in self.methods:
            pts = self._window(meth, last)
            if not pts:
                continue
            a, b = pts[0], pts[-1]
            for mode, attr, label, unit in MODAL_PARAMETERS:
                va, vb = modal_parameter(a, mode, attr), modal_parameter(b, mode, attr)
                rel = (vb - va) / abs(va) if (va is not None and vb is not None and va != 0) \
                    else None
                rows.append({"method": meth, "mode": mode, "parameter": attr, "label": label,
                             "unit": unit, "t0_min": a.t_ice_min, "t1_min": b.t_ice_min,
                             "clean": va, "last": vb, "relative_change": rel,
                             "level_clean": a.levels.get(mode), "level_last": b.levels.get(mode)})
        return rows

    def most_degraded_damping(self, last: str = "requested") -> dict[str, tuple[str, float]]:
        """Per method: the damping ratio (short period, phugoid, Dutch roll) with the largest
        relative decrease, first to last point (see :meth:`trends`), and that change (negative =
        degraded)."""
        out = {}
        trends = self.trends(last)
        for meth in self.methods:
            rows = [r for r in trends if r["method"] == meth and r["parameter"] == "zeta"
                    and r["relative_change"] is not None]
            if rows:
                r = min(rows, key=lambda r: r["relative_change"])
                out[meth] = (r["mode"], float(r["relative_change"]))
        return out

    def level_changes(self, last: str = "requested"
                      ) -> dict[str, dict[str, tuple[int | None, int | None]]]:
        """Per method, the modes whose worst level over the later points (up to the last point,
        see :meth:`trends`) differs from the first point's: mode -> (first, worst later)."""
        out: dict[str, dict[str, tuple[int | None, int | None]]] = {}
        for meth in self.methods:
            pts = self._window(meth, last)
            if not pts:
                continue
            ch = {}
            for mode in ("short_period", "phugoid", "dutch_roll", "roll", "spiral"):
                l0 = pts[0].levels.get(mode)
                later = [p.levels.get(mode) for p in pts[1:] if p.levels.get(mode) is not None]
                worst = max(later) if later else l0
                if worst != l0:
                    ch[mode] = (l0, worst)
            out[meth] = ch
        return out

    def to_csv(self) -> str:
        """Long-format CSV: one row per (ice time, method, mode)."""
        head = ("t_ice_min,method,feasible,trim_kind,gamma_deg,mode,eig_re,eig_im,wn_rad_s,zeta,"
                "period_s,tau_s,t_half_s,t_double_s,n_alpha_g_per_rad,cap,level,identified,note")
        lines = [head]
        for p in self.points:
            if not p.graded:
                lines.append(f"{p.t_ice_min:.6g},{p.method},False,{p.trim_kind},,,,,,,,,,,,,,,"
                             f"\"{p.binding or ''}: {(p.message or '').replace(chr(34), '')}\"")
                continue
            gam = "" if p.trim is None else f"{p.trim.gamma_deg:.6g}"
            for name, m in p.modes.items():
                lam = m.eigenvalues[0]
                lines.append(",".join([
                    f"{p.t_ice_min:.6g}", p.method, str(p.feasible), p.trim_kind, gam, name,
                    f"{lam.real:.10g}",
                    f"{lam.imag:.10g}", _fmt(m.wn_rad_s), _fmt(m.zeta), _fmt(m.period_s),
                    _fmt(m.tau_s), _fmt(m.t_half_s), _fmt(m.t_double_s),
                    _fmt(p.n_alpha_g_per_rad), _fmt(p.cap) if name == "short_period" else "",
                    _fmt(p.levels.get(name), "d"), str(m.identified),
                    f"\"{m.note.replace(chr(34), '')}\""]))
        return "\n".join(lines) + "\n"

    def to_markdown(self, times: Sequence[float] | None = None,
                    methods: Sequence[str] | None = None) -> str:
        """Side-by-side tables (one per mode: rows ice time, columns method) and the trends.

        Parameters
        ----------
        times
            Ice times [min] of the tables' rows (default all; the nearest computed time is
            shown). The trends always use all points.
        methods
            Columns (default all methods).
        """
        c = self.condition
        meths = tuple(methods) if methods is not None else self.methods
        for m in meths:
            if m not in self.methods:
                raise KeyError(f"no method {m!r}; valid: {', '.join(self.methods)}")
        out = [f"Exact AD linearization vs the thesis's small-perturbation pipeline: "
               f"{c.get('aircraft', '')}, {c.get('altitude_m', 0):g} m, "
               f"{c.get('speed_m_s', 0):g} m/s, {c.get('maneuver', '')}; MIL-F-8785C Class "
               f"{c.get('aircraft_class', '')}, Category {c.get('category', '')}.", "",
               "Methods: " + "; ".join(
                   [f"`{EXACT}` = casice's exact AD linearization of the nonlinear model"]
                   + [f"`{k}` = {v.label or k}" for k, v in self.options.items()
                      if k in meths]), ""]
        spec = {"short_period": ("wn_rad_s", "zeta", "wn [rad/s], zeta"),
                "phugoid": ("wn_rad_s", "zeta", "wn [rad/s], zeta"),
                "dutch_roll": ("wn_rad_s", "zeta", "wn [rad/s], zeta"),
                "roll": ("tau_s", None, "tau [s]"), "spiral": ("tau_s", None, "tau [s]")}
        all_t = np.array(self.ice_times_min)
        rows_t = (self.ice_times_min if times is None else
                  tuple(dict.fromkeys(float(all_t[np.argmin(np.abs(all_t - t))]) for t in times)))
        by = {(p.t_ice_min, p.method): p for p in self.points}
        if any(p.graded and not p.feasible for p in self.points):
            out += ["Trim: `level` = the requested trim; `descent -2.3 deg` = the modal study's "
                    f"fallback ({c.get('fallback', 'fallback')}) where the requested trim is "
                    "lost; `none` = neither exists.", ""]

        def trim_txt(p: MethodPoint) -> str:
            if not p.graded:
                return f"none ({p.binding})"
            if p.feasible or p.trim is None:
                return p.trim_kind
            word = p.trim_kind.replace("fallback-", "")
            return f"{word} {p.trim.gamma_deg:+.2f} deg"

        for mode, (a1, a2, what) in spec.items():
            out += [f"**{mode.replace('_', ' ')}** ({what}, Level)", "",
                    "| t_ice [min] | trim | " + " | ".join(meths) + " |",
                    "|---:|---|" + "---|" * len(meths)]
            for t in rows_t:
                cells = []
                for meth in meths:
                    p = by[(t, meth)]
                    if not p.graded:
                        cells.append("no trim")
                        continue
                    m = p.modes.get(mode)
                    if m is None:
                        cells.append("-")
                        continue
                    if a2 and m.kind == "real" and max(abs(z) for z in m.eigenvalues) < 1e-12:
                        txt = "neutral: two zero roots (level from rounding)"
                    elif a2 and m.kind == "real":  # an oscillation expected, real roots found
                        txt = "real roots " + ", ".join(f"{z.real:+.3g}" for z in m.eigenvalues)
                    else:
                        txt = _fmt(getattr(m, a1), ".4g") or "-"
                        if a2:
                            txt += ", " + (_fmt(getattr(m, a2), ".4f") or "-")
                    lvl = p.levels.get(mode)
                    txt += f" (L{lvl})" if lvl is not None else ""
                    if mode == "short_period" and p.cap is not None:
                        txt += f", CAP {p.cap:.3f}"
                    cells.append(txt)
                out.append(f"| {t:.4g} | {trim_txt(by[(t, EXACT)])} | " + " | ".join(cells)
                           + " |")
            out.append("")
        lasts = ["requested"]
        if any(p.graded and not p.feasible for p in self.of(EXACT)):
            lasts.append("graded")
        for last in lasts:
            out += self._trend_markdown(meths, last)
        return "\n".join(out)

    def _trend_markdown(self, meths: Sequence[str], last: str) -> list[str]:
        out: list[str] = []
        trends = self.trends(last)
        if trends:
            t0, t1 = trends[0]["t0_min"], trends[0]["t1_min"]
            what = ("last point of the requested trim" if last == "requested" else
                    "last graded point, fallback trims included")
            out += [f"**Relative change, first point to {what}** (t_ice {t0:.4g} -> "
                    f"{t1:.4g} min)", "",
                    "| parameter | " + " | ".join(meths) + " |",
                    "|---|" + "---:|" * len(meths)]
            for mode, attr, label, unit in MODAL_PARAMETERS:
                cells = []
                for meth in meths:
                    r = next((r for r in trends if r["method"] == meth and r["mode"] == mode
                              and r["parameter"] == attr), None)
                    rel = None if r is None else r["relative_change"]
                    cells.append("-" if rel is None else f"{100 * rel:+.2f} %")
                out.append(f"| {label} [{unit}] | " + " | ".join(cells) + " |")
            out.append("")
            worst = self.most_degraded_damping(last)
            out.append("Most degraded damping ratio: " + "; ".join(
                f"{k}: {m.replace('_', ' ')} ({100 * v:+.1f} %)" for k, (m, v) in worst.items()
                if k in meths))
            lc = self.level_changes(last)
            txt = "; ".join(f"{k}: " + (", ".join(f"{m.replace('_', ' ')} L{a} -> L{b}"
                                                  for m, (a, b) in v.items()) or "none")
                            for k, v in lc.items() if k in meths)
            out += ["", "Level changes: " + txt, ""]
        return out


def _resolve(variants: Sequence[str] | Mapping[str, SmallPerturbationOptions]
             ) -> dict[str, SmallPerturbationOptions]:
    if isinstance(variants, Mapping):
        out = dict(variants)
    else:
        out = {}
        for v in variants:
            if v not in VARIANTS:
                raise ValueError(f"unknown variant {v!r}; valid: {', '.join(VARIANTS)}")
            out[v] = VARIANTS[v]
    if EXACT in out:
        raise ValueError(f"{EXACT!r} is the exact method, not a variant name")
    for k, v in out.items():
        if not isinstance(v, SmallPerturbationOptions):
            raise ValueError(f"variant {k!r}: expected SmallPerturbationOptions, got {v!r}")
    return out


def compare_methods(model: Model, ice_times_min: Iterable[float],
                    variants: Sequence[str] | Mapping[str, SmallPerturbationOptions]
                    = DEFAULT_VARIANTS, *, altitude_m: float | None = None,
                    speed_m_s: float | None = None, maneuver: str = "level",
                    fallback: str | None = None, aircraft_class: str = "II-L",
                    category: str = "B", **condition: Any) -> MethodComparison:
    """The exact AD linearization and the thesis pipeline's variants at each ice time.

    The exact column is :func:`casice.analysis.modes_study.modes_vs_ice` at the given ice times; the
    variants reuse its trim points (one derivative table per point). Where the requested trim
    is lost (:class:`~casice.trimming.api.TrimError`) the modal study's fallback trim (default: the
    full-throttle descent at the same speed) is used by every method and labelled
    (``feasible=False``, ``trim_kind``); points where neither exists are kept, labelled with the
    binding limit.

    Parameters
    ----------
    model
        The casice model.
    ice_times_min
        Ice times [min], any list.
    variants
        :data:`VARIANTS` names, or a mapping name -> :class:`SmallPerturbationOptions`.
    altitude_m, speed_m_s
        Condition [m], [m/s]; default the aircraft's reference.
    maneuver, condition
        Passed to the trim.
    fallback
        The modal study's fallback (a name of :data:`casice.trimming.api.FALLBACKS`; "none" keeps
        the
        points past the loss of trim ungraded); default that of :func:`modes_vs_ice`.
    aircraft_class, category
        MIL-F-8785C class and flight-phase category.

    Returns
    -------
    MethodComparison
    """
    opts = _resolve(variants)
    times = [float(t) for t in ice_times_min]
    if fallback is not None:
        condition["fallback"] = fallback
    study = modes_vs_ice(model, altitude_m, speed_m_s, ice_times_min=times, maneuver=maneuver,
                         aircraft_class=aircraft_class, category=category, **condition)
    condition.pop("fallback", None)
    clean: dict[str, DimensionalDerivatives] = {}
    if any(o.frozen for o in opts.values()):
        c0 = study.condition
        feas0 = [pt for pt in study.points if pt.feasible and pt.t_ice_min == 0.0]
        if feas0:
            r0: TrimResult | None = feas0[0].trim
        else:
            try:
                r0 = Trimmer(model).solve(c0["altitude_m"], c0["speed_m_s"], 0.0, maneuver,
                                          **condition)
            except TrimError:
                r0 = None
        if r0 is None:
            raise TrimError("frozen derivatives need a clean trim, and there is none")
        tab0 = derivative_table(model, r0)
        for k, o in opts.items():
            if o.frozen:
                clean[k] = dimensional_derivatives(model, r0, replace(o, frozen=()), table=tab0)
    points: list[MethodPoint] = []
    for pt in study.points:
        points.append(_from_modal_point(pt))
        if not pt.graded:
            points += [MethodPoint(pt.t_ice_min, k, False, binding=pt.binding,
                                   message=pt.message, trim_kind="infeasible") for k in opts]
            continue
        assert pt.trim is not None
        tab = derivative_table(model, pt.trim)
        labels = {"feasible": pt.feasible, "binding": pt.binding, "message": pt.message,
                  "trim_kind": _kind(pt)}
        for k, o in opts.items():
            dd = dimensional_derivatives(model, pt.trim, o, table=tab, clean=clean.get(k))
            points.append(small_perturbation_point(dd, k, aircraft_class, category, pt.trim,
                                                   **labels))
    return MethodComparison(tuple(points), (EXACT, *opts), opts, dict(study.condition))


# --------------------------------------------------------------------------- decomposition
@dataclass(frozen=True)
class TermEffect:
    """Effect of one dimensional derivative of a variant on one modal parameter's trend.

    Attributes
    ----------
    term : str
        Dimensional derivative swapped (:data:`LON_TERMS` / :data:`LAT_TERMS` name).
    mode, parameter, label, unit : str
        The modal parameter (see :data:`casice.linear.linearize.MODAL_PARAMETERS`).
    t0_min, t1_min : float
        First and last ice time [min].
    base_t0, base_t1 : float or None
        The parameter of the base model at t0 and t1.
    swapped_t0, swapped_t1 : float or None
        The same with this one term taken from the variant at every ice time.
    base_change, swapped_change : float or None
        Relative change t0 -> t1, (p1 - p0)/|p0|, of the base and the swapped model.
    """

    term: str
    mode: str
    parameter: str
    label: str
    unit: str
    t0_min: float
    t1_min: float
    base_t0: float | None
    base_t1: float | None
    swapped_t0: float | None
    swapped_t1: float | None
    base_change: float | None
    swapped_change: float | None

    @property
    def trend_shift(self) -> float | None:
        """swapped_change - base_change: how much this term alone moves the trend."""
        if self.base_change is None or self.swapped_change is None:
            return None
        return self.swapped_change - self.base_change


@dataclass(frozen=True)
class TermDecomposition:
    """Term-by-term decomposition of the trend difference between two methods.

    Attributes
    ----------
    base, variant : str
        The method the terms are swapped into, and the one they come from.
    effects : tuple of TermEffect
        One per (term, modal parameter) where the two methods' term differs.
    all_swapped : dict
        (mode, parameter) -> relative change t0 -> t1 of the variant itself.
    kind : str
        "swap" (:func:`term_decomposition`) or "freeze" (:func:`trend_attribution`).
    """

    base: str
    variant: str
    effects: tuple[TermEffect, ...]
    all_swapped: dict[tuple[str, str], float | None]
    kind: str = "swap"

    def dominant(self, mode: str, parameter: str, n: int = 3) -> list[TermEffect]:
        """The ``n`` terms that move one parameter's trend most (largest |trend_shift|)."""
        eff = [e for e in self.effects if e.mode == mode and e.parameter == parameter
               and e.trend_shift is not None]
        return sorted(eff, key=lambda e: -abs(e.trend_shift or 0.0))[:n]

    def to_csv(self) -> str:
        """CSV: term, mode, parameter, t0, t1, base and swapped values and changes, shift."""
        lines = ["term,mode,parameter,t0_min,t1_min,base_t0,base_t1,swapped_t0,swapped_t1,"
                 "base_change,swapped_change,trend_shift"]
        for e in self.effects:
            lines.append(",".join([e.term, e.mode, e.parameter, f"{e.t0_min:.6g}",
                                   f"{e.t1_min:.6g}"] + [_fmt(v) for v in (
                                       e.base_t0, e.base_t1, e.swapped_t0, e.swapped_t1,
                                       e.base_change, e.swapped_change, e.trend_shift)]))
        return "\n".join(lines) + "\n"

    def to_markdown(self, min_shift: float = 1e-3) -> str:
        """Per modal parameter: the terms whose swap moves its trend by more than ``min_shift``
        (relative change, e.g. 1e-3 = 0.1 percentage point)."""
        if self.kind == "freeze":
            head = (f"Trend attribution: each dimensional derivative of `{self.base}` held alone "
                    "at its clean value; the relative change of the modal parameter between the "
                    "first and last ice time, as is vs with that term frozen (the "
                    "shift is minus the term's contribution to the trend).")
        else:
            head = (f"Term-by-term decomposition: each dimensional derivative of "
                    f"`{self.variant}` swapped alone into `{self.base}` at the first and last "
                    "ice time; the relative change of the modal parameter between them, "
                    "base vs swapped.")
        out = [head, ""]
        for mode, attr, label, unit in MODAL_PARAMETERS:
            eff = [e for e in self.effects if e.mode == mode and e.parameter == attr]
            if not eff:
                continue
            e0 = eff[0]
            full = self.all_swapped.get((mode, attr))
            base = "-" if e0.base_change is None else f"{100 * e0.base_change:+.2f} %"
            var = "-" if full is None else f"{100 * full:+.2f} %"
            out += [f"**{label}** [{unit}]: `{self.base}` {base}, `{self.variant}` {var}", "",
                    f"| term {'held at clean' if self.kind == 'freeze' else 'swapped'} | "
                    "value t0 -> t1 | change | shift of the trend |",
                    "|---|---:|---:|---:|"]
            big = [e for e in eff if e.trend_shift is not None and abs(e.trend_shift) >= min_shift]
            for e in sorted(big, key=lambda e: -abs(e.trend_shift or 0.0)):
                out.append(f"| {e.term} | {_fmt(e.swapped_t0, '.4g')} -> "
                           f"{_fmt(e.swapped_t1, '.4g')} | {100 * (e.swapped_change or 0):+.2f} % "
                           f"| {100 * (e.trend_shift or 0):+.2f} pp |")
            if not big:
                out.append(f"| (no single term moves it by {100 * min_shift:g} pp or more) | | | |")
            out.append("")
        return "\n".join(out)


def _params(dd: DimensionalDerivatives) -> dict[tuple[str, str], float | None]:
    modes = {**longitudinal_modes(dd.A_lon, V_ref_m_s=dd.V_m_s), **lateral_modes(dd.A_lat)}
    out = {}
    for mode, attr, _, _ in MODAL_PARAMETERS:
        m = modes.get(mode)
        out[(mode, attr)] = None if m is None else getattr(m, attr)
    return out


def _rel(a: float | None, b: float | None) -> float | None:
    return (b - a) / abs(a) if (a is not None and b is not None and a != 0) else None


def _decompose(base: str, variant: str, t0: float, t1: float,
               b0: DimensionalDerivatives, b1: DimensionalDerivatives,
               v0: DimensionalDerivatives, v1: DimensionalDerivatives,
               rtol: float) -> TermDecomposition:
    """Swap each differing term of (v0, v1) into (b0, b1), one at a time."""
    base_par = [_params(b0), _params(b1)]
    var_par = [_params(v0), _params(v1)]
    effects = []
    names = [f.name for f in fields(DimensionalDerivatives)
             if f.name in {n for n, _ in LON_TERMS + LAT_TERMS}]
    for term in names:
        if all(abs(getattr(a, term) - getattr(b, term))
               <= rtol * max(abs(getattr(a, term)), abs(getattr(b, term)))
               for a, b in ((b0, v0), (b1, v1))):
            continue
        sw = [_params(replace(b, **{term: getattr(v, term)})) for b, v in ((b0, v0), (b1, v1))]
        for mode, attr, label, unit in MODAL_PARAMETERS:
            k = (mode, attr)
            effects.append(TermEffect(
                term, mode, attr, label, unit, t0, t1, base_par[0][k], base_par[1][k],
                sw[0][k], sw[1][k], _rel(base_par[0][k], base_par[1][k]),
                _rel(sw[0][k], sw[1][k])))
    allsw = {(m, a): _rel(var_par[0][(m, a)], var_par[1][(m, a)])
             for m, a, _, _ in MODAL_PARAMETERS}
    return TermDecomposition(base, variant, tuple(effects), allsw,
                             "freeze" if v0 is v1 else "swap")


def _ends(comparison: MethodComparison, name: str, last: str
          ) -> tuple[MethodPoint, MethodPoint]:
    if name == EXACT or name not in comparison.methods:
        raise ValueError(f"{name!r} must be a small-perturbation variant of the comparison "
                         f"({', '.join(m for m in comparison.methods if m != EXACT)})")
    pts = comparison._window(name, last)
    if len(pts) < 2:
        raise ValueError(f"{name!r}: need at least two {last} ice times")
    return pts[0], pts[-1]


def term_decomposition(comparison: MethodComparison, variant: str, base: str = "exact_form",
                       *, last: str = "requested", rtol: float = 1e-12) -> TermDecomposition:
    """Swap one dimensional derivative at a time from ``variant`` into ``base``.

    Both methods must be small-perturbation variants of the comparison ("exact_form" reproduces
    the exact linearization, so it stands for the exact model). For every term that differs
    (relative difference above ``rtol`` at the first or last ice time), the base model
    with that one term replaced gives each modal parameter's trend, first to last feasible
    point.

    Parameters
    ----------
    comparison
        Result of :func:`compare_methods` with both methods.
    variant, base
        Variant names.
    last
        "requested" (the last point of the requested trim) or "graded" (the last graded point,
        fallback trims included).
    rtol
        Terms equal to this relative tolerance at both ends are skipped.

    Returns
    -------
    TermDecomposition
    """
    b0, b1 = _ends(comparison, base, last)
    v0, v1 = _ends(comparison, variant, last)
    if (b0.t_ice_min, b1.t_ice_min) != (v0.t_ice_min, v1.t_ice_min):
        raise ValueError("the two methods have different ice times")
    dd = [p.derivatives for p in (b0, b1, v0, v1)]
    assert all(d is not None for d in dd)
    return _decompose(base, variant, b0.t_ice_min, b1.t_ice_min, *dd, rtol)  # type: ignore[arg-type]


def trend_attribution(comparison: MethodComparison, method: str = "exact_form", *,
                      last: str = "requested", rtol: float = 1e-12) -> TermDecomposition:
    """Which terms make a method's trends: each term held at its clean value, one at a time.

    The method's model at the last ice time with one dimensional derivative put back
    to its value at the first ice time; the resulting change of each modal parameter
    (first to last point) against the method's own change says how much of the trend comes
    from that term's ice dependence. With "exact_form" (= the exact model) this explains the
    exact trends; a pipeline that misses a term's ice dependence misses its share.

    Parameters
    ----------
    comparison
        Result of :func:`compare_methods`.
    method
        A small-perturbation variant of the comparison.
    last
        As in :func:`term_decomposition`.
    rtol
        Terms that do not change with ice (to this relative tolerance) are skipped.

    Returns
    -------
    TermDecomposition
        ``variant`` is ``"<method> frozen at clean"``; ``trend_shift`` of a term = the share of
        the trend it removes (negative of its contribution).
    """
    p0, p1 = _ends(comparison, method, last)
    d0, d1 = p0.derivatives, p1.derivatives
    assert d0 is not None and d1 is not None
    return _decompose(method, f"{method} frozen at clean", p0.t_ice_min, p1.t_ice_min,
                      d0, d1, d0, d0, rtol)
