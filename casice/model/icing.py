"""Icing model: alteration factors k(alpha, t), stall tables, channel presets, ice counter."""

from __future__ import annotations

import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ..io.tomlio import DataFileError, Range, Table, locate, read_toml
from .atmosphere import H_MAX_M

__all__ = [
    "BEYOND_SEVERE",
    "CHANNELS",
    "CHANNEL_OF",
    "PRESETS",
    "IcingDataError",
    "IcingModel",
    "IcingParams",
    "RANGES",
    "STALL_RANGES",
    "StallTable",
    "available_icing_models",
    "load_icing_params",
    "read_stall_tables",
    "resolve_channels",
    "smooth_clip",
]

#: Channels of the thesis's icing selection screen (its Figure 15) plus the control switch.
CHANNELS: tuple[str, ...] = ("lift", "drag", "moment", "lateral", "controls")

#: What the effects do beyond the ice time where their data end (icing spec 1, revised):
#: "hold" keeps every effect at its value there (default); "extrapolate" continues the linear
#: factors to t_model_max (uncalibrated; the stall tables hold their last row either way).
BEYOND_SEVERE: tuple[str, ...] = ("hold", "extrapolate")

#: Preset name -> channels it switches on (the controls channel is a separate switch).
PRESETS: dict[str, frozenset[str]] = {
    "nominal": frozenset(),
    "all": frozenset({"lift", "drag", "moment", "lateral"}),
    "lift": frozenset({"lift"}),
    "drag": frozenset({"drag"}),
    "moment": frozenset({"moment"}),
    "lateral": frozenset({"lateral"}),
    "lift+drag": frozenset({"lift", "drag"}),
    "lift+drag+moment": frozenset({"lift", "drag", "moment"}),
}

#: Which channel each factor belongs to. ``F_L`` and ``F_m`` are the stall tables; the others
#: multiply the internal derivative of the same name (``CD0`` the parasite drag).
CHANNEL_OF: dict[str, str] = {
    "CLa": "lift", "F_L": "lift", "CLq": "lift",
    "CD0": "drag",
    "Cma": "moment", "F_m": "moment", "Cmq": "moment",
    "CYb": "lateral", "Clb": "lateral", "Clp": "lateral", "Cnb": "lateral", "Cnr": "lateral",
    "Cmde": "controls", "Clda": "controls", "Cndr": "controls", "CLde": "controls",
    "CYdr": "controls", "Cldr": "controls",
}  # fmt: skip


class IcingDataError(DataFileError):
    """An icing parameter file or an icing option is invalid."""


def resolve_channels(icing: str, control_icing: bool = True) -> frozenset[str]:
    """Channels switched on by a preset and the control-surface switch.

    Parameters
    ----------
    icing
        Preset name, one of :data:`PRESETS`.
    control_icing
        Ice the moment control derivatives (Cm_de, Cl_da, Cn_dr) too; ignored for "nominal".

    Raises
    ------
    IcingDataError
        Unknown preset (the message lists the valid ones).
    """
    if icing not in PRESETS:
        raise IcingDataError(
            f"unknown icing preset {icing!r}; valid presets: {', '.join(PRESETS)}"
        )
    ch = PRESETS[icing]
    if control_icing and icing != "nominal":
        ch = ch | {"controls"}
    return ch


def smooth_clip(x: Any, lo: float, hi: float, width: float) -> Any:
    """Smooth saturation of ``x`` to (lo, hi) with softplus corners of ``width``.

    ``lo + w*sp((x-lo)/w) - w*sp((x-hi)/w)``, sp(z) = log(1 + e^z) written in an overflow-free
    form; monotonic, infinitely differentiable, strictly inside (lo, hi) and within about
    ``0.7*width`` of the hard clip.
    """

    def sp(z: Any) -> Any:
        return ca.fmax(z, 0) + ca.log1p(ca.exp(-ca.fabs(z)))

    return lo + width * sp((x - lo) / width) - width * sp((x - hi) / width)


