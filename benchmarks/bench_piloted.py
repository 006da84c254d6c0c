"""Generated-C closed-loop step speed with the disturbances and failures off and on.

Level flight at 4450 m, 125 m/s with the altitude, speed and roll holds, in the C loop
``casice_closed_loop_run`` (no Python per step) and through ``ctypes`` one frame at a time as
the real-time loop calls ``casice_piloted_step``. CPU time (``time.process_time``) beside the
wall clock: the machine may be shared.

    python benchmarks/bench_piloted.py [--steps N] [--repeat R]
"""

from __future__ import annotations

import argparse
import ctypes
import statistics
import tempfile
import time

import numpy as np

from casice import codegen as cg
from casice.simulation.scenarios import parse_scenario
from casice.simulation.simulate import build_closed_loop, model_for_scenario

BASE = {"title": "bench", "duration_s": 60.0, "linearize_every_s": 0.0,
        "initial": {"altitude_m": 4450.0, "speed_m_s": 125.0, "t_ice_min": 2.0},
        "autopilot": {"altitude_hold": True, "speed_hold": True, "roll_hold": True}}
CASES = {
    "plain (no extension tables)": {},
    "engine lag": {"engines": {"lag": True}},
    "turbulence + engine lag": {"engines": {"lag": True},
                                "turbulence": {"intensity": "moderate", "seed": 1}},
    "turbulence + wind + lag + failures + ice mass + detector": {
        "engines": {"lag": True}, "turbulence": {"intensity": "moderate", "seed": 1},
        "wind": {"speed_m_s": 15.0, "from_deg": 300.0, "shear_m_s_per_m": 0.002},
        "ice_mass": {}, "ice_detector": {},
        "failures": [{"kind": "sensor", "sensor": "alpha", "bias_deg": 0.5, "start_s": 5.0},
                     {"kind": "surface_jam", "surface": "de_L", "start_s": 10.0},
                     {"kind": "engine_out", "engine": "left", "trigger": "external"}]},
}


def _rates(fn, n: int, repeat: int) -> tuple[float, float]:
    wall, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return n / statistics.median(wall), n / statistics.median(cpu)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=50_000, help="C-loop steps per repeat")
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    print(f"{'case':58s} {'C loop wall':>14s} {'C loop CPU':>14s} {'us/step CPU':>12s} "
          f"{'ctypes frame':>13s}")
    with tempfile.TemporaryDirectory() as d:
        for name, tables in CASES.items():
            sc = parse_scenario({**BASE, **tables})
            model = model_for_scenario(sc)
            cl = build_closed_loop(model, sc, piloted=True)
            res = cg.build_cached(model, extra=[cl.step, cl.piloted, cl.outputs], dt=cl.dt,
                                  cache_dir=d)
            cm = cg.CompiledModel(res)
            n = a.steps
            w, c = _rates(lambda cm=cm, z0=cl.z0, n=n: cm.closed_loop_run(z0, n), n, a.repeat)
            # one frame at a time through ctypes, as casice realtime --controls
            dp = ctypes.POINTER(ctypes.c_double)
            fn = ctypes.CDLL(str(res.library)).casice_piloted_step_eval
            fn.argtypes, fn.restype = [dp] * 5, ctypes.c_int
            nc = len(cl.extension.control_names)
            z, zn, u, cc = np.array(cl.z0), np.zeros(cl.z0.size), np.zeros(7), np.zeros(nc)
            kk = ctypes.c_double(0.0)
            pk = ctypes.cast(ctypes.pointer(kk), dp)
            pz, pzn, pu, pc = (v.ctypes.data_as(dp) for v in (z, zn, u, cc))
            m = min(n, 5000)

            def frames(m=m, fn=fn, pz=pz, pzn=pzn, pu=pu, pc=pc, kk=kk, pk=pk):
                for k in range(m):
                    kk.value = float(k)
                    fn(pz, pk, pc, pzn, pu)

            _, cf = _rates(frames, m, a.repeat)
            print(f"{name:58s} {w:12,.0f}/s {c:12,.0f}/s {1e6 / c:12.1f} {1e6 / cf:10.1f} us")


if __name__ == "__main__":
    main()
