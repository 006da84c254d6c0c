"""Plotly figures of the explore panels, built as plain dicts (no figure validation per move).

Every axis carries its unit; Level colours are one fixed palette (:data:`LEVEL_COLORS`) shared
with the modes table. Each figure's ``layout.meta`` holds the ice time it shows, which the
browser tests and the latency benchmark read.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .engine import AeroCurves, Trajectory
from .fly import FLY_SERIES, series
from .regions import cap_level_grid, mode_level_grid

__all__ = [
    "LEVEL_COLORS",
    "LEVEL_FILLS",
    "MODE_COLORS",
    "MODE_LABELS",
    "aero_figure",
    "cap_figure",
    "envelope_figure",
    "fly_figure",
    "message_figure",
    "poles_figure",
    "throttle_figure",
]

#: Level 1-4 colours (4 = worse than Level 3): green, yellow, orange, red, chosen to differ in
#: lightness as well as hue.
LEVEL_COLORS: dict[int, str] = {1: "#1b9e3e", 2: "#e6c229", 3: "#f07c28", 4: "#b2182b"}
#: Light versions for shaded regions and table cells.
LEVEL_FILLS: dict[int, str] = {1: "#b8e6c4", 2: "#fbefb0", 3: "#fbcfa8", 4: "#f1a9a9"}
MODE_LABELS: dict[str, str] = {"short_period": "short period", "phugoid": "phugoid",
                               "dutch_roll": "Dutch roll", "roll": "roll", "spiral": "spiral",
                               "roll_spiral": "roll-spiral"}
MODE_COLORS: dict[str, str] = {"short_period": "#1f4e9c", "phugoid": "#7b3294",
                               "dutch_roll": "#008080", "roll": "#444444", "spiral": "#a6611a",
                               "roll_spiral": "#e7298a"}
_FONT = {"family": "DejaVu Sans, Arial, sans-serif", "size": 12}


def _layout(title: str, t_ice: float | None, **kw: Any) -> dict[str, Any]:
    lay = {"title": {"text": title, "font": {"size": 14}, "x": 0.01, "xanchor": "left"},
           "font": _FONT, "margin": {"l": 64, "r": 16, "t": 44, "b": 52},
           "paper_bgcolor": "white", "plot_bgcolor": "white",
           "legend": {"orientation": "h", "y": -0.22, "x": 0, "font": {"size": 11}},
           "meta": {"t_ice_min": t_ice}}
    lay.update(kw)
    return lay


def _axis(title: str, **kw: Any) -> dict[str, Any]:
    ax = {"title": {"text": title, "standoff": 6}, "showline": True, "linecolor": "#444",
          "mirror": True, "ticks": "outside", "gridcolor": "#e5e5e5", "zeroline": False}
    ax.update(kw)
    return ax


def message_figure(text: str, t_ice: float | None = None) -> dict[str, Any]:
    """An empty figure that says why there is nothing to plot."""
    return {"data": [], "layout": _layout("", t_ice, xaxis={"visible": False},
                                          yaxis={"visible": False},
                                          annotations=[{"text": text, "showarrow": False,
                                                        "xref": "paper", "yref": "paper",
                                                        "x": 0.5, "y": 0.5,
                                                        "font": {"size": 13}}])}


def _level_colorscale() -> list[list[Any]]:
    """Discrete colourscale for z in 1..4 with zmin 0.5, zmax 4.5."""
    cs: list[list[Any]] = []
    for lv in (1, 2, 3, 4):
        lo, hi = (lv - 1) / 4, lv / 4
        cs += [[lo, LEVEL_FILLS[lv]], [hi, LEVEL_FILLS[lv]]]
    return cs


def _level_heatmap(x: np.ndarray, y: np.ndarray, z: np.ndarray, xaxis: str = "x",
                   yaxis: str = "y") -> dict[str, Any]:
    # numpy arrays go to the JSON encoder as they are (orjson encodes them natively)
    return {"type": "heatmap", "x": np.asarray(x, float), "y": np.asarray(y, float),
            "z": np.asarray(z, np.int8),
            "zmin": 0.5, "zmax": 4.5, "colorscale": _level_colorscale(), "showscale": False,
            "hoverinfo": "skip", "xaxis": xaxis, "yaxis": yaxis, "name": "Level regions"}


def _level_legend() -> list[dict[str, Any]]:
    """Legend entries for the shaded Levels (invisible points)."""
    return [{"type": "scatter", "x": [None], "y": [None], "mode": "markers",
             "marker": {"symbol": "square", "size": 12, "color": LEVEL_FILLS[lv],
                        "line": {"color": LEVEL_COLORS[lv], "width": 1}},
             "name": f"Level {lv}" if lv < 4 else "worse than Level 3"} for lv in (1, 2, 3, 4)]


# --------------------------------------------------------------------------- trim
def throttle_figure(traj: Trajectory, t_ice: float) -> dict[str, Any]:
    """Throttle (trimmed, or required beyond the limit) vs ice time, with the current point."""
    t = traj.t_grid_min
    ok = np.array([p.feasible for p in traj.points])
    req = np.array([np.nan if p.throttle_required is None else p.throttle_required
                    for p in traj.points])
    thr_ok = np.where(ok, req, np.nan)
    thr_need = np.where(~ok, req, np.nan)
    # join the two curves where feasibility ends
    if ok.any() and (~ok).any():
        last = int(np.flatnonzero(ok)[-1])
        if last + 1 < len(t):
            thr_need[last] = req[last]
    cur = traj.at(t_ice)
    data: list[dict[str, Any]] = [
        {"type": "scatter", "x": t.tolist(), "y": thr_ok.tolist(), "mode": "lines",
         "name": "trimmed throttle", "line": {"color": "#1f4e9c", "width": 2.5}},
        {"type": "scatter", "x": t.tolist(), "y": thr_need.tolist(), "mode": "lines",
         "name": "needed beyond the limit (no trim)",
         "line": {"color": "#b2182b", "width": 2, "dash": "dash"}},
        {"type": "scatter", "x": [t[0], t[-1]], "y": [traj.throttle_max] * 2, "mode": "lines",
         "name": f"throttle limit {traj.throttle_max:g}",
         "line": {"color": "#444", "width": 1, "dash": "dot"}},
    ]
    y_cur = cur.throttle_required
    data.append({"type": "scatter", "x": [cur.t_ice_min],
                 "y": [y_cur if y_cur is not None else traj.throttle_max], "mode": "markers",
                 "name": f"t_ice = {cur.t_ice_min:.1f} min",
                 "marker": {"size": 12, "color": "#1f4e9c" if cur.feasible else "#b2182b",
                            "symbol": "circle" if cur.feasible else "x",
                            "line": {"color": "white", "width": 1}}})
    shapes = []
    ann = []
    if traj.t_lost_min is not None and traj.t_lost_min > 0:
        shapes.append({"type": "line", "x0": traj.t_lost_min, "x1": traj.t_lost_min,
                       "yref": "paper", "y0": 0, "y1": 1,
                       "line": {"color": "#b2182b", "width": 1, "dash": "dot"}})
        ann.append({"x": traj.t_lost_min, "yref": "paper", "y": 1.0, "xanchor": "left",
                    "text": f" trim lost at {traj.t_lost_min:.2f} min", "showarrow": False,
                    "font": {"color": "#b2182b", "size": 11}})
    finite = req[np.isfinite(req)]
    top = max(1.1, float(finite.max()) * 1.05) if finite.size else 1.2
    return {"data": data, "layout": _layout(
        "Throttle for the trim vs ice time", t_ice, shapes=shapes, annotations=ann,
        xaxis=_axis("ice time t_ice [min]", range=[0, float(t[-1])]),
        yaxis=_axis("throttle [-]", range=[0, top]),
        legend={"orientation": "v", "x": 0.99, "xanchor": "right", "y": 0.03,
                "yanchor": "bottom", "bgcolor": "rgba(255,255,255,0.85)", "font": {"size": 11}},
        uirevision=traj.config.digest())}


# --------------------------------------------------------------------------- poles
def _mode_poles(traj: Trajectory, name: str, upto: int | None = None
                ) -> tuple[list[float], list[float], list[float]]:
    """Upper-half-plane pole of a mode along the trajectory (None where infeasible)."""
    xs, ys, ts = [], [], []
    pts = traj.points if upto is None else traj.points[:upto + 1]
    for p in pts:
        m = p.modal.modes.get(name) if p.modal is not None else None
        if m is None:
            xs.append(None)
            ys.append(None)
        else:
            lam = max(m.eigenvalues, key=lambda z: (z.imag, z.real))
            xs.append(lam.real)
            ys.append(abs(lam.imag))
        ts.append(p.t_ice_min)
    return xs, ys, ts


def _view(traj: Trajectory, focus: str) -> tuple[list[float], list[float]]:
    """Axis ranges around the focus mode's poles over the whole grid (stable while sliding)."""
    names = [focus] if focus != "all" else list(MODE_LABELS)
    re, im = [], []
    for n in names:
        xs, ys, _ = _mode_poles(traj, n)
        for p in traj.points:
            if p.modal is not None and n in p.modal.modes:
                for z in p.modal.modes[n].eigenvalues:
                    re.append(z.real)
                    im.append(abs(z.imag))
    if not re:
        return [-3.0, 1.0], [-3.0, 3.0]
    lo, hi = min(re), max(re)
    span = max(hi - lo, 0.2 * max(abs(lo), abs(hi)), 1e-3)
    x0 = min(lo - 0.35 * span, -0.1 * span)
    x1 = max(hi + 0.35 * span, 0.25 * span)
    ymax = max(im) if max(im) > 0 else 0.5 * (x1 - x0)
    ymax = max(ymax * 1.3, 0.15 * (x1 - x0))
    return [x0, x1], [-ymax, ymax]


