"""Stage 12: during the encounter — live margins, iced-stall protection, the optimal escape
(casice.analysis.encounter, docs/protection.md)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from .. import prose
from ..context import ReportContext, StageSkipped
from ..document import Section

__all__ = ["EncounterResult", "compute", "summary", "write"]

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


@dataclass(frozen=True)
class EncounterResult:
    """The stage's :class:`casice.analysis.encounter.EncounterSection`."""

    section: Any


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
    return EncounterResult(sec)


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
    return {"encounter": out}
