"""Stage 9: which icing channel moves which mode (exact sensitivities, one channel at a time)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .. import prose
from ..context import ReportContext
from ..document import Section

__all__ = ["KEY_QUANTITIES", "AttributionStageResult", "compute", "sentences", "summary",
           "write"]

#: The modal quantities the section states a dominant channel for.
KEY_QUANTITIES: tuple[str, ...] = (
    "short_period.wn_rad_s", "short_period.zeta", "phugoid.zeta", "dutch_roll.wn_rad_s",
    "dutch_roll.zeta", "roll.tau_s", "spiral.real_1_s",
)


@dataclass(frozen=True)
class AttributionStageResult:
    """:class:`casice.analysis.attribution.AttributionStudy` at the default ice times (1, 3, 5
    min)."""

    study: Any

    @property
    def last(self) -> Any:
        """The attribution at the last ice time studied."""
        return self.study.results[-1]

    def rows(self) -> list[dict[str, Any]]:
        """Key quantities at the last ice time: clean, iced, actual change, first order per
        channel (at the study's primary evaluation point) and the one-at-a-time interaction."""
        from ...analysis.attribution import CHANNELS, QUANTITIES

        r = self.last
        q = {x.key: x for x in QUANTITIES}
        out = []
        for key in KEY_QUANTITIES:
            fo = r.first_order(key)
            out.append({"quantity": q[key].label, "unit": q[key].unit,
                        "clean": r.clean.values[key], "iced": r.iced.values[key],
                        "change": r.actual(key), **{c: fo[c] for c in CHANNELS},
                        "interaction": r.interaction(key)})
        return out


def compute(ctx: ReportContext) -> AttributionStageResult:
    """Attribute the clean-to-iced change at 1, 3 and 5 min at the reference condition."""
    from ...analysis.attribution import attribute

    h, V = ctx.condition
    return AttributionStageResult(attribute(ctx.model, altitude_m=h, speed_m_s=V))


def sentences(ctx: ReportContext, r: AttributionStageResult) -> dict[str, prose.Sentence]:
    """The dominant channel of each key quantity at the last ice time."""
    from ...analysis.attribution import QUANTITIES

    q = {x.key: x for x in QUANTITIES}
    last = r.last
    return {key: prose.dominant_channel(f"the {q[key].label}", last.first_order(key),
                                        last.actual(key), last.t_ice_min, q[key].unit)
            for key in KEY_QUANTITIES}


def write(ctx: ReportContext, r: AttributionStageResult, sec: Section) -> None:
    """The condition, the dominant channels, a compact table, the bar chart, full tables in
    ``data/``."""
    from ...analysis.attribution import CHANNELS
    from ...io.tables import markdown_table
    from ...plots.attribution import fig_attribution

    s = sentences(ctx, r)
    last = r.last
    ctx.write_text("attribution.csv", r.study.to_csv())
    ctx.write_text("attribution_factors.csv", r.study.to_csv("factors"))
    ctx.write_text("attribution.md", r.study.to_markdown())
    sec.p("The change of every mode from clean to iced is split over the icing channels two "
          "ways (`casice/attribution.py`, docs/attribution.md): the exact first-order "
          "sensitivities of the eigenvalues to each icing factor, with the trim shift, summed "
          "per channel, and one channel at a time, re-trimmed (the remainder is the channels' "
          "interaction). Every variant flies the same path: " + last.describe_condition() + ".",
          *s.values())
    if last.flight_condition != "level":
        mo = ctx.results.get("modes")
        lv = None
        if mo is not None and "phugoid" in mo.first.modes:
            lv = mo.first.modes["phugoid"].zeta
        here = last.clean.values.get("phugoid.zeta")
        import math

        path = f"the {last.flight_condition} at {math.degrees(last.gamma_rad):.2f} deg"
        sec.p(prose.other_path("Every variant of this section", path,
                               "the phugoid damping ratio", here, lv,
                               "the modes section's clean point"))
    sec.table(markdown_table(r.rows(), ["quantity", "unit", "clean", "iced", "change",
                                        *CHANNELS, "interaction"],
                             ["quantity", "unit", "clean", "iced", "change", *CHANNELS,
                              "interaction"], 3))
    ctx.figure(sec, fig_attribution(r.study), "attribution",
               "Change of each modal parameter by icing channel, at each ice time")
    sec.p("The full tables, at every ice time, with the first-order error and the "
          "one-at-a-time split, are in `data/attribution.md` and `data/attribution.csv`.")


def summary(ctx: ReportContext, r: AttributionStageResult) -> dict[str, Any]:
    """``summary.json`` entry ``attribution``: the key quantities at the last ice time."""
    last = r.last
    return {"attribution": {"t_ice_min": last.t_ice_min,
                            "flight_condition": last.flight_condition,
                            "rows": r.rows()}}
