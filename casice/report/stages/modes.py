"""Stage 4: modes and MIL-F-8785C handling qualities vs ice time (trim-based modal study)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .. import prose
from ..context import ReportContext, StageSkipped
from ..document import Section

__all__ = ["DAMPED_MODES", "ModesResult", "compute", "sentences", "summary",
           "worst_damping_mode", "write"]

#: Modes whose damping ratio is compared for "degrades most" (as the thesis).
DAMPED_MODES: tuple[str, ...] = ("short_period", "phugoid", "dutch_roll")


@dataclass(frozen=True)
class ModesResult:
    """The modal study from clean to the last trimmable ice time.

    Attributes
    ----------
    study : casice.analysis.modes_study.ModalStudy
    changes : list of dict
        :func:`~casice.analysis.modes_study.relative_changes` rows (clean -> last trimmable).
    step_s : float
        Ice-time step of the study [s].
    aircraft_class, category : str
    drag_iced : bool
        Whether the preset ices the drag.
    """

    study: Any
    changes: list[dict[str, Any]]
    step_s: float
    aircraft_class: str
    category: str
    drag_iced: bool

    @property
    def first(self) -> Any:
        """The clean point."""
        return self.study.feasible[0]

    @property
    def last(self) -> Any:
        """The last point where the requested trim exists."""
        return self.study.feasible[-1]

    def damping(self) -> dict[str, list[float | None]]:
        """Mode -> [clean, last] damping ratio, for the damped modes present."""
        rows = {r["mode"]: r for r in self.changes if r["parameter"] == "zeta"}
        return {m: [rows[m]["clean"], rows[m]["last"]] for m in DAMPED_MODES if m in rows}

    def levels(self) -> dict[str, list[int | None]]:
        """Mode -> [Level clean, Level last] of every graded mode."""
        a, b = self.first.levels, self.last.levels
        return {m: [a.get(m), b.get(m)] for m in dict.fromkeys([*a, *b])}

    def level_change_labels(self) -> list[str]:
        """"short period Level 1 -> 2" for each mode whose Level changes."""
        return [f"{m.replace('_', ' ')} Level {a} -> {b}" for m, (a, b) in self.levels().items()
                if a is not None and b is not None and a != b]


def compute(ctx: ReportContext) -> ModesResult:
    """Trim, linearize and grade at every step of ice time up to the loss of level trim."""
    from ...analysis.modes_study import modes_vs_ice, relative_changes

    h, V = ctx.condition
    step = 30.0 if ctx.quick else 10.0
    # the requested (level) trim only, up to its loss; the whole exposure is stage "exposure"
    study = modes_vs_ice(ctx.model, h, V, step_s=step, fallback="none",
                         aircraft_class=ctx.aircraft_class, category=ctx.category)
    if not study.feasible:
        raise StageSkipped("the condition cannot be trimmed even clean")
    from ..sensitivity import other_modes, other_name

    if other_name(ctx) is not None:
        ctx.log(f"   modes vs ice time on the {other_name(ctx)} icing data set")
        other_modes(ctx, step)
    return ModesResult(study, relative_changes(study), step, ctx.aircraft_class, ctx.category,
                       "drag" in ctx.model.icing.channels)


def sentences(ctx: ReportContext, r: ModesResult) -> dict[str, prose.Sentence]:
    """Grading basis, most degraded damping, the phugoid, Level changes, thesis agreement."""
    t = r.last.t_ice_min
    damp = r.damping()
    worst = prose.most_degraded(damp, t_ice_min=t)
    ph = damp.get("phugoid", [None, None])
    out = {
        "basis": prose.grading_basis(r.aircraft_class, r.category),
        "worst": worst,
        "phugoid": prose.phugoid_damping(ph[0], ph[1], t, r.drag_iced),
        "levels": prose.level_changes(r.levels(), t),
    }
    w = worst_damping_mode(damp)
    out["agrees_worst"] = prose.agrees_most_degraded(w, _rel(ph))
    out["agrees_levels"] = prose.agrees_level_drop(r.levels())
    other = other_study(ctx)
    if other is not None:
        name, st = other
        od = _damping_of(st)
        t_end = st.graded[-1].t_ice_min
        out["other_worst"] = prose.most_degraded(od, t_ice_min=t_end)
    return out


def other_study(ctx: ReportContext) -> tuple[str, Any] | None:
    """(name, whole-exposure modal study) on the other icing data set, if computed."""
    from ..sensitivity import other_name

    st = getattr(ctx, "cache", {}).get("other_icing.modes")  # ctx None: sentences alone
    return None if st is None or not st.graded else (str(other_name(ctx)), st)


def _damping_of(study: Any) -> dict[str, list[float | None]]:
    """Mode -> [clean, last graded] damping ratio of a modal study."""
    from ...analysis.modes_study import relative_changes

    rows = {r["mode"]: r for r in relative_changes(study, "graded") if r["parameter"] == "zeta"}
    return {m: [rows[m]["clean"], rows[m]["last"]] for m in DAMPED_MODES if m in rows}


def short_period_margins(r: ModesResult, point: Any) -> dict[str, Any]:
    """The short period's CAP and damping ratio at a point against their Level 1 bounds
    (MIL-F-8785C 3.2.2.1.1 and 3.2.2.1.2 for the study's class and category)."""
    from ...hq.grading import level_limits

    L = level_limits(r.aircraft_class, r.category, 1)
    sp = point.modes.get("short_period")
    return {"t_ice_min": point.t_ice_min, "cap": point.cap,
            "cap_bounds": [L.sp_cap.minimum, L.sp_cap.maximum],
            "zeta": None if sp is None else sp.zeta,
            "zeta_bounds": [L.sp_zeta.minimum, L.sp_zeta.maximum],
            "cap_clean": r.first.cap,
            "zeta_clean": r.first.modes["short_period"].zeta
            if "short_period" in r.first.modes else None}


def _rel(pair: list[float | None]) -> float | None:
    a, b = pair
    return None if a is None or b is None or a == 0 else (b - a) / abs(a)


def worst_damping_mode(damp: dict[str, list[float | None]]) -> str | None:
    """The mode whose damping ratio falls most (by more than 0.5 %), or None."""
    rel = {m: _rel(v) for m, v in damp.items()}
    rel = {m: v for m, v in rel.items() if v is not None and v < -0.005}
    return min(rel, key=lambda m: rel[m]) if rel else None


def write(ctx: ReportContext, r: ModesResult, sec: Section) -> None:
    """Tables, figures and the generated findings."""
    from ...analysis.modes_study import changes_tables, modes_csv
    from ...plots.modes import MODE_FIGURES, fig_cap_chart, fig_modal_vs_ice

    s = sentences(ctx, r)
    ctx.write_text("modes_vs_ice.csv", modes_csv(r.study))
    csv, md = changes_tables(r.study)
    ctx.write_text("relative_change.csv", csv)
    sec.p(f"At every {r.step_s:g} s of ice time, from clean to the last trimmable time, casice "
          "trims the aircraft, linearizes it exactly (AD Jacobians), splits the longitudinal and "
          "lateral 4x4 systems (coupling neglected, the thesis's eq. 77) and identifies the "
          "modes by the structure of their eigenvectors.", s["basis"], "Each figure shows the "
          "parameter with the Level 1/2/3 boundaries (left) and zoomed (right).")
    phugoid = [] if worst_damping_mode(r.damping()) == "phugoid" else [s["phugoid"]]
    sec.p("**Findings.**", s["worst"], *phugoid, s["levels"])
    other = other_study(ctx)
    if other is not None:
        sec.p(f"**The icing data set.** The same study on the {other[0]} data set is drawn grey "
              "in the figures.", s["other_worst"])
    from ..changes import changes_table

    sec.table(changes_table(r.changes, "last trimmable"))
    title = ctx.model.aircraft.title
    others = {f"{other[0]} icing data": other[1]} if other else None
    for key in MODE_FIGURES:
        ctx.figure(sec, fig_modal_vs_ice(r.study, key, title, others, ctx.t_held_from_min),
                   f"modes_{key}", key.replace("_", " ").capitalize() + " vs ice time"
                   + (f" (grey: the {other[0]} icing data set)" if other else ""))
    ctx.figure(sec, fig_cap_chart(r.study, title), "cap_chart",
               f"Short-period frequency vs n/alpha with the Category {r.category} CAP boundaries"
               " (Figure 77 analogue)")


def summary(ctx: ReportContext, r: ModesResult) -> dict[str, Any]:
    """``summary.json`` entry ``modes`` (compared with ``casice modes --json`` by the tests)."""
    s = sentences(ctx, r)
    damp = r.damping()
    w = worst_damping_mode(damp)
    worst_text = s["worst"].text
    if w != "phugoid" and "phugoid" in damp:
        worst_text += " " + s["phugoid"].text
    other = other_study(ctx)
    alt = None
    if other is not None:
        name, st = other
        od = _damping_of(st)
        alt = {"icing_model": name, "t_end_min": st.graded[-1].t_ice_min,
               "trim_kind_end": st.graded[-1].trim_kind, "damping": od,
               "dutch_roll": od.get("dutch_roll")}
    return {"modes": {
        "aircraft_class": r.aircraft_class, "category": r.category,
        "damping": damp, "other_icing": alt,
        "short_period_margins": short_period_margins(r, r.last),
        "t_last_trimmable_min": r.last.t_ice_min,
        "clean": r.first.to_dict(), "last": r.last.to_dict(),
        "most_degraded_damping": w,
        "most_degraded_relative_change": _rel(damp[w]) if w else None,
        "level_changes": r.level_change_labels(),
        "most_degraded_text": worst_text,
        "most_degraded_agrees": s["agrees_worst"].text,
        "level_changes_text": s["levels"].text,
        "level_change_agrees": s["agrees_levels"].text,
    }}
