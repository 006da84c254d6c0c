"""Floor 5: exact linearization, stability derivatives, one-point modal analysis, the thesis's
small-perturbation model.

Re-exports the public names of its modules, imported on first use (docs/architecture.md).
"""

from importlib import import_module as _import_module

#: public name -> the module of this package that defines it
_EXPORTS: dict[str, str] = {
    "COEFFICIENTS": "derivatives",
    "DEFAULT_VARIANTS": "small_perturbation",
    "DERIVATIVES": "derivatives",
    "DERIVATIVE_SOURCES": "small_perturbation",
    "DerivativeRow": "derivatives",
    "DerivativeTable": "derivatives",
    "DimensionalDerivatives": "small_perturbation",
    "EXACT": "small_perturbation",
    "GRADIENT_STEPS": "derivatives",
    "LAT_INPUTS": "linearize",
    "LAT_STATES": "linearize",
    "LAT_TERMS": "small_perturbation",
    "LON_INPUTS": "linearize",
    "LON_STATES": "linearize",
    "LON_TERMS": "small_perturbation",
    "LinearModel": "linearize",
    "Linearizer": "linearize",
    "MODAL_PARAMETERS": "modal",
    "MethodComparison": "small_perturbation",
    "MethodPoint": "small_perturbation",
    "ModalPoint": "modal",
    "SPEED_TERMS": "small_perturbation",
    "SmallPerturbationOptions": "small_perturbation",
    "TRIM_KINDS": "modal",
    "TermDecomposition": "small_perturbation",
    "TermEffect": "small_perturbation",
    "VARIABLES": "derivatives",
    "VARIANTS": "small_perturbation",
    "compare_methods": "small_perturbation",
    "derivative_table": "derivatives",
    "dimensional_derivatives": "small_perturbation",
    "grade_modes": "modal",
    "linearizer": "linearize",
    "modal_parameter": "small_perturbation",
    "modal_point": "modal",
    "perturbation_point": "derivatives",
    "small_perturbation_point": "small_perturbation",
    "stability_axis_inertia": "small_perturbation",
    "stability_coefficients": "derivatives",
    "term_decomposition": "small_perturbation",
    "thrust_speed_derivative": "small_perturbation",
    "trend_attribution": "small_perturbation",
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
