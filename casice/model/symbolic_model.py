"""The aircraft as one CasADi graph: atmosphere, engines, iced aerodynamics, 6-DOF equations."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import casadi as ca
import numpy as np

from .aircraft import Aircraft, load_aircraft
from .atmosphere import G0_M_S2, isa
from .icing import IcingModel, load_icing_params, resolve_channels
from .weather import Weather, ice_rate_expression, load_weather, thesis_band

__all__ = [
    "ALPHA_CAP_RAD",
    "DIST_NAMES",
    "DIST_UNITS",
    "INPUT_NAMES",
    "LAT_IDX",
    "LAT_INPUTS",
    "LAT_INPUT_IDX",
    "LAT_STATES",
    "LON_IDX",
    "LON_INPUTS",
    "LON_INPUT_IDX",
    "LON_STATES",
    "INPUT_UNITS",
    "Model",
    "ModelInputError",
    "OUTPUT_NAMES",
    "PARAM_NAMES",
    "PARAM_UNITS",
    "STATE_NAMES",
    "STATE_UNITS",
    "UNCERTAIN_EXTRA_NAMES",
    "body_force_coefficients",
    "build_model",
    "relative_air",
]

#: State vector x (12): speed, aerodynamic angles, body rates, Euler angles, NED position/altitude.
STATE_NAMES: tuple[str, ...] = (
    "V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "x_N", "y_E", "h",
)  # fmt: skip
STATE_UNITS: tuple[str, ...] = (
    "m/s", "rad", "rad", "rad/s", "rad/s", "rad/s", "rad", "rad", "rad", "m", "m", "m",
)  # fmt: skip
#: Input vector u (7): split elevators and ailerons (trailing edge down positive), rudder
#: (trailing edge left positive) and one throttle per engine (fraction of maximum thrust).
INPUT_NAMES: tuple[str, ...] = ("de_L", "de_R", "da_L", "da_R", "dr", "thr_L", "thr_R")
INPUT_UNITS: tuple[str, ...] = ("rad", "rad", "rad", "rad", "rad", "-", "-")
#: Parameter vector p (5): ice time, mass, ice-counter band and melt rate.
PARAM_NAMES: tuple[str, ...] = ("t_ice_min", "mass_kg", "h_ice_min_m", "h_ice_max_m", "melt_rate")
PARAM_UNITS: tuple[str, ...] = ("min", "kg", "m", "m", "min/min")
#: Outputs of ``Model.out``.
OUTPUT_NAMES: tuple[str, ...] = (
    "alpha", "beta", "n_z", "CL", "CD", "CY", "Cl", "Cm", "Cn", "qbar_Pa", "mach", "thrust_N",
    "t_ice_min", "alpha_stall", "stall_margin", "alpha_dot", "beta_dot", "gamma",
)  # fmt: skip
OUTPUT_UNITS: tuple[str, ...] = (
    "rad", "rad", "g", "-", "-", "-", "-", "-", "-", "Pa", "-", "N",
    "min", "rad", "rad", "rad/s", "rad/s", "rad",
)  # fmt: skip

#: Disturbance vector w (13) of :attr:`Model.f_dist`: the steady wind in NED axes, its gradient
#: with altitude (wind shear), the body-axis gust velocities (turbulence, discrete gusts), the
#: rotary gusts, and a shift of the centre of gravity aft along the body x-axis (ice mass).
DIST_NAMES: tuple[str, ...] = (
    "W_N", "W_E", "W_D", "dW_N_dh", "dW_E_dh", "dW_D_dh", "u_g", "v_g", "w_g",
    "p_g", "q_g", "r_g", "dx_cg_aft_m",
)  # fmt: skip
DIST_UNITS: tuple[str, ...] = (
    "m/s", "m/s", "m/s", "1/s", "1/s", "1/s", "m/s", "m/s", "m/s",
    "rad/s", "rad/s", "rad/s", "m",
)  # fmt: skip

#: Longitudinal and lateral-directional states of the decoupled 4x4 systems, and their inputs.
LON_STATES: tuple[str, ...] = ("V", "alpha", "q", "theta")
LON_INPUTS: tuple[str, ...] = ("de_L", "de_R", "thr_L", "thr_R")
LAT_STATES: tuple[str, ...] = ("beta", "p", "r", "phi")
LAT_INPUTS: tuple[str, ...] = ("da_L", "da_R", "dr")
#: Indices of those states in x (and of the inputs in u).
LON_IDX: tuple[int, ...] = tuple(STATE_NAMES.index(n) for n in LON_STATES)
LAT_IDX: tuple[int, ...] = tuple(STATE_NAMES.index(n) for n in LAT_STATES)
LON_INPUT_IDX: tuple[int, ...] = tuple(INPUT_NAMES.index(n) for n in LON_INPUTS)
LAT_INPUT_IDX: tuple[int, ...] = tuple(INPUT_NAMES.index(n) for n in LAT_INPUTS)
#: Structural cap on the trim angle of attack [rad] where no stall table gives a lower one: the
#: linear derivative sets (Ce500, Learjet 24) carry no stall information, and 20 deg is beyond
#: any business jet's clean stall.
ALPHA_CAP_RAD: float = math.radians(20.0)

#: Icing-model parameters of :attr:`Model.f_uncertain` after the blend vector: the multiplier
#: of the drag factor's alpha coefficient b_D [-] and the stall-table shift [deg].
UNCERTAIN_EXTRA_NAMES: tuple[str, ...] = ("b_D_scale", "stall_shift_deg")

#: Function options: common-subexpression elimination (the build-up evaluates sin(alpha) and the
#: like in several places).
CSE_OPTS: dict[str, bool] = {"cse": True}

_T = TypeVar("_T")


class ModelInputError(ValueError):
    """A vector built by name got an unknown name or a non-numeric value."""


@dataclass(frozen=True)
class _Sym:
    x: ca.SX
    u: ca.SX
    p: ca.SX


class Model:
    """The aircraft model: CasADi Functions and the names, units and defaults of their vectors.

    Attributes
    ----------
    f : casadi.Function
        ``casice_dynamics(x[12], u[7], p[5]) -> xdot[12]``, SI units and radians.
    out : casadi.Function
        ``casice_outputs(x, u, p) -> y`` with :data:`OUTPUT_NAMES`.
    aero : casadi.Function
        ``casice_aero(x, u, p, alpha_dot, beta_dot) -> (CL, CD, CY, Cl, Cm, Cn)``: wind-axis force
        and stability-axis moment coefficients, with the rates of the aerodynamic angles given.
    specific_force : casadi.Function
        ``casice_specific_force(x, u, p) -> f_b[3]``: aerodynamic plus thrust force per unit mass
        in body axes [m/s^2] (the body-axis inertial acceleration minus gravity, what an
        accelerometer at the cg reads); ``|f_b| / g0`` is the load factor.
    """

    nx: int = len(STATE_NAMES)
    nu: int = len(INPUT_NAMES)
    np: int = len(PARAM_NAMES)
    state_names = STATE_NAMES
    state_units = STATE_UNITS
    input_names = INPUT_NAMES
    input_units = INPUT_UNITS
    param_names = PARAM_NAMES
    param_units = PARAM_UNITS
    output_names = OUTPUT_NAMES
    output_units = OUTPUT_UNITS

    def __init__(self, aircraft: Aircraft, icing: IcingModel, icing_preset: str,
                 control_icing: bool, icing_model: str, weather: Weather | None = None,
                 anti_ice: bool = False, unbled_aircraft: Aircraft | None = None):
        self._blend_fn: ca.Function | None = None
        self._jac_fn: ca.Function | None = None
        self._cache: dict[str, Any] = {}
        self._aero_blend_fn: ca.Function | None = None
        self.aircraft = aircraft
        self.icing = icing
        self.icing_preset = icing_preset
        self.control_icing = control_icing
        self.icing_model = icing_model
        #: The weather the ice counter's rate comes from (default: the thesis band of the
        #: model parameters h_ice_min_m, h_ice_max_m, melt_rate, exactly as before issue 24).
        self.weather: Weather = weather if weather is not None else thesis_band(
            icing.params.h_min_m, icing.params.h_max_m, icing.params.melt_rate, True)
        #: Anti-ice on: no growth on the protected surfaces, available thrust times (1 - b).
        self.anti_ice = bool(anti_ice)
        #: The aircraft before the anti-ice bleed (``aircraft`` has the bled engines).
        self.unbled_aircraft = unbled_aircraft if unbled_aircraft is not None else aircraft
        self.default_params = np.array(
            [0.0, aircraft.mass_kg, icing.params.h_min_m, icing.params.h_max_m,
             icing.params.melt_rate]
        )
        sym = _Sym(ca.SX.sym("x", 12), ca.SX.sym("u", 7), ca.SX.sym("p", 5))
        self._sym = sym
        self._stall_fn = _stall_angle_table(aircraft, icing)
        xdot, outs, aero_fn, spf = _build_equations(aircraft, icing, sym, self._stall_fn)
        self.f = ca.Function("casice_dynamics", [sym.x, sym.u, sym.p], [xdot],
                             ["x", "u", "p"], ["xdot"], CSE_OPTS)
        self.out = ca.Function("casice_outputs", [sym.x, sym.u, sym.p], [ca.vertcat(*outs)],
                               ["x", "u", "p"], ["y"], CSE_OPTS)
        self.aero = aero_fn
        self.specific_force = ca.Function(
            "casice_specific_force", [sym.x, sym.u, sym.p], [spf], ["x", "u", "p"], ["f_b"],
            CSE_OPTS)

    def ice_rate(self, h: Any, V: Any, t_min: Any, p: Any, smooth_m: float | None = None
                 ) -> Any:
        """d t_ice / d t [min per s] of the ice counter at altitude ``h`` and airspeed ``V``.

        The thesis band of the parameters (``p[2:5]``, the default weather): exactly
        :meth:`casice.model.icing.IcingModel.ice_rate`. Any other weather:
        :func:`casice.model.weather.ice_rate_expression` (accretion physics, melting, the 10-min
        cap,
        anti-ice). ``smooth_m``: smooth cloud edges for IPOPT (not for the band of the
        parameters, whose smooth form lives in :mod:`casice.simulation.escape`).
        """
        if self.weather.band_from_params:
            return self.icing.ice_rate(h, t_min, p[2], p[3], p[4])
        ac = self.aircraft
        return ice_rate_expression(self.weather, h, V, t_min, ac.accretion_chord_m,
                                   ac.thickness_ratio, self.icing.params.t_model_max_min,
                                   1.0 if self.anti_ice else 0.0, smooth_m)

    # -- vectors by name ---------------------------------------------------------------------
    @staticmethod
    def _vector(names: tuple[str, ...], base: np.ndarray, kind: str, kw: dict[str, Any]
                ) -> np.ndarray:
        v = np.array(base, dtype=float)
        for k, val in kw.items():
            if k not in names:
                raise ModelInputError(f"unknown {kind} name {k!r}; valid: {', '.join(names)}")
            try:
                v[names.index(k)] = float(val)
            except (TypeError, ValueError):
                raise ModelInputError(f"{kind} {k!r} must be a number, got {val!r}") from None
        return v

    def x(self, **kw: float) -> np.ndarray:
        """State vector from names (SI, rad); unspecified states are 0 except V = 125, h = 4450.

        Example: ``model.x(V=125, alpha=0.05, h=4450)``.
        """
        base = np.zeros(12)
        base[0], base[11] = 125.0, 4450.0
        return self._vector(STATE_NAMES, base, "state", kw)

    def u(self, **kw: float) -> np.ndarray:
        """Input vector from names (rad, throttle fraction); unspecified inputs are 0.

        Besides the split names, ``de`` sets both elevators, ``da`` sets ``da_L = da`` and
        ``da_R = -da`` (positive rolls right), ``thr`` both throttles.
        """
        base = np.zeros(7)
        if "de" in kw:
            base[0] = base[1] = float(kw.pop("de"))
        if "da" in kw:
            da = float(kw.pop("da"))
            base[2], base[3] = da, -da
        if "thr" in kw:
            base[5] = base[6] = float(kw.pop("thr"))
        return self._vector(INPUT_NAMES, base, "input", kw)

    def p(self, **kw: float) -> np.ndarray:
        """Parameter vector from names; defaults from the aircraft and icing files."""
        return self._vector(PARAM_NAMES, self.default_params, "parameter", kw)

    def input_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of u from the aircraft limits."""
        lim = self.aircraft.limits
        lo = np.array([lim["elevator"][0]] * 2 + [lim["aileron"][0]] * 2 + [lim["rudder"][0]]
                      + [lim["throttle"][0]] * 2)
        hi = np.array([lim["elevator"][1]] * 2 + [lim["aileron"][1]] * 2 + [lim["rudder"][1]]
                      + [lim["throttle"][1]] * 2)
        return lo, hi

    def outputs(self, x: Any, u: Any, p: Any) -> dict[str, float]:
        """Numeric outputs as a dict keyed by :data:`OUTPUT_NAMES` (the point is validated)."""
        y = np.asarray(self.out(*self.check_point(x, u, p))).ravel()
        return dict(zip(OUTPUT_NAMES, (float(v) for v in y), strict=True))

    def alpha_stall_rad(self, t_ice_min: float) -> float | None:
        """Angle of attack of maximum static lift at an ice time [rad]; None without tables."""
        if self._stall_fn is None:
            return None
        t = min(max(float(t_ice_min), 0.0), self.icing.params.t_model_max_min)
        if "lift" not in self.icing.channels:
            t = 0.0
        if not hasattr(self, "_stall_cache"):  # the table is linear in t: sample it once
            ts = np.arange(0.0, self.icing.params.t_model_max_min + 1e-9, 0.25)
            self._stall_cache = (ts, np.array([float(self._stall_fn(v)) for v in ts]))
        return float(np.interp(t, *self._stall_cache))

    def cached(self, key: str, build: Callable[[], _T]) -> _T:
        """A per-model object built once on first use (solvers, Jacobians, derivative tables).

        The one cache of the model: modules that build CasADi Functions from it keep them here
        under their own key instead of module-level weak dictionaries.
        """
        try:
            return self._cache[key]
        except KeyError:
            obj = self._cache[key] = build()
            return obj

    def jacobian_function(self) -> ca.Function:
        """``casice_linearization(x, u, p) -> (A, B)``: the exact, dense ``df/dx``, ``df/du``.

        The one Jacobian factory of the model (built on first use and kept); linearization,
        simulation and code generation use it.
        """
        if self._jac_fn is None:
            x, u, p = self._sym.x, self._sym.u, self._sym.p
            xd = self.f(x, u, p)
            self._jac_fn = ca.Function(
                "casice_linearization", [x, u, p],
                [ca.densify(ca.jacobian(xd, x)), ca.densify(ca.jacobian(xd, u))],
                ["x", "u", "p"], ["A", "B"], CSE_OPTS)
        return self._jac_fn

    @property
    def reference_condition(self) -> tuple[float, float]:
        """The aircraft's reference altitude [m] and true airspeed [m/s] (its file's
        ``[reference]``; the thesis condition, 4450 m and 125 m/s, where the file gives none)."""
        ref = self.aircraft.reference
        return float(ref.get("h_m", 4450.0)), float(ref.get("V_m_s", 125.0))

    def alpha_cap_rad(self, t_ice_min: float) -> float:
        """Highest angle of attack a trim may use at an ice time [rad]: the iced stall angle
        (from the lift table), capped at :data:`ALPHA_CAP_RAD`."""
        a = self.alpha_stall_rad(t_ice_min)
        return min(a if a is not None else ALPHA_CAP_RAD, ALPHA_CAP_RAD)

    @property
    def factor_names(self) -> tuple[str, ...]:
        """Icing factors of this model, in the order of the blend vector of :attr:`f_blend`."""
        return self.icing.factor_names

    @property
    def f_blend(self) -> ca.Function:
        """``casice_dynamics_blend(x, u, p, s) -> xdot``: the dynamics with every icing factor
        blended, ``k = k_clean + s_i (k_i - k_clean)`` (order :attr:`factor_names`).

        ``s = 1`` is :attr:`f` exactly; ``s_i = 0`` puts factor i back to its clean value. Its
        derivatives with respect to ``s`` are the exact sensitivities to each icing factor.
        Built on first use.
        """
        if self._blend_fn is None:
            s = ca.SX.sym("s", len(self.factor_names))
            blend = dict(zip(self.factor_names, ca.vertsplit(s), strict=True))
            xdot, _, aero, _ = _build_equations(self.aircraft, self.icing, self._sym,
                                             self._stall_fn, blend, s)
            self._blend_fn = ca.Function(
                "casice_dynamics_blend", [self._sym.x, self._sym.u, self._sym.p, s], [xdot],
                ["x", "u", "p", "s"], ["xdot"], CSE_OPTS)
            self._aero_blend_fn = aero
        return self._blend_fn

    @property
    def f_dist(self) -> ca.Function:
        """``casice_dynamics_dist(x, u, p, w) -> xdot``: the dynamics in a disturbed atmosphere.

        ``w`` (:data:`DIST_NAMES`, 13) holds the steady wind ``W`` in NED axes [m/s], its
        altitude gradient ``dW/dh`` [1/s], body-axis gust velocities ``u_g, v_g, w_g`` [m/s],
        rotary gusts ``p_g, q_g, r_g`` [rad/s] and an aft shift of the c.g. [m]. Built from the
        same equations as :attr:`f` (on first use):

        - the states ``V, alpha, beta`` are the velocity relative to the steady air mass (the
          wind); the kinematics see the inertial velocity, ``x_N, y_E, h`` rates plus ``W``;
        - the aerodynamics (dynamic pressure, Mach, coefficients, the thrust lapse with Mach)
          see the velocity relative to the gusts, ``(u - u_g, v - v_g, w - w_g)``, and the
          rates ``p - p_g, q - q_g, r - r_g`` (Etkin's convention: ``q_g = -dw_g/dx``,
          ``r_g = dv_g/dx``, ``p_g = dw_g/dy``); the alpha-dot and beta-dot terms use the rates
          of the air-mass-relative angles (a gust's own rate does not enter them);
        - a wind that changes along the path (shear, ``dW/dt = dW/dh * dh/dt``) adds the
          inertial term ``-R_bn dW/dt`` to the air-relative acceleration (the ``omega x W``
          terms cancel); a steady uniform wind changes nothing but the ground track;
        - the c.g. shift ``dx`` moves the moment reference: ``M += -dx F_z``, ``N += dx F_y``
          with the aerodynamic body forces (the model has no c.g. parameter of its own).

        With ``w = 0`` it equals :attr:`f` to the last bit (the increments are exact zeros).
        """
        return self.cached("f_dist", lambda: self._dist_functions()[0])

    @property
    def out_dist(self) -> ca.Function:
        """``casice_outputs_dist(x, u, p, w) -> y``: :attr:`out` in a disturbed atmosphere.

        ``alpha``, ``beta``, ``qbar_Pa``, ``mach``, the coefficients and the stall margin are
        the aerodynamic (gust-relative) values; ``gamma`` is the inertial flight-path angle.
        ``w = 0`` gives :attr:`out`.
        """
        return self.cached("out_dist", lambda: self._dist_functions()[1])

    def _dist_functions(self) -> tuple[ca.Function, ca.Function]:
        def build() -> tuple[ca.Function, ca.Function]:
            w = ca.SX.sym("w", len(DIST_NAMES))
            xdot, outs, _, _ = _build_equations(self.aircraft, self.icing, self._sym,
                                                self._stall_fn, dist=w)
            args = [self._sym.x, self._sym.u, self._sym.p, w]
            f = ca.Function("casice_dynamics_dist", args, [xdot], ["x", "u", "p", "w"],
                            ["xdot"], CSE_OPTS)
            o = ca.Function("casice_outputs_dist", args, [ca.vertcat(*outs)],
                            ["x", "u", "p", "w"], ["y"], CSE_OPTS)
            return f, o

        return self.cached("dist_functions", build)

    @property
    def aero_blend(self) -> ca.Function:
        """``casice_aero_blend(x, u, p, s, alpha_dot, beta_dot) -> (CL, CD, CY, Cl, Cm, Cn)``:
        :attr:`aero` with the factors blended as in :attr:`f_blend` (``s = 1`` is :attr:`aero`).
        Built on first use (together with :attr:`f_blend`)."""
        if self._aero_blend_fn is None:
            _ = self.f_blend
        assert self._aero_blend_fn is not None
        return self._aero_blend_fn

    @property
    def uncertain_names(self) -> tuple[str, ...]:
        """Entries of the vector ``theta`` of :attr:`f_uncertain`: the blend of every factor
        (:attr:`factor_names`), then ``b_D_scale`` and ``stall_shift_deg``."""
        return (*self.factor_names, *UNCERTAIN_EXTRA_NAMES)

    @property
    def f_uncertain(self) -> ca.Function:
        """``casice_dynamics_uq(x, u, p, theta) -> xdot``: :attr:`f_blend` with two more
        icing-model parameters as runtime inputs, for uncertainty studies
        (:mod:`casice.analysis.uq`).

        ``theta`` (order :attr:`uncertain_names`) is the blend vector ``s`` (``s_CD0`` scales
        the drag factor's ``a_D``, ``s_CLa`` the kL slope, each linear factor's ``s`` its
        5-minute change), the multiplier of ``b_D`` [-] and the stall-table shift [deg]
        (:meth:`casice.model.icing.IcingModel.factors`). ``theta = (1, ..., 1, 1, 0)`` is
        :attr:`f` exactly. Built on first use, with :attr:`aero_uncertain`.
        """
        if getattr(self, "_uq_fn", None) is None:
            n = len(self.factor_names)
            th = ca.SX.sym("theta", n + len(UNCERTAIN_EXTRA_NAMES))
            blend = dict(zip(self.factor_names, ca.vertsplit(th[:n]), strict=True))
            kw = {"b_D_scale": th[n], "stall_shift_deg": th[n + 1]}
            xdot, _, aero, _ = _build_equations(self.aircraft, self.icing, self._sym,
                                             self._stall_fn, blend, th, kw)
            self._uq_fn = ca.Function(
                "casice_dynamics_uq", [self._sym.x, self._sym.u, self._sym.p, th], [xdot],
                ["x", "u", "p", "theta"], ["xdot"], CSE_OPTS)
            ad, bd = ca.SX.sym("alpha_dot"), ca.SX.sym("beta_dot")
            args = [self._sym.x, self._sym.u, self._sym.p, th, ad, bd]
            self._aero_uq_fn = ca.Function(
                "casice_aero_uq", args, aero.call(args),
                ["x", "u", "p", "theta", "alpha_dot", "beta_dot"],
                ["CL", "CD", "CY", "Cl", "Cm", "Cn"])
        return self._uq_fn

    @property
    def aero_uncertain(self) -> ca.Function:
        """``(x, u, p, theta, alpha_dot, beta_dot) -> (CL, CD, CY, Cl, Cm, Cn)`` with the
        factors of :attr:`f_uncertain` (built with it)."""
        if getattr(self, "_aero_uq_fn", None) is None:
            _ = self.f_uncertain
        return self._aero_uq_fn

    def check_point(self, x: Any, u: Any, p: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Validate a state, input and parameter vector; return them as float arrays.

        Raises
        ------
        ModelInputError
            Wrong length, a non-finite entry, a non-positive speed or mass, or an ice time
            outside 0 and :attr:`t_model_max_min` (one line naming the value).
        """
        out = []
        for v, n, kind in ((x, 12, "state"), (u, 7, "input"), (p, 5, "parameter")):
            try:
                a = np.asarray(v, dtype=float).ravel()
            except (TypeError, ValueError):
                raise ModelInputError(f"the {kind} vector must be numeric, got {v!r}") from None
            if a.size != n:
                names = {12: STATE_NAMES, 7: INPUT_NAMES, 5: PARAM_NAMES}[n]
                raise ModelInputError(f"the {kind} vector must have {n} entries "
                                      f"({', '.join(names)}), got {a.size}")
            out.append(a)
        xa, ua, pa = out
        if not (np.isfinite(xa).all() and np.isfinite(ua).all() and np.isfinite(pa).all()):
            for a, names, kind in ((xa, STATE_NAMES, "state"), (ua, INPUT_NAMES, "input"),
                                   (pa, PARAM_NAMES, "parameter")):
                bad = np.flatnonzero(~np.isfinite(a))
                if bad.size:
                    raise ModelInputError(f"{kind} {names[bad[0]]!r} must be finite, got "
                                          f"{a[bad[0]]}")
        V, mass, t_ice = xa[0], pa[1], pa[0]
        if not V > 0:
            raise ModelInputError(f"state 'V' (airspeed) must be positive, got {V:g} m/s")
        if not mass > 0:
            raise ModelInputError(f"parameter 'mass_kg' must be positive, got {mass:g} kg")
        if not 0.0 <= t_ice <= self.icing.params.t_model_max_min:
            raise ModelInputError(f"ice time t_ice_min = {t_ice:g} min is outside the model "
                                  f"range 0-{self.t_model_max_min:g} min")
        return xa, ua, pa

    def point(self, point: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, u, p)`` of a trim result (anything with ``x``, ``u``, ``p``) or of a tuple,
        validated by :meth:`check_point`."""
        if all(hasattr(point, n) for n in ("x", "u", "p")) and not isinstance(point, tuple):
            return self.check_point(point.x, point.u, point.p)
        try:
            x, u, p = point
        except (TypeError, ValueError):
            raise ModelInputError("the point must be a trim result or an (x, u, p) tuple of "
                                  "numbers") from None
        return self.check_point(x, u, p)

    @property
    def beyond_severe(self) -> str:
        """"hold" (effects held past the end of their data, default) or "extrapolate"."""
        return self.icing.beyond_severe

    def uncalibrated(self, t_ice_min: float) -> bool:
        """True where a result at this ice time uses effects extrapolated past the icing data
        (``beyond_severe="extrapolate"`` and t beyond :attr:`t_severe_min`, ice on)."""
        return (self.icing.extrapolated and self.icing_preset != "nominal"
                and float(t_ice_min) > self.t_severe_min + 1e-12)

    @property
    def t_severe_min(self) -> float:
        """Ice time at which the icing data end [min] (5 min for the shipped sets)."""
        return self.icing.params.t_severe_min

    @property
    def t_model_max_min(self) -> float:
        """Largest ice time the model is calibrated for [min]."""
        return self.icing.params.t_model_max_min

    def describe(self) -> str:
        """One line naming the aircraft and the icing configuration."""
        ctl = "with" if self.control_icing else "without"
        extra = ""
        if self.icing.extrapolated and self.icing_preset != "nominal":
            extra = (f"; linear factors extrapolated beyond {self.t_severe_min:g} min "
                     "(uncalibrated)")
        return (f"{self.aircraft.title}; icing model {self.icing_model}, preset "
                f"'{self.icing_preset}' {ctl} control-surface icing{extra}")


def _stall_angle_table(ac: Aircraft, icing: IcingModel) -> ca.Function | None:
    """alpha at maximum static lift vs ice time (numeric, from the lift table), as a 1-D bspline."""
    if "F_L" not in icing.tables:
        return None
    a = ca.SX.sym("a")
    t = ca.SX.sym("t")
    fac = icing.factors(a, t)
    cl = ca.Function("cl", [a, t], [fac["CLa"] * fac["F_L"] * ac.CLa * (a - ac.alpha0_rad)])
    ts = np.arange(0.0, icing.params.t_model_max_min + 1e-9, 0.25)
    al = np.radians(np.arange(0.0, 30.0, 0.01))
    clm = cl.map(len(al))
    stall = []
    for tv in ts:
        vals = np.asarray(clm(al, np.full(len(al), tv))).ravel()
        stall.append(al[int(np.argmax(vals))])
    return ca.interpolant("alpha_stall", "linear", [ts], np.array(stall))


def body_force_coefficients(CL: Any, CD: Any, CY: Any, alpha: Any) -> tuple[Any, Any, Any]:
    """Aerodynamic force coefficients along the body axes from lift, drag and side force.

    Lift and drag act in the stability x-z plane (drag along −x_s, lift along −z_s) and are
    rotated by alpha to body axes; the side force CY acts along the body (= stability) y-axis
    and is used as tabulated, with no drag projection added (Stevens, Lewis & Johnson, *Aircraft
    Control and Simulation*, 3rd ed., §2.3 and eq. 2.3-9: the body-axis build-up
    ``CX = −CD cos α + CL sin α``, ``CZ = −CD sin α − CL cos α``; TU Delft AE3212 lecture notes,
    Mulder et al., and Roskam, *Airplane Flight Dynamics* I §1.8, where CY and CY_beta are
    stability-axis side-force data that already contain whatever drag projection the
    measurement saw).

    Returns
    -------
    (Cx, Cy, Cz)
        Body-axis force coefficients (x forward, y right, z down).
    """
    ca_, sa = ca.cos(alpha), ca.sin(alpha)
    return -CD * ca_ + CL * sa, CY, -CD * sa - CL * ca_


def relative_air(V: Any, alpha: Any, beta: Any, pr: Any, qr: Any, rr: Any, w: Any
                 ) -> tuple[Any, ...]:
    """Speed, angles and body rates relative to the gusts in ``w`` (see :attr:`Model.f_dist`).

    Written as the state values plus increments that are exact zeros when the gusts are zero
    (``sqrt(V*V) == V`` in IEEE arithmetic), so the disturbed graph reproduces the undisturbed
    one bit for bit at ``w = 0``.

    Parameters
    ----------
    V, alpha, beta : CasADi expression
        Airspeed [m/s] and aerodynamic angles [rad] relative to the steady air mass.
    pr, qr, rr : CasADi expression
        Body rates [rad/s].
    w : CasADi expression
        The disturbance vector (:data:`DIST_NAMES`; entries 6-11 are used).

    Returns
    -------
    (V_a, alpha_a, beta_a, p_a, q_a, r_a)
        Relative to the gusts.
    """
    ug, vg, wg, pg, qg, rg = (w[i] for i in range(6, 12))
    uu = V * ca.cos(alpha) * ca.cos(beta)
    vv = V * ca.sin(beta)
    ww = V * ca.sin(alpha) * ca.cos(beta)
    ur, vr, wr = uu - ug, vv - vg, ww - wg
    V_a = ca.sqrt(V * V - 2 * (uu * ug + vv * vg + ww * wg) + (ug * ug + vg * vg + wg * wg))
    alpha_a = alpha + (ca.atan2(wr, ur) - ca.atan2(ww, uu))
    # atan2 forms with the same structure on both sides (a quotient like vv / V would be
    # simplified symbolically and break the exact zero)
    beta_a = beta + (ca.atan2(vr, ca.sqrt(ur * ur + wr * wr))
                     - ca.atan2(vv, ca.sqrt(uu * uu + ww * ww)))
    return V_a, alpha_a, beta_a, pr - pg, qr - qg, rr - rg


def _build_equations(ac: Aircraft, icing: IcingModel, s: _Sym, stall_fn: ca.Function | None,
                     blend: dict[str, Any] | None = None, blend_sym: ca.SX | None = None,
                     factor_kw: dict[str, Any] | None = None, dist: ca.SX | None = None
                     ) -> tuple[ca.SX, list[ca.SX], ca.Function | None, ca.SX]:
    x, u, p = s.x, s.u, s.p
    V, alpha, beta, pr, qr, rr, phi, theta, _psi, _xn, _ye, h = ca.vertsplit(x)
    de_L, de_R, da_L, da_R, dr, thr_L, thr_R = ca.vertsplit(u)
    t_ice, mass = p[0], p[1]
    d = ac.derivatives
    S, c, b = ac.S_m2, ac.c_m, ac.b_m
    # the motion the aerodynamics see: the states themselves, or relative to the gusts
    # (f_dist); the kinematic terms below keep the states
    if dist is None:
        V_a, alpha_a, beta_a, p_a, q_a, r_a = V, alpha, beta, pr, qr, rr
    else:
        V_a, alpha_a, beta_a, p_a, q_a, r_a = relative_air(V, alpha, beta, pr, qr, rr, dist)

    atm = isa(h)
    rho, a_snd = atm.rho_kg_m3, atm.a_m_s
    qbar = 0.5 * rho * V_a**2
    mach = V_a / a_snd
    sigma = rho / 1.225

    # engines: thrust along body x at lateral position y (right positive), z below cg
    thrusts = []
    for eng, thr in zip(ac.engines, (thr_L, thr_R), strict=True):
        a1, a2 = eng.lapse_mach
        tmax = eng.thrust_sl_static_N * sigma**eng.lapse_sigma_exponent * (
            1 + a1 * mach + a2 * mach**2)
        thrusts.append(thr * tmax)
    T = thrusts[0] + thrusts[1]
    N_T = -sum(tr * eng.y_m for tr, eng in zip(thrusts, ac.engines, strict=True))
    M_T = sum(tr * eng.z_m for tr, eng in zip(thrusts, ac.engines, strict=True))

    fac = icing.factors(alpha_a, t_ice, blend, **(factor_kw or {}))

    def k(name: str) -> Any:
        return fac.get(name, 1.0)

    de = 0.5 * (de_L + de_R)
    da = 0.5 * (da_L - da_R)
    # stability-axis rates, non-dimensional
    p_s = p_a * ca.cos(alpha_a) + r_a * ca.sin(alpha_a)
    r_s = -p_a * ca.sin(alpha_a) + r_a * ca.cos(alpha_a)
    p_hat = p_s * b / (2 * V_a)
    q_hat = q_a * c / (2 * V_a)
    r_hat = r_s * b / (2 * V_a)
    V_ref = ac.reference.get("V_m_s")
    u_hat = (V_a - V_ref) / V_ref if V_ref else 0.0

    CL_lin = k("CLa") * ac.CLa * (alpha_a - ac.alpha0_rad)  # iced, unstalled lift-curve term
    CL_static = k("F_L") * CL_lin

    def coefficients(ad: Any, bd: Any) -> tuple[Any, ...]:
        ad_hat = ad * c / (2 * V_a)
        bd_hat = bd * b / (2 * V_a)
        CL = (CL_static + k("CLq") * d["CLq"] * q_hat + d["CLadot"] * ad_hat
              + k("CLde") * d["CLde"] * de + d["CLu"] * u_hat)
        CD = (k("CD0") * ac.CD0 + ac.K_induced * CL_lin**2 + d["CDq"] * q_hat
              + d["CDadot"] * ad_hat + d["CDde"] * de + d["CDu"] * u_hat)
        CY = (k("CYb") * d["CYb"] * beta_a + d["CYbdot"] * bd_hat + d["CYp"] * p_hat
              + d["CYr"] * r_hat + d["CYda"] * da + k("CYdr") * d["CYdr"] * dr)
        Cl = (k("Clb") * d["Clb"] * beta_a + k("Clp") * d["Clp"] * p_hat + d["Clr"] * r_hat
              + k("Clda") * d["Clda"] * da + k("Cldr") * d["Cldr"] * dr)
        Cm = (d["Cm0"] + k("Cma") * k("F_m") * d["Cma"] * alpha_a + k("Cmq") * d["Cmq"] * q_hat
              + d["Cmadot"] * ad_hat + k("Cmde") * d["Cmde"] * de + d["Cmu"] * u_hat)
        Cn = (k("Cnb") * d["Cnb"] * beta_a + d["Cnbdot"] * bd_hat + d["Cnp"] * p_hat
              + k("Cnr") * d["Cnr"] * r_hat + d["Cnda"] * da + k("Cndr") * d["Cndr"] * dr)
        return CL, CD, CY, Cl, Cm, Cn

    # body-axis velocity and gravity
    ca_, sa, cb, sb = ca.cos(alpha), ca.sin(alpha), ca.cos(beta), ca.sin(beta)
    uu, vv, ww = V * ca_ * cb, V * sb, V * sa * cb
    g = G0_M_S2
    gx = -g * ca.sin(theta)
    gy = g * ca.sin(phi) * ca.cos(theta)
    gz = g * ca.cos(phi) * ca.cos(theta)

    sphi, cphi, sth, cth = ca.sin(phi), ca.cos(phi), ca.sin(theta), ca.cos(theta)
    spsi, cpsi = ca.sin(_psi), ca.cos(_psi)
    # NED velocity relative to the air mass (flat, non-rotating Earth)
    xn_dot = (uu * cth * cpsi + vv * (sphi * sth * cpsi - cphi * spsi)
              + ww * (cphi * sth * cpsi + sphi * spsi))
    ye_dot = (uu * cth * spsi + vv * (sphi * sth * spsi + cphi * cpsi)
              + ww * (cphi * sth * spsi - sphi * cpsi))
    h_dot = uu * sth - vv * sphi * cth - ww * cphi * cth
    a_wind = (0.0, 0.0, 0.0)
    V_path = V  # inertial speed (for the flight-path angle)
    if dist is not None:  # the wind carries the aircraft; a sheared wind accelerates the air
        WN, WE, WD = dist[0], dist[1], dist[2]
        V_path = ca.sqrt(V * V + 2 * (xn_dot * WN + ye_dot * WE - h_dot * WD)
                         + (WN * WN + WE * WE + WD * WD))
        xn_dot, ye_dot, h_dot = xn_dot + WN, ye_dot + WE, h_dot - WD
        aN, aE, aD = dist[3] * h_dot, dist[4] * h_dot, dist[5] * h_dot  # dW/dt [m/s2], NED
        a_wind = (cth * cpsi * aN + cth * spsi * aE - sth * aD,
                  (sphi * sth * cpsi - cphi * spsi) * aN + (sphi * sth * spsi + cphi * cpsi) * aE
                  + sphi * cth * aD,
                  (cphi * sth * cpsi + sphi * spsi) * aN + (cphi * sth * spsi - sphi * cpsi) * aE
                  + cphi * cth * aD)

    def body_accel(ad: Any, bd: Any) -> tuple[Any, ...]:
        CL, CD, CY, *_ = coefficients(ad, bd)
        cx, cy, cz = body_force_coefficients(CL, CD, CY, alpha_a)
        Fx = qbar * S * cx + T
        Fy = qbar * S * cy
        Fz = qbar * S * cz
        udot = rr * vv - qr * ww + Fx / mass + gx - a_wind[0]
        vdot = pr * ww - rr * uu + Fy / mass + gy - a_wind[1]
        wdot = qr * uu - pr * vv + Fz / mass + gz - a_wind[2]
        return udot, vdot, wdot, (Fx, Fy, Fz)

    # The alpha-dot and beta-dot derivatives make the equations implicit. Every force is affine in
    # alpha-dot and beta-dot, so the fixed point x = g(x) is solved exactly: x = g(0)/(1 - g'(0)).
    ad_s, bd_s = ca.SX.sym("alpha_dot"), ca.SX.sym("beta_dot")
    udot, _, wdot, _ = body_accel(ad_s, 0.0)
    g_alpha = (uu * wdot - ww * udot) / (uu**2 + ww**2)
    alpha_dot = _solve_affine(g_alpha, ad_s)
    udot, vdot, wdot, _ = body_accel(alpha_dot, bd_s)
    Vdot_b = (uu * udot + vv * vdot + ww * wdot) / V
    g_beta = (V * vdot - vv * Vdot_b) / (V**2 * cb)
    beta_dot = _solve_affine(g_beta, bd_s)
    udot, vdot, wdot, (Fx, Fy, Fz) = body_accel(alpha_dot, beta_dot)
    V_dot = (uu * udot + vv * vdot + ww * wdot) / V
    # specific force (aerodynamic and thrust force per unit mass, body axes): what an
    # accelerometer at the cg reads; |f| / g0 is the load factor
    specific_force = ca.vertcat(Fx, Fy, Fz) / mass

    CL, CD, CY, Cl_s, Cm, Cn_s = coefficients(alpha_dot, beta_dot)
    # stability-axis moments to body axes
    c_a, s_a = (ca_, sa) if dist is None else (ca.cos(alpha_a), ca.sin(alpha_a))
    L_b = qbar * S * b * (Cl_s * c_a - Cn_s * s_a)
    N_b = qbar * S * b * (Cl_s * s_a + Cn_s * c_a) + N_T
    M_b = qbar * S * c * Cm + M_T
    if dist is not None:  # moments about a c.g. moved aft by dist[12] along body x
        M_b = M_b - dist[12] * Fz
        N_b = N_b + dist[12] * Fy
    ixx, iyy, izz, ixz = ac.inertia_kgm2
    scale = mass / ac.mass_kg  # inertia scales with mass (radii of gyration kept)
    I0 = np.array([[ixx, 0.0, -ixz], [0.0, iyy, 0.0], [-ixz, 0.0, izz]])
    I0_inv = np.linalg.inv(I0)
    w = ca.vertcat(pr, qr, rr)
    Iw = ca.mtimes(ca.DM(I0), w) * scale
    moments = ca.vertcat(L_b, M_b, N_b) - ca.cross(w, Iw)
    wdot_body = ca.mtimes(ca.DM(I0_inv), moments) / scale

    phi_dot = pr + ca.tan(theta) * (qr * sphi + rr * cphi)
    theta_dot = qr * cphi - rr * sphi
    psi_dot = (qr * sphi + rr * cphi) / cth

    xdot = ca.vertcat(V_dot, alpha_dot, beta_dot, wdot_body, phi_dot, theta_dot, psi_dot,
                      xn_dot, ye_dot, h_dot)

    if stall_fn is not None:
        t_eff = icing.t_eff(t_ice) if "lift" in icing.channels else 0.0
        alpha_stall = stall_fn(t_eff)
    else:
        alpha_stall = ca.SX(math.radians(90.0))
    gamma = ca.asin(ca.fmin(ca.fmax(h_dot / V_path, -1.0), 1.0))
    n_z = -(Fz - 0.0) / (mass * g)  # aerodynamic normal force over weight (body z, up positive)
    outs = [alpha_a, beta_a, n_z, CL, CD, CY, Cl_s, Cm, Cn_s, qbar, mach, T, t_ice, alpha_stall,
            alpha_stall - alpha_a, alpha_dot, beta_dot, gamma]

    if dist is not None:  # the disturbed graph: dynamics and outputs only
        return xdot, outs, None, specific_force
    if blend is not None:  # the blended graph: dynamics and aerodynamic coefficients
        if blend_sym is None:
            return xdot, outs, None, specific_force
        aero_blend = ca.Function(
            "casice_aero_blend", [x, u, p, blend_sym, ad_s, bd_s], list(coefficients(ad_s, bd_s)),
            ["x", "u", "p", "s", "alpha_dot", "beta_dot"], ["CL", "CD", "CY", "Cl", "Cm", "Cn"],
        )
        return xdot, outs, aero_blend, specific_force
    aero_fn = ca.Function(
        "casice_aero", [x, u, p, ad_s, bd_s], list(coefficients(ad_s, bd_s)),
        ["x", "u", "p", "alpha_dot", "beta_dot"], ["CL", "CD", "CY", "Cl", "Cm", "Cn"],
    )
    return xdot, outs, aero_fn, specific_force


def _solve_affine(expr: ca.SX, var: ca.SX) -> ca.SX:
    """Solve ``var = expr(var)`` for an expression affine in ``var``, exactly.

    ``expr = g0 + g1 var`` with ``g0 = expr(0)`` and ``g1 = expr(1) - expr(0)`` (exact for an
    affine expression; no derivative of the table lookups is needed), so ``var = g0/(1 - g1)``.
    """
    g0 = ca.substitute(expr, var, ca.SX(0))
    e1 = ca.substitute(expr, var, ca.SX(1))
    return g0 / (1 - (e1 - g0))


def build_model(aircraft: Aircraft | str = "citation2", icing: str = "all",
                control_icing: bool = True, icing_model: str = "cunningham2012",
                k_set: str | None = None, beyond_severe: str | None = None,
                weather: Weather | str | None = None, anti_ice: bool = False) -> Model:
    """Build the symbolic aircraft model.

    Parameters
    ----------
    aircraft
        An :class:`~casice.model.aircraft.Aircraft`, a shipped name or a file path.
    icing
        Channel preset: nominal, all, lift, drag, moment, lateral, lift+drag, lift+drag+moment.
    control_icing
        Ice the moment control derivatives too (the thesis's checkbox); ignored for nominal.
    icing_model
        Icing parameter set: "cunningham2012" (the thesis model, default) or "bragg2000" (the
        UIUC eta-k model), or the path of an icing parameter file.
    k_set
        k' set for the eta-k model ("wing", "tail", "all"); default from the file.
    beyond_severe
        Past the end of the icing data (5 min): "hold" every effect (default, from the icing
        file) or "extrapolate" the linear factors to t_model_max (uncalibrated).
    weather
        The weather the ice counter's rate comes from: a :class:`~casice.model.weather.Weather`, a
        shipped name or a file path; default the thesis band of the model parameters.
    anti_ice
        Anti-ice on: the counter does not grow, and the available thrust is multiplied by
        ``1 - aircraft.anti_ice_bleed`` everywhere (trim, simulation, margins, C code).

    Returns
    -------
    Model
        With ``f`` (``casice_dynamics``), ``out``, ``aero`` and the vector names and units.
    """
    ac = aircraft if isinstance(aircraft, Aircraft) else load_aircraft(aircraft)
    unbled = ac
    if anti_ice:
        from .ice_protection import bled_aircraft

        ac = bled_aircraft(ac)
    wx = load_weather(weather) if isinstance(weather, str) else weather
    channels = resolve_channels(icing, control_icing)
    params = load_icing_params(icing_model)
    use_tables = ac.stall_tables == "icing"
    im = IcingModel(params, channels, stall_tables=use_tables, k_set=k_set,
                    beyond_severe=beyond_severe)
    if isinstance(ac.stall_tables, dict):
        from .icing import StallTable

        for key, tname in (("F_L", "lift"), ("F_m", "moment")):
            if tname in ac.stall_tables:
                st = ac.stall_tables[tname]
                rs = st.get("resample") or None
                im.tables[key] = StallTable.build(tname, st["alpha_deg"], st["t_min"],
                                                  st["values"], tuple(rs) if rs else None)
    return Model(ac, im, icing, control_icing and icing != "nominal", params.name, wx, anti_ice,
                 unbled)
