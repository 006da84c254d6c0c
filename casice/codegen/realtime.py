"""Real-time simulation: the compiled step paced against the wall clock at 50 Hz."""

from __future__ import annotations

import ctypes
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import CodegenResult, CompiledModel, build_cached

__all__ = [
    "DEFAULT_SCRIPT",
    "ICE_COMMANDS",
    "PILOT_LOG_COLUMNS",
    "PacingStats",
    "PilotedReport",
    "RealtimeReport",
    "ScriptedInput",
    "StickMapping",
    "read_pilot_log",
    "run_paced",
    "run_piloted_realtime",
    "run_plant_realtime",
    "run_scenario_realtime",
    "write_pilot_log",
]


#: Ice-protection commands of the live loop (``--commands``), besides the failure labels.
ICE_COMMANDS: tuple[str, ...] = ("anti-ice on", "anti-ice off", "boots")


@dataclass(frozen=True)
class PacingStats:
    """Timing of a paced loop.

    Attributes
    ----------
    n_frames : int
        Frames run.
    dt_s : float
        Frame period [s].
    wall_s : float
        Wall time of the whole loop [s].
    overruns : int
        Frames whose work ended after their deadline (release time + ``dt``).
    jitter_median_s, jitter_p99_s, jitter_max_s : float
        Lateness of the frame start after its release time [s] (median, 99th percentile,
        worst).
    worst_frame : int
        Index of the frame with the worst lateness.
    compute_median_s, compute_max_s : float
        Work time per frame [s].
    paced : bool
        False for an as-fast-as-possible run (no sleeping; jitter and overruns then meaningless).
    """

    n_frames: int
    dt_s: float
    wall_s: float
    overruns: int
    jitter_median_s: float
    jitter_p99_s: float
    jitter_max_s: float
    worst_frame: int
    compute_median_s: float
    compute_max_s: float
    paced: bool

    @property
    def overrun_fraction(self) -> float:
        """Overruns / frames."""
        return self.overruns / self.n_frames if self.n_frames else 0.0

    def to_dict(self) -> dict[str, Any]:
        """The statistics as a JSON-ready dict (seconds; counts)."""
        return {"n_frames": self.n_frames, "dt_s": self.dt_s, "wall_s": self.wall_s,
                "overruns": self.overruns, "overrun_fraction": self.overrun_fraction,
                "jitter_median_s": self.jitter_median_s, "jitter_p99_s": self.jitter_p99_s,
                "jitter_max_s": self.jitter_max_s, "worst_frame": self.worst_frame,
                "compute_median_s": self.compute_median_s, "compute_max_s": self.compute_max_s,
                "paced": self.paced}

    def describe(self) -> str:
        """One line: frames, overruns and jitter in ms."""
        if not self.paced:
            return (f"{self.n_frames} frames in {self.wall_s:.3f} s wall (unpaced, "
                    f"{self.n_frames / max(self.wall_s, 1e-12):,.0f} frames/s); compute median "
                    f"{self.compute_median_s * 1e6:.1f} us, worst "
                    f"{self.compute_max_s * 1e6:.1f} us")
        return (f"{self.n_frames} frames at {1 / self.dt_s:g} Hz in {self.wall_s:.2f} s wall; "
                f"overruns {self.overruns} ({100 * self.overrun_fraction:.3f} %); jitter median "
                f"{self.jitter_median_s * 1e3:.3f} ms, p99 {self.jitter_p99_s * 1e3:.3f} ms, "
                f"worst {self.jitter_max_s * 1e3:.3f} ms (frame {self.worst_frame}); compute "
                f"median {self.compute_median_s * 1e6:.1f} us, worst "
                f"{self.compute_max_s * 1e6:.1f} us")


def run_paced(frame: Callable[[int], bool | None], n_frames: int, dt: float = 0.02, *,
              paced: bool = True, spin_s: float = 0.0005,
              clock: Callable[[], float] = time.perf_counter,
              sleep: Callable[[float], None] = time.sleep) -> PacingStats:
    """Call ``frame(k)`` for ``k = 0 .. n_frames-1``, frame ``k`` released at ``t0 + k dt``.

    The schedule is absolute (no drift): a late frame does not shift the later ones. Waiting is
    ``sleep`` until ``spin_s`` before the release, then a short busy wait. ``frame`` may return
    True to stop early.

    Parameters
    ----------
    frame : callable
        Work of one frame.
    n_frames : int
        Number of frames (>= 0).
    dt : float
        Period [s] (> 0; 0.02 is 50 Hz).
    paced : bool
        False runs as fast as possible (for tests and benchmarks).
    spin_s : float
        Busy-wait window before each release [s].
    clock, sleep : callable
        The time source [s] and the sleep function (replaceable for tests).
    """
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"frame period must be positive, got {dt!r} s")
    if n_frames < 0:
        raise ValueError(f"number of frames must be >= 0, got {n_frames}")
    late = np.zeros(n_frames)
    work = np.zeros(n_frames)
    overruns = 0
    t0 = clock()
    done = n_frames
    for k in range(n_frames):
        release = t0 + k * dt
        if paced:
            now = clock()
            if release - now > spin_s:
                sleep(release - now - spin_s)
            # the last spin_s before the release are a busy wait: sleep() wakes too late
            # (scheduler granularity) to hold a 20 ms frame to sub-millisecond jitter
            while clock() < release:
                continue
        start = clock()
        stop = frame(k)
        end = clock()
        late[k] = start - release if paced else 0.0
        work[k] = end - start
        if paced and end > release + dt:
            overruns += 1
        if stop:
            done = k + 1
            break
    wall = clock() - t0
    late, work = late[:done], work[:done]
    if done == 0:
        return PacingStats(0, dt, wall, 0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, paced)
    return PacingStats(done, dt, wall, overruns, float(np.median(late)),
                       float(np.percentile(late, 99)), float(late.max()), int(late.argmax()),
                       float(np.median(work)), float(work.max()), paced)


