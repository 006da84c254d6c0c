"""Steps per second of the casice plant step: Python call, mapaccum, generated C in a C loop
with CasADi's generic bspline code and with the specialised table kernels, JSBSim's
global5000 (if the optional jsbsim package is installed) with ratios, and the batched step
(aircraft-steps/s for N aircraft on 1 and 2 threads).

    python benchmarks/bench_codegen.py [--steps N] [--repeat R] [--opt -O2] [--quick]

Every rate is a median over ``--repeat`` runs; the ratios are against runs in this process.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import jsbsim_global5000  # noqa: E402

from casice import build_model
from casice import codegen as cg
from casice.simulation.simulate import plant_step
from casice.trimming.api import trim


def _median_rate(fn, n: int, repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return n / statistics.median(ts)


def _median_rates(fn, n: int, repeat: int) -> tuple[float, float]:
    """(wall, CPU) rates [1/s]: medians of n over the wall time and over this thread's CPU
    time (the latter leaves out the time the thread waited for a core on a loaded machine)."""
    wall, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.thread_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.thread_time() - c0)
    return n / statistics.median(wall), n / statistics.median(cpu)


def _jsbsim_rates(n: int, repeat: int) -> tuple[float, float] | None:
    fdm = jsbsim_global5000(dt=0.02)
    if fdm is None:
        return None

    def run():
        for _ in range(n):
            fdm.run()

    return _median_rates(run, n, repeat)


def _batch_rates(cm: cg.CompiledModel, model, xs0, u, p, sizes, threads, work: int,
                 repeat: int) -> dict[tuple[int, int], float]:
    """aircraft-steps/s of casice_step_batch; the aircraft differ in ice time and mass."""
    out = {}
    for n in sizes:
        rng = np.random.default_rng(n)
        xs = np.tile(xs0, (n, 1))
        xs[:, 12] = rng.uniform(0.0, 5.0, n)
        pp = np.tile(p, (n, 1))
        pp[:, 1] = rng.uniform(5500.0, 6500.0, n)
        X, U, P = (np.ascontiguousarray(a.T) for a in (xs, np.tile(u, (n, 1)), pp))
        steps = max(1, work // n)
        for t in threads:
            if t > cm.max_threads:
                continue
            Xw = X.copy()
            out[(n, t)] = _median_rate(lambda Xw=Xw, U=U, P=P, t=t, steps=steps:
                                       cm.step_batch(steps, Xw, U, P, threads=t),
                                       n * steps, repeat)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1_000_000, help="C-loop steps per repeat")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--opt", default="-O2")
    ap.add_argument("--quick", action="store_true", help="fewer steps (a smoke run)")
    a = ap.parse_args()
    if a.quick:
        a.steps, a.repeat = 100_000, 3

    model = build_model("citation2", icing="all")
    tr = trim(model, 4450, 125, 2.0)
    xs0, u, p = np.r_[tr.x, 2.0], tr.u, tr.p
    step = plant_step(model)

    with tempfile.TemporaryDirectory() as d:
        res = cg.generate(model, Path(d) / "fast", opt_level=a.opt)
        res_generic = cg.generate(model, Path(d) / "generic", opt_level=a.opt,
                                  fast_bspline=False)
        cm, cm_generic = cg.CompiledModel(res), cg.CompiledModel(res_generic)
        n_py = 2000

        def py():
            x = xs0
            for _ in range(n_py):
                x = step(x, u, p)

        r_py = _median_rate(py, n_py, a.repeat)
        n_ma = 30000
        ma = step.mapaccum("run", n_ma)
        U, P = np.tile(u, (n_ma, 1)).T, np.tile(p, (n_ma, 1)).T  # mapaccum: inputs per step
        r_ma = _median_rate(lambda: ma(xs0, U, P), n_ma, a.repeat)
        # the two C builds alternate, so that load from elsewhere hits both alike
        rates: dict[str, list[tuple[float, float]]] = {"generic": [], "fast": []}
        for _ in range(a.repeat):
            for key, c in (("generic", cm_generic), ("fast", cm)):
                rates[key].append(_median_rates(lambda c=c: c.step_n(a.steps, xs0, u, p),
                                                a.steps, 1))
        r_cg, c_cg = (statistics.median(v) for v in zip(*rates["generic"], strict=True))
        r_c, c_c = (statistics.median(v) for v in zip(*rates["fast"], strict=True))
        js = _jsbsim_rates(20000, a.repeat)
        sizes, threads = (1, 64, 1024), (1, 2)
        batch = _batch_rates(cm, model, xs0, u, p, sizes, threads,
                             work=a.steps // 2, repeat=a.repeat)

    print(f"casice codegen benchmark: {model.describe()}")
    print(f"  C generation {res.generate_s:.2f} s, compile {res.compile_s:.2f} s "
          f"({' '.join(res.flags)}; {res.compiler})")
    print(f"  (a) Python call per step (casice_step)   {r_py:14,.0f} steps/s   1.0x")
    print(f"  (b) mapaccum, 30000 steps in one call    {r_ma:14,.0f} steps/s "
          f"{r_ma / r_py:7.1f}x")
    print(f"  (c) generated C, CasADi's bspline code   {r_cg:14,.0f} steps/s "
          f"{r_cg / r_py:7.1f}x   (CPU time: {c_cg:,.0f} steps/s)")
    print(f"  (d) generated C, specialised tables      {r_c:14,.0f} steps/s "
          f"{r_c / r_py:7.1f}x   (CPU time: {c_c:,.0f} steps/s; target 1,000,000)")
    print(f"      (d)/(c) = {r_c / r_cg:.2f} (CPU time {c_c / c_cg:.2f}); "
          f"{r_c * 0.02:,.0f}x real time at 50 Hz")
    if js is None:
        print("  (e) JSBSim global5000 batch run           (jsbsim not installed: skipped)")
    else:
        r_js, c_js = js
        print(f"  (e) JSBSim global5000 batch, dt 0.02 s   {r_js:14,.0f} steps/s "
              f"{r_js / r_py:7.1f}x   (CPU time: {c_js:,.0f} steps/s)")
        print(f"  generated C / JSBSim = {r_c / r_js:.1f} with the specialised tables "
              f"(CPU time {c_c / c_js:.1f}; target >= 15), {r_cg / r_js:.1f} with CasADi's")
    omp = "OpenMP" if res.openmp else "no OpenMP: one thread"
    print(f"  batched step (casice_step_batch, chunks of {res.options.batch_chunk}, {omp}; "
          "aircraft-steps/s, ratio to (d)):")
    print("      N " + "".join(f"{f'{t} thread' + ('s' if t > 1 else ''):>24}" for t in threads))
    for n in sizes:
        cells = []
        for t in threads:
            r = batch.get((n, t))
            cells.append(f"{r:14,.0f} ({r / r_c:4.2f}x)" if r else f"{'-':>21}")
        print(f"  {n:5d} " + "".join(f"{c:>24}" for c in cells))


if __name__ == "__main__":
    main()
