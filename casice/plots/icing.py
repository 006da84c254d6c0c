"""Figures of the icing model: alteration factors vs ice time, lift/drag curves, stall tables."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np

from ..model.symbolic_model import Model
from . import CLEAN_ICED_COLORS

__all__ = ["fig_factors_vs_time", "fig_lift_drag_curves", "fig_stall_tables", "aero_curves"]


def _factor_series(model: Model, alpha_deg: float, t: np.ndarray) -> dict[str, np.ndarray]:
    fn = model.icing.function()
    names = [fn.name_out(i) for i in range(fn.n_out())]
    vals = np.array([[float(v) for v in fn(np.radians(alpha_deg), tv)] for tv in t])
    return {n: vals[:, i] for i, n in enumerate(names)}


_LABELS = {
    "CLa": "kL (lift-curve term)", "CD0": "kD (CD0) at trim alpha", "Cma": "Cm_alpha",
    "CYb": "CY_beta", "Clb": "Cl_beta", "Clp": "Cl_p", "Cnb": "Cn_beta", "Cnr": "Cn_r",
    "Cmde": "Cm_de", "Clda": "Cl_da", "Cndr": "Cn_dr", "CLq": "CL_q", "Cmq": "Cm_q",
    "CLde": "CL_de", "CYdr": "CY_dr", "Cldr": "Cl_dr",
}


def fig_factors_vs_time(model: Model, alpha_deg: float = 3.2, t_max: float = 10.0,
                        title: str = "") -> plt.Figure:
    """Every derivative alteration factor k(t) (left) and the drag factor kD (right)."""
    t = np.linspace(0.0, t_max, 101)
    s = _factor_series(model, alpha_deg, t)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12.5, 4.6), gridspec_kw={"width_ratios": [3, 2]})
    styles = ["-", "--", "-.", ":"]
    # factors with the same history are one line with one label (six factors of 0.9 at 5 min
    # drawn on top of each other cannot be told apart); each line is labelled at its end
    groups: dict[tuple[float, ...], list[str]] = {}
    for k, v in s.items():
        if k in ("F_L", "F_m", "CD0"):
            continue
        groups.setdefault(tuple(np.round(v, 9)), []).append(_LABELS.get(k, k))
    ends = []
    for i, (vals, names) in enumerate(sorted(groups.items(), key=lambda g: -g[0][-1])):
        v = np.array(vals)
        line, = ax1.plot(t, v, styles[i % 4], lw=1.8,
                         label=f"{', '.join(names)} (k = {v[-1]:.3g})")
        ends.append((float(v[-1]), ", ".join(names), line.get_color()))
    # direct labels right of the curves, pushed apart so that none sits on another
    lo, hi = ax1.get_ylim()
    gap = 0.045 * (hi - lo)
    ys = [e[0] for e in ends]
    for j in range(1, len(ys)):
        ys[j] = min(ys[j], ys[j - 1] - gap)
    for (y0, names, col), y in zip(ends, ys, strict=True):
        ax1.annotate(f"{names}: {y0:.3g}", (t[-1], y0), xytext=(t[-1] * 1.03, y),
                     textcoords="data", fontsize=7, color=col, va="center",
                     arrowprops={"arrowstyle": "-", "color": col, "lw": 0.6})
    ax1.set_xlim(t[0], t[-1] * 1.75)
    ax1.set_xticks(np.arange(0.0, t[-1] + 1e-9, 2.0))
    ax1.axvline(5.0, color="grey", lw=0.8, ls=":")
    ax1.annotate("icing data end:\nfactors held", (5.0, 0.02), xycoords=("data", "axes fraction"),
                 xytext=(3, 0), textcoords="offset points", fontsize=7, color="0.35")
    ax1.set_xlabel("time in icing t_ice [min]")
    ax1.set_ylabel("alteration factor k = C_iced / C_clean [-]")
    ax1.set_title("derivative factors (linear in time; equal histories share a line)",
                  fontsize=9)
    ax1.grid(alpha=0.3)
    for a, c in zip((0.0, 4.0, 8.0), CLEAN_ICED_COLORS[1::2], strict=False):
        kd = _factor_series(model, a, t)["CD0"]
        ax2.plot(t, kd, color=c, lw=2, label=f"alpha = {a:g} deg")
    ax2.set_xlabel("time in icing t_ice [min]")
    ax2.set_ylabel("kD = CD0_iced / CD0_clean [-]")
    ax2.set_title("parasite-drag factor kD(alpha, t)", fontsize=9)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8)
    fig.suptitle(f"{title}\nIcing alteration factors ({model.icing_model}, preset "
                 f"'{model.icing_preset}')".strip(), fontsize=10)
    fig.tight_layout()
    return fig


def aero_curves(model: Model, alpha_deg: np.ndarray, t: float, V: float = 125.0,
                h: float = 4450.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Static CL, CD, Cm vs alpha [deg] at ice time t (zero rates, controls neutral)."""
    fm = model.out.map(len(alpha_deg))
    a = np.radians(alpha_deg)
    X = np.zeros((12, len(a)))
    X[0], X[1], X[7], X[11] = V, a, a, h
    U = np.zeros((7, len(a)))
    P = np.tile(model.p(t_ice_min=t)[:, None], (1, len(a)))
    Y = np.asarray(fm(X, U, P))
    idx = {n: i for i, n in enumerate(model.output_names)}
    return Y[idx["CL"]], Y[idx["CD"]], Y[idx["Cm"]]