@dataclass(frozen=True)
class RealtimeReport:
    """A real-time run: what was run, its timing and where it ended.

    Attributes
    ----------
    name : str
        Scenario name or ``"interactive"``.
    pacing : PacingStats
    library : CodegenResult
        The compiled library used.
    t_s : float
        Simulated time reached [s].
    final_xs : numpy.ndarray
        Final plant state (13).
    stop_reason : str
        ``"completed"`` or why it stopped (non-finite state).
    packets_sent, packet_errors : int
        FlightGear packets (0 without streaming).
    fg_backend : str
        Packing used for FlightGear ("" without streaming).
    margins : dict of str to float
        The live envelope margins (:data:`casice.trimming.margins.MARGIN_NAMES`) at the last frame,
        from
        the generated ``casice_margins`` (empty unless asked for).
    """

    name: str
    pacing: PacingStats
    library: CodegenResult
    t_s: float
    final_xs: np.ndarray
    stop_reason: str
    packets_sent: int = 0
    packet_errors: int = 0
    fg_backend: str = ""
    margins: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The run's summary as a JSON-ready dict."""
        return {"name": self.name, **self.pacing.to_dict(), "t_s": self.t_s,
                "final_xs": [float(v) for v in self.final_xs], "stop_reason": self.stop_reason,
                "packets_sent": self.packets_sent, "packet_errors": self.packet_errors,
                "fg_backend": self.fg_backend, "library": str(self.library.library),
                "cache": self.library.status,
                "margins": {k: (v if math.isfinite(v) else None) for k, v in self.margins.items()}}


@dataclass(frozen=True)
class ScriptedInput:
    """An input change from a script: ``input`` moves by ``delta`` at ``t_s`` for ``hold_s``.

    ``input`` is one of INPUT_NAMES or ``de`` (both elevators), ``da`` (ailerons, positive
    rolls right) or ``thr`` (both throttles); units rad or throttle fraction.
    """

    t_s: float
    input: str
    delta: float
    hold_s: float


#: A scripted "pilot" for ``casice realtime --interactive``: elevator, aileron, rudder doublets.
DEFAULT_SCRIPT: tuple[ScriptedInput, ...] = (
    ScriptedInput(2.0, "de", -0.02, 1.0), ScriptedInput(3.0, "de", 0.02, 1.0),
    ScriptedInput(8.0, "da", 0.03, 1.0), ScriptedInput(9.0, "da", -0.03, 1.0),
    ScriptedInput(14.0, "dr", 0.03, 1.0), ScriptedInput(15.0, "dr", -0.03, 1.0),
)


def _script_table(script: Sequence[ScriptedInput], u0: np.ndarray, n: int, dt: float
                  ) -> np.ndarray:
    from ..model.symbolic_model import INPUT_NAMES

    U = np.tile(np.asarray(u0, float), (n, 1))
    t = np.arange(n) * dt
    for s in script:
        on = (t >= s.t_s - 1e-9) & (t < s.t_s + s.hold_s - 1e-9)
        cols = {"de": [(0, 1), (1, 1)], "da": [(2, 1), (3, -1)],
                "thr": [(5, 1), (6, 1)]}.get(s.input)
        if cols is None:
            if s.input not in INPUT_NAMES:
                raise ValueError(f"scripted input {s.input!r} unknown; use one of "
                                 f"{', '.join(INPUT_NAMES)}, de, da, thr")
            cols = [(INPUT_NAMES.index(s.input), 1)]
        for j, sign in cols:
            U[on, j] += sign * s.delta
    return U


