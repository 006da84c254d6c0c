"""Trim envelope: trim settings vs ice time and the level-flight speed envelope."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..model.symbolic_model import Model
from .api import Exposure, TrimError, Trimmer, TrimResult, max_exposure, trim_sweep

__all__ = [
    "EnvelopePoint",
    "TrimTable",
    "required_throttle",
    "speed_envelope",
    "trim_vs_ice",
]


@dataclass(frozen=True)
class TrimTable:
    """Trim settings vs ice time at one condition (the thesis's Table 3 analogue)."""

    t_ice_min: np.ndarray
    results: tuple[TrimResult | TrimError, ...]
    exposure: Exposure
    altitude_m: float
    speed_m_s: float

    def rows(self) -> list[dict[str, float | str | None]]:
        """One dict per ice time: alpha, theta, elevator [deg], throttle, binding."""
        out = []
        for t, r in zip(self.t_ice_min, self.results, strict=True):
            if isinstance(r, TrimError):
                out.append({"t_ice_min": float(t), "feasible": False, "alpha_deg": None,
                            "theta_deg": None, "elevator_deg": None, "throttle": None,
                            "binding": r.binding,
                            "throttle_required": r.required.get("throttle")})
            else:
                out.append({"t_ice_min": float(t), "feasible": True, "alpha_deg": r.alpha_deg,
                            "theta_deg": r.theta_deg, "elevator_deg": r.elevator_deg,
                            "throttle": r.throttle[0], "binding": None,
                            "throttle_required": r.throttle[0]})
        return out


def trim_vs_ice(model: Model | Trimmer, altitude_m: float = 4450.0, speed_m_s: float = 125.0,
                t_values: Sequence[float] | None = None, step_min: float = 0.25,
                progress: Callable[[int, int], None] | None = None) -> TrimTable:
    """Level-flight trim vs ice time, from 0 past the loss of trim.

    Parameters
    ----------
    model
        Model or Trimmer.
    altitude_m, speed_m_s
        Condition [m], [m/s].
    t_values
        Ice times [min]; default 0 to one step past the loss of trim (at most t_model_max).
    step_min
        Spacing of the default ice times [min].
    progress
        Called as ``progress(done, total)`` after each point.
    """
    tr = model if isinstance(model, Trimmer) else Trimmer(model)
    exp = max_exposure(tr, altitude_m=altitude_m, speed_m_s=speed_m_s)
    if t_values is None:
        t_end = min(exp.t_max_min + 2 * step_min, tr.model.t_model_max_min)
        t_values = np.round(np.arange(0.0, t_end + 1e-9, step_min), 10)
    t_arr = np.asarray(t_values, float)
    res = trim_sweep(tr, "t_ice_min", t_arr, progress=progress, altitude_m=altitude_m,
                     speed_m_s=speed_m_s)
    return TrimTable(t_arr, tuple(res), exp, altitude_m, speed_m_s)


@dataclass(frozen=True)
class EnvelopePoint:
    """Level-flight speed range at one altitude and ice time; NaN where no level flight exists."""

    altitude_m: float
    t_ice_min: float
    v_min_m_s: float
    v_min_limit: str  # "stall" or "thrust" (or "none")
    v_max_m_s: float
    v_max_limit: str  # "thrust" (or "none")
    alpha_stall_deg: float
    low_pocket: bool = False  # a slower trimmable range exists below a thrust-limited gap


def required_throttle(tr: Trimmer, altitude_m: float, speeds: Sequence[float],
                      t_ice_min: float) -> np.ndarray:
    """Throttle that level flight would need at each speed, ignoring the throttle limit.

    NaN where no equilibrium exists even without limits (beyond the stall). Solved along the
    speeds with warm starts (the drag curve in units of available thrust).
    """
    out = []
    z0: np.ndarray | None = None
    cap = tr.model.alpha_cap_rad(t_ice_min)
    for V in speeds:
        rt = tr.solve_relaxed(tr.condition(altitude_m, float(V), t_ice_min), warm_start=z0)
        if rt.converged and rt.alpha_rad <= cap + 1e-9:
            out.append(rt.throttle[0])
            z0 = rt.z
        else:
            out.append(math.nan)
    return np.asarray(out)


def speed_envelope(model: Model | Trimmer, altitude_m: float, t_values: Sequence[float],
                   progress: Callable[[int, int], None] | None = None,
                   v_grid: Sequence[float] | None = None) -> list[EnvelopePoint]:
    """Minimum (stall- or thrust-limited) and maximum (thrust-limited) level-flight speed.

    At each ice time the throttle required for level flight is computed along a speed grid
    (:func:`required_throttle`). The envelope is the connected range of trimmable speeds that
    contains the fastest one: its upper end is solved exactly as the free-speed trim at full
    throttle; its lower end is the stall speed (the trim with the angle of attack at the stall
    angle) when the range reaches down to it, else the low-speed full-throttle trim. A separate,
    slower trimmable pocket below a thrust-limited gap is flagged with ``low_pocket``. NaN where
    no level flight exists. Compressibility drag and a structural Vmo are not modelled.
    """
    tr = model if isinstance(model, Trimmer) else Trimmer(model)
    m = tr.model
    thr_max = float(m.input_bounds()[1][5])
    grid = np.asarray(v_grid if v_grid is not None else np.arange(50.0, 290.01, 5.0))
    out: list[EnvelopePoint] = []
    ts = list(t_values)
    for i, t in enumerate(ts):
        a_st = m.alpha_cap_rad(t)
        need = required_throttle(tr, altitude_m, grid, t)
        ok = np.isfinite(need) & (need <= thr_max)
        v_min = v_max = math.nan
        vmin_lim = vmax_lim = "none"
        pocket = False
        if ok.any():
            hi_i = int(np.flatnonzero(ok)[-1])
            lo_i = hi_i
            while lo_i > 0 and ok[lo_i - 1]:
                lo_i -= 1
            pocket = bool(ok[:lo_i].any())
            if hi_i + 1 < len(grid):
                v_max = _full_throttle_speed(tr, altitude_m, t, thr_max, grid[hi_i],
                                             grid[hi_i + 1], need[hi_i], need[hi_i + 1])
                vmax_lim = "thrust" if math.isfinite(v_max) else "none"
            if lo_i == 0 or not np.isfinite(need[lo_i - 1]):
                try:
                    r = tr.solve(altitude_m, None, t, alpha_deg=math.degrees(a_st))
                    v_min, vmin_lim = r.speed_m_s, "stall"
                except TrimError:
                    v_min, vmin_lim = float(grid[lo_i]), "stall"
            else:
                v_min = _full_throttle_speed(tr, altitude_m, t, thr_max, grid[lo_i - 1],
                                             grid[lo_i], need[lo_i - 1], need[lo_i])
                vmin_lim = "thrust" if math.isfinite(v_min) else "none"
        out.append(EnvelopePoint(altitude_m, float(t), v_min, vmin_lim, v_max, vmax_lim,
                                 math.degrees(a_st), pocket))
        if progress:
            progress(i + 1, len(ts))
    return out


def _full_throttle_speed(tr: Trimmer, h: float, t: float, thr: float, v_a: float, v_b: float,
                         n_a: float, n_b: float) -> float:
    """Free-speed trim at full throttle, started where the required throttle crosses it."""
    if not (math.isfinite(n_a) and math.isfinite(n_b)) or n_a == n_b:
        v0 = 0.5 * (v_a + v_b)
    else:
        v0 = v_a + (thr - n_a) * (v_b - v_a) / (n_b - n_a)
    try:
        ws = tr.solve(h, float(v0), t, throttle=None)
    except TrimError as exc:
        ws = exc if exc.z_relaxed is not None else None
    z0 = None
    if isinstance(ws, TrimResult):
        z0 = np.r_[ws.x, ws.u, ws.turn_rate_rad_s]
    elif ws is not None:
        z0 = ws.z_relaxed
    try:
        r = tr.solve(h, None, t, throttle=thr, warm_start=z0)
    except TrimError:
        return math.nan
    return r.speed_m_s if min(v_a, v_b) - 1.0 <= r.speed_m_s <= max(v_a, v_b) + 1.0 else math.nan

