"""Figures of the disturbance and abnormal-condition runs
(:mod:`casice.analysis.abnormal_study`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from . import CLEAN_ICED_COLORS

__all__ = ["fig_failures", "fig_turbulence_pair"]


def fig_turbulence_pair(clean: Any, iced: Any) -> plt.Figure:
    """Load factor, angle of attack against the stall angle, altitude and throttle of the same
    turbulence flown clean and iced (two :class:`casice.simulation.simulate.SimResult`)."""
    d = np.degrees
    fig, axs = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    for res, col, lab in ((clean, CLEAN_ICED_COLORS[1], "clean"),
                          (iced, CLEAN_ICED_COLORS[4], f"{iced.xs[0, 12]:g} min of ice")):
        t, y = res.t, res.outputs
        axs[0].plot(t, y["n_z"], color=col, lw=0.8, label=lab)
        axs[1].plot(t, d(y["alpha"]), color=col, lw=0.8, label=f"alpha, {lab}")
        axs[1].plot(t, d(y["alpha_stall"]), color=col, ls="--", lw=1.2,
                    label=f"stall angle, {lab}")
        axs[2].plot(t, res.xs[:, 11] - res.xs[0, 11], color=col, lw=0.8, label=lab)
        axs[3].plot(t, res.u[:, 5], color=col, lw=0.8, label=lab)
    axs[0].set_ylabel("load factor n_z [g]")
    axs[1].set_ylabel("angle of attack [deg]")
    axs[2].set_ylabel("altitude change [m]")
    axs[3].set_ylabel("thrust fraction [-]")
    axs[3].set_xlabel("time [s]")
    for ax in axs:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    fig.suptitle("Moderate Dryden turbulence (same gusts): clean and iced", fontsize=10)
    fig.tight_layout()
    return fig


def fig_failures(results: Sequence[Any]) -> plt.Figure:
    """Airspeed, altitude, elevator halves, throttles and sideslip of failure runs against the
    undisturbed one, over the ice time."""
    d = np.degrees
    fig, axs = plt.subplots(5, 1, figsize=(10, 12), sharex=True)
    for j, res in enumerate(results):
        col = CLEAN_ICED_COLORS[(1, 4, 0, 3, 5)[j % 5]]
        ti, xs, u = res.xs[:, 12], res.xs, res.u
        lab = res.scenario.name + ("" if res.completed else " (stopped)")
        axs[0].plot(ti, xs[:, 0], color=col, label=lab)
        axs[1].plot(ti, xs[:, 11], color=col, label=lab)
        axs[2].plot(ti, d(u[:, 0]), color=col, label=f"{lab}: left")
        axs[2].plot(ti, d(u[:, 1]), color=col, ls="--", label=f"{lab}: right")
        axs[3].plot(ti, u[:, 5], color=col, label=f"{lab}: left")
        axs[3].plot(ti, u[:, 6], color=col, ls="--", label=f"{lab}: right")
        axs[4].plot(ti, d(xs[:, 2]), color=col, label=lab)
    for ax, ylab in zip(axs, ("true airspeed [m/s]", "altitude [m]", "elevator halves [deg]",
                              "thrust fraction [-]", "sideslip [deg]"), strict=True):
        ax.set_ylabel(ylab)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axs[-1].set_xlabel("time in icing [min]")
    fig.suptitle("Failures during the icing encounter", fontsize=10)
    fig.tight_layout()
    return fig
