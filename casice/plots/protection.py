"""Figures of the live envelope margins, the stall-protection comparison and the icing escape."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from . import CLEAN_ICED_COLORS

__all__ = ["fig_escape", "fig_margins", "fig_protection_compare"]

_C = CLEAN_ICED_COLORS


def _finite(v: np.ndarray) -> np.ndarray:
    out = np.asarray(v, float).copy()
    out[~np.isfinite(out)] = np.nan
    return out


def fig_margins(res: Any, title: str = "") -> plt.Figure:
    """The live envelope margins of one run (:attr:`casice.simulation.simulate.SimResult.margins`).

    Panels: speed against the level-flight range, stall speed and best speed; angle of attack
    against the iced stall angle; the largest level-turn bank and load factor at the flown
    speed; the predicted time to the loss of level flight and the ice time it comes at against
    the counter; and, with online modes, each mode's margin to its MIL-F-8785C Level boundary.
    """
    t, xs, mg = res.t, res.xs, res.margins
    d = np.degrees
    rows = 3 if res.modal else 2
    fig, axs = plt.subplots(rows, 2, figsize=(11, 3.3 * rows + 0.6), sharex=True)
    ax = axs[0, 0]
    ax.fill_between(t, mg["V_min_level_m_s"], mg["V_max_level_m_s"], color=_C[2], alpha=0.3,
                    label="level flight possible")
    ax.plot(t, xs[:, 0], color=_C[0], label="speed flown")
    ax.plot(t, mg["V_stall_1g_m_s"], color=_C[4], ls="--", label="1-g stall speed")
    ax.plot(t, mg["V_best_level_m_s"], color=_C[3], ls=":", label="best (last to go) speed")
    ax.set_ylabel("true airspeed [m/s]")
    ax.legend(fontsize=7, loc="best")
    ax = axs[0, 1]
    ax.plot(t, d(xs[:, 1]), color=_C[0], label="alpha")
    ax.plot(t, d(mg["alpha_stall"]), color=_C[4], ls="--", label="iced stall angle")
    ax.set_ylabel("angle of attack [deg]")
    ax.legend(fontsize=7, loc="best")
    ax = axs[1, 0]
    ax.plot(t, d(mg["bank_max_rad"]), color=_C[0], label="largest level-turn bank")
    ax.plot(t, d(np.abs(xs[:, 6])), color=_C[3], ls=":", label="|bank flown|")
    ax.set_ylabel("bank [deg]")
    ax2 = ax.twinx()
    ax2.plot(t, mg["n_max_g"], color=_C[4], ls="--", label="largest load factor")
    ax2.set_ylabel("load factor [g]")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="best")
    ax = axs[1, 1]
    ax.plot(t, _finite(mg["time_to_level_loss_s"]), color=_C[0],
            label="time to loss of level flight")
    ax.set_ylabel("time to loss [s] (gap: not approached)")
    ax2 = ax.twinx()
    ax2.plot(t, _finite(mg["t_ice_level_loss_min"]), color=_C[4], ls="--",
             label="ice time of the loss")
    ax2.plot(t, xs[:, 12], color=_C[3], ls=":", label="ice counter")
    ax2.set_ylabel("ice time [min]")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="best")
    if res.modal:
        ax = axs[2, 0]
        rows_m = [r.row() for r in res.modal]
        tm = np.array([r["t_s"] for r in rows_m])
        for i, mode in enumerate(("short_period", "phugoid", "dutch_roll", "roll", "spiral")):
            v = np.array([np.nan if r.get(f"{mode}_level_margin") is None
                          else r[f"{mode}_level_margin"] for r in rows_m], float)
            ax.plot(tm, v, "o-", ms=3, color=_C[i], label=mode.replace("_", " "))
        ax.axhline(0.0, color="k", lw=0.7, ls=":")
        ax.set_ylabel("margin to Level bound [ln ratio]")
        ax.legend(fontsize=7, loc="best")
        ax = axs[2, 1]
        for i, mode in enumerate(("short_period", "phugoid", "dutch_roll", "roll", "spiral")):
            v = np.array([np.nan if r.get(f"{mode}_level") is None else r[f"{mode}_level"]
                          for r in rows_m], float)
            ax.step(tm, v + 0.04 * (i - 2), where="post", color=_C[i],
                    label=mode.replace("_", " "))
        ax.set_yticks([1, 2, 3, 4])
        ax.set_ylabel("MIL-F-8785C Level")
        ax.legend(fontsize=7, loc="best")
    for a in axs[-1]:
        a.set_xlabel("time [s]")
    for a in axs.flat:
        a.grid(alpha=0.3)
        if not res.completed:
            a.axvline(res.t[-1], color="k", lw=0.8, ls=":")
    head = title or f"{res.scenario.title}: live envelope margins"
    if not res.completed:
        head += f"\nstopped: {res.stop_reason}"
    fig.suptitle(head, fontsize=10)
    fig.tight_layout()
    return fig


def fig_protection_compare(results: Mapping[str, Any], margin_deg: float | None = None,
                           title: str = "") -> plt.Figure:
    """Runs of one encounter with different stall protection, overlaid: altitude, speed,
    angle of attack against each run's iced stall angle (and the protection limit), throttle.
    """
    fig, axs = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True)
    styles = ("-", "--", "-.", ":")
    for i, (label, res) in enumerate(results.items()):
        c = _C[[0, 4, 3, 1, 2, 5][i % 6]]
        ls = styles[i % len(styles)]
        end = "" if res.completed else " (stalled)" if "stall" in res.stop_reason else " (stopped)"
        axs[0, 0].plot(res.t, res.xs[:, 11], color=c, ls=ls, label=label + end)
        axs[0, 1].plot(res.t, res.xs[:, 0], color=c, ls=ls, label=label)
        axs[1, 0].plot(res.t, np.degrees(res.xs[:, 1]), color=c, ls=ls, label=f"alpha, {label}")
        axs[1, 1].plot(res.t, res.u[:, 5], color=c, ls=ls, label=label)
        if not res.completed:
            for a in axs.flat:
                a.axvline(res.t[-1], color=c, lw=0.7, ls=":")
    first = next(iter(results.values()))
    longest = max(results.values(), key=lambda r: r.t[-1])
    axs[1, 0].plot(longest.t, np.degrees(longest.outputs["alpha_stall"]), color="k", lw=1.0,
                   label="iced stall angle")
    if margin_deg is not None:
        axs[1, 0].plot(longest.t, np.degrees(longest.outputs["alpha_stall"]) - margin_deg,
                       color="k", lw=0.8, ls="--", label=f"iced stall angle - {margin_deg:g} deg")
        a_clean = np.degrees(first.outputs["alpha_stall"][0]) if first.xs[0, 12] == 0 else None
        if a_clean is not None:
            axs[1, 0].axhline(a_clean - margin_deg, color="grey", lw=0.8, ls="-.",
                              label=f"clean stall angle - {margin_deg:g} deg")
    return _finish(fig, axs, ("altitude [m]", "true airspeed [m/s]", "angle of attack [deg]",
                              "throttle [-]"), title or "Stall protection compared")


def fig_escape(runs: Sequence[Any], band: tuple[float, float], title: str = "") -> plt.Figure:
    """Escape strategies overlaid (:class:`casice.simulation.escape.EscapeRun`): altitude with the
    icing
    band, speed, angle of attack against the iced stall angle, and the ice counter."""
    fig, axs = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True)
    for i, r in enumerate(runs):
        c = _C[[0, 4, 3, 1, 2, 5][i % 6]]
        ls = ("-", "--", "-.", ":")[i % 4]
        axs[0, 0].plot(r.t_s, r.h_m, color=c, ls=ls, label=r.name)
        axs[0, 1].plot(r.t_s, r.V_m_s, color=c, ls=ls, label=r.name)
        axs[1, 0].plot(r.t_s, np.degrees(r.alpha_rad), color=c, ls=ls, label=f"alpha, {r.name}")
        axs[1, 0].plot(r.t_s, np.degrees(r.alpha_stall_rad), color=c, lw=0.8, ls=":",
                       label=f"iced stall angle, {r.name}")
        axs[1, 1].plot(r.t_s, r.t_ice_min, color=c, ls=ls, label=r.name)
    for h in band:
        axs[0, 0].axhline(h, color="k", lw=0.8, ls=":")
    return _finish(fig, axs, ("altitude [m] (dotted: icing band)", "true airspeed [m/s]",
                              "angle of attack [deg]", "ice time [min]"),
                   title or "Icing escape: optimal and naive strategies")


def _finish(fig: plt.Figure, axs: Any, ylabels: Sequence[str], title: str) -> plt.Figure:
    """Label a 2 x 2 grid of time histories (row-major y labels), add grids and legends."""
    for a, lab in zip(axs.flat, ylabels, strict=True):
        a.set_ylabel(lab)
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="best")
    for a in axs[-1]:
        a.set_xlabel("time [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig
