"""Optimal icing escape: an optimal-control problem on the model's dynamics, solved by IPOPT.

From an iced state inside the icing band (by default the level-flight scenario when its ice
counter reaches 2.5 min, at 4450 m), find the elevator and throttle history that gets out of
the ice, under the constraints a crew would fly to:

- ``objective="min-ice"``: the least ice time at the end of the horizon (climb out, or any way
  that stops and reverses the accretion);
- ``objective="descend"``: leave the band downwards with the least altitude lost (the final
  altitude a set margin below the band bottom, never lower before);
- ``objective="climb"``: leave the band upwards in the least time (free final time).

Problem
-------
Direct collocation: ``N = horizon/node`` intervals (300 of 1 s for 5 minutes), the controls
held over each, the state polynomial of each interval a third-degree Radau IIA collocation
(order 5; ``substeps`` elements per interval), all collocation states decision variables. The
dynamics are ``casice_dynamics`` itself (:attr:`Model.f <casice.model.symbolic_model.Model.f>`) in
symmetric, wings-level flight: the lateral states (sideslip, roll and yaw rate, bank,
heading, cross track) and inputs (ailerons, rudder) are held at zero, both elevators move
together and both throttles too. For this symmetric aircraft the lateral equations are then
identically zero, so this is the full model restricted to its plane of symmetry (the
objectives gain nothing from a turn, and the bank limit holds trivially). The states are
speed, alpha, pitch rate, pitch attitude, altitude and the ice counter. IPOPT (exact Hessian,
MUMPS without its permuting scaling, which orders this KKT matrix badly) solves it.

Inside the band the final ice time has no gradient (every altitude accretes alike), so the
solves start outside it: "climb" and "min-ice" first find, on a grid a third as fine, the
highest altitude the constraints allow (is the band top reachable?) and the fastest way out
of the bottom; the full solve starts from those paths.

The ice counter's band switch (:meth:`casice.model.icing.IcingModel.ice_rate`, an ``if_else``) is
replaced by a smooth version where IPOPT looks (:func:`smooth_ice_rate`): the inside-the-band
indicator is a product of two logistic steps of width ``band_width_m`` (5 m) at the band
edges, and the melting stops at zero ice through ``tanh(t / t_eps)`` (0.005 min) instead of a
switch. Its only effect is within a few metres of the band edges and within 0.005 min of zero
ice; re-simulating with the ordinary (switched) counter measures it.

Constraints at every node: iced stall margin ``alpha <= alpha_stall(t_ice) - margin`` (the
model's stall angle, through a cubic spline of the same table so that its derivative is
continuous), the normal load factor ``n_z`` (the model's output) within ``[n_min, n_max]``,
speed and pitch-attitude bounds, the elevator and throttle within the aircraft's limits.

Checks
------
The optimum's controls are re-simulated in the ordinary RK4 simulation (the full 13-state
plant of :func:`casice.simulation.simulate.augmented_dynamics`, 0.02 s steps, switched counter);
:attr:`EscapeResult.resim_error` gives the largest state differences (the collocation's
discretization error, and the counter's smoothing), :func:`constraint_violations` the worst
violation of each constraint over the nodes. Naive strategies
(:func:`naive_strategies`: a full-throttle attempt to climb and an idle descent, each holding
the start speed on the elevator) are simulated the same way for comparison.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np

from ..model.symbolic_model import OUTPUT_NAMES, Model
from ..util import interrupt

__all__ = [
    "IPOPT_STATUS",
    "MAX_NODES",
    "MIN_FREE_HORIZON_S",
    "OBJECTIVES",
    "EscapeError",
    "EscapeRequest",
    "EscapeResult",
    "EscapeRun",
    "anti_ice_model",
    "anti_ice_strategy",
    "comparison_rows",
    "constraint_violations",
    "escape_start",
    "icing_layer",
    "start_from_run",
    "naive_strategies",
    "simulate_controls",
    "smooth_ice_rate",
    "solve_escape",
    "with_objective",
]

#: Objectives of :func:`solve_escape`.
#: Most collocation nodes of an escape (the size of the NLP IPOPT solves: 6 states x 3
#: collocation points and 2 controls a node).
MAX_NODES = 5000
#: Shortest final time [s] of the free-time solves (the highest reachable altitude, the
#: least-time climb and descent) that a climb or min-ice escape starts from.
MIN_FREE_HORIZON_S = 10.0

OBJECTIVES: dict[str, str] = {
    "min-ice": "least ice time at the end of the horizon",
    "descend": "leave the band downwards with the least altitude lost",
    "climb": "leave the band upwards in the least time",
}

#: IPOPT return statuses in plain words (the rest are reported as they are).
IPOPT_STATUS: dict[str, str] = {
    "Solve_Succeeded": "solved",
    "Solved_To_Acceptable_Level": "solved to the acceptable tolerance",
    "Infeasible_Problem_Detected": "the constraints cannot all be met (IPOPT found the problem "
                                   "locally infeasible)",
    "Search_Direction_Becomes_Too_Small": "no progress possible (search direction too small): "
                                          "probably infeasible constraints",
    "Restoration_Failed": "IPOPT could not find a feasible point (restoration failed): the "
                          "constraints are probably contradictory",
    "Maximum_Iterations_Exceeded": "no solution within the iteration limit",
    "Maximum_CpuTime_Exceeded": "no solution within the time limit",
    "Diverging_Iterates": "the iterates diverged (unbounded problem)",
    "Invalid_Number_Detected": "a non-finite value appeared in the model during the solve",
    "User_Requested_Stop": "stopped by the user",
    "Error_In_Step_Computation": "the linear algebra of a step failed",
}

_IY = {n: i for i, n in enumerate(OUTPUT_NAMES)}
#: OCP state: speed [m/s], alpha [rad], pitch rate [rad/s], pitch [rad], altitude [m], ice [min].
_STATES = ("V", "alpha", "q", "theta", "h", "t_ice")
_SCALE = np.array([100.0, 0.1, 0.1, 0.1, 1000.0, 1.0])
_U_SCALE = np.array([0.1, 1.0])  # mean elevator [rad], throttle [-]
_IX12 = (0, 1, 4, 7, 11)  # V, alpha, q, theta, h in the model's state vector


class EscapeError(ValueError):
    """A bad escape request or a failed solve; the message is one line naming why."""


@dataclass(frozen=True)
class EscapeRequest:
    """What to solve (SI units except where named).

    Attributes
    ----------
    objective : str
        One of :data:`OBJECTIVES`.
    horizon_s : float
        Horizon [s] (the longest allowed time for ``"climb"``).
    node_s : float
        Node spacing [s] (for ``"climb"``: at the longest time).
    substeps : int
        Collocation elements (Radau IIA, degree 3) per node interval.
    stall_margin_deg : float
        Least iced stall margin ``alpha_stall(t_ice) - alpha`` [deg].
    n_min_g, n_max_g : float
        Bounds of the normal load factor ``n_z`` [g].
    bank_max_deg : float
        Bank limit [deg]; the escape is flown wings level, so it holds at every node.
    V_min_m_s, V_max_m_s : float
        Speed bounds [m/s] (the lower one a floor under the stall-margin constraint, the upper
        one the structural speed, not modelled otherwise).
    theta_max_deg : float
        Pitch-attitude bound +/- [deg].
    gamma_max_deg : float
        Flight-path angle bound +/- [deg] (a crew's climb or descent limit; the model has no
        passenger-comfort or terrain data otherwise).
    h_floor_m : float
        Lowest altitude [m].
    exit_margin_m : float
        How far beyond the band edge counts as out [m] (``"descend"`` and ``"climb"``).
    band_width_m : float
        Width of the smoothed band edges of the counter [m].
    t_eps_min : float
        Smoothing of the melting stop at zero ice [min].
    regularization : float
        Weight of the control-rate penalty that makes the optimum unique and smooth.
    max_iter : int
        IPOPT iteration limit.
    ipopt : dict
        Raw IPOPT options, passed through (``{"print_level": 5}``).
    """

    objective: str = "min-ice"
    horizon_s: float = 300.0
    node_s: float = 1.0
    substeps: int = 1
    stall_margin_deg: float = 2.0
    n_min_g: float = 0.0
    n_max_g: float = 2.0
    bank_max_deg: float = 30.0
    V_min_m_s: float = 60.0
    V_max_m_s: float = 200.0
    theta_max_deg: float = 25.0
    exit_margin_m: float = 20.0
    gamma_max_deg: float = 10.0
    h_floor_m: float = 100.0
    band_width_m: float = 5.0
    t_eps_min: float = 0.005
    regularization: float = 1e-3
    max_iter: int = 300
    ipopt: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class EscapeRun:
    """One escape trajectory (optimal, re-simulated or naive) and its numbers.

    Attributes
    ----------
    name : str
        What it is ("optimal (min-ice)", "re-simulated", "full-throttle climb", ...).
    t_s, V_m_s, alpha_rad, q_rad_s, theta_rad, h_m, t_ice_min : numpy.ndarray
        Time [s] from the start and the states along it.
    de_rad, thr : numpy.ndarray
        Mean elevator [rad] and throttle [-] applied from each sample to the next.
    alpha_stall_rad, n_z_g : numpy.ndarray
        The model's iced stall angle [rad] and normal load factor [g] at each sample.
    band : tuple of float
        Icing band [m] (bottom, top).
    lateral_max_rad : float
        Largest |sideslip|, |roll rate|, |yaw rate| or |bank| along the run [rad, rad/s] (0 for
        the symmetric escape: the lateral equations stay at rest).
    """

    name: str
    t_s: np.ndarray
    V_m_s: np.ndarray
    alpha_rad: np.ndarray
    q_rad_s: np.ndarray
    theta_rad: np.ndarray
    h_m: np.ndarray
    t_ice_min: np.ndarray
    de_rad: np.ndarray
    thr: np.ndarray
    alpha_stall_rad: np.ndarray
    n_z_g: np.ndarray
    band: tuple[float, float]
    lateral_max_rad: float = 0.0

    @property
    def exit_index(self) -> int | None:
        """First sample outside the band, or None."""
        out = np.flatnonzero((self.h_m < self.band[0]) | (self.h_m > self.band[1]))
        return int(out[0]) if out.size else None

    @property
    def exit_t_s(self) -> float | None:
        """Time of leaving the band [s] (None if it never does)."""
        i = self.exit_index
        return None if i is None else float(self.t_s[i])

    @property
    def t_ice_exit_min(self) -> float | None:
        """Ice time when leaving the band [min] (None if it never does)."""
        i = self.exit_index
        return None if i is None else float(self.t_ice_min[i])

    @property
    def stall_margin_min_deg(self) -> float:
        """Smallest iced stall margin along the run [deg]."""
        return math.degrees(float(np.min(self.alpha_stall_rad - self.alpha_rad)))

    @property
    def altitude_lost_m(self) -> float:
        """Start altitude minus the lowest altitude [m] (0 if it never went below the start)."""
        return float(max(self.h_m[0] - np.min(self.h_m), 0.0))

    def row(self) -> dict[str, Any]:
        """The comparison-table numbers."""
        return {"strategy": self.name, "exits": self.exit_index is not None,
                "exit_t_s": self.exit_t_s, "t_ice_exit_min": self.t_ice_exit_min,
                "t_ice_final_min": float(self.t_ice_min[-1]),
                "t_ice_max_min": float(np.max(self.t_ice_min)),
                "altitude_lost_m": self.altitude_lost_m,
                "h_final_m": float(self.h_m[-1]),
                "stall_margin_min_deg": self.stall_margin_min_deg,
                "V_min_m_s": float(np.min(self.V_m_s)),
                "n_z_min_g": float(np.min(self.n_z_g)), "n_z_max_g": float(np.max(self.n_z_g))}


@dataclass(frozen=True)
class EscapeResult:
    """:func:`solve_escape`: the optimum, its re-simulation and the solver's account.

    Attributes
    ----------
    request : EscapeRequest
    optimal : EscapeRun
        The OCP solution at its nodes.
    resim : EscapeRun
        Its controls re-simulated in the ordinary RK4 simulation (0.02 s, switched counter),
        sampled at the nodes.
    resim_error : dict
        Largest absolute differences optimum - re-simulation at the nodes: ``V_m_s``,
        ``alpha_deg``, ``h_m``, ``t_ice_min``, and the same with the OCP's smooth counter in
        the re-simulation (``*_smooth``: the integrator alone).
    solve_s : float
        Wall time of the IPOPT solves [s] (building the problem not included).
    build_s : float
        Wall time of building the transcription's Functions [s].
    status : str
        IPOPT's return status of the kept solve; ``iterations`` its iteration count.
    iterations : int
    duration_s : float
        The escape's duration [s] (the solved final time for ``"climb"``).
    start : dict
        ``xs`` (13), ``u`` (7), ``p`` (5): the start state, inputs and parameters.
    naive : tuple of EscapeRun
        The naive strategies from the same start (empty unless asked for).
    solves : tuple of (str, str, int, float)
        Every IPOPT solve made: what, status, iterations, wall time [s] (``solve_s`` is their
        sum).
    """

    request: EscapeRequest
    optimal: EscapeRun
    resim: EscapeRun
    resim_error: dict[str, float]
    solve_s: float
    build_s: float
    status: str
    iterations: int
    duration_s: float
    start: dict[str, np.ndarray]
    naive: tuple[EscapeRun, ...] = field(default=())
    solves: tuple[tuple[str, str, int, float], ...] = field(default=())


# --------------------------------------------------------------------------- pieces
def smooth_ice_rate(h_m: Any, t_min: Any, h_min_m: Any, h_max_m: Any, melt_rate: Any,
                    width_m: float = 5.0, t_eps_min: float = 0.005) -> Any:
    """Smooth ice-counter rate [min/s] for the optimizer (see the module docstring).

    ``inside = s((h - h_min)/w) s((h_max - h)/w)`` with the logistic ``s(z) = (1 + tanh(z/2))/2``
    and ``rate = inside - (1 - inside) melt_rate tanh(t/t_eps)``, per 60 s. Equals
    :meth:`casice.model.icing.IcingModel.ice_rate` away from the band edges and from zero ice.
    """
    def s(z: Any) -> Any:
        return 0.5 * (1.0 + ca.tanh(0.5 * z))

    inside = s((h_m - h_min_m) / width_m) * s((h_max_m - h_m) / width_m)
    return (inside - (1.0 - inside) * melt_rate * ca.tanh(t_min / t_eps_min)) / 60.0


def _full(s: Any, w: Any) -> tuple[Any, Any]:
    """Model state (12) and inputs (7) of an OCP state (6) and control (2)."""
    x = ca.vertcat(s[0], s[1], 0, 0, s[2], 0, 0, s[3], 0, 0, 0, s[4])
    u = ca.vertcat(w[0], w[0], 0, 0, 0, w[1], w[1])
    return x, u


def _stall_spline(model: Model) -> ca.Function:
    """The model's stall angle vs ice time [min] as a cubic spline of the same samples."""
    model.alpha_stall_rad(0.0)  # fills the model's sample cache
    ts, vals = model._stall_cache
    if "lift" not in model.icing.channels:
        vals = np.full_like(vals, vals[0])
    return ca.interpolant("alpha_stall_spline", "bspline", [ts], vals)


