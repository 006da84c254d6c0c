"""Options and helpers shared by the CLI commands."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..io.fileio import (
    OutputFolderError,
    atomic_write_text,
    check_writable_dir,
    check_writable_file,
    json_ready,
)
from ..io.tomlio import Range, show
from ..model.aircraft import RANGES as AIRCRAFT_RANGES
from ..model.atmosphere import H_MAX_M
from ..simulation.scenarios import DT_MAX_S, MAX_STEPS

__all__ = [
    "MAX_GRID_POINTS",
    "MAX_ICE_TIMES",
    "OPTION_RANGES",
    "CliError",
    "add_condition_options",
    "add_model_options",
    "atomic_write_text",  # re-exported from casice.fileio for the commands
    "bounded_float",
    "bounded_int",
    "build_model_from_args",
    "check_grid_size",
    "check_out_dir",
    "check_out_file",
    "ice_time_range",
    "option_ranges_markdown",
    "parse_ice_times",
    "parse_values",
    "print_json",
    "range_help",
    "show",
    "validate_condition",
]


class CliError(Exception):
    """A bad argument or input: printed as one line, exit status 2."""


def add_model_options(p: argparse.ArgumentParser) -> None:
    """--aircraft, --icing, --no-control-icing, --icing-model."""
    p.add_argument("--aircraft", default="citation2", metavar="NAME|FILE",
                   help="shipped aircraft name or aircraft .toml file (default citation2)")
    p.add_argument("--icing", default="all", metavar="PRESET",
                   help="icing channel preset: nominal, all, lift, drag, moment, lateral, "
                        "lift+drag, lift+drag+moment (default all)")
    p.add_argument("--no-control-icing", action="store_true",
                   help="do not ice the moment control derivatives (Cm_de, Cl_da, Cn_dr)")
    p.add_argument("--icing-model", default="cunningham2012", metavar="NAME|FILE",
                   help="icing parameter set: cunningham2012 (default) or bragg2000")
    p.add_argument("--beyond-severe", choices=("hold", "extrapolate"), default=None,
                   help="past the end of the icing data (5 min): hold every effect (the icing "
                        "file's default) or extrapolate the linear factors to 10 min "
                        "(uncalibrated, labelled so)")


# --------------------------------------------------------------------------- numeric options
#: Most points ``--ice-times START:STOP:STEP`` may expand to. A sweep point costs one trim
#: (about 0.1-1 s) and a few kB of results, so 10,000 points is hours of work and a few tens of
#: MB: past that a typing slip (a step of 1e-9) would only grow memory until the process dies.
MAX_ICE_TIMES: int = 10_000

#: Most points of a product grid (``casice envelope``, ``casice sweep``): ten times the
#: benchmark's 100,000-point trim map, a few hundred MB of results.
MAX_GRID_POINTS: int = 1_000_000

_ICE = Range(0.0, 60.0, "min", "as a scenario's initial.t_ice_min; at most the icing model's "
             "t_model_max_min (10 min shipped; checked after the model is built)")

#: Finite, physically plausible range of every numeric command-line option (the table in
#: docs/cli.md is :func:`option_ranges_markdown`). :func:`bounded_float` adds the ranges that
#: commands declare themselves.
OPTION_RANGES: dict[str, Range] = {
    "--altitude": Range(0.0, H_MAX_M, "m", "the atmosphere model's range"),
    "--speed": Range(10.0, 400.0, "m/s", "as reference.V_m_s in an aircraft file: below any "
                     "stall speed to above the subsonic range"),
    "--ice-time": _ICE,
    "--ice-times START, STOP": _ICE,
    "--ice-times STEP": Range(0.0, 60.0, "min", f"and at most {MAX_ICE_TIMES:,} points "
                              "(checked)", lo_open=True),
    "--gamma-deg": Range(-30.0, 30.0, "deg", "steady climb or descent (the trim's limit)",
                         lo_open=True, hi_open=True),
    "--bank-deg": Range(-80.0, 80.0, "deg", "steady turn (80 deg is 5.8 g; the trim's limit) "
                        "or engine-out bank", lo_open=True, hi_open=True),
    "--load-factor": Range(1.0, 5.75, "g", "level turn up to 80 deg of bank (1/cos 80 deg = "
                           "5.76)"),
    "--sideslip-deg": Range(-30.0, 30.0, "deg", "engine-out steady sideslip"),
    "--masses": AIRCRAFT_RANGES["mass.mass_kg"],
    "--throttle": Range(0.0, 1.0, "", "fraction of the maximum thrust"),
    "codegen --dt": Range(1e-4, DT_MAX_S, "s", "RK4 step: 10 kHz to scenarios.DT_MAX_S (RK4 "
                          "stability on the fastest mode, roll)"),
    "realtime --duration": Range(0.02, MAX_STEPS * 0.02, "s", f"one 50 Hz frame to "
                                 f"{MAX_STEPS:,} frames (scenarios.MAX_STEPS; 5.6 h)"),
    "realtime --max-overrun": Range(0.0, 100.0, "%", "a share of the frames"),
    "realtime --fg": Range(1, 65535, "", "UDP port"),
}


def _range_for(name: str, lo: float | None, hi: float | None, unit: str, why: str,
               lo_open: bool, hi_open: bool) -> Range:
    if lo is None and hi is None:
        try:
            return OPTION_RANGES[name]
        except KeyError:
            raise KeyError(f"no range for {name!r} in OPTION_RANGES; give lo and hi") from None
    if lo is None or hi is None:
        raise ValueError(f"{name}: give both lo and hi (or neither: the OPTION_RANGES entry)")
    rng = Range(lo, hi, unit, why, lo_open, hi_open)
    known = OPTION_RANGES.setdefault(name, rng)
    if (known.lo, known.hi, known.lo_open, known.hi_open) != (lo, hi, lo_open, hi_open):
        raise ValueError(f"{name} is declared with two ranges: {known.text()} and {rng.text()}")
    return rng


def bounded_float(name: str, lo: float | None = None, hi: float | None = None, unit: str = "",
                  *, why: str = "", lo_open: bool = False, hi_open: bool = False
                  ) -> Any:
    """An argparse ``type=``: a finite number within a range, else a one-line error.

    Parameters
    ----------
    name
        The option (``"--speed"``); its range in :data:`OPTION_RANGES` is used when ``lo`` and
        ``hi`` are not given, and a range that is given is added there (for the docs).
    lo, hi
        Bounds in ``unit``.
    unit
        Unit shown in the message ("" for non-dimensional).
    why
        Why the bounds are where they are (the docs table).
    lo_open, hi_open
        Exclude the bound itself.

    Returns
    -------
    callable
        ``parse(text) -> float``; raises :class:`argparse.ArgumentTypeError` (argparse then
        prints ``casice CMD: error: argument --speed: must be in [10, 400] m/s, got inf`` and
        exits with status 2) for text that is not a number, NaN, infinities and values out of
        range.
    """
    rng = _range_for(name, lo, hi, unit, why, lo_open, hi_open)

    def parse(text: str) -> float:
        try:
            v = float(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(
                f"must be a number in {rng.text()}, got {show(text)}") from None
        problem = rng.violation(v)
        if problem:
            raise argparse.ArgumentTypeError(problem)
        return v

    parse.__name__ = name.lstrip("-").replace("-", "_") or "number"
    parse.range = rng  # type: ignore[attr-defined]
    return parse


def bounded_int(name: str, lo: int | None = None, hi: int | None = None, unit: str = "", *,
                why: str = "") -> Any:
    """An argparse ``type=``: an integer within ``[lo, hi]`` (see :func:`bounded_float`)."""
    rng = _range_for(name, lo, hi, unit, why, False, False)

    def parse(text: str) -> int:
        try:
            v = int(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(
                f"must be a whole number in {rng.text()}, got {show(text)}") from None
        if not rng.lo <= v <= rng.hi:
            raise argparse.ArgumentTypeError(f"must be in {rng.text()}, got {v}")
        return v

    parse.__name__ = name.lstrip("-").replace("-", "_") or "integer"
    parse.range = rng  # type: ignore[attr-defined]
    return parse


def _expand(text: str, rng: Range, step: Range, *, lists: bool, cap: int,
            unit_hint: str) -> tuple[float, ...]:
    """``START:STOP:STEP`` (stop included) or, with ``lists``, ``A,B,C``, each value in ``rng``.

    Raises ``argparse.ArgumentTypeError`` with one line: the part that is wrong, the value and
    the range, or the number of points past ``cap``.
    """
    text = str(text)
    form = (f"must be START:STOP:STEP{' or A,B,C' if lists else ''} {unit_hint}, got "
            f"{show(text)}")
    if lists and ":" not in text:
        try:
            vals = tuple(float(v) for v in text.split(",") if v.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(form) from None
        if not vals:
            raise argparse.ArgumentTypeError(form)
        for v in vals:
            problem = rng.violation(v)
            if problem:
                raise argparse.ArgumentTypeError(f"values {problem} (in {show(text)})")
        if len(vals) > cap:
            raise argparse.ArgumentTypeError(f"{len(vals):,} values, more than {cap:,}")
        return vals
    parts = text.split(":")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(form)
    try:
        start, stop, inc = (float(v) for v in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(form) from None
    for what, v, r in (("START", start, rng), ("STOP", stop, rng), ("STEP", inc, step)):
        problem = r.violation(v)
        if problem:
            raise argparse.ArgumentTypeError(f"{what} {problem} (in {show(text)})")
    if stop < start:
        raise argparse.ArgumentTypeError(f"STOP must be >= START, got {show(text)}")
    n = int(math.floor((stop - start) / inc + 1e-9)) + 1
    if n > cap:
        count = f"{n:,}" if n < 10**7 else f"{float(n):.3g}"
        raise argparse.ArgumentTypeError(
            f"{show(text)} is {count} points, more than {cap:,}: use a larger STEP")
    return tuple(round(start + i * inc, 10) for i in range(n))


def ice_time_range(text: str) -> tuple[float, ...]:
    """An argparse ``type=`` for ``--ice-times START:STOP:STEP`` [min], stop included.

    Parameters
    ----------
    text
        ``START:STOP:STEP``: START and STOP within ``[0, 60]`` min with STOP >= START, STEP in
        ``(0, 60]`` min, at most :data:`MAX_ICE_TIMES` points.

    Returns
    -------
    tuple of float
        The ice times (rounded to 1e-10 min, so 0.1 steps print as 0.3, not 0.30000000000000004).

    Raises
    ------
    argparse.ArgumentTypeError
        One line with the reason, the value and the allowed range.
    """
    return _expand(text, _ICE, OPTION_RANGES["--ice-times STEP"], lists=False,
                   cap=MAX_ICE_TIMES, unit_hint="in minutes (e.g. 0:6:0.5)")


def parse_values(text: str, option: str, rng: Range | str, *, cap: int = MAX_ICE_TIMES
                 ) -> list[float]:
    """The values of a grid option: ``START:STOP:STEP`` (stop included) or ``A,B,C``.

    Parameters
    ----------
    text
        What was given.
    option
        The option, for the message (``"--speeds"``).
    rng
        The range of every value, or the name of an option in :data:`OPTION_RANGES` whose
        range applies (``"--speed"``).
    cap
        Most values (default :data:`MAX_ICE_TIMES`).

    Returns
    -------
    list of float
        The values; STEP must be positive, every value finite and within ``rng``.

    Raises
    ------
    CliError
        One line naming the option, the value and the range.
    """
    r = OPTION_RANGES[rng] if isinstance(rng, str) else rng
    try:
        return list(_expand(text, r, Range(0.0, math.inf, r.unit, lo_open=True), lists=True,
                            cap=cap, unit_hint=f"[{r.unit}]" if r.unit else ""))
    except argparse.ArgumentTypeError as exc:
        raise CliError(f"{option} {exc}") from None


def check_grid_size(sizes: Sequence[int], cap: int | None = None) -> int:
    """The number of points of a product grid, refused past ``cap`` (before allocating it).

    Parameters
    ----------
    sizes
        Points on each axis.
    cap
        Most points (default :data:`MAX_GRID_POINTS`).

    Returns
    -------
    int
        The product.

    Raises
    ------
    CliError
        Past ``cap``, with the product written out.
    """
    cap = MAX_GRID_POINTS if cap is None else cap
    n = math.prod(sizes)
    if n > cap:
        raise CliError(f"the grid is {' x '.join(map(str, sizes))} = {n:,} points, more than "
                       f"{cap:,}: use fewer values on an axis")
    return n


def option_ranges_markdown() -> str:
    """The ranges of the numeric options as a markdown table (docs/cli.md)."""
    rows = ["| option | unit | range | why |", "|---|---|---|---|"]
    for key, r in OPTION_RANGES.items():
        plain = Range(r.lo, r.hi, "", "", r.lo_open, r.hi_open).text()
        rows.append(f"| `{key}` | {r.unit or '-'} | {plain} | {r.why} |")
    return "\n".join(rows)


def range_help(name: str) -> str:
    """The range of option ``name`` for its help text: ``[10, 400] m/s`` (``%`` escaped)."""
    return OPTION_RANGES[name].text().replace("%", "%%")


def add_condition_options(p: argparse.ArgumentParser) -> None:
    """Flight condition and ice-time options shared by ``trim`` and ``modes``."""
    p.add_argument("--altitude", type=bounded_float("--altitude"), default=None, metavar="M",
                   help=f"altitude, {range_help('--altitude')} (default: the aircraft's "
                        "reference, 4450 for citation2)")
    p.add_argument("--speed", type=bounded_float("--speed"), default=None, metavar="M_S",
                   help=f"true airspeed, {range_help('--speed')} (default: the aircraft's "
                        "reference)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--ice-time", type=bounded_float("--ice-time"), default=None, metavar="MIN",
                   help=f"time in icing, {range_help('--ice-time')} and at most the icing "
                        "model's end (10 min shipped) (default 0)")
    g.add_argument("--ice-times", type=ice_time_range, default=None, metavar="START:STOP:STEP",
                   help=f"a range of ice times [min], e.g. 0:6:0.5 (stop included; at most "
                        f"{MAX_ICE_TIMES:,} points)")
    p.add_argument("--maneuver", default="level", choices=("level", "climb", "turn", "engine-out"))
    p.add_argument("--gamma-deg", type=bounded_float("--gamma-deg"), default=0.0, metavar="DEG",
                   help=f"flight-path angle, {range_help('--gamma-deg')} (default 0)")
    p.add_argument("--bank-deg", type=bounded_float("--bank-deg"), default=None, metavar="DEG",
                   help=f"bank angle, {range_help('--bank-deg')} (turn, engine-out)")
    p.add_argument("--failed-engine", default="left", choices=("left", "right"),
                   help="engine-out: which engine is failed (default left)")


def validate_condition(args: argparse.Namespace) -> None:
    """Checks of the condition options against each other (no model needed).

    Raises
    ------
    CliError
        A climb without a flight-path angle, a turn without bank (or load factor), a turn that
        is not level, or an option the manoeuvre would silently ignore.
    """
    man = args.maneuver
    bank = getattr(args, "bank_deg", None)
    nz = getattr(args, "load_factor", None)
    beta = getattr(args, "sideslip_deg", None)
    if man == "climb" and args.gamma_deg == 0:
        raise CliError("--maneuver climb needs --gamma-deg (positive climbs, negative descends)")
    if man == "turn":
        if bank is None and nz is None:
            raise CliError("--maneuver turn needs --bank-deg" + (
                " or --load-factor" if hasattr(args, "load_factor") else ""))
        if bank is not None and nz is not None:
            raise CliError("give --bank-deg or --load-factor for a turn, not both")
        if bank == 0:
            raise CliError("--maneuver turn needs a non-zero --bank-deg")
        if args.gamma_deg != 0:
            raise CliError(f"turn trims are level turns: --gamma-deg must be 0, got "
                           f"{args.gamma_deg:g}")
    elif nz is not None:
        raise CliError(f"--load-factor applies to --maneuver turn only (got --maneuver {man})")
    if bank is not None and man not in ("turn", "engine-out"):
        raise CliError(f"--bank-deg applies to --maneuver turn or engine-out only (got "
                       f"--maneuver {man})")
    if beta is not None:
        if man != "engine-out":
            raise CliError(f"--sideslip-deg applies to --maneuver engine-out only (got "
                           f"--maneuver {man})")
        if bank is not None:
            raise CliError("engine-out: give --sideslip-deg or --bank-deg, not both")


def parse_ice_times(args: argparse.Namespace) -> list[float]:
    """Ice times from --ice-time or --ice-times START:STOP:STEP (stop included).

    ``args.ice_times`` is what :func:`ice_time_range` returned, or the text for it (a
    namespace built in code).

    Raises
    ------
    CliError
        A malformed or too long range given as text.
    """
    if args.ice_times is None:
        return [0.0 if args.ice_time is None else float(args.ice_time)]
    if isinstance(args.ice_times, str):
        try:
            return list(ice_time_range(args.ice_times))
        except argparse.ArgumentTypeError as exc:
            raise CliError(f"--ice-times {exc}") from None
    return [float(t) for t in args.ice_times]


# --------------------------------------------------------------------------- output folders
def check_out_dir(path: str | os.PathLike[str], option: str = "--out") -> Path:
    """Check, before any work, that files can be written into the folder ``path``.

    :func:`casice.io.fileio.check_writable_dir` with the option in the message; nothing is
    created or left behind.

    Parameters
    ----------
    path
        The output folder (it may not exist yet).
    option
        The option it came from, for the message.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    CliError
        One line naming the option, the path and the reason: empty, a file (or a path below
        one), not writable, or a name the system refuses (too long, a symlink loop).
    """
    try:
        return check_writable_dir(path)
    except OutputFolderError as exc:
        raise CliError(f"{option}: {exc}") from None


def check_out_file(path: str | os.PathLike[str], option: str = "--out") -> Path:
    """Check, before any work, that the file ``path`` can be written.

    :func:`casice.io.fileio.check_writable_file` with the option in the message: an empty path,
    a folder, a device (``/dev/null``), a named pipe, a symbolic link to nothing or an
    unwritable folder is refused; nothing is created.

    Raises
    ------
    CliError
        One line naming the option, the path and the reason.
    """
    try:
        return check_writable_file(path)
    except OutputFolderError as exc:
        raise CliError(f"{option}: {exc}") from None


def build_model_from_args(args: argparse.Namespace):
    """The model selected by the model options."""
    from ..model.symbolic_model import build_model

    return build_model(args.aircraft, icing=args.icing, control_icing=not args.no_control_icing,
                       icing_model=args.icing_model,
                       beyond_severe=getattr(args, "beyond_severe", None))


def condition_defaults(model, args: argparse.Namespace) -> tuple[float, float]:
    """Altitude and speed: given, or the aircraft's reference condition."""
    ref = model.aircraft.reference
    h = args.altitude if args.altitude is not None else ref.get("h_m", 4450.0)
    V = args.speed if args.speed is not None else ref.get("V_m_s", 125.0)
    return float(h), float(V)


def print_json(obj: Any) -> None:
    """Print JSON (non-finite floats as null)."""
    json.dump(json_ready(obj), sys.stdout, indent=2)
    sys.stdout.write("\n")
