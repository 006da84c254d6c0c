"""Attribution: which icing channel moves which mode, by exact sensitivities and finite changes.

For one ice time the change of every eigenvalue and modal parameter from clean to iced is split
over the icing channels (lift, drag, moment, lateral, controls;
:data:`casice.model.icing.CHANNEL_OF`)
in two ways:

(a) **first order**: the exact derivatives dλ/ds_i of every eigenvalue to every icing factor
    of :attr:`casice.model.symbolic_model.Model.f_blend` (``k = k_clean + s_i (k_i − k_clean)``),
    ``dλ = wᴴ (dA/ds_i) v / (wᴴ v)`` with the left and right eigenvectors of the decoupled 4x4
    blocks and the TOTAL derivative of A: the trim point moves with s (implicit-function
    theorem on the square trim equations, ``dz*/ds = −(∂g/∂z)⁻¹ ∂g/∂s``) and
    ``dA/ds = ∂A/∂s + ∂A/∂z · dz*/ds``, all by CasADi AD. The derivatives are mapped to the
    modal parameters analytically and summed per channel. They are evaluated at the midpoint
    ``s = 1/2`` (default: the one-point midpoint rule of the path integral
    ``Δq = ∫₀¹ ∇q(t·1)·1 dt``, exact for quadratic dependence, so the split is a second-order
    accurate Aumann–Shapley split) and also at the clean point ``s = 0`` (the classical
    first-order prediction), so that both can be compared.
(b) **finite changes**: one channel at a time on (that channel's factors at s = 1, the rest 0),
    re-trimmed, and the interaction remainder = all-on change − Σ one-at-a-time changes.

Every variant (clean, each channel, all, the evaluation points) is trimmed wings level at the
same speed, altitude and flight-path angle γ: γ = 0 where the all-iced aircraft can fly level
within the throttle limit, otherwise the γ at which the all-iced aircraft trims with the
throttle at its upper limit (a full-throttle descent; solved here, exactly, with γ an unknown).
The partial-ice variants may then need a throttle outside its limits; it is left free and
reported.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ..hq.grading import Mode, lateral_modes, longitudinal_modes, n_alpha_g_per_rad
from ..io.fileio import csv_text
from ..model.atmosphere import G0_M_S2
from ..model.icing import CHANNEL_OF, CHANNELS
from ..model.symbolic_model import Model
from ..trimming.api import TrimError

__all__ = [
    "CHANNELS",
    "DEFAULT_ICE_TIMES_MIN",
    "EIGENVALUE_QUANTITIES",
    "EVALUATION_POINTS",
    "MODES",
    "PLOT_QUANTITIES",
    "QUANTITIES",
    "AttributionResult",
    "AttributionStudy",
    "Attributor",
    "Quantity",
    "Sensitivity",
    "Variant",
    "attribute",
]

#: Ice times of the default study [min].
DEFAULT_ICE_TIMES_MIN: tuple[float, ...] = (1.0, 3.0, 5.0)
#: Modes whose eigenvalues are attributed (oscillatory: the Im > 0 root; the conjugate follows).
MODES: tuple[str, ...] = ("short_period", "phugoid", "dutch_roll", "roll", "spiral")
#: Where the first-order sensitivities are evaluated: name -> s (all factors equal).
EVALUATION_POINTS: dict[str, float] = {"midpoint": 0.5, "clean": 0.0}

_LN2 = math.log(2.0)
_W_NAMES = ("alpha", "theta", "de", "thr", "gamma")  # trim variables; z = the first four
_LON = (0, 1, 4, 7)  # V, alpha, q, theta
_LAT = (2, 3, 5, 6)  # beta, p, r, phi


@dataclass(frozen=True)
class Quantity:
    """One attributed scalar: an eigenvalue part or a modal parameter.

    Attributes
    ----------
    key : str
        "mode.parameter", the parameter named with its unit ("short_period.wn_rad_s").
    mode : str
        One of :data:`MODES`.
    label : str
        Plain words.
    unit : str
        Unit of the value and of its change.
    """

    key: str
    mode: str
    label: str
    unit: str


#: Every attributed quantity: eigenvalue real and imaginary parts, then the modal parameters.
QUANTITIES: tuple[Quantity, ...] = (
    Quantity("short_period.real_1_s", "short_period", "short-period eigenvalue, real part", "1/s"),
    Quantity("short_period.imag_rad_s", "short_period", "short-period eigenvalue, imaginary part",
             "rad/s"),
    Quantity("short_period.wn_rad_s", "short_period", "short-period natural frequency", "rad/s"),
    Quantity("short_period.zeta", "short_period", "short-period damping ratio", "-"),
    Quantity("short_period.n_alpha_g_per_rad", "short_period", "load-factor sensitivity n/alpha",
             "g/rad"),
    Quantity("short_period.cap", "short_period", "control anticipation parameter CAP",
             "(rad/s)^2/(g/rad)"),
    Quantity("phugoid.real_1_s", "phugoid", "phugoid eigenvalue, real part", "1/s"),
    Quantity("phugoid.imag_rad_s", "phugoid", "phugoid eigenvalue, imaginary part", "rad/s"),
    Quantity("phugoid.wn_rad_s", "phugoid", "phugoid natural frequency", "rad/s"),
    Quantity("phugoid.zeta", "phugoid", "phugoid damping ratio", "-"),
    Quantity("dutch_roll.real_1_s", "dutch_roll", "Dutch-roll eigenvalue, real part", "1/s"),
    Quantity("dutch_roll.imag_rad_s", "dutch_roll", "Dutch-roll eigenvalue, imaginary part",
             "rad/s"),
    Quantity("dutch_roll.wn_rad_s", "dutch_roll", "Dutch-roll natural frequency", "rad/s"),
    Quantity("dutch_roll.zeta", "dutch_roll", "Dutch-roll damping ratio", "-"),
    Quantity("roll.real_1_s", "roll", "roll eigenvalue", "1/s"),
    Quantity("roll.tau_s", "roll", "roll time constant", "s"),
    Quantity("spiral.real_1_s", "spiral", "spiral eigenvalue (positive: divergent)", "1/s"),
    Quantity("spiral.tau_s", "spiral", "spiral time constant -1/lambda (negative: divergent)",
             "s"),
    Quantity("spiral.t_double_s", "spiral", "spiral time to double (divergent spiral)", "s"),
)
_Q = {q.key: q for q in QUANTITIES}
#: Quantities of the figure, one panel each.
PLOT_QUANTITIES: tuple[str, ...] = (
    "short_period.wn_rad_s", "short_period.zeta", "short_period.cap",
    "phugoid.wn_rad_s", "phugoid.zeta", "dutch_roll.wn_rad_s", "dutch_roll.zeta",
    "roll.tau_s", "spiral.real_1_s",
)  # fmt: skip
#: The eigenvalue parts (real and imaginary) among :data:`QUANTITIES`.
EIGENVALUE_QUANTITIES: tuple[str, ...] = tuple(q.key for q in QUANTITIES
                                               if q.key.endswith((".real_1_s", ".imag_rad_s")))


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class Variant:
    """One trimmed and linearized variant of the aircraft (a blend vector s).

    Attributes
    ----------
    name : str
        "clean", "iced", a channel name, or an evaluation point ("midpoint").
    s : ndarray
        Blend vector, order ``factor_names`` of the result.
    alpha_rad, theta_rad, elevator_rad : float
        Trim angle of attack, pitch angle and (mean) elevator [rad].
    throttle : float
        Trim throttle (both engines) [-]; may lie outside its limits for a partial-ice variant.
    values : dict of str to float
        Value of every :data:`QUANTITIES` key (NaN where undefined, e.g. a convergent spiral's
        time to double).
    modes : dict of str to Mode
        The identified modes (:func:`casice.hq.grading.longitudinal_modes`,
        :func:`casice.hq.grading.lateral_modes`).
    notes : tuple of str
        Limits the trim exceeds, doubtful mode identification.
    """

    name: str
    s: np.ndarray
    alpha_rad: float
    theta_rad: float
    elevator_rad: float
    throttle: float
    values: dict[str, float]
    modes: dict[str, Mode] = field(repr=False)
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (trim in degrees, values by quantity key)."""
        return {"name": self.name, "alpha_deg": math.degrees(self.alpha_rad),
                "theta_deg": math.degrees(self.theta_rad),
                "elevator_deg": math.degrees(self.elevator_rad), "throttle": self.throttle,
                "values": dict(self.values), "notes": list(self.notes)}


