"""1976 U.S. Standard Atmosphere, 0-20 km geometric altitude, as CasADi or numeric expressions."""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any, NamedTuple

import casadi as ca
import numpy as np

__all__ = [
    "G0_M_S2",
    "R_AIR",
    "GAMMA_AIR",
    "H_MAX_M",
    "Atmosphere",
    "calibrated_airspeed",
    "isa",
    "isa_function",
    "check_altitude",
    "altitude_for_density",
]

#: Standard gravitational acceleration g0 [m/s^2] (1976 standard, Table 2).
G0_M_S2: float = 9.80665
#: Specific gas constant of dry air R = R*/M0 [J/(kg K)]. This is the ICAO value of
#: 8314.32 / 28.964420; the 1976 standard's rounded M0 = 28.9644 kg/kmol gives
#: 287.05307, a 7e-7 relative difference that is far below the tables' print precision.
R_AIR: float = 287.05287
#: Ratio of specific heats of air gamma [-].
GAMMA_AIR: float = 1.4
#: Top of the model range [m], geometric altitude. The range is 0 to H_MAX_M.
H_MAX_M: float = 20000.0

_R0_M = 6356766.0  # effective Earth radius for the geopotential conversion [m]
_T0_K = 288.15  # sea-level temperature [K]
_P0_PA = 101325.0  # sea-level pressure [Pa]
_LAPSE_K_M = 0.0065  # troposphere lapse rate, temperature falls by this [K/m']
_H_TROP_M = 11000.0  # tropopause geopotential altitude [m']
_T_TROP_K = 216.65  # isothermal-layer temperature, 11-20 km' [K]
_EXP_TROP = G0_M_S2 / (R_AIR * _LAPSE_K_M)  # pressure exponent in the troposphere [-]
_P_TROP_PA = _P0_PA * (_T_TROP_K / _T0_K) ** _EXP_TROP  # pressure at the tropopause [Pa]
_RHO0_KG_M3 = _P0_PA / (R_AIR * _T0_K)  # sea-level density [kg/m^3]
_RHO_TROP_KG_M3 = _P_TROP_PA / (R_AIR * _T_TROP_K)  # density at the tropopause [kg/m^3]

_Symbolic = (ca.SX, ca.MX, ca.DM)


class Atmosphere(NamedTuple):
    """Atmospheric state at one altitude (or one per element of an array of altitudes).

    Each field has the type of the result of :func:`isa`: ``float``, ``numpy.ndarray``,
    or a CasADi ``SX``/``MX``/``DM`` expression.

    Attributes
    ----------
    T_K : float, numpy.ndarray or casadi expression
        Static temperature [K].
    p_Pa : float, numpy.ndarray or casadi expression
        Static pressure [Pa].
    rho_kg_m3 : float, numpy.ndarray or casadi expression
        Density [kg/m^3].
    a_m_s : float, numpy.ndarray or casadi expression
        Speed of sound [m/s].
    """

    T_K: Any
    p_Pa: Any
    rho_kg_m3: Any
    a_m_s: Any


def _isa_expr(h_m: ca.SX | ca.MX | ca.DM) -> Atmosphere:
    """Build the atmosphere expressions from a CasADi altitude.

    Parameters
    ----------
    h_m : casadi.SX, casadi.MX or casadi.DM
        Geometric altitude [m].

    Returns
    -------
    Atmosphere
        Fields of the same CasADi type as `h_m`.
    """
    h_geo = _R0_M * h_m / (_R0_M + h_m)  # geopotential altitude [m']
    in_troposphere = h_geo <= _H_TROP_M
    t_trop = _T0_K - _LAPSE_K_M * h_geo
    p_trop = _P0_PA * (t_trop / _T0_K) ** _EXP_TROP
    p_strat = _P_TROP_PA * ca.exp(-G0_M_S2 * (h_geo - _H_TROP_M) / (R_AIR * _T_TROP_K))
    # short_circuit=False: both branches are built and the unused one is discarded. Both are
    # finite over the whole model range (and well beyond it), so nothing leaks into derivatives.
    t = ca.if_else(in_troposphere, t_trop, _T_TROP_K, False)
    p = ca.if_else(in_troposphere, p_trop, p_strat, False)
    rho = p / (R_AIR * t)
    a = ca.sqrt(GAMMA_AIR * R_AIR * t)
    return Atmosphere(t, p, rho, a)


