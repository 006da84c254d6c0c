"""The closed loop's extensions: disturbances, engine lag, failures, sensors, live pilot input.

:func:`casice.simulation.simulate.build_closed_loop` hands its graph to a :class:`LoopExtension` at
three
marked places (pilot increments, the state the autopilots read, the plant step) when a
scenario switches any of :data:`casice.simulation.abnormal.EXT_TABLES` on or a live pilot flies it.
The
extension adds its own closed-loop states after the existing ones, so the generated C carries
them too:

========================  =====================================================================
``eng_T_L``, ``eng_T_R``  thrust fraction of each engine (first-order lag, integrated by the RK4
                          step with the aircraft)
``turb_<s>``, ``rng_<i>`` the 8 Dryden filter states and the 6 generator states
``gust_latch_s``          time the discrete gust started (-1 before), for an ice-time start
``fail_<i>_s``            time failure ``i`` fired (-1 before)
``fail_<i>_held``         the surface deflection [rad] or sensor reading held by a jam/stuck
                          failure
``icedet_ratio``,         low-passed lift ratio and the time the ice detector tripped (-1
``icedet_s``              before)
========================  =====================================================================

One step (all from the state at its start, inputs and gusts held over the step): gusts ``C s``
plus the discrete gust; air data (airspeed and angle of attack relative to the gusts) through
the sensor failures to the autopilots; the autopilots' commands through the jams and the engine
failures to the actuators; one RK4 step of :attr:`casice.model.symbolic_model.Model.f_dist` (wind
and
its shear from the altitude in every stage, ice mass and c.g. shift from the ice counter) with
the engine lag and the ice counter; then the filters, generators and latches advance. The step
Function keeps its signature ``(z, k) -> (z_next, u)``; ``u`` is what the actuators apply (jammed
surfaces, the engines' lagged thrust fractions), so outputs and Jacobians along a run see the
aircraft as flown. The piloted step ``casice_piloted_step(z, k, c)`` adds the live inputs ``c``
(:data:`PILOT_NAMES`, then one trigger per failure, then :data:`ICE_SWITCH_NAMES`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ..model.atmosphere import G0_M_S2, isa
from ..model.symbolic_model import DIST_NAMES, INPUT_NAMES, Model, relative_air
from . import disturbances as dist
from .abnormal import Extensions, FailureSpec

__all__ = ["ICE_SWITCH_NAMES", "PILOT_NAMES", "ExtensionInfo", "LoopExtension"]

#: Live pilot inputs (increments on the scenario's inputs, like its pilot inputs): elevator
#: [rad] (both halves, trailing edge down positive), aileron [rad] (da_L = +da, da_R = -da,
#: positive rolls right), rudder [rad] (trailing edge left positive), throttles [-].
PILOT_NAMES: tuple[str, ...] = ("de", "da", "dr", "thr_L", "thr_R")

#: Live ice-protection switches, the last inputs of the piloted step's ``c`` (issue 24):
#: ``switch:anti_ice`` (1: anti-ice on, no growth and the bleed's thrust x (1 - b); the loop
#: holds it while on) and ``switch:boot_inflate`` (1 for one frame: the boots inflate once
#: and the counter drops to the boots' residual fraction; a manual single cycle).
ICE_SWITCH_NAMES: tuple[str, ...] = ("switch:anti_ice", "switch:boot_inflate")

_SURF = {"de_L": (0,), "de_R": (1,), "da_L": (2,), "da_R": (3,), "dr": (4,), "de": (0, 1),
         "da": (2, 3)}


@dataclass(frozen=True)
class ExtensionInfo:
    """What a closed loop's extension does, for reports and the real-time loop.

    Attributes
    ----------
    spec : Extensions
        The scenario's tables.
    dryden : casice.simulation.disturbances.DrydenParameters or None
        The turbulence parameters in effect (frozen at the trim condition).
    control_names : tuple of str
        Names of the ``c`` input of the piloted step: :data:`PILOT_NAMES`, then
        ``trigger:<failure label>``, then :data:`ICE_SWITCH_NAMES`.
    failure_labels : tuple of str
        Failure labels, in ``c`` order.
    h_ref_m : float
        Reference altitude of the wind profile [m].
    V_trim_m_s : float
        Airspeed the gust distances and the turbulence filters use [m/s].
    """

    spec: Extensions
    dryden: Any
    control_names: tuple[str, ...]
    failure_labels: tuple[str, ...]
    h_ref_m: float
    V_trim_m_s: float


class LoopExtension:
    """Builder of the extension's part of one closed-loop graph (see the module text).

    Use: construct (it names its states), add :attr:`state_names` to the loop's names, then
    :meth:`bind` to the loop's symbols, and call :meth:`pilot_increments`,
    :meth:`sensed_state` and :meth:`plant_step` at the marked places in that order.

    Parameters
    ----------
    model : Model
    spec : Extensions
    trim : TrimResult
        The initial condition (its speed and altitude freeze the turbulence filters).
    dt : float
        Step [s].
    p : numpy.ndarray
        Model parameters (``p[1]`` the clean mass).
    """

    def __init__(self, model: Model, spec: Extensions, trim: Any, dt: float, p: np.ndarray):
        self.model, self.spec, self.dt = model, spec, float(dt)
        self.p = np.asarray(p, float)
        self.V0 = float(trim.x[0])
        self.h0 = float(trim.x[11])
        self.u_trim = np.asarray(trim.u, float)
        self.lag = spec.engine_lag
        self.failures: tuple[FailureSpec, ...] = spec.failures
        self.filter = None
        if spec.turbulence is not None:
            t = spec.turbulence
            par = dist.dryden_parameters(self.h0, self.V0, model.aircraft.b_m, t.intensity,
                                         t.sigma_m_s, t.probability)
            self.filter = dist.dryden_filter(par, self.dt, t.components)
        names: list[str] = []
        if self.lag is not None:
            names += ["eng_T_L", "eng_T_R"]
        if self.filter is not None:
            names += [f"turb_{n}" for n in dist.TURB_STATE_NAMES]
            names += [f"rng_{i + 1}" for i in range(dist.N_RNG)]
        if spec.gust is not None and spec.gust.at_ice_min is not None:
            names.append("gust_latch_s")
        for i, f in enumerate(self.failures):
            names.append(f"fail_{i}_s")
            if (f.kind == "surface_jam" and f.deflection_rad is None) or (
                    f.kind == "sensor" and f.mode == "stuck"):
                names += [f"fail_{i}_held_{j}" for j in range(len(_SURF.get(f.target, (0,))))]
        if spec.ice_detector is not None:
            names += ["icedet_ratio", "icedet_s"]
        self.state_names: tuple[str, ...] = tuple(names)
        self.control_names: tuple[str, ...] = PILOT_NAMES + tuple(
            f"trigger:{f.label}" for f in self.failures) + ICE_SWITCH_NAMES
        self.c = ca.SX.sym("c", len(self.control_names))
        self.uses_dist = any(v is not None for v in (spec.wind, spec.turbulence, spec.gust,
                                                     spec.ice_mass))

    # -- wiring
    def bind(self, z: ca.SX, k: ca.SX, index: dict[str, int]) -> None:
        """Attach to the loop's state ``z``, step index ``k`` and name -> index map."""
        self.z, self.k, self.ix = z, k, index
        self.t = k * self.dt
        self.t_ice = z[12]
        self.x_true = z[:12]
        self._gusts = self._gust_vector()
        self._latch_next: list[Any] = []
        self._on: dict[int, Any] = {}
        self._fire: dict[int, Any] = {}
        for i, f in enumerate(self.failures):
            old = self._s(f"fail_{i}_s")
            cond = self.c[len(PILOT_NAMES) + i] > 0.5
            if f.start_s is not None:
                cond = ca.logic_or(cond, self.t >= f.start_s - 1e-9)
            if f.at_ice_min is not None:
                cond = ca.logic_or(cond, self.t_ice >= f.at_ice_min - 1e-12)
            fire = ca.logic_and(old < 0, cond)
            new = ca.if_else(fire, self.t, old)
            self._fire[i], self._on[i] = fire, new >= 0
            self._latch_next.append((f"fail_{i}_s", new))

    def _s(self, name: str) -> Any:
        return self.z[self.ix[name]]

    # -- hook 1
    def pilot_increments(self) -> dict[str, Any]:
        """The live pilot's increments by input target (zero in the scenario's own step)."""
        return {n: self.c[i] for i, n in enumerate(PILOT_NAMES)}

    # -- gusts
    def _gust_vector(self) -> Any:
        g = ca.SX.zeros(6)
        if self.filter is not None:
            s = ca.vertcat(*[self._s(f"turb_{n}") for n in dist.TURB_STATE_NAMES])
            g = g + ca.mtimes(ca.DM(self.filter.C), s)
        gs = self.spec.gust
        if gs is not None:
            if gs.at_ice_min is not None:
                old = self._s("gust_latch_s")
                new = ca.if_else(ca.logic_and(old < 0, self.t_ice >= gs.at_ice_min - 1e-12),
                                 self.t, old)
                self._gust_latch_next = new
                tau = ca.if_else(new >= 0, self.t - new, -1.0)
            else:
                tau = self.t - gs.start_s
            shape = dist.gust_profile(self.V0 * tau, gs.length_m, gs.hold_m, gs.returns)
            g = g + ca.vertcat(gs.u_m_s * shape, gs.v_m_s * shape, gs.w_m_s * shape, 0, 0, 0)
        return g

    # -- hook 2
    def sensed_state(self, x: Any) -> Any:
        """The 12-state vector the autopilots read: airspeed and angle of attack from the air
        data (relative to the gusts) through the sensor failures; the rest true."""
        g = self._gusts
        w = ca.vertcat(ca.SX.zeros(6), g, 0)
        V_a, alpha_a, *_ = relative_air(x[0], x[1], x[2], x[3], x[4], x[5], w)
        readings = {"airspeed": V_a, "alpha": alpha_a}
        self._held_next: list[tuple[str, Any]] = []
        for i, f in enumerate(self.failures):
            if f.kind != "sensor":
                continue
            cur = readings[f.target]
            if f.mode == "bias":
                readings[f.target] = ca.if_else(self._on[i], cur + f.bias, cur)
            else:
                name = f"fail_{i}_held_0"
                held = ca.if_else(self._fire[i], cur, self._s(name))
                self._held_next.append((name, held))
                readings[f.target] = ca.if_else(self._on[i], held, cur)
        self.V_sensed, self.alpha_sensed = readings["airspeed"], readings["alpha"]
        return ca.vertcat(self.V_sensed, self.alpha_sensed, x[2:])

    # -- hook 3
    def _actuators(self, u_cmd: Any) -> tuple[list[Any], list[Any]]:
        u = [u_cmd[j] for j in range(7)]
        for i, f in enumerate(self.failures):
            if f.kind == "surface_jam":
                for j, col in enumerate(_SURF[f.target]):
                    if f.deflection_rad is None:
                        name = f"fail_{i}_held_{j}"
                        held = ca.if_else(self._fire[i], u[col], self._s(name))
                        self._held_next.append((name, held))
                    else:
                        held = f.deflection_rad
                    u[col] = ca.if_else(self._on[i], held, u[col])
            elif f.kind == "engine_out":
                col = 5 if f.target == "left" else 6
                u[col] = ca.if_else(self._on[i], 0.0, u[col])
        thr_cmd = u[5:7]
        return u, thr_cmd

    def _ice_mass(self, t_ice: Any, mass0: Any) -> tuple[Any, Any]:
        im = self.spec.ice_mass
        if im is None:
            return mass0, 0.0
        m_ice = im.kg_per_min * t_ice
        return mass0 + m_ice, -m_ice * im.x_ice_m / (mass0 + m_ice)

    def _disturbance(self, x: Any, t_ice: Any, mass0: Any, g: Any) -> Any:
        if self.spec.wind is not None:
            W, dW = dist.wind_ned(self.spec.wind, x[11], self.h0)
        else:
            W, dW = ca.SX.zeros(3), ca.SX.zeros(3)
        _, dx = self._ice_mass(t_ice, mass0)
        return ca.vertcat(W, dW, g, dx)

    def _rhs(self) -> ca.Function:
        m = self.model
        nl = 2 if self.lag is not None else 0
        xe = ca.SX.sym("xe", 13 + nl)
        u = ca.SX.sym("u", 7)
        p = ca.SX.sym("p", 5)
        g = ca.SX.sym("g", 6)
        x, t_ice = xe[:12], xe[12]
        mass, _ = self._ice_mass(t_ice, p[1])
        p_eff = ca.vertcat(t_ice, mass, p[2:])
        if self.lag is not None:
            T = xe[13:15]
            u_pl = ca.vertcat(u[:5], T)
        else:
            u_pl = u
        if self.uses_dist:
            xdot = m.f_dist(x, u_pl, p_eff, self._disturbance(x, t_ice, p[1], g))
        else:
            xdot = m.f(x, u_pl, p_eff)
        parts = [xdot, m.ice_rate(x[11], x[0], t_ice, p)]
        if self.lag is not None:
            for j in range(2):
                cmd = u[5 + j]
                tau = ca.if_else(cmd > T[j], self.lag.tau_up_s, self.lag.tau_down_s)
                parts.append((cmd - T[j]) / tau)
        return ca.Function("casice_ext_dynamics", [xe, u, p, g], [ca.vertcat(*parts)],
                           ["xe", "u", "p", "g"], ["xedot"])

    def plant_step(self, u_cmd: Any, p: np.ndarray) -> tuple[Any, Any, list[Any]]:
        """The failure-applied, lagged, disturbed RK4 step.

        Returns
        -------
        (xs_next, u_applied, ext_next)
            The next 13 plant states, the inputs the actuators apply over the step, and the
            next values of :attr:`state_names` in order.
        """
        if not hasattr(self, "_held_next"):
            self.sensed_state(self.x_true)
        u_list, thr_cmd = self._actuators(u_cmd)
        u_surf = ca.vertcat(*u_list)
        F = self._rhs()
        dt = self.dt
        xe = self.z[:13]
        if self.lag is not None:
            xe = ca.vertcat(xe, self._s("eng_T_L"), self._s("eng_T_R"))
        g = self._gusts
        pv = ca.DM(p)
        k1 = F(xe, u_surf, pv, g)
        k2 = F(xe + 0.5 * dt * k1, u_surf, pv, g)
        k3 = F(xe + 0.5 * dt * k2, u_surf, pv, g)
        k4 = F(xe + dt * k3, u_surf, pv, g)
        xn = xe + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        xs_next = ca.vertcat(xn[:12], ca.fmax(xn[12], 0.0))
        if self.lag is not None:
            u_app = ca.vertcat(u_surf[:5], xe[13], xe[14])
        else:
            u_app = u_surf
        self.u_applied = u_app
        nxt: dict[str, Any] = {}
        if self.lag is not None:
            nxt["eng_T_L"], nxt["eng_T_R"] = xn[13], xn[14]
        if self.filter is not None:
            s = ca.vertcat(*[self._s(f"turb_{n}") for n in dist.TURB_STATE_NAMES])
            nrm, r_n = dist.rng_normals([self._s(f"rng_{i + 1}") for i in range(dist.N_RNG)])
            s_n = (ca.mtimes(ca.DM(self.filter.Phi), s)
                   + ca.mtimes(ca.DM(self.filter.G), ca.vertcat(*nrm)))
            for j, n in enumerate(dist.TURB_STATE_NAMES):
                nxt[f"turb_{n}"] = s_n[j]
            for i in range(dist.N_RNG):
                nxt[f"rng_{i + 1}"] = r_n[i]
        if "gust_latch_s" in self.state_names:
            nxt["gust_latch_s"] = self._gust_latch_next
        for name, v in self._latch_next + self._held_next:
            nxt[name] = v
        if self.spec.ice_detector is not None:
            r_f, det = self._detector(u_app, p)
            nxt["icedet_ratio"], nxt["icedet_s"] = r_f, det
        return xs_next, u_app, [nxt[n] for n in self.state_names]

    def _detector(self, u_app: Any, p: np.ndarray) -> tuple[Any, Any]:
        spec = self.spec.ice_detector
        ac = self.model.aircraft
        x = self.x_true
        y = self.outputs_expr(u_app, p)
        n_z = y[2]
        rho = isa(x[11]).rho_kg_m3
        qbar_s = 0.5 * rho * self.V_sensed**2
        de = 0.5 * (u_app[0] + u_app[1])
        cl_meas = n_z * float(p[1]) * G0_M_S2 / (qbar_s * ac.S_m2)
        cl_clean = ac.CLa * (self.alpha_sensed - ac.alpha0_rad) + ac.derivatives["CLde"] * de
        ratio = cl_meas / ca.fmax(cl_clean, 1e-3)
        r_old = self._s("icedet_ratio")
        r_new = r_old + self.dt / spec.tau_s * (ratio - r_old)
        old = self._s("icedet_s")
        trip = ca.logic_and(old < 0, r_old < 1.0 - spec.threshold)
        return r_new, ca.if_else(trip, self.t, old)

    # -- outputs and initial values
    def outputs_expr(self, u_app: Any, p: np.ndarray) -> Any:
        """:data:`casice.model.symbolic_model.OUTPUT_NAMES` at the step start, as the aircraft flies
        (gust-relative angles, the ice mass); ``u_app`` the applied inputs."""
        x, t_ice = self.x_true, self.t_ice
        mass, _ = self._ice_mass(t_ice, float(p[1]))
        p_eff = ca.vertcat(t_ice, mass, ca.DM(p[2:]))
        w = self._disturbance(x, t_ice, float(p[1]), self._gusts)
        if self.uses_dist:
            return self.model.out_dist(x, u_app, p_eff, w)
        return self.model.out(x, u_app, p_eff)

    def initial(self) -> dict[str, float]:
        """Initial values of :attr:`state_names` (engines at the trim throttles, turbulence from
        a seeded draw of its stationary distribution, latches at -1)."""
        out: dict[str, float] = {}
        if self.lag is not None:
            out["eng_T_L"], out["eng_T_R"] = float(self.u_trim[5]), float(self.u_trim[6])
        if self.filter is not None:
            s0, r0 = dist.stationary_start(self.filter, self.spec.turbulence.seed)
            for j, n in enumerate(dist.TURB_STATE_NAMES):
                out[f"turb_{n}"] = float(s0[j])
            for i in range(dist.N_RNG):
                out[f"rng_{i + 1}"] = float(r0[i])
        for n in self.state_names:
            if n.endswith("_s") and (n.startswith("fail_") or n in ("gust_latch_s",
                                                                     "icedet_s")):
                out[n] = -1.0
            elif n == "icedet_ratio":
                out[n] = 1.0
            out.setdefault(n, 0.0)
        return out

    def info(self) -> ExtensionInfo:
        """The :class:`ExtensionInfo` of this loop."""
        return ExtensionInfo(self.spec, None if self.filter is None else self.filter.params,
                             self.control_names, tuple(f.label for f in self.failures),
                             self.h0, self.V0)


def _check_names() -> None:  # the disturbance vector layout this module assumes
    assert DIST_NAMES[6:12] == dist.GUST_NAMES and INPUT_NAMES[5:] == ("thr_L", "thr_R")


_check_names()