@dataclass(frozen=True)
class Sensitivity:
    """Exact first-order sensitivities to every icing factor at one blend point.

    Attributes
    ----------
    at : str
        "midpoint" (s = 1/2) or "clean" (s = 0); see :data:`EVALUATION_POINTS`.
    point : Variant
        The variant where they are evaluated.
    eigenvalues : dict of str to ndarray
        Mode -> complex dλ/ds_i [1/s] per factor (the Im > 0 root of a pair), with the trim shift.
    eigenvalues_frozen_trim : dict of str to ndarray
        The same without the trim shift (∂A/∂s only), for comparison.
    trim : ndarray, shape (4, n_factors)
        dz*/ds: derivative of the trim (alpha [rad], theta [rad], elevator [rad], throttle [-]).
    by_factor : dict of str to ndarray
        Quantity key -> dq/ds_i per factor, in the quantity's unit.
    """

    at: str
    point: Variant
    eigenvalues: dict[str, np.ndarray]
    eigenvalues_frozen_trim: dict[str, np.ndarray]
    trim: np.ndarray
    by_factor: dict[str, np.ndarray]


@dataclass(frozen=True)
class AttributionResult:
    """Attribution of the clean-to-iced change of the modes at one ice time.

    Attributes
    ----------
    t_ice_min : float
        Ice time [min].
    altitude_m, speed_m_s, mass_kg : float
        Flight condition shared by every variant [m], [m/s], [kg].
    gamma_rad : float
        Flight-path angle shared by every variant [rad].
    flight_condition : str
        "level" (the iced aircraft flies level), "full-throttle descent" (it cannot: γ is where
        it trims at full throttle) or "given" (γ chosen by the caller).
    factor_names, factor_channels : tuple of str
        The icing factors and the channel of each.
    clean, iced : Variant
        s = 0 and s = 1.
    single : dict of str to Variant
        Channel -> the variant with only that channel iced.
    sensitivities : dict of str to Sensitivity
        Evaluation point name -> sensitivities (keys of :data:`EVALUATION_POINTS`).
    primary : str
        The evaluation point the tables and figure use by default ("midpoint").
    """

    t_ice_min: float
    altitude_m: float
    speed_m_s: float
    mass_kg: float
    gamma_rad: float
    flight_condition: str
    factor_names: tuple[str, ...]
    factor_channels: tuple[str, ...]
    clean: Variant
    iced: Variant
    single: dict[str, Variant]
    sensitivities: dict[str, Sensitivity]
    primary: str = "midpoint"

    @property
    def channels(self) -> tuple[str, ...]:
        """The channels, in :data:`casice.model.icing.CHANNELS` order."""
        return CHANNELS

    def _q(self, key: str) -> Quantity:
        if key not in _Q:
            raise KeyError(f"unknown quantity {key!r}; valid: {', '.join(_Q)}")
        return _Q[key]

    def _sens(self, at: str | None) -> Sensitivity:
        at = at or self.primary
        if at not in self.sensitivities:
            raise KeyError(f"no sensitivities at {at!r}; have {', '.join(self.sensitivities)}")
        return self.sensitivities[at]

    def actual(self, key: str) -> float:
        """Change iced − clean of a quantity (its unit)."""
        self._q(key)
        return self.iced.values[key] - self.clean.values[key]

    def first_order_factors(self, key: str, at: str | None = None) -> dict[str, float]:
        """First-order change per factor, dq/ds_i × 1 (its unit)."""
        self._q(key)
        d = self._sens(at).by_factor[key]
        return dict(zip(self.factor_names, map(float, d), strict=True))

    def first_order(self, key: str, at: str | None = None) -> dict[str, float]:
        """First-order change per channel: the sum of its factors' (its unit)."""
        per = self.first_order_factors(key, at)
        out = dict.fromkeys(CHANNELS, 0.0)
        for f, ch in zip(self.factor_names, self.factor_channels, strict=True):
            out[ch] += per[f]
        return out

    def first_order_total(self, key: str, at: str | None = None) -> float:
        """Sum of the first-order changes over every factor (its unit)."""
        return float(sum(self.first_order_factors(key, at).values()))

    def first_order_error(self, key: str, at: str | None = None) -> float:
        """Relative error of the first-order sum, (sum − actual)/|actual| (NaN if no change)."""
        a = self.actual(key)
        return (self.first_order_total(key, at) - a) / abs(a) if a != 0 else math.nan

    def eigenvalue_agreement(self, at: str | None = None, floor_rel: float = 1e-4
                             ) -> dict[str, float]:
        """Error of the first-order sum for every eigenvalue part (:data:`EIGENVALUE_QUANTITIES`).

        ``|Σ first order − actual| / max(|actual|, floor_rel |λ_clean|)``: relative to the actual
        change, except that a change smaller than ``floor_rel`` times the clean eigenvalue's
        modulus counts as negligible and is compared with that floor instead.
        """
        out = {}
        for key in EIGENVALUE_QUANTITIES:
            mode = _Q[key].mode
            lam = abs(complex(self.clean.values[f"{mode}.real_1_s"],
                              self.clean.values.get(f"{mode}.imag_rad_s", 0.0)
                              if f"{mode}.imag_rad_s" in _Q else 0.0))
            a = self.actual(key)
            out[key] = abs(self.first_order_total(key, at) - a) / max(abs(a), floor_rel * lam)
        return out

    @property
    def warnings(self) -> tuple[str, ...]:
        """Caveats: a real root that changes sign (its time constant passes through infinity),
        variants trimmed outside a limit."""
        out = []
        for mode in ("roll", "spiral"):
            a, b = self.clean.values[f"{mode}.real_1_s"], self.iced.values[f"{mode}.real_1_s"]
            if a * b < 0:
                out.append(f"the {mode} root changes sign between clean ({a:+.4g} /s) and iced "
                           f"({b:+.4g} /s): its time constant passes through infinity, so only "
                           "the eigenvalue's attribution is meaningful")
        out += [f"{v.name}: {n}" for v in (self.clean, *self.single.values(), self.iced)
                for n in v.notes]
        return tuple(out)

    def one_at_a_time(self, key: str) -> dict[str, float]:
        """Finite change per channel: that channel alone iced, re-trimmed, minus clean."""
        self._q(key)
        c = self.clean.values[key]
        return {ch: self.single[ch].values[key] - c for ch in CHANNELS}

    def interaction(self, key: str) -> float:
        """Interaction remainder: actual change − Σ one-at-a-time changes (its unit)."""
        return self.actual(key) - float(sum(self.one_at_a_time(key).values()))

    # -- output ------------------------------------------------------------------------------
    def describe_condition(self) -> str:
        """One line: ice time and the shared flight condition."""
        how = {"level": "level: the iced aircraft trims level",
               "full-throttle descent": "the iced aircraft's full-throttle descent: no level "
                                        "trim within the throttle limit",
               "given": "flight-path angle given"}[self.flight_condition]
        return (f"t_ice = {self.t_ice_min:g} min: every variant trimmed wings level at "
                f"{self.speed_m_s:g} m/s, {self.altitude_m:g} m, gamma = "
                f"{math.degrees(self.gamma_rad):+.3f} deg ({how})")

    def rows(self) -> list[dict[str, Any]]:
        """One record per quantity: values, actual change and both attributions."""
        out = []
        for q in QUANTITIES:
            r: dict[str, Any] = {
                "t_ice_min": self.t_ice_min, "gamma_deg": math.degrees(self.gamma_rad),
                "flight_condition": self.flight_condition, "quantity": q.key, "mode": q.mode,
                "unit": q.unit, "clean": self.clean.values[q.key],
                "iced": self.iced.values[q.key], "actual_change": self.actual(q.key)}
            for at in self.sensitivities:
                fo = self.first_order(q.key, at)
                for ch in CHANNELS:
                    r[f"first_order_{at}.{ch}"] = fo[ch]
                r[f"first_order_{at}.sum"] = self.first_order_total(q.key, at)
                r[f"first_order_{at}.relative_error"] = self.first_order_error(q.key, at)
            oat = self.one_at_a_time(q.key)
            for ch in CHANNELS:
                r[f"one_at_a_time.{ch}"] = oat[ch]
            r["interaction"] = self.interaction(q.key)
            out.append(r)
        return out

    def factor_rows(self) -> list[dict[str, Any]]:
        """One record per (quantity, factor, evaluation point): dq/ds_i."""
        out = []
        for q in QUANTITIES:
            for at in self.sensitivities:
                for f, v in self.first_order_factors(q.key, at).items():
                    out.append({"t_ice_min": self.t_ice_min, "quantity": q.key, "unit": q.unit,
                                "factor": f, "channel": CHANNEL_OF[f], "at": at,
                                "first_order_change": v})
        return out

    def to_csv(self, kind: str = "channels") -> str:
        """CSV of :meth:`rows` (``kind="channels"``) or :meth:`factor_rows` ("factors")."""
        _check_kind(kind)
        return _csv(self.rows() if kind == "channels" else self.factor_rows())

    def to_markdown(self) -> str:
        """Markdown: the condition, then first-order and one-at-a-time tables per channel."""
        at = self.primary
        others = [a for a in self.sensitivities if a != at]
        chs = " | ".join(CHANNELS)
        lines = [f"### {self.describe_condition()}", ""]
        thr = ", ".join(f"{v.name} {v.throttle:.3f}" for v in
                        (self.clean, *self.single.values(), self.iced))
        lines += [f"Trim throttle: {thr}.", ""]
        if self.warnings:
            lines += ["Notes: " + "; ".join(self.warnings) + ".", ""]
        agree = ", ".join(f"{max(self.eigenvalue_agreement(a).values()) * 100:.2g} % with the "
                          f"sensitivities at s = {EVALUATION_POINTS[a]:g} ({a})"
                          for a in self.sensitivities)
        lines += [f"First-order agreement (worst eigenvalue real or imaginary part, Σ first "
                  f"order vs actual change): {agree}.", ""]
        s_at = EVALUATION_POINTS[at]
        lines += [f"First order (exact dq/ds with the trim shift, at s = {s_at:g}), per channel; "
                  "the sum vs the actual change" + (f" (and the sum at the {others[0]} point)"
                                                    if others else "") + ":", "",
                  f"| quantity | unit | clean | iced | actual | {chs} | sum | error |"
                  + (f" sum ({others[0]}) | error |" if others else ""),
                  "|---|---|" + "---:|" * (8 + len(CHANNELS) - 3 + (2 if others else 0))]
        for q in QUANTITIES:
            fo = self.first_order(q.key, at)
            row = (f"| {q.key} | {q.unit} | {_g(self.clean.values[q.key])} | "
                   f"{_g(self.iced.values[q.key])} | {_g(self.actual(q.key), True)} | "
                   + " | ".join(_g(fo[c], True) for c in CHANNELS)
                   + f" | {_g(self.first_order_total(q.key, at), True)} | "
                   f"{_pct(self.first_order_error(q.key, at))} |")
            if others:
                row += (f" {_g(self.first_order_total(q.key, others[0]), True)} | "
                        f"{_pct(self.first_order_error(q.key, others[0]))} |")
            lines.append(row)
        lines += ["", "Finite changes, one channel at a time (re-trimmed), and the interaction "
                      "remainder (actual − Σ one at a time):", "",
                  f"| quantity | unit | actual | {chs} | interaction |",
                  "|---|---|" + "---:|" * (2 + len(CHANNELS))]
        for q in QUANTITIES:
            oat = self.one_at_a_time(q.key)
            lines.append(f"| {q.key} | {q.unit} | {_g(self.actual(q.key), True)} | "
                         + " | ".join(_g(oat[c], True) for c in CHANNELS)
                         + f" | {_g(self.interaction(q.key), True)} |")
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready record: condition, variants, per-channel and per-factor attributions."""
        quantities = {}
        for q in QUANTITIES:
            quantities[q.key] = {
                "mode": q.mode, "unit": q.unit, "label": q.label,
                "clean": self.clean.values[q.key], "iced": self.iced.values[q.key],
                "actual_change": self.actual(q.key),
                "first_order": {at: {"by_channel": self.first_order(q.key, at),
                                     "by_factor": self.first_order_factors(q.key, at),
                                     "sum": self.first_order_total(q.key, at),
                                     "relative_error": self.first_order_error(q.key, at)}
                                for at in self.sensitivities},
                "one_at_a_time": self.one_at_a_time(q.key),
                "interaction": self.interaction(q.key)}
        eig = {at: {m: [[complex(v).real, complex(v).imag] for v in d]
                    for m, d in sens.eigenvalues.items()}
               for at, sens in self.sensitivities.items()}
        return {"t_ice_min": self.t_ice_min, "altitude_m": self.altitude_m,
                "speed_m_s": self.speed_m_s, "mass_kg": self.mass_kg,
                "gamma_deg": math.degrees(self.gamma_rad),
                "flight_condition": self.flight_condition, "primary": self.primary,
                "factors": dict(zip(self.factor_names, self.factor_channels, strict=True)),
                "variants": {v.name: v.to_dict() for v in
                             (self.clean, *self.single.values(), self.iced)},
                "eigenvalue_sensitivities": eig, "quantities": quantities,
                "eigenvalue_agreement": {at: self.eigenvalue_agreement(at)
                                         for at in self.sensitivities},
                "warnings": list(self.warnings)}


@dataclass(frozen=True)
class AttributionStudy:
    """Attribution results at several ice times.

    Attributes
    ----------
    results : tuple of AttributionResult
        In the order of the ice times.
    aircraft : str
        The model's description.
    """

    results: tuple[AttributionResult, ...]
    aircraft: str

    def to_csv(self, kind: str = "channels") -> str:
        """CSV of every result (one header): ``kind`` "channels" or "factors"."""
        _check_kind(kind)
        rows: list[dict[str, Any]] = []
        for r in self.results:
            rows += r.rows() if kind == "channels" else r.factor_rows()
        return _csv(rows)

    def to_markdown(self) -> str:
        """Markdown: the model, then one section per ice time."""
        head = [f"## Icing attribution: {self.aircraft}", ""]
        return "\n".join(head) + "\n" + "\n".join(r.to_markdown() for r in self.results)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the model and one record per ice time."""
        return {"aircraft": self.aircraft, "results": [r.to_dict() for r in self.results]}


