"""Live envelope margins: one CasADi Function of the current state, ice time and mass.

``casice_margins(x[12], u[7], p[5]) -> m`` (:data:`MARGIN_NAMES`) is built on first use by
:func:`margins`. Every quantity is an **exact local solve inside
the
graph** (no table, no trim call): a fixed number of safeguarded iterations on the model's own
wings-level equilibrium, so it holds at any altitude, ice time and mass, and generates to C like
the rest of the model.

The reduced equilibrium
-----------------------
For steady wings-level flight at speed ``V``, angle of attack ``alpha`` and flight-path angle 0
(``theta = alpha``, ``beta = p = r = phi = 0``) the body-axis force and pitch equations of
:func:`casice.model.symbolic_model.build_model` reduce exactly to::

    T cos(alpha) = qbar S CD(alpha, de)          (along the flight path)
    qbar S CL(alpha, de) + T sin(alpha) = n W     (normal to it; n = 1 in level flight)
    qbar S c Cm(alpha, de) + M_T = 0              (pitch)

with the model's own coefficients (:attr:`Model.aero`, icing and stall tables included). The
coefficients are affine in the elevator and the thrust ``T = thr T_max(V, h)`` and its moment
``M_T`` are linear in the throttle, so the pitch and path equations give the throttle and
elevator in closed form; only the lift equation is nonlinear (:func:`balance_function`). It is
the trim of :mod:`casice.trimming.api` for level flight (same residual to round-off; tests compare).

A level turn at bank ``mu`` is the same balance at ``n = 1/cos(mu)`` with the pitch rate of
the turn, ``q = g (n^2 - 1)/(n V)``, in the coefficients; the gyroscopic pitch moment of the
turn (``Ixz r^2``, ``(Izz - Ixx) p r``) is left out, which the tests bound against the full
turn trim.

What is computed
----------------
``V_stall_1g``: the speed of 1-g level flight at the iced stall angle (``alpha_cap``, the
trim's limit: the lift table's stall angle, capped at 20 deg), whatever throttle that needs.
Along the level-flight curve, parametrized by alpha (``V(alpha)`` by a fixed-point iteration on
the lift equation, in which ``n`` grows as ``V^2``), the throttle required is U-shaped: its
minimum (golden-section search) is ``V_best_level`` (the slowest loss of level flight) with
``throttle_best_level``; ``V_max_level`` and ``V_min_level`` are where it crosses the maximum
throttle on the fast and slow side (Illinois regula falsi in bracketed intervals), the slow end
being ``V_stall_1g`` when the throttle there suffices. When level flight is lost at every speed
both collapse continuously onto ``V_best_level``. ``bank_max`` at the current speed: the largest
alpha the throttle sustains (root of the path equation, again with the turn's pitch rate),
capped at ``alpha_cap``, gives the largest load factor ``n_max`` and ``acos(1/n_max)`` (0 when
even 1 g cannot be held; ``n_max`` is then the load factor full throttle holds on a level path).
``t_ice_level_loss`` is the ice time at which level flight at the current speed and altitude is
lost: the first of the thrust limit (Newton in (alpha, ice time) on ``thr = thr_max, n = 1``)
and the stall limit (Newton in ice time on ``V_stall_1g(t) = V``), the same point as
:func:`casice.trimming.api.max_exposure` at this speed; ``inf`` when level flight holds at every ice
time the effects change over (they are held beyond ``t_severe``). ``time_to_level_loss_s`` is
the time to it at the current accretion rate of the ice counter: 0 once lost, ``inf`` when the
counter is not growing (outside the band) or the loss never comes.

Not computed here: the MIL-F-8785C Level margins of the modes need eigenvalues, which are not
a graph expression; they are computed online along a simulation from the exact Jacobian at the
simulated state (:func:`level_margins`, used by :func:`casice.simulation.simulate.modal_history`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from typing import Any

import casadi as ca

from ..model.atmosphere import G0_M_S2, isa

__all__ = [
    "margins",
    "ALPHA_CAP_RAD",
    "MARGIN_NAMES",
    "MARGIN_UNITS",
    "V_CAP_M_S",
    "balance_function",
    "level_margins",
    "margin_function",
    "margins_dict",
]

#: Outputs of ``casice_margins`` (see the module docstring).
MARGIN_NAMES: tuple[str, ...] = (
    "alpha_stall", "stall_margin", "V_stall_1g_m_s", "V_min_level_m_s", "V_max_level_m_s",
    "V_best_level_m_s", "throttle_best_level", "bank_max_rad", "n_max_g",
    "t_ice_level_loss_min", "time_to_level_loss_s",
)  # fmt: skip
MARGIN_UNITS: tuple[str, ...] = (
    "rad", "rad", "m/s", "m/s", "m/s", "m/s", "-", "rad", "g", "min", "s",
)  # fmt: skip
#: Largest speed the level-flight range is searched to [m/s] (the scenario range; drag rise
#: and a structural Vmo are not modelled): ``V_max_level`` reports this where the thrust
#: would allow more.
V_CAP_M_S: float = 400.0
#: Structural cap on the trim angle of attack, as in the trim (:mod:`casice.model.symbolic_model`).
ALPHA_CAP_RAD: float = math.radians(20.0)

_V_LO = 10.0  # lowest speed of the fixed-point iteration [m/s]
_GOLD = 0.5 * (math.sqrt(5.0) - 1.0)


def balance_function(model: Any) -> ca.Function:
    """``casice_level_balance(V, alpha, q, h, t_ice, mass) -> (thr, n, de)``.

    The throttle [-] and elevator [rad] that balance the path and pitch equations of steady
    wings-level flight at speed ``V`` [m/s], angle of attack ``alpha`` [rad], pitch rate ``q``
    [rad/s] (0 in straight flight), altitude ``h`` [m], ice time [min] and mass [kg], and the
    load factor ``n`` [g] the lift equation then supports (see the module docstring). Exact
    for the model's equations (flight-path angle 0, no sideslip, no roll or yaw rate); the
    throttle is not limited.
    """
    ac = model.aircraft
    V, a, q, h, t, m = (ca.SX.sym(n) for n in ("V", "alpha", "q", "h", "t_ice", "mass"))
    x = ca.vertcat(V, a, 0, 0, q, 0, 0, a, 0, 0, 0, h)
    p = ca.vertcat(t, m, 0, 0, 0)
    de_s = ca.SX.sym("de")
    cf = ca.vertcat(*model.aero(x, ca.vertcat(de_s, de_s, 0, 0, 0, 0, 0), p, 0.0, 0.0))
    cf = ca.vertcat(cf[0], cf[1], cf[4])  # CL, CD, Cm: affine in the elevator
    c_de = ca.jacobian(cf, de_s)  # no table lookup: de enters with ice-time factors only
    c0 = ca.substitute(cf, de_s, ca.SX(0.0))
    if ca.depends_on(c_de, de_s):
        raise ValueError("the aerodynamic coefficients are not affine in the elevator")
    CL0, CD0, Cm0 = c0[0], c0[1], c0[2]
    CL1, CD1, Cm1 = c_de[0], c_de[1], c_de[2]
    atm = isa(h)
    sigma = atm.rho_kg_m3 / 1.225  # as the model's engine lapse
    mach = V / atm.a_m_s
    T1 = 0.0
    MT1 = 0.0
    for eng in ac.engines:
        a1, a2 = eng.lapse_mach
        tm = eng.thrust_sl_static_N * sigma**eng.lapse_sigma_exponent * (1 + a1 * mach
                                                                           + a2 * mach**2)
        T1 += tm
        MT1 += tm * eng.z_m
    qS = 0.5 * atm.rho_kg_m3 * V**2 * ac.S_m2
    c = ac.c_m
    # pitch: de = -(Cm0 + thr MT1/(qS c))/Cm1; path: thr T1 cos(a) = qS (CD0 + CD1 de)
    thr = qS * (CD0 - CD1 * Cm0 / Cm1) / (T1 * ca.cos(a) + CD1 * MT1 / (c * Cm1))
    de = -(Cm0 + thr * MT1 / (qS * c)) / Cm1
    n = (qS * (CL0 + CL1 * de) + thr * T1 * ca.sin(a)) / (m * G0_M_S2)
    return ca.Function("casice_level_balance", [V, a, q, h, t, m], [thr, n, de],
                       ["V", "alpha", "q", "h", "t_ice", "mass"], ["thr", "n", "de"],
                       {"cse": True})


def _clip(v: Any, lo: Any, hi: Any) -> Any:
    return ca.fmin(ca.fmax(v, lo), hi)


def _illinois(g: Callable[[Any], Any], x0: Any, x1: Any, g0: Any, g1: Any, iters: int) -> Any:
    """Root of ``g`` in the bracket [x0, x1] (``g0 = g(x0)``, ``g1 = g(x1)`` of opposite
    signs) by the Illinois variant of regula falsi, ``iters`` steps; the last iterate."""
    for _ in range(iters):
        den = g1 - g0
        safe = ca.fabs(den) > 1e-300
        x2 = ca.if_else(safe, x1 - g1 * (x1 - x0) / ca.if_else(safe, den, 1.0), x1)
        lo, hi = ca.fmin(x0, x1), ca.fmax(x0, x1)
        x2 = _clip(x2, lo, hi)
        g2 = g(x2)
        flip = g2 * g1 < 0
        x0, g0 = ca.if_else(flip, x1, x0), ca.if_else(flip, g1, 0.5 * g0)
        x1, g1 = x2, g2
    return x1


def _golden_min(f: Callable[[Any], Any], a: Any, b: Any, iters: int) -> Any:
    """Minimizer of a unimodal ``f`` on [a, b] by golden-section search (``iters`` steps)."""
    c = b - _GOLD * (b - a)
    d = a + _GOLD * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iters):
        left = fc < fd  # the minimum is in [a, d]
        a_n = ca.if_else(left, a, c)
        b_n = ca.if_else(left, d, b)
        new = ca.if_else(left, b_n - _GOLD * (b_n - a_n), a_n + _GOLD * (b_n - a_n))
        fn = f(new)
        c, d, fc, fd = (ca.if_else(left, new, d), ca.if_else(left, c, new),
                        ca.if_else(left, fn, fd), ca.if_else(left, fc, fn))
        a, b = a_n, b_n
    return 0.5 * (a + b)


def margin_function(model: Any, *, golden_iters: int = 22, root_iters: int = 12,
                    fixed_point_iters: int = 3, newton_iters: int = 6) -> ca.Function:
    """Build ``casice_margins(x[12], u[7], p[5]) -> m`` (:data:`MARGIN_NAMES`, SI units).

    Use :func:`margins` (built once per model) rather than this.

    Parameters
    ----------
    model
        The casice model.
    golden_iters, root_iters, fixed_point_iters, newton_iters : int
        Iteration counts of the golden-section search (best speed), the bracketed roots
        (speed range, thrust-limited alpha), the fixed point ``V(alpha)`` and the Newton
        solves of the loss ice time. The defaults converge to about 1e-6 m/s and 1e-6 min on
        the shipped aircraft (``tests/test_margins.py`` measures it).

    Returns
    -------
    casadi.Function
        ``p[0]`` is the ice time [min], ``p[1]`` the mass [kg], ``p[2:5]`` the icing band and
        melt rate of the counter (for the accretion rate).
    """
    bal = balance_function(model)
    x, u, p = ca.SX.sym("x", 12), ca.SX.sym("u", 7), ca.SX.sym("p", 5)
    y = model.out(x, u, p)
    OUTPUT_NAMES = list(model.output_names)  # noqa: N806 - the model's output order
    a_stall = y[OUTPUT_NAMES.index("alpha_stall")]
    V, h = x[0], x[11]
    t, mass = p[0], p[1]
    a_cap = ca.fmin(a_stall, ALPHA_CAP_RAD)
    a0 = model.aircraft.alpha0_rad  # zero lift of the lift-curve term
    thr_max = float(model.input_bounds()[1][5])
    ip = model.icing.params
    t_hi = ip.t_model_max_min if model.icing.extrapolated else min(ip.t_severe_min,
                                                                   ip.t_model_max_min)

    def V_of_alpha(al: Any, tt: Any = t, n_req: Any = 1.0) -> Any:
        """Speed of level flight (load factor n_req) at alpha: fixed point, n grows as V^2."""
        Vk: Any = ca.SX(100.0)
        for _ in range(fixed_point_iters):
            n = bal(Vk, al, 0.0, h, tt, mass)[1]
            Vk = _clip(Vk * ca.sqrt(n_req / ca.fmax(n, 1e-9)), _V_LO, V_CAP_M_S)
        return Vk

    def thr_level(al: Any) -> Any:
        return bal(V_of_alpha(al), al, 0.0, h, t, mass)[0]

    # -- 1-g stall speed and the level-flight speed range ------------------------------------
    V_s = V_of_alpha(a_cap)
    thr_s = bal(V_s, a_cap, 0.0, h, t, mass)[0]
    # slow end of the search: alpha of level flight at V_CAP (lift nearly linear there)
    al_lo = _alpha_for_load(bal, V_CAP_M_S, 1.0, h, t, mass, a0, a_cap, root_iters)
    a_best = _golden_min(thr_level, al_lo, a_cap, golden_iters)
    thr_best = thr_level(a_best)
    V_best = V_of_alpha(a_best)

    def excess(al: Any) -> Any:
        return thr_level(al) - thr_max

    g_lo, g_best, g_s = excess(al_lo), thr_best - thr_max, thr_s - thr_max
    a_fast = _illinois(excess, al_lo, a_best, g_lo, g_best, root_iters)
    a_fast = ca.if_else(g_best >= 0, a_best, ca.if_else(g_lo <= 0, al_lo, a_fast))
    a_slow = _illinois(excess, a_best, a_cap, g_best, g_s, root_iters)
    a_slow = ca.if_else(g_best >= 0, a_best, ca.if_else(g_s <= 0, a_cap, a_slow))
    V_max = V_of_alpha(a_fast)
    V_min = V_of_alpha(a_slow)

    # -- level turn at the current speed -----------------------------------------------------
    def excess_at_V(al: Any) -> Any:
        return bal(V, al, 0.0, h, t, mass)[0] - thr_max

    e_cap, e_zero = excess_at_V(a_cap), excess_at_V(a0)
    a_T = _illinois(excess_at_V, a0, a_cap, e_zero, e_cap, root_iters)
    a_m = ca.if_else(e_cap <= 0, a_cap, ca.if_else(e_zero >= 0, a0, a_T))
    n0 = bal(V, a_m, 0.0, h, t, mass)[1]
    # the pitch rate of the turn that load factor needs, then the balance again with it
    q_turn = G0_M_S2 * (ca.fmax(n0, 1.0) ** 2 - 1.0) / (ca.fmax(n0, 1.0) * V)

    def excess_turn(al: Any) -> Any:
        return bal(V, al, q_turn, h, t, mass)[0] - thr_max

    e_cap_q, e_zero_q = excess_turn(a_cap), excess_turn(a0)
    a_Tq = _illinois(excess_turn, a0, a_cap, e_zero_q, e_cap_q, root_iters)
    a_mq = ca.if_else(e_cap_q <= 0, a_cap, ca.if_else(e_zero_q >= 0, a0, a_Tq))
    n_max = bal(V, a_mq, q_turn, h, t, mass)[1]
    bank_max = ca.acos(1.0 / ca.fmax(n_max, 1.0))

    # -- ice time at which level flight at this speed is lost --------------------------------
    # thrust limit: (alpha, t) with thr = thr_max and n = 1, Newton from the level-flight
    # alpha at the current ice time (alpha of level flight hardly moves with the ice time)
    def lift_excess(al: Any) -> Any:
        return bal(V, al, 0.0, h, t, mass)[1] - 1.0

    n_cap = bal(V, a_cap, 0.0, h, t, mass)[1]
    a_lv = _illinois(lift_excess, ca.SX(a0), a_cap, lift_excess(ca.SX(a0)), n_cap - 1.0,
                     root_iters)
    a_lv = ca.if_else(n_cap <= 1.0, a_cap, a_lv)
    at = ca.SX.sym("at", 2)
    prm = ca.SX.sym("prm", 3)  # V, h, mass
    th_, n_, _ = bal(prm[0], at[0], 0.0, prm[1], at[1], prm[2])
    r = ca.vertcat(th_ - thr_max, ca.log(ca.fmax(n_, 1e-9)))
    loss_f = ca.Function("loss_residual", [at, prm], [r, ca.jacobian(r, at)])
    z = ca.vertcat(a_lv, t)
    for _ in range(newton_iters):
        rk, Jk = loss_f(z, ca.vertcat(V, h, mass))
        det = Jk[0, 0] * Jk[1, 1] - Jk[0, 1] * Jk[1, 0]
        ok = ca.fabs(det) > 1e-12
        dinv = 1.0 / ca.if_else(ok, det, 1.0)
        d_a = ca.if_else(ok, (Jk[1, 1] * rk[0] - Jk[0, 1] * rk[1]) * dinv, 0.0)
        d_t = ca.if_else(ok, (-Jk[1, 0] * rk[0] + Jk[0, 0] * rk[1]) * dinv, -1e3)
        z = ca.vertcat(_clip(z[0] - d_a, a0, ALPHA_CAP_RAD), _clip(z[1] - d_t, 0.0, t_hi))
    rk, _ = loss_f(z, ca.vertcat(V, h, mass))
    conv_T = ca.fabs(rk[0]) + ca.fabs(rk[1]) < 1e-7
    # not converged: the iterate ran into an end of the ice-time range (held there)
    t_T = ca.if_else(conv_T, z[1], ca.if_else(z[1] >= t_hi - 1e-9, ca.inf, 0.0))
    # stall limit: n(V, alpha_cap(t), t) = 1
    ts = ca.SX.sym("ts")
    a_cap_t = ca.fmin(model.out(x, u, ca.vertcat(ts, p[1:]))[
        OUTPUT_NAMES.index("alpha_stall")], ALPHA_CAP_RAD)
    rs = ca.log(ca.fmax(bal(V, a_cap_t, 0.0, h, ts, mass)[1], 1e-9))
    stall_f = ca.Function("stall_loss", [ts, x, u, p], [rs, ca.jacobian(rs, ts)])
    tk: Any = t
    for _ in range(newton_iters):
        rv, dv = stall_f(tk, x, u, p)
        ok = ca.fabs(dv) > 1e-12
        tk = _clip(tk - ca.if_else(ok, rv / ca.if_else(ok, dv, 1.0), -1e3 * ca.sign(rv)),
                   0.0, t_hi)
    rv, _ = stall_f(tk, x, u, p)
    t_S = ca.if_else(ca.fabs(rv) < 1e-9, tk, ca.if_else(rv > 0, ca.inf, 0.0))
    t_loss = ca.fmin(t_T, t_S)
    rate = 60.0 * model.ice_rate(h, x[0], t, p)  # [min/min]
    ttl = ca.if_else(t_loss <= t, 0.0,
                     ca.if_else(ca.logic_or(t_loss == ca.inf, rate <= 0), ca.inf,
                                (t_loss - t) * 60.0 / ca.fmax(rate, 1e-12)))
    m_out = ca.vertcat(a_stall, y[OUTPUT_NAMES.index("stall_margin")], V_s, V_min, V_max,
                       V_best, thr_best, bank_max, n_max, t_loss, ttl)
    return ca.Function("casice_margins", [x, u, p], [m_out], ["x", "u", "p"], ["m"],
                       {"cse": True})


def _alpha_for_load(bal: ca.Function, V: float, n_req: float, h: Any, t: Any, mass: Any,
                    a_lo: float, a_hi: Any, iters: int) -> Any:
    """Alpha at which level flight at speed V supports load factor n_req (bracketed)."""
    def g(al: Any) -> Any:
        return bal(V, al, 0.0, h, t, mass)[1] - n_req

    a_lo_s = ca.SX(a_lo)
    return _illinois(g, a_lo_s, a_hi, g(a_lo_s), g(a_hi), iters)


def margins(model: Any) -> ca.Function:
    """``casice_margins(x, u, p) -> m`` of ``model``: :func:`margin_function` with the default
    iterations, built on first use (about a second) and kept in ``model.cached("margins")``.

    The margins need solves of the level-flight balance, so they are built here, on the trim
    floor, and cached on the model; the model itself imports nothing above it.
    """
    return model.cached("margins", lambda: margin_function(model))


def level_margins(grading: Any) -> dict[str, tuple[int | None, float | None]]:
    """Level and margin to the Level boundary of each graded mode (from
    :func:`casice.hq.grading.grade`).

    Parameters
    ----------
    grading : casice.hq.grading.Grading
        The grading of the modes at one point.

    Returns
    -------
    dict
        ``{mode: (level, margin)}``: the mode's worst Level (1-4) and, over the requirements
        that set it, the smallest margin of the graded value to the bound of that Level, as
        ``ln(value/bound)`` (the plain difference where a value or bound is not positive),
        signed so that positive means met: how far the parameter may degrade before the mode
        drops a Level (Levels 1-3), or by how much it fails Level 3 (Level 4, negative).
        None where the Level sets no bound (nothing to drop below) or the bound is not finite
        (no divergence allowed at all).
    """
    out: dict[str, tuple[int | None, float | None]] = {}
    for mode, level in grading.levels.items():
        best: float | None = None
        for r in grading.requirements:
            if r.mode != mode or r.level != level or r.value is None or r.limit is None:
                continue
            v, b = float(r.value), float(r.limit)
            op = _OP.search(r.limit_text)
            if "sets no limit" in r.limit_text or op is None or not (
                    math.isfinite(v) and math.isfinite(b)):
                continue
            d = math.log(v / b) if v > 0 and b > 0 else v - b
            mgn = d if op.group(1) in (">=", "<") else -d  # "<": a minimum failed (Level 4)
            best = mgn if best is None else min(best, mgn)
        out[mode] = (level, best)
    return out


_OP = re.compile(r" (>=|<=|<|>) ")


def margins_dict(values: Any) -> Mapping[str, float]:
    """``{name: value}`` of one evaluation of ``casice_margins``."""
    flat = [float(v) for v in ca.DM(values).full().ravel()]
    return dict(zip(MARGIN_NAMES, flat, strict=True))
