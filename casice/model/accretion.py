"""Droplet impingement and Messinger freezing as CasADi expressions: the ice growth rate.

The FAA Aircraft Icing Handbook's method (DOT/FAA/CT-88/8-1, chapter 2), written for CasADi so
that trim, the optimal escape and the generated C see the same graph. Every function takes
CasADi symbols or plain floats (through :func:`accretion_function` for numbers). SI inside:
speeds m/s, temperatures K, pressures Pa, LWC kg/m^3, diameters m.

Impingement (handbook eq. 2-3 to 2-8; lambda/lambda_s fit NASA/CR-2004-212875 eq. 3.12):

- inertia parameter ``K = rho_w d^2 V / (18 mu c)`` (``mu`` Sutherland's law);
- droplet Reynolds number ``Re_d = rho_a V d / mu``;
- range-parameter ratio ``lambda/lambda_s = 1 / (0.8388 + 0.001483 Re_d + 0.1847 sqrt(Re_d))``;
- modified inertia parameter ``K0 = (lambda/lambda_s) K`` (airfoils);
- total collection efficiency ``E_m(K0)`` (handbook Figure 2-11) and stagnation collection
  efficiency ``beta0(K0)`` (Figure 2-12, NACA 0012 at alpha = 0): cubic B-splines in
  ``log10 K0`` through the digitised points (:data:`EM_TABLE`, :data:`BETA0_TABLE`), held at
  the K0 = 1 value above the tables and proportional to K0 below K0 = 0.01 (both vanish as
  K0 -> 0; a labelled extrapolation);
- water catch per metre of span ``m' = E_m LWC V h`` with ``h = (t/c) c`` the projected
  height (handbook Example 2-3: h = 0.12 c); local catch at the stagnation line
  ``LWC V beta0``.

Freezing fraction (Messinger's balance at the stagnation line, the handbook's "standard
computational model", surface at 0 C): ``n = (q_c + q_e + q_w - q_a - q_k) / (m L_f)`` with
convection ``q_c = h_c (T_s - T)``, aerodynamic heating ``q_a = h_c r V^2 / (2 c_p)`` (r =
0.85), droplet kinetic energy ``q_k = m V^2 / 2``, droplet warming ``q_w = m c_w (T_s - T)``
and evaporation ``q_e = L_v g 0.622 (e_w(T_s) - e_w(T)) / p`` with ``g = h_c / c_p
(Pr/Sc)^(2/3)`` (Chilton-Colburn; the cloud saturated over water, Buck's 1981 vapour
pressure), ``h_c = Nu k / D`` with the laminar stagnation-line correlation ``Nu = 1.14
Pr^0.4 Re_D^0.5`` (Kreith) on the leading-edge diameter ``D = 2 r_le``, ``r_le = 1.1019 (t/c)^2
c`` (NACA four-digit sections, Abbott & von Doenhoff), air properties at the film temperature.
``n`` is limited to [0, 1] (1: rime, all the catch freezes; below: glaze).

Ice growth at the stagnation line ``d delta / dt = n LWC V beta0 / rho_ice`` (rho_ice = 800
kg/m^3, the handbook's rime density in Example 2-4, used for glaze too: a labelled
simplification). Melting above 0 C: ``h_c (T - T_s) / (rho_ice L_f)`` (convective heat into
the ice, kinetic heating neglected so ice lingers rather than vanishes early). Sublimation below
0 C in clear air: ``g 0.622 e_i(T) (1 - RH_i) / p / rho_ice`` (mass transfer from an ice surface
at the air temperature into air of relative humidity RH_i over ice).

The mapping onto the thesis's ice time (docs/weather.md): t counts minutes of a severe
encounter, in which 5 min deposit 1/4 in (6.35 mm) at the leading edge (the airframe-icing
intensity definitions), so one minute of t is :data:`T_ICE_MM` = 1.27 mm of stagnation-line ice:
``dt/dt [min/min] = (d delta/dt [mm/min]) / 1.27``.
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca

__all__ = [
    "ACCRETION_INPUTS",
    "ACCRETION_OUTPUTS",
    "BETA0_TABLE",
    "EM_TABLE",
    "INTENSITY_MM_MIN",
    "RHO_ICE",
    "T_ICE_MM",
    "accretion",
    "accretion_function",
    "clear_air_loss_mm_min",
    "freezing_fraction",
    "heat_transfer_coefficient",
    "impingement",
    "intensity_word",
]

RHO_W = 1000.0  #: water density [kg/m^3]
RHO_ICE = 800.0  #: ice density [kg/m^3] (handbook Example 2-4, rime)
L_F = 3.337e5  #: latent heat of fusion at 0 C [J/kg]
L_V = 2.501e6  #: latent heat of vaporisation at 0 C [J/kg]
L_S = 2.834e6  #: latent heat of sublimation at 0 C [J/kg]
C_W = 4218.0  #: specific heat of water at 0 C [J/(kg K)]
CP_AIR = 1004.5  #: specific heat of air [J/(kg K)]
R_AIR = 287.05  #: gas constant of air [J/(kg K)]
T_MELT = 273.15  #: melting point [K]
RECOVERY = 0.85  #: recovery factor of the stagnation region (laminar, ~sqrt(Pr))
#: Leading-edge ice per minute of the thesis's ice time [mm]: 6.35 mm (1/4 in) in 5 min.
T_ICE_MM: float = 6.35 / 5.0

#: Handbook Figure 2-11: total collection efficiency of an airfoil, (K0, E_m).
EM_TABLE: tuple[tuple[float, float], ...] = (
    (0.01, 0.045), (0.015, 0.073), (0.02, 0.10), (0.03, 0.15), (0.05, 0.235), (0.1, 0.365),
    (0.2, 0.52), (0.5, 0.705), (1.0, 0.82))
#: Handbook Figure 2-12: stagnation collection efficiency, NACA 0012 at alpha = 0, (K0, beta0).
BETA0_TABLE: tuple[tuple[float, float], ...] = (
    (0.01, 0.33), (0.02, 0.49), (0.05, 0.68), (0.1, 0.79), (0.2, 0.865), (0.5, 0.93),
    (1.0, 0.96))

#: Intensity words by accretion rate [mm/min] (time to 1/4 in: trace > 1 h, light 15 min-1 h,
#: moderate 5-15 min, severe < 5 min): lower bounds of each class.
INTENSITY_MM_MIN: tuple[tuple[str, float], ...] = (
    ("none", 0.0), ("trace", 1e-9), ("light", 6.35 / 60.0), ("moderate", 6.35 / 15.0),
    ("severe", 6.35 / 5.0))

#: Inputs and outputs of :func:`accretion_function` (SI).
ACCRETION_INPUTS: tuple[str, ...] = ("V_m_s", "T_K", "p_Pa", "lwc_kg_m3", "mvd_m")
ACCRETION_OUTPUTS: tuple[str, ...] = (
    "K", "Re_d", "lambda_ratio", "K0", "collection_efficiency",
    "stagnation_collection_efficiency", "water_catch_kg_s_m", "local_catch_kg_s_m2",
    "h_c_W_m2K", "freezing_fraction", "ice_rate_mm_min", "ice_rate_min_per_min",
)  # fmt: skip


def _spline(name: str, table: tuple[tuple[float, float], ...]) -> ca.Function:
    x = [math.log10(k) for k, _ in table]
    y = [v for _, v in table]
    return ca.interpolant(name, "bspline", [x], y)


_EM = _spline("handbook_fig_2_11_Em", EM_TABLE)
_BETA0 = _spline("handbook_fig_2_12_beta0", BETA0_TABLE)


def _table_value(fn: ca.Function, table: tuple[tuple[float, float], ...], K0: Any) -> Any:
    lo, hi = table[0][0], table[-1][0]
    lk = ca.log10(ca.fmin(ca.fmax(K0, lo), hi))
    return fn(lk) * ca.fmin(K0 / lo, 1.0)


def viscosity(T: Any) -> Any:
    """Dynamic viscosity of air [kg/(m s)], Sutherland's law (1.458e-6, 110.4 K)."""
    return 1.458e-6 * T**1.5 / (T + 110.4)


