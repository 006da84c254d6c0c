"""Stage 5: the thesis's flight scenarios, nonlinear simulation (doublets, icing, turn, exit)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .. import prose
from ..context import ReportContext, StageSkipped
from ..document import Section

__all__ = ["THESIS_SCENARIOS", "DoubletResponse", "ScenariosResult", "compute", "sentences",
           "summary", "write"]

THESIS_SCENARIOS: tuple[str, ...] = (
    "doublets_clean", "doublets_ice_2min", "doublets_ice_4min", "doublets_ice_6min",
    "level_flight_icing", "turn_icing", "exit_icing_climb",
)
_DOUBLETS = THESIS_SCENARIOS[:4]
#: Doublet target -> (state index, rate name) of the response measured.
_RESPONSE = {"de": (4, "pitch-rate"), "da_L": (3, "roll-rate"), "da": (3, "roll-rate"),
             "dr": (5, "yaw-rate")}
_SURFACE = {"de": "elevator", "da_L": "left-aileron", "da": "aileron", "dr": "rudder"}
#: Window after the end of the rudder doublet in which the remaining yaw-rate oscillation is
#: measured [s].
RESIDUAL_WINDOW_S: tuple[float, float] = (8.0, 12.0)


@dataclass(frozen=True)
class DoubletResponse:
    """Response of one doublet run.

    Attributes
    ----------
    t_ice_min, gamma_deg : float
        Ice time [min] and initial flight-path angle [deg] of the run.
    peaks_deg_s : dict
        Doublet target -> peak |rate - rate at the doublet start| [deg/s] until the next input.
    yaw_residual : float or None
        Yaw-rate oscillation (half peak-to-peak) 8-12 s after the rudder doublet, as a
        fraction of the yaw-rate peak [-].
    """

    t_ice_min: float
    gamma_deg: float
    peaks_deg_s: dict[str, float]
    yaw_residual: float | None


@dataclass(frozen=True)
class ScenariosResult:
    """The simulated scenarios and the numbers the text is made from.

    Attributes
    ----------
    results : dict
        Scenario name -> :class:`casice.simulation.simulate.SimResult`.
    skipped : list of str
        Scenarios that could not start, with the reason.
    doublets : dict
        Scenario name -> :class:`DoubletResponse`.
    online_agreement : float or None
        Largest relative difference [-] between the online modes along the level-flight run
        and the trim-based study (short period and Dutch roll, wn and zeta) before the
        throttle saturates.
    online_points : int
        Number of online linearizations in that comparison.
    band_m : tuple of float
        The icing band [m] (the ice counter grows inside it).
    rows : list of dict
        One row per run for the scenario table.
    study_condition, level_flight_condition : tuple of float or None
        Altitude [m] and speed [m/s] of the trim-based modal study and of the level-flight
        run's start; the online modes are compared with the study only where they are equal.
    """

    results: dict[str, Any]
    skipped: list[str]
    doublets: dict[str, DoubletResponse]
    online_agreement: float | None
    online_points: int
    band_m: tuple[float, float]
    rows: list[dict[str, Any]] = field(default_factory=list)
    study_condition: tuple[float, float] | None = None
    level_flight_condition: tuple[float, float] | None = None

    @property
    def online_comparable(self) -> bool:
        """The level-flight run starts at the modal study's condition."""
        a, b = self.study_condition, self.level_flight_condition
        return (a is not None and b is not None and abs(a[0] - b[0]) < 1.0
                and abs(a[1] - b[1]) < 0.01)


def _doublet_response(res: Any) -> DoubletResponse:
    sc = res.scenario
    ins = sorted((pi for pi in sc.inputs if pi.shape == "doublet" and pi.at_ice_min is None),
                 key=lambda pi: pi.start_s)
    peaks: dict[str, float] = {}
    residual = None
    for k, pi in enumerate(ins):
        if pi.target not in _RESPONSE:
            continue
        j = _RESPONSE[pi.target][0]
        t_end = ins[k + 1].start_s if k + 1 < len(ins) else res.t[-1]
        w = (res.t >= pi.start_s) & (res.t < t_end)
        if not w.any():
            continue
        x0 = res.xs[np.argmax(w), j]
        peaks[pi.target] = math.degrees(float(np.max(np.abs(res.xs[w, j] - x0))))
        if pi.target == "dr":
            t0 = pi.start_s + pi.duration_s
            v = (res.t >= t0 + RESIDUAL_WINDOW_S[0]) & (res.t <= t0 + RESIDUAL_WINDOW_S[1])
            if v.any() and peaks[pi.target] > 0:
                r = np.degrees(res.xs[v, j])
                residual = 0.5 * float(np.max(r) - np.min(r)) / peaks[pi.target]
    return DoubletResponse(sc.initial.t_ice_min, sc.initial.gamma_deg, peaks, residual)


