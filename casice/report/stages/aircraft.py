"""Stage 1: the aircraft, its sources and the icing model (factors, aerodynamic curves)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import prose
from ..context import ReportContext
from ..document import Section

__all__ = ["CURVE_TIMES", "FACTOR_NAMES", "AircraftResult", "compute", "sentences", "summary",
           "write"]

#: Names of the icing factors in the text (the model's factor keys are the data-file names).
FACTOR_NAMES: dict[str, str] = {
    "CLa": "the lift-curve slope (kL)", "Cma": "Cm_alpha", "CYb": "CY_beta", "Clb": "Cl_beta",
    "Clp": "Cl_p", "Cnb": "Cn_beta", "Cnr": "Cn_r", "Cmde": "Cm_de", "Clda": "Cl_da",
    "Cndr": "Cn_dr", "CLq": "CL_q", "Cmq": "Cm_q", "CLde": "CL_de", "CYdr": "CY_dr",
    "Cldr": "Cl_dr",
}
#: Ice times [min] of the tabulated curves.
CURVE_TIMES: tuple[float, ...] = (0.0, 1.0, 2.5, 5.0)


@dataclass(frozen=True)
class AircraftResult:
    """The aircraft and the icing model, as numbers.

    Attributes
    ----------
    t_severe_min : float
        End of the icing data [min]: the factors are compared there.
    factors_severe : dict
        Linear alteration factor k [-] of each derivative at ``t_severe_min`` (trim alpha).
    kd_alpha_deg, kd_values : tuple of float
        The drag factor kD [-] at ``t_severe_min`` along the angle of attack [deg].
    curve_changes : dict
        Quantity -> (clean, iced at ``t_severe_min``, unit): lift-curve slope [1/rad], maximum
        lift and stall angle [deg] (with stall tables), drag at the level-flight CL [-], pitch
        stiffness -dCm/dalpha [1/rad].
    cl_level : float
        Lift coefficient of level flight at the reference condition [-].
    stall_rows, aero_rows, factor_rows : list of dict
        ``stall_angle.csv`` (empty without stall tables), ``aero_curves.csv``,
        ``icing_factors.csv``.
    has_stall_tables : bool
    """

    t_severe_min: float
    factors_severe: dict[str, float]
    kd_alpha_deg: tuple[float, ...]
    kd_values: tuple[float, ...]
    curve_changes: dict[str, tuple[float | None, float | None, str]]
    cl_level: float
    stall_rows: list[dict[str, float]]
    aero_rows: list[dict[str, float]]
    factor_rows: list[dict[str, float]]
    has_stall_tables: bool


def _slope(x_deg: np.ndarray, y: np.ndarray, a0: float = 0.0, a1: float = 4.0) -> float:
    """dy/dalpha [1/rad] between two angles [deg] (linear interpolation)."""
    return float((np.interp(a1, x_deg, y) - np.interp(a0, x_deg, y)) / math.radians(a1 - a0))


def _cd_at_cl(CL: np.ndarray, CD: np.ndarray, cl: float) -> float | None:
    """CD at a lift coefficient on the attached-flow branch (below the CL maximum)."""
    i_max = int(np.argmax(CL))
    c, d = CL[: i_max + 1], CD[: i_max + 1]
    if not (c[0] <= cl <= c[-1]) or np.any(np.diff(c) <= 0):
        return None
    return float(np.interp(cl, c, d))


def compute(ctx: ReportContext) -> AircraftResult:
    """Factors at the end of the icing data, aerodynamic curves clean vs iced, stall angle."""
    from ...model.atmosphere import isa
    from ...plots.icing import aero_curves

    m = ctx.model
    t_sev = float(m.t_severe_min)
    fn = m.icing.function()
    names = [fn.name_out(i) for i in range(fn.n_out())]
    alpha_trim = 0.055
    at_sev = dict(zip(names, (float(v) for v in fn(alpha_trim, t_sev)), strict=True))
    factors = {FACTOR_NAMES.get(k, k): v for k, v in at_sev.items()
               if k not in ("CD0", "F_L", "F_m")}
    kd_a = tuple(float(a) for a in np.arange(0.0, 10.01, 2.0))
    kd = tuple(float(fn(math.radians(a), t_sev)[names.index("CD0")]) for a in kd_a)

    alpha = np.linspace(-4, 24, 57)
    curves = {t: aero_curves(m, alpha, t) for t in sorted({*CURVE_TIMES, t_sev})}
    aero_rows = [{"t_ice_min": t, "alpha_deg": float(a), "CL": float(cl), "CD": float(cd),
                  "Cm": float(cm)}
                 for t in CURVE_TIMES
                 for a, cl, cd, cm in zip(alpha, *curves[t], strict=True)]
    h, V = ctx.condition
    atm = isa(h)
    cl_level = float(m.aircraft.weight_N / (0.5 * float(atm.rho_kg_m3) * V**2 * m.aircraft.S_m2))
    (CL0, CD0, Cm0), (CL1, CD1, Cm1) = curves[0.0], curves[t_sev]
    changes: dict[str, tuple[float | None, float | None, str]] = {
        "lift-curve slope": (_slope(alpha, CL0), _slope(alpha, CL1), "1/rad"),
        f"drag at the level-flight CL of {cl_level:.2f}": (
            _cd_at_cl(CL0, CD0, cl_level), _cd_at_cl(CL1, CD1, cl_level), "-"),
        "pitch stiffness -dCm/dalpha": (-_slope(alpha, Cm0), -_slope(alpha, Cm1), "1/rad"),
    }
    has_tables = m.alpha_stall_rad(0.0) is not None
    stall_rows = []
    if has_tables:
        changes["maximum lift coefficient"] = (float(np.max(CL0)), float(np.max(CL1)), "-")
        changes["stall angle"] = (math.degrees(m.alpha_stall_rad(0.0) or 0.0),
                                  math.degrees(m.alpha_stall_rad(t_sev) or 0.0), "deg")
        stall_rows = [{"t_ice_min": t, "alpha_stall_deg": math.degrees(m.alpha_stall_rad(t) or 0)}
                      for t in CURVE_TIMES]
    frows = []
    for t in np.linspace(0, 10, 41):
        vals = [float(v) for v in fn(alpha_trim, t)]
        frows.append({"t_ice_min": float(t), **dict(zip(names, vals, strict=True))})
    return AircraftResult(t_sev, factors, kd_a, kd, changes, cl_level, stall_rows, aero_rows,
                          frows, has_tables)


def sentences(ctx: ReportContext, r: AircraftResult) -> dict[str, Any]:
    """The stage's generated sentences, by role."""
    when = f"after {r.t_severe_min:g} min of ice"
    higher = {"lift-curve slope": "higher", "pitch stiffness -dCm/dalpha": "higher",
              "maximum lift coefficient": "higher", "stall angle": "higher"}
    curve = [prose.compare(f"the {k}", a, b, unit, higher_is=higher.get(k, "higher"), when=when)
             for k, (a, b, unit) in r.curve_changes.items()]
    return {
        "factors": prose.factor_changes(r.factors_severe, r.t_severe_min),
        "kd": prose.trend(f"the drag factor kD {when}", r.kd_alpha_deg, r.kd_values,
                          "angle of attack", "deg"),
        "curves": curve,
    }


