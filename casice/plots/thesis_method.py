"""Figure: modal parameters vs ice time, exact linearization beside the thesis-pipeline variants."""

from __future__ import annotations

from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from ..hq.grading import level_limits
from ..linear.small_perturbation import EXACT, MethodComparison

__all__ = ["fig_methods_vs_ice"]

#: Panels: (mode, attribute, y label, Level-1 minimum: a field of hq.LevelLimits or None).
_PANELS: tuple[tuple[str, str, str, str | None], ...] = (
    ("short_period", "wn_rad_s", "short-period wn_sp [rad/s]", None),
    ("short_period", "zeta", "short-period damping zeta_sp [-]", "sp_zeta"),
    ("phugoid", "wn_rad_s", "phugoid wn_ph [rad/s]", None),
    ("phugoid", "zeta", "phugoid damping zeta_ph [-]", "ph_zeta_min"),
    ("dutch_roll", "wn_rad_s", "Dutch-roll wn_d [rad/s]", "dr_wn_min_rad_s"),
    ("dutch_roll", "zeta", "Dutch-roll damping zeta_d [-]", "dr_zeta_min"),
)
_STYLES = ("--", "-.", ":", (0, (5, 1, 1, 1)), (0, (3, 1, 1, 1, 1, 1)), (0, (1, 1)))
_COLORS = ("#3b7dd8", "#d9534f", "#2e7d32", "#ef8f00", "#7b3fa0", "#8c564b", "#17becf")


def _level1_min(lim: Any, key: str | None) -> float | None:
    """The Level 1 minimum of a panel from the public limits object (None: no minimum)."""
    if key is None:
        return None
    v = getattr(lim, key)
    return v.minimum if hasattr(v, "minimum") else v


def fig_methods_vs_ice(cmp: MethodComparison, title: str = "",
                       methods: tuple[str, ...] | None = None,
                       t_data_end_min: float | None = None) -> plt.Figure:
    """wn and zeta of the short period, phugoid and Dutch roll vs ice time, one line per method.

    Points where a mode is not identified (e.g. a phugoid of two real roots) are left out and
    named above the panel. The exact AD linearization is the thick black line; each
    small-perturbation variant a
    coloured dashed line; the MIL-F-8785C Level 1 minimum (class and category of the
    comparison) a thin green line where one applies. Ice times past the loss of the requested
    trim are shaded: light blue where the modal study's fallback trim is graded, grey where no
    trim exists.

    Parameters
    ----------
    cmp
        Result of :func:`casice.linear.small_perturbation.compare_methods`.
    title
        Figure title (e.g. the model description).
    methods
        Methods to draw (default all).
    t_data_end_min
        End of the icing data [min]: marked, later ice times hold every effect.

    The y-limits hold the bulk of the values (:func:`casice.plots.modes.robust_limits`): a
    value far outside, such as a damping ratio where a variant's root pair nearly coalesces,
    is drawn as a labelled arrow on the panel's edge instead of stretching the axis.
    """
    from .modes import mark_outside, robust_limits

    meths = tuple(methods) if methods is not None else cmp.methods
    cls, cat = cmp.condition["aircraft_class"], cmp.condition["category"]
    lim1 = level_limits(cls, cat, 1)
    fig, axes = plt.subplots(3, 2, figsize=(12, 10.5), sharex=True)
    t_all = np.array(cmp.ice_times_min)
    bad = [p.t_ice_min for p in cmp.of(EXACT) if not p.graded]
    fb = [p.t_ice_min for p in cmp.of(EXACT) if p.graded and not p.feasible]
    fb_label = "fallback trim: " + str(cmp.condition.get("fallback", "")).replace("-", " ")
    for ax, (mode, attr, ylabel, lkey) in zip(axes.ravel(), _PANELS, strict=True):
        k = 0
        data = []
        missing = []
        for meth in meths:
            t, y = cmp.series(meth, mode, attr, identified_only=True)
            data.append(y)
            feas = [p for p in cmp.of(meth) if p.graded and mode in p.modes]
            if feas and any(not p.modes[mode].identified for p in feas):
                missing.append(meth)
            if meth == EXACT:
                ax.plot(t, y, "-", color="black", lw=3.0, label="exact AD linearization",
                        zorder=2)
                continue
            ax.plot(t, y, ls=_STYLES[k % len(_STYLES)], color=_COLORS[k % len(_COLORS)],
                    lw=1.6, marker="o", ms=2.5, label=meth, zorder=3)
            k += 1
        vals = np.concatenate(data)
        vals = vals[np.isfinite(vals)]
        if vals.size:
            _, _, far = robust_limits(vals)
            vals = vals[~far]  # outliers are marked on the edge below, not scaled to
            lo, hi = float(vals.min()), float(vals.max())
            pad = 0.08 * (hi - lo) if hi > lo else 0.05 * abs(hi) + 1e-6
            lo, hi = lo - pad, hi + pad
        notes = []
        b = _level1_min(lim1, lkey)
        if b is not None:
            if vals.size and (b < lo - 2 * (hi - lo) or b > hi + 2 * (hi - lo)):
                notes.append(f"Level 1 minimum {b:g} (off the axis)")
            else:
                ax.axhline(b, color="#2e7d32", lw=1.0, ls="-", alpha=0.8,
                           label=f"Level 1 minimum ({cls}, Cat. {cat})")
                if vals.size:
                    lo, hi = min(lo, b - pad), max(hi, b + pad)
        if vals.size:
            ax.set_ylim(lo, hi)
            n_out = sum(mark_outside(ax, cmp.series(meth, mode, attr, True)[0],
                                     cmp.series(meth, mode, attr, True)[1], "0.25")
                        for meth in meths)
            if n_out:
                notes.append(f"{n_out} value(s) beyond the axis: arrows")
        if t_data_end_min is not None and t_data_end_min < float(t_all.max()):
            ax.axvline(t_data_end_min, color="0.45", lw=0.9, ls=":",
                       label=f"icing data end ({t_data_end_min:g} min): effects held")
        if missing:
            notes.append(", ".join(missing) + ": mode not identified (not drawn)")
        if notes:
            ax.set_title("; ".join(notes), fontsize=8, color="0.3", loc="right")
        # shade each point to the midpoints of its neighbours: fallback trims, no trim at all
        for pts_, color, lab in ((fb, "#dbe9f6", fb_label), (bad, "0.85", "no trim (skipped)")):
            for tb in pts_:
                i = int(np.argmin(np.abs(t_all - tb)))
                lo = 0.5 * (t_all[i - 1] + tb) if i > 0 else tb
                hi = 0.5 * (t_all[i + 1] + tb) if i + 1 < len(t_all) else tb
                ax.axvspan(lo, hi, color=color, zorder=0, lw=0, label=lab)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time in icing t_ice [min]")
    handles, labels = [], []
    for ax in axes.ravel():
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=9, frameon=False,
               bbox_to_anchor=(0.5, -0.01))
    c = cmp.condition
    fig.suptitle((title + "\n" if title else "") + f"Exact linearization vs the thesis pipeline "
                 f"({c.get('altitude_m', 0):g} m, {c.get('speed_m_s', 0):g} m/s, "
                 f"{c.get('maneuver', '')})", fontsize=11)
    fig.tight_layout(rect=(0, 0.07, 1, 0.97))
    return fig
