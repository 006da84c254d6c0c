"""Textbook linear models: the TU Delft lecture-notes symmetric and asymmetric equations of motion.

The equations are the linearized equations of motion in stability axes, in matrix form, of
Mulder et al., *Flight Dynamics* lecture notes (TU Delft AE3202 / AE3212-I), as the AE3212-II
flight-dynamics assignment (Cit_par handout) uses them (cross-checked against public assignment
code, e.g. ashokolarov/Citation-sim general/model.py, and against the lecture notes' Ce500 example
eigenvalues, which the builders reproduce to their printed digits). Symmetric (states û = u/V,
alpha, theta, q c/V; Dc = (c/V) d/dt)::

    | CXu - 2 mu_c Dc   CXa + CXadot Dc               CZ0    CXq            | | û     |
    | CZu               CZa + (CZadot - 2 mu_c) Dc    -CX0   CZq + 2 mu_c   | | alpha |  = -B de
    | 0                 0                              -Dc    1              | | theta |
    | Cmu               Cma + Cmadot Dc               0      Cmq - 2 mu_c KY2 Dc | | qc/V |

asymmetric (states beta, phi, p b/2V, r b/2V; Db = (b/V) d/dt)::

    | CYb + (CYbdot - 2 mu_b) Db   CL       CYp                   CYr - 4 mu_b          |
    | 0                            -Db/2    1                     0                     |
    | Clb                          0        Clp - 4 mu_b KX2 Db   Clr + 4 mu_b KXZ Db   |
    | Cnb + Cnbdot Db              0        Cnp + 4 mu_b KXZ Db   Cnr - 4 mu_b KZ2 Db   |

with mu_c = m/(rho S c), mu_b = m/(rho S b), KX2 = Ix/(m b^2), KY2 = Iy/(m c^2),
KZ2 = Iz/(m b^2), KXZ = Jxz/(m b^2) (stability axes), CX0 = W sin(gamma0)/(q̄S),
CZ0 = -W cos(gamma0)/(q̄S), and CL in the asymmetric matrix the weight term W cos(gamma0)/(q̄S)
(the lift coefficient in level flight without a thrust component along z). The CXadot Dc entry
is not in the lecture notes' matrix: it is added here for models that have it (default 0).
Written ``C1 xdot + C2 x + C3 u = 0``, so ``A = -C1^-1 C2``, ``B = -C1^-1 C3`` [1/s].

Builders: :func:`handout_model` puts the aircraft file's TU Delft derivatives (the Cit_par
handout for the Citation II, lecture-notes Table 5-1 for the Ce500) at a casice trim condition;
:func:`emergent_model` uses casice's own derivatives from :func:`casice.linear.derivatives.
derivative_table` (thrust speed terms added); :func:`nominal_modes` compares them with the exact
linearization and the flight-test eigenmotions
(`casice/data/validation/citation2_flight_test.toml`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from typing import Any

import numpy as np

from ..hq.grading import Mode, lateral_modes, longitudinal_modes
from ..io.tomlio import read_toml
from ..linear.derivatives import derivative_table
from ..linear.linearize import linearize
from ..linear.small_perturbation import stability_axis_inertia, thrust_speed_derivative
from ..model.atmosphere import G0_M_S2
from ..model.symbolic_model import Model
from ..trimming.api import TrimError, Trimmer, TrimResult

__all__ = [
    "AsymmetricDerivatives",
    "NominalModes",
    "SymmetricDerivatives",
    "TextbookCondition",
    "TextbookModel",
    "asymmetric_matrices",
    "emergent_model",
    "flight_test_data",
    "handout_derivatives",
    "handout_model",
    "lateral_to_casice",
    "longitudinal_to_casice",
    "nominal_modes",
    "symmetric_matrices",
]


@dataclass(frozen=True)
class SymmetricDerivatives:
    """TU Delft symmetric derivatives (stability axes; per u/V, rad, q c/V, alpha_dot c/V).

    ``CX0``, ``CZ0`` are the weight terms of the condition; the speed derivatives contain the
    dynamic-pressure terms and the thrust (CXu = -2 CD for speed-independent thrust).
    """

    CX0: float
    CXu: float
    CXa: float
    CXq: float
    CZ0: float
    CZu: float
    CZa: float
    CZadot: float
    CZq: float
    Cmu: float
    Cma: float
    Cmadot: float
    Cmq: float
    CXadot: float = 0.0
    CXde: float = 0.0
    CZde: float = 0.0
    Cmde: float = 0.0


@dataclass(frozen=True)
class AsymmetricDerivatives:
    """TU Delft asymmetric derivatives (stability axes; per rad, p b/2V, r b/2V, beta_dot b/V).

    ``CL`` is the weight term W cos(gamma0)/(q̄S) of the condition.
    """

    CL: float
    CYb: float
    CYp: float
    CYr: float
    Clb: float
    Clp: float
    Clr: float
    Cnb: float
    Cnp: float
    Cnr: float
    CYbdot: float = 0.0
    Cnbdot: float = 0.0
    CYda: float = 0.0
    CYdr: float = 0.0
    Clda: float = 0.0
    Cldr: float = 0.0
    Cnda: float = 0.0
    Cndr: float = 0.0


@dataclass(frozen=True)
class TextbookCondition:
    """Flight condition and mass properties of a textbook model (SI; stability-axis inertia).

    Attributes
    ----------
    V_m_s, rho_kg_m3, mass_kg : float
        Airspeed [m/s], density [kg/m^3], mass [kg].
    S_m2, c_m, b_m : float
        Wing area [m^2], chord [m], span [m].
    KX2, KY2, KZ2, KXZ : float
        Radii of gyration squared [-], stability axes.
    gamma0_rad : float
        Flight-path angle [rad] (0: level).
    """

    V_m_s: float
    rho_kg_m3: float
    mass_kg: float
    S_m2: float
    c_m: float
    b_m: float
    KX2: float
    KY2: float
    KZ2: float
    KXZ: float
    gamma0_rad: float = 0.0

    @property
    def mu_c(self) -> float:
        """m/(rho S c) [-]."""
        return self.mass_kg / (self.rho_kg_m3 * self.S_m2 * self.c_m)

    @property
    def mu_b(self) -> float:
        """m/(rho S b) [-]."""
        return self.mass_kg / (self.rho_kg_m3 * self.S_m2 * self.b_m)

    @property
    def weight_coefficient(self) -> float:
        """W/(q̄S) [-]."""
        return self.mass_kg * G0_M_S2 / (0.5 * self.rho_kg_m3 * self.V_m_s**2 * self.S_m2)


def symmetric_matrices(d: SymmetricDerivatives, cond: TextbookCondition
                       ) -> tuple[np.ndarray, np.ndarray]:
    """A (4x4) [1/s] and B (4x1) [1/s per rad] of the symmetric equations.

    States (û [-], alpha [rad], theta [rad], q c/V [-]); input elevator [rad].
    """
    mc, Dc = cond.mu_c, cond.c_m / cond.V_m_s
    C1 = np.array([[-2 * mc * Dc, d.CXadot * Dc, 0, 0],
                   [0, (d.CZadot - 2 * mc) * Dc, 0, 0],
                   [0, 0, -Dc, 0],
                   [0, d.Cmadot * Dc, 0, -2 * mc * cond.KY2 * Dc]])
    C2 = np.array([[d.CXu, d.CXa, d.CZ0, d.CXq],
                   [d.CZu, d.CZa, -d.CX0, d.CZq + 2 * mc],
                   [0, 0, 0, 1],
                   [d.Cmu, d.Cma, 0, d.Cmq]])
    C3 = np.array([[d.CXde], [d.CZde], [0.0], [d.Cmde]])
    return -np.linalg.solve(C1, C2), -np.linalg.solve(C1, C3)


def asymmetric_matrices(d: AsymmetricDerivatives, cond: TextbookCondition
                        ) -> tuple[np.ndarray, np.ndarray]:
    """A (4x4) [1/s] and B (4x2) [1/s per rad] of the asymmetric equations.

    States (beta [rad], phi [rad], p b/2V [-], r b/2V [-]); inputs aileron, rudder [rad] in the
    data's own sign convention.
    """
    mb, Db = cond.mu_b, cond.b_m / cond.V_m_s
    C1 = np.array([[(d.CYbdot - 2 * mb) * Db, 0, 0, 0],
                   [0, -0.5 * Db, 0, 0],
                   [0, 0, -4 * mb * cond.KX2 * Db, 4 * mb * cond.KXZ * Db],
                   [d.Cnbdot * Db, 0, 4 * mb * cond.KXZ * Db, -4 * mb * cond.KZ2 * Db]])
    C2 = np.array([[d.CYb, d.CL, d.CYp, d.CYr - 4 * mb],
                   [0, 0, 1, 0],
                   [d.Clb, 0, d.Clp, d.Clr],
                   [d.Cnb, 0, d.Cnp, d.Cnr]])
    C3 = np.array([[d.CYda, d.CYdr], [0, 0], [d.Clda, d.Cldr], [d.Cnda, d.Cndr]])
    return -np.linalg.solve(C1, C2), -np.linalg.solve(C1, C3)


def longitudinal_to_casice(A: np.ndarray, V_m_s: float, c_m: float) -> np.ndarray:
    """Symmetric A in casice's states (V [m/s], alpha, q [rad/s], theta): x_c = T x_t."""
    T = np.zeros((4, 4))
    T[0, 0], T[1, 1], T[2, 3], T[3, 2] = V_m_s, 1.0, V_m_s / c_m, 1.0
    return T @ A @ np.linalg.inv(T)