def _functions(model: Model, req: EscapeRequest, smooth: bool = True
               ) -> tuple[ca.Function, ca.Function]:
    """OCP dynamics ``f(s, w, p) -> sdot``, path outputs ``g(s, w, p) -> (margin, n_z)``."""
    s, w, p = ca.SX.sym("s", 6), ca.SX.sym("w", 2), ca.SX.sym("p", 5)
    x, u = _full(s, w)
    pe = ca.vertcat(s[5], p[1:])
    xd = model.f(x, u, pe)
    if smooth and model.weather.band_from_params:
        tdot = smooth_ice_rate(s[4], s[5], p[2], p[3], p[4], req.band_width_m, req.t_eps_min)
    elif smooth:  # a weather: its cloud edges as tanh ramps of the band width
        tdot = model.ice_rate(s[4], s[0], s[5], p, smooth_m=req.band_width_m)
    else:
        tdot = model.ice_rate(s[4], s[0], s[5], p)
    sdot = ca.vertcat(*(xd[i] for i in _IX12), tdot)
    f = ca.Function("escape_dynamics", [s, w, p], [sdot], {"cse": True})
    y = model.out(x, u, pe)
    t_eff = ca.fmin(ca.fmax(s[5], 0.0), model.t_model_max_min)
    a_st = _stall_spline(model)(t_eff)
    g = ca.Function("escape_path", [s, w, p], [a_st - s[1], y[_IY["n_z"]]], {"cse": True})
    return f, g


