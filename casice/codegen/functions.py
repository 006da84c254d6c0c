"""The CasADi Functions that go into the generated C."""

from __future__ import annotations

import math
from collections.abc import Sequence

import casadi as ca

from ..model.symbolic_model import STATE_UNITS, Model
from ..simulation.simulate import augmented_dynamics, plant_step
from .options import CodegenError

__all__ = [
    "SIM_STATE_UNITS",
    "codegen_functions",
    "jacobian_function",
    "pilot_accel_function",
    "sim_outputs_function",
]

#: Units of the simulation state (12 model states and the ice counter).
SIM_STATE_UNITS: tuple[str, ...] = (*STATE_UNITS, "min")


def sim_outputs_function(model: Model) -> ca.Function:
    """``casice_sim_outputs(xs[13], u[7], p[5]) -> y``: outputs with the counter as ice time."""
    xs = ca.SX.sym("xs", 13)
    u = ca.SX.sym("u", 7)
    p = ca.SX.sym("p", 5)
    y = model.out(xs[:12], u, ca.vertcat(xs[12], p[1:]))
    return ca.Function("casice_sim_outputs", [xs, u, p], [y], ["xs", "u", "p"], ["y"])


def pilot_accel_function(model: Model) -> ca.Function:
    """``casice_pilot_accel(xs[13], u[7], p[5], r_pilot[3]) -> a_pilot[3]``: the specific force
    an accelerometer at ``r_pilot`` measures [m/s^2].

    Body axes (x forward, y right, z down); ``r_pilot`` is the station's position from the
    centre of gravity [m]. Rigid-body kinematics: ``a = f_cg + dw/dt x r + w x (w x r)``, with
    ``f_cg`` the aerodynamic and thrust force per unit mass (``Model.specific_force``), ``w``
    the body rates and ``dw/dt`` their derivatives from the model; the ice time is the counter
    ``xs[12]``. In steady flight ``a`` is minus gravity in body axes (``a_z = -n_z g``).
    """
    xs = ca.SX.sym("xs", 13)
    u = ca.SX.sym("u", 7)
    p = ca.SX.sym("p", 5)
    r = ca.SX.sym("r_pilot", 3)
    x = xs[:12]
    pe = ca.vertcat(xs[12], p[1:])
    f = model.specific_force(x, u, pe)
    w, wdot = x[3:6], model.f(x, u, pe)[3:6]
    a = f + ca.cross(wdot, r) + ca.cross(w, ca.cross(w, r))
    return ca.Function("casice_pilot_accel", [xs, u, p, r], [a], ["xs", "u", "p", "r_pilot"],
                       ["a_pilot"], {"cse": True})


def jacobian_function(model: Model) -> ca.Function:
    """``casice_jacobian(x, u, p) -> (A[12x12], B[12x7])``: exact, dense.

    The model's one Jacobian factory (:meth:`casice.model.symbolic_model.Model.jacobian_function`),
    under the name the generated C has always used.
    """
    x = ca.SX.sym("x", model.nx)
    u = ca.SX.sym("u", model.nu)
    p = ca.SX.sym("p", model.np)
    A, B = model.jacobian_function()(x, u, p)
    return ca.Function("casice_jacobian", [x, u, p], [A, B], ["x", "u", "p"], ["A", "B"])


def codegen_functions(model: Model, dt: float = 0.02,
                      extra: Sequence[ca.Function] = ()) -> tuple[ca.Function, ...]:
    """The CasADi Functions that go into the generated C, in order.

    ``casice_dynamics(x, u, p) -> xdot`` (the model), ``casice_outputs(x, u, p) -> y``,
    ``casice_step(xs, u, p) -> xs_next`` (one RK4 step of ``dt`` [s] with the ice counter),
    ``casice_sim_outputs(xs, u, p) -> y`` (outputs with the counter as ice time),
    ``casice_jacobian(x, u, p) -> (A, B)`` (exact, dense), ``casice_sim_dynamics(xs, u, p) ->
    xsdot`` (the 13 simulation dynamics with the ice counter's rate, for variable-step
    integrators), ``casice_pilot_accel(xs, u, p, r_pilot) -> a_pilot`` (the specific force at
    a station); then ``extra`` (e.g. a closed-loop step).

    Parameters
    ----------
    model : Model
        The model to generate.
    dt : float
        Fixed step [s], > 0.
    extra : sequence of casadi.Function
        More Functions with dense inputs and outputs, generated alongside.

    Raises
    ------
    CodegenError
        A bad ``dt``, duplicate Function names or a sparse input or output.
    """
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(dt) \
            or dt <= 0:
        raise CodegenError(f"dt must be a positive number of seconds, got {dt!r}")
    step = plant_step(model, dt=float(dt))
    funcs = (model.f, model.out, step, sim_outputs_function(model), jacobian_function(model),
             augmented_dynamics(model), pilot_accel_function(model), *extra)
    names = [f.name() for f in funcs]
    if len(set(names)) != len(names):
        raise CodegenError(f"duplicate Function names in code generation: {names}")
    for f in funcs:
        for i in range(f.n_in()):
            if not f.sparsity_in(i).is_dense():
                raise CodegenError(f"{f.name()}: input {f.name_in(i)} must be dense")
        for i in range(f.n_out()):
            if not f.sparsity_out(i).is_dense():
                raise CodegenError(f"{f.name()}: output {f.name_out(i)} must be dense")
    return funcs
