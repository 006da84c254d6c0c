"""Run casice sweeps as Dask tasks: one machine, a multi-machine cluster or a batch queue.

A *sweep* is a kernel (a small frozen dataclass: what to compute, with a picklable
:class:`ModelSpec` naming the model instead of CasADi objects) and a list of items (points,
samples, scenario names). :func:`run_sweep` cuts the items into chunks of at least
``min_task_s`` seconds each, evaluates each chunk with the kernel - in this process
(``workers=0``), on a :class:`~dask.distributed.LocalCluster` (default), on an existing
scheduler (``scheduler="tcp://host:8786"`` or ``DASK_SCHEDULER_ADDRESS``), or on a cluster
object such as a ``dask_jobqueue.SLURMCluster`` - and writes each finished chunk to its own file
as it completes (atomically: temporary file, then ``os.replace``). A run interrupted for any
reason resumes from its finished chunks (``resume=True``); a worker that dies has its chunks
rescheduled by Dask; a chunk is a pure function of its items, so the serial and the
distributed runs give the same numbers.

Each worker process builds the model and its compiled functions once (:func:`worker_cached`),
whatever the number of chunks it runs. Dask is imported only when a distributed run is asked
for: without ``pip install 'casice[dist]'`` the rest of casice works and such a run says so in
one line.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import math
import os
import pickle
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ..io.fileio import atomic_write_bytes, atomic_write_text

__all__ = [
    "DIST_HINT",
    "MIN_TASK_S",
    "MODES_GRID_COLUMNS",
    "SCENARIO_COLUMNS",
    "CHUNK_FORMAT",
    "ChunkMismatch",
    "DistributedError",
    "Kernel",
    "ModelSpec",
    "ModesGridKernel",
    "ScenarioKernel",
    "SweepResult",
    "chunk_size_for",
    "dask_client",
    "modes_grid_items",
    "probe_scheduler",
    "require_dask",
    "run_sweep",
    "seed_cache",
    "verify_chunk",
    "worker_cached",
]

#: The install line named by every "Dask is missing" message.
DIST_HINT = "pip install 'casice[dist]'"
#: Shortest wanted run time of one task [s]: below it the scheduling overhead (a few ms per
#: task, more across machines) starts to count.
MIN_TASK_S = 0.5


class DistributedError(RuntimeError):
    """A distributed run cannot start or cannot finish: one line saying why (and what was
    kept)."""


def require_dask() -> Any:
    """Import :mod:`dask.distributed`, or raise :class:`DistributedError` naming the extra."""
    try:
        import dask.distributed as dd
    except ImportError:
        raise DistributedError(f"distributed runs need Dask: {DIST_HINT}") from None
    return dd


# --------------------------------------------------------------------------- model spec
@dataclass(frozen=True)
class ModelSpec:
    """A picklable description of a casice model: what workers build, once each.

    Attributes
    ----------
    aircraft : str
        Shipped aircraft name or the path of an aircraft file (reachable from every worker).
    icing : str
        Channel preset (``casice.model.icing.PRESETS``).
    control_icing : bool
        Ice the control derivatives too.
    icing_model : str
        Icing parameter set name or file path.
    beyond_severe : str or None
        "hold", "extrapolate", or None (the icing file's choice).
    k_set : str or None
        k' set of an eta-k icing model.
    """

    aircraft: str = "citation2"
    icing: str = "all"
    control_icing: bool = True
    icing_model: str = "cunningham2012"
    beyond_severe: str | None = None
    k_set: str | None = None

    def build(self) -> Any:
        """Build the :class:`~casice.model.symbolic_model.Model` (a few tenths of a second)."""
        from ..model.symbolic_model import build_model

        return build_model(self.aircraft, icing=self.icing, control_icing=self.control_icing,
                           icing_model=self.icing_model, k_set=self.k_set,
                           beyond_severe=self.beyond_severe)

    def model(self) -> Any:
        """This process's copy of the model, built on first use (:func:`worker_cached`)."""
        return worker_cached(("model", self), self.build)

    @classmethod
    def from_model(cls, model: Any) -> ModelSpec:
        """The spec of an existing model (aircraft and icing files by name, or by path when
        they are not the shipped ones)."""
        from ..model.aircraft import available_aircraft
        from ..model.icing import available_icing_models

        ac = model.aircraft
        acn = ac.name if ac.name in available_aircraft() else ac.source_file
        ip = model.icing.params
        imn = ip.name if ip.name in available_icing_models() else ip.source_file
        spec = cls(aircraft=acn, icing=model.icing_preset,
                   control_icing=bool(model.control_icing or model.icing_preset == "nominal"),
                   icing_model=imn, beyond_severe=model.icing.beyond_severe,
                   k_set=model.icing.k_set if ip.model == "eta_k" else None)
        seed_cache(("model", spec), model)
        return spec

    @classmethod
    def from_args(cls, args: Any) -> ModelSpec:
        """The spec of the CLI's model options (``casice.commands.common.add_model_options``)."""
        return cls(aircraft=args.aircraft, icing=args.icing,
                   control_icing=not args.no_control_icing, icing_model=args.icing_model,
                   beyond_severe=getattr(args, "beyond_severe", None))


_CACHE: dict[Any, Any] = {}


def worker_cached(key: Any, factory: Callable[[], Any]) -> Any:
    """The object cached under ``key`` in this process, built by ``factory()`` on first use.

    On a Dask worker every task of a run (and of later runs with the same key) reuses it: the
    model, its compiled CasADi functions, a trimmer. Keys must be hashable (a frozen kernel or
    :class:`ModelSpec` and a name).
    """
    try:
        return _CACHE[key]
    except KeyError:
        obj = _CACHE[key] = factory()
        return obj


def seed_cache(key: Any, obj: Any) -> None:
    """Put an existing object under ``key`` (a serial run reuses the caller's model)."""
    _CACHE.setdefault(key, obj)


# --------------------------------------------------------------------------- kernels
class Kernel(Protocol):
    """What :func:`run_sweep` evaluates: picklable, hashable, and a pure function of a chunk.

    ``kernel(items)`` returns a dict of arrays whose first axis has ``len(items)`` entries.
    ``cost_s`` is the expected time of one item [s] (sets the chunk size). A kernel may also
    define ``check_chunk(items, arrays) -> str | None``: why stored arrays cannot be the result
    of ``items`` (None when they can), run on every chunk read on resume.
    """

    cost_s: float

    def __call__(self, items: Sequence[Any]) -> dict[str, np.ndarray]: ...


#: Quantities of :class:`ModesGridKernel`, one column each.
MODES_GRID_COLUMNS: tuple[str, ...] = (
    "t_ice_min", "speed_m_s", "altitude_m", "kind", "gamma_deg", "alpha_deg", "elevator_deg",
    "throttle", "sp_wn_rad_s", "sp_zeta", "ph_wn_rad_s", "ph_zeta", "dr_wn_rad_s", "dr_zeta",
    "roll_tau_s", "spiral_real_1_s", "level_short_period", "level_phugoid", "level_dutch_roll",
    "level_roll", "level_spiral",
)  # fmt: skip
_MODE_LEVELS = ("short_period", "phugoid", "dutch_roll", "roll", "spiral")


@dataclass(frozen=True)
class ModesGridKernel:
    """Trim (IPOPT, :class:`casice.trimming.api.Trimmer`), linearize and grade at grid points.

    Items are ``(t_ice_min, speed_m_s, altitude_m)``; each is trimmed wings level (or on the
    full-throttle descent past the loss of level trim, as the modal study does), warm-started
    from the previous item of the chunk. ``kind``: 0 level, 1 fallback descent, -1 no trim.
    """

    spec: ModelSpec = field(default_factory=ModelSpec)
    aircraft_class: str = "II-L"
    category: str = "B"
    fallback: str = "full-throttle-descent"
    cost_s: float = 0.03

    def _tools(self) -> tuple[Any, Any, Any]:
        def make() -> tuple[Any, Any, Any]:
            from ..linear.linearize import Linearizer
            from ..trimming.api import Trimmer

            model = self.spec.model()
            return model, Trimmer(model), Linearizer(model)

        return worker_cached(("modes-grid", self.spec), make)

    def __call__(self, items: Sequence[Any]) -> dict[str, np.ndarray]:
        from ..linear.modal import modal_point
        from ..trimming.api import TrimError, TrimResult

        model, tr, lin = self._tools()
        out = np.full((len(items), len(MODES_GRID_COLUMNS)), np.nan)
        prev: Any = None
        for i, (t, V, h) in enumerate(items):
            row = dict.fromkeys(MODES_GRID_COLUMNS, math.nan)
            row.update(t_ice_min=t, speed_m_s=V, altitude_m=h, kind=-1.0)
            try:
                r = tr.solve_or_fallback(float(h), float(V), float(t), "level",
                                         fallback=self.fallback,
                                         warm_start=prev if isinstance(prev, TrimResult)
                                         else None)
            except TrimError:
                r = None
            if r is not None:
                prev = r
                pt = modal_point(model, r, self.aircraft_class, self.category, lin)
                row.update(kind=0.0 if r.fallback is None else 1.0, gamma_deg=r.gamma_deg,
                           alpha_deg=r.alpha_deg, elevator_deg=r.elevator_deg,
                           throttle=r.throttle[0])
                for key, mode, attr in (("sp_wn_rad_s", "short_period", "wn_rad_s"),
                                        ("sp_zeta", "short_period", "zeta"),
                                        ("ph_wn_rad_s", "phugoid", "wn_rad_s"),
                                        ("ph_zeta", "phugoid", "zeta"),
                                        ("dr_wn_rad_s", "dutch_roll", "wn_rad_s"),
                                        ("dr_zeta", "dutch_roll", "zeta"),
                                        ("roll_tau_s", "roll", "tau_s")):
                    m = pt.modes.get(mode)
                    v = getattr(m, attr) if m is not None else None
                    row[key] = math.nan if v is None else float(v)
                sp = pt.modes.get("spiral")
                if sp is not None:
                    row["spiral_real_1_s"] = float(sp.eigenvalues[0].real)
                for mode in _MODE_LEVELS:
                    row[f"level_{mode}"] = float(pt.levels.get(mode, 0))
            out[i] = [row[c] for c in MODES_GRID_COLUMNS]
        return {"grid": out}

    def check_chunk(self, items: Sequence[Any], arrays: dict[str, np.ndarray]) -> str | None:
        """Why a stored chunk is not the result of ``items`` (None: it can be): the grid must
        have one row per item, its columns, and each row's ice time, speed and altitude must
        be its item's (the labels a table is written under)."""
        g = arrays.get("grid")
        if g is None or g.ndim != 2 or g.shape != (len(items), len(MODES_GRID_COLUMNS)):
            return (f"holds a grid of shape {None if g is None else g.shape}, expected "
                    f"{(len(items), len(MODES_GRID_COLUMNS))}")
        if not np.array_equal(g[:, :3], np.asarray(items, float).reshape(-1, 3)):
            return "holds rows whose ice time, speed or altitude are not its items'"
        return None


def modes_grid_items(ice_times_min: Sequence[float], speeds_m_s: Sequence[float],
                     altitudes_m: Sequence[float]) -> list[tuple[float, float, float]]:
    """Grid points ``(t_ice_min, speed_m_s, altitude_m)``: ice time fastest, so that a chunk
    warm-starts along the ice time."""
    return [(float(t), float(V), float(h)) for h in altitudes_m for V in speeds_m_s
            for t in ice_times_min]


#: Scalars of :class:`ScenarioKernel` (``casice.simulation.simulate.summarize``), one column each.
SCENARIO_COLUMNS: tuple[str, ...] = (
    "completed", "duration_s", "throttle_saturated_t_s", "V_min_m_s", "altitude_lost_m",
    "alpha_max_deg", "stall_margin_min_deg", "t_ice_max_min",
)  # fmt: skip


@dataclass(frozen=True)
class ScenarioKernel:
    """Simulate scenarios (:func:`casice.simulation.simulate.simulate`); items are scenario names or
    files. Each scenario builds the model it names (cached per worker)."""

    cost_s: float = 3.0

    def __call__(self, items: Sequence[Any]) -> dict[str, np.ndarray]:
        from ..simulation.scenarios import load_scenario
        from ..simulation.simulate import model_for_scenario, simulate

        out = np.full((len(items), len(SCENARIO_COLUMNS)), np.nan)
        for i, name in enumerate(items):
            sc = load_scenario(name)
            key = ("scenario-model", tuple(sorted((k, repr(v)) for k, v in sc.model.items())))
            model = worker_cached(key, lambda sc=sc: model_for_scenario(sc))
            s = simulate(model, sc, linearize_every_s=0).summary
            row = {k: s.get(k) for k in SCENARIO_COLUMNS}
            row["completed"] = float(s["stop_reason"] == "completed")
            out[i] = [math.nan if row[c] is None else float(row[c]) for c in SCENARIO_COLUMNS]
        return {"summary": out}


# --------------------------------------------------------------------------- the runner
@dataclass(frozen=True)
class SweepResult:
    """Result of :func:`run_sweep`.

    Attributes
    ----------
    data : dict of str to ndarray
        The kernel's arrays, chunks concatenated in item order.
    n_items, n_chunks, chunk_size : int
        Items, chunks and items per chunk (the last chunk may be shorter).
    resumed_chunks : int
        Chunks read (and verified) from an earlier, interrupted run instead of computed.
    wall_s : float
        Wall time of this call [s].
    task_s : ndarray
        Run time of each chunk computed in this call [s] (NaN for resumed chunks).
    workers : int
        Worker processes used (0: serial in this process).
    out_dir : Path or None
        Where the chunks are.
    task_cpu_s : ndarray
        CPU time of each chunk computed in this call [s]; ``task_cpu_s / task_s`` is the share
        of a core the worker got (below 1 on a shared machine).
    recomputed_chunks : int
        Chunk files found on resume that failed verification and were computed again.
    notes : tuple of str
        The one-line notices of this call (which file was recomputed and why).
    """

    data: dict[str, np.ndarray]
    n_items: int
    n_chunks: int
    chunk_size: int
    resumed_chunks: int
    wall_s: float
    task_s: np.ndarray
    workers: int
    out_dir: Path | None
    task_cpu_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    recomputed_chunks: int = 0
    notes: tuple[str, ...] = ()

    @property
    def computed_chunks(self) -> int:
        """Chunks computed in this call (recomputed ones included)."""
        return self.n_chunks - self.resumed_chunks

    def summary(self) -> str:
        """One line: items, chunks (verified, recomputed, computed), workers, wall time and
        the median task time."""
        done = self.task_s[np.isfinite(self.task_s)]
        med = f", median task {np.median(done):.2f} s" if done.size else ""
        res = ""
        if self.resumed_chunks or self.recomputed_chunks:
            res = (f"; {self.resumed_chunks} verified, {self.recomputed_chunks} recomputed, "
                   f"{self.computed_chunks - self.recomputed_chunks} computed")
        where = "serial" if self.workers == 0 else f"{self.workers} workers"
        return (f"{self.n_items} items in {self.n_chunks} chunks of {self.chunk_size} "
                f"({where}{res}): {self.wall_s:.1f} s wall{med}")


def chunk_size_for(cost_s: float, n_items: int, min_task_s: float = MIN_TASK_S) -> int:
    """Items per chunk so that a task runs at least ``min_task_s`` [s] at ``cost_s`` per item.

    Parameters
    ----------
    cost_s
        Expected time of one item [s].
    n_items
        Items in the sweep (a chunk never holds more).
    min_task_s
        Shortest wanted task run time [s].
    """
    if not (cost_s > 0 and math.isfinite(cost_s)):
        raise ValueError(f"cost_s must be a positive number of seconds, got {cost_s!r}")
    return max(1, min(n_items, math.ceil(min_task_s / cost_s)))


def _fingerprint(kernel: Any, items: Sequence[Any], chunk: int) -> str:
    """The sweep's fingerprint (the manifest's): the kernel (with its model spec), the item
    list and the chunk size. Its meaning is stable across versions: a run started by an older
    casice is still recognised (its chunks, which carry no fingerprint of their own, are
    recomputed)."""
    h = hashlib.sha256()
    h.update(repr(kernel).encode())
    h.update(pickle.dumps(list(items), protocol=4))
    h.update(str(chunk).encode())
    return h.hexdigest()


#: Format tag of a chunk file's metadata entry (``__casice_chunk__`` in the ``.npz``).
CHUNK_FORMAT = "casice-chunk/1"
_META = "__casice_chunk__"
#: Largest chunk file read on resume [bytes]: a chunk holds a few thousand rows of a few dozen
#: floats (a 2000-aircraft uq chunk of 21 ice times x 20 columns is 7 MB); anything far larger
#: is not one of ours and is not decompressed into memory.
MAX_CHUNK_BYTES = 1 << 30


def _items_digest(items: Sequence[Any]) -> str:
    return hashlib.sha256(pickle.dumps(list(items), protocol=4)).hexdigest()


def _arrays_checksum(arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 of the arrays: each name, dtype, shape and bytes (C order), names sorted."""
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(k.encode())
        h.update(a.dtype.str.encode())
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _chunk_meta(fp: str, j: int, a: int, b: int, items: Sequence[Any],
                arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    return {"format": CHUNK_FORMAT, "sweep": fp, "chunk": j, "start": a, "stop": b,
            "rows": b - a, "items_sha256": _items_digest(items),
            "arrays_sha256": _arrays_checksum(arrays)}


def _chunk_path(d: Path, i: int) -> Path:
    return d / f"chunk-{i:06d}.npz"


def _save_chunk(path: Path, arrays: dict[str, np.ndarray],
                meta: dict[str, Any] | None = None) -> None:
    """One chunk's arrays (and its metadata) as ``.npz``, atomically (temporary file, then
    ``os.replace``)."""
    buf = io.BytesIO()
    extra = {} if meta is None else {_META: np.array(json.dumps(meta, sort_keys=True))}
    np.savez(buf, **arrays, **extra)
    atomic_write_bytes(path, buf.getvalue())


def _load_chunk(path: Path) -> dict[str, np.ndarray]:
    """A chunk's arrays, metadata entry included (raises on an unreadable file)."""
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


class ChunkMismatch(Exception):
    """A chunk file that cannot be used: its message says why, without the file name."""


def verify_chunk(path: Path, kernel: Any, fp: str, j: int, a: int, b: int,
                 items: Sequence[Any]) -> dict[str, np.ndarray]:
    """The arrays of chunk ``j`` (items ``a:b``) read from ``path``, checked against this run.

    Checks, in order: the file is a readable ``.npz`` of sane size; it carries casice chunk
    metadata of the known format; the metadata's sweep fingerprint, chunk index, index range,
    row count and item digest are this run's; every array has ``b - a`` rows and the arrays'
    checksum is the one written with them; the kernel's own check (``check_chunk``, when it
    has one) passes.

    Raises
    ------
    ChunkMismatch
        The first check that fails, in words (one line, without the file name).
    """
    import zipfile
    import zlib

    try:
        size = path.stat().st_size
    except OSError as exc:
        raise ChunkMismatch(f"cannot be read ({exc.strerror or type(exc).__name__})") from None
    if size == 0:
        raise ChunkMismatch("is empty")
    if size > MAX_CHUNK_BYTES:
        raise ChunkMismatch(f"is {size} bytes, more than any chunk ({MAX_CHUNK_BYTES})")
    try:
        z = np.load(path, allow_pickle=False)
        if not isinstance(z, np.lib.npyio.NpzFile):
            raise ChunkMismatch("is not a chunk file (a bare .npy array, not an .npz archive)")
        with z:
            total = sum(i.file_size for i in z.zip.infolist())
            if total > MAX_CHUNK_BYTES:
                raise ChunkMismatch(f"would unpack to {total} bytes, more than any chunk")
            raw = {k: z[k] for k in z.files}
    except ChunkMismatch:
        raise
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error,
            NotImplementedError, RuntimeError) as exc:
        why = str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__
        raise ChunkMismatch(f"is not a readable .npz archive ({type(exc).__name__}: "
                            f"{why})") from None
    if _META not in raw:
        raise ChunkMismatch("carries no chunk fingerprint (written by an older casice or "
                            "another program)")
    try:
        meta = json.loads(str(raw.pop(_META)[()]))
        if not isinstance(meta, dict):
            raise ValueError
    except (ValueError, TypeError, IndexError):
        raise ChunkMismatch("has an unreadable chunk fingerprint") from None
    if meta.get("format") != CHUNK_FORMAT:
        raise ChunkMismatch(f"has chunk format {meta.get('format')!r}, expected "
                            f"{CHUNK_FORMAT!r}")
    if meta.get("sweep") != fp:
        raise ChunkMismatch("belongs to another sweep (its kernel, model, grid or chunk size "
                            "differ from this run's)")
    if (meta.get("chunk"), meta.get("start"), meta.get("stop")) != (j, a, b):
        raise ChunkMismatch(f"holds chunk {meta.get('chunk')!r} (items {meta.get('start')!r}"
                            f" to {meta.get('stop')!r}), not chunk {j} (items {a} to {b})")
    if meta.get("rows") != b - a:
        raise ChunkMismatch(f"says {meta.get('rows')!r} rows, chunk {j} has {b - a}")
    if meta.get("items_sha256") != _items_digest(items):
        raise ChunkMismatch("was computed on other items than this run's")
    if not raw:
        raise ChunkMismatch("holds no arrays")
    for k, v in raw.items():
        if v.ndim == 0 or v.shape[0] != b - a:
            raise ChunkMismatch(f"array {k!r} has {v.shape[0] if v.ndim else 0} rows, "
                                f"expected {b - a}")
    if meta.get("arrays_sha256") != _arrays_checksum(raw):
        raise ChunkMismatch("is damaged (its arrays' checksum does not match the one written "
                            "with them)")
    check = getattr(kernel, "check_chunk", None)
    if check is not None:
        why = check(items, raw)
        if why:
            raise ChunkMismatch(why)
    return raw