@dataclass(frozen=True)
class StallTable:
    """A 2-D alteration table F(alpha_deg, t_min) and its bspline interpolant.

    The bspline returns 0 outside its grid, so :meth:`__call__` clamps both inputs to the grid
    (alpha with a smooth clip, t with a hard clamp so that t = 0 is exactly the clean row).
    ``grid_alpha_deg`` and ``grid_t_min`` are the points the bspline was fitted on (the file's
    grid, or the resampled one); its knots are a subset of them, so it is one polynomial
    between neighbouring grid points (used by the specialised C kernels of code generation).
    """

    name: str
    alpha_deg: np.ndarray
    t_min: np.ndarray
    values: np.ndarray  # shape (len(t_min), len(alpha_deg)), as written in the file
    fn: ca.Function
    source: str = ""
    grid_alpha_deg: np.ndarray | None = None  # None: alpha_deg
    grid_t_min: np.ndarray | None = None  # None: t_min

    @classmethod
    def build(cls, name: str, alpha_deg: Any, t_min: Any, values: Any,
              resample: tuple[float, float] | None = None, source: str = "") -> StallTable:
        """Validate a table and fit its bspline (after linear resampling onto ``resample`` =
        (d_alpha_deg, d_t_min) when given).

        Raises
        ------
        IcingDataError
            Values of the wrong shape, or axes that do not increase.
        """
        a = np.asarray(alpha_deg, float)
        t = np.asarray(t_min, float)
        v = np.asarray(values, float)
        if v.shape != (len(t), len(a)):
            raise IcingDataError(
                f"stall table {name!r}: values must have {len(t)} rows (t_min) of "
                f"{len(a)} entries (alpha_deg), got shape {v.shape}"
            )
        if np.any(np.diff(a) <= 0) or np.any(np.diff(t) <= 0):
            raise IcingDataError(f"stall table {name!r}: alpha_deg and t_min must increase")
        ga, gt, gv = a, t, v
        if resample:
            da, dt = resample
            ga = np.unique(np.concatenate([np.arange(a[0], a[-1] + 1e-9, da), a]))
            gt = np.unique(np.concatenate([np.arange(t[0], t[-1] + 1e-9, dt), t]))
            # bilinear resampling of the table onto the fine grid
            tmp = np.array([np.interp(ga, a, row) for row in v])  # (len(t), len(ga))
            gv = np.array([np.interp(gt, t, tmp[:, j]) for j in range(len(ga))]).T
        fn = ca.interpolant(f"stall_{name}", "bspline", [ga, gt], gv.T.ravel(order="F"))
        return cls(name=name, alpha_deg=a, t_min=t, values=v, fn=fn, source=source,
                   grid_alpha_deg=ga, grid_t_min=gt)

    def __call__(self, alpha_rad: Any, t_min: Any) -> Any:
        """Evaluate the table at angle of attack [rad] and ice time [min] (expressions)."""
        a_deg = alpha_rad * (180.0 / np.pi)
        lo, hi = float(self.alpha_deg[0]), float(self.alpha_deg[-1])
        # The smooth clip can round to just outside the grid (30.000000000000007), where the
        # bspline returns 0; the hard clamp after it keeps the argument on the grid (it changes
        # the value by at most one rounding unit, so the derivatives are the smooth clip's).
        a_c = ca.fmin(ca.fmax(smooth_clip(a_deg, lo, hi, 0.25), lo), hi)
        t_c = ca.fmin(ca.fmax(t_min, float(self.t_min[0])), float(self.t_min[-1]))
        return self.fn(ca.vertcat(a_c, t_c))

    def raw(self, alpha_deg: float, t_min: float) -> float:
        """The bspline at a point inside the grid, without clamping (for checks)."""
        return float(self.fn(ca.DM([alpha_deg, t_min])))