def lateral_to_casice(A: np.ndarray, V_m_s: float, b_m: float) -> np.ndarray:
    """Asymmetric A in casice's states (beta, p [rad/s], r [rad/s], phi): x_c = T x_t."""
    T = np.zeros((4, 4))
    T[0, 0], T[1, 2], T[2, 3], T[3, 1] = 1.0, 2 * V_m_s / b_m, 2 * V_m_s / b_m, 1.0
    return T @ A @ np.linalg.inv(T)


@dataclass(frozen=True)
class TextbookModel:
    """A symmetric and an asymmetric textbook model at one condition, and their modes.

    Attributes
    ----------
    condition : TextbookCondition
    symmetric : SymmetricDerivatives
    asymmetric : AsymmetricDerivatives
    source : str
        Where the derivatives come from.
    A_sym, A_asym : ndarray
        State matrices in the textbook states [1/s].
    A_lon, A_lat : ndarray
        The same in casice's states (V, alpha, q, theta) and (beta, p, r, phi).
    """

    condition: TextbookCondition
    symmetric: SymmetricDerivatives
    asymmetric: AsymmetricDerivatives
    source: str = ""
    A_sym: np.ndarray = field(init=False, repr=False, compare=False)
    A_asym: np.ndarray = field(init=False, repr=False, compare=False)
    A_lon: np.ndarray = field(init=False, repr=False, compare=False)
    A_lat: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        c = self.condition
        a_s = symmetric_matrices(self.symmetric, c)[0]
        a_a = asymmetric_matrices(self.asymmetric, c)[0]
        object.__setattr__(self, "A_sym", a_s)
        object.__setattr__(self, "A_asym", a_a)
        object.__setattr__(self, "A_lon", longitudinal_to_casice(a_s, c.V_m_s, c.c_m))
        object.__setattr__(self, "A_lat", lateral_to_casice(a_a, c.V_m_s, c.b_m))

    def modes(self) -> dict[str, Mode]:
        """Short period, phugoid, Dutch roll, roll, spiral (casice.hq identification)."""
        return {**longitudinal_modes(self.A_lon, V_ref_m_s=self.condition.V_m_s),
                **lateral_modes(self.A_lat)}