def write(ctx: ReportContext, r: AircraftResult, sec: Section) -> None:
    """Aircraft summary, sources, factor and curve figures and their generated findings."""
    from ...io.tables import markdown_table
    from ...plots.icing import fig_factors_vs_time, fig_lift_drag_curves, fig_stall_tables

    m = ctx.model
    ac = m.aircraft
    s = sentences(ctx, r)
    sec.p(f"The aircraft is the **{ac.title}** ({ac.description}). Its data come from public "
          f"sources, listed below; values no source gives (control-surface travel, engine "
          f"positions, the thrust lapse) are assumptions and are labelled so in the aircraft file "
          f"`{Path(ac.source_file).name}`. The icing model is **{m.icing_model}** with preset "
          f"'{m.icing_preset}' ({'with' if m.control_icing else 'without'} control-surface icing):"
          f" every affected derivative is multiplied by an alteration factor k that is 1 for the "
          f"clean aircraft and changes with the time spent in icing conditions.")
    sec.pre(ac.summary())
    rows = [{"block": k, "source": v} for k, v in ac.sources.items()]
    if rows:
        sec.table(markdown_table(rows, ["block", "source"], ["data", "source"]))
    sec.p("**How to read the factor plot.** Each line is one derivative's factor against ice "
          "time; a factor below 1 weakens the derivative, above 1 strengthens it. The drag "
          "factor kD (right) multiplies the parasite drag.", s["factors"], s["kd"])
    ctx.figure(sec, fig_factors_vs_time(m, title=ac.title), "icing_factors",
               "Icing alteration factors vs time in icing")
    sec.p("**Lift and drag, clean vs iced** (thesis Figures 36-37 analogue).", *s["curves"])
    ctx.figure(sec, fig_lift_drag_curves(m, title=ac.title), "aero_curves",
               "Static lift, drag polar and pitching moment, clean vs iced")
    fig = fig_stall_tables(m, title=ac.title)
    if fig is not None:
        ctx.figure(sec, fig, "stall_tables", "Stall tables: bspline fit through the table entries")
    if r.stall_rows:
        ctx.write_csv("stall_angle.csv", r.stall_rows)
        sec.p("Stall angle (maximum static lift): " + ", ".join(
            f"{x['alpha_stall_deg']:.1f} deg at {x['t_ice_min']:g} min" for x in r.stall_rows)
            + ".")
    else:
        sec.p("This aircraft's data set has no stall information, so it flies without stall "
              "tables (linear lift curve); the stall-related results below do not apply.")
    ctx.write_csv("aero_curves.csv", r.aero_rows)
    ctx.write_csv("icing_factors.csv", r.factor_rows)


def summary(ctx: ReportContext, r: AircraftResult) -> dict[str, Any]:
    """``summary.json`` entry ``icing``: factors and curve changes at the end of the data."""
    return {"icing": {"t_severe_min": r.t_severe_min, "factors": r.factors_severe,
                      "curve_changes": {k: {"clean": a, "iced": b, "unit": u}
                                        for k, (a, b, u) in r.curve_changes.items()}}}