def conductivity(T: Any) -> Any:
    """Thermal conductivity of air [W/(m K)] (NASA/CR-2004-212875 eq. A.3)."""
    return -0.0147486 + 0.00235815 * ca.sqrt(T)


def e_water(T: Any) -> Any:
    """Saturation vapour pressure over water [Pa] (Buck 1981)."""
    tc = T - T_MELT
    return 611.21 * ca.exp((18.678 - tc / 234.5) * tc / (257.14 + tc))


def e_ice(T: Any) -> Any:
    """Saturation vapour pressure over ice [Pa] (Buck 1981)."""
    tc = T - T_MELT
    return 611.15 * ca.exp((23.036 - tc / 333.7) * tc / (279.82 + tc))


def impingement(V: Any, T: Any, p: Any, lwc: Any, mvd: Any, chord_m: float,
                thickness_ratio: float) -> dict[str, Any]:
    """Inertia parameter, K0 and collection efficiencies; catch per span and per area.

    Parameters
    ----------
    V, T, p : float or casadi.SX
        True airspeed [m/s], static air temperature [K], static pressure [Pa].
    lwc, mvd : float or casadi.SX
        Liquid water content [kg/m^3] and median volumetric diameter [m].
    chord_m, thickness_ratio : float
        Chord [m] and t/c of the section [-].
    """
    mu = viscosity(T)
    rho = p / (R_AIR * T)
    K = RHO_W * mvd**2 * V / (18.0 * mu * chord_m)
    Re = rho * V * mvd / mu
    lam = 1.0 / (0.8388 + 0.001483 * Re + 0.1847 * ca.sqrt(Re))
    K0 = lam * K
    Em = _table_value(_EM, EM_TABLE, K0)
    b0 = _table_value(_BETA0, BETA0_TABLE, K0)
    return {"K": K, "Re_d": Re, "lambda_ratio": lam, "K0": K0, "collection_efficiency": Em,
            "stagnation_collection_efficiency": b0,
            "water_catch_kg_s_m": Em * lwc * V * thickness_ratio * chord_m,
            "local_catch_kg_s_m2": lwc * V * b0}


