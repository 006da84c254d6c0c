"""The Dash app of ``casice explore``: Setup, ice-time slider and the panels.

Layout after the thesis's portal (its §3.3-3.5, Figures 13-16): the Setup column holds the
aircraft, the initial-condition window (IC #01: 4450 m, 125 m/s), the icing window (icing
model, one box per channel, the control-surface box greyed for nominal) and the MIL-F-8785C
class and category; the Fly panel is the Pilot Input Menu. Each browser tab keeps its own
configuration in a ``dcc.Store`` (memory); the server keeps only caches keyed by configuration.
Every value the browser sends is validated again here; a bad one is shown in the page.
"""

from __future__ import annotations

import csv
import io
import logging
import math
import shutil
from dataclasses import replace
from typing import Any

from dash import Dash, Input, Output, State, ctx, dcc, html, no_update

from ..simulation.scenarios import available_scenarios, load_scenario, parse_scenario
from .config import (
    ALTITUDE_RANGE_M,
    CHANNEL_CHOICES,
    IC01,
    SPEED_RANGE_M_S,
    ConfigError,
    ExploreConfig,
    parse_config,
)
from .engine import AircraftRegistry, Engine, Trajectory
from .figures import (
    LEVEL_COLORS,
    LEVEL_FILLS,
    MODE_LABELS,
    aero_figure,
    cap_figure,
    envelope_figure,
    fly_figure,
    message_figure,
    poles_figure,
    throttle_figure,
)
from .fly import INPUT_CHOICES, FlyError, parse_fly_request, run_fly, scenario_dict, scenario_toml
from .inputs import check_inputs, clicks

__all__ = ["create_app", "modes_rows", "trim_rows"]

log = logging.getLogger("casice.explore")

#: Fly from the fallback descent this much steeper than the shallowest full-throttle descent
#: [deg]: exactly at it the trim needs throttle 1.0 to the solver's tolerance and may fail.
FALLBACK_FLY_MARGIN_DEG = 0.05

_CSS = """
body { font-family: "DejaVu Sans", Arial, sans-serif; margin: 0; color: #1a1a1a;
       background: #f4f5f7; font-size: 14px; }
#header { position: sticky; top: 0; z-index: 10; background: #fff; padding: 6px 14px;
          border-bottom: 1px solid #ccc; box-shadow: 0 1px 3px rgba(0,0,0,.08); }
#header h1 { font-size: 17px; margin: 2px 0 4px 0; }
#slider-row { display: flex; align-items: center; gap: 12px; }
#slider-row .slider { flex: 1; }
#play { font-size: 14px; padding: 4px 10px; min-width: 88px; }
#status { margin-top: 2px; font-size: 13.5px; }
#main { display: flex; align-items: flex-start; }
#setup { width: 262px; flex: none; background: #fff; border-right: 1px solid #ccc;
         padding: 8px 12px; position: sticky; top: 96px; max-height: calc(100vh - 100px);
         overflow-y: auto; box-sizing: border-box; }
#setup h2 { font-size: 15px; margin: 10px 0 4px 0; border-bottom: 1px solid #ddd; }
#setup .field > label { display: block; font-size: 13px; }
#setup .radio label, #setup .check label { display: flex; align-items: center; gap: 4px;
                                           font-size: 13px; }
#setup .field { margin: 4px 0 6px 0; }
#setup input[type=number] { width: 100px; }
.hint { color: #555; font-size: 12px; }
#panels { flex: 1; display: grid; grid-template-columns: 1fr 1fr; gap: 10px; padding: 10px;
          min-width: 0; }
.panel { background: #fff; border: 1px solid #ccc; border-radius: 4px; padding: 6px 10px;
         min-width: 0; }
.panel h3 { font-size: 15px; margin: 2px 0 4px 0; }
.wide { grid-column: 1 / span 2; }
.error { color: #b2182b; font-weight: bold; }
.ok { color: #1b5e20; }
table.values { border-collapse: collapse; font-size: 12.5px; }
#modes-values { width: 100%; }
#modes-table { overflow-x: auto; }
#modes-values th, #modes-values td { padding: 2px 4px; }
table.values td, table.values th { border: 1px solid #ccc; padding: 2px 6px; text-align: right; }
table.values th { background: #eee; }
table.values td.name { text-align: left; }
.level-badge { display: inline-block; min-width: 20px; text-align: center; color: #fff;
               border-radius: 3px; font-weight: bold; padding: 0 4px; }
.row { display: flex; gap: 14px; flex-wrap: wrap; align-items: flex-end; }
button { cursor: pointer; }
"""

_INDEX = """<!DOCTYPE html>
<html lang="en">
<head>{%metas%}<title>{%title%}</title>{%favicon%}{%css%}<style>""" + _CSS + """</style></head>
<body>{%app_entry%}<footer>{%config%}{%scripts%}{%renderer%}</footer></body>
</html>"""