@dataclass(frozen=True)
class IcingParams:
    """An icing parameter set read from ``casice/data/icing/NAME.toml``."""

    name: str
    model: str  # "linear_time" or "eta_k"
    source_file: str
    t_model_max_min: float
    t_full_min: float
    h_min_m: float
    h_max_m: float
    melt_rate: float
    linear: dict[str, float]
    kL_per_min: float
    a_D_per_min: float
    b_D_per_deg2: float
    alpha_knee_deg: float
    corner_width_deg: float
    eta_final: float
    t_transient_min: float
    k_sets: dict[str, dict[str, float]]
    k_set: str
    stall: dict[str, dict[str, Any]]
    description: str = ""
    beyond_severe: str = "hold"

    @property
    def t_severe_min(self) -> float:
        """Ice time at which the data behind the factors end ("severe" icing) [min]."""
        return self.t_full_min if self.model == "linear_time" else self.t_transient_min


def _icing_dir() -> Path:
    return Path(str(resources.files("casice") / "data" / "icing"))


def available_icing_models() -> list[str]:
    """Names of the shipped icing parameter sets."""
    return sorted(p.stem for p in _icing_dir().glob("*.toml"))


# --------------------------------------------------------------------------- validation
#: Plausible ranges of the stall-table entries (shared by icing files and aircraft files with
#: ``stall_tables = "own"``); ``<t>`` is ``lift`` or ``moment``.
STALL_RANGES: dict[str, Range] = {
    "stall.<t>.alpha_deg[i]": Range(-90.0, 90.0, "deg", "angle of attack; at least 4 "
                                    "increasing entries (a cubic bspline needs 4 per axis)"),
    "stall.<t>.t_min[i]": Range(0.0, 60.0, "min", "ice time; at least 4 increasing entries, "
                                "the first 0 (the clean row)"),
    "stall.<t>.values[i][j]": Range(0.0, 2.0, "", "a factor on the lift-curve term or "
                                    "Cm_alpha: negative would reverse it"),
    "stall.<t>.resample[0]": Range(0.05, 10.0, "deg", "resampling step in alpha"),
    "stall.<t>.resample[1]": Range(0.05, 10.0, "min", "resampling step in ice time"),
}

#: Most grid points a (resampled) stall table may have: the bspline fit grows with it; the
#: shipped moment table resamples to 61 x 21 = 1281.
MAX_STALL_GRID: int = 20_000

#: Plausible range of every numeric key of an icing parameter file. ``<factor>`` is an
#: iceable derivative (:data:`CHANNEL_OF`, without the stall tables F_L, F_m); ``<set>`` a
#: k' set name.
RANGES: dict[str, Range] = {
    "time.t_model_max_min": Range(0.1, 60.0, "min", "calibration limit of the effects "
                                  "(10 min shipped); the ice counter itself is not limited"),
    "time.t_full_min": Range(0.1, 60.0, "min", "time of the stated changes (5 min shipped)"),
    "band.h_min_m": Range(0.0, H_MAX_M, "m", "the atmosphere model's range; below h_max_m"),
    "band.h_max_m": Range(0.0, H_MAX_M, "m", "the atmosphere model's range"),
    "band.melt_rate": Range(0.0, 100.0, "min/min", "minutes of ice melted per minute outside "
                            "the band (1 shipped)"),
    "linear.<factor>": Range(-1.0, 10.0, "", "change at t_full_min, k = 1 + c t/t_full; "
                             "-1 would remove the derivative", lo_open=True),
    "lift.kL_per_min": Range(-1.0, 1.0, "1/min", "kL = 1 + kL_per_min t; must stay > 0 up to "
                             "t_full_min (checked)"),
    "drag.a_D_per_min": Range(0.0, 10.0, "1/min", "drag grows with ice (0.4375 shipped)"),
    "drag.b_D_per_deg2": Range(0.0, 1.0, "1/deg^2", "alpha weighting of the drag growth"),
    "drag.alpha_knee_deg": Range(0.0, 30.0, "deg", "end of the quadratic alpha term"),
    "drag.corner_width_deg": Range(0.01, 5.0, "deg", "softplus rounding; 0 would divide by "
                                   "zero"),
    "eta.eta_final": Range(0.0, 1.0, "", "icing severity eta (0.0675 shipped); "
                           "1 + eta k' must stay > 0 (checked)"),
    "eta.t_transient_min": Range(0.1, 60.0, "min", "time to reach eta_final"),
    "k.<set>.<factor>": Range(-20.0, 20.0, "", "k' factors (-3 to 6.5 shipped)"),
    **STALL_RANGES,
}

