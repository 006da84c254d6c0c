"""Figures of simulated time histories, online modal parameters and doublet comparisons."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np

from . import CLEAN_ICED_COLORS

__all__ = ["fig_compare_responses", "fig_modal_history", "fig_time_history"]


def _stop_line(axs: Sequence[plt.Axes], res) -> None:
    if not res.completed:
        for ax in axs:
            ax.axvline(res.t[-1], color="k", lw=0.8, ls=":")


def fig_time_history(res, title: str = "") -> plt.Figure:
    """Speed, altitude, angle of attack vs stall angle, attitudes, controls, throttle, ice time
    and load factor of one run (a dotted line marks an early stop)."""
    t, xs, u, y = res.t, res.xs, res.u, res.outputs
    d = np.degrees
    fig, axs = plt.subplots(4, 2, figsize=(11, 10), sharex=True)
    a = axs.flat
    ax = next(a)
    ax.plot(t, xs[:, 0], color=CLEAN_ICED_COLORS[0])
    ax.set_ylabel("true airspeed [m/s]")
    ax = next(a)
    ax.plot(t, xs[:, 11], color=CLEAN_ICED_COLORS[0])
    ax.set_ylabel("altitude [m]")
    ax = next(a)
    ax.plot(t, d(xs[:, 1]), color=CLEAN_ICED_COLORS[0], label="alpha")
    ax.plot(t, d(y["alpha_stall"]), color=CLEAN_ICED_COLORS[4], ls="--",
            label="stall angle (current ice)")
    ax.set_ylabel("angle of attack [deg]")
    ax.legend(fontsize=8, loc="best")
    ax = next(a)
    for j, lab, c in ((7, "pitch theta", 0), (6, "bank phi", 3), (2, "sideslip beta", 4)):
        ax.plot(t, d(xs[:, j]), color=CLEAN_ICED_COLORS[c], label=lab)
    ax.set_ylabel("attitude, sideslip [deg]")
    ax.legend(fontsize=8, loc="best")
    ax = next(a)
    ax.plot(t, d(0.5 * (u[:, 0] + u[:, 1])), color=CLEAN_ICED_COLORS[0], label="elevator")
    ax.plot(t, d(u[:, 2]), color=CLEAN_ICED_COLORS[2], label="left aileron")
    ax.plot(t, d(u[:, 4]), color=CLEAN_ICED_COLORS[4], label="rudder")
    ax.set_ylabel("surface deflection [deg]")
    ax.legend(fontsize=8, loc="best")
    ax = next(a)
    ax.plot(t, u[:, 5], color=CLEAN_ICED_COLORS[0], label="throttle (left)")
    if not np.allclose(u[:, 5], u[:, 6]):
        ax.plot(t, u[:, 6], color=CLEAN_ICED_COLORS[3], ls="--", label="throttle (right)")
    ax.axhline(1.0, color="k", lw=0.8, ls=":", label="limit")
    sat = res.summary.get("throttle_saturated_t_s")
    if sat is not None:
        ax.axvline(sat, color=CLEAN_ICED_COLORS[4], lw=1, ls="--",
                   label=f"saturated at {sat:.0f} s")
    ax.set_ylabel("throttle [-]")
    ax.set_ylim(-0.05, 1.1)
    ax.legend(fontsize=8, loc="lower right")
    ax = next(a)
    ax.plot(t, xs[:, 12], color=CLEAN_ICED_COLORS[4])
    ax.set_ylabel("time in icing [min]")
    ax.set_xlabel("time [s]")
    ax = next(a)
    ax.plot(t, y["n_z"], color=CLEAN_ICED_COLORS[0])
    ax.set_ylabel("load factor n_z [g]")
    ax.set_xlabel("time [s]")
    for ax in axs.flat:
        ax.grid(alpha=0.3)
    _stop_line(axs.flat, res)
    head = title or res.scenario.title
    if not res.completed:
        head += f"\nstopped: {res.stop_reason}"
    fig.suptitle(head, fontsize=10)
    fig.tight_layout()
    return fig


def fig_modal_history(records, title: str = "") -> plt.Figure:
    """Natural frequency and damping of the short period and Dutch roll, and the roll and spiral
    roots, from online (trim-free) linearization along a run, against time and ice time."""
    t = np.array([r.t_s for r in records])
    tice = np.array([r.t_ice_min for r in records])

    def get(mode: str, attr: str) -> np.ndarray:
        vals = []
        for r in records:
            m = r.modes.get(mode)
            if m is None:
                v = None
            elif attr == "eig":
                v = m.eigenvalues[0].real
            else:
                v = getattr(m, attr)
            vals.append(np.nan if v is None else float(v))
        return np.array(vals)

    fig, axs = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    panels = [
        (axs[0, 0], "wn_rad_s", "natural frequency [rad/s]"),
        (axs[0, 1], "zeta", "damping ratio [-]"),
    ]
    for ax, attr, lab in panels:
        for mode, c in (("short_period", 0), ("dutch_roll", 4), ("phugoid", 2)):
            ax.plot(t, get(mode, attr), "o-", ms=3, color=CLEAN_ICED_COLORS[c],
                    label=mode.replace("_", " "))
        ax.set_ylabel(lab)
        ax.legend(fontsize=8, loc="best")
    ax = axs[1, 0]
    ax.plot(t, get("roll", "eig"), "o-", ms=3, color=CLEAN_ICED_COLORS[0], label="roll root")
    ax.set_ylabel("roll root [1/s]")
    ax2 = ax.twinx()
    ax2.plot(t, get("spiral", "eig"), "s--", ms=3, color=CLEAN_ICED_COLORS[4],
             label="spiral root")
    ax2.axhline(0.0, color="k", lw=0.6, ls=":")
    ax2.set_ylabel("spiral root [1/s] (> 0 divergent)")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=8, loc="best")
    ax.set_xlabel("time [s]")
    ax = axs[1, 1]
    ax.plot(t, tice, "o-", ms=3, color=CLEAN_ICED_COLORS[4])
    ax.set_ylabel("time in icing [min]")
    ax.set_xlabel("time [s]")
    for a in axs.flat:
        a.grid(alpha=0.3)
    fig.suptitle(title or "Modal parameters from online linearization (no trim)", fontsize=10)
    fig.tight_layout()
    return fig


def fig_compare_responses(results: Mapping[str, object], title: str = "") -> plt.Figure:
    """Pitch, roll and yaw rate, angle of attack, bank and sideslip of several runs overlaid
    (e.g. doublets clean and after 2, 4, 6 min in icing), coloured from clean to iced, above
    the pilot's input: the elevator, left-aileron and rudder deflections from their trim
    values (of the first run; the runs share the input)."""
    fig, grid = plt.subplots(4, 2, figsize=(11, 10.5), sharex=True,
                             gridspec_kw={"height_ratios": [1, 1, 1, 0.8]})
    axs, ains = grid[:3], grid[3]
    panels = [(4, "pitch rate q [deg/s]"), (1, "angle of attack [deg]"),
              (3, "roll rate p [deg/s]"), (6, "bank angle [deg]"),
              (5, "yaw rate r [deg/s]"), (2, "sideslip [deg]")]
    n = len(results)
    idx = np.linspace(0, len(CLEAN_ICED_COLORS) - 1, max(n, 2)).round().astype(int)
    styles = ("-", "--", "-.", ":")
    for i, (label, res) in enumerate(results.items()):
        for ax, (j, lab) in zip(axs.flat, panels, strict=True):
            ax.plot(res.t, np.degrees(res.xs[:, j]), color=CLEAN_ICED_COLORS[idx[i]],
                    ls=styles[i % len(styles)], lw=1.3, label=label)
            ax.set_ylabel(lab)
    if results:
        first = next(iter(results.values()))
        u = np.degrees(first.u)  # type: ignore[attr-defined]
        for ain in ains:  # the input under each column, on the same time axis
            for col, name, c in ((None, "elevator (mean)", CLEAN_ICED_COLORS[0]),
                                 (2, "left aileron", CLEAN_ICED_COLORS[2]),
                                 (4, "rudder", CLEAN_ICED_COLORS[4])):
                v = 0.5 * (u[:, 0] + u[:, 1]) if col is None else u[:, col]
                ain.plot(first.t, v - v[0], color=c, lw=1.4, label=name)  # type: ignore
            ain.grid(alpha=0.3)
            ain.set_xlabel("flight time t [s]")
        ains[0].set_ylabel("pilot input:\ndeflection from trim [deg]")
        ains[1].legend(fontsize=8, loc="upper right")
    for ax in axs.flat:
        ax.grid(alpha=0.3)
    axs[0, 0].legend(fontsize=8, loc="best")
    fig.suptitle(title or "Responses compared", fontsize=10)
    fig.tight_layout()
    return fig