# --------------------------------------------------------------------------- builders
@cache
def _aircraft_toml(name: str) -> dict[str, Any]:
    path = resources.files("casice") / "data" / "aircraft" / f"{name}.toml"
    if not path.is_file():
        raise ValueError(f"no shipped aircraft {name!r}")
    return read_toml(path)


def handout_derivatives(aircraft: str = "citation2") -> dict[str, float]:
    """The TU Delft-convention derivatives of a shipped aircraft file, as written there.

    ``[derivatives]`` and ``[check_derivatives]`` merged (for the Citation II the latter holds
    the handout's CXu = -0.095, CXa = +0.47966, CZu, CZa, Cmu, which casice does not fly but
    which the handout's own textbook model uses).

    Parameters
    ----------
    aircraft
        Shipped aircraft name with ``derivative_convention = "tudelft"``.
    """
    data = _aircraft_toml(aircraft)
    if data.get("meta", {}).get("derivative_convention") != "tudelft":
        raise ValueError(f"aircraft {aircraft!r} is not written in the TU Delft convention")
    out = {k: float(v) for k, v in data.get("derivatives", {}).items()}
    out.update({k: float(v) for k, v in data.get("check_derivatives", {}).items()})
    return out


def _condition(model: Model, trim: TrimResult | tuple[Any, Any, Any], inertia: str
               ) -> tuple[TextbookCondition, float]:
    """Condition at a casice trim, and q̄ [Pa]."""
    x, u, p = model.point(trim)
    ac = model.aircraft
    y = model.outputs(x, u, p)
    V, mass = float(x[0]), float(p[1])
    rho = 2.0 * y["qbar_Pa"] / V**2
    b, c = ac.b_m, ac.c_m
    if inertia == "handout":
        m = _aircraft_toml(ac.name)["mass"]
        kx2, ky2, kz2, kxz = (float(m[k]) for k in ("KX2", "KY2", "KZ2", "KXZ"))
    elif inertia == "stability":
        ixx, iyy, izz, ixz = stability_axis_inertia(model, (x, u, p), "stability")
        kx2, ky2, kz2, kxz = (ixx / (mass * b * b), iyy / (mass * c * c), izz / (mass * b * b),
                              ixz / (mass * b * b))
    else:
        raise ValueError(f"inertia = {inertia!r}; valid: stability, handout")
    cond = TextbookCondition(V, rho, mass, ac.S_m2, c, b, kx2, ky2, kz2, kxz,
                             float(y["gamma"]))
    return cond, float(y["qbar_Pa"])


