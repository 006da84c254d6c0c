"""Exact linearization at a trim point (CasADi AD) and the decoupled 4x4 systems.

The Jacobians ``A = df/dx`` and ``B = df/du`` of ``casice_dynamics`` are taken on the model's
SX graph (no finite differences) and returned with state and input names and units, as
python-control ``StateSpace`` objects. The modal study along the ice time (trim, linearize,
grade) is :mod:`casice.analysis.modes_study`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import control
import numpy as np

from ..model.symbolic_model import (
    INPUT_NAMES,
    INPUT_UNITS,
    LAT_INPUTS,
    LAT_STATES,
    LON_INPUTS,
    LON_STATES,
    STATE_NAMES,
    STATE_UNITS,
    Model,
    ModelInputError,
)
from ..trimming.api import TrimResult

__all__ = [
    "LAT_INPUTS",
    "LAT_STATES",
    "LON_INPUTS",
    "LON_STATES",
    "LinearModel",
    "Linearizer",
    "linearize",
    "linearizer",
]


_IX = {n: i for i, n in enumerate(STATE_NAMES)}
_IU = {n: i for i, n in enumerate(INPUT_NAMES)}


def _ss(A: np.ndarray, B: np.ndarray, states: Sequence[str], inputs: Sequence[str],
        name: str) -> control.StateSpace:
    n = A.shape[0]
    return control.ss(A, B, np.eye(n), np.zeros((n, B.shape[1])), states=list(states),
                      inputs=list(inputs), outputs=list(states), name=name)


@dataclass(frozen=True)
class LinearModel:
    """The exact linearization ``dx/dt = A dx + B du`` of the model at one point.

    Attributes
    ----------
    A : ndarray, shape (12, 12)
        State matrix [SI/s per SI unit], states :data:`~casice.model.symbolic_model.STATE_NAMES`.
    B : ndarray, shape (12, 7)
        Input matrix, inputs :data:`~casice.model.symbolic_model.INPUT_NAMES` (rad, throttle
        fraction).
    x0, u0, p0 : ndarray
        The point (states, inputs, parameters), SI and rad.
    state_names, state_units, input_names, input_units : tuple of str
        Names and units of the rows and columns.
    ss : control.StateSpace
        The 12-state system (outputs = states), named signals.
    lon, lat : control.StateSpace
        Decoupled longitudinal (V, alpha, q, theta; inputs de_L, de_R, thr_L, thr_R) and lateral
        (beta, p, r, phi; inputs da_L, da_R, dr) 4x4 systems: sub-blocks of A and B. The blocks
        neglect the coupling terms (exactly zero in wings-level symmetric flight; see
        :attr:`coupling`).
    """

    A: np.ndarray
    B: np.ndarray
    x0: np.ndarray
    u0: np.ndarray
    p0: np.ndarray
    state_names: tuple[str, ...] = STATE_NAMES
    state_units: tuple[str, ...] = STATE_UNITS
    input_names: tuple[str, ...] = INPUT_NAMES
    input_units: tuple[str, ...] = INPUT_UNITS
    ss: control.StateSpace = field(init=False, repr=False, compare=False)
    lon: control.StateSpace = field(init=False, repr=False, compare=False)
    lat: control.StateSpace = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for k in ("A", "B", "x0", "u0", "p0"):
            v = np.array(getattr(self, k), dtype=float)
            v.setflags(write=False)
            object.__setattr__(self, k, v)
        object.__setattr__(self, "ss", _ss(self.A, self.B, self.state_names, self.input_names,
                                           "casice_linear"))
        object.__setattr__(self, "lon", _ss(self.A_lon, self.B_lon, LON_STATES, LON_INPUTS,
                                            "casice_lon"))
        object.__setattr__(self, "lat", _ss(self.A_lat, self.B_lat, LAT_STATES, LAT_INPUTS,
                                            "casice_lat"))

    @staticmethod
    def _rows(names: Sequence[str]) -> list[int]:
        return [_IX[n] for n in names]

    @property
    def A_lon(self) -> np.ndarray:
        """Longitudinal 4x4 block, states (V [m/s], alpha [rad], q [rad/s], theta [rad])."""
        i = self._rows(LON_STATES)
        return self.A[np.ix_(i, i)]

    @property
    def B_lon(self) -> np.ndarray:
        """Longitudinal input block (4x4), inputs (de_L, de_R [rad], thr_L, thr_R [-])."""
        return self.B[np.ix_(self._rows(LON_STATES), [_IU[n] for n in LON_INPUTS])]

    @property
    def A_lat(self) -> np.ndarray:
        """Lateral 4x4 block, states (beta [rad], p [rad/s], r [rad/s], phi [rad])."""
        i = self._rows(LAT_STATES)
        return self.A[np.ix_(i, i)]

    @property
    def B_lat(self) -> np.ndarray:
        """Lateral input block (4x3), inputs (da_L, da_R, dr [rad])."""
        return self.B[np.ix_(self._rows(LAT_STATES), [_IU[n] for n in LAT_INPUTS])]

    @property
    def coupling(self) -> float:
        """Largest |entry| of the lon-lat coupling blocks of A over the largest |entry| of A."""
        lo, la = self._rows(LON_STATES), self._rows(LAT_STATES)
        c = max(np.abs(self.A[np.ix_(lo, la)]).max(), np.abs(self.A[np.ix_(la, lo)]).max())
        return float(c / np.abs(self.A).max())

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of the full A [1/s] (includes the zero roots of psi, x_N, y_E)."""
        return np.linalg.eigvals(self.A)


