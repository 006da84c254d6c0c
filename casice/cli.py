"""The ``casice`` command line: a thin layer over the library, one module per command."""

from __future__ import annotations

import argparse
import importlib
import re
import sys
import textwrap
from collections.abc import Sequence

from .commands import MODULES
from .commands.common import CliError

__all__ = ["COMMAND_EXIT_STATUS", "EXIT_STATUS", "console_main", "exit_status_text", "main"]

#: What each exit status of ``casice`` means (``casice --help``, docs/cli.md).
EXIT_STATUS: dict[int, str] = {
    0: "success (a sweep with infeasible points is a success: they are listed)",
    1: "the computation failed: no trim at a single point, a failed report stage, a realtime "
       "run over --max-overrun, an output file that could not be written",
    2: "bad arguments or input files: one line on stderr naming the option or file, the value "
       "and the allowed range",
    130: "interrupted (Ctrl-C, SIGINT); finished files are kept, none is half-written",
    143: "terminated (SIGTERM); as 130",
}

#: Where a command's exit status differs from :data:`EXIT_STATUS` (its own ``--help``;
#: "casice": the top-level ``--help``).
COMMAND_EXIT_STATUS: dict[str, dict[int, str]] = {
    "escape": {
        0: "success: the optimum, its re-simulation and the naive strategies are written",
        1: "an output file could not be written (or the start scenario's initial trim fails)",
        2: "bad arguments, or an escape the request cannot have (a start outside the band, a "
           "constraint already broken at the start, an exit the limits cannot reach, IPOPT's "
           "failure): one line naming why",
    },
    "casice": {
        2: "bad arguments or input files, or no COMMAND: one line on stderr naming the option "
           "or file, the value and the allowed range",
    },
    "trim": {
        0: "success; with --ice-times also when points have no trim (each is listed with the "
           "limit that ends trim)",
        1: "a single point (no --ice-times) has no trim: the table or JSON is printed, the "
           "reason is on stderr",
    },
    "envelope": {
        0: "success, also where points have no trim (each names the limit that binds)",
        130: "interrupted: the finished blocks are written, the others are not solved",
        143: "terminated (SIGTERM, also inside IPOPT): as 130",
    },
    "explore": {
        2: "bad arguments, or the explore extra is not installed (pip install "
           "'casice[explore]')",
    },
    "modes": {
        0: "success, also where points have no trim (listed, with the limit that ends trim; "
           "modes graded on the fallback trim unless --fallback none)",
    },
    "simulate": {
        2: "bad arguments, a scenario file that cannot be used, a scenario whose initial trim "
           "fails, or an --out folder that cannot be written (checked before simulating)",
    },
    "codegen": {
        1: "the trim point for trim_point.txt has no trim (the library is written)",
        2: "bad arguments, an --out folder that cannot be written (checked before generating), "
           "no C compiler or a compile error",
    },
    "fmu": {
        1: "the start condition has no trim (no FMU is written)",
        2: "bad arguments, an --out folder that cannot be written, no C compiler or a compile "
           "error, --check without FMPy or a problem FMPy finds",
    },
    "realtime": {
        1: "more than --max-overrun percent of the frames overran, or the scenario's initial "
           "trim fails",
    },
    "report": {
        1: "a report stage failed (the report is written; the stage's section says why)",
    },
}


def exit_status_text(command: str | None = None) -> str:
    """The "exit status" epilog of ``casice --help`` or of one command's ``--help``."""
    codes = {**EXIT_STATUS, **COMMAND_EXIT_STATUS.get(command or "casice", {})}
    return "exit status:\n" + "\n".join(f"  {k:<4} {v}" for k, v in sorted(codes.items()))


class _HelpFormatter(argparse.HelpFormatter):
    """argparse's formatter, except that the lines of a description or epilog are kept.

    Every line is wrapped on its own; an indented ``key  text`` line wraps under its text.
    """

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        out = []
        for line in text.splitlines():
            if not line.strip():
                out.append("")
                continue
            m = re.match(r"(\s+\S+\s+)", line)
            hang = " " * len(m.group(1)) if m else ""
            lead = line[: len(line) - len(line.lstrip())]
            out.append(textwrap.fill(line.strip(), width, initial_indent=indent + lead,
                                     subsequent_indent=indent + hang, break_on_hyphens=False))
        return "\n".join(out)


