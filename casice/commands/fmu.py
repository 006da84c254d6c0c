"""``casice fmu``: the iced aircraft as an FMI 2.0 co-simulation FMU."""

from __future__ import annotations

import argparse
import sys

from .common import (
    CliError,
    add_model_options,
    bounded_float,
    build_model_from_args,
    check_out_dir,
    print_json,
    range_help,
)

__all__ = ["register", "validate"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fmu", help="export the aircraft as an FMI 2.0 co-simulation FMU (the "
                                   "generated RK4 step and ice counter; binary and C sources)")
    add_model_options(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output folder for the .fmu")
    p.add_argument("--altitude", type=bounded_float("--altitude"), default=4450.0, metavar="M",
                   help=f"start trim altitude, {range_help('--altitude')} (default 4450)")
    p.add_argument("--speed", type=bounded_float("--speed"), default=125.0, metavar="M_S",
                   help=f"start trim true airspeed, {range_help('--speed')} (default 125)")
    p.add_argument("--ice-time", type=bounded_float("--ice-time"), default=0.0, metavar="MIN",
                   help=f"start ice time, {range_help('--ice-time')} (default 0); the FMU's "
                        "parameter t_ice_start_min")
    p.add_argument("--freeze-ice", action="store_true",
                   help="default of the FMU's parameter freeze_ice: hold the ice counter at the "
                        "start ice time (the aircraft after exactly that much ice)")
    p.add_argument("--dt", type=bounded_float("codegen --dt"), default=0.02, metavar="S",
                   help=f"fixed RK4 step, {range_help('codegen --dt')} (default 0.02); "
                        "communication steps must be multiples of it")
    p.add_argument("--opt", default="-O2", choices=("-O0", "-O1", "-O2", "-O3", "-Os"),
                   help="compiler optimization, written --opt=-O3 (default -O2)")
    p.add_argument("--cc", default=None, help="C compiler (default $CC, cc or gcc)")
    p.add_argument("--no-margins", action="store_true",
                   help="leave out the live envelope margins (margins.* outputs): a quarter of "
                        "the C, about 10 s of compilation instead of 50")
    p.add_argument("--check", action="store_true",
                   help="validate the FMU with FMPy and simulate 1 s (needs the fmi extra: "
                        "pip install 'casice[fmi]')")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=_run)


def validate(args: argparse.Namespace) -> None:
    """Check the output folder and, with ``--check``, FMPy, before anything is built.

    Raises
    ------
    CliError
        ``--out`` cannot be written, or ``--check`` without FMPy.
    """
    check_out_dir(args.out)
    if args.check:
        try:
            import fmpy  # noqa: F401
        except ImportError:
            raise CliError("fmu --check needs FMPy, the fmi extra: pip install "
                           "'casice[fmi]'") from None


def _check(path: str) -> dict:
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    problems = validate_fmu(path)
    if problems:
        raise CliError(f"FMPy finds {len(problems)} problem(s) in {path}: {problems[0]}")
    res = simulate_fmu(path, stop_time=1.0, output=["V", "h", "n_z"])
    return {"problems": 0, "V_end_m_s": float(res["V"][-1]), "h_end_m": float(res["h"][-1]),
            "n_z_end_g": float(res["n_z"][-1])}


def _run(args: argparse.Namespace) -> int:
    from ..codegen import CodegenError
    from ..codegen.fmu import export_fmu
    from ..trimming.api import TrimError

    validate(args)
    model = build_model_from_args(args)
    if not args.json:
        print(f"casice fmu: {model.describe()}: generating and compiling (about a minute "
              "the first time)", flush=True)
    try:
        res = export_fmu(model, args.out, altitude_m=args.altitude, speed_m_s=args.speed,
                         t_ice_min=args.ice_time, freeze_ice=args.freeze_ice, dt=args.dt,
                         cc=args.cc, opt_level=args.opt, margins=not args.no_margins)
    except CodegenError as exc:
        raise CliError(str(exc)) from None
    except TrimError as exc:
        print(f"casice fmu: no start trim: {exc}", file=sys.stderr)
        return 1
    check = _check(str(res.path)) if args.check else None
    out = {"fmu": str(res.path), "fmi_version": "2.0", "kind": "co-simulation",
           "model_hash": res.model_hash, "guid": res.guid, "dt_s": res.dt,
           "variables": len(res.variables), "check": check}
    if args.json:
        print_json(out)
        return 0
    print(f"  fmu       {res.path}")
    print("  kind      FMI 2.0 co-simulation, fixed RK4 step of "
          f"{res.dt:g} s with the ice counter")
    print(f"  model     {res.model_hash} (model hash)")
    print(f"  variables {len(res.variables)} (inputs de_L ... thr_R; parameters "
          "t_ice_start_min, freeze_ice, trim_altitude_m, trim_speed_m_s, ...)")
    if check:
        print(f"  check     FMPy validate_fmu: no problem; 1 s from the trim: V "
              f"{check['V_end_m_s']:.3f} m/s, n_z {check['n_z_end_g']:.4f} g")
    return 0
