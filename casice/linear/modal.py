"""One point of modal analysis: the modes and MIL-F-8785C levels of a trim.

:func:`modal_point` linearizes a trim exactly (:mod:`casice.linear.linearize`), identifies the
modes (:mod:`casice.hq`) and grades them; :func:`grade_modes` grades modes already identified
at any state (the online linearization of :func:`casice.simulation.simulate.modal_history`). The
study along the ice time that strings these points together is
:func:`casice.analysis.modes_study.modes_vs_ice`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..hq.grading import (
    Grading,
    Mode,
    grade,
    lateral_modes,
    longitudinal_modes,
    n_alpha_g_per_rad,
)
from ..model.atmosphere import G0_M_S2
from ..model.symbolic_model import Model
from ..trimming.api import TrimResult
from .linearize import Linearizer, LinearModel
from .linearize import linearizer as model_linearizer

__all__ = ["MODAL_PARAMETERS", "TRIM_KINDS", "ModalPoint", "grade_modes", "modal_point"]

#: Labels of :attr:`ModalPoint.trim_kind`: the requested manoeuvre, a fallback, or no trim.
TRIM_KINDS: tuple[str, ...] = ("level", "climb", "turn", "engine-out", "fallback-descent",
                               "fallback-climb", "infeasible")


# --------------------------------------------------------------------------- points
def grade_modes(model: Model, x: Any, u: Any, p: Any, modes: dict[str, Mode],
                aircraft_class: str = "II-L", category: str = "B",
                linearizer: Linearizer | None = None, *, flight_phase: str | None = None
                ) -> tuple[Grading, float | None, float | None]:
    """MIL-F-8785C grading of modes identified at a point (trimmed or simulated).

    Parameters
    ----------
    model
        The casice model.
    x, u, p
        The point: states, inputs, parameters (SI, rad; ``p[1]`` the mass [kg]).
    modes
        The identified modes (:func:`casice.hq.grading.longitudinal_modes`,
        :func:`casice.hq.grading.lateral_modes`).
    aircraft_class, category
        MIL-F-8785C class and flight-phase category.
    linearizer
        A prebuilt :class:`~casice.linear.linearize.Linearizer` (default: the model's cached one).
    flight_phase
        MIL-F-8785C Flight Phase code in ``category`` (e.g. "CO"; see
        :func:`casice.hq.grading.grade`).

    Returns
    -------
    grading : Grading
    n_alpha : float or None
        Load-factor sensitivity qbar S CL_alpha / W [g/rad] with the model's CL_alpha at the
        point (iced, stall tables included); None where CL_alpha <= 0 (beyond the stall).
    cap : float or None
        Control anticipation parameter wn_sp^2 / (n/alpha) [(rad/s)^2/(g/rad)].
    """
    lin = linearizer or model_linearizer(model)
    x, u, p = (np.asarray(v, float).ravel() for v in (x, u, p))
    qbar = model.outputs(x, u, p)["qbar_Pa"]
    cla = float(lin.lift_slope(x, u, p))
    n_alpha = (n_alpha_g_per_rad(qbar, model.aircraft.S_m2, cla, float(p[1]) * G0_M_S2)
               if cla > 0 and math.isfinite(cla) else None)
    dr = modes.get("dutch_roll")
    phi_beta = dr.phi_beta if dr is not None else None
    if phi_beta is not None and not math.isfinite(phi_beta):
        phi_beta = None
    g = grade(modes, aircraft_class, category, n_alpha=n_alpha, phi_beta=phi_beta,
              flight_phase=flight_phase)
    sp = modes.get("short_period")
    cap_v = (sp.wn_rad_s**2 / n_alpha
             if (n_alpha and sp is not None and sp.wn_rad_s is not None) else None)
    return g, n_alpha, cap_v


@dataclass(frozen=True)
class ModalPoint:
    """Trim, linearization, modes and MIL-F-8785C levels at one ice time.

    Attributes
    ----------
    t_ice_min : float
        Ice time [min].
    feasible : bool
        True if the *requested* trim (e.g. level flight) exists at this ice time. A fallback
        point has ``feasible=False`` but a trim, modes and grading (see :attr:`trim_kind`).
    binding, message : str or None
        The limit that prevents the requested trim and its error message.
    trim : TrimResult or None
        The requested trim, or the fallback trim (``trim.fallback`` set), or None.
    linear : LinearModel or None
    modes : dict of str to Mode
        Short period, phugoid, Dutch roll, roll, spiral (or roll_spiral).
    grading : Grading or None
        For ``aircraft_class``/``category``.
    n_alpha_g_per_rad : float or None
        Load-factor sensitivity qbar S CL_alpha / W [g/rad] with the model's iced CL_alpha.
    cap : float or None
        Control anticipation parameter wn_sp^2/(n/alpha) [(rad/s)^2/(g/rad)].
    fallback_binding : str or None
        For a point where the fallback was tried and failed too: the limit that prevents it.
    """

    t_ice_min: float
    feasible: bool
    binding: str | None = None
    message: str | None = None
    trim: TrimResult | None = None
    linear: LinearModel | None = None
    modes: dict[str, Mode] = field(default_factory=dict)
    grading: Grading | None = None
    n_alpha_g_per_rad: float | None = None
    cap: float | None = None
    fallback_binding: str | None = None

    @property
    def trim_kind(self) -> str:
        """"level" (or the requested manoeuvre), "fallback-descent" / "fallback-climb", or
        "infeasible" (no trim at all; :attr:`binding` and :attr:`fallback_binding` say why)."""
        return "infeasible" if self.trim is None else self.trim.kind

    @property
    def graded(self) -> bool:
        """True if the point has modes and levels (a requested or a fallback trim)."""
        return self.grading is not None

    @property
    def gamma_deg(self) -> float | None:
        """Flight-path angle of the trim [deg] (None without a trim)."""
        return None if self.trim is None else self.trim.gamma_deg

    @property
    def levels(self) -> dict[str, int]:
        """Worst MIL-F-8785C level per mode (empty if not graded)."""
        return dict(self.grading.levels) if self.grading else {}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record (the per-point object of ``casice modes --json``).

        Always ``t_ice_min``, ``feasible`` (the requested trim exists) and ``trim_kind``; an
        infeasible point adds ``binding``, ``message`` and ``fallback_binding``; a graded
        point the trim (``gamma_deg``, ``alpha_deg``, ...), the modes and their levels, and for
        a fallback ``fallback``, ``binding`` and ``message`` of the lost requested trim.
        """
        if self.trim is None or self.grading is None:
            return {"t_ice_min": self.t_ice_min, "feasible": False, "binding": self.binding,
                    "message": self.message, "trim_kind": "infeasible",
                    "fallback_binding": self.fallback_binding}
        modes = {}
        for name, m in self.modes.items():
            d: dict[str, Any] = {"kind": m.kind, "eigenvalues": [[z.real, z.imag]
                                                                 for z in m.eigenvalues]}
            for k in ("wn_rad_s", "zeta", "period_s", "tau_s", "t_double_s"):
                v = getattr(m, k)
                if v is not None:
                    d[k] = v
            if m.phi_beta is not None:
                d["phi_beta"] = m.phi_beta
            d["identified"], d["note"] = m.identified, m.note
            d["level"] = self.grading.levels.get(name)
            modes[name] = d
        t = self.trim
        out: dict[str, Any] = {
            "t_ice_min": self.t_ice_min, "feasible": self.feasible, "trim_kind": self.trim_kind,
            "gamma_deg": t.gamma_deg, "speed_m_s": t.speed_m_s, "altitude_m": t.altitude_m,
            "alpha_deg": t.alpha_deg, "elevator_deg": t.elevator_deg,
            "throttle": list(t.throttle), "n_alpha_g_per_rad": self.n_alpha_g_per_rad,
            "cap": self.cap, "modes": modes, "levels": self.levels,
            "worst_level": self.grading.worst_level,
            "aircraft_class": self.grading.aircraft_class, "category": self.grading.category,
            "flight_phase": self.grading.flight_phase,
        }
        if t.fallback is not None:
            out.update({"fallback": t.fallback, "binding": self.binding,
                        "message": self.message})
        return out


def modal_point(model: Model, trim_point: TrimResult, aircraft_class: str = "II-L",
                category: str = "B", linearizer: Linearizer | None = None, *,
                flight_phase: str | None = None) -> ModalPoint:
    """Linearize at a trim result, identify and grade the modes.

    Parameters
    ----------
    model
        The casice model.
    trim_point
        A converged trim (a fallback trim gives a point with ``feasible=False`` and the lost
        requested trim's ``binding`` and ``message``).
    aircraft_class, category
        MIL-F-8785C class and flight-phase category (see :func:`casice.hq.grading.grade`).
    linearizer
        A prebuilt :class:`~casice.linear.linearize.Linearizer` (default: the cached one of the
        model).
    flight_phase
        MIL-F-8785C Flight Phase code in ``category`` (e.g. "CO"; see
        :func:`casice.hq.grading.grade`).

    Returns
    -------
    ModalPoint
    """
    lin = linearizer or model_linearizer(model)
    lm = lin.linearize(trim_point)
    x, u, p = lm.x0, lm.u0, lm.p0
    modes = {**longitudinal_modes(lm.A_lon, V_ref_m_s=float(x[0])), **lateral_modes(lm.A_lat)}
    g, n_alpha, cap_v = grade_modes(model, x, u, p, modes, aircraft_class, category, lin,
                                    flight_phase=flight_phase)
    fb = trim_point.fallback is not None
    return ModalPoint(trim_point.t_ice_min, not fb,
                      binding=trim_point.fallback_binding if fb else None,
                      message=trim_point.fallback_reason if fb else None, trim=trim_point,
                      linear=lm, modes=modes, grading=g, n_alpha_g_per_rad=n_alpha, cap=cap_v)


#: Modal parameters compared by :func:`relative_changes`: (mode, attribute, label, unit).
MODAL_PARAMETERS: tuple[tuple[str, str, str, str], ...] = (
    ("short_period", "wn_rad_s", "short-period frequency", "rad/s"),
    ("short_period", "zeta", "short-period damping ratio", "-"),
    ("phugoid", "wn_rad_s", "phugoid frequency", "rad/s"),
    ("phugoid", "zeta", "phugoid damping ratio", "-"),
    ("dutch_roll", "wn_rad_s", "Dutch-roll frequency", "rad/s"),
    ("dutch_roll", "zeta", "Dutch-roll damping ratio", "-"),
    ("roll", "tau_s", "roll time constant", "s"),
    ("spiral", "tau_s", "spiral time constant (negative: divergent)", "s"),
)