def fig_lift_drag_curves(model: Model, times: Sequence[float] = (0.0, 1.0, 2.5, 5.0),
                         title: str = "") -> plt.Figure:
    """Lift, drag polar and pitching moment, clean vs iced (thesis Figures 36-37 analogue)."""
    alpha = np.linspace(-4.0, 24.0, 281)
    fig, axs = plt.subplots(1, 3, figsize=(13, 4.3))
    for t, c in zip(times, CLEAN_ICED_COLORS[::1], strict=False):
        CL, CD, Cm = aero_curves(model, alpha, t)
        lab = "clean" if t == 0 else f"t_ice = {t:g} min"
        axs[0].plot(alpha, CL, color=c, lw=2, label=lab)
        axs[1].plot(CD, CL, color=c, lw=2, label=lab)
        axs[2].plot(alpha, Cm, color=c, lw=2, label=lab)
    axs[0].set_xlabel("angle of attack [deg]")
    axs[0].set_ylabel("lift coefficient CL [-]")
    axs[1].set_xlabel("drag coefficient CD [-]")
    axs[1].set_ylabel("lift coefficient CL [-]")
    axs[2].set_xlabel("angle of attack [deg]")
    axs[2].set_ylabel("pitching-moment coefficient Cm [-] (elevator 0)")
    for ax in axs:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"{title}\nStatic aerodynamics clean vs iced (icing preset "
                 f"'{model.icing_preset}')".strip(), fontsize=10)
    fig.tight_layout()
    return fig


def fig_stall_tables(model: Model, title: str = "") -> plt.Figure | None:
    """The lift and pitching-moment stall tables: spline (lines) and table entries (dots)."""
    tables = model.icing.tables
    if not tables:
        return None
    fig, axs = plt.subplots(1, len(tables), figsize=(6 * len(tables), 4.3), squeeze=False)
    for ax, (key, tab) in zip(axs[0], sorted(tables.items()), strict=True):
        a = np.linspace(tab.alpha_deg[0], tab.alpha_deg[-1], 400)
        for i, (t, c) in enumerate(zip(tab.t_min, CLEAN_ICED_COLORS, strict=False)):
            ax.plot(a, [tab.raw(v, t) for v in a], color=c, lw=1.8,
                    label="clean" if t == 0 else f"t = {t:g} min")
            ax.plot(tab.alpha_deg, tab.values[i], "o", color=c, ms=3.5)
        ax.set_xlabel("angle of attack [deg]")
        what = "lift-curve term" if key == "F_L" else "Cm_alpha"
        ax.set_ylabel(f"stall factor on the {what} [-]")
        ax.set_title(f"{tab.name} stall table (dots: table entries, lines: bspline)", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig
