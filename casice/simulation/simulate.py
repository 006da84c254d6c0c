"""Nonlinear simulation: RK4 plant step with the ice counter, closed loop, scenarios, safety.

Design (issue 5):

- The plant step :func:`plant_step` is one classical RK4 step of the augmented model (12 states
  plus the ice counter). :func:`build_closed_loop` wraps it with the pilot-input schedules and
  the autopilot laws of :mod:`casice.simulation.controllers` in one CasADi Function,
  ``casice_closed_loop_step(z, k) -> (z_next, u)``, and :func:`simulate` advances it with
  ``mapaccum`` in chunks (default 10 s of simulated time), so Python never runs per step.
- Triggers on ice time ("a rudder doublet when t_ice reaches 4 min") are **latch states** in
  the graph: the latch holds -1 until the counter first reaches the threshold, then the time
  [s] it did; the input is a function of the time since. This stays right when the counter
  stops or melts (leaving the band), where a trigger time computed in advance would not.
- Safety is checked **after each chunk** on the computed samples; the run is truncated at the
  first violating sample (kept, so the figures show it) and stops with a reason. States beyond
  it are never reported. (The graph itself does not freeze; a real-time user of the step
  Function applies its own limits.)
- Online linearization: :func:`modal_history` takes the exact Jacobian of ``model.f`` at the
  simulated state (no trim) every ``every_s`` seconds, identifies the modes with
  :mod:`casice.hq` and grades them against MIL-F-8785C (the modal study's class and category
  options), so the online modes are graded up to the stall.
"""

from __future__ import annotations

import contextlib
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ..model.symbolic_model import INPUT_NAMES, LAT_IDX, LON_IDX, OUTPUT_NAMES, Model
from ..trimming.margins import margins as live_margins
from ..util import interrupt
from ..util.jit import jit_options
from .controllers import AlphaLimiter, AltitudeSpeedHold, RollAttitudeHold, YawDamper
from .scenarios import PilotInput, Scenario, load_scenario

__all__ = [
    "SimSettings",
    "SIM_STATE_NAMES",
    "MARGIN_COLUMNS",
    "TIME_HISTORY_COLUMNS",
    "ClosedLoop",
    "ModalRecord",
    "SimResult",
    "SimSummary",
    "alpha_limit",
    "augmented_dynamics",
    "build_closed_loop",
    "integrate_cvodes",
    "margin_history",
    "margin_summary",
    "modal_history",
    "modal_history_csv",
    "model_for_scenario",
    "plant_step",
    "simulate",
    "summarize",
]

#: Simulation state: the 12 model states and the time in icing [min] (the ice counter).
SIM_STATE_NAMES: tuple[str, ...] = (
    "V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "x_N", "y_E", "h", "t_ice_min",
)  # fmt: skip
_IY = {n: i for i, n in enumerate(OUTPUT_NAMES)}

# time-history CSV columns: (name, index or output name, scale; None = radians to degrees)
_STATE_COLS = (("V_m_s", 0, 1.0), ("alpha_deg", 1, None), ("beta_deg", 2, None),
               ("p_deg_s", 3, None), ("q_deg_s", 4, None), ("r_deg_s", 5, None),
               ("phi_deg", 6, None), ("theta_deg", 7, None), ("psi_deg", 8, None),
               ("x_N_m", 9, 1.0), ("y_E_m", 10, 1.0), ("h_m", 11, 1.0), ("t_ice_min", 12, 1.0))
_INPUT_COLS = (("de_L_deg", 0, None), ("de_R_deg", 1, None), ("da_L_deg", 2, None),
               ("da_R_deg", 3, None), ("dr_deg", 4, None), ("thr_L", 5, 1.0), ("thr_R", 6, 1.0))
_OUT_COLS = (("n_z_g", "n_z", 1.0), ("CL", "CL", 1.0), ("CD", "CD", 1.0),
             ("alpha_stall_deg", "alpha_stall", None), ("stall_margin_deg", "stall_margin", None),
             ("gamma_deg", "gamma", None), ("thrust_N", "thrust_N", 1.0), ("mach", "mach", 1.0))
#: Columns of :meth:`SimResult.to_csv` (units in the names; angles in degrees).
TIME_HISTORY_COLUMNS: tuple[str, ...] = ("t_s",) + tuple(
    c[0] for c in _STATE_COLS + _INPUT_COLS + _OUT_COLS)
# the live envelope margins (SimResult.margins, every 0.5 s, interpolated between)
_MARGIN_COLS = (("V_stall_1g_m_s", "V_stall_1g_m_s", 1.0),
                ("V_min_level_m_s", "V_min_level_m_s", 1.0),
                ("V_max_level_m_s", "V_max_level_m_s", 1.0),
                ("V_best_level_m_s", "V_best_level_m_s", 1.0),
                ("throttle_best_level", "throttle_best_level", 1.0),
                ("bank_max_deg", "bank_max_rad", None), ("n_max_g", "n_max_g", 1.0),
                ("t_ice_level_loss_min", "t_ice_level_loss_min", 1.0),
                ("time_to_level_loss_s", "time_to_level_loss_s", 1.0))
#: Columns :meth:`SimResult.to_csv` appends when the run has margins.
MARGIN_COLUMNS: tuple[str, ...] = tuple(c[0] for c in _MARGIN_COLS)


def augmented_dynamics(model: Model) -> ca.Function:
    """``casice_sim_dynamics(xs[13], u[7], p[5]) -> xsdot[13]``: the model with the ice counter.

    The ice time the aerodynamics see is the counter state ``xs[12]`` (``p[0]`` is ignored);
    the counter grows at 1 min/min inside the band ``[p[2], p[3]]`` and melts at ``p[4]`` outside
    (icing-model spec, section 1).
    """
    xs = ca.SX.sym("xs", 13)
    u = ca.SX.sym("u", 7)
    p = ca.SX.sym("p", 5)
    t_ice = xs[12]
    p_eff = ca.vertcat(t_ice, p[1:])
    xdot = model.f(xs[:12], u, p_eff)
    tdot = model.ice_rate(xs[11], xs[0], t_ice, p)
    return ca.Function("casice_sim_dynamics", [xs, u, p], [ca.vertcat(xdot, tdot)],
                       ["xs", "u", "p"], ["xsdot"])


def plant_step(model: Model, dt: float = 0.02, name: str = "casice_step") -> ca.Function:
    """One classical RK4 step of the augmented model, inputs held over the step.

    ``casice_step(xs[13], u[7], p[5]) -> xs_next[13]`` with step ``dt`` [s] (default 0.02 s,
    50 Hz as the thesis). After the step the ice counter is limited to >= 0, so melting never
    drives it negative.
    """
    F = augmented_dynamics(model)
    xs = ca.SX.sym("xs", 13)
    u = ca.SX.sym("u", 7)
    p = ca.SX.sym("p", 5)
    k1 = F(xs, u, p)
    k2 = F(xs + 0.5 * dt * k1, u, p)
    k3 = F(xs + 0.5 * dt * k2, u, p)
    k4 = F(xs + dt * k3, u, p)
    xn = xs + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    xn = ca.vertcat(xn[:12], ca.fmax(xn[12], 0.0))
    return ca.Function(name, [xs, u, p], [xn], ["xs", "u", "p"], ["xs_next"], {"cse": True})


def integrate_cvodes(model: Model, xs0: Any, u: Any, p: Any, t_grid_s: Any,
                     u_of_t: Any = None, abstol: float = 1e-10, reltol: float = 1e-10
                     ) -> np.ndarray:
    """Adaptive reference solution with CasADi's ``integrator`` (cvodes), for accuracy checks.

    Parameters
    ----------
    model
        The casice model.
    xs0 : array_like, shape (13,)
        Initial augmented state (12 states and the ice counter [min]).
    u : array_like, shape (7,)
        Inputs used when ``u_of_t`` is None.
    p : array_like, shape (5,)
        Parameters (``p[0]`` ignored: the counter state is the ice time).
    t_grid_s : array_like
        Output times [s], increasing, starting at 0.
    u_of_t : callable, optional
        ``u_of_t(t0, t1) -> u`` held over each grid interval (piecewise-constant inputs, so
        input switches must lie on grid points).
    abstol, reltol : float
        cvodes tolerances.

    Returns
    -------
    numpy.ndarray, shape (len(t_grid_s), 13)
        States at the grid times; the ice counter is clamped at 0 like the RK4 step.
    """
    F = augmented_dynamics(model)
    xs = ca.SX.sym("xs", 13)
    up = ca.SX.sym("up", 12)
    dae = {"x": xs, "p": up, "ode": F(xs, up[:7], up[7:])}
    tg = np.asarray(t_grid_s, float)
    out = [np.asarray(xs0, float).ravel()]
    p = np.asarray(p, float).ravel()
    cache: dict[float, ca.Function] = {}
    for t0, t1 in zip(tg[:-1], tg[1:], strict=True):
        h = round(float(t1 - t0), 12)
        if h not in cache:
            cache[h] = ca.integrator("casice_cvodes", "cvodes", dae, 0.0, h,
                                     {"abstol": abstol, "reltol": reltol,
                                      "max_num_steps": 100000})
        uk = np.asarray(u if u_of_t is None else u_of_t(t0, t1), float).ravel()
        r = cache[h](x0=out[-1], p=np.r_[uk, p])
        xn = np.asarray(r["xf"]).ravel()
        xn[12] = max(xn[12], 0.0)
        out.append(xn)
    return np.array(out)


# --------------------------------------------------------------------------- closed loop
@dataclass(frozen=True)
class ClosedLoop:
    """The closed loop of a scenario as one CasADi step Function.

    Attributes
    ----------
    step : casadi.Function
        ``casice_closed_loop_step(z, k) -> (z_next, u)``. ``z`` is the full closed-loop state:
        the 13 plant states of :data:`SIM_STATE_NAMES` first, then the controller and latch
        states named in ``z_names``. ``k`` is the **step index** as a double (time
        ``t = k * dt`` [s] at the start of the step). ``u`` (7) are the inputs applied during
        the step, already saturated at the actuator limits.
    z0 : numpy.ndarray
        Initial closed-loop state (trim point, zero integrators, latches at -1).
    z_names : tuple of str
        Names of the entries of ``z``.
    n_steps : int
        Number of steps of the scenario.
    dt : float
        Step [s].
    p : numpy.ndarray
        The 5 model parameters (``p[0]`` is the initial ice time; the plant uses the counter).
    u_trim : numpy.ndarray
        Trim inputs of the initial condition.
    trim : Any
        The :class:`casice.trimming.api.TrimResult` the run starts from.
    """

    step: ca.Function
    z0: np.ndarray
    z_names: tuple[str, ...]
    n_steps: int
    dt: float
    p: np.ndarray
    u_trim: np.ndarray
    trim: Any = field(repr=False, default=None)
    #: ``casice_piloted_step(z, k, c) -> (z_next, u)`` with the live inputs ``c``
    #: (``extension.control_names``); None unless built with ``piloted=True`` or extensions.
    piloted: ca.Function | None = field(repr=False, default=None)
    #: ``casice_closed_loop_outputs(z, k, u) -> y`` (OUTPUT_NAMES as the aircraft flies, the
    #: gusts included); None: the outputs are ``model.out`` at the plant state.
    outputs: ca.Function | None = field(repr=False, default=None)
    #: :class:`casice.simulation.simext.ExtensionInfo` of the disturbances and failures (None
    # without).
    extension: Any = field(repr=False, default=None)


def model_for_scenario(scenario: Scenario) -> Model:
    """The model a scenario's ``[model]`` table asks for (defaults: citation2, icing "all")."""
    from ..model.symbolic_model import build_model

    return build_model(**scenario.model)


def _shape(pi: PilotInput, tau: Any) -> Any:
    """Signal of one pilot input at time since its start ``tau`` [s] (0 for ``tau < 0``)."""
    a, d = pi.amplitude, pi.duration_s
    on = tau >= 0
    if pi.shape == "step":
        return ca.if_else(on, a, 0.0)
    if pi.shape == "pulse":
        return ca.if_else(ca.logic_and(on, tau < d), a, 0.0)
    if pi.shape == "doublet":
        first = ca.logic_and(on, tau < 0.5 * d)
        second = ca.logic_and(tau >= 0.5 * d, tau < d)
        return ca.if_else(first, a, ca.if_else(second, -a, 0.0))
    if pi.shape == "ramp":
        return a * ca.fmin(ca.fmax(tau / d, 0.0), 1.0)
    # table: v0 from the first breakpoint on, plus clipped ramps between breakpoints
    ts, vs = pi.times_s, pi.values
    v = ca.if_else(tau >= ts[0], vs[0], 0.0)
    for t0, t1, v0, v1 in zip(ts[:-1], ts[1:], vs[:-1], vs[1:], strict=True):
        v = v + (v1 - v0) * ca.fmin(ca.fmax((tau - t0) / (t1 - t0), 0.0), 1.0)
    return v


def _trim_for(model: Model, scenario: Scenario) -> Any:
    from ..trimming.api import trim

    ic = scenario.initial
    kw: dict[str, Any] = {"gamma_deg": ic.gamma_deg}
    if ic.maneuver == "turn":
        kw["bank_deg"] = ic.bank_deg
    if "mass_kg" in scenario.params:
        kw["mass_kg"] = scenario.params["mass_kg"]
    im = scenario.ext.ice_mass  # --- simext: the initial ice's mass (its c.g. shift is not trimmed)
    if im is not None and ic.t_ice_min > 0:
        kw["mass_kg"] = kw.get("mass_kg", model.aircraft.mass_kg) + im.kg_per_min * ic.t_ice_min
    return trim(model, ic.altitude_m, ic.speed_m_s, ic.t_ice_min, ic.maneuver, **kw)


