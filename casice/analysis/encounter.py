"""The report section "During the encounter": live margins, stall protection and the escape.

:func:`encounter_section` runs the level-flight scenario with its live envelope margins, the
level-flight and turn scenarios without protection, with the iced-stall alpha limiter and with
a clean-stall one, and the optimal escape against the naive strategies; it writes the figures
and returns typed results with sentences built from the numbers (every number and every
qualitative word in them comes from the runs: a stall is called a stall only if the run
stopped on it).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..io.fileio import json_ready

__all__ = [
    "EncounterSection",
    "MarginFindings",
    "ProtectionCase",
    "encounter_section",
    "margin_findings",
    "protection_case",
]

#: The scenarios of the section: (without, iced limiter, clean limiter) per manoeuvre.
LEVEL_SET: tuple[str, str, str] = ("level_flight_icing", "level_flight_icing_protected",
                                   "level_flight_icing_clean_limiter")
TURN_SET: tuple[str, str, str] = ("turn_icing", "turn_icing_protected", "turn_icing_clean_limiter")


@dataclass(frozen=True)
class MarginFindings:
    """The live margins along one run.

    Attributes
    ----------
    scenario : str
        Scenario name.
    predicted_loss_s : float or None
        Time to the loss of level flight at the flown speed predicted at t = 0 [s] (None: not
        approached).
    predicted_loss_t_ice_min : float or None
        The ice time of that loss [min].
    throttle_saturated_t_s : float or None
        When the throttle first reached its limit in the run [s].
    level_flight_lost_t_s : float or None
        First sample at which level flight at the flown speed was no longer possible [s].
    stop_t_s : float
        End of the run [s]; ``stop_reason`` why.
    stop_reason : str
    stalled : bool
        The run stopped on its stall limit.
    V_stall_1g_start_m_s, V_stall_1g_end_m_s : float
        1-g stall speed at the start and the end [m/s].
    V_range_start_m_s : tuple of float
        Level-flight speed range at the start [m/s].
    bank_max_start_deg : float
        Largest level-turn bank at the start [deg].
    t_ice_end_min : float
        Ice time at the end [min].
    """

    scenario: str
    predicted_loss_s: float | None
    predicted_loss_t_ice_min: float | None
    throttle_saturated_t_s: float | None
    level_flight_lost_t_s: float | None
    stop_t_s: float
    stop_reason: str
    stalled: bool
    V_stall_1g_start_m_s: float
    V_stall_1g_end_m_s: float
    V_range_start_m_s: tuple[float, float]
    bank_max_start_deg: float
    t_ice_end_min: float


@dataclass(frozen=True)
class ProtectionCase:
    """One run of a protection comparison.

    Attributes
    ----------
    scenario, label : str
        Scenario name and what it is ("no protection", "iced-stall limiter", ...).
    alpha_limiter : str
        "off", "iced" or "clean"; ``margin_deg`` the limiter's margin [deg].
    margin_deg : float
    completed : bool
        The run reached its duration; ``stop_reason`` otherwise why not.
    stop_reason : str
    stalled : bool
        Stopped on the stall limit.
    duration_s : float
        Simulated time [s].
    excess_over_limit_deg : float
        Largest alpha - (iced stall angle - margin) [deg] (negative: always below).
    excess_over_stall_deg : float
        Largest alpha - iced stall angle [deg] (positive: flown beyond the stall angle).
    altitude_lost_m : float
        Start minus lowest altitude [m].
    V_min_m_s : float
        Lowest speed [m/s].
    t_ice_end_min : float
        Ice time at the end [min].
    limiter_first_active_s : float or None
        First time the limiter commanded the elevator [s] (None: never, or no limiter).
    beyond_stall_t_s : float or None
        First time alpha exceeded the iced stall angle [s] (None: never). A run can fly beyond
        it without stopping: the stop comes only beyond the scenario's stall margin (1 deg).
    """

    scenario: str
    label: str
    alpha_limiter: str
    margin_deg: float
    completed: bool
    stop_reason: str
    stalled: bool
    duration_s: float
    excess_over_limit_deg: float
    excess_over_stall_deg: float
    altitude_lost_m: float
    V_min_m_s: float
    t_ice_end_min: float
    limiter_first_active_s: float | None
    beyond_stall_t_s: float | None = None


@dataclass(frozen=True)
class EncounterSection:
    """What :func:`encounter_section` found.

    Attributes
    ----------
    margins : MarginFindings
        Along the unprotected level flight under icing.
    level : tuple of ProtectionCase
        Level flight: no protection, iced-stall limiter, clean-stall limiter.
    turn : tuple of ProtectionCase
        The 30 deg turn, likewise.
    escape : Any
        The :class:`casice.simulation.escape.EscapeResult` (None if not run); ``escape_error`` the
        one-line error of an objective that cannot be met (e.g. a climb out).
    escape_rows : tuple of dict
        The escape comparison table (:func:`casice.simulation.escape.comparison_rows`).
    escape_notes : tuple of str
        One-line results of the other objectives (their failure messages included).
    figures : dict of str to pathlib.Path
        "margins", "protection_level", "protection_turn", "escape".
    sentences : tuple of str
        The findings, built from the numbers above (:func:`sentences_from`).
    numbers : dict
        What the sentences are made from, JSON-ready (``sentences_from(numbers)`` is
        ``sentences``).
    """

    margins: MarginFindings
    level: tuple[ProtectionCase, ...]
    turn: tuple[ProtectionCase, ...]
    escape: Any = None
    escape_rows: tuple[dict[str, Any], ...] = ()
    escape_notes: tuple[str, ...] = ()
    figures: dict[str, Path] = field(default_factory=dict)
    sentences: tuple[str, ...] = ()
    numbers: dict[str, Any] = field(default_factory=dict)


def margin_findings(res: Any) -> MarginFindings:
    """:class:`MarginFindings` of a simulation with margins
    (:func:`casice.simulation.simulate.simulate`)."""
    s, mg = res.summary, res.margins
    if not mg:
        raise ValueError(f"run {res.scenario.name!r} has no margins (simulate with "
                         "margins_every_s > 0)")
    return MarginFindings(
        res.scenario.name, s["time_to_level_loss_initial_s"], s["t_ice_level_loss_initial_min"],
        s["throttle_saturated_t_s"], s["level_flight_lost_t_s"], float(res.t[-1]),
        res.stop_reason, res.stop_reason.startswith("stall"),
        float(mg["V_stall_1g_m_s"][0]), float(mg["V_stall_1g_m_s"][-1]),
        (float(mg["V_min_level_m_s"][0]), float(mg["V_max_level_m_s"][0])),
        math.degrees(float(mg["bank_max_rad"][0])), float(res.xs[-1, 12]))


_LABELS = {"off": "no protection", "iced": "iced-stall limiter", "clean": "clean-stall limiter"}


def protection_case(res: Any, z_names: Sequence[str] = ()) -> ProtectionCase:
    """:class:`ProtectionCase` of a simulated scenario (with or without a limiter).

    ``z_names`` (:attr:`casice.simulation.simulate.ClosedLoop.z_names`) locates the limiter's
    integrator,
    which moves only while the limiter commands the elevator (for ``limiter_first_active_s``).
    """
    prot = res.scenario.protection
    m = prot.margin_deg
    a, a_st = res.xs[:, 1], res.outputs["alpha_stall"]
    first = None
    if prot.alpha_limiter != "off" and "int_e_alpha" in z_names:
        col = res.z[:, list(z_names).index("int_e_alpha")]
        on = np.flatnonzero(np.diff(col) != 0.0)
        first = float(res.t[on[0]]) if on.size else None
    return ProtectionCase(
        res.scenario.name, _LABELS[prot.alpha_limiter], prot.alpha_limiter, m, res.completed,
        res.stop_reason, res.stop_reason.startswith("stall"), float(res.t[-1]),
        math.degrees(float(np.max(a - a_st))) + m, math.degrees(float(np.max(a - a_st))),
        float(res.summary["altitude_lost_m"]), float(res.summary["V_min_m_s"]),
        float(res.xs[-1, 12]), first,
        float(res.t[np.argmax(a > a_st)]) if np.any(a > a_st) else None)


def _fmt_t(v: float | None, unit: str = "s") -> str:
    return "never" if v is None else f"{v:.0f} {unit}"


def _case_sentence(c: ProtectionCase, manoeuvre: str) -> str:
    if c.alpha_limiter == "off":
        if c.beyond_stall_t_s is not None and not c.stalled:
            return (f"In the {manoeuvre} without protection alpha passed the iced stall angle at "
                    f"{c.beyond_stall_t_s:.0f} s (by up to {c.excess_over_stall_deg:.2f} deg); "
                    f"the run {'completed' if c.completed else 'stopped: ' + c.stop_reason}.")
        if c.stalled:
            return (f"In the {manoeuvre} without protection the aircraft stalled at "
                    f"{c.duration_s:.0f} s ({c.t_ice_end_min:.2f} min of ice), alpha "
                    f"{c.excess_over_stall_deg:.2f} deg beyond the iced stall angle.")
        return (f"In the {manoeuvre} without protection the run "
                f"{'completed' if c.completed else 'stopped: ' + c.stop_reason} "
                f"({c.duration_s:.0f} s), alpha at most {c.excess_over_stall_deg:+.2f} deg from "
                "the iced stall angle.")
    ref = "iced" if c.alpha_limiter == "iced" else "clean"
    head = (f"With the {ref}-stall limiter ({c.margin_deg:g} deg margin) in the {manoeuvre}, "
            f"alpha stayed ")
    if c.excess_over_limit_deg < 0:
        head += (f"at least {-c.excess_over_limit_deg:.2f} deg below the iced stall angle minus "
                 f"the margin")
    else:
        head += (f"up to {c.excess_over_limit_deg:.2f} deg above the iced stall angle minus the "
                 f"margin ({c.excess_over_stall_deg:+.2f} deg from the iced stall angle itself)")
    if c.stalled:
        tail = f"; it stalled at {c.duration_s:.0f} s ({c.t_ice_end_min:.2f} min of ice)"
    elif c.beyond_stall_t_s is not None:
        ended = ("so the run went on to its end" if c.completed else
                 f"and the run stopped at {c.duration_s:.0f} s: {c.stop_reason}")
        tail = (f"; it flew beyond the iced stall angle from {c.beyond_stall_t_s:.0f} s on, "
                f"by less than the run's stall-stop margin, {ended}, losing "
                f"{c.altitude_lost_m:.0f} m (lowest speed {c.V_min_m_s:.1f} m/s)")
    elif c.completed:
        tail = (f"; no stall in {c.duration_s:.0f} s, at the cost of {c.altitude_lost_m:.0f} m of "
                f"altitude (lowest speed {c.V_min_m_s:.1f} m/s)")
    else:
        tail = f"; the run stopped at {c.duration_s:.0f} s: {c.stop_reason}"
    act = ("" if c.limiter_first_active_s is None else
           f"; the limiter first acted at {c.limiter_first_active_s:.0f} s")
    return head + act + tail + "."


def escape_numbers(res: Any) -> dict[str, Any]:
    """The numbers the escape's sentences are made from (JSON-ready)."""
    o, st = res.optimal, res.start

    def run(r: Any) -> dict[str, Any]:
        return {"name": r.name, "exit_t_s": r.exit_t_s, "t_ice_exit_min": r.t_ice_exit_min,
                "t_ice_final_min": float(r.t_ice_min[-1]), "t_end_s": float(r.t_s[-1]),
                "altitude_lost_m": float(r.altitude_lost_m),
                "stall_margin_min_deg": float(r.stall_margin_min_deg)}

    way = None
    if o.exit_t_s is not None:
        way = "downwards" if o.h_m[o.exit_index] < o.band[0] else "upwards"
    return {"h0_m": float(st["xs"][11]), "t_ice0_min": float(st["xs"][12]),
            "objective": res.request.objective, "duration_s": float(res.duration_s),
            "optimal": {**run(o), "way": way}, "naive": [run(r) for r in res.naive],
            "resim_error": {k: float(res.resim_error[k]) for k in ("alpha_deg", "h_m",
                                                                   "t_ice_min")},
            "n_solves": len(res.solves), "solve_s": float(res.solve_s)}


