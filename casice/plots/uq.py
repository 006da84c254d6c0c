"""Figures of the uncertainty study (:mod:`casice.analysis.uq`)."""

from __future__ import annotations

from typing import Any

import matplotlib.pyplot as plt
import numpy as np

__all__ = ["fig_bands", "fig_convergence", "fig_levels", "fig_loss_time", "fig_sobol"]

_LEVEL_COLORS = {1: "#4c9a2a", 2: "#f2c14e", 3: "#e07a2f", 4: "#b22222"}
_BAND_KEYS = (
    ("sp_wn_rad_s", "short-period frequency [rad/s]"),
    ("sp_zeta", "short-period damping ratio [-]"),
    ("cap", "CAP [(rad/s)²/(g/rad)]"),
    ("ph_wn_rad_s", "phugoid frequency [rad/s]"),
    ("ph_zeta", "phugoid damping ratio [-]"),
    ("dr_wn_rad_s", "Dutch-roll frequency [rad/s]"),
    ("dr_zeta", "Dutch-roll damping ratio [-]"),
    ("roll_tau_s", "roll time constant [s]"),
    ("spiral_real_1_s", "spiral eigenvalue [1/s] (>0 divergent)"),
    ("gamma_deg", "flight-path angle [deg]"),
    ("alpha_deg", "angle of attack [deg]"),
    ("elevator_deg", "elevator [deg]"),
)


