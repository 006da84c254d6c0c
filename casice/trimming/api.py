"""Trim as an IPOPT NLP: level, climb, turn, engine-out and fixed-throttle flight, and sweeps.

A trim with ``gamma_deg=None`` solves the flight-path angle (a decision variable of the NLP) at
a fixed throttle. The *fallback* trims (:data:`FALLBACKS`, :meth:`Trimmer.solve_fallback`,
``trim(..., fallback=...)``) use it to continue past the loss of a requested trim: by default
the shallowest steady descent at full throttle and the same speed (continued exposure with the
engines at their limit).

Every manoeuvre is a square system (as many free unknowns as active trim equations). A solve
first tries Newton's method on it with the exact, compiled Jacobian (the *fast path*,
``TrimSettings(newton=True)``, the default) and keeps the root only if it meets IPOPT's
constraint tolerance and lies strictly inside every bound; otherwise IPOPT solves the NLP from
the same start. A limit-free ("relaxed") solve, :meth:`Trimmer.solve_relaxed`, names the limit
an infeasible condition needs to exceed. Solvers are built once per model and settings and
shared by every :class:`Trimmer` (and :func:`trim`) of that model.
"""

from __future__ import annotations

import math
import threading
import weakref
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np
from scipy.linalg.lapack import dgesv as _dgesv

from ..model.atmosphere import G0_M_S2, H_MAX_M, isa
from ..model.symbolic_model import INPUT_NAMES, STATE_NAMES, Model
from ..util import interrupt
from ..util.jit import jit_options

__all__ = [
    "DEFAULT_FALLBACK",
    "FALLBACKS",
    "MANEUVERS",
    "RelaxedTrim",
    "TrimCondition",
    "TrimError",
    "TrimResult",
    "TrimSettings",
    "Trimmer",
    "detached",
    "max_exposure",
    "trim",
    "trim_fallback",
    "trim_sweep",
]

#: Supported manoeuvres.
MANEUVERS: tuple[str, ...] = ("level", "climb", "turn", "engine-out")

#: Fallback trims when the requested one is lost: name -> description. Each keeps the requested
#: altitude, speed, manoeuvre (bank, failed engine) and ice time.
FALLBACKS: dict[str, str] = {
    "none": "no fallback: the point is infeasible",
    "full-throttle-descent": "the shallowest steady descent at full throttle and the same speed "
                             "(throttle at its upper limit, flight-path angle solved)",
}
#: The fallback of the modal study and ``casice modes``.
DEFAULT_FALLBACK: str = "full-throttle-descent"

# NLP layout: z = [x (12), u (7), omega (turn rate, 1), gamma (flight-path angle, 1)];
# constraints g (14):
#  0-7  V, alpha, beta, p, q, r, phi, theta derivatives = 0
#  8    psi_dot - omega = 0
#  9    h_dot - V sin(gamma) = 0       (gamma fixed by its bounds, or free: solved)
#  10   de_L - de_R = 0             (elevators move together)
#  11   da_L + da_R = 0             (ailerons antisymmetric)
#  12   thr_L - thr_R = 0           (relaxed for engine-out)
#  13   omega V - g tan(mu0) = 0     (level turn at bank mu0 of the resultant force: n = 1/cos mu0;
#                                     relaxed unless turning)
# parameters par (6): the model's p (t_ice, mass, h_band_min, h_band_max, melt) and mu0.
_NZ, _NG, _NPAR = 21, 14, 6
_IX = {n: i for i, n in enumerate(STATE_NAMES)}
_IU = {n: 12 + i for i, n in enumerate(INPUT_NAMES)}
_I_OMEGA, _I_GAMMA = 19, 20
_GAMMA_MAX_RAD = math.radians(30.0)
_Z_NAMES: tuple[str, ...] = (*STATE_NAMES, *INPUT_NAMES, "omega", "gamma")
#: The limit-free box of the relaxed solve: surfaces +/-1.5 rad, throttle -5..20, alpha 40 deg,
#: a free flight-path angle twice its limit.
_RELAXED_U_LO = np.r_[np.full(5, -1.5), np.full(2, -5.0)]
_RELAXED_U_HI = np.r_[np.full(5, 1.5), np.full(2, 20.0)]
_RELAXED_ALPHA_MAX_RAD = math.radians(40.0)
#: Candidates of the binding limit, in the order that breaks ties: the seven inputs, the stall
#: (angle of attack), the flight-path angle (when solved).
_LIMIT_KINDS: tuple[str, ...] = tuple(
    {"de": "elevator", "da": "aileron", "dr": "rudder", "th": "throttle"}[n[:2]]
    for n in INPUT_NAMES) + ("stall", "flight-path")
#: IPOPT return statuses accepted (with the residual check), and the fast path's.
_OK_STATUS = ("Solve_Succeeded", "Solved_To_Acceptable_Level", "Newton_Converged")


class TrimError(RuntimeError):
    """No trim exists (a limit binds) or the solver failed; ``binding`` names the limit.

    Attributes
    ----------
    binding : str or None
        "throttle", "elevator", "aileron", "rudder", "stall", "flight-path" (a solved
        flight-path angle beyond +/-30 deg) or None (solver failure).
    required : dict
        What the unconstrained problem would need (e.g. ``{"throttle": 1.08}``), if known.
    condition : dict
        The requested condition.
    limit : float or None
        The binding limit, in the unit of ``required`` (throttle [-], angles [deg]).
    exceedance : float or None
        How far the limit-free equilibrium is beyond it, ``|required - limit|`` (same unit).
    """

    def __init__(self, message: str, binding: str | None = None,
                 required: dict[str, float] | None = None,
                 condition: dict[str, Any] | None = None):
        super().__init__(message)
        self.binding = binding
        self.required = required or {}
        self.condition = condition or {}
        self.limit: float | None = None
        self.exceedance: float | None = None
        self.z_relaxed: np.ndarray | None = None
        #: For the error of a fallback trim: the error of the requested trim it stood in for.
        self.primary: TrimError | None = None


@dataclass(frozen=True)
class TrimSettings:
    """Solver settings: IPOPT quiet with the exact Hessian, behind a Newton fast path.

    Attributes
    ----------
    tol : float
        IPOPT ``tol`` and ``constr_viol_tol``; the fast path's Newton iteration stops when every
        active trim equation is within it (IPOPT's own constraint-violation test).
    max_iter : int
        IPOPT iteration limit.
    residual_max : float
        A solution is accepted only if the trim equations' residual norm is below this (both
        paths).
    jit : bool
        Compile the NLP's functions (constraints, Jacobian, Hessian) and the fast path's
        Newton function with the system C compiler when the solver is built (a few seconds,
        once per model and settings). Needs a C compiler on PATH.
    newton : bool
        Try the fast path first: Newton's method with the exact Jacobian on the square trim
        system, from the start IPOPT would get. Its root is kept only if the equations meet
        ``tol`` and every free unknown is strictly inside its bounds (by more than the
        active-bound margin, 1e-6 relative); otherwise IPOPT solves from the same start.
        ``False`` gives the IPOPT-only solve.
    newton_max_iter : int
        Newton iterations before the fast path gives way to IPOPT.
    ipopt : dict
        Raw IPOPT options (``{"linear_solver": "mumps"}``), passed through.
    """

    tol: float = 1e-12
    max_iter: int = 200
    residual_max: float = 1e-9
    jit: bool = False
    newton: bool = True
    newton_max_iter: int = 12
    ipopt: dict[str, Any] = field(default_factory=dict)

    def options(self) -> dict[str, Any]:
        """The ``nlpsol`` options of the IPOPT solver."""
        opts: dict[str, Any] = {
            "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
            "ipopt.tol": self.tol, "ipopt.constr_viol_tol": self.tol,
            "ipopt.max_iter": self.max_iter, "ipopt.hessian_approximation": "exact",
            "ipopt.mu_strategy": "adaptive",
        }
        opts.update(self.jit_options())
        opts.update({f"ipopt.{k}" if not k.startswith("ipopt.") else k: v
                     for k, v in self.ipopt.items()})
        return opts

    def jit_options(self) -> dict[str, Any]:
        """Function options that compile a CasADi Function when ``jit`` is set (else empty;
        the same meaning everywhere: :func:`casice.util.jit.jit_options`)."""
        return jit_options(self.jit)

    def solver_key(self) -> tuple[Any, ...]:
        """What the built solvers depend on (the key of the per-model solver cache)."""
        return (self.tol, self.max_iter, self.jit, repr(sorted(self.ipopt.items())))


