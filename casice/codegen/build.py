"""Generation, compilation and the build cache."""

from __future__ import annotations

import ctypes
import dataclasses
import hashlib
import json
import os
import re
import shutil
import subprocess
import tempfile
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import casadi as ca

from ..io.fileio import atomic_write_text
from ..model.symbolic_model import Model
from .csource import (
    CODEGEN_FORMAT,
    KEY_TAG,
    ScenarioLayout,
    api_source,
    apply_prefix,
    cmake_source,
    header_source,
)
from .functions import codegen_functions
from .kernels import fit_table_patch, model_tables, render_tables, substitute_tables
from .options import CodegenError, CodegenOptions, StaleCacheWarning
from .templates import templates_digest

__all__ = [
    "API_BASENAME",
    "GEN_BASENAME",
    "MANIFEST",
    "TABLES_BASENAME",
    "CodegenResult",
    "build_cached",
    "build_key",
    "cache_state",
    "default_cache_dir",
    "find_compiler",
    "generate",
    "model_hash",
    "openmp_supported",
]

#: Base name of the CasADi-generated source (``casice_gen.c`` / ``casice_gen.h``).
GEN_BASENAME = "casice_gen"
#: Base name of the table kernels (``casice_tables.c`` / ``.h``).
TABLES_BASENAME = "casice_tables"
#: Base name of the plain-C API (``casice_model.c`` / ``.h``).
API_BASENAME = "casice_model"
#: Name of the manifest in an output folder.
MANIFEST = "manifest.json"


@dataclass(frozen=True)
class CodegenResult:
    """What :func:`generate` produced.

    Attributes
    ----------
    out_dir : pathlib.Path
        Folder holding the sources, the headers, the library and ``manifest.json``.
    library : pathlib.Path
        The shared library (``libcasice_<hash12>.so``).
    sources : tuple of pathlib.Path
        C sources to compile into a simulator (``casice_gen.c``, ``casice_tables.c``,
        ``casice_model.c``).
    header : pathlib.Path
        ``casice_model.h``: layout, names, units, hash and the plain-C API.
    key : str
        The build key: SHA-256 of the model hash and how it was built (options, compiler,
        flags, prefix, templates, casice/CasADi versions); the cache key, also in the library
        (``casice_build_key()``).
    status : str
        ``"cached"`` (reused), ``"built"`` (new) or ``"rebuilt: <reason>"`` (stale cache).
    functions : tuple of str
        Names of the generated CasADi Functions.
    dt : float
        Step of ``casice_step`` [s].
    generate_s, compile_s : float
        Wall time of C generation and of compilation [s] (0 when cached).
    compiler : str
        The compiler command and its version line.
    flags : tuple of str
        Compiler flags used.
    tables : tuple of str
        CasADi table functions routed through the specialised kernels (``stall_lift``,
        ``fwd1_stall_lift``, ...); empty with ``fast_bspline=False`` or without tables.
    openmp : bool
        Whether ``casice_step_batch`` was compiled with OpenMP.
    options : CodegenOptions
        The options of the build.
    model_hash : str
        SHA-256 of what was built: the model's description and its generated Functions
        (``CASICE_MODEL_HASH``, ``casice_model_hash()``); the same for ``-O2`` and ``-O3``
        builds, so a start point written for one is accepted by the other.
    prefix : str
        Symbol prefix of the C (``casice_``).
    """

    out_dir: Path
    library: Path
    sources: tuple[Path, ...]
    header: Path
    key: str
    status: str
    functions: tuple[str, ...]
    dt: float
    generate_s: float
    compile_s: float
    compiler: str
    flags: tuple[str, ...] = field(default_factory=tuple)
    tables: tuple[str, ...] = field(default_factory=tuple)
    openmp: bool = False
    options: CodegenOptions = field(default_factory=CodegenOptions)
    model_hash: str = ""
    prefix: str = "casice_"

    def symbol(self, name: str) -> str:
        """The C symbol of a generated name under this build's prefix (``casice_step`` ->
        ``iced_step``)."""
        if name.startswith("casice_"):
            return self.prefix + name[len("casice_"):]
        return name

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "out_dir": str(self.out_dir), "library": str(self.library),
            "sources": [str(s) for s in self.sources], "header": str(self.header),
            "key": self.key, "status": self.status, "functions": list(self.functions),
            "dt_s": self.dt, "generate_s": self.generate_s, "compile_s": self.compile_s,
            "compiler": self.compiler, "flags": list(self.flags), "tables": list(self.tables),
            "openmp": self.openmp, "options": self.options.to_dict(),
            "model_hash": self.model_hash, "prefix": self.prefix,
        }


# -- compiler ---------------------------------------------------------------------------------

def find_compiler(cc: str | None = None) -> tuple[str, str]:
    """The C compiler: ``cc``, else ``$CC``, else ``cc`` or ``gcc`` on the PATH.

    Returns
    -------
    (path, version) : tuple of str
        Absolute path and the first line of ``--version``.

    Raises
    ------
    CodegenError
        No compiler found, or it does not run.
    """
    names = [cc] if cc else ([os.environ["CC"]] if os.environ.get("CC") else ["cc", "gcc"])
    for name in names:
        path = shutil.which(name)
        if path:
            try:
                res = subprocess.run([path, "--version"], capture_output=True, text=True,
                                     timeout=30)
            except (OSError, subprocess.SubprocessError) as exc:
                raise CodegenError(f"C compiler {path} does not run: {exc}") from None
            line = (res.stdout or res.stderr).strip().splitlines()
            return path, (line[0] if line else path)
    which = f"C compiler {names[0]!r} not found" if (cc or os.environ.get("CC")) else \
        "no C compiler found (tried cc, gcc)"
    raise CodegenError(f"{which}: install gcc or pass --cc / set CC to a C compiler")


@lru_cache(maxsize=8)
def openmp_supported(cc_path: str) -> bool:
    """Whether ``cc_path`` compiles and links a shared library with ``-fopenmp``."""
    src = "#include <omp.h>\nint casice_probe(void) { return omp_get_max_threads(); }\n"
    with tempfile.TemporaryDirectory(prefix="casice-omp-") as d:
        (Path(d) / "p.c").write_text(src, encoding="utf-8")
        try:
            res = subprocess.run([cc_path, "-fopenmp", "-fPIC", "-shared", "p.c", "-o", "p.so"],
                                 cwd=d, capture_output=True, timeout=60)
        except (OSError, subprocess.SubprocessError):
            return False
        return res.returncode == 0


# -- hashing and cache ------------------------------------------------------------------------

def model_hash(funcs: Sequence[ca.Function], describe: str = "", *,
               casadi_source: str | None = None) -> str:
    """SHA-256 of what is built: the model description and CasADi's C of the Functions.

    Independent of how the C is compiled (optimisation, compiler, prefix, table kernels), so a
    start point written for one build is accepted by another build of the same model. The C
    text is hashed rather than ``Function.serialize()``, which also carries the derivative
    Functions CasADi caches on the stall tables once a trim or a Jacobian has used them.
    """
    if casadi_source is None:
        with tempfile.TemporaryDirectory(prefix="casice-hash-") as tmp:
            casadi_source = _casadi_source(funcs, Path(tmp))
    h = hashlib.sha256()
    h.update(describe.encode())
    h.update(b"\0")
    h.update(casadi_source.encode())
    return h.hexdigest()


def build_key(model_hash_: str, options: dict[str, Any]) -> str:
    """SHA-256 of a model hash and how it is built: options, compiler, flags, templates,
    casice/CasADi versions (the cache key)."""
    from ..util.version import __version__

    h = hashlib.sha256()
    h.update(json.dumps({"format": CODEGEN_FORMAT, "casice": __version__,
                         "casadi": ca.__version__, "templates": templates_digest(),
                         "model_hash": model_hash_, **options}, sort_keys=True).encode())
    return h.hexdigest()