def _check_kind(kind: str) -> None:
    if kind not in ("channels", "factors"):
        raise ValueError(f"CSV kind must be 'channels' or 'factors', got {kind!r}")


def _csv(rows: list[dict[str, Any]]) -> str:
    """Rows as CSV at full precision (:func:`casice.io.fileio.csv_text`; no rows: empty)."""
    return csv_text(rows) if rows else ""


def _g(v: float, signed: bool = False) -> str:
    if not math.isfinite(v):
        return "–"
    return format(v, "+.4g" if signed else ".5g")


def _pct(v: float) -> str:
    return "–" if not math.isfinite(v) else f"{100 * v:+.2f} %"


# --------------------------------------------------------------------------- engine
class Attributor:
    """Trim, linearization and exact sensitivities of one model's blended dynamics.

    Parameters
    ----------
    model
        The casice model (its :attr:`~casice.model.symbolic_model.Model.f_blend` is used).
    altitude_m, speed_m_s
        Flight condition [m], [m/s]; default the aircraft's reference (4450 m, 125 m/s).
    mass_kg
        Mass [kg]; default the aircraft file's.

    Notes
    -----
    The trim is the square system ``g(z, s) = (V̇, α̇, q̇, ḣ − V sin γ) = 0`` in
    ``z = (alpha, theta, elevator, throttle)`` for wings-level flight (beta, p, q, r, phi,
    aileron and rudder are 0 by symmetry; the remaining equations then hold identically,
    which :meth:`trim` checks), solved by Newton's method on the exact Jacobian. For the
    full-throttle descent the throttle is fixed and γ is the fourth unknown instead.
    """

    def __init__(self, model: Model, altitude_m: float | None = None,
                 speed_m_s: float | None = None, mass_kg: float | None = None):
        ref = model.aircraft.reference
        self.model = model
        self.altitude_m = float(altitude_m if altitude_m is not None else ref.get("h_m", 4450.0))
        self.speed_m_s = float(speed_m_s if speed_m_s is not None else ref.get("V_m_s", 125.0))
        self.mass_kg = float(mass_kg if mass_kg is not None else model.aircraft.mass_kg)
        if not self.speed_m_s > 0:
            raise ValueError(f"speed must be positive, got {self.speed_m_s!r} m/s")
        if not self.mass_kg > 0:
            raise ValueError(f"mass must be positive, got {self.mass_kg!r} kg")
        self.factor_names = model.factor_names
        self.factor_channels = tuple(CHANNEL_OF[f] for f in self.factor_names)
        n = len(self.factor_names)
        self.thr_lo, self.thr_hi = (float(v[5]) for v in model.input_bounds())
        ulo, uhi = model.input_bounds()
        self._de_lim = (float(ulo[0]), float(uhi[0]))
        w, s, t = ca.SX.sym("w", 5), ca.SX.sym("s", n), ca.SX.sym("t_ice")
        alpha, theta, de, thr, gamma = ca.vertsplit(w)
        V, h = self.speed_m_s, self.altitude_m
        zero = ca.SX(0)
        x = ca.vertcat(V, alpha, zero, zero, zero, zero, zero, theta, zero, zero, zero, h)
        u = ca.vertcat(de, de, zero, zero, zero, thr, thr)
        band = model.default_params[2:5]
        p = ca.vertcat(t, self.mass_kg, *map(float, band))
        xs = ca.SX.sym("x", 12)
        xd_x = model.f_blend(xs, u, p, s)
        A = ca.jacobian(xd_x, xs)
        A = ca.substitute(A, xs, x)
        xd = model.f_blend(x, u, p, s)
        g = ca.vertcat(xd[0], xd[1], xd[4], xd[11] - V * ca.sin(gamma))
        blocks = ca.vertcat(ca.vec(A[list(_LON), list(_LON)]), ca.vec(A[list(_LAT), list(_LAT)]))
        CL = model.aero_blend(x, u, p, s, 0.0, 0.0)[0]
        cla = ca.jacobian(CL, alpha)
        rest = ca.norm_inf(xd[:8])
        self._fg = ca.Function("attribution_trim", [w, s, t],
                               [g, ca.jacobian(g, w), rest], {"cse": True})
        self._fa = ca.Function(
            "attribution_linear", [w, s, t],
            [ca.jacobian(g, w), ca.jacobian(g, s), blocks, ca.jacobian(blocks, w),
             ca.jacobian(blocks, s), cla, ca.jacobian(cla, w), ca.jacobian(cla, s)],
            {"cse": True})
        self.qbar_Pa = model.outputs(model.x(V=V, h=h), model.u(), model.p())["qbar_Pa"]

    # -- trim --------------------------------------------------------------------------------
    def _guess(self, gamma: float) -> np.ndarray:
        ac = self.model.aircraft
        CL = self.mass_kg * G0_M_S2 / (self.qbar_Pa * ac.S_m2)
        a = ac.alpha0_rad + CL / ac.CLa
        return np.array([a, a + gamma, 0.0, 0.5, gamma])

    def _newton(self, w0: np.ndarray, s: np.ndarray, t: float, free: Sequence[int],
                what: str) -> np.ndarray:
        w = np.array(w0, float)
        free = list(free)
        for _ in range(60):
            g, J, _ = self._fg(w, s, t)
            g = np.asarray(g).ravel()
            r0 = np.linalg.norm(g)
            if r0 < 1e-14:
                break
            step = np.linalg.solve(np.asarray(J)[:, free], -g)
            lam = 1.0
            while lam > 1e-4:  # backtracking: accept the first step that lowers the residual
                wn = w.copy()
                wn[free] += lam * step
                if np.linalg.norm(np.asarray(self._fg(wn, s, t)[0]).ravel()) < r0:
                    break
                lam *= 0.5
            else:
                break  # no decrease: converged to rounding (or stuck; judged below)
            w = wn
        g, _, rest = self._fg(w, s, t)
        res = float(np.linalg.norm(np.asarray(g).ravel()))
        if not res < 1e-9 or not float(rest) < 1e-9:
            raise TrimError(f"no wings-level trim of {what}: residual {max(res, float(rest)):.3g}"
                            " after 60 Newton steps")
        return w

    def trim(self, t_ice_min: float, s: Any, gamma_rad: float,
             warm_start: np.ndarray | None = None, what: str = "the variant") -> np.ndarray:
        """Wings-level trim at a blend vector and flight-path angle, throttle free.

        Parameters
        ----------
        t_ice_min
            Ice time [min].
        s
            Blend vector (order :attr:`factor_names`).
        gamma_rad
            Flight-path angle [rad].
        warm_start
            A neighbouring solution ``w``.
        what
            Name used in the error message.

        Returns
        -------
        ndarray
            ``w = (alpha [rad], theta [rad], elevator [rad], throttle [-], gamma [rad])``.

        Raises
        ------
        TrimError
            Newton's method did not reach a residual of 1e-9.
        """
        self._check_t(t_ice_min)
        w0 = self._guess(gamma_rad) if warm_start is None else np.array(warm_start, float)
        w0[4] = gamma_rad
        return self._newton(w0, self._s(s), t_ice_min, (0, 1, 2, 3), what)

    def full_throttle_gamma(self, t_ice_min: float, s: Any,
                            warm_start: np.ndarray | None = None) -> np.ndarray:
        """Wings-level trim with the throttle at its upper limit and γ free.

        Returns ``w`` as :meth:`trim` (``w[4]`` is the flight-path angle [rad]).
        """
        self._check_t(t_ice_min)
        w0 = self._guess(0.0) if warm_start is None else np.array(warm_start, float)
        w0[3] = self.thr_hi
        return self._newton(w0, self._s(s), t_ice_min, (0, 1, 2, 4),
                            f"the iced aircraft at full throttle (t_ice = {t_ice_min:g} min)")

    def flight_path(self, t_ice_min: float) -> tuple[float, str, np.ndarray]:
        """The shared flight-path angle at an ice time.

        Returns
        -------
        (gamma_rad, condition, w_iced)
            0 and "level" if the all-iced aircraft trims level within the throttle limit,
            otherwise its full-throttle γ [rad] and "full-throttle descent"; and its trim ``w``.
        """
        ones = np.ones(len(self.factor_names))
        w = self.trim(t_ice_min, ones, 0.0, what=f"the iced aircraft at t_ice = {t_ice_min:g} min")
        if w[3] <= self.thr_hi:
            return 0.0, "level", w
        w = self.full_throttle_gamma(t_ice_min, ones, w)
        return float(w[4]), "full-throttle descent", w

    def _s(self, s: Any) -> np.ndarray:
        a = np.asarray(s, float).ravel()
        if a.size == 1:
            a = np.full(len(self.factor_names), float(a[0]))
        if a.size != len(self.factor_names):
            raise ValueError(f"blend vector has {a.size} entries; the model has "
                             f"{len(self.factor_names)} factors ({', '.join(self.factor_names)})")
        return a

    def _check_t(self, t: float) -> None:
        if not (isinstance(t, (int, float)) and 0.0 <= t <= self.model.t_model_max_min):
            raise ValueError(f"ice time t_ice_min = {t!r} is outside the model range "
                             f"0-{self.model.t_model_max_min:g} min")

    # -- linearization and modes -------------------------------------------------------------
    def variant(self, name: str, t_ice_min: float, s: Any, gamma_rad: float,
                warm_start: np.ndarray | None = None) -> tuple[Variant, np.ndarray]:
        """Trim a variant, linearize, identify the modes; returns it and its trim ``w``."""
        sv = self._s(s)
        w = self.trim(t_ice_min, sv, gamma_rad, warm_start,
                      what=f"variant {name!r} at t_ice = {t_ice_min:g} min, gamma = "
                           f"{math.degrees(gamma_rad):.3f} deg")
        lin = self._linear(w, sv, t_ice_min)
        return self._variant(name, sv, w, lin, t_ice_min), w

    def _linear(self, w: np.ndarray, s: np.ndarray, t: float) -> dict[str, np.ndarray]:
        out = [np.asarray(v, float) for v in self._fa(w, s, t)]
        gw, gs, blk, bw, bs, cla, cw, cs = out
        return {"g_w": gw, "g_s": gs, "A_lon": blk[:16].reshape(4, 4, order="F"),
                "A_lat": blk[16:32].reshape(4, 4, order="F"), "blk_w": bw, "blk_s": bs,
                "cla": float(cla.ravel()[0]), "cla_w": cw.ravel(), "cla_s": cs.ravel()}

    def _variant(self, name: str, s: np.ndarray, w: np.ndarray, lin: dict[str, np.ndarray],
                 t: float) -> Variant:
        modes = {**longitudinal_modes(lin["A_lon"], V_ref_m_s=self.speed_m_s),
                 **lateral_modes(lin["A_lat"])}
        vals = dict.fromkeys(_Q, math.nan)
        notes = [m.note for m in modes.values() if not m.identified and m.note]
        for mode in MODES:
            m = modes.get(mode)
            if m is None:
                notes.append(f"no {mode} mode (coupled roll-spiral oscillation)")
                continue
            lam = _representative(m)
            if lam is not None:
                vals[f"{mode}.real_1_s"] = lam.real
                if mode in ("short_period", "phugoid", "dutch_roll"):
                    vals[f"{mode}.imag_rad_s"] = lam.imag
            for attr in ("wn_rad_s", "zeta", "tau_s", "t_double_s"):
                key = f"{mode}.{attr}"
                if key in vals and getattr(m, attr) is not None:
                    vals[key] = float(getattr(m, attr))
        na = self._n_alpha(lin["cla"])
        vals["short_period.n_alpha_g_per_rad"] = na
        wn = vals["short_period.wn_rad_s"]
        vals["short_period.cap"] = wn**2 / na if na > 0 else math.nan
        a_st = self.model.alpha_stall_rad(t)
        if a_st is not None and float(s.min()) == float(s.max()) == 1.0 and w[0] > a_st:
            notes.append(f"alpha {math.degrees(w[0]):.2f} deg beyond the stall angle "
                         f"{math.degrees(a_st):.2f} deg")
        if not self._de_lim[0] <= w[2] <= self._de_lim[1]:
            notes.append(f"elevator {math.degrees(w[2]):.2f} deg outside its limits")
        if not self.thr_lo - 1e-9 <= w[3] <= self.thr_hi + 1e-9:
            notes.append(f"throttle {w[3]:.3f} outside {self.thr_lo:g}-{self.thr_hi:g} "
                         "(relaxed for this variant)")
        return Variant(name, s.copy(), float(w[0]), float(w[1]), float(w[2]), float(w[3]), vals,
                       modes, tuple(notes))

    def _n_alpha(self, cla: float) -> float:
        if not cla > 0:
            return math.nan
        return n_alpha_g_per_rad(self.qbar_Pa, self.model.aircraft.S_m2, cla,
                                 self.mass_kg * G0_M_S2)

    # -- sensitivities -----------------------------------------------------------------------
    def sensitivity(self, at: str, t_ice_min: float, gamma_rad: float,
                    warm_start: np.ndarray | None = None,
                    s_value: float | None = None) -> Sensitivity:
        """Exact first-order sensitivities of every eigenvalue and quantity to every factor.

        Parameters
        ----------
        at
            Name of the evaluation point ("midpoint", "clean", or any name with ``s_value``).
        t_ice_min, gamma_rad
            Ice time [min] and the shared flight-path angle [rad].
        warm_start
            A neighbouring trim ``w``.
        s_value
            The blend value of every factor at the point; default :data:`EVALUATION_POINTS`.

        Returns
        -------
        Sensitivity
        """
        sv = EVALUATION_POINTS[at] if s_value is None else float(s_value)
        s = self._s(sv)
        w = self.trim(t_ice_min, s, gamma_rad, warm_start,
                      what=f"the {at} point s = {sv:g} at t_ice = {t_ice_min:g} min")
        lin = self._linear(w, s, t_ice_min)
        var = self._variant(at, s, w, lin, t_ice_min)
        # implicit-function theorem on the square trim equations (gamma held)
        dz = -np.linalg.solve(lin["g_w"][:, :4], lin["g_s"])
        dblk = lin["blk_s"] + lin["blk_w"][:, :4] @ dz
        dcla = lin["cla_s"] + lin["cla_w"][:4] @ dz
        eig = _eig_sens(var, lin, dblk)
        frozen = _eig_sens(var, lin, lin["blk_s"])
        by = _quantity_sens(var, eig, dcla * self.qbar_Pa * self.model.aircraft.S_m2
                            / (self.mass_kg * G0_M_S2), len(self.factor_names))
        return Sensitivity(at, var, eig, frozen, dz, by)

    # -- the study ---------------------------------------------------------------------------
    def attribute(self, t_ice_min: float, gamma_deg: float | None = None,
                  evaluate_at: Sequence[str] = ("midpoint", "clean")) -> AttributionResult:
        """Attribute the clean-to-iced change of the modes at one ice time to the channels.

        Parameters
        ----------
        t_ice_min
            Ice time [min].
        gamma_deg
            Shared flight-path angle [deg]; default: level, or the iced aircraft's full-throttle
            γ past the loss of level trim (see :meth:`flight_path`).
        evaluate_at
            Evaluation points of the first-order sensitivities (:data:`EVALUATION_POINTS`); the
            first is the result's primary one.

        Returns
        -------
        AttributionResult
        """
        self._check_t(t_ice_min)
        for at in evaluate_at:
            if at not in EVALUATION_POINTS:
                raise ValueError(f"unknown evaluation point {at!r}; valid: "
                                 f"{', '.join(EVALUATION_POINTS)}")
        n = len(self.factor_names)
        if gamma_deg is None:
            gamma, cond, w_ice = self.flight_path(t_ice_min)
        else:
            if not abs(gamma_deg) < 30:
                raise ValueError(f"flight-path angle must be between -30 and 30 deg "
                                 f"(exclusive), got {gamma_deg:g}")
            gamma, cond, w_ice = math.radians(gamma_deg), "given", None
        iced, w_ice = self.variant("iced", t_ice_min, np.ones(n), gamma, w_ice)
        clean, w_cl = self.variant("clean", t_ice_min, np.zeros(n), gamma, w_ice)
        single = {}
        for ch in CHANNELS:
            s = np.array([1.0 if c == ch else 0.0 for c in self.factor_channels])
            single[ch], _ = self.variant(ch, t_ice_min, s, gamma, w_cl)
        sens = {at: self.sensitivity(at, t_ice_min, gamma, w_ice) for at in evaluate_at}
        return AttributionResult(
            t_ice_min=float(t_ice_min), altitude_m=self.altitude_m, speed_m_s=self.speed_m_s,
            mass_kg=self.mass_kg, gamma_rad=gamma, flight_condition=cond,
            factor_names=self.factor_names, factor_channels=self.factor_channels, clean=clean,
            iced=iced, single=single, sensitivities=sens,
            primary=evaluate_at[0] if evaluate_at else "midpoint")