@dataclass(frozen=True)
class TrimResult:
    """A converged trim point: states, inputs and how it was found.

    ``x``, ``u``, ``p`` are the model vectors (SI, rad); the properties give degrees and names.
    ``gamma_rad`` is the flight-path angle [rad], given or solved (``gamma_deg=None``).
    ``solver`` is "newton" (the fast path) or "ipopt"; ``status`` and ``iterations`` are that
    solver's ("Newton_Converged" for the fast path).

    A fallback trim (:meth:`Trimmer.solve_fallback`) carries ``fallback`` (the name in
    :data:`FALLBACKS`), ``fallback_binding`` and ``fallback_reason`` (the limit and the message
    of the requested trim it stands in for); :attr:`kind` labels it.
    """

    maneuver: str
    x: np.ndarray
    u: np.ndarray
    p: np.ndarray
    residual: float
    status: str
    iterations: int
    active_bounds: tuple[str, ...]
    turn_rate_rad_s: float
    load_factor: float
    gamma_rad: float
    bank_rad: float
    condition: dict[str, Any]
    fallback: str | None = None
    fallback_binding: str | None = None
    fallback_reason: str | None = None
    solver: str = "ipopt"

    @property
    def kind(self) -> str:
        """Which trim this is: the manoeuvre ("level", "climb", "turn", "engine-out") for a
        requested trim; "fallback-descent" or "fallback-climb" (by the sign of the solved
        flight-path angle) for a fallback."""
        if self.fallback is None:
            return self.maneuver
        return "fallback-climb" if self.gamma_rad > 0 else "fallback-descent"

    @property
    def z(self) -> np.ndarray:
        """The NLP vector ``[x (12), u (7), turn rate, flight-path angle]`` (a warm start)."""
        return np.concatenate((self.x, self.u, (self.turn_rate_rad_s, self.gamma_rad)))

    @property
    def gamma_deg(self) -> float:
        """Flight-path angle [deg], positive climbing."""
        return math.degrees(self.gamma_rad)

    @property
    def t_ice_min(self) -> float:
        """Ice time [min]."""
        return float(self.p[0])

    @property
    def speed_m_s(self) -> float:
        """True airspeed [m/s]."""
        return float(self.x[0])

    @property
    def altitude_m(self) -> float:
        """Altitude [m]."""
        return float(self.x[11])

    @property
    def alpha_deg(self) -> float:
        """Angle of attack [deg]."""
        return math.degrees(self.x[1])

    @property
    def beta_deg(self) -> float:
        """Sideslip angle [deg]."""
        return math.degrees(self.x[2])

    @property
    def theta_deg(self) -> float:
        """Pitch angle [deg]."""
        return math.degrees(self.x[7])

    @property
    def phi_deg(self) -> float:
        """Bank (roll) angle [deg]."""
        return math.degrees(self.x[6])

    @property
    def elevator_deg(self) -> float:
        """Mean elevator [deg], trailing edge down positive."""
        return math.degrees(0.5 * (self.u[0] + self.u[1]))

    @property
    def aileron_deg(self) -> float:
        """Aileron (da_L - da_R)/2 [deg]; positive rolls right."""
        return math.degrees(0.5 * (self.u[2] - self.u[3]))

    @property
    def rudder_deg(self) -> float:
        """Rudder [deg], trailing edge left positive."""
        return math.degrees(self.u[4])

    @property
    def throttle(self) -> tuple[float, float]:
        """Left and right throttle [-]."""
        return float(self.u[5]), float(self.u[6])

    def states(self) -> dict[str, float]:
        """States by name (SI, rad)."""
        return dict(zip(STATE_NAMES, map(float, self.x), strict=True))

    def inputs(self) -> dict[str, float]:
        """Inputs by name (rad, throttle fraction)."""
        return dict(zip(INPUT_NAMES, map(float, self.u), strict=True))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the fields of ``casice trim --json``)."""
        return {
            "t_ice_min": self.t_ice_min, "feasible": True, "maneuver": self.maneuver,
            "alpha_deg": self.alpha_deg, "beta_deg": self.beta_deg, "theta_deg": self.theta_deg,
            "phi_deg": self.phi_deg, "elevator_deg": self.elevator_deg,
            "aileron_deg": self.aileron_deg, "rudder_deg": self.rudder_deg,
            "throttle": list(self.throttle), "speed_m_s": self.speed_m_s,
            "altitude_m": self.altitude_m, "gamma_deg": math.degrees(self.gamma_rad),
            "bank_deg": math.degrees(self.bank_rad), "load_factor": self.load_factor,
            "turn_rate_deg_s": math.degrees(self.turn_rate_rad_s), "residual": self.residual,
            "iterations": self.iterations, "status": self.status,
            "active_bounds": list(self.active_bounds), "binding": None,
            "trim_kind": self.kind, "fallback": self.fallback,
            "fallback_binding": self.fallback_binding,
        }


@dataclass(frozen=True)
class TrimCondition:
    """A validated trim condition (build it with :meth:`Trimmer.condition`).

    Attributes
    ----------
    altitude_m : float
        Altitude [m].
    speed_m_s : float or None
        True airspeed [m/s]; None: solved.
    t_ice_min : float
        Ice time [min].
    maneuver : str
        "level", "climb" (a level request with a non-zero flight-path angle becomes one),
        "turn" or "engine-out".
    gamma_rad : float or None
        Flight-path angle [rad]; None: solved (at a fixed throttle).
    bank_rad : float or None
        Turn: the bank angle of the resultant force [rad]; engine-out: the fixed bank angle.
    sideslip_rad : float or None
        Engine-out: the fixed sideslip [rad] (default 0 when no bank angle is given).
    failed_engine : str
        "left" or "right" (engine-out).
    failed_throttle : float
        The failed engine's throttle [-] (engine-out).
    throttle : float or None
        Both throttles fixed [-] (the live one engine out), or None: solved.
    alpha_rad : float or None
        Fixed angle of attack [rad], or None: solved.
    mass_kg : float
        Mass [kg].
    """

    altitude_m: float
    speed_m_s: float | None
    t_ice_min: float
    maneuver: str
    gamma_rad: float | None  # None: solved
    bank_rad: float | None
    sideslip_rad: float | None
    failed_engine: str
    failed_throttle: float
    throttle: float | None
    alpha_rad: float | None
    mass_kg: float

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict (the ``condition`` of a :class:`TrimError`)."""
        return asdict(self)

    def describe(self) -> str:
        """The condition in words (used in error messages)."""
        if self.gamma_rad is None:
            thr = "" if self.throttle is None else f" at throttle {self.throttle:g}"
            what = {"turn": f"a steady {math.degrees(self.bank_rad or 0):.0f} deg banked turn",
                    "engine-out": f"flight with the {self.failed_engine} engine at "
                                  f"{self.failed_throttle:g} throttle"}.get(
                self.maneuver, "steady straight flight")
            spd = f"{self.speed_m_s:g} m/s" if self.speed_m_s is not None else "free speed"
            return f"{what}{thr}, flight-path angle free, at {spd} and {self.altitude_m:g} m"
        what = {
            "level": "level flight", "climb": f"a {math.degrees(self.gamma_rad):.1f} deg climb",
            "turn": f"a {math.degrees(self.bank_rad or 0):.0f} deg banked turn",
            "engine-out": f"flight with the {self.failed_engine} engine at "
                          f"{self.failed_throttle:g} throttle",
        }[self.maneuver]
        if self.maneuver == "climb" and self.gamma_rad < 0:
            what = f"a {-math.degrees(self.gamma_rad):.1f} deg descent"
        spd = f"{self.speed_m_s:g} m/s" if self.speed_m_s is not None else "free speed"
        return f"{what} at {spd} and {self.altitude_m:g} m"