def _off_range_poles(cur: Any, xr: list[float], yr: list[float]) -> list[dict[str, Any]]:
    """Poles of the current point outside the plotted range, drawn as arrows on the edge
    nearest to them and labelled with their value (the view stays zoomed on the focus mode)."""
    if cur.modal is None:
        return []
    xs, ys, text, names, sym = [], [], [], [], []
    for name, label in MODE_LABELS.items():
        m = cur.modal.modes.get(name)
        if m is None:
            continue
        for z in m.eigenvalues:
            if xr[0] <= z.real <= xr[1] and yr[0] <= z.imag <= yr[1]:
                continue
            dx, dy = (xr[1] - xr[0]) * 0.03, (yr[1] - yr[0]) * 0.03
            xs.append(min(max(z.real, xr[0] + dx), xr[1] - dx))
            ys.append(min(max(z.imag, yr[0] + dy), yr[1] - dy))
            text.append(f"{label} {z.real:.3g}{z.imag:+.3g}j →" if z.real > xr[1] else
                        f"← {label} {z.real:.3g}{z.imag:+.3g}j" if z.real < xr[0] else
                        f"{label} {z.real:.3g}{z.imag:+.3g}j (off scale)")
            names.append(label)
            sym.append("triangle-right" if z.real > xr[1] else "triangle-left"
                       if z.real < xr[0] else "triangle-up" if z.imag > yr[1]
                       else "triangle-down")
    if not xs:
        return []
    return [{"type": "scatter", "x": xs, "y": ys, "mode": "markers+text", "text": text,
             "textposition": ["middle right" if x < 0.5 * (xr[0] + xr[1]) else "middle left"
                              for x in xs],
             "textfont": {"size": 10, "color": "#333"},
             "marker": {"symbol": sym, "size": 11, "color": "#333"},
             "name": "outside the view: " + ", ".join(dict.fromkeys(names)),
             "hovertemplate": "%{text}<extra>outside the plotted range</extra>",
             "meta": "off-range"}]


