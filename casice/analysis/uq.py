"""Uncertainty of the icing answer: Monte Carlo and Sobol indices over the icing-model parameters.

The icing model's numbers (each linear factor's 5-minute change, the kL slope, the drag factor's
``a_D`` and ``b_D``, the stall tables) are uncertain; :data:`DEFAULT_CONFIG`
(``casice/data/uq/default.toml``, reasoning in docs/uq.md) gives each a distribution. The
uncertain parameters are runtime inputs of ONE CasADi graph,
:attr:`casice.model.symbolic_model.Model.f_uncertain` (the blend vector of ``Model.f_blend`` plus
the
``b_D`` multiplier and the stall-table shift), so thousands of aircraft are evaluated without
rebuilding anything: :class:`UQEngine` trims each by an exact square Newton solve (as
:class:`casice.analysis.attribution.Attributor`), linearizes exactly, identifies and grades the
modes
(MIL-F-8785C, :func:`casice.hq.grading.grade`) at every ice time of a grid - past the loss of level
trim
on the full-throttle descent, as the modal study does - and finds the loss-of-level-trim time
exactly (the ice time at which the level trim needs the full throttle: a Newton solve with the
ice time as unknown, the exact root of what :func:`casice.trimming.api.max_exposure` bisects).

:func:`run_uq` draws a scrambled Sobol' (Saltelli) design (:mod:`scipy.stats.qmc`),
evaluates it as Dask tasks (:mod:`casice.analysis.distributed`: serial, a LocalCluster or any
scheduler,
streamed to disk and resumable), and returns a :class:`UQResult`: the distribution of the
loss-of-level-flight time, P(each mode at Level 1/2/3) against ice time, quantile bands of every
modal parameter, Sobol first-order and total indices (numpy, the Saltelli/Jansen estimators) of
the loss-of-trim time and of the Dutch-roll and phugoid damping at 3 and 5 min, and the
convergence of each estimate with N, with 95 % intervals. :func:`report_section` is the report's
entry point. None of it needs Dask or SALib: a serial run is plain numpy and scipy.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ..hq.grading import grade, lateral_modes, longitudinal_modes, n_alpha_g_per_rad
from ..io.fileio import csv_text
from ..model.atmosphere import G0_M_S2
from .distributed import (
    ModelSpec,
    dask_client,
    run_sweep,
    worker_cached,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "DEFAULT_CONFIG",
    "DISTRIBUTIONS",
    "GRID_QUANTITIES",
    "LEVEL_MODES",
    "SCALAR_OUTPUTS",
    "FunctionKernel",
    "IshigamiKernel",
    "Parameter",
    "SobolIndices",
    "SobolSweep",
    "UQConfig",
    "UQEngine",
    "UQKernel",
    "UQResult",
    "UQSection",
    "available_uq_configs",
    "ishigami_indices",
    "load_uq_config",
    "report_section",
    "run_uq",
    "scalar_outputs",
    "sentences_from",
    "sobol_design",
    "sobol_indices",
    "sobol_sweep",
    "wilson_interval",
]

#: The shipped uncertainty configuration.
DEFAULT_CONFIG = "default"
#: Distributions a parameter may have.
DISTRIBUTIONS: tuple[str, ...] = ("uniform", "loguniform", "triangular")
#: Modes graded at each ice time, in the order of the level columns.
LEVEL_MODES: tuple[str, ...] = ("short_period", "phugoid", "dutch_roll", "roll", "spiral")
#: Per-ice-time quantities of a full evaluation: (key, label, unit).
GRID_QUANTITIES: tuple[tuple[str, str, str], ...] = (
    ("kind", "trim kind (0 level, 1 full-throttle descent, -1 none)", "-"),
    ("gamma_deg", "flight-path angle", "deg"),
    ("alpha_deg", "angle of attack", "deg"),
    ("elevator_deg", "elevator", "deg"),
    ("throttle", "throttle", "-"),
    ("sp_wn_rad_s", "short-period frequency", "rad/s"),
    ("sp_zeta", "short-period damping ratio", "-"),
    ("cap", "CAP", "(rad/s)^2/(g/rad)"),
    ("ph_wn_rad_s", "phugoid frequency", "rad/s"),
    ("ph_zeta", "phugoid damping ratio", "-"),
    ("dr_wn_rad_s", "Dutch-roll frequency", "rad/s"),
    ("dr_zeta", "Dutch-roll damping ratio", "-"),
    ("roll_tau_s", "roll time constant", "s"),
    ("spiral_real_1_s", "spiral eigenvalue (positive: divergent)", "1/s"),
    *((f"level_{m}", f"{m.replace('_', ' ')} level (0: not graded)", "-") for m in LEVEL_MODES),
)
_GQ = {k: i for i, (k, _, _) in enumerate(GRID_QUANTITIES)}
#: Scalars analysed for Sobol indices: (key, label, unit). ``@T`` is the ice time [min].
SCALAR_OUTPUTS_BASE: tuple[tuple[str, str, str], ...] = (
    ("t_loss_min", "loss-of-level-trim time (10 = not lost)", "min"),
)
_SOBOL_QUANTITIES = (("dr_zeta", "Dutch-roll damping ratio"), ("ph_zeta", "phugoid damping ratio"))


def scalar_outputs(sobol_times: Sequence[float]) -> tuple[tuple[str, str, str], ...]:
    """The Sobol outputs for analysis times [min]: the loss-of-trim time, then each damping
    ratio at each time ("dr_zeta@3")."""
    out = list(SCALAR_OUTPUTS_BASE)
    for q, lab in _SOBOL_QUANTITIES:
        for t in sobol_times:
            out.append((f"{q}@{t:g}", f"{lab} at {t:g} min", "-"))
    return tuple(out)


#: The Sobol outputs of the default analysis times (3 and 5 min).
SCALAR_OUTPUTS: tuple[tuple[str, str, str], ...] = scalar_outputs((3.0, 5.0))


# --------------------------------------------------------------------------- configuration
@dataclass(frozen=True)
class Parameter:
    """One uncertain icing-model parameter and its distribution.

    Attributes
    ----------
    name : str
        Entry of :attr:`casice.model.symbolic_model.Model.uncertain_names` it sets: a factor name
        (its blend s [-]), "b_D_scale" [-] or "stall_shift_deg" [deg].
    label : str
        Plain words.
    dist : str
        One of :data:`DISTRIBUTIONS`.
    low, high : float
        Support of the distribution (in the parameter's unit).
    mode : float or None
        Peak of a triangular distribution.
    nominal : float
        The value of the deterministic model (1 for a blend or multiplier, 0 for the shift).
    """

    name: str
    label: str
    dist: str
    low: float
    high: float
    mode: float | None = None
    nominal: float = 1.0

    def ppf(self, u: Any) -> np.ndarray:
        """Inverse CDF: values for probabilities ``u`` in [0, 1]."""
        u = np.asarray(u, float)
        lo, hi = self.low, self.high
        if self.dist == "uniform":
            return lo + (hi - lo) * u
        if self.dist == "loguniform":
            return np.exp(np.log(lo) + (np.log(hi) - np.log(lo)) * u)
        c = (self.mode - lo) / (hi - lo)  # triangular
        return np.where(u < c, lo + np.sqrt(u * (hi - lo) * (self.mode - lo)),
                        hi - np.sqrt((1 - u) * (hi - lo) * (hi - self.mode)))

    def describe(self) -> str:
        """E.g. "U(0.5, 1.5)", "logU(0.2, 1.3)", "Tri(0.5, 1, 1.5)"."""
        if self.dist == "uniform":
            return f"U({self.low:g}, {self.high:g})"
        if self.dist == "loguniform":
            return f"logU({self.low:g}, {self.high:g})"
        return f"Tri({self.low:g}, {self.mode:g}, {self.high:g})"


@dataclass(frozen=True)
class UQConfig:
    """An uncertainty study: the distributions, the ice-time grid and the grading.

    Attributes
    ----------
    name, description, source_file : str
    parameters : tuple of Parameter
        The uncertain parameters (independent).
    ice_times_min : tuple of float
        Ice times of the full evaluation [min].
    sobol_times_min : tuple of float
        Ice times of the damping ratios analysed for Sobol indices [min].
    aircraft_class, category : str
        MIL-F-8785C class and flight-phase category.
    altitude_m, speed_m_s : float or None
        Flight condition [m], [m/s]; None: the aircraft's reference.
    """

    name: str
    description: str
    source_file: str
    parameters: tuple[Parameter, ...]
    ice_times_min: tuple[float, ...]
    sobol_times_min: tuple[float, ...] = (3.0, 5.0)
    aircraft_class: str = "II-L"
    category: str = "B"
    altitude_m: float | None = None
    speed_m_s: float | None = None

    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names, in sampling order."""
        return tuple(p.name for p in self.parameters)

    def with_grid(self, ice_times_min: Sequence[float]) -> UQConfig:
        """The same study on another ice-time grid [min]."""
        from dataclasses import replace

        return replace(self, ice_times_min=tuple(float(t) for t in ice_times_min))


def _uq_dir() -> Path:
    return Path(str(resources.files("casice") / "data" / "uq"))


def available_uq_configs() -> list[str]:
    """Names of the shipped uncertainty configurations."""
    return sorted(p.stem for p in _uq_dir().glob("*.toml"))


def _grid(spec: Any, what: str, path: str) -> tuple[float, ...]:
    try:
        a, b, h = (float(v) for v in spec)
    except (TypeError, ValueError):
        raise ValueError(f"{path}: {what} must be [start, stop, step] in minutes") from None
    if not (h > 0 and b >= a >= 0):
        raise ValueError(f"{path}: {what} needs step > 0 and stop >= start >= 0")
    n = int(math.floor((b - a) / h + 1e-9)) + 1
    return tuple(round(a + i * h, 10) for i in range(n))


def load_uq_config(name_or_path: str | Path = DEFAULT_CONFIG) -> UQConfig:
    """Read an uncertainty configuration by name (:func:`available_uq_configs`) or path.

    Raises
    ------
    ValueError
        Unknown name, unreadable file, an unknown distribution or a bad range (the message
        names the file and the key).
    """
    s = str(name_or_path)
    path = Path(s)
    if not (s.endswith(".toml") or path.exists()):
        path = _uq_dir() / f"{s}.toml"
        if not path.exists():
            raise ValueError(f"unknown uncertainty configuration {s!r}; available: "
                             f"{', '.join(available_uq_configs())} (or a .toml file)")
    p = str(path)
    try:
        d = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ValueError(f"{p}: cannot read the uncertainty configuration: {exc}") from None
    meta, grid, cond = d.get("meta", {}), d.get("grid", {}), d.get("condition", {})
    params = []
    for name, tbl in d.get("parameters", {}).items():
        dist = tbl.get("dist", "uniform")
        if dist not in DISTRIBUTIONS:
            raise ValueError(f"{p}: parameters.{name}.dist must be one of "
                             f"{', '.join(DISTRIBUTIONS)}, got {dist!r}")
        try:
            lo, hi = float(tbl["low"]), float(tbl["high"])
            mode = float(tbl["mode"]) if dist == "triangular" else None
        except KeyError as exc:
            raise ValueError(f"{p}: parameters.{name}.{exc.args[0]} is missing") from None
        except (TypeError, ValueError):
            raise ValueError(f"{p}: parameters.{name}: low/high/mode must be numbers") from None
        if not lo < hi or (dist == "loguniform" and lo <= 0) or (
                mode is not None and not lo <= mode <= hi):
            raise ValueError(f"{p}: parameters.{name}: need low < high (low > 0 for "
                             "loguniform, low <= mode <= high for triangular)")
        nominal = 0.0 if name == "stall_shift_deg" else 1.0
        params.append(Parameter(name, str(tbl.get("label", name)), dist, lo, hi, mode, nominal))
    if not params:
        raise ValueError(f"{p}: no [parameters.NAME] tables")
    times = _grid(grid.get("ice_times_min", [0.0, 10.0, 0.5]), "grid.ice_times_min", p)
    sob = tuple(float(t) for t in grid.get("sobol_times_min", [3.0, 5.0]))

    def opt(key: str) -> float | None:
        v = cond.get(key)
        return None if v is None else float(v)

    return UQConfig(name=str(meta.get("name", path.stem)),
                    description=str(meta.get("description", "")), source_file=p,
                    parameters=tuple(params), ice_times_min=times, sobol_times_min=sob,
                    aircraft_class=str(cond.get("aircraft_class", "II-L")),
                    category=str(cond.get("category", "B")), altitude_m=opt("altitude_m"),
                    speed_m_s=opt("speed_m_s"))


# --------------------------------------------------------------------------- engine
class _Buffered:
    """A CasADi Function of dense inputs and outputs called through preallocated buffers
    (``Function.buffer``: no conversion per call; the same arithmetic as a plain call)."""

    def __init__(self, fn: ca.Function):
        self.fn = fn
        self._shapes = [fn.size_out(j) for j in range(fn.n_out())]
        self._args = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self._res = [np.zeros(fn.nnz_out(j)) for j in range(fn.n_out())]
        self._ev = None
        if hasattr(fn, "buffer"):
            buf, ev = fn.buffer()
            for i, a in enumerate(self._args):
                buf.set_arg(i, memoryview(a))
            for j, r in enumerate(self._res):
                buf.set_res(j, memoryview(r))
            self._buf, self._ev = buf, ev

    def __call__(self, *args: Any) -> list[np.ndarray]:
        if self._ev is None:
            return [np.asarray(o, float) for o in self.fn(*args)]
        for a, x in zip(self._args, args, strict=True):
            a[:] = x
        self._ev()
        return [r.reshape(sh, order="F").copy() for r, sh in zip(self._res, self._shapes,
                                                                   strict=True)]


class UQEngine:
    """Trim, linearize and grade one model at any value of its uncertain parameters.

    Parameters
    ----------
    model
        The casice model (its :attr:`~casice.model.symbolic_model.Model.f_uncertain` is used).
    altitude_m, speed_m_s
        Flight condition [m], [m/s]; default the aircraft's reference.
    aircraft_class, category
        MIL-F-8785C class and flight-phase category of the grading.

    Notes
    -----
    Wings-level trim is the square system ``g = (V̇, α̇, q̇, ḣ − V sin γ) = 0`` in four of
    ``v = (alpha, theta, elevator, throttle, gamma, t_ice)``: level flight frees the first four,
    the full-throttle descent the first three and γ (throttle at its limit), the loss of level
    trim the first three and the ice time (throttle at its limit, γ = 0). Newton's method on the
    exact Jacobian with backtracking; converged to a residual of 1e-9 (and the other eight
    equations of motion checked), as :class:`casice.analysis.attribution.Attributor`.
    """

    def __init__(self, model: Any, altitude_m: float | None = None,
                 speed_m_s: float | None = None, aircraft_class: str = "II-L",
                 category: str = "B"):
        h0, V0 = model.reference_condition
        self.model = model
        self.altitude_m = float(h0 if altitude_m is None else altitude_m)
        self.speed_m_s = float(V0 if speed_m_s is None else speed_m_s)
        self.aircraft_class, self.category = aircraft_class, category
        self.mass_kg = float(model.aircraft.mass_kg)
        self.names = model.uncertain_names
        self.nominal = np.array([0.0 if n == "stall_shift_deg" else 1.0 for n in self.names])
        ulo, uhi = model.input_bounds()
        self.thr_hi = float(uhi[5])
        self.de_lim = (float(ulo[0]), float(uhi[0]))
        self.t_top = (model.t_model_max_min if model.icing.extrapolated
                      else min(model.t_severe_min, model.t_model_max_min))
        v = ca.SX.sym("v", 6)
        th = ca.SX.sym("theta", len(self.names))
        alpha, theta, de, thr, gamma, t = ca.vertsplit(v)
        V, h = self.speed_m_s, self.altitude_m
        z = ca.SX(0)
        x = ca.vertcat(V, alpha, z, z, z, z, z, theta, z, z, z, h)
        u = ca.vertcat(de, de, z, z, z, thr, thr)
        band = model.default_params[2:5]
        p = ca.vertcat(t, self.mass_kg, *map(float, band))
        f = model.f_uncertain
        xd = f(x, u, p, th)
        g = ca.vertcat(xd[0], xd[1], xd[4], xd[11] - V * ca.sin(gamma))
        xs = ca.SX.sym("x", 12)
        A = ca.substitute(ca.jacobian(f(xs, u, p, th), xs), xs, x)
        lon, lat = [0, 1, 4, 7], [2, 3, 5, 6]
        CL = model.aero_uncertain(x, u, p, th, 0.0, 0.0)[0]
        dense = ca.densify
        self._fg = _Buffered(ca.Function(
            "uq_trim", [v, th], [g, dense(ca.jacobian(g, v)), ca.norm_inf(xd[:8])],
            {"cse": True}))
        self._fr = _Buffered(ca.Function("uq_residual", [v, th], [g], {"cse": True}))
        self._fa = _Buffered(ca.Function(
            "uq_linear", [v, th], [dense(A[lon, lon]), dense(A[lat, lat]),
                                   dense(ca.jacobian(CL, alpha))], {"cse": True}))
        self.qbar_Pa = model.outputs(model.x(V=V, h=h), model.u(), model.p())["qbar_Pa"]

    # -- trims ---------------------------------------------------------------------------------
    def theta(self, values: dict[str, float] | None = None) -> np.ndarray:
        """The full parameter vector (order :attr:`names`): nominal, with ``values`` set."""
        out = self.nominal.copy()
        for k, val in (values or {}).items():
            if k not in self.names:
                raise ValueError(f"unknown uncertain parameter {k!r}; valid: "
                                 f"{', '.join(self.names)}")
            out[self.names.index(k)] = float(val)
        return out

    def _guess(self, t: float) -> np.ndarray:
        ac = self.model.aircraft
        CL = self.mass_kg * G0_M_S2 / (self.qbar_Pa * ac.S_m2)
        a = ac.alpha0_rad + CL / ac.CLa
        return np.array([a, a, 0.0, 0.5, 0.0, t])

    def _newton(self, v0: np.ndarray, th: np.ndarray, free: Sequence[int]) -> np.ndarray | None:
        v = np.array(v0, float)
        free = list(free)
        fg, fr = self._fg, self._fr
        for _ in range(40):
            g, J, _ = fg(v, th)
            g = g.ravel()
            r0 = float(np.linalg.norm(g))
            if r0 < 1e-13:
                break
            try:
                step = np.linalg.solve(J[:, free], -g)
            except np.linalg.LinAlgError:
                return None
            lam = 1.0
            while lam > 1e-4:
                vn = v.copy()
                vn[free] += lam * step
                if float(np.linalg.norm(fr(vn, th)[0])) < r0:
                    break
                lam *= 0.5
            else:
                break
            v = vn
        g, _, rest = fg(v, th)
        if not (float(np.linalg.norm(g)) < 1e-9 and float(rest[0, 0]) < 1e-9):
            return None
        return v

    def trim_level(self, t: float, th: np.ndarray, warm: np.ndarray | None = None
                   ) -> np.ndarray | None:
        """Level trim at ice time ``t`` [min], throttle free (may exceed its limit).

        Returns ``v = (alpha [rad], theta [rad], elevator [rad], throttle, gamma [rad],
        t [min])`` or None (no convergence).
        """
        v0 = self._guess(t) if warm is None else np.array(warm, float)
        v0[4], v0[5] = 0.0, t
        return self._newton(v0, th, (0, 1, 2, 3))

    def trim_descent(self, t: float, th: np.ndarray, warm: np.ndarray | None = None
                     ) -> np.ndarray | None:
        """Full-throttle trim at ice time ``t`` [min], γ free (the descent past the loss)."""
        v0 = self._guess(t) if warm is None else np.array(warm, float)
        v0[3], v0[5] = self.thr_hi, t
        return self._newton(v0, th, (0, 1, 2, 4))

    def trim(self, t: float, th: np.ndarray, warm_level: np.ndarray | None = None,
             warm_descent: np.ndarray | None = None) -> tuple[np.ndarray | None, int]:
        """Level trim, or the full-throttle descent where level needs more than full throttle.

        Returns ``(v, kind)``: kind 0 level, 1 descent, -1 none (``v`` then None or the failed
        level trim).
        """
        w = self.trim_level(t, th, warm_level)
        if w is None:
            return None, -1
        if w[3] <= self.thr_hi:
            return w, 0
        d = self.trim_descent(t, th, warm_descent if warm_descent is not None else w)
        return (d, 1) if d is not None else (w, -1)

    def loss_time(self, th: np.ndarray) -> tuple[float, bool, np.ndarray | None]:
        """The ice time at which the level trim needs the full throttle [min].

        Returns ``(t_loss, lost, v_level_at_0)``: ``lost`` False (and ``t_loss`` the model's
        ``t_model_max``) when level flight holds throughout - with the effects held past
        5 min the throttle stops rising there; 0 when the clean aircraft cannot fly level.
        NaN if a trim fails.
        """
        w0 = self.trim_level(0.0, th)
        if w0 is None:
            return math.nan, False, None
        if w0[3] >= self.thr_hi:
            return 0.0, True, w0
        wt = self.trim_level(self.t_top, th, w0)
        if wt is None:
            return math.nan, False, w0
        if wt[3] <= self.thr_hi:
            return float(self.model.t_model_max_min), False, w0
        f = (self.thr_hi - w0[3]) / (wt[3] - w0[3])
        v0 = w0 + f * (wt - w0)
        v0[3], v0[4], v0[5] = self.thr_hi, 0.0, f * self.t_top
        v = self._newton(v0, th, (0, 1, 2, 5))
        if v is not None and 0.0 < v[5] < self.t_top:
            return float(v[5]), True, w0
        # safeguard: bisection on the throttle of the level trim
        lo, hi, wl = 0.0, self.t_top, w0
        while hi - lo > 1e-9:
            mid = 0.5 * (lo + hi)
            wm = self.trim_level(mid, th, wl)
            if wm is None:
                return math.nan, False, w0
            if wm[3] <= self.thr_hi:
                lo, wl = mid, wm
            else:
                hi = mid
        return 0.5 * (lo + hi), True, w0

    # -- modes ---------------------------------------------------------------------------------
    def modes(self, v: np.ndarray, th: np.ndarray) -> dict[str, float]:
        """Modal parameters and MIL-F-8785C levels at a trim ``v`` (keys of
        :data:`GRID_QUANTITIES` other than the trim's)."""
        Alon, Alat, cla = self._fa(v, th)
        modes = {**longitudinal_modes(Alon, V_ref_m_s=self.speed_m_s), **lateral_modes(Alat)}
        cla = float(cla[0, 0])
        n_alpha = (n_alpha_g_per_rad(self.qbar_Pa, self.model.aircraft.S_m2, cla,
                                     self.mass_kg * G0_M_S2)
                   if cla > 0 and math.isfinite(cla) else None)
        dr = modes.get("dutch_roll")
        pb = dr.phi_beta if dr is not None else None
        if pb is not None and not math.isfinite(pb):
            pb = None
        g = grade(modes, self.aircraft_class, self.category, n_alpha=n_alpha, phi_beta=pb)
        out: dict[str, float] = {}

        def val(mode: str, attr: str) -> float:
            m = modes.get(mode)
            x = getattr(m, attr) if m is not None else None
            return math.nan if x is None else float(x)

        out["sp_wn_rad_s"], out["sp_zeta"] = val("short_period", "wn_rad_s"), val(
            "short_period", "zeta")
        out["cap"] = (out["sp_wn_rad_s"] ** 2 / n_alpha if n_alpha else math.nan)
        out["ph_wn_rad_s"], out["ph_zeta"] = val("phugoid", "wn_rad_s"), val("phugoid", "zeta")
        out["dr_wn_rad_s"], out["dr_zeta"] = val("dutch_roll", "wn_rad_s"), val(
            "dutch_roll", "zeta")
        out["roll_tau_s"] = val("roll", "tau_s")
        sp = modes.get("spiral")
        out["spiral_real_1_s"] = float(sp.eigenvalues[0].real) if sp is not None else math.nan
        for m in LEVEL_MODES:
            out[f"level_{m}"] = float(g.levels.get(m, 0))
        return out

    def _row(self, v: np.ndarray | None, kind: int, th: np.ndarray) -> np.ndarray:
        row = np.full(len(GRID_QUANTITIES), np.nan)
        row[_GQ["kind"]] = kind
        if v is None or kind < 0:
            return row
        d = math.degrees
        row[_GQ["gamma_deg"]], row[_GQ["alpha_deg"]] = d(v[4]), d(v[0])
        row[_GQ["elevator_deg"]], row[_GQ["throttle"]] = d(v[2]), v[3]
        for k, x in self.modes(v, th).items():
            row[_GQ[k]] = x
        return row

    def evaluate(self, th: np.ndarray, ice_times_min: Sequence[float] | None,
                 sobol_times_min: Sequence[float]) -> tuple[np.ndarray, np.ndarray | None]:
        """One aircraft: its Sobol scalars and (if ``ice_times_min``) its grid.

        Returns
        -------
        scalars : ndarray
            :func:`scalar_outputs` of ``sobol_times_min`` (the loss time [min], then the
            damping ratios), each trimmed from the same cold start whatever else is computed,
            so that full and scalar-only evaluations agree exactly.
        grid : ndarray or None
            ``(len(ice_times_min), len(GRID_QUANTITIES))``, warm-started along the ice time.
        """
        th = np.asarray(th, float)
        t_loss, _lost, w0 = self.loss_time(th)
        sc = [t_loss]
        rows = {}
        for t in sobol_times_min:
            v, kind = self.trim(float(t), th, w0)
            rows[t] = self._row(v, kind, th)
        for q, _ in _SOBOL_QUANTITIES:
            for t in sobol_times_min:
                sc.append(rows[t][_GQ[q]])
        if ice_times_min is None:
            return np.array(sc), None
        grid = np.full((len(ice_times_min), len(GRID_QUANTITIES)), np.nan)
        wl = wd = None
        for i, t in enumerate(ice_times_min):
            v, kind = self.trim(float(t), th, wl if wl is not None else w0, wd)
            if kind == 0:
                wl = v
            elif kind == 1:
                wd = v
            grid[i] = self._row(v, kind, th)
        return np.array(sc), grid


@dataclass(frozen=True)
class UQKernel:
    """A :mod:`casice.analysis.distributed` kernel: items are parameter rows (order ``names``);
    returns
    ``scalars`` and, when ``full``, the ``grid`` of every item.

    Attributes
    ----------
    spec : ModelSpec
        The model (built once per worker, with its :class:`UQEngine`).
    names : tuple of str
        Parameter names of an item's columns (the rest stay nominal).
    ice_times_min, sobol_times_min : tuple of float
        The full grid [min] and the analysis times [min].
    full : bool
        Evaluate the grid too.
    altitude_m, speed_m_s : float or None
    aircraft_class, category : str
    cost_s : float or None
        Expected time of one item [s]; default from the grid (about 0.05 s for a full item
        on 21 ice times, 0.0034 s for a scalar-only one), which sets the chunk size.
    """

    spec: ModelSpec
    names: tuple[str, ...]
    ice_times_min: tuple[float, ...]
    sobol_times_min: tuple[float, ...] = (3.0, 5.0)
    full: bool = True
    altitude_m: float | None = None
    speed_m_s: float | None = None
    aircraft_class: str = "II-L"
    category: str = "B"
    cost_s: float | None = None

    def __post_init__(self) -> None:
        if self.cost_s is None:  # measured on one core: 2.2 ms per ice time, 1.2 ms per
            # analysis time (cold trims), plus the loss-of-trim solve
            cost = (0.0022 * len(self.ice_times_min) + 0.004 if self.full
                    else 0.0012 * len(self.sobol_times_min) + 0.001)
            object.__setattr__(self, "cost_s", cost)

    def engine(self) -> UQEngine:
        """This process's engine (built on first use)."""
        key = ("uq-engine", self.spec, self.altitude_m, self.speed_m_s, self.aircraft_class,
               self.category)
        return worker_cached(key, lambda: UQEngine(self.spec.model(), self.altitude_m,
                                                   self.speed_m_s, self.aircraft_class,
                                                   self.category))

    def __call__(self, items: Sequence[Any]) -> dict[str, np.ndarray]:
        eng = self.engine()
        idx = [eng.names.index(n) for n in self.names]
        times = self.ice_times_min if self.full else None
        sc, grids = [], []
        for row in items:
            th = eng.nominal.copy()
            th[idx] = np.asarray(row, float)
            s, g = eng.evaluate(th, times, self.sobol_times_min)
            sc.append(s)
            if g is not None:
                grids.append(g)
        out = {"scalars": np.array(sc)}
        if self.full:
            out["grid"] = np.array(grids)
        return out


@dataclass(frozen=True)
class FunctionKernel:
    """A kernel evaluating a top-level function ``fn(X) -> Y`` on rows (a test function)."""

    fn: Callable[[np.ndarray], np.ndarray]
    cost_s: float = 1e-4

    def __call__(self, items: Sequence[Any]) -> dict[str, np.ndarray]:
        return {"scalars": np.asarray(self.fn(np.asarray(items, float)), float).reshape(
            len(items), -1)}


def _ishigami(X: np.ndarray, a: float = 7.0, b: float = 0.1) -> np.ndarray:
    return (np.sin(X[:, 0]) + a * np.sin(X[:, 1]) ** 2
            + b * X[:, 2] ** 4 * np.sin(X[:, 0]))[:, None]


@dataclass(frozen=True)
class IshigamiKernel:
    """The Ishigami function (a = 7, b = 0.1) on rows of x in [-pi, pi]^3: the check of the
    Sobol path (:func:`ishigami_indices`)."""

    cost_s: float = 1e-4

    def __call__(self, items: Sequence[Any]) -> dict[str, np.ndarray]:
        return {"scalars": _ishigami(np.asarray(items, float))}


def ishigami_indices(a: float = 7.0, b: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Analytic first-order and total Sobol indices of the Ishigami function.

    Parameters
    ----------
    a, b
        The function's coefficients (7 and 0.1: S1 = 0.3139, 0.4424, 0; ST = 0.5576, 0.4424,
        0.2437).
    """
    V1 = 0.5 * (1 + b * np.pi**4 / 5) ** 2
    V2 = a**2 / 8
    V13 = b**2 * np.pi**8 * (1 / 18 - 1 / 50)
    V = V1 + V2 + V13
    return np.array([V1, V2, 0.0]) / V, np.array([V1 + V13, V2, V13]) / V


# --------------------------------------------------------------------------- Sobol
def sobol_design(n_base: int, d: int, seed: int) -> np.ndarray:
    """Saltelli design on the unit cube: scrambled Sobol' points, no second-order rows.

    A scrambled Sobol' sequence of dimension ``2 d`` (:class:`scipy.stats.qmc.Sobol`, LMS and
    digital-shift scrambling) gives the base matrices A (its first d columns) and B (the last d).
    Rows come in blocks of ``d + 2`` per base sample: A, the d mixed rows AB_i (A with column i
    taken from B), then B - the radial design of Saltelli (2002) and Saltelli et al. (2010),
    Comput. Phys. Commun. 181, 259, section 3. These are the rows SALib's
    ``sobol.sample(problem, n_base, calc_second_order=False, scramble=True, seed=seed)`` draws
    (``tests/test_sobol.py`` checks it where SALib is installed), so studies made with SALib
    reproduce.

    Parameters
    ----------
    n_base
        Base samples (a power of two keeps the Sobol' sequence balanced).
    d
        Parameters.
    seed
        Seed of the scrambling (``scipy.stats.qmc.Sobol(seed=...)``).

    Returns
    -------
    ndarray
        ``(n_base * (d + 2), d)`` points in [0, 1).
    """
    import warnings

    from scipy.stats import qmc

    n_base, d = int(n_base), int(d)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy's note on n not a power of 2
        base = qmc.Sobol(d=2 * d, scramble=True, seed=int(seed)).random(n_base)
    a, b = base[:, :d], base[:, d:]
    rows = np.repeat(a[:, None, :], d + 2, axis=1)
    rows[:, -1, :] = b
    idx = np.arange(d)
    rows[:, idx + 1, idx] = b
    return rows.reshape(-1, d)


@dataclass(frozen=True)
class SobolIndices:
    """First-order and total Sobol indices of one output, with 95 % intervals.

    Attributes
    ----------
    output : str
        Output key.
    names : tuple of str
        Parameters.
    S1, S1_conf, ST, ST_conf : ndarray
        Indices [-] and the half-widths of their 95 % bootstrap intervals [-].
    n_base : int
        Base samples used (blocks with a non-finite output are dropped).
    variance : float
        Output variance over the sample (its unit squared); 0: the output does not vary.
    """

    output: str
    names: tuple[str, ...]
    S1: np.ndarray
    S1_conf: np.ndarray
    ST: np.ndarray
    ST_conf: np.ndarray
    n_base: int
    variance: float

    def ranking(self) -> list[tuple[str, float, float]]:
        """Parameters by decreasing total index: (name, ST, ST_conf)."""
        order = np.argsort(-np.nan_to_num(self.ST, nan=-1.0))
        return [(self.names[i], float(self.ST[i]), float(self.ST_conf[i])) for i in order]


#: Normal quantile of the 95 % bootstrap intervals (``scipy.stats.norm.ppf(0.975)``).
_Z95 = 1.959963984540054


def _saltelli_jansen(a: np.ndarray, ab: np.ndarray, b: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """First-order (Saltelli et al. 2010, Table 2 (b)) and total (Jansen 1999, Table 2 (f))
    estimators on the standardised outputs of one or many resamples.

    ``a`` and ``b`` are ``(n, ...)``, ``ab`` is ``(n, ..., d)``; the variance is that of A and B
    pooled, per resample, and an output that does not vary has indices 0.
    """
    y = np.concatenate([a, b], axis=0)
    var = np.var(y, axis=0)[..., None]
    flat = np.ptp(y, axis=0)[..., None] <= np.finfo(float).eps
    s1 = np.mean(b[..., None] * (ab - a[..., None]), axis=0)
    st = 0.5 * np.mean((a[..., None] - ab) ** 2, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ok = ~flat & (var > np.finfo(float).eps)
        return (np.where(ok, s1 / np.where(ok, var, 1.0), 0.0),
                np.where(ok, st / np.where(ok, var, 1.0), 0.0))


def sobol_indices(Y: np.ndarray, names: Sequence[str], output: str = "y", seed: int = 0,
                  num_resamples: int = 200) -> SobolIndices:
    """Sobol first-order and total indices of one output on a :func:`sobol_design`, in numpy.

    The estimators are Saltelli et al. (2010)'s first-order one,
    ``S1_i = mean(f(B) (f(AB_i) - f(A))) / V``, and Jansen's total one,
    ``ST_i = mean((f(A) - f(AB_i))^2) / (2 V)``, with V the variance of f(A) and f(B) pooled,
    on outputs standardised by their mean and standard deviation; the 95 % intervals are
    ``1.96`` times the standard deviation of the estimates over bootstrap resamples of the base
    rows. These are the estimators of :func:`scipy.stats.sobol_indices` (``saltelli_2010``) and
    of SALib's ``sobol.analyze`` (same seed: the same resamples); ``tests/test_sobol.py`` checks
    the first against Ishigami's exact indices and both libraries. Written here because
    :func:`scipy.stats.sobol_indices` needs a power-of-two sample, and a study drops the base
    blocks in which any output is not finite.

    Parameters
    ----------
    Y
        One output per design row (``n_base * (d + 2)`` values). A base block with any
        non-finite value is dropped whole (the estimators need complete blocks).
    names
        The d parameter names.
    output
        Output key (for the record).
    seed, num_resamples
        Bootstrap of the 95 % intervals (resamples drawn with
        ``numpy.random.default_rng(seed + 1)``).
    """
    d = len(names)
    Y = np.asarray(Y, float).reshape(-1, d + 2)
    ok = np.all(np.isfinite(Y), axis=1)
    Yb = Y[ok]
    n = int(Yb.shape[0])
    nan = np.full(d, np.nan)
    var = float(np.var(Yb[:, [0, -1]])) if n else math.nan
    if n < 4 or not var > 1e-24:
        z = np.zeros(d) if n >= 4 else nan
        return SobolIndices(output, tuple(names), z, z.copy(), z.copy(), z.copy(), n,
                            var if n else math.nan)
    Ys = (Yb - Yb.mean()) / Yb.std()
    a, b, ab = Ys[:, 0], Ys[:, -1], Ys[:, 1:-1]
    S1, ST = _saltelli_jansen(a, ab, b)
    r = np.random.default_rng(int(seed) + 1).integers(n, size=(n, int(num_resamples)))
    s1_r, st_r = _saltelli_jansen(a[r], ab[r], b[r])
    return SobolIndices(output, tuple(names), S1, _Z95 * s1_r.std(axis=0, ddof=1), ST,
                        _Z95 * st_r.std(axis=0, ddof=1), n, var)


def wilson_interval(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion k/n (conservative for a QMC sample).

    Parameters
    ----------
    k, n
        Successes and trials.
    z
        Normal quantile of the interval (default 95 %).
    """
    if n <= 0:
        return math.nan, math.nan
    p = k / n
    den = 1 + z * z / n
    c = (p + z * z / (2 * n)) / den
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (0.0 if k == 0 else max(0.0, c - h)), (1.0 if k == n else min(1.0, c + h))


# --------------------------------------------------------------------------- result
@dataclass(frozen=True)
class UQResult:
    """Result of :func:`run_uq`.

    Attributes
    ----------
    config : UQConfig
    model : str
        The model's description.
    seed, n_base : int
        Seed of the design and its base sample count (the Monte Carlo has ``2 n_base``
        aircraft: the A and B rows of the design).
    theta : ndarray, shape (2 n_base, d)
        Parameter values of the Monte Carlo aircraft (order ``config.names``).
    scalars : ndarray, shape (2 n_base, n_scalar)
        Their :attr:`scalar_keys` values.
    grid : ndarray, shape (2 n_base, n_times, len(GRID_QUANTITIES))
        Their trims, modal parameters and levels at every ice time.
    nominal_scalars, nominal_grid : ndarray
        The same for the nominal model.
    sobol : dict of str to SobolIndices
        Per scalar output.
    convergence : list of dict
        Each estimate at nested sample sizes, with 95 % intervals.
    timing : dict
        Wall times [s] and run summaries.
    """

    config: UQConfig
    model: str
    seed: int
    n_base: int
    theta: np.ndarray
    scalars: np.ndarray
    grid: np.ndarray
    nominal_scalars: np.ndarray
    nominal_grid: np.ndarray
    sobol: dict[str, SobolIndices]
    convergence: list[dict[str, Any]]
    timing: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Monte Carlo aircraft."""
        return int(self.theta.shape[0])

    @property
    def times(self) -> np.ndarray:
        """Ice times of the grid [min]."""
        return np.asarray(self.config.ice_times_min)

    @property
    def scalar_keys(self) -> tuple[str, ...]:
        """Keys of the scalar columns."""
        return tuple(k for k, _, _ in scalar_outputs(self.config.sobol_times_min))

    @property
    def t_loss_min(self) -> np.ndarray:
        """Loss-of-level-trim time of each aircraft [min] (``t_model_max`` = not lost)."""
        return self.scalars[:, 0]

    def quantity(self, key: str) -> np.ndarray:
        """A grid quantity, shape (n, n_times)."""
        return self.grid[:, :, _GQ[key]]

    def _time_index(self, t_min: float) -> int:
        i = int(np.argmin(np.abs(self.times - t_min)))
        if abs(self.times[i] - t_min) > 1e-9:
            raise ValueError(f"ice time {t_min:g} min is not on the grid "
                             f"({self.times[0]:g}-{self.times[-1]:g} min)")
        return i

    def p_loss_before(self, t_min: float) -> tuple[float, float, float]:
        """P(level flight lost before ``t_min``) and its 95 % interval."""
        t = self.t_loss_min
        ok = np.isfinite(t)
        k, n = int(np.sum(t[ok] < t_min)), int(ok.sum())
        return (k / n if n else math.nan, *wilson_interval(k, n))

    def p_level_at_least(self, mode: str, level: int, t_min: float
                         ) -> tuple[float, float, float]:
        """P(a mode graded at Level >= ``level`` at ice time ``t_min``) and its 95 % interval
        (over the aircraft where it was graded)."""
        lv = self.quantity(f"level_{mode}")[:, self._time_index(t_min)]
        ok = np.isfinite(lv) & (lv > 0)
        k, n = int(np.sum(lv[ok] >= level)), int(ok.sum())
        return (k / n if n else math.nan, *wilson_interval(k, n))

    def level_table(self) -> list[dict[str, Any]]:
        """P(Level 1/2/3/4) per mode and ice time, with 95 % intervals (tidy rows)."""
        rows = []
        for mode in LEVEL_MODES:
            lv = self.quantity(f"level_{mode}")
            for i, t in enumerate(self.times):
                col = lv[:, i]
                ok = np.isfinite(col) & (col > 0)
                n = int(ok.sum())
                for level in (1, 2, 3, 4):
                    k = int(np.sum(col[ok] == level))
                    lo, hi = wilson_interval(k, n)
                    rows.append({"mode": mode, "t_ice_min": float(t), "level": level,
                                 "probability": k / n if n else math.nan, "ci_low": lo,
                                 "ci_high": hi, "n_graded": n})
        return rows

    def quantile_table(self, qs: Sequence[float] = (0.05, 0.25, 0.5, 0.75, 0.95)
                       ) -> list[dict[str, Any]]:
        """Quantiles of every modal parameter and trim quantity per ice time (tidy rows)."""
        rows = []
        for key, _label, unit in GRID_QUANTITIES:
            if key == "kind" or key.startswith("level_"):
                continue
            arr = self.quantity(key)
            nom = self.nominal_grid[:, _GQ[key]]
            for i, t in enumerate(self.times):
                col = arr[:, i]
                col = col[np.isfinite(col)]
                r = {"quantity": key, "unit": unit, "t_ice_min": float(t), "n": int(col.size),
                     "nominal": float(nom[i])}
                for q in qs:
                    r[f"q{int(round(100 * q)):02d}"] = (float(np.quantile(col, q)) if col.size
                                                        else math.nan)
                rows.append(r)
        return rows

    def sobol_table(self) -> list[dict[str, Any]]:
        """Sobol indices per output and parameter (tidy rows)."""
        rows = []
        for out, s in self.sobol.items():
            for j, name in enumerate(s.names):
                rows.append({"output": out, "parameter": name, "S1": float(s.S1[j]),
                             "S1_conf": float(s.S1_conf[j]), "ST": float(s.ST[j]),
                             "ST_conf": float(s.ST_conf[j]), "n_base": s.n_base,
                             "variance": s.variance})
        return rows

    def sample_table(self) -> list[dict[str, Any]]:
        """One row per Monte Carlo aircraft: its parameters and scalars."""
        rows = []
        for i in range(self.n):
            r: dict[str, Any] = {"sample": i}
            r.update({n: float(v) for n, v in zip(self.config.names, self.theta[i],
                                                   strict=True)})
            r.update({k: float(v) for k, v in zip(self.scalar_keys, self.scalars[i],
                                                   strict=True)})
            rows.append(r)
        return rows

    def headline(self) -> dict[str, tuple[float, float, float]]:
        """The two headline probabilities with 95 % intervals: P(level flight lost before
        3 min) and P(Dutch roll at Level >= 2 at 5 min)."""
        return {"p_loss_before_3min": self.p_loss_before(3.0),
                "p_dutch_roll_level2_at_5min": self.p_level_at_least("dutch_roll", 2, 5.0)}

    def sentence_numbers(self) -> dict[str, Any]:
        """The numbers the findings are made from, JSON-ready (:func:`sentences_from`)."""
        from ..io.fileio import json_ready

        t = self.t_loss_min
        ok = np.isfinite(t)
        lost = ok & (t < self.config.ice_times_min[-1] - 1e-9)
        q = np.quantile(t[lost], [0.05, 0.5, 0.95]) if lost.any() else [math.nan] * 3
        worst = []
        for mode in LEVEL_MODES:
            lv = self.quantity(f"level_{mode}")
            graded = np.isfinite(lv) & (lv > 0)
            n = np.maximum(graded.sum(axis=0), 1)
            p2 = np.sum(graded & (lv >= 2), axis=0) / n
            i = int(np.argmax(p2))
            worst.append({"mode": mode, "p": float(p2[i]), "t_min": float(self.times[i])})
        dr = None
        dz = self.quantity("dr_zeta")
        if np.isfinite(dz).any():
            j = self._time_index(5.0) if np.any(np.abs(self.times - 5.0) < 1e-9) else -1
            col = dz[:, j][np.isfinite(dz[:, j])]
            dr = {"t_min": float(self.times[j]), "q05": float(np.quantile(col, 0.05)),
                  "min": float(col.min()), "nominal": float(self.nominal_grid[j, _GQ["dr_zeta"]])}
        labels = {k: lab for k, lab, _ in scalar_outputs(self.config.sobol_times_min)}
        plabel = {p.name: p.label for p in self.config.parameters}
        sobol = []
        for key, si in self.sobol.items():
            what = labels.get(key, key).replace(" (10 = not lost)", "")
            if not si.variance > 0 or not np.isfinite(si.ST).any():
                sobol.append({"key": key, "what": what, "varies": False})
                continue
            rk = si.ranking()
            j = si.names.index(rk[0][0])
            sobol.append({"key": key, "what": what, "varies": True,
                          "top": [rk[0][0], plabel.get(rk[0][0], ""), float(si.S1[j]),
                                  float(si.S1_conf[j]), rk[0][1], rk[0][2]],
                          "second": list(rk[1]) if len(rk) > 1 else None})
        return json_ready({
            "n": self.n, "n_ok": int(ok.sum()), "n_lost": int(lost.sum()),
            "nominal_min": float(self.nominal_scalars[0]), "t_max_min": float(np.max(self.times)),
            "q_lost_min": [float(v) for v in q], "p_loss_3min": list(self.p_loss_before(3.0)),
            "p_dr_level2_5min": list(self.p_level_at_least("dutch_roll", 2, 5.0)),
            "times_min": [float(self.times[0]), float(self.times[-1])], "worst": worst,
            "dutch_roll_zeta": dr, "sobol": sobol})

    def sentences(self) -> list[str]:
        """Findings in plain words, generated from the numbers (:meth:`sentence_numbers`)."""
        return sentences_from(self.sentence_numbers())

    def csv(self, kind: str) -> str:
        """CSV text of a table: "samples", "levels", "quantiles", "sobol" or "convergence"."""
        tables = {"samples": self.sample_table, "levels": self.level_table,
                  "quantiles": self.quantile_table, "sobol": self.sobol_table,
                  "convergence": lambda: self.convergence}
        if kind not in tables:
            raise ValueError(f"unknown table {kind!r}; valid: {', '.join(tables)}")
        return _csv(tables[kind]())

    def write(self, out_dir: str | Path, plots: bool = True) -> dict[str, Path]:
        """Write the CSV tables, a Markdown summary and (``plots``) the figures.

        Returns
        -------
        dict of str to Path
            What was written, by name.
        """
        from ..io.fileio import atomic_write_text

        d = Path(out_dir)
        paths: dict[str, Path] = {}
        for kind in ("samples", "levels", "quantiles", "sobol", "convergence"):
            p = d / f"uq_{kind}.csv"
            atomic_write_text(p, self.csv(kind))
            paths[kind] = p
        p = d / "uq.md"
        atomic_write_text(p, self.to_markdown())
        paths["markdown"] = p
        if plots:
            from ..plots import save_figure
            from ..plots import uq as puq

            for name, fn in (("t_loss", puq.fig_loss_time), ("levels", puq.fig_levels),
                             ("bands", puq.fig_bands), ("sobol", puq.fig_sobol),
                             ("convergence", puq.fig_convergence)):
                paths[f"fig_{name}"] = save_figure(fn(self), d / f"uq_{name}.png")
        return paths

    def to_markdown(self) -> str:
        """Markdown: the distributions, the findings and the Sobol table."""
        lines = [f"## Uncertainty of the icing answer: {self.model}", "",
                 f"{self.n} Monte Carlo aircraft (scrambled Sobol' design, seed {self.seed}, "
                 f"{self.n_base} base samples; {self.n_base * len(self.config.names)} more "
                 "for the Sobol indices), configuration "
                 f"'{self.config.name}'.", "",
                 "| parameter | distribution | meaning |", "|---|---|---|"]
        for p in self.config.parameters:
            lines.append(f"| {p.name} | {p.describe()} | {p.label} |")
        lines += ["", *[f"- {s}" for s in self.sentences()], "",
                  "| output | parameter | S1 | ± | ST | ± |", "|---|---|---:|---:|---:|---:|"]
        for r in self.sobol_table():
            lines.append(f"| {r['output']} | {r['parameter']} | {r['S1']:.3f} | "
                         f"{r['S1_conf']:.3f} | {r['ST']:.3f} | {r['ST_conf']:.3f} |")
        return "\n".join(lines) + "\n"


def _csv(rows: list[dict[str, Any]]) -> str:
    """Rows as CSV at full precision (:func:`casice.io.fileio.csv_text`; no rows: empty)."""
    return csv_text(rows) if rows else ""


# --------------------------------------------------------------------------- the study
def _base_size(n: int) -> int:
    """Sobol base samples for ``n`` Monte Carlo aircraft: the power of two >= n/2 (the
    Sobol' sequence's balance holds at powers of two)."""
    if n < 8:
        raise ValueError(f"n must be at least 8 Monte Carlo samples, got {n}")
    return 1 << max(2, math.ceil(math.log2(n / 2)))


@dataclass(frozen=True)
class SobolSweep:
    """Result of :func:`sobol_sweep`.

    Attributes
    ----------
    X : ndarray, shape (n_base (d + 2), d)
        The design in the parameters' units (blocks of A, AB_1..AB_d, B).
    Y : ndarray, shape (n_base (d + 2), n_outputs)
        The ``scalars`` of every row.
    mc_rows, mixed_rows : ndarray
        Indices of the A then B rows (the Monte Carlo sample) and of the mixed rows.
    indices : dict of str to SobolIndices
        Per output key.
    mc, mixed : SweepResult
        The two sweeps (the Monte Carlo one has the Monte Carlo kernel's extra arrays).
    """

    X: np.ndarray
    Y: np.ndarray
    mc_rows: np.ndarray
    mixed_rows: np.ndarray
    indices: dict[str, SobolIndices]
    mc: Any
    mixed: Any


def sobol_sweep(mc_kernel: Any, mixed_kernel: Any, parameters: Sequence[Parameter],
                n_base: int, seed: int, keys: Sequence[str], *, out_dir: str | Path | None = None,
                label: str = "casice sobol", **run_opts: Any) -> SobolSweep:
    """Sample, evaluate (as Dask tasks) and analyse a Sobol design: the one path of the
    uncertainty study and of its check on the Ishigami function.

    Parameters
    ----------
    mc_kernel
        Kernel of the A and B rows (the Monte Carlo sample; it may return more arrays than
        ``scalars``, e.g. the full ice-time grid).
    mixed_kernel
        Kernel of the mixed rows AB_i (``scalars`` only is enough).
    parameters
        The d independent parameters (:class:`Parameter`; their ``ppf`` maps the unit cube).
    n_base, seed
        Base samples and the seed of the scrambled Sobol' design.
    keys
        Names of the ``scalars`` columns.
    out_dir
        Run folder: ``mc`` and ``mixed`` subfolders of chunks (resumable).
    label
        Progress-bar text.
    run_opts
        :func:`casice.analysis.distributed.run_sweep` options (workers, scheduler, resume, ...).
    """
    d = len(parameters)
    nb = int(n_base)
    U = sobol_design(nb, d, seed)
    X = np.column_stack([p.ppf(U[:, j]) for j, p in enumerate(parameters)])
    blk = np.arange(nb) * (d + 2)
    mc_rows = np.concatenate([blk, blk + d + 1])  # A rows, then B rows
    mixed = np.setdiff1d(np.arange(nb * (d + 2)), mc_rows)
    sub = (lambda s: None) if out_dir is None else (lambda s: Path(out_dir) / s)
    opts = dict(run_opts)
    workers, scheduler = opts.pop("workers", None), opts.pop("scheduler", None)
    with dask_client(workers, scheduler, opts.get("connect_timeout_s", 10.0)) as client:
        where = {"workers": 0} if client is None else {"scheduler": client}
        r_mc = run_sweep(mc_kernel, [tuple(r) for r in X[mc_rows]], out_dir=sub("mc"),
                         label=f"{label}: Monte Carlo", **where, **opts)
        r_mx = run_sweep(mixed_kernel, [tuple(r) for r in X[mixed]], out_dir=sub("mixed"),
                         label=f"{label}: Sobol", **where, **opts)
    Y = np.full((nb * (d + 2), len(keys)), np.nan)
    Y[mc_rows] = r_mc.data["scalars"]
    Y[mixed] = r_mx.data["scalars"]
    names = [p.name for p in parameters]
    ind = {k: sobol_indices(Y[:, j], names, k, seed) for j, k in enumerate(keys)}
    return SobolSweep(X, Y, mc_rows, mixed, ind, r_mc, r_mx)


def run_uq(model: Any = None, n: int = 2000, *, seed: int = 0,
           config: UQConfig | str | Path = DEFAULT_CONFIG, workers: int | None = None,
           scheduler: Any = None, out_dir: str | Path | None = None, resume: bool = False,
           chunk_size: int | None = None, progress: bool = True,
           connect_timeout_s: float = 10.0,
           on_chunk: Callable[[int, int], None] | None = None) -> UQResult:
    """Monte Carlo and Sobol study of the icing model's parameter uncertainty.

    Parameters
    ----------
    model
        A :class:`~casice.analysis.distributed.ModelSpec`, a model (its spec is derived; a serial
        run
        reuses it), or None (the default model).
    n
        Monte Carlo aircraft; rounded up to twice a power of two (the design's A and B rows).
        The Sobol indices take ``n/2 * d`` more scalar-only evaluations.
    seed
        Seed of the scrambled Sobol' design (same seed: same numbers, serial or distributed).
    config
        A :class:`UQConfig` or a configuration name or file (:func:`load_uq_config`).
    workers, scheduler, out_dir, resume, chunk_size, progress, connect_timeout_s, on_chunk
        As :func:`casice.analysis.distributed.run_sweep`; ``out_dir`` gets the subfolders ``mc`` and
        ``mixed`` (one file per finished chunk each; :func:`sobol_sweep`).

    Returns
    -------
    UQResult
    """
    import time

    t0 = time.perf_counter()
    cfg = config if isinstance(config, UQConfig) else load_uq_config(config)
    spec = (model if isinstance(model, ModelSpec) else ModelSpec() if model is None
            else ModelSpec.from_model(model))
    names = cfg.names
    nb = _base_size(int(n))
    common = dict(spec=spec, names=names, ice_times_min=cfg.ice_times_min,
                  sobol_times_min=cfg.sobol_times_min, altitude_m=cfg.altitude_m,
                  speed_m_s=cfg.speed_m_s, aircraft_class=cfg.aircraft_class,
                  category=cfg.category)
    k_full = UQKernel(**common, full=True)
    k_sc = UQKernel(**common, full=False)
    keys = [k for k, _, _ in scalar_outputs(cfg.sobol_times_min)]
    sw = sobol_sweep(k_full, k_sc, cfg.parameters, nb, seed, keys, workers=workers,
                     scheduler=scheduler, out_dir=out_dir, resume=resume,
                     chunk_size=chunk_size, progress=progress,
                     connect_timeout_s=connect_timeout_s, on_chunk=on_chunk,
                     label="casice uq")
    Y, sob, r_full, r_sc = sw.Y, sw.indices, sw.mc, sw.mixed
    eng = k_full.engine()
    nom_th = eng.nominal.copy()
    nom_s, nom_g = eng.evaluate(nom_th, cfg.ice_times_min, cfg.sobol_times_min)
    res = UQResult(cfg, spec.model().describe(), int(seed), nb, sw.X[sw.mc_rows],
                   r_full.data["scalars"], r_full.data["grid"], nom_s, nom_g, sob, [],
                   {"wall_s": time.perf_counter() - t0, "full": r_full.summary(),
                    "sobol": r_sc.summary(), "workers": max(r_full.workers, r_sc.workers),
                    "chunks": {"verified": r_full.resumed_chunks + r_sc.resumed_chunks,
                               "recomputed": r_full.recomputed_chunks + r_sc.recomputed_chunks,
                               "computed": (r_full.computed_chunks + r_sc.computed_chunks
                                            - r_full.recomputed_chunks
                                            - r_sc.recomputed_chunks)}})
    conv = _convergence(res, Y, names, keys, seed)
    from dataclasses import replace

    return replace(res, convergence=conv)


def _convergence(res: UQResult, Y: np.ndarray, names: Sequence[str], keys: Sequence[str],
                 seed: int) -> list[dict[str, Any]]:
    """Each estimate on the nested designs of the first m base samples (m = nb/8 ... nb)."""
    nb, d = res.n_base, len(names)
    sizes = sorted({m for m in (nb // 8, nb // 4, nb // 2, nb) if m >= 4})
    rows: list[dict[str, Any]] = []
    for m in sizes:
        sel = np.concatenate([np.arange(m), nb + np.arange(m)])  # A and B rows of the first m
        part = UQResult(res.config, res.model, res.seed, m, res.theta[sel], res.scalars[sel],
                        res.grid[sel], res.nominal_scalars, res.nominal_grid, {}, [])
        for est, (p, lo, hi) in part.headline().items():
            rows.append({"n_base": m, "n_aircraft": 2 * m, "estimate": est, "parameter": "",
                         "value": p, "ci_low": lo, "ci_high": hi})
        for j, k in enumerate(keys):
            s = sobol_indices(Y[: m * (d + 2), j], names, k, seed)
            for i, nm in enumerate(names):
                for which in ("S1", "ST"):
                    v = float(getattr(s, which)[i])
                    c = float(getattr(s, f"{which}_conf")[i])
                    rows.append({"n_base": m, "n_aircraft": 2 * m, "estimate": f"{which}:{k}",
                                 "parameter": nm, "value": v, "ci_low": v - c,
                                 "ci_high": v + c})
    return rows


# --------------------------------------------------------------------------- report
def _nan(v: float | None) -> float:
    """A JSON number back to a float (null, a non-finite value, as NaN)."""
    return math.nan if v is None else float(v)


def sentences_from(numbers: dict[str, Any]) -> list[str]:
    """The study's findings from :meth:`UQResult.sentence_numbers` (a pure function of the
    numbers: :func:`casice.report.prose.uncertainty` regenerates them to check the text)."""
    d = numbers
    out = []
    lost = d["n_lost"] > 0
    q = d["q_lost_min"]
    nom, tmax = d["nominal_min"], d["t_max_min"]
    out.append(
        f"Over {d['n']} sampled icing models, level flight at the reference condition is "
        f"lost in {100 * d['n_lost'] / max(d['n_ok'], 1):.0f} % (nominal model: "
        + (f"{nom:.2f} min" if nom < tmax else "not lost") + ")"
        + (f"; where it is lost, after {q[1]:.2f} min (median; 90 % between {q[0]:.2f} "
           f"and {q[2]:.2f} min)." if lost else "."))
    p, lo, hi = d["p_loss_3min"]
    out.append(f"P(level flight lost before 3 min) = {p:.3f} (95 % interval {lo:.3f}-"
               f"{hi:.3f}).")
    p, lo, hi = d["p_dr_level2_5min"]
    out.append(f"P(Dutch roll at Level 2 or worse at 5 min) = {p:.3f} (95 % interval "
               f"{lo:.3f}-{hi:.3f}).")
    worst = [f"{w['mode'].replace('_', ' ')} {w['p']:.3f}"
             + (f" (at {w['t_min']:g} min)" if w["p"] > 0 else "") for w in d["worst"]]
    t0, t1 = d["times_min"]
    out.append(f"Largest P(Level 2 or worse) over the ice times {t0:g}-{t1:g} min: "
               + ", ".join(worst) + ".")
    dr = d["dutch_roll_zeta"]
    if dr is not None:
        out.append(f"Dutch-roll damping ratio at {dr['t_min']:g} min: 5th percentile "
                   f"{dr['q05']:.3f}, lowest {dr['min']:.3f} (nominal {dr['nominal']:.3f}).")
    for e in d["sobol"]:
        what, key = e["what"], e["key"]
        if not e["varies"]:
            out.append(f"{what} ({key}): does not vary over the sample (no sensitivity "
                       "indices).")
            continue
        name, label, *vals = e["top"]
        s1, s1c, st, stc = (_nan(v) for v in vals)
        second = ""
        if e["second"] is not None:
            n2, st2, st2c = e["second"][0], _nan(e["second"][1]), _nan(e["second"][2])
            second = f"; next {n2} (ST = {st2:.2f} +/- {st2c:.2f})"
            if st - stc <= st2 + st2c:
                second += ", not separated from the first at this sample size"
        out.append(f"{what} ({key}): largest total index {name} ({label}; S1 = {s1:.2f} +/- "
                   f"{s1c:.2f}, ST = {st:.2f} +/- {stc:.2f}){second}.")
    return out


@dataclass(frozen=True)
class UQSection:
    """What the report shows of an uncertainty study.

    Attributes
    ----------
    title : str
    sentences : tuple of str
        Findings generated from the numbers.
    figures : dict of str to Path
        Figure name -> PNG file.
    tables : dict of str to Path
        Table name -> CSV file.
    markdown : str
        The study's Markdown summary.
    result : UQResult
    """

    title: str
    sentences: tuple[str, ...]
    figures: dict[str, Path]
    tables: dict[str, Path]
    markdown: str
    result: UQResult


def report_section(model: Any = None, quick: bool = True, out_dir: str | Path | None = None,
                   *, n: int | None = None, seed: int = 0, workers: int | None = 0,
                   scheduler: Any = None) -> UQSection:
    """Run an uncertainty study for the report and write its figures and tables.

    Parameters
    ----------
    model
        The model (or a :class:`~casice.analysis.distributed.ModelSpec`); default the default model.
    quick
        A small study (64 aircraft, ice times every minute; 10-15 s on one core) instead
        of 2000 aircraft every 0.5 min.
    out_dir
        Where the PNG and CSV files go (default a temporary folder).
    n, seed
        Monte Carlo aircraft (default 64 quick, 2000 otherwise) and the design's seed.
    workers, scheduler
        As :func:`run_uq`; default serial in this process (Dask not needed).

    Returns
    -------
    UQSection
    """
    import tempfile

    cfg = load_uq_config(DEFAULT_CONFIG)
    if quick:
        cfg = cfg.with_grid(np.arange(0.0, cfg.ice_times_min[-1] + 1e-9, 1.0))
    res = run_uq(model, n or (64 if quick else 2000), seed=seed, config=cfg, workers=workers,
                 scheduler=scheduler, progress=False)
    d = Path(out_dir) if out_dir is not None else Path(tempfile.mkdtemp(prefix="casice-uq-"))
    paths = res.write(d)
    figs = {k[4:]: v for k, v in paths.items() if k.startswith("fig_")}
    tabs = {k: v for k, v in paths.items() if not k.startswith("fig_") and k != "markdown"}
    return UQSection("Uncertainty of the icing answer", tuple(res.sentences()), figs, tabs,
                     res.to_markdown(), res)
