"""Engines, abnormal conditions and the scenario tables that switch them and the disturbances on.

The specification classes here are plain data: :mod:`casice.simulation.simext` turns them into
closed-loop
states and equations, :func:`parse_extensions` reads them from a scenario file.

Engine lag (``[engines]``)
--------------------------
Each engine's thrust fraction ``T_i`` follows its throttle command with a first-order lag,
``dT_i/dt = (thr_i - T_i) / tau``, ``tau = tau_up_s`` while spooling up and ``tau_down_s``
while spooling down; the model's thrust is ``T_i`` times the maximum thrust at the flight
condition, so a trim (``T_i = thr_i``) is unchanged. No source gives the Citation II's
JT15D-4 spool times; the defaults are **assumptions**: ``tau_up_s = 5 / ln 20 = 1.67 s`` is
the first-order lag that reaches 95 % of a step in 5 s, the longest 14 CFR 33.73(b) allows
from flight idle to 95 % of takeoff thrust (an upper bound for a large step; small steps near
cruise are faster); ``tau_down_s`` is taken equal. A failed engine spools down with
``tau_down_s``.

Failures (``[[failures]]``)
---------------------------
Each fires once, at ``start_s``, when the ice counter first reaches ``at_ice_min``, or (any
failure, and only so with ``trigger = "external"``) when the real-time loop triggers it by name;
a latch state holds the time it fired.

- ``surface_jam``: a surface (``de_L``, ``de_R``, ``da_L``, ``da_R``, ``dr``, or ``de``/``da``
  for both halves) stuck at its deflection when it fired (``current``, the thesis's "control
  surface lockage") or at ``deflection_deg``. The model's elevator acts through the mean of the
  two halves (and the ailerons through half their difference), so one jammed elevator half
  leaves the other to trim with twice the travel; no rolling moment of a split elevator is
  modelled.
- ``engine_out``: the ``left`` or ``right`` engine's command goes to zero; its thrust spools
  down with ``tau_down_s`` (the engine lag is on in a run with an engine failure). No
  windmilling drag is modelled.
- ``sensor``: the ``alpha`` vane or the ``airspeed`` (pitot) reading gets a ``bias``
  (``bias_deg``, ``bias_m_s``) or is ``stuck`` at its reading when it fired. The autopilots and
  the ice detector fly on the sensed values; the aerodynamics on the true ones.

Ice mass (``[ice_mass]``)
-------------------------
Ice adds mass ``m_ice = kg_per_min * t_ice`` (the ice counter, so it melts with it) and moves
the c.g. to ``dx = -m_ice x_ice / (m + m_ice)`` aft of the clean one; the model has no c.g.
parameter, so the shift enters :attr:`casice.model.symbolic_model.Model.f_dist` as the moment of the
aerodynamic force about the moved reference (``M += -dx F_z``, ``N += dx F_y``); the inertia
scales with the mass (radii of gyration kept). Default numbers, **assumptions** stated with their
arithmetic: accretion ``LWC * V * E * A = 0.5e-3 kg/m^3 * 125 m/s * 0.5 * 5.2 m^2 = 0.16 kg/s``,
about ``10 kg/min`` (14 CFR 25 appendix C continuous-maximum liquid water content 0.5 g/m^3,
collection efficiency 0.5, projected leading-edge area: wing 15.9 m span x 0.27 m thickness
= 4.3 m^2, horizontal tail 0.9 m^2); centroid ``x_ice_m = -0.7 m`` (83 % on the wing leading
edge 0.56 m ahead of the c.g., 17 % on the tail leading edge 7 m aft). After 5 min: 50 kg, the
c.g. 6 mm aft, small beside the aerodynamic effects.

Ice detector (``[ice_detector]``)
---------------------------------
A performance-based detector in the spirit of the "smart icing system" (Bragg et al.): the lift
coefficient the aircraft produces, ``CL_meas = n_z m g / (qbar_sensed S)``, over the clean lift
the aircraft file predicts at the sensed angle of attack, ``CL_a (alpha_sensed - alpha_0) +
CL_de de``; the ratio is low-passed (``tau_s``) and the detector latches when it falls below
``1 - threshold`` (defaults 0.03 and 5 s, assumptions: at 4450 m and 125 m/s the clean ratio
stays within 0.3 % of 1 and the iced one falls about 1.6 % per minute of ice, so it trips at
1.95 min; the body-axis normal force contains a little drag, which grows with the ice and slows
the fall). In turbulence the load factor's scatter can trip it falsely; with a biased vane it
reports ice early or late (the point of the sensor failures).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

from ..io.tomlio import Range, Table
from .disturbances import (
    FIG7_SIGMA_FT_S,
    GUST_NAMES,
    INTENSITIES,
    GustSpec,
    TurbulenceSpec,
    WindSpec,
)

__all__ = [
    "EXT_RANGES",
    "EXT_TABLES",
    "FAILURE_KINDS",
    "JAM_SURFACES",
    "EngineSpec",
    "Extensions",
    "FailureSpec",
    "IceDetectorSpec",
    "IceMassSpec",
    "failure_overlap",
    "parse_extensions",
]

#: Scenario tables this module reads.
EXT_TABLES: tuple[str, ...] = ("wind", "turbulence", "gust", "engines", "failures", "ice_mass",
                               "ice_detector")
#: Failure kinds of ``[[failures]]``.
FAILURE_KINDS: tuple[str, ...] = ("surface_jam", "engine_out", "sensor")
#: Surfaces a ``surface_jam`` can name (``de``, ``da``: both halves).
JAM_SURFACES: tuple[str, ...] = ("de_L", "de_R", "da_L", "da_R", "dr", "de", "da")

_TAU_DEFAULT_S = 5.0 / math.log(20.0)

#: Ranges of the numeric keys of the extension tables.
EXT_RANGES: dict[str, Range] = {
    "wind.speed_m_s": Range(0.0, 100.0, "m/s", "horizontal wind at h_ref_m"),
    "wind.from_deg": Range(-360.0, 360.0, "deg", "direction the wind blows from"),
    "wind.shear_m_s_per_m": Range(-0.1, 0.1, "(m/s)/m", "speed change per metre of altitude"),
    "wind.h_ref_m": Range(0.0, 20000.0, "m", "altitude of speed_m_s"),
    "wind.vertical_m_s": Range(-30.0, 30.0, "m/s", "steady vertical wind, up positive"),
    "turbulence.seed": Range(0.0, 2.0**62, "", "whole number"),
    "turbulence.sigma_m_s": Range(0.0, 30.0, "m/s", "RMS override of all three components"),
    "gust.u_m_s": Range(-50.0, 50.0, "m/s", "peak body-axis gust"),
    "gust.v_m_s": Range(-50.0, 50.0, "m/s", "peak body-axis gust"),
    "gust.w_m_s": Range(-50.0, 50.0, "m/s", "peak body-axis gust (down positive)"),
    "gust.length_m": Range(1.0, 10000.0, "m", "build-up distance d_m"),
    "gust.hold_m": Range(0.0, 100000.0, "m", "distance at the peak"),
    "gust.start_s": Range(0.0, 1e6, "s", "start time"),
    "gust.at_ice_min": Range(0.0, 60.0, "min", "start at this ice time"),
    "engines.tau_up_s": Range(0.05, 60.0, "s", "spool-up time constant"),
    "engines.tau_down_s": Range(0.05, 60.0, "s", "spool-down time constant"),
    "failures[i].start_s": Range(0.0, 1e6, "s", "time it fires"),
    "failures[i].at_ice_min": Range(0.0, 60.0, "min", "ice time it fires at"),
    "failures[i].deflection_deg": Range(-90.0, 90.0, "deg", "jammed deflection"),
    "failures[i].bias_deg": Range(-30.0, 30.0, "deg", "alpha-vane bias"),
    "failures[i].bias_m_s": Range(-100.0, 100.0, "m/s", "airspeed bias"),
    "ice_mass.kg_per_min": Range(0.0, 1000.0, "kg/min", "accretion rate"),
    "ice_mass.x_ice_m": Range(-30.0, 30.0, "m", "ice centroid ahead of the clean c.g."),
    "ice_detector.threshold": Range(0.0, 1.0, "", "lift deficit that trips it", lo_open=True),
    "ice_detector.tau_s": Range(0.0, 100.0, "s", "low-pass time constant", lo_open=True),
}


@dataclass(frozen=True)
class EngineSpec:
    """First-order thrust lag (see the module text).

    Attributes
    ----------
    lag : bool
        Lag on.
    tau_up_s, tau_down_s : float
        Spool-up and spool-down time constants [s] (assumptions: 1.67 s both).
    """

    lag: bool = True
    tau_up_s: float = _TAU_DEFAULT_S
    tau_down_s: float = _TAU_DEFAULT_S


@dataclass(frozen=True)
class FailureSpec:
    """One abnormal condition (see the module text).

    Attributes
    ----------
    kind : str
        One of :data:`FAILURE_KINDS`.
    target : str
        Surface (:data:`JAM_SURFACES`), engine ("left", "right") or sensor ("alpha",
        "airspeed").
    name : str
        Name for the real-time trigger and the reports (default ``kind:target``).
    start_s, at_ice_min : float or None
        When it fires (at most one; neither: only an external trigger fires it).
    deflection_rad : float or None
        Jammed deflection [rad]; None: the deflection when it fires.
    mode : str
        Sensor failure "bias" or "stuck".
    bias : float
        Sensor bias [rad for alpha, m/s for airspeed].
    """

    kind: str
    target: str
    name: str = ""
    start_s: float | None = None
    at_ice_min: float | None = None
    deflection_rad: float | None = None
    mode: str = "bias"
    bias: float = 0.0

    @property
    def label(self) -> str:
        """``name`` or ``kind:target``."""
        return self.name or f"{self.kind}:{self.target}"

    def describe(self) -> str:
        """One phrase: what fails and when."""
        when = (f"at t = {self.start_s:g} s" if self.start_s is not None else
                f"at {self.at_ice_min:g} min of ice" if self.at_ice_min is not None else
                "on an external trigger")
        if self.kind == "surface_jam":
            what = (f"{self.target} jammed at " + ("its current deflection"
                    if self.deflection_rad is None else
                    f"{math.degrees(self.deflection_rad):g} deg"))
        elif self.kind == "engine_out":
            what = f"{self.target} engine failure"
        else:
            unit = "deg" if self.target == "alpha" else "m/s"
            val = math.degrees(self.bias) if self.target == "alpha" else self.bias
            what = (f"{self.target} sensor stuck" if self.mode == "stuck" else
                    f"{self.target} sensor bias {val:+g} {unit}")
        return f"{what} {when}"


@dataclass(frozen=True)
class IceMassSpec:
    """Ice mass and c.g. shift growing with the ice counter (see the module text).

    Attributes
    ----------
    kg_per_min : float
        Accretion rate [kg/min] (assumption: 10).
    x_ice_m : float
        Ice centroid ahead of the clean c.g. along body x [m] (assumption: -0.7, aft).
    """

    kg_per_min: float = 10.0
    x_ice_m: float = -0.7


@dataclass(frozen=True)
class IceDetectorSpec:
    """Performance-based ice detector (see the module text).

    Attributes
    ----------
    threshold : float
        Lift deficit ``1 - CL_meas / CL_clean`` that trips it [-].
    tau_s : float
        Low-pass time constant of the ratio [s].
    """

    threshold: float = 0.03
    tau_s: float = 5.0


@dataclass(frozen=True)
class Extensions:
    """The disturbance and abnormal-condition tables of a scenario (all off by default).

    Attributes
    ----------
    wind, turbulence, gust : spec or None
    engines : EngineSpec or None
    failures : tuple of FailureSpec
    ice_mass : IceMassSpec or None
    ice_detector : IceDetectorSpec or None
    """

    wind: WindSpec | None = None
    turbulence: TurbulenceSpec | None = None
    gust: GustSpec | None = None
    engines: EngineSpec | None = None
    failures: tuple[FailureSpec, ...] = field(default_factory=tuple)
    ice_mass: IceMassSpec | None = None
    ice_detector: IceDetectorSpec | None = None

    @property
    def active(self) -> bool:
        """True if anything is switched on."""
        return any(v is not None for v in (self.wind, self.turbulence, self.gust, self.engines,
                                           self.ice_mass, self.ice_detector)) or bool(
            self.failures)

    @property
    def engine_lag(self) -> EngineSpec | None:
        """The lag in effect: ``engines`` if its lag is on, else the default lag when an engine
        can fail (the spool-down needs it), else None."""
        if self.engines is not None and self.engines.lag:
            return self.engines
        if any(f.kind == "engine_out" for f in self.failures):
            e = self.engines or EngineSpec()
            return EngineSpec(True, e.tau_up_s, e.tau_down_s)
        return None

    def describe(self) -> list[str]:
        """One phrase per thing switched on."""
        out = []
        if self.wind is not None:
            w = self.wind
            s = f"wind {w.speed_m_s:g} m/s from {w.from_deg:g} deg"
            if w.shear_m_s_per_m:
                s += f", shear {w.shear_m_s_per_m:g} (m/s)/m"
            out.append(s)
        if self.turbulence is not None:
            t = self.turbulence
            name = t.intensity if t.probability is None else f"exceedance {t.probability}"
            out.append(f"Dryden turbulence ({name if t.sigma_m_s is None else 'custom'}, "
                       f"seed {t.seed})")
        if self.gust is not None:
            out.append("a discrete 1-cosine gust")
        lag = self.engine_lag
        if lag is not None:
            out.append(f"engine lag (tau {lag.tau_up_s:.2f} s up, {lag.tau_down_s:.2f} s down)")
        out += [f.describe() for f in self.failures]
        if self.ice_mass is not None:
            out.append(f"ice mass {self.ice_mass.kg_per_min:g} kg/min")
        if self.ice_detector is not None:
            out.append("ice detector")
        return out


# --------------------------------------------------------------------------- parsing
def _when(r: Table, prefix: str, t_max: float, required: bool, extra_ok: bool = False
          ) -> tuple[float | None, float | None]:
    R = EXT_RANGES
    start = r.opt_num("start_s", R[f"{prefix}.start_s"])
    at_ice = r.opt_num("at_ice_min", R[f"{prefix}.at_ice_min"])
    if start is not None and at_ice is not None:
        raise r.fail("start_s", f"and '{r.path('at_ice_min')}' are both given; give one")
    if required and start is None and at_ice is None and not extra_ok:
        raise r.error(f"{r.file}: key '{r.key}' needs one of start_s or at_ice_min")
    if at_ice is not None and at_ice > t_max:
        raise r.fail_value("at_ice_min", f"at most the icing model's t_model_max_min = "
                                         f"{t_max:g} min")
    return start, at_ice


def parse_extensions(top: Table, *, duration_s: float, t_ice0: float, t_reach: float,
                     t_max: float, warn_category: type[Warning] = UserWarning) -> Extensions:
    """Read the tables of :data:`EXT_TABLES` from a scenario's top-level table.

    Parameters
    ----------
    top : Table
        The scenario file's top level.
    duration_s, t_ice0, t_reach, t_max : float
        Run length [s], initial and largest reachable ice time [min], the icing model's
        ``t_model_max_min`` (for the checks and warnings of triggers).
    warn_category : Warning subclass
        Category of the warnings about triggers that cannot fire.

    Raises
    ------
    DataFileError
        (the loader's subclass) A bad key or value, on one line naming it.
    """
    R = EXT_RANGES
    wind = turb = gust = engines = ice_mass = detector = None
    if top.has("wind"):
        r = top.sub("wind")
        r.only(("speed_m_s", "from_deg", "shear_m_s_per_m", "h_ref_m", "vertical_m_s"))
        wind = WindSpec(r.num("speed_m_s", R["wind.speed_m_s"], 0.0),
                        r.num("from_deg", R["wind.from_deg"], 0.0),
                        r.num("shear_m_s_per_m", R["wind.shear_m_s_per_m"], 0.0),
                        r.opt_num("h_ref_m", R["wind.h_ref_m"]),
                        r.num("vertical_m_s", R["wind.vertical_m_s"], 0.0))
    if top.has("turbulence"):
        r = top.sub("turbulence")
        r.only(("intensity", "seed", "sigma_m_s", "components", "probability"))
        comps: tuple[str, ...] = GUST_NAMES
        if r.has("components"):
            raw = r.items("components", what="a list of gust names")
            for i, c in enumerate(raw):
                if c not in GUST_NAMES:
                    raise r.fail(f"components[{i}]", f"must be one of {', '.join(GUST_NAMES)}, "
                                                     f"got {c!r}")
            comps = tuple(raw)
        turb = TurbulenceSpec(r.text("intensity", "moderate", tuple(INTENSITIES)),
                              int(r.num("seed", R["turbulence.seed"], 1, integer=True)),
                              r.opt_num("sigma_m_s", R["turbulence.sigma_m_s"]), comps,
                              r.text("probability", None, tuple(FIG7_SIGMA_FT_S)))
    if top.has("gust"):
        r = top.sub("gust")
        r.only(("u_m_s", "v_m_s", "w_m_s", "length_m", "hold_m", "returns", "start_s",
                "at_ice_min"))
        start, at_ice = _when(r, "gust", t_max, True)
        gust = GustSpec(r.num("u_m_s", R["gust.u_m_s"], 0.0), r.num("v_m_s", R["gust.v_m_s"], 0.0),
                        r.num("w_m_s", R["gust.w_m_s"], 0.0),
                        r.num("length_m", R["gust.length_m"], 100.0),
                        r.num("hold_m", R["gust.hold_m"], 0.0), r.flag("returns", True),
                        start, at_ice)
    if top.has("engines"):
        r = top.sub("engines")
        r.only(("lag", "tau_up_s", "tau_down_s"))
        engines = EngineSpec(r.flag("lag", True),
                             r.num("tau_up_s", R["engines.tau_up_s"], _TAU_DEFAULT_S),
                             r.num("tau_down_s", R["engines.tau_down_s"], _TAU_DEFAULT_S))
    failures = []
    for r in top.array("failures"):
        failures.append(_parse_failure(r, t_max))
    names = [f.label for f in failures]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise top.fail(f"failures[{i}]", f"repeats the failure name {n!r}; give each a "
                                             "distinct 'name'")
    for j, f in enumerate(failures):
        for i, g in enumerate(failures[:j]):
            if _same_moment(f, g) and failure_overlap(f, g):
                raise top.fail(f"failures[{j}]", f"fails {failure_overlap(f, g)} at the same "
                               f"moment as failures[{i}] ({g.label}): one of the two would be "
                               "ignored; remove one or give them different times")
    if top.has("ice_mass"):
        r = top.sub("ice_mass")
        r.only(("kg_per_min", "x_ice_m"))
        ice_mass = IceMassSpec(r.num("kg_per_min", R["ice_mass.kg_per_min"], 10.0),
                               r.num("x_ice_m", R["ice_mass.x_ice_m"], -0.7))
    if top.has("ice_detector"):
        r = top.sub("ice_detector")
        r.only(("threshold", "tau_s"))
        detector = IceDetectorSpec(r.num("threshold", R["ice_detector.threshold"], 0.03),
                                   r.num("tau_s", R["ice_detector.tau_s"], 5.0))
    for i, f in enumerate([*failures, *([gust] if gust is not None else [])]):
        where = f"{top.file}: key '" + (f"failures[{i}]" if i < len(failures) else "gust")
        if f.start_s is not None and f.start_s > duration_s:
            warnings.warn(f"{where}.start_s' = {f.start_s:g} s is after the end of the run "
                          f"(duration_s = {duration_s:g} s): it never fires", warn_category,
                          stacklevel=3)
        if f.at_ice_min is not None and f.at_ice_min > t_reach + 1e-9:
            warnings.warn(f"{where}.at_ice_min' = {f.at_ice_min:g} min is unreachable: the "
                          f"counter reaches at most {t_reach:.4g} min in this run; it never "
                          "fires", warn_category, stacklevel=3)
    return Extensions(wind, turb, gust, engines, tuple(failures), ice_mass, detector)


def _physical(f: FailureSpec) -> set[str]:
    """What a failure acts on: jammed surface halves (``de`` is both elevator halves), an
    engine, a sensor."""
    if f.kind == "surface_jam":
        return {f"surface {s}" for s in ({"de": ("de_L", "de_R"), "da": ("da_L", "da_R")}
                                         .get(f.target, (f.target,)))}
    return {f"{'engine' if f.kind == 'engine_out' else 'sensor'} {f.target}"}


def failure_overlap(f: FailureSpec, g: FailureSpec) -> str:
    """What two failures both act on ('' when nothing): the same surface half, engine or
    sensor."""
    return ", ".join(sorted(_physical(f) & _physical(g)))


def _same_moment(f: FailureSpec, g: FailureSpec) -> bool:
    """Both scheduled to fire at the same simulated time or the same ice time."""
    return ((f.start_s is not None and f.start_s == g.start_s)
            or (f.at_ice_min is not None and f.at_ice_min == g.at_ice_min))


def _parse_failure(r: Table, t_max: float) -> FailureSpec:
    R = EXT_RANGES
    kind = r.text("kind", choices=FAILURE_KINDS)
    common = ["kind", "name", "start_s", "at_ice_min", "trigger"]
    keys = {"surface_jam": ["surface", "deflection_deg"], "engine_out": ["engine"],
            "sensor": ["sensor", "mode", "bias_deg", "bias_m_s"]}[kind]
    r.only(common + keys, f"; kind '{kind}' takes {', '.join(keys)}")
    trigger = r.text("trigger", "scheduled", ("scheduled", "external"))
    start, at_ice = _when(r, "failures[i]", t_max, trigger == "scheduled")
    if trigger == "external" and (start is not None or at_ice is not None):
        raise r.fail("trigger", "= \"external\" takes no start_s or at_ice_min")
    name = r.text("name", "", max_len=100)
    if kind == "surface_jam":
        target = r.text("surface", choices=JAM_SURFACES)
        d = r.opt_num("deflection_deg", R["failures[i].deflection_deg"])
        return FailureSpec(kind, target, name, start, at_ice,
                           None if d is None else math.radians(d))
    if kind == "engine_out":
        return FailureSpec(kind, r.text("engine", choices=("left", "right")), name, start,
                           at_ice)
    target = r.text("sensor", choices=("alpha", "airspeed"))
    mode = r.text("mode", "bias", ("bias", "stuck"))
    key = "bias_deg" if target == "alpha" else "bias_m_s"
    other = "bias_m_s" if target == "alpha" else "bias_deg"
    if r.has(other):
        raise r.fail(other, f"does not apply to the {target} sensor; use '{key}'")
    bias = 0.0
    if mode == "bias":
        bias = r.num(key, R[f"failures[i].{key}"],
                     why_missing=f"a bias failure of the {target} sensor needs it")
        if target == "alpha":
            bias = math.radians(bias)
    elif r.has(key):
        raise r.fail(key, "does not apply to a stuck sensor")
    return FailureSpec(kind, target, name, start, at_ice, None, mode, bias)
