"""``casice explore``: the thesis's selection screens as a local browser app (Dash + Plotly)."""

from __future__ import annotations

import argparse
import sys

from .common import bounded_int, range_help

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "explore", help="interactive browser app: setup, ice-time slider, trim, poles, modes, "
                        "CAP, aerodynamics, envelope, fly (needs the explore extra)",
        description="Start a local web app after the thesis's portal: choose aircraft, initial "
                    "condition and icing channels, move the ice time and see trim, poles, "
                    "MIL-F-8785C levels, CAP, aerodynamics and the envelope follow; fly pilot "
                    "inputs; export scenario TOML and CSV. Needs pip install 'casice[explore]'.")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1; any other prints a warning)")
    p.add_argument("--port", type=bounded_int("explore --port", 1, 65535, why="TCP port"),
                   default=8050, help=f"port, {range_help('explore --port')} (default 8050)")
    p.add_argument("--open", action="store_true", help="open the page in the web browser")
    p.add_argument("--serve", action="store_true",
                   help="run under gunicorn with several worker processes (production WSGI "
                        "server) instead of the development server")
    p.add_argument("--workers", type=bounded_int("explore --workers", 1, 64,
                                                 why="gunicorn worker processes"), default=4,
                   help=f"gunicorn worker processes (--serve), "
                        f"{range_help('explore --workers')} (default 4)")
    p.add_argument("--aircraft", action="append", default=[], metavar="FILE",
                   help="an aircraft .toml file to offer besides the shipped ones (repeatable)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..explore import EXTRA_HINT, extra_missing

    missing = extra_missing()
    if missing is not None:
        print(EXTRA_HINT + f" ({missing} is not installed)", file=sys.stderr)
        return 2
    from ..explore.server import (
        build,
        is_loopback,
        remove_shared,
        run_dev,
        run_gunicorn,
        warm,
    )

    if not is_loopback(args.host):
        print(f"casice explore: warning: binding {args.host}, not loopback: anyone who can "
              "reach this address can use the app (it has no authentication)", file=sys.stderr)
    app, engine = build(args.aircraft, shared=args.serve)
    print("casice explore: precomputing the default configuration ...", file=sys.stderr)
    warm(engine, envelope=args.serve)
    host = f"[{args.host}]" if ":" in args.host else args.host
    url = f"http://{host}:{args.port}/"
    server = f"gunicorn, {args.workers} workers" if args.serve else "development server"
    print(f"casice explore: {url} ({server}; Ctrl-C stops it)", flush=True)
    if args.serve:
        try:
            run_gunicorn(app, args.host, args.port, workers=args.workers,
                         open_browser=args.open)
        finally:
            remove_shared(engine)
    else:
        run_dev(app, args.host, args.port, open_browser=args.open)
    return 0
