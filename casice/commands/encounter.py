"""``casice encounter``: ice accretion in a weather and the time until level flight is lost."""

from __future__ import annotations

import argparse

from .common import (
    CliError,
    add_model_options,
    bounded_float,
    build_model_from_args,
    condition_defaults,
    print_json,
    range_help,
)

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "encounter", help="accretion rate in a weather and the time until level flight is lost",
        description="Droplet impingement and Messinger freezing at one speed and altitude "
                    "(FAA Icing Handbook method; docs/weather.md): the accretion rate and its "
                    "intensity, the minutes of flight until level flight is lost with and "
                    "without anti-ice (its bleed included), and the stall margin then. Give "
                    "--weather FILE, or --lwc, --mvd and --sat together.")
    add_model_options(p)
    p.add_argument("--weather", default=None, metavar="NAME|FILE",
                   help="shipped weather name (thesis_band, severe_reference, "
                        "freezing_level_2000m) or weather .toml file")
    p.add_argument("--lwc", type=bounded_float("--lwc", 0.0, 5.0, "g/m^3", why="liquid water "
                   "content; Appendix C intermittent maximum reaches 2.9"), default=None,
                   metavar="G_M3", help=f"liquid water content, {range_help('--lwc')}")
    p.add_argument("--mvd", type=bounded_float("--mvd", 1.0, 500.0, "um", why="median volumetric "
                   "diameter; Appendix C 15-50, freezing drizzle to 500"), default=None,
                   metavar="UM", help=f"median volumetric diameter, {range_help('--mvd')}")
    p.add_argument("--sat", type=bounded_float("--sat", -60.0, 30.0, "degC", why="static air "
                   "temperature"), default=None, metavar="DEGC",
                   help=f"static air temperature, {range_help('--sat')}")
    p.add_argument("--altitude", type=bounded_float("--altitude"), default=None, metavar="M",
                   help=f"altitude, {range_help('--altitude')} (default: the aircraft's "
                        f"reference)")
    p.add_argument("--speed", type=bounded_float("--speed"), default=None, metavar="M_S",
                   help=f"true airspeed, {range_help('--speed')} (default: the aircraft's "
                        f"reference)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def _weather(args: argparse.Namespace):
    from ..analysis.icing_encounter import point_weather
    from ..model.weather import WeatherDataError, load_weather

    point = [args.lwc, args.mvd, args.sat]
    if args.weather is not None:
        if any(v is not None for v in point):
            raise CliError("encounter: give --weather or --lwc/--mvd/--sat, not both")
        try:
            return load_weather(args.weather)
        except WeatherDataError as exc:
            raise CliError(f"--weather: {exc}") from None
    if any(v is None for v in point):
        missing = [n for n, v in zip(("--lwc", "--mvd", "--sat"), point, strict=True)
                   if v is None]
        raise CliError(f"encounter: needs --weather FILE, or --lwc, --mvd and --sat together "
                       f"(missing {', '.join(missing)})")
    return point_weather(args.lwc, args.mvd, args.sat)


def _ice_range_min(model) -> float:
    """The ice time [min] up to which the model's icing effects change (held beyond): the
    range the margins search for the loss of level flight (casice.trimming.margins)."""
    ip = model.icing.params
    return ip.t_model_max_min if model.icing.extrapolated else min(ip.t_severe_min,
                                                                   ip.t_model_max_min)


def loss_sentence(e, t_range_min: float) -> str:
    """When level flight is lost without anti-ice, in words (from the encounter's numbers).

    Three kinds of "never" differ: level flight held at every ice time of the model's range
    (``t_ice_level_loss_min`` None), no ice growing here (the rate is 0), or lost at once.
    """
    t_ice, t_fly = e.t_ice_level_loss_min, e.t_level_flight_lost_min
    margin = ("" if e.stall_margin_deg is None
              else f"; stall margin then {e.stall_margin_deg:.2f} deg")
    if t_ice is None:
        return (f"without anti-ice level flight is never lost within the model's range: it "
                f"holds at every ice time up to {t_range_min:g} min, beyond which the icing "
                f"effects are held")
    if t_ice == 0.0:
        return "without anti-ice level flight is lost at once: the clean aircraft cannot hold it"
    if t_fly is None:
        return (f"without anti-ice level flight is never lost here: no ice grows (it would be "
                f"lost at ice time {t_ice:.2f} min){margin}")
    return (f"without anti-ice level flight is lost after {t_fly:.2f} min of flight (ice time "
            f"{t_ice:.2f} min){margin}")


def anti_ice_sentence(e, t_range_min: float) -> str:
    """With anti-ice (its bleed included), in words (from the encounter's numbers)."""
    b = e.anti_ice_bleed
    head = f"with anti-ice (bleed {b:g}: thrust x {1 - b:g}): "
    t_b = e.t_ice_level_loss_bleed_min
    if e.t_level_flight_lost_anti_ice_min == 0.0:
        return head + "level flight is lost at once (the bleed alone is too much)"
    if t_b is None:
        return (head + f"never lost (no growth); the bled aircraft would hold it at every ice "
                f"time up to {t_range_min:g} min")
    return (head + f"never lost (no growth); the bled aircraft would lose it at ice time "
            f"{t_b:.2f} min")


def run(args: argparse.Namespace) -> int:
    from ..analysis.icing_encounter import weather_encounter

    wx = _weather(args)
    model = build_model_from_args(args)
    h, V = condition_defaults(model, args)
    e = weather_encounter(wx, V, h, model)
    d = e.to_dict()
    if args.json:
        print_json(d)
        return 0
    print(f"encounter at {V:g} m/s, {h:g} m, SAT {e.sat_C:.1f} C"
          + (f", LWC {e.lwc_g_m3:g} g/m^3, MVD {e.mvd_um:g} um" if e.lwc_g_m3 else
             ", outside any physical cloud layer"))
    print(f"  K0 {d['K0']:.4f}, collection efficiency {d['collection_efficiency']:.3f}, "
          f"stagnation {d['stagnation_collection_efficiency']:.3f}, water catch "
          f"{d['water_catch_kg_s_m'] * 1e3:.3f} g/s per m of span")
    ff = d["freezing_fraction"]
    kind = "rime" if ff >= 1.0 else ("glaze" if ff > 0 else "no freezing")
    print(f"  freezing fraction {ff:.3f} ({kind}); accretion {d['ice_rate_mm_min']:.3f} mm/min "
          f"at the leading edge: {e.intensity}, {d['ice_rate_min_per_min']:.3f} min of ice "
          f"time per minute")
    t_range = _ice_range_min(model)
    print(f"  {loss_sentence(e, t_range)}")
    print(f"  {anti_ice_sentence(e, t_range)}")
    if e.eta_per_min is not None:
        at_loss = ("level flight is not lost, so eta rises to its final value and is held"
                   if e.eta_at_level_flight_lost is None
                   else f"{e.eta_at_level_flight_lost:.4f} when level flight is lost")
        print(f"  Bragg's eta (icing model {model.icing_model}): {e.eta_per_min:.4f} per minute "
              f"in this cloud; {at_loss}")
    return 0