class _Frames:
    """Per-frame work with preallocated ctypes buffers (no allocation in the loop)."""

    def __init__(self, cm: CompiledModel, fn: str, nz: int, nu: int):
        self.lib = cm._lib
        self.fn = getattr(self.lib, f"{fn}_eval")
        self.z = np.zeros(nz)
        self.z_next = np.zeros(nz)
        self.u = np.zeros(nu)
        self.y = np.zeros(18)
        dp = ctypes.POINTER(ctypes.c_double)
        self.pz = self.z.ctypes.data_as(dp)
        self.pzn = self.z_next.ctypes.data_as(dp)
        self.pu = self.u.ctypes.data_as(dp)
        self.py = self.y.ctypes.data_as(dp)
        self.outputs = self.lib.casice_sim_outputs_eval
        self.dp = dp

    def swap(self) -> None:
        self.z, self.z_next = self.z_next, self.z
        self.pz, self.pzn = self.pzn, self.pz


def _sender(fg: Any) -> Any:
    if fg is None or fg is False:
        return None
    from .fgnet import FgFdmSender

    if isinstance(fg, FgFdmSender):
        return fg
    host, port = fg if isinstance(fg, tuple) else ("127.0.0.1", int(fg))
    return FgFdmSender(host, port)


class _PilotAccel:
    """``casice_pilot_accel`` of the library with preallocated buffers: the specific force at
    the sender's pilot station [m/s^2], body axes (net_fdm's A_X/A_Y/A_Z_pilot)."""

    def __init__(self, lib: Any, sender: Any, p: np.ndarray):
        dp = ctypes.POINTER(ctypes.c_double)
        self.fn = lib.casice_pilot_accel_eval
        self.fn.argtypes = [dp] * 5
        self.fn.restype = ctypes.c_int
        self.xs, self.u, self.a = np.zeros(13), np.zeros(7), np.zeros(3)
        self.p = np.ascontiguousarray(p, dtype=float).copy()
        self.r = np.ascontiguousarray(getattr(sender, "pilot_station_m", np.zeros(3)),
                                      dtype=float).copy()
        self.ptrs = [a.ctypes.data_as(dp) for a in (self.xs, self.u, self.p, self.r, self.a)]

    def __call__(self, xs: np.ndarray, u: np.ndarray) -> np.ndarray | None:
        self.xs[:] = xs[:13]
        self.u[:] = u[:7]
        if self.fn(*self.ptrs):
            return None
        return self.a


def _send(sender: Any, xs: np.ndarray, u: np.ndarray, y: np.ndarray,
          accel: _PilotAccel | None = None) -> None:
    from ..model.symbolic_model import OUTPUT_NAMES
    from .fgnet import pose_from_state

    sender.send_pose(pose_from_state(
        xs, u, lat0_deg=sender.lat0_deg, lon0_deg=sender.lon0_deg,
        n_z=float(y[OUTPUT_NAMES.index("n_z")]),
        stall_margin_rad=float(y[OUTPUT_NAMES.index("stall_margin")]),
        accel_pilot=accel(xs, u) if accel is not None else None))


