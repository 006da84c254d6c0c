"""The Fly panel: pilot inputs as scenarios, their TOML export, and the runs it plots.

A Fly run is a :class:`casice.simulation.scenarios.Scenario` built from the current configuration
and
the chosen pilot input, parsed by :func:`casice.simulation.scenarios.parse_scenario` from the same
dict
that :func:`scenario_toml` writes; so ``casice simulate exported.toml`` runs exactly what the
page plotted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .config import ExploreConfig

__all__ = [
    "FLY_SERIES",
    "INPUT_CHOICES",
    "FlyError",
    "FlyRequest",
    "FlyRun",
    "parse_fly_request",
    "run_fly",
    "scenario_dict",
    "scenario_toml",
    "series",
]

#: Pilot inputs of the Fly panel: value -> (label, scenario target, shape).
INPUT_CHOICES: dict[str, tuple[str, str | None, str | None]] = {
    "none": ("none (trim hold)", None, None),
    "elevator_doublet": ("elevator doublet", "de", "doublet"),
    "aileron_doublet": ("aileron doublet", "da", "doublet"),
    "rudder_doublet": ("rudder doublet", "dr", "doublet"),
    "elevator_step": ("elevator step", "de", "step"),
    "elevator_pulse": ("elevator pulse", "de", "pulse"),
    "aileron_step": ("aileron step", "da", "step"),
    "rudder_pulse": ("rudder pulse", "dr", "pulse"),
}

#: Plotted series: (key, label, state index, scale to the plotted unit, unit).
FLY_SERIES: tuple[tuple[str, str, int, float, str], ...] = (
    ("V", "speed V", 0, 1.0, "m/s"),
    ("alpha", "angle of attack α", 1, 180.0 / math.pi, "deg"),
    ("q", "pitch rate q", 4, 180.0 / math.pi, "deg/s"),
    ("p", "roll rate p", 3, 180.0 / math.pi, "deg/s"),
    ("r", "yaw rate r", 5, 180.0 / math.pi, "deg/s"),
    ("beta", "sideslip β", 2, 180.0 / math.pi, "deg"),
    ("phi", "bank φ", 6, 180.0 / math.pi, "deg"),
    ("h", "altitude h", 11, 1.0, "m"),
)

_DURATION_RANGE_S = (5.0, 600.0)
_AMPLITUDE_RANGE_DEG = (0.1, 15.0)


class FlyError(ValueError):
    """A Fly request that cannot be run (bad value or an unsupported initial condition)."""


@dataclass(frozen=True)
class FlyRequest:
    """What the Fly panel asks for.

    Attributes
    ----------
    pilot_input : str
        A key of :data:`INPUT_CHOICES`, or ``scenario:NAME`` for a shipped scenario.
    amplitude_deg, start_s, input_duration_s : float
        Surface increment [deg], start time [s] and length of doublet/pulse [s].
    duration_s : float
        Simulated time [s].
    live_ice : bool
        Let the ice counter run (grows inside the icing band) instead of holding it.
    """

    pilot_input: str = "elevator_doublet"
    amplitude_deg: float = 2.0
    start_s: float = 1.0
    input_duration_s: float = 2.0
    duration_s: float = 60.0
    live_ice: bool = False


def _num(d: dict[str, Any], k: str, default: float, lo: float, hi: float, label: str,
         unit: str) -> float:
    v = d.get(k, default)
    shown = repr(v) if len(repr(v)) <= 60 else f"{repr(v)[:40]}... ({len(repr(v))} characters)"
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise FlyError(f"{label} must be a number [{unit}], got {shown}") from None
    except OverflowError:  # an integer past any float
        x = math.inf
    if isinstance(v, bool) or not math.isfinite(x) or not lo <= x <= hi:
        raise FlyError(f"{label} must be within {lo:g}-{hi:g} {unit}, got {shown}")
    return x


def parse_fly_request(d: dict[str, Any] | None) -> FlyRequest:
    """Validate the Fly panel's fields (server side)."""
    from ..simulation.scenarios import available_scenarios

    d = d or {}
    pi = d.get("pilot_input", "elevator_doublet")
    ok = isinstance(pi, str) and (pi in INPUT_CHOICES or (
        pi.startswith("scenario:") and pi.split(":", 1)[1] in available_scenarios()))
    if not ok:
        raise FlyError(f"unknown pilot input {pi!r}")
    dur = _num(d, "duration_s", 60.0, *_DURATION_RANGE_S, "run length", "s")
    amp = _num(d, "amplitude_deg", 2.0, *_AMPLITUDE_RANGE_DEG, "input amplitude", "deg")
    start = _num(d, "start_s", 1.0, 0.0, dur, "input start", "s")
    idur = _num(d, "input_duration_s", 2.0, 0.1, 60.0, "input length", "s")
    live = d.get("live_ice", False)
    if not isinstance(live, bool):
        raise FlyError(f"live ice must be true or false, got {live!r}")
    return FlyRequest(pi, amp, start, idur, dur, live)


