"""Stage 14: ice from the weather — minutes of level flight across the 14 CFR 25 Appendix C
continuous-maximum envelope (casice.model.accretion, docs/weather.md).

The loss of level flight at the study condition is an ice time, the weather's only part is the
rate at which the counter reaches it. So two bisections on the ice time (the aircraft as it
is, and with the anti-ice bleed: thrust x (1 - b)) and one vectorised evaluation of
``casice_accretion`` over an LWC x MVD grid give the whole map: minutes of flight until level
flight is lost = t_ice_loss / rate. With anti-ice on the counter does not grow, so the map with
anti-ice is the latest minute at which it can be switched on and still keep level flight (the
ice then held is what the bled aircraft can carry).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import prose
from ..context import ReportContext
from ..document import Section

__all__ = ["SAT_C", "WeatherMapResult", "compute", "map_numbers", "summary", "write"]

#: Static air temperatures of the map [degC] (both inside the continuous-maximum envelope at
#: the study altitude, whose warmest temperature falls from 0 C at 12,000 ft to -20 C at
#: 22,000 ft).
SAT_C: tuple[float, ...] = (-10.0, -20.0)
#: The map's axes: MVD over the envelope's 15-40 um, LWC from a trace to above the envelope's
#: largest value at these temperatures (0.59 g/m^3 at -10 C, 15 um).
MVD_UM: tuple[float, float] = (15.0, 40.0)
LWC_G_M3: tuple[float, float] = (0.005, 0.7)
#: Grid points (LWC, MVD); full and quick runs are both cheap (one mapped evaluation).
GRID = {False: (140, 51), True: (70, 26)}
#: Bisection steps for the LWC of a boundary (rime/glaze, 1 min of ice per minute):
#: 0.7 / 2^30 g/m^3, far below anything the figure or the sentences resolve.
_BISECT = 30


@dataclass(frozen=True)
class WeatherMapResult:
    """The map and the numbers its sentences are made from.

    Attributes
    ----------
    lwc_g_m3, mvd_um : numpy.ndarray
        The grid's axes [g/m^3], [um].
    rate : dict
        SAT [degC] -> ice-time rate [min of ice per min], shape (n_mvd, n_lwc).
    freezing_fraction : dict
        SAT -> stagnation freezing fraction [-] (1 rime, below glaze), same shape.
    numbers : dict
        JSON-ready: the loss ice times, and per SAT the envelope's edge, the rime/glaze and
        the thesis-band boundaries (:func:`map_numbers`).
    seconds : dict
        What each part took [s] (the two bisections, the map).
    """

    lwc_g_m3: np.ndarray
    mvd_um: np.ndarray
    rate: dict[float, np.ndarray]
    freezing_fraction: dict[float, np.ndarray]
    numbers: dict[str, Any]
    seconds: dict[str, float]

    def minutes(self, sat_C: float, bleed: bool = False) -> np.ndarray | None:
        """Minutes of flight until level flight is lost (``bleed``: the latest minute to switch
        anti-ice on) over the grid; inf where no ice grows; None when the loss ice time is not
        a positive number (never lost, or lost at once)."""
        t = self.numbers["t_ice_loss_bleed_min" if bleed else "t_ice_loss_min"]
        if t is None or t <= 0:
            return None
        with np.errstate(divide="ignore"):
            return np.where(self.rate[sat_C] > 0, t / self.rate[sat_C], np.inf)


def _bisect_lwc(f: Any, sat_C: float, mvd_um: np.ndarray, h: float, V: float, key: str,
                target: float, lo: float, hi: float) -> list[float | None]:
    """For each MVD the LWC [g/m^3] in [lo, hi] where output ``key`` crosses ``target`` (rate:
    increasing in LWC; freezing fraction: decreasing), None where it does not cross."""
    from ...model.atmosphere import isa

    n = len(mvd_um)
    F = f.map(n)
    p = float(isa(h).p_Pa)

    def at(lwc: np.ndarray) -> np.ndarray:
        r = F(V_m_s=np.full((1, n), V), T_K=np.full((1, n), sat_C + 273.15),
              p_Pa=np.full((1, n), p), lwc_kg_m3=lwc.reshape(1, -1) * 1e-3,
              mvd_m=mvd_um.reshape(1, -1) * 1e-6)
        return np.asarray(r[key]).ravel()

    a, b = np.full(n, lo), np.full(n, hi)
    ya, yb = at(a) - target, at(b) - target
    cross = np.sign(ya) != np.sign(yb)
    for _ in range(_BISECT):
        m = 0.5 * (a + b)
        ym = at(m) - target
        left = np.sign(ym) == np.sign(ya)
        a, ya = np.where(left, m, a), np.where(left, ym, ya)
        b = np.where(left, b, m)
    return [float(0.5 * (x + y)) if c else None for x, y, c in zip(a, b, cross, strict=True)]


def compute(ctx: ReportContext) -> WeatherMapResult:
    """The two loss ice times, the accretion over the grid, the envelope and boundaries."""
    import time

    from ...model.accretion import accretion_function
    from ...model.atmosphere import isa
    from ...model.ice_protection import bled_aircraft
    from ...model.symbolic_model import Model
    from ...model.weather import appendix_c
    from ...trimming.api import max_exposure

    m = ctx.model
    h, V = ctx.condition
    secs: dict[str, float] = {}
    t0 = time.perf_counter()
    # the report's model without and with the bleed (same icing model, weather irrelevant:
    # the loss is an ice time)
    base = m.unbled_aircraft
    bled = Model(bled_aircraft(base), m.icing, m.icing_preset, m.control_icing, m.icing_model,
                 m.weather, True, base)
    unbled = m if not m.anti_ice else Model(base, m.icing, m.icing_preset, m.control_icing,
                                            m.icing_model, m.weather, False, base)
    t_hi = m.t_model_max_min
    loss = {}
    for key, mod in (("", unbled), ("_bleed", bled)):
        e = max_exposure(mod, altitude_m=h, speed_m_s=V, t_hi=t_hi)
        t = None if e.binding is None else float(e.t_max_min)  # None: held to t_hi
        loss[f"t_ice_loss{key}_min"] = t
        loss[f"binding{key}"] = e.binding
        secs[f"bisection{key or '_unbled'}"] = time.perf_counter() - t0
        t0 = time.perf_counter()
    f = accretion_function(base.accretion_chord_m, base.thickness_ratio)
    n_l, n_d = GRID[ctx.quick]
    lwc = np.linspace(*LWC_G_M3, n_l)
    mvd = np.linspace(*MVD_UM, n_d)
    L, D = np.meshgrid(lwc, mvd)
    N = L.size
    F = f.map(N)
    p = float(isa(h).p_Pa)
    env = appendix_c("continuous_maximum")
    rate, ff, per_sat = {}, {}, []
    for sat in SAT_C:
        r = F(V_m_s=np.full((1, N), V), T_K=np.full((1, N), sat + 273.15),
              p_Pa=np.full((1, N), p), lwc_kg_m3=L.reshape(1, -1) * 1e-3,
              mvd_m=D.reshape(1, -1) * 1e-6)
        rate[sat] = np.asarray(r["ice_rate_min_per_min"]).reshape(L.shape)
        ff[sat] = np.asarray(r["freezing_fraction"]).reshape(L.shape)
        # the envelope's edge: its largest LWC at each MVD (17.4 nmi)
        cap = np.array([env.lwc(sat, d) for d in mvd])
        Fe = f.map(n_d)
        re = Fe(V_m_s=np.full((1, n_d), V), T_K=np.full((1, n_d), sat + 273.15),
                p_Pa=np.full((1, n_d), p), lwc_kg_m3=cap.reshape(1, -1) * 1e-3,
                mvd_m=mvd.reshape(1, -1) * 1e-6)
        per_sat.append({
            "sat_C": sat,
            "edge": {"mvd_um": mvd.tolist(), "lwc_g_m3": cap.tolist(),
                     "rate_min_per_min": np.asarray(re["ice_rate_min_per_min"]).ravel().tolist(),
                     "freezing_fraction": np.asarray(re["freezing_fraction"]).ravel().tolist()},
            # rime (n = 1, the model's clamp) below this LWC, glaze above
            "rime_lwc_g_m3": _bisect_lwc(f, sat, mvd, h, V, "freezing_fraction", 1.0 - 1e-9,
                                         *LWC_G_M3),
            # the thesis band's 1 min of ice per minute
            "thesis_lwc_g_m3": _bisect_lwc(f, sat, mvd, h, V, "ice_rate_min_per_min", 1.0,
                                           *LWC_G_M3),
        })
    secs["map"] = time.perf_counter() - t0
    numbers = map_numbers(h, V, base.anti_ice_bleed, t_hi, loss, per_sat, LWC_G_M3[1])
    numbers["envelope_altitude_ft"] = list(env.pressure_altitude_ft)
    return WeatherMapResult(lwc, mvd, rate, ff, numbers, secs)


def map_numbers(altitude_m: float, speed_m_s: float, bleed: float, t_range_min: float,
                loss: dict[str, Any], per_sat: list[dict[str, Any]],
                lwc_max_g_m3: float) -> dict[str, Any]:
    """The JSON numbers the sentences are made from (:func:`casice.report.prose.weather_map`):
    the loss ice times, and per SAT the envelope's edge, the shortest and longest time on it,
    with and without anti-ice."""
    t, tb = loss["t_ice_loss_min"], loss["t_ice_loss_bleed_min"]
    out_sat = []
    for s in per_sat:
        e = s["edge"]
        rates = np.asarray(e["rate_min_per_min"])
        i_fast, i_slow = int(np.argmax(rates)), int(np.argmin(rates))

        def pt(i: int, e: dict[str, Any] = e) -> dict[str, float]:
            return {"mvd_um": e["mvd_um"][i], "lwc_g_m3": e["lwc_g_m3"][i],
                    "rate_min_per_min": e["rate_min_per_min"][i],
                    "freezing_fraction": e["freezing_fraction"][i]}

        reach = [m for m, r in zip(e["mvd_um"], rates, strict=True) if r >= 1.0]
        out_sat.append({**s, "fastest": pt(i_fast), "slowest": pt(i_slow),
                        "edge_mvd_at_thesis_rate_um": ([min(reach), max(reach)] if reach
                                                       else None)})
    return {"altitude_m": altitude_m, "speed_m_s": speed_m_s, "bleed": bleed,
            "t_range_min": t_range_min, "t_ice_loss_min": t, "binding": loss["binding"],
            "t_ice_loss_bleed_min": tb, "binding_bleed": loss["binding_bleed"],
            "lwc_max_g_m3": lwc_max_g_m3, "sats": out_sat}


def _rows(r: WeatherMapResult) -> list[dict[str, Any]]:
    rows = []
    for sat in SAT_C:
        mins, mins_b = r.minutes(sat), r.minutes(sat, bleed=True)
        for i, d in enumerate(r.mvd_um):
            for j, lwc in enumerate(r.lwc_g_m3):
                rows.append({"sat_C": sat, "mvd_um": d, "lwc_g_m3": lwc,
                             "ice_rate_min_per_min": r.rate[sat][i, j],
                             "freezing_fraction": r.freezing_fraction[sat][i, j],
                             "t_level_flight_lost_min": None if mins is None else mins[i, j],
                             "t_anti_ice_latest_min": None if mins_b is None else mins_b[i, j]})
    return rows


def _edge_rows(r: WeatherMapResult) -> list[dict[str, Any]]:
    n = r.numbers
    t, tb = n["t_ice_loss_min"], n["t_ice_loss_bleed_min"]
    rows = []
    for s in n["sats"]:
        for which in ("fastest", "slowest"):
            q = s[which]
            rate = q["rate_min_per_min"]
            rows.append({
                "sat": f"{s['sat_C']:g}", "point": "shortest" if which == "fastest" else "longest",
                "mvd": f"{q['mvd_um']:.1f}", "lwc": f"{q['lwc_g_m3']:.3f}",
                "n": f"{q['freezing_fraction']:.3f}", "rate": f"{rate:.3f}",
                "lost": "never" if t is None or rate <= 0 else f"{t / rate:.2f}",
                "latest": "never" if tb is None or rate <= 0 else f"{tb / rate:.2f}"})
    return rows


def write(ctx: ReportContext, r: WeatherMapResult, sec: Section) -> None:
    """The findings, the table of the envelope's extremes, the map's data and figure."""
    from ...io.tables import markdown_table
    from ...plots.weather import fig_weather_map

    n = r.numbers
    said = [prose.weather_map(n, i) for i in range(prose.weather_map_count(n))]
    sec.p("How long level flight lasts in an icing cloud, from the cloud itself: the FAA "
          "Icing Handbook's impingement and Messinger's freezing balance at the wing's "
          "stagnation line give the accretion rate, mapped onto the thesis's ice time (1 min "
          "of ice = 1.27 mm, a severe encounter; docs/weather.md). The loss of level flight at "
          "the study condition is an ice time found by bisecting trims, once as the aircraft "
          "is and once with the anti-ice bleed (thrust x (1 - b)). The map spans the 14 CFR 25 "
          "Appendix C continuous maximum (Figure 1, 17.4 nmi; the hatched region lies above "
          "its largest LWC).", *said)
    sec.table(markdown_table(_edge_rows(r), None, [
        "SAT [C]", "on the envelope's edge", "MVD [um]", "LWC [g/m^3]", "freezing fraction",
        "rate [min of ice/min]", "level flight lost after [min]",
        "anti-ice on by [min] (bleed included)"]))
    ctx.write_csv("weather_map.csv", _rows(r))
    ctx.write_csv("weather_map_edge.csv", [
        {"sat_C": s["sat_C"], "mvd_um": d, "lwc_g_m3": lw, "ice_rate_min_per_min": rt,
         "freezing_fraction": fz, "rime_below_lwc_g_m3": rb, "thesis_rate_lwc_g_m3": tl}
        for s in n["sats"] for d, lw, rt, fz, rb, tl in zip(
            s["edge"]["mvd_um"], s["edge"]["lwc_g_m3"], s["edge"]["rate_min_per_min"],
            s["edge"]["freezing_fraction"], s["rime_lwc_g_m3"], s["thesis_lwc_g_m3"],
            strict=True)])
    ctx.figure(sec, fig_weather_map(r, ctx.model.aircraft.title), "weather_map",
               f"Minutes of level flight at {n['altitude_m']:g} m and {n['speed_m_s']:g} m/s "
               "until it is lost (left), and the latest minute at which anti-ice, its bleed "
               "included, can be switched on and still keep it (right), over LWC and MVD at "
               "-10 and -20 C. Black line: the Appendix C continuous maximum's largest LWC "
               "(hatched above it); black dashed: freezing fraction 1 (rime below, glaze "
               "above), bisected on the model; magenta: the thesis band's 1 min of ice per "
               "minute; star: the "
"severe reference encounter (docs/weather.md).")


def summary(ctx: ReportContext, r: WeatherMapResult) -> dict[str, Any]:
    """``summary.json`` entry ``weather``: the loss ice times, the envelope's extremes, the
    stage's parts' times."""
    n = r.numbers
    out = {k: n[k] for k in ("altitude_m", "speed_m_s", "bleed", "t_ice_loss_min", "binding",
                             "t_ice_loss_bleed_min", "binding_bleed")}
    ranges = {}
    for sat in SAT_C:
        mins = r.minutes(sat)
        inside = r.lwc_g_m3[None, :] <= np.array(
            next(s for s in n["sats"] if s["sat_C"] == sat)["edge"]["lwc_g_m3"])[:, None]
        ranges[f"{sat:g}"] = (None if mins is None else
                              {"min_on_map": float(np.min(mins[inside])),
                               "max_on_map": float(np.max(mins[inside]))})
    out["minutes_inside_envelope"] = ranges
    out["edge"] = {f"{s['sat_C']:g}": {"fastest": s["fastest"], "slowest": s["slowest"]}
                   for s in n["sats"]}
    out["seconds"] = r.seconds
    return {"weather": out}
