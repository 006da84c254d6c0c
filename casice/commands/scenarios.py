"""``casice scenarios``: list the shipped flight scenarios, or copy one to edit."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import CliError, check_out_file, print_json

__all__ = ["register", "run", "validate"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "scenarios", help="list the shipped flight scenarios, or copy one to edit",
        description="The scenarios that casice simulate, the report and the explorer fly ship "
                    "inside the package (docs/simulation.md describes their format). --list "
                    "names them with their titles; --copy NAME writes NAME.toml into the "
                    "current folder (or --to FILE) to edit and fly with casice simulate FILE.")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--list", action="store_true", help="name every shipped scenario, with its "
                                                        "title")
    g.add_argument("--copy", default=None, metavar="NAME",
                   help="copy the shipped scenario NAME to NAME.toml (or --to FILE)")
    p.add_argument("--to", default=None, metavar="FILE",
                   help="with --copy: where to write it (default NAME.toml here; an existing "
                        "file is not overwritten)")
    p.add_argument("--json", action="store_true", help="with --list: print JSON")
    p.set_defaults(func=run)


def _shipped(name: str) -> Path:
    """The shipped file of scenario ``name``, or a one-line error naming the choices."""
    from ..simulation.scenarios import _scenario_dir, available_scenarios

    names = available_scenarios()
    if name not in names:
        import difflib

        near = difflib.get_close_matches(name, names, n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise CliError(f"--copy: no shipped scenario {name!r}{hint}; casice scenarios --list "
                       "names them")
    return _scenario_dir() / f"{name}.toml"


def validate(args: argparse.Namespace) -> None:
    """Check the options before anything is read or written.

    Raises
    ------
    CliError
        One line: an unknown scenario name, --to without --copy, --json without --list, or a
        destination that exists or cannot be written.
    """
    if args.to is not None and args.copy is None:
        raise CliError("--to goes with --copy NAME")
    if args.json and not args.list:
        raise CliError("--json goes with --list")
    if args.copy is not None:
        _shipped(args.copy)
        dest = Path(args.to if args.to is not None else f"{args.copy}.toml")
        if dest.exists() or dest.is_symlink():
            raise CliError(f"--to: {dest} exists; casice scenarios never overwrites a file "
                           "(remove it or give another --to)")
        check_out_file(dest, "--to")


def run(args: argparse.Namespace) -> int:
    """``casice scenarios``: 0; 2 for a bad name or destination (one line)."""
    validate(args)
    from ..io.fileio import atomic_write_text
    from ..io.tomlio import tomllib
    from ..simulation.scenarios import available_scenarios

    if args.list:
        rows = []
        for name in available_scenarios():
            with open(_shipped(name), "rb") as f:
                data = tomllib.load(f)
            rows.append({"name": name, "title": str(data.get("title", "")),
                         "duration_s": data.get("duration_s")})
        if args.json:
            print_json(rows)
        else:
            width = max(len(r["name"]) for r in rows)
            for r in rows:
                print(f"{r['name']:<{width}}  {r['title']}")
        return 0
    src = _shipped(args.copy)
    dest = Path(args.to if args.to is not None else f"{args.copy}.toml")
    atomic_write_text(dest, src.read_text(encoding="utf-8"))
    print(f"wrote {dest} (the shipped scenario {args.copy!r}); fly it with: casice simulate "
          f"{dest}")
    return 0
