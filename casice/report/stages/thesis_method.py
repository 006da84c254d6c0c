"""Stage 8: the thesis's linearization method beside the exact one, vs ice time."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .. import prose
from ..context import ReportContext, StageSkipped
from ..document import Section

__all__ = ["ThesisMethodResult", "compute", "sentences", "summary", "write"]

_PARAMS = (("short_period", "wn_rad_s"), ("short_period", "zeta"), ("phugoid", "wn_rad_s"),
           ("phugoid", "zeta"), ("dutch_roll", "wn_rad_s"), ("dutch_roll", "zeta"),
           ("roll", "tau_s"), ("spiral", "tau_s"))


@dataclass(frozen=True)
class ThesisMethodResult:
    """:class:`casice.linear.small_perturbation.MethodComparison` and the ice times of its table.

    Attributes
    ----------
    comparison : MethodComparison
    table_times_min : tuple of float
        Ice times [min] shown in the side-by-side tables (the comparison has more): whole
        minutes up to the end of the icing data, the loss of level trim and the last.
    """

    comparison: Any
    table_times_min: tuple[float, ...]

    def max_difference(self, method: str) -> tuple[float | None, str]:
        """Largest relative difference of a method from the exact linearization over all
        graded points (wn, zeta, tau of every mode), and where (mode, parameter, ice time)."""
        import numpy as np

        cmp = self.comparison
        best: tuple[float | None, str] = (None, "")
        for mode, attr in _PARAMS:
            t, ex = cmp.series("exact", mode, attr, identified_only=True)
            _, va = cmp.series(method, mode, attr, identified_only=True)
            ok = np.isfinite(ex) & np.isfinite(va) & (ex != 0)
            if not ok.any():
                continue
            d = np.abs(va[ok] - ex[ok]) / np.abs(ex[ok])
            i = int(np.argmax(d))
            if best[0] is None or d[i] > best[0]:
                best = (float(d[i]), f"({prose.mode_label(mode)} {attr.split('_')[0]} at "
                                     f"{t[ok][i]:.3g} min)")
        return best


def compute(ctx: ReportContext) -> ThesisMethodResult:
    """The exact and small-perturbation methods every 30 s (quick: 1 min) of ice time."""
    from ...linear.small_perturbation import DEFAULT_VARIANTS, compare_methods
    from ...trimming.api import max_exposure

    m = ctx.model
    h, V = ctx.condition
    tr = ctx.results.get("trim")
    t_lost = (tr.t_trim_lost_min if tr is not None else
              max_exposure(m, altitude_m=h, speed_m_s=V).t_max_min)
    t_end = m.t_model_max_min
    step = 1.0 if ctx.quick else 0.5
    n = int(math.floor(t_end / step + 1e-9))
    times = [round(i * step, 10) for i in range(n + 1)]
    if t_lost is not None and 0.0 < t_lost < t_end:
        times = sorted({*times, round(t_lost, 6)})
    cmp = compare_methods(m, times, DEFAULT_VARIANTS, altitude_m=h, speed_m_s=V,
                          aircraft_class=ctx.aircraft_class, category=ctx.category)
    if not any(p.graded for p in cmp.of("exact")):
        raise StageSkipped("no ice time can be trimmed, so no method can be compared")
    # whole minutes while the icing data last (the effects are held beyond), the loss of
    # level trim and the end
    t_sev = min(m.t_severe_min, t_end)
    whole = [float(t) for t in range(int(t_sev) + 1)] + [t_end]
    show = sorted({t for t in times if any(abs(t - w) < 1e-9 for w in whole)}
                  | ({round(t_lost, 6)} if t_lost is not None and 0 < t_lost < t_end else set()))
    return ThesisMethodResult(cmp, tuple(show))


def sentences(ctx: ReportContext, r: ThesisMethodResult) -> dict[str, prose.Sentence]:
    """Check of the complete form, the thesis pipeline's distance from exact, the findings."""
    cmp = r.comparison
    ef, ef_where = r.max_difference("exact_form")
    th, th_where = r.max_difference("thesis")
    out = {
        "exact_form": prose.agreement("The complete small-perturbation form with AD "
                                      "derivatives (`exact_form`) and the exact linearization",
                                      ef, 1e-6, ef_where),
        "thesis": prose.agreement("The thesis pipeline (`thesis`: gradient derivatives in the "
                                  "textbook form) and the exact linearization", th, 0.01,
                                  th_where),
    }
    for last in ("requested", "graded"):
        worst = {k: v[0] for k, v in cmp.most_degraded_damping(last).items()}
        if not worst:
            continue
        pts = [p for p in cmp.of("exact") if p.graded and (last == "graded" or p.feasible)]
        finding = ("the {} damping ratio degrades most from clean to "
                   f"{pts[-1].t_ice_min:.3g} min" if pts else "the {} damping ratio degrades "
                   "most")
        out[f"worst_{last}"] = prose.consensus(finding, worst, "exact")
    return out


def write(ctx: ReportContext, r: ThesisMethodResult, sec: Section) -> None:
    """Side-by-side tables (whole minutes and the loss of trim), trends, figure."""
    from ...plots.thesis_method import fig_methods_vs_ice

    cmp = r.comparison
    s = sentences(ctx, r)
    ctx.write_text("thesis_method_side_by_side.csv", cmp.to_csv())
    sec.p("The thesis linearized in two steps: one-sided gradient derivatives, put into the "
          "textbook small-perturbation equations (US dimensional form, coupling neglected). "
          "`casice/small_perturbation.py` rebuilds that pipeline, with each of its assumptions "
          "as an option (the variants below), at the same trim points as the exact AD "
          "linearization; past the loss of level trim every method uses the modal study's "
          "fallback trim, labelled.", s["exact_form"], s["thesis"],
          *[s[k] for k in ("worst_requested", "worst_graded") if k in s])
    ctx.figure(sec, fig_methods_vs_ice(cmp, ctx.model.describe(),
                                       t_data_end_min=ctx.t_held_from_min), "thesis_method",
               "Modal frequency and damping vs ice time: exact (thick) and the thesis pipeline's "
               "variants (dashed); shaded: fallback trim")
    sec.markdown(cmp.to_markdown(times=r.table_times_min))


def summary(ctx: ReportContext, r: ThesisMethodResult) -> dict[str, Any]:
    """``summary.json`` entry ``thesis_method``."""
    cmp = r.comparison
    return {"thesis_method": {
        "methods": list(cmp.methods),
        "max_rel_diff": {m: r.max_difference(m)[0] for m in cmp.methods if m != "exact"},
        "most_degraded_damping": {last: {k: {"mode": v[0], "relative_change": v[1]}
                                         for k, v in cmp.most_degraded_damping(last).items()}
                                  for last in ("requested", "graded")},
        "level_changes": {k: {m: list(v) for m, v in d.items()}
                          for k, d in cmp.level_changes().items()},
    }}