def _online_agreement(study: Any, records: Any, t_sat_s: float | None
                      ) -> tuple[float | None, int]:
    pts = study.feasible if study is not None else ()
    if len(pts) < 2:
        return None, 0
    t_tr = np.array([p.t_ice_min for p in pts])
    worst, n = None, 0
    for rec in records:
        if t_sat_s is not None and rec.t_s >= t_sat_s:
            continue
        if not (t_tr[0] <= rec.t_ice_min <= t_tr[-1]):
            continue
        n += 1
        for mode in ("short_period", "dutch_roll"):
            m = rec.modes.get(mode)
            if m is None:
                continue
            for attr in ("wn_rad_s", "zeta"):
                ref = [getattr(p.modes[mode], attr) if mode in p.modes else np.nan for p in pts]
                v_tr = float(np.interp(rec.t_ice_min, t_tr, np.asarray(ref, float)))
                v = getattr(m, attr)
                if v is None or not np.isfinite(v_tr) or v_tr == 0:
                    continue
                d = abs(v - v_tr) / abs(v_tr)
                worst = d if worst is None else max(worst, d)
    return worst, n


def compute(ctx: ReportContext) -> ScenariosResult:
    """Run the thesis scenarios (those whose initial trim exists) and measure the doublets."""
    from ...simulation.scenarios import load_scenario
    from ...simulation.simulate import simulate
    from ...trimming.api import TrimError

    m = ctx.model
    results: dict[str, Any] = {}
    skipped = []
    rows = []
    for name in THESIS_SCENARIOS:
        sc = load_scenario(name)
        every = 10.0 if name in ("level_flight_icing", "exit_icing_climb") else None
        try:
            res = simulate(m, sc, linearize_every_s=every, aircraft_class=ctx.aircraft_class,
                           category=ctx.category)
        except TrimError as exc:
            skipped.append(f"{name}: the initial trim does not exist for this configuration "
                           f"({exc})")
            continue
        results[name] = res
        s = res.summary
        rows.append({"scenario": name, "stop": s.stop_reason.split(":")[0],
                     "simulated_s": s.duration_s,
                     "throttle_sat_t_ice_min": s.throttle_saturated_t_ice_min,
                     "V_min_m_s": s.V_min_m_s, "altitude_lost_m": s.altitude_lost_m,
                     "alpha_max_deg": s.alpha_max_deg,
                     "alpha_stall_deg": s.alpha_stall_at_alpha_max_deg})
        ctx.log(f"   {name}: {s.stop_reason[:70]}")
    if not results:
        raise StageSkipped("no scenario could start: " + "; ".join(skipped))
    doublets = {k: _doublet_response(results[k]) for k in _DOUBLETS if k in results}
    agree, n = None, 0
    lf = results.get("level_flight_icing")
    modes = ctx.results.get("modes")
    study_c = lf_c = None
    if modes is not None:
        c = modes.study.condition
        study_c = (float(c["altitude_m"]), float(c["speed_m_s"]))
    if lf is not None:
        lf_c = (float(lf.scenario.initial.altitude_m), float(lf.scenario.initial.speed_m_s))
    p = m.p()
    res = ScenariosResult(results, skipped, doublets, agree, n, (float(p[2]), float(p[3])),
                          rows, study_c, lf_c)
    if lf is not None and modes is not None and len(lf.modal) > 1 and res.online_comparable:
        agree, n = _online_agreement(modes.study, lf.modal, lf.summary.throttle_saturated_t_s)
        res = replace(res, online_agreement=agree, online_points=n)
    return res


def _trim_lost(ctx: ReportContext) -> float | None:
    tr = ctx.results.get("trim")
    return tr.t_trim_lost_min if tr is not None else None


