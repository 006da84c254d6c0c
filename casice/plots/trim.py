"""Figures of trim vs ice time and of the level-flight speed envelope."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np

from ..trimming.envelope import EnvelopePoint, TrimTable
from . import CLEAN_ICED_COLORS

__all__ = ["fig_required_throttle", "fig_speed_envelope", "fig_trim_vs_ice", "mark_data_end"]


def _min_span(ax: plt.Axes, values: np.ndarray, span: float) -> None:
    """Give an axis at least ``span`` of range about its data (a change of 0.01 deg is not
    drawn as a slope across the whole panel)."""
    v = values[np.isfinite(values)]
    if not v.size:
        return
    lo, hi = float(v.min()), float(v.max())
    if hi - lo < span:
        mid = 0.5 * (lo + hi)
        ax.set_ylim(mid - 0.5 * span, mid + 0.5 * span)


def mark_data_end(ax: plt.Axes, t_data_end_min: float | None, t_max_min: float) -> None:
    """Shade the ice times past the end of the icing data, where every effect is held at its
    last value (a modelling device, not physics)."""
    if t_data_end_min is None or not t_data_end_min < t_max_min:
        return
    ax.axvspan(t_data_end_min, t_max_min, color="0.85", alpha=0.45, lw=0, zorder=0)
    ax.annotate(f"icing data end ({t_data_end_min:g} min):\neffects held", (t_data_end_min, 0.98),
                xycoords=("data", "axes fraction"), xytext=(3, 0), textcoords="offset points",
                ha="left", va="top", fontsize=7, color="0.35")


def fig_trim_vs_ice(table: TrimTable, title: str = "",
                    others: Mapping[str, TrimTable] | None = None,
                    alpha_stall_deg: Callable[[float], float | None] | None = None,
                    t_data_end_min: float | None = None, label: str = "trimmed"
                    ) -> plt.Figure:
    """Throttle, angle of attack and elevator for level flight vs ice time.

    In level flight the pitch attitude equals the angle of attack (theta = alpha + gamma,
    gamma = 0), so one panel shows both; the iced stall angle is drawn beside it.

    Parameters
    ----------
    table
        The trim table of the study's icing data set.
    title
        First title line.
    others
        Label -> trim table of the same condition on another icing data set, drawn thin.
    alpha_stall_deg
        Iced stall angle [deg] at an ice time [min] (None: not drawn).
    t_data_end_min
        End of the icing data [min]: later ice times are shaded (effects held).
    label
        Legend label of ``table``'s series.
    """
    rows = table.rows()
    t = np.array([r["t_ice_min"] for r in rows])
    feas = np.array([r["feasible"] for r in rows])

    def col(rs: list, k: str) -> np.ndarray:
        return np.array([np.nan if r[k] is None else r[k] for r in rs], float)

    fig, axs = plt.subplots(1, 3, figsize=(13, 4.4), sharex=True)
    t_lost = table.exposure.t_max_min
    main = label
    t_end = max([float(t.max())] + [float(np.max(o.t_ice_min)) for o in (others or {}).values()])
    panels = [("throttle", "throttle [-]"),
              ("alpha_deg", "angle of attack = pitch attitude [deg]\n(level flight: gamma = 0)"),
              ("elevator_deg", "mean elevator [deg] (TE down +)")]
    other_styles = ("s--", "^:", "d-.")
    for ax, (k, lab) in zip(axs.flat, panels, strict=True):
        ax.plot(t[feas], col(rows, k)[feas], "o-", color=CLEAN_ICED_COLORS[1], ms=4, label=main,
                zorder=4)
        for (name, tab), sty in zip((others or {}).items(), other_styles, strict=False):
            orows = tab.rows()
            ot = np.array([r["t_ice_min"] for r in orows])
            of = np.array([r["feasible"] for r in orows])
            ax.plot(ot[of], col(orows, k)[of], sty, color="0.35", ms=3.5, lw=1.1, mfc="none",
                    label=name, zorder=3)
        if k == "throttle":
            need = col(rows, "throttle_required")
            ax.plot(t[~feas], need[~feas], "x--", color=CLEAN_ICED_COLORS[4], ms=5,
                    label="required (beyond the limit)")
            ax.axhline(1.0, color="k", lw=1, ls=":", label="throttle limit")
        if k == "alpha_deg" and alpha_stall_deg is not None:
            ts = np.linspace(0.0, t_end, 101)
            st = np.array([np.nan if alpha_stall_deg(x) is None else alpha_stall_deg(x)
                           for x in ts], float)
            if np.isfinite(st).any():
                ax.plot(ts, st, "-", color=CLEAN_ICED_COLORS[5], lw=1.4,
                        label=f"iced stall angle ({label.split(' icing')[0]})")
                ax.set_ylim(0, np.nanmax(st) * 1.08)
        if k == "elevator_deg":
            # a 1 deg minimum span: variations of hundredths of a degree read as flat
            _min_span(ax, col(rows, k), 1.0)
        if table.exposure.binding is not None:
            ax.axvline(t_lost, color=CLEAN_ICED_COLORS[4], lw=1, ls="--")
        mark_data_end(ax, t_data_end_min, t_end)
        ax.set_xlim(-0.02 * t_end, 1.02 * t_end)
        ax.set_ylabel(lab)
        ax.set_xlabel("time in icing t_ice [min]")
        ax.grid(alpha=0.3)
    handles, labels = [], []
    for ax in axs:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 5), fontsize=8,
               frameon=False, bbox_to_anchor=(0.5, -0.02))
    lost = (f"level flight lost at t_ice = {t_lost:.2f} min ({table.exposure.binding} limit)"
            if table.exposure.binding else "level flight trimmable throughout")
    fig.suptitle(f"{title}\nTrim for level flight at {table.altitude_m:g} m, "
                 f"{table.speed_m_s:g} m/s; {lost}".strip(), fontsize=10)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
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