def _representative(m: Mode) -> complex | None:
    """The root a mode's eigenvalue quantities refer to: Im > 0 of a pair, or a single root."""
    if m.kind == "oscillatory":
        return complex(m.eigenvalues[0])
    if len(m.eigenvalues) == 1:
        return complex(m.eigenvalues[0])
    return None  # two real roots: no single eigenvalue to follow


def _eig_sens(var: Variant, lin: dict[str, np.ndarray], dblk: np.ndarray
              ) -> dict[str, np.ndarray]:
    """dλ/ds per mode: (V⁻¹ dA V)_kk, the rows of V⁻¹ being the left eigenvectors (wᴴ v = 1)."""
    n = dblk.shape[1]
    out = {}
    for mode in MODES:
        m = var.modes.get(mode)
        lam = _representative(m) if m is not None else None
        if lam is None:
            out[mode] = np.full(n, complex(math.nan, math.nan))
            continue
        lon = mode in ("short_period", "phugoid")
        A = lin["A_lon"] if lon else lin["A_lat"]
        rows = dblk[:16] if lon else dblk[16:32]
        ev, vr = np.linalg.eig(A)
        k = int(np.argmin(np.abs(ev - lam)))
        wl = np.linalg.inv(vr)[k]
        vk = vr[:, k]
        out[mode] = np.array([wl @ rows[:, i].reshape(4, 4, order="F") @ vk for i in range(n)])
    return out


