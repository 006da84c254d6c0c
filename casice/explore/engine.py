"""The computing side of ``casice explore``: models, trajectories over the ice grid, caches.

A configuration change precomputes the whole trajectory over the ice-time grid (warm-started
trims every :data:`ICE_STEP_MIN`, exact linearization, modes and MIL-F-8785C grading at each
point, and the ice time at which the condition stops being trimmable), so a move of the
ice-time slider is a look-up. Everything cached here is a pure function of its key (the
configuration), so the caches are shared by every browser tab and never hold anyone's state.
"""

from __future__ import annotations

import copy
import math
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from .config import ExploreConfig

__all__ = [
    "AERO_ALPHA_DEG",
    "ENVELOPE_STEP_MIN",
    "ICE_STEP_MIN",
    "AeroCurves",
    "AircraftRegistry",
    "Engine",
    "IcePoint",
    "LruCache",
    "ModelEntry",
    "Trajectory",
    "build_channel_model",
    "ice_grid",
]

#: Spacing of the precomputed ice-time grid [min] (the slider's step).
ICE_STEP_MIN: float = 0.1
#: Spacing of the speed-envelope ice times [min] (each point is a speed sweep of trims).
ENVELOPE_STEP_MIN: float = 0.5
#: Angles of attack of the aerodynamic curves [deg].
AERO_ALPHA_DEG: np.ndarray = np.round(np.arange(-4.0, 20.001, 0.25), 6)

T = TypeVar("T")


def ice_grid(t_max_min: float, step_min: float = ICE_STEP_MIN) -> np.ndarray:
    """Ice times 0, step, ..., t_max [min], rounded so that e.g. 2.0 is exactly 2.0."""
    n = int(math.floor(t_max_min / step_min + 1e-9))
    return np.round(np.arange(n + 1) * step_min, 10)


#: The envelope cache shared by gunicorn's workers (files in one temporary folder): at most
#: this many entries (about 3 kB each) and this size of one file [bytes].
MAX_SHARED_FILES = 4096
MAX_SHARED_BYTES = 1 << 20


class LruCache:
    """A bounded, thread-safe cache that computes each key once.

    Concurrent requests for a key that is being computed wait for that computation instead of
    starting their own (the trims of one configuration take about a second).

    Parameters
    ----------
    maxsize : int
        Entries kept; the least recently used is dropped beyond it.
    """

    def __init__(self, maxsize: int):
        self.maxsize = int(maxsize)
        self._data: OrderedDict[Hashable, Any] = OrderedDict()
        self._locks: dict[Hashable, threading.Lock] = {}
        self._lock = threading.Lock()

    def __contains__(self, key: Hashable) -> bool:
        with self._lock:
            return key in self._data

    def __len__(self) -> int:
        with self._lock:
            return len(self._data)

    def get(self, key: Hashable, compute: Callable[[], T]) -> T:
        """The cached value of ``key``, computing it with ``compute()`` on a miss."""
        with self._lock:
            if key in self._data:
                self._data.move_to_end(key)
                return self._data[key]
            lock = self._locks.setdefault(key, threading.Lock())
        with lock:
            with self._lock:
                if key in self._data:
                    self._data.move_to_end(key)
                    return self._data[key]
            try:
                value = compute()  # an exception leaves nothing cached
            except BaseException:
                with self._lock:  # nor a lock: a failing key must not grow the table
                    self._locks.pop(key, None)
                raise
            with self._lock:
                self._data[key] = value
                self._data.move_to_end(key)
                while len(self._data) > self.maxsize:
                    old, _ = self._data.popitem(last=False)
                    self._locks.pop(old, None)
                self._locks.pop(key, None)
            return value


class AircraftRegistry:
    """The aircraft the app offers: the shipped ones and files named on the command line.

    The browser selects by key (``citation2``, ``file:0``); paths never come from it.

    Parameters
    ----------
    files
        Aircraft ``.toml`` files given to ``casice explore --aircraft`` (loaded here, so a bad
        file is reported at start-up).
    """

    def __init__(self, files: Sequence[str | Path] = ()):
        from ..model.aircraft import available_aircraft, load_aircraft

        self._source: dict[str, str] = {}
        self._label: dict[str, str] = {}
        for name in available_aircraft():
            ac = load_aircraft(name)
            self._source[name] = name
            self._label[name] = f"{ac.title} ({name})"
        for i, f in enumerate(files):
            path = str(Path(f).resolve())
            ac = load_aircraft(path)
            key = f"file:{i}"
            self._source[key] = path
            self._label[key] = f"{ac.title} ({Path(path).name})"
        if "citation2" in self._source:  # the thesis's aircraft first
            order = ["citation2"] + [k for k in self._source if k != "citation2"]
            self._source = {k: self._source[k] for k in order}

    @property
    def keys(self) -> list[str]:
        """Aircraft keys, the default first."""
        return list(self._source)

    def source(self, key: str) -> str:
        """Shipped name or absolute file path of an aircraft key."""
        return self._source[key]

    def label(self, key: str) -> str:
        """Title shown in the aircraft drop-down."""
        return self._label[key]

    def options(self) -> list[dict[str, str]]:
        """Drop-down options ``{"label", "value"}``."""
        return [{"label": self._label[k], "value": k} for k in self._source]