def _radau(f: ca.Function, m: int) -> ca.Function:
    """Collocation residuals of one node interval: ``m`` Radau IIA elements of degree 3.

    ``R(s0, C[6 x 3m], w, p, h) -> r[6 x 3m]``: ``C`` holds the state at the collocation points
    of each element (the last of each element is its end, the last of all the next node); each
    residual is ``sum_r D[r, j] X_r - (h/m) f(X_j, w, p)`` with ``X_0`` the element's start.
    """
    tau = np.r_[0.0, ca.collocation_points(3, "radau")]
    D = np.zeros((4, 4))  # D[r, j] = derivative of the Lagrange basis r at tau_j
    for r in range(4):
        coeff = np.poly1d([1.0])
        for q in range(4):
            if q != r:
                coeff *= np.poly1d([1.0, -tau[q]]) / (tau[r] - tau[q])
        dcoeff = np.polyder(coeff)
        for j in range(4):
            D[r, j] = dcoeff(tau[j])
    s0, w, p, h = ca.SX.sym("s0", 6), ca.SX.sym("w", 2), ca.SX.sym("p", 5), ca.SX.sym("h")
    C = ca.SX.sym("C", 6, 3 * m)
    res = []
    start = s0
    for e in range(m):
        X = [start] + [C[:, 3 * e + j] for j in range(3)]
        for j in range(1, 4):
            dx = sum(D[r, j] * X[r] for r in range(4))
            res.append(dx - (h / m) * f(X[j], w, p))
        start = X[3]
    return ca.Function("escape_collocation", [s0, C, w, p, h], [ca.horzcat(*res)],
                       {"cse": True})


# --------------------------------------------------------------------------- the band
def icing_layer(model: Model, start: dict[str, np.ndarray], step_m: float = 1.0
                ) -> tuple[float, float]:
    """The altitudes [m] (bottom, top) of the layer the escape must leave.

    The thesis band of the parameters: ``p[2], p[3]``. A weather, at the start speed
    (:meth:`Model.ice_rate <casice.model.symbolic_model.Model.ice_rate>` at 1 min of ice, on a
    ``step_m`` grid, each edge refined to 1 cm by bisection):

    - the **top** is the lowest altitude above the start at which the ice stops growing (the
      cloud top, or where the cloud gets too warm to freeze);
    - the **bottom** is the highest altitude below the start at which the ice goes away (the
      freezing level in a cloud, the cloud base in dry air that sublimates it).

    The two differ in their kind because a cloud a little below 0 C freezes nothing at the
    stagnation line (the kinetic heating warms it: at 125 m/s growth stops near -3 C) and
    melts nothing either: a descent that ends there stops the growth but keeps the ice, while
    one below the freezing level melts it. A start that is not accreting gives ``(h, h)``.
    """
    xs, p = np.asarray(start["xs"], float), np.asarray(start["p"], float)
    if model.weather.band_from_params:
        return float(p[2]), float(p[3])
    from ..model.atmosphere import H_MAX_M

    h0, V0 = float(xs[11]), float(xs[0])
    h = ca.SX.sym("h")
    rate = ca.Function("layer_rate", [h], [model.ice_rate(h, V0, 1.0, p)])
    if float(rate(h0)) <= 0.0:
        return h0, h0

    def edge(a: float, b: float, inside: Any) -> float:  # inside(a), not inside(b)
        for _ in range(60):
            if abs(b - a) < 0.01:
                break
            m = 0.5 * (a + b)
            if inside(float(rate(m))):
                a = m
            else:
                b = m
        return 0.5 * (a + b)

    up = np.arange(h0, H_MAX_M + step_m, step_m)
    stops = np.flatnonzero(np.asarray(rate.map(up.size)(up)).ravel() <= 0.0)
    hi = (edge(float(up[stops[0] - 1]), float(up[stops[0]]), lambda r: r > 0.0)
          if stops.size else float(H_MAX_M))
    down = np.arange(h0, -step_m, -step_m).clip(0.0)
    goes = np.flatnonzero(np.asarray(rate.map(down.size)(down)).ravel() < 0.0)
    lo = (edge(float(down[goes[0] - 1]), float(down[goes[0]]), lambda r: r >= 0.0)
          if goes.size else 0.0)
    return float(lo), float(hi)


def _rate_fn(model: Model, p: np.ndarray) -> Any:
    """``(h, V, t) -> d t_ice/d t [min/min]``, the switched counter (for guesses)."""
    h, V, t = ca.SX.sym("h"), ca.SX.sym("V"), ca.SX.sym("t")
    f = ca.Function("guess_rate", [h, V, t], [60.0 * model.ice_rate(h, V, t, ca.DM(p))])
    return lambda hh, VV, tt: float(f(hh, VV, tt))


# --------------------------------------------------------------------------- start
def escape_start(model: Model, t_ice_min: float = 2.5, scenario: str = "level_flight_icing"
                 ) -> dict[str, np.ndarray]:
    """The state of a scenario's run when its ice counter first reaches ``t_ice_min``.

    Parameters
    ----------
    model
        The model (the scenario's).
    t_ice_min
        Ice time [min] at which to take the state.
    scenario
        A shipped scenario name or file (default the level flight under icing at 4450 m).

    Returns
    -------
    dict
        ``xs`` (13: the 12 states and the counter), ``u`` (7) and ``p`` (5, ``p[0]`` the ice
        time), and ``t_s`` (the time in the run).

    Raises
    ------
    EscapeError
        The run never reaches that ice time.
    """
    from .scenarios import load_scenario
    from .simulate import simulate

    sc = load_scenario(scenario)
    return start_from_run(model, simulate(model, sc, linearize_every_s=0.0,
                                          margins_every_s=None), t_ice_min)