_GRAPH_CONFIG = {"displaylogo": False, "toImageButtonOptions": {"format": "png", "scale": 2}}

_PLAY_JS = """
function(n_clicks, n_intervals, box, value, disabled) {
    const trig = (dash_clientside.callback_context.triggered || []).map(t => t.prop_id);
    const nu = dash_clientside.no_update;
    const v0 = (typeof value === "number") ? value : 0;
    if (trig.includes("play.n_clicks")) {
        if (disabled) { const v = v0 >= 10 ? 0 : v0; return [v, v, false, "❚❚ pause"]; }
        return [nu, nu, true, "▶ play"];
    }
    if (trig.includes("play-timer.n_intervals")) {
        const v = Math.round((v0 + 0.1) * 10) / 10;
        if (v >= 10) { return [10, 10, true, "▶ play"]; }
        return [v, v, nu, nu];
    }
    if (trig.includes("ice-box.value")) {
        // Enter (or leaving the box) applies the typed ice time: on the slider's 0.1 min grid
        if (typeof box !== "number" || !isFinite(box)) { return [nu, nu, nu, nu]; }
        const v = Math.min(10, Math.max(0, Math.round(box * 10) / 10));
        return [v, v === box ? nu : v, nu, nu];
    }
    if (trig.includes("ice-slider.value")) { return [nu, v0, nu, nu]; }
    return [nu, nu, nu, nu];
}
"""


def _graph(gid: str, height: int, filename: str, text: str = "loading ...") -> dcc.Graph:
    cfg = dict(_GRAPH_CONFIG)
    cfg["toImageButtonOptions"] = dict(cfg["toImageButtonOptions"], filename=filename)
    return dcc.Graph(id=gid, figure=message_figure(text), config=cfg,
                     style={"height": f"{height}px"})


def _field(label: str, comp: Any, hint: str = "") -> html.Div:
    kids = [html.Label(label), comp]
    if hint:
        kids.append(html.Div(hint, className="hint"))
    return html.Div(kids, className="field")


def _setup(registry: AircraftRegistry) -> html.Div:
    from ..hq.grading import CATEGORIES, CLASSES
    from ..model.icing import available_icing_models

    chan_labels = {"lift": "lift", "drag": "drag", "moment": "pitching moment",
                   "lateral": "lateral-directional"}
    return html.Div(id="setup", children=[
        html.H2("Aircraft"),
        dcc.Dropdown(id="aircraft", options=registry.options(), value=registry.keys[0],
                     clearable=False),
        html.H2("Initial condition"),
        html.Div([html.Span("IC #01: 4450 m, 125 m/s "),
                  html.Button("reset to IC #01", id="ic01", n_clicks=0)], className="field"),
        _field("altitude h [m]", dcc.Input(id="altitude", type="number", value=IC01["altitude_m"],
                                           debounce=True, step="any"),
               f"{ALTITUDE_RANGE_M[0]:g}-{ALTITUDE_RANGE_M[1]:g} m"),
        _field("true airspeed V [m/s]", dcc.Input(id="speed", type="number",
                                                  value=IC01["speed_m_s"], debounce=True,
                                                  step="any"),
               f"{SPEED_RANGE_M_S[0]:g}-{SPEED_RANGE_M_S[1]:g} m/s"),
        _field("past the loss of trim", dcc.RadioItems(
            id="fallback", value="none", className="radio",
            options=[{"label": "no trim (name the binding limit)", "value": "none"},
                     {"label": "full-throttle descent (fallback)",
                      "value": "full-throttle-descent"}])),
        _field("manoeuvre", dcc.RadioItems(id="maneuver", value="level", className="radio",
                                           options=[
            {"label": "level flight", "value": "level"},
            {"label": "climb / descent", "value": "climb"},
            {"label": "steady turn", "value": "turn"},
            {"label": "engine out", "value": "engine-out"}])),
        _field("flight-path angle γ [deg] (climb +, descent −)",
               dcc.Input(id="gamma", type="number", value=-2.0, debounce=True, step="any")),
        _field("bank angle φ [deg] (turn)",
               dcc.Input(id="bank", type="number", value=30.0, debounce=True, step="any")),
        _field("failed engine", dcc.RadioItems(id="failed-engine", value="left",
                                               className="radio", inline=True,
                                               options=["left", "right"])),
        html.H2("Icing"),
        _field("icing model", dcc.RadioItems(id="icing-model", value="cunningham2012",
                                             className="radio",
                                             options=available_icing_models())),
        _field("icing affects", dcc.Checklist(
            id="channels", value=list(CHANNEL_CHOICES), className="check",
            options=[{"label": chan_labels[c], "value": c} for c in CHANNEL_CHOICES]),
            "none ticked = nominal (clean)"),
        dcc.Checklist(id="control-icing", value=["on"], className="check",
                      options=[{"label": "icing on control surfaces", "value": "on"}]),
        html.H2("MIL-F-8785C"),
        _field("class", dcc.Dropdown(id="hq-class", value="II-L", options=list(CLASSES),
                                     clearable=False)),
        _field("flight-phase category", dcc.Dropdown(id="hq-category", value="B",
                                                     options=list(CATEGORIES),
                                                     clearable=False)),
        html.Div(id="setup-error", className="error"),
        html.Div("Each browser tab keeps its own setup.", className="hint"),
    ])


