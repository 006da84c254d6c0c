"""Floor 3: the physics - atmosphere, aircraft, icing, weather, accretion, ice protection and the
symbolic model. Imports nothing above it.

Re-exports the public names of its modules, imported on first use (docs/architecture.md).
"""

from importlib import import_module as _import_module

#: public name -> the module of this package that defines it
_EXPORTS: dict[str, str] = {
    "ACCRETION_INPUTS": "accretion",
    "ACCRETION_OUTPUTS": "accretion",
    "ALPHA_CAP_RAD": "symbolic_model",
    "ANTI_ICE_MODES": "ice_protection",
    "APPENDIX_C": "weather",
    "Aircraft": "aircraft",
    "AircraftDataError": "aircraft",
    "AppendixC": "weather",
    "Atmosphere": "atmosphere",
    "BETA0_TABLE": "accretion",
    "BEYOND_SEVERE": "icing",
    "BootSpec": "ice_protection",
    "CHANNELS": "icing",
    "CHANNEL_OF": "icing",
    "CloudLayer": "weather",
    "DERIVED_CHECKS": "aircraft",
    "DIST_NAMES": "symbolic_model",
    "DIST_UNITS": "symbolic_model",
    "EM_TABLE": "accretion",
    "Engine": "aircraft",
    "G0_M_S2": "atmosphere",
    "GAMMA_AIR": "atmosphere",
    "H_MAX_M": "atmosphere",
    "INPUT_NAMES": "symbolic_model",
    "INPUT_UNITS": "symbolic_model",
    "INTENSITY_MM_MIN": "accretion",
    "INTERNAL_DERIVATIVES": "aircraft",
    "IcingDataError": "icing",
    "IcingModel": "icing",
    "IcingParams": "icing",
    "LAT_IDX": "symbolic_model",
    "LAT_INPUTS": "symbolic_model",
    "LAT_INPUT_IDX": "symbolic_model",
    "LAT_STATES": "symbolic_model",
    "LON_IDX": "symbolic_model",
    "LON_INPUTS": "symbolic_model",
    "LON_INPUT_IDX": "symbolic_model",
    "LON_STATES": "symbolic_model",
    "Model": "symbolic_model",
    "ModelInputError": "symbolic_model",
    "OUTPUT_NAMES": "symbolic_model",
    "PARAM_NAMES": "symbolic_model",
    "PARAM_UNITS": "symbolic_model",
    "PRESETS": "icing",
    "ProtectionSpec": "ice_protection",
    "RANGES": "aircraft",
    "RHO_ICE": "accretion",
    "R_AIR": "atmosphere",
    "STALL_RANGES": "icing",
    "STATE_NAMES": "symbolic_model",
    "STATE_UNITS": "symbolic_model",
    "StallTable": "icing",
    "T_ICE_MM": "accretion",
    "UNCERTAIN_EXTRA_NAMES": "symbolic_model",
    "Weather": "weather",
    "WeatherDataError": "weather",
    "WeatherWarning": "weather",
    "accretion_function": "accretion",
    "altitude_for_density": "atmosphere",
    "appendix_c": "weather",
    "available_aircraft": "aircraft",
    "available_icing_models": "icing",
    "available_weathers": "weather",
    "bled_aircraft": "ice_protection",
    "body_force_coefficients": "symbolic_model",
    "boot_shed": "ice_protection",
    "boot_times_s": "ice_protection",
    "build_model": "symbolic_model",
    "calibrated_airspeed": "atmosphere",
    "check_altitude": "atmosphere",
    "clear_air_loss_mm_min": "accretion",
    "freezing_fraction": "accretion",
    "heat_transfer_coefficient": "accretion",
    "impingement": "accretion",
    "intensity_word": "accretion",
    "isa": "atmosphere",
    "isa_function": "atmosphere",
    "load_aircraft": "aircraft",
    "load_icing_params": "icing",
    "load_weather": "weather",
    "parse_weather": "weather",
    "read_stall_tables": "icing",
    "relative_air": "symbolic_model",
    "resolve_channels": "icing",
    "smooth_clip": "icing",
    "thesis_band": "weather",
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