class Linearizer:
    """The exact A, B of one model as a CasADi Function built once.

    Parameters
    ----------
    model
        The casice model.

    Attributes
    ----------
    function : casadi.Function
        ``casice_linearization(x, u, p) -> (A, B)``, dense, common subexpressions eliminated.
    lift_slope : casadi.Function
        ``casice_lift_slope(x, u, p) -> CL_alpha`` [1/rad]: the slope of the model's CL at the
        point (iced, stall tables included), with alpha-dot = beta-dot = 0.
    """

    def __init__(self, model: Model):
        self.model = model
        self._t_max = model.t_model_max_min
        x, u, p = ca.SX.sym("x", model.nx), ca.SX.sym("u", model.nu), ca.SX.sym("p", model.np)
        opts = {"cse": True}
        self.function = model.jacobian_function()
        CL = model.aero(x, u, p, 0.0, 0.0)[0]
        self.lift_slope = ca.Function("casice_lift_slope", [x, u, p],
                                      [ca.jacobian(CL, x[1])], ["x", "u", "p"], ["CL_alpha"])
        # flat copy for the fast path: one input [x; u; p], one output [A B]
        z = ca.SX.sym("z", 24)
        J = ca.densify(ca.jacobian(model.f(z[:12], z[12:19], z[19:]), z[:19]))
        self._flat = ca.Function("casice_linearization_flat", [z], [J], ["z"], ["AB"], opts)
        self._buf: Any = None
        if hasattr(self._flat, "buffer"):
            buf, ev = self._flat.buffer()
            self._arg, self._res = np.zeros(24), np.zeros((19, 12))  # column-major result
            buf.set_arg(0, memoryview(self._arg))
            buf.set_res(0, memoryview(self._res))
            self._buf, self._eval = buf, ev

    def jacobians(self, x: Any, u: Any, p: Any) -> tuple[np.ndarray, np.ndarray]:
        """Numeric A (12x12) and B (12x7) at (x, u, p). Not thread-safe (one shared buffer).

        The fast path checks only the ice time (one comparison); :meth:`linearize` validates
        the whole point.
        """
        t_ice = p[0]
        if not 0.0 <= t_ice <= self._t_max:
            raise ModelInputError(f"ice time t_ice_min = {float(t_ice):g} min is outside the "
                                  f"model range 0-{self._t_max:g} min")
        if self._buf is None:
            A, B = self.function(x, u, p)
            return A.full(), B.full()
        self._arg[:12], self._arg[12:19], self._arg[19:] = x, u, p
        self._eval()
        J = self._res.T.copy()
        return J[:, :12], J[:, 12:]

    def linearize(self, point: TrimResult | tuple[Any, Any, Any]) -> LinearModel:
        """The :class:`LinearModel` at a trim result or an ``(x, u, p)`` tuple."""
        x, u, p = self.model.point(point)
        A, B = self.jacobians(x, u, p)
        return LinearModel(A, B, x, u, p)


def linearizer(model: Model) -> Linearizer:
    """The model's :class:`Linearizer`, built once and kept in the model's cache."""
    return model.cached("linearize.Linearizer", lambda: Linearizer(model))


def linearize(model: Model, trim_point: TrimResult | tuple[Any, Any, Any]) -> LinearModel:
    """Exact linearization of the model at a trim point.

    Parameters
    ----------
    model
        The casice model.
    trim_point
        A :class:`~casice.trimming.api.TrimResult`, or an ``(x, u, p)`` tuple (SI, rad); any point
        is
        accepted, but the linear model describes perturbations only about an equilibrium.

    Returns
    -------
    LinearModel
        A, B with names and units, the 12-state ``StateSpace`` and the decoupled 4x4 systems.
        The CasADi Function is built once per model and cached.
    """
    return linearizer(model).linearize(trim_point)
