"""How long level flight lasts in a given weather: the numbers of ``casice encounter``.

At one speed and altitude, the accretion of :mod:`casice.model.accretion` in the weather's cloud
gives
the ice counter's rate (minutes of ice time per minute of flight). The live envelope margins
(:mod:`casice.trimming.margins`, an exact local solve) at the clean level trim give the ice time at
which
level flight at that speed and altitude is lost; divided by the rate it is the flight time left.
With anti-ice on, the counter does not grow and the bleed multiplies the available thrust by
``1 - b``: level flight is then lost at once (the bleed alone is too much) or never; the ice
time the bled aircraft could stand is reported too. The stall margin is the iced stall angle
minus the level-trim angle of attack at the ice time of the loss.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model.accretion import ACCRETION_OUTPUTS, accretion_function, intensity_word
from ..model.atmosphere import H_MAX_M
from ..model.symbolic_model import Model, build_model
from ..model.weather import CloudLayer, Weather
from ..trimming.margins import margins as live_margins

__all__ = ["EncounterPoint", "point_weather", "weather_encounter"]


def point_weather(lwc_g_m3: float, mvd_um: float, sat_C: float) -> Weather:
    """A cloud at every altitude with this LWC and MVD, at a uniform temperature ``sat_C``."""
    T = sat_C + 273.15
    return Weather("point", 0.0, ((0.0, T), (H_MAX_M, T)),
                   (CloudLayer(0.0, H_MAX_M, lwc_g_m3, mvd_um),))


@dataclass(frozen=True)
class EncounterPoint:
    """The numbers of one encounter (SI and units in the names); ``to_dict`` for JSON."""

    speed_m_s: float
    altitude_m: float
    sat_C: float
    lwc_g_m3: float
    mvd_um: float
    accretion: dict[str, float]
    intensity: str
    anti_ice_bleed: float
    t_ice_level_loss_min: float | None
    t_ice_level_loss_bleed_min: float | None
    t_level_flight_lost_min: float | None
    t_level_flight_lost_anti_ice_min: float | None
    stall_margin_deg: float | None
    eta_per_min: float | None = None
    eta_at_level_flight_lost: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the issue's keys first)."""
        a = self.accretion
        return {
            "collection_efficiency": a["collection_efficiency"],
            "stagnation_collection_efficiency": a["stagnation_collection_efficiency"],
            "water_catch_kg_s_m": a["water_catch_kg_s_m"],
            "freezing_fraction": a["freezing_fraction"],
            "ice_rate_min_per_min": a["ice_rate_min_per_min"],
            "t_level_flight_lost_min": self.t_level_flight_lost_min,
            "t_level_flight_lost_anti_ice_min": self.t_level_flight_lost_anti_ice_min,
            "ice_rate_mm_min": a["ice_rate_mm_min"],
            "intensity": self.intensity,
            "stall_margin_deg": self.stall_margin_deg,
            "t_ice_level_loss_min": self.t_ice_level_loss_min,
            "t_ice_level_loss_bleed_min": self.t_ice_level_loss_bleed_min,
            "anti_ice_bleed": self.anti_ice_bleed,
            "eta_per_min": self.eta_per_min,
            "eta_at_level_flight_lost": self.eta_at_level_flight_lost,
            "K0": a["K0"], "K": a["K"], "Re_d": a["Re_d"], "lambda_ratio": a["lambda_ratio"],
            "h_c_W_m2K": a["h_c_W_m2K"],
            "condition": {"speed_m_s": self.speed_m_s, "altitude_m": self.altitude_m,
                          "sat_C": self.sat_C, "lwc_g_m3": self.lwc_g_m3,
                          "mvd_um": self.mvd_um},
        }


