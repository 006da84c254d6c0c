"""``casice modes``: trim, exact linearization, modes and MIL-F-8785C levels at ice times."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from .common import (
    CliError,
    add_condition_options,
    add_model_options,
    build_model_from_args,
    check_out_dir,
    condition_defaults,
    parse_ice_times,
    print_json,
    validate_condition,
)

__all__ = ["mode_points", "modes_study_from_args", "register", "run", "validate"]


def register(sub: argparse._SubParsersAction) -> None:
    from ..hq.grading import CATEGORIES, CLASSES, FLIGHT_PHASES
    from ..trimming.api import DEFAULT_FALLBACK, FALLBACKS

    p = sub.add_parser("modes", help="modes and MIL-F-8785C levels at one or several ice times",
                       description="Trim, linearize exactly (CasADi AD) and grade the short "
                                   "period, phugoid, Dutch roll, roll and spiral modes. Where "
                                   "the requested trim is lost (the limit that ends it is "
                                   "named), the modes are graded on the fallback trim; every "
                                   "point says which trim it is (trim_kind).")
    add_model_options(p)
    add_condition_options(p)
    p.add_argument("--class", dest="aircraft_class", default="II-L", choices=CLASSES,
                   help="MIL-F-8785C aircraft class (default II-L)")
    p.add_argument("--category", default="B", choices=CATEGORIES,
                   help="MIL-F-8785C flight-phase category (default B)")
    p.add_argument("--fallback", default=DEFAULT_FALLBACK, choices=tuple(FALLBACKS),
                   help=f"trim where the requested one is lost (default {DEFAULT_FALLBACK}: "
                        f"{FALLBACKS[DEFAULT_FALLBACK]}; none: no trim)")
    p.add_argument("--flight-phase", default=None, choices=list(FLIGHT_PHASES),
                   metavar="PHASE",
                   help="MIL-F-8785C 1.4 flight phase in --category (e.g. CR, PA; CO or GA: "
                        "air-to-air combat or ground attack, --category A). With --class IV, "
                        "CO or GA applies the Table VI Level 1 Dutch-roll row zeta_d >= 0.4, "
                        "wn_d >= 1.0 rad/s; no other phase changes a modal limit. Choices: "
                        + ", ".join(FLIGHT_PHASES))
    p.add_argument("--json", action="store_true", help="print JSON (one object per ice time)")
    p.add_argument("--attribution", action="store_true",
                   help="split the clean-to-iced change of each mode by icing channel (exact "
                        "first order and one channel at a time; default ice times 1, 3, 5 min)")
    p.add_argument("--attribution-out", metavar="DIR", default=None,
                   help="with --attribution: write CSV, Markdown and PNG into DIR")
    p.set_defaults(func=run)


def modes_study_from_args(args: argparse.Namespace, model: Any = None) -> Any:
    """The :class:`~casice.analysis.modes_study.ModalStudy` the arguments ask for."""
    from ..analysis.modes_study import modes_vs_ice
    from ..trimming.api import DEFAULT_FALLBACK

    model = model or build_model_from_args(args)
    h, V = condition_defaults(model, args)
    if args.maneuver == "climb" and args.gamma_deg == 0:
        raise ValueError("--maneuver climb needs --gamma-deg (positive climbs, negative descends)")
    times = parse_ice_times(args)
    return modes_vs_ice(model, h, V, ice_times_min=times, maneuver=args.maneuver,
                        fallback=getattr(args, "fallback", DEFAULT_FALLBACK),
                        aircraft_class=args.aircraft_class, category=args.category,
                        flight_phase=getattr(args, "flight_phase", None),
                        gamma_deg=args.gamma_deg, bank_deg=args.bank_deg,
                        failed_engine=args.failed_engine)


def mode_points(args: argparse.Namespace, model: Any = None) -> list[dict[str, Any]]:
    """The per-point dicts of ``casice modes --json`` (also usable by the report)."""
    model = model or build_model_from_args(args)
    return _labelled(model, modes_study_from_args(args, model).points)


def _labelled(model: Any, points: Any) -> list[dict[str, Any]]:
    """Point dicts with the icing-data label: ``uncalibrated`` where effects are extrapolated."""
    out = []
    for pt in points:
        d = pt.to_dict()
        d["beyond_severe"] = model.beyond_severe
        d["uncalibrated"] = model.uncalibrated(d["t_ice_min"])
        out.append(d)
    return out


def _f(v: Any, fmt: str) -> str:
    """Format a number, or a right-aligned "-" of the same width for None."""
    width = int("".join(ch for ch in fmt.split(".")[0] if ch.isdigit()) or 0)
    return "-".rjust(width) if v is None else format(v, fmt)


def _trim_text(d: dict[str, Any]) -> str:
    """What the point is trimmed in: requested trim, fallback (with gamma) or none."""
    kind = d["trim_kind"]
    if kind == "infeasible":
        fb = f"; fallback: {d['fallback_binding']}" if d.get("fallback_binding") else ""
        return f"no trim ({d['binding']}{fb}): {d['message']}"
    if d["feasible"]:
        g = d["gamma_deg"]
        return f"trim: {kind}" + (f", gamma {g:+.2f} deg" if abs(g) > 5e-3 else "")
    return (f"trim: {kind} ({d['fallback']}), gamma {d['gamma_deg']:+.2f} deg; no trim "
            f"({d['binding']}) in the requested condition")


def validate(args: argparse.Namespace) -> None:
    """Check the arguments before any model is built.

    Raises
    ------
    CliError
        Conditions that contradict each other (see
        :func:`casice.commands.common.validate_condition`), ``--attribution-out`` without
        ``--attribution`` (it would be ignored) or a folder that cannot be written.
    """
    validate_condition(args)
    if args.attribution_out is not None:
        if not args.attribution:
            raise CliError("--attribution-out needs --attribution (nothing else is written)")
        check_out_dir(args.attribution_out, "--attribution-out")


def run(args: argparse.Namespace) -> int:
    """``casice modes``: print (or write) the modes; 0 also where points have no trim."""
    validate(args)
    if args.attribution:
        return attribution_report(args)
    from ..analysis.modes_study import exposure_windows, window_sentence

    model = build_model_from_args(args)
    study = modes_study_from_args(args, model)
    pts = _labelled(model, study.points)
    if args.json:
        print_json(pts)
        return 0
    phase = getattr(args, "flight_phase", None)
    print(f"MIL-F-8785C Class {args.aircraft_class}, Category {args.category}"
          + (f", flight phase {phase}" if phase else ""))
    print(f"{'t_ice':>6}  {'mode':<13} {'wn':>7} {'zeta':>7} {'period':>8} {'tau':>8} "
          f"{'T2':>8} {'level':>5}")
    print(f"{'min':>6}  {'':<13} {'rad/s':>7} {'-':>7} {'s':>8} {'s':>8} {'s':>8}")
    for d in pts:
        print(f"{d['t_ice_min']:6.2f}  {_trim_text(d)}"
              + (f"  [UNCALIBRATED: effects extrapolated beyond {model.t_severe_min:g} min]"
                 if d["uncalibrated"] else ""))
        if d["trim_kind"] == "infeasible":
            continue
        for name, m in d["modes"].items():
            print(f"{'':6}  {name:<13} {_f(m.get('wn_rad_s'), '7.4f')} {_f(m.get('zeta'), '7.4f')} "
                  f"{_f(m.get('period_s'), '8.2f')} {_f(m.get('tau_s'), '8.3f')} "
                  f"{_f(m.get('t_double_s'), '8.2f')} {_f(m.get('level'), '>5')}"
                  + (f"  ({m['note']})" if m["note"] else ""))
        print(f"{'':6}  CAP {_f(d['cap'], '.4g')} (rad/s)^2/(g/rad), n/alpha "
              f"{_f(d['n_alpha_g_per_rad'], '.4g')} g/rad; worst level {d['worst_level']}")
    print(f"window: {window_sentence(exposure_windows(study))}")
    sys.stdout.flush()
    return 0


def attribution_report(args: argparse.Namespace) -> int:
    """``casice modes --attribution``: print the tables (or JSON); write CSV, Markdown, PNG.

    Uses the model, altitude, speed, ice-time and ``--gamma-deg`` options of ``casice modes``
    (default ice times 1, 3, 5 min; ``--gamma-deg`` other than 0 fixes γ) and
    ``--attribution-out DIR`` (attribution.csv, attribution_factors.csv, attribution.md,
    attribution.png).
    """
    from pathlib import Path

    from ..analysis.attribution import DEFAULT_ICE_TIMES_MIN, attribute
    from ..io.fileio import atomic_write_text
    from .common import (
        CliError,
        build_model_from_args,
        condition_defaults,
        parse_ice_times,
        print_json,
    )

    if args.maneuver not in ("level", "climb"):
        raise CliError(f"--attribution needs wings-level flight (--maneuver level or climb), "
                       f"got {args.maneuver!r}")
    model = build_model_from_args(args)
    h, V = condition_defaults(model, args)
    times = (DEFAULT_ICE_TIMES_MIN if args.ice_time is None and args.ice_times is None
             else parse_ice_times(args))
    gamma = args.gamma_deg if args.gamma_deg != 0 else None
    study = attribute(model, times, altitude_m=h, speed_m_s=V, gamma_deg=gamma)
    out = getattr(args, "attribution_out", None)
    if out:
        from ..plots import save_figure
        from ..plots.attribution import fig_attribution

        d = Path(out)
        atomic_write_text(d / "attribution.csv", study.to_csv())
        atomic_write_text(d / "attribution_factors.csv", study.to_csv("factors"))
        atomic_write_text(d / "attribution.md", study.to_markdown())
        save_figure(fig_attribution(study), d / "attribution.png")
    if args.json:
        print_json(study.to_dict())
    else:
        print(study.to_markdown(), end="")
    return 0
