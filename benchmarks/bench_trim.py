"""Trim benchmark: single trims (Newton fast path vs IPOPT only), sweeps, trim maps, JSBSim.

Prints medians over repeated runs and ratios against baselines measured in the same process
(the machine may be shared: compare the ratios, not the absolute times):
  * one level trim warm-started from the previous ice time's (fast path and IPOPT only),
  * one cold level trim (from the built-in guess),
  * the 61-point ice sweep 0-6 min (warm-started; the points past the loss of trim diagnosed),
  * ``trim_grid`` on 1,000 points (ice x speed x altitude), against the same points trimmed one
    by one, and on 100,000 points (altitude x speed x ice x mass; one run, with progress),
  * scipy.optimize.least_squares with finite-difference Jacobians on the same model (three
    unknowns), for scale,
  * if the optional jsbsim package is installed: JSBSim's full trim of its global5000
    business jet (a different aircraft and trim algorithm: context, not a contest).

Usage: python benchmarks/bench_trim.py [--repeat N] [--big-points N] [--skip-big]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable

import numpy as np
from _common import _quiet_c_stdout as _quiet  # noqa: E402
from _common import jsbsim_global5000, jsbsim_trim, median_time, set_condition  # noqa: E402
from scipy.optimize import least_squares

import casice
from casice.trimming.api import TrimError, Trimmer, TrimSettings, trim_sweep
from casice.trimming.grid import trim_grid

H, V = 4450.0, 125.0


def _scipy_trim(model, t_ice: float, z0: np.ndarray) -> np.ndarray:
    p = model.p(t_ice_min=t_ice)

    def resid(z: np.ndarray) -> np.ndarray:
        a, de, thr = z
        x = model.x(V=V, alpha=a, theta=a, h=H)
        u = model.u(de=de, thr=thr)
        xd = np.asarray(model.f(x, u, p)).ravel()
        return xd[[0, 1, 4]]

    sol = least_squares(resid, z0, method="trf", x_scale=[0.05, 0.01, 0.5], xtol=1e-14,
                        ftol=1e-14, gtol=1e-14, diff_step=1e-7)
    return sol.x


def _jsbsim_trim(repeat: int) -> tuple[float, float] | None:
    fdm = jsbsim_global5000()
    if fdm is None:
        return None

    def one() -> None:
        set_condition(fdm, H, V)
        jsbsim_trim(fdm)

    with _quiet():
        return _timed(one, repeat)


def _timed(fn: Callable[[], object], repeat: int) -> tuple[float, float]:
    """Median wall and CPU (process) time of ``fn`` [s]. On a shared machine a call longer
    than a scheduler time slice is often preempted: its wall time then includes other
    processes' turns, its CPU time does not."""
    wall, cpu = [], []
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return statistics.median(wall), statistics.median(cpu)


def _warm_trims(tr: Trimmer, times: np.ndarray, passes: int) -> tuple[float, float]:
    """Median wall and CPU time of one warm-started trim, each trim timed on its own."""
    wall, cpu = [], []
    for _ in range(passes):
        r = tr.solve(H, V, 0.0)
        for t in times:
            w0, c0 = time.perf_counter(), time.process_time()
            r = tr.solve(H, V, float(t), warm_start=r)
            cpu.append(time.process_time() - c0)
            wall.append(time.perf_counter() - w0)
    return statistics.median(wall), statistics.median(cpu)


def _singles(tr: Trimmer, grid: dict[str, np.ndarray]) -> None:
    for t in grid["t_ice_min"]:
        for v in grid["speed_m_s"]:
            for h in grid["altitude_m"]:
                try:
                    tr.solve(float(h), float(v), float(t))
                except TrimError:
                    pass  # infeasible points are part of the map: timed like the others