def poles_figure(traj: Trajectory, t_ice: float, focus: str = "short_period"
                 ) -> dict[str, Any]:
    """The s-plane: every mode's pole at the ice time, their paths from clean, and the
    MIL-F-8785C Level regions of the focus mode for the configuration's class and category."""
    i = traj.index(t_ice)
    cur = traj.points[i]
    cfg = traj.config
    xr, yr = _view(traj, focus)
    data: list[dict[str, Any]] = []
    region_mode = focus if focus != "all" else "short_period"
    if cur.modal is not None or focus != "all":
        na = cur.modal.n_alpha_g_per_rad if cur.modal is not None else None
        dr = cur.modal.modes.get("dutch_roll") if cur.modal is not None else None
        pb = dr.phi_beta if dr is not None else None
        sx = np.linspace(xr[0], xr[1], 120)
        sy = np.linspace(yr[0], yr[1], 90)
        z = mode_level_grid(region_mode, sx[None, :], sy[:, None], cfg.aircraft_class,
                            cfg.category, n_alpha=na, phi_beta=pb)
        data.append(_level_heatmap(sx, sy, z))
        data += _level_legend()
    for name, label in MODE_LABELS.items():
        xs, ys, ts = _mode_poles(traj, name, i)
        if all(v is None for v in xs):
            continue
        col = MODE_COLORS[name]
        data.append({"type": "scatter", "x": xs + [None] + xs,
                     "y": ys + [None] + [None if v is None else -v for v in ys],
                     "mode": "lines", "line": {"color": col, "width": 1.5},
                     "name": f"{label}: clean → now", "legendgroup": name,
                     "showlegend": False, "hoverinfo": "skip"})
        m = cur.modal.modes.get(name) if cur.modal is not None else None
        if m is not None:
            ev = list(m.eigenvalues)
            data.append({"type": "scatter", "x": [z.real for z in ev],
                         "y": [z.imag for z in ev], "mode": "markers",
                         "name": label, "legendgroup": name,
                         "marker": {"symbol": "x", "size": 11, "color": col,
                                    "line": {"width": 2, "color": col}},
                         "hovertemplate": f"{label}<br>%{{x:.4g}} %{{y:+.4g}}j /s<extra></extra>"})
        if xs and xs[0] is not None:
            data.append({"type": "scatter", "x": [xs[0]], "y": [ys[0]], "mode": "markers",
                         "marker": {"symbol": "circle-open", "size": 8, "color": col},
                         "name": f"{label} clean", "legendgroup": name, "showlegend": False,
                         "hovertemplate": f"{label} clean<extra></extra>"})
    data += _off_range_poles(cur, xr, yr)
    what = MODE_LABELS.get(region_mode, region_mode)
    title = (f"t_ice = {cur.t_ice_min:.1f} min (○ clean); shaded: {what} Levels, "
             f"Class {cfg.aircraft_class} Cat. {cfg.category}")
    if cur.modal is None:
        title = f"s-plane: no trim at t_ice = {cur.t_ice_min:.1f} min (paths up to the loss)"
    return {"data": data, "layout": _layout(
        title, t_ice, xaxis=_axis("real part Re(s) [1/s]", range=xr, zeroline=True,
                                  zerolinecolor="#888"),
        yaxis=_axis("imaginary part Im(s) [rad/s]", range=yr, zeroline=True,
                    zerolinecolor="#888"),
        uirevision=f"{cfg.digest()}-{focus}", legend={"orientation": "v", "x": 1.01,
                                                         "y": 1, "font": {"size": 11}},
        margin={"l": 64, "r": 150, "t": 44, "b": 52})}