def _weights(cond: TextbookCondition) -> tuple[float, float]:
    w = cond.weight_coefficient
    return w * math.sin(cond.gamma0_rad), -w * math.cos(cond.gamma0_rad)


def handout_model(model: Model, trim: TrimResult | tuple[Any, Any, Any], *,
                  inertia: str = "stability") -> TextbookModel:
    """The textbook model with the aircraft file's TU Delft derivatives at a casice trim.

    Parameters
    ----------
    model
        A casice model of a shipped TU Delft-convention aircraft (citation2, ce500).
    trim
        The condition: speed, density, mass, flight-path angle and (for ``inertia =
        "stability"``) alpha are taken from it.
    inertia
        "stability": the radii of gyration of casice's inertia tensor rotated to the trim's
        stability axes (what casice flies; the body-axis tensor is the file's K values,
        rotated from stability axes at ``inertia_alpha_deg`` when the file declares
        ``inertia_axes = "stability"``, as citation2 does); "handout": the file's KX2, KY2,
        KZ2, KXZ as stability-axis values at the trim, unrotated, as the handout's own model
        uses them.

    Returns
    -------
    TextbookModel
        The symmetric part uses the file's (handout) CXu, CXa, CZu, CZa, Cma, ... as given.
    """
    cond, _ = _condition(model, trim, inertia)
    d = handout_derivatives(model.aircraft.name)
    CX0, CZ0 = _weights(cond)

    def g(k: str) -> float:
        return d.get(k, 0.0)

    sym = SymmetricDerivatives(CX0, g("CXu"), g("CXa"), g("CXq"), CZ0, g("CZu"), g("CZa"),
                               g("CZadot"), g("CZq"), g("Cmu"), g("Cma"), g("Cmadot"), g("Cmq"),
                               g("CXadot"), g("CXde"), g("CZde"), g("Cmde"))
    asym = AsymmetricDerivatives(-CZ0, g("CYb"), g("CYp"), g("CYr"), g("Clb"), g("Clp"),
                                 g("Clr"), g("Cnb"), g("Cnp"), g("Cnr"), g("CYbdot"),
                                 g("Cnbdot"), g("CYda"), g("CYdr"), g("Clda"), g("Cldr"),
                                 g("Cnda"), g("Cndr"))
    return TextbookModel(cond, sym, asym, f"{model.aircraft.name} file derivatives (TU Delft "
                                          f"convention), inertia {inertia}")


