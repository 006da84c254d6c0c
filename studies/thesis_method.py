"""The thesis's linearization method beside the exact one: modes vs ice time, side by side.

Runs :func:`casice.linear.small_perturbation.compare_methods` (the exact AD linearization and the
thesis pipeline's variants: gradient derivatives in the textbook small-perturbation equations)
at the thesis condition (Citation II, 4450 m, 125 m/s, icing "all" with controls) every
``--step-s`` of ice time from 0 to ``--t-max`` min and at the last ice time of the level trim;
past it every method uses the modal study's fallback trim (``--fallback``, default the
full-throttle descent at the same speed), labelled; points without any trim are kept and
labelled. Writes to ``--out`` (default studies-out/thesis_method):

* ``side_by_side.csv`` / ``.md``: per ice time and method the eigenvalues, wn, zeta, tau, CAP,
  MIL-F-8785C levels; the Markdown adds the trends, the most degraded damping ratio and the
  Level changes per method; ``side_by_side_short.md`` the same at whole minutes and the last
  trimmable time;
* ``decomposition_<variant>.csv`` / ``.md``: each dimensional derivative of a variant swapped
  alone into the exact form (= the exact model);
* ``attribution_exact.csv`` / ``.md``: each term of the exact model held at its clean value;
  both also ``*_to_last_graded`` (to the last point on the fallback trim) when the study
  continues past the loss of trim;
* ``nominal_modes.md``: clean modes, exact vs the TU Delft textbook models and the flight test;
* ``methods_vs_ice.png``: wn and zeta of the short period, phugoid and Dutch roll vs ice time.

Run: ``python studies/thesis_method.py [--out DIR] [--step-s 10] [--t-max 10]
[--gamma-deg 0] [--fallback NAME] [--class II-L] [--category B]``
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from casice import build_model
from casice.analysis.textbook import nominal_modes
from casice.commands.common import atomic_write_text
from casice.linear.small_perturbation import (
    DEFAULT_VARIANTS,
    compare_methods,
    term_decomposition,
    trend_attribution,
)
from casice.plots import save_figure
from casice.plots.thesis_method import fig_methods_vs_ice
from casice.trimming.api import max_exposure


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="studies-out/thesis_method", help="output folder")
    ap.add_argument("--step-s", type=float, default=10.0, help="ice-time step [s] (default 10)")
    ap.add_argument("--t-max", type=float, default=10.0, help="last ice time [min] (default 10)")
    ap.add_argument("--gamma-deg", type=float, default=0.0,
                    help="flight-path angle of the trim [deg] (default 0: level)")
    ap.add_argument("--fallback", default=None,
                    help="fallback trim past the loss of trim (casice.trimming.api.FALLBACKS; "
                         "'none' to leave those points ungraded); default the modal study's")
    ap.add_argument("--class", dest="aircraft_class", default="II-L")
    ap.add_argument("--category", default="B")
    args = ap.parse_args(argv)
    if not (args.step_s > 0 and args.t_max >= 0):
        ap.error("--step-s must be > 0 and --t-max >= 0")
    out = Path(args.out)
    model = build_model("citation2", icing="all", control_icing=True)
    n = int(np.floor(args.t_max * 60.0 / args.step_s + 1e-9))
    times = [round(i * args.step_s / 60.0, 10) for i in range(n + 1)]
    cond = {"gamma_deg": args.gamma_deg} if args.gamma_deg else {}
    # the last trimmable ice time itself (trim is lost between two grid points)
    exp = max_exposure(model, altitude_m=4450.0, speed_m_s=125.0, **cond)
    if exp.binding is not None and 0.0 < exp.t_max_min < args.t_max:
        times = sorted({*times, round(exp.t_max_min, 6)})
    cmp = compare_methods(model, times, DEFAULT_VARIANTS, fallback=args.fallback,
                          aircraft_class=args.aircraft_class, category=args.category, **cond)
    atomic_write_text(out / "side_by_side.csv", cmp.to_csv())
    atomic_write_text(out / "side_by_side.md", cmp.to_markdown())
    whole = [t for t in range(int(args.t_max) + 1)]
    last_ok = [p.t_ice_min for p in cmp.of("exact") if p.feasible]
    short = sorted({*whole, *(last_ok[-1:])})
    atomic_write_text(out / "side_by_side_short.md", cmp.to_markdown(times=short))
    graded = [p for p in cmp.of("exact") if p.graded]
    feasible = [p for p in cmp.of("exact") if p.feasible]
    windows = [("requested", feasible)]
    if len(graded) > len(feasible):
        windows.append(("graded", graded))
    for last, pts in windows:
        if len(pts) < 2:
            continue
        sfx = "" if last == "requested" else "_to_last_graded"
        for v in DEFAULT_VARIANTS:
            if v == "exact_form":
                continue
            td = term_decomposition(cmp, v, last=last)
            atomic_write_text(out / f"decomposition_{v}{sfx}.csv", td.to_csv())
            atomic_write_text(out / f"decomposition_{v}{sfx}.md", td.to_markdown())
        at = trend_attribution(cmp, last=last)
        atomic_write_text(out / f"attribution_exact{sfx}.csv", at.to_csv())
        atomic_write_text(out / f"attribution_exact{sfx}.md", at.to_markdown())
    atomic_write_text(out / "nominal_modes.md",
                      nominal_modes(build_model("citation2", icing="nominal")).to_markdown())
    save_figure(fig_methods_vs_ice(cmp, model.describe()), out / "methods_vs_ice.png")
    last = feasible[-1].t_ice_min if feasible else None
    print("**Relative change" + cmp.to_markdown().split("**Relative change", 1)[-1])
    print(f"{len(times)} ice times: {len(feasible)} with the requested trim (last {last} min), "
          f"{len(graded) - len(feasible)} on the fallback trim "
          f"({cmp.condition.get('fallback')}); files in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
