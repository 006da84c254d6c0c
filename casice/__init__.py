"""casice: glaze-ice degradation of a twin-engine business jet as one CasADi model."""

import os as _os
import sys as _sys

if _os.path.basename(_sys.argv[0] or "") == "casice":  # pragma: no cover - the console script
    # A Ctrl-C (or SIGTERM) while the command is still importing (CasADi, SciPy: a few seconds)
    # has nothing to keep: end with one line and 130/143 instead of an import traceback. The
    # command line installs its full handling (casice.util.interrupt) once it runs.
    import signal as _signal

    def _early_stop(signum: int, _frame: object) -> None:
        _os.write(2, b"casice: interrupted\n" if signum == _signal.SIGINT
                  else b"casice: terminated\n")
        _os._exit(128 + signum)

    _signal.signal(_signal.SIGINT, _early_stop)
    _signal.signal(_signal.SIGTERM, _early_stop)

from .analysis.modes_study import modes_vs_ice
from .hq.grading import grade, lateral_modes, longitudinal_modes
from .linear.derivatives import derivative_table
from .linear.linearize import linearize
from .model.aircraft import Aircraft, AircraftDataError, available_aircraft, load_aircraft
from .model.atmosphere import isa
from .model.icing import PRESETS, IcingDataError, available_icing_models, resolve_channels
from .model.symbolic_model import (
    INPUT_NAMES,
    PARAM_NAMES,
    STATE_NAMES,
    Model,
    ModelInputError,
    build_model,
)
from .trimming.api import (
    TrimCondition,
    TrimError,
    Trimmer,
    TrimResult,
    max_exposure,
    trim,
    trim_fallback,
    trim_sweep,
)
from .trimming.grid import TrimGrid, trim_grid
from .util.version import __version__

__all__ = [
    "INPUT_NAMES",
    "PARAM_NAMES",
    "PRESETS",
    "STATE_NAMES",
    "Aircraft",
    "AircraftDataError",
    "IcingDataError",
    "Model",
    "TrimCondition",
    "TrimError",
    "TrimGrid",
    "TrimResult",
    "Trimmer",
    "ModelInputError",
    "__version__",
    "available_aircraft",
    "available_icing_models",
    "build_model",
    "derivative_table",
    "grade",
    "isa",
    "lateral_modes",
    "linearize",
    "load_aircraft",
    "longitudinal_modes",
    "max_exposure",
    "modes_vs_ice",
    "resolve_channels",
    "trim",
    "trim_fallback",
    "trim_grid",
    "trim_sweep",
]