def emergent_model(model: Model, trim: TrimResult | tuple[Any, Any, Any], *,
                   column: str = "ad", thrust: bool = True, cx_alphadot: bool = True,
                   inertia: str = "stability") -> TextbookModel:
    """The textbook model with casice's own derivatives at a trim (the emergent CXu, CXa, ...).

    Parameters
    ----------
    model
        The casice model.
    trim
        The trim point.
    column
        Derivative-table column: "ad", "gradient" or "lookup".
    thrust
        Add the thrust speed terms to CXu, CZu, Cmu (V dT/dV/(q̄S) along the body x-axis, at
        alpha0 from the stability x-axis; the table is aerodynamic only).
    cx_alphadot
        Keep CX_alphadot (not in the lecture notes' matrix).
    inertia
        As in :func:`handout_model`.

    Returns
    -------
    TextbookModel
    """
    x, u, p = model.point(trim)
    cond, qbar = _condition(model, (x, u, p), inertia)
    tab = derivative_table(model, (x, u, p))
    ac = model.aircraft

    def d(n: str) -> float:
        return float(getattr(tab[n], column))

    def pair(n: str, sign: float = 1.0) -> float:
        return d(f"{n}_L") + sign * d(f"{n}_R")

    qS = qbar * ac.S_m2
    V, a0 = float(x[0]), float(x[1])
    tx = tz = tm = 0.0
    if thrust:
        T_V = thrust_speed_derivative(model, (x, u, p))
        thr = np.array([u[5], u[6]])
        z_T = float(np.dot(thr, [e.z_m for e in ac.engines]) / thr.sum()) if thr.sum() else 0.0
        tx, tz = V * T_V * math.cos(a0) / qS, -V * T_V * math.sin(a0) / qS
        tm = V * T_V * z_T / (qS * ac.c_m)
    CX0, CZ0 = _weights(cond)
    sym = SymmetricDerivatives(
        CX0, d("CX_u") + tx, d("CX_alpha"), d("CX_q"), CZ0, d("CZ_u") + tz, d("CZ_alpha"),
        d("CZ_alphadot"), d("CZ_q"), d("Cm_u") + tm, d("Cm_alpha"), d("Cm_alphadot"), d("Cm_q"),
        d("CX_alphadot") if cx_alphadot else 0.0, pair("CX_de"), pair("CZ_de"), pair("Cm_de"))
    # aileron: casice's d/d(da_L) - d/d(da_R) is per positive (right-rolling) aileron
    asym = AsymmetricDerivatives(
        -CZ0, d("CY_beta"), d("CY_p"), d("CY_r"), d("Cl_beta"), d("Cl_p"), d("Cl_r"),
        d("Cn_beta"), d("Cn_p"), d("Cn_r"), d("CY_betadot"), d("Cn_betadot"),
        pair("CY_da", -1.0), d("CY_dr"), pair("Cl_da", -1.0), d("Cl_dr"), pair("Cn_da", -1.0),
        d("Cn_dr"))
    return TextbookModel(cond, sym, asym, f"casice emergent derivatives ({column} column"
                                          f"{', thrust terms' if thrust else ''}), inertia "
                                          f"{inertia}")