def _panels() -> html.Div:
    scen = [{"label": f"shipped scenario: {n}", "value": f"scenario:{n}"}
            for n in available_scenarios()]
    fly_opts = [{"label": v[0], "value": k} for k, v in INPUT_CHOICES.items()] + scen
    return html.Div(id="panels", children=[
        html.Div(id="panel-trim", className="panel", children=[
            html.H3("Trim"), html.Div(id="trim-message"), html.Div(id="trim-table"),
            _graph("throttle-graph", 300, "casice_throttle")]),
        html.Div(id="panel-poles", className="panel", children=[
            html.Div(className="row", children=[
                html.H3("Poles"),
                html.Label(["Level regions of ", dcc.Dropdown(
                    id="poles-focus", value="short_period", clearable=False,
                    style={"width": "170px", "display": "inline-block",
                           "verticalAlign": "middle"},
                    options=[{"label": MODE_LABELS[m], "value": m} for m in
                             ("short_period", "phugoid", "dutch_roll", "roll", "spiral")])]),
            ]),
            _graph("poles-graph", 390, "casice_poles")]),
        html.Div(id="panel-modes", className="panel", children=[
            html.H3("Modes and MIL-F-8785C Levels"), html.Div(id="modes-table"),
            html.Div(id="modes-note", className="hint")]),
        html.Div(id="panel-cap", className="panel", children=[
            html.H3("CAP"), _graph("cap-graph", 330, "casice_cap")]),
        html.Div(id="panel-aero", className="panel wide", children=[
            html.H3("Aerodynamics"), _graph("aero-graph", 330, "casice_aero")]),
        html.Div(id="panel-envelope", className="panel", children=[
            html.H3("Envelope"), _graph("envelope-graph", 330, "casice_envelope")]),
        html.Div(id="panel-export", className="panel", children=[
            html.H3("Export"),
            html.Div([html.Button("scenario TOML", id="export-toml", n_clicks=0),
                      html.Span(" the last Fly run (or the Fly settings at this ice time): "
                                "casice simulate runs it unchanged", className="hint")],
                     className="field"),
            html.Div([html.Button("modes CSV", id="export-modes", n_clicks=0),
                      html.Span(" trim, modes, CAP and Levels over the ice grid",
                                className="hint")], className="field"),
            html.Div([html.Button("trim CSV", id="export-trim", n_clicks=0),
                      html.Span(" trim values and binding limits over the ice grid",
                                className="hint")], className="field"),
            html.Div("Figures: the camera button of each figure's toolbar saves a PNG.",
                     className="hint"),
            html.Div(id="export-message"),
            dcc.Download(id="download")]),
        html.Div(id="panel-fly", className="panel wide", children=[
            html.H3("Fly (pilot input)"),
            html.Div(className="row", children=[
                _field("pilot input", dcc.Dropdown(id="fly-input", value="elevator_doublet",
                                                   options=fly_opts, clearable=False,
                                                   style={"width": "290px"})),
                _field("amplitude [deg]", dcc.Input(id="fly-amp", type="number", value=2.0,
                                                    step="any")),
                _field("start [s]", dcc.Input(id="fly-start", type="number", value=1.0,
                                              step="any")),
                _field("input length [s]", dcc.Input(id="fly-idur", type="number", value=2.0,
                                                     step="any")),
                _field("run length [s]", dcc.Input(id="fly-duration", type="number",
                                                   value=60.0, step="any")),
                dcc.Checklist(id="fly-options", value=[], options=[
                    {"label": "ice counter runs live", "value": "live"},
                    {"label": "compile (JIT, C compiler)", "value": "jit",
                     "disabled": shutil.which("cc") is None}]),
                html.Button("fly", id="fly-run", n_clicks=0,
                            style={"fontSize": "15px", "padding": "4px 18px"}),
            ]),
            html.Div(id="fly-message"),
            dcc.Loading(_graph("fly-graph", 560, "casice_fly", "press fly to run the pilot "
                                                                "input from the trim at this "
                                                                "ice time"), type="dot")]),
    ])


# --------------------------------------------------------------------------- tables
def _fmt(v: Any, spec: str = ".4g") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return format(v, spec)


def _cell(v: Any, spec: str = ".4g") -> html.Td:
    return html.Td(_fmt(v, spec), **{"data-value": "" if v is None else repr(float(v))})


