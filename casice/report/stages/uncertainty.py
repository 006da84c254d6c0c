"""Stage 11: what the icing answer is worth when the icing factors are uncertain
(casice.analysis.uq)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .. import prose
from ..context import ReportContext
from ..document import Section

__all__ = ["UncertaintyResult", "compute", "summary", "write"]

#: Monte Carlo aircraft in the report's study (the full ``casice uq --n 2000`` is a command of
#: its own: about 150 s here): a quick report uses 64, a full one 256.
N_QUICK, N_FULL = 64, 256


_CAPTIONS = {
    "t_loss": "Distribution of the time in icing at which level flight is lost, over the sampled "
              "icing models (the nominal model marked).",
    "levels": "Probability of each mode at MIL-F-8785C Level 1, 2, 3 vs time in icing.",
    "bands": "Quantile bands of the modal parameters vs time in icing (nominal model dashed).",
    "sobol": "Sobol first-order and total indices of the loss-of-trim time and of the "
             "Dutch-roll and phugoid damping at 3 and 5 min, with confidence intervals.",
    "convergence": "Convergence of the estimates with the number of sampled aircraft, with "
                   "95 % intervals.",
}


@dataclass(frozen=True)
class UncertaintyResult:
    """The report's uncertainty study (:class:`casice.analysis.uq.UQSection`)."""

    section: Any


def compute(ctx: ReportContext) -> UncertaintyResult:
    """A small Monte Carlo and Sobol study, serial in this process (numpy and scipy only: no
    Dask, no SALib)."""
    from ...analysis.uq import report_section

    sec = report_section(ctx.model, quick=True, out_dir=ctx.figures_dir / "uq",
                         n=N_QUICK if ctx.quick else N_FULL, workers=0)
    return UncertaintyResult(sec)


def write(ctx: ReportContext, r: UncertaintyResult, sec: Section) -> None:
    """The generated findings, the figures and the study's tables."""
    s = r.section
    n = s.result.n
    sec.p(f"The icing factors are a reconstruction, known to tens of percent. A Monte Carlo of "
          f"{n} aircraft and a Sobol design over the distributions of "
          "`casice/data/uq/default.toml` (docs/uq.md) trim, linearize and grade each; "
          "`casice uq --n 2000` runs the full study, on Dask when asked.")
    numbers = s.result.sentence_numbers()
    sec.p(*(prose.uncertainty(numbers, i) for i in range(len(s.sentences))))
    for name, path in s.figures.items():
        sec.fig(f"figures/uq/{path.name}", _CAPTIONS.get(name, name.replace("_", " ")),
                path.read_bytes())
    sec.markdown(s.markdown)


def summary(ctx: ReportContext, r: UncertaintyResult) -> dict[str, Any]:
    """The study's headline numbers."""
    res = r.section.result
    return {"uncertainty": {"n": res.n, **{k: list(v) for k, v in res.headline().items()}}}
