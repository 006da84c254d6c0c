"""Stage 3: level-flight trim vs ice time, the loss of level flight and the speed envelope."""

from __future__ import annotations

from typing import Any

from .. import prose
from ..context import ReportContext
from ..document import Section

__all__ = ["compute", "sentences", "summary", "write"]

_ROW_KEYS = ("t_ice_min", "feasible", "alpha_deg", "theta_deg", "elevator_deg", "throttle",
             "binding")


def compute(ctx: ReportContext) -> Any:
    """The trim study (:class:`casice.analysis.trim_study.TrimStudy`) at the reference condition."""
    from ...analysis.trim_study import trim_study

    h, V = ctx.condition
    return trim_study(ctx.model, altitude_m=h, speed_m_s=V,
                      other_altitudes_m=tuple(a for a in (3000.0, 1500.0) if a != h),
                      quick=ctx.quick, log=lambda msg: ctx.log("   " + msg.strip()))


def _throttle_change(s: Any) -> prose.Sentence:
    feas = [r for r in s.rows if r["feasible"]]
    t_last = feas[-1]["t_ice_min"] if feas else None
    when = f"at {t_last:g} min of ice" if t_last is not None else "with ice"
    return prose.compare("the throttle needed for level flight", s.throttle_clean,
                         s.throttle_last, "", higher_is="higher", when=when)


def sentences(ctx: ReportContext, s: Any) -> dict[str, prose.Sentence]:
    """Throttle trend, loss of trim, drag caveat, speed range and pockets."""
    m = ctx.model
    h = s.altitude_m
    env = s.envelopes.get(h, [])
    return {
        "throttle": _throttle_change(s),
        "loss": prose.trim_loss(s.t_trim_lost_min, s.binding, m.t_model_max_min, h,
                                s.speed_m_s),
        "caveat": prose.drag_caveat(s.t_trim_lost_min, s.binding,
                                    "drag" in m.icing.channels,
                                    m.icing.params.a_D_per_min),
        "range": prose.speed_range(h, [[p.t_ice_min, p.v_min_m_s, p.v_max_m_s] for p in env]),
        "pockets": prose.pockets(h, [p.t_ice_min for p in env if p.low_pocket]),
    }


def write(ctx: ReportContext, s: Any, sec: Section) -> None:
    """Figures and tables of the trim study, with generated findings."""
    from ...io.fileio import write_csv
    from ...io.tables import write_markdown

    txt = sentences(ctx, s)
    d = ctx.data_dir
    write_csv(d / "trim_vs_ice.csv", s.rows)
    write_markdown(d / "trim_vs_ice.md", s.trim_markdown())
    write_csv(d / "speed_envelope.csv", s.envelope_rows)
    write_markdown(d / "speed_envelope.md", s.envelope_markdown())
    write_csv(d / "required_throttle.csv", s.throttle_rows)
    figs = s.figures()
    sec.p(f"casice trims the aircraft for steady level flight at {s.altitude_m:g} m and "
          f"{s.speed_m_s:g} m/s with IPOPT at every ice time (an exact equilibrium of the "
          "nonlinear model, within the control limits).", txt["throttle"], txt["loss"],
          f"(IPOPT: {s.message}.) The thesis reported that level flight 'can no "
          "longer be maintained after approximately three minutes when the throttle command "
          "saturates'.")
    sec.p(txt["caveat"])
    ctx.figure(sec, figs["trim_vs_ice"], "trim_vs_ice", "Trim settings for level flight vs ice "
               "time (Table 3 / Figure 60 analogue)")
    sec.table(s.trim_markdown_table())
    sec.p("**Speed envelope.** At each ice time the slowest level-flight speed is set by the "
          "stall (or a thrust-limited gap) and the fastest by the thrust.", txt["range"],
          txt["pockets"])
    ctx.figure(sec, figs["speed_envelope"], "speed_envelope",
               "Level-flight speed envelope vs ice time")
    ctx.figure(sec, figs["required_throttle"], "required_throttle",
               "Throttle required for level flight vs speed")


def summary(ctx: ReportContext, s: Any) -> dict[str, Any]:
    """``summary.json`` entry ``trim`` (the keys ``casice trim --json`` is compared with)."""
    return {"trim": {
        "altitude_m": s.altitude_m, "speed_m_s": s.speed_m_s,
        "t_trim_lost_min": s.t_trim_lost_min, "binding": s.binding, "message": s.message,
        "throttle_clean": s.throttle_clean,
        "rows": [{k: r[k] for k in _ROW_KEYS} for r in s.rows],
    }}