def fig_loss_time(res: Any) -> plt.Figure:
    """Histogram and empirical CDF of the loss-of-level-trim time, nominal marked."""
    t = res.t_loss_min
    t = t[np.isfinite(t)]
    tmax = float(res.times[-1])
    lost = t[t < tmax - 1e-9]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    if lost.size:
        a1.hist(lost, bins=min(40, max(5, lost.size // 10)), color="#3b7dd8", alpha=0.85)
    a1.set_xlabel("ice time at which level flight is lost [min]")
    a1.set_ylabel("aircraft [-]")
    a1.set_title(f"{lost.size} of {t.size} sampled models lose level flight")
    nom = float(res.nominal_scalars[0])
    xs = np.sort(t)
    a2.step(xs, np.arange(1, xs.size + 1) / max(xs.size, 1), where="post", color="#1f3b73")
    a2.set_xlim(0, tmax)
    a2.set_ylim(0, 1)
    a2.set_xlabel("ice time [min]")
    a2.set_ylabel("P(level flight lost by then) [-]")
    a2.set_title("empirical CDF (not lost: counted at 10 min)")
    for ax in (a1, a2):
        if nom < tmax:
            ax.axvline(nom, color="#d9534f", ls="--", label=f"nominal {nom:.2f} min")
        ax.axvline(3.0, color="0.5", ls=":", lw=1)
        ax.grid(alpha=0.3)
    a2.legend(loc="lower right")
    fig.suptitle(res.model, fontsize=9)
    fig.tight_layout()
    return fig


def fig_levels(res: Any) -> plt.Figure:
    """P(Level 1/2/3/4) of each mode against ice time, stacked."""
    from ..analysis.uq import LEVEL_MODES

    t = res.times
    fig, axs = plt.subplots(1, len(LEVEL_MODES), figsize=(15, 3.6), sharey=True)
    for ax, mode in zip(axs, LEVEL_MODES, strict=True):
        lv = res.quantity(f"level_{mode}")
        graded = np.isfinite(lv) & (lv > 0)
        n = np.maximum(graded.sum(axis=0), 1)
        base = np.zeros(len(t))
        for level in (1, 2, 3, 4):
            p = np.sum(graded & (lv == level), axis=0) / n
            ax.fill_between(t, base, base + p, color=_LEVEL_COLORS[level], step=None,
                            label=f"Level {level}" if level < 4 else "worse than 3")
            base = base + p
        if graded.any() and np.all(lv[graded] == 1):
            ax.text(0.5, 0.5, "Level 1 in every\ngraded sample", ha="center", va="center",
                    transform=ax.transAxes, color="white", fontsize=10)
        ax.set_title(mode.replace("_", " "))
        ax.set_xlabel("ice time [min]")
        ax.set_xlim(t[0], t[-1])
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
    axs[0].set_ylabel("probability [-]")
    axs[-1].legend(loc="lower left", fontsize=8)
    fig.suptitle("MIL-F-8785C level of each mode over the sampled icing models "
                 "(level flight, then the full-throttle descent)", fontsize=10)
    fig.tight_layout()
    return fig


def fig_bands(res: Any) -> plt.Figure:
    """5-95 % and 25-75 % bands and the median of every modal parameter, nominal dashed."""
    from ..analysis.uq import _GQ

    t = res.times
    fig, axs = plt.subplots(3, 4, figsize=(15, 9.5))
    for ax, (key, label) in zip(axs.ravel(), _BAND_KEYS, strict=True):
        arr = res.quantity(key)
        with np.errstate(all="ignore"):
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                q = np.nanquantile(arr, [0.05, 0.25, 0.5, 0.75, 0.95], axis=0)
        ax.fill_between(t, q[0], q[4], color="#7fb3e6", alpha=0.5, label="5-95 %")
        ax.fill_between(t, q[1], q[3], color="#3b7dd8", alpha=0.6, label="25-75 %")
        ax.plot(t, q[2], color="#1f3b73", lw=1.5, label="median")
        ax.plot(t, res.nominal_grid[:, _GQ[key]], color="#d9534f", ls="--", lw=1.2,
                label="nominal")
        ax.set_ylabel(label, fontsize=8)
        ax.set_xlabel("ice time [min]", fontsize=8)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=8)
    axs[0, 0].legend(fontsize=7)
    fig.suptitle("Modal parameters over the sampled icing models", fontsize=10)
    fig.tight_layout()
    return fig


def fig_sobol(res: Any) -> plt.Figure:
    """First-order and total Sobol indices of each scalar output, with 95 % intervals."""
    from ..analysis.uq import scalar_outputs

    labels = {k: f"{lab} [{unit}]" for k, lab, unit in scalar_outputs(res.config.sobol_times_min)}
    outs = list(res.sobol)
    fig, axs = plt.subplots(1, len(outs), figsize=(3.3 * len(outs), 4.6), sharey=True)
    axs = np.atleast_1d(axs)
    names = res.config.names
    y = np.arange(len(names))
    for ax, key in zip(axs, outs, strict=True):
        s = res.sobol[key]
        ax.barh(y - 0.2, s.S1, 0.4, xerr=s.S1_conf, color="#3b7dd8", label="first order S1",
                error_kw={"lw": 0.8})
        ax.barh(y + 0.2, s.ST, 0.4, xerr=s.ST_conf, color="#f2a65a", label="total ST",
                error_kw={"lw": 0.8})
        ax.set_title(labels.get(key, key).replace(" (10 = not lost)", "\n(10 = not lost)"),
                     fontsize=9)
        ax.set_xlabel("Sobol index [-]")
        ax.set_xlim(-0.05, 1.05)
        ax.axvline(0, color="0.3", lw=0.6)
        ax.grid(alpha=0.3, axis="x")
    axs[0].set_yticks(y)
    axs[0].set_yticklabels(names, fontsize=8)
    axs[0].invert_yaxis()
    axs[-1].legend(fontsize=7, loc="lower right")
    fig.suptitle(f"Global sensitivity ({res.n_base} base samples; bars: 95 % bootstrap "
                 "intervals)", fontsize=10)
    fig.tight_layout()
    return fig


def fig_convergence(res: Any) -> plt.Figure:
    """Each headline estimate and the leading total indices against the sample size."""
    rows = res.convergence
    fig, axs = plt.subplots(1, 3, figsize=(15, 4))
    for est, ax, title in (("p_loss_before_3min", axs[0], "P(level flight lost < 3 min)"),
                           ("p_dutch_roll_level2_at_5min", axs[0],
                            "P(Dutch roll Level >= 2 at 5 min)")):
        r = [x for x in rows if x["estimate"] == est]
        n = np.array([x["n_aircraft"] for x in r])
        v = np.array([x["value"] for x in r])
        lo = np.array([x["ci_low"] for x in r])
        hi = np.array([x["ci_high"] for x in r])
        ax.errorbar(n, v, yerr=[v - lo, hi - v], marker="o", capsize=3, label=title)
    axs[0].set_xscale("log", base=2)
    axs[0].set_xlabel("Monte Carlo aircraft [-]")
    axs[0].set_ylabel("probability [-] (95 % Wilson interval)")
    axs[0].legend(fontsize=8)
    axs[0].grid(alpha=0.3)
    for ax, key in ((axs[1], "t_loss_min"), (axs[2], next((k for k in res.sobol
                                                          if k.startswith("dr_zeta@5")),
                                                         list(res.sobol)[-1]))):
        s = res.sobol.get(key)
        top = [nm for nm, _, _ in s.ranking()[:4]] if s is not None else []
        for nm in top:
            r = [x for x in rows if x["estimate"] == f"ST:{key}" and x["parameter"] == nm]
            n = np.array([x["n_base"] for x in r])
            v = np.array([x["value"] for x in r])
            c = np.array([x["ci_high"] - x["value"] for x in r])
            ax.errorbar(n, v, yerr=c, marker="o", capsize=3, label=nm)
        ax.set_xscale("log", base=2)
        ax.set_xlabel("Sobol base samples [-]")
        ax.set_ylabel(f"total index ST of {key} [-]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Convergence with the sample size (nested scrambled Sobol' designs)",
                 fontsize=10)
    fig.tight_layout()
    return fig
