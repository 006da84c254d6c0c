"""Figure of the icing attribution: per modal parameter, the change from clean by channel."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Patch

from ..analysis.attribution import (
    CHANNELS,
    EVALUATION_POINTS,
    PLOT_QUANTITIES,
    QUANTITIES,
    AttributionStudy,
)
from . import CLEAN_ICED_COLORS

__all__ = ["GROUPS", "fig_attribution"]

#: Bar groups of each panel: the channels, what neither method attributes, the actual change.
GROUPS: tuple[str, ...] = (*CHANNELS, "remainder", "actual")

_SHORT = {
    "short_period.wn_rad_s": ("short-period frequency", "Δω_n,sp [rad/s]"),
    "short_period.zeta": ("short-period damping", "Δζ_sp [-]"),
    "short_period.cap": ("CAP = ω_sp²/(n/α)", "ΔCAP [(rad/s)²/(g/rad)]"),
    "phugoid.wn_rad_s": ("phugoid frequency", "Δω_n,ph [rad/s]"),
    "phugoid.zeta": ("phugoid damping", "Δζ_ph [-]"),
    "dutch_roll.wn_rad_s": ("Dutch-roll frequency", "Δω_n,d [rad/s]"),
    "dutch_roll.zeta": ("Dutch-roll damping", "Δζ_d [-]"),
    "roll.tau_s": ("roll time constant", "Δτ_R [s]"),
    "spiral.real_1_s": ("spiral eigenvalue λ_s", "Δλ_s [1/s] (> 0: more divergent)"),
}


_BY_KEY = {q.key: q for q in QUANTITIES}


def _time_colors(n: int) -> list[str]:
    pick = np.linspace(1, len(CLEAN_ICED_COLORS) - 1, max(n, 1)).round().astype(int)
    return [CLEAN_ICED_COLORS[i] for i in pick[:n]]


def fig_attribution(study: AttributionStudy, at: str | None = None) -> plt.Figure:
    """Bar charts of the attribution: one panel per modal parameter (:data:`PLOT_QUANTITIES`).

    In each panel the groups are the channels, the remainder (first order: actual − Σ first
    order; one at a time: the interaction remainder) and the actual change; within a group one
    bar per ice time and method (solid: exact first order at ``at``; hatched: one channel at a
    time, finite, re-trimmed), so that for either method the channel bars and the remainder add
    up to the actual change. The spiral panel shows its eigenvalue, not its time constant,
    which passes through infinity when the root changes sign.

    Parameters
    ----------
    study
        The attribution study.
    at
        Evaluation point of the first-order bars (default each result's primary one).

    Returns
    -------
    matplotlib.figure.Figure
    """
    res = study.results
    if not res:
        raise ValueError("the attribution study has no results to plot")
    keys = list(PLOT_QUANTITIES)
    ncol = 3
    nrow = math.ceil(len(keys) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(17, 4.3 * nrow), squeeze=False)
    colors = _time_colors(len(res))
    nbar = 2 * len(res)
    width = 0.8 / nbar
    x = np.arange(len(GROUPS))
    for ax, key in zip(axes.flat, keys, strict=False):
        for j, r in enumerate(res):
            a = at or r.primary
            fo, oat, act = r.first_order(key, a), r.one_at_a_time(key), r.actual(key)
            v_fo = [fo[c] for c in CHANNELS] + [act - r.first_order_total(key, a), act]
            v_oat = [oat[c] for c in CHANNELS] + [r.interaction(key), math.nan]
            off = (2 * j - nbar / 2 + 0.5) * width
            ax.bar(x + off, v_fo, width, color=colors[j], edgecolor="black", linewidth=0.4)
            ax.bar(x + off + width, v_oat, width, color="white", edgecolor=colors[j],
                   hatch="////", linewidth=0.8)
        q = _BY_KEY[key]
        title, ylabel = _SHORT.get(key, (q.label, f"Δ [{q.unit}]"))
        ax.set_title(title, fontsize=11)
        ax.set_ylabel(ylabel)
        ax.set_xticks(x, GROUPS, fontsize=9)
        ax.axhline(0.0, color="black", linewidth=0.6)
        ax.axvline(len(CHANNELS) - 0.5, color="0.6", linewidth=0.6, linestyle=":")
        ax.grid(axis="y", alpha=0.3)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
    for ax in list(axes.flat)[len(keys):]:
        ax.set_visible(False)
    handles = []
    for j, r in enumerate(res):
        g = math.degrees(r.gamma_rad)
        cond = "level" if r.flight_condition == "level" else f"γ = {g:+.2f}°"
        handles.append(Patch(facecolor=colors[j], edgecolor="black",
                             label=f"t_ice = {r.t_ice_min:g} min ({cond})"))
    a0 = at or res[0].primary
    handles += [Patch(facecolor="0.55", edgecolor="black",
                      label=f"solid: exact first order at s = {EVALUATION_POINTS[a0]:g}"),
                Patch(facecolor="white", edgecolor="0.3", hatch="////",
                      label="hatched: one channel at a time (finite, re-trimmed)")]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=10,
               frameon=False, bbox_to_anchor=(0.5, -0.005))
    fig.suptitle(f"Change from clean of the modal parameters, by icing channel — "
                 f"{study.aircraft}\nremainder: actual − Σ first order (solid) or interaction "
                 "(hatched); every variant trimmed at the iced aircraft's flight-path angle",
                 fontsize=12)
    fig.tight_layout(rect=(0, 0.04, 1, 0.95))
    return fig