def _escape_sentences(e: dict[str, Any]) -> list[str]:
    o = e["optimal"]
    out = []
    if o["exit_t_s"] is None:
        out.append(f"The optimal {e['objective']} escape from {e['h0_m']:.0f} m and "
                   f"{e['t_ice0_min']:.2f} min of ice does not leave the band within "
                   f"{e['duration_s']:.0f} s; final ice {o['t_ice_final_min']:.2f} min.")
    else:
        out.append(f"From {e['h0_m']:.0f} m and {e['t_ice0_min']:.2f} min of ice the optimal "
                   f"{e['objective']} escape leaves the band {o['way']} at {o['exit_t_s']:.0f} s "
                   f"with {o['t_ice_exit_min']:.2f} min of ice and ends at "
                   f"{o['t_ice_final_min']:.2f} min after {e['duration_s']:.0f} s, losing "
                   f"{o['altitude_lost_m']:.0f} m, stall margin at least "
                   f"{o['stall_margin_min_deg']:.2f} deg.")
    for r in e["naive"]:
        if r["exit_t_s"] is None:
            out.append(f"The {r['name']} does not leave the band: {r['t_ice_final_min']:.2f} min "
                       f"of ice after {r['t_end_s']:.0f} s, {r['altitude_lost_m']:.0f} m lost.")
        else:
            out.append(f"The {r['name']} leaves the band at {r['exit_t_s']:.0f} s with "
                       f"{r['t_ice_exit_min']:.2f} min of ice, {r['altitude_lost_m']:.0f} m "
                       f"lost, stall margin at least {r['stall_margin_min_deg']:.2f} deg.")
    er = e["resim_error"]
    out.append(f"Re-simulated in the RK4 simulation the optimum's controls give the same "
               f"trajectory to {er['alpha_deg']:.2g} deg in alpha, {er['h_m']:.2g} m in altitude "
               f"and {er['t_ice_min']:.2g} min of ice; {e['n_solves']} IPOPT solve(s) took "
               f"{e['solve_s']:.1f} s.")
    return out


