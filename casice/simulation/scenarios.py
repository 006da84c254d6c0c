"""Flight scenarios: validated TOML files of trim point, autopilot, pilot inputs and limits."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from ..io.tomlio import DataFileError, Range, Table, locate, read_toml
from ..model.aircraft import RANGES as AIRCRAFT_RANGES
from ..model.atmosphere import H_MAX_M
from ..model.icing import PRESETS, IcingDataError, load_icing_params
from .abnormal import EXT_RANGES, EXT_TABLES, Extensions, parse_extensions

__all__ = [
    "DT_MAX_S",
    "INPUT_TARGETS",
    "MAX_STEPS",
    "PROTECTION_MODES",
    "RANGES",
    "REFERENCE_TARGETS",
    "SHAPES",
    "Autopilot",
    "InitialCondition",
    "PilotInput",
    "Protection",
    "Safety",
    "Scenario",
    "ScenarioError",
    "ScenarioWarning",
    "available_scenarios",
    "load_scenario",
    "parse_scenario",
]

#: Plant-input targets of a pilot input: the split surfaces and throttles, plus the combined
#: ``de`` (both elevators), ``da`` (da_L = +a, da_R = -a, positive rolls right) and ``thr``.
INPUT_TARGETS: tuple[str, ...] = ("de_L", "de_R", "da_L", "da_R", "dr", "thr_L", "thr_R",
                                  "de", "da", "thr")
#: Autopilot-reference targets: altitude [m], speed [m/s], bank angle [deg].
REFERENCE_TARGETS: tuple[str, ...] = ("h_ref", "V_ref", "phi_ref")
#: Signal shapes of a pilot input.
SHAPES: tuple[str, ...] = ("doublet", "step", "pulse", "ramp", "table")

#: The amplitude key (with its unit) each target takes; degrees are converted to rad at load.
_AMPLITUDE_KEY: dict[str, str] = {
    **{t: "amplitude_deg" for t in ("de_L", "de_R", "da_L", "da_R", "dr", "de", "da")},
    **{t: "amplitude" for t in ("thr_L", "thr_R", "thr")},
    "h_ref": "amplitude_m", "V_ref": "amplitude_m_s", "phi_ref": "amplitude_deg",
}
_VALUES_KEY: dict[str, str] = {t: k.replace("amplitude", "values") for t, k in
                               _AMPLITUDE_KEY.items()}


class ScenarioError(DataFileError):
    """A scenario file that cannot be used; the message names the file, key and value."""


class ScenarioWarning(UserWarning):
    """A scenario that loads but part of which cannot take effect (an input that never fires)."""


#: Largest fixed RK4 step [s]. The fastest open-loop mode of the shipped aircraft is the
#: Citation II's roll subsidence: -4.6 /s at the thesis condition (4450 m, 125 m/s) and
#: -11.2 /s at sea level and 200 m/s (short period ~2.5 rad/s and ~5 rad/s there). Classical
#: RK4 is stable for real eigenvalues with |lambda dt| < 2.79, i.e. dt < 0.25 s at -11.2 /s;
#: 0.1 s keeps |lambda dt| <= 1.1 there (0.46 at the thesis condition), a margin of 2.5 for
#: other aircraft and the controllers' forward-Euler states. At 5 s the roll mode's
#: |lambda dt| = 23 and a run "departs" numerically (282,000 deg/s).
DT_MAX_S: float = 0.1

#: Most fixed steps a run may take. A run stores about 50 numbers per step (states, inputs,
#: outputs) and copies them once when it assembles the result: roughly 0.8 kB per step, so
#: 1,000,000 steps (5.6 h of flight at 50 Hz, against a 10-minute icing model) is about
#: 0.8 GB at the peak.
MAX_STEPS: int = 1_000_000

_H = H_MAX_M
_AMP_RANGES: dict[str, Range] = {
    "amplitude_deg": Range(-90.0, 90.0, "deg", "surface or bank increment (saturated at the "
                           "surface limits anyway)"),
    "amplitude": Range(-1.0, 1.0, "", "throttle increment, fraction of the maximum thrust"),
    "amplitude_m": Range(-_H, _H, "m", "altitude-reference increment within the atmosphere "
                         "model's range"),
    "amplitude_m_s": Range(-400.0, 400.0, "m/s", "speed-reference increment"),
}

#: Finite, plausible range of every numeric key of a scenario file (``<gain>`` is any field of
#: the controller dataclasses except the two listed; ``<unit>`` an amplitude suffix).
RANGES: dict[str, Range] = {
    "duration_s": Range(0.0, math.inf, "s", "a whole number of steps dt_s, at most MAX_STEPS "
                        "(1,000,000) steps (checked)", lo_open=True),
    "dt_s": Range(0.0, DT_MAX_S, "s", "RK4 stability and accuracy on the fastest mode (roll, "
                  "-11.2 /s): abs(lambda dt) <= 1.1 against the limit 2.79", lo_open=True),
    "linearize_every_s": Range(0.0, 1e5, "s", "0 = off; otherwise at least dt_s (checked)"),
    "initial.altitude_m": Range(0.0, _H, "m", "the atmosphere model's range"),
    "initial.speed_m_s": Range(10.0, 400.0, "m/s", "as the aircraft file's reference.V_m_s"),
    "initial.t_ice_min": Range(0.0, 60.0, "min", "and at most the icing model's "
                               "t_model_max_min (10 min shipped; checked)"),
    "initial.gamma_deg": Range(-30.0, 30.0, "deg", "steady climb or descent"),
    "initial.bank_deg": Range(-80.0, 80.0, "deg", "steady turn: 80 deg is 5.8 g"),
    "params.mass_kg": AIRCRAFT_RANGES["mass.mass_kg"],
    "params.h_ice_min_m": Range(0.0, _H, "m", "below h_ice_max_m (with the icing file's value "
                                "for the one not given; checked)"),
    "params.h_ice_max_m": Range(0.0, _H, "m", "the atmosphere model's range"),
    "params.melt_rate": Range(0.0, 100.0, "min/min", "as the icing file's band.melt_rate"),
    "ice_protection.detector_mm": Range(0.0, 20.0, "mm", "accreted ice that trips the "
                                        "detector (auto anti-ice)", lo_open=True),
    "ice_protection.boots.period_s": Range(5.0, 3600.0, "s", "between inflations; 60-120 "
                                           "typical"),
    "ice_protection.boots.residual": Range(0.0, 1.0, "", "fraction of the ice left after an "
                                           "inflation"),
    "ice_protection.boots.first_s": Range(0.0, 1e6, "s", "first inflation (default: one "
                                          "period)"),
    "autopilot.gains.<group>.<gain>": Range(0.0, 100.0, "SI", "every shipped gain is positive "
                                            "and below 2; the laws carry the signs"),
    "autopilot.gains.altitude_speed.theta_limit_deg": Range(0.0, 45.0, "deg", "pitch-command "
                                                            "limit", lo_open=True),
    "autopilot.gains.yaw_damper.tau_washout_s": Range(0.1, 100.0, "s", "forward Euler needs "
                                                      "tau > dt/2"),
    "inputs[i].start_s": Range(0.0, 1e6, "s", "simulated time; after duration_s it never "
                               "starts (a warning)"),
    "inputs[i].at_ice_min": Range(0.0, 60.0, "min", "and at most the icing model's "
                                  "t_model_max_min (checked); unreachable in the run: a warning"),
    "inputs[i].duration_s": Range(0.0, 1e5, "s", "doublet, pulse, ramp length", lo_open=True),
    **{f"inputs[i].{k}": r for k, r in _AMP_RANGES.items()},
    "inputs[i].times_s[j]": Range(0.0, 1e6, "s", "relative to the start; increasing"),
    **{f"inputs[i].{k.replace('amplitude', 'values')}[j]": r for k, r in _AMP_RANGES.items()},
    "protection.margin_deg": Range(0.0, 10.0, "deg", "the limit sits this far below the "
                                   "reference stall angle"),
    "protection.gains.<gain>": Range(0.0, 100.0, "SI", "AlphaLimiter fields (shipped: "
                                     "k_alpha 2, ki_alpha 1, k_q 0.5, hold_below_deg 0.25); "
                                     "the law carries the signs"),
    "safety.stall_margin_deg": Range(-10.0, 30.0, "deg", "alpha beyond the stall angle"),
    "safety.max_rate_deg_s": Range(0.0, 1000.0, "deg/s", "body rates", lo_open=True),
    "safety.max_bank_deg": Range(0.0, 180.0, "deg", "bank-angle stop", lo_open=True),
    "safety.max_pitch_deg": Range(0.0, 90.0, "deg", "pitch-angle stop", lo_open=True),
    "safety.max_sideslip_deg": Range(0.0, 90.0, "deg", "sideslip stop", lo_open=True),
    "safety.min_altitude_m": Range(0.0, _H, "m", "ground contact"),
    "safety.min_speed_m_s": Range(0.0, 400.0, "m/s", "slowest speed"),
    # [wind], [turbulence], [gust], [engines], [[failures]], ... (casice.simulation.abnormal)
    **EXT_RANGES,
}


@dataclass(frozen=True)
class InitialCondition:
    """The trim point a run starts from (:func:`casice.trimming.api.trim` arguments, SI units).

    Attributes
    ----------
    altitude_m, speed_m_s : float
        Altitude [m] and true airspeed [m/s].
    t_ice_min : float
        Initial ice time [min] (also the trim's frozen ice time).
    maneuver : str
        "level" (with ``gamma_deg``: a steady climb or descent) or "turn" (at ``bank_deg``).
    gamma_deg, bank_deg : float
        Flight-path angle [deg] and velocity-bank angle [deg] of the trim.
    """

    altitude_m: float = 4450.0
    speed_m_s: float = 125.0
    t_ice_min: float = 0.0
    maneuver: str = "level"
    gamma_deg: float = 0.0
    bank_deg: float = 0.0


@dataclass(frozen=True)
class Autopilot:
    """Which controllers are engaged and their gain overrides (see
    :mod:`casice.simulation.controllers`).

    Attributes
    ----------
    altitude_hold, speed_hold, roll_hold, yaw_damper : bool
        Elevator on altitude/pitch, throttle on speed, ailerons on bank with rudder turn
        coordination, washed-out yaw-rate damper (off by default).
    gains : dict
        ``{"altitude_speed": {...}, "roll": {...}, "yaw_damper": {...}}`` field overrides.
    """

    altitude_hold: bool = False
    speed_hold: bool = False
    roll_hold: bool = False
    yaw_damper: bool = False
    gains: dict[str, dict[str, float]] = field(default_factory=dict)


#: Reference stall angles of the alpha limiter: "iced" follows the ice counter through the
#: model's stall table, "clean" is the clean stall angle, "off" has no limiter.
PROTECTION_MODES: tuple[str, ...] = ("off", "iced", "clean")


@dataclass(frozen=True)
class Protection:
    """Envelope protection: an angle-of-attack limiter in the closed loop
    (:class:`casice.simulation.controllers.AlphaLimiter`).

    Attributes
    ----------
    alpha_limiter : str
        One of :data:`PROTECTION_MODES`: the limit is the current iced stall angle ("iced"),
        the clean one ("clean"), each minus ``margin_deg``, or no limiter ("off", default).
    margin_deg : float
        Margin below the reference stall angle [deg] (default 2).
    gains : dict
        Overrides of the :class:`~casice.simulation.controllers.AlphaLimiter` fields.
    """

    alpha_limiter: str = "off"
    margin_deg: float = 2.0
    gains: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class PilotInput:
    """One pilot input: an increment added to a plant input or an autopilot reference.

    With ``tau = t - t_start`` (``t_start`` = ``start_s``, or the time the ice counter first
    reaches ``at_ice_min``):

    - step: ``a`` for ``tau >= 0``; pulse: ``a`` for ``0 <= tau < duration``;
    - doublet: ``+a`` over the first half of ``duration``, ``-a`` over the second half;
    - ramp: ``a * clip(tau / duration, 0, 1)``;
    - table: linear in ``times_s`` (relative to ``t_start``), 0 before the first, last held.

    Attributes
    ----------
    target : str
        One of :data:`INPUT_TARGETS` or :data:`REFERENCE_TARGETS`.
    shape : str
        One of :data:`SHAPES`.
    amplitude : float
        In SI: rad for surfaces and ``phi_ref``, fraction for throttles, m, m/s.
    start_s : float or None
        Start time [s] of simulated time.
    at_ice_min : float or None
        Start when the ice counter first reaches this value [min] (a latch state in the graph).
    duration_s : float
        Length [s] of doublet, pulse and ramp.
    times_s, values : tuple of float
        Table breakpoints [s] and values (SI) for ``shape = "table"``.
    """

    target: str
    shape: str
    amplitude: float = 0.0
    start_s: float | None = None
    at_ice_min: float | None = None
    duration_s: float = 0.0
    times_s: tuple[float, ...] = ()
    values: tuple[float, ...] = ()


@dataclass(frozen=True)
class Safety:
    """Limits that stop a run; the run is truncated at the first sample that breaks one.

    Attributes
    ----------
    stall_margin_deg : float
        Stop when alpha exceeds the current (ice-dependent) stall angle by more than this [deg].
    max_rate_deg_s : float
        Stop when |p|, |q| or |r| exceeds it [deg/s].
    max_bank_deg, max_pitch_deg, max_sideslip_deg : float
        Attitude and sideslip bounds [deg].
    min_altitude_m : float
        Ground contact [m].
    min_speed_m_s : float
        Stop below this true airspeed [m/s].
    """

    stall_margin_deg: float = 1.0
    max_rate_deg_s: float = 60.0
    max_bank_deg: float = 90.0
    max_pitch_deg: float = 60.0
    max_sideslip_deg: float = 20.0
    min_altitude_m: float = 0.0
    min_speed_m_s: float = 30.0


@dataclass(frozen=True)
class Scenario:
    """A complete flight scenario.

    Attributes
    ----------
    name, title, description : str
        File stem, a one-line title and what the run shows.
    duration_s : float
        Simulated time [s].
    dt_s : float
        Fixed RK4 step [s] (default 0.02, 50 Hz as the thesis; at most :data:`DT_MAX_S`).
    model : dict
        :func:`casice.build_model` keywords: aircraft, icing, control_icing, icing_model.
    initial : InitialCondition
    params : dict
        Overrides of the model parameters mass_kg, h_ice_min_m, h_ice_max_m, melt_rate.
    autopilot : Autopilot
    inputs : tuple of PilotInput
    safety : Safety
    linearize_every_s : float
        Online linearization interval [s]; 0 switches it off.
    ice_counter : str
        "live" (default: grows in the band, melts outside) or "frozen" (held at the initial
        ice time: the aircraft after exactly t minutes, for response comparisons).
    source : str
        The file it was read from ("" when built from a dict).
    ext : casice.simulation.abnormal.Extensions
        Disturbances, engine lag and abnormal conditions (the tables of
        :data:`casice.simulation.abnormal.EXT_TABLES`; all off by default).
    protection : Protection
        The alpha limiter (``[protection]``; off by default).
    ice_protection : casice.model.ice_protection.ProtectionSpec or None
        Anti-ice, detector and boots (``[ice_protection]``; anti-ice off, no boots by default).
        ``[weather]`` (a file name or the weather tables inline) goes into ``model["weather"]``.
    """

    name: str
    title: str
    duration_s: float
    dt_s: float = 0.02
    description: str = ""
    model: dict[str, Any] = field(default_factory=dict)
    initial: InitialCondition = field(default_factory=InitialCondition)
    params: dict[str, float] = field(default_factory=dict)
    autopilot: Autopilot = field(default_factory=Autopilot)
    inputs: tuple[PilotInput, ...] = ()
    safety: Safety = field(default_factory=Safety)
    linearize_every_s: float = 10.0
    ice_counter: str = "live"
    source: str = ""
    ext: Extensions = field(default_factory=Extensions)
    protection: Protection = field(default_factory=Protection)
    ice_protection: Any = None

    @property
    def n_steps(self) -> int:
        """Number of fixed steps: ``round(duration_s / dt_s)``."""
        return int(round(self.duration_s / self.dt_s))


# --------------------------------------------------------------------------- loading
def _scenario_dir() -> Path:
    return Path(str(resources.files("casice") / "data" / "scenarios"))


def available_scenarios() -> list[str]:
    """Names of the shipped scenarios (files in ``casice/data/scenarios``)."""
    return sorted(p.stem for p in _scenario_dir().glob("*.toml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a shipped scenario by name, or a scenario file by path.

    Raises
    ------
    ScenarioError
        Unknown name, unreadable file (missing, a directory, not UTF-8, empty, not TOML),
        unknown key (with a suggestion) or a bad value (one line naming it).

    Warns
    -----
    ScenarioWarning
        An input that cannot fire within the run (see :func:`parse_scenario`).
    """
    path = locate(name_or_path, _scenario_dir(), "scenario", ScenarioError)
    return parse_scenario(read_toml(path, ScenarioError), name=path.stem, source=str(path))


_MODEL_KEYS = ("aircraft", "icing", "control_icing", "icing_model")
_PARAM_KEYS = ("mass_kg", "h_ice_min_m", "h_ice_max_m", "melt_rate")
_GAIN_GROUPS = ("altitude_speed", "roll", "yaw_damper")


def _gain_fields() -> dict[str, tuple[str, ...]]:
    from dataclasses import fields

    from .controllers import AltitudeSpeedHold, RollAttitudeHold, YawDamper

    return {g: tuple(f.name for f in fields(c)) for g, c in
            zip(_GAIN_GROUPS, (AltitudeSpeedHold, RollAttitudeHold, YawDamper), strict=True)}


def parse_scenario(data: dict[str, Any], name: str = "scenario", source: str = "") -> Scenario:
    """Validate a scenario given as a dict (the parsed TOML) and build the :class:`Scenario`.

    Every numeric key must be finite and within :data:`RANGES`; besides, ``duration_s`` must be
    a whole number of steps ``dt_s`` and at most :data:`MAX_STEPS` of them, ice-time values
    (``initial.t_ice_min``, ``at_ice_min``) at most the icing model's ``t_model_max_min``, and
    the icing band (``params.h_ice_min_m``/``h_ice_max_m``, else the icing file's) non-empty.

    Raises
    ------
    ScenarioError
        The first problem, on one line naming the file (``source`` or ``name``) and the key.

    Warns
    -----
    ScenarioWarning
        An input that cannot fire within the run: ``start_s`` after ``duration_s``, or an
        ``at_ice_min`` the counter cannot reach (it grows by at most 1 min per minute from
        ``initial.t_ice_min``, and not at all when frozen) or is already past at the start.
    """
    src = source or name
    R = RANGES
    top = Table(data, src, "", ScenarioError)
    top.only(("title", "description", "duration_s", "dt_s", "linearize_every_s", "ice_counter",
              "model", "initial", "params", "autopilot", "inputs", "safety", "protection",
              "weather", "ice_protection", *EXT_TABLES))
    title = top.text("title", name)
    description = top.text("description", "")
    duration = top.num("duration_s", R["duration_s"])
    dt = top.num("dt_s", R["dt_s"], 0.02)
    if dt > duration:
        raise top.fail_value("dt_s", f"at most duration_s = {duration:g} s")
    steps = duration / dt
    if steps > MAX_STEPS + 0.5:
        raise top.fail("duration_s", f"= {duration:g} s at dt_s = {dt:g} s would take "
                                     f"{steps:.4g} steps, more than {MAX_STEPS} (about 0.8 kB "
                                     "of results per step)")
    n = round(steps)
    if abs(n * dt - duration) > 1e-9 * duration:
        lo, hi = math.floor(steps) * dt, math.ceil(steps) * dt
        raise top.fail("duration_s", f"= {duration:g} s is not a whole number of steps dt_s = "
                                     f"{dt:g} s ({steps:.6g} steps); use {lo:.10g} s or "
                                     f"{hi:.10g} s")
    every = top.num("linearize_every_s", R["linearize_every_s"], 10.0)
    if 0 < every < dt:
        raise top.fail_value("linearize_every_s", f"0 (off) or at least dt_s = {dt:g} s")
    ice_counter = top.text("ice_counter", "live", ("live", "frozen"))

    mr = top.sub("model", required=False)
    mr.only(_MODEL_KEYS)
    model: dict[str, Any] = {}
    for k in ("aircraft", "icing_model"):
        if mr.has(k):
            model[k] = mr.text(k)
    if mr.has("icing"):
        model["icing"] = mr.text("icing", choices=tuple(PRESETS))
    if mr.has("control_icing"):
        model["control_icing"] = mr.flag("control_icing")
    try:
        icing = load_icing_params(model.get("icing_model", "cunningham2012"))
    except IcingDataError as exc:
        raise mr.fail("icing_model", f"names an icing model that cannot be used: {exc}"
                      ) from None
    t_max = icing.t_model_max_min
    if top.has("weather"):
        model["weather"] = _parse_weather_table(top.sub("weather"), src)
    ice_prot = _parse_ice_protection(top.sub("ice_protection", required=False))
    if ice_prot.anti_ice == "on":
        model["anti_ice"] = True

    ir = top.sub("initial", required=False)
    ir.only(("altitude_m", "speed_m_s", "t_ice_min", "maneuver", "gamma_deg", "bank_deg"))
    man = ir.text("maneuver", "level", ("level", "turn"))
    t_ice0 = ir.num("t_ice_min", R["initial.t_ice_min"], 0.0)
    if t_ice0 > t_max:
        raise ir.fail_value("t_ice_min", f"at most the icing model's t_model_max_min = "
                                         f"{t_max:g} min")
    initial = InitialCondition(
        altitude_m=ir.num("altitude_m", R["initial.altitude_m"], 4450.0),
        speed_m_s=ir.num("speed_m_s", R["initial.speed_m_s"], 125.0),
        t_ice_min=t_ice0,
        maneuver=man,
        gamma_deg=ir.num("gamma_deg", R["initial.gamma_deg"], 0.0),
        bank_deg=ir.num("bank_deg", R["initial.bank_deg"], 30.0 if man == "turn" else 0.0),
    )
    if man == "level" and initial.bank_deg != 0.0:
        raise ir.fail_value("bank_deg", "0 unless maneuver = \"turn\"")

    pr = top.sub("params", required=False)
    pr.only(_PARAM_KEYS)
    params = {k: pr.num(k, R[f"params.{k}"]) for k in _PARAM_KEYS if pr.has(k)}
    h_lo = params.get("h_ice_min_m", icing.h_min_m)
    h_hi = params.get("h_ice_max_m", icing.h_max_m)
    if not h_lo < h_hi:
        k = "h_ice_min_m" if pr.has("h_ice_min_m") else "h_ice_max_m"
        raise pr.fail(k, f"gives an empty icing band: h_ice_min_m = {h_lo:g} m must be below "
                         f"h_ice_max_m = {h_hi:g} m")

    ar = top.sub("autopilot", required=False)
    ar.only(("altitude_hold", "speed_hold", "roll_hold", "yaw_damper", "gains"))
    gr = ar.sub("gains", required=False)
    gr.only(_GAIN_GROUPS)
    allowed = _gain_fields()
    gains: dict[str, dict[str, float]] = {}
    for g in gr:
        r = gr.sub(g)
        r.only(allowed[g])
        gains[g] = {k: r.num(k, R.get(f"autopilot.gains.{g}.{k}",
                                      R["autopilot.gains.<group>.<gain>"])) for k in r}
    autopilot = Autopilot(
        altitude_hold=ar.flag("altitude_hold", False), speed_hold=ar.flag("speed_hold", False),
        roll_hold=ar.flag("roll_hold", False), yaw_damper=ar.flag("yaw_damper", False),
        gains=gains,
    )

    inputs = tuple(_parse_input(t) for t in top.array("inputs"))
    t_reach = t_ice0 if ice_counter == "frozen" else t_ice0 + duration / 60.0
    for i, pi in enumerate(inputs):
        where = f"{src}: key 'inputs[{i}]"
        if pi.start_s is not None and pi.start_s > duration:
            warnings.warn(f"{where}.start_s' = {pi.start_s:g} s is after the end of the run "
                          f"(duration_s = {duration:g} s): the input never starts",
                          ScenarioWarning, stacklevel=2)
        if pi.at_ice_min is None:
            continue
        if pi.at_ice_min > t_max:
            raise ScenarioError(f"{where}.at_ice_min' must be at most the icing model's "
                                f"t_model_max_min = {t_max:g} min, got {pi.at_ice_min:g}")
        if pi.at_ice_min > t_reach + 1e-9:
            how = ("the counter is frozen at" if ice_counter == "frozen" else
                   "the counter reaches at most")
            warnings.warn(f"{where}.at_ice_min' = {pi.at_ice_min:g} min is unreachable: {how} "
                          f"{t_reach:.4g} min in this run (initial.t_ice_min = {t_ice0:g}, "
                          f"duration_s = {duration:g}); the input never fires",
                          ScenarioWarning, stacklevel=2)
        elif pi.at_ice_min < t_ice0:
            warnings.warn(f"{where}.at_ice_min' = {pi.at_ice_min:g} min is below "
                          f"initial.t_ice_min = {t_ice0:g} min: the input fires at t = 0",
                          ScenarioWarning, stacklevel=2)

    sr = top.sub("safety", required=False)
    defaults = Safety()
    sr.only(tuple(defaults.__dataclass_fields__))
    safety = Safety(**{k: sr.num(k, R[f"safety.{k}"], getattr(defaults, k))
                       for k in defaults.__dataclass_fields__})

    ext = parse_extensions(top, duration_s=duration, t_ice0=t_ice0, t_reach=t_reach, t_max=t_max,
                           warn_category=ScenarioWarning)

    return Scenario(
        name=name, title=title, duration_s=duration, dt_s=dt,
        description=description, model=model, initial=initial, params=params,
        autopilot=autopilot, inputs=inputs, safety=safety,
        linearize_every_s=every, ice_counter=ice_counter, source=source, ext=ext,
        protection=_parse_protection(top.sub("protection", required=False)),
        ice_protection=ice_prot,
    )


def _parse_weather_table(t: Table, src: str) -> Any:
    """``[weather]``: ``file = "<shipped name or path>"``, or the weather file's tables inline."""
    from ..model.weather import WeatherDataError, load_weather, parse_weather

    if t.has("file"):
        t.only(("file",), hint="(give either file or the tables of a weather file)")
        try:
            return load_weather(t.text("file"))
        except WeatherDataError as exc:
            raise t.fail("file", f"names a weather that cannot be used: {exc}") from None
    try:
        return parse_weather(t.data, f"{src}: [weather]", "weather")
    except WeatherDataError as exc:
        raise ScenarioError(str(exc)) from None


def _parse_ice_protection(t: Table) -> Any:
    """``[ice_protection]``: anti_ice, detector_mm and an optional ``[ice_protection.boots]``."""
    from ..model.ice_protection import ANTI_ICE_MODES, BootSpec, ProtectionSpec

    R = RANGES
    t.only(("anti_ice", "detector_mm", "boots"))
    boots = None
    if t.has("boots"):
        b = t.sub("boots")
        b.only(("period_s", "residual", "failed", "first_s"))
        boots = BootSpec(b.num("period_s", R["ice_protection.boots.period_s"], 60.0),
                         b.num("residual", R["ice_protection.boots.residual"], 0.2),
                         b.flag("failed", False),
                         b.opt_num("first_s", R["ice_protection.boots.first_s"]))
    return ProtectionSpec(t.text("anti_ice", "off", ANTI_ICE_MODES),
                          t.num("detector_mm", R["ice_protection.detector_mm"], 0.5), boots)


def _parse_protection(t: Table) -> Protection:
    from dataclasses import fields

    from .controllers import AlphaLimiter

    t.only(("alpha_limiter", "margin_deg", "gains"))
    mode = t.text("alpha_limiter", "off", PROTECTION_MODES)
    margin = t.num("margin_deg", RANGES["protection.margin_deg"], 2.0)
    g = t.sub("gains", required=False)
    g.only(tuple(f.name for f in fields(AlphaLimiter)))
    gains = {k: g.num(k, RANGES["protection.gains.<gain>"]) for k in g}
    return Protection(mode, margin, gains)


def _parse_input(r: Table) -> PilotInput:
    R = RANGES
    target = r.text("target", choices=INPUT_TARGETS + REFERENCE_TARGETS)
    shape = r.text("shape", choices=SHAPES)
    amp_key, val_key = _AMPLITUDE_KEY[target], _VALUES_KEY[target]
    keys = {"target", "shape", "start_s", "at_ice_min"}
    keys |= {"times_s", val_key} if shape == "table" else {amp_key}
    if shape in ("doublet", "pulse", "ramp"):
        keys.add("duration_s")
    hint = (f"; target '{target}' with shape '{shape}' takes "
            f"'{val_key if shape == 'table' else amp_key}'")
    odd = [k for k in r if k not in keys and k.startswith(("amplitude", "values"))]
    r.only(sorted(keys), hint if odd else "")
    start = r.opt_num("start_s", R["inputs[i].start_s"])
    at_ice = r.opt_num("at_ice_min", R["inputs[i].at_ice_min"])
    if (start is None) == (at_ice is None):
        raise r.error(f"{r.file}: key '{r.key}' needs exactly one of start_s or at_ice_min, "
                      f"got {'both' if start is not None else 'neither'}")
    scale = math.pi / 180.0 if amp_key.endswith("_deg") else 1.0
    if shape == "table":
        times = r.nums("times_s", R["inputs[i].times_s[j]"], max_len=10_000, increasing=True)
        vals = r.nums(val_key, R[f"inputs[i].{val_key}[j]"], length=len(times))
        return PilotInput(target, shape, 0.0, start, at_ice, 0.0, times,
                          tuple(v * scale for v in vals))
    amp = r.num(amp_key, R[f"inputs[i].{amp_key}"])
    dur = (r.num("duration_s", R["inputs[i].duration_s"])
           if shape in ("doublet", "pulse", "ramp") else 0.0)
    return PilotInput(target, shape, amp * scale, start, at_ice, dur)