@dataclass(frozen=True)
class RelaxedTrim:
    """The limit-free equilibrium of a condition (:meth:`Trimmer.solve_relaxed`).

    The controls may go to +/-1.5 rad, the throttle to -5..20, the angle of attack to 40 deg and
    a solved flight-path angle to +/-60 deg; the result says which real limit, if any, that
    equilibrium exceeds.

    Attributes
    ----------
    condition : TrimCondition
        The condition solved.
    converged : bool
        An equilibrium was found (residual below ``TrimSettings.residual_max``).
    z : numpy.ndarray or None
        The NLP vector ``[x (12), u (7), turn rate, flight-path angle]`` (SI, rad) at the
        equilibrium (or IPOPT's last point when not converged).
    residual : float
        Norm of the trim equations at ``z``.
    solver : str
        "newton" or "ipopt".
    error : TrimError or None
        For a converged solve, the error a bounded trim of the condition raises: its binding
        limit (``binding``, ``required``, ``limit``, ``exceedance``), or ``binding=None`` when
        the limit-free equilibrium is within every limit (:attr:`within_limits`: it is the
        trim). None when not converged.
    """

    condition: TrimCondition
    converged: bool
    z: np.ndarray | None
    residual: float
    solver: str
    error: TrimError | None

    @property
    def within_limits(self) -> bool:
        """True if the limit-free equilibrium respects every limit (inputs, stall angle, the
        flight-path angle): then it is the trim of the condition."""
        return self.converged and self.error is not None and self.error.binding is None

    @property
    def binding(self) -> str | None:
        """The limit the equilibrium exceeds most (None: within limits or not converged)."""
        return None if self.error is None else self.error.binding

    @property
    def x(self) -> np.ndarray:
        """States (SI, rad)."""
        assert self.z is not None
        return self.z[:12]

    @property
    def u(self) -> np.ndarray:
        """Inputs (rad, throttle fraction)."""
        assert self.z is not None
        return self.z[12:19]

    @property
    def alpha_rad(self) -> float:
        """Angle of attack [rad]."""
        return float(self.x[1])

    @property
    def throttle(self) -> tuple[float, float]:
        """Left and right throttle the equilibrium needs [-] (may exceed the limits)."""
        return float(self.u[5]), float(self.u[6])


class _TrimCore:
    """The model's trim functions, built once per model and settings (no reference to the
    model object, so a weak-keyed cache can hold it)."""

    def __init__(self, model: Model, settings: TrimSettings):
        z = ca.SX.sym("z", _NZ)
        par = ca.SX.sym("par", _NPAR)
        x, u, omega, gamma = z[:12], z[12:19], z[_I_OMEGA], z[_I_GAMMA]
        p = par[:5]
        mu0 = par[5]
        xd = model.f(x, u, p)
        V = x[0]
        g = ca.vertcat(
            xd[:8], xd[8] - omega, xd[11] - V * ca.sin(gamma),
            u[0] - u[1], u[2] + u[3], u[5] - u[6],
            omega * V - G0_M_S2 * ca.tan(mu0),
        )
        nlp = {"x": z, "p": par, "f": ca.SX(0), "g": g}
        jit = settings.jit_options()
        try:
            self.solver = ca.nlpsol("casice_trim", "ipopt", nlp, settings.options())
            n_load = ca.norm_2(model.specific_force(x, u, p)) / G0_M_S2
            self.residual = ca.Function("casice_trim_residual", [z, par],
                                        [ca.norm_2(g[:10]), n_load], ["z", "par"],
                                        ["res", "n"])
            #: the fast path: constraints, their dense Jacobian and the load factor in one call
            self.newton = ca.Function(
                "casice_trim_newton", [z, par], [g, ca.densify(ca.jacobian(g, z)), n_load],
                ["z", "par"], ["g", "J", "n"], {"cse": True, **jit})
        except RuntimeError as exc:
            if not settings.jit:
                raise
            raise RuntimeError("TrimSettings(jit=True) needs a working C compiler (cc on PATH) "
                               f"to compile the trim NLP: {str(exc).splitlines()[-1]}") from None
        # evaluation buffers of the fast path (one call costs a few microseconds)
        self.zb, self.pb = np.zeros(_NZ), np.zeros(_NPAR)
        self.gb, self.nb = np.zeros(_NG), np.zeros(1)
        self.Jt = np.zeros((_NZ, _NG))  # CasADi's column-major J is J^T in row-major order
        buf, self.eval_newton = self.newton.buffer()
        for i, a in enumerate((self.zb, self.pb)):
            buf.set_arg(i, memoryview(a))
        for i, a in enumerate((self.gb, self.Jt, self.nb)):
            buf.set_res(i, memoryview(a))
        self._buffer = buf  # keep alive: the trigger refers to it
        self.input_bounds = model.input_bounds()
        self.default_params = np.array(model.default_params, float)
        #: serialises every use of the shared solver and buffers: Trimmers of one model in
        #: several threads (the explorer's trajectory and envelope) would otherwise overwrite
        #: each other's fast-path buffers mid-solve and call one IPOPT instance concurrently
        #: (NaN starts, then a crash); tests/test_trim_threads.py
        self.lock = threading.RLock()


_CORES: weakref.WeakKeyDictionary[Model, dict[tuple[Any, ...], _TrimCore]] = (
    weakref.WeakKeyDictionary())


_CORES_LOCK = threading.Lock()


def _core(model: Model, settings: TrimSettings) -> _TrimCore:
    """The solver of a model and settings: built on first use, then shared."""
    with _CORES_LOCK:  # built once even when two threads ask at once
        per_model = _CORES.setdefault(model, {})
        key = settings.solver_key()
        core = per_model.get(key)
        if core is None:
            core = per_model[key] = _TrimCore(model, settings)
        return core