def run_scenario_realtime(scenario: Any, *, duration_s: float | None = None,
                          paced: bool = True, fg: Any = None, cache_dir: str | Path | None = None,
                          progress: Callable[[float, np.ndarray], None] | None = None,
                          progress_every_s: float = 10.0, margins: bool = False
                          ) -> RealtimeReport:
    """Run a scenario's closed loop through the generated C, paced at its step (50 Hz).

    Parameters
    ----------
    scenario : str, Path or Scenario
        A shipped scenario name, a file, or a :class:`casice.simulation.scenarios.Scenario`.
    duration_s : float, optional
        Run this long instead of the scenario's duration [s].
    paced : bool
        Wall-clock pacing (False: as fast as possible).
    fg : None, int, (host, port) or FgFdmSender
        Stream net_fdm v24 to FlightGear over UDP (int: port on 127.0.0.1).
    cache_dir : str or Path, optional
        Where compiled libraries are cached (default :func:`casice.codegen.default_cache_dir`).
    progress : callable, optional
        ``progress(t_s, xs)`` every ``progress_every_s`` simulated seconds.
    progress_every_s : float
        Simulated time between two progress calls [s].
    margins : bool
        Also generate the live envelope margins (``casice_margins``) into the library and
        evaluate them every frame, in C (their cost is in the frame timing); the last frame's
        values are in :attr:`RealtimeReport.margins`.
    """
    from ..simulation.scenarios import load_scenario
    from ..simulation.simulate import build_closed_loop, model_for_scenario
    from ..trimming.margins import margins as live_margins

    sc = load_scenario(scenario) if isinstance(scenario, (str, Path)) else scenario
    model = model_for_scenario(sc)
    cl = build_closed_loop(model, sc)
    extra = [cl.step, live_margins(model)] if margins else [cl.step]
    lib = build_cached(model, extra=extra, cache_dir=cache_dir, dt=cl.dt)
    cm = CompiledModel(lib)
    n = cl.n_steps if duration_s is None else int(round(float(duration_s) / cl.dt))
    if n <= 0:
        raise ValueError(f"duration must be at least one step of {cl.dt} s")
    fr = _Frames(cm, "casice_closed_loop_step", cl.z0.size, 7)
    fr.z[:] = cl.z0
    p = np.ascontiguousarray(cl.p, dtype=float)
    pp = p.ctypes.data_as(fr.dp)
    sender = _sender(fg)
    accel = _PilotAccel(cm._lib, sender, p) if sender is not None else None
    kk = ctypes.c_double(0.0)
    pk = ctypes.cast(ctypes.pointer(kk), fr.dp)
    every = max(1, int(round(progress_every_s / cl.dt)))
    state = {"stop": "completed", "k": 0}

    from ..trimming.margins import MARGIN_NAMES

    mg = np.zeros(len(MARGIN_NAMES))
    pmg = mg.ctypes.data_as(fr.dp)
    pz_x = np.zeros(12)
    ppz_x = pz_x.ctypes.data_as(fr.dp)
    p_ice = p.copy()
    pp_ice = p_ice.ctypes.data_as(fr.dp)
    mfn = getattr(fr.lib, "casice_margins_eval", None) if margins else None

    def frame(k: int) -> bool:
        kk.value = float(k)
        if fr.fn(fr.pz, pk, fr.pzn, fr.pu):
            state["stop"] = f"generated step failed at t = {k * cl.dt:.2f} s"
            return True
        if mfn is not None:  # margins at the state of this frame, the counter as ice time
            pz_x[:] = fr.z[:12]
            p_ice[0] = min(max(fr.z[12], 0.0), model.t_model_max_min)
            if mfn(ppz_x, fr.pu, pp_ice, pmg):
                state["stop"] = f"generated margins failed at t = {k * cl.dt:.2f} s"
                return True
        if sender is not None:
            fr.outputs(fr.pz, fr.pu, pp, fr.py)
            _send(sender, fr.z, fr.u, fr.y, accel)
        fr.swap()
        state["k"] = k + 1
        if not math.isfinite(fr.z[0] + fr.z[1] + fr.z[11]):
            state["stop"] = f"non-finite state at t = {(k + 1) * cl.dt:.2f} s"
            return True
        if progress is not None and (k + 1) % every == 0:
            progress((k + 1) * cl.dt, fr.z[:13].copy())
        return False

    try:
        stats = run_paced(frame, n, cl.dt, paced=paced)
    finally:
        sent, errs = (sender.sent, sender.errors) if sender is not None else (0, 0)
        if sender is not None and not hasattr(fg, "send_pose"):
            sender.close()
    return RealtimeReport(sc.name, stats, lib, state["k"] * cl.dt, fr.z[:13].copy(),
                          state["stop"], sent, errs, sender.backend if sender else "",
                          dict(zip(MARGIN_NAMES, map(float, mg), strict=True))
                          if mfn is not None else {})


def run_plant_realtime(model: Any, *, duration_s: float = 20.0, dt: float = 0.02,
                       script: Sequence[ScriptedInput] = DEFAULT_SCRIPT,
                       altitude_m: float = 4450.0, speed_m_s: float = 125.0,
                       t_ice_min: float = 0.0, paced: bool = True, fg: Any = None,
                       cache_dir: str | Path | None = None) -> RealtimeReport:
    """The bare plant from trim, driven by a scripted input table (``--interactive``).

    The inputs are the trim inputs plus the ``script`` increments; no autopilot. Stands in for
    a pilot's stick when no keyboard or joystick is wired in.
    """
    from ..trimming.api import trim

    if duration_s <= 0:
        raise ValueError(f"duration must be positive, got {duration_s} s")
    tr = trim(model, altitude_m, speed_m_s, t_ice_min)
    lib = build_cached(model, cache_dir=cache_dir, dt=dt)
    cm = CompiledModel(lib)
    n = int(round(duration_s / dt))
    U = np.ascontiguousarray(_script_table(script, tr.u, n, dt))
    fr = _Frames(cm, "casice_step", 13, 7)
    fr.z[:12] = tr.x
    fr.z[12] = t_ice_min
    p = np.ascontiguousarray(tr.p, dtype=float)
    pp = p.ctypes.data_as(fr.dp)
    rows = [U[k].ctypes.data_as(fr.dp) for k in range(n)]
    sender = _sender(fg)
    accel = _PilotAccel(cm._lib, sender, p) if sender is not None else None
    state = {"stop": "completed", "k": 0}

    def frame(k: int) -> bool:
        if fr.fn(fr.pz, rows[k], pp, fr.pzn):
            state["stop"] = f"generated step failed at t = {k * dt:.2f} s"
            return True
        if sender is not None:
            fr.outputs(fr.pz, rows[k], pp, fr.py)
            _send(sender, fr.z, U[k], fr.y, accel)
        fr.swap()
        state["k"] = k + 1
        if not math.isfinite(fr.z[0] + fr.z[1] + fr.z[11]):
            state["stop"] = f"non-finite state at t = {(k + 1) * dt:.2f} s"
            return True
        return False

    try:
        stats = run_paced(frame, n, dt, paced=paced)
    finally:
        sent, errs = (sender.sent, sender.errors) if sender is not None else (0, 0)
        if sender is not None and not hasattr(fg, "send_pose"):
            sender.close()
    return RealtimeReport("interactive", stats, lib, state["k"] * dt, fr.z[:13].copy(),
                          state["stop"], sent, errs, sender.backend if sender else "")