def _run_chunk(kernel: Any, items: Sequence[Any]
               ) -> tuple[dict[str, np.ndarray], float, str, float]:
    """One task: evaluate a chunk; returns its arrays, its run time [s], the host name and
    its CPU time [s] (below the run time when the worker shares its core)."""
    t0, c0 = time.perf_counter(), time.process_time()
    arrays = kernel(items)
    n = len(items)
    for k, v in arrays.items():
        if np.shape(v)[:1] != (n,):
            raise ValueError(f"kernel output {k!r} has first axis {np.shape(v)[:1]}, "
                             f"expected ({n},)")
    import socket

    return (arrays, time.perf_counter() - t0, f"{socket.gethostname()}:{os.getpid()}",
            time.process_time() - c0)


class _Progress:
    """A one-line progress bar on stderr (redrawn in place on a terminal)."""

    def __init__(self, total: int, done: int, label: str, enabled: bool):
        self.total, self.done, self.label = total, done, label
        self.enabled = enabled and total > 0
        self.t0 = time.perf_counter()
        self.start_done = done
        self.tty = sys.stderr.isatty()
        self.last = -1.0
        self.draw(force=True)

    def step(self, n: int = 1) -> None:
        self.done += n
        self.draw()

    def draw(self, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if not force and not self.tty and self.done < self.total and now - self.last < 10.0:
            return  # a log file: one line every 10 s
        self.last = now
        frac = self.done / self.total
        bar = "#" * int(round(30 * frac)) + "-" * (30 - int(round(30 * frac)))
        el = now - self.t0
        new = self.done - self.start_done
        eta = el / new * (self.total - self.done) if new else math.nan
        eta_s = f", eta {eta:.0f} s" if math.isfinite(eta) and self.done < self.total else ""
        line = (f"{self.label} [{bar}] {self.done}/{self.total} chunks {100 * frac:3.0f} % "
                f"{el:.0f} s{eta_s}")
        end = "" if self.tty and self.done < self.total else "\n"
        sys.stderr.write(("\r" if self.tty else "") + line + end)
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self.tty and self.done < self.total:
            sys.stderr.write("\n")


#: Largest Dask handshake accepted from a peer [bytes]. A scheduler's handshake is one small
#: msgpack map (58 bytes from Dask 2026.11: compression, Python version, pickle protocol); the
#: cap keeps a peer that is not Dask from making this process allocate what its first eight
#: bytes say (garbage read as a length asked for 3 EiB).
MAX_HANDSHAKE_BYTES = 64 * 1024


def _split_address(address: str) -> tuple[str, str, int] | None:
    """``(scheme, host, port)`` of a Dask address, or None when it has no host:port."""
    scheme, _, rest = address.rpartition("://")
    scheme = scheme or "tcp"
    host, sep, port = rest.rpartition(":")
    if not sep or not port.isdigit():
        return None
    return scheme, host.strip("[]") or "127.0.0.1", int(port)


def probe_scheduler(address: str, timeout_s: float) -> None:
    """Check that ``address`` answers like a Dask scheduler, within ``timeout_s`` in all.

    Connects with a plain socket and reads the handshake a Dask server sends first (an
    8-byte length, the frame prelude, msgpack frames), reading at most
    :data:`MAX_HANDSHAKE_BYTES` whatever the peer claims. Only ``tcp://`` addresses are
    probed (TLS and other transports are left to Dask).

    Raises
    ------
    DistributedError
        One line naming the address and what was wrong: refused or unreachable, silent (an
        HTTP server or another service waits for a request), closed, or bytes that are not
        a Dask handshake.
    """
    import select
    import socket
    import struct

    parts = _split_address(address)
    if parts is None:
        raise DistributedError(f"--scheduler {address!r} is not an address like "
                               "tcp://host:8786")
    scheme, host, port = parts
    if scheme != "tcp":
        return
    deadline = time.monotonic() + timeout_s
    hint = ("is `dask scheduler` running there, and the address (--scheduler / "
            "DASK_SCHEDULER_ADDRESS) right?")

    def left() -> float:
        return max(0.0, deadline - time.monotonic())

    try:
        sock = socket.create_connection((host, port), timeout=max(left(), 1e-3))
    except (OSError, TimeoutError) as exc:
        raise DistributedError(
            f"cannot reach the Dask scheduler at {address} within {timeout_s:g} s "
            f"({type(exc).__name__}); {hint}") from None

    def read(n: int) -> bytes:
        buf = b""
        while len(buf) < n:
            t = left()
            if t <= 0 or not select.select([sock], [], [], t)[0]:
                got = (f"sent {len(buf)} bytes of its handshake" if buf else
                       "sent nothing")
                raise DistributedError(
                    f"{address} accepted the connection but {got} within {timeout_s:g} s: "
                    f"not a Dask scheduler (an HTTP server or another service?); {hint}")
            try:
                more = sock.recv(min(n - len(buf), 65536))
            except OSError as exc:
                raise DistributedError(f"{address} dropped the connection during the Dask "
                                       f"handshake ({type(exc).__name__}); {hint}") from None
            if not more:
                raise DistributedError(f"{address} closed the connection after {len(buf)} "
                                       f"bytes: not a Dask scheduler; {hint}")
            buf += more
        return buf

    def bad(what: str) -> DistributedError:
        return DistributedError(f"{address} answered with bytes that are not a Dask handshake "
                                f"({what}); {hint}")

    try:
        head = read(8)
        if head[:4] in (b"HTTP", b"SSH-", b"220 ", b"<htm", b"<!DO"):
            raise bad(f"it starts {head[:8]!r}")
        (size,) = struct.unpack("<Q", head)
        if not 16 <= size <= MAX_HANDSHAKE_BYTES:
            raise bad(f"a first message of {size} bytes; a handshake is under "
                      f"{MAX_HANDSHAKE_BYTES} bytes")
        body = read(size)
    finally:
        sock.close()
    (n_frames,) = struct.unpack_from("<Q", body)
    if not 1 <= n_frames <= (size - 8) // 8:
        raise bad(f"{n_frames} frames in {size} bytes")
    lengths = struct.unpack_from(f"<{n_frames}Q", body, 8)
    off = 8 * (1 + n_frames)
    if sum(lengths) != size - off:
        raise bad("frame lengths that do not add up")
    import msgpack

    for n in lengths:
        try:
            msg = msgpack.loads(body[off:off + n], raw=False)
        except Exception:  # noqa: BLE001 - any decoding failure means "not Dask"
            msg = None
        if isinstance(msg, dict):
            return
        off += n
    raise bad("no msgpack map in its frames")


def _connect(scheduler: Any, workers: int | None, connect_timeout_s: float
             ) -> tuple[Any, Any, bool]:
    """A Dask client: given, on a cluster object, at an address, or on a new LocalCluster.

    Returns ``(client, cluster_or_None, owned)``; ``owned`` means this call made the client
    (and the cluster) and closes them.
    """
    if isinstance(scheduler, _LazyClient):
        return scheduler.get(), None, False
    dd = require_dask()
    if scheduler is None:
        scheduler = os.environ.get("DASK_SCHEDULER_ADDRESS") or None
    if isinstance(scheduler, dd.Client):
        return scheduler, None, False
    if scheduler is None:
        import logging

        n = workers if workers is not None else (os.cpu_count() or 1)
        cluster = dd.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                  dashboard_address=":0", silence_logs=logging.ERROR)
        return dd.Client(cluster), cluster, True
    if isinstance(scheduler, str):
        import dask

        t0 = time.monotonic()
        probe_scheduler(scheduler, connect_timeout_s)
        rest = max(connect_timeout_s - (time.monotonic() - t0), 0.5)
        try:
            with dask.config.set({"distributed.comm.timeouts.connect": f"{rest}s"}):
                client = dd.Client(scheduler, timeout=f"{rest}s")
        except (OSError, TimeoutError) as exc:
            raise DistributedError(
                f"cannot reach the Dask scheduler at {scheduler} within "
                f"{connect_timeout_s:g} s ({type(exc).__name__}); is `dask scheduler` running "
                "there, and the address (--scheduler / DASK_SCHEDULER_ADDRESS) right?"
            ) from None
        return client, None, True
    return dd.Client(scheduler), None, True  # a cluster object (LocalCluster, SLURMCluster..)


