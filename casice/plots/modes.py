"""Figures of the modal parameters vs ice time with MIL-F-8785C Level lines; the CAP chart."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import matplotlib.pyplot as plt
import numpy as np

from ..analysis.modes_study import ModalStudy, fallback_label
from ..hq.grading import LevelLimits, dutch_roll_zeta_min, level_limits
from ..linear.modal import ModalPoint
from . import CLEAN_ICED_COLORS

__all__ = ["MODE_FIGURES", "fig_cap_chart", "fig_modal_vs_ice", "fig_online_vs_trim", "spikes",
           "mark_outside", "robust_limits"]

_LEVEL_STYLE = {1: ("#2e7d32", "--"), 2: ("#ef8f00", "-."), 3: ("#c62828", ":")}
_LN2 = math.log(2.0)

# figure key -> (mode, value of a point, y label, title)
_Getter = Callable[[ModalPoint], float | None]


def _attr(mode: str, attr: str) -> _Getter:
    def get(pt: ModalPoint) -> float | None:
        m = pt.modes.get(mode)
        return None if m is None else getattr(m, attr)
    return get


def _spiral_root(pt: ModalPoint) -> float | None:
    """The spiral eigenvalue [1/s] (positive: divergent). Unlike the time constant 1/|lambda|
    it passes smoothly through zero when the mode turns from divergent to convergent."""
    m = pt.modes.get("spiral")
    if m is None or not m.eigenvalues:
        return None
    return float(complex(m.eigenvalues[0]).real)


#: Figure key -> (mode, getter, y label, title). Keys are the PNG file stems.
MODE_FIGURES: dict[str, tuple[str, _Getter, str, str]] = {
    "short_period_frequency": ("short_period", _attr("short_period", "wn_rad_s"),
                               "short-period natural frequency wn_sp [rad/s]",
                               "Short-period frequency (Level bounds from CAP and n/alpha)"),
    "short_period_damping": ("short_period", _attr("short_period", "zeta"),
                             "short-period damping ratio zeta_sp [-]", "Short-period damping"),
    "phugoid_frequency": ("phugoid", _attr("phugoid", "wn_rad_s"),
                          "phugoid natural frequency wn_ph [rad/s]",
                          "Phugoid frequency (no MIL-F-8785C requirement)"),
    "phugoid_damping": ("phugoid", _attr("phugoid", "zeta"), "phugoid damping ratio zeta_ph [-]",
                        "Phugoid damping (Level 3: T2 >= 55 s instead)"),
    "dutch_roll_frequency": ("dutch_roll", _attr("dutch_roll", "wn_rad_s"),
                             "Dutch-roll natural frequency wn_d [rad/s]", "Dutch-roll frequency"),
    "dutch_roll_damping": ("dutch_roll", _attr("dutch_roll", "zeta"),
                           "Dutch-roll damping ratio zeta_d [-]",
                           "Dutch-roll damping (minimum = max(zeta_min, (zeta wn)_min / wn_d))"),
    "roll_time_constant": ("roll", _attr("roll", "tau_s"), "roll-mode time constant tau_R [s]",
                           "Roll-mode time constant (maximum)"),
    "spiral_eigenvalue": ("spiral", _spiral_root,
                          "spiral eigenvalue lambda_s [1/s] (positive: divergent)",
                          "Spiral mode (divergent: bound lambda_s = ln 2 / T2_min)"),
}


def _dutch_roll_zeta_min(limits: LevelLimits, pt: ModalPoint) -> float:
    """Governing zeta_d minimum at one point (NaN without an oscillatory Dutch roll)."""
    m = pt.modes["dutch_roll"]
    if m.wn_rad_s is None or not m.wn_rad_s > 0:
        return np.nan
    return dutch_roll_zeta_min(limits, m.wn_rad_s, m.phi_beta).zeta_min


def _bounds(key: str, pts: list[ModalPoint], cls: str, cat: str,
            flight_phase: str | None = None) -> list[tuple[int, str, np.ndarray]]:
    """(level, 'min'|'max', bound per point) for a figure, from
    :func:`casice.hq.grading.level_limits`."""
    n = len(pts)
    out: list[tuple[int, str, np.ndarray]] = []

    def const(lv: int, kind: str, v: float | None) -> None:
        if v is not None:
            out.append((lv, kind, np.full(n, float(v))))

    for lv in (1, 2, 3):
        L = level_limits(cls, cat, lv, flight_phase)
        if key == "short_period_frequency":
            na = np.array([p.n_alpha_g_per_rad or np.nan for p in pts])
            for kind, v in zip(("min", "max"), L.sp_cap, strict=True):
                if v is not None:
                    out.append((lv, kind, np.sqrt(v * na)))
            const(lv, "min", L.sp_wn_min_rad_s)
        elif key == "short_period_damping":
            const(lv, "min", L.sp_zeta.minimum)
            const(lv, "max", L.sp_zeta.maximum)
        elif key == "phugoid_damping":
            const(lv, "min", L.ph_zeta_min)
        elif key == "dutch_roll_frequency":
            const(lv, "min", L.dr_wn_min_rad_s)
        elif key == "dutch_roll_damping":
            out.append((lv, "min", np.array([_dutch_roll_zeta_min(L, p) for p in pts])))
        elif key == "roll_time_constant":
            const(lv, "max", L.roll_tau_max_s)
        elif key == "spiral_eigenvalue":
            const(lv, "max", _LN2 / L.spiral_t2_min_s)
    return out


def robust_limits(values: np.ndarray, pad: float = 0.08, k: float = 3.0
                  ) -> tuple[float, float, np.ndarray]:
    """Axis limits that hold the bulk of the values, and which values fall outside them.

    The bulk is the 5th-95th percentile range P of the finite values; a value more than ``k``
    times P beyond that range is an outlier (a root crossing zero, one failed point), drawn
    by :func:`mark_outside` instead of stretching the axis. Ordinary data, however spread,
    are never outliers: a value must be three times the bulk's own width away from it.

    Returns
    -------
    (lo, hi, outside)
        Limits and a boolean mask of the values outside them.
    """
    v = np.asarray(values, float)
    ok = np.isfinite(v)
    out = np.zeros(v.shape, bool)
    if not ok.any():
        return 0.0, 1.0, out
    p5, p95 = (float(x) for x in np.percentile(v[ok], [5, 95]))
    width = max(p95 - p5, 0.05 * abs(0.5 * (p5 + p95)), 1e-12)
    out[ok] = (v[ok] < p5 - k * width) | (v[ok] > p95 + k * width)
    keep = v[ok & ~out]
    lo, hi = float(keep.min()), float(keep.max())
    span = hi - lo or max(abs(hi), 1e-9)
    return lo - pad * span, hi + pad * span, out


def mark_outside(ax: plt.Axes, t: np.ndarray, y: np.ndarray, color: str = "k") -> int:
    """Draw values beyond the axis' y-limits as arrows on its edge, labelled with the value;
    returns how many there were."""
    lo, hi = ax.get_ylim()
    n = 0
    for ti, yi in zip(t, y, strict=True):
        if not np.isfinite(yi) or lo <= yi <= hi:
            continue
        top = yi > hi
        ax.annotate(f"{yi:.3g}", (ti, 1.0 if top else 0.0), xycoords=("data", "axes fraction"),
                    xytext=(0, -14 if top else 14), textcoords="offset points", ha="center",
                    va="top" if top else "bottom", fontsize=7, color=color,
                    arrowprops={"arrowstyle": "->", "color": color, "lw": 0.9})
        n += 1
    return n


def fig_modal_vs_ice(study: ModalStudy, key: str, title: str = "",
                     others: dict[str, ModalStudy] | None = None,
                     t_data_end_min: float | None = None,
                     t_max_min: float | None = None) -> plt.Figure:
    """One modal parameter vs ice time with the Level 1/2/3 boundaries of the study's class.

    Points of the requested trim are drawn as a line with dots, fallback points (past the loss
    of trim, :attr:`casice.analysis.modes_study.ModalPoint.trim_kind`) with hollow squares.

    Parameters
    ----------
    study
        Result of :func:`casice.analysis.modes_study.modes_vs_ice`.
    key
        One of :data:`MODE_FIGURES`.
    title
        First title line (e.g. the model description).
    others
        Label -> the same study on another icing data set, drawn in grey.
    t_data_end_min
        End of the icing data [min]: later ice times are shaded (effects held there).
    t_max_min
        Last ice time drawn [min] (default: every point of every study).
    """
    if key not in MODE_FIGURES:
        raise ValueError(f"unknown figure {key!r}; valid: {', '.join(MODE_FIGURES)}")
    mode, get, ylabel, what = MODE_FIGURES[key]
    pts = [p for p in study.graded if mode in p.modes]
    cls, cat = study.condition["aircraft_class"], study.condition["category"]
    phase = study.condition.get("flight_phase")

    def series(st: ModalStudy) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ps = [p for p in st.graded if mode in p.modes
              and (t_max_min is None or p.t_ice_min <= t_max_min + 1e-9)]
        return (np.array([p.t_ice_min for p in ps]),
                np.array([np.nan if get(p) is None else get(p) for p in ps], float),
                np.array([p.feasible for p in ps], bool))

    t = np.array([p.t_ice_min for p in pts])
    y = np.array([np.nan if get(p) is None else get(p) for p in pts], float)
    req = np.array([p.feasible for p in pts], bool)
    bounds = _bounds(key, pts, cls, cat, phase)
    fig, (ax, az) = plt.subplots(1, 2, figsize=(11, 4.6), gridspec_kw={"width_ratios": [3, 2]})
    fb_name = fallback_label(study.condition.get("fallback"))
    oth = {name: series(st) for name, st in (others or {}).items()}
    for a in (ax, az):
        a.plot(t[req], y[req], "o-", color=CLEAN_ICED_COLORS[0], ms=4, lw=1.6,
               label="casice (exact AD)" if not oth else "this report's icing data", zorder=5)
        if (~req).any():
            a.plot(t[~req], y[~req], "s--", color=CLEAN_ICED_COLORS[0], ms=4, lw=1.0,
                   mfc="none", label=f"fallback: {fb_name}", zorder=5)
        for (name, (to, yo, ro)), sty in zip(oth.items(), ("^-", "v-"), strict=False):
            a.plot(to, yo, sty, color="0.45", ms=3.5, lw=1.0, mfc="none",
                   label=name + (" (level; then fallback)" if (~ro).any() else ""), zorder=4)
    seen = set()
    for lv, kind, b in bounds:
        color, ls = _LEVEL_STYLE[lv]
        lab = f"Level {lv} {kind}"
        ax.plot(t, b, ls=ls, color=color, lw=1.4, label=lab if lab not in seen else None)
        seen.add(lab)
    vals = np.concatenate([y] + [b for _, _, b in bounds] + [v[1] for v in oth.values()])
    vals = vals[np.isfinite(vals)]
    if vals.size:
        _, _, far = robust_limits(vals)
        vals = vals[~far]  # outliers are marked on the edge, not scaled to
        lo, hi = min(vals.min(), 0.0), vals.max()
        ax.set_ylim(lo - 0.05 * (hi - lo), hi + 0.12 * (hi - lo))
        mark_outside(ax, t, y, CLEAN_ICED_COLORS[0])
    # the zoom: robust limits over the values, outliers drawn as labelled arrows on the edge
    zoom = np.concatenate([y] + [v[1] for v in oth.values()])
    if np.isfinite(zoom).any():
        zlo, zhi, _ = robust_limits(zoom)
        az.set_ylim(zlo, zhi)
        mark_outside(az, t, y, CLEAN_ICED_COLORS[0])
    t_end = max([float(t.max()) if t.size else 0.0]
                + [float(v[0].max()) for v in oth.values() if v[0].size])
    if study.binding is not None and study.t_max_min is not None:
        for a in (ax, az):
            a.axvline(study.t_max_min, color="0.4", lw=1, ls="-")
        ax.annotate(f"trim lost ({study.binding})", (study.t_max_min, 0.02),
                    xycoords=("data", "axes fraction"), rotation=90, ha="right", va="bottom",
                    fontsize=8, color="0.3")
    for a in (ax, az):
        if t_data_end_min is not None and t_data_end_min < t_end:
            a.axvspan(t_data_end_min, t_end, color="0.85", alpha=0.45, lw=0, zorder=0)
        a.set_xlabel("time in icing t_ice [min]")
        a.grid(alpha=0.3)
    if t_data_end_min is not None and t_data_end_min < t_end:
        ax.annotate(f"icing data end ({t_data_end_min:g} min): effects held", (t_data_end_min,
                    0.98), xycoords=("data", "axes fraction"), xytext=(3, 0), fontsize=7,
                    textcoords="offset points", ha="left", va="top", color="0.35")
    ax.set_ylabel(ylabel)
    az.set_ylabel(ylabel.split(" [")[0].rsplit(" ", 1)[-1] + " [" + ylabel.split(" [")[-1])
    ax.set_title("with MIL-F-8785C Level boundaries", fontsize=9)
    az.set_title("zoom on the casice values", fontsize=9)
    # the legend below the axes, never over a curve
    fig.legend(*ax.get_legend_handles_labels(), loc="lower center", fontsize=8, frameon=False,
               ncol=4, bbox_to_anchor=(0.5, -0.01))
    c = study.condition
    fig.suptitle(f"{title + chr(10) if title else ''}{what}\n{c['altitude_m']:g} m, "
                 f"{c['speed_m_s']:g} m/s, {c['maneuver']}; MIL-F-8785C Class {cls}, "
                 f"Category {cat}", fontsize=9)
    nrows = -(-len(ax.get_legend_handles_labels()[1]) // 4)
    fig.tight_layout(rect=(0, 0.05 + 0.035 * nrows, 1, 1))
    return fig


def fig_cap_chart(study: ModalStudy, title: str = "") -> plt.Figure:
    """Short-period frequency vs n/alpha: the CAP chart (left) and a zoom on the points (right).

    The lines are wn_sp = sqrt(CAP n/alpha) for the study's class and category (Category B:
    CAP 0.085 and 3.6 for Level 1, 0.038 and 10 for Level 2), the points coloured by ice time.
    The full chart shows where the points sit between the boundaries (its labels at the left
    edge, clear of the points); the zoom separates the points, labelled with their ice times.
    """
    from matplotlib.patches import Rectangle

    cls, cat = study.condition["aircraft_class"], study.condition["category"]
    pts = [p for p in study.graded if p.n_alpha_g_per_rad and "short_period" in p.modes
           and p.modes["short_period"].wn_rad_s is not None]
    na = np.array([p.n_alpha_g_per_rad for p in pts])
    wn = np.array([p.modes["short_period"].wn_rad_s for p in pts])
    t = np.array([p.t_ice_min for p in pts])
    fig, (ax, az) = plt.subplots(1, 2, figsize=(12.5, 5.6), gridspec_kw={"width_ratios": [1, 1]})
    xs = np.logspace(0, 2, 50)
    for lv in (1, 2):
        L = level_limits(cls, cat, lv)
        color, ls = _LEVEL_STYLE[lv]
        for kind, v in zip(("min", "max"), L.sp_cap, strict=True):
            if v is not None:
                ax.plot(xs, np.sqrt(v * xs), ls=ls, color=color, lw=1.4)
                x_lab = 1.15
                ax.annotate(f"Level {lv} {kind}: CAP {v:g}", (x_lab, math.sqrt(v * x_lab)),
                            fontsize=8, color=color, ha="left",
                            va="bottom" if kind == "max" else "top", rotation=0)
    req = np.array([p.feasible for p in pts], bool)
    vmin, vmax = (float(t.min()), float(t.max())) if len(pts) else (0.0, 1.0)
    kw = {"c": None, "cmap": "coolwarm", "s": 30, "zorder": 5, "edgecolor": "k", "lw": 0.4,
          "vmin": vmin, "vmax": vmax}
    sc = None
    for a in (ax, az):
        sc = a.scatter(na[req], wn[req], **{**kw, "c": t[req]}, label="requested trim")
        if (~req).any():
            a.scatter(na[~req], wn[~req], **{**kw, "c": t[~req]}, marker="s",
                      label=f"fallback: {fallback_label(study.condition.get('fallback'))}")
    if (~req).any():
        az.legend(fontsize=8, loc="lower right")
    if len(pts):
        x0, x1 = float(na.min()), float(na.max())
        y0, y1 = float(wn.min()), float(wn.max())
        dx, dy = max(x1 - x0, 0.02 * x1), max(y1 - y0, 0.02 * y1)
        ax.add_patch(Rectangle((x0 - 0.15 * dx, y0 - 0.15 * dy), 1.3 * dx, 1.3 * dy,
                               fill=False, ec="0.2", lw=0.8, ls="-", zorder=6))
        ax.annotate("zoom (right)", (x1 + 0.2 * dx, y1 + 0.2 * dy), fontsize=7, color="0.2")
        az.set_xlim(x0 - 0.15 * dx, x1 + 0.15 * dx)
        az.set_ylim(y0 - 0.15 * dy, y1 + 0.15 * dy)
        # points with the same place (effects held past the data's end) share one label;
        # the first, the last and about five groups between are labelled, by ice time
        groups: list[list[int]] = []
        for k in range(len(pts)):
            if groups and abs(na[k] - na[groups[-1][0]]) < 1e-9 and \
                    abs(wn[k] - wn[groups[-1][0]]) < 1e-9:
                groups[-1].append(k)
            else:
                groups.append([k])
        pick = sorted({0, len(groups) - 1,
                       *np.linspace(0, len(groups) - 1, 6).round().astype(int)})
        for g in (groups[i] for i in pick):
            k0, k1 = g[0], g[-1]
            when = f"{t[k0]:.3g} min" if k0 == k1 else f"{t[k0]:.3g}-{t[k1]:.3g} min (held)"
            right = na[k0] > x0 + 0.6 * dx
            az.annotate(f"{when}, CAP {pts[k0].cap:.3g}", (na[k0], wn[k0]),
                        xytext=(-7 if right else 7, -3), textcoords="offset points",
                        fontsize=7, ha="right" if right else "left", va="top")
    cb = fig.colorbar(sc, ax=az)
    cb.set_label("time in icing t_ice [min]")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(1, 100)
    ax.set_ylim(0.1, 100)
    for a in (ax, az):
        a.set_xlabel("load-factor sensitivity n/alpha [g/rad]")
        a.grid(alpha=0.3, which="both")
    ax.set_ylabel("short-period natural frequency wn_sp [rad/s]")
    ax.set_title("CAP boundaries (Level 1 inside the green lines)", fontsize=9)
    az.set_title("zoom on the points (linear axes)", fontsize=9)
    fig.suptitle(f"{title + chr(10) if title else ''}Short-period CAP chart, MIL-F-8785C Class "
                 f"{cls}, Category {cat}", fontsize=9)
    fig.tight_layout()
    return fig


def spikes(y: np.ndarray, rel: float = 0.1) -> list[int]:
    """Indices of isolated jumps: a value more than ``rel`` (relative) away from both of its
    neighbours, on the same side (0.51 -> 0.70 -> 0.50). A trend, however steep, is none."""
    out = []
    for k in range(1, len(y) - 1):
        a, b, c = y[k - 1], y[k], y[k + 1]
        if not (np.isfinite(a) and np.isfinite(b) and np.isfinite(c)) or b == 0:
            continue
        d1, d2 = b - a, b - c
        if d1 * d2 > 0 and min(abs(d1), abs(d2)) > rel * abs(b):
            out.append(k)
    return out


def fig_online_vs_trim(study: ModalStudy, records: Sequence, title: str = "") -> plt.Figure:
    """Frequency and damping vs ice time: trim-based modal study (lines) beside the online,
    trim-free linearization along a simulated run (markers)."""
    fig, axs = plt.subplots(2, 3, figsize=(13, 6.5), sharex=True)
    pts = study.feasible
    fbs = study.fallback_points
    fb_name = fallback_label(study.condition.get("fallback"))
    t_tr = np.array([p.t_ice_min for p in pts])
    t_fb = np.array([p.t_ice_min for p in fbs])
    t_on = np.array([r.t_ice_min for r in records])
    colors = {"short_period": "#1f3b73", "phugoid": "#3b7dd8", "dutch_roll": "#d9534f"}
    for j, mode in enumerate(("short_period", "phugoid", "dutch_roll")):
        for i, (attr, lab) in enumerate((("wn_rad_s", "natural frequency [rad/s]"),
                                         ("zeta", "damping ratio [-]"))):
            ax = axs[i, j]

            def val(m: object, attr: str = attr) -> float:
                v = getattr(m, attr) if m is not None else None
                return np.nan if v is None else float(v)

            ax.plot(t_tr, [val(p.modes.get(mode)) for p in pts], "-", lw=2,
                    color=colors[mode], label="trim-based (level flight)")
            if len(fbs):
                ax.plot(t_fb, [val(p.modes.get(mode)) for p in fbs], "--", lw=1.5,
                        color=colors[mode], label=f"trim-based (fallback: {fb_name})")
            y_on = np.array([val(r.modes.get(mode)) for r in records])
            ax.plot(t_on, y_on, "o", ms=4, mfc="none",
                    color="k", label="online, along the simulated run")
            for k in spikes(y_on):
                ax.plot(t_on[k], y_on[k], "o", ms=11, mfc="none", color="#c62828", mew=1.6,
                        label="isolated jump (off-trim flight, see note)")
                ax.annotate(f"jump at {t_on[k]:.2f} min:\nV = {records[k].V_m_s:.0f} m/s, "
                            "slowing\ntowards the stall", (t_on[k], y_on[k]), xytext=(-8, 8),
                            textcoords="offset points", ha="right", fontsize=7,
                            color="#c62828")
            ax.set_ylabel(lab)
            ax.set_title(mode.replace("_", " "), fontsize=9)
            ax.grid(alpha=0.3)
            if i == 1:
                ax.set_xlabel("time in icing t_ice [min]")
    handles, labels = [], []
    for a in axs.flat:
        for h, lab in zip(*a.get_legend_handles_labels(), strict=True):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8, frameon=False,
               bbox_to_anchor=(0.5, -0.01))
    fig.suptitle(f"{title}\nModes vs ice time: trim-based study and online linearization along "
                 "the level-flight simulation".strip(), fontsize=10)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return fig