_TOP = ("format", "meta", "time", "band", "linear", "lift", "drag", "eta", "k", "stall")
_MODEL_TABLES = {"linear_time": ("linear", "lift", "drag"), "eta_k": ("eta", "k")}
_FACTORS = tuple(k for k in CHANNEL_OF if k not in ("F_L", "F_m"))
_STALL_KEYS = ("source", "multiplies", "alpha_deg", "t_min", "values", "resample")


def read_stall_tables(st: Table) -> dict[str, dict[str, Any]]:
    """Validate a ``[stall]`` table (``[stall.lift]``, ``[stall.moment]``) for the bspline.

    Parameters
    ----------
    st
        The ``[stall]`` table of an icing or aircraft file.

    Returns
    -------
    dict
        ``{"lift"|"moment": {"alpha_deg", "t_min", "values", "resample", "source",
        "multiplies"}}`` with lists of floats, as :class:`IcingModel` reads it.

    Raises
    ------
    DataFileError
        As the error class of ``st``: an unknown table or key, a grid with fewer than four
        points or not increasing, a value outside :data:`STALL_RANGES`, a shape mismatch or a
        resampled grid larger than :data:`MAX_STALL_GRID` points.
    """
    st.only(("lift", "moment"))
    out: dict[str, dict[str, Any]] = {}
    for name in st.keys():
        t = st.sub(name)
        t.only(_STALL_KEYS)
        r = {k.split(".", 2)[2]: v for k, v in STALL_RANGES.items()}
        a = t.nums("alpha_deg", r["alpha_deg[i]"], min_len=4, max_len=1000, increasing=True)
        tm = t.nums("t_min", r["t_min[i]"], min_len=4, max_len=1000, increasing=True)
        t.check(tm[0] == 0.0, "t_min", f"must start at 0 (the clean row), got {tm[0]:g}")
        vals = t.matrix("values", len(tm), len(a), r["values[i][j]"], "one per t_min",
                        "one per alpha_deg")
        rs: list[float] = []
        if t.has("resample") and t.data["resample"] != []:
            raw = t.items("resample", length=2, what="[] or [d_alpha_deg, d_t_min]")
            rs = [t.check_num("resample[0]", raw[0], r["resample[0]"]),
                  t.check_num("resample[1]", raw[1], r["resample[1]"])]
        na = len(a) + (int((a[-1] - a[0]) / rs[0]) + 1 if rs else 0)
        nt = len(tm) + (int((tm[-1] - tm[0]) / rs[1]) + 1 if rs else 0)
        if na * nt > MAX_STALL_GRID:
            raise t.fail("resample", f"would give a grid of about {na} x {nt} points, more than "
                                     f"{MAX_STALL_GRID}")
        out[name] = {"alpha_deg": list(a), "t_min": list(tm), "values": [list(v) for v in vals],
                     "resample": rs, "source": t.text("source", ""),
                     "multiplies": t.text("multiplies", "")}
    return out


def load_icing_params(name_or_path: str | Path = "cunningham2012") -> IcingParams:
    """Load and validate an icing parameter set.

    Parameters
    ----------
    name_or_path
        A shipped name (see :func:`available_icing_models`) or the path of an icing file.

    Returns
    -------
    IcingParams

    Raises
    ------
    IcingDataError
        Unknown name, unreadable file, unknown table or key (with a suggestion), a missing or
        non-numeric value, a value outside :data:`RANGES`, a table the model does not use, or
        a ``stall_tables_from`` chain that loops; one line naming the file and the key.
    """
    return _load_icing(name_or_path, ())