def _quantity_sens(var: Variant, eig: dict[str, np.ndarray], dn_alpha: np.ndarray, n: int
                   ) -> dict[str, np.ndarray]:
    """Derivatives of the modal parameters from those of the eigenvalues (analytically)."""
    v = var.values
    nan = np.full(n, math.nan)
    out: dict[str, np.ndarray] = {k: nan.copy() for k in _Q}
    for mode in MODES:
        d = eig[mode]
        lam = complex(v[f"{mode}.real_1_s"], v.get(f"{mode}.imag_rad_s", 0.0)
                      if mode in ("short_period", "phugoid", "dutch_roll") else 0.0)
        out[f"{mode}.real_1_s"] = d.real.copy()
        if mode in ("short_period", "phugoid", "dutch_roll"):
            out[f"{mode}.imag_rad_s"] = d.imag.copy()
            wn = abs(lam)
            dwn = (np.conj(lam) * d).real / wn
            out[f"{mode}.wn_rad_s"] = dwn
            out[f"{mode}.zeta"] = -d.real / wn + lam.real * dwn / wn**2
        else:
            out[f"{mode}.tau_s"] = d.real / lam.real**2
            if mode == "spiral" and lam.real > 0:
                out["spiral.t_double_s"] = -_LN2 * d.real / lam.real**2
    na, wn = v["short_period.n_alpha_g_per_rad"], v["short_period.wn_rad_s"]
    out["short_period.n_alpha_g_per_rad"] = dn_alpha.copy()
    cap = v["short_period.cap"]
    out["short_period.cap"] = 2 * wn * out["short_period.wn_rad_s"] / na - cap * dn_alpha / na
    return out


# --------------------------------------------------------------------------- public helpers
def attribute(model: Model, ice_times_min: Iterable[float] = DEFAULT_ICE_TIMES_MIN, *,
              altitude_m: float | None = None, speed_m_s: float | None = None,
              mass_kg: float | None = None, gamma_deg: float | None = None,
              evaluate_at: Sequence[str] = ("midpoint", "clean")) -> AttributionStudy:
    """Which icing channel moves which mode, at several ice times.

    Parameters
    ----------
    model
        The casice model.
    ice_times_min
        Ice times [min] (default 1, 3 and 5).
    altitude_m, speed_m_s, mass_kg
        Flight condition [m], [m/s], [kg]; default the aircraft's reference.
    gamma_deg
        Shared flight-path angle [deg]; default level, or the iced aircraft's full-throttle γ
        past the loss of level trim.
    evaluate_at
        Evaluation points of the first-order sensitivities, primary first.

    Returns
    -------
    AttributionStudy
    """
    at = Attributor(model, altitude_m, speed_m_s, mass_kg)
    return AttributionStudy(tuple(at.attribute(float(t), gamma_deg, evaluate_at)
                                  for t in ice_times_min), model.describe())
