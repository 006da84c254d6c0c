"""Stage 12: during the encounter — live margins, iced-stall protection, the optimal escape
(casice.analysis.encounter, docs/protection.md)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .. import prose
from ..context import ReportContext, StageSkipped
from ..document import Section

__all__ = ["WEATHER", "WEATHER_STARTS", "EncounterResult", "compute", "summary",
           "weather_strategies", "write"]

#: Escape objectives solved: the first is compared with the naive strategies, the others get
#: one line each. "descend" (least altitude lost leaving downwards; degenerate in the thesis's
#: 200-5000 m band, docs/protection.md) is a 300-node solve of about 20 s of its own and is
#: left to ``casice escape --objective descend``.
OBJECTIVES_QUICK: tuple[str, ...] = ("min-ice", "climb")
OBJECTIVES_FULL: tuple[str, ...] = ("min-ice", "climb")


_CAPTIONS = {
    "margins": "Live envelope margins along the level flight under icing (evaluated in the "
               "model's graph every 0.5 s): the level-flight speed range and the 1-g stall "
               "speed, alpha against the iced stall angle, the largest level-turn bank, the "
               "predicted time to the loss of level flight, and the modes' online Level "
               "margins.",
    "protection_level": "Level flight under icing without protection, with the iced-stall "
                        "alpha limiter and with a clean-stall one: alpha against the iced "
                        "stall angle, altitude and speed.",
    "protection_turn": "The 30 deg turn under icing, likewise.",
    "escape": "The optimal escape from the icing band against the naive strategies: altitude, "
              "speed, alpha against the iced stall angle and the ice time.",
}

_PROT_COLS = ("label", "alpha_limiter", "margin_deg", "stop", "duration_s",
              "excess_over_stall_deg", "altitude_lost_m", "V_min_m_s", "t_ice_end_min",
              "limiter_first_active_s")
_PROT_HDR = ("run", "limiter", "margin [deg]", "outcome", "simulated [s]",
             "max alpha - iced stall angle [deg]", "altitude lost [m]", "lowest speed [m/s]",
             "ice at the end [min]", "limiter first acts [s]")
_ESC_COLS = ("strategy", "exit_t_s", "t_ice_exit_min", "t_ice_final_min", "altitude_lost_m",
             "stall_margin_min_deg", "V_min_m_s", "n_z_min_g", "n_z_max_g")
_ESC_HDR = ("strategy", "leaves the band [s]", "ice at exit [min]", "final ice [min]",
            "altitude lost [m]", "min stall margin [deg]", "lowest speed [m/s]",
            "min n_z [g]", "max n_z [g]")


#: The weather in which each escape can win (issue 24): a freezing level at 2000 m under a
#: cloud to 5000 m.
WEATHER = "freezing_level_2000m"
#: Its starts (scenario, ice time [min]): the level flight at 4450 m, from which the iced
#: aircraft cannot climb out, and the climb scenario near the cloud top (4800 m), from which it
#: can. The weather-aware descent (one IPOPT solve, about 25 s with its re-simulation) is
#: solved from the first only.
WEATHER_STARTS: tuple[tuple[str, float], ...] = (("level_flight_icing", 2.5),
                                                 ("exit_icing_climb", 1.0))
_WX_COLS = ("start", "strategy", "exit_t_s", "t_ice_final_min", "ice_rate_end_min_per_min",
            "altitude_lost_m", "h_final_m", "throttle_mean", "stall_margin_min_deg")
_WX_HDR = ("start", "strategy", "leaves the icing layer [s]", "final ice [min]",
           "ice rate at the end [min/min]", "altitude lost [m]", "final altitude [m]",
           "mean throttle", "min stall margin [deg]")


@dataclass(frozen=True)
class EncounterResult:
    """The stage's :class:`casice.analysis.encounter.EncounterSection`, and the escape strategies in
    :data:`WEATHER` (``weather``: the numbers of :func:`weather_strategies`; ``weather_runs``:
    start label -> the runs, for the figures; None when not run)."""

    section: Any
    weather: dict[str, Any] | None = None
    weather_runs: dict[str, Any] | None = None


def _kind(name: str) -> str:
    return ("descent" if name.startswith("optimal") else "anti-ice" if "anti-ice" in name
            else "climb")


def _run_numbers(r: Any) -> dict[str, Any]:
    """One strategy's row: the escape's numbers, the mean throttle (the thrust it pays) and the
    ice rate over its last second [min of ice per min] (negative: melting or sublimating)."""
    row = r.row()
    dt = float(r.t_s[-1] - r.t_s[-2])
    rate = float(r.t_ice_min[-1] - r.t_ice_min[-2]) / dt * 60.0
    return {"strategy": r.name, "kind": _kind(r.name), **{k: row[k] for k in (
        "exit_t_s", "t_ice_exit_min", "t_ice_final_min", "altitude_lost_m", "h_final_m",
        "stall_margin_min_deg")}, "throttle_mean": float(np.mean(r.thr)),
        "ice_rate_end_min_per_min": rate, "t_end_s": float(r.t_s[-1]),
        "t_ice0_min": float(r.t_ice_min[0])}


def weather_strategies(model: Any, log: Any = lambda msg: None
                       ) -> tuple[dict[str, Any], dict[str, Any]]:
    """The escape strategies in :data:`WEATHER` from each of :data:`WEATHER_STARTS`: the
    weather-aware descent below the freezing level (IPOPT, ``descend``; first start only), the
    anti-ice strategy (level, paying the bleed) and the full-throttle attempt to climb at the
    start speed (out of the cloud top where it can).

    Returns
    -------
    (numbers, runs)
        JSON-ready numbers (the sentences' data) and start label -> (runs, layer).
    """
    import time

    from ...model.symbolic_model import Model
    from ...model.weather import load_weather
    from ...simulation.escape import (
        EscapeError,
        EscapeRequest,
        anti_ice_strategy,
        escape_start,
        icing_layer,
        naive_strategies,
        solve_escape,
    )

    wx = load_weather(WEATHER)
    m = Model(model.aircraft, model.icing, model.icing_preset, model.control_icing,
              model.icing_model, wx, model.anti_ice, model.unbled_aircraft)
    starts, runs_by = [], {}
    timed: dict[str, Any] | None = None
    notes = []
    for i, (scen, t0) in enumerate(WEATHER_STARTS):
        st = escape_start(m, t0, scen)
        layer = icing_layer(m, st)
        label = f"{float(st['xs'][11]):.0f} m, {t0:g} min of ice"
        runs = [naive_strategies(m, st, 300.0)[0]]  # the climb (the idle descent, to the
        # floor, is the thesis band's naive reference above)
        if not m.anti_ice:
            runs.append(anti_ice_strategy(m, st, 300.0))
        if i == 0:
            w0 = time.perf_counter()
            try:
                res = solve_escape(m, EscapeRequest(objective="descend"), st, naive=False)
                runs.insert(0, res.optimal)
                timed = {"what": f"the descend solve from {label}", "wall_s":
                         time.perf_counter() - w0, "solve_s": float(res.solve_s),
                         "build_s": float(res.build_s), "iterations": int(res.iterations),
                         "n_solves": len(res.solves)}
                log(f"   escape in {WEATHER} (descend): {timed['wall_s']:.1f} s")
            except EscapeError as exc:
                notes.append(f"No weather-aware descent from {label}: {str(exc).rstrip('.')}.")
        runs_by[label] = (runs, layer)
        starts.append({"label": label, "scenario": scen, "h0_m": float(st["xs"][11]),
                       "V0_m_s": float(st["xs"][0]), "t_ice0_min": t0,
                       "layer_m": [float(layer[0]), float(layer[1])],
                       "runs": [_run_numbers(r) for r in runs]})
    return ({"weather": WEATHER, "freezing_level_m": wx.freezing_level_m(),
             "bleed": float(model.unbled_aircraft.anti_ice_bleed), "starts": starts,
             "timed": timed, "notes": notes}, runs_by)


def compute(ctx: ReportContext) -> EncounterResult:
    """Fly the level flight and the turn with and without protection, solve the escape."""
    from ...analysis.encounter import encounter_section
    from ...trimming.api import TrimError

    if ctx.model.alpha_stall_rad(0.0) is None:
        raise StageSkipped(f"aircraft {ctx.model.aircraft.name!r} has no stall tables: the iced "
                           "stall angle that the margins, the limiter and the escape use is not "
                           "defined")
    objectives = OBJECTIVES_QUICK if ctx.quick else OBJECTIVES_FULL
    try:
        sec = encounter_section(ctx.figures_dir / "encounter", model=ctx.model,
                                escape_objectives=objectives, log=ctx.log)
    except TrimError as exc:
        raise StageSkipped(f"the encounter scenarios cannot start with this aircraft: {exc}"
                           ) from None
    try:
        wx, runs = weather_strategies(ctx.model, ctx.log)
    except (TrimError, ValueError) as exc:  # EscapeError is a ValueError
        wx, runs = {"error": str(exc)}, None
    return EncounterResult(sec, wx, runs)


def _protection_rows(cases: Any) -> list[dict[str, Any]]:
    rows = []
    for c in cases:
        r = asdict(c)
        r["stop"] = ("completed" if c.completed else
                     "stalled" if c.stalled else c.stop_reason.split(":")[0])
        rows.append(r)
    return rows


def write(ctx: ReportContext, r: EncounterResult, sec: Section) -> None:
    """The findings, the margins, the protection runs and the escape comparison."""
    from ...io.tables import markdown_table

    s = r.section
    said = [prose.encounter(s.numbers, i) for i in range(len(s.sentences))]
    sec.p("What a pilot or an autopilot can see and do during the encounter: envelope margins "
          "computed live from the state in the model's own graph "
          "(`casice.trimming.margins.margins(model)`, also in the generated C), an "
          "angle-of-attack limiter that uses the iced stall angle, and an "
          "optimal-control escape from the icing band (`casice escape`, which also has the "
          "`descend` objective). Method and measured accuracy: docs/protection.md.")
    n_m = 2  # the margin sentences, then one per protection run, then the escape's
    n_p = len(s.level) + len(s.turn)
    sec.h3("Live margins along the level flight")
    sec.p(*said[:n_m])
    if "margins" in s.figures:
        sec.fig(f"figures/encounter/{s.figures['margins'].name}", _CAPTIONS["margins"],
                s.figures["margins"].read_bytes())
    sec.h3("Iced-stall protection")
    sec.p(*said[n_m:n_m + n_p])
    rows = _protection_rows((*s.level, *s.turn))
    for row, c in zip(rows, (*s.level, *s.turn), strict=True):
        row["label"] = f"{'turn' if c in s.turn else 'level'}: {c.label}"
    ctx.write_csv("encounter_protection.csv", rows)
    sec.table(markdown_table(rows, _PROT_COLS, _PROT_HDR))
    for key in ("protection_level", "protection_turn"):
        if key in s.figures:
            sec.fig(f"figures/encounter/{s.figures[key].name}", _CAPTIONS[key],
                    s.figures[key].read_bytes())
    if s.escape is not None:
        sec.h3("The optimal escape")
        sec.p(*said[n_m + n_p:])
        ctx.write_csv("encounter_escape.csv", list(s.escape_rows))
        sec.table(markdown_table(list(s.escape_rows), _ESC_COLS, _ESC_HDR))
        if "escape" in s.figures:
            sec.fig(f"figures/encounter/{s.figures['escape'].name}", _CAPTIONS["escape"],
                    s.figures["escape"].read_bytes())
    if r.weather is not None:
        _write_weather(ctx, r, sec)


def _write_weather(ctx: ReportContext, r: EncounterResult, sec: Section) -> None:
    """The strategies in :data:`WEATHER`: sentences, table, one figure per start."""
    from ...io.tables import markdown_table
    from ...plots.protection import fig_escape

    w = r.weather
    sec.h3("Which escape wins in a weather: a freezing level at 2000 m")
    if "error" in w:
        sec.p(f"The strategies in {WEATHER} could not be flown: {w['error']}")
        return
    sec.p(f"In the shipped weather `{WEATHER}` (ISA - 2 K, 0 C at 2000 m, a cloud of 0.35 "
          "g/m^3 and 15 um from 300 to 5000 m; docs/weather.md) the escape knows where the ice "
          "grows and where it goes away (`casice escape --weather`): it can descend below the "
          "freezing level where the ice melts, climb out of the cloud top where the iced "
          "aircraft can, or stay level with anti-ice on and pay the bleed. Each is flown from "
          "two starts for 300 s: the level flight at 4450 m, and the climb scenario near the "
          "cloud top.", *(prose.escape_weather(w, i) for i in range(
              prose.escape_weather_count(w))))
    rows = [{"start": st["label"], **run} for st in w["starts"] for run in st["runs"]]
    ctx.write_csv("encounter_escape_weather.csv", rows)
    sec.table(markdown_table(rows, _WX_COLS, _WX_HDR))
    for k, (label, (runs, layer)) in enumerate((r.weather_runs or {}).items()):
        ctx.figure(sec, fig_escape(runs, layer, f"Escapes in {WEATHER} from {label}"),
                   f"encounter/escape_weather_{k + 1}",
                   f"The escape strategies in {WEATHER} from {label}: altitude with the icing "
                   "layer (dotted: the freezing level below, the cloud top above), speed, "
                   "alpha against the iced stall angle and the ice time.")


def summary(ctx: ReportContext, r: EncounterResult) -> dict[str, Any]:
    """The headline numbers: predicted loss, protection outcomes, the escape."""
    s = r.section
    out: dict[str, Any] = {
        "margins": asdict(s.margins),
        "protection": {c.scenario: {"stalled": c.stalled, "completed": c.completed,
                                    "altitude_lost_m": c.altitude_lost_m,
                                    "excess_over_stall_deg": c.excess_over_stall_deg}
                       for c in (*s.level, *s.turn)},
    }
    if s.escape is not None:
        o = s.escape.optimal
        out["escape"] = {"objective": s.escape.request.objective, "exit_t_s": o.exit_t_s,
                         "t_ice_exit_min": o.t_ice_exit_min,
                         "altitude_lost_m": o.altitude_lost_m,
                         "stall_margin_min_deg": o.stall_margin_min_deg,
                         "solve_s": s.escape.solve_s, "notes": list(s.escape_notes)}
    if r.weather is not None:
        out["weather_escape"] = r.weather
    return {"encounter": out}