def _load_icing(name_or_path: str | os.PathLike[str], chain: tuple[str, ...]) -> IcingParams:
    path = locate(name_or_path, _icing_dir(), "icing model", IcingDataError)
    p = str(path)
    real = os.path.realpath(p)
    if real in chain:
        raise IcingDataError(f"{p}: key 'meta.stall_tables_from' loops back to this file")
    top = Table(read_toml(p, IcingDataError), p, "", IcingDataError)
    top.only(_TOP)
    if top.num("format", None, 1.0) != 1:
        raise top.fail_value("format", "1 (the only icing file version)")
    meta = top.sub("meta")
    meta.only(("name", "model", "description", "stall_tables_from", "k_set"))
    model = meta.text("model", choices=("linear_time", "eta_k"))
    for tname in _MODEL_TABLES["eta_k" if model == "linear_time" else "linear_time"]:
        if top.has(tname):
            raise top.fail(tname, f"is a table of model = "
                                  f"'{'eta_k' if model == 'linear_time' else 'linear_time'}', "
                                  f"not used by meta.model = '{model}'")
    R = RANGES
    tm = top.sub("time", required=False)
    tm.only(("t_model_max_min", "t_full_min", "beyond_severe"))
    t_max = tm.num("t_model_max_min", R["time.t_model_max_min"], 10.0)
    t_full = tm.num("t_full_min", R["time.t_full_min"], 5.0)
    beyond = tm.text("beyond_severe", "hold", BEYOND_SEVERE)
    band = top.sub("band", required=False)
    band.only(("h_min_m", "h_max_m", "melt_rate"))
    h_min = band.num("h_min_m", R["band.h_min_m"], 200.0)
    h_max = band.num("h_max_m", R["band.h_max_m"], 5000.0)
    if not h_min < h_max:
        raise band.fail("h_min_m", f"must be below band.h_max_m = {h_max:g} m, got "
                                   f"{h_min:g} m (the icing band would be empty)")
    melt = band.num("melt_rate", R["band.melt_rate"], 1.0)

    lin_t = top.sub("linear", required=False)
    lin_t.only(("source", *_FACTORS), what="is not an iceable derivative")
    lin_t.text("source", "")
    lin = {k: lin_t.num(k, R["linear.<factor>"]) for k in lin_t if k != "source"}
    lift = top.sub("lift", required=False)
    lift.only(("source", "kL_per_min"))
    lift.text("source", "")
    kL = lift.num("kL_per_min", R["lift.kL_per_min"], 0.0)
    lift.check(1.0 + kL * t_full > 0, "kL_per_min",
               f"= {kL:g} gives a lift-curve factor 1 + kL t = {1 + kL * t_full:g} <= 0 at "
               f"t_full_min = {t_full:g} min")
    drag = top.sub("drag", required=False)
    for old in ("alpha_clip_deg", "clip_width_deg"):
        if drag.has(old):
            raise drag.fail(old, "is from the first drag model (a flat clip at 8 deg); use "
                                 "'drag.alpha_knee_deg' and 'drag.corner_width_deg' (the alpha "
                                 "term continues along its tangent past the knee)")
    drag.only(("source", "a_D_per_min", "b_D_per_deg2", "alpha_knee_deg", "corner_width_deg"))
    drag.text("source", "")
    eta = top.sub("eta", required=False)
    eta.only(("eta_final", "t_transient_min"))
    eta_final = eta.num("eta_final", R["eta.eta_final"], 0.0)
    ks = top.sub("k", required=False)
    k_sets: dict[str, dict[str, float]] = {}
    for set_name in ks:
        kt = ks.sub(set_name, header=f"[k.{set_name}]")
        kt.only(_FACTORS, what="is not an iceable derivative")
        k_sets[set_name] = {}
        for k in kt:
            v = kt.num(k, R["k.<set>.<factor>"])
            kt.check(1.0 + eta_final * v > 0, k, f"= {v:g} gives a factor 1 + eta_final k' = "
                                                 f"{1 + eta_final * v:g} <= 0 at eta_final = "
                                                 f"{eta_final:g}")
            k_sets[set_name][k] = v
    k_set = meta.text("k_set", "all")
    if model == "eta_k" and k_set not in k_sets:
        raise meta.fail("k_set", f"names k' set {k_set!r}, which the file does not have; "
                                 f"have {', '.join(sorted(k_sets)) or 'none'}")

    if top.has("stall"):
        if meta.has("stall_tables_from"):
            raise meta.fail("stall_tables_from", "and table [stall] are both given; give one")
        stall = read_stall_tables(top.sub("stall"))
    elif meta.has("stall_tables_from"):
        src = meta.text("stall_tables_from")
        try:
            stall = _load_icing(src, (*chain, real)).stall
        except IcingDataError as exc:
            raise meta.fail("stall_tables_from", f"= {src!r} cannot be used: {exc}") from None
    else:
        stall = {}
    return IcingParams(
        name=meta.text("name", path.stem),
        model=model,
        source_file=p,
        t_model_max_min=t_max,
        t_full_min=t_full,
        h_min_m=h_min,
        h_max_m=h_max,
        melt_rate=melt,
        linear=lin,
        kL_per_min=kL,
        a_D_per_min=drag.num("a_D_per_min", R["drag.a_D_per_min"], 0.0),
        b_D_per_deg2=drag.num("b_D_per_deg2", R["drag.b_D_per_deg2"], 0.0),
        alpha_knee_deg=drag.num("alpha_knee_deg", R["drag.alpha_knee_deg"], 8.0),
        corner_width_deg=drag.num("corner_width_deg", R["drag.corner_width_deg"], 0.25),
        eta_final=eta_final,
        t_transient_min=eta.num("t_transient_min", R["eta.t_transient_min"], 5.0),
        k_sets=k_sets,
        k_set=k_set,
        stall=stall,
        description=meta.text("description", ""),
        beyond_severe=beyond,
    )


