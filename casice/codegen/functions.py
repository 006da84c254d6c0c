"""The CasADi Functions that go into the generated C."""

from __future__ import annotations

import math
from collections.abc import Sequence

import casadi as ca

from ..simulate import augmented_dynamics, plant_step
from ..symbolic_model import STATE_UNITS, Model
from .options import CodegenError

__all__ = ["SIM_STATE_UNITS", "codegen_functions", "jacobian_function", "sim_outputs_function"]

#: Units of the simulation state (12 model states and the ice counter).
SIM_STATE_UNITS: tuple[str, ...] = (*STATE_UNITS, "min")


def sim_outputs_function(model: Model) -> ca.Function:
    """``casice_sim_outputs(xs[13], u[7], p[5]) -> y``: outputs with the counter as ice time."""
    xs = ca.SX.sym("xs", 13)
    u = ca.SX.sym("u", 7)
    p = ca.SX.sym("p", 5)
    y = model.out(xs[:12], u, ca.vertcat(xs[12], p[1:]))
    return ca.Function("casice_sim_outputs", [xs, u, p], [y], ["xs", "u", "p"], ["y"])


def jacobian_function(model: Model) -> ca.Function:
    """``casice_jacobian(x, u, p) -> (A[12x12], B[12x7])``: exact, dense.

    The model's one Jacobian factory (:meth:`casice.symbolic_model.Model.jacobian_function`),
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
    integrators); then ``extra`` (e.g. a closed-loop step).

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
             augmented_dynamics(model), *extra)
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