def build_closed_loop(model: Model, scenario: Scenario | str, dt: float | None = None, *,
                      piloted: bool = False) -> ClosedLoop:
    """Build the closed-loop step of a scenario, starting from its trim point.

    Parameters
    ----------
    model
        The casice model (see :func:`model_for_scenario` for the one the scenario names).
    scenario
        A :class:`~casice.simulation.scenarios.Scenario` or a name/path for
        :func:`~casice.simulation.scenarios.load_scenario`.
    dt
        Step [s]; default the scenario's ``dt_s`` (0.02 s).
    piloted
        Also build ``piloted = casice_piloted_step(z, k, c)``, the step with a live pilot's
        inputs ``c`` (:mod:`casice.simulation.simext`); a scenario with disturbances or failures
        always
        gets it.

    Returns
    -------
    ClosedLoop
        ``step = casice_closed_loop_step(z, k) -> (z_next, u)``, ``k`` the step index.

    Raises
    ------
    casice.trimming.api.TrimError
        The initial condition cannot be trimmed.
    """
    sc = load_scenario(scenario) if isinstance(scenario, (str, Path)) else scenario
    dt = float(sc.dt_s if dt is None else dt)
    tr = _trim_for(model, sc)
    p = model.p(t_ice_min=sc.initial.t_ice_min, **sc.params)
    if sc.ice_counter == "frozen":  # an empty band far above and no melting: the counter holds
        p[2], p[3], p[4] = 1e9, 2e9, 0.0
    u0 = np.asarray(tr.u, float)
    lo, hi = model.input_bounds()
    ap = sc.autopilot
    g = ap.gains
    alt_spd = AltitudeSpeedHold(**g.get("altitude_speed", {}))
    roll = RollAttitudeHold(**g.get("roll", {}))
    yd = YawDamper(**g.get("yaw_damper", {}))

    names = list(SIM_STATE_NAMES)
    use_as = ap.altitude_hold or ap.speed_hold
    if use_as:
        names += list(alt_spd.state_names)
    if ap.roll_hold:
        names += list(roll.state_names)
    if ap.yaw_damper:
        names += list(yd.state_names)
    lim = AlphaLimiter(**sc.protection.gains) if sc.protection.alpha_limiter != "off" else None
    if lim is not None:
        names += list(lim.state_names)
    latched = [i for i, pi in enumerate(sc.inputs) if pi.at_ice_min is not None]
    names += [f"latch_{i}_s" for i in latched]
    prot = sc.ice_protection
    auto_ai = prot is not None and prot.anti_ice == "auto"
    if auto_ai:  # the ice detector's latch: 0 until it trips, then anti-ice on (1)
        names += ["anti_ice_on"]
    # --- simext (disturbances, engine lag, failures, live pilot): its states come last
    ext = None
    if sc.ext.active or piloted:
        from .simext import LoopExtension

        ext = LoopExtension(model, sc.ext, tr, dt, p)
        names += list(ext.state_names)
    # --- end simext
    nz = len(names)
    z = ca.SX.sym("z", nz)
    k = ca.SX.sym("k")
    t = k * dt
    x, t_ice = z[:12], z[12]
    ix = {n: i for i, n in enumerate(names)}
    if ext is not None:  # --- simext
        ext.bind(z, k, ix)

    # pilot inputs: time since start (latched for ice-time triggers)
    latch_next: list[Any] = []
    incr: dict[str, Any] = {}
    for i, pi in enumerate(sc.inputs):
        if pi.at_ice_min is not None:
            old = z[ix[f"latch_{i}_s"]]
            fire = ca.logic_and(old < 0, t_ice >= pi.at_ice_min - 1e-12)
            new = ca.if_else(fire, t, old)
            latch_next.append(new)
            tau = ca.if_else(new >= 0, t - new, -1.0)
        else:
            tau = t - pi.start_s
        incr[pi.target] = incr.get(pi.target, 0.0) + _shape(pi, tau)
    if ext is not None:  # --- simext: the live pilot's increments, and sensed air data
        for target, v in ext.pilot_increments().items():
            incr[target] = incr.get(target, 0.0) + v
        x = ext.sensed_state(x)  # the autopilots read the sensors, not the true state

    def inc(name: str) -> Any:
        return incr.get(name, 0.0)

    h_ref = tr.x[11] + inc("h_ref")
    V_ref = tr.x[0] + inc("V_ref")
    phi_ref = tr.x[6] + inc("phi_ref")

    de0 = 0.5 * (u0[0] + u0[1])
    da0 = 0.5 * (u0[2] - u0[3])
    thr0 = 0.5 * (u0[5] + u0[6])
    de_cmd: Any = ca.SX(de0)
    thr_cmd: Any = ca.SX(thr0)
    da_cmd: Any = ca.SX(da0)
    dr_cmd: Any = ca.SX(u0[4])
    ctrl_next: list[Any] = []
    zi = 13
    if use_as:
        s = z[zi:zi + 2]
        zi += 2
        de_cmd, thr_cmd, s_n = alt_spd.law(
            x, s, h_ref, V_ref, float(tr.x[7]), de0, thr0, dt, (lo[0], hi[0]), (lo[5], hi[5]),
            altitude=ap.altitude_hold, speed=ap.speed_hold)
        ctrl_next.append(s_n)
    if ap.roll_hold:
        s = z[zi:zi + 2]
        zi += 2
        da_cmd, dr_cmd, s_n = roll.law(x, s, phi_ref, da0, float(u0[4]), dt, (lo[2], hi[2]),
                                       (lo[4], hi[4]))
        ctrl_next.append(s_n)
    if ap.yaw_damper:
        s = z[zi:zi + 1]
        zi += 1
        d_dr, s_n = yd.law(x, s, dt)
        dr_cmd = dr_cmd + d_dr
        ctrl_next.append(s_n)

    # with the autopilot off the split trim inputs are kept as they are
    base = [de_cmd if use_as and ap.altitude_hold else u0[0],
            de_cmd if use_as and ap.altitude_hold else u0[1],
            da_cmd if ap.roll_hold else u0[2],
            -da_cmd if ap.roll_hold else u0[3],
            dr_cmd,
            thr_cmd if use_as and ap.speed_hold else u0[5],
            thr_cmd if use_as and ap.speed_hold else u0[6]]
    u_parts = []
    for j, name in enumerate(INPUT_NAMES):
        v = base[j] + inc(name)
        if name.startswith("de"):
            v = v + inc("de")
        elif name == "da_L":
            v = v + inc("da")
        elif name == "da_R":
            v = v - inc("da")
        elif name.startswith("thr"):
            v = v + inc("thr")
        u_parts.append(v)
    if lim is not None:  # envelope protection: the alpha limiter overrides both elevators
        de_in = 0.5 * (u_parts[0] + u_parts[1])
        de_out, active, s_n = lim.law(x, z[zi:zi + 1], alpha_limit(model, sc, t_ice), de0,
                                      de_in, dt)
        u_parts[0], u_parts[1] = u_parts[0] + de_out - de_in, u_parts[1] + de_out - de_in
        ctrl_next.append(s_n)
        if use_as:  # no altitude integration while the limiter holds the nose down
            ctrl_next[0] = ca.vertcat(ca.if_else(active, z[13], ctrl_next[0][0]),
                                      ctrl_next[0][1])
    u = ca.vertcat(*(ca.fmin(ca.fmax(v, lo[j]), hi[j]) for j, v in enumerate(u_parts)))

    ext_next: list[Any] = []
    prot_next: list[Any] = []
    u_plant = u
    ai_on: Any = None  # anti-ice on (0/1): the detector's latch, or the live switch
    if auto_ai:
        on = z[ix["anti_ice_on"]]
        ai_on = on
    sw_boot: Any = None
    # the live switches (casice.simulation.simext.ICE_SWITCH_NAMES; 0 when unpiloted)
    if ext is not None:
        cn = ext.control_names
        sw_boot = ext.c[cn.index("switch:boot_inflate")]
        if not model.anti_ice:  # (a model built with anti-ice on has it on already)
            sw_ai = ext.c[cn.index("switch:anti_ice")]
            ai_on = sw_ai if ai_on is None else ca.fmax(ai_on, sw_ai)
    if ai_on is not None:  # anti-ice on: its bleed scales the thrust (linear in the
        # throttle, so thr (1 - b) is T (1 - b) exactly)
        keep = 1.0 - model.unbled_aircraft.anti_ice_bleed * ai_on
        u_plant = ca.vertcat(u[:5], u[5] * keep, u[6] * keep)
    if ext is not None:  # --- simext: failures, engine lag and disturbances in the plant step
        xs_next, u_ext, ext_next = ext.plant_step(u_plant, p)
        u = u_ext if not auto_ai else u
    else:
        plant = plant_step(model, dt)
        xs_next = plant(z[:13], u_plant, p)
    if prot is not None or ai_on is not None or sw_boot is not None:
        from ..model.accretion import T_ICE_MM
        from ..model.ice_protection import BootSpec, boot_shed

        t_next = xs_next[12]
        if ai_on is not None:  # no growth while on (melting goes on)
            t_next = ca.if_else(ai_on > 0.5, ca.fmin(t_next, t_ice), t_next)
        if auto_ai:  # the detector trips on the accreted ice, and latches
            prot_next.append(ca.if_else(ca.logic_or(on > 0.5,
                                                    t_ice * T_ICE_MM >= prot.detector_mm),
                                        1.0, 0.0))
        boots = prot.boots if prot is not None else None
        if boots is not None:
            t_next = boot_shed(boots, t, dt, t_next)
        live = boots if boots is not None else BootSpec()
        if sw_boot is not None and not live.failed:  # a manual inflation (the live switch)
            t_next = ca.if_else(sw_boot > 0.5, live.residual * t_next, t_next)
        xs_next = ca.vertcat(xs_next[:12], t_next)
    z_next = ca.vertcat(xs_next, *ctrl_next, *latch_next, *prot_next, *ext_next)
    if ext is None:
        step = ca.Function("casice_closed_loop_step", [z, k], [z_next, u], ["z", "k"],
                           ["z_next", "u"])
    z0 = np.zeros(nz)
    z0[:12] = tr.x
    z0[12] = sc.initial.t_ice_min
    for i in latched:
        z0[ix[f"latch_{i}_s"]] = -1.0
    extra: dict[str, Any] = {}
    if ext is not None:  # --- simext: the piloted step, the outputs, the initial states
        c0 = ca.DM.zeros(ext.c.numel())
        piloted_fn = ca.Function("casice_piloted_step", [z, k, ext.c], [z_next, u],
                                 ["z", "k", "c"], ["z_next", "u"])
        step = ca.Function("casice_closed_loop_step", [z, k], piloted_fn(z, k, c0),
                           ["z", "k"], ["z_next", "u"])
        u_in = ca.SX.sym("u", 7)
        y = ca.substitute(ext.outputs_expr(u_in, p), ext.c, c0)
        extra = {"piloted": piloted_fn, "extension": ext.info(),
                 "outputs": ca.Function("casice_closed_loop_outputs", [z, k, u_in], [y],
                                        ["z", "k", "u"], ["y"])}
        for n, v in ext.initial().items():
            z0[ix[n]] = v
    return ClosedLoop(step, z0, tuple(names), int(round(sc.duration_s / dt)), dt,
                      np.asarray(p, float), u0, tr, **extra)