class IcingModel:
    """Alteration factors of one icing parameter set with a chosen channel selection.

    Parameters
    ----------
    params
        The parameter set (:func:`load_icing_params`).
    channels
        Channels switched on (:func:`resolve_channels`); a channel that is off sees t = 0.
    stall_tables
        Use the parameter set's stall tables (True) or fly without stall (False).
    k_set
        For the eta-k model: the k' set ("wing", "tail", "all"); default from the file.
    """

    def __init__(self, params: IcingParams, channels: frozenset[str], stall_tables: bool = True,
                 k_set: str | None = None, beyond_severe: str | None = None):
        self.params = params
        self.channels = frozenset(channels)
        bad = self.channels - set(CHANNELS)
        if bad:
            raise IcingDataError(f"unknown icing channel {sorted(bad)[0]!r}; valid: {CHANNELS}")
        self.k_set = k_set or params.k_set
        if params.model == "eta_k" and self.k_set not in params.k_sets:
            raise IcingDataError(
                f"unknown k' set {self.k_set!r}; available: {', '.join(sorted(params.k_sets))}"
            )
        self.beyond_severe = beyond_severe or params.beyond_severe
        if self.beyond_severe not in BEYOND_SEVERE:
            raise IcingDataError(f"beyond_severe must be one of {', '.join(BEYOND_SEVERE)}, "
                                 f"got {self.beyond_severe!r}")
        self.tables: dict[str, StallTable] = {}
        if stall_tables:
            for key, tname in (("F_L", "lift"), ("F_m", "moment")):
                if tname in params.stall:
                    st = params.stall[tname]
                    rs = st.get("resample") or None
                    self.tables[key] = StallTable.build(
                        tname, st["alpha_deg"], st["t_min"], st["values"],
                        tuple(rs) if rs else None, st.get("source", ""),
                    )

    @property
    def extrapolated(self) -> bool:
        """True when the linear factors continue past the end of their data (uncalibrated)."""
        return self.beyond_severe == "extrapolate"

    @property
    def factor_names(self) -> tuple[str, ...]:
        """Names of the factors this model applies, sorted (the order of a blend vector)."""
        p = self.params
        if p.model == "linear_time":
            names = set(p.linear) | {"CLa", "CD0"}
        else:
            names = set(p.k_sets[self.k_set])
        return tuple(sorted(names | set(self.tables)))

    def t_eff(self, t_min: Any) -> Any:
        """Ice time the effects see [min]: clamped to 0 ... t_model_max."""
        return ca.fmin(ca.fmax(t_min, 0.0), self.params.t_model_max_min)

    def t_linear(self, t_min: Any) -> Any:
        """Ice time the linear factors see [min]: held at t_severe (default) or t_model_max."""
        top = (self.params.t_model_max_min if self.extrapolated
               else min(self.params.t_severe_min, self.params.t_model_max_min))
        return ca.fmin(ca.fmax(t_min, 0.0), top)

    def eta(self, t_min: Any) -> Any:
        """Bragg's icing severity eta at ice time ``t_min`` [min] (the eta-k set; issue 24).

        ``eta = eta_final t_lin / t_transient`` (the ramp the factors ``1 + eta k'`` use, with
        the same hold of :meth:`t_linear`), so that a weather's counter rate gives eta's:
        ``d eta/d t = (eta_final / t_transient) d t_ice/d t``. None for a linear-time set (the
        thesis model has no eta).
        """
        p = self.params
        if p.model != "eta_k":
            return None
        return p.eta_final * self.t_linear(t_min) / p.t_transient_min

    def drag_alpha_shape(self, alpha_deg: Any) -> Any:
        """The alpha term s(alpha) of kD [deg^2] (icing spec 2.4, revised).

        ``s = a^2`` on 0-knee, ``knee^2 + 2 knee (a - knee)`` above the knee (the tangent
        continuation: value and slope continuous), 0 below 0. Written as ``r(a)^2 - r(a-knee)^2``
        with the softplus ramp ``r(z) = w log(1 + e^(z/w))`` (corner width w), which is that
        piecewise function with both corners rounded so that second derivatives exist.
        """
        p = self.params
        w = p.corner_width_deg

        def ramp(z: Any) -> Any:
            zz = z / w
            return w * (ca.fmax(zz, 0) + ca.log1p(ca.exp(-ca.fabs(zz))))

        return ramp(alpha_deg) ** 2 - ramp(alpha_deg - p.alpha_knee_deg) ** 2

    def _raw(self, alpha_rad: Any, t_lin: Any, t_tab: Any, b_D_scale: Any = None,
             stall_shift_deg: Any = None) -> dict[str, Any]:
        p = self.params
        out: dict[str, Any] = {}
        b_D = p.b_D_per_deg2 if b_D_scale is None else p.b_D_per_deg2 * b_D_scale

        def on(key: str) -> bool:
            return CHANNEL_OF[key] in self.channels

        if p.model == "linear_time":
            for key, c in p.linear.items():
                out[key] = 1.0 + c * t_lin / p.t_full_min if on(key) else 1.0
            out["CLa"] = 1.0 + p.kL_per_min * t_lin if on("CLa") else 1.0
            shape = self.drag_alpha_shape(alpha_rad * (180.0 / np.pi))
            out["CD0"] = (1.0 + p.a_D_per_min * t_lin * (1.0 + b_D * shape)
                          if on("CD0") else 1.0)
        else:
            ks = p.k_sets[self.k_set]
            for key, k in ks.items():
                eta = p.eta_final * t_lin / p.t_transient_min
                out[key] = 1.0 + eta * k if on(key) else 1.0
        for key, table in self.tables.items():
            t_k = t_tab if on(key) else 0.0
            a_k = alpha_rad
            if stall_shift_deg is not None and on(key):
                # the iced rows move by the shift in proportion to the ice (none when clean)
                t_sev = min(p.t_severe_min, p.t_model_max_min)
                a_k = alpha_rad - (np.pi / 180.0) * stall_shift_deg * ca.fmin(t_k, t_sev) / t_sev
            out[key] = table(a_k, t_k)
        return out

    def factors(self, alpha_rad: Any, t_min: Any,
                blend: dict[str, Any] | None = None, *, b_D_scale: Any = None,
                stall_shift_deg: Any = None) -> dict[str, Any]:
        """All alteration factors at angle of attack [rad] and ice time [min].

        Returns a dict keyed like :data:`CHANNEL_OF` (missing keys mean 1). Channels that are off
        are evaluated at t = 0, so they are exactly 1 (and the stall tables give their clean row).
        Beyond the end of the data (``t_severe``, 5 min) every effect is held, unless the model
        was built with ``beyond_severe="extrapolate"``, which continues the linear factors.

        Parameters
        ----------
        alpha_rad
            Angle of attack [rad] (number or CasADi expression).
        t_min
            Time in icing [min] (number or expression); clamped to 0-t_model_max.
        blend
            Optional ``{factor name: s}``: the factor becomes ``k_clean + s (k - k_clean)``, so
            s = 0 gives that factor's clean value and s = 1 the iced one (expressions allowed;
            used for the exact sensitivities of the attribution and for uncertainty scaling).
        b_D_scale
            Optional multiplier of the drag factor's alpha coefficient ``b_D`` [-] (uncertainty
            studies, :mod:`casice.analysis.uq`); None leaves the graph as without it.
        stall_shift_deg
            Optional shift of the iced stall tables to higher angle of attack [deg]: the
            tables are read at ``alpha - shift min(t, t_severe)/t_severe``, so the clean row is
            unchanged and the 5-minute rows move by the whole shift (uncertainty studies).
        """
        t_lin = self.t_linear(t_min)
        t_tab = self.t_eff(t_min)
        out = self._raw(alpha_rad, t_lin, t_tab, b_D_scale, stall_shift_deg)
        if blend:
            unknown = set(blend) - set(out)
            if unknown:
                raise IcingDataError(f"unknown blend factor {sorted(unknown)[0]!r}; "
                                     f"valid: {', '.join(sorted(out))}")
            clean = self._raw(alpha_rad, 0.0, 0.0)
            for key, sv in blend.items():
                out[key] = clean[key] + sv * (out[key] - clean[key])
        return out

    def function(self) -> ca.Function:
        """CasADi Function ``icing_factors(alpha_rad, t_ice_min) -> (name..)`` of every factor."""
        a = ca.SX.sym("alpha_rad")
        t = ca.SX.sym("t_ice_min")
        f = self.factors(a, t)
        names = sorted(f)
        return ca.Function(
            "icing_factors", [a, t], [ca.SX(f[k]) * 1 for k in names],
            ["alpha_rad", "t_ice_min"], names,
        )

    def ice_rate(self, h_m: Any, t_min: Any, h_min_m: Any, h_max_m: Any, melt_rate: Any) -> Any:
        """d t_ice / d t [min per s]: +1 min/min inside the band, -melt_rate outside, none below 0.

        The counter never goes negative: melting stops at t = 0 (the rate is limited so a
        fixed-step integrator cannot cross zero by more than one step's rounding).
        """
        inside = ca.logic_and(h_m >= h_min_m, h_m <= h_max_m)
        melt = -melt_rate * ca.if_else(t_min > 0, 1.0, 0.0)
        return ca.if_else(inside, 1.0, melt) / 60.0