# --------------------------------------------------------------------------- live pilot
#: Leading columns of a pilot log (:func:`write_pilot_log`); one ``trigger:<failure>`` column
#: per failure follows, then the ice-protection switches
# (:data:`casice.simulation.simext.ICE_SWITCH_NAMES`).
PILOT_LOG_COLUMNS: tuple[str, ...] = ("k", "t_s", "de_rad", "da_rad", "dr_rad", "thr_L",
                                      "thr_R")


@dataclass(frozen=True)
class StickMapping:
    """FlightGear's normalised controls to the live pilot's increments on the trim inputs.

    Centred stick and pedals fly the trim; full travel (-1 or +1, the control plus its trim)
    takes each surface from its trim deflection to its limit on that side (piecewise linear).
    Elevator +1 is the stick forward, trailing edge down (casice ``de`` positive); aileron +1
    rolls right (``da`` positive); rudder +1 is the right pedal, nose right, trailing edge right
    (casice ``dr`` negative). The throttles are absolute: the increment is the lever minus the
    trim throttle (a one-engine FlightGear model's lever drives both).

    Attributes
    ----------
    de_rad, da_rad, dr_rad : tuple of float
        Increments [rad] at control -1 and +1.
    thr_trim : tuple of float
        Trim throttles [-] of the left and right engine.
    """

    de_rad: tuple[float, float]
    da_rad: tuple[float, float]
    dr_rad: tuple[float, float]
    thr_trim: tuple[float, float]

    @classmethod
    def for_trim(cls, model: Any, u_trim: Any) -> StickMapping:
        """The mapping for a model's limits around trim inputs ``u_trim`` (7)."""
        lo, hi = model.input_bounds()
        u = np.asarray(u_trim, float)
        de0, da0, dr0 = 0.5 * (u[0] + u[1]), 0.5 * (u[2] - u[3]), u[4]
        return cls((lo[0] - de0, hi[0] - de0), (lo[2] - da0, hi[2] - da0),
                   (hi[4] - dr0, lo[4] - dr0), (float(u[5]), float(u[6])))

    @staticmethod
    def _side(v: float, rng: tuple[float, float]) -> float:
        v = min(max(v, -1.0), 1.0)
        return -v * rng[0] if v < 0 else v * rng[1]

    def increments(self, c: Any) -> np.ndarray:
        """The 5 increments (:data:`casice.simulation.simext.PILOT_NAMES`) for a
        :class:`FgControls`."""
        thr = list(c.throttle)
        tl = thr[0]
        tr = thr[1] if c.num_engines >= 2 and len(thr) > 1 else thr[0]
        return np.array([
            self._side(c.elevator + c.elevator_trim, self.de_rad),
            self._side(c.aileron + c.aileron_trim, self.da_rad),
            self._side(c.rudder + c.rudder_trim, self.dr_rad),
            min(max(tl, 0.0), 1.0) - self.thr_trim[0],
            min(max(tr, 0.0), 1.0) - self.thr_trim[1],
        ])


@dataclass(frozen=True)
class PilotedReport(RealtimeReport):
    """A live-controls run (:func:`run_piloted_realtime`).

    Attributes
    ----------
    controls_received, controls_bad : int
        net_ctrls packets decoded, and refused (wrong size or version).
    held_frames : int
        Frames after the first packet in which no new packet came (the last controls held).
    events : tuple of str
        What happened, with the simulated time: first controls, fail-safe, controls back,
        failures triggered, unknown trigger names.
    control_names : tuple of str
        Columns of ``c_log``.
    c_log : numpy.ndarray, shape (n, nc)
        The live inputs applied in each frame (increments, then trigger flags).
    z_log : numpy.ndarray, shape (n + 1, nz)
        Closed-loop states at every frame boundary.
    u_log : numpy.ndarray, shape (n, 7)
        Inputs the actuators applied in each frame.
    """

    controls_received: int = 0
    controls_bad: int = 0
    held_frames: int = 0
    events: tuple[str, ...] = ()
    control_names: tuple[str, ...] = ()
    c_log: np.ndarray | None = None
    z_log: np.ndarray | None = None
    u_log: np.ndarray | None = None

    def to_dict(self) -> dict[str, Any]:
        return {**super().to_dict(), "controls_received": self.controls_received,
                "controls_bad": self.controls_bad, "held_frames": self.held_frames,
                "events": list(self.events)}