def _progress(done: int, total: int) -> None:
    sys.stdout.write(f"\r    100k map: block {done}/{total}")
    sys.stdout.flush()
    if done == total:
        sys.stdout.write("\r" + " " * 40 + "\r")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--big-points", type=int, default=100_000,
                    help="size of the big map (altitude x speed x ice x mass)")
    ap.add_argument("--skip-big", action="store_true", help="skip the big map")
    a = ap.parse_args()
    rep = a.repeat
    model = casice.build_model("citation2")
    t0 = time.perf_counter()
    fast = Trimmer(model)
    t_build = time.perf_counter() - t0
    slow = Trimmer(model, TrimSettings(newton=False))  # the same IPOPT solver, no fast path

    times = np.linspace(0.0, 3.0, 13)
    warm = {k: _warm_trims(tr, times, max(3, rep // 3)) for k, tr in (("fast", fast),
                                                                      ("ipopt", slow))}
    cold = {k: _timed(lambda tr=tr: tr.solve(H, V, 1.0), rep)
            for k, tr in (("fast", fast), ("ipopt", slow))}
    sweep_t = np.linspace(0.0, 6.0, 61)
    sweep = {k: _timed(lambda tr=tr: trim_sweep(tr, "t_ice_min", sweep_t), max(3, rep // 5))
             for k, tr in (("fast", fast), ("ipopt", slow))}
    n_inf = sum(isinstance(r, TrimError) for r in trim_sweep(fast, "t_ice_min", sweep_t))

    g1k = {"t_ice_min": np.linspace(0.0, 6.0, 10), "speed_m_s": np.linspace(100.0, 200.0, 10),
           "altitude_m": np.linspace(0.0, 8000.0, 10)}
    trim_grid(fast, g1k)  # builds the mapped functions once
    t_g1k = _timed(lambda: trim_grid(fast, g1k), max(3, rep // 5))
    t_s1k = _timed(lambda: _singles(fast, g1k), 3)
    t_s1k_ip = _timed(lambda: _singles(slow, g1k), 1)
    g = trim_grid(fast, g1k)
    feas1k = int(g["feasible"].sum())

    z0 = np.array([0.05, 0.0, 0.5])

    def scipy_pass() -> None:
        z = z0
        for t in times:
            z = _scipy_trim(model, float(t), z)

    t_scipy = median_time(scipy_pass, max(3, rep // 3)) / len(times)
    t_js = _jsbsim_trim(max(3, rep // 3))

    big = None
    if not a.skip_big:
        m0 = model.aircraft.mass_kg
        n_m = 4
        n_rest = max(1, a.big_points // n_m)
        n_h, n_v = 25, 40
        n_t = max(1, n_rest // (n_h * n_v))
        gbig = {"altitude_m": np.linspace(0.0, 9000.0, n_h),
                "speed_m_s": np.linspace(100.0, 250.0, n_v),
                "t_ice_min": np.linspace(0.0, 10.0, n_t),
                "mass_kg": np.linspace(0.85, 1.05, n_m) * m0}
        w0, c0 = time.perf_counter(), time.process_time()
        gb = trim_grid(fast, gbig, block_size=5000, progress=_progress)
        big = (gb.size, time.perf_counter() - w0, time.process_time() - c0,
               int(gb["feasible"].sum()),
               {s: int(np.sum(gb.data["_requested_solver"] == s))
                for s in ("newton", "ipopt", "single")})

    ms = 1e3
    print(f"casice trim benchmark (Citation II, {H:g} m, {V:g} m/s), medians of {rep} runs, "
          f"wall [CPU] time; baseline: the same IPOPT NLP without the Newton fast path")
    print(f"  solver build (once per model)        {t_build * ms:9.1f} ms")
    print(f"  {'':34s} {'casice':>18s} {'IPOPT only':>20s} {'ratio':>12s}")

    def row(name: str, k: dict[str, tuple[float, float]], unit: float = ms) -> None:
        f, i = k["fast"], k["ipopt"]
        print(f"  {name:34s} {f[0] * unit:7.3f} [{f[1] * unit:7.3f}] ms "
              f"{i[0] * unit:8.3f} [{i[1] * unit:8.3f}] ms "
              f"{i[0] / f[0]:5.1f}x [{i[1] / max(f[1], 1e-12):5.1f}x]")

    row("single trim, warm-started", warm)
    row("single trim, cold", cold)
    row(f"61-point ice sweep ({n_inf} infeasible)", sweep)
    print(f"  trim_grid, 1,000 points ({feas1k} trimmed): {t_g1k[0] * ms:7.1f} "
          f"[{t_g1k[1] * ms:7.1f}] ms, {t_g1k[0]:.4f} [{t_g1k[1]:.4f}] ms per point "
          f"(target <= 0.2)")
    print(f"    the same points one by one: fast path {t_s1k[0]:.4f} [{t_s1k[1]:.4f}] ms/point "
          f"({t_s1k[1] / t_g1k[1]:.1f}x the grid, CPU), IPOPT only {t_s1k_ip[0]:.3f} "
          f"[{t_s1k_ip[1]:.3f}] ms/point ({t_s1k_ip[1] / t_g1k[1]:.0f}x)")
    if big is not None:
        n, tw, tc, fe, solv = big
        print(f"  trim_grid, {n:,} points ({fe:,} trimmed): {tw:6.2f} [{tc:6.2f}] s, "
              f"{tw / n * ms:.4f} [{tc / n * ms:.4f}] ms per point (target <= 30 s); points "
              "by solver: " + ", ".join(f"{k} {v:,}" for k, v in solv.items()))
    print(f"  scipy least_squares + FD Jacobian (3 unknowns) {t_scipy * ms:8.3f} ms per trim "
          f"({t_scipy / warm['fast'][0]:.1f}x the warm fast trim)")
    if t_js is None:
        print("  JSBSim global5000 full trim          (jsbsim not installed: skipped)")
    else:
        print(f"  JSBSim global5000 full trim (scale)  {t_js[0] * ms:7.3f} "
              f"[{t_js[1] * ms:7.3f}] ms; JSBSim / casice: warm {t_js[0] / warm['fast'][0]:.1f}x "
              f"[{t_js[1] / warm['fast'][1]:.1f}x], cold {t_js[0] / cold['fast'][0]:.1f}x "
              f"[{t_js[1] / cold['fast'][1]:.1f}x] (target >= 5x); JSBSim / IPOPT only: warm "
              f"{t_js[0] / warm['ipopt'][0]:.1f}x [{t_js[1] / warm['ipopt'][1]:.1f}x]")

if __name__ == "__main__":
    main()
