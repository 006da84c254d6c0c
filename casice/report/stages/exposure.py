"""Stage 6: the modes over the whole exposure, past the loss of level trim, and online.

Where level flight is lost the modal study continues on its declared fallback (the
full-throttle descent at the same speed, :mod:`casice.analysis.modes_study`) to the model's last ice
time; every point is labelled with its trim kind, and every finding names the window it holds
for. The online (trim-free) modes along the simulated scenarios are graded the same way.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from .. import prose
from ..context import ReportContext, StageSkipped
from ..document import Section
from .modes import DAMPED_MODES

__all__ = ["ExposureResult", "OnlineGrading", "compute", "sentences", "summary", "write"]

#: Modal figures of the whole-exposure study (keys of casice.plots.modes.MODE_FIGURES).
FIGURES: tuple[str, ...] = ("short_period_frequency", "phugoid_damping", "dutch_roll_damping",
                            "spiral_eigenvalue")
_MODES = ("short_period", "phugoid", "dutch_roll", "roll", "spiral")


@dataclass(frozen=True)
class OnlineGrading:
    """MIL-F-8785C levels of the online modes along one simulated run.

    Attributes
    ----------
    scenario, title : str
    windows : list of dict
        The run's online window (:class:`casice.analysis.modes_study.Window` records).
    t_s, t_ice_min : tuple of float
        Simulated time [s] and ice time [min] of each linearization.
    levels : dict
        Mode -> Level at each linearization (None: not graded there).
    stop_reason : str
    """

    scenario: str
    title: str
    windows: list[dict[str, Any]]
    t_s: tuple[float, ...]
    t_ice_min: tuple[float, ...]
    levels: dict[str, list[int | None]]
    stop_reason: str

    def worst(self) -> dict[str, int | None]:
        """Worst Level of each mode along the run."""
        return {m: max((v for v in lv if v is not None), default=None)
                for m, lv in self.levels.items()}


@dataclass(frozen=True)
class ExposureResult:
    """The whole-exposure modal study and the graded online modes.

    Attributes
    ----------
    study : casice.analysis.modes_study.ModalStudy
        From clean to the model's last ice time, fallback points included.
    windows : list of dict
        The study's windows (requested trim, fallback, no trim).
    changes : list of dict
        :func:`casice.analysis.modes_study.relative_changes` from clean to the last graded point.
    online : list of OnlineGrading
        One per simulated run with online modes (live ice counter).
    step_s : float
        Ice-time step of the study [s].
    """

    study: Any
    windows: list[dict[str, Any]]
    changes: list[dict[str, Any]]
    online: list[OnlineGrading]
    step_s: float

    @property
    def last(self) -> Any:
        """The last graded point of the study (the end of the exposure)."""
        return self.study.graded[-1]

    def damping(self) -> dict[str, list[float | None]]:
        """Clean and last damping ratio [-] of each damped mode."""
        rows = {r["mode"]: r for r in self.changes if r["parameter"] == "zeta"}
        return {m: [rows[m]["clean"], rows[m]["last"]] for m in DAMPED_MODES if m in rows}

    def timeline(self) -> tuple[list[float], dict[str, list[int | None]]]:
        """Ice times [min] of the graded points and each mode's Level there."""
        pts = self.study.graded
        return ([p.t_ice_min for p in pts],
                {m: [p.levels.get(m) for p in pts] for m in _MODES
                 if any(m in p.levels for p in pts)})


def _window_label(windows: list[dict[str, Any]]) -> str:
    return "; ".join(f"{w['label']} {w['t_start_min']:.3g}-{w['t_end_min']:.3g} min"
                     for w in windows)


def compute(ctx: ReportContext) -> ExposureResult:
    """The modal study on the fallback trim to the model's last ice time; online grading."""
    from ...analysis.modes_study import exposure_windows, modes_vs_ice, relative_changes

    h, V = ctx.condition
    step = 30.0 if ctx.quick else 10.0
    study = modes_vs_ice(ctx.model, h, V, step_s=step, aircraft_class=ctx.aircraft_class,
                         category=ctx.category)
    if not study.graded:
        raise StageSkipped("no point of the exposure can be trimmed, level or on the fallback")
    wins = [asdict(w) for w in exposure_windows(study)]
    online = []
    sc = ctx.results.get("scenarios")
    for name, res in (sc.results.items() if sc is not None else ()):
        if len(res.modal) < 2 or res.scenario.ice_counter != "live":
            continue
        recs = res.modal
        levels = {m: [r.levels.get(m) for r in recs] for m in _MODES
                  if any(m in r.levels for r in recs)}
        online.append(OnlineGrading(name, res.scenario.title,
                                    [asdict(w) for w in exposure_windows(None, res)],
                                    tuple(r.t_s for r in recs), tuple(r.t_ice_min for r in recs),
                                    levels, res.stop_reason))
    return ExposureResult(study, wins, relative_changes(study, "graded"), online, step)


def sentences(ctx: ReportContext, r: ExposureResult) -> dict[str, prose.Sentence]:
    """Windows, most degraded damping over the whole exposure, Level timelines."""
    xs, lv = r.timeline()
    t = r.last.t_ice_min
    out = {
        "windows": prose.windows(r.windows),
        "worst": prose.most_degraded(r.damping(), t_ice_min=t,
                                     window=_window_label(r.windows)),
        "levels": prose.level_timeline("the whole-exposure study", xs, lv),
    }
    for g in r.online:
        out[f"online_window_{g.scenario}"] = prose.windows(g.windows, f"the {g.scenario} run")
        out[f"online_levels_{g.scenario}"] = prose.level_timeline(
            f"the online modes of {g.scenario}", list(g.t_s), g.levels, "simulated time", "s")
    return out