def build_channel_model(aircraft: str, channels: frozenset[str], control_icing: bool,
                        icing_model: str) -> Any:
    """The casice model with exactly these icing channels iced.

    A channel set that a preset names is built by :func:`casice.build_model` with that preset,
    so the app's numbers are those of the CLI. Another subset (e.g. lift, moment and lateral:
    "untick drag") copies the icing model of the ``all`` preset, with its stall tables, and
    switches the chosen channels on; a channel that is off sees t = 0 (exactly clean).
    """
    from ..model.symbolic_model import Model, build_model
    from .config import preset_for

    preset = preset_for(frozenset(channels))
    if preset is not None:
        return build_model(aircraft, icing=preset, control_icing=control_icing,
                           icing_model=icing_model)
    base = build_model(aircraft, icing="all", control_icing=control_icing,
                       icing_model=icing_model)
    im = copy.copy(base.icing)
    im.channels = frozenset(channels) | (frozenset({"controls"}) if control_icing else frozenset())
    label = "+".join(c for c in ("lift", "drag", "moment", "lateral") if c in channels)
    return Model(base.aircraft, im, label, control_icing, base.icing_model)


@dataclass
class ModelEntry:
    """A model with its trimmer and linearizer, and the lock that serialises their use.

    CasADi's IPOPT solver and the linearizer's evaluation buffer are not thread-safe, so every
    use goes through ``lock``.
    """

    model: Any
    trimmer: Any
    linearizer: Any
    lock: threading.Lock = field(default_factory=threading.Lock)
    #: A second trimmer for the speed envelope (seconds of trims), so that it never holds up
    #: the trajectory of the same model.
    envelope_trimmer: Any = None
    envelope_lock: threading.Lock = field(default_factory=threading.Lock)


@dataclass(frozen=True)
class IcePoint:
    """Trim, modes and grading at one ice time of a trajectory.

    Attributes
    ----------
    t_ice_min : float
        Ice time [min].
    trim : TrimResult or None
        The requested trim, or the fallback trim where the requested one is lost (then
        ``trim.fallback`` is set), or None.
    error : TrimError or None
        Why the requested trim does not exist (``error.binding`` names the limit).
    modal : ModalPoint or None
        Linearization, modes, grading and CAP at the trim.
    throttle_required : float or None
        Throttle of the requested trim, or what its limit-free problem needs.
    fallback_error : TrimError or None
        Why the fallback trim failed too (when one was asked for).
    """

    t_ice_min: float
    trim: Any = None
    error: Any = None
    modal: Any = None
    throttle_required: float | None = None
    fallback_error: Any = None

    @property
    def feasible(self) -> bool:
        """True when the requested trim exists."""
        return self.error is None and self.trim is not None

    @property
    def is_fallback(self) -> bool:
        """True when the point is graded on a fallback trim."""
        return self.error is not None and self.trim is not None


@dataclass(frozen=True)
class Trajectory:
    """One configuration over the ice grid.

    Attributes
    ----------
    config : ExploreConfig
    t_grid_min : ndarray
        Ice times [min].
    points : tuple of IcePoint
    t_lost_min : float or None
        Longest trimmable ice time [min] (bisection to 0.001 min); None if trimmable up to the
        model's range. 0 if not trimmable even clean.
    binding : str or None
        The limit that ends trim there.
    loss_message : str
        The trim error at the loss (or "trimmable up to ...").
    throttle_max : float
        Upper throttle limit.
    """

    config: ExploreConfig
    t_grid_min: np.ndarray
    points: tuple[IcePoint, ...]
    t_lost_min: float | None
    binding: str | None
    loss_message: str
    throttle_max: float

    def index(self, t_ice_min: float) -> int:
        """Index of the grid point nearest ``t_ice_min``."""
        return int(np.argmin(np.abs(self.t_grid_min - float(t_ice_min))))

    def at(self, t_ice_min: float) -> IcePoint:
        """The grid point nearest ``t_ice_min``."""
        return self.points[self.index(t_ice_min)]