def alpha_limit(model: Model, scenario: Scenario, t_ice: Any) -> Any:
    """The alpha limiter's limit [rad]: the scenario's reference stall angle minus its margin.

    ``"iced"``: the model's stall angle at the ice time ``t_ice`` [min] (an expression of the
    counter state in the closed loop, through the same stall table as the ``alpha_stall``
    output); ``"clean"``: the stall angle at zero ice. Both capped at the trim's 20 deg.

    Raises
    ------
    ValueError
        The limiter is off, or the model has no stall table to take a stall angle from.
    """
    from ..model.symbolic_model import ALPHA_CAP_RAD

    prot = scenario.protection
    if prot.alpha_limiter == "off":
        raise ValueError(f"scenario {scenario.name!r} has no alpha limiter (alpha_limiter = "
                         "'off')")
    if model.alpha_stall_rad(0.0) is None:
        raise ValueError(f"scenario {scenario.name!r}: alpha_limiter = "
                         f"{prot.alpha_limiter!r} needs a stall angle, but aircraft "
                         f"{model.aircraft.name!r} has no stall table")
    margin = math.radians(prot.margin_deg)
    if prot.alpha_limiter == "clean":
        return min(float(model.alpha_stall_rad(0.0)), ALPHA_CAP_RAD) - margin
    p = ca.vertcat(t_ice, ca.DM(model.default_params[1:]))
    a_st = model.out(ca.DM(model.x()), ca.DM.zeros(7), p)[_IY["alpha_stall"]]
    return ca.fmin(a_st, ALPHA_CAP_RAD) - margin


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class ModalRecord:
    """Modal parameters from the Jacobian at one simulated state (no trim).

    Attributes
    ----------
    t_s, t_ice_min, V_m_s, h_m : float
        Simulated time [s], ice time [min], speed [m/s], altitude [m] at the linearization.
    modes : dict
        :class:`casice.hq.grading.Mode` by name (short_period, phugoid, dutch_roll, roll, spiral or
        roll_spiral).
    grading : casice.hq.grading.Grading or None
        MIL-F-8785C grading of the modes (None if the state's modes could not be graded).
    n_alpha_g_per_rad : float or None
        Load-factor sensitivity qbar S CL_alpha / W [g/rad] at the simulated state (None
        beyond the stall, CL_alpha <= 0).
    cap : float or None
        Control anticipation parameter wn_sp^2/(n/alpha) [(rad/s)^2/(g/rad)].
    """

    t_s: float
    t_ice_min: float
    V_m_s: float
    h_m: float
    modes: dict[str, Any]
    grading: Any = None
    n_alpha_g_per_rad: float | None = None
    cap: float | None = None

    @property
    def levels(self) -> dict[str, int]:
        """Worst MIL-F-8785C level per graded mode (empty if not graded)."""
        return dict(self.grading.levels) if self.grading is not None else {}

    def row(self) -> dict[str, float | None]:
        """Flat record: wn [rad/s], zeta, time constants [s] and level of each mode, n/alpha
        [g/rad], CAP [(rad/s)^2/(g/rad)] and the worst level."""
        out: dict[str, float | None] = {"t_s": self.t_s, "t_ice_min": self.t_ice_min,
                                        "V_m_s": self.V_m_s, "h_m": self.h_m}
        for name, m in self.modes.items():
            out[f"{name}_wn_rad_s"] = m.wn_rad_s
            out[f"{name}_zeta"] = m.zeta
            if m.kind == "real" and len(m.eigenvalues) == 1:
                out[f"{name}_eig_1_s"] = m.eigenvalues[0].real
        out["n_alpha_g_per_rad"] = self.n_alpha_g_per_rad
        out["cap"] = self.cap
        levels = self.levels
        for name in self.modes:
            out[f"{name}_level"] = levels.get(name)
        if self.grading is not None:  # margin to the bound of the mode's Level (online)
            from ..trimming.margins import level_margins

            for name, (_, mgn) in level_margins(self.grading).items():
                out[f"{name}_level_margin"] = mgn
        out["worst_level"] = self.grading.worst_level if self.grading is not None else None
        return out


