"""The casice C files around CasADi's code: ``casice_model.h``, ``casice_model.c`` and
``CMakeLists.txt``.

All come from templates (``templates/casice_model.h.in``, ``casice_model.c.in``,
``eval_wrapper.c.in``, ``trim.c.in``, ``closed_loop.*.in``, ``scenario.*.in``,
``CMakeLists.txt.in``); this module computes the names, sizes and lists that fill them, and
:func:`apply_prefix` renames every exported symbol and macro for ``--prefix``.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..model.atmosphere import H_MAX_M
from ..model.symbolic_model import (
    INPUT_NAMES,
    INPUT_UNITS,
    OUTPUT_NAMES,
    OUTPUT_UNITS,
    PARAM_NAMES,
    PARAM_UNITS,
    Model,
)
from ..simulation.simulate import SIM_STATE_NAMES
from .functions import SIM_STATE_UNITS
from .options import CodegenError
from .templates import render

__all__ = [
    "CODEGEN_FORMAT",
    "DEFAULT_PREFIX",
    "HASH_TAG",
    "KEY_TAG",
    "ScenarioLayout",
    "api_source",
    "apply_prefix",
    "c_ident",
    "cmake_source",
    "header_source",
]

#: Version of the generated C interface (wrapper API, header, manifest): ``CASICE_ABI_VERSION``
#: in the header; part of the build key.
CODEGEN_FORMAT = 3
#: Marker before the model hash in the library.
HASH_TAG = "casice-model-hash:"
#: Marker before the build key in the library (read back by the cache check).
KEY_TAG = "casice-build-key:"
#: Symbol prefix of the generated C (``casice_step_eval``, ``CASICE_NX``).
DEFAULT_PREFIX = "casice_"

CLOSED_LOOP = "casice_closed_loop_step"
PILOTED = "casice_piloted_step"


def c_ident(name: str) -> str:
    """A C identifier from a name (case kept: CL and Cl are different outputs)."""
    return re.sub(r"[^0-9A-Za-z]", "_", name)


def apply_prefix(text: str, prefix: str) -> str:
    """``text`` with every ``casice_`` identifier renamed ``<prefix>...`` and every
    ``CASICE_`` macro ``<PREFIX>...`` (``#include`` lines keep the file names)."""
    if prefix == DEFAULT_PREFIX:
        return text
    up = prefix.upper()
    out = []
    for ln in text.splitlines(keepends=True):
        if ln.lstrip().startswith("#include"):
            out.append(ln)
            continue
        ln = re.sub(r"\bcasice_", prefix, ln)
        out.append(re.sub(r"\bCASICE_", up, ln))
    return "".join(out)


@dataclass(frozen=True)
class ScenarioLayout:
    """The closed loop of a scenario, for ``casice codegen --scenario``.

    Attributes
    ----------
    name, title : str
        Scenario name and title.
    z_names : tuple of str
        Names of the closed-loop state ``z``.
    z0 : numpy.ndarray
        Start state (``simulate()``'s).
    p : numpy.ndarray
        Model parameters of the run (5).
    u_trim : numpy.ndarray
        Trim inputs (7).
    n_steps : int
        Steps of the scenario.
    c_names : tuple of str
        Names of the live inputs ``c`` of ``casice_piloted_step`` (empty without it).
    """

    name: str
    title: str
    z_names: tuple[str, ...]
    z0: np.ndarray
    p: np.ndarray
    u_trim: np.ndarray
    n_steps: int
    c_names: tuple[str, ...] = ()


def _c_strings(items: Sequence[str]) -> str:
    return "{" + ", ".join(json.dumps(s) for s in items) + "}"


def _c_doubles(values: Sequence[float]) -> str:
    return ", ".join(repr(float(v)) for v in values)


def _signature(f: ca.Function) -> tuple[str, str, str]:
    params = [f"const double *{f.name_in(i)}" for i in range(f.n_in())]
    params += [f"double *{f.name_out(i)}" for i in range(f.n_out())]
    sig = ", ".join(f"{f.name_in(i)}[{f.nnz_in(i)}]" for i in range(f.n_in()))
    res = ", ".join(f"{f.name_out(i)}[{f.nnz_out(i)}]" for i in range(f.n_out()))
    return ", ".join(params), sig, res


def _index_defines(prefix: str, names: Sequence[str], units: Sequence[str] | None = None
                   ) -> list[str]:
    out, seen = [], set()
    for i, n in enumerate(names):
        ident = c_ident(n)
        if ident in seen:
            raise CodegenError(f"two names map to the C identifier CASICE_{prefix}_{ident}")
        seen.add(ident)
        unit = f" /* [{units[i]}] */" if units is not None else ""
        out.append(f"#define CASICE_{prefix}_{ident} {i}{unit}")
    return out


def _scenario_header(layout: ScenarioLayout) -> str:
    if len(layout.z0) != len(layout.z_names):
        raise CodegenError("scenario layout: z0 and z_names differ in length")
    piloted = ""
    if layout.c_names:
        nc = len(layout.c_names)
        piloted = "\n".join([
            "/* casice_piloted_step(z, k, c): the live inputs c (increments [rad, -], then one "
            "trigger flag per failure). */",
            f"#define CASICE_NC {nc}",
            *_index_defines("C", layout.c_names),
            f"static const char *const CASICE_C_NAMES[{nc}] = {_c_strings(layout.c_names)};"])
    return render("scenario.h.in", SCENARIO=layout.name, TITLE=layout.title.replace("*/", "* /"),
                  NZ=len(layout.z_names), N_STEPS=layout.n_steps,
                  Z_DEFINES="\n".join(_index_defines("Z", layout.z_names)),
                  Z_NAMES=_c_strings(layout.z_names), PILOTED_DECLARATIONS=piloted)


def header_source(model: Model, funcs: Sequence[ca.Function], key: str, dt: float,
                  batch_chunk: int, *, model_hash: str = "",
                  scenario: ScenarioLayout | None = None) -> str:
    """``casice_model.h``: layout, names, units, limits, identity and the plain-C API."""
    from ..util.version import __version__

    defines, arrays = [], []
    tables = (("XS", "STATE", SIM_STATE_NAMES, SIM_STATE_UNITS),
              ("U", "INPUT", INPUT_NAMES, INPUT_UNITS),
              ("P", "PARAM", PARAM_NAMES, PARAM_UNITS),
              ("Y", "OUTPUT", OUTPUT_NAMES, OUTPUT_UNITS))
    for prefix, cname, names, units in tables:
        defines += _index_defines(prefix, names, units)
        defines.append("")
        arrays.append(f"static const char *const CASICE_{cname}_NAMES[{len(names)}] = "
                      f"{_c_strings(names)};")
        arrays.append(f"static const char *const CASICE_{cname}_UNITS[{len(names)}] = "
                      f"{_c_strings(units)};")
    lo, hi = model.input_bounds()
    limits = []
    for i, n in enumerate(INPUT_NAMES):
        limits.append(f"#define CASICE_U_MIN_{c_ident(n)} {float(lo[i])!r} "
                      f"/* [{INPUT_UNITS[i]}] */")
        limits.append(f"#define CASICE_U_MAX_{c_ident(n)} {float(hi[i])!r}")
    decls = []
    for f in funcs:
        params, sig, res = _signature(f)
        decls.append(f"/* {f.name()}({sig}) -> ({res}) */")
        decls.append(f"CASICE_API int {f.name()}_eval({params});")
    has_cl = any(f.name() == CLOSED_LOOP for f in funcs)
    cl = ""
    if has_cl:
        cl = render("closed_loop.h.in",
                    SCENARIO_DECLARATIONS=_scenario_header(scenario) if scenario else "")
    return render("casice_model.h.in", DESCRIBE=model.describe(), VERSION=__version__,
                  CASADI_VERSION=ca.__version__, FORMAT=CODEGEN_FORMAT, KEY=key,
                  MODEL_HASH=model_hash or key, DT=repr(dt), NY=len(OUTPUT_NAMES),
                  INDEX_DEFINES="\n".join(defines).rstrip(), NAME_ARRAYS="\n".join(arrays),
                  LIMIT_DEFINES="\n".join(limits), U_MIN=_c_doubles(lo), U_MAX=_c_doubles(hi),
                  H_MAX=repr(float(H_MAX_M)), EVAL_DECLARATIONS="\n".join(decls),
                  BATCH_CHUNK=batch_chunk, CLOSED_LOOP_DECLARATIONS=cl)


def api_source(model: Model, funcs: Sequence[ca.Function], key: str, *, model_hash: str = "",
               scenario: ScenarioLayout | None = None) -> str:
    """``casice_model.c``: identity, names, default parameters, wrappers, loops, trim."""
    wrappers = []
    for f in funcs:
        params, sig, res = _signature(f)
        assign = [f"  arg[{i}] = {f.name_in(i)};" for i in range(f.n_in())]
        assign += [f"  res[{i}] = {f.name_out(i)};" for i in range(f.n_out())]
        wrappers.append(render(
            "eval_wrapper.c.in", NAME=f.name(), SIGNATURE=sig, RESULTS=res, PARAMS=params,
            SZ_ARG=max(f.sz_arg(), 1), SZ_RES=max(f.sz_res(), 1), SZ_IW=max(f.sz_iw(), 1),
            SZ_W=max(f.sz_w(), 1), ASSIGN="\n".join(assign)))
    cl = [f for f in funcs if f.name() == CLOSED_LOOP]
    cl_text = ""
    if cl:
        sc_text = ""
        if scenario is not None:
            sc_text = render("scenario.c.in", NZ=len(scenario.z0), Z0=_c_doubles(scenario.z0),
                             P=_c_doubles(scenario.p), U_TRIM=_c_doubles(scenario.u_trim))
        cl_text = render("closed_loop.c.in", NZ=cl[0].nnz_in(0), NU=cl[0].nnz_out(1),
                         SCENARIO_DEFINITIONS=sc_text)
    return render("casice_model.c.in", HASH_TAG=HASH_TAG, KEY_TAG=KEY_TAG, KEY=key,
                  MODEL_HASH=model_hash or key,
                  DESCRIBE_LITERAL=json.dumps(model.describe()), HASH_TAG_LEN=len(HASH_TAG),
                  KEY_TAG_LEN=len(KEY_TAG),
                  DEFAULT_PARAMS=_c_doubles(model.default_params),
                  EVAL_WRAPPERS="".join(wrappers), TRIM_DEFINITIONS=render("trim.c.in"),
                  CLOSED_LOOP_DEFINITIONS=cl_text)


def cmake_source(prefix: str) -> str:
    """``CMakeLists.txt`` building the sources as a shared library (a Windows DLL)."""
    return render("CMakeLists.txt.in", PREFIX=prefix)