def _receiver(controls: Any) -> Any:
    from .fgnet import FgCtrlsReceiver

    if controls is None or isinstance(controls, FgCtrlsReceiver):
        return controls
    host, port = controls if isinstance(controls, tuple) else ("127.0.0.1", int(controls))
    return FgCtrlsReceiver(host, port)


def run_piloted_realtime(scenario: Any, *, controls: Any = None, fg: Any = None,
                         duration_s: float | None = None, paced: bool = True,
                         timeout_s: float = 1.0, triggers: dict[str, float] | None = None,
                         commands: Any = None, mapping: StickMapping | None = None,
                         cache_dir: str | Path | None = None,
                         message: Callable[[str], None] | None = None,
                         progress: Callable[[float, np.ndarray], None] | None = None,
                         progress_every_s: float = 10.0) -> PilotedReport:
    """Fly a scenario's closed loop with a live pilot: net_ctrls in, generated C, net_fdm out.

    Every frame (the scenario's step, 50 Hz): read the newest FlightGear controls packet,
    map it to increments (:class:`StickMapping`), evaluate ``casice_piloted_step`` of the
    compiled library, send the state as net_fdm. A frame without a new packet holds the last
    controls; after ``timeout_s`` of simulated time (equal to the wall clock when paced)
    without one, the controls go to trim (fail-safe) with a message, until packets come back.
    Before the first packet the aircraft flies the trim.

    Parameters
    ----------
    scenario : str, Path or Scenario
        What to fly (its autopilot, disturbances and failures apply; the pilot's increments add
        to its inputs).
    controls : None, int, (host, port) or FgCtrlsReceiver
        Where the controls come from (int: a port on 127.0.0.1); None: no live controls (trim,
        triggers only).
    fg : None, int, (host, port) or FgFdmSender
        Where net_fdm goes (int: a port on 127.0.0.1).
    duration_s : float, optional
        Run length [s] (default the scenario's).
    paced : bool
        Wall-clock pacing.
    timeout_s : float
        Fail-safe delay [s] (> 0).
    triggers : dict, optional
        Failure label -> simulated time [s] at which the loop triggers it.
    commands : queue.Queue, optional
        Commands applied as soon as they arrive (e.g. typed by the user): a failure label
        triggers that failure; ``anti-ice on`` / ``anti-ice off`` switch the anti-ice (no
        growth, thrust x (1 - b)); ``boots`` inflates the de-ice boots once (the counter drops
        to the scenario's boot residual, default 0.2; nothing with a failed boot). See
        :data:`ICE_COMMANDS`.
    mapping : StickMapping, optional
        Default :meth:`StickMapping.for_trim` of the trim.
    cache_dir : str or Path, optional
        Where compiled libraries are cached (default :func:`casice.codegen.default_cache_dir`).
    message : callable, optional
        ``message(text)`` for each event as it happens.
    progress : callable, optional
        ``progress(t_s, xs)`` every ``progress_every_s`` simulated seconds.
    progress_every_s : float
        Interval of ``progress`` [s].

    Returns
    -------
    PilotedReport

    Raises
    ------
    ValueError
        A bad duration or timeout, or a trigger naming no failure of the scenario.
    """
    import queue as _queue

    from ..simulation.scenarios import load_scenario
    from ..simulation.simulate import build_closed_loop, model_for_scenario

    if not (timeout_s > 0 and math.isfinite(timeout_s)):
        raise ValueError(f"controls timeout must be positive, got {timeout_s!r} s")
    sc = load_scenario(scenario) if isinstance(scenario, (str, Path)) else scenario
    model = model_for_scenario(sc)
    cl = build_closed_loop(model, sc, piloted=True)
    info = cl.extension
    labels = list(info.failure_labels)
    trig_at = dict(triggers or {})
    for name in trig_at:
        if name not in labels:
            raise ValueError(f"no failure named {name!r} in scenario {sc.name}; its failures: "
                             f"{', '.join(labels) or 'none'}")
    n = cl.n_steps if duration_s is None else int(round(float(duration_s) / cl.dt))
    if n <= 0:
        raise ValueError(f"duration must be at least one step of {cl.dt} s")
    lib = build_cached(model, extra=[cl.step, cl.piloted, cl.outputs], cache_dir=cache_dir,
                       dt=cl.dt)
    CompiledModel(lib)  # checks the library's model hash
    dll = ctypes.CDLL(str(lib.library))  # the same library, for the two entry points
    dp = ctypes.POINTER(ctypes.c_double)
    step_fn = dll.casice_piloted_step_eval
    out_fn = dll.casice_closed_loop_outputs_eval
    for fn in (step_fn, out_fn):
        fn.argtypes = [dp] * 5 if fn is step_fn else [dp] * 4
        fn.restype = ctypes.c_int
    nz, nc = cl.z0.size, len(info.control_names)
    z_log = np.zeros((n + 1, nz))
    c_log = np.zeros((n, nc))
    u_log = np.zeros((n, 7))
    y = np.zeros(18)
    kk = ctypes.c_double(0.0)
    pk = ctypes.cast(ctypes.pointer(kk), dp)
    py = y.ctypes.data_as(dp)
    z_log[0] = cl.z0
    rows_z = [z_log[i].ctypes.data_as(dp) for i in range(n + 1)]
    rows_c = [c_log[i].ctypes.data_as(dp) for i in range(n)]
    rows_u = [u_log[i].ctypes.data_as(dp) for i in range(n)]
    rx = _receiver(controls)
    sender = _sender(fg)
    accel = _PilotAccel(dll, sender, cl.p) if sender is not None else None
    stick = mapping or StickMapping.for_trim(model, cl.u_trim)
    wind = None
    if sc.ext.wind is not None:
        from ..simulation.disturbances import wind_ned

        wind = wind_ned(sc.ext.wind, info.h_ref_m, info.h_ref_m)[0]
    events: list[str] = []
    every = max(1, int(round(progress_every_s / cl.dt)))
    st: dict[str, Any] = {"stop": "completed", "k": 0, "last": np.zeros(5), "last_k": -1,
                          "failsafe": False, "held": 0, "fired": set(), "anti_ice": False,
                          "boot": False}
    i_ai = info.control_names.index("switch:anti_ice")
    i_boot = info.control_names.index("switch:boot_inflate")

    def note(text: str) -> None:
        events.append(text)
        if message is not None:
            message(text)

    def trigger(name: str, t: float, c: np.ndarray) -> None:
        if name not in labels:
            note(f"t = {t:.2f} s: no failure named {name!r} (failures: "
                 f"{', '.join(labels) or 'none'})")
            return
        if name not in st["fired"]:
            st["fired"].add(name)
            note(f"t = {t:.2f} s: failure {name!r} triggered")
        c[5 + labels.index(name)] = 1.0

    def command(text: str, t: float, c: np.ndarray) -> None:
        key = " ".join(text.lower().replace("_", "-").split())
        if key in ("anti-ice on", "anti-ice off"):
            on = key.endswith("on")
            if model.anti_ice:
                note(f"t = {t:.2f} s: anti-ice is on for the whole scenario "
                     "([ice_protection] anti_ice = 'on'); command ignored")
            elif on != st["anti_ice"]:
                st["anti_ice"] = on
                note(f"t = {t:.2f} s: anti-ice {'on' if on else 'off'}")
        elif key == "boots":
            st["boot"] = True
            note(f"t = {t:.2f} s: de-ice boots inflated")
        elif text in labels:
            trigger(text, t, c)
        else:
            note(f"t = {t:.2f} s: unknown command {text!r} (failures: "
                 f"{', '.join(labels) or 'none'}; or {', '.join(ICE_COMMANDS)})")

    def frame(k: int) -> bool:
        t = k * cl.dt
        c = c_log[k]
        if rx is not None:
            got = rx.poll()
            if got is not None:
                if st["last_k"] < 0:
                    note(f"t = {t:.2f} s: FlightGear controls received")
                elif st["failsafe"]:
                    note(f"t = {t:.2f} s: FlightGear controls back; following the pilot again")
                st["last"], st["last_k"], st["failsafe"] = stick.increments(got), k, False
            elif st["last_k"] >= 0:
                st["held"] += 1
                if not st["failsafe"] and (k - st["last_k"]) * cl.dt >= timeout_s - 1e-9:
                    st["failsafe"] = True
                    note(f"t = {t:.2f} s: no FlightGear controls for {timeout_s:g} s: controls "
                         "to trim (fail-safe)")
        if st["last_k"] >= 0 and not st["failsafe"]:
            c[:5] = st["last"]
        for name in st["fired"]:
            c[5 + labels.index(name)] = 1.0
        for name, tt in trig_at.items():
            if t >= tt - 1e-9:
                trigger(name, t, c)
        if commands is not None:
            while True:
                try:
                    command(str(commands.get_nowait()).strip(), t, c)
                except _queue.Empty:
                    break
        c[i_ai] = 1.0 if st["anti_ice"] else 0.0
        if st["boot"]:  # one frame: one inflation
            c[i_boot], st["boot"] = 1.0, False
        kk.value = float(k)
        if step_fn(rows_z[k], pk, rows_c[k], rows_z[k + 1], rows_u[k]):
            st["stop"] = f"generated step failed at t = {t:.2f} s"
            return True
        if sender is not None:
            out_fn(rows_z[k], pk, rows_u[k], py)
            _send_wind(sender, z_log[k], u_log[k], y, wind, accel)
        st["k"] = k + 1
        zn = z_log[k + 1]
        if not math.isfinite(zn[0] + zn[1] + zn[11]):
            st["stop"] = f"non-finite state at t = {(k + 1) * cl.dt:.2f} s"
            return True
        if progress is not None and (k + 1) % every == 0:
            progress((k + 1) * cl.dt, zn[:13].copy())
        return False

    if rx is not None:
        note(f"t = 0.00 s: listening for FlightGear controls on {rx.address[0]}:{rx.port}; "
             "flying the trim until they come")
    try:
        stats = run_paced(frame, n, cl.dt, paced=paced)
    finally:
        sent, errs = (sender.sent, sender.errors) if sender is not None else (0, 0)
        if sender is not None and not hasattr(fg, "send_pose"):
            sender.close()
        received, bad = (rx.received, rx.bad) if rx is not None else (0, 0)
        if rx is not None and not hasattr(controls, "poll"):
            rx.close()
    m = st["k"]
    return PilotedReport(sc.name, stats, lib, m * cl.dt, z_log[m, :13].copy(), st["stop"],
                         packets_sent=sent, packet_errors=errs,
                         fg_backend=sender.backend if sender else "",
                         controls_received=received, controls_bad=bad, held_frames=st["held"],
                         events=tuple(events), control_names=info.control_names,
                         c_log=c_log[:m].copy(), z_log=z_log[:m + 1].copy(),
                         u_log=u_log[:m].copy())