def modes_rows(point: Any) -> list[dict[str, Any]]:
    """The modes table at one trajectory point: one dict per mode (None where undefined)."""
    if point.modal is None:
        return []
    mp = point.modal
    rows = []
    for name, m in mp.modes.items():
        rows.append({"mode": name, "wn_rad_s": m.wn_rad_s, "zeta": m.zeta,
                     "period_s": m.period_s, "tau_s": m.tau_s, "t_double_s": m.t_double_s,
                     "cap": mp.cap if name == "short_period" else None,
                     "level": mp.grading.levels.get(name), "identified": m.identified,
                     "note": m.note})
    return rows


def trim_rows(traj: Trajectory) -> list[dict[str, Any]]:
    """Trim values over the ice grid (the trim CSV)."""
    out = []
    for p in traj.points:
        binding = p.error.binding if p.error is not None else None
        if p.trim is None:
            out.append({"t_ice_min": p.t_ice_min, "feasible": False, "trim_kind": "infeasible",
                        "binding": binding, "throttle_required": p.throttle_required})
            continue
        d = p.trim.to_dict()
        out.append({"t_ice_min": p.t_ice_min, "feasible": p.feasible,
                    "trim_kind": getattr(p.trim, "kind", p.trim.maneuver), "binding": binding,
                    "alpha_deg": d["alpha_deg"], "theta_deg": d["theta_deg"],
                    "phi_deg": d["phi_deg"], "beta_deg": d["beta_deg"],
                    "elevator_deg": d["elevator_deg"], "aileron_deg": d["aileron_deg"],
                    "rudder_deg": d["rudder_deg"], "throttle_L": d["throttle"][0],
                    "throttle_R": d["throttle"][1], "gamma_deg": d["gamma_deg"],
                    "load_factor": d["load_factor"], "throttle_required": p.throttle_required})
    return out


def _csv(rows: list[dict[str, Any]]) -> str:
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else (f"{r[k]:.8g}" if isinstance(r[k], float)
                                                     else r[k])) for k in keys})
    return buf.getvalue()


def _modes_csv(traj: Trajectory) -> str:
    rows = []
    for p in traj.points:
        base: dict[str, Any] = {"t_ice_min": p.t_ice_min, "feasible": p.feasible,
                                "binding": p.error.binding if p.error is not None else None}
        if p.modal is not None:
            base["cap"] = p.modal.cap
            base["n_alpha_g_per_rad"] = p.modal.n_alpha_g_per_rad
            for r in modes_rows(p):
                for k in ("wn_rad_s", "zeta", "period_s", "tau_s", "t_double_s", "level"):
                    base[f"{r['mode']}.{k}"] = r[k]
        rows.append(base)
    return _csv(rows)


def _level_badge(level: int | None) -> html.Span:
    if level is None:
        return html.Span("–", title="not graded")
    return html.Span(str(level), className="level-badge",
                     style={"background": LEVEL_COLORS[min(level, 4)],
                            "color": "#1a1a1a" if level == 2 else "#fff"})


def _modes_table(point: Any) -> tuple[Any, str]:
    rows = modes_rows(point)
    if not rows:
        return html.Div("No trim at this ice time: no modes.", className="error"), ""
    head = html.Tr([html.Th("mode"), html.Th("ω_n [rad/s]"), html.Th("ζ [-]"),
                    html.Th("period [s]"), html.Th("τ [s]"), html.Th("T₂ [s]"),
                    html.Th(["CAP", html.Br(), "[(rad/s)²/(g/rad)]"]), html.Th("Level")])
    body = []
    notes = []
    for r in rows:
        lv = r["level"]
        style = {"background": LEVEL_FILLS[min(lv, 4)]} if lv is not None else {}
        body.append(html.Tr(id=f"mode-row-{r['mode']}", style=style, children=[
            html.Td(MODE_LABELS.get(r["mode"], r["mode"]), className="name"),
            _cell(r["wn_rad_s"]), _cell(r["zeta"]), _cell(r["period_s"]), _cell(r["tau_s"]),
            _cell(r["t_double_s"]), _cell(r["cap"]),
            html.Td(_level_badge(lv), **{"data-value": "" if lv is None else str(lv)})]))
        if r["note"]:
            notes.append(f"{MODE_LABELS.get(r['mode'], r['mode'])}: {r['note']}")
    g = point.modal.grading
    notes.append(f"Worst Level {g.worst_level} (Class {g.aircraft_class}, Category "
                 f"{g.category}); τ is the signed time constant of a real root (negative: "
                 "divergent), T₂ the time to double.")
    return html.Table([html.Thead(head), html.Tbody(body)], className="values",
                      id="modes-values"), " ".join(notes)