def start_from_run(model: Model, res: Any, t_ice_min: float) -> dict[str, np.ndarray]:
    """:func:`escape_start` from a finished run (:class:`casice.simulation.simulate.SimResult`) of
    the
    model, without simulating it again.

    Raises
    ------
    EscapeError
        The run never reaches that ice time.
    """
    sc = res.scenario
    hit = np.flatnonzero(res.xs[:, 12] >= t_ice_min - 1e-12)
    if not hit.size:
        raise EscapeError(f"scenario {sc.name!r} never reaches t_ice = {t_ice_min:g} min "
                          f"(it reaches {res.xs[:, 12].max():.3g} min; {res.stop_reason})")
    i = int(hit[0])
    p = model.p(**sc.params)
    p[0] = res.xs[i, 12]
    return {"xs": res.xs[i].copy(), "u": res.u[i].copy(), "p": p, "t_s": np.array(res.t[i])}


def _check_request(model: Model, req: EscapeRequest, start: dict[str, np.ndarray]) -> None:
    if req.objective not in OBJECTIVES:
        raise EscapeError(f"unknown objective {req.objective!r}; valid: {', '.join(OBJECTIVES)}")
    for name in ("horizon_s", "node_s", "stall_margin_deg", "V_min_m_s", "V_max_m_s",
                 "theta_max_deg", "exit_margin_m", "band_width_m", "t_eps_min"):
        v = getattr(req, name)
        if not (isinstance(v, (int, float)) and math.isfinite(v)):
            raise EscapeError(f"{name} must be a finite number, got {v!r}")
    if not req.node_s > 0 or not req.horizon_s >= 2 * req.node_s:
        raise EscapeError(f"horizon_s = {req.horizon_s:g} s must hold at least two nodes of "
                          f"node_s = {req.node_s:g} s (> 0)")
    n = req.horizon_s / req.node_s
    if abs(n - round(n)) > 1e-9 * max(1.0, n):
        raise EscapeError(f"horizon_s = {req.horizon_s:g} s must be a whole number of node_s = "
                          f"{req.node_s:g} s (it is {n:.4g} nodes)")
    if round(n) > MAX_NODES:
        raise EscapeError(f"horizon_s = {req.horizon_s:g} s at node_s = {req.node_s:g} s is "
                          f"{round(n)} nodes, more than {MAX_NODES}")
    if req.objective != "descend" and req.horizon_s < MIN_FREE_HORIZON_S:
        raise EscapeError(f"horizon_s = {req.horizon_s:g} s is below the "
                          f"{MIN_FREE_HORIZON_S:g} s a {req.objective} escape needs (its "
                          "free-final-time solves last at least that)")
    if not (isinstance(req.substeps, int) and 1 <= req.substeps <= 10):
        raise EscapeError(f"substeps must be an integer within 1-10, got {req.substeps!r}")
    if req.node_s / req.substeps > 2.0:
        raise EscapeError(f"collocation element node_s/substeps = "
                          f"{req.node_s / req.substeps:g} s is above 2 s")
    if not req.n_min_g < req.n_max_g:
        raise EscapeError(f"load-factor bounds n_min_g = {req.n_min_g:g} g and n_max_g = "
                          f"{req.n_max_g:g} g leave nothing between them")
    if not 0 < req.bank_max_deg <= 90:
        raise EscapeError(f"bank_max_deg = {req.bank_max_deg:g} deg must be between 0 "
                          "(exclusive) and 90 (the escape is flown wings level)")
    if not req.V_min_m_s < req.V_max_m_s:
        raise EscapeError(f"speed bounds {req.V_min_m_s:g}-{req.V_max_m_s:g} m/s are empty")
    xs, p = start["xs"], start["p"]
    h, t_ice, V = float(xs[11]), float(xs[12]), float(xs[0])
    lo, hi = icing_layer(model, start)
    if model.weather.band_from_params and not lo <= h <= hi:
        raise EscapeError(f"the start altitude {h:.0f} m is outside the icing band "
                          f"{lo:g}-{hi:g} m: the counter is not accreting, nothing to escape")
    if not model.weather.band_from_params and not hi > lo:
        raise EscapeError(f"the start at {h:.0f} m and {V:.1f} m/s is not accreting in the "
                          f"weather {model.weather.name!r} (outside its clouds, or warmer than "
                          "0 C, or anti-ice on): nothing to escape")
    if np.any(np.abs(xs[[2, 3, 5, 6]]) > 1e-6):
        raise EscapeError("the start must be in wings-level symmetric flight (sideslip, roll "
                          "and yaw rate, bank all 0): the escape is flown in the plane of "
                          "symmetry")
    a_st = model.alpha_stall_rad(t_ice)
    if a_st is None:
        raise EscapeError(f"aircraft {model.aircraft.name!r} has no stall table: no iced stall "
                          "margin to constrain")
    margin = math.degrees(a_st - xs[1])
    if margin < req.stall_margin_deg:
        raise EscapeError(f"the start's iced stall margin {margin:.2f} deg is already below the "
                          f"required stall_margin_deg = {req.stall_margin_deg:g} deg")
    if not req.V_min_m_s <= V <= req.V_max_m_s:
        raise EscapeError(f"the start speed {V:.1f} m/s is outside the speed bounds "
                          f"{req.V_min_m_s:g}-{req.V_max_m_s:g} m/s")
    n_z = model.outputs(xs[:12], start["u"], np.r_[t_ice, p[1:]])["n_z"]
    if not req.n_min_g - 1e-6 <= n_z <= req.n_max_g + 1e-6:
        raise EscapeError(f"the start's load factor {n_z:.3f} g is outside the bounds "
                          f"{req.n_min_g:g}-{req.n_max_g:g} g")
    if abs(math.degrees(xs[7])) > req.theta_max_deg:
        raise EscapeError(f"the start pitch {math.degrees(xs[7]):.1f} deg is beyond "
                          f"theta_max_deg = {req.theta_max_deg:g} deg")


# --------------------------------------------------------------------------- simulation
def simulate_controls(model: Model, start: dict[str, np.ndarray], de: np.ndarray,
                      thr: np.ndarray, node_s: float, dt: float = 0.02, name: str = "",
                      smooth_counter: EscapeRequest | None = None) -> EscapeRun:
    """Apply node-wise controls in the ordinary RK4 simulation and sample at the nodes.

    Parameters
    ----------
    model
        The model.
    start
        :func:`escape_start` (``xs``, ``u``, ``p``).
    de, thr : numpy.ndarray, shape (N,)
        Mean elevator [rad] and throttle [-] held over each node interval.
    node_s
        Node interval [s]; a whole number of steps ``dt`` (rounded to one).
    dt
        RK4 step [s] (0.02 s: the simulation's).
    name
        Label.
    smooth_counter
        With a request: use the OCP's smooth counter instead of the switched one (to separate
        the integrator's error from the smoothing's).

    Returns
    -------
    EscapeRun
        Sampled at the nodes (N + 1 samples).
    """
    from .simulate import augmented_dynamics

    k = max(1, int(round(node_s / dt)))
    h = node_s / k
    xs, u = ca.SX.sym("xs", 13), ca.SX.sym("u", 7)
    p = ca.SX.sym("p", 5)
    if smooth_counter is None:
        F = augmented_dynamics(model)
    else:
        f = model.f(xs[:12], u, ca.vertcat(xs[12], p[1:]))
        if model.weather.band_from_params:
            td = smooth_ice_rate(xs[11], xs[12], p[2], p[3], p[4], smooth_counter.band_width_m,
                                 smooth_counter.t_eps_min)
        else:
            td = model.ice_rate(xs[11], xs[0], xs[12], p, smooth_m=smooth_counter.band_width_m)
        F = ca.Function("smooth_sim", [xs, u, p], [ca.vertcat(f, td)])
    xk = xs
    for _ in range(k):
        k1 = F(xk, u, p)
        k2 = F(xk + 0.5 * h * k1, u, p)
        k3 = F(xk + 0.5 * h * k2, u, p)
        k4 = F(xk + h * k3, u, p)
        xk = xk + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        xk = ca.vertcat(xk[:12], ca.fmax(xk[12], 0.0))
    step = ca.Function("node_step", [xs, u, p], [xk], {"cse": True})
    n = len(de)
    U = np.zeros((7, n))
    U[0] = U[1] = np.asarray(de, float)
    U[5] = U[6] = np.asarray(thr, float)
    run = step.mapaccum("node_run", n)
    pp = np.asarray(start["p"], float)
    X = np.asarray(run(start["xs"], U, np.tile(pp[:, None], (1, n))))
    X = np.hstack([np.asarray(start["xs"], float)[:, None], X])
    return _run_from_full(model, name, np.arange(n + 1) * node_s, X, U, pp,
                          icing_layer(model, start))


