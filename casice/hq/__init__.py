"""Floor 2: handling qualities as numbers - the criteria, mode identification, MIL-F-8785C grading.
No aircraft.

Re-exports the public names of its modules, imported on first use (docs/architecture.md).
"""

from importlib import import_module as _import_module

#: public name -> the module of this package that defines it
_EXPORTS: dict[str, str] = {
    "BOUNDARY_RTOL": "grading",
    "Bound": "grading",
    "CATEGORIES": "criteria",
    "CLASSES": "criteria",
    "CriteriaDataError": "criteria",
    "DutchRollDampingMin": "grading",
    "FLIGHT_PHASES": "grading",
    "Grading": "grading",
    "LevelLimits": "grading",
    "MODE_NAMES": "grading",
    "Mode": "grading",
    "RANGES": "criteria",
    "Requirement": "grading",
    "cap": "grading",
    "criteria_path": "criteria",
    "dutch_roll_zeta_min": "grading",
    "dutch_roll_zeta_wn_min": "grading",
    "grade": "grading",
    "lateral_modes": "grading",
    "level_limits": "grading",
    "levels_table": "grading",
    "load_criteria": "criteria",
    "longitudinal_modes": "grading",
    "n_alpha_g_per_rad": "grading",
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