@dataclass(frozen=True)
class SimResult:
    """A simulated scenario (possibly stopped early by a safety limit).

    Attributes
    ----------
    scenario : Scenario
    t : numpy.ndarray, shape (N,)
        Sample times [s], from 0.
    xs : numpy.ndarray, shape (N, 13)
        Plant states (:data:`SIM_STATE_NAMES`, SI and rad, ice time [min]).
    u : numpy.ndarray, shape (N, 7)
        Inputs applied from each sample to the next.
    z : numpy.ndarray, shape (N, nz)
        Full closed-loop states (``ClosedLoop.z_names``).
    outputs : dict of numpy.ndarray
        :data:`casice.model.symbolic_model.OUTPUT_NAMES` along the run, with the counter's ice time.
    summary : SimSummary
        The numbers the run is judged by (:func:`summarize`).
    stop_reason : str
        "completed" or why the run stopped ("stall: ...", "departure: ...", "ground contact ...",
        "non-finite state ...").
    modal : tuple of ModalRecord
        Online linearization records (empty if switched off).
    margins : dict of numpy.ndarray
        The live envelope margins (:data:`casice.trimming.margins.MARGIN_NAMES`) at every sample,
        from
        :func:`margin_history` (empty if switched off).
    """

    scenario: Scenario
    t: np.ndarray
    xs: np.ndarray
    u: np.ndarray
    z: np.ndarray
    outputs: dict[str, np.ndarray]
    summary: SimSummary
    stop_reason: str
    modal: tuple[ModalRecord, ...] = ()
    margins: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def completed(self) -> bool:
        """True if the run reached its duration."""
        return self.stop_reason == "completed"

    def to_csv(self) -> str:
        """The time history as CSV text (the ``time_history.csv`` of ``casice simulate``).

        Returns
        -------
        str
            Columns :data:`TIME_HISTORY_COLUMNS`: time [s], the 13 plant states, the 7 inputs
            and 8 outputs, angles and rates in degrees and deg/s, 8 significant digits; then
            :data:`MARGIN_COLUMNS` when the run has margins.
        """
        data = [self.t]
        for _, j, s in _STATE_COLS:
            data.append(self.xs[:, j] * (s if s else 180.0 / math.pi))
        for _, j, s in _INPUT_COLS:
            data.append(self.u[:, j] * (s if s else 180.0 / math.pi))
        for _, k, s in _OUT_COLS:
            data.append(self.outputs[k] * (s if s else 180.0 / math.pi))
        cols = TIME_HISTORY_COLUMNS
        if self.margins:
            cols += MARGIN_COLUMNS
            for _, k, s in _MARGIN_COLS:
                data.append(self.margins[k] * (s if s else 180.0 / math.pi))
        buf = io.StringIO()
        np.savetxt(buf, np.column_stack(data), delimiter=",", header=",".join(cols),
                   comments="", fmt="%.8g")
        return buf.getvalue()


@dataclass(frozen=True)
class SimSummary:
    """The numbers a simulated run is judged by (:func:`summarize`).

    Attributes
    ----------
    scenario : str
        Scenario name.
    stop_reason : str
        "completed" or why the run stopped.
    duration_s : float
        Simulated time [s].
    throttle_saturated_t_s, throttle_saturated_t_ice_min : float or None
        Time [s] and ice time [min] of the first sample with a throttle at its upper limit.
    V_initial_m_s, V_min_m_s, V_min_t_s : float
        Initial and lowest true airspeed [m/s] and the time of the lowest [s].
    h_initial_m, altitude_lost_m, h_min_t_s : float
        Initial altitude [m], initial minus lowest altitude [m], time of the lowest [s].
    alpha_max_deg, alpha_max_t_s, alpha_stall_at_alpha_max_deg : float
        Peak angle of attack [deg], its time [s] and the stall angle then [deg].
    stall_margin_min_deg : float
        Smallest stall margin along the run [deg].
    t_ice_max_min, t_ice_final_min : float
        Largest and final ice time [min].
    notes : tuple of str
        Remarks (e.g. ice time past the model's calibrated range).
    margins : dict
        The live envelope margins' numbers (:func:`margin_summary`; empty without them).

    Notes
    -----
    :meth:`to_dict` gives the JSON record of ``casice simulate`` (``summary.json``);
    ``summary["key"]`` and ``summary.get("key")`` read the same record, for callers written
    against the earlier dict.
    """

    scenario: str
    stop_reason: str
    duration_s: float
    throttle_saturated_t_s: float | None
    throttle_saturated_t_ice_min: float | None
    V_initial_m_s: float
    V_min_m_s: float
    V_min_t_s: float
    h_initial_m: float
    altitude_lost_m: float
    h_min_t_s: float
    alpha_max_deg: float
    alpha_max_t_s: float
    alpha_stall_at_alpha_max_deg: float
    stall_margin_min_deg: float
    t_ice_max_min: float
    t_ice_final_min: float
    notes: tuple[str, ...] = ()
    margins: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record with the field names as keys (``notes`` as a list), then the
        margin numbers, if any, under their own names (:func:`margin_summary`)."""
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "margins"}
        d["notes"] = list(self.notes)
        d.update(self.margins)
        return d

    def __getitem__(self, key: str) -> Any:
        d = self.to_dict()
        if key not in d:
            raise KeyError(key)
        return d[key]

    def get(self, key: str, default: Any = None) -> Any:
        """``summary[key]`` or ``default`` for an unknown key."""
        return self.to_dict().get(key, default)


def _outputs(model: Model, xs: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
    n = xs.shape[0]
    P = np.tile(p, (n, 1))
    P[:, 0] = xs[:, 12]
    y = model.out.map(n)(xs[:, :12].T, u.T, P.T)
    return np.asarray(y).T


def _pilot_rows(cl: ClosedLoop, pilot: Any) -> np.ndarray:
    """A pilot's inputs as a float array (steps, nc), checked against the piloted step."""
    if cl.piloted is None:
        raise ValueError("this closed loop has no piloted step: build it with piloted=True")
    C = np.atleast_2d(np.asarray(pilot, dtype=float))
    nc = cl.piloted.nnz_in(2)
    if C.ndim != 2 or C.shape[1] != nc or C.shape[0] < 1:
        raise ValueError(f"pilot inputs must be rows of {nc} values "
                         f"({', '.join(cl.extension.control_names)}), got shape {C.shape}")
    if not np.all(np.isfinite(C)):
        raise ValueError("pilot inputs must be finite")
    return C