def write(ctx: ReportContext, r: ExposureResult, sec: Section) -> None:
    """Windows table, changes over the whole exposure, figures, graded online modes."""
    from ...analysis.modes_study import changes_tables, fallback_label, modes_csv
    from ...io.tables import markdown_table
    from ...plots.modes import fig_modal_vs_ice

    s = sentences(ctx, r)
    ctx.write_text("modes_whole_exposure.csv", modes_csv(r.study))
    csv, md = changes_tables(r.study, "graded")
    ctx.write_text("relative_change_whole_exposure.csv", csv)
    fb = fallback_label(r.study.condition.get("fallback"))
    sec.p(f"Past the loss of level trim the modal study continues on a declared fallback, the "
          f"{fb} (the shallowest steady descent at full throttle and the same speed), every "
          f"{r.step_s:g} s of ice time up to the model's last ice time; every point is labelled "
          "with its trim kind (`trim_kind` in `data/modes_whole_exposure.csv`) and every "
          "finding below names its window.", s["windows"])
    wrows = [{"part": w["part"], "label": w["label"], "from": w["t_start_min"],
              "to": w["t_end_min"], "ends": w["end_reason"] or "",
              "gamma": (f"{w['gamma_deg_range'][0]:.2f} to {w['gamma_deg_range'][1]:.2f}"
                        if w.get("gamma_deg_range") else ""), "points": w["n_points"]}
             for w in r.windows]
    sec.table(markdown_table(wrows, None, ["part", "trim", "from [min]", "to [min]",
                                           "ends at", "flight-path angle [deg]", "points"]))
    sec.p("**Findings over the whole exposure.**", s["worst"], s["levels"])
    if ctx.t_held_from_min is not None:
        sec.p(f"Two modelling devices shape these results, not physics: past "
              f"{ctx.t_held_from_min:g} min the icing data end and every effect is held at its "
              f"{ctx.t_held_from_min:g}-min value (shaded in the figures), so what changes there "
              f"comes from the flight path alone; and the {fb} is a declared way to keep a trim "
              "to grade where level flight no longer exists, not what a crew would fly.")
    from ..changes import changes_table
    from .modes import other_study

    sec.table(changes_table(r.changes, "last graded"))
    title = ctx.model.aircraft.title
    other = other_study(ctx)
    others = {f"{other[0]} icing data": other[1]} if other else None
    for key in FIGURES:
        ctx.figure(sec, fig_modal_vs_ice(r.study, key, title, others, ctx.t_held_from_min),
                   f"exposure_{key}", key.replace("_", " ").capitalize() + " over the whole "
                   f"exposure (hollow squares: {fb}"
                   + (f"; grey: the {other[0]} icing data set" if other else "") + ")")
    if r.online:
        sec.h3("Online modes along the scenarios, graded")
        sec.p(f"Along each simulated run with live ice the modes from the Jacobian at the "
              f"simulated state (no trim) are graded like the trim-based points (Class "
              f"{ctx.aircraft_class}, Category {ctx.category}).")
        rows = []
        for g in r.online:
            w = g.worst()
            rows.append({"scenario": g.scenario,
                         "ice time [min]": f"{min(g.t_ice_min):.2f}-{max(g.t_ice_min):.2f}",
                         "linearizations": len(g.t_s), "end": g.stop_reason.split(":")[0],
                         **{m.replace("_", " "): w.get(m) for m in _MODES}})
        sec.table(markdown_table(rows, None, ["scenario", "ice time [min]", "linearizations",
                                              "end", *[f"worst Level {m.replace('_', ' ')}"
                                                       for m in _MODES]]))
        sec.p(*[x for g in r.online for x in (s[f"online_window_{g.scenario}"],
                                              s[f"online_levels_{g.scenario}"])])
        ctx.write_csv("online_levels.csv", [
            {"scenario": g.scenario, "t_s": t, "t_ice_min": ti,
             **{f"level.{m}": g.levels[m][i] for m in g.levels}}
            for g in r.online for i, (t, ti) in enumerate(zip(g.t_s, g.t_ice_min, strict=True))])


def summary(ctx: ReportContext, r: ExposureResult) -> dict[str, Any]:
    """``summary.json`` entry ``exposure``."""
    s = sentences(ctx, r)
    from .modes import worst_damping_mode

    xs, lv = r.timeline()
    return {"exposure": {
        "windows": r.windows, "windows_text": s["windows"].text,
        "damping": r.damping(), "most_degraded_damping": worst_damping_mode(r.damping()),
        "worst_levels": {m: max((v for v in vals if v is not None), default=None)
                         for m, vals in lv.items()},
        "t_last_graded_min": r.last.t_ice_min, "trim_kind_last": r.last.trim_kind,
        "last": r.last.to_dict(),
        "most_degraded_text": s["worst"].text, "levels_text": s["levels"].text,
        "online": {g.scenario: {"windows": g.windows, "worst_levels": g.worst(),
                                "stop_reason": g.stop_reason} for g in r.online},
    }}