# --------------------------------------------------------------------------- nominal modes
@cache
def flight_test_data() -> dict[str, Any]:
    """The packaged Citation II flight-test eigenmotions (casice/data/validation)."""
    path = resources.files("casice") / "data" / "validation" / "citation2_flight_test.toml"
    return read_toml(path)


def _mode_summary(m: Mode | None) -> dict[str, float | None]:
    if m is None:
        return {}
    return {"wn_rad_s": m.wn_rad_s, "zeta": m.zeta, "period_s": m.period_s,
            "t_half_s": m.t_half_s, "tau_s": m.tau_s, "re": m.eigenvalues[0].real,
            "im": m.eigenvalues[0].imag}


@dataclass(frozen=True)
class NominalModes:
    """Clean modes of casice beside the textbook models and the flight test.

    Attributes
    ----------
    condition : dict
        The thesis condition (altitude, speed, t_ice = 0) of the first three columns.
    columns : dict of str to dict of str to Mode
        Column -> modes: "exact" (casice AD), "textbook_emergent" (lecture-notes equations with
        casice's own AD derivatives), "textbook_handout" (with the file's derivatives and
        casice's stability-axis inertia), "textbook_handout_K" (the file's derivatives and
        its K values as stability-axis values).
    flight_test : list of dict
        Per measured quantity: mode, quantity, measured value, casice's value at the 2020
        eigenmotion condition of that mode and at the thesis condition.
    """

    condition: dict[str, Any]
    columns: dict[str, dict[str, Mode]]
    flight_test: list[dict[str, Any]]

    def agreement(self, a: str = "exact", b: str = "textbook_emergent"
                  ) -> dict[str, dict[str, float]]:
        """Relative differences (b - a)/|a| of wn, zeta (oscillatory) and tau (real) per mode."""
        out: dict[str, dict[str, float]] = {}
        for name, ma in self.columns[a].items():
            mb = self.columns[b].get(name)
            if mb is None:
                continue
            d = {}
            for k in ("wn_rad_s", "zeta", "tau_s"):
                va, vb = getattr(ma, k), getattr(mb, k)
                if va is not None and vb is not None and va != 0:
                    d[k] = (vb - va) / abs(va)
            out[name] = d
        return out

    def to_markdown(self) -> str:
        """The nominal-modes section: a table of the columns, the agreement, the flight test."""
        c = self.condition
        cols = list(self.columns)
        out = [f"Clean modes at {c['altitude_m']:g} m, {c['speed_m_s']:g} m/s "
               f"(alpha {c['alpha_deg']:.3f} deg, mass {c['mass_kg']:.0f} kg).", "",
               "| mode | quantity | " + " | ".join(cols) + " |",
               "|---|---|" + "---:|" * len(cols)]
        for name in ("short_period", "phugoid", "dutch_roll", "roll", "spiral"):
            for k, lab in (("wn_rad_s", "wn [rad/s]"), ("zeta", "zeta [-]"), ("tau_s", "tau [s]")):
                vals = [getattr(self.columns[col].get(name), k, None) for col in cols]
                if all(v is None for v in vals):
                    continue
                out.append(f"| {name.replace('_', ' ')} | {lab} | "
                           + " | ".join("-" if v is None else f"{v:.5g}" for v in vals) + " |")
        out.append("")
        for b in cols[1:]:
            ag = self.agreement("exact", b)
            worst = max((abs(v) for d in ag.values() for v in d.values()), default=0.0)
            out.append(f"`{b}` vs `exact`: largest relative difference {100 * worst:.3g} % ("
                       + "; ".join(f"{m.replace('_', ' ')} " + ", ".join(
                           f"{k.split('_')[0]} {100 * v:+.3g} %" for k, v in d.items())
                           for m, d in ag.items()) + ")")
        out += ["", "Flight test (2023 reference flight, conditions not printed; casice trimmed "
                    "level at the 2020 reference flight's start condition of the same motion):",
                "", "| mode | quantity | measured | casice (2020 condition) | casice (thesis "
                    "condition) | condition used |", "|---|---|---:|---:|---:|---|"]
        for r in self.flight_test:
            out.append(f"| {r['mode'].replace('_', ' ')} | {r['quantity']} | "
                       f"{r['measured']:.3g} | {_f(r['casice'])} | {_f(r['casice_thesis'])} | "
                       f"{r['condition']} |")
        return "\n".join(out) + "\n"