def _loop_outputs(model: Model, cl: ClosedLoop, states: np.ndarray, u: np.ndarray, k0: int
                  ) -> np.ndarray:
    """Outputs along a chunk of closed-loop states (from step index ``k0``)."""
    if cl.outputs is None:
        return _outputs(model, states[:, :13], u, cl.p)
    n = states.shape[0]
    ks = np.arange(k0, k0 + n, dtype=float)[None, :]
    return np.asarray(cl.outputs.map(n)(states.T, ks, u.T)).T


def _first_violation(xs: np.ndarray, y: np.ndarray, sc: Scenario, t: np.ndarray
                     ) -> tuple[int, str] | None:
    s = sc.safety
    d = math.degrees
    alpha, a_st = y[:, _IY["alpha"]], y[:, _IY["alpha_stall"]]  # as the wing sees it (gusts)
    checks: list[tuple[np.ndarray, Any]] = [
        (~np.all(np.isfinite(xs), axis=1) | ~np.all(np.isfinite(y), axis=1),
         lambda i: "non-finite state or output"),
        (alpha > a_st + math.radians(s.stall_margin_deg),
         lambda i: f"stall: alpha {d(alpha[i]):.2f} deg above the stall angle "
                   f"{d(a_st[i]):.2f} deg + {s.stall_margin_deg:g} deg margin"),
        (np.max(np.abs(xs[:, 3:6]), axis=1) > math.radians(s.max_rate_deg_s),
         lambda i: f"departure: body rate {d(np.max(np.abs(xs[i, 3:6]))):.1f} deg/s beyond "
                   f"{s.max_rate_deg_s:g} deg/s"),
        (np.abs(xs[:, 6]) > math.radians(s.max_bank_deg),
         lambda i: f"departure: bank {d(xs[i, 6]):.1f} deg beyond {s.max_bank_deg:g} deg"),
        (np.abs(xs[:, 7]) > math.radians(s.max_pitch_deg),
         lambda i: f"departure: pitch {d(xs[i, 7]):.1f} deg beyond {s.max_pitch_deg:g} deg"),
        (np.abs(xs[:, 2]) > math.radians(s.max_sideslip_deg),
         lambda i: f"departure: sideslip {d(xs[i, 2]):.1f} deg beyond "
                   f"{s.max_sideslip_deg:g} deg"),
        (xs[:, 0] < s.min_speed_m_s,
         lambda i: f"speed {xs[i, 0]:.1f} m/s below {s.min_speed_m_s:g} m/s"),
        (xs[:, 11] <= s.min_altitude_m,
         lambda i: f"ground contact: altitude {xs[i, 11]:.1f} m"),
    ]
    first: tuple[int, str] | None = None
    for mask, msg in checks:
        mask = np.asarray(mask, bool)
        if mask.any():
            i = int(np.argmax(mask))
            if first is None or i < first[0]:
                first = (i, f"{msg(i)} at t = {t[i]:.2f} s")
    return first


@dataclass(frozen=True)
class SimSettings:
    """How a simulation runs (not what it flies: that is the scenario).

    Attributes
    ----------
    dt_s : float or None
        RK4 step [s]; None: the scenario's ``dt_s``.
    chunk_s : float
        Simulated time per ``mapaccum`` call [s]; the safety checks and Ctrl-C run between
        chunks.
    jit : bool
        Compile the chunk with the system C compiler when it is built (the same meaning as
        :class:`casice.trimming.api.TrimSettings` ``jit``: :func:`casice.util.jit.jit_options`).
    linearize_every_s : float or None
        Online linearization interval [s]; None: the scenario's (0 = off).
    """

    dt_s: float | None = None
    chunk_s: float = 10.0
    jit: bool = False
    linearize_every_s: float | None = None


