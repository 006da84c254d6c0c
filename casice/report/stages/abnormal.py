"""Stage 13: abnormal conditions in icing — Dryden turbulence, an elevator jam and an engine
failure (casice.analysis.abnormal_study, docs/disturbances.md)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .. import prose
from ..context import ReportContext, StageSkipped
from ..document import Section

__all__ = ["AbnormalResult", "compute", "summary", "write"]

_CAPTIONS = {
    "turbulence": "The same Dryden gust history flown clean and after 3 min of ice: load factor, "
                  "altitude, angle of attack against the stall angle, and throttle.",
    "failures": "Failures under icing: the left elevator jammed and the left engine failed, "
                "against the level flight without failure.",
}
_COLS = ("scenario", "stop", "duration_s", "V_min_m_s", "altitude_lost_m", "alpha_max_deg",
         "stall_margin_min_deg", "n_z_rms_g", "h_rms_m", "beta_max_deg", "phi_max_deg",
         "t_ice_final_min")
_HDR = ("run", "outcome", "simulated [s]", "lowest speed [m/s]", "altitude lost [m]",
        "peak alpha [deg]", "least stall margin [deg]", "n_z RMS [g]", "altitude RMS [m]",
        "largest sideslip [deg]", "largest bank [deg]", "ice at the end [min]")


@dataclass(frozen=True)
class AbnormalResult:
    """The stage's :class:`casice.analysis.abnormal_study.AbnormalSection`."""

    section: Any


def compute(ctx: ReportContext) -> AbnormalResult:
    """Fly the turbulence, jam and engine-failure scenarios with the report's model."""
    from ...analysis.abnormal_study import abnormal_section
    from ...trimming.api import TrimError

    try:
        sec = abnormal_section(ctx.figures_dir / "abnormal", model=ctx.model, log=ctx.log)
    except TrimError as exc:
        raise StageSkipped(f"the abnormal-condition scenarios cannot start with this "
                           f"aircraft: {exc}") from None
    return AbnormalResult(sec)


def _rows(sec: Any) -> list[dict[str, Any]]:
    rows = []
    for name, r in sec.runs.items():
        rows.append({"scenario": name,
                     "stop": "completed" if r.completed else r.stop_reason.split(":")[0],
                     "duration_s": r.duration_s, "V_min_m_s": r.V_min_m_s,
                     "altitude_lost_m": r.altitude_lost_m, "alpha_max_deg": r.alpha_max_deg,
                     "stall_margin_min_deg": r.stall_margin_min_deg, "n_z_rms_g": r.n_z_rms_g,
                     "h_rms_m": r.h_rms_m, "beta_max_deg": r.beta_max_deg,
                     "phi_max_deg": r.phi_max_deg, "t_ice_final_min": r.t_ice_final_min})
    return rows


def write(ctx: ReportContext, r: AbnormalResult, sec: Section) -> None:
    """The findings, the table of runs and the figures."""
    from ...analysis.abnormal_study import section_numbers
    from ...io.tables import markdown_table

    s = r.section
    numbers = section_numbers(s)
    sec.p("The thesis's trainer also flew abnormal conditions. These runs fly them in icing "
          "with the same closed loop (altitude and speed hold): MIL-F-8785C Dryden turbulence "
          "with one gust history clean and iced, a jammed elevator half and an engine "
          "failure. Models and conventions: docs/disturbances.md.")
    sec.p(*(prose.abnormal(numbers, i) for i in range(len(s.text))))
    rows = _rows(s)
    ctx.write_csv("abnormal_runs.csv", rows)
    sec.table(markdown_table(rows, _COLS, _HDR))
    for key in ("turbulence", "failures"):
        if key in s.figures:
            path = s.figures[key]
            sec.fig(f"figures/abnormal/{path.name}", _CAPTIONS[key], path.read_bytes())


def summary(ctx: ReportContext, r: AbnormalResult) -> dict[str, Any]:
    """Each run's headline numbers and the failed configurations' trims."""
    s = r.section
    return {"abnormal": {
        "runs": {row["scenario"]: row for row in _rows(s)},
        "failed_trims": [{"failure": t.failure, "t_ice_min": t.t_ice_min,
                          "feasible": t.feasible, "binding": t.binding,
                          "descent_deg": t.descent_deg} for t in s.trims],
        "turbulence": dict(s.turbulence),
    }}