def scenario_dict(cfg: ExploreConfig, t_ice_min: float, req: FlyRequest,
                  aircraft_source: str, for_export: bool = True) -> dict[str, Any]:
    """The scenario (as the TOML tables) of a Fly run at an ice time.

    Parameters
    ----------
    for_export
        False: a channel subset that no preset names is allowed, with ``model.icing`` set to
        "all" as a placeholder (the app simulates it with its own model of exactly those
        channels; such a scenario is not exported).

    Raises
    ------
    FlyError
        Engine-out initial conditions (scenarios start from level, climbing or turning trims),
        or, for export, a channel subset that no icing preset names (a scenario names one).
    """
    if cfg.maneuver == "engine-out":
        raise FlyError("Fly starts from level, climbing/descending or turning flight; "
                       "scenarios have no engine-out initial condition")
    if cfg.preset is None and for_export:
        raise FlyError(f"icing channels {cfg.icing_label}: a scenario names an icing preset "
                       "(nominal, all, lift, drag, moment, lateral, lift+drag, "
                       "lift+drag+moment) and no preset has exactly these channels")
    label, target, shape = INPUT_CHOICES[req.pilot_input]
    ice = "live" if req.live_ice else "frozen"
    initial: dict[str, Any] = {"altitude_m": cfg.altitude_m, "speed_m_s": cfg.speed_m_s,
                               "t_ice_min": float(t_ice_min)}
    if cfg.maneuver == "turn":
        initial.update(maneuver="turn", bank_deg=cfg.bank_deg)
    else:
        initial.update(maneuver="level", gamma_deg=cfg.gamma_deg)
    d: dict[str, Any] = {
        "title": f"casice explore: {label} after {t_ice_min:g} min of ice ({ice} counter)",
        "description": f"{cfg.describe_condition()}; icing {cfg.icing_label} "
                       f"({cfg.icing_model}), control-surface icing "
                       f"{'on' if cfg.control_icing else 'off'}.",
        "duration_s": req.duration_s,
        "dt_s": 0.02,
        "ice_counter": ice,
        "linearize_every_s": 0.0,
        "model": {"aircraft": aircraft_source, "icing": cfg.preset or "all",
                  "control_icing": cfg.control_icing, "icing_model": cfg.icing_model},
        "initial": initial,
    }
    if target is not None:
        inp: dict[str, Any] = {"target": target, "shape": shape,
                               "amplitude_deg": req.amplitude_deg, "start_s": req.start_s}
        if shape in ("doublet", "pulse"):
            inp["duration_s"] = req.input_duration_s
        d["inputs"] = [inp]
    return d


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        x = float(v)
        if not math.isfinite(x):
            raise FlyError(f"cannot write {v!r} to TOML")
        return repr(x)
    if isinstance(v, str):
        esc = v.replace("\\", "\\\\").replace('"', '\\"')
        return f'"{esc}"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(e) for e in v) + "]"
    raise FlyError(f"cannot write {type(v).__name__} to TOML")


def scenario_toml(d: dict[str, Any]) -> str:
    """Write a scenario dict (scalars, tables, arrays of tables) as TOML text."""
    lines = ["# Written by casice explore; run it with: casice simulate THIS_FILE.toml"]
    scalars = {k: v for k, v in d.items() if not isinstance(v, (dict, list))}
    for k, v in scalars.items():
        lines.append(f"{k} = {_toml_value(v)}")
    for k, v in d.items():
        if isinstance(v, dict):
            lines += ["", f"[{k}]"] + [f"{kk} = {_toml_value(vv)}" for kk, vv in v.items()]
    for k, v in d.items():
        if isinstance(v, list):
            for tbl in v:
                lines += ["", f"[[{k}]]"] + [f"{kk} = {_toml_value(vv)}" for kk, vv in tbl.items()]
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class FlyRun:
    """A Fly run and its clean reference.

    Attributes
    ----------
    iced, clean : SimResult or None
        The run at the chosen ice time and the same run clean (t_ice = 0, counter held); None
        with the reason in ``iced_error`` / ``clean_error`` when the initial trim fails.
    scenario_toml : str
        The iced run's scenario (what ``casice simulate`` runs).
    note : str
        What was run.
    """

    iced: Any
    clean: Any
    iced_error: str | None
    clean_error: str | None
    scenario_toml: str
    note: str


def run_fly(model: Any, scenario: Any, *, jit: bool = False) -> tuple[Any, Any, str | None,
                                                                      str | None]:
    """Simulate a scenario and its clean copy (initial ice 0, counter held).

    Returns
    -------
    (iced, clean, iced_error, clean_error)
        Results, or None with the initial trim's error message.
    """
    from ..simulation.simulate import simulate
    from ..trimming.api import TrimError

    clean_sc = replace(scenario, initial=replace(scenario.initial, t_ice_min=0.0),
                       ice_counter="frozen", name=f"{scenario.name}_clean")
    out: list[Any] = []
    for sc in (scenario, clean_sc):
        try:
            out += [simulate(model, sc, jit=jit), None]
        except TrimError as exc:
            out += [None, f"initial trim failed ({exc.binding or 'solver'}): {exc}"]
    return out[0], out[2], out[1], out[3]


def series(res: Any) -> dict[str, np.ndarray]:
    """The plotted series of a run in plotted units (keys of :data:`FLY_SERIES`, and ``t``)."""
    out = {"t": np.asarray(res.t, float)}
    for key, _, j, scale, _ in FLY_SERIES:
        out[key] = np.asarray(res.xs[:, j], float) * scale
    return out