class Trimmer:
    """Trim solver for a model, reused for every condition (warm-started sweeps).

    Construction is cheap: the IPOPT solver and the fast path's compiled Newton function are
    built once per model and :meth:`TrimSettings.solver_key` and shared by every Trimmer of
    that model (a cache keyed weakly by the model).

    Parameters
    ----------
    model
        The casice model.
    settings
        Solver settings.
    """

    def __init__(self, model: Model, settings: TrimSettings | None = None):
        self.model = model
        self.settings = settings or TrimSettings()
        self._core = _core(model, self.settings)
        self._solver = self._core.solver

    # ---------------------------------------------------------------------------------------
    def condition(self, altitude_m: float, speed_m_s: float | None, t_ice_min: float,
                  maneuver: str = "level", *, gamma_deg: float | None = 0.0,
                  bank_deg: float | None = None, load_factor: float | None = None,
                  sideslip_deg: float | None = None, failed_engine: str = "left",
                  failed_throttle: float = 0.0, throttle: float | None = None,
                  alpha_deg: float | None = None, mass_kg: float | None = None
                  ) -> TrimCondition:
        """Validate a condition (the arguments of :func:`trim`) into a :class:`TrimCondition`.

        Raises
        ------
        ValueError
            One line naming the bad value (speed not positive, altitude or ice time outside
            the model range, an unknown manoeuvre, a turn without a bank angle, ...).
        """
        m = self.model
        if maneuver not in MANEUVERS:
            raise ValueError(f"unknown maneuver {maneuver!r}; valid: {', '.join(MANEUVERS)}")
        if not (isinstance(altitude_m, (int, float)) and 0.0 <= altitude_m <= H_MAX_M):
            raise ValueError(f"altitude {altitude_m!r} m is outside the model range "
                             f"0-{H_MAX_M:.0f} m")
        if speed_m_s is not None and not speed_m_s > 0:
            raise ValueError(f"speed must be positive, got {speed_m_s!r} m/s")
        if not 0.0 <= t_ice_min <= m.t_model_max_min:
            raise ValueError(f"ice time {t_ice_min!r} min is outside the model range "
                             f"0-{m.t_model_max_min:g} min")
        if speed_m_s is None and throttle is None and alpha_deg is None:
            raise ValueError("free speed needs a fixed throttle or a fixed angle of attack")
        if throttle is not None and not 0.0 <= throttle <= 1.0:
            raise ValueError(f"throttle must be within 0-1, got {throttle!r}")
        if gamma_deg is None:
            if throttle is None:
                raise ValueError("a free flight-path angle (gamma_deg=None) needs a fixed "
                                 "throttle")
            if speed_m_s is None and alpha_deg is None:
                raise ValueError("a free flight-path angle and a free speed need a fixed angle "
                                 "of attack (alpha_deg)")
            if maneuver == "turn" and load_factor is not None:
                raise ValueError("a turn with a free flight-path angle needs bank_deg, not "
                                 "load_factor")
        elif not (isinstance(gamma_deg, (int, float)) and math.isfinite(gamma_deg)):
            raise ValueError(f"flight-path angle must be a number of degrees or None, got "
                             f"{gamma_deg!r}")
        if failed_engine not in ("left", "right"):
            raise ValueError(f"failed engine must be 'left' or 'right', got {failed_engine!r}")
        bank = None
        if maneuver == "turn":
            if load_factor is not None:
                if not load_factor >= 1.0:
                    raise ValueError(f"load factor must be >= 1 in a level turn, got {load_factor}")
                bank = math.acos(1.0 / load_factor)
            elif bank_deg is not None:
                if not 0 < abs(bank_deg) < 80:
                    raise ValueError(f"bank angle must be between 0 and 80 deg (exclusive; either "
                                     f"sign), got {bank_deg:g}")
                bank = math.radians(bank_deg)
            else:
                raise ValueError("a turn needs bank_deg or load_factor")
            if gamma_deg is not None and gamma_deg != 0:
                raise ValueError("turn trims are level turns: gamma_deg must be 0 (or None: "
                                 "solved at a fixed throttle)")
        elif maneuver == "engine-out" and bank_deg is not None:
            bank = math.radians(bank_deg)
        gamma = None if gamma_deg is None else math.radians(gamma_deg)
        if maneuver == "level" and gamma_deg != 0:
            maneuver = "climb"
        if gamma_deg is not None and not abs(gamma_deg) < 30:
            raise ValueError(f"flight-path angle must be between -30 and 30 deg (exclusive), "
                             f"got {gamma_deg:g}")
        if mass_kg is not None and not mass_kg > 0:
            raise ValueError(f"mass must be positive, got {mass_kg!r} kg")
        return TrimCondition(
            altitude_m=float(altitude_m), speed_m_s=None if speed_m_s is None else float(speed_m_s),
            t_ice_min=float(t_ice_min), maneuver=maneuver, gamma_rad=gamma, bank_rad=bank,
            sideslip_rad=None if sideslip_deg is None else math.radians(sideslip_deg),
            failed_engine=failed_engine, failed_throttle=float(failed_throttle),
            throttle=throttle, alpha_rad=None if alpha_deg is None else math.radians(alpha_deg),
            mass_kg=float(mass_kg if mass_kg is not None else m.aircraft.mass_kg),
        )

    def bounds_for(self, c: TrimCondition, relaxed: bool) -> tuple[np.ndarray, ...]:
        """Bounds ``(lbz, ubz, lbg, ubg)`` of the trim NLP for a condition (``relaxed``: the
        limit-free problem of the diagnosis)."""
        m = self.model
        inf = np.inf
        lbz, ubz = np.full(_NZ, -inf), np.full(_NZ, inf)
        ulo, uhi = self._core.input_bounds
        if relaxed:
            ulo, uhi = _RELAXED_U_LO, _RELAXED_U_HI
        lbz[12:19], ubz[12:19] = ulo, uhi
        lbz[1] = math.radians(-10.0)
        ubz[1] = _RELAXED_ALPHA_MAX_RAD if relaxed else m.alpha_cap_rad(c.t_ice_min)
        lbz[0], ubz[0] = (c.speed_m_s, c.speed_m_s) if c.speed_m_s is not None else (30.0, 400.0)
        for n in ("psi", "x_N", "y_E"):
            lbz[_IX[n]] = ubz[_IX[n]] = 0.0
        lbz[_IX["h"]] = ubz[_IX["h"]] = c.altitude_m
        lbz[_IX["phi"]], ubz[_IX["phi"]] = -math.radians(85), math.radians(85)
        lbz[_IX["theta"]], ubz[_IX["theta"]] = -math.radians(60), math.radians(60)
        lbz[_IX["beta"]], ubz[_IX["beta"]] = -math.radians(30), math.radians(30)
        lbg, ubg = np.zeros(_NG), np.zeros(_NG)
        lbz[_I_OMEGA] = ubz[_I_OMEGA] = 0.0
        if c.gamma_rad is None:
            g_max = 2.0 * _GAMMA_MAX_RAD if relaxed else _GAMMA_MAX_RAD
            lbz[_I_GAMMA], ubz[_I_GAMMA] = -g_max, g_max
        else:
            lbz[_I_GAMMA] = ubz[_I_GAMMA] = c.gamma_rad
        if c.maneuver in ("level", "climb"):
            lbz[_IX["phi"]] = ubz[_IX["phi"]] = 0.0
            lbg[13], ubg[13] = -inf, inf
        elif c.maneuver == "turn":
            lbz[_I_OMEGA], ubz[_I_OMEGA] = -1.0, 1.0
            lbz[_IX["beta"]] = ubz[_IX["beta"]] = 0.0
        else:  # engine-out
            lbg[12], ubg[12] = -inf, inf
            lbg[13], ubg[13] = -inf, inf
            dead = _IU["thr_L"] if c.failed_engine == "left" else _IU["thr_R"]
            lbz[dead] = ubz[dead] = c.failed_throttle
            if c.bank_rad is not None:
                lbz[_IX["phi"]] = ubz[_IX["phi"]] = c.bank_rad
            else:
                b = c.sideslip_rad or 0.0
                lbz[_IX["beta"]] = ubz[_IX["beta"]] = b
        if c.throttle is not None:
            for n in ("thr_L", "thr_R"):
                if c.maneuver != "engine-out" or lbz[_IU[n]] != ubz[_IU[n]]:
                    lbz[_IU[n]] = ubz[_IU[n]] = c.throttle
            if c.maneuver != "engine-out":
                lbg[12], ubg[12] = -inf, inf
        if c.alpha_rad is not None:
            lbz[1] = ubz[1] = c.alpha_rad
        return lbz, ubz, lbg, ubg

    def parameter_vector(self, c: TrimCondition) -> np.ndarray:
        """The NLP parameter vector of a condition (model parameters, bank angle)."""
        par = np.empty(_NPAR)
        par[:5] = self._core.default_params
        par[0], par[1], par[5] = c.t_ice_min, c.mass_kg, c.bank_rad or 0.0
        return par

    def _guess(self, c: TrimCondition) -> np.ndarray:
        turn = c.maneuver == "turn" and bool(c.bank_rad)
        return _guess_batch(
            self.model, np.array([c.speed_m_s if c.speed_m_s is not None else math.nan]),
            np.array([c.altitude_m]), np.array([c.mass_kg]),
            np.array([c.bank_rad if turn else 0.0]), np.array([c.gamma_rad or 0.0]),
            c.alpha_rad, c.throttle)[0]

    # ---------------------------------------------------------------------------------------
    def _newton(self, z0: np.ndarray, par: np.ndarray, lbz: np.ndarray, ubz: np.ndarray,
                lbg: np.ndarray, relaxed: bool) -> tuple[np.ndarray, dict[str, Any]] | None:
        """The fast path: Newton on the square system from ``z0``.

        Returns the root with status "Newton_Converged" (strictly inside every bound) or
        "Newton_Root_Outside_Bounds" (bounded solve only: beyond a bound by more than 1e-6
        relative, not a solution; the caller goes on as after a failed IPOPT solve), or None
        where IPOPT must decide (not square, no convergence, a root on a bound, a limit-free
        root outside the relaxed box: IPOPT may find another inside it).
        """
        free = np.flatnonzero(lbz < ubz)
        rows = np.flatnonzero(lbg == 0.0)
        if free.size != rows.size:
            return None  # not square: IPOPT
        core = self._core
        zb, gb, Jt = core.zb, core.gb, core.Jt
        zb[:] = z0
        core.pb[:] = par
        tol = self.settings.tol
        sub = np.ix_(free, rows)
        it = 0
        while True:
            core.eval_newton()
            r = gb[rows]
            rmax = float(np.abs(r).max())
            if not rmax <= 1e10:  # NaN, inf or diverging
                return None
            if rmax <= tol:
                break
            if it == self.settings.newton_max_iter:
                return None
            step, info = _dgesv(Jt[sub].T, r)[2:]
            if info != 0:  # singular Jacobian
                return None
            zb[free] -= step
            it += 1
            if not (zb[0] > 0.0 and abs(zb[1]) < 1.5):  # left the physical range
                return None
        z = zb.copy()
        zf, lo, hi = z[free], lbz[free], ubz[free]
        span = 1e-6 * np.maximum(1.0, np.abs(zf))
        res = float(np.sqrt(np.dot(gb[:10], gb[:10])))
        info = {"iterations": it, "solver": "newton", "residual": res,
                "load_factor": float(core.nb[0])}
        if np.all(zf - lo > span) and np.all(hi - zf > span):
            info["status"] = "Newton_Converged"
            return z, info
        with np.errstate(invalid="ignore"):  # inf - inf of unbounded unknowns
            beyond = (lo - zf > 1e-6 * np.maximum(1.0, np.abs(lo))) | (
                zf - hi > 1e-6 * np.maximum(1.0, np.abs(hi)))
        if np.any(beyond) and not relaxed:
            # the system's root is clearly outside the box: no solution within it (the
            # bounded NLP is infeasible there; IPOPT would only confirm it, slowly)
            info["status"] = "Newton_Root_Outside_Bounds"
            return z, info
        return None  # on a bound: IPOPT decides

    def _solve(self, c: TrimCondition, z0: np.ndarray, relaxed: bool
               ) -> tuple[np.ndarray, dict[str, Any]]:
        lbz, ubz, lbg, ubg = self.bounds_for(c, relaxed)
        z0 = np.clip(z0, lbz, ubz)
        par = self.parameter_vector(c)
        base = {"par": par, "lbz": lbz, "ubz": ubz, "lbg": lbg, "ubg": ubg}
        with self._core.lock:
            if self.settings.newton:
                fast = self._newton(z0, par, lbz, ubz, lbg, relaxed)
                if fast is not None:
                    fast[1].update(base)
                    return fast
            sol = self._solver(x0=z0, p=par, lbx=lbz, ubx=ubz, lbg=lbg, ubg=ubg)
            st = self._solver.stats()
        interrupt.check()  # IPOPT swallows a KeyboardInterrupt: re-raise it here
        base.update(status=str(st.get("return_status")), iterations=int(st.get("iter_count", -1)),
                    solver="ipopt")
        return np.asarray(sol["x"]).ravel(), base

    def _residual(self, z: np.ndarray, info: dict[str, Any]) -> float:
        with self._core.lock:
            res, n = self._core.residual(z, info["par"])
        info["load_factor"] = float(n)
        return float(res)

    def _accept(self, z: np.ndarray, info: dict[str, Any]) -> bool:
        if info["status"] not in _OK_STATUS:
            return False
        if "residual" not in info:
            info["residual"] = self._residual(z, info)
        return info["residual"] < self.settings.residual_max

    def solve(self, altitude_m: float, speed_m_s: float | None, t_ice_min: float,
              maneuver: str = "level", *, gamma_deg: float | None = 0.0,
              bank_deg: float | None = None,
              load_factor: float | None = None, sideslip_deg: float | None = None,
              failed_engine: str = "left", failed_throttle: float = 0.0,
              throttle: float | None = None, alpha_deg: float | None = None,
              mass_kg: float | None = None,
              warm_start: np.ndarray | TrimResult | TrimError | None = None) -> TrimResult:
        """Trim at one condition; see :func:`trim` for the arguments.

        ``warm_start`` may be a neighbouring :class:`TrimResult` or a :class:`TrimError` of a
        neighbour (then the limit-free problem is solved first, from the neighbour's solution,
        and the bounded one only if that solution respects every limit), or an NLP vector
        ``[x (12), u (7), turn rate]`` with an optional flight-path angle [rad] appended.
        """
        c = self.condition(altitude_m, speed_m_s, t_ice_min, maneuver, gamma_deg=gamma_deg,
                           bank_deg=bank_deg, load_factor=load_factor,
                           sideslip_deg=sideslip_deg, failed_engine=failed_engine,
                           failed_throttle=failed_throttle, throttle=throttle,
                           alpha_deg=alpha_deg, mass_kg=mass_kg)
        return self.solve_condition(c, warm_start)

    def _start(self, c: TrimCondition, warm_start: np.ndarray | TrimResult | None
               ) -> np.ndarray:
        if isinstance(warm_start, TrimResult):
            return warm_start.z
        if warm_start is None:
            return self._guess(c)
        z0 = np.asarray(warm_start, float).ravel()
        if z0.size == _NZ - 1:
            z0 = np.r_[z0, c.gamma_rad or 0.0]
        if z0.size != _NZ:
            raise ValueError(f"warm_start has {z0.size} entries; expected {_NZ - 1} or {_NZ}")
        return z0

    def solve_condition(self, c: TrimCondition,
                        warm_start: np.ndarray | TrimResult | TrimError | None = None
                        ) -> TrimResult:
        """Trim at a validated condition (:meth:`condition`); ``warm_start`` as for
        :meth:`solve`.

        Raises
        ------
        TrimError
            No trim within the limits; ``binding`` names the limit.
        """
        if isinstance(warm_start, TrimError):
            z0 = warm_start.z_relaxed if warm_start.z_relaxed is not None else self._guess(c)
            err = self._diagnose(c, z0)
            if err.binding is not None or err.z_relaxed is None:
                raise err
            z0 = err.z_relaxed
        else:
            z0 = self._start(c, warm_start)
        z, info = self._solve(c, z0, relaxed=False)
        if info["status"] == "Newton_Root_Outside_Bounds":
            # the square system's root lies beyond a bound: if it is inside the limit-free box
            # it is the limit-free equilibrium itself (no second solve needed)
            lbr, ubr, _, _ = self.bounds_for(c, relaxed=True)
            free = lbr < ubr
            zf = z[free]
            span = 1e-6 * np.maximum(1.0, np.abs(zf))
            if np.all(zf - lbr[free] > span) and np.all(ubr[free] - zf > span):
                raise self.limit_error(c, z)
        ok = self._accept(z, info)
        if not ok and warm_start is not None:
            z, info = self._solve(c, self._guess(c), relaxed=False)
            ok = self._accept(z, info)
        if not ok:
            raise self._diagnose(c, z0)
        return self.result_from(c, z, info)

    def result_from(self, c: TrimCondition, z: np.ndarray, info: dict[str, Any]) -> TrimResult:
        """The :class:`TrimResult` of a converged solution ``z`` (``info``: solver data)."""
        x, u = z[:12], z[12:19]
        lbz, ubz = info["lbz"], info["ubz"]
        active: list[str] = []
        if info["solver"] != "newton":  # the fast path keeps only roots off every bound
            span = 1e-6 * np.maximum(1.0, np.abs(z))
            free = lbz != ubz
            lo = np.flatnonzero(free & np.isfinite(lbz) & (z - lbz < span))
            hi = np.flatnonzero(free & np.isfinite(ubz) & (ubz - z < span))
            for i in sorted({*lo, *hi}):
                if i in lo:
                    active.append(f"{_Z_NAMES[i]} at lower limit")
                if i in hi:
                    active.append(f"{_Z_NAMES[i]} at upper limit")
        residual = info["residual"] if "residual" in info else self._residual(z, info)
        n = info["load_factor"]
        mu = c.bank_rad if c.maneuver == "turn" else float(x[6])
        cond = {"altitude_m": c.altitude_m, "speed_m_s": c.speed_m_s, "t_ice_min": c.t_ice_min,
                "maneuver": c.maneuver, "gamma_free": c.gamma_rad is None}
        return TrimResult(
            maneuver=c.maneuver, x=x.copy(), u=u.copy(), p=info["par"][:5].copy(),
            residual=residual, status=info["status"], iterations=info["iterations"],
            active_bounds=tuple(active), turn_rate_rad_s=float(z[_I_OMEGA]), load_factor=n,
            gamma_rad=float(z[_I_GAMMA]), bank_rad=float(mu or 0.0), condition=cond,
            solver=info["solver"],
        )

    # ---------------------------------------------------------------------------------------
    def solve_relaxed(self, c: TrimCondition,
                      warm_start: np.ndarray | TrimResult | TrimError | None = None
                      ) -> RelaxedTrim:
        """The limit-free equilibrium of a condition and the limit it exceeds.

        Parameters
        ----------
        c
            The condition (:meth:`condition`).
        warm_start
            A neighbour's :class:`TrimResult`, :class:`TrimError` (its limit-free solution) or
            NLP vector; default the built-in guess. A start that fails is retried from the
            guess.

        Returns
        -------
        RelaxedTrim
            ``converged``; ``z`` the equilibrium; ``error`` the :class:`TrimError` a bounded
            trim raises (``binding`` None when the equilibrium is within every limit, i.e. it
            is the trim).
        """
        if isinstance(warm_start, TrimError):
            warm_start = warm_start.z_relaxed
        z0 = self._start(c, warm_start)
        guess = warm_start is None
        z, info = self._solve(c, z0, relaxed=True)
        ok = self._accept(z, info)
        if not ok and not guess:
            z, info = self._solve(c, self._guess(c), relaxed=True)
            ok = self._accept(z, info)
        res = info.get("residual", math.nan)
        if not ok:
            return RelaxedTrim(c, False, z, res, info["solver"], None)
        return RelaxedTrim(c, True, z, res, info["solver"], self.limit_error(c, z))

    def limit_error(self, c: TrimCondition, z: np.ndarray) -> TrimError:
        """The error of a bounded trim whose limit-free equilibrium is ``z``."""
        cond = c.to_dict()
        exc = _exceedances(z[None, :], np.array([self.model.alpha_cap_rad(c.t_ice_min)]),
                           self._core.input_bounds, c.gamma_rad is None)[0]
        k = int(np.argmax(exc))
        if not exc[k] > -np.inf:
            err = TrimError(f"solver did not converge for {c.describe()} "
                            f"(t_ice = {c.t_ice_min:.4g} min)", None, condition=cond)
        else:
            where = f"{c.describe()} is not sustainable with t_ice = {c.t_ice_min:.4g} min"
            txt, req, lim = _limit_text(k, z, self.model.alpha_cap_rad(c.t_ice_min),
                                        self._core.input_bounds)
            err = TrimError(f"{txt}: {where}", _LIMIT_KINDS[k], req, cond)
            err.limit = lim
            err.exceedance = abs(next(iter(req.values())) - lim)
        err.z_relaxed = z
        return err

    def no_equilibrium_error(self, c: TrimCondition) -> TrimError:
        """The error when even the limit-free problem has no solution."""
        cond = c.to_dict()
        where = f"{c.describe()} is not sustainable with t_ice = {c.t_ice_min:.4g} min"
        if c.throttle is not None and c.gamma_rad is None:
            return TrimError(f"throttle fixed at {c.throttle:g}: no flight-path angle within "
                             f"+/-{2 * math.degrees(_GAMMA_MAX_RAD):.0f} deg gives an "
                             f"equilibrium: {where}", "flight-path", condition=cond)
        if c.throttle is not None:
            return TrimError(f"throttle fixed at {c.throttle:g}: no speed balances drag and "
                             f"thrust: {where}", "throttle", condition=cond)
        return TrimError(f"no equilibrium found even without control limits (beyond the "
                         f"stall): {where}", "stall", condition=cond)

    def _diagnose(self, c: TrimCondition, z0: np.ndarray) -> TrimError:
        """Solve without control and stall limits and name the limit the solution violates."""
        if np.array_equal(z0, self._guess(c)):
            z0 = None  # the retry from the guess would repeat the same solve
        rt = self.solve_relaxed(c, z0)
        if not rt.converged:
            return self.no_equilibrium_error(c)
        assert rt.error is not None
        return rt.error

    # ---------------------------------------------------------------------------------------
    def fallback_condition(self, fallback: str, maneuver: str = "level",
                           **condition: Any) -> dict[str, Any]:
        """The keyword arguments of :meth:`solve` for a fallback of a requested condition.

        Parameters
        ----------
        fallback
            A name in :data:`FALLBACKS` other than "none".
        maneuver, condition
            The requested manoeuvre and its keyword arguments of :meth:`solve` (``gamma_deg``,
            ``bank_deg``, ``failed_engine``, ...).

        Returns
        -------
        dict
            ``maneuver`` and the keyword arguments; for "full-throttle-descent" the throttle at
            its upper limit (the live engine's, engine out) and ``gamma_deg=None``, the rest
            (bank angle, failed engine, mass) as requested.
        """
        if fallback not in FALLBACKS:
            raise ValueError(f"unknown fallback {fallback!r}; valid: {', '.join(FALLBACKS)}")
        if fallback == "none":
            raise ValueError("fallback 'none' has no trim")
        kw = dict(condition)
        kw.pop("warm_start", None)
        n = kw.pop("load_factor", None)
        if n is not None:  # keep the requested turn's bank angle
            if not n >= 1.0:
                raise ValueError(f"load factor must be >= 1 in a level turn, got {n}")
            kw["bank_deg"] = math.degrees(math.acos(1.0 / n))
        kw.pop("alpha_deg", None)
        kw["throttle"] = float(self.model.input_bounds()[1][_IU["thr_L"] - 12])
        kw["gamma_deg"] = None
        return {"maneuver": "climb" if maneuver == "level" else maneuver, **kw}

    def solve_fallback(self, altitude_m: float, speed_m_s: float, t_ice_min: float,
                       maneuver: str = "level", *, fallback: str = DEFAULT_FALLBACK,
                       reason: TrimError | None = None,
                       warm_start: np.ndarray | TrimResult | TrimError | None = None,
                       **condition: Any) -> TrimResult:
        """The fallback trim of a requested condition (continued exposure past its loss).

        Parameters
        ----------
        altitude_m, speed_m_s, t_ice_min
            The requested altitude [m], speed [m/s] (kept by the fallback) and ice time [min].
        maneuver, condition
            The requested manoeuvre and its other arguments of :meth:`solve`.
        fallback
            A name in :data:`FALLBACKS` other than "none".
        reason
            The requested trim's error, recorded in the result (``fallback_binding``,
            ``fallback_reason``).
        warm_start
            As for :meth:`solve` (a neighbouring fallback or requested trim).

        Returns
        -------
        TrimResult
            An exact equilibrium (same IPOPT tolerance, residual check and limits as every
            trim) with ``fallback`` set and the solved flight-path angle in ``gamma_rad``.

        Raises
        ------
        TrimError
            The fallback is not trimmable either (``binding`` names its limit; ``primary`` is
            ``reason``).
        """
        if speed_m_s is None:
            raise ValueError("a fallback keeps the requested speed: give speed_m_s")
        kw = self.fallback_condition(fallback, maneuver, **condition)
        man = kw.pop("maneuver")
        try:
            r = self.solve(altitude_m, speed_m_s, t_ice_min, man, warm_start=warm_start, **kw)
        except TrimError as exc:
            raise _fallback_error(exc, fallback, reason) from None
        return _as_fallback(r, fallback, reason)

    def solve_or_fallback(self, altitude_m: float, speed_m_s: float | None, t_ice_min: float,
                          maneuver: str = "level", *, fallback: str = "none",
                          warm_start: np.ndarray | TrimResult | TrimError | None = None,
                          **condition: Any) -> TrimResult:
        """The requested trim (:meth:`solve`), or its fallback if a limit prevents it.

        Raises
        ------
        TrimError
            Neither is trimmable (``fallback="none"``: the requested trim's error).
        """
        if fallback not in FALLBACKS:
            raise ValueError(f"unknown fallback {fallback!r}; valid: {', '.join(FALLBACKS)}")
        try:
            return self.solve(altitude_m, speed_m_s, t_ice_min, maneuver, warm_start=warm_start,
                              **condition)
        except TrimError as exc:
            if fallback == "none" or speed_m_s is None:
                raise
            ws = warm_start if isinstance(warm_start, TrimResult) else None
            return self.solve_fallback(altitude_m, speed_m_s, t_ice_min, maneuver,
                                       fallback=fallback, reason=exc, warm_start=ws,
                                       **condition)



