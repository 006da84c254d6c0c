"""Stage 6: casice's results point by point against the thesis's findings."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .. import prose
from ..context import ReportContext
from ..document import Section

__all__ = ["ComparisonResult", "ComparisonRow", "compute", "summary", "write"]


@dataclass(frozen=True)
class ComparisonRow:
    """One thesis finding, casice's result and whether they agree (both generated)."""

    thesis: str
    casice: tuple[prose.Sentence, ...]
    agrees: prose.Sentence


@dataclass(frozen=True)
class ComparisonResult:
    """The rows of the comparison table (empty if the earlier stages did not run), and the
    numbers that explain each disagreement (``why``: "phugoid", "short_period")."""

    rows: tuple[ComparisonRow, ...]
    why: dict[str, dict[str, Any]] = field(default_factory=dict)


def _why(ctx: ReportContext) -> dict[str, dict[str, Any]]:
    """The thesis-method and attribution numbers behind the phugoid and short-period
    differences."""
    import numpy as np

    from . import modes as modes_stage

    out: dict[str, dict[str, Any]] = {}
    mo, tm, at = (ctx.results.get(k) for k in ("modes", "thesis_method", "attribution"))
    if mo is None:
        return out
    t_last = mo.last.t_ice_min
    ph = mo.damping().get("phugoid")
    frozen = None
    if tm is not None and "thesis_frozen_XV" in tm.comparison.methods:
        t, v = tm.comparison.series("thesis_frozen_XV", "phugoid", "zeta")
        ok = np.isfinite(v) & (t <= t_last + 1e-6)
        if ok.sum() >= 2 and v[ok][0] != 0:
            frozen = float((v[ok][-1] - v[ok][0]) / abs(v[ok][0]))
    drag = total = t_at = path = None
    if at is not None:
        row = next((r for r in at.rows() if r["quantity"] == "phugoid damping ratio"), None)
        if row is not None:
            drag, total = row.get("drag"), row.get("change")
            t_at, path = at.last.t_ice_min, at.last.flight_condition
    if ph is not None:
        out["phugoid"] = {"exact_change": modes_stage._rel(ph), "frozen_change": frozen,
                          "drag_share": drag, "total_change": total, "t_ice_min": t_at,
                          "path": path, "t_last_min": t_last}
    out["short_period"] = modes_stage.short_period_margins(mo, mo.last)
    return out


def compute(ctx: ReportContext) -> ComparisonResult:
    """Collect the findings of the trim, modes and scenarios stages that ran."""
    from . import modes as modes_stage
    from . import scenarios as scen_stage
    from . import trim as trim_stage

    rows = []
    tr = ctx.results.get("trim")
    if tr is not None:
        rows.append(ComparisonRow(
            "Level flight cannot be maintained after about 3 min: the throttle saturates",
            (trim_stage.sentences(ctx, tr)["loss"],),
            prose.agrees_trim_loss(tr.t_trim_lost_min, tr.binding)))
    mo = ctx.results.get("modes")
    if mo is not None:
        s = modes_stage.sentences(ctx, mo)
        ph_worst = modes_stage.worst_damping_mode(mo.damping()) == "phugoid"
        worst = (s["worst"],) if ph_worst else (s["worst"], s["phugoid"])
        rows.append(ComparisonRow("Phugoid and Dutch roll damping degrade most", worst,
                                  s["agrees_worst"]))
        rows.append(ComparisonRow("The short period drops one Level", (s["levels"],),
                                  s["agrees_levels"]))
    sc = ctx.results.get("scenarios")
    if sc is not None and "level_flight_icing" in sc.results:
        s = scen_stage.sentences(ctx, sc)
        rows.append(ComparisonRow("Holding level flight, the throttle saturates; then speed and "
                                  "altitude are lost towards the stall", (s["level_flight"],),
                                  s["agrees_level_flight"]))
    return ComparisonResult(tuple(rows), _why(ctx))


def write(ctx: ReportContext, r: ComparisonResult, sec: Section) -> None:
    """The comparison table."""
    from ...io.tables import markdown_table

    sec.p("Point by point against the thesis's findings (which used 'all' channels with control "
          "icing). Differences are expected: casice flies the public "
          f"{ctx.model.aircraft.title} data set instead of the WVU business-jet model, and the "
          "lift and drag regressions of the thesis (its eq. 97-98) are lost, so kL and kD are "
          "reconstructed from public iced-airfoil data (docs/model.md). This report: "
          f"{ctx.model.describe()}.")
    if r.rows:
        rows = [{"thesis": x.thesis, "casice": " ".join(c.text for c in x.casice),
                 "agrees": x.agrees.text} for x in r.rows]
        sec.table(markdown_table(rows, ["thesis", "casice", "agrees"],
                                 ["thesis finding", "casice result", "agrees"]),
                  [s for x in r.rows for s in (*x.casice, x.agrees)])
    else:
        sec.p("No stage results to compare (the earlier stages did not run).")
    for x in r.rows:
        if x.agrees.text == "yes":
            continue
        which = ("phugoid" if x.thesis.startswith("Phugoid") else
                 "short_period" if "short period" in x.thesis else None)
        if which is None or which not in r.why:
            continue
        sec.p(f"**Why not: {x.thesis.lower()}.**", prose.thesis_why(which, r.why[which]))


def summary(ctx: ReportContext, r: ComparisonResult) -> dict[str, Any]:
    """``summary.json`` entry ``comparison``: the table's rows with their sentences."""
    return {"comparison": [{"thesis": x.thesis, "casice": [c.to_dict() for c in x.casice],
                            "agrees": x.agrees.to_dict()} for x in r.rows],
            "comparison_why": r.why}
