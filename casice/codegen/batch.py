"""Many aircraft at once: Monte Carlo runs and sweeps on the generated batched step."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model.symbolic_model import Model
from .build import CodegenResult, build_cached
from .loader import CompiledModel
from .options import CodegenError

__all__ = ["BatchResult", "simulate_batch"]


@dataclass(frozen=True)
class BatchResult:
    """What :func:`simulate_batch` returns.

    Attributes
    ----------
    xs : numpy.ndarray, shape (N, 13)
        Final simulation states (12 states and the ice counter [min]).
    t_s : numpy.ndarray, shape (K,)
        Times of the recorded states [s] (start, every ``record_every`` steps, end).
    trajectory : numpy.ndarray, shape (K, N, 13)
        States at ``t_s``.
    n_steps : int
        Steps per aircraft.
    dt : float
        Step [s].
    threads : int
        Threads requested.
    wall_s : float
        Wall time in the C batch [s].
    """

    xs: np.ndarray
    t_s: np.ndarray
    trajectory: np.ndarray
    n_steps: int
    dt: float
    threads: int
    wall_s: float

    @property
    def n_aircraft(self) -> int:
        """Number of aircraft N."""
        return int(self.xs.shape[0])

    @property
    def aircraft_steps_per_s(self) -> float:
        """Throughput [aircraft-steps/s] (N * n_steps over the C wall time)."""
        return self.n_aircraft * self.n_steps / self.wall_s if self.wall_s > 0 else float("inf")


def _rows(name: str, v: Any, width: int, n: int | None) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != width:
        raise CodegenError(f"simulate_batch: {name} must have shape ({width},) or (N, {width}), "
                           f"got {np.shape(v)}")
    if n is not None and a.shape[0] not in (1, n):
        raise CodegenError(f"simulate_batch: {name} has {a.shape[0]} rows, expected 1 or {n}")
    if not np.all(np.isfinite(a)):
        raise CodegenError(f"simulate_batch: {name} must be finite")
    return a


def simulate_batch(model: Model | CodegenResult | CompiledModel, xs0: Any, u: Any, p: Any,
                   n_steps: int, *, threads: int = 1, record_every: int = 0,
                   cache_dir: str | None = None) -> BatchResult:
    """Advance N independent aircraft ``n_steps`` RK4 steps in generated C, inputs held.

    Each aircraft gets exactly the arithmetic of ``casice_step`` (the same as
    :meth:`CompiledModel.step_n`), so a batch of one equals a single run bit for bit.

    Parameters
    ----------
    model : Model, CodegenResult or CompiledModel
        The model (compiled with :func:`build_cached` if a :class:`~casice.Model`).
    xs0 : array_like, shape (13,) or (N, 13)
        Start states (12 model states and the ice counter [min]); one row is used for all.
    u : array_like, shape (7,) or (N, 7)
        Inputs, held (rad, throttle fraction).
    p : array_like, shape (5,) or (N, 5)
        Parameters (``t_ice_min`` ignored: the counter state is the ice time; mass [kg], band
        [m], melt rate).
    n_steps : int
        Steps [-] of the library's ``dt``.
    threads : int
        Threads for the chunks (<= 0: all OpenMP offers).
    record_every : int
        Also keep the states every this many steps (0: start and end only).
    cache_dir : str, optional
        Cache folder when ``model`` is a Model.

    Raises
    ------
    CodegenError
        Bad shapes or values, or a failed step.
    """
    if isinstance(model, Model):
        cm = CompiledModel(build_cached(model, cache_dir=cache_dir))
    elif isinstance(model, CodegenResult):
        cm = CompiledModel(model)
    elif isinstance(model, CompiledModel):
        cm = model
    else:
        raise CodegenError("simulate_batch: model must be a Model, CodegenResult or "
                           f"CompiledModel, got {type(model).__name__}")
    if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 0:
        raise CodegenError(f"simulate_batch: n_steps must be an integer >= 0, got {n_steps!r}")
    if isinstance(record_every, bool) or not isinstance(record_every, (int, np.integer)) \
            or record_every < 0:
        raise CodegenError(f"simulate_batch: record_every must be an integer >= 0, got "
                           f"{record_every!r}")
    rows = [_rows(n, v, w, None) for n, v, w in (("xs0", xs0, 13), ("u", u, 7), ("p", p, 5))]
    n = max(r.shape[0] for r in rows)
    rows = [_rows(n_, r, w, n) for n_, r, w in zip(("xs0", "u", "p"), rows, (13, 7, 5),
                                                    strict=True)]
    xs, uu, pp = (np.array(np.broadcast_to(r, (n, r.shape[1])).T, order="C") for r in rows)
    if np.any(xs[0] <= 0):
        raise CodegenError("simulate_batch: the airspeed V must be positive for every aircraft")
    n_steps = int(n_steps)
    chunk = int(record_every) if record_every else max(n_steps, 1)
    done, t_rec, traj, wall = 0, [0.0], [xs.T.copy()], 0.0
    while done < n_steps:
        k = min(chunk, n_steps - done)
        t0 = time.perf_counter()
        cm.step_batch(k, xs, uu, pp, threads=threads)
        wall += time.perf_counter() - t0
        done += k
        t_rec.append(done * cm.result.dt)
        traj.append(xs.T.copy())
    return BatchResult(xs=xs.T.copy(), t_s=np.array(t_rec), trajectory=np.array(traj),
                       n_steps=n_steps, dt=cm.result.dt, threads=int(threads), wall_s=wall)
