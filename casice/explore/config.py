"""The Setup screen's choices as one validated, hashable configuration.

Everything the browser sends is re-validated here on the server: a value out of range, of the
wrong type or not in a list of choices raises :class:`ConfigError` with one line that the page
shows. Aircraft are chosen by key from a list the server holds (the shipped names and the files
named on the command line): the browser never supplies a path.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

__all__ = [
    "ALTITUDE_RANGE_M",
    "BANK_RANGE_DEG",
    "CHANNEL_CHOICES",
    "GAMMA_RANGE_DEG",
    "IC01",
    "MANEUVER_CHOICES",
    "SPEED_RANGE_M_S",
    "ConfigError",
    "ExploreConfig",
    "parse_config",
    "preset_for",
]

#: The icing channels of the thesis's icing window (its Figure 15), one check box each.
CHANNEL_CHOICES: tuple[str, ...] = ("lift", "drag", "moment", "lateral")
#: Manoeuvres of the initial-condition window.
MANEUVER_CHOICES: tuple[str, ...] = ("level", "climb", "turn", "engine-out")
#: Accepted ranges of the numeric inputs (the model's trim accepts wider ones; these keep the
#: app's precomputation bounded and meaningful for a business jet).
ALTITUDE_RANGE_M: tuple[float, float] = (0.0, 12500.0)
SPEED_RANGE_M_S: tuple[float, float] = (40.0, 300.0)
GAMMA_RANGE_DEG: tuple[float, float] = (-15.0, 15.0)
BANK_RANGE_DEG: tuple[float, float] = (5.0, 60.0)
#: The thesis's only implemented initial condition (its §3.4): 4450 m, 125 m/s.
IC01: dict[str, float] = {"altitude_m": 4450.0, "speed_m_s": 125.0}


class ConfigError(ValueError):
    """A Setup value that cannot be used; the message names the field and the value."""


def preset_for(channels: frozenset[str]) -> str | None:
    """The :data:`casice.model.icing.PRESETS` name switching on exactly these channels, or None."""
    from ..model.icing import PRESETS

    for name, chans in PRESETS.items():
        if chans == channels:
            return name
    return None


@dataclass(frozen=True)
class ExploreConfig:
    """One configuration of the Setup screen (hashable: the key of the server caches).

    Attributes
    ----------
    aircraft : str
        Key of an aircraft the server offers (a shipped name, or ``file:N`` for the N-th file
        named on the command line).
    altitude_m, speed_m_s : float
        Initial condition [m], [m/s].
    maneuver : str
        One of :data:`MANEUVER_CHOICES`.
    gamma_deg : float
        Flight-path angle of a climb (positive) or descent (negative) [deg].
    bank_deg : float
        Bank angle of a turn [deg].
    failed_engine : str
        "left" or "right" (engine-out).
    icing_model : str
        Icing parameter set (``cunningham2012`` or ``bragg2000``).
    channels : tuple of str
        Iced channels, sorted, from :data:`CHANNEL_CHOICES` (empty = nominal).
    control_icing : bool
        Ice the control derivatives too (ignored, and reported False, when nominal).
    aircraft_class, category : str
        MIL-F-8785C class and flight-phase category.
    """

    aircraft: str = "citation2"
    altitude_m: float = 4450.0
    speed_m_s: float = 125.0
    maneuver: str = "level"
    gamma_deg: float = 0.0
    bank_deg: float = 30.0
    failed_engine: str = "left"
    icing_model: str = "cunningham2012"
    channels: tuple[str, ...] = CHANNEL_CHOICES
    control_icing: bool = True
    aircraft_class: str = "II-L"
    category: str = "B"
    fallback: str = "none"

    # -- derived ---------------------------------------------------------------------------
    @property
    def channel_set(self) -> frozenset[str]:
        """The iced channels as a set (without the control switch)."""
        return frozenset(self.channels)

    @property
    def preset(self) -> str | None:
        """The matching preset name, None for a channel subset no preset names."""
        return preset_for(self.channel_set)

    @property
    def icing_label(self) -> str:
        """Preset name, or the channels joined with '+' for a subset no preset names."""
        return self.preset or "+".join(self.channels)

    def model_key(self) -> tuple[Any, ...]:
        """What the symbolic model depends on."""
        return (self.aircraft, self.icing_model, self.channels, self.control_icing)

    def condition_key(self) -> tuple[Any, ...]:
        """What the trims depend on (model and flight condition)."""
        return self.model_key() + (self.altitude_m, self.speed_m_s, self.maneuver,
                                   self.gamma_deg, self.bank_deg, self.failed_engine,
                                   self.fallback)

    def key(self) -> tuple[Any, ...]:
        """Everything (trims and grading)."""
        return self.condition_key() + (self.aircraft_class, self.category)

    def digest(self) -> str:
        """A short, process-independent digest of :meth:`key` (figure ``uirevision``)."""
        import hashlib

        return hashlib.sha1(repr(self.key()).encode()).hexdigest()[:12]

    def trim_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :meth:`casice.trimming.api.Trimmer.solve` besides the positional
        four."""
        kw: dict[str, Any] = {}
        if self.maneuver == "climb":
            kw["gamma_deg"] = self.gamma_deg
        elif self.maneuver == "turn":
            kw["bank_deg"] = self.bank_deg
        elif self.maneuver == "engine-out":
            kw["failed_engine"] = self.failed_engine
        return kw

    def describe_condition(self) -> str:
        """The flight condition in words, e.g. "level flight at 125 m/s and 4450 m"."""
        what = {"level": "level flight",
                "climb": (f"a {self.gamma_deg:g} deg climb" if self.gamma_deg > 0
                          else f"a {-self.gamma_deg:g} deg descent"),
                "turn": f"a {self.bank_deg:g} deg banked turn",
                "engine-out": f"flight with the {self.failed_engine} engine out"}[self.maneuver]
        return f"{what} at {self.speed_m_s:g} m/s and {self.altitude_m:g} m"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (what the browser's per-tab store holds)."""
        d = asdict(self)
        d["channels"] = list(self.channels)
        return d


def _number(d: Mapping[str, Any], key: str, default: float, lo: float, hi: float,
            label: str, unit: str) -> float:
    v = d.get(key, default)
    if v is None or v == "":
        raise ConfigError(f"{label}: enter a number [{unit}]")
    if isinstance(v, bool):
        raise ConfigError(f"{label} must be a number [{unit}], got {_short(v)}")
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ConfigError(f"{label} must be a number [{unit}], got {_short(v)}") from None
    except OverflowError:  # an integer past any float (400 digits)
        x = math.inf
    if not math.isfinite(x) or not lo <= x <= hi:
        raise ConfigError(f"{label} must be within {lo:g}-{hi:g} {unit}, got {_short(v)}")
    return x


def _short(v: Any) -> str:
    """A value for a message: at most 60 characters (a 400-digit number is not echoed)."""
    r = repr(v)
    return r if len(r) <= 60 else f"{r[:40]}... ({len(r)} characters)"


def _choice(d: Mapping[str, Any], key: str, default: str, choices: Sequence[str],
            label: str) -> str:
    v = d.get(key, default)
    if not isinstance(v, str) or v not in choices:
        raise ConfigError(f"{label} must be one of {', '.join(choices)}, got {_short(v)}")
    return v


def parse_config(data: Mapping[str, Any] | None, aircraft_keys: Sequence[str]) -> ExploreConfig:
    """Validate a configuration sent by the browser.

    Parameters
    ----------
    data
        The fields of :class:`ExploreConfig` (missing ones take the defaults).
    aircraft_keys
        The aircraft keys the server offers.

    Returns
    -------
    ExploreConfig

    Raises
    ------
    ConfigError
        One line naming the field and the bad value.
    """
    from ..hq.grading import CATEGORIES, CLASSES
    from ..model.icing import available_icing_models

    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError("the configuration must be an object of Setup fields")
    known = set(ExploreConfig.__dataclass_fields__)
    unknown = sorted(k for k in data if k not in known)
    if unknown:
        raise ConfigError(f"unknown Setup field {unknown[0]!r}")
    ac = _choice(data, "aircraft", aircraft_keys[0] if aircraft_keys else "citation2",
                 list(aircraft_keys), "aircraft")
    h = _number(data, "altitude_m", 4450.0, *ALTITUDE_RANGE_M, "altitude", "m")
    V = _number(data, "speed_m_s", 125.0, *SPEED_RANGE_M_S, "speed", "m/s")
    man = _choice(data, "maneuver", "level", MANEUVER_CHOICES, "manoeuvre")
    gamma, bank, eng = 0.0, 30.0, "left"  # the fields a manoeuvre does not use keep defaults
    if man == "climb":
        gamma = _number(data, "gamma_deg", 0.0, *GAMMA_RANGE_DEG, "flight-path angle", "deg")
        if gamma == 0.0:
            raise ConfigError("climb/descent: give a non-zero flight-path angle [deg] "
                              "(positive climbs, negative descends)")
    elif man == "turn":
        bank = _number(data, "bank_deg", 30.0, *BANK_RANGE_DEG, "bank angle", "deg")
    elif man == "engine-out":
        eng = _choice(data, "failed_engine", "left", ("left", "right"), "failed engine")
    im = _choice(data, "icing_model", "cunningham2012", available_icing_models(), "icing model")
    ch = data.get("channels", list(CHANNEL_CHOICES))
    if not isinstance(ch, (list, tuple)) or not all(isinstance(c, str) for c in ch):
        raise ConfigError(f"icing channels must be a list of names, got {_short(ch)}")
    bad = [c for c in ch if c not in CHANNEL_CHOICES]
    if bad:
        raise ConfigError(f"unknown icing channel {bad[0]!r}; valid: {', '.join(CHANNEL_CHOICES)}")
    channels = tuple(c for c in CHANNEL_CHOICES if c in ch)
    ctl = data.get("control_icing", True)
    if not isinstance(ctl, bool):
        raise ConfigError(f"control-surface icing must be true or false, got {_short(ctl)}")
    ctl = ctl and bool(channels)  # the thesis's box is greyed (off) for nominal
    cls = _choice(data, "aircraft_class", "II-L", CLASSES, "MIL-F-8785C class")
    cat = _choice(data, "category", "B", CATEGORIES, "MIL-F-8785C category")
    fb = _choice(data, "fallback", "none", _fallbacks(), "past the loss of trim")
    return ExploreConfig(ac, h, V, man, gamma, bank, eng, im, channels, ctl, cls, cat, fb)


def _fallbacks() -> tuple[str, ...]:
    """The fallback trims this casice offers ("none" only before it had them)."""
    try:
        from ..trimming.api import FALLBACKS
    except ImportError:
        return ("none",)
    return tuple(FALLBACKS)