@lru_cache(maxsize=1)
def isa_function() -> ca.Function:
    """Return the atmosphere as a cached CasADi Function (built once, on first call).

    Returns
    -------
    casadi.Function
        Function ``isa`` with scalar input ``h_m`` (geometric altitude [m]) and outputs
        ``T_K`` [K], ``p_Pa`` [Pa], ``rho_kg_m3`` [kg/m^3] and ``a_m_s`` [m/s]. It can be
        called on a 1-by-n row of altitudes, embedded in MX graphs, or code-generated.
    """
    h_m = ca.SX.sym("h_m")
    return ca.Function(
        "isa",
        [h_m],
        list(_isa_expr(h_m)),
        ["h_m"],
        list(Atmosphere._fields),
    )


def isa(h_m: float | np.ndarray | ca.SX | ca.MX | ca.DM) -> Atmosphere:
    """Evaluate the 1976 U.S. Standard Atmosphere at a geometric altitude.

    The geometric altitude is converted to geopotential altitude H = r0 h / (r0 + h), with
    r0 = 6 356 766 m. Below H = 11 km' the temperature falls by 6.5 K/km'; above it the layer
    is isothermal at 216.65 K (valid to H = 20 km', i.e. about 20.06 km geometric). The layer
    switch is a ``casadi.if_else``, so the result is a pure, differentiable expression.

    Dispatch on the type of `h_m`: a CasADi ``SX``, ``MX`` or ``DM`` gives expressions of
    that type, built directly. Anything else is treated as numeric and evaluated through the
    cached :func:`isa_function`: a scalar (Python or NumPy number, 0-d array) gives Python
    floats, an array gives NumPy arrays of the same shape.

    No range check is made (a symbol cannot be checked): outside 0-20 km the two layer
    formulas are simply extrapolated. Call :func:`check_altitude` on numeric inputs.

    Parameters
    ----------
    h_m : float, numpy.ndarray, casadi.SX, casadi.MX or casadi.DM
        Geometric altitude above mean sea level [m].

    Returns
    -------
    Atmosphere
        Temperature [K], pressure [Pa], density [kg/m^3] and speed of sound [m/s].

    Examples
    --------
    >>> round(isa(0.0).rho_kg_m3, 4)
    1.225
    """
    if isinstance(h_m, _Symbolic):
        return _isa_expr(h_m)
    h_arr = np.asarray(h_m, dtype=float)
    if h_arr.ndim == 0:
        return Atmosphere(*(float(v) for v in isa_function()(float(h_arr))))
    outputs = isa_function()(h_arr.reshape(1, -1))
    return Atmosphere(*(np.asarray(v.full()).reshape(h_arr.shape) for v in outputs))


def check_altitude(h_m: float | np.ndarray | ca.SX | ca.MX | ca.DM) -> Any:
    """Raise if a numeric altitude lies outside the model range 0 to `H_MAX_M`.

    Symbolic inputs (``SX``, ``MX``) cannot be checked and are returned unchanged, so the
    call can wrap any argument of :func:`isa`: ``isa(check_altitude(h))``.

    Parameters
    ----------
    h_m : float, numpy.ndarray, casadi.SX, casadi.MX or casadi.DM
        Geometric altitude [m]; for an array every element is checked.

    Returns
    -------
    float, numpy.ndarray or casadi expression
        `h_m`, unchanged.

    Raises
    ------
    ValueError
        If any numeric value is below 0 m, above `H_MAX_M`, or NaN, e.g.
        ``altitude 25000.0 m is outside the model range 0-20000 m``.
    """
    if isinstance(h_m, (ca.SX, ca.MX)):
        return h_m
    h_arr = np.asarray(h_m.full() if isinstance(h_m, ca.DM) else h_m, dtype=float)
    outside = ~((h_arr >= 0.0) & (h_arr <= H_MAX_M))
    if np.any(outside):
        bad = float(h_arr[outside].flat[0])
        raise ValueError(f"altitude {bad!r} m is outside the model range 0-{H_MAX_M:.0f} m")
    return h_m


