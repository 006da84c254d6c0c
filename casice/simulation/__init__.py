"""Floor 6: controllers, disturbances, failures, scenarios, the closed-loop simulation and the
escape.

Re-exports the public names of its modules, imported on first use (docs/architecture.md).
"""

from importlib import import_module as _import_module

#: public name -> the module of this package that defines it
_EXPORTS: dict[str, str] = {
    "AlphaLimiter": "controllers",
    "AltitudeSpeedHold": "controllers",
    "Autopilot": "scenarios",
    "ClosedLoop": "simulate",
    "DT_MAX_S": "scenarios",
    "DrydenFilter": "disturbances",
    "DrydenParameters": "disturbances",
    "EXT_RANGES": "abnormal",
    "EXT_TABLES": "abnormal",
    "EngineSpec": "abnormal",
    "EscapeError": "escape",
    "EscapeRequest": "escape",
    "EscapeResult": "escape",
    "EscapeRun": "escape",
    "ExtensionInfo": "simext",
    "Extensions": "abnormal",
    "FAILURE_KINDS": "abnormal",
    "FIG7_ALT_FT": "disturbances",
    "FIG7_LINES_FT": "disturbances",
    "FIG7_SIGMA_FT_S": "disturbances",
    "FailureSpec": "abnormal",
    "GUST_NAMES": "disturbances",
    "GustSpec": "disturbances",
    "INPUT_TARGETS": "scenarios",
    "INTENSITIES": "disturbances",
    "IPOPT_STATUS": "escape",
    "IceDetectorSpec": "abnormal",
    "IceMassSpec": "abnormal",
    "InitialCondition": "scenarios",
    "JAM_SURFACES": "abnormal",
    "LoopExtension": "simext",
    "MARGIN_COLUMNS": "simulate",
    "MAX_NODES": "escape",
    "MAX_STEPS": "scenarios",
    "MIN_FREE_HORIZON_S": "escape",
    "ModalRecord": "simulate",
    "N_NOISE": "disturbances",
    "N_RNG": "disturbances",
    "OBJECTIVES": "escape",
    "PILOT_NAMES": "simext",
    "PROTECTION_MODES": "scenarios",
    "PilotInput": "scenarios",
    "Protection": "scenarios",
    "RANGES": "scenarios",
    "REFERENCE_TARGETS": "scenarios",
    "RNG_M1": "disturbances",
    "RNG_M2": "disturbances",
    "RollAttitudeHold": "controllers",
    "SHAPES": "scenarios",
    "SIM_STATE_NAMES": "simulate",
    "Safety": "scenarios",
    "Scenario": "scenarios",
    "ScenarioError": "scenarios",
    "ScenarioWarning": "scenarios",
    "SimResult": "simulate",
    "SimSettings": "simulate",
    "SimSummary": "simulate",
    "TIME_HISTORY_COLUMNS": "simulate",
    "TURB_STATE_NAMES": "disturbances",
    "TurbulenceSpec": "disturbances",
    "W20_KT": "disturbances",
    "WindSpec": "disturbances",
    "YawDamper": "controllers",
    "alpha_limit": "simulate",
    "augmented_dynamics": "simulate",
    "available_scenarios": "scenarios",
    "build_closed_loop": "simulate",
    "comparison_rows": "escape",
    "constraint_violations": "escape",
    "dryden_filter": "disturbances",
    "dryden_parameters": "disturbances",
    "dryden_psd": "disturbances",
    "escape_start": "escape",
    "failure_overlap": "abnormal",
    "fig7_sigma_ft_s": "disturbances",
    "gust_profile": "disturbances",
    "h_dot": "controllers",
    "integrate_cvodes": "simulate",
    "load_scenario": "scenarios",
    "margin_history": "simulate",
    "margin_summary": "simulate",
    "modal_history": "simulate",
    "modal_history_csv": "simulate",
    "model_for_scenario": "simulate",
    "naive_strategies": "escape",
    "noise_reference": "disturbances",
    "parse_extensions": "abnormal",
    "parse_scenario": "scenarios",
    "plant_step": "simulate",
    "rng_normals": "disturbances",
    "rng_seed_states": "disturbances",
    "saturate": "controllers",
    "simulate_controls": "escape",
    "smooth_ice_rate": "escape",
    "solve_escape": "escape",
    "start_from_run": "escape",
    "stationary_start": "disturbances",
    "summarize": "simulate",
    "turbulence_run": "disturbances",
    "turbulence_step": "disturbances",
    "wind_ned": "disturbances",
    "with_objective": "escape",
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