def _level_loss(model: Model, h: float, V: float) -> tuple[float | None, Any]:
    """Ice time [min] at which level flight at (V, h) is lost (None: never; 0: already)."""
    from ..trimming.api import TrimError, trim
    from ..trimming.margins import MARGIN_NAMES

    try:
        tr = trim(model, altitude_m=h, speed_m_s=V, t_ice_min=0.0)
    except TrimError:
        return 0.0, None
    m = np.asarray(live_margins(model)(tr.x, tr.u, model.p(t_ice_min=0.0))).ravel()
    t = float(m[MARGIN_NAMES.index("t_ice_level_loss_min")])
    return (None if math.isinf(t) else t), tr


def weather_encounter(weather: Weather, speed_m_s: float, altitude_m: float,
                      model: Model | None = None) -> EncounterPoint:
    """Accretion, intensity and the time to the loss of level flight, with and without anti-ice.

    Parameters
    ----------
    weather : Weather
        The weather (the cloud layers at ``altitude_m`` are used; none: no accretion).
    speed_m_s, altitude_m : float
        True airspeed [m/s] and altitude [m] of the level flight.
    model : Model, optional
        The aircraft model (default the Citation II, icing "all"); its weather is replaced.
    """
    from ..trimming.api import TrimError, trim

    base = model if model is not None else build_model()
    kw = dict(aircraft=base.unbled_aircraft, icing=base.icing_preset,
              control_icing=base.control_icing, icing_model=base.icing_model)
    m_off = build_model(**kw, weather=weather)
    m_on = build_model(**kw, weather=weather, anti_ice=True)
    ac = m_off.aircraft
    T = float(weather.temperature_K(altitude_m))
    p = float(weather.pressure_Pa(altitude_m))
    f = accretion_function(ac.accretion_chord_m, ac.thickness_ratio)
    acc = dict.fromkeys(ACCRETION_OUTPUTS, 0.0)
    lwc = mvd = 0.0
    for c in weather.layers:
        if c.base_m <= altitude_m <= c.top_m and c.rate_min_per_min is None:
            r = f(V_m_s=speed_m_s, T_K=T, p_Pa=p, lwc_kg_m3=c.lwc_g_m3 * 1e-3,
                  mvd_m=c.mvd_um * 1e-6)
            acc = {k: float(r[k]) for k in ACCRETION_OUTPUTS}
            lwc, mvd = c.lwc_g_m3, c.mvd_um
            break
    rate = 60.0 * float(m_off.ice_rate(altitude_m, speed_m_s, 0.0, m_off.p()))  # [min/min]
    acc["ice_rate_min_per_min"] = rate
    t_loss, _ = _level_loss(m_off, altitude_m, speed_m_s)
    t_loss_b, _ = _level_loss(m_on, altitude_m, speed_m_s)
    if t_loss is None:
        lost = None
    elif t_loss == 0.0:
        lost = 0.0
    else:
        lost = t_loss / rate if rate > 0 else None
    lost_ai = 0.0 if t_loss_b == 0.0 else None  # anti-ice on: the counter does not grow
    margin = None
    if t_loss is not None and t_loss > 0:
        try:  # just inside the loss: the level trim at full throttle
            tr = trim(m_off, altitude_m=altitude_m, speed_m_s=speed_m_s,
                      t_ice_min=max(t_loss - 1e-4, 0.0))
            y = m_off.outputs(tr.x, tr.u, m_off.p(t_ice_min=max(t_loss - 1e-4, 0.0)))
            margin = math.degrees(float(y["stall_margin"]))
        except TrimError:
            margin = None
    eta_rate = eta_lost = None
    if m_off.icing.eta(0.0) is not None:  # Bragg's eta (the eta-k set): its rate in this
        # weather (held at its final value past t_linear's hold) and its value at the loss
        pi = m_off.icing.params
        eta_rate = pi.eta_final / pi.t_transient_min * rate
        if t_loss is not None:
            eta_lost = float(m_off.icing.eta(t_loss))
    return EncounterPoint(speed_m_s, altitude_m, T - 273.15, lwc, mvd, acc,
                          intensity_word(acc["ice_rate_mm_min"]), ac.anti_ice_bleed, t_loss,
                          t_loss_b, lost, lost_ai, margin, eta_rate, eta_lost)