def heat_transfer_coefficient(V: Any, T: Any, p: Any, D_m: Any) -> Any:
    """Stagnation-line heat-transfer coefficient of a cylinder of diameter ``D_m`` [W/(m^2 K)].

    ``Nu = 1.14 Pr^0.4 Re_D^0.5`` (laminar, Kreith), air properties at the film temperature
    between ``T`` and 0 C.
    """
    Tf = 0.5 * (T + T_MELT)
    mu, k = viscosity(Tf), conductivity(Tf)
    Re = p / (R_AIR * Tf) * V * D_m / mu
    Pr = CP_AIR * mu / k
    return 1.14 * Pr**0.4 * ca.sqrt(Re) * k / D_m


def _mass_transfer(T: Any, p: Any, h_c: Any) -> Any:
    """Chilton-Colburn mass-transfer conductance g = h_c/c_p (Pr/Sc)^(2/3) [kg/(m^2 s)]."""
    Tf = 0.5 * (T + T_MELT)
    mu, k = viscosity(Tf), conductivity(Tf)
    Dv = 0.211e-4 * (Tf / T_MELT) ** 1.94 * (101325.0 / p)  # NASA/CR-2004-212875 eq. A.4
    Sc = mu / (p / (R_AIR * Tf) * Dv)
    Pr = CP_AIR * mu / k
    return h_c / CP_AIR * (Pr / Sc) ** (2.0 / 3.0)


def freezing_fraction(T: Any, p: Any, V: Any, m_imp: Any, h_c: Any,
                      clip: bool = True) -> Any:
    """Messinger's stagnation freezing fraction (surface at 0 C) [-].

    Parameters
    ----------
    T, p, V : float or casadi.SX
        Static air temperature [K], static pressure [Pa], airspeed [m/s].
    m_imp : float or casadi.SX
        Impinging water flux at the stagnation line [kg/(m^2 s)] (> 0).
    h_c : float or casadi.SX
        Heat-transfer coefficient [W/(m^2 K)].
    clip : bool
        Limit to [0, 1] (False: the raw balance, above 1 for rime, below 0 above freezing).
    """
    qc = h_c * (T_MELT - T)
    qa = h_c * RECOVERY * V**2 / (2.0 * CP_AIR)
    qk = m_imp * V**2 / 2.0
    qw = m_imp * C_W * (T_MELT - T)
    qe = L_V * _mass_transfer(T, p, h_c) * 0.622 * (e_water(T_MELT) - e_water(T)) / p
    n = (qc + qe + qw - qa - qk) / (m_imp * L_F)
    return ca.fmin(ca.fmax(n, 0.0), 1.0) if clip else n


