"""Trim-envelope study at the thesis condition (Table 3 / Figure 60 analogues).

Usage: python studies/trim_envelope.py [--out DIR] [--quick] [--aircraft NAME] [--icing PRESET]
"""

from __future__ import annotations

import argparse
import time

import casice
from casice.analysis.trim_study import run_trim_study


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="studies-out/trim")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--aircraft", default="citation2")
    ap.add_argument("--icing", default="all")
    a = ap.parse_args()
    t0 = time.perf_counter()
    model = casice.build_model(a.aircraft, icing=a.icing)
    s = run_trim_study(model, a.out, quick=a.quick)
    print(s["message"])
    print(f"clean throttle {s['throttle_clean']:.3f}; wrote {', '.join(s['files'].values())} "
          f"to {a.out} in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
