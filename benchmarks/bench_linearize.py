"""Benchmark: exact A, B (CasADi AD, Function built once) vs python-control's FD linearize.

Prints medians and ratios, and the accuracy of each method against the exact matrices at the
thesis trim point (Citation II, 4450 m, 125 m/s, t_ice = 2 min):

  * casice ``Linearizer.jacobians`` (buffered call) and the named ``casice_linearization``
    Function called the ordinary way;
  * python-control ``control.linearize`` of ``model.f`` wrapped as a ``control.nlsys``
    (finite differences, its default step);
  * Richardson-extrapolated central differences (an accurate FD baseline);
  * if the optional jsbsim package is installed: JSBSim's FGLinearization of its global5000
    (a different aircraft: for scale only).

No assertions. Run: ``python benchmarks/bench_linearize.py [--repeat N]``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import control
import numpy as np
from _common import _quiet_c_stdout as _quiet  # noqa: E402
from _common import jsbsim_global5000  # noqa: E402
from _common import median_time as _median_time  # noqa: E402

import casice
from casice.linear.linearize import Linearizer
from casice.trimming.api import trim


def _rel_err(J: np.ndarray, J_ref: np.ndarray) -> float:
    """Largest error relative to the row scale of the exact matrix."""
    scale = np.maximum(np.abs(J_ref).max(axis=1, keepdims=True), 1e-300)
    return float(np.max(np.abs(J - J_ref) / scale))


def _richardson(fun: Callable[[np.ndarray], np.ndarray], z0: np.ndarray,
                steps: np.ndarray) -> np.ndarray:
    def central(j: int, h: float) -> np.ndarray:
        e = np.zeros_like(z0)
        e[j] = h
        return (fun(z0 + e) - fun(z0 - e)) / (2 * h)

    return np.column_stack([(4 * central(j, h / 2) - central(j, h)) / 3
                            for j, h in enumerate(steps)])


def _jsbsim_linearize(repeat: int) -> float | None:
    fdm = jsbsim_global5000(trim=True)
    if fdm is None:
        return None
    import jsbsim

    try:
        with _quiet():
            return _median_time(lambda: jsbsim.FGLinearization(fdm), repeat)
    except Exception as exc:  # an optional baseline must not stop the benchmark
        print(f"  (JSBSim FGLinearization failed: {exc})")
        return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=50)
    a = ap.parse_args()
    model = casice.build_model("citation2")
    r = trim(model, 4450.0, 125.0, 2.0)
    x0, u0, p0 = r.x, r.u, r.p

    t0 = time.perf_counter()
    lin = Linearizer(model)
    t_build = time.perf_counter() - t0
    A, B = lin.jacobians(x0, u0, p0)

    t_fast = _median_time(lambda: lin.jacobians(x0, u0, p0), a.repeat, inner=200)

    def named() -> tuple[np.ndarray, np.ndarray]:
        Ad, Bd = lin.function(x0, u0, p0)
        return Ad.full(), Bd.full()

    t_named = _median_time(named, a.repeat, inner=200)

    f = model.f

    def upd(t: float, x: np.ndarray, u: np.ndarray, params: dict) -> np.ndarray:
        return np.asarray(f(x, u, p0)).ravel()

    sys = control.nlsys(upd, None, states=list(model.state_names),
                        inputs=list(model.input_names), outputs=list(model.state_names),
                        name="casice_nl")
    lin_pc = control.linearize(sys, x0, u0)
    t_pc = _median_time(lambda: control.linearize(sys, x0, u0), max(5, a.repeat // 5))

    def fx(z: np.ndarray) -> np.ndarray:
        return np.asarray(f(z, u0, p0)).ravel()

    def fu(z: np.ndarray) -> np.ndarray:
        return np.asarray(f(x0, z, p0)).ravel()

    sx, su = 1e-3 * np.maximum(np.abs(x0), 0.1), np.full(7, 1e-3)
    A_r, B_r = _richardson(fx, x0, sx), _richardson(fu, u0, su)
    t_rich = _median_time(lambda: (_richardson(fx, x0, sx), _richardson(fu, u0, su)),
                          max(5, a.repeat // 5))
    t_js = _jsbsim_linearize(max(3, a.repeat // 10))

    print(f"casice linearization benchmark ({model.aircraft.title}, 4450 m, 125 m/s, "
          f"t_ice = 2 min; 12 states, 7 inputs)")
    print(f"  build casice_linearization (once)             {t_build * 1e3:9.1f} ms")
    print(f"  exact A, B  (Linearizer.jacobians)            {t_fast * 1e6:9.1f} us   1.0x")
    print(f"  exact A, B  (named Function, ordinary call)   {t_named * 1e6:9.1f} us  "
          f"{t_named / t_fast:5.1f}x")
    print(f"  python-control linearize (FD, nlsys)          {t_pc * 1e6:9.1f} us  "
          f"{t_pc / t_fast:5.0f}x")
    print(f"  Richardson central differences                {t_rich * 1e6:9.1f} us  "
          f"{t_rich / t_fast:5.0f}x")
    if t_js is None:
        print("  JSBSim FGLinearization, global5000            (jsbsim not installed or "
              "failed: skipped)")
    else:
        print(f"  JSBSim FGLinearization, global5000 (scale)    {t_js * 1e6:9.1f} us  "
              f"{t_js / t_fast:5.0f}x")
    print("accuracy against the exact A, B (max |error| / row scale):")
    print(f"  python-control linearize   A {_rel_err(lin_pc.A, A):.2e}   "
          f"B {_rel_err(lin_pc.B, B):.2e}")
    print(f"  Richardson central diff.   A {_rel_err(A_r, A):.2e}   B {_rel_err(B_r, B):.2e}")
    print(f"  named Function vs fast     A {_rel_err(named()[0], A):.2e}")


if __name__ == "__main__":
    main()
