"""Stage 2: stability and control derivatives three ways at the clean trim (thesis Table 2)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .. import prose
from ..context import ReportContext
from ..document import Section

__all__ = ["DerivativesResult", "compute", "sentences", "summary", "write"]


@dataclass(frozen=True)
class DerivativesResult:
    """The derivative table at the clean trim and how the three methods compare.

    Attributes
    ----------
    table : casice.linear.derivatives.DerivativeTable
    altitude_m, speed_m_s : float
        The trim condition [m], [m/s].
    direct_max_rel, direct_worst : float or None, str
        Largest relative difference [-] between AD and the data file over the derivatives the
        model uses directly, and which one.
    gradient_max_rel, gradient_worst : float or None, str
        Largest relative error [-] of the one-sided gradient against AD, and which one.
    n_direct : int
        Number of derivatives used directly.
    """

    table: Any
    altitude_m: float
    speed_m_s: float
    direct_max_rel: float | None
    direct_worst: str
    gradient_max_rel: float | None
    gradient_worst: str
    n_direct: int


def _rel(a: float, b: float) -> float:
    """Relative difference with an absolute floor of 1e-9 (as the derivative table)."""
    return abs(a - b) / max(abs(b), 1e-9)


def compute(ctx: ReportContext) -> DerivativesResult:
    """Trim clean at the reference condition and tabulate the derivatives."""
    from ...linear.derivatives import derivative_table
    from ...trimming.api import trim

    h, V = ctx.condition
    tab = derivative_table(ctx.model, trim(ctx.model, h, V, 0.0))
    direct = [r for r in tab.rows if r.note.startswith("direct")]
    d = max(direct, key=lambda r: _rel(r.ad, r.lookup), default=None)
    g = max(tab.rows, key=lambda r: _rel(r.gradient, r.ad), default=None)
    return DerivativesResult(
        tab, h, V, _rel(d.ad, d.lookup) if d else None, d.name if d else "",
        _rel(g.gradient, g.ad) if g else None, g.name if g else "", len(direct))


def sentences(ctx: ReportContext, r: DerivativesResult) -> dict[str, prose.Sentence]:
    """AD vs the data file (direct derivatives) and the gradient method vs AD."""
    return {
        "direct": prose.agreement(f"AD and the data file, for the {r.n_direct} derivatives the "
                                  "model uses directly,", r.direct_max_rel, 1e-6,
                                  f"({r.direct_worst})" if r.direct_worst else ""),
        "gradient": prose.agreement("The one-sided gradient and AD", r.gradient_max_rel, 0.01,
                                    f"({r.gradient_worst})" if r.gradient_worst else ""),
    }


def write(ctx: ReportContext, r: DerivativesResult, sec: Section) -> None:
    """The table, its CSV and the generated comparison."""
    s = sentences(ctx, r)
    tables = (", the polar and the stall tables" if ctx.model.alpha_stall_rad(0.0) is not None
              else " and the polar")
    ctx.write_text("derivatives_clean.csv", r.table.to_csv())
    sec.p(f"At the clean trim ({r.altitude_m:g} m, {r.speed_m_s:g} m/s) the non-dimensional "
          "stability and control derivatives are computed three ways (the thesis's Table 2): "
          "from the aircraft data (the 'lookup table'), by automatic differentiation of the "
          "model's aerodynamic coefficients (exact), and by the thesis's one-sided gradient "
          "method (steps of 0.0017 rad for angles, rates and controls and 0.0017 V for the "
          "speed; the thesis keeps only the control step).", s["direct"], s["gradient"],
          f"Derivatives such as CZ_alpha emerge from the lift curve{tables}, as the note "
          "column says. Per-side elevator derivatives carry half of the "
          "file's value (the surfaces are split, as in the thesis).")
    sec.table(r.table.to_markdown())
    chk = ctx.model.aircraft.check_derivatives
    if chk:
        sec.p("The source also tabulates derivatives that casice does not use because they "
              "emerge from the nonlinear model (they depend on the flight condition): "
              + ", ".join(f"{k} = {v:g}" for k, v in chk.items()) + ". The 'lookup' column "
              "above gives, for those, the value implied by the model's own data at this "
              "condition; docs/model.md explains each difference.")


def summary(ctx: ReportContext, r: DerivativesResult) -> dict[str, Any]:
    """``summary.json`` entry ``derivatives``."""
    return {"derivatives": {"t_ice_min": 0.0, "rows": len(r.table.names),
                            "direct_max_rel_diff": r.direct_max_rel,
                            "gradient_max_rel_error": r.gradient_max_rel,
                            "gradient_worst": r.gradient_worst}}