def sentences(ctx: ReportContext, r: ScenariosResult) -> dict[str, prose.Sentence]:
    """Doublet comparisons, descents, the level-flight run, online modes, the ice exit."""
    out: dict[str, prose.Sentence] = {}
    clean = r.doublets.get("doublets_clean")
    iced = [d for k, d in r.doublets.items() if k != "doublets_clean"]
    if clean is not None and iced:
        for target, peak in clean.peaks_deg_s.items():
            rate = _RESPONSE[target][1]
            out[f"peak_{target}"] = prose.compare_series(
                f"the {rate} peak after the {_SURFACE[target]} doublet", peak,
                [[d.t_ice_min, d.peaks_deg_s.get(target)] for d in iced], "deg/s",
                higher_is="stronger")
        if clean.yaw_residual is not None:
            def pct(v: float | None) -> float | None:
                return None if v is None else 100.0 * v

            out["yaw_residual"] = prose.compare_series(
                "the yaw-rate oscillation remaining 8-12 s after the rudder doublet",
                pct(clean.yaw_residual), [[d.t_ice_min, pct(d.yaw_residual)] for d in iced],
                "% of its peak", higher_is="larger")
    if iced:
        out["descent"] = prose.descent_start([[d.t_ice_min, d.gamma_deg] for d in iced],
                                             _trim_lost(ctx))
    lf = r.results.get("level_flight_icing")
    if lf is not None:
        s = lf.summary
        out["level_flight"] = prose.level_flight_run(
            s.throttle_saturated_t_ice_min, _trim_lost(ctx), s.V_initial_m_s, s.V_min_m_s,
            s.altitude_lost_m, s.stop_reason)
        out["agrees_level_flight"] = prose.agrees_level_flight(
            s.throttle_saturated_t_ice_min, s.altitude_lost_m, s.V_initial_m_s, s.V_min_m_s)
        sat = s.throttle_saturated_t_ice_min
        if r.online_comparable:
            out["online"] = prose.agreement(
                "The online modes along the level-flight run and the trim-based study",
                r.online_agreement, 0.02,
                f"(short-period and Dutch-roll frequency and damping at {r.online_points} "
                "linearizations" + (f" before the throttle saturates at {sat:.2f} min)"
                                    if sat is not None else ")"))
    ex = r.results.get("exit_icing_climb")
    if ex is not None and len(ex.modal) > 1:
        recs = [x for x in ex.modal if "dutch_roll" in x.modes]
        if recs:
            pk = max(recs, key=lambda x: x.t_ice_min)
            a, b = recs[0], recs[-1]
            out["exit"] = prose.recovery(
                "the Dutch-roll damping ratio (online linearization)",
                a.modes["dutch_roll"].zeta, pk.modes["dutch_roll"].zeta,
                b.modes["dutch_roll"].zeta, pk.t_ice_min, b.t_ice_min, "", a.h_m, b.h_m)
    return out


_CAPTIONS = {
    "level_flight_icing": "Steady level flight as ice accumulates (Figures 59-64 analogue)",
    "turn_icing": "Coordinated turn under icing (Figures 65-70 analogue)",
    "exit_icing_climb": "Exit from the icing layer: the ice melts",
}