def _send_wind(sender: Any, xs: np.ndarray, u: np.ndarray, y: np.ndarray, wind: Any,
               accel: _PilotAccel | None = None) -> None:
    from ..model.symbolic_model import OUTPUT_NAMES
    from .fgnet import pose_from_state

    # the pilot acceleration is the plant's in still air (the gusts' share is not included)
    sender.send_pose(pose_from_state(
        xs, u, lat0_deg=sender.lat0_deg, lon0_deg=sender.lon0_deg,
        n_z=float(y[OUTPUT_NAMES.index("n_z")]),
        stall_margin_rad=float(y[OUTPUT_NAMES.index("stall_margin")]), wind_ned=wind,
        accel_pilot=accel(xs, u) if accel is not None else None))


def write_pilot_log(path: str | Path, report: PilotedReport, dt: float) -> Path:
    """Write a live run's applied inputs as CSV (:data:`PILOT_LOG_COLUMNS`, then triggers),
    for ``casice simulate SCENARIO --pilot-log FILE`` (17 significant digits: exact replay)."""
    from ..io.fileio import atomic_write_text

    if report.c_log is None:
        raise ValueError("the report has no pilot log")
    head = list(PILOT_LOG_COLUMNS) + list(report.control_names[5:])
    lines = [",".join(head)]
    for k, row in enumerate(report.c_log):
        lines.append(",".join([str(k), repr(k * dt)] + [repr(float(v)) for v in row]))
    path = Path(path)
    atomic_write_text(path, "\n".join(lines) + "\n")
    return path