def _run_from_full(model: Model, name: str, t: np.ndarray, X: np.ndarray, U: np.ndarray,
                   p: np.ndarray, band: tuple[float, float] | None = None) -> EscapeRun:
    n1 = X.shape[1]
    Uf = np.hstack([U, U[:, -1:]])  # the last control held at the final sample
    P = np.tile(p[:, None], (1, n1))
    P[0] = np.clip(X[12], 0.0, model.t_model_max_min)
    Y = np.asarray(model.out.map(n1)(X[:12], Uf, P))
    return EscapeRun(name, t, X[0], X[1], X[4], X[7], X[11], X[12],
                     0.5 * (Uf[0] + Uf[1]), 0.5 * (Uf[5] + Uf[6]), Y[_IY["alpha_stall"]],
                     Y[_IY["n_z"]], band if band is not None else (float(p[2]), float(p[3])),
                     float(np.max(np.abs(X[[2, 3, 5, 6]]))))


def naive_strategies(model: Model, start: dict[str, np.ndarray], duration_s: float = 300.0,
                     dt: float = 0.02, h_floor_m: float = 100.0) -> tuple[EscapeRun, EscapeRun]:
    """Two naive escapes from the start: a full-throttle climb and an idle descent, each holding
    the start speed on the elevator.

    The elevator law is the altitude hold's pitch loop (:class:`casice.simulation.controllers.
    AltitudeSpeedHold`: ``de = de0 + 1.2 (theta - theta_cmd) + 0.5 q``) with the pitch command
    from the speed error, ``theta_cmd = theta0 + 0.01 (V - V0) + 0.001 int(V - V0)`` [rad],
    clipped to +/-15 deg about theta0; the throttle is held at its upper (climb) or lower
    (descent) limit. Simulated in the ordinary RK4 simulation (switched counter), sampled
    every second, and ended where a run reaches ``h_floor_m`` [m] (they obey none of the
    optimum's constraints otherwise: they are what a crew would fly without a plan).

    Returns
    -------
    (climb, descent) : tuple of EscapeRun
    """
    from .controllers import saturate
    from .simulate import plant_step

    lo, hi = model.input_bounds()
    xs0, u0, p = (np.asarray(start[k], float) for k in ("xs", "u", "p"))
    V0, th0, de0 = float(xs0[0]), float(xs0[7]), float(0.5 * (u0[0] + u0[1]))
    plant = plant_step(model, dt)
    band = icing_layer(model, start)
    out = []
    for name, thr in (("full-throttle attempt to climb at the start speed", float(hi[5])),
                      ("idle descent at the start speed", float(lo[5]))):
        z = ca.SX.sym("z", 14)
        x = z[:13]
        e = x[0] - V0
        th_cmd = th0 + saturate(0.01 * e + 0.001 * z[13], -math.radians(15), math.radians(15))
        de = saturate(de0 + 1.2 * (x[7] - th_cmd) + 0.5 * x[4], float(lo[0]), float(hi[0]))
        u = ca.vertcat(de, de, 0, 0, 0, thr, thr)
        zn = ca.vertcat(plant(x, u, p), z[13] + dt * e)
        step = ca.Function("naive_step", [z], [zn, u])
        n = int(round(duration_s / dt))
        Z, Uu = step.mapaccum("naive_run", n)(np.r_[xs0, 0.0])
        Z = np.hstack([np.r_[xs0, 0.0][:, None], np.asarray(Z)])
        Uu = np.asarray(Uu)
        every = max(1, int(round(1.0 / dt)))
        idx = np.arange(0, n + 1, every)
        low = np.flatnonzero(Z[11, idx] <= h_floor_m)
        if low.size:
            idx = idx[:max(int(low[0]) + 1, 2)]
        uu = Uu[:, np.minimum(idx, n - 1)]
        out.append(_run_from_full(model, name, idx * dt, Z[:13, idx], uu[:, :-1], p, band))
    return out[0], out[1]


def anti_ice_model(model: Model) -> Model:
    """The same model with anti-ice on: no growth, available thrust x (1 - b) (the bleed)."""
    from ..model.ice_protection import bled_aircraft
    from ..model.symbolic_model import Model as _Model

    if model.anti_ice:
        return model
    return _Model(bled_aircraft(model.unbled_aircraft), model.icing, model.icing_preset,
                  model.control_icing, model.icing_model, model.weather, True,
                  model.unbled_aircraft)


def anti_ice_strategy(model: Model, start: dict[str, np.ndarray], duration_s: float = 300.0,
                      dt: float = 0.02) -> EscapeRun:
    """Turn anti-ice on at the start and hold the start's level flight, paying the bleed.

    With anti-ice on the counter does not grow (in the cloud below 0 C it then neither grows
    nor melts) and the available thrust is ``x (1 - b)``: the same level flight needs the
    throttle ``thr0 / (1 - b)`` (thrust is linear in the throttle; the trim is otherwise the
    same, the ice being the same). Flown with the naive strategies' speed hold on the elevator
    (:func:`naive_strategies`) at that throttle, or at full throttle when it exceeds the limit
    (then the aircraft cannot hold its altitude and sinks). Simulated in the ordinary RK4
    simulation of :func:`anti_ice_model`, sampled every second.

    Returns
    -------
    EscapeRun
        Named with the bleed and the throttle it needs.
    """
    from .controllers import saturate
    from .simulate import plant_step

    m_ai = anti_ice_model(model)
    b = float(model.unbled_aircraft.anti_ice_bleed)
    lo, hi = m_ai.input_bounds()
    xs0, u0, p = (np.asarray(start[k], float) for k in ("xs", "u", "p"))
    V0, th0, de0 = float(xs0[0]), float(xs0[7]), float(0.5 * (u0[0] + u0[1]))
    need = float(0.5 * (u0[5] + u0[6])) / (1.0 - b)
    thr = min(need, float(hi[5]))
    plant = plant_step(m_ai, dt)
    z = ca.SX.sym("z", 14)
    x = z[:13]
    e = x[0] - V0
    th_cmd = th0 + saturate(0.01 * e + 0.001 * z[13], -math.radians(15), math.radians(15))
    de = saturate(de0 + 1.2 * (x[7] - th_cmd) + 0.5 * x[4], float(lo[0]), float(hi[0]))
    u = ca.vertcat(de, de, 0, 0, 0, thr, thr)
    step = ca.Function("anti_ice_step", [z], [ca.vertcat(plant(x, u, p), z[13] + dt * e), u])
    n = int(round(duration_s / dt))
    Z, Uu = step.mapaccum("anti_ice_run", n)(np.r_[xs0, 0.0])
    Z = np.hstack([np.r_[xs0, 0.0][:, None], np.asarray(Z)])
    Uu = np.asarray(Uu)
    idx = np.arange(0, n + 1, max(1, int(round(1.0 / dt))))
    uu = Uu[:, np.minimum(idx, n - 1)]
    what = (f"anti-ice on, level at the start (bleed {b:g}: throttle {need:.3f})" if need <= hi[5]
            else f"anti-ice on at full throttle (bleed {b:g}: level flight needs {need:.3f})")
    return _run_from_full(m_ai, what, idx * dt, Z[:13, idx], uu[:, :-1], p,
                          icing_layer(model, start))