class _LazyClient:
    """A Dask client made on first use (a fully resumed run starts no cluster)."""

    def __init__(self, workers: int | None, scheduler: Any, connect_timeout_s: float):
        self._args = (scheduler, workers, connect_timeout_s)
        self._made: tuple[Any, Any, bool] | None = None

    def get(self) -> Any:
        if self._made is None:
            self._made = _connect(*self._args)
        return self._made[0]

    def close(self) -> None:
        if self._made is not None:
            client, cluster, owned = self._made
            self._made = None
            if owned:
                client.close()
                if cluster is not None:
                    cluster.close()


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: Any = None,
                connect_timeout_s: float = 10.0) -> Iterator[Any]:
    """One Dask client for several sweeps (a LocalCluster starts once, not per sweep, and only
    when a sweep has chunks left to compute).

    Yields None for a serial run (``workers=0`` and no scheduler), else a handle to pass as
    ``scheduler`` to :func:`run_sweep`; the client (and a LocalCluster it started) is closed on
    exit.
    """
    if workers == 0 and scheduler is None:
        yield None
        return
    lazy = _LazyClient(workers, scheduler, connect_timeout_s)
    try:
        yield lazy
    finally:
        lazy.close()


def _n_workers(client: Any) -> int:
    try:
        return len(client.scheduler_info().get("workers", {}))
    except Exception:  # noqa: BLE001 - informational only
        return 0