def _as_fallback(r: TrimResult, fallback: str, reason: TrimError | None) -> TrimResult:
    """A trim labelled as the fallback of a requested trim lost with ``reason``."""
    return replace(r, fallback=fallback,
                   fallback_binding=None if reason is None else reason.binding,
                   fallback_reason=None if reason is None else str(reason))


def _fallback_error(exc: TrimError, fallback: str, reason: TrimError | None) -> TrimError:
    """The error of a fallback trim that fails too (its message names both)."""
    exc.primary = reason
    if reason is not None:
        exc.args = (f"{reason}; fallback {fallback}: {exc}",)
    return exc


@lru_cache(maxsize=256)
def _rho(h_m: float) -> float:
    """ISA density [kg/m^3] at one altitude [m] (cached: sweeps repeat their altitude)."""
    return float(isa(h_m).rho_kg_m3)


def _guess_batch(model: Model, V: np.ndarray, h: np.ndarray, mass: np.ndarray,
                 bank: np.ndarray, gamma: np.ndarray, alpha_rad: float | None,
                 throttle: float | None) -> np.ndarray:
    """Starting points ``(n, 21)`` of the trim NLP: point-mass angle of attack, mid throttle.

    Parameters
    ----------
    model
        The casice model.
    V, h, mass
        Speed [m/s] (NaN: free, then 1.2 times the reference speed), altitude [m], mass [kg].
    bank
        Bank angle of a turn [rad] (0: not turning).
    gamma
        Flight-path angle [rad] (0 where it is solved).
    alpha_rad, throttle
        A fixed angle of attack [rad] and throttle [-], or None.
    """
    ac = model.aircraft
    n = V.size
    V = np.where(np.isnan(V), 1.2 * ac.reference.get("V_m_s", 125.0), V)
    rho = (np.array([_rho(float(h[0]))]) if n == 1
           else np.asarray(isa(h).rho_kg_m3, float).reshape(n))
    n_load = 1.0 / np.cos(bank)
    CL = n_load * mass * G0_M_S2 / (0.5 * rho * V**2 * ac.S_m2)
    a = np.minimum(ac.alpha0_rad + CL / ac.CLa, math.radians(12.0))
    if alpha_rad is not None:
        a = np.full(n, alpha_rad)
    z = np.zeros((n, _NZ))
    z[:, 0], z[:, 1], z[:, 7], z[:, 11], z[:, _I_GAMMA] = V, a, a + gamma, h, gamma
    z[:, _IU["thr_L"]] = z[:, _IU["thr_R"]] = throttle if throttle is not None else 0.5
    w = G0_M_S2 * np.tan(bank) / V
    z[:, _IX["phi"]] = bank
    z[:, _I_OMEGA] = w
    z[:, _IX["q"]] = w * np.sin(bank)
    z[:, _IX["r"]] = w * np.cos(bank)
    return z


