"""Server-side checks of what a browser (or anything posing as one) sends to a callback.

Dash hands each callback the JSON values of its inputs: whatever the client posted, of any
type and size. Before a callback looks at them, :func:`check_inputs` holds each to its kind:
a number field is one JSON number or short text (an integer of 400 digits is refused here,
not turned into an ``OverflowError`` and an HTTP 500), a click count is a whole number, a
choice is short text, a multi-choice a short list of short texts, a store a small object.
Anything else is one :class:`~casice.explore.config.ConfigError` line naming the input; the
callbacks show it in the page as they show a value out of range.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

from .config import ConfigError

__all__ = ["MAX_STORE_BYTES", "MAX_TEXT", "check_inputs", "clicks"]

#: Longest text accepted for a number or a choice [characters] (a number needs 25).
MAX_TEXT = 100
#: Most entries of a multi-choice (icing channels, option boxes).
MAX_LIST = 16
#: Largest store (the configuration, the last scenario's TOML) [bytes of JSON].
MAX_STORE_BYTES = 256 * 1024
#: Largest magnitude of a number field: far beyond every range, well inside a float.
_MAX_ABS = 1e15


def _what(v: Any) -> str:
    if isinstance(v, bool):
        return "true/false"
    if isinstance(v, int):
        return f"an integer of {len(str(abs(v)))} digits" if abs(v) > _MAX_ABS else repr(v)
    if isinstance(v, (list, tuple)):
        return f"a list of {len(v)}"
    if isinstance(v, Mapping):
        return f"an object of {len(v)} keys"
    if isinstance(v, str):
        return f"text of {len(v)} characters" if len(v) > 40 else repr(v)
    return type(v).__name__


def _number(name: str, v: Any) -> None:
    if v is None or isinstance(v, float):
        return
    if isinstance(v, int) and not isinstance(v, bool):
        if abs(v) > _MAX_ABS:
            raise ConfigError(f"{name} must be a number in its range, got {_what(v)}")
        return
    if isinstance(v, str) and len(v) <= MAX_TEXT:
        return
    raise ConfigError(f"{name} must be a number, got {_what(v)}")


def clicks(name: str, v: Any) -> int:
    """A click or tick count: None (never clicked) is 0; else a whole number >= 0."""
    if v is None:
        return 0
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 2**53:
        raise ConfigError(f"{name} must be a whole number of clicks, got {_what(v)}")
    return v


def _choice(name: str, v: Any) -> None:
    if v is None or (isinstance(v, str) and len(v) <= MAX_TEXT):
        return
    raise ConfigError(f"{name} must be one choice (text), got {_what(v)}")


def _choices(name: str, v: Any) -> None:
    if v is None:
        return
    if (isinstance(v, list) and len(v) <= MAX_LIST
            and all(isinstance(c, str) and len(c) <= MAX_TEXT for c in v)):
        return
    raise ConfigError(f"{name} must be a list of at most {MAX_LIST} choices, got {_what(v)}")


def _store(name: str, v: Any) -> None:
    if v is None:
        return
    if not isinstance(v, Mapping):
        raise ConfigError(f"{name} must be an object, got {_what(v)}")
    try:
        size = len(json.dumps(v, allow_nan=True))
    except (TypeError, ValueError, RecursionError):
        raise ConfigError(f"{name} is not a JSON object") from None
    if size > MAX_STORE_BYTES:
        raise ConfigError(f"{name} is {size} bytes of JSON, more than {MAX_STORE_BYTES}")


_CHECKS = {"number": _number, "clicks": clicks, "choice": _choice, "choices": _choices,
           "store": _store}


def check_inputs(**fields: tuple[str, Any]) -> None:
    """Check each ``name=(kind, value)``; kinds: ``number``, ``clicks``, ``choice``,
    ``choices``, ``store``.

    Raises
    ------
    ConfigError
        The first value not of its kind, naming the input.
    """
    for name, (kind, value) in fields.items():
        _CHECKS[kind](name.replace("_", " "), value)


def finite_float(v: Any) -> float | None:
    """``float(v)`` when it is a finite number (None otherwise, also for an overflow)."""
    try:
        x = float(v)
    except (TypeError, ValueError, OverflowError):
        return None
    return x if math.isfinite(x) else None
