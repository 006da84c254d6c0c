"""Figures of trim vs ice time and of the level-flight speed envelope."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np

from ..trimming.envelope import EnvelopePoint, TrimTable
from . import CLEAN_ICED_COLORS

__all__ = ["fig_required_throttle", "fig_speed_envelope", "fig_trim_vs_ice"]


def fig_trim_vs_ice(table: TrimTable, title: str = "") -> plt.Figure:
    """Elevator, throttle, angle of attack and pitch attitude for level flight vs ice time."""
    rows = table.rows()
    t = np.array([r["t_ice_min"] for r in rows])
    feas = np.array([r["feasible"] for r in rows])

    def col(k: str) -> np.ndarray:
        return np.array([np.nan if r[k] is None else r[k] for r in rows], float)

    fig, axs = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True)
    t_lost = table.exposure.t_max_min
    panels = [("elevator_deg", "mean elevator [deg] (TE down +)"), ("throttle", "throttle [-]"),
              ("alpha_deg", "angle of attack [deg]"), ("theta_deg", "pitch attitude [deg]")]
    for ax, (k, lab) in zip(axs.flat, panels, strict=True):
        ax.plot(t[feas], col(k)[feas], "o-", color=CLEAN_ICED_COLORS[1], ms=4, label="trimmed")
        if k == "throttle":
            need = col("throttle_required")
            ax.plot(t[~feas], need[~feas], "x--", color=CLEAN_ICED_COLORS[4], ms=5,
                    label="required (beyond the limit)")
            ax.axhline(1.0, color="k", lw=1, ls=":", label="throttle limit")
            ax.legend(fontsize=8, loc="upper left")
        if table.exposure.binding is not None:
            ax.axvline(t_lost, color=CLEAN_ICED_COLORS[4], lw=1, ls="--")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    for ax in axs[1]:
        ax.set_xlabel("time in icing t_ice [min]")
    lost = (f"level flight lost at t_ice = {t_lost:.2f} min ({table.exposure.binding} limit)"
            if table.exposure.binding else "level flight trimmable throughout")
    fig.suptitle(f"{title}\nTrim for level flight at {table.altitude_m:g} m, "
                 f"{table.speed_m_s:g} m/s; {lost}".strip(), fontsize=10)
    fig.tight_layout()
    return fig


def fig_speed_envelope(envelopes: Mapping[float, Sequence[EnvelopePoint]],
                       title: str = "") -> plt.Figure:
    """Minimum and maximum level-flight speed vs ice time, one colour per altitude."""
    fig, ax = plt.subplots(figsize=(8, 5))
    colors = [CLEAN_ICED_COLORS[0], CLEAN_ICED_COLORS[2], CLEAN_ICED_COLORS[4]]
    for (h, pts), c in zip(sorted(envelopes.items()), colors * 3, strict=False):
        t = np.array([p.t_ice_min for p in pts])
        lo = np.array([p.v_min_m_s for p in pts])
        hi = np.array([p.v_max_m_s for p in pts])
        ax.fill_between(t, lo, hi, color=c, alpha=0.15)
        ax.plot(t, hi, "-", color=c, lw=2, label=f"{h:g} m: maximum (thrust)")
        ax.plot(t, lo, "--", color=c, lw=2, label=f"{h:g} m: minimum (stall/thrust)")
    ax.set_xlabel("time in icing t_ice [min]")
    ax.set_ylabel("true airspeed [m/s]")
    ax.set_title(f"{title}\nLevel-flight speed envelope vs ice time".strip(), fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=1, loc="upper right")
    fig.tight_layout()
    return fig


def fig_required_throttle(speeds: np.ndarray, curves: Mapping[float, np.ndarray],
                          altitude_m: float, title: str = "") -> plt.Figure:
    """Throttle needed for level flight vs speed (the drag curve) for several ice times."""
    fig, ax = plt.subplots(figsize=(8, 5))
    for (t, thr), c in zip(sorted(curves.items()), CLEAN_ICED_COLORS * 2, strict=False):
        ax.plot(speeds, thr, "-", color=c, lw=2, label=f"t_ice = {t:g} min")
    ax.axhline(1.0, color="k", lw=1, ls=":", label="throttle limit")
    ax.set_xlabel("true airspeed [m/s]")
    ax.set_ylabel("throttle required for level flight [-]")
    ax.set_ylim(0, 2.0)
    ax.set_title(f"{title}\nThrottle required for level flight at {altitude_m:g} m".strip(),
                 fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
