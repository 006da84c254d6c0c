"""``casice envelope``: a trim map over ice time, speed, altitude, mass, bank and flight path."""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

from .common import (
    CliError,
    add_model_options,
    bounded_float,
    bounded_int,
    build_model_from_args,
    check_grid_size,
    check_out_dir,
    check_out_file,
    parse_values,
    print_json,
    range_help,
)

__all__ = ["parse_axis", "register", "validate"]

#: Command-line option -> grid axis of :func:`casice.trimming.grid.trim_grid`.
_AXIS_OPTIONS: dict[str, str] = {
    "ice_times": "t_ice_min", "speeds": "speed_m_s", "altitudes": "altitude_m",
    "masses": "mass_kg", "banks": "bank_deg", "gammas": "gamma_deg",
}
#: Grid option -> the option whose range every value must be in (commands/common.py).
_AXIS_RANGES: dict[str, str] = {
    "ice-times": "--ice-times START, STOP", "speeds": "--speed", "altitudes": "--altitude",
    "masses": "--masses", "banks": "--bank-deg", "gammas": "--gamma-deg",
}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "envelope", help="trim map over ice time, speed, altitude, mass, bank, flight path",
        description="Trim every point of a product of conditions (block-separable NLPs, "
                    "block by block) and write the table: <out>.npz with a JSON sidecar and "
                    "<out>.csv. Infeasible points carry the limit that binds and how far it "
                    "is exceeded. Ctrl-C stops after the current block and writes the blocks "
                    "finished so far.")
    add_model_options(p)
    axes = p.add_argument_group("grid axes (START:STOP:STEP, stop included, or a list A,B,C)")
    axes.add_argument("--ice-times", default=None, metavar="RANGE",
                      help="ice times [min] (default 0:10:0.5)")
    axes.add_argument("--speeds", default=None, metavar="RANGE",
                      help="true airspeeds [m/s] (default: the aircraft's reference)")
    axes.add_argument("--altitudes", default=None, metavar="RANGE",
                      help="altitudes [m] (default: the aircraft's reference)")
    axes.add_argument("--masses", default=None, metavar="RANGE", help="masses [kg]")
    axes.add_argument("--banks", default=None, metavar="RANGE",
                      help="bank angles [deg] (--maneuver turn or engine-out)")
    axes.add_argument("--gammas", default=None, metavar="RANGE",
                      help="flight-path angles [deg] (level or climb)")
    p.add_argument("--maneuver", default="level", choices=("level", "climb", "turn",
                                                           "engine-out"))
    p.add_argument("--bank-deg", type=bounded_float("--bank-deg"), default=None, metavar="DEG",
                   help=f"bank angle when not a grid axis (turn), {range_help('--bank-deg')}")
    p.add_argument("--failed-engine", default="left", choices=("left", "right"))
    p.add_argument("--throttle", type=bounded_float("--throttle"), default=None, metavar="X",
                   help=f"fix both throttles, {range_help('--throttle')}")
    p.add_argument("--fallback", default="none", choices=("none", "full-throttle-descent"),
                   help="where the requested trim is lost, trim the fallback")
    p.add_argument("--block-size", type=bounded_int(
                       "envelope --block-size", 1, 100_000,
                       why="points per block NLP: its Jacobians take about 2 kB a point"),
                   default=2000, metavar="N",
                   help=f"points per block NLP, {range_help('envelope --block-size')} "
                        "(default 2000)")
    p.add_argument("--out", default="trim_grid", metavar="PATH",
                   help="output path without extension (default ./trim_grid)")
    p.add_argument("--netcdf", action="store_true",
                   help="also write <out>.nc (needs the optional xarray package)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run)


def parse_axis(text: str, option: str) -> list[float]:
    """Values of a grid option: ``START:STOP:STEP`` (stop included) or ``A,B,C``.

    Parameters
    ----------
    text
        What was given.
    option
        The option without its dashes (``"speeds"``); its values must lie in the range of the
        matching single option (``--speed``), at most 10,000 of them.

    Returns
    -------
    list of float
        The values.

    Raises
    ------
    CliError
        One line naming the option, the value and the range.
    """
    return parse_values(text, f"--{option}", _AXIS_RANGES.get(option, "--speed"))


def validate(args: argparse.Namespace) -> dict[str, list[float]]:
    """The grid the options ask for, checked before any model is built.

    Returns
    -------
    dict
        Grid axis -> values (default: ice times 0:10:0.5).

    Raises
    ------
    CliError
        A grid value out of range, a grid past :data:`casice.commands.common.MAX_GRID_POINTS`
        points, a bank option the manoeuvre would ignore (--banks or --bank-deg outside a
        turn or engine-out trim), a turn without bank, or an --out whose folder cannot be
        written.
    """
    grid: dict[str, list[float]] = {}
    for opt, axis in _AXIS_OPTIONS.items():
        text = getattr(args, opt)
        if text is not None:
            grid[axis] = parse_axis(text, opt.replace("_", "-"))
    if not grid:
        grid["t_ice_min"] = parse_axis("0:10:0.5", "ice-times")
    _check_maneuver_axes(args, grid)
    check_grid_size([len(v) for v in grid.values()])
    out = Path(args.out)
    if not args.out or not out.name or out.name in (".", "..") or args.out.endswith("/"):
        raise CliError(f"--out must name the output files (a path without extension), got "
                       f"{args.out!r}")
    base = out.with_suffix("") if out.suffix in (".npz", ".json") else out
    if os.path.exists(out) and not out.is_file():  # /dev/null, a folder: not a file stem
        kind = ("a folder" if out.is_dir() else "a device or other special file, not a "
                "path for files")
        eg = f" (e.g. {out}/map)" if out.is_dir() else ""
        raise CliError(f"--out {args.out} is {kind}; give a path without extension for "
                       f"the files <out>.npz, <out>.json and <out>.csv{eg}")
    for ext in (".npz", ".json", ".csv", *((".nc",) if args.netcdf else ())):
        check_out_file(Path(str(base) + ext), "--out")
    check_out_dir(out.parent, "--out")
    return grid


def _check_maneuver_axes(args: argparse.Namespace, grid: dict[str, list[float]]) -> None:
    """Refuse a bank or flight-path option the manoeuvre would ignore or cannot fly."""
    man = args.maneuver
    banked = "bank_deg" in grid or args.bank_deg is not None
    if banked and man not in ("turn", "engine-out"):
        opt = "--banks" if "bank_deg" in grid else "--bank-deg"
        raise CliError(f"{opt} applies to --maneuver turn or engine-out only (got --maneuver "
                       f"{man}, which is flown wings level)")
    if "bank_deg" in grid and args.bank_deg is not None:
        raise CliError("give --banks (an axis) or --bank-deg (one bank angle), not both")
    if man == "turn":
        if not banked:
            raise CliError("--maneuver turn needs --banks or --bank-deg")
        if 0.0 in grid.get("bank_deg", []) or args.bank_deg == 0:
            raise CliError("--maneuver turn needs non-zero bank angles (0 is level flight)")
        if any(g != 0 for g in grid.get("gamma_deg", [])):
            raise CliError("turn trims are level turns: --gammas must be 0 with --maneuver "
                           "turn")


class _Bar:
    """A one-line progress bar on stderr."""

    def __init__(self, enabled: bool):
        self.enabled = enabled and sys.stderr.isatty()
        self.t0 = time.perf_counter()

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        w = 30
        k = int(w * done / max(total, 1))
        el = time.perf_counter() - self.t0
        eta = el / done * (total - done) if done else math.nan
        sys.stderr.write(f"\r  [{'#' * k}{'.' * (w - k)}] block {done}/{total}  "
                         f"{el:6.1f} s  eta {eta:6.1f} s")
        if done == total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    from ..trimming.grid import trim_grid

    grid = validate(args)
    model = build_model_from_args(args)
    kw = {"failed_engine": args.failed_engine, "throttle": args.throttle}
    if args.bank_deg is not None:
        kw["bank_deg"] = args.bank_deg
    n = 1
    for v in grid.values():
        n *= len(v)
    print(f"casice envelope: {n} points ({' x '.join(f'{len(v)} {k}' for k, v in grid.items())}"
          f"), blocks of {args.block_size}", file=sys.stderr)
    g = trim_grid(model, grid, maneuver=args.maneuver, fallback=args.fallback,
                  block_size=args.block_size, progress=_Bar(not args.no_progress), **kw)
    out = Path(args.out)
    npz, meta = g.save(out)
    csv_path = g.to_csv(out.with_suffix(".csv") if out.suffix not in (".npz", ".json")
                        else out.with_suffix(".csv"))
    files = [str(npz), str(meta), str(csv_path)]
    if args.netcdf:
        files.append(str(g.to_netcdf(Path(str(out.with_suffix("")) + ".nc"))))
    if args.json:
        print_json({"points": g.size, "solved": int(g.data["solved"].sum()),
                    "feasible": int(g.data["feasible"].sum()), "complete": g.complete,
                    "seconds": g.seconds, "files": files})
    else:
        print(g.summary())
        for f in files:
            print(f"  wrote {f}")
    if not g.complete:
        from ..util import interrupt

        code = interrupt.exit_status()  # 130 Ctrl-C, 143 SIGTERM
        word = "terminated" if code == 143 else "interrupted"
        print(f"casice envelope: {word}: kept the {int(g.data['solved'].sum())} points "
              f"of the finished blocks", file=sys.stderr)
        return code
    return 0