def altitude_for_density(rho_kg_m3: float | np.ndarray) -> float | np.ndarray:
    """Geometric altitude at which the standard atmosphere has a given density.

    Closed-form inverse of :func:`isa` in each layer, then geopotential to geometric
    altitude, h = r0 H / (r0 - H). Numeric only; use it to set up a test condition.

    Parameters
    ----------
    rho_kg_m3 : float or numpy.ndarray
        Density [kg/m^3], between the density at `H_MAX_M` (about 0.0889 kg/m^3) and the
        sea-level density 1.225 kg/m^3.

    Returns
    -------
    float or numpy.ndarray
        Geometric altitude [m], in 0 to `H_MAX_M`; a float for a scalar input, otherwise an
        array of the input's shape.

    Raises
    ------
    ValueError
        If a density is outside the range the model covers (or is NaN).
    """
    rho = np.asarray(rho_kg_m3, dtype=float)
    rho_min = _density_at_top()
    slack = 1e-12  # relative; admits the round-off of isa(0.0) and isa(H_MAX_M)
    valid = (rho >= rho_min * (1.0 - slack)) & (rho <= _RHO0_KG_M3 * (1.0 + slack))
    if not np.all(valid):
        bad = float(rho[~valid].flat[0])
        raise ValueError(
            f"density {bad!r} kg/m^3 is outside the model range "
            f"{rho_min:.6g}-{_RHO0_KG_M3:.6g} kg/m^3 (altitude 0-{H_MAX_M:.0f} m)"
        )
    with np.errstate(divide="ignore", invalid="ignore"):
        t_trop = _T0_K * (rho / _RHO0_KG_M3) ** (1.0 / (_EXP_TROP - 1.0))
        h_trop = (_T0_K - t_trop) / _LAPSE_K_M
        h_strat = _H_TROP_M - R_AIR * _T_TROP_K / G0_M_S2 * np.log(rho / _RHO_TROP_KG_M3)
    h_geo = np.where(rho >= _RHO_TROP_KG_M3, h_trop, h_strat)
    h = np.clip(_R0_M * h_geo / (_R0_M - h_geo), 0.0, H_MAX_M)
    return float(h) if h.ndim == 0 else h


@lru_cache(maxsize=1)
def _density_at_top() -> float:
    """Density at the top of the model range, `H_MAX_M` [kg/m^3]."""
    return float(isa(H_MAX_M).rho_kg_m3)


def calibrated_airspeed(V_m_s: Any, h_m: Any) -> Any:
    """Calibrated airspeed [m/s] of a true airspeed at a geometric altitude (subsonic).

    The airspeed indicator's relation: the impact pressure of isentropic compressible flow at
    the altitude, ``q_c = p ((1 + (gamma - 1)/2 M^2)^(gamma/(gamma - 1)) - 1)`` with the Mach
    number ``M = V / a``, read as the speed that gives the same ``q_c`` at sea level,
    ``CAS = a0 sqrt(2/(gamma - 1) ((q_c/p0 + 1)^((gamma - 1)/gamma) - 1))`` (p, a from
    :func:`isa`; p0, a0 at sea level). Valid for M < 1 (the subsonic branch; casice's aircraft
    fly below Mach 0.8). Equal to V at sea level.

    Parameters
    ----------
    V_m_s : float, numpy.ndarray or casadi expression
        True airspeed [m/s], >= 0.
    h_m : float, numpy.ndarray or casadi expression
        Geometric altitude [m].
    """
    atm = isa(h_m)
    k = GAMMA_AIR
    a0 = math.sqrt(k * R_AIR * _T0_K)
    mach = V_m_s / atm.a_m_s
    qc = atm.p_Pa * ((1.0 + 0.5 * (k - 1.0) * mach ** 2) ** (k / (k - 1.0)) - 1.0)
    inner = (qc / _P0_PA + 1.0) ** ((k - 1.0) / k) - 1.0
    if isinstance(inner, _Symbolic):
        return a0 * ca.sqrt(2.0 / (k - 1.0) * inner)
    return a0 * np.sqrt(2.0 / (k - 1.0) * inner)