def _trim_table(point: Any) -> Any:
    t = point.trim
    if t is None:
        return html.Div()
    vals = [("angle of attack α", t.alpha_deg, "deg"), ("pitch θ", t.theta_deg, "deg"),
            ("bank φ", t.phi_deg, "deg"), ("sideslip β", t.beta_deg, "deg"),
            ("elevator δe", t.elevator_deg, "deg"), ("aileron δa", t.aileron_deg, "deg"),
            ("rudder δr", t.rudder_deg, "deg"), ("throttle left", t.throttle[0], "-"),
            ("throttle right", t.throttle[1], "-"), ("load factor n", t.load_factor, "g")]
    cells = []
    for i in range(0, len(vals), 2):
        tr = []
        for name, v, unit in vals[i:i + 2]:
            tr += [html.Td(f"{name} [{unit}]", className="name"), _cell(v, ".4f")]
        cells.append(html.Tr(tr))
    return html.Table(html.Tbody(cells), className="values", id="trim-values")


def _trim_message(traj: Trajectory, point: Any) -> Any:
    cfg = traj.config
    lost = ""
    if traj.t_lost_min is not None:
        what = "level flight" if cfg.maneuver == "level" else "the trim"
        lost = (f" {what.capitalize()} lost at {traj.t_lost_min:.2f} min "
                f"({traj.binding} limit).")
    if point.feasible:
        return html.Div([html.Span(f"t_ice = {point.t_ice_min:.1f} min: trimmed, "
                                   f"{cfg.describe_condition()}.", className="ok"),
                         html.Span(lost)], id="trim-status",
                        **{"data-feasible": "true", "data-trim-kind": cfg.maneuver})
    err = point.error
    kids = [html.Span(f"No trim at t_ice = {point.t_ice_min:.1f} min — binding limit: "
                      f"{err.binding or 'solver'}. ", className="error"),
            html.Span(f"{err}."), html.Span(lost)]
    kind = "infeasible"
    if point.is_fallback:
        kind = getattr(point.trim, "kind", "fallback")
        kids.append(html.Div(f"Fallback ({cfg.fallback}): steady flight-path angle "
                             f"γ = {point.trim.gamma_deg:+.2f} deg at full throttle; the values "
                             "and modes below are those of the fallback trim.", className="ok"))
    elif point.fallback_error is not None:
        kids.append(html.Div(f"The fallback ({cfg.fallback}) fails too: {point.fallback_error}.",
                             className="error"))
    return html.Div(kids, id="trim-status", **{"data-feasible": "false",
                                               "data-binding": err.binding or "",
                                               "data-trim-kind": kind})