def _exceedances(z: np.ndarray, alpha_cap: np.ndarray,
                 input_bounds: tuple[np.ndarray, np.ndarray], gamma_free: bool) -> np.ndarray:
    """How far limit-free equilibria ``z (n, 21)`` are beyond each limit (ranking measure).

    Returns ``(n, 9)``, the candidates of :data:`_LIMIT_KINDS`: for an input its excess as a
    fraction of its range, for the stall ``1 +`` the excess angle of attack [rad] (so a stall
    outranks any control), for a solved flight-path angle its ratio to the limit; ``-inf``
    where the limit holds (within 1e-9). The binding limit is the first maximum.
    """
    ulo, uhi = input_bounds
    u = z[:, 12:19]
    lim = np.where(u > uhi, uhi, ulo)
    out = np.full((z.shape[0], len(_LIMIT_KINDS)), -np.inf)
    viol = (u > uhi + 1e-9) | (u < ulo - 1e-9)
    out[:, :7] = np.where(viol, np.abs(u - lim) / (uhi - ulo), -np.inf)
    a = z[:, 1]
    out[:, 7] = np.where(a > alpha_cap + 1e-9, 1.0 + a - alpha_cap, -np.inf)
    if gamma_free:
        g = np.abs(z[:, _I_GAMMA])
        out[:, 8] = np.where(g > _GAMMA_MAX_RAD + 1e-9, g / _GAMMA_MAX_RAD, -np.inf)
    return out