# --------------------------------------------------------------------------- CAP
def cap_figure(traj: Trajectory, t_ice: float) -> dict[str, Any]:
    """Short-period frequency vs n/alpha (log-log) with the CAP Level regions."""
    cfg = traj.config
    i = traj.index(t_ice)
    pts = [(p.modal.n_alpha_g_per_rad, p.modal.modes["short_period"].wn_rad_s)
           for p in traj.points[:i + 1]
           if p.modal is not None and p.modal.n_alpha_g_per_rad
           and p.modal.modes.get("short_period") and p.modal.modes["short_period"].wn_rad_s]
    nx = np.logspace(0, 2, 110)
    wy = np.logspace(-1, 1.3, 90)
    z = cap_level_grid(nx[None, :], wy[:, None], cfg.aircraft_class, cfg.category)
    data = [_level_heatmap(nx, wy, z)] + _level_legend()
    if pts:
        data.append({"type": "scatter", "x": [a for a, _ in pts], "y": [b for _, b in pts],
                     "mode": "lines", "line": {"color": "#1f4e9c", "width": 1.5},
                     "name": "clean → now", "hoverinfo": "skip"})
    cur = traj.points[i]
    if cur.modal is not None and cur.modal.cap is not None:
        sp = cur.modal.modes["short_period"]
        data.append({"type": "scatter", "x": [cur.modal.n_alpha_g_per_rad],
                     "y": [sp.wn_rad_s], "mode": "markers",
                     "name": f"t_ice = {cur.t_ice_min:.1f} min, CAP {cur.modal.cap:.3g}",
                     "marker": {"size": 12, "color": "#1f4e9c", "symbol": "diamond",
                                "line": {"color": "white", "width": 1}}})
        title = f"CAP chart, Class {cfg.aircraft_class} Cat. {cfg.category}"
    else:
        title = f"CAP chart: no trim at t_ice = {cur.t_ice_min:.1f} min"
    return {"data": data, "layout": _layout(
        title, t_ice,
        xaxis=_axis("load-factor sensitivity n/α [g/rad]", type="log", range=[0, 2],
                    tickvals=[1, 2, 5, 10, 20, 50, 100]),
        yaxis=_axis("short-period frequency ω_n,sp [rad/s]", type="log", range=[-1, 1.3],
                    tickvals=[0.1, 0.2, 0.5, 1, 2, 5, 10, 20]),
        uirevision=cfg.digest(),
        legend={"orientation": "v", "x": 1.01, "y": 1, "font": {"size": 11}},
        margin={"l": 64, "r": 150, "t": 44, "b": 52})}


