"""C code generation: the model, one RK4 step, its Jacobian and a batched step as C source and
a shared library.

Modules: :mod:`~casice.codegen.functions` (the CasADi Functions), :mod:`~.kernels` (the
specialised stall-table kernels), :mod:`~.templates` and :mod:`~.csource` (the C around
CasADi's code, from the template files in ``templates/``), :mod:`~.build` (generation,
compilation, cache, manifest), :mod:`~.loader` (``casadi.external`` and ``ctypes``),
:mod:`~.batch` (many aircraft at once) and :mod:`~.trimfile` (start points for C programs).
"""

from __future__ import annotations

from .batch import BatchResult, simulate_batch
from .build import (
    API_BASENAME,
    GEN_BASENAME,
    TABLES_BASENAME,
    CodegenResult,
    build_cached,
    build_key,
    cache_state,
    default_cache_dir,
    find_compiler,
    generate,
    model_hash,
)
from .csource import CODEGEN_FORMAT, DEFAULT_PREFIX, ScenarioLayout
from .functions import SIM_STATE_UNITS, codegen_functions
from .kernels import TablePatch, fit_table_patch
from .loader import ERROR_CODES, CompiledModel, load_external
from .options import CodegenError, CodegenOptions, StaleCacheWarning
from .trimfile import read_trim_point, write_trim_point

__all__ = [
    "API_BASENAME",
    "CODEGEN_FORMAT",
    "DEFAULT_PREFIX",
    "ERROR_CODES",
    "GEN_BASENAME",
    "SIM_STATE_UNITS",
    "TABLES_BASENAME",
    "BatchResult",
    "CodegenError",
    "CodegenOptions",
    "CodegenResult",
    "CompiledModel",
    "ScenarioLayout",
    "StaleCacheWarning",
    "TablePatch",
    "build_cached",
    "build_key",
    "cache_state",
    "codegen_functions",
    "default_cache_dir",
    "find_compiler",
    "fit_table_patch",
    "generate",
    "load_external",
    "model_hash",
    "read_trim_point",
    "simulate_batch",
    "write_trim_point",
]