# --------------------------------------------------------------------------- the OCP
@dataclass(frozen=True)
class _Solved:
    S: np.ndarray  # (6, N+1) node states
    W: np.ndarray  # (2, N) controls
    T: float  # duration [s]
    status: str
    iterations: int
    solve_s: float
    objective: float
    label: str


class _OCP:
    """The transcription of one request and start, solved for one or more objectives."""

    def __init__(self, model: Model, req: EscapeRequest, start: dict[str, np.ndarray]):
        self.model, self.req = model, req
        self.N = int(round(req.horizon_s / req.node_s))
        xs0, self.u0, self.p = start["xs"], start["u"], start["p"]
        self.s0 = np.r_[xs0[list(_IX12)], xs0[12]]
        f, g = _functions(model, req)
        self.R = _radau(f, req.substeps).map(self.N)
        self.G = g.map(self.N)
        self.band = icing_layer(model, start)
        #: the switched counter's rate [min/min] at (h, V, t) for the guesses
        self.rate = (None if model.weather.band_from_params
                     else _rate_fn(model, np.asarray(self.p, float)))
        self.lo_u, self.hi_u = model.input_bounds()

    def solve(self, objective: str, guess: tuple[np.ndarray, np.ndarray, float],
              label: str) -> _Solved:
        """Solve for ``objective``: "min-ice", "descend", "climb", "max-altitude" (free time)
        or "descend-fast" (out of the band bottom in the least time)."""
        req, N, m, s0 = self.req, self.N, self.req.substeps, self.s0
        band_lo, band_hi = self.band
        lo_u, hi_u = self.lo_u, self.hi_u
        opti = ca.Opti()
        Cn = opti.variable(6, 3 * m * N)  # scaled states at the collocation points
        Wn = opti.variable(2, N)  # scaled controls
        C = ca.diag(ca.DM(_SCALE)) @ Cn
        W = ca.diag(ca.DM(_U_SCALE)) @ Wn
        S = ca.horzcat(ca.DM(s0), C[:, 3 * m - 1::3 * m])  # the nodes: ends of the intervals
        free_time = objective in ("climb", "max-altitude", "descend-fast")
        if free_time:
            Tn = opti.variable()
            T = req.horizon_s * Tn
            opti.subject_to(opti.bounded(MIN_FREE_HORIZON_S / req.horizon_s, Tn, 1.0))
        else:
            T = req.horizon_s
        P = ca.repmat(ca.DM(self.p), 1, N)
        r = self.R(S[:, :-1], C, W, P, ca.repmat(T / N, 1, N))
        opti.subject_to(ca.vec(ca.diag(ca.DM(1.0 / _SCALE)) @ r) == 0)
        margin, nz_end = self.G(S[:, 1:], W, P)
        _, nz_start = self.G(S[:, :-1], W, P)  # the load factor jumps with the control
        opti.subject_to(margin >= math.radians(req.stall_margin_deg))
        opti.subject_to(opti.bounded(req.n_min_g, nz_end, req.n_max_g))
        opti.subject_to(opti.bounded(req.n_min_g, nz_start, req.n_max_g))
        nodes = Cn[:, 3 * m - 1::3 * m]  # scaled node states (variables: simple bounds)
        opti.subject_to(opti.bounded(req.V_min_m_s / _SCALE[0], nodes[0, :],
                                     req.V_max_m_s / _SCALE[0]))
        th = math.radians(req.theta_max_deg) / _SCALE[3]
        opti.subject_to(opti.bounded(-th, nodes[3, :], th))
        gam = math.radians(req.gamma_max_deg)
        opti.subject_to(opti.bounded(-gam, S[3, 1:] - S[1, 1:], gam))
        opti.subject_to(nodes[4, :] >= req.h_floor_m / _SCALE[4])
        opti.subject_to(Cn[5, :] >= 0.0)
        opti.subject_to(opti.bounded(lo_u[0] / _U_SCALE[0], Wn[0, :], hi_u[0] / _U_SCALE[0]))
        opti.subject_to(opti.bounded(lo_u[5], Wn[1, :], hi_u[5]))
        reg = req.regularization * (ca.sumsqr(ca.diff(Wn, 1, 1) * ca.DM([[10.0], [1.0]]))) / N
        h_end = S[4, -1]
        if objective == "min-ice":
            # the final ice time; ties (all the ice melted by the end) broken towards less ice
            # on the way (its mean over the horizon, a tenth of the weight)
            J = S[5, -1] + 0.1 * ca.sum2(S[5, 1:]) / N
        elif objective == "descend":
            opti.subject_to(h_end <= band_lo - req.exit_margin_m)
            opti.subject_to(S[4, 1:] >= h_end)  # never below the final altitude
            J = (s0[4] - h_end) / 1000.0
        elif objective == "climb":
            opti.subject_to(h_end >= band_hi + req.exit_margin_m)
            J = Tn
        elif objective == "descend-fast":  # out of the bottom of the band in the least time
            opti.subject_to(h_end <= band_lo - req.exit_margin_m)
            J = Tn
        else:  # max-altitude: the highest altitude within the constraints, at a free time
            J = -h_end / 1000.0
        opti.minimize(J + reg)
        S_g, W_g, T_g = guess
        opti.set_initial(Cn, _collocation_guess(S_g, m) / _SCALE[:, None])
        opti.set_initial(Wn, W_g / _U_SCALE[:, None])
        if free_time:
            opti.set_initial(Tn, min(max(T_g / req.horizon_s, 10.0 / req.horizon_s), 1.0))
        opti.solver("ipopt", {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                              "ipopt.max_iter": req.max_iter, "ipopt.tol": 1e-8,
                              "ipopt.acceptable_tol": 1e-6, "ipopt.mu_strategy": "adaptive",
                              # MUMPS's default MC64 permuting scaling orders this KKT matrix
                              # so badly that a 300-node factorization does not finish
                              "ipopt.mumps_permuting_scaling": 0, "ipopt.mumps_scaling": 0,
                              "detect_simple_bounds": True,
                              **{k if k.startswith("ipopt.") else f"ipopt.{k}": v
                                 for k, v in req.ipopt.items()}})
        t1 = time.perf_counter()
        try:
            sol = opti.solve()
        except RuntimeError as exc:
            interrupt.check()
            try:
                stats = opti.stats()
            except RuntimeError:  # failed before IPOPT ran (options, evaluation at the guess)
                raise EscapeError(f"escape ({label}) not solved: "
                                  f"{str(exc).strip().splitlines()[-1]}") from None
            status = str(stats.get("return_status", "unknown"))
            words = IPOPT_STATUS.get(status, status)
            raise EscapeError(f"escape ({label}) not solved: {words} [IPOPT: {status}, "
                              f"{stats.get('iter_count', '?')} iterations]") from None
        interrupt.check()
        stats = sol.stats()
        self.last_stats = stats
        return _Solved(np.asarray(sol.value(S)).reshape(6, N + 1),
                       np.asarray(sol.value(W)).reshape(2, N),
                       float(sol.value(T)) if free_time else float(req.horizon_s),
                       str(stats["return_status"]), int(stats.get("iter_count", -1)),
                       time.perf_counter() - t1, float(sol.value(J)), label)