# --------------------------------------------------------------------------- aero
def aero_figure(clean: AeroCurves, iced: AeroCurves, t_ice: float) -> dict[str, Any]:
    """CL-alpha, the drag polar and Cm-alpha, clean vs iced, with the stall angles."""
    a_c, a_i = clean.alpha_deg.tolist(), iced.alpha_deg.tolist()
    lab_i = f"t_ice = {iced.t_ice_min:.1f} min"
    data: list[dict[str, Any]] = []
    for k, (xa, ya, xc, yc, xi, yi) in enumerate((
            ("x", "y", a_c, clean.CL, a_i, iced.CL),
            ("x2", "y2", clean.CD, clean.CL, iced.CD, iced.CL),
            ("x3", "y3", a_c, clean.Cm, a_i, iced.Cm))):
        xc_l = xc.tolist() if isinstance(xc, np.ndarray) else xc
        xi_l = xi.tolist() if isinstance(xi, np.ndarray) else xi
        data.append({"type": "scatter", "x": xc_l, "y": np.asarray(yc).tolist(),
                     "mode": "lines", "name": "clean", "legendgroup": "clean",
                     "showlegend": k == 0, "xaxis": xa, "yaxis": ya,
                     "line": {"color": "#555", "width": 2, "dash": "dash"}})
        data.append({"type": "scatter", "x": xi_l, "y": np.asarray(yi).tolist(),
                     "mode": "lines", "name": lab_i, "legendgroup": "iced",
                     "showlegend": k == 0, "xaxis": xa, "yaxis": ya,
                     "line": {"color": "#1f4e9c", "width": 2.5}})
    shapes, ann = [], []
    for c, col, lab in ((clean, "#555", "clean"), (iced, "#1f4e9c", "iced")):
        if c.alpha_stall_deg is None:
            continue
        for xr in ("x", "x3"):
            shapes.append({"type": "line", "xref": xr, "yref": f"{xr.replace('x', 'y')} domain",
                           "x0": c.alpha_stall_deg, "x1": c.alpha_stall_deg, "y0": 0, "y1": 1,
                           "line": {"color": col, "width": 1, "dash": "dot"}})
        j = int(np.argmin(np.abs(c.alpha_deg - c.alpha_stall_deg)))
        data.append({"type": "scatter", "x": [float(c.CD[j])], "y": [float(c.CL[j])],
                     "xaxis": "x2", "yaxis": "y2", "mode": "markers",
                     "marker": {"size": 9, "color": col, "symbol": "triangle-up"},
                     "name": f"stall {lab}: α = {c.alpha_stall_deg:.2f} deg",
                     "showlegend": True})
        ann.append({"xref": "x", "yref": "y domain", "x": c.alpha_stall_deg,
                    "y": 0.02 if lab == "clean" else 0.12, "xanchor": "right",
                    "text": f"α_stall {lab} {c.alpha_stall_deg:.1f}°", "showarrow": False,
                    "font": {"size": 10, "color": col}})
    dom = ((0.0, 0.28), (0.36, 0.64), (0.72, 1.0))
    lay = _layout(f"Static aerodynamics, clean vs t_ice = {iced.t_ice_min:.1f} min "
                  "(δe = 0, rates 0)", t_ice, shapes=shapes, annotations=ann,
                  legend={"orientation": "h", "y": -0.2, "x": 0, "font": {"size": 11}})
    lay["xaxis"] = _axis("angle of attack α [deg]", domain=dom[0])
    lay["yaxis"] = _axis("lift coefficient C_L [-]")
    lay["xaxis2"] = _axis("drag coefficient C_D [-]", domain=dom[1], anchor="y2")
    lay["yaxis2"] = _axis("C_L [-]", anchor="x2")
    lay["xaxis3"] = _axis("angle of attack α [deg]", domain=dom[2], anchor="y3")
    lay["yaxis3"] = _axis("pitching moment C_m [-]", anchor="x3")
    return {"data": data, "layout": lay}