def leading_edge_diameter(chord_m: float, thickness_ratio: float) -> float:
    """Leading-edge diameter ``2 r_le`` [m], ``r_le = 1.1019 (t/c)^2 c`` (NACA four-digit)."""
    return 2.0 * 1.1019 * thickness_ratio**2 * chord_m


def accretion(V: Any, T: Any, p: Any, lwc: Any, mvd: Any, chord_m: float,
              thickness_ratio: float) -> dict[str, Any]:
    """Everything :func:`impingement` gives plus h_c, the freezing fraction and the growth rate.

    ``ice_rate_mm_min`` is the stagnation-line growth [mm/min], ``ice_rate_min_per_min`` the
    thesis's ice time it adds per minute (``/ T_ICE_MM``). At and above 0 C nothing freezes.
    """
    out = impingement(V, T, p, lwc, mvd, chord_m, thickness_ratio)
    h_c = heat_transfer_coefficient(V, T, p, leading_edge_diameter(chord_m, thickness_ratio))
    m = out["local_catch_kg_s_m2"]
    tiny = 1e-12  # keeps n defined where there is no water (the rate is 0 there anyway)
    n = ca.if_else(T < T_MELT, freezing_fraction(T, p, V, m + tiny, h_c), 0.0)
    rate = n * m / RHO_ICE * 1e3 * 60.0  # [mm/min]
    out.update({"h_c_W_m2K": h_c, "freezing_fraction": n, "ice_rate_mm_min": rate,
                "ice_rate_min_per_min": rate / T_ICE_MM})
    return out


def clear_air_loss_mm_min(V: Any, T: Any, p: Any, chord_m: float, thickness_ratio: float,
                          rh_ice: float) -> Any:
    """Ice lost outside cloud [mm/min, >= 0]: melting above 0 C, sublimation below.

    Melting: ``h_c (T - 273.15) / (rho_ice L_f)``; sublimation: ``g 0.622 e_i(T) (1 - rh_ice)
    / p / rho_ice`` (the module text).
    """
    h_c = heat_transfer_coefficient(V, T, p, leading_edge_diameter(chord_m, thickness_ratio))
    melt = h_c * (T - T_MELT) / (RHO_ICE * L_F)
    sub = _mass_transfer(T, p, h_c) * 0.622 * e_ice(T) * (1.0 - rh_ice) / p / RHO_ICE
    return ca.if_else(T > T_MELT, melt, sub) * 1e3 * 60.0


def accretion_function(chord_m: float, thickness_ratio: float) -> ca.Function:
    """``casice_accretion(V_m_s, T_K, p_Pa, lwc_kg_m3, mvd_m) -> (K, ..., ice_rate_min_per_min)``.

    Named inputs :data:`ACCRETION_INPUTS` and outputs :data:`ACCRETION_OUTPUTS` (SI, per
    :func:`accretion`), for one section of chord ``chord_m`` and thickness ratio.
    """
    s = [ca.SX.sym(n) for n in ACCRETION_INPUTS]
    out = accretion(*s, chord_m, thickness_ratio)
    return ca.Function("casice_accretion", s, [out[k] for k in ACCRETION_OUTPUTS],
                       list(ACCRETION_INPUTS), list(ACCRETION_OUTPUTS))


def intensity_word(rate_mm_min: float) -> str:
    """The airframe-icing intensity of a stagnation-line accretion rate [mm/min]."""
    word = "none"
    for name, lo in INTENSITY_MM_MIN:
        if rate_mm_min >= lo:
            word = name
    return word

