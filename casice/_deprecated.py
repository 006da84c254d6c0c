"""The old flat module paths (``casice.trim``, ``casice.uq``, ...) for one more release.

issue 23 moved the modules into floors (docs/architecture.md). Each old path is a thin module
that warns once (``DeprecationWarning``) and then hands out the names of the new modules, so
``from casice.trim import trim, max_exposure`` keeps working. Nothing here is imported by the
library itself.

``casice.trim``, ``casice.trim_grid`` and ``casice.linearize`` are also functions of the public
API: importing the old module binds it as ``casice.trim`` (Python sets a package's attribute to
each submodule it imports), so those three modules are callable and call the function.
"""

from __future__ import annotations

import sys
import types
import warnings
from collections.abc import Callable
from importlib import import_module
from typing import Any

#: old module (under casice) -> its new modules, the default home first
MOVED: dict[str, tuple[str, ...]] = {
    "abnormal": ('casice.simulation.abnormal',),
    "abnormal_study": ('casice.analysis.abnormal_study',),
    "accretion": ('casice.model.accretion',),
    "aircraft": ('casice.model.aircraft',),
    "atmosphere": ('casice.model.atmosphere',),
    "attribution": ('casice.analysis.attribution',),
    "controllers": ('casice.simulation.controllers',),
    "criteria": ('casice.hq.criteria',),
    "derivatives": ('casice.linear.derivatives',),
    "distributed": ('casice.analysis.distributed',),
    "disturbances": ('casice.simulation.disturbances',),
    "encounter": ('casice.analysis.encounter',),
    "envelope": ('casice.trimming.envelope',),
    "escape": ('casice.simulation.escape',),
    "fgnet": ('casice.codegen.fgnet',),
    "fileio": ('casice.io.fileio',),
    "ice_protection": ('casice.model.ice_protection',),
    "icing": ('casice.model.icing',),
    "icing_encounter": ('casice.analysis.icing_encounter',),
    "interrupt": ('casice.util.interrupt',),
    "jit": ('casice.util.jit',),
    "linearize": ('casice.linear.linearize', 'casice.analysis.modes_study', 'casice.linear.modal'),
    "margins": ('casice.trimming.margins',),
    "modes_study": ('casice.analysis.modes_study', 'casice.linear.modal'),
    "realtime": ('casice.codegen.realtime',),
    "scenarios": ('casice.simulation.scenarios',),
    "simext": ('casice.simulation.simext',),
    "simulate": ('casice.simulation.simulate',),
    "small_perturbation": ('casice.linear.small_perturbation',),
    "symbolic_model": ('casice.model.symbolic_model',),
    "tables": ('casice.io.tables',),
    "textbook": ('casice.analysis.textbook',),
    "tomlio": ('casice.io.tomlio',),
    "trim": ('casice.trimming.api',),
    "trim_grid": ('casice.trimming.grid',),
    "trim_study": ('casice.analysis.trim_study',),
    "uq": ('casice.analysis.uq',),
    "weather": ('casice.model.weather',),
}

#: old modules that are also functions of casice/__init__.py
_FUNCTIONS = {"trim": "casice.trimming.api", "trim_grid": "casice.trimming.grid",
              "linearize": "casice.linear.linearize"}


class _CallableModule(types.ModuleType):
    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        short = self.__name__.split(".", 1)[1]
        return getattr(import_module(_FUNCTIONS[short]), short)(*args, **kwargs)


def shim(name: str) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """Warn that ``name`` moved; return the module ``__getattr__`` and ``__dir__`` that find
    its names in the new modules."""
    short = name.split(".", 1)[1]
    homes = MOVED[short]
    warnings.warn(f"{name} moved to {homes[0]}; import it from there (the old path goes in the "
                  "next release; docs/architecture.md)", DeprecationWarning, stacklevel=3)
    if short in _FUNCTIONS:
        sys.modules[name].__class__ = _CallableModule

    def getattr_(attr: str) -> Any:
        for home in homes:
            mod = import_module(home)
            if hasattr(mod, attr):
                return getattr(mod, attr)
        raise AttributeError(f"module {name!r} has no attribute {attr!r} (moved to {homes[0]})")

    def dir_() -> list[str]:
        return sorted({n for h in homes for n in dir(import_module(h))})

    return getattr_, dir_