# --------------------------------------------------------------------------- envelope
def envelope_figure(env: Sequence[Any] | None, cfg: Any, t_ice: float,
                    pending: bool = False) -> dict[str, Any]:
    """Level-flight speed range vs ice time at the configuration's altitude."""
    if env is None:
        return message_figure("computing the speed envelope (a sweep of trims, a few "
                              "seconds once per aircraft, icing and altitude) ..."
                              if pending else "no envelope", t_ice)
    t = [e.t_ice_min for e in env]
    vmin = [e.v_min_m_s if math.isfinite(e.v_min_m_s) else None for e in env]
    vmax = [e.v_max_m_s if math.isfinite(e.v_max_m_s) else None for e in env]
    data = [
        {"type": "scatter", "x": t, "y": vmax, "mode": "lines+markers", "name": "maximum "
         "(thrust)", "line": {"color": "#b2182b", "width": 2}, "marker": {"size": 5}},
        {"type": "scatter", "x": t, "y": vmin, "mode": "lines+markers", "name": "minimum",
         "line": {"color": "#1f4e9c", "width": 2}, "marker": {"size": 5}, "fill": "tonexty",
         "fillcolor": "rgba(27,158,62,0.15)",
         "text": [e.v_min_limit for e in env], "hovertemplate":
         "t_ice %{x:.1f} min: V_min %{y:.1f} m/s (%{text})<extra></extra>"},
        {"type": "scatter", "x": [t_ice], "y": [cfg.speed_m_s], "mode": "markers",
         "name": f"current: {cfg.speed_m_s:g} m/s at {t_ice:.1f} min",
         "marker": {"size": 12, "color": "black", "symbol": "star"}},
    ]
    none = [e.t_ice_min for e in env if not math.isfinite(e.v_max_m_s)]
    ann = []
    if none:
        ann.append({"x": none[0], "y": cfg.speed_m_s, "xanchor": "left", "yanchor": "bottom",
                    "text": f" no level flight from {none[0]:g} min", "showarrow": False,
                    "font": {"color": "#b2182b", "size": 11}})
    return {"data": data, "layout": _layout(
        f"Level-flight speed range at {cfg.altitude_m:g} m", t_ice, annotations=ann,
        xaxis=_axis("ice time t_ice [min]", range=[0, max(t)]),
        yaxis=_axis("true airspeed V [m/s]"))}


# --------------------------------------------------------------------------- fly
def fly_figure(iced: Any, clean: Any, t_ice: float, title: str, run_id: int = 0
               ) -> dict[str, Any]:
    """Eight time histories (4 x 2), the run at the ice time over the clean one.

    ``run_id`` (the Fly button's click count) goes to ``layout.meta.run``.
    """
    data: list[dict[str, Any]] = []
    lay = _layout(title, t_ice, height=560,
                  legend={"orientation": "h", "y": 1.07, "x": 0.5, "xanchor": "left",
                          "font": {"size": 11}},
                  margin={"l": 64, "r": 16, "t": 60, "b": 44})
    rows, cols = 4, 2
    gap_x, gap_y = 0.1, 0.07
    w = (1 - gap_x) / cols
    h = (1 - (rows - 1) * gap_y) / rows
    runs = [(clean, "clean (t_ice = 0)", "#777", "dash"),
            (iced, f"t_ice = {t_ice:.1f} min", "#1f4e9c", "solid")]
    for k, (key, label, _, _, unit) in enumerate(FLY_SERIES):
        r, c = divmod(k, cols)
        n = k + 1
        sx = "" if n == 1 else str(n)
        x0 = c * (w + gap_x)
        y1 = 1 - r * (h + gap_y)
        lay[f"xaxis{sx}"] = _axis("time t [s]" if r == rows - 1 else "", domain=[x0, x0 + w],
                                  anchor=f"y{sx}", matches="x" if n > 1 else None)
        lay[f"yaxis{sx}"] = _axis(f"{label} [{unit}]", domain=[y1 - h, y1], anchor=f"x{sx}")
        lay[f"yaxis{sx}"]["title"]["font"] = {"size": 11}
        for res, name, col, dash in runs:
            if res is None:
                continue
            s = series(res)
            data.append({"type": "scatter", "x": s["t"], "y": s[key],
                         "mode": "lines", "name": name, "legendgroup": name,
                         "showlegend": k == 0, "xaxis": f"x{sx}", "yaxis": f"y{sx}",
                         "line": {"color": col, "width": 1.8, "dash": dash},
                         "meta": key})
    for ax in [k for k in lay if k.startswith("xaxis")]:
        if lay[ax].get("matches") is None:
            lay[ax].pop("matches", None)
    lay["meta"]["run"] = int(run_id)
    return {"data": data, "layout": lay}
