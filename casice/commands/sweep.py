"""``casice sweep``: a trim/modes grid or a batch of scenarios as Dask tasks."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from .common import (
    CliError,
    add_model_options,
    atomic_write_text,
    check_grid_size,
    check_out_dir,
    parse_values,
)
from .dist_options import add_dist_options, dist_kwargs

__all__ = ["register", "validate"]

#: Grid option -> the option whose range its values must be in (commands/common.py).
_RANGES = {"ice-times": "--ice-times START, STOP", "speeds": "--speed",
           "altitudes": "--altitude"}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sweep", help="trim, linearize and grade a grid of ice times, speeds and "
                                     "altitudes (or simulate a batch of scenarios) on Dask")
    add_model_options(p)
    p.add_argument("--ice-times", default="0:10:0.5", metavar="START:STOP:STEP",
                   help="ice times [min] (stop included; default 0:10:0.5)")
    p.add_argument("--speeds", default=None, metavar="LIST|START:STOP:STEP",
                   help="true airspeeds [m/s] (default: the aircraft's reference)")
    p.add_argument("--altitudes", default=None, metavar="LIST|START:STOP:STEP",
                   help="altitudes [m] (default: the aircraft's reference)")
    p.add_argument("--scenarios", default=None, metavar="A,B,...",
                   help="simulate these scenarios instead (names or files)")
    add_dist_options(p, "casice-sweep")
    p.set_defaults(func=_run)


def _values(text: str | None, default: float, what: str) -> list[float]:
    if text is None:
        return [default]
    return parse_values(text, f"--{what}", _RANGES[what])


def validate(args: argparse.Namespace) -> None:
    """Check the grid, the distributed options and --out before any model or worker starts.

    Raises
    ------
    CliError
        A grid value out of range, a grid past
        :data:`casice.commands.common.MAX_GRID_POINTS` points, an empty --scenarios, a bad
        --workers or --chunk-size, or an --out folder that cannot be written.
    """
    if args.scenarios is not None:
        if not [s for s in args.scenarios.split(",") if s.strip()]:
            raise CliError(f"--scenarios must name scenarios, got {args.scenarios!r}")
    else:
        check_grid_size([len(_values(getattr(args, k.replace("-", "_")), 0.0, k))
                         for k in _RANGES])
    dist_kwargs(args)
    check_out_dir(args.out)


def _run(args: argparse.Namespace) -> int:
    from ..analysis.distributed import (
            MODES_GRID_COLUMNS,
            SCENARIO_COLUMNS,
            DistributedError,
            ModelSpec,
            ModesGridKernel,
            ScenarioKernel,
            modes_grid_items,
            run_sweep,
        )

    validate(args)
    out = Path(args.out)
    if args.scenarios:
        kernel, items = ScenarioKernel(), [s.strip() for s in args.scenarios.split(",")
                                           if s.strip()]
        cols, key, first = SCENARIO_COLUMNS, "summary", ["scenario"]
    else:
        spec = ModelSpec.from_args(args)
        model = spec.build()
        h0, V0 = model.reference_condition
        items = modes_grid_items(_values(args.ice_times, 0.0, "ice-times"),
                                 _values(args.speeds, V0, "speeds"),
                                 _values(args.altitudes, h0, "altitudes"))
        kernel, cols, key, first = ModesGridKernel(spec), MODES_GRID_COLUMNS, "grid", []
    try:
        res = run_sweep(kernel, items, out_dir=out / "chunks", label="casice sweep",
                        **dist_kwargs(args, announce=True))
    except DistributedError as exc:
        raise CliError(str(exc)) from None
    lines = [",".join([*first, *cols])]
    for i, row in enumerate(res.data[key]):
        cells = ["" if not math.isfinite(v) else format(v, ".8g") for v in row]
        lines.append(",".join(([items[i]] if first else []) + cells))
    atomic_write_text(out / "sweep.csv", "\n".join(lines) + "\n")
    print(f"{res.summary()}; table {out / 'sweep.csv'}", file=sys.stderr)
    return 0
