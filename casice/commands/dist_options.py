"""Options shared by the commands that run on Dask (``casice uq``, ``casice sweep``)."""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
from typing import Any

from .common import bounded_float, bounded_int, range_help

__all__ = ["add_dist_options", "dist_kwargs"]


def add_dist_options(p: argparse.ArgumentParser, default_out: str) -> None:
    """--workers, --scheduler, --out, --resume, --chunk-size, --connect-timeout, --quiet."""
    g = p.add_argument_group("distributed execution (Dask; pip install 'casice[dist]')")
    g.add_argument("--workers", type=bounded_int("uq, sweep --workers", 0, 1024,
                                                 why="local Dask worker processes; 0 serial"),
                   default=None, metavar="N",
                   help="worker processes of a local Dask cluster (default: one per core; "
                        "serial when Dask is not installed); "
                        "0 runs serially in this process without Dask; "
                        f"{range_help('uq, sweep --workers')}")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask scheduler, e.g. tcp://host:8786 (default: "
                        "$DASK_SCHEDULER_ADDRESS, else a local cluster)")
    g.add_argument("--out", default=default_out, metavar="DIR",
                   help=f"output folder: one file per finished chunk, then the tables "
                        f"(default {default_out})")
    g.add_argument("--resume", action="store_true",
                   help="continue an interrupted run in --out from its finished chunks")
    g.add_argument("--chunk-size", type=bounded_int("uq, sweep --chunk-size", 1, 1_000_000,
                                                    why="items per Dask task"),
                   default=None, metavar="K",
                   help=f"items per task, {range_help('uq, sweep --chunk-size')} (default: "
                        "enough for at least 0.5 s per task)")
    g.add_argument("--connect-timeout", type=bounded_float(
                       "uq, sweep --connect-timeout", 0.0, 3600.0, "s", why="reaching --scheduler",
                       lo_open=True), default=10.0, metavar="S",
                   help="seconds to try reaching --scheduler, "
                        f"{range_help('uq, sweep --connect-timeout')} (default 10)")
    g.add_argument("--quiet", action="store_true", help="no progress bar")


def dist_kwargs(args: argparse.Namespace, announce: bool = False) -> dict[str, Any]:
    """Keyword arguments of :func:`casice.analysis.distributed.run_sweep` from the options.

    Without Dask and without ``--workers``/``--scheduler`` the run is serial (``workers=0``);
    ``announce`` says so on stderr (when the run starts, not when the options are checked).
    """
    from .common import CliError

    if args.workers is not None and args.workers < 0:
        raise CliError(f"--workers must be 0 (serial) or positive, got {args.workers}")
    if args.chunk_size is not None and args.chunk_size < 1:
        raise CliError(f"--chunk-size must be at least 1, got {args.chunk_size}")
    workers = args.workers
    if workers is None and args.scheduler is None and not os.environ.get(
            "DASK_SCHEDULER_ADDRESS") and importlib.util.find_spec("distributed") is None:
        # the default (a local cluster) without the dist extra: the same numbers, serially
        if announce:
            print("casice: Dask is not installed (pip install 'casice[dist]'), so this runs "
                  "serially in this process (--workers 0)", file=sys.stderr)
        workers = 0
    return {"workers": workers, "scheduler": args.scheduler, "resume": args.resume,
            "chunk_size": args.chunk_size, "progress": not args.quiet,
            "connect_timeout_s": args.connect_timeout}