def _limit_text(k: int, z: np.ndarray, alpha_cap: float,
                input_bounds: tuple[np.ndarray, np.ndarray]
                ) -> tuple[str, dict[str, float], float]:
    """Message, required value and limit (throttle [-], angles [deg]) of candidate ``k``."""
    kind = _LIMIT_KINDS[k]
    if k < 7:
        ulo, uhi = input_bounds
        val = float(z[12 + k])
        lim = float(uhi[k] if val > uhi[k] else ulo[k])
        if kind == "throttle":
            return f"throttle at its {lim:.1f} limit (needs {val:.4f})", {"throttle": val}, lim
        return (f"{kind} at its {math.degrees(lim):.1f} deg limit "
                f"(needs {math.degrees(val):.1f} deg)", {f"{kind}_deg": math.degrees(val)},
                math.degrees(lim))
    if kind == "stall":
        a = float(z[1])
        return (f"angle of attack beyond the stall angle {math.degrees(alpha_cap):.1f} deg "
                f"(needs {math.degrees(a):.1f} deg)", {"alpha_deg": math.degrees(a)},
                math.degrees(alpha_cap))
    g = float(z[_I_GAMMA])
    return (f"flight-path angle beyond +/-{math.degrees(_GAMMA_MAX_RAD):.0f} deg "
            f"(needs {math.degrees(g):.1f} deg)", {"gamma_deg": math.degrees(g)},
            math.copysign(math.degrees(_GAMMA_MAX_RAD), g))


def trim(model: Model, altitude_m: float = 4450.0, speed_m_s: float | None = 125.0,
         t_ice_min: float = 0.0, maneuver: str = "level", *, gamma_deg: float = 0.0,
         bank_deg: float | None = None, load_factor: float | None = None,
         sideslip_deg: float | None = None, failed_engine: str = "left",
         failed_throttle: float = 0.0, throttle: float | None = None,
         alpha_deg: float | None = None, mass_kg: float | None = None,
         fallback: str = "none", settings: TrimSettings | None = None) -> TrimResult:
    """Trim the aircraft at one condition with IPOPT (exact Hessian).

    Parameters
    ----------
    model
        The casice model.
    altitude_m, speed_m_s
        Altitude [m] and true airspeed [m/s]; ``speed_m_s=None`` frees the speed (then give
        ``throttle`` or ``alpha_deg``).
    t_ice_min
        Time in icing [min], within 0 and the model's ``t_model_max``.
    maneuver
        "level" (wings level; with ``gamma_deg`` a climb or descent), "climb", "turn" (steady
        coordinated level turn at ``bank_deg`` velocity-bank angle or ``load_factor``), or
        "engine-out" (``failed_engine`` at ``failed_throttle``, the other engine, rudder and
        ailerons trim it, at ``sideslip_deg`` (default 0) or ``bank_deg``).
    gamma_deg
        Flight-path angle [deg], positive climbing; ``None`` solves it (needs ``throttle``):
        the steady climb or descent the fixed throttle gives.
    bank_deg, load_factor
        Turn: velocity-bank angle [deg] or load factor [-] (one of them); engine-out: a bank
        angle [deg] instead of zero sideslip.
    sideslip_deg
        Engine-out: the sideslip [deg] to trim at (default 0).
    failed_engine, failed_throttle
        Engine-out: "left" or "right", and the failed engine's throttle [-] (default 0: no thrust).
    throttle
        Fix both throttles (free speed or fixed-throttle trim).
    alpha_deg
        Fix the angle of attack (e.g. the stall angle, for the minimum speed).
    mass_kg
        Mass [kg]; default the aircraft file's.
    fallback
        What to trim if a limit prevents the requested condition: a name in
        :data:`FALLBACKS`; "none" (default) raises, "full-throttle-descent" returns the
        shallowest steady descent at full throttle and the same speed (see
        :meth:`Trimmer.solve_fallback`).
    settings
        Solver settings (default :class:`TrimSettings`); the solver is built once per model
        and settings and reused.

    Returns
    -------
    TrimResult
        With ``fallback`` set (and ``kind`` "fallback-descent") if the fallback was used.

    Raises
    ------
    TrimError
        No trim within the limits; ``binding`` names the limit.
    ValueError
        Invalid condition (negative speed, altitude or ice time outside the model range, ...).
    """
    return Trimmer(model, settings).solve_or_fallback(
        altitude_m, speed_m_s, t_ice_min, maneuver, fallback=fallback, gamma_deg=gamma_deg,
        bank_deg=bank_deg, load_factor=load_factor, sideslip_deg=sideslip_deg,
        failed_engine=failed_engine, failed_throttle=failed_throttle, throttle=throttle,
        alpha_deg=alpha_deg, mass_kg=mass_kg,
    )