def _margin_sentences(mf: dict[str, Any], x0: Sequence[float]) -> list[str]:
    sat = mf["throttle_saturated_t_s"]
    loss_t = mf["predicted_loss_t_ice_min"]
    v0, v1 = mf["V_stall_1g_start_m_s"], mf["V_stall_1g_end_m_s"]
    verb = ("rose" if v1 > v0 + 0.05 else "fell" if v1 < v0 - 0.05 else "stayed near")
    stall = (f"The 1-g stall speed {verb} from {v0:.1f} to {v1:.1f} m/s" if verb != "stayed near"
             else f"The 1-g stall speed stayed near {v0:.1f} m/s")
    return [
        f"In level flight at {x0[0]:.0f} m and {x0[1]:.0f} m/s the live margins predicted at "
        f"the start that level flight at the flown speed would be lost in "
        f"{_fmt_t(mf['predicted_loss_s'])} (at {'-' if loss_t is None else f'{loss_t:.2f}'}"
        f" min of ice); the throttle saturated at {_fmt_t(sat)} and the margins marked level "
        f"flight lost at {_fmt_t(mf['level_flight_lost_t_s'])}.",
        f"{stall} over the run ({mf['t_ice_end_min']:.2f} min of ice); at the start level "
        f"flight was possible from {mf['V_range_start_m_s'][0]:.1f} to "
        f"{mf['V_range_start_m_s'][1]:.1f} m/s and a level turn up to "
        f"{mf['bank_max_start_deg']:.1f} deg of bank."]