def simulate(model: Model, scenario: Scenario | str, *, dt: float | None = None,
             chunk_s: float = 10.0, jit: bool = False, linearize_every_s: float | None = None,
             closed_loop: ClosedLoop | None = None, aircraft_class: str = "II-L",
             category: str = "B", settings: SimSettings | None = None,
             pilot: np.ndarray | None = None, margins_every_s: float | None = None
             ) -> SimResult:
    """Run a scenario: trim, then the closed loop with ``mapaccum`` chunk by chunk.

    Parameters
    ----------
    model
        The casice model (:func:`model_for_scenario` builds the one the scenario names).
    scenario
        A Scenario or a name/path.
    dt
        Step [s]; default the scenario's.
    chunk_s
        Simulated time per ``mapaccum`` call [s]; safety is checked after each chunk.
    jit
        Compile the chunk with CasADi's JIT (needs a C compiler; several times faster).
    linearize_every_s
        Online linearization interval [s]; default the scenario's (0 = off).
    closed_loop
        A prebuilt :func:`build_closed_loop` result (skips the trim).
    aircraft_class, category
        MIL-F-8785C class and flight-phase category for grading the online modes
        (:func:`modal_history`).
    settings
        A :class:`SimSettings`; when given, it replaces ``dt``, ``chunk_s``, ``jit`` and
        ``linearize_every_s``.
    pilot
        A live pilot's inputs to replay, one row per step (the ``c`` of
        ``ClosedLoop.piloted``; :func:`casice.codegen.realtime.read_pilot_log`): the run takes as
        many
        steps as it has rows.
    margins_every_s
        Interval [s] of the live envelope margins (:func:`margin_history`; ``None`` or 0:
        off, the default; ``dt``: every sample; ``casice simulate`` uses 0.5 s); they go into
        ``SimResult.margins``, the summary and the CSV.

    Returns
    -------
    SimResult
    """
    if settings is not None:
        dt, chunk_s, jit = settings.dt_s, settings.chunk_s, settings.jit
        linearize_every_s = settings.linearize_every_s
    sc = load_scenario(scenario) if isinstance(scenario, (str, Path)) else scenario
    cl = closed_loop or build_closed_loop(model, sc, dt, piloted=pilot is not None)
    n_steps, C = cl.n_steps, None
    if pilot is not None:  # --- simext: replay a live pilot's inputs through the piloted step
        C = _pilot_rows(cl, pilot)
        n_steps = C.shape[0]
    n_chunk = max(1, min(n_steps, int(round(chunk_s / cl.dt))))
    base = cl.step if C is None else cl.piloted
    run = base.mapaccum("casice_closed_loop_run", n_chunk)
    if jit:
        args = [ca.MX.sym("z", cl.z0.size), ca.MX.sym("k", 1, n_chunk)]
        if C is not None:
            args.append(ca.MX.sym("c", C.shape[1], n_chunk))
        run = ca.Function("casice_closed_loop_run", args, run(*args),
                          ["z", "k", "c"][:len(args)], ["z_next", "u"], jit_options(True))
    zs: list[np.ndarray] = []
    us: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    z_cur, k0, stop = np.asarray(cl.z0, float), 0, "completed"
    t_all = np.arange(n_steps + 1) * cl.dt
    while k0 < n_steps:
        interrupt.check()
        ks = np.arange(k0, k0 + n_chunk, dtype=float)[None, :]
        if C is None:
            Z, U = run(z_cur, ks)
        else:
            Cc = np.zeros((n_chunk, C.shape[1]))
            Cc[:min(n_chunk, n_steps - k0)] = C[k0:k0 + n_chunk]
            Z, U = run(z_cur, ks, Cc.T)
        n = min(n_chunk, n_steps - k0)
        Z, U = np.asarray(Z).T[:n], np.asarray(U).T[:n]  # Z[j] = z(k0+j+1), U[j] = u(k0+j)
        states = np.vstack([z_cur[None, :], Z[:-1]])  # z(k0) .. z(k0+n-1)
        y = _loop_outputs(model, cl, states, U, k0)
        bad = _first_violation(states[:, :13], y, sc, t_all[k0:k0 + n])
        if bad is not None:
            i, stop = bad
            zs.append(states[:i + 1])
            us.append(U[:i + 1])
            ys.append(y[:i + 1])
            break
        zs.append(states)
        us.append(U)
        ys.append(y)
        z_cur, k0 = Z[-1], k0 + n
    if stop == "completed":  # the final sample, with the input the loop would apply there
        if C is None:
            uf = np.asarray(cl.step(z_cur, float(n_steps))[1]).ravel()[None, :]
        else:
            uf = np.asarray(cl.piloted(z_cur, float(n_steps), C[-1])[1]).ravel()[None, :]
        yf = _loop_outputs(model, cl, z_cur[None, :], uf, n_steps)
        zs.append(z_cur[None, :])
        us.append(uf)
        ys.append(yf)
        bad = _first_violation(z_cur[None, :13], yf, sc, t_all[-1:])
        if bad is not None:
            stop = bad[1]
    Zall = np.vstack(zs)
    Uall, Yall = np.vstack(us), np.vstack(ys)
    n = Zall.shape[0]
    outputs = {name: Yall[:, j] for j, name in enumerate(OUTPUT_NAMES)}
    # the summary is computed from this result, then set with replace()
    res = SimResult(sc, t_all[:n], Zall[:, :13], Uall, Zall, outputs,
                    None, stop)  # type: ignore[arg-type]
    every = sc.linearize_every_s if linearize_every_s is None else linearize_every_s
    modal = (tuple(modal_history(model, res, every, p=cl.p, aircraft_class=aircraft_class,
                                 category=category)) if every > 0 else ())
    if margins_every_s:
        res = replace(res, margins=margin_history(model, res, margins_every_s, p=cl.p))
    return replace(res, summary=replace(summarize(model, res), margins=margin_summary(res)),
                   modal=modal)


def summarize(model: Model, res: SimResult) -> SimSummary:
    """The numbers a run is judged by.

    Parameters
    ----------
    model
        The model the run used (for the throttle limit and the calibrated ice-time range).
    res
        The run (its ``summary`` is not read).

    Returns
    -------
    SimSummary
        Stop reason, simulated time, first throttle saturation, lowest speed, altitude lost,
        peak alpha and the stall angle then, smallest stall margin, ice times and notes.
    """
    t, xs, u = res.t, res.xs, res.u
    hi = model.input_bounds()[1]
    sat = np.flatnonzero(np.max(u[:, 5:7] - hi[5:7], axis=1) >= -1e-9)
    d = math.degrees
    i_v, i_h, i_a = int(np.argmin(xs[:, 0])), int(np.argmin(xs[:, 11])), int(np.argmax(xs[:, 1]))
    margin = res.outputs["stall_margin"]
    notes = []
    if np.max(xs[:, 12]) > model.t_model_max_min:
        notes.append(f"ice time passed the model's calibrated {model.t_model_max_min:g} min; "
                     "the effects are held at that value beyond it")
    return SimSummary(
        scenario=res.scenario.name,
        stop_reason=res.stop_reason,
        duration_s=float(t[-1]),
        throttle_saturated_t_s=float(t[sat[0]]) if sat.size else None,
        throttle_saturated_t_ice_min=float(xs[sat[0], 12]) if sat.size else None,
        V_initial_m_s=float(xs[0, 0]),
        V_min_m_s=float(xs[i_v, 0]),
        V_min_t_s=float(t[i_v]),
        h_initial_m=float(xs[0, 11]),
        altitude_lost_m=float(xs[0, 11] - xs[i_h, 11]),
        h_min_t_s=float(t[i_h]),
        alpha_max_deg=d(xs[i_a, 1]),
        alpha_max_t_s=float(t[i_a]),
        alpha_stall_at_alpha_max_deg=d(res.outputs["alpha_stall"][i_a]),
        stall_margin_min_deg=d(float(np.min(margin))),
        t_ice_max_min=float(np.max(xs[:, 12])),
        t_ice_final_min=float(xs[-1, 12]),
        notes=tuple(notes),
    )