def write(ctx: ReportContext, r: ScenariosResult, sec: Section) -> None:
    """Time-history CSVs, the scenario table, figures and the generated findings."""
    from ...io.tables import markdown_table
    from ...plots.simulate import fig_compare_responses, fig_modal_history, fig_time_history

    m = ctx.model
    txt = sentences(ctx, r)
    for name, res in r.results.items():
        ctx.write_text(f"scenario_{name}.csv", res.to_csv())
    lo, hi = r.band_m
    h, V = ctx.condition
    away = {name: (res.scenario.initial.altitude_m, res.scenario.initial.speed_m_s)
            for name, res in r.results.items()
            if (res.scenario.initial.altitude_m, res.scenario.initial.speed_m_s) != (h, V)}
    ref = f"this aircraft's reference condition ({h:g} m, {V:g} m/s)"
    if not away:
        where = f" Every scenario starts at {ref}."
    elif len(away) == len(r.results):
        where = (f" No scenario starts at {ref}: they start at their files' conditions ("
                 + "; ".join(f"{n} {a:g} m, {v:g} m/s" for n, (a, v) in away.items()) + ").")
    else:
        where = (f" The scenarios start at {ref}, except "
                 + prose.join_words([f"{n} ({a:g} m, {v:g} m/s)" for n, (a, v) in away.items()])
                 + ".")
    sec.p("Each scenario starts from an IPOPT trim and runs the nonlinear model at 50 Hz (RK4) "
          f"with the time-in-icing counter as a state: it grows inside the {lo:g}-{hi:g} m band "
          "and melts outside. Pilot inputs and autopilots are part of the same CasADi graph. A "
          "run stops early, with its reason, at a stall (alpha above the current stall angle by "
          "a margin), a departure, ground contact or a non-finite state." + where)
    sec.table(markdown_table(r.rows, None, ["scenario", "stop", "simulated [s]",
                                            "throttle saturates at t_ice [min]", "V_min [m/s]",
                                            "altitude lost [m]", "peak alpha [deg]",
                                            "stall angle then [deg]"]))
    for msg in r.skipped:
        sec.p(f"Not run: {msg}.")
    dbl = {k: r.results[k] for k in _DOUBLETS if k in r.results}
    if dbl:
        labels = {k: "clean" if r.doublets[k].t_ice_min == 0 else
                  f"{r.doublets[k].t_ice_min:g} min ice" for k in dbl}
        sec.h3("Doublets clean and iced (thesis Figures 40-58 analogues)")
        keys = [k for k in ("peak_de", "peak_da_L", "peak_da", "peak_dr", "yaw_residual",
                            "descent") if k in txt]
        sec.p("Elevator, left-aileron and rudder doublets, clean and after "
              + prose.join_words([f"{d.t_ice_min:g}" for k, d in r.doublets.items()
                             if d.t_ice_min > 0]) + " minutes in icing (the ice counter "
              "frozen during each run). Each peak is the largest change of the body rate from "
              "the start of the doublet until the next input.", *[txt[k] for k in keys])
        ctx.figure(sec, fig_compare_responses({labels[k]: v for k, v in dbl.items()},
                                              f"{m.aircraft.title}: doublets clean and iced"),
                   "doublets_compare",
                   "Doublet responses, clean and iced (the legend gives the ice time)")
    study = ctx.results.get("modes")
    for name, cap in _CAPTIONS.items():
        if name not in r.results:
            continue
        res = r.results[name]
        sec.h3(cap)
        if name == "level_flight_icing":
            sec.p(txt["level_flight"])
        elif name == "exit_icing_climb":
            s = res.summary
            p = m.icing.params
            sec.p(f"The aircraft climbs out of the icing band; the ice time peaks at "
                  f"{s.t_ice_max_min:.2f} min and is {s.t_ice_final_min:.2f} min at the end. "
                  f"Outcome: {s.stop_reason}.", *([txt["exit"]] if "exit" in txt else []),
                  f"**A device, not physics:** the ice melts because the model's band rule "
                  f"melts it at {p.melt_rate:g} min per minute anywhere outside "
                  f"{p.h_min_m:g}-{p.h_max_m:g} m, although the air above the band is colder, "
                  "not warmer; a weather model of the air's temperature and water content "
                  "replaces the rule (docs/weather.md).")
        else:
            sec.p(f"{res.scenario.description} Outcome: {res.summary.stop_reason}.")
        ctx.figure(sec, fig_time_history(res, res.scenario.title), name, cap)
        if len(res.modal) > 1:
            ctx.figure(sec, fig_modal_history(res.modal, f"{res.scenario.title}: modes along "
                                              "the run"), f"{name}_modes",
                       "Modal parameters along the run, linearized every 10 s at the simulated "
                       "state (trim-free, as the thesis)")
            if name == "level_flight_icing" and "online" in txt:
                from ...plots.modes import fig_online_vs_trim

                after = ("After the throttle saturates the modes are taken at the simulated, "
                         "changing flight condition, no longer at a trim."
                         if res.summary.throttle_saturated_t_s is not None else "")
                sec.p(txt["online"], after)
                ctx.figure(sec, fig_online_vs_trim(study.study, res.modal, m.aircraft.title),
                           "modes_online_vs_trim", "Trim-based modal study (lines) beside the "
                           "online linearization along the simulated flight (markers); red "
                           "rings: isolated jumps of an online value (more than 10 % from both "
                           "neighbours) as the run slows towards the stall, off any trim")
            elif (name == "level_flight_icing" and r.study_condition is not None
                  and r.level_flight_condition is not None):
                (h0, v0), (h1, v1) = r.level_flight_condition, r.study_condition
                sec.p(f"This run starts at {h0:g} m and {v0:g} m/s, not at the modal study's "
                      f"{h1:g} m and {v1:g} m/s, so its online modes are not compared with the "
                      "study.")


def summary(ctx: ReportContext, r: ScenariosResult) -> dict[str, Any]:
    """``summary.json`` entries ``scenarios`` (a row per run, the level-flight finding),
    ``doublets`` (measured responses) and ``online_vs_trim``."""
    out: dict[str, Any] = {row["scenario"]: row for row in r.rows}
    txt = sentences(ctx, r)
    lf = r.results.get("level_flight_icing")
    if lf is not None:
        out["level_flight"] = {
            "text": txt["level_flight"].text, "agrees": txt["agrees_level_flight"].text,
            "throttle_saturated_t_ice_min": lf.summary.throttle_saturated_t_ice_min,
            "stop": lf.stop_reason.split(":")[0], "V_min_m_s": lf.summary.V_min_m_s,
            "t_ice_end_min": float(lf.xs[-1, 12])}
    return {
        "scenarios": out,
        "doublets": {k: {"t_ice_min": d.t_ice_min, "gamma_deg": d.gamma_deg,
                         "peaks_deg_s": d.peaks_deg_s, "yaw_residual": d.yaw_residual}
                     for k, d in r.doublets.items()},
        "online_vs_trim": {"max_rel_diff": r.online_agreement, "points": r.online_points},
    }
