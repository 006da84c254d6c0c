"""``casice uq``: uncertainty of the icing answer (Monte Carlo and Sobol indices, on Dask)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from .common import (
    CliError,
    add_model_options,
    bounded_int,
    check_out_dir,
    print_json,
    range_help,
)
from .dist_options import add_dist_options, dist_kwargs

__all__ = ["register", "validate"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("uq", help="uncertainty of the icing answer: Monte Carlo over the icing "
                                  "model's parameters, Sobol sensitivity indices")
    add_model_options(p)
    p.add_argument("--n", type=bounded_int("uq --n", 8, 1_000_000, why="Monte Carlo aircraft "
                                           "(each a trim and a linearization)"),
                   default=2000, metavar="N",
                   help=f"Monte Carlo aircraft, {range_help('uq --n')} (rounded up to twice a "
                        "power of two; default 2000)")
    p.add_argument("--seed", type=bounded_int("uq --seed", 0, 2**32 - 1, why="scipy's Sobol' "
                                              "seed"), default=0,
                   help=f"seed of the Sobol' design, {range_help('uq --seed')} (default 0)")
    p.add_argument("--config", default="default", metavar="NAME|FILE",
                   help="distributions of the icing parameters (default: the shipped "
                        "casice/data/uq/default.toml)")
    p.add_argument("--no-plots", action="store_true", help="tables only")
    p.add_argument("--json", action="store_true", help="print the findings as JSON")
    add_dist_options(p, "casice-uq")
    p.set_defaults(func=_run)


def validate(args: argparse.Namespace) -> None:
    """Check the distributed options and --out before the model is built.

    Raises
    ------
    CliError
        A bad --workers or --chunk-size, or an --out folder that cannot be written.
    """
    dist_kwargs(args)
    check_out_dir(args.out)


def _run(args: argparse.Namespace) -> int:
    from ..analysis.distributed import DistributedError, ModelSpec
    from ..analysis.uq import load_uq_config, run_uq

    validate(args)
    cfg = load_uq_config(args.config)
    spec = ModelSpec.from_args(args)
    spec.build()  # a bad model option fails here, in one line, before any worker starts
    out = Path(args.out)
    try:
        res = run_uq(spec, args.n, seed=args.seed, config=cfg, out_dir=out / "chunks",
                     **dist_kwargs(args, announce=True))
    except DistributedError as exc:
        raise CliError(str(exc)) from None
    res.write(out, plots=not args.no_plots)
    head = res.headline()
    if args.json:
        print_json({"model": res.model, "n_aircraft": res.n, "n_base": res.n_base,
                    "seed": res.seed, "config": cfg.source_file,
                    **{k: {"p": v[0], "ci95": [v[1], v[2]]} for k, v in head.items()},
                    "sentences": res.sentences(), "timing": res.timing,
                    "sobol": res.sobol_table(), "out": str(out)})
        return 0
    p, lo, hi = head["p_loss_before_3min"]
    print(f"P(level flight lost before 3 min) = {_f(p)}  (95 % interval {_f(lo)}-{_f(hi)})")
    p, lo, hi = head["p_dutch_roll_level2_at_5min"]
    print(f"P(Dutch roll Level >= 2 at 5 min) = {_f(p)}  (95 % interval {_f(lo)}-{_f(hi)})")
    for s in res.sentences()[:1] + res.sentences()[3:]:  # the P lines are printed above
        print(s)
    ch = res.timing["chunks"]
    print(f"{res.n} aircraft + {res.n_base * len(cfg.names)} Sobol evaluations in "
          f"{res.timing['wall_s']:.0f} s (chunks: {ch['verified']} verified, "
          f"{ch['recomputed']} recomputed, {ch['computed']} computed); tables and figures in "
          f"{out}", file=sys.stderr)
    return 0


def _f(v: float) -> str:
    return "nan" if not math.isfinite(v) else f"{v:.3f}"