def default_cache_dir() -> Path:
    """``$CASICE_CACHE_DIR``, else ``$XDG_CACHE_HOME/casice/codegen``, else ``~/.cache/...``."""
    if os.environ.get("CASICE_CACHE_DIR"):
        return Path(os.environ["CASICE_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "casice" / "codegen"


def _sha_file(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _embedded_key(lib: Path) -> str | None:
    m = re.search(re.escape(KEY_TAG.encode()) + rb"([0-9a-f]{64})", lib.read_bytes())
    return m.group(1).decode() if m else None


def cache_state(out: Path, key: str, lib_name: str) -> tuple[bool, str | None]:
    """Whether ``out`` holds a usable build for ``key``: ``(usable, reason if stale)``.

    The reason is None when there is no previous build at all.
    """
    man_path = out / MANIFEST
    if not man_path.exists():
        return False, None
    try:
        man = json.loads(man_path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False, "manifest.json unreadable"
    if man.get("key") != key:
        return False, f"model or options changed (cached {str(man.get('key'))[:12]}, " \
                      f"need {key[:12]})"
    lib = out / lib_name
    if not lib.exists():
        return False, f"{lib_name} missing"
    for rel, sha in man.get("files", {}).items():
        f = out / rel
        if not f.exists():
            return False, f"{rel} missing"
        if _sha_file(f) != sha:
            return False, f"{rel} modified since it was built"
    if _embedded_key(lib) != key:
        return False, f"{lib_name} was built for another model"
    return True, None


# -- generation --------------------------------------------------------------------------------

def _resolve(options: CodegenOptions | None, **overrides: Any) -> CodegenOptions:
    opts = options or CodegenOptions()
    given = {k: v for k, v in overrides.items() if v is not None}
    return dataclasses.replace(opts, **given) if given else opts


def _casadi_source(funcs: Sequence[ca.Function], tmpd: Path) -> str:
    cg = ca.CodeGenerator(f"{GEN_BASENAME}.c", {"with_header": True})
    for f in funcs:
        cg.add(f)
    cwd = os.getcwd()
    try:
        os.chdir(tmpd)  # CodeGenerator writes into the working directory
        cg.generate()
    finally:
        os.chdir(cwd)
    return (tmpd / f"{GEN_BASENAME}.c").read_text(encoding="utf-8")


def generate(model: Model, out_dir: str | Path, *, options: CodegenOptions | None = None,
             dt: float | None = None, extra: Sequence[ca.Function] = (), cc: str | None = None,
             opt_level: str | None = None, fast_bspline: bool | None = None,
             force: bool = False, scenario: ScenarioLayout | None = None) -> CodegenResult:
    """Generate C for ``model`` into ``out_dir`` and compile it to a shared library, with caching.

    If ``out_dir`` already holds a build with the same key (model Functions, options, compiler,
    flags, templates, casice/CasADi versions) whose files are intact, nothing is regenerated
    (``status == "cached"``). A build for another key, or with modified/missing files, is stale:
    it is rebuilt (``status == "rebuilt: <reason>"``) and a :class:`StaleCacheWarning` is issued.

    Parameters
    ----------
    model : Model
        The model.
    out_dir : str or Path
        Output folder (created).
    options : CodegenOptions, optional
        Step, compiler, flags, table kernels, OpenMP (default :class:`CodegenOptions`).
    dt, cc, opt_level, fast_bspline : optional
        Override the same fields of ``options`` (step [s], compiler, ``-O2`` ..., kernels).
    extra : sequence of casadi.Function
        More Functions to generate (e.g. ``casice_closed_loop_step``).
    force : bool
        Rebuild even when the cache is valid.
    scenario : ScenarioLayout, optional
        Names, start state and parameters of the closed loop in ``extra`` (``casice codegen
        --scenario``): ``CASICE_Z_*`` index macros, ``casice_closed_loop_z0`` and friends.

    Raises
    ------
    CodegenError
        No compiler, unwritable folder, bad option, a table the kernels cannot reproduce, or a
        compile error (one line).
    """
    opts = _resolve(options, dt=dt, cc=cc, opt_level=opt_level, fast_bspline=fast_bspline)
    out = Path(out_dir)
    cc_path, cc_version = find_compiler(opts.cc)
    use_omp = bool(opts.openmp and openmp_supported(cc_path))
    # -fno-math-errno: libm calls may be treated as pure (sqrt inline); no result changes
    flags = (opts.opt_level, "-fno-math-errno", "-fPIC", "-shared",
             *(("-fopenmp",) if use_omp else ()), *opts.extra_cflags)
    funcs = codegen_functions(model, dt=opts.dt, extra=extra)
    with tempfile.TemporaryDirectory(prefix="casice-gen-") as tmp:
        casadi_c = _casadi_source(funcs, Path(tmp))
        casadi_h = (Path(tmp) / f"{GEN_BASENAME}.h").read_text(encoding="utf-8")
    mhash = model_hash(funcs, model.describe(), casadi_source=casadi_c)
    if scenario is not None:
        mhash = hashlib.sha256((mhash + json.dumps(
            {"scenario": scenario.name, "z_names": list(scenario.z_names),
             "z0": [float(v) for v in scenario.z0], "p": [float(v) for v in scenario.p],
             "c_names": list(scenario.c_names)})).encode()).hexdigest()
    key = build_key(mhash, {"options": {**opts.to_dict(), "cc": cc_path},
                            "cc_version": cc_version, "flags": list(flags)})
    prefix = opts.prefix
    lib_name = f"lib{prefix}{key[:12]}.so"
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=out, prefix=".probe-", delete=True)
        probe.close()
    except OSError as exc:
        raise CodegenError(f"output folder {out} is not writable: "
                           f"{exc.strerror or exc}") from None
    usable, stale = cache_state(out, key, lib_name)
    sources = tuple(out / f"{b}.c" for b in (GEN_BASENAME, TABLES_BASENAME, API_BASENAME))
    result: dict[str, Any] = dict(
        out_dir=out, library=out / lib_name, sources=sources, header=out / f"{API_BASENAME}.h",
        key=key, functions=tuple(f.name() for f in funcs), dt=opts.dt,
        compiler=f"{cc_path} ({cc_version})", flags=flags, openmp=use_omp, options=opts,
        model_hash=mhash, prefix=prefix)
    if usable and not force:
        man = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
        return CodegenResult(status="cached", generate_s=0.0, compile_s=0.0,
                             tables=tuple(man.get("tables", ())), **result)
    if stale:
        warnings.warn(f"stale cached library in {out} ({stale}): rebuilding",
                      StaleCacheWarning, stacklevel=2)
    status = "built" if stale is None else f"rebuilt: {stale}"
    if force and usable:
        status = "rebuilt: forced"

    with tempfile.TemporaryDirectory(dir=out, prefix=".build-") as tmp:
        tmpd = Path(tmp)
        t0 = time.perf_counter()
        gen_c = casadi_c
        patches = [fit_table_patch(t) for t in model_tables(model, funcs)] \
            if opts.fast_bspline else []
        gen_c, replaced = substitute_tables(gen_c, patches)
        tab_c, tab_h = render_tables(patches)
        texts = {f"{GEN_BASENAME}.c": gen_c,
                 f"{TABLES_BASENAME}.c": tab_c, f"{TABLES_BASENAME}.h": tab_h,
                 f"{API_BASENAME}.h": header_source(model, funcs, key, opts.dt,
                                                    opts.batch_chunk, model_hash=mhash,
                                                    scenario=scenario),
                 f"{API_BASENAME}.c": api_source(model, funcs, key, model_hash=mhash,
                                                 scenario=scenario),
                 "CMakeLists.txt": cmake_source(prefix)}
        (tmpd / f"{GEN_BASENAME}.h").write_text(apply_prefix(casadi_h, prefix),
                                                encoding="utf-8")
        texts = {n: apply_prefix(t, prefix) for n, t in texts.items()}
        for name, text in texts.items():
            (tmpd / name).write_text(text, encoding="utf-8")
        t_gen = time.perf_counter() - t0
        t0 = time.perf_counter()
        cmd = [cc_path, *flags, *(s_.name for s_ in sources), "-o", lib_name, "-lm"]
        try:
            res = subprocess.run(cmd, cwd=tmpd, capture_output=True, text=True, timeout=600)
        except (OSError, subprocess.SubprocessError) as exc:
            raise CodegenError(f"compiler {cc_path} failed to run: {exc}") from None
        t_cc = time.perf_counter() - t0
        if res.returncode != 0:
            msg = [ln for ln in res.stderr.splitlines() if "error" in ln] or \
                res.stderr.strip().splitlines() or ["no output"]
            raise CodegenError(f"compiling the generated C failed ({cc_path}): {msg[0]}")
        files = [*texts, f"{GEN_BASENAME}.h", lib_name]
        # a "compiler" that exits 0 without its output must not touch the cache: check the
        # library exists and loads before anything in ``out`` is replaced
        lib_tmp = tmpd / lib_name
        missing = [n for n in files if not (tmpd / n).is_file()]
        if missing or lib_tmp.stat().st_size == 0:
            raise CodegenError(f"the compiler {cc_path} exited 0 but wrote no usable "
                               f"{missing[0] if missing else lib_name}; the previous build in "
                               f"{out} is unchanged")
        try:
            ctypes.CDLL(str(lib_tmp))
        except OSError as exc:
            raise CodegenError(f"the library the compiler {cc_path} wrote does not load "
                               f"({str(exc).splitlines()[0]}); the previous build in {out} is "
                               "unchanged") from None
        (out / MANIFEST).unlink(missing_ok=True)  # invalid while files are replaced
        for name in files:
            os.replace(tmpd / name, out / name)
        for old in out.glob(f"lib{prefix}*.so"):
            if old.name != lib_name:
                old.unlink(missing_ok=True)
        manifest = {"key": key, "model_hash": mhash, "prefix": prefix,
                    "model": model.describe(), "dt_s": opts.dt,
                    "compiler": f"{cc_path} ({cc_version})", "flags": list(flags),
                    "options": opts.to_dict(), "openmp": use_omp,
                    "functions": [f.name() for f in funcs], "library": lib_name,
                    "generate_s": t_gen, "compile_s": t_cc, "tables": replaced,
                    "table_check": {p.fn_name: {"max_error": p.max_error,
                                                "max_grad_error": p.max_grad_error}
                                    for p in patches},
                    "files": {n: _sha_file(out / n) for n in files}}
        atomic_write_text(out / MANIFEST, json.dumps(manifest, indent=2) + "\n")
    return CodegenResult(status=status, generate_s=t_gen, compile_s=t_cc,
                         tables=tuple(replaced), **result)


def build_cached(model: Model, *, cache_dir: str | Path | None = None,
                 options: CodegenOptions | None = None, dt: float | None = None,
                 extra: Sequence[ca.Function] = (), cc: str | None = None,
                 opt_level: str | None = None) -> CodegenResult:
    """:func:`generate` into ``cache_dir/<hash16>`` (default :func:`default_cache_dir`).

    The folder name is a hash of the model description, the options and the ``extra``
    Functions, so each model/scenario has its own slot; an unchanged model is reused without
    regeneration, and a model whose data changed under the same description is rebuilt in place
    with a :class:`StaleCacheWarning`.
    """
    opts = _resolve(options, dt=dt, cc=cc, opt_level=opt_level)
    base = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    h = hashlib.sha256(f"{model.describe()}|{model.aircraft.title}|"
                       f"{json.dumps(opts.to_dict(), sort_keys=True)}".encode())
    for f in extra:  # each closed loop (scenario) gets its own slot
        h.update(f.serialize().encode())
    slot = h.hexdigest()[:16]
    return generate(model, base / slot, options=opts, extra=extra)