def run_sweep(kernel: Kernel, items: Sequence[Any], *, workers: int | None = None,
              scheduler: Any = None, out_dir: str | Path | None = None, resume: bool = False,
              chunk_size: int | None = None, min_task_s: float = MIN_TASK_S,
              progress: bool = True, label: str = "casice",
              on_chunk: Callable[[int, int], None] | None = None,
              connect_timeout_s: float = 10.0,
              on_notice: Callable[[str], None] | None = None) -> SweepResult:
    """Evaluate ``kernel`` on ``items`` in chunks, serially or on Dask, streaming to disk.

    Parameters
    ----------
    kernel
        A :class:`Kernel` (picklable: it travels to the workers; its model is a
        :class:`ModelSpec`).
    items
        Picklable items; the result keeps their order.
    workers
        0: run every chunk in this process, in order (no Dask needed). Otherwise the number of
        worker processes of a new LocalCluster (default: one per core); ignored when
        ``scheduler`` is given.
    scheduler
        An address ``"tcp://host:8786"``, a ``dask.distributed.Client``, or a cluster object
        (``LocalCluster``, ``dask_jobqueue.SLURMCluster``, ...). Default: the environment's
        ``DASK_SCHEDULER_ADDRESS``, else a LocalCluster.
    out_dir
        Folder of the run: ``manifest.json`` and one ``chunk-NNNNNN.npz`` per finished chunk,
        each written atomically as it completes. None keeps the results in memory only.
    resume
        Continue the run in ``out_dir`` (same kernel, items and chunk size): finished chunks are
        verified (:func:`verify_chunk`: the sweep's fingerprint, the chunk's index range, its
        row count and its arrays' checksum) and read, not recomputed; a chunk that fails a
        check is recomputed, with one line naming the file. Without it a folder that already
        holds a run is refused.
    chunk_size
        Items per task; default :func:`chunk_size_for` the kernel's ``cost_s`` and
        ``min_task_s``.
    min_task_s
        Shortest wanted task run time [s].
    progress
        Draw a progress bar on stderr.
    label
        Text before the bar.
    on_chunk
        Called as ``on_chunk(done, total)`` after each chunk is stored (tests use it to
        interrupt a run or kill a worker).
    connect_timeout_s
        How long to try an address before giving up [s].
    on_notice
        Called with each one-line notice (a chunk recomputed on resume); default: printed on
        stderr.

    Returns
    -------
    SweepResult

    Raises
    ------
    DistributedError
        Dask is missing, the scheduler is unreachable or was lost, a chunk killed its workers
        more often than Dask retries it, or ``out_dir`` holds another run. The message is one
        line and says how many chunks are kept; ``resume=True`` continues from them.
    """
    items = list(items)
    n = len(items)
    chunk = int(chunk_size) if chunk_size else chunk_size_for(kernel.cost_s, max(n, 1),
                                                              min_task_s)
    if chunk < 1:
        raise ValueError(f"chunk_size must be at least 1, got {chunk_size!r}")
    bounds = [(i, min(i + chunk, n)) for i in range(0, n, chunk)]
    n_chunks = len(bounds)
    results: list[dict[str, np.ndarray] | None] = [None] * n_chunks
    task_s = np.full(n_chunks, np.nan)
    task_cpu_s = np.full(n_chunks, np.nan)
    d = Path(out_dir) if out_dir is not None else None
    notes: list[str] = []
    recomputed = 0
    fp = _fingerprint(kernel, items, chunk) if d is not None else ""
    if d is not None:
        man = d / "manifest.json"
        if man.exists() or man.is_symlink():
            old = _read_manifest(man)
            if not resume:
                raise DistributedError(f"{d} already holds a run ({old.get('n_chunks')} chunks); "
                                       "resume it with --resume or choose another output folder")
            if old.get("fingerprint") != fp:
                raise DistributedError(f"{d} holds a different run (another kernel, item list "
                                       "or chunk size); cannot resume it with these settings")
            for j in range(n_chunks):
                p = _chunk_path(d, j)
                if not (p.exists() or p.is_symlink()):
                    continue
                a, b = bounds[j]
                try:
                    results[j] = verify_chunk(p, kernel, fp, j, a, b, items[a:b])
                except ChunkMismatch as exc:
                    recomputed += 1
                    msg = f"{label}: {p} {exc}; recomputing it"
                    notes.append(msg)
                    (on_notice or _print_notice)(msg)
        else:
            d.mkdir(parents=True, exist_ok=True)
            text = json.dumps({"fingerprint": fp, "kernel": repr(kernel), "n_items": n,
                               "chunk_size": chunk, "n_chunks": n_chunks,
                               "chunk_format": CHUNK_FORMAT,
                               "created": time.strftime("%Y-%m-%dT%H:%M:%S")}, indent=2)
            atomic_write_text(man, text + "\n")
    resumed = sum(r is not None for r in results)
    todo = [j for j in range(n_chunks) if results[j] is None]
    t0 = time.perf_counter()
    bar = _Progress(n_chunks, n_chunks - len(todo), label, progress)

    def store(j: int, arrays: dict[str, np.ndarray], dt: float, cpu: float) -> None:
        if d is not None:
            a, b = bounds[j]
            _save_chunk(_chunk_path(d, j), arrays, _chunk_meta(fp, j, a, b, items[a:b], arrays))
        results[j] = arrays
        task_s[j], task_cpu_s[j] = dt, cpu
        bar.step()
        if on_chunk:
            on_chunk(n_chunks - sum(r is None for r in results), n_chunks)

    used = 0
    try:
        if workers == 0 and scheduler is None:
            for j in todo:
                a, b = bounds[j]
                arrays, dt, _, cpu = _run_chunk(kernel, items[a:b])
                store(j, arrays, dt, cpu)
        elif todo:
            used = _distributed(kernel, items, bounds, todo, store, workers, scheduler,
                                connect_timeout_s, d)
    finally:
        bar.close()
    missing = [j for j in range(n_chunks) if results[j] is None]
    if missing:  # never a result with holes (a kernel or scheduler that dropped a chunk)
        raise DistributedError(f"chunk {missing[0]} of {n_chunks} was never computed; "
                               f"{_kept(d, n_chunks - len(missing), n_chunks)}")
    data = _concat(results) if n else {}  # type: ignore[arg-type]
    rows = {k: v.shape[0] for k, v in data.items()}
    if any(r != n for r in rows.values()):
        raise DistributedError(f"the chunks hold {rows} rows, expected {n}; "
                               f"{_kept(d, n_chunks, n_chunks)}")
    return SweepResult(data, n, n_chunks, chunk, resumed, time.perf_counter() - t0, task_s,
                       used, d, task_cpu_s, recomputed, tuple(notes))


