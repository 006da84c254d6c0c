"""``casice trim``: trim at one or several ice times."""

from __future__ import annotations

import argparse
import sys

from .common import (
    CliError,
    add_condition_options,
    add_model_options,
    bounded_float,
    build_model_from_args,
    condition_defaults,
    parse_ice_times,
    print_json,
    range_help,
    validate_condition,
)

__all__ = ["register", "run", "trim_points", "validate"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("trim", help="trim (IPOPT) at one or several ice times",
                       description="Trim the aircraft with IPOPT. Infeasible points are listed "
                                   "with the limit that ends trim.")
    add_model_options(p)
    add_condition_options(p)
    p.add_argument("--load-factor", type=bounded_float("--load-factor"), default=None,
                   metavar="N", help=f"turn: load factor instead of --bank-deg, "
                                     f"{range_help('--load-factor')}")
    p.add_argument("--sideslip-deg", type=bounded_float("--sideslip-deg"), default=None,
                   metavar="DEG", help=f"engine-out: trim at this sideslip, "
                                       f"{range_help('--sideslip-deg')} (default 0; not with "
                                       f"--bank-deg)")
    p.add_argument("--throttle", type=bounded_float("--throttle"), default=None, metavar="X",
                   help=f"fix both throttles, {range_help('--throttle')} (with --free-speed: "
                        f"the speed it settles at)")
    p.add_argument("--free-speed", action="store_true", help="let the speed be trimmed")
    from ..trimming.api import FALLBACKS

    p.add_argument("--fallback", default="none", choices=tuple(FALLBACKS),
                   help="where the requested trim does not exist: none (default: the point "
                        "is listed with its binding limit) or full-throttle-descent ("
                        f"{FALLBACKS['full-throttle-descent']}; the trim casice modes grades)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def trim_points(args: argparse.Namespace, model=None, progress=None) -> list[dict]:
    """The per-point dicts of ``casice trim --json`` (also used by the report)."""
    from ..trimming.api import TrimError, trim_sweep

    model = model or build_model_from_args(args)
    h, V = condition_defaults(model, args)
    if args.free_speed:
        V = None
    kw = dict(altitude_m=h, speed_m_s=V, maneuver=args.maneuver, gamma_deg=args.gamma_deg,
              bank_deg=args.bank_deg, failed_engine=args.failed_engine,
              load_factor=getattr(args, "load_factor", None),
              sideslip_deg=getattr(args, "sideslip_deg", None),
              throttle=getattr(args, "throttle", None),
              fallback=getattr(args, "fallback", "none"))
    if args.maneuver == "climb" and args.gamma_deg == 0:
        raise ValueError("--maneuver climb needs --gamma-deg (positive climbs, negative descends)")
    times = parse_ice_times(args)
    res = trim_sweep(model, "t_ice_min", times, progress=progress, **kw)
    out = []
    for t, r in zip(times, res, strict=True):
        if isinstance(r, TrimError):
            out.append({"t_ice_min": t, "feasible": False, "binding": r.binding,
                        "reason": str(r), "required": r.required, "alpha_deg": None,
                        "theta_deg": None, "elevator_deg": None, "aileron_deg": None,
                        "rudder_deg": None, "throttle": None, "speed_m_s": V, "residual": None})
        else:
            out.append(r.to_dict())
    for d in out:
        d["beyond_severe"] = model.beyond_severe
        d["uncalibrated"] = model.uncalibrated(d["t_ice_min"])
    return out


def validate(args: argparse.Namespace) -> None:
    """Check the arguments against each other before any model is built.

    Raises
    ------
    CliError
        One line naming the options (see :func:`casice.commands.common.validate_condition`).
    """
    validate_condition(args)
    if getattr(args, "fallback", "none") != "none" and (
            args.maneuver != "level" or args.throttle is not None or args.free_speed):
        raise CliError(f"--fallback {args.fallback} applies to level flight at a given speed "
                       "(not with --maneuver, --throttle or --free-speed)")
    if args.free_speed and args.throttle is None:
        raise CliError("--free-speed needs --throttle (the speed is what that throttle settles "
                       "at)")


def run(args: argparse.Namespace) -> int:
    """``casice trim``: 0, or 1 when a single point (no ``--ice-times``) has no trim."""
    validate(args)
    pts = trim_points(args)
    if args.json:
        print_json(pts)
    else:
        _print_table(pts)
    if args.ice_times is None and not pts[0]["feasible"]:
        sys.stdout.flush()
        print(f"casice trim: no trim: {pts[0]['reason']}", file=sys.stderr)
        return 1
    return 0


def _print_table(pts: list[dict]) -> None:
    fb = any(d.get("trim_kind", "level") != "level" for d in pts if d["feasible"])
    hdr = (f"{'t_ice':>6} {'alpha':>7} {'theta':>7} {'elev':>7} {'ail':>6} {'rud':>6} "
           f"{'thr_L':>6} {'thr_R':>6} {'V':>7}" + (f" {'gamma':>7}" if fb else "")
           + "  residual")
    print(hdr)
    print(f"{'min':>6} {'deg':>7} {'deg':>7} {'deg':>7} {'deg':>6} {'deg':>6} {'-':>6} {'-':>6} "
          f"{'m/s':>7}" + (f" {'deg':>7}" if fb else ""))
    for d in pts:
        if not d["feasible"]:
            print(f"{d['t_ice_min']:6.2f}  no trim: {d['reason']}")
            continue
        print(f"{d['t_ice_min']:6.2f} {d['alpha_deg']:7.3f} {d['theta_deg']:7.3f} "
              f"{d['elevator_deg']:7.3f} {d['aileron_deg']:6.2f} {d['rudder_deg']:6.2f} "
              f"{d['throttle'][0]:6.3f} {d['throttle'][1]:6.3f} {d['speed_m_s']:7.2f}"
              + (f" {d['gamma_deg']:7.2f}" if fb else "") + f"  {d['residual']:.1e}"
              + (f"  fallback: {d['fallback']} ({d['fallback_binding']})"
                 if d.get("trim_kind", "level") != "level" else ""))
    sys.stdout.flush()
