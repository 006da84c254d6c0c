"""Modal study: modes and MIL-F-8785C levels vs ice time (the thesis's Figures 71-82).

Trims, linearizes exactly and grades every 10 s of ice time from 0 to 10 min at the thesis
condition (Citation II, 4450 m, 125 m/s, icing "all" with controls) -- level flight until trim
is lost, then the declared fallback (``--fallback``, default the full-throttle descent) -- and
writes to
``--out`` (default studies-out/modes): one PNG per modal parameter with the Level boundaries,
the CAP chart, ``modes_vs_ice.csv`` (with the trim kind of each point),
``relative_change.csv``/``.md`` (clean vs the last trimmable time) and ``derivatives_t*.csv``/
``.md`` (the derivative table, three ways, clean and at the loss of trim).

Run: ``python studies/modes_vs_ice.py [--out DIR] [--step-s 10] [--class II-L] [--category B]``
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from casice import build_model
from casice.analysis.modes_study import (
    changes_tables,
    exposure_windows,
    modes_csv,
    modes_vs_ice,
    window_sentence,
)
from casice.commands.common import atomic_write_text
from casice.linear.derivatives import derivative_table
from casice.plots import save_figure
from casice.plots.modes import MODE_FIGURES, fig_cap_chart, fig_modal_vs_ice


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="studies-out/modes", help="output folder")
    ap.add_argument("--aircraft", default="citation2")
    ap.add_argument("--step-s", type=float, default=10.0, help="ice-time step [s] (default 10)")
    ap.add_argument("--class", dest="aircraft_class", default="II-L")
    ap.add_argument("--category", default="B")
    ap.add_argument("--fallback", default="full-throttle-descent",
                    help="trim past the loss of level trim (full-throttle-descent or none)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    model = build_model(args.aircraft, icing="all", control_icing=True)

    def progress(i: int, n: int) -> None:
        print(f"\r  point {i}/{n}", end="", file=sys.stderr, flush=True)

    study = modes_vs_ice(model, step_s=args.step_s, aircraft_class=args.aircraft_class,
                         category=args.category, fallback=args.fallback, progress=progress)
    print(file=sys.stderr)
    title = model.describe()
    for key in MODE_FIGURES:
        save_figure(fig_modal_vs_ice(study, key, title), out / f"{key}.png")
    save_figure(fig_cap_chart(study, title), out / "cap_chart.png")
    atomic_write_text(out / "modes_vs_ice.csv", modes_csv(study))
    csv, md = changes_tables(study)
    atomic_write_text(out / "relative_change.csv", csv)
    atomic_write_text(out / "relative_change.md", md)
    feas = study.feasible
    for p in (feas[0], feas[-1]):
        tab = derivative_table(model, p.trim)
        stem = f"derivatives_t{p.t_ice_min:.3f}min"
        atomic_write_text(out / f"{stem}.csv", tab.to_csv())
        atomic_write_text(out / f"{stem}.md", tab.to_markdown())
    print(md)
    print(f"trim lost after t_ice = {study.t_max_min:.3f} min ({study.binding}); "
          f"{len(study.points)} points; files in {out}")
    print(f"window: {window_sentence(exposure_windows(study))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
