"""Stage 7: the clean modes beside the TU Delft textbook 4x4 models and the flight test."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .. import prose
from ..context import ReportContext, StageSkipped
from ..document import Section

__all__ = ["TextbookResult", "compute", "sentences", "summary", "write"]


@dataclass(frozen=True)
class TextbookResult:
    """:class:`casice.analysis.textbook.NominalModes` at the reference condition, clean."""

    nominal: Any

    def worst(self, column: str) -> tuple[float | None, str]:
        """Largest |relative difference| of a column against the exact modes, and where."""
        ag = self.nominal.agreement("exact", column)
        best: tuple[float | None, str] = (None, "")
        for mode, d in ag.items():
            for k, v in d.items():
                if best[0] is None or abs(v) > best[0]:
                    best = (abs(v), f"({prose.mode_label(mode)} {k.split('_')[0]})")
        return best


def compute(ctx: ReportContext) -> TextbookResult:
    """Clean modes: exact, textbook with casice's and with the handout's derivatives."""
    from ...analysis.textbook import nominal_modes

    if ctx.model.aircraft.name != "citation2":
        raise StageSkipped("the TU Delft textbook models and the flight-test data are those of "
                           f"the Citation II, not of the {ctx.model.aircraft.title}")
    h, V = ctx.condition
    return TextbookResult(nominal_modes(ctx.model, h, V))


def sentences(ctx: ReportContext, r: TextbookResult) -> dict[str, prose.Sentence]:
    """Agreement with the two textbook models; casice against each flight-test value."""
    em, em_where = r.worst("textbook_emergent")
    ho, ho_where = r.worst("textbook_handout")
    out = {
        "emergent": prose.agreement("The exact linearization and the textbook 4x4 models fed "
                                    "with casice's own (AD) derivatives", em, 1e-6, em_where),
        "handout": prose.agreement("The exact linearization and the textbook models fed with "
                                   "the handout's derivatives", ho, 0.01, ho_where),
    }
    for i, row in enumerate(r.nominal.flight_test):
        q, _, unit = row["quantity"].partition(" [")
        meas, cas = row["measured"], row["casice"]
        name = f"the {prose.mode_label(row['mode'])} {q}"
        if meas is not None and cas is not None and meas < 0 and cas < 0:
            # a divergent mode's negative time constant: compare how fast it diverges
            meas, cas, name = -meas, -cas, f"{name} (magnitude: the time to e-fold)"
        out[f"flight_{i}"] = prose.compare(
            name, meas, cas, unit.rstrip("]"), higher_is="higher",
            when="in casice (at the flight's condition) than in the flight test")
    return out


def write(ctx: ReportContext, r: TextbookResult, sec: Section) -> None:
    """The nominal-modes tables and the generated comparisons."""
    s = sentences(ctx, r)
    sec.p("The clean modes of the exact linearization beside the TU Delft lecture-notes "
          "symmetric and asymmetric 4x4 models (`casice/textbook.py`), fed once with "
          "casice's own AD derivatives (`textbook_emergent`) and once with the handout's "
          "derivative file (`textbook_handout`, `textbook_handout_K` with its K values as "
          "stability-axis values), and the Citation II flight-test eigenmotions.",
          s["emergent"], s["handout"])
    sec.markdown(r.nominal.to_markdown())
    sec.p("**Against the flight test.**", *[s[k] for k in s if k.startswith("flight_")])
    ctx.write_text("nominal_modes.md", r.nominal.to_markdown())


def summary(ctx: ReportContext, r: TextbookResult) -> dict[str, Any]:
    """``summary.json`` entry ``textbook``."""
    em, _ = r.worst("textbook_emergent")
    ho, _ = r.worst("textbook_handout")
    return {"textbook": {"condition": r.nominal.condition,
                         "max_rel_diff_emergent": em, "max_rel_diff_handout": ho,
                         "flight_test": r.nominal.flight_test}}