def sentences_from(numbers: dict[str, Any]) -> list[str]:
    """The section's sentences from :attr:`EncounterSection.numbers` (a pure function of the
    numbers: :func:`casice.report.prose.encounter` regenerates them to check the text)."""
    out = _margin_sentences(numbers["margins"], numbers["start_h_V"])
    out += [_case_sentence(ProtectionCase(**c), "level flight") for c in numbers["level"]]
    out += [_case_sentence(ProtectionCase(**c), "30 deg turn") for c in numbers["turn"]]
    if numbers.get("escape") is not None:
        out += _escape_sentences(numbers["escape"])
    out += list(numbers.get("notes", ()))
    return out


def encounter_section(out_dir: str | Path, *, escape: bool = True,
                      escape_objectives: Sequence[str] = ("min-ice", "climb", "descend"),
                      start_ice_min: float = 2.5, model: Any = None,
                      log: Callable[[str], None] = lambda msg: None) -> EncounterSection:
    """Run and describe the "During the encounter" section; figures go to ``out_dir``.

    Parameters
    ----------
    out_dir
        Folder for the figures (created).
    escape
        Also solve the escape (about half a minute per objective).
    escape_objectives
        The first is solved and compared with the naive strategies; the others are reported
        in one line each (their result, or why they cannot be met).
    start_ice_min
        Ice time [min] of the escape's start in the level-flight run.
    model
        The model flown (default: the one the level-flight scenario names).
    log
        ``log(message)``: a progress line per run and solve.

    Returns
    -------
    EncounterSection
    """
    from ..plots import save_figure
    from ..plots.protection import fig_escape, fig_margins, fig_protection_compare
    from ..simulation.escape import (
        EscapeError,
        EscapeRequest,
        comparison_rows,
        solve_escape,
        start_from_run,
    )
    from ..simulation.scenarios import load_scenario
    from ..simulation.simulate import build_closed_loop, model_for_scenario, simulate

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if model is None:
        model = model_for_scenario(load_scenario(LEVEL_SET[0]))
    figures: dict[str, Path] = {}
    runs: dict[str, Any] = {}
    names: dict[str, tuple[str, ...]] = {}
    for name in (*LEVEL_SET, *TURN_SET):
        sc = load_scenario(name)
        cl = build_closed_loop(model, sc)
        every = 0.5 if name == LEVEL_SET[0] else None
        runs[name] = simulate(model, sc, closed_loop=cl, margins_every_s=every,
                              linearize_every_s=sc.linearize_every_s if name == LEVEL_SET[0]
                              else 0.0)
        names[name] = cl.z_names
        log(f"   {name}: {runs[name].stop_reason[:70]}")
    mf = margin_findings(runs[LEVEL_SET[0]])
    figures["margins"] = save_figure(fig_margins(runs[LEVEL_SET[0]]), out / "margins.png")
    level = tuple(protection_case(runs[n], names[n]) for n in LEVEL_SET)
    turn = tuple(protection_case(runs[n], names[n]) for n in TURN_SET)
    m_deg = level[1].margin_deg
    figures["protection_level"] = save_figure(fig_protection_compare(
        {c.label: runs[c.scenario] for c in level}, m_deg,
        "Level flight under icing: stall protection compared"), out / "protection_level.png")
    figures["protection_turn"] = save_figure(fig_protection_compare(
        {c.label: runs[c.scenario] for c in turn}, m_deg,
        "30 deg turn under icing: stall protection compared"), out / "protection_turn.png")

    x0 = runs[LEVEL_SET[0]].xs[0]
    numbers: dict[str, Any] = {
        "margins": asdict(mf), "start_h_V": [float(x0[11]), float(x0[0])],
        "level": [asdict(c) for c in level], "turn": [asdict(c) for c in turn],
        "escape": None, "notes": []}

    res_e = None
    rows: tuple[dict[str, Any], ...] = ()
    notes: list[str] = []
    if escape and escape_objectives:
        first, *others = escape_objectives
        try:
            # the level-flight run above is the one escape_start would fly again
            start = start_from_run(model, runs[LEVEL_SET[0]], start_ice_min)
            res_e = solve_escape(model, EscapeRequest(objective=first), start)
        except EscapeError as exc:  # said in the section; the margins and protection stand
            notes.append(f"No {first} escape: {str(exc).rstrip('.')}.")
            log(f"   escape ({first}): {notes[-1][:70]}")
            numbers["notes"] = list(notes)
            nj = json_ready(numbers)
            return EncounterSection(mf, level, turn, None, (), tuple(notes), figures,
                                    tuple(sentences_from(nj)), nj)
        log(f"   escape ({first}): {res_e.solve_s:.1f} s of IPOPT")
        rows = tuple(comparison_rows(res_e))
        for obj in others:
            try:
                r2 = solve_escape(model, EscapeRequest(objective=obj), start, naive=False)
                o2 = r2.optimal
                notes.append(f"The {obj} objective: leaves the band at "
                             f"{_fmt_t(o2.exit_t_s)} with "
                             f"{'-' if o2.t_ice_exit_min is None else f'{o2.t_ice_exit_min:.2f}'}"
                             f" min of ice, {o2.altitude_lost_m:.0f} m lost.")
            except EscapeError as exc:
                notes.append(f"The {obj} objective: {str(exc).rstrip('.')}.")
            log(f"   escape ({obj}): {notes[-1][:70]}")
        figures["escape"] = save_figure(fig_escape([res_e.optimal, *res_e.naive],
                                                   res_e.optimal.band), out / "escape.png")
        numbers["escape"] = escape_numbers(res_e)
    numbers["notes"] = list(notes)
    nj = json_ready(numbers)
    return EncounterSection(mf, level, turn, res_e, rows, tuple(notes), figures,
                            tuple(sentences_from(nj)), nj)
