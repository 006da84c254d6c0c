"""MIL-F-8785C Level regions of the s-plane and of the CAP chart, computed from the criteria.

The Level a pole would get is evaluated on a grid with the same rules as
:func:`casice.hq.grading.grade` (per requirement the first Level whose limits all hold, else 4; per
mode
the worst requirement), vectorised, from the public limits :func:`casice.hq.grading.level_limits`.
The tests compare these grids with :func:`casice.hq.grading.grade` at sampled poles.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import numpy as np

__all__ = [
    "REGION_MODES",
    "cap_level_grid",
    "level_limits",
    "mode_level_grid",
]

#: Modes with an s-plane Level region (the oscillatory ones on the plane, the real ones as
#: bands of the real part).
REGION_MODES: tuple[str, ...] = ("short_period", "phugoid", "dutch_roll", "roll", "spiral")
_LN2 = math.log(2.0)


@cache
def level_limits(aircraft_class: str, category: str) -> dict[int, Any]:
    """The :class:`casice.hq.grading.LevelLimits` of Levels 1, 2 and 3 for a class and category."""
    from ..hq.grading import level_limits as hq_level_limits

    return {lv: hq_level_limits(aircraft_class, category, lv) for lv in (1, 2, 3)}


def _req_level(passes: dict[int, np.ndarray | bool]) -> np.ndarray:
    """Level of one requirement: the first of 1, 2, 3 whose checks pass, else 4."""
    p1, p2, p3 = (np.asarray(passes.get(lv, True)) for lv in (1, 2, 3))
    return np.where(p1, 1, np.where(p2, 2, np.where(p3, 3, 4)))


def _between(value: np.ndarray, lo: float | None, hi: float | None) -> np.ndarray | bool:
    """``lo <= value <= hi`` with None as no bound (True where neither is set)."""
    ok: np.ndarray | bool = True
    if lo is not None:
        ok = ok & (value >= lo)
    if hi is not None:
        ok = ok & (value <= hi)
    return ok


def _levels(lim: dict[int, Any], value: np.ndarray, lo: Any, hi: Any = None) -> np.ndarray:
    """Level of a requirement whose bounds at Level ``lv`` are ``lo(L)``, ``hi(L)``."""
    return _req_level({lv: _between(value, lo(lim[lv]), hi(lim[lv]) if hi else None)
                       for lv in (1, 2, 3)})


def mode_level_grid(mode: str, sigma: np.ndarray, omega: np.ndarray, aircraft_class: str,
                    category: str, n_alpha: float | None = None,
                    phi_beta: float | None = None) -> np.ndarray:
    """MIL-F-8785C Level (1-4) of a pole ``sigma + j omega`` of ``mode``, on a grid.

    Parameters
    ----------
    mode
        One of :data:`REGION_MODES`.
    sigma, omega
        Real part [1/s] and imaginary part [rad/s] of the pole (broadcast together). For the
        real-root modes (roll, spiral) only ``sigma`` matters.
    aircraft_class, category
        MIL-F-8785C class and category.
    n_alpha
        Load-factor sensitivity [g/rad] for the short-period CAP and n/alpha limits (without it
        they are not applied, as :func:`casice.hq.grading.grade` skips them).
    phi_beta
        Dutch-roll |phi/beta| for the raised zeta*wn minimum.

    Returns
    -------
    ndarray of int
        Level of each grid point; 4 = worse than Level 3.
    """
    lim = level_limits(aircraft_class, category)
    s, w = np.broadcast_arrays(np.asarray(sigma, float), np.abs(np.asarray(omega, float)))
    wn = np.hypot(s, w)
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(wn > 0, -s / wn, 1.0)
        t2 = np.where(s > 0, _LN2 / s, np.inf)  # time to double (inf: not divergent)
    reqs: list[np.ndarray] = []
    if mode == "short_period":
        reqs.append(_levels(lim, zeta, lambda L: L.sp_zeta.minimum, lambda L: L.sp_zeta.maximum))
        reqs += _sp_frequency(lim, np.full_like(wn, np.nan) if n_alpha is None
                              else np.full_like(wn, n_alpha), wn, n_alpha is not None)
    elif mode == "phugoid":
        reqs.append(_req_level({1: zeta >= (lim[1].ph_zeta_min or 0.0),
                                2: zeta >= (lim[2].ph_zeta_min or 0.0),
                                3: t2 >= (lim[3].ph_t2_min_s or 0.0)}))
    elif mode == "dutch_roll":
        x = wn**2 * phi_beta if phi_beta is not None else None
        passes: dict[int, np.ndarray | bool] = {}
        for lv in (1, 2, 3):
            L = lim[lv]
            zw = np.full_like(wn, L.dr_zeta_wn_min_rad_s or 0.0)
            if x is not None:
                trig = L.dr_phi_beta_trigger_rad2_s2
                zw = zw + np.where(x > trig, L.dr_phi_beta_increment_s_rad * (x - trig), 0.0)
            with np.errstate(divide="ignore", invalid="ignore"):
                req = np.maximum(L.dr_zeta_min, np.where(wn > 0, zw / wn, np.inf))
            if L.dr_zeta_cap is not None:
                req = np.minimum(req, L.dr_zeta_cap)
            passes[lv] = zeta >= req
        reqs.append(_req_level(passes))
        reqs.append(_levels(lim, wn, lambda L: L.dr_wn_min_rad_s))
    elif mode == "roll":
        with np.errstate(divide="ignore"):
            tau = np.where(s < 0, -1.0 / s, np.inf)
        reqs.append(_levels(lim, tau, lambda L: None, lambda L: L.roll_tau_max_s))
    elif mode == "spiral":
        reqs.append(_levels(lim, t2, lambda L: L.spiral_t2_min_s))
    else:
        raise ValueError(f"no s-plane region for mode {mode!r}; valid: {', '.join(REGION_MODES)}")
    return np.max(np.stack(reqs), axis=0).astype(int)


def _sp_frequency(lim: dict[int, Any], na: np.ndarray, wn: np.ndarray, with_n_alpha: bool
                  ) -> list[np.ndarray]:
    """The short period's CAP, wn floor and n/alpha floor requirements (as graded)."""
    reqs = []
    if with_n_alpha:
        reqs.append(_levels(lim, wn**2 / na, lambda L: L.sp_cap.minimum,
                            lambda L: L.sp_cap.maximum))
    if any(lim[lv].sp_wn_min_rad_s is not None for lv in (1, 2, 3)):
        reqs.append(_levels(lim, wn, lambda L: L.sp_wn_min_rad_s))
    if with_n_alpha and any(lim[lv].sp_n_alpha_min_g_per_rad is not None for lv in (1, 2, 3)):
        reqs.append(_levels(lim, na, lambda L: L.sp_n_alpha_min_g_per_rad))
    return reqs


def cap_level_grid(n_alpha: np.ndarray, wn: np.ndarray, aircraft_class: str,
                   category: str) -> np.ndarray:
    """Level (1-4) of the short period's frequency requirements on an (n/alpha, wn_sp) grid.

    The CAP limits (lines of constant wn^2/(n/alpha)) and the wn and n/alpha floors, as
    :func:`casice.hq.grading.grade` applies them; the damping requirement is not part of the chart.
    """
    lim = level_limits(aircraft_class, category)
    na, w = np.broadcast_arrays(np.asarray(n_alpha, float), np.asarray(wn, float))
    return np.max(np.stack(_sp_frequency(lim, na, w, True)), axis=0).astype(int)