def read_pilot_log(path: str | Path) -> tuple[np.ndarray, tuple[str, ...], float]:
    """Read a file of :func:`write_pilot_log`.

    Returns
    -------
    (c, names, dt)
        The inputs per step (n, nc), their names (the piloted step's ``c`` order) and the
        step [s].

    Raises
    ------
    ValueError
        Not a pilot log (header, numbers, step numbering, times not ``k * dt`` from 0), on one
        line.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"cannot read pilot log {p}: {exc}") from None
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if not lines or tuple(lines[0].split(",")[:7]) != PILOT_LOG_COLUMNS:
        raise ValueError(f"{p}: not a pilot log (its header must start with "
                         f"{','.join(PILOT_LOG_COLUMNS)})")
    head = lines[0].split(",")
    try:
        data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    except ValueError:
        raise ValueError(f"{p}: a row of the pilot log is not numbers") from None
    if data.ndim != 2 or data.shape[0] < 1 or data.shape[1] != len(head):
        raise ValueError(f"{p}: the pilot log needs at least one row of {len(head)} numbers")
    if not np.array_equal(data[:, 0], np.arange(data.shape[0])):
        raise ValueError(f"{p}: the step column k must count 0, 1, 2, ...")
    if not np.all(np.isfinite(data)):
        raise ValueError(f"{p}: the pilot log has a non-finite value")
    dt = float(data[1, 1] - data[0, 1]) if data.shape[0] > 1 else 0.0
    k = data[:, 0]
    # times are written as repr(k * dt): equal to k * dt up to the rounding of one product
    off = ~np.isclose(data[:, 1], k * dt, rtol=1e-12, atol=1e-12)
    if off.any():
        i = int(np.argmax(off))
        raise ValueError(f"{p}: the times t_s must be k * dt from 0 (an evenly stepped log); "
                         f"step k = {i} has t_s = {data[i, 1]!r}, expected {i * dt!r}")
    names = ("de", "da", "dr", "thr_L", "thr_R", *head[7:])
    return data[:, 2:], names, dt