@dataclass(frozen=True)
class AeroCurves:
    """Static aerodynamic curves at one ice time (elevator 0, rates 0, beta 0).

    Attributes
    ----------
    alpha_deg : ndarray
        Angles of attack [deg].
    CL, CD, Cm : ndarray
        Lift, drag and pitching-moment coefficients [-].
    alpha_stall_deg : float or None
        Angle of attack of maximum static lift [deg] (None without stall tables).
    """

    t_ice_min: float
    alpha_deg: np.ndarray
    CL: np.ndarray
    CD: np.ndarray
    Cm: np.ndarray
    alpha_stall_deg: float | None


class Engine:
    """Models, trajectories, curves and envelopes of the configurations the app is asked for.

    Parameters
    ----------
    registry
        The aircraft offered.
    max_models, max_trajectories
        Cache sizes (least recently used entries are dropped).
    """

    def __init__(self, registry: AircraftRegistry, max_models: int = 8,
                 max_trajectories: int = 32, shared_dir: str | Path | None = None):
        self.registry = registry
        self.shared_dir = None if shared_dir is None else Path(shared_dir)
        self._models = LruCache(max_models)
        self._trim_cache = LruCache(max_trajectories)
        self._traj = LruCache(max_trajectories)
        self._aero = LruCache(256)
        self._env = LruCache(max_trajectories)

    # -- models ------------------------------------------------------------------------------
    def model_entry(self, cfg: ExploreConfig) -> ModelEntry:
        """The model of a configuration (built once per aircraft/icing/channel choice)."""

        def build() -> ModelEntry:
            from ..linear.linearize import Linearizer
            from ..trimming.api import Trimmer

            m = build_channel_model(self.registry.source(cfg.aircraft), cfg.channel_set,
                                    cfg.control_icing, cfg.icing_model)
            return ModelEntry(m, Trimmer(m), Linearizer(m), envelope_trimmer=Trimmer(m))

        return self._models.get(cfg.model_key(), build)

    # -- trajectory --------------------------------------------------------------------------
    def _trims(self, cfg: ExploreConfig) -> tuple[np.ndarray, list[Any], list[Any], Any]:
        """Requested trims over the grid, the fallback trims where they are lost (or None),
        and the loss of trim (:func:`casice.trimming.api.max_exposure`)."""

        def compute() -> tuple[np.ndarray, list[Any], list[Any], Any]:
            from ..trimming.api import TrimError, detached, max_exposure, trim_sweep

            e = self.model_entry(cfg)
            grid = ice_grid(e.model.t_model_max_min)
            kw = cfg.trim_kwargs()
            fallbacks: list[Any] = [None] * len(grid)
            with e.lock:
                res = trim_sweep(e.trimmer, "t_ice_min", grid, altitude_m=cfg.altitude_m,
                                 speed_m_s=cfg.speed_m_s, maneuver=cfg.maneuver, **kw)
                exp = max_exposure(e.trimmer, altitude_m=cfg.altitude_m,
                                   speed_m_s=cfg.speed_m_s, maneuver=cfg.maneuver, **kw)
                if cfg.fallback != "none":
                    prev = None
                    for i, (t, r) in enumerate(zip(grid, res, strict=True)):
                        if not isinstance(r, TrimError):
                            prev = r
                            continue
                        try:
                            fb = e.trimmer.solve_fallback(
                                cfg.altitude_m, cfg.speed_m_s, float(t), cfg.maneuver,
                                fallback=cfg.fallback, reason=r, warm_start=prev, **kw)
                        except TrimError as exc:
                            fallbacks[i] = detached(exc)
                        else:
                            fallbacks[i] = prev = fb
            return grid, res, fallbacks, exp

        return self._trim_cache.get(cfg.condition_key(), compute)

    def trajectory(self, cfg: ExploreConfig) -> Trajectory:
        """Trims, modes and grading over the ice grid, and the loss of trim (cached)."""

        def compute() -> Trajectory:
            from ..linear.modal import modal_point
            from ..trimming.api import TrimError

            grid, res, fbs, exp = self._trims(cfg)
            e = self.model_entry(cfg)
            pts = []
            with e.lock:
                for t, r, fb in zip(grid, res, fbs, strict=True):
                    if isinstance(r, TrimError):
                        if fb is not None and not isinstance(fb, TrimError):
                            mp = modal_point(e.model, fb, cfg.aircraft_class, cfg.category,
                                             e.linearizer)
                            pts.append(IcePoint(float(t), fb, r, mp, r.required.get("throttle"),
                                                None))
                        else:
                            pts.append(IcePoint(float(t), None, r, None,
                                                r.required.get("throttle"), fb))
                        continue
                    mp = modal_point(e.model, r, cfg.aircraft_class, cfg.category, e.linearizer)
                    pts.append(IcePoint(float(t), r, None, mp, float(max(r.throttle))))
            tmax = e.model.t_model_max_min
            lost = None if exp.binding is None and exp.t_max_min >= tmax else exp.t_max_min
            thr_max = float(e.model.input_bounds()[1][5])
            return Trajectory(cfg, grid, tuple(pts), lost, exp.binding, exp.message, thr_max)

        return self._traj.get(cfg.key(), compute)

    # -- aerodynamic curves ------------------------------------------------------------------
    def aero_curves(self, cfg: ExploreConfig, t_ice_min: float) -> AeroCurves:
        """CL-alpha, drag polar and Cm-alpha at the trim speed and altitude (cached)."""
        t = round(float(t_ice_min), 6)

        def compute() -> AeroCurves:
            e = self.model_entry(cfg)
            m = e.model
            a = np.radians(AERO_ALPHA_DEG)
            n = a.size
            X = np.zeros((12, n))
            X[0], X[1], X[7], X[11] = cfg.speed_m_s, a, a, cfg.altitude_m
            U = np.zeros((7, n))
            U[5:7] = 0.5
            P = np.tile(m.p(t_ice_min=t)[:, None], (1, n))
            with e.lock:
                CL, CD, _, _, Cm, _ = m.aero.map(n)(X, U, P, np.zeros((1, n)), np.zeros((1, n)))
                st = m.alpha_stall_rad(t)
            return AeroCurves(t, AERO_ALPHA_DEG, np.asarray(CL).ravel(), np.asarray(CD).ravel(),
                              np.asarray(Cm).ravel(), None if st is None else math.degrees(st))

        return self._aero.get(cfg.model_key() + (cfg.altitude_m, cfg.speed_m_s, t), compute)

    # -- speed envelope ----------------------------------------------------------------------
    def envelope(self, cfg: ExploreConfig) -> list[Any]:
        """Level-flight speed range vs ice time at the configuration's altitude (cached).

        Every :data:`ENVELOPE_STEP_MIN` over the model's range, with a 10 m/s speed grid
        (:func:`casice.trimming.envelope.speed_envelope`); a few seconds per configuration.
        """

        key = cfg.model_key() + (cfg.altitude_m,)

        def compute() -> list[Any]:
            from ..trimming.envelope import speed_envelope

            shared = self._shared_envelope(key)
            if shared is not None:
                return shared
            e = self.model_entry(cfg)
            ts = ice_grid(e.model.t_model_max_min, ENVELOPE_STEP_MIN)
            with e.envelope_lock:
                env = speed_envelope(e.envelope_trimmer, cfg.altitude_m, ts,
                                     v_grid=np.arange(50.0, 290.01, 10.0))
            self._share_envelope(key, env)
            return env

        return self._env.get(key, compute)

    # -- the envelope cache shared by the server's worker processes ---------------------------
    def _shared_path(self, key: tuple[Any, ...]) -> Path | None:
        if self.shared_dir is None:
            return None
        import hashlib

        return self.shared_dir / f"envelope-{hashlib.sha256(repr(key).encode()).hexdigest()}.json"

    def _shared_envelope(self, key: tuple[Any, ...]) -> list[Any] | None:
        """The envelope another worker computed for ``key`` (None: not there or unusable)."""
        import json

        from ..trimming.envelope import EnvelopePoint

        path = self._shared_path(key)
        if path is None:
            return None
        try:
            if path.stat().st_size > MAX_SHARED_BYTES:
                return None
            doc = json.loads(path.read_text(encoding="utf-8"))
            if doc.get("key") != repr(key):  # another key's file (a hash collision)
                return None
            return [EnvelopePoint(**p) for p in doc["points"]]
        except (OSError, ValueError, TypeError, KeyError, AttributeError):
            return None  # missing, half-written by a crash, foreign: compute it

    def _share_envelope(self, key: tuple[Any, ...], env: list[Any]) -> None:
        """Write ``env`` for the other workers (atomically; at most MAX_SHARED_FILES)."""
        import json
        from dataclasses import asdict

        from ..io.fileio import atomic_write_text

        path = self._shared_path(key)
        if path is None:
            return
        try:
            if sum(1 for _ in self.shared_dir.glob("envelope-*.json")) >= MAX_SHARED_FILES:
                return
            atomic_write_text(path, json.dumps({"key": repr(key),
                                                "points": [asdict(p) for p in env]}))
        except OSError:
            pass  # sharing is an optimisation: this worker keeps its own copy

    def has_envelope(self, cfg: ExploreConfig) -> bool:
        """True when the envelope of ``cfg`` is cached (a look-up, no computing)."""
        return (cfg.model_key() + (cfg.altitude_m,)) in self._env
