"""``casice report``: the arguments become one :func:`casice.report.run_report` call."""

from __future__ import annotations

import argparse
import sys
import time

from .common import add_model_options, build_model_from_args, check_out_dir

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    from ..hq.grading import CATEGORIES, CLASSES

    p = sub.add_parser("report", help="the whole icing study as a report (HTML, Markdown, CSV)")
    add_model_options(p)
    p.add_argument("--out", default="casice-report", help="output folder (default casice-report)")
    p.add_argument("--quick", action="store_true", help="coarse, fast run (seconds)")
    p.add_argument("--class", dest="aircraft_class", default="II-L", choices=CLASSES,
                   help="MIL-F-8785C aircraft class for the grading (default II-L)")
    p.add_argument("--category", default="B", choices=CATEGORIES,
                   help="MIL-F-8785C flight-phase category (default B)")
    p.set_defaults(func=_run)


def _progress(msg: str) -> None:
    print(msg, flush=True)


def _run(args: argparse.Namespace) -> int:
    from ..report import run_report
    from ..report.run import check_writable

    check_out_dir(args.out)  # empty, a file, a device, a dangling link: refused, nothing made
    check_writable(args.out)  # before building the model: a bad folder fails at once
    t0 = time.perf_counter()
    model = build_model_from_args(args)
    res = run_report(model, args.out, quick=args.quick, progress=_progress,
                     aircraft_class=args.aircraft_class, category=args.category,
                     build_seconds=time.perf_counter() - t0)
    if res.interrupted:
        word = "terminated" if res.exit_code == 143 else "interrupted"
        print(f"casice report: {word} during stage '{res.interrupted}'; finished stages "
              f"are in {res.index_html}", file=sys.stderr)
    elif res.failed:
        print(f"casice report: stage(s) failed: {', '.join(res.failed)} (see "
              f"{res.index_html})", file=sys.stderr)
    else:
        print(f"casice report: wrote {res.index_html}, report.md and data/ in "
              f"{res.seconds:.1f} s")
    return res.exit_code
