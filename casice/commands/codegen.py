"""``casice codegen``: C source, header and shared library of the model, and a trim point."""

from __future__ import annotations

import argparse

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
    p = sub.add_parser("codegen", help="generate C for the model and one RK4 step; compile a "
                                       "shared library (cached)")
    add_model_options(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--dt", type=bounded_float("codegen --dt"), default=0.02, metavar="S",
                   help=f"RK4 step, {range_help('codegen --dt')} (default 0.02, 50 Hz)")
    p.add_argument("--opt", default="-O2", choices=("-O0", "-O1", "-O2", "-O3", "-Os"),
                   help="compiler optimization, written --opt=-O3 (default -O2)")
    p.add_argument("--prefix", default="casice_", metavar="PREFIX",
                   help="prefix of every C symbol and macro (default casice_: casice_step_eval, "
                        "CASICE_NX; iced_ gives iced_step_eval, ICED_NX), so that two builds "
                        "link into one program")
    p.add_argument("--scenario", default=None, metavar="NAME|FILE",
                   help="also generate the scenario's closed loop (casice_closed_loop_step, "
                        "CASICE_Z_* index macros, casice_closed_loop_z0); the model, step and "
                        "trim point are the scenario's")
    p.add_argument("--cc", default=None, help="C compiler (default $CC, cc or gcc)")
    p.add_argument("--force", action="store_true", help="rebuild even if the cache is valid")
    p.add_argument("--casadi-tables", action="store_true",
                   help="keep CasADi's generic bspline code for the stall tables instead of the "
                        "specialised kernels (about half the speed; for comparisons)")
    p.add_argument("--no-openmp", action="store_true",
                   help="compile without OpenMP (casice_step_batch then runs on one thread)")
    p.add_argument("--altitude", type=bounded_float("--altitude"), default=4450.0, metavar="M",
                   help=f"trim point altitude for trim_point.txt, {range_help('--altitude')} "
                        "(default 4450)")
    p.add_argument("--speed", type=bounded_float("--speed"), default=125.0, metavar="M_S",
                   help=f"trim point true airspeed, {range_help('--speed')} (default 125)")
    p.add_argument("--ice-time", type=bounded_float("--ice-time"), default=0.0, metavar="MIN",
                   help=f"trim point ice time, {range_help('--ice-time')} and at most the icing "
                        "model's end (default 0)")
    p.add_argument("--no-trim", action="store_true", help="do not write trim_point.txt")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=_run)


def validate(args: argparse.Namespace) -> None:
    """Check the output folder before the model is built and the C generated.

    Raises
    ------
    CliError
        ``--out`` cannot be written (a file, below a file, read-only, ``/proc``).
    """
    check_out_dir(args.out)


def _run(args: argparse.Namespace) -> int:
    from pathlib import Path

    import numpy as np

    from ..codegen import CodegenError, CodegenOptions, generate, write_trim_point

    validate(args)
    cl = layout = None
    if args.scenario is not None:
        from ..codegen import ScenarioLayout
        from ..simulation.scenarios import ScenarioError, load_scenario
        from ..simulation.simulate import build_closed_loop, model_for_scenario
        from ..trimming.api import TrimError

        try:
            sc = load_scenario(args.scenario)
        except ScenarioError as exc:
            raise CliError(str(exc)) from None
        model = model_for_scenario(sc)
        try:
            cl = build_closed_loop(model, sc)
        except TrimError as exc:
            raise CliError(f"scenario {sc.name}: {exc}") from None
        c_names = cl.extension.control_names if cl.extension is not None else ()
        layout = ScenarioLayout(sc.name, sc.title, cl.z_names, cl.z0, cl.p, cl.u_trim,
                                cl.n_steps, c_names)
        extra = [f for f in (cl.step, cl.piloted, cl.outputs) if f is not None]
        dt = cl.dt
    else:
        model = build_model_from_args(args)
        extra, dt = [], args.dt
    try:
        opts = CodegenOptions(dt=dt, cc=args.cc, opt_level=args.opt,
                              fast_bspline=not args.casadi_tables, openmp=not args.no_openmp,
                              prefix=args.prefix)
        res = generate(model, args.out, options=opts, force=args.force, extra=extra,
                       scenario=layout)
    except CodegenError as exc:
        raise CliError(str(exc)) from None
    trim_path = None
    if cl is not None and not args.no_trim:
        trim_path = write_trim_point(
            Path(args.out) / "trim_point.txt", cl.z0[:13], cl.u_trim, cl.p,
            key=res.model_hash, comment=f"{model.describe()}; start of scenario {layout.name}")
    elif not args.no_trim:
        from ..trimming.api import trim

        tr = trim(model, args.altitude, args.speed, args.ice_time)
        trim_path = write_trim_point(
            Path(args.out) / "trim_point.txt", np.r_[tr.x, args.ice_time], tr.u, tr.p,
            key=res.model_hash, comment=f"{model.describe()}; level trim at {args.altitude:g} m, "
                                 f"{args.speed:g} m/s, {args.ice_time:g} min of ice")
    if args.json:
        print_json({**res.to_dict(), "trim_point": str(trim_path) if trim_path else None})
        return 0
    print(f"casice codegen: {model.describe()}")
    print(f"  status    {res.status}")
    print(f"  library   {res.library}")
    print(f"  header    {res.header}")
    print(f"  sources   {', '.join(str(s) for s in res.sources)}")
    print(f"  model     {res.model_hash} (model hash: what was built)")
    print(f"  build     {res.key} (build key: how it was built)")
    if layout is not None:
        print(f"  scenario  {layout.name}: closed loop of {len(layout.z_names)} states, "
              f"{layout.n_steps} steps")
    print(f"  functions {', '.join(res.functions)}")
    print(f"  tables    {', '.join(res.tables) or 'CasADi bspline code'}")
    if res.status != "cached":
        print(f"  generate  {res.generate_s:.2f} s, compile {res.compile_s:.2f} s "
              f"({' '.join(res.flags)}, {res.compiler})")
    if trim_path:
        print(f"  trim      {trim_path}")
    return 0