#: A negative number as an option's value: argparse alone takes ``-1e-3``, ``-inf`` or
#: ``-1:5:1`` for options (then "expected one argument"); with this, they reach the option's
#: own check (its range, or "must be a number" for ``-1x``). No option starts with ``-<digit>``.
_NEGATIVE_NUMBER = re.compile(r"^-(\d|\.\d)\S*$|^-(inf|infinity|nan)$", re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)
        if hasattr(self, "_negative_number_matcher"):  # argparse's own, private
            self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str) -> None:  # one line, exit status 2
        # argparse quotes most values with repr(), but not unrecognized arguments: escape what
        # would break the line (a "\r" or "\n" typed into an argument)
        message = "".join(c if c.isprintable() else repr(c)[1:-1] for c in message)
        self.exit(2, f"{self.prog}: error: {message}\n")


def _parser() -> argparse.ArgumentParser:
    ap = _Parser(
        prog="casice",
        description="Glaze-ice degradation of a twin-engine business jet: trim, linearization, "
                    "handling qualities, simulation and C code generation.",
        epilog=exit_status_text(),
    )
    from .util.version import __version__

    ap.add_argument("--version", action="version", version=f"casice {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in MODULES:
        try:
            mod = importlib.import_module(f".commands.{name}", __package__)
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.endswith(f"commands.{name}"):
                continue  # a command not built yet
            raise
        mod.register(sub)
    for name, p in sub.choices.items():
        if p.epilog is None:
            p.epilog = exit_status_text(name)
    return ap


_command = "casice"  # "casice COMMAND" once the arguments are parsed (for the last line)


def _said_interrupted(code: int) -> None:
    word = "interrupted" if code == 130 else "terminated"
    sys.stderr.write(f"{_command}: {word}\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``casice`` console script; returns the exit status.

    Returns the status instead of raising ``SystemExit``, also for argparse's own errors and
    ``--help``/``--version``. Exit status (:data:`EXIT_STATUS`, per command
    :data:`COMMAND_EXIT_STATUS`): 0 success; 1 a computation failed (no trim at a single point,
    a failed report stage, an output file that could not be written); 2 bad arguments or input
    files (one line naming the option, the value and the range); 130 interrupted (Ctrl-C,
    SIGINT); 143 terminated (SIGTERM). Finished files are kept on 130/143.
    """
    from .util import interrupt

    interrupt.install(on_exit=_said_interrupted)
    try:
        return _main(argv)
    except KeyboardInterrupt:
        _said_interrupted(interrupt.exit_status())
        return interrupt.exit_status()
    except BaseException:
        if interrupt.pending() is None:
            raise
        # an interrupt that surfaced as another error inside CasADi (e.g. "SystemError: ...
        # returned a result with an exception set") is still the interrupt
        _said_interrupted(interrupt.exit_status())
        return interrupt.exit_status()


def console_main() -> None:
    """The ``casice`` console script: :func:`main`, then exit with its status at once.

    Once :func:`main` has returned, the work is done and its files are on disk: SIGINT and
    SIGTERM are blocked, the output streams flushed and the process ends (``os._exit``).
    Python's own finalization is skipped: it restores the default signal handlers, so a Ctrl-C
    landing in it killed the process silently (status -2 instead of the command's status), and
    on a loaded machine it can take seconds (CasADi, IPOPT, SciPy) that a user who pressed
    Ctrl-C should not wait for.
    """
    import os
    import signal

    code = main()
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass  # a closed pipe or stream: nothing more can be said, the status still holds
    os._exit(code)


def _main(argv: Sequence[str] | None) -> int:
    global _command
    from .model.aircraft import AircraftDataError
    from .model.icing import IcingDataError
    from .model.symbolic_model import ModelInputError
    from .trimming.api import TrimError
    from .util import interrupt

    ap = _parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:  # argparse: 2 after its one-line error, 0 after --help/--version
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    if not getattr(args, "func", None):
        ap.print_help()
        return 2
    _command = f"casice {args.command}"
    try:
        return int(args.func(args) or 0)
    except (CliError, AircraftDataError, IcingDataError, ModelInputError, ValueError) as exc:
        print(f"casice {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except TrimError as exc:
        print(f"casice {args.command}: no trim: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # output piped into e.g. head
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:  # a write that failed after the checks (disk full, folder removed)
        print(f"casice {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        _said_interrupted(interrupt.exit_status())
        return interrupt.exit_status()


if __name__ == "__main__":  # pragma: no cover
    console_main()
