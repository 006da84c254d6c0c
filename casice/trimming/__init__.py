"""Floor 4: trims (Newton, IPOPT), trim grids, the speed envelope, the live margins.  Named
``trimming`` so that ``casice.trim`` stays the function.

Re-exports the public names of its modules, imported on first use (docs/architecture.md).
"""

from importlib import import_module as _import_module

#: public name -> the module of this package that defines it
_EXPORTS: dict[str, str] = {
    "ALPHA_CAP_RAD": "margins",
    "DEFAULT_FALLBACK": "api",
    "EnvelopePoint": "envelope",
    "FALLBACKS": "api",
    "GRID_AXES": "grid",
    "GRID_VARIABLES": "grid",
    "MANEUVERS": "api",
    "MARGIN_NAMES": "margins",
    "MARGIN_UNITS": "margins",
    "RelaxedTrim": "api",
    "TrimCondition": "api",
    "TrimError": "api",
    "TrimGrid": "grid",
    "TrimGridError": "grid",
    "TrimResult": "api",
    "TrimSettings": "api",
    "TrimTable": "envelope",
    "Trimmer": "api",
    "V_CAP_M_S": "margins",
    "balance_function": "margins",
    "level_margins": "margins",
    "margin_function": "margins",
    "margins_dict": "margins",
    "max_exposure": "api",
    "required_throttle": "envelope",
    "speed_envelope": "envelope",
    "trim": "api",
    "trim_fallback": "api",
    "trim_grid": "grid",
    "trim_sweep": "api",
    "trim_vs_ice": "envelope",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    return getattr(_import_module(f".{module}", __name__), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
