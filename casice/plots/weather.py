"""Figures of the weather: minutes of level flight over Appendix C (report stage 14)."""

from __future__ import annotations

from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.patches import Rectangle

__all__ = ["fig_weather_map"]

#: Colour range of the minutes [min] (log scale): the envelope's fastest clouds end level flight
#: in about 3 min; beyond 2 h a cloud is no threat to a crossing.
_MINUTES = (2.0, 120.0)
_LEVELS = (3, 4, 5, 7, 10, 15)  # labelled contours [min]
#: The severe reference encounter (docs/weather.md): Appendix C continuous maximum at -20 C,
#: 15 um, 0.30 g/m^3.
_REFERENCE = (-20.0, 15.0, 0.30)


def fig_weather_map(r: Any, title: str = "") -> plt.Figure:
    """Minutes until level flight is lost, without anti-ice and (latest switch-on) with it.

    Parameters
    ----------
    r : casice.report.stages.weather.WeatherMapResult
        The map (rates over LWC x MVD at each SAT) and its numbers.
    title : str
        Aircraft title for the figure's heading.
    """
    n = r.numbers
    sats = [s["sat_C"] for s in n["sats"]]
    cols = (("t_ice_loss_min", False, "without anti-ice:\nminutes until level flight is lost"),
            ("t_ice_loss_bleed_min", True, "with anti-ice (bleed included):\nlatest minute to "
                                           "switch it on"))
    fig, axes = plt.subplots(len(sats), 2, figsize=(11.0, 4.2 * len(sats)), sharex=True,
                             sharey=True, squeeze=False, constrained_layout=True)
    L, D = np.meshgrid(r.lwc_g_m3, r.mvd_um)
    norm = LogNorm(*_MINUTES)
    mesh = None
    for i, s in enumerate(n["sats"]):
        sat = s["sat_C"]
        for j, (_key, bleed, head) in enumerate(cols):
            ax = axes[i, j]
            mins = r.minutes(sat, bleed)
            if mins is None:  # never lost (or at once): the rate is what the weather gives
                rate = r.rate[sat]
                mesh_r = ax.pcolormesh(L, D, rate, shading="auto", cmap="Blues")
                fig.colorbar(mesh_r, ax=ax, label="ice rate [min of ice / min]")
                ax.set_title(f"{head.split(':')[0]}: never lost; SAT {sat:g} C", fontsize=10)
            else:
                mesh = ax.pcolormesh(L, D, np.clip(mins, *_MINUTES), norm=norm, shading="auto",
                                     cmap="RdYlBu")
                cs = ax.contour(L, D, mins, levels=_LEVELS, colors="0.25", linewidths=0.7)
                ax.clabel(cs, fmt="%g min", fontsize=7)
                ax.set_title(f"{head}, SAT {sat:g} C", fontsize=10)
            edge_l = np.asarray(s["edge"]["lwc_g_m3"])
            ax.plot(edge_l, r.mvd_um, color="black", lw=2.4,
                    label="Appendix C continuous maximum's LWC (17.4 nmi)")
            ax.fill_betweenx(r.mvd_um, edge_l, r.lwc_g_m3[-1], facecolor="white", alpha=0.35,
                             edgecolor="0.35", hatch="//", lw=0)
            ax.add_patch(Rectangle((0, 0), 0, 0, facecolor="white", edgecolor="0.35",
                                   hatch="//", label="above the envelope"))
            # the boundaries bisected on the model (the sentences' numbers), not grid contours
            for key, style in (("rime_lwc_g_m3", dict(color="black", ls="--", lw=1.4,
                                label="freezing fraction 1 (rime left, glaze right)")),
                               ("thesis_lwc_g_m3", dict(color="magenta", lw=2.0,
                                label="thesis band: 1 min of ice per min"))):
                pts = [(lw, d) for lw, d in zip(s[key], r.mvd_um, strict=True) if lw is not None]
                ax.plot([p[0] for p in pts], [p[1] for p in pts], **style)
            if sat == _REFERENCE[0]:
                ax.plot(_REFERENCE[2], _REFERENCE[1], marker="*", ms=15, color="cyan",
                        mec="black", ls="none", clip_on=False, zorder=5,
                        label="severe reference encounter (-20 C, 15 um, 0.30 g/m$^3$)")
            ax.set_xlim(r.lwc_g_m3[0], r.lwc_g_m3[-1])
            ax.set_ylim(r.mvd_um[0], r.mvd_um[-1])
            if i == len(sats) - 1:
                ax.set_xlabel("liquid water content LWC [g/m$^3$]")
            if j == 0:
                ax.set_ylabel("median volumetric diameter MVD [µm]")
    if mesh is not None:
        cb = fig.colorbar(mesh, ax=axes, shrink=0.8, extend="both", pad=0.02)
        cb.set_label("minutes of flight [min] (log scale)")
    handles, labels = axes[-1, 0].get_legend_handles_labels()
    if not any("reference" in lb for lb in labels):
        handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=2, fontsize=8.5, frameon=True)
    fig.suptitle(f"{title}: ice from the weather at {n['altitude_m']:g} m, "
                 f"{n['speed_m_s']:g} m/s (Appendix C continuous maximum, FAA Icing Handbook "
                 "accretion)", fontsize=11)
    return fig