# --------------------------------------------------------------------------- live margins
def margin_history(model: Model, res: SimResult, every_s: float = 0.5,
                   p: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The live envelope margins (:func:`casice.trimming.margins.margins`)
    along a run, at every sample.

    ``casice_margins`` (a fixed number of solver iterations, about 20,000 operations) is
    evaluated at the simulated state, the counter's ice time and the run's mass every
    ``every_s`` seconds and at the last sample, and interpolated linearly between those
    samples (held where an end of the interval is not finite, e.g. an infinite time to the
    loss of level flight). ``every_s = dt`` evaluates every sample.

    Parameters
    ----------
    model
        The model the run used.
    res
        The simulation result.
    every_s
        Interval [s] (> 0).
    p
        Model parameters (default ``model.p()`` with the scenario's overrides); ``p[0]`` is
        replaced by the counter.

    Returns
    -------
    dict of numpy.ndarray
        One array per name of :data:`casice.trimming.margins.MARGIN_NAMES` (SI, rad), length of
        ``res.t``, and ``"evaluated"``: True at the samples where it was evaluated.
    """
    from ..trimming.margins import MARGIN_NAMES

    if not (isinstance(every_s, (int, float)) and math.isfinite(every_s) and every_s > 0):
        raise ValueError(f"every_s = {every_s!r}; must be a positive number of seconds")
    p = model.p(**res.scenario.params) if p is None else np.asarray(p, float)
    n = res.t.size
    dt = res.t[1] - res.t[0] if n > 1 else 1.0
    stride = max(1, int(round(every_s / dt)))
    idx = np.unique(np.r_[np.arange(0, n, stride), n - 1])
    P = np.tile(p, (idx.size, 1))
    P[:, 0] = np.clip(res.xs[idx, 12], 0.0, model.t_model_max_min)
    M = np.asarray(live_margins(model).map(idx.size)(res.xs[idx, :12].T, res.u[idx].T, P.T))
    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(MARGIN_NAMES):
        v = M[j]
        full = np.interp(res.t, res.t[idx], np.where(np.isfinite(v), v, 0.0))
        held = v[np.searchsorted(idx, np.arange(n), side="right") - 1]
        pos = np.searchsorted(idx, np.arange(n), side="left").clip(max=idx.size - 1)
        finite_ends = np.isfinite(held) & np.isfinite(v[pos])
        out[name] = np.where(finite_ends, full, held)
    ev = np.zeros(n, bool)
    ev[idx] = True
    out["evaluated"] = ev
    return out


def margin_summary(res: SimResult) -> dict[str, Any]:
    """The margin numbers of a run (empty without margins).

    Returns
    -------
    dict
        ``speed_margin_min_m_s`` (smallest V - V_min_level; negative: below the slowest level
        flight) and its time, ``bank_max_min_deg`` (smallest level-turn bank at the flown
        speed) and its time, ``level_flight_lost_t_s`` (first sample at which level flight at
        the flown speed is no longer possible, or None), ``time_to_level_loss_initial_s`` and
        ``t_ice_level_loss_initial_min`` (predicted at t = 0; None if never),
        ``V_stall_1g_final_m_s``, ``throttle_best_level_max`` (above 1: level flight lost at
        every speed) and ``margins_every_s``.
    """
    mg = res.margins
    if not mg:
        return {}
    t, V = res.t, res.xs[:, 0]
    d = math.degrees
    sm = V - mg["V_min_level_m_s"]
    i_s, i_b = int(np.argmin(sm)), int(np.argmin(mg["bank_max_rad"]))
    lost = np.flatnonzero(mg["time_to_level_loss_s"] <= 0.0)
    ev = np.flatnonzero(mg["evaluated"])

    def fin(v: float) -> float | None:
        return float(v) if math.isfinite(v) else None

    return {
        "speed_margin_min_m_s": float(sm[i_s]),
        "speed_margin_min_t_s": float(t[i_s]),
        "bank_max_min_deg": d(float(mg["bank_max_rad"][i_b])),
        "bank_max_min_t_s": float(t[i_b]),
        "level_flight_lost_t_s": float(t[lost[0]]) if lost.size else None,
        "time_to_level_loss_initial_s": fin(mg["time_to_level_loss_s"][0]),
        "t_ice_level_loss_initial_min": fin(mg["t_ice_level_loss_min"][0]),
        "V_stall_1g_final_m_s": float(mg["V_stall_1g_m_s"][-1]),
        "throttle_best_level_max": float(np.max(mg["throttle_best_level"])),
        "margins_every_s": float(t[ev[1]] - t[ev[0]]) if ev.size > 1 else 0.0,
    }


# --------------------------------------------------------------------------- online modes
def modal_history(model: Model, res: SimResult, every_s: float = 10.0,
                  p: np.ndarray | None = None, aircraft_class: str = "II-L",
                  category: str = "B") -> list[ModalRecord]:
    """Modal parameters and MIL-F-8785C levels along a run from the exact Jacobian at the
    simulated states.

    Trim-free, as the thesis: at t = 0, every_s, 2 every_s, ... the state matrix
    ``A = d f / d x`` is taken at the current state, inputs and ice time (the counter), and
    its longitudinal (V, alpha, q, theta) and lateral (beta, p, r, phi) blocks go to
    :func:`casice.hq.grading.longitudinal_modes` and :func:`casice.hq.grading.lateral_modes`; the
    modes are
    graded as in the modal study (:func:`casice.analysis.modes_study.grade_modes`: n/alpha from the
    model's CL_alpha at the state, the Dutch roll's |phi/beta|).

    Parameters
    ----------
    model
        The model the run used.
    res
        The simulation result.
    every_s
        Interval [s] (> 0).
    p
        Model parameters (default ``model.p()`` with the scenario's overrides).
    aircraft_class, category
        MIL-F-8785C class and flight-phase category (see :func:`casice.hq.grading.grade`).

    Returns
    -------
    list of ModalRecord
        One per linearization time; a block whose modes cannot be identified is left out, a
        state whose modes cannot be graded has ``grading=None``.
    """
    from ..hq.grading import CATEGORIES, CLASSES, lateral_modes, longitudinal_modes
    from ..linear.modal import grade_modes

    if aircraft_class not in CLASSES:
        raise ValueError(f"unknown aircraft class {aircraft_class!r}; valid: {', '.join(CLASSES)}")
    if category not in CATEGORIES:
        raise ValueError(f"unknown category {category!r}; valid: {', '.join(CATEGORIES)}")
    if not every_s > 0:
        raise ValueError(f"every_s = {every_s!r}; must be > 0")
    p = model.p(**res.scenario.params) if p is None else np.asarray(p, float)
    dt = res.t[1] - res.t[0] if res.t.size > 1 else 1.0
    stride = max(1, int(round(every_s / dt)))
    idx = np.arange(0, res.t.size, stride)
    P = np.tile(p, (idx.size, 1))
    P[:, 0] = res.xs[idx, 12]
    A_all = np.asarray(model.jacobian_function().map(idx.size)(
        res.xs[idx, :12].T, res.u[idx].T, P.T)[0])
    il, ia = list(LON_IDX), list(LAT_IDX)
    out = []
    for j, i in enumerate(idx):
        A = A_all[:, 12 * j:12 * (j + 1)]
        modes: dict[str, Any] = {}
        # a state whose matrix hq rejects (non-finite near a departure) gets no modes; the
        # record stays, so the plots show a gap rather than a wrong value
        with contextlib.suppress(ValueError):
            modes.update(longitudinal_modes(A[np.ix_(il, il)]))
        with contextlib.suppress(ValueError):
            modes.update(lateral_modes(A[np.ix_(ia, ia)]))
        graded: tuple[Any, float | None, float | None] = (None, None, None)
        if modes:
            # a state hq cannot grade (non-finite n/alpha near a departure) keeps its modes
            with contextlib.suppress(ValueError):
                graded = grade_modes(model, res.xs[i, :12], res.u[i], P[j], modes,
                                     aircraft_class, category)
        out.append(ModalRecord(float(res.t[i]), float(res.xs[i, 12]), float(res.xs[i, 0]),
                               float(res.xs[i, 11]), modes, *graded))
    return out


def modal_history_csv(records: Sequence[ModalRecord]) -> str:
    """Online modal records as CSV text (the ``modes.csv`` of ``casice simulate``).

    Parameters
    ----------
    records
        :func:`modal_history` records.

    Returns
    -------
    str
        One row per record with the keys of :meth:`ModalRecord.row` (union over the records,
        in first-seen order; missing values empty), 8 significant digits.
    """
    rows = [r.row() for r in records]
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    lines = [",".join(keys)]
    for r in rows:
        lines.append(",".join("" if r.get(k) is None else f"{r[k]:.8g}" for k in keys))
    return "\n".join(lines) + "\n"