def trim_fallback(model: Model | Trimmer, altitude_m: float = 4450.0,
                  speed_m_s: float = 125.0, t_ice_min: float = 0.0, maneuver: str = "level", *,
                  fallback: str = DEFAULT_FALLBACK, **condition: Any) -> TrimResult:
    """The fallback trim itself, whether or not the requested condition is trimmable.

    Parameters
    ----------
    model
        A model or a :class:`Trimmer`.
    altitude_m, speed_m_s, t_ice_min
        Altitude [m], speed [m/s] (kept) and ice time [min].
    maneuver, condition
        The requested manoeuvre and its arguments of :func:`trim`.
    fallback
        A name in :data:`FALLBACKS` other than "none"; default "full-throttle-descent": both
        throttles at their upper limit, the flight-path angle a decision variable of the NLP,
        the speed fixed. Before the loss of level trim its solved flight-path angle is a
        climb (>= 0); at the loss it is 0 (the level trim at full throttle); beyond, a descent.

    Returns
    -------
    TrimResult
        ``kind`` "fallback-descent" or "fallback-climb", ``gamma_rad`` the solved angle.

    Raises
    ------
    TrimError
        The fallback is not trimmable (``binding`` names the limit).
    """
    tr = model if isinstance(model, Trimmer) else Trimmer(model)
    return tr.solve_fallback(altitude_m, speed_m_s, t_ice_min, maneuver, fallback=fallback,
                             **condition)


def trim_sweep(model: Model | Trimmer, vary: str = "t_ice_min",
               values: Iterable[float] = (), *, progress: Callable[[int, int], None] | None = None,
               **condition: Any) -> list[TrimResult | TrimError]:
    """Trim along one varying argument of :func:`trim`, warm-starting each point.

    Parameters
    ----------
    model
        A model (a :class:`Trimmer` is built once) or an existing Trimmer.
    vary
        The argument that varies: "t_ice_min", "speed_m_s", "altitude_m", "mass_kg", ...
    values
        Its values, in order (neighbours warm-start each other).
    progress
        Called as ``progress(done, total)`` after each point.
    condition
        The other arguments of :func:`trim`, ``fallback`` among them (where the requested trim
        does not exist, the point is the fallback's trim, as :func:`trim` gives it).

    Returns
    -------
    list
        One :class:`TrimResult` or :class:`TrimError` per value (infeasible points do not stop
        the sweep).
    """
    tr = model if isinstance(model, Trimmer) else Trimmer(model)
    base = {"altitude_m": 4450.0, "speed_m_s": 125.0, "t_ice_min": 0.0, "maneuver": "level"}
    base.update(condition)
    vals = list(values)
    out: list[TrimResult | TrimError] = []
    prev: TrimResult | TrimError | None = None
    for i, v in enumerate(vals):
        kw = dict(base)
        kw[vary] = v
        pos = {k: kw.pop(k) for k in ("altitude_m", "speed_m_s", "t_ice_min", "maneuver")}
        fallback = kw.pop("fallback", "none")
        try:
            r = tr.solve(pos["altitude_m"], pos["speed_m_s"], pos["t_ice_min"], pos["maneuver"],
                         warm_start=prev, **kw)
            prev = r
            out.append(r)
        except TrimError as exc:
            prev = exc if exc.z_relaxed is not None else prev
            if fallback == "none":
                out.append(detached(exc))
            else:  # as trim(..., fallback=...): the fallback trim, or its own TrimError
                try:
                    out.append(tr.solve_or_fallback(
                        pos["altitude_m"], pos["speed_m_s"], pos["t_ice_min"],
                        pos["maneuver"], fallback=fallback, **kw))
                except TrimError as fb_exc:
                    out.append(detached(fb_exc))
        if progress:
            progress(i + 1, len(vals))
    return out


def detached(exc: BaseException) -> BaseException:
    """``exc`` without its traceback (and those of the exceptions it was raised from), to be
    kept as a result.

    A caught exception's traceback holds the frames it passed through, and their locals: a
    sweep that keeps its infeasible points' :class:`TrimError` objects kept every frame of
    every solve alive, and with them results the caller had long dropped (the explorer's
    workers grew by about 0.8 MB per configuration whatever their cache sizes).
    """
    seen: set[int] = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        e.__traceback__ = None
        e = e.__cause__ or e.__context__
    return exc


@dataclass(frozen=True)
class Exposure:
    """Result of :func:`max_exposure`."""

    t_max_min: float
    binding: str | None
    message: str
    last_trim: TrimResult | None


#: The condition keywords of :meth:`Trimmer.solve` beyond altitude, speed and manoeuvre.
SOLVE_KEYWORDS: tuple[str, ...] = ("gamma_deg", "bank_deg", "load_factor", "sideslip_deg",
                                   "failed_engine", "failed_throttle", "throttle", "alpha_deg",
                                   "mass_kg")


def check_keywords(func: str, given: Any, allowed: Any) -> None:
    """Raise a one-line TypeError for a keyword ``func`` does not take, naming the nearest."""
    import difflib

    allowed = list(allowed)
    for k in given:
        if k not in allowed:
            near = difflib.get_close_matches(k, allowed, n=1, cutoff=0.5)
            raise TypeError(f"{func}() got an unexpected keyword {k!r}"
                            + (f"; did you mean {near[0]!r}?" if near else
                               f"; valid: {', '.join(allowed)}"))


def max_exposure(model: Model | Trimmer, altitude_m: float = 4450.0, speed_m_s: float = 125.0,
                 maneuver: str = "level", *, t_hi: float | None = None, tol_min: float = 1e-3,
                 **condition: Any) -> Exposure:
    """Longest ice exposure for which a condition stays trimmable, by bisection on t_ice.

    ``altitude_m`` [m], ``speed_m_s`` [m/s] and ``maneuver`` name the condition; ``condition``
    takes the further keywords of :meth:`Trimmer.solve` (:data:`SOLVE_KEYWORDS`: gamma_deg,
    bank_deg, load_factor, sideslip_deg, failed_engine, failed_throttle, throttle, alpha_deg,
    mass_kg); ``t_hi`` [min] ends the search (default the model's last ice time) and
    ``tol_min`` [min] is the bisection's resolution. A misspelt keyword is a one-line
    TypeError naming the nearest one.

    Returns ``t_max_min = t_hi`` with ``binding=None`` if the condition is trimmable throughout.
    """
    check_keywords("max_exposure", condition, SOLVE_KEYWORDS + ("altitude_m", "speed_m_s",
                                                                "maneuver", "t_hi", "tol_min"))
    tr = model if isinstance(model, Trimmer) else Trimmer(model)
    t_hi = tr.model.t_model_max_min if t_hi is None else t_hi
    base = {"altitude_m": altitude_m, "speed_m_s": speed_m_s, "maneuver": maneuver}
    base.update(condition)
    pos = [base.pop(k) for k in ("altitude_m", "speed_m_s")]
    man = base.pop("maneuver")

    def attempt(t: float, ws: TrimResult | None) -> TrimResult | TrimError:
        try:
            return tr.solve(pos[0], pos[1], t, man, warm_start=ws, **base)
        except TrimError as exc:
            return detached(exc)

    lo_r = attempt(0.0, None)
    if isinstance(lo_r, TrimError):
        return Exposure(0.0, lo_r.binding, str(lo_r), None)
    hi_r = attempt(t_hi, lo_r)
    if isinstance(hi_r, TrimResult):
        return Exposure(t_hi, None, f"trimmable up to t_ice = {t_hi:g} min", hi_r)
    lo, hi = 0.0, t_hi
    last_err: TrimError = hi_r
    while hi - lo > tol_min:
        mid = 0.5 * (lo + hi)
        r = attempt(mid, lo_r)
        if isinstance(r, TrimResult):
            lo, lo_r = mid, r
        else:
            hi, last_err = mid, r
    return Exposure(lo, last_err.binding, str(last_err), lo_r)

