"""Autopilot laws as symbolic CasADi pieces: altitude/speed hold, roll-attitude hold, yaw damper.

Every law is discrete: it reads the state at the start of a fixed step of length ``dt`` [s],
returns the inputs held over the step, and advances its own states (integrators, filters) by
forward Euler. All laws act as increments on the trim inputs and are saturated at the actuator
limits with conditional-integration anti-windup, so saturation is visible in a run. Gains were
chosen on the Citation II at the thesis condition (4450 m, 125 m/s) from the linear model and
checked in simulation; every gain is a field, overridable from a scenario file
(``[autopilot.gains.<group>]``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca

__all__ = ["AlphaLimiter", "AltitudeSpeedHold", "RollAttitudeHold", "YawDamper", "h_dot",
           "saturate"]


def saturate(v: Any, lo: float, hi: float) -> Any:
    """Clip ``v`` to ``[lo, hi]`` (a hard limit: simulation only, never in IPOPT paths)."""
    return ca.fmin(ca.fmax(v, lo), hi)


def _hold_if(sat_hi: Any, sat_lo: Any, err_push: Any) -> Any:
    """1 where integrating is allowed: not saturated, or the error pulls back from the limit."""
    return ca.if_else(ca.logic_or(ca.logic_and(sat_hi, err_push > 0),
                                  ca.logic_and(sat_lo, err_push < 0)), 0.0, 1.0)


def h_dot(x: Any) -> Any:
    """Climb rate [m/s] from the 12-state vector (the model's kinematic h equation)."""
    V, alpha, beta, phi, theta = x[0], x[1], x[2], x[6], x[7]
    u = V * ca.cos(alpha) * ca.cos(beta)
    v = V * ca.sin(beta)
    w = V * ca.sin(alpha) * ca.cos(beta)
    return (u * ca.sin(theta) - v * ca.sin(phi) * ca.cos(theta)
            - w * ca.cos(phi) * ca.cos(theta))


@dataclass(frozen=True)
class AltitudeSpeedHold:
    """Altitude hold through a pitch-attitude inner loop (elevator) and speed hold (throttle).

    Pitch command and elevator (trailing edge down positive, so a positive pitch error pushes
    the elevator down)::

        theta_cmd = theta_0 + sat(k_h e_h + ki_h int(e_h) - k_hdot h_dot, +-theta_limit)
        de        = sat(de_0 + k_theta (theta - theta_cmd) + k_q q, elevator limits)

    with ``e_h = h_ref - h`` [m]. Throttle (both engines alike)::

        thr = sat(thr_0 + k_V e_V + ki_V int(e_V), throttle limits),  e_V = V_ref - V [m/s]

    Integrators stop while their actuator is saturated in the direction the error pushes.

    Attributes
    ----------
    k_h : float
        Pitch command per altitude error [rad/m].
    ki_h : float
        Integral gain [rad/(m s)].
    k_hdot : float
        Pitch command per climb rate [rad/(m/s)].
    theta_limit_deg : float
        Limit of the pitch command increment [deg].
    k_theta : float
        Elevator per pitch error [rad/rad].
    k_q : float
        Elevator per pitch rate [rad/(rad/s)].
    k_V : float
        Throttle per speed error [1/(m/s)].
    ki_V : float
        Throttle integral gain [1/(m/s s)].
    """

    k_h: float = 0.002
    ki_h: float = 0.0001
    k_hdot: float = 0.012
    theta_limit_deg: float = 15.0
    k_theta: float = 1.2
    k_q: float = 0.5
    k_V: float = 0.08
    ki_V: float = 0.008

    state_names = ("int_e_h", "int_e_V")

    def law(self, x: Any, s: Any, h_ref: Any, V_ref: Any, theta0: float, de0: float,
            thr0: float, dt: float, de_lim: tuple[float, float], thr_lim: tuple[float, float],
            altitude: bool = True, speed: bool = True) -> tuple[Any, Any, Any]:
        """Elevator [rad], throttle [-] and the next integrator states ``[int_e_h, int_e_V]``.

        ``altitude``/``speed`` False keeps that channel at its trim value (integrator frozen).
        """
        V, q, theta, h = x[0], x[4], x[7], x[11]
        lim = math.radians(self.theta_limit_deg)
        e_h = h_ref - h
        theta_cmd = theta0 + saturate(self.k_h * e_h + self.ki_h * s[0] - self.k_hdot * h_dot(x),
                                      -lim, lim)
        de_raw = de0 + self.k_theta * (theta - theta_cmd) + self.k_q * q
        de = saturate(de_raw, *de_lim)
        # more altitude needs nose up = elevator up (negative): e_h > 0 pushes de towards de_lim[0]
        ok_h = _hold_if(de_raw <= de_lim[0], de_raw >= de_lim[1], e_h)
        e_V = V_ref - V
        thr_raw = thr0 + self.k_V * e_V + self.ki_V * s[1]
        thr = saturate(thr_raw, *thr_lim)
        ok_V = _hold_if(thr_raw >= thr_lim[1], thr_raw <= thr_lim[0], e_V)
        if not altitude:
            de, ok_h = ca.SX(de0), 0.0
        if not speed:
            thr, ok_V = ca.SX(thr0), 0.0
        s_next = ca.vertcat(s[0] + dt * e_h * ok_h, s[1] + dt * e_V * ok_V)
        return de, thr, s_next


@dataclass(frozen=True)
class RollAttitudeHold:
    """PID bank-angle hold on the ailerons with rudder turn coordination on sideslip.

    ::

        da = sat(da_0 + k_phi e_phi + ki_phi int(e_phi) - k_p p, aileron limits)
        dr = dr_0 - k_beta beta - ki_beta int(beta)

    ``e_phi = phi_ref - phi`` [rad]; ``da`` is the antisymmetric aileron (da_L = +da,
    da_R = -da, positive rolls right). Rudder trailing edge left is positive and yaws the nose
    left, so positive sideslip (wind from the right) is driven out with negative rudder. The
    derivative acts on the roll rate (no derivative kick on a bank command).

    Attributes
    ----------
    k_phi : float
        Aileron per bank error [rad/rad].
    ki_phi : float
        Integral gain [rad/(rad s)].
    k_p : float
        Aileron per roll rate [rad/(rad/s)].
    k_beta : float
        Rudder per sideslip [rad/rad].
    ki_beta : float
        Rudder integral gain [rad/(rad s)].
    """

    k_phi: float = 0.5
    ki_phi: float = 0.05
    k_p: float = 0.12
    k_beta: float = 1.5
    ki_beta: float = 0.5

    state_names = ("int_e_phi", "int_beta")

    def law(self, x: Any, s: Any, phi_ref: Any, da0: float, dr0: float, dt: float,
            da_lim: tuple[float, float], dr_lim: tuple[float, float]) -> tuple[Any, Any, Any]:
        """Antisymmetric aileron [rad], rudder [rad] and the next ``[int_e_phi, int_beta]``."""
        beta, p, phi = x[2], x[3], x[6]
        e_phi = phi_ref - phi
        da_raw = da0 + self.k_phi * e_phi + self.ki_phi * s[0] - self.k_p * p
        da = saturate(da_raw, *da_lim)
        ok_phi = _hold_if(da_raw >= da_lim[1], da_raw <= da_lim[0], e_phi)
        dr_raw = dr0 - self.k_beta * beta - self.ki_beta * s[1]
        dr = saturate(dr_raw, *dr_lim)
        ok_b = _hold_if(dr_raw <= dr_lim[0], dr_raw >= dr_lim[1], beta)
        return da, dr, ca.vertcat(s[0] + dt * e_phi * ok_phi, s[1] + dt * beta * ok_b)


@dataclass(frozen=True)
class YawDamper:
    """Washed-out yaw-rate feedback to the rudder (off unless a scenario engages it).

    ::

        r_w = r - r_f,   r_f' = (r - r_f) / tau_washout,   dr_increment = k_r r_w

    Positive yaw rate is opposed by positive (trailing edge left) rudder; the washout lets a
    steady turn rate through.

    Attributes
    ----------
    k_r : float
        Rudder per washed-out yaw rate [rad/(rad/s)].
    tau_washout_s : float
        Washout time constant [s].
    """

    k_r: float = 0.8
    tau_washout_s: float = 2.0

    state_names = ("r_filtered",)

    def law(self, x: Any, s: Any, dt: float) -> tuple[Any, Any]:
        """Rudder increment [rad] and the next filter state."""
        r = x[5]
        r_w = r - s[0]
        return self.k_r * r_w, ca.vertcat(s[0] + dt * r_w / self.tau_washout_s)


@dataclass(frozen=True)
class AlphaLimiter:
    """Angle-of-attack limiter (envelope protection): an elevator command that holds alpha at a
    limit and overrides the other elevator commands whenever it is more nose-down.

    ::

        e      = alpha - (alpha_lim - hold_below)
        de_lim = de_0 + k_alpha e + k_q q + ki_alpha int(e)
        de     = max(de_cmd, de_lim)        (trailing edge down, nose down, is positive)

    ``de_cmd`` is the elevator the autopilot and pilot inputs ask for, ``de_0`` the trim
    elevator. The integrator runs only while the limiter is selected (so it does not wind up
    below the limit) and removes the steady error of the proportional term, so alpha settles
    on the hold point ``alpha_lim - hold_below`` rather than above it. The hold point sits a
    little below the limit so that the transients of the loop (the capture, and the light
    oscillation of the path while the limiter holds alpha at full throttle: up to 0.08 deg
    above the hold point in the shipped scenarios) stay below the limit itself.
    ``alpha_lim`` is the protection's reference stall angle minus a margin, computed in the
    closed loop (:func:`casice.simulation.simulate.build_closed_loop`): the iced one follows the ice
    counter through the model's stall table, the clean one is fixed.

    Attributes
    ----------
    k_alpha : float
        Elevator per alpha above the limit [rad/rad].
    ki_alpha : float
        Integral gain [rad/(rad s)].
    k_q : float
        Elevator per pitch rate [rad/(rad/s)] (damping; as the pitch loop's ``k_q``).
    hold_below_deg : float
        Distance of the hold point below the limit [deg].
    """

    k_alpha: float = 2.0
    ki_alpha: float = 1.0
    k_q: float = 0.5
    hold_below_deg: float = 0.25

    state_names = ("int_e_alpha",)

    def law(self, x: Any, s: Any, alpha_lim: Any, de0: float, de_cmd: Any, dt: float
            ) -> tuple[Any, Any, Any]:
        """Limited elevator [rad] (before actuator saturation), the selection flag (1 while the
        limiter commands the elevator) and the next integrator state."""
        alpha, q = x[1], x[4]
        e = alpha - (alpha_lim - math.radians(self.hold_below_deg))
        de_lim = de0 + self.k_alpha * e + self.k_q * q + self.ki_alpha * s[0]
        active = de_lim > de_cmd
        de = ca.if_else(active, de_lim, de_cmd)
        return de, active, ca.vertcat(s[0] + dt * e * ca.if_else(active, 1.0, 0.0))
