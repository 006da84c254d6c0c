"""Disturbances and abnormal conditions under icing: the runs, their numbers and the text.

:func:`abnormal_section` is what a report calls for its section on turbulence, the elevator jam
and the engine failure: it runs the scenarios of :data:`ABNORMAL_SCENARIOS` (and the
undisturbed level-flight run for comparison), trims the failed configurations where a trim
exists (:func:`casice.trimming.api.trim`, ``maneuver="engine-out"``), writes the figures if asked
and
returns typed results with sentences generated from the numbers (:func:`sentences`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "ABNORMAL_SCENARIOS",
    "AbnormalRun",
    "AbnormalSection",
    "FailedTrim",
    "abnormal_section",
    "run_summary",
    "section_numbers",
    "sentences",
    "sentences_from",
]

#: The section's scenarios: moderate turbulence clean and after 3 min of ice (same gusts), an
#: elevator jam during the icing encounter, an engine failure at 2 min of ice; and the
#: undisturbed level flight under icing they are compared with.
ABNORMAL_SCENARIOS: tuple[str, ...] = ("turbulence_clean", "turbulence_ice_3min",
                                       "elevator_jam_icing", "engine_failure_ice_2min",
                                       "level_flight_icing")


@dataclass(frozen=True)
class AbnormalRun:
    """The numbers of one run.

    Attributes
    ----------
    scenario, title, stop_reason : str
    completed : bool
    duration_s : float
        Simulated time [s] (to the stop).
    V_initial_m_s : float
        Airspeed at the start [m/s].
    V_min_m_s, altitude_lost_m, alpha_max_deg, stall_margin_min_deg : float
        Lowest airspeed [m/s], initial minus lowest altitude [m], peak aerodynamic angle of
        attack [deg] and smallest stall margin [deg].
    n_z_rms_g, n_z_peak_g : float
        RMS of the load factor about its mean [g] and its largest deviation [g].
    h_rms_m : float
        RMS altitude deviation from the start [m].
    throttle_saturated_t_s : float or None
        First time a throttle reached its limit [s].
    throttle_initial : float
        Trim throttle at the start [-].
    failures : tuple of (str, float or None, float or None)
        Failure label, time it fired [s] and the ice time then [min] (None: did not fire).
    elevator_deg : dict
        ``{"de_L": (min, max), "de_R": (min, max)}`` deflections [deg].
    beta_max_deg, phi_max_deg : float
        Largest |sideslip| and |bank| [deg].
    t_ice_final_min : float
        Ice time at the end [min].
    """

    scenario: str
    title: str
    stop_reason: str
    completed: bool
    duration_s: float
    V_initial_m_s: float
    V_min_m_s: float
    altitude_lost_m: float
    alpha_max_deg: float
    stall_margin_min_deg: float
    n_z_rms_g: float
    n_z_peak_g: float
    h_rms_m: float
    throttle_saturated_t_s: float | None
    throttle_initial: float
    failures: tuple[tuple[str, float | None, float | None], ...]
    elevator_deg: dict[str, tuple[float, float]]
    beta_max_deg: float
    phi_max_deg: float
    t_ice_final_min: float


@dataclass(frozen=True)
class FailedTrim:
    """The trim of a failed configuration at the ice time the failure fired.

    Attributes
    ----------
    failure : str
        Failure label.
    t_ice_min : float
        Ice time [min].
    feasible : bool
        A trim exists within the limits.
    binding : str or None
        The limit that prevents it ("throttle", ...).
    required : dict
        What the unconstrained trim would need (e.g. ``{"throttle": 1.52}``).
    values : dict
        Of a feasible trim: alpha, bank, elevator and rudder [deg], live throttle [-].
    descent_deg : float or None
        Without a level trim: the shallowest steady descent with the live engine at full
        throttle [deg] (None if that fails too or a level trim exists).
    """

    failure: str
    t_ice_min: float
    feasible: bool
    binding: str | None = None
    required: dict[str, float] = field(default_factory=dict)
    values: dict[str, float] = field(default_factory=dict)
    descent_deg: float | None = None


@dataclass(frozen=True)
class AbnormalSection:
    """Everything the report's section needs.

    Attributes
    ----------
    runs : dict
        Scenario name -> :class:`AbnormalRun`.
    results : dict
        Scenario name -> :class:`casice.simulation.simulate.SimResult` (for more figures).
    trims : tuple of FailedTrim
    turbulence : dict
        The Dryden parameters of the turbulence runs (``sigma_m_s``, ``L_m``, ``regime``,
        ``intensity``).
    figures : dict
        Figure name -> path (empty without ``out_dir``).
    text : tuple of str
        The sentences (:func:`sentences`).
    lift_iced : bool
        The model flown ices the lift (the cause the sentences may name for a change of the
        gust response).
    has_stall : bool
        The model has stall tables (else there is no stall margin to speak of).
    """

    runs: dict[str, AbnormalRun]
    results: dict[str, Any]
    trims: tuple[FailedTrim, ...]
    turbulence: dict[str, Any]
    figures: dict[str, Path]
    text: tuple[str, ...]
    lift_iced: bool = True
    has_stall: bool = True


def run_summary(res: Any, z_names: tuple[str, ...] = ()) -> AbnormalRun:
    """The :class:`AbnormalRun` of a :class:`casice.simulation.simulate.SimResult`.

    ``z_names`` (``ClosedLoop.z_names``) locates the failure latches; without them the
    failures are reported as not fired.
    """
    s = res.summary
    xs, u, y = res.xs, res.u, res.outputs
    d = math.degrees
    nz = y["n_z"]
    ix = {n: i for i, n in enumerate(z_names)}
    fails = []
    for i, f in enumerate(res.scenario.ext.failures):
        col = ix.get(f"fail_{i}_s")
        t = float(res.z[-1, col]) if col is not None else -1.0
        if t >= 0:
            j = min(int(round(t / (res.t[1] - res.t[0]))), res.t.size - 1)
            fails.append((f.label, t, float(xs[j, 12])))
        else:
            fails.append((f.label, None, None))
    return AbnormalRun(
        res.scenario.name, res.scenario.title, res.stop_reason, res.completed,
        float(res.t[-1]), s["V_initial_m_s"], s["V_min_m_s"], s["altitude_lost_m"],
        d(float(np.max(y["alpha"]))),
        s["stall_margin_min_deg"], float(np.std(nz)), float(np.max(np.abs(nz - np.mean(nz)))),
        float(np.sqrt(np.mean((xs[:, 11] - xs[0, 11]) ** 2))), _first_saturated(res),
        float(u[0, 5]), tuple(fails),
        {"de_L": (d(float(u[:, 0].min())), d(float(u[:, 0].max()))),
         "de_R": (d(float(u[:, 1].min())), d(float(u[:, 1].max())))},
        d(float(np.max(np.abs(xs[:, 2])))), d(float(np.max(np.abs(xs[:, 6])))),
        float(xs[-1, 12]))


def _failed_trim(model: Any, sc: Any, label: str, kind: str, target: str, t_ice: float
                 ) -> FailedTrim:
    from ..trimming.api import TrimError, trim

    ic = sc.initial
    if kind != "engine_out":  # the jammed half: the model's elevator acts through the mean
        try:
            tr = trim(model, ic.altitude_m, ic.speed_m_s, t_ice)
        except TrimError as exc:
            return FailedTrim(label, t_ice, False, exc.binding, dict(exc.required))
        return FailedTrim(label, t_ice, True, values={
            "alpha_deg": tr.alpha_deg, "elevator_deg": math.degrees(tr.u[0]),
            "throttle": float(tr.u[5])})
    eng = target
    try:
        tr = trim(model, ic.altitude_m, ic.speed_m_s, t_ice, "engine-out", failed_engine=eng,
                  sideslip_deg=0.0)
    except TrimError as exc:
        descent = None
        try:
            fb = trim(model, ic.altitude_m, ic.speed_m_s, t_ice, "engine-out",
                      failed_engine=eng, sideslip_deg=0.0, throttle=1.0, gamma_deg=None)
            descent = fb.gamma_deg
        except (TrimError, ValueError):
            pass  # no full-throttle descent either: the failed trim is reported without one
        return FailedTrim(label, t_ice, False, exc.binding, dict(exc.required),
                          descent_deg=descent)
    live = 6 if eng == "left" else 5
    return FailedTrim(label, t_ice, True, values={
        "alpha_deg": tr.alpha_deg, "bank_deg": math.degrees(tr.x[6]),
        "elevator_deg": math.degrees(tr.u[0]), "rudder_deg": math.degrees(tr.u[4]),
        "throttle": float(tr.u[live])})


def abnormal_section(out_dir: str | Path | None = None, *,
                     scenarios: tuple[str, ...] = ABNORMAL_SCENARIOS, model: Any = None,
                     log: Any = None) -> AbnormalSection:
    """Run the section's scenarios, trim the failed configurations, write figures, write text.

    Parameters
    ----------
    out_dir : str or Path, optional
        Folder for the figures (``abnormal_turbulence.png``, ``abnormal_failures.png``);
        None: no figures.
    scenarios : tuple of str
        Scenario names or files (default :data:`ABNORMAL_SCENARIOS`).
    model : Model, optional
        The model every scenario flies (default: the one each scenario names).
    log : callable, optional
        ``log(message)``: a progress line per run.

    Returns
    -------
    AbnormalSection
    """
    from dataclasses import replace

    from ..simulation.disturbances import dryden_parameters
    from ..simulation.scenarios import load_scenario
    from ..simulation.simulate import build_closed_loop, model_for_scenario, simulate

    runs: dict[str, AbnormalRun] = {}
    results: dict[str, Any] = {}
    trims: list[FailedTrim] = []
    turb: dict[str, Any] = {}
    for name in scenarios:
        sc = load_scenario(name)
        m = model if model is not None else model_for_scenario(sc)
        cl = build_closed_loop(m, sc)
        res = simulate(m, sc, closed_loop=cl)
        results[sc.name] = res
        if log is not None:
            log(f"   {sc.name}: {res.stop_reason[:70]}")
        run = run_summary(res, cl.z_names)
        runs[sc.name] = run
        if sc.ext.turbulence is not None and not turb:
            p = dryden_parameters(sc.initial.altitude_m, sc.initial.speed_m_s,
                                  m.aircraft.b_m, sc.ext.turbulence.intensity,
                                  sc.ext.turbulence.sigma_m_s,
                                  sc.ext.turbulence.probability)
            turb = {"intensity": p.intensity, "regime": p.regime, "sigma_m_s": p.sigma_w,
                    "L_m": p.L_u, "seed": sc.ext.turbulence.seed}
        for f, (label, t_fired, t_ice) in zip(sc.ext.failures, run.failures, strict=True):
            if t_fired is not None and f.kind in ("engine_out", "surface_jam"):
                trims.append(_failed_trim(m, sc, label, f.kind, f.target, t_ice))
    figures: dict[str, Path] = {}
    if out_dir is not None:
        from ..plots import save_figure
        from ..plots.abnormal import fig_failures, fig_turbulence_pair

        out = Path(out_dir)
        if "turbulence_clean" in results and "turbulence_ice_3min" in results:
            figures["turbulence"] = save_figure(
                fig_turbulence_pair(results["turbulence_clean"], results["turbulence_ice_3min"]),
                out / "abnormal_turbulence.png")
        fr = [results[n] for n in ("elevator_jam_icing", "engine_failure_ice_2min",
                                   "level_flight_icing") if n in results]
        if fr:
            figures["failures"] = save_figure(fig_failures(fr), out / "abnormal_failures.png")
    last = m if results else None
    sec = AbnormalSection(runs, results, tuple(trims), turb, figures, (),
                          lift_iced=last is not None and "lift" in last.icing.channels,
                          has_stall=last is not None and last.alpha_stall_rad(0.0) is not None)
    return replace(sec, text=tuple(sentences_from(section_numbers(sec))))


#: A throttle within this of full travel (1) counts as saturated: 0.1 % of its travel, less
#: than a figure shows (the command approaches the stop asymptotically under the speed hold).
THROTTLE_SATURATION_TOL = 1e-3


def _first_saturated(res: Any) -> float | None:
    """First flight time [s] a throttle is within THROTTLE_SATURATION_TOL of full travel."""
    i = np.flatnonzero(np.max(res.u[:, 5:7], axis=1) >= 1.0 - THROTTLE_SATURATION_TOL)
    return float(res.t[i[0]]) if i.size else None


def _t(t: float | None) -> str:
    return "-" if t is None else f"t = {t:.0f} s of flight"


def section_numbers(sec: AbnormalSection) -> dict[str, Any]:
    """What the section's sentences are made from, JSON-ready (for
    :func:`sentences_from`)."""
    from dataclasses import asdict

    from ..io.fileio import json_ready

    return json_ready({"runs": {k: asdict(v) for k, v in sec.runs.items()},
                       "trims": [asdict(t) for t in sec.trims], "turbulence": sec.turbulence,
                       "lift_iced": sec.lift_iced, "has_stall": sec.has_stall})


def sentences_from(numbers: dict[str, Any]) -> list[str]:
    """:func:`sentences` of a section rebuilt from :func:`section_numbers` (a pure function of
    the numbers: :func:`casice.report.prose.abnormal` regenerates them to check the text)."""
    sec = AbnormalSection({k: AbnormalRun(**v) for k, v in numbers["runs"].items()}, {},
                          tuple(FailedTrim(**t) for t in numbers["trims"]),
                          dict(numbers["turbulence"]), {}, (), bool(numbers["lift_iced"]),
                          bool(numbers["has_stall"]))
    return sentences(sec)


def sentences(sec: AbnormalSection) -> list[str]:
    """The section's sentences, every number from ``sec``."""
    out: list[str] = []
    r = sec.runs
    tb = sec.turbulence
    c, i = r.get("turbulence_clean"), r.get("turbulence_ice_3min")
    if c is not None and i is not None and tb:
        rel = i.n_z_rms_g / c.n_z_rms_g - 1
        why = ("lower with ice: the iced lift curve is shallower" if rel < -0.005 and sec.lift_iced
               else "lower with ice" if rel < -0.005 else "higher with ice" if rel > 0.005
               else "unchanged by the ice")
        out.append(
            f"In {tb['intensity']} Dryden turbulence (MIL-F-8785C, {tb['regime']}: "
            f"sigma = {tb['sigma_m_s']:.2f} m/s, L = {tb['L_m']:.0f} m), flown with the same "
            f"gust history (seed {tb['seed']}) clean and after 3 min of ice, the load factor "
            f"varies by {c.n_z_rms_g:.3f} g RMS clean and {i.n_z_rms_g:.3f} g iced "
            f"({100 * rel:+.1f} %, {why}), the altitude by "
            f"{c.h_rms_m:.1f} m and {i.h_rms_m:.1f} m RMS.")
        sat = (f"iced, the trim throttle is already {i.throttle_initial:.2f}, and the speed "
               "hold, flying on the gusty airspeed, first reaches the limit (within "
               f"{THROTTLE_SATURATION_TOL:g} of full travel) at {_t(i.throttle_saturated_t_s)}"
               f", the run ending at {i.t_ice_final_min:.2f} min of ice"
               if i.throttle_saturated_t_s is not None
               else "")
        if sec.has_stall:
            d = i.stall_margin_min_deg - c.stall_margin_min_deg
            if abs(d) <= 0.005:
                head = (f"The smallest stall margin is {c.stall_margin_min_deg:.2f} deg clean "
                        "and iced")
            else:
                head = (f"The smallest stall margin {'falls' if d < 0 else 'rises'} from "
                        f"{c.stall_margin_min_deg:.2f} deg clean to "
                        f"{i.stall_margin_min_deg:.2f} deg iced")
            out.append(head + f" (peak alpha {c.alpha_max_deg:.2f} and {i.alpha_max_deg:.2f} "
                       "deg)" + (f"; {sat}" if sat else "") + ".")
        elif sat:
            out.append(sat[0].upper() + sat[1:] + ".")
    base = r.get("level_flight_icing")
    jam = r.get("elevator_jam_icing")
    if jam is not None:
        lab, t_f, ti = jam.failures[0] if jam.failures else ("", None, None)
        lo, hi = jam.elevator_deg["de_R"]
        s = (f"With the left elevator jammed at {ti:.2f} min of ice" if ti is not None else
             "With the left elevator jammed")
        s += (f" ({jam.elevator_deg['de_L'][0]:.2f} deg), the right half alone trims the "
              f"aircraft, between {lo:.2f} and {hi:.2f} deg; the run "
              + ("completes" if jam.completed else f"stops at {_t(jam.duration_s)}: "
                 f"{jam.stop_reason.split(' at t =')[0]}"))
        if base is not None:
            s += (f", against {_t(base.duration_s)} without the jam" if not base.completed
                  else ", as the run without the jam does")
        out.append(s + ".")
    eng = r.get("engine_failure_ice_2min")
    if eng is not None:
        lab, t_f, ti = eng.failures[0] if eng.failures else ("", None, None)
        tr = next((t for t in sec.trims if t.failure == lab), None)
        s = (f"The left engine fails at {ti:.2f} min of ice (t = {t_f:.0f} s)"
             if t_f is not None else "The left engine failure does not fire")
        if tr is not None and not tr.feasible:
            need = tr.required.get("throttle")
            s += (": no level one-engine trim exists then"
                  + (f" (the live engine would need throttle {need:.2f})" if need else ""))
            if tr.descent_deg is not None:
                s += (f", the shallowest steady descent at full throttle is "
                      f"{-tr.descent_deg:.1f} deg")
        elif tr is not None:
            s += (f": the one-engine trim needs {tr.values['throttle']:.2f} throttle, "
                  f"{tr.values['bank_deg']:.1f} deg of bank and {tr.values['rudder_deg']:.1f} "
                  "deg of rudder")
        lost = eng.V_initial_m_s - eng.V_min_m_s
        s += f". Holding altitude, the autopilot loses {lost:.0f} m/s of airspeed"
        s += (f" and the run stops at {_t(eng.duration_s)} ({eng.stop_reason.split(' at t =')[0]}"
              f"), {eng.duration_s - (t_f or 0):.0f} s after the failure"
              if not eng.completed else "")
        s += f"; the sideslip peaks at {eng.beta_max_deg:.1f} deg, the bank at "
        s += f"{eng.phi_max_deg:.1f} deg."
        out.append(s)
    return out