def _resample(sol: _Solved, N: int) -> tuple[np.ndarray, np.ndarray, float]:
    """A solution on another number of intervals, same duration (a guess)."""
    t_src = np.linspace(0.0, sol.T, sol.S.shape[1])
    t = np.linspace(0.0, sol.T, N + 1)
    S = np.vstack([np.interp(t, t_src, row) for row in sol.S])
    tw, tw_src = 0.5 * (t[:-1] + t[1:]), 0.5 * (t_src[:-1] + t_src[1:])
    return S, np.vstack([np.interp(tw, tw_src, row) for row in sol.W]), sol.T


def _extend(sol: _Solved, N: int, horizon_s: float, band: tuple[float, float], melt: float,
            rate: Any = None) -> tuple[np.ndarray, np.ndarray, float]:
    """A fixed-horizon guess from a shorter free-time solution: level flight after its end."""
    t_src = np.linspace(0.0, sol.T, sol.S.shape[1])
    t = np.linspace(0.0, horizon_s, N + 1)
    S = np.vstack([np.interp(t, t_src, row) for row in sol.S])
    after = t > sol.T
    S[2, after] = 0.0
    S[3, after] = S[1, after]
    ice = S[5].copy()
    for k in np.flatnonzero(after):
        ice[k] = max(ice[k - 1] + (t[k] - t[k - 1]) / 60.0 * _rate_at(
            S[4, k], S[0, k], ice[k - 1], band, melt, rate), 0.0)
    S[5] = ice
    tw = 0.5 * (t[:-1] + t[1:])
    tw_src = 0.5 * (t_src[:-1] + t_src[1:])
    W = np.vstack([np.interp(tw, tw_src, row) for row in sol.W])
    return S, W, horizon_s


