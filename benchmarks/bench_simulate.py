"""Simulated seconds per wall second: the 8-minute level-flight scenario (closed loop, icing on).

Compares, in one run, the same ``casice_closed_loop_step`` Function advanced by

- ``mapaccum`` in 10 s chunks, CasADi virtual machine (the default of
``casice.simulation.simulate``);
- ``mapaccum`` in 10 s chunks, JIT-compiled (``simulate(..., jit=True)``; needs a C compiler);
- a per-step Python loop calling the step Function (the baseline).

The safety stop is disabled here so all 24,000 steps run. Prints medians and ratios.
Run: ``python benchmarks/bench_simulate.py [--repeat 5]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import casadi as ca
import numpy as np

from casice.simulation.scenarios import load_scenario
from casice.simulation.simulate import build_closed_loop, model_for_scenario, simulate


def _chunked(run, cl, n_chunk: int) -> None:
    z = cl.z0
    for k0 in range(0, cl.n_steps, n_chunk):
        Z, _ = run(z, np.arange(k0, k0 + n_chunk, dtype=float)[None, :])
        z = np.asarray(Z)[:, -1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--python-steps", type=int, default=3000,
                    help="steps timed for the Python-loop baseline (scaled to the full run)")
    args = ap.parse_args()
    sc = load_scenario("level_flight_icing")
    model = model_for_scenario(sc)
    cl = build_closed_loop(model, sc)
    T = cl.n_steps * cl.dt
    n_chunk = int(round(10.0 / cl.dt))
    vm = cl.step.mapaccum("run", n_chunk)
    z_mx, k_mx = ca.MX.sym("z", cl.z0.size), ca.MX.sym("k", 1, n_chunk)
    t0 = time.perf_counter()
    jit = ca.Function("run", [z_mx, k_mx], vm(z_mx, k_mx), {
        "jit": True, "compiler": "shell", "jit_options": {"flags": ["-O2"]}})
    t_compile = time.perf_counter() - t0

    def timed(fn) -> float:
        ts = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t)
        return statistics.median(ts)

    def python_loop() -> None:
        z = cl.z0
        for k in range(args.python_steps):
            z = cl.step(z, float(k))[0]

    t_vm = timed(lambda: _chunked(vm, cl, n_chunk))
    t_jit = timed(lambda: _chunked(jit, cl, n_chunk))
    t_py = timed(python_loop) * cl.n_steps / args.python_steps
    sc_nostop = type(sc)(**{**sc.__dict__, "safety": type(sc.safety)(stall_margin_deg=90.0,
                                                                       max_pitch_deg=90.0)})
    t_full = timed(lambda: simulate(model, sc_nostop, closed_loop=cl, linearize_every_s=0))
    T_full = simulate(model, sc_nostop, closed_loop=cl, linearize_every_s=0).t[-1]
    print(f"scenario {sc.name}: {cl.n_steps} steps of {cl.dt} s = {T:.0f} s simulated, "
          f"closed-loop state {cl.z0.size}, median of {args.repeat}")
    print(f"{'method':44s} {'wall [s]':>9s} {'sim s/wall s':>13s} {'vs Python':>10s}")
    for name, t, Ts in (("Python loop over the step Function (baseline)", t_py, T),
                        ("mapaccum, CasADi VM", t_vm, T),
                        (f"simulate() (VM + outputs + checks, {T_full:.0f} s)", t_full, T_full),
                        ("mapaccum, JIT-compiled", t_jit, T)):
        print(f"{name:44s} {t:9.3f} {Ts / t:13.0f} {t_py * Ts / T / t:9.1f}x")
    print(f"JIT compile time (once per scenario): {t_compile:.2f} s")


if __name__ == "__main__":
    main()