def _print_notice(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _read_manifest(man: Path) -> dict[str, Any]:
    """The run's manifest, or a one-line :class:`DistributedError` naming the file."""
    hint = "delete the folder or choose another output folder"
    try:
        if man.stat().st_size > 1 << 20:
            raise DistributedError(f"{man}: not a casice manifest (over 1 MB); {hint}")
        text = man.read_text(encoding="utf-8")
    except DistributedError:
        raise
    except UnicodeDecodeError:
        raise DistributedError(f"{man}: damaged manifest (not UTF-8 text); {hint}") from None
    except OSError as exc:
        raise DistributedError(f"{man}: cannot read the manifest "
                               f"({exc.strerror or type(exc).__name__}); {hint}") from None
    try:
        old = json.loads(text)
    except ValueError as exc:
        raise DistributedError(f"{man}: damaged manifest (not JSON: {exc}); {hint}") from None
    if not isinstance(old, dict) or not isinstance(old.get("fingerprint"), str):
        raise DistributedError(f"{man}: damaged manifest (no 'fingerprint' string); {hint}")
    return old


def _kept(d: Path | None, done: int, total: int) -> str:
    if d is None:
        return f"{done}/{total} chunks had finished (no output folder: not kept)"
    return f"{done}/{total} finished chunks are kept in {d}; rerun with --resume to continue"


def _distributed(kernel: Any, items: list[Any], bounds: list[tuple[int, int]], todo: list[int],
                 store: Callable[[int, dict[str, np.ndarray], float], None],
                 workers: int | None, scheduler: Any, connect_timeout_s: float,
                 d: Path | None) -> int:
    dd = require_dask()
    client, cluster, owned = _connect(scheduler, workers, connect_timeout_s)
    n_done = len(bounds) - len(todo)
    try:
        n_workers = _n_workers(client)
        futs = {}
        for j in todo:
            a, b = bounds[j]
            fut = client.submit(_run_chunk, kernel, items[a:b], pure=False,
                                key=f"casice-chunk-{j:06d}-{os.urandom(4).hex()}")
            futs[fut] = j
        try:
            for fut in dd.as_completed(list(futs)):
                j = futs[fut]
                try:
                    arrays, dt, _host, cpu = fut.result()
                except dd.KilledWorker:
                    raise DistributedError(
                        f"chunk {j} killed every worker that ran it (Dask gave up after its "
                        f"retries); {_kept(d, n_done, len(bounds))}") from None
                except (OSError, TimeoutError) as exc:
                    raise DistributedError(
                        f"lost the Dask scheduler ({type(exc).__name__}: {exc}); "
                        f"{_kept(d, n_done, len(bounds))}") from None
                store(j, arrays, dt, cpu)
                n_done += 1
                del futs[fut]
        finally:
            for fut in list(futs):
                fut.cancel()
        n_workers = max(n_workers, _n_workers(client))
        return n_workers
    finally:
        if owned:
            client.close()
            if cluster is not None:
                cluster.close()


def _concat(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    if not parts:
        return {}
    return {k: np.concatenate([p[k] for p in parts], axis=0) for k in parts[0]}
