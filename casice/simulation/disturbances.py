"""Atmospheric disturbances: steady wind with shear, Dryden turbulence, a discrete gust, noise.

Everything here becomes part of the closed-loop CasADi graph (:mod:`casice.simulation.simext`), so
it
runs unchanged in the generated C. Conventions: SI and radians inside, NED axes for the wind,
body axes for the gusts; a gust velocity is the velocity *of the air* (the aerodynamics see the
aircraft's velocity minus it, :attr:`casice.model.symbolic_model.Model.f_dist`).

Dryden turbulence (MIL-F-8785C, 5 Nov 1980, section 3.7.2 "Random turbulence")
-------------------------------------------------------------------------------
One-sided spectra in temporal frequency ``omega`` [rad/s] at true airspeed ``V`` (the
specification gives them in spatial frequency ``Omega = omega / V``; ``Phi(omega) =
Phi(Omega) / V``), each integrating over 0..inf to the variance:

- ``Phi_u = sigma_u^2 (2 L_u / (pi V)) / (1 + (L_u omega / V)^2)``
- ``Phi_v = sigma_v^2 (L_v / (pi V)) (1 + 3 (L_v omega / V)^2) / (1 + (L_v omega / V)^2)^2``
  (``Phi_w`` likewise with ``sigma_w``, ``L_w``)
- ``Phi_p = (sigma_w^2 / (V L_w)) 0.8 (pi L_w / (4 b))^(1/3) / (1 + (4 b omega / (pi V))^2)``
- ``Phi_q = (omega / V)^2 / (1 + (4 b omega / (pi V))^2) Phi_w``
- ``Phi_r = (omega / V)^2 / (1 + (3 b omega / (pi V))^2) Phi_v``

Scale lengths and intensities (MIL-F-8785C 3.7.2.1, 3.7.2.2 with figure 7, and the low-altitude
model of 3.7.3 with figures 9, 10 and 11; altitudes ``h`` in feet above ground, here the model
altitude over a sea-level ground):

- medium/high altitude, ``h >= 2000 ft``: isotropic, ``L_u = L_v = L_w = 1750 ft`` (3.7.2.1;
  the Dryden form, with the same ``L`` in the ``u`` and ``v``/``w`` spectra above), ``sigma_u =
  sigma_v = sigma_w`` from figure 7. The named intensities are the figure's straight lines
  LIGHT, MODERATE and SEVERE, "simplified variations for application to the requirements of
  this specification" (3.7.2.2), the intensities that 3.8.2 names (:data:`FIG7_LINES_FT`). The
  figure's probability-of-exceedance curves (10^-1 .. 10^-6, :data:`FIG7_SIGMA_FT_S`, as
  tabulated by JSBSim's FGWinds.cpp and MATLAB's Dryden blocks) stay selectable by
  probability (``probability="1e-3"``), linear in altitude between their points;
- low altitude, ``h <= 1000 ft`` (``h`` clipped at 10 ft): ``L_w = h``, ``L_u = L_v = h /
  (0.177 + 0.000823 h)^1.2``, ``sigma_w = 0.1 W_20``, ``sigma_u = sigma_v = sigma_w / (0.177 +
  0.000823 h)^0.4`` with the wind at 20 ft ``W_20`` = 15, 30, 45 kt for light, moderate,
  severe (figure 9, 3.7.3.1; figures 10 and 11 for the scale lengths and the ratio);
- in between, every scale length and intensity is linear in ``h`` between its 1000 ft and
  2000 ft values. This blend is the MATLAB/JSBSim convention, not the standard's: figures 10 and
  11 hold ``L`` about 1000 ft and ``sigma_u = sigma_v = sigma_w`` above 1000 ft, and 3.8.1 runs
  the low-altitude region to about 2000 ft.

Realization: shaping filters ``H(s)`` with ``|H(j omega)|^2 = Phi(omega)`` (``u``, ``p``: first
order; ``v``, ``w``: ``(1 + sqrt(3) T s) / (1 + T s)^2``, ``T = L / V``; ``q``, ``r``: the
derivative filters ``-(s / V) / (1 + 4 b s / (pi V))`` on ``w_g`` and ``(s / V) / (1 + 3 b s /
(pi V))`` on ``v_g``) driven by white noise of intensity pi (so the one-sided output spectrum
is ``|H|^2``), discretized **exactly** for the step ``dt`` (zero-order hold is not used: the
state transition ``expm(A dt)`` and the exact noise covariance of one step, Van Loan's method),
so the sampled gusts have the specified variance and autocorrelation at every sample. The
filter parameters (``V``, ``h``, hence ``L`` and ``sigma``) are frozen at the run's trim
condition (a linear time-invariant filter; a run that changes altitude or speed much keeps the
turbulence of its start). The gust velocities are applied along the body axes (MIL-F-8785C
allows this for the isotropic medium/high-altitude model; its low-altitude model defines
``u_g`` along the mean wind (3.7.5), a difference of the heading-to-wind angle not modelled here).

Noise: seeded, identical in Python and C
----------------------------------------
The white noise is generated **inside the graph** by L'Ecuyer's MRG32k3a combined multiple
recursive generator (L'Ecuyer, "Good parameters and implementations for combined multiple
recursive random number generators", Operations Research 47(1), 1999: moduli 4294967087 and
4294944443, period about 2^191, designed for floating-point arithmetic), whose six integer
states are closed-loop states stored as doubles: every product is below 2^53 and ``fmod`` is
exact, so CasADi's virtual machine, the generated C and :func:`noise_reference` (plain Python
integers) produce the same integers, bit for bit. Uniforms in (0, 1) go through the Box-Muller
transform to standard normal samples (8 per step). The seed sets the states through SplitMix64.
Chosen over a precomputed noise table because the step keeps its signature ``(z, k)`` and runs
for any length (a real-time session has no end known in advance).

Discrete gust (MIL-F-8785C 3.7.1.3; lengths and magnitudes 3.7.2.3, 3.7.2.4)
-----------------------------------------------------------------------------
The ``1 - cos`` shape over the build-up distance ``d_m``: ``v = (v_m / 2) (1 - cos(pi x / d_m))``
for ``0 <= x <= d_m``, ``v_m`` beyond; here optionally held for ``hold_m`` and returned with the
mirrored shape over another ``d_m`` (the classic full ``1 - cos`` pulse), with ``x = V_trim
tau`` the distance flown through the air since the gust started.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

__all__ = [
    "FIG7_ALT_FT",
    "FIG7_LINES_FT",
    "FIG7_SIGMA_FT_S",
    "GUST_NAMES",
    "INTENSITIES",
    "N_NOISE",
    "N_RNG",
    "RNG_M1",
    "RNG_M2",
    "TURB_STATE_NAMES",
    "W20_KT",
    "DrydenFilter",
    "DrydenParameters",
    "GustSpec",
    "TurbulenceSpec",
    "WindSpec",
    "dryden_filter",
    "dryden_parameters",
    "fig7_sigma_ft_s",
    "dryden_psd",
    "gust_profile",
    "noise_reference",
    "rng_normals",
    "rng_seed_states",
    "stationary_start",
    "turbulence_run",
    "turbulence_step",
    "wind_ned",
]

_FT = 0.3048  # [m/ft]
_KT = 0.514444  # [(m/s)/kt]

#: Altitudes [ft] of the probability-of-exceedance curves of MIL-F-8785C figure 7
#: ("turbulence intensities", medium/high altitude, 3.7.2.2), as read off the figure by JSBSim
#: (FGWinds.cpp) and MATLAB's Dryden blocks.
FIG7_ALT_FT: tuple[float, ...] = (500.0, 1750.0, 3750.0, 7500.0, 15000.0, 25000.0, 35000.0,
                                  45000.0, 55000.0, 65000.0, 75000.0, 80000.0)
#: RMS turbulence intensity [ft/s] of the figure 7 curves, by probability of exceedance.
FIG7_SIGMA_FT_S: dict[str, tuple[float, ...]] = {
    "2e-1": (3.2, 2.2, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    "1e-1": (4.2, 3.6, 3.3, 1.6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    "1e-2": (6.6, 6.9, 7.4, 6.7, 4.6, 2.7, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0),
    "1e-3": (8.6, 9.6, 10.6, 10.1, 8.0, 6.6, 5.0, 4.2, 2.7, 0.0, 0.0, 0.0),
    "1e-4": (11.8, 13.0, 16.0, 15.1, 11.6, 9.7, 8.1, 8.2, 7.9, 4.9, 3.2, 2.1),
    "1e-5": (15.6, 17.6, 23.0, 23.6, 22.1, 20.0, 16.0, 15.1, 12.1, 7.9, 6.2, 5.1),
    "1e-6": (18.7, 21.5, 28.4, 30.2, 30.7, 31.0, 25.2, 23.1, 17.5, 10.7, 8.4, 7.2),
}
#: The straight lines LIGHT, MODERATE and SEVERE of MIL-F-8785C figure 7, the "simplified
#: variations for application to the requirements of this specification" (3.7.2.2) that 3.8.2
#: names: breakpoints (altitude [ft], sigma [ft/s]), linear between them and held beyond the
#: ends. Read off the printed figure (scan of 5 Nov 1980 in TLmaK0/avl-editor, about +-0.3
#: ft/s): LIGHT 5 ft/s up to about 8,700 ft, then linear to 0 at 30,000 ft; MODERATE 10 ft/s up
#: to about 11,200 ft, then linear to 0 at about 58,600 ft; SEVERE 21 ft/s from about 5,000 to
#: 20,600 ft, then falling to about 2.7 ft/s at 80,000 ft. The reading gives the SEVERE line
#: from 5,000 ft only; casice holds its 21 ft/s down to the 2,000 ft floor of the
#: medium/high-altitude model (a labelled assumption).
FIG7_LINES_FT: dict[str, tuple[tuple[float, float], ...]] = {
    "light": ((2000.0, 5.0), (8700.0, 5.0), (30000.0, 0.0)),
    "moderate": ((2000.0, 10.0), (11200.0, 10.0), (58600.0, 0.0)),
    "severe": ((2000.0, 21.0), (20600.0, 21.0), (80000.0, 2.7)),
}
#: The named intensities (MIL-F-8785C 3.8.2: "Light, Moderate, Severe as defined in 3.7").
INTENSITIES: tuple[str, ...] = ("light", "moderate", "severe")
#: Intensity name -> wind speed at 20 ft [kt] of the low-altitude model (MIL-F-8785C figure 9,
#: 3.7.3.1).
W20_KT: dict[str, float] = {"light": 15.0, "moderate": 30.0, "severe": 45.0}

#: Gust vector (body axes): velocities [m/s] and rotary gusts [rad/s].
GUST_NAMES: tuple[str, ...] = ("u_g", "v_g", "w_g", "p_g", "q_g", "r_g")
#: States of the Dryden filter (closed-loop states ``turb_<name>``).
TURB_STATE_NAMES: tuple[str, ...] = ("u", "v1", "v2", "r", "w1", "w2", "q", "p")
#: Standard normal samples per step (the exact discretization needs one per filter state).
N_NOISE: int = 8

#: Moduli of the MRG32k3a generator, and its number of states.
RNG_M1: int = 4294967087
RNG_M2: int = 4294944443
N_RNG: int = 6
_A12, _A13N, _A21, _A23N = 1403580, 810728, 527612, 1370589


# --------------------------------------------------------------------------- specifications
@dataclass(frozen=True)
class WindSpec:
    """A steady wind, optionally sheared with altitude (scenario table ``[wind]``).

    Attributes
    ----------
    speed_m_s : float
        Horizontal wind speed at ``h_ref_m`` [m/s].
    from_deg : float
        Direction the wind blows **from** [deg true] (meteorological: 270 is a west wind that
        blows towards the east).
    shear_m_s_per_m : float
        Change of the speed with altitude [(m/s)/m], same direction (speed clipped at 0).
    h_ref_m : float or None
        Altitude of ``speed_m_s`` [m]; None: the run's initial altitude.
    vertical_m_s : float
        Steady vertical wind [m/s], up positive (an updraft).
    """

    speed_m_s: float = 0.0
    from_deg: float = 0.0
    shear_m_s_per_m: float = 0.0
    h_ref_m: float | None = None
    vertical_m_s: float = 0.0


@dataclass(frozen=True)
class TurbulenceSpec:
    """Dryden turbulence (scenario table ``[turbulence]``).

    Attributes
    ----------
    intensity : str
        "light", "moderate" or "severe" (MIL-F-8785C 3.8.2, the figure 7 lines of 3.7.2.2).
    seed : int
        Seed of the noise (same seed, same run, in Python and in C).
    sigma_m_s : float or None
        Override of all three RMS intensities [m/s] (the scale lengths stay MIL-F-8785C's).
    components : tuple of str
        Gust components switched on (subset of :data:`GUST_NAMES`; default all six).
    probability : str or None
        Above 2000 ft, use figure 7's probability-of-exceedance curve (a key of
        :data:`FIG7_SIGMA_FT_S`, e.g. "1e-3") instead of the named line; the intensity still
        sets the low-altitude wind ``W_20``.
    """

    intensity: str = "moderate"
    seed: int = 1
    sigma_m_s: float | None = None
    components: tuple[str, ...] = GUST_NAMES
    probability: str | None = None


@dataclass(frozen=True)
class GustSpec:
    """A discrete ``1 - cos`` gust (scenario table ``[gust]``; MIL-F-8785C 3.7.1.3).

    Attributes
    ----------
    u_m_s, v_m_s, w_m_s : float
        Peak gust velocity along the body axes [m/s] (``w`` positive down: a downdraft).
    length_m : float
        Build-up distance ``d_m`` [m].
    hold_m : float
        Distance flown at the peak [m].
    returns : bool
        Return to zero over another ``d_m`` (default); False holds the peak (the ramp of 3.7.1.3).
    start_s, at_ice_min : float or None
        Start time [s], or the ice time [min] at which it starts (exactly one).
    """

    u_m_s: float = 0.0
    v_m_s: float = 0.0
    w_m_s: float = 0.0
    length_m: float = 100.0
    hold_m: float = 0.0
    returns: bool = True
    start_s: float | None = None
    at_ice_min: float | None = None


# --------------------------------------------------------------------------- wind
def wind_ned(spec: WindSpec, h: Any, h_ref_m: float) -> tuple[Any, Any]:
    """Wind velocity [m/s] and its altitude gradient [1/s] in NED axes at altitude ``h`` [m].

    Returns
    -------
    (W, dW_dh)
        Two 3-vectors (CasADi expressions when ``h`` is symbolic, numpy arrays otherwise).
    """
    href = h_ref_m if spec.h_ref_m is None else spec.h_ref_m
    psi_to = math.radians(spec.from_deg) + math.pi  # the wind blows towards from + 180 deg
    cN, cE = math.cos(psi_to), math.sin(psi_to)
    raw = spec.speed_m_s + spec.shear_m_s_per_m * (h - href)
    symbolic = isinstance(h, (ca.SX, ca.MX))
    if symbolic:
        speed = ca.fmax(raw, 0.0)
        grad = ca.if_else(raw > 0, spec.shear_m_s_per_m, 0.0)
        W = ca.vertcat(cN * speed, cE * speed, -spec.vertical_m_s + 0 * h)
        dW = ca.vertcat(cN * grad, cE * grad, 0 * h)
        return W, dW
    speed = max(float(raw), 0.0)
    grad = spec.shear_m_s_per_m if raw > 0 else 0.0
    return (np.array([cN * speed, cE * speed, -spec.vertical_m_s]),
            np.array([cN * grad, cE * grad, 0.0]))


# --------------------------------------------------------------------------- Dryden
@dataclass(frozen=True)
class DrydenParameters:
    """Scale lengths and intensities of the Dryden model at one condition (SI).

    Attributes
    ----------
    h_m, V_m_s, b_m : float
        Altitude [m], true airspeed [m/s], wing span [m].
    sigma_u, sigma_v, sigma_w : float
        RMS gust velocities [m/s].
    L_u, L_v, L_w : float
        Scale lengths [m].
    intensity : str
        "light", "moderate", "severe", "exceedance probability <P>" or "custom".
    regime : str
        "low altitude", "transition" or "medium/high altitude".
    """

    h_m: float
    V_m_s: float
    b_m: float
    sigma_u: float
    sigma_v: float
    sigma_w: float
    L_u: float
    L_v: float
    L_w: float
    intensity: str
    regime: str

    @property
    def sigma_p(self) -> float:
        """RMS roll gust [rad/s]: the integral of ``Phi_p`` (closed form)."""
        c = 0.8 * (math.pi * self.L_w / (4 * self.b_m)) ** (1.0 / 3.0)
        return self.sigma_w * math.sqrt(c * math.pi**2 / (8 * self.b_m * self.L_w))


def fig7_sigma_ft_s(h_ft: float, intensity: str = "moderate",
                    probability: str | None = None) -> float:
    """Figure 7 RMS intensity [ft/s] at ``h_ft`` [ft] (MIL-F-8785C 3.7.2.2).

    Parameters
    ----------
    h_ft : float
        Altitude [ft] (the figure's lines are held below 2000 ft and beyond their ends).
    intensity : str
        "light", "moderate" or "severe": the figure's straight line of that name.
    probability : str, optional
        A probability of exceedance (key of :data:`FIG7_SIGMA_FT_S`): that curve instead.
    """
    if probability is not None:
        if probability not in FIG7_SIGMA_FT_S:
            raise ValueError(f"unknown turbulence probability of exceedance {probability!r}; "
                             f"valid: {', '.join(FIG7_SIGMA_FT_S)}")
        return float(np.interp(h_ft, FIG7_ALT_FT, FIG7_SIGMA_FT_S[probability]))
    pts = FIG7_LINES_FT[intensity]
    return float(np.interp(h_ft, [a for a, _ in pts], [s for _, s in pts]))


def _low_altitude(h_ft: float, intensity: str) -> tuple[float, float, float, float]:
    h = max(h_ft, 10.0)
    f = 0.177 + 0.000823 * h
    L_w = h
    L_uv = h / f**1.2
    sig_w = 0.1 * W20_KT[intensity] * _KT / _FT  # ft/s
    sig_uv = sig_w / f**0.4
    return L_uv * _FT, L_w * _FT, sig_uv * _FT, sig_w * _FT


def dryden_parameters(h_m: float, V_m_s: float, b_m: float, intensity: str = "moderate",
                      sigma_m_s: float | None = None,
                      probability: str | None = None) -> DrydenParameters:
    """MIL-F-8785C scale lengths and intensities at altitude ``h_m`` (see the module text).

    Parameters
    ----------
    h_m : float
        Altitude above ground [m] (> 0).
    V_m_s : float
        True airspeed [m/s] (> 0).
    b_m : float
        Wing span [m] (> 0).
    intensity : str
        "light", "moderate" or "severe" (figure 7's lines above 2000 ft, ``W_20`` below).
    sigma_m_s : float, optional
        Use this RMS intensity [m/s] for all three components instead.
    probability : str, optional
        Figure 7's probability-of-exceedance curve above 2000 ft instead of the named line.

    Raises
    ------
    ValueError
        Unknown intensity or probability, or a non-positive speed or span.
    """
    if intensity not in INTENSITIES:
        raise ValueError(f"unknown turbulence intensity {intensity!r}; valid: "
                         f"{', '.join(INTENSITIES)}")
    if not (V_m_s > 0 and b_m > 0):
        raise ValueError(f"turbulence needs a positive speed and span, got V = {V_m_s} m/s, "
                         f"b = {b_m} m")
    h_ft = max(float(h_m), 0.0) / _FT
    hi_L = 1750.0 * _FT
    hi_sig = fig7_sigma_ft_s(max(h_ft, 2000.0), intensity, probability) * _FT
    if h_ft <= 1000.0:
        L_uv, L_w, s_uv, s_w = _low_altitude(h_ft, intensity)
        regime = "low altitude"
    elif h_ft >= 2000.0:
        L_uv = L_w = hi_L
        s_uv = s_w = hi_sig
        regime = "medium/high altitude"
    else:
        lo = _low_altitude(1000.0, intensity)
        f = (h_ft - 1000.0) / 1000.0
        L_uv = lo[0] + f * (hi_L - lo[0])
        L_w = lo[1] + f * (hi_L - lo[1])
        s_uv = lo[2] + f * (hi_sig - lo[2])
        s_w = lo[3] + f * (hi_sig - lo[3])
        regime = "transition"
    name = intensity if probability is None else f"exceedance probability {probability}"
    if sigma_m_s is not None:
        s_uv = s_w = float(sigma_m_s)
        name = "custom"
    return DrydenParameters(float(h_m), float(V_m_s), float(b_m), s_uv, s_uv, s_w, L_uv, L_uv,
                            L_w, name, regime)


def dryden_psd(par: DrydenParameters, omega: Any) -> dict[str, np.ndarray]:
    """The MIL-F-8785C Dryden spectra at temporal frequencies ``omega`` [rad/s].

    Returns
    -------
    dict
        ``u_g, v_g, w_g`` [(m/s)^2/(rad/s)] and ``p_g, q_g, r_g`` [(rad/s)^2/(rad/s)],
        one-sided (their integrals over 0..inf are the variances).
    """
    w = np.asarray(omega, dtype=float)
    V, b = par.V_m_s, par.b_m

    def lateral(sig: float, L: float) -> np.ndarray:
        x = (L * w / V) ** 2
        return sig**2 * (L / (math.pi * V)) * (1 + 3 * x) / (1 + x) ** 2

    phi_u = par.sigma_u**2 * (2 * par.L_u / (math.pi * V)) / (1 + (par.L_u * w / V) ** 2)
    phi_v = lateral(par.sigma_v, par.L_v)
    phi_w = lateral(par.sigma_w, par.L_w)
    phi_p = (par.sigma_w**2 / (V * par.L_w) * 0.8 * (math.pi * par.L_w / (4 * b)) ** (1 / 3)
             / (1 + (4 * b * w / (math.pi * V)) ** 2))
    phi_q = (w / V) ** 2 / (1 + (4 * b * w / (math.pi * V)) ** 2) * phi_w
    phi_r = (w / V) ** 2 / (1 + (3 * b * w / (math.pi * V)) ** 2) * phi_v
    return {"u_g": phi_u, "v_g": phi_v, "w_g": phi_w, "p_g": phi_p, "q_g": phi_q,
            "r_g": phi_r}


@dataclass(frozen=True)
class DrydenFilter:
    """The exactly discretized Dryden shaping filters for one step ``dt``.

    ``s_next = Phi s + G n`` with ``n`` (:data:`N_NOISE`) standard normal samples; the gusts
    applied over the step from ``s`` are ``C s`` (:data:`GUST_NAMES`).

    Attributes
    ----------
    A, B, C : numpy.ndarray
        Continuous filters: ``ds/dt = A s + B xi``, gusts ``C s``; ``xi`` (4: u, v, w, p) white
        noise of intensity pi.
    Phi, G : numpy.ndarray
        Transition ``expm(A dt)`` (8x8) and a square root ``G G^T = Q_d`` (8x8) of the exact
        noise covariance of one step.
    dt : float
        Step [s].
    params : DrydenParameters
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    Phi: np.ndarray
    G: np.ndarray
    dt: float
    params: DrydenParameters

    def stationary_covariance(self) -> np.ndarray:
        """Covariance of the gusts ``C P C^T`` (6x6) from the discrete Lyapunov equation."""
        from scipy.linalg import solve_discrete_lyapunov

        P = solve_discrete_lyapunov(self.Phi, self.G @ self.G.T)
        return self.C @ P @ self.C.T


def _sqrt_psd(Q: np.ndarray) -> np.ndarray:
    """A square root ``G G^T = Q`` of a symmetric positive semi-definite matrix."""
    Q = 0.5 * (Q + Q.T)
    try:
        return np.linalg.cholesky(Q)
    except np.linalg.LinAlgError:
        ev, V = np.linalg.eigh(Q)
        return V * np.sqrt(np.clip(ev, 0.0, None))


def dryden_filter(par: DrydenParameters, dt: float,
                  components: tuple[str, ...] = GUST_NAMES) -> DrydenFilter:
    """Build and discretize the shaping filters (see the module text).

    Parameters
    ----------
    par : DrydenParameters
    dt : float
        Step [s] (> 0).
    components : tuple of str
        Gusts kept; the others have their output rows set to zero.
    """
    from scipy.linalg import expm

    V, b = par.V_m_s, par.b_m
    A = np.zeros((8, 8))
    B = np.zeros((8, 4))
    C = np.zeros((6, 8))
    # u: first order
    Tu = par.L_u / V
    A[0, 0], B[0, 0] = -1.0 / Tu, 1.0
    C[0, 0] = par.sigma_u * math.sqrt(2 * par.L_u / (math.pi * V)) / Tu

    def lateral(i: int, sig: float, L: float, row: int, col: int) -> None:
        T = L / V
        A[i, i + 1] = 1.0
        A[i + 1, i], A[i + 1, i + 1] = -1.0 / T**2, -2.0 / T
        B[i + 1, col] = 1.0
        k = sig * math.sqrt(L / (math.pi * V))
        C[row, i], C[row, i + 1] = k / T**2, k * math.sqrt(3.0) / T

    lateral(1, par.sigma_v, par.L_v, 1, 1)  # v: states 1, 2
    lateral(4, par.sigma_w, par.L_w, 2, 2)  # w: states 4, 5
    # r_g = (pi / 3b)(v_g - s_r), ds_r/dt = (v_g - s_r) / tau_r, tau_r = 3b / (pi V)
    tau_r = 3 * b / (math.pi * V)
    A[3, :] += C[1, :] / tau_r
    A[3, 3] -= 1.0 / tau_r
    C[5, :] = math.pi / (3 * b) * C[1, :]
    C[5, 3] -= math.pi / (3 * b)
    # q_g = -(pi / 4b)(w_g - s_q), ds_q/dt = (w_g - s_q) / tau_q, tau_q = 4b / (pi V)
    tau_q = 4 * b / (math.pi * V)
    A[6, :] += C[2, :] / tau_q
    A[6, 6] -= 1.0 / tau_q
    C[4, :] = -math.pi / (4 * b) * C[2, :]
    C[4, 6] += math.pi / (4 * b)
    # p: first order, tau_p = 4b / (pi V)
    K_p = par.sigma_w * math.sqrt(0.8 / V) * (math.pi / (4 * b)) ** (1 / 6) / par.L_w ** (1 / 3)
    A[7, 7], B[7, 3] = -1.0 / tau_q, 1.0
    C[3, 7] = K_p / tau_q
    for i, name in enumerate(GUST_NAMES):
        if name not in components:
            C[i, :] = 0.0
    # Van Loan: expm([[-A, B Q B^T], [0, A^T]] dt) = [[., F12], [0, F22]]
    n = 8
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = math.pi * B @ B.T
    M[n:, n:] = A.T
    E = expm(M * dt)
    Phi = E[n:, n:].T
    Qd = Phi @ E[:n, n:]
    G = np.zeros((n, n))
    for blk in ((0,), (1, 2, 3), (4, 5, 6), (7,)):  # independent noise per channel
        ix = np.ix_(blk, blk)
        G[ix] = _sqrt_psd(Qd[ix])
    return DrydenFilter(A, B, C, Phi, G, float(dt), par)


# --------------------------------------------------------------------------- noise
def _splitmix64(x: int) -> int:
    x = (x + 0x9E3779B97F4A7C15) & 0xFFFFFFFFFFFFFFFF
    z = x
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & 0xFFFFFFFFFFFFFFFF
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & 0xFFFFFFFFFFFFFFFF
    return z ^ (z >> 31)


def rng_seed_states(seed: int) -> tuple[float, ...]:
    """The generator's six initial states for an integer ``seed`` (>= 0), via SplitMix64.

    Raises
    ------
    ValueError
        A negative or non-integer seed.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"noise seed must be a whole number >= 0, got {seed!r}")
    out, x = [], int(seed)
    for m in (RNG_M1,) * 3 + (RNG_M2,) * 3:
        x = _splitmix64(x)
        out.append(float(1 + x % (m - 1)))  # never all zero in a component
    return tuple(out)


def _uniform(st: list[Any]) -> tuple[Any, list[Any]]:
    """One step of MRG32k3a in CasADi: ``(u in (0, 1), next states)``."""
    s10, s11, s12, s20, s21, s22 = st
    p1 = ca.fmod(_A12 * s11 - _A13N * s10, RNG_M1)
    p1 = ca.if_else(p1 < 0, p1 + RNG_M1, p1)
    p2 = ca.fmod(_A21 * s22 - _A23N * s20, RNG_M2)
    p2 = ca.if_else(p2 < 0, p2 + RNG_M2, p2)
    u = ca.if_else(p1 <= p2, p1 - p2 + RNG_M1, p1 - p2) / (RNG_M1 + 1.0)
    return u, [s11, s12, p1, s21, s22, p2]


def rng_normals(state: Any, n: int = N_NOISE) -> tuple[list[Any], list[Any]]:
    """``n`` (even) standard normal samples from the generator states, symbolically.

    Parameters
    ----------
    state : sequence of 6 CasADi expressions
        The generator's states.
    n : int
        Number of samples (even; default :data:`N_NOISE`).

    Returns
    -------
    (normals, next_state)
    """
    st = [state[i] for i in range(N_RNG)]
    out: list[Any] = []
    for _ in range(n // 2):
        u1, st = _uniform(st)
        u2, st = _uniform(st)
        r = ca.sqrt(-2.0 * ca.log(u1))
        out += [r * ca.cos(2 * math.pi * u2), r * ca.sin(2 * math.pi * u2)]
    return out, st


def noise_reference(seed: int, n_steps: int, n: int = N_NOISE) -> np.ndarray:
    """The same normal samples as the graph, computed with Python integers (for checks).

    Returns
    -------
    numpy.ndarray, shape (n_steps, n)
    """
    s = [int(v) for v in rng_seed_states(seed)]
    out = np.empty((n_steps, n))

    def uniform() -> float:
        p1 = (_A12 * s[1] - _A13N * s[0]) % RNG_M1
        p2 = (_A21 * s[5] - _A23N * s[3]) % RNG_M2
        s[0], s[1], s[2], s[3], s[4], s[5] = s[1], s[2], p1, s[4], s[5], p2
        return ((p1 - p2 + RNG_M1) if p1 <= p2 else (p1 - p2)) / (RNG_M1 + 1.0)

    for k in range(n_steps):
        for j in range(n // 2):
            u1, u2 = uniform(), uniform()
            r = math.sqrt(-2.0 * math.log(u1))
            out[k, 2 * j] = r * math.cos(2 * math.pi * u2)
            out[k, 2 * j + 1] = r * math.sin(2 * math.pi * u2)
    return out


def turbulence_step(filt: DrydenFilter) -> ca.Function:
    """``casice_turbulence_step(s[8], rng[6]) -> (s_next, rng_next, gust[6])``.

    The piece of the closed loop that makes the turbulence: the gusts over the step are
    ``C s``; the filter advances with 8 fresh normal samples.
    """
    s = ca.SX.sym("s", 8)
    r = ca.SX.sym("rng", N_RNG)
    nrm, r_next = rng_normals(r)
    s_next = ca.mtimes(ca.DM(filt.Phi), s) + ca.mtimes(ca.DM(filt.G), ca.vertcat(*nrm))
    gust = ca.mtimes(ca.DM(filt.C), s)
    return ca.Function("casice_turbulence_step", [s, r], [s_next, ca.vertcat(*r_next), gust],
                       ["s", "rng"], ["s_next", "rng_next", "gust"])


def turbulence_run(filt: DrydenFilter, seed: int, n_steps: int,
                   chunk: int = 65536) -> np.ndarray:
    """The gust time history of :func:`turbulence_step` from rest, ``n_steps`` samples.

    The filter starts from a sample of its stationary distribution drawn with the seeded
    generator (as the closed loop does), so there is no start-up transient.

    Returns
    -------
    numpy.ndarray, shape (n_steps, 6)
        :data:`GUST_NAMES` at each step [m/s, rad/s].
    """
    step = turbulence_step(filt)
    s0, r0 = stationary_start(filt, seed)
    run = step.mapaccum("casice_turbulence_run", min(chunk, n_steps), [0, 1], [0, 1])
    out = []
    s, r, left = s0, r0, n_steps
    while left > 0:
        S, R, Gm = run(s, r)
        Gm = np.asarray(Gm).T
        take = min(left, Gm.shape[0])
        out.append(Gm[:take])
        s, r = np.asarray(S)[:, -1], np.asarray(R)[:, -1]
        left -= take
    return np.vstack(out)


def stationary_start(filt: DrydenFilter, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Initial filter state (a draw from the stationary covariance) and generator state.

    The draw uses the first 8 normal samples of the seeded generator, computed by the same
    graph, so Python and C start identically; the generator state returned is after them.
    """
    from scipy.linalg import solve_discrete_lyapunov

    P = solve_discrete_lyapunov(filt.Phi, filt.G @ filt.G.T)
    Lp = _sqrt_psd(P)
    r = ca.SX.sym("r", N_RNG)
    nrm, r_next = rng_normals(r)
    f = ca.Function("n0", [r], [ca.vertcat(*nrm), ca.vertcat(*r_next)])
    n0, r1 = f(np.array(rng_seed_states(seed)))
    return Lp @ np.asarray(n0).ravel(), np.asarray(r1).ravel()


# --------------------------------------------------------------------------- discrete gust
def gust_profile(x: Any, length_m: float, hold_m: float = 0.0, returns: bool = True) -> Any:
    """Shape factor 0..1 of the ``1 - cos`` gust at distance ``x`` [m] since its start.

    ``(1 - cos(pi x / d)) / 2`` for ``0 <= x <= d``, 1 up to ``d + hold``, then (``returns``)
    ``(1 + cos(pi (x - d - hold) / d)) / 2`` down to 0 at ``2 d + hold``; 0 before the start.
    """
    d = float(length_m)
    up = 0.5 * (1 - ca.cos(math.pi * ca.fmin(ca.fmax(x, 0.0), d) / d))
    v = ca.if_else(x < 0, 0.0, up)
    if returns:
        xd = x - d - hold_m
        down = 0.5 * (1 + ca.cos(math.pi * ca.fmin(ca.fmax(xd, 0.0), d) / d))
        v = ca.if_else(xd > 0, down, v)
    return v