# --------------------------------------------------------------------------- app
def create_app(registry: AircraftRegistry | None = None, engine: Engine | None = None
               ) -> Dash:
    """Build the Dash app.

    Parameters
    ----------
    registry
        The aircraft offered (default: the shipped ones).
    engine
        The computing side and its caches (default: a new one over ``registry``).

    Returns
    -------
    dash.Dash
        ``app.server`` is the Flask (WSGI) application.
    """
    registry = registry or AircraftRegistry()
    engine = engine or Engine(registry)
    app = Dash(__name__, title="casice explore", update_title=None,
               serve_locally=True, assets_ignore=".*")
    app.index_string = _INDEX
    app.layout = html.Div([
        dcc.Store(id="config", storage_type="memory", data=ExploreConfig().to_dict()),
        dcc.Store(id="fly-scenario", storage_type="memory"),
        html.Div(id="header", children=[
            html.H1(["casice explore — glaze-ice degradation of a twin-engine business jet ",
                     html.A("glossary", id="glossary-link", href="/glossary", target="_blank",
                            style={"fontSize": "13px", "fontWeight": "normal"},
                            title="Level 1/2/3, CAP, n/alpha, Category B, fallback, ice time, "
                                  "the channels")]),
            html.Div(id="slider-row", children=[
                html.Span("ice time t_ice [min]"),
                html.Div(dcc.Slider(id="ice-slider", min=0, max=10, step=0.1, value=0.0,
                                    marks={i: str(i) for i in range(11)},
                                    updatemode="mouseup", allow_direct_input=False),
                         className="slider"),
                # typed ice time: applied on Enter or when the box loses focus (debounce)
                dcc.Input(id="ice-box", type="number", min=0, max=10, step=0.1, value=0.0,
                          debounce=True, style={"width": "70px"},
                          placeholder="t_ice [min]"),
                html.Span("min (Enter applies)", className="hint"),
                html.Button("▶ play", id="play", n_clicks=0),
                dcc.Interval(id="play-timer", interval=350, disabled=True),
            ]),
            html.Div(id="status"),
        ]),
        html.Div(id="main", children=[_setup(registry), _panels()]),
    ])
    keys = registry.keys

    @app.server.route("/glossary")
    def glossary_page() -> str:  # the terms of the panels (docs/glossary.md)
        from ..util.glossary import glossary_html

        return ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>casice "
                "glossary</title><style>body{font-family:system-ui,Arial,sans-serif;"
                "max-width:820px;margin:2em auto;line-height:1.45;color:#1a1a1a}"
                "dt{font-weight:bold;margin-top:.9em}dd{margin-left:1.2em}</style></head>"
                "<body><h1>casice glossary</h1>" + glossary_html() + "</body></html>")

    def config_of(data: Any) -> ExploreConfig:
        check_inputs(configuration=("store", data))
        return parse_config(data, keys)

    def ice_of(value: Any) -> float:
        check_inputs(ice_time=("number", value))
        try:
            t = float(value)
        except (TypeError, ValueError, OverflowError):
            raise ConfigError(f"ice time must be a number [min], got {value!r}") from None
        if not math.isfinite(t) or not 0.0 <= t <= 10.0:
            raise ConfigError(f"ice time must be within 0-10 min, got {value!r}")
        return t

    # ---- setup -> per-tab configuration ------------------------------------------------------
    @app.callback(Output("altitude", "value"), Output("speed", "value"),
                  Input("ic01", "n_clicks"), prevent_initial_call=True)
    def reset_ic(_n: Any) -> tuple[Any, Any]:
        try:
            clicks("IC01 n_clicks", _n)
        except ConfigError:
            return no_update, no_update
        return IC01["altitude_m"], IC01["speed_m_s"]

    @app.callback(Output("config", "data"), Output("setup-error", "children"),
                  Output("control-icing", "options"),
                  Input("aircraft", "value"), Input("altitude", "value"), Input("speed", "value"),
                  Input("maneuver", "value"), Input("gamma", "value"), Input("bank", "value"),
                  Input("failed-engine", "value"), Input("icing-model", "value"),
                  Input("channels", "value"), Input("control-icing", "value"),
                  Input("hq-class", "value"), Input("hq-category", "value"),
                  Input("fallback", "value"), prevent_initial_call=True)
    def update_config(ac, h, V, man, gamma, bank, eng, im, chans, ctl, cls, cat, fb):
        nominal = not chans
        ctl_opts = [{"label": "icing on control surfaces" + (" (nominal: off)" if nominal
                                                              else ""),
                     "value": "on", "disabled": nominal}]
        try:
            check_inputs(aircraft=("choice", ac), altitude=("number", h), speed=("number", V),
                         manoeuvre=("choice", man), flight_path_angle=("number", gamma),
                         bank_angle=("number", bank), failed_engine=("choice", eng),
                         icing_model=("choice", im), icing_channels=("choices", chans),
                         control_icing=("choices", ctl), hq_class=("choice", cls),
                         hq_category=("choice", cat), fallback=("choice", fb))
            data = {"aircraft": ac, "altitude_m": h, "speed_m_s": V, "maneuver": man,
                    "gamma_deg": gamma, "bank_deg": bank, "failed_engine": eng,
                    "icing_model": im, "channels": chans,
                    "control_icing": isinstance(ctl, list) and "on" in ctl,
                    "aircraft_class": cls, "category": cat, "fallback": fb}
            cfg = config_of(data)
        except ConfigError as exc:
            return no_update, f"Not applied: {exc}", ctl_opts
        except Exception as exc:  # shown in the page, logged with its traceback
            log.exception("update_config")
            return no_update, f"Not applied: internal error: {type(exc).__name__}", ctl_opts
        return cfg.to_dict(), "", ctl_opts

    # ---- play ------------------------------------------------------------------------------
    app.clientside_callback(_PLAY_JS, Output("ice-slider", "value"),
                            Output("ice-box", "value"),
                            Output("play-timer", "disabled"), Output("play", "children"),
                            Input("play", "n_clicks"), Input("play-timer", "n_intervals"),
                            Input("ice-box", "value"), Input("ice-slider", "value"),
                            State("play-timer", "disabled"), prevent_initial_call=True)

    # ---- the slider and the configuration -> every panel -----------------------------------
    @app.callback(Output("status", "children"), Output("trim-message", "children"),
                  Output("trim-table", "children"), Output("throttle-graph", "figure"),
                  Output("poles-graph", "figure"), Output("modes-table", "children"),
                  Output("modes-note", "children"), Output("cap-graph", "figure"),
                  Output("aero-graph", "figure"),
                  Input("config", "data"), Input("ice-slider", "value"),
                  Input("poles-focus", "value"))
    def update_panels(data, t_value, focus):
        try:
            check_inputs(mode=("choice", focus))
            cfg = config_of(data)
            t = ice_of(t_value)
            if focus not in ("short_period", "phugoid", "dutch_roll", "roll", "spiral"):
                raise ConfigError(f"unknown mode {focus!r} for the Level regions")
            traj = engine.trajectory(cfg)
            t = float(traj.t_grid_min[traj.index(t)])
            pt = traj.at(t)
            msg = _trim_message(traj, pt)
            table, note = _modes_table(pt)
            clean = engine.aero_curves(cfg, 0.0)
            iced = engine.aero_curves(cfg, t)
            e = engine.model_entry(cfg)
            status = html.Span(f"{e.model.describe()}. {cfg.describe_condition().capitalize()}; "
                               f"MIL-F-8785C Class {cfg.aircraft_class}, Category "
                               f"{cfg.category}.", id="status-text")
            return (status, msg, _trim_table(pt), throttle_figure(traj, t),
                    poles_figure(traj, t, focus), table, note, cap_figure(traj, t),
                    aero_figure(clean, iced, t))
        except ConfigError as exc:
            return (html.Span(str(exc), className="error"),) + (no_update,) * 8
        except Exception as exc:  # shown in the page, logged with its traceback
            log.exception("update_panels")
            return (html.Span(f"internal error: {type(exc).__name__}: {exc}",
                              className="error"),) + (no_update,) * 8

    @app.callback(Output("envelope-graph", "figure"), Input("config", "data"),
                  Input("ice-slider", "value"))
    def update_envelope(data, t_value):
        try:
            cfg = config_of(data)
            t = ice_of(t_value)
            return envelope_figure(engine.envelope(cfg), cfg, t)
        except ConfigError as exc:
            return message_figure(str(exc))
        except Exception as exc:
            log.exception("update_envelope")
            return message_figure(f"internal error: {type(exc).__name__}: {exc}")

    # ---- fly ------------------------------------------------------------------------------
    def fly_fields(pi, amp, start, idur, dur, opts) -> dict[str, Any]:
        return {"pilot_input": pi, "amplitude_deg": amp, "start_s": start,
                "input_duration_s": idur, "duration_s": dur,
                "live_ice": isinstance(opts, list) and "live" in opts}

    def fly_scenario(cfg: ExploreConfig, t: float, fields: dict[str, Any]):
        req = parse_fly_request(fields)
        if req.pilot_input.startswith("scenario:"):
            name = req.pilot_input.split(":", 1)[1]
            sc = load_scenario(name)
            with open(sc.source, encoding="utf-8") as f:
                text = f.read()
            return sc, text, (f"shipped scenario {name} as shipped: its own aircraft, icing "
                              "and initial condition; the clean run starts it at t_ice = 0 "
                              "with the counter held")
        if cfg.preset is None:  # flown with the app's model of exactly these channels
            d = scenario_dict(cfg, t, req, registry.source(cfg.aircraft), for_export=False)
            return parse_scenario(d, name="casice_explore"), None, None
        d = scenario_dict(cfg, t, req, registry.source(cfg.aircraft))
        sc = parse_scenario(d, name="casice_explore")
        return sc, scenario_toml(d), None

    @app.callback(Output("fly-graph", "figure"), Output("fly-message", "children"),
                  Output("fly-scenario", "data"),
                  Input("fly-run", "n_clicks"),
                  State("config", "data"), State("ice-slider", "value"),
                  State("fly-input", "value"), State("fly-amp", "value"),
                  State("fly-start", "value"), State("fly-idur", "value"),
                  State("fly-duration", "value"), State("fly-options", "value"),
                  prevent_initial_call=True)
    def fly(n_clicks, data, t_value, pi, amp, start, idur, dur, opts):
        try:
            n_clicks = clicks("fly run n_clicks", n_clicks)
            check_inputs(pilot_input=("choice", pi), amplitude=("number", amp),
                         start=("number", start), input_length=("number", idur),
                         run_length=("number", dur), fly_options=("choices", opts))
            cfg = config_of(data)
            t = round(ice_of(t_value), 6)
            fields = fly_fields(pi, amp, start, idur, dur, opts)
            fb_note = None
            if cfg.fallback != "none" and cfg.maneuver == "level":
                # the panels show the fallback's trim where level flight is lost: fly from it
                traj = engine.trajectory(cfg)
                pt = traj.points[traj.index(t)]
                if pt.is_fallback and abs(pt.t_ice_min - t) < 1e-6:
                    g = round(float(pt.trim.gamma_deg) - FALLBACK_FLY_MARGIN_DEG, 3)
                    cfg = replace(cfg, gamma_deg=g)
                    fb_note = (f"No level trim at {t:g} min: flown from the fallback, a steady "
                               f"descent at γ = {g:+.2f} deg ({FALLBACK_FLY_MARGIN_DEG:g} deg "
                               "steeper than the shallowest full-throttle descent, so that the "
                               "initial trim keeps some throttle margin).")
            sc, text, note = fly_scenario(cfg, t, fields)
            if note is not None:
                from ..simulation.simulate import model_for_scenario

                model = model_for_scenario(sc)
                lock = None
            else:
                e = engine.model_entry(cfg)
                model, lock = e.model, e.lock
            jit = isinstance(opts, list) and "jit" in opts and shutil.which("cc") is not None
            if lock is not None:
                with lock:
                    iced, clean, ierr, cerr = run_fly(model, sc, jit=jit)
            else:
                iced, clean, ierr, cerr = run_fly(model, sc, jit=jit)
            t_run = sc.initial.t_ice_min
            msgs = []
            for lab, res, err in (("at the ice time", iced, ierr), ("clean", clean, cerr)):
                if err:
                    msgs.append(html.Div(f"Run {lab}: {err}", className="error"))
                elif res.stop_reason != "completed":
                    msgs.append(html.Div(f"Run {lab} stopped: {res.stop_reason}.",
                                         className="error"))
                else:
                    s = res.summary
                    msgs.append(html.Div(
                        f"Run {lab}: completed {s['duration_s']:.0f} s; minimum speed "
                        f"{s['V_min_m_s']:.1f} m/s, altitude lost {s['altitude_lost_m']:.1f} m, "
                        f"peak α {s['alpha_max_deg']:.2f} deg (stall angle then "
                        f"{s['alpha_stall_at_alpha_max_deg']:.2f} deg)."))
            if note:
                msgs.append(html.Div(note, className="hint"))
            if fb_note:
                msgs.append(html.Div(fb_note, className="hint", id="fly-fallback"))
            if text is None:
                msgs.append(html.Div(f"Icing channels {cfg.icing_label}: flown with the app's "
                                     "model of exactly these channels; a scenario file names "
                                     "an icing preset and none has them, so this run cannot "
                                     "be exported as TOML.", className="hint"))
            title = f"{sc.title}"
            if iced is None and clean is None:
                fig = message_figure("no run: the initial trim failed (see above)", t_run)
            else:
                fig = fly_figure(iced, clean, t_run, title, n_clicks)
            return fig, html.Div(msgs, id="fly-status"), {"toml": text, "name": sc.name}
        except (ConfigError, FlyError) as exc:
            return no_update, html.Div(f"Not run: {exc}", className="error"), no_update
        except Exception as exc:
            log.exception("fly")
            return (no_update, html.Div(f"internal error: {type(exc).__name__}: {exc}",
                                        className="error"), no_update)

    # ---- export ---------------------------------------------------------------------------
    @app.callback(Output("download", "data"), Output("export-message", "children"),
                  Input("export-toml", "n_clicks"), Input("export-modes", "n_clicks"),
                  Input("export-trim", "n_clicks"),
                  State("config", "data"), State("ice-slider", "value"),
                  State("fly-scenario", "data"),
                  State("fly-input", "value"), State("fly-amp", "value"),
                  State("fly-start", "value"), State("fly-idur", "value"),
                  State("fly-duration", "value"), State("fly-options", "value"),
                  prevent_initial_call=True)
    def export(_a, _b, _c, data, t_value, last, pi, amp, start, idur, dur, opts):
        try:
            for name, v in (("export scenario", _a), ("export modes", _b),
                            ("export trim", _c)):
                clicks(f"{name} n_clicks", v)
            check_inputs(last_scenario=("store", last), pilot_input=("choice", pi),
                         amplitude=("number", amp), start=("number", start),
                         input_length=("number", idur), run_length=("number", dur),
                         fly_options=("choices", opts))
            cfg = config_of(data)
            t = round(ice_of(t_value), 6)
            which = ctx.triggered_id
            if which == "export-toml":
                if isinstance(last, dict) and isinstance(last.get("toml"), str):
                    text = last["toml"]
                    parse_scenario(_toml_loads(text), name="check")  # still a valid scenario
                else:
                    _, text, _ = fly_scenario(cfg, t, fly_fields(pi, amp, start, idur, dur,
                                                                 opts))
                if text is None:
                    raise FlyError(f"icing channels {cfg.icing_label}: a scenario names an "
                                   "icing preset and no preset has exactly these channels")
                return (dcc.send_string(text, "casice_explore_scenario.toml"),
                        html.Span("scenario TOML written", className="ok"))
            traj = engine.trajectory(cfg)
            if which == "export-modes":
                return (dcc.send_string(_modes_csv(traj), "casice_explore_modes.csv"),
                        html.Span("modes CSV written", className="ok"))
            if which == "export-trim":
                return (dcc.send_string(_csv(trim_rows(traj)), "casice_explore_trim.csv"),
                        html.Span("trim CSV written", className="ok"))
            return no_update, no_update
        except (ConfigError, FlyError, ValueError) as exc:
            return no_update, html.Span(f"Not exported: {exc}", className="error")
        except Exception as exc:
            log.exception("export")
            return no_update, html.Span(f"internal error: {type(exc).__name__}: {exc}",
                                        className="error")

    return app


def _toml_loads(text: str) -> dict[str, Any]:
    import sys

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    return tomllib.loads(text)
