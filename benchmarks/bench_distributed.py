"""Strong scaling of a casice sweep on Dask: the same N-point Monte Carlo sweep on 1, 2, ...
worker processes of a LocalCluster (pre-warmed: each worker has built its model), and serially.

    python benchmarks/bench_distributed.py --points 20000 --workers 1,2

Prints a Markdown table (wall time, points per second, speed-up, efficiency, median task time)
and the cluster start-up cost. Needs the dist extra (pip install 'casice[dist]').
"""

from __future__ import annotations

import argparse
import logging
import time

import numpy as np


def _items(n: int, seed: int = 0) -> list[tuple[float, ...]]:
    from casice.analysis.uq import load_uq_config

    cfg = load_uq_config()
    U = np.random.default_rng(seed).random((n, len(cfg.parameters)))
    X = np.column_stack([p.ppf(U[:, j]) for j, p in enumerate(cfg.parameters)])
    return [tuple(r) for r in X]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=20000)
    ap.add_argument("--workers", default="1,2",
                    help="comma-separated worker counts, run in this order (e.g. 2,1,2,1 "
                         "alternates, against drifting load on a shared machine)")
    ap.add_argument("--serial-points", type=int, default=500,
                    help="points of the serial per-point cost measurement")
    ap.add_argument("--chunk-size", type=int, default=None)
    args = ap.parse_args()

    import dask.distributed as dd

    from casice.analysis.distributed import ModelSpec, run_sweep
    from casice.analysis.uq import UQKernel, load_uq_config

    cfg = load_uq_config()
    kernel = UQKernel(ModelSpec(), cfg.names, cfg.ice_times_min, cfg.sobol_times_min,
                      full=False)
    items = _items(args.points)
    run_sweep(kernel, items[:4], workers=0, progress=False)  # build in this process
    t0 = time.perf_counter()
    ser = run_sweep(kernel, items[: args.serial_points], workers=0, progress=False,
                    chunk_size=args.chunk_size)
    per_point = (time.perf_counter() - t0) / args.serial_points
    print(f"serial: {per_point * 1e3:.2f} ms per point ({args.serial_points} points); "
          f"{ser.summary()}")
    rows = []
    for n in (int(w) for w in args.workers.split(",")):
        t0 = time.perf_counter()
        cluster = dd.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                  dashboard_address=":0", silence_logs=logging.ERROR)
        client = dd.Client(cluster)
        run_sweep(kernel, items[: 2 * n], scheduler=client, chunk_size=1, progress=False)
        startup = time.perf_counter() - t0
        r = run_sweep(kernel, items, scheduler=client, progress=False,
                      chunk_size=args.chunk_size)
        client.close()
        cluster.close()
        med = float(np.median(r.task_s[np.isfinite(r.task_s)]))
        share = float(np.nansum(r.task_cpu_s) / np.nansum(r.task_s))
        cpu = float(np.nansum(r.task_cpu_s))
        rows.append((n, r.wall_s, args.points / r.wall_s, startup, med, r.n_chunks, share, cpu))
        print(f"{n} worker(s): {r.summary()}; start-up and warm-up {startup:.1f} s; tasks got "
              f"{share:.0%} of a core", flush=True)
    ones = [r for r in rows if r[0] == 1] or rows[:1]
    base = min(r[1] * r[0] for r in ones)  # the best single-worker wall, per worker
    print("\n| workers | wall [s] | points/s | speed-up | efficiency | median task [s] | "
          "CPU share of a task | task CPU total [s] | chunks | start-up [s] |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n, wall, rate, startup, med, nch, share, cpu in rows:
        sp = base / wall
        print(f"| {n} | {wall:.1f} | {rate:.0f} | {sp:.2f} | {sp / n:.0%} | {med:.2f} | "
              f"{share:.0%} | {cpu:.1f} | {nch} | {startup:.1f} |")
    cpu1 = min(r[7] for r in ones)
    for n, *_, cpu in (r for r in rows if r[0] > 1):
        print(f"{n} workers on {n} dedicated cores (projected from the CPU totals): "
              f"{n * cpu1 / cpu:.2f}x")


if __name__ == "__main__":
    main()