def _f(v: float | None) -> str:
    return "-" if v is None else f"{v:.3g}"


def nominal_modes(model: Model | None = None, altitude_m: float | None = None,
                  speed_m_s: float | None = None) -> NominalModes:
    """Clean Citation II modes: exact vs textbook models vs flight test.

    Parameters
    ----------
    model
        A casice model of the Citation II (default: ``build_model("citation2", "nominal")``);
        its clean (t_ice = 0) condition is used.
    altitude_m, speed_m_s
        Condition [m], [m/s]; default the aircraft's reference (the thesis condition).

    Returns
    -------
    NominalModes
    """
    if model is None:
        from ..model.symbolic_model import build_model

        model = build_model("citation2", icing="nominal")
    ref = model.aircraft.reference
    h = float(altitude_m if altitude_m is not None else ref.get("h_m", 4450.0))
    V = float(speed_m_s if speed_m_s is not None else ref.get("V_m_s", 125.0))
    tr = Trimmer(model)
    r = tr.solve(h, V, 0.0)
    lm = linearize(model, r)
    cols = {"exact": {**longitudinal_modes(lm.A_lon, V_ref_m_s=V), **lateral_modes(lm.A_lat)},
            "textbook_emergent": emergent_model(model, r).modes(),
            "textbook_handout": handout_model(model, r).modes(),
            "textbook_handout_K": handout_model(model, r, inertia="handout").modes()}
    ft = flight_test_data()
    meas, c20 = ft["measured"], ft["conditions_2020"]

    def at(motion: str) -> tuple[dict[str, Mode] | None, str]:
        i = c20["order"].index(motion)
        hp, v, m = c20["hp_m"][i], c20["V_TAS_m_s"][i], c20["mass_kg"][i]
        try:
            rr = tr.solve(hp, v, 0.0, mass_kg=m)
        except TrimError:
            return None, f"{hp:.0f} m, {v:.1f} m/s, {m:.0f} kg: no trim"
        ll = linearize(model, rr)
        return ({**longitudinal_modes(ll.A_lon, V_ref_m_s=v), **lateral_modes(ll.A_lat)},
                f"{hp:.0f} m, {v:.1f} m/s, {m:.0f} kg")

    rows = []
    for mode, motion, qty, key, attr in (
            ("phugoid", "phugoid", "period [s]", "phugoid_P_s", "period_s"),
            ("phugoid", "phugoid", "time to half [s]", "phugoid_T_half_s", "t_half_s"),
            ("dutch_roll", "dutch_roll", "period [s]", "dutch_roll_P_s", "period_s"),
            ("dutch_roll", "dutch_roll", "time to half [s]", "dutch_roll_T_half_s", "t_half_s"),
            ("spiral", "spiral", "time constant [s]", "spiral_tau_s", "tau_s")):
        modes, cond_txt = at(motion)
        mc = None if modes is None else getattr(modes.get(mode), attr, None)
        rows.append({"mode": mode, "quantity": qty, "measured": float(meas[key]), "casice": mc,
                     "casice_thesis": getattr(cols["exact"].get(mode), attr, None),
                     "condition": cond_txt})
    cond = {"altitude_m": h, "speed_m_s": V, "alpha_deg": r.alpha_deg,
            "mass_kg": float(r.p[1]), "aircraft": model.aircraft.name}
    return NominalModes(cond, cols, rows)
