"""The weather the ice comes from: temperature profile and cloud layers (file format and object).

A weather file (TOML, read and validated by :mod:`casice.io.tomlio`; every number range-checked,
:data:`RANGES`) holds:

- the temperature profile: ``[temperature] dT_K`` (ISA + dT) or a sounding ``altitude_m`` /
  ``T_C`` (linear between its points, held beyond them). The pressure is ISA's at the altitude
  (the altitude is a pressure altitude, as Appendix C's envelopes are drawn);
- ``[[cloud]]`` layers, each with ``base_m``, ``top_m`` and either ``lwc_g_m3`` and ``mvd_um``
  (with an optional ``extent_nmi``, informative), or an Appendix C cloud named by
  ``appendix_c = "continuous_maximum"`` / ``"intermittent_maximum"``, ``sat_C``, ``mvd_um`` and
  ``extent_nmi`` (LWC from the shipped tables, casice/data/weather/appendix_c.toml, times the
  horizontal-extent factor), or a prescribed ``rate_min_per_min`` (the thesis's band);
- ``[clear_air]``: ``rh_ice`` (relative humidity over ice outside cloud, for sublimation) or a
  prescribed ``melt_rate_min_per_min`` (the thesis's counter melts at this rate outside the band
  whatever the temperature).

A layer outside the Appendix C envelope (an SLD drizzle case, a too-warm or too-high cloud) is
accepted with a :class:`WeatherWarning` naming the envelope it leaves. The counter's rate from a
weather is :func:`ice_rate_expression` (CasADi, in the model graph).
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from ..io.tomlio import DataFileError, Range, Table, locate, read_toml
from .atmosphere import H_MAX_M, isa

__all__ = [
    "APPENDIX_C",
    "RANGES",
    "AppendixC",
    "CloudLayer",
    "Weather",
    "WeatherDataError",
    "WeatherWarning",
    "appendix_c",
    "available_weathers",
    "load_weather",
    "parse_weather",
    "thesis_band",
]

_FT = 0.3048
#: Appendix C cloud kinds.
APPENDIX_C: tuple[str, ...] = ("continuous_maximum", "intermittent_maximum")

#: Ranges of every number of a weather file (docs/weather.md shows this table).
RANGES: dict[str, Range] = {
    "temperature.dT_K": Range(-60.0, 60.0, "K", "ISA deviation"),
    "temperature.altitude_m[i]": Range(0.0, H_MAX_M, "m", "sounding levels, increasing"),
    "temperature.T_C[i]": Range(-90.0, 50.0, "degC", "sounding temperatures"),
    "cloud[i].base_m": Range(0.0, H_MAX_M, "m", "below top_m"),
    "cloud[i].top_m": Range(0.0, H_MAX_M, "m", "above base_m"),
    "cloud[i].lwc_g_m3": Range(0.0, 5.0, "g/m^3", "Appendix C intermittent maximum reaches 2.9"),
    "cloud[i].mvd_um": Range(1.0, 500.0, "um", "Appendix C 15-50; freezing drizzle 40-500"),
    "cloud[i].extent_nmi": Range(0.1, 1000.0, "nmi", "horizontal extent"),
    "cloud[i].sat_C": Range(-40.0, 0.0, "degC", "the Appendix C cloud's temperature"),
    "cloud[i].rate_min_per_min": Range(0.0, 10.0, "min/min", "prescribed counter rate (the "
                                       "thesis band: 1)"),
    "clear_air.rh_ice": Range(0.0, 1.0, "", "relative humidity over ice outside cloud"),
    "clear_air.melt_rate_min_per_min": Range(0.0, 100.0, "min/min", "prescribed loss outside "
                                             "cloud (the thesis band: 1)"),
}
#: Default relative humidity over ice in clear air (a labelled assumption: dry enough for
#: sublimation to be noticeable, far from a dry desert air mass).
RH_ICE_DEFAULT: float = 0.7


class WeatherDataError(DataFileError):
    """A weather file or weather option is invalid."""


class WeatherWarning(UserWarning):
    """A weather outside the 14 CFR 25 Appendix C envelope (accepted)."""


@dataclass(frozen=True)
class AppendixC:
    """One Appendix C envelope: LWC table over (SAT, MVD), extent factor, altitude/temperature."""

    kind: str
    title: str
    standard_extent_nmi: float
    sat_C: tuple[float, ...]
    mvd_um: tuple[float, ...]
    lwc_g_m3: tuple[tuple[float, ...], ...]
    extent_nmi: tuple[float, ...]
    extent_factor: tuple[float, ...]
    pressure_altitude_ft: tuple[float, float]
    t_max_alt_ft: tuple[float, ...]
    t_max_C: tuple[float, ...]
    t_min_C: float

    def lwc(self, sat_C: float, mvd_um: float, extent_nmi: float | None = None) -> float:
        """LWC [g/m^3] at SAT and MVD (bilinear in the table), times the extent factor."""
        rows = [float(np.interp(mvd_um, self.mvd_um, r)) for r in self.lwc_g_m3]
        v = float(np.interp(sat_C, self.sat_C, rows))
        return v * self.factor(self.standard_extent_nmi if extent_nmi is None else extent_nmi)

    def factor(self, extent_nmi: float) -> float:
        """Horizontal-extent factor (log-linear in extent between the figure's points)."""
        return float(np.interp(math.log(extent_nmi), np.log(self.extent_nmi),
                               self.extent_factor))

    def violations(self, base_m: float, top_m: float, sat_C: float, mvd_um: float,
                   lwc_g_m3: float, extent_nmi: float | None) -> list[str]:
        """What of a cloud lies outside this envelope (empty: inside).

        The temperature ``sat_C`` is the cloud's (its middle's), compared with the envelope's
        limits at the middle altitude.
        """
        out = []
        lo, hi = self.pressure_altitude_ft
        if base_m / _FT < lo - 1e-6 or top_m / _FT > hi + 1e-6:
            out.append(f"pressure altitude {base_m / _FT:.0f}-{top_m / _FT:.0f} ft outside "
                       f"{lo:.0f}-{hi:.0f} ft")
        t_max = float(np.interp(0.5 * (base_m + top_m) / _FT, self.t_max_alt_ft, self.t_max_C))
        if sat_C > t_max + 1e-9 or sat_C < self.t_min_C - 1e-9:
            out.append(f"SAT {sat_C:g} C outside {self.t_min_C:g} to {t_max:g} C")
        if not self.mvd_um[0] <= mvd_um <= self.mvd_um[-1]:
            out.append(f"MVD {mvd_um:g} um outside {self.mvd_um[0]:g}-{self.mvd_um[-1]:g} um")
        s = min(max(sat_C, self.sat_C[0]), self.sat_C[-1])
        m = min(max(mvd_um, self.mvd_um[0]), self.mvd_um[-1])
        e = self.standard_extent_nmi if extent_nmi is None else extent_nmi
        e = min(max(e, self.extent_nmi[0]), self.extent_nmi[-1])
        cap = self.lwc(s, m, e)
        if lwc_g_m3 > cap * (1 + 1e-9):
            out.append(f"LWC {lwc_g_m3:g} g/m^3 above its {cap:.3g} g/m^3 at {s:g} C, {m:g} um,"
                       f" {e:g} nmi")
        return out


def _data_dir() -> Path:
    return Path(str(resources.files("casice") / "data" / "weather"))


@lru_cache(maxsize=1)
def _appendix_c_all() -> dict[str, AppendixC]:
    path = _data_dir() / "envelopes" / "appendix_c.toml"
    top = Table(read_toml(path, WeatherDataError), str(path), error=WeatherDataError)
    out = {}
    for kind in APPENDIX_C:
        t = top.sub(kind)
        out[kind] = AppendixC(
            kind, t.text("title"), t.num("standard_extent_nmi"), tuple(t.nums("sat_C")),
            tuple(t.nums("mvd_um")),
            tuple(tuple(float(v) for v in row) for row in t.data["lwc_g_m3"]),
            tuple(t.nums("extent_nmi")), tuple(t.nums("extent_factor")),
            tuple(t.nums("pressure_altitude_ft")), tuple(t.nums("t_max_alt_ft")),
            tuple(t.nums("t_max_C")), t.num("t_min_C"))
    return out


def appendix_c(kind: str = "continuous_maximum") -> AppendixC:
    """The shipped Appendix C envelope ``kind`` (:data:`APPENDIX_C`)."""
    if kind not in APPENDIX_C:
        raise WeatherDataError(f"unknown Appendix C cloud {kind!r}; valid: "
                               f"{', '.join(APPENDIX_C)}")
    return _appendix_c_all()[kind]


@dataclass(frozen=True)
class CloudLayer:
    """One cloud layer [SI in the names].

    ``rate_min_per_min`` set: the counter grows at that rate inside (the thesis's band), the
    physics unused. Otherwise the accretion of :mod:`casice.model.accretion` from ``lwc_g_m3`` and
    ``mvd_um`` at the profile's temperature.
    """

    base_m: float
    top_m: float
    lwc_g_m3: float = 0.0
    mvd_um: float = 20.0
    extent_nmi: float | None = None
    appendix_c: str | None = None
    sat_C: float | None = None
    rate_min_per_min: float | None = None

    def describe(self) -> str:
        """One line."""
        where = f"{self.base_m:g}-{self.top_m:g} m"
        if self.rate_min_per_min is not None:
            return f"cloud {where}: {self.rate_min_per_min:g} min of ice per min (prescribed)"
        s = f"cloud {where}: LWC {self.lwc_g_m3:.3g} g/m^3, MVD {self.mvd_um:g} um"
        if self.appendix_c:
            s += (f" (Appendix C {self.appendix_c.replace('_', ' ')}, {self.sat_C:g} C, "
                  f"{self.extent_nmi:g} nmi)")
        return s


@dataclass(frozen=True)
class Weather:
    """Temperature profile, cloud layers and clear-air behaviour.

    Attributes
    ----------
    name : str
        Name (file stem or given).
    dT_K : float
        ISA temperature deviation [K] (used when no sounding).
    sounding : tuple of (altitude_m, T_K) or None
        Temperature profile, linear between levels, held beyond.
    layers : tuple of CloudLayer
        The clouds.
    rh_ice : float
        Relative humidity over ice outside cloud (sublimation).
    melt_rate_min_per_min : float or None
        Prescribed clear-air loss [min/min] (the thesis band); None: melting/sublimation physics.
    band_from_params : bool
        The thesis band whose edges and melt rate are the model parameters ``h_ice_min_m``,
        ``h_ice_max_m``, ``melt_rate`` (``p[2:5]``), evaluated exactly as before issue 24.
    """

    name: str = "weather"
    dT_K: float = 0.0
    sounding: tuple[tuple[float, float], ...] | None = None
    layers: tuple[CloudLayer, ...] = ()
    rh_ice: float = RH_ICE_DEFAULT
    melt_rate_min_per_min: float | None = None
    band_from_params: bool = False
    warnings: tuple[str, ...] = field(default=(), compare=False)

    def temperature_K(self, h: Any) -> Any:
        """Static air temperature [K] at altitude ``h`` [m] (CasADi or float)."""
        if self.sounding is None:
            return isa(h).T_K + self.dT_K
        hs = [a for a, _ in self.sounding]
        Ts = [t for _, t in self.sounding]
        if isinstance(h, (ca.SX, ca.MX)):
            hh = ca.fmin(ca.fmax(h, hs[0]), hs[-1])
            out = Ts[0] + 0 * h
            for i in range(len(hs) - 1):
                slope = (Ts[i + 1] - Ts[i]) / (hs[i + 1] - hs[i])
                out = out + slope * (ca.fmin(ca.fmax(hh, hs[i]), hs[i + 1]) - hs[i])
            return out
        return float(np.interp(float(h), hs, Ts))

    def pressure_Pa(self, h: Any) -> Any:
        """Static pressure [Pa]: ISA's at the (pressure) altitude."""
        return isa(h).p_Pa

    def freezing_level_m(self) -> float | None:
        """Lowest altitude [m] at which the profile reaches 0 C from above (None: never)."""
        hs = np.linspace(0.0, H_MAX_M, 20001)
        T = np.array([float(self.temperature_K(float(x))) for x in hs])
        warm = T > 273.15
        idx = np.nonzero(warm[:-1] & ~warm[1:])[0]
        if len(idx) == 0:
            return None
        i = idx[0]
        return float(hs[i] + (273.15 - T[i]) / (T[i + 1] - T[i]) * (hs[i + 1] - hs[i]))

    def describe(self) -> str:
        """A few lines a user can read."""
        t = (f"ISA {self.dT_K:+g} K" if self.sounding is None
             else f"sounding of {len(self.sounding)} levels")
        lines = [f"weather {self.name}: {t}"]
        lines += ["  " + c.describe() for c in self.layers]
        if self.melt_rate_min_per_min is not None:
            lines.append(f"  clear air: ice melts at {self.melt_rate_min_per_min:g} min/min")
        else:
            lines.append(f"  clear air: melts above 0 C, sublimates below (RH over ice "
                         f"{self.rh_ice:g})")
        return "\n".join(lines)


def thesis_band(h_min_m: float = 200.0, h_max_m: float = 5000.0, melt_rate: float = 1.0,
                from_params: bool = False) -> Weather:
    """The thesis's icing band as a weather: 1 min of ice per minute from 200 to 5000 m.

    ``from_params`` makes it the model-parameter band (edges and melt rate from ``p[2:5]``), the
    default weather of every model (bit-for-bit the counter before issue 24).
    """
    return Weather("thesis_band", 0.0, None,
                   (CloudLayer(h_min_m, h_max_m, rate_min_per_min=1.0),),
                   RH_ICE_DEFAULT, melt_rate, from_params)


# --------------------------------------------------------------------------- file format
def available_weathers() -> list[str]:
    """Names of the weathers shipped with casice."""
    return sorted(p.stem for p in _data_dir().glob("*.toml"))


def load_weather(name_or_path: str | os.PathLike[str]) -> Weather:
    """Read a weather file (a shipped name or a path); out-of-envelope clouds warn.

    Raises
    ------
    WeatherDataError
        Unreadable file, unknown key, a number outside :data:`RANGES`, an empty layer.
    """
    path = locate(name_or_path, _data_dir(), "weather", WeatherDataError)
    data = read_toml(path, WeatherDataError)
    return parse_weather(data, str(path), Path(path).stem)


def parse_weather(data: dict[str, Any], file: str = "weather", name: str = "weather"
                  ) -> Weather:
    """A weather from a parsed TOML table (see :func:`load_weather`)."""
    R = RANGES
    top = Table(data, file, error=WeatherDataError)
    top.only(("format", "title", "temperature", "cloud", "clear_air"))
    if top.has("format"):
        top.check(top.num("format") == 1, "format", "must be 1")
    tt = top.sub("temperature", required=False)
    tt.only(("dT_K", "altitude_m", "T_C"))
    dT = tt.num("dT_K", R["temperature.dT_K"], 0.0)
    sounding = None
    if tt.has("altitude_m") or tt.has("T_C"):
        if tt.has("dT_K"):
            raise tt.fail("dT_K", "and a sounding (altitude_m, T_C) are both given; use one")
        hs = tt.nums("altitude_m", R["temperature.altitude_m[i]"])
        Ts = tt.nums("T_C", R["temperature.T_C[i]"])
        tt.check(len(hs) == len(Ts) and len(hs) >= 2, "T_C",
                 f"needs one temperature per altitude_m level (at least 2), got {len(Ts)} for "
                 f"{len(hs)}")
        tt.check(bool(np.all(np.diff(hs) > 0)), "altitude_m", "must be increasing")
        sounding = tuple((float(h), float(t) + 273.15) for h, t in zip(hs, Ts, strict=True))
    layers = []
    msgs: list[str] = []
    for i, c in enumerate(top.array("cloud", max_len=50)):
        c.only(("base_m", "top_m", "lwc_g_m3", "mvd_um", "extent_nmi", "appendix_c", "sat_C",
                "rate_min_per_min"))
        base = c.num("base_m", R["cloud[i].base_m"])
        topm = c.num("top_m", R["cloud[i].top_m"])
        c.check(topm > base, "top_m", f"must be above base_m = {base:g} m, got {topm:g}")
        ext = c.opt_num("extent_nmi", R["cloud[i].extent_nmi"])
        if c.has("rate_min_per_min"):
            for k in ("lwc_g_m3", "mvd_um", "appendix_c", "sat_C"):
                if c.has(k):
                    raise c.fail(k, "does not go with rate_min_per_min (a prescribed rate)")
            layers.append(CloudLayer(base, topm, extent_nmi=ext, rate_min_per_min=c.num(
                "rate_min_per_min", R["cloud[i].rate_min_per_min"])))
            continue
        mvd = c.num("mvd_um", R["cloud[i].mvd_um"])
        kind = c.text("appendix_c", None, APPENDIX_C)
        if kind is not None:
            if c.has("lwc_g_m3"):
                raise c.fail("lwc_g_m3", "does not go with appendix_c (the LWC comes from the "
                                         "Appendix C table); give one")
            sat = c.num("sat_C", R["cloud[i].sat_C"])
            env = appendix_c(kind)
            ext = env.standard_extent_nmi if ext is None else ext
            lwc = env.lwc(sat, mvd, ext)
        else:
            if c.has("sat_C"):
                raise c.fail("sat_C", "goes with appendix_c only (the temperature comes from "
                                      "[temperature])")
            lwc = c.num("lwc_g_m3", R["cloud[i].lwc_g_m3"])
            sat = None
            env = appendix_c("continuous_maximum")
        layer = CloudLayer(base, topm, lwc, mvd, ext, kind, sat)
        w_tmp = Weather(name, dT, sounding)
        t_cloud = sat if sat is not None else float(
            w_tmp.temperature_K(0.5 * (base + topm))) - 273.15
        bad = env.violations(base, topm, t_cloud, mvd, lwc, ext)
        if bad:
            m = (f"{file}: cloud[{i}] leaves the 14 CFR 25 Appendix C "
                 f"{env.kind.replace('_', ' ')} envelope: {'; '.join(bad)} (accepted)")
            msgs.append(m)
            warnings.warn(m, WeatherWarning, stacklevel=2)
        layers.append(layer)
    ca_t = top.sub("clear_air", required=False)
    ca_t.only(("rh_ice", "melt_rate_min_per_min"))
    rh = ca_t.num("rh_ice", R["clear_air.rh_ice"], RH_ICE_DEFAULT)
    melt = ca_t.opt_num("melt_rate_min_per_min", R["clear_air.melt_rate_min_per_min"])
    return Weather(name, dT, sounding, tuple(layers), rh, melt, False, tuple(msgs))


# --------------------------------------------------------------------------- the counter rate
def ice_rate_expression(weather: Weather, h: Any, V: Any, t_min: Any, chord_m: float,
                        thickness_ratio: float, t_max_min: float, anti_ice: Any = 0.0,
                        smooth_m: float | None = None) -> Any:
    """d t_ice / d t [min per s] from the weather (CasADi): growth in cloud, loss outside.

    Growth is the sum over the layers containing ``h`` of each layer's rate (prescribed, or
    :func:`casice.model.accretion.accretion`'s ``ice_rate_min_per_min``), stopped at ``t_max_min``
    (the counter holds at its cap) and by ``anti_ice`` (1: the protected surfaces grow none).
    Outside every cloud the counter loses the prescribed melt rate, or
    :func:`casice.model.accretion.clear_air_loss_mm_min` / 1.27 mm; never below 0 (the loss stops
    at t = 0, as the band's). ``smooth_m``: cloud edges as tanh ramps of that width [m] (for
    IPOPT), else exact switches.
    """
    from .accretion import T_ICE_MM, accretion, clear_air_loss_mm_min

    T = weather.temperature_K(h)
    p = weather.pressure_Pa(h)
    grow = 0.0
    inside_any = 0.0
    for c in weather.layers:
        if smooth_m is None:
            inside = ca.if_else(ca.logic_and(h >= c.base_m, h <= c.top_m), 1.0, 0.0)
        else:
            inside = (0.5 * (1 + ca.tanh((h - c.base_m) / smooth_m))
                      * 0.5 * (1 + ca.tanh((c.top_m - h) / smooth_m)))
        if c.rate_min_per_min is not None:
            r = c.rate_min_per_min
        else:
            r = accretion(V, T, p, c.lwc_g_m3 * 1e-3, c.mvd_um * 1e-6, chord_m,
                          thickness_ratio)["ice_rate_min_per_min"]
        grow = grow + inside * r
        inside_any = inside_any + inside
    inside_any = ca.fmin(inside_any, 1.0)
    cap = ca.if_else(t_min < t_max_min, 1.0, 0.0)
    grow = grow * cap * (1.0 - anti_ice)
    if weather.melt_rate_min_per_min is not None:
        loss = weather.melt_rate_min_per_min + 0 * h
    else:
        loss = clear_air_loss_mm_min(V, T, p, chord_m, thickness_ratio, weather.rh_ice) / T_ICE_MM
    # the loss stops at zero ice: a switch, or (smooth, for IPOPT) tanh(t / 0.005 min) as the
    # band's smooth counter (casice.simulation.escape.smooth_ice_rate)
    has_ice = ca.if_else(t_min > 0, 1.0, 0.0) if smooth_m is None else ca.tanh(t_min / 0.005)
    if weather.layers and all(c.rate_min_per_min is not None for c in weather.layers) \
            and smooth_m is None and weather.melt_rate_min_per_min is not None:
        # a prescribed band: exactly the pre-issue-24 counter (inside: grow; outside: melt)
        return ca.if_else(inside_any > 0.5, grow, -loss * has_ice) / 60.0
    # in cloud above 0 C nothing freezes: the physics gives 0 growth there and the ice melts
    warm = ca.if_else(T > 273.15, 1.0, 0.0)
    shrink = (1.0 - inside_any) + inside_any * warm
    return (grow - shrink * loss * has_ice) / 60.0