def solve_escape(model: Model, request: EscapeRequest | None = None,
                 start: dict[str, np.ndarray] | None = None, *, naive: bool = True
                 ) -> EscapeResult:
    """Solve the escape OCP (see the module docstring) from an iced start.

    ``"climb"`` first solves for the highest altitude the constraints allow (free final time);
    if that stays below the band top plus ``exit_margin_m`` the request is impossible (an
    :class:`EscapeError` naming the altitude), else its solution starts the least-time climb.
    ``"min-ice"`` is started from a descent out of the band and, when that probe shows the
    band top reachable, also from the climb out; the lower final ice time is kept. Inside the
    band the final ice time has no gradient (every altitude accretes alike), so each start
    leaves the band. ``"descend"`` is checked against the largest descent the speed and
    flight-path limits allow within the horizon.

    Parameters
    ----------
    model
        The model.
    request
        What to solve (default :class:`EscapeRequest`: min-ice, 5 min at 1 s nodes).
    start
        ``{"xs", "u", "p"}``; default :func:`escape_start` (the level-flight run at 2.5 min of
        ice, 4450 m).
    naive
        Also simulate :func:`naive_strategies` from the start (for the comparison).

    Returns
    -------
    EscapeResult

    Raises
    ------
    EscapeError
        A bad request (a start outside the band or already beyond the constraints, empty
        bounds, an unknown objective, an exit the limits cannot reach) before solving, or a
        failed solve (IPOPT's status in plain words); one line each.
    """
    req = request or EscapeRequest()
    if start is None:
        start = escape_start(model)
    start = {k: np.asarray(v, float) for k, v in start.items()}
    _check_request(model, req, start)
    runs: tuple[EscapeRun, ...] = ()
    if naive:
        runs = naive_strategies(model, start, req.horizon_s, h_floor_m=req.h_floor_m)
        if not model.weather.band_from_params and not model.anti_ice:
            runs += (anti_ice_strategy(model, start, req.horizon_s),)
    t0 = time.perf_counter()
    ocp = _OCP(model, req, start)
    # the exploratory solves (which exits are reachable, and a first path out) on a grid a
    # third as fine: they only seed the full solve
    n_probe = max(20, ocp.N // 3)
    coarse = (_OCP(model, replace(req, node_s=req.horizon_s / n_probe), start)
              if n_probe < ocp.N else ocp)
    build_s = time.perf_counter() - t0
    N, band, melt = ocp.N, ocp.band, float(ocp.p[4])
    h0 = float(ocp.s0[4])
    solves: list[_Solved] = []
    if req.objective == "descend":
        drop = h0 - (band[0] - req.exit_margin_m)
        most = req.V_max_m_s * math.sin(math.radians(req.gamma_max_deg)) * req.horizon_s
        if drop > most:
            raise EscapeError(f"cannot leave the band downwards: {drop:.0f} m to descend, but "
                              f"{req.horizon_s:g} s at most {req.V_max_m_s:g} m/s and "
                              f"{req.gamma_max_deg:g} deg descend at most {most:.0f} m")
        solves.append(ocp.solve("descend", _guess(req, ocp.s0, ocp.u0, band, melt, N,
                                                ice_rate=ocp.rate),
                                "descend"))
        best = solves[-1]
    else:
        up = replace(req, objective="climb")
        target = band[1] + req.exit_margin_m
        probe = coarse.solve("max-altitude", _guess(up, ocp.s0, ocp.u0, band, melt, coarse.N,
                                                        ice_rate=ocp.rate),
                             "highest reachable altitude (coarse grid)")
        solves.append(probe)
        if abs(float(probe.S[4, -1]) - target) < 30.0 and coarse is not ocp:  # decide finely
            probe = ocp.solve("max-altitude", _resample(probe, N), "highest reachable altitude")
            solves.append(probe)
        reachable = float(probe.S[4, -1]) >= target
        if req.objective == "climb":
            if not reachable:
                raise EscapeError(f"cannot leave the band upwards: the highest altitude the "
                                  f"constraints allow is {probe.S[4, -1]:.0f} m (after "
                                  f"{probe.T:.0f} s), below the band top {band[1]:g} m + "
                                  f"{req.exit_margin_m:g} m")
            best = ocp.solve("climb", _resample(probe, N), "climb")
            solves.append(best)
        else:
            cands: list[_Solved] = []
            starts: list[tuple[str, _Solved]] = []
            try:
                down = replace(req, objective="descend")
                fast = coarse.solve("descend-fast", _guess(down, ocp.s0, ocp.u0, band, melt,
                                                           coarse.N, fast=True, ice_rate=ocp.rate),
                                    "fastest descent out (coarse grid)")
                solves.append(fast)
                starts.append(("a descent", fast))
            except EscapeError:
                if not reachable:
                    raise
            if reachable:
                starts.append(("a climb", probe))
            for what, sv in starts:
                try:
                    cands.append(ocp.solve("min-ice", _extend(sv, N, req.horizon_s, band, melt,
                                                           ocp.rate),
                                           f"min-ice from {what}"))
                except EscapeError:
                    if len(starts) == 1:
                        raise
            if not cands:
                raise EscapeError("escape (min-ice) not solved from either exit (climb or "
                                  "descent)")
            solves += cands
            best = min(cands, key=lambda c: c.objective)
    opt, resim, err = _evaluate(model, req, start, best)
    solve_s = sum(sv.solve_s for sv in solves)
    return EscapeResult(req, opt, resim, err, solve_s, build_s, best.status, best.iterations,
                        best.T, start, runs,
                        tuple((sv.label, sv.status, sv.iterations, sv.solve_s) for sv in solves))


def _evaluate(model: Model, req: EscapeRequest, start: dict[str, np.ndarray], sol: _Solved
              ) -> tuple[EscapeRun, EscapeRun, dict[str, float]]:
    """The optimum as a run, its re-simulation and the differences at the nodes."""
    N = sol.W.shape[1]
    node = sol.T / N
    X = np.zeros((13, N + 1))
    for j, i in enumerate(_IX12):
        X[i] = sol.S[j]
    X[12] = sol.S[5]
    U = np.zeros((7, N))
    U[0] = U[1] = sol.W[0]
    U[5] = U[6] = sol.W[1]
    opt = _run_from_full(model, f"optimal ({req.objective})", np.arange(N + 1) * node, X, U,
                         start["p"], icing_layer(model, start))
    resim = simulate_controls(model, start, sol.W[0], sol.W[1], node,
                              name="re-simulated (RK4 0.02 s)")
    resim_s = simulate_controls(model, start, sol.W[0], sol.W[1], node, smooth_counter=req,
                                name="re-simulated, smooth counter")
    err: dict[str, float] = {}
    for tag, r in (("", resim), ("_smooth", resim_s)):
        err[f"V_m_s{tag}"] = float(np.max(np.abs(r.V_m_s - opt.V_m_s)))
        err[f"alpha_deg{tag}"] = math.degrees(float(np.max(np.abs(r.alpha_rad - opt.alpha_rad))))
        err[f"h_m{tag}"] = float(np.max(np.abs(r.h_m - opt.h_m)))
        err[f"t_ice_min{tag}"] = float(np.max(np.abs(r.t_ice_min - opt.t_ice_min)))
    err["lateral_max_rad"] = resim.lateral_max_rad
    return opt, resim, err


def _rate_at(h: float, V: float, t: float, band: tuple[float, float], melt: float,
             rate: Any) -> float:
    """The switched counter's rate [min/min]: the band's, or ``rate(h, V, t)`` (a weather)."""
    if rate is not None:
        return rate(h, V, t)
    return 1.0 if band[0] <= h <= band[1] else -melt


def _guess(req: EscapeRequest, s0: np.ndarray, u0: np.ndarray, band: tuple[float, float],
           melt: float, N: int, fast: bool = False, ice_rate: Any = None
           ) -> tuple[np.ndarray, np.ndarray, float]:
    """States (6, N+1), controls (2, N) and a duration [s] to start IPOPT from.

    A smooth altitude ramp out of the band at the start speed and alpha (a 3 deg climb or an
    8 deg descent, shorter than the horizon), then level; the pitch attitude follows the
    path, the ice counter is integrated along the altitudes with the switched rate. The ramp
    puts the guess outside the band, where the final ice time has a gradient (inside the band
    it does not: every altitude there accretes at the same rate).
    """
    V0, a0, h0, t0 = float(s0[0]), float(s0[1]), float(s0[4]), float(s0[5])
    down = req.objective == "descend"
    h1 = band[0] - req.exit_margin_m if down else band[1] + req.exit_margin_m + 30.0
    gam_deg = (0.9 * req.gamma_max_deg if fast else 8.0) if down else 3.0
    rate = V0 * math.sin(math.radians(gam_deg))
    t_exit = min(abs(h1 - h0) / rate, 0.8 * req.horizon_s)
    T = t_exit if (req.objective == "climb" or fast) else req.horizon_s
    t = np.linspace(0.0, T, N + 1)
    z = np.clip(t / t_exit, 0.0, 1.0)
    h = h0 + (h1 - h0) * (3 * z**2 - 2 * z**3)
    hd = np.gradient(h, t)
    gam = np.arcsin(np.clip(hd / V0, -0.5, 0.5))
    th = a0 + gam
    q = np.gradient(th, t)
    ice = np.empty(N + 1)
    ice[0] = t0
    for k in range(N):
        ice[k + 1] = max(ice[k] + (t[k + 1] - t[k]) / 60.0 * _rate_at(h[k], V0, ice[k], band,
                                                                      melt, ice_rate), 0.0)
    S = np.vstack([np.full(N + 1, V0), np.full(N + 1, a0), q, th, h, ice])
    de0 = 0.5 * (u0[0] + u0[1])
    W = np.vstack([np.full(N, de0), np.full(N, 0.2 if down else 1.0)])
    return S, W, T


def _collocation_guess(S: np.ndarray, m: int) -> np.ndarray:
    """States at the collocation points, linearly between the node guesses ``S`` (6, N+1)."""
    tau = np.asarray(ca.collocation_points(3, "radau"))
    N = S.shape[1] - 1
    local = np.concatenate([(e + tau) / m for e in range(m)])  # within one interval, (0, 1]
    t = (np.arange(N)[:, None] + local[None, :]).ravel()
    return np.vstack([np.interp(t, np.arange(N + 1), row) for row in S])


def constraint_violations(model: Model, result: EscapeResult) -> dict[str, float]:
    """Largest violation of each constraint of the OCP over the optimum's nodes.

    Evaluated on the solution as returned (the nodes and their controls) with the OCP's own
    constraint functions; a value <= 0 (or at round-off level) means met at every node.

    Returns
    -------
    dict
        ``stall_margin_rad``, ``n_z_low_g``, ``n_z_high_g`` (both sides of every node: the load
        factor jumps with the control), ``V_low_m_s``, ``V_high_m_s``, ``theta_rad``,
        ``gamma_rad``, ``h_floor_m``, ``ice_neg_min``, ``elevator_rad``, ``throttle`` and,
        where the objective has one, ``terminal_m`` (the exit altitude) and ``bank_rad``
        (the escape is wings level: 0 - the limit).
    """
    req, o = result.request, result.optimal
    _, g = _functions(model, req)
    S = np.vstack([o.V_m_s, o.alpha_rad, o.q_rad_s, o.theta_rad, o.h_m, o.t_ice_min])
    W = np.vstack([o.de_rad[:-1], o.thr[:-1]])
    n = W.shape[1]
    p = np.tile(result.start["p"][:, None], (1, n))
    gm = g.map(n)
    margin, nz_end = (np.asarray(v).ravel() for v in gm(S[:, 1:], W, p))
    _, nz_start = (np.asarray(v).ravel() for v in gm(S[:, :-1], W, p))
    nz = np.r_[nz_end, nz_start]
    lo, hi = model.input_bounds()
    out = {
        "stall_margin_rad": float(np.max(math.radians(req.stall_margin_deg) - margin)),
        "n_z_low_g": float(np.max(req.n_min_g - nz)),
        "n_z_high_g": float(np.max(nz - req.n_max_g)),
        "V_low_m_s": float(np.max(req.V_min_m_s - S[0, 1:])),
        "V_high_m_s": float(np.max(S[0, 1:] - req.V_max_m_s)),
        "theta_rad": float(np.max(np.abs(S[3, 1:]) - math.radians(req.theta_max_deg))),
        "gamma_rad": float(np.max(np.abs(S[3, 1:] - S[1, 1:])
                                  - math.radians(req.gamma_max_deg))),
        "h_floor_m": float(np.max(req.h_floor_m - S[4, 1:])),
        "ice_neg_min": float(np.max(-S[5])),
        "elevator_rad": float(max(np.max(W[0] - hi[0]), np.max(lo[0] - W[0]))),
        "throttle": float(max(np.max(W[1] - hi[5]), np.max(lo[5] - W[1]))),
        "bank_rad": -math.radians(req.bank_max_deg),
    }
    lo_b, hi_b = o.band
    if req.objective == "climb":
        out["terminal_m"] = float(hi_b + req.exit_margin_m - S[4, -1])
    elif req.objective == "descend":
        out["terminal_m"] = float(S[4, -1] - (lo_b - req.exit_margin_m))
    return out


def comparison_rows(result: EscapeResult) -> list[dict[str, Any]]:
    """The comparison table: the optimum, its re-simulation and the naive strategies."""
    return [r.row() for r in (result.optimal, result.resim, *result.naive)]


def with_objective(request: EscapeRequest, objective: str) -> EscapeRequest:
    """A copy of ``request`` with another objective."""
    return replace(request, objective=objective)
