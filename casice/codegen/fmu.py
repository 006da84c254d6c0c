"""An FMI 2.0 co-simulation FMU of the iced aircraft around the generated C.

:func:`export_fmu` generates casice's C (:func:`~casice.codegen.generate`, with the envelope
margins), wraps it in the FMI 2.0 co-simulation interface (``templates/fmu2_cs.c.in``),
compiles the binary for this platform and packs ``modelDescription.xml``, the binary, the C
sources (so a user can rebuild it for another platform) and a build record into one ``.fmu``.

Why FMI 2.0 co-simulation: every FMI master (Simulink, OpenModelica, Dymola, Simcenter Amesim,
co-simulation masters) imports it, and the FMU's fixed RK4 step is the generated
``casice_step`` itself, so the FMU gives ``casice simulate``'s numbers (1e-16 measured) rather
than those of the importing tool's integrator. A model-exchange FMU would integrate
``casice_sim_dynamics`` with the master's solver instead (``docs/fmu.md``).
"""

from __future__ import annotations

import hashlib
import json
import platform
import shutil
import subprocess
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..io.fileio import atomic_write_bytes
from ..model.symbolic_model import INPUT_NAMES, INPUT_UNITS, OUTPUT_NAMES, OUTPUT_UNITS, Model
from ..simulation.simulate import SIM_STATE_NAMES
from ..trimming.margins import margins as margins_fn
from .build import API_BASENAME, GEN_BASENAME, TABLES_BASENAME, build_cached, find_compiler
from .functions import SIM_STATE_UNITS
from .options import CodegenError, CodegenOptions
from .templates import render

__all__ = ["FMI_VERSION", "FmuResult", "MODEL_IDENTIFIER", "export_fmu", "fmu_platform"]

#: FMI version of the FMU.
FMI_VERSION = "2.0"
#: ``modelIdentifier`` (the binary's name) of the FMU.
MODEL_IDENTIFIER = "casice_aircraft"

_VR_Y, _VR_M, _VR_U, _VR_P, _VR_FREEZE = 100, 200, 300, 400, 410

#: Descriptions of the FMU's variables (from docs/model.md).
_STATE_DESC = {
    "V": "true airspeed", "alpha": "angle of attack", "beta": "angle of sideslip",
    "p": "roll rate (body x)", "q": "pitch rate (body y)", "r": "yaw rate (body z)",
    "phi": "bank angle (3-2-1 Euler)", "theta": "pitch angle (3-2-1 Euler)",
    "psi": "heading (3-2-1 Euler)", "x_N": "north position from the start",
    "y_E": "east position from the start", "h": "geometric altitude",
    "t_ice_min": "ice counter: minutes of icing the aircraft has accumulated",
}
_INPUT_DESC = {
    "de_L": "left elevator, trailing edge down positive",
    "de_R": "right elevator, trailing edge down positive",
    "da_L": "left aileron, trailing edge down positive",
    "da_R": "right aileron, trailing edge down positive",
    "dr": "rudder, trailing edge left positive",
    "thr_L": "left throttle, fraction of maximum thrust",
    "thr_R": "right throttle, fraction of maximum thrust",
}
_OUTPUT_DESC = {
    "n_z": "load factor", "CL": "lift coefficient", "CD": "drag coefficient",
    "CY": "side-force coefficient", "Cl": "rolling-moment coefficient",
    "Cm": "pitching-moment coefficient", "Cn": "yawing-moment coefficient",
    "qbar_Pa": "dynamic pressure", "mach": "Mach number", "thrust_N": "total thrust",
    "alpha_stall": "stall angle of attack at the current ice time",
    "stall_margin": "stall angle minus angle of attack", "alpha_dot": "rate of alpha",
    "beta_dot": "rate of beta", "gamma": "flight-path angle",
}
_PARAMS = (  # name, unit, description
    ("t_ice_start_min", "min", "ice counter at the start (the trim's ice time)"),
    ("mass_kg", "kg", "aircraft mass"),
    ("h_ice_min_m", "m", "bottom of the icing band: the counter grows inside the band"),
    ("h_ice_max_m", "m", "top of the icing band"),
    ("melt_rate", "min/min", "rate at which the counter falls outside the band"),
    ("trim_altitude_m", "m", "altitude of the start trim (level flight)"),
    ("trim_speed_m_s", "m/s", "true airspeed of the start trim"),
    ("trim_tol", None, "largest residual of the start trim's Newton iteration"),
)
#: SI base-unit exponents of the units the FMU uses (FMI 2.0 section 2.2.2).
_UNITS = {"m/s": {"m": 1, "s": -1}, "rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1},
          "m": {"m": 1}, "min": {"s": 1, "factor": 60}, "kg": {"kg": 1}, "Pa":
          {"kg": 1, "m": -1, "s": -2}, "N": {"kg": 1, "m": 1, "s": -2}, "s": {"s": 1},
          "g": {"m": 1, "s": -2, "factor": 9.80665}, "min/min": {}}


def fmu_platform() -> str:
    """The FMI 2.0 binaries folder of this platform (``linux64``, ``darwin64``, ``win64``)."""
    system = platform.system()
    bits = "64" if platform.architecture()[0] == "64bit" else "32"
    if system == "Linux":
        return f"linux{bits}"
    if system == "Darwin":
        return "darwin64"
    if system == "Windows":
        return f"win{bits}"
    raise CodegenError(f"no FMI 2.0 platform name for {system}")


@dataclass(frozen=True)
class FmuResult:
    """What :func:`export_fmu` produced.

    Attributes
    ----------
    path : pathlib.Path
        The ``.fmu`` file.
    model_hash : str
        The model hash of the generated C (``CASICE_MODEL_HASH``), also in the FMU's metadata.
    guid : str
        The FMU's GUID (derived from the build key).
    dt : float
        The fixed step of the FMU [s]; communication steps must be multiples of it.
    trim : Any
        The :class:`casice.trimming.api.TrimResult` embedded as the start.
    variables : tuple of str
        Names of the FMU's variables, in value-reference order within each group.
    """

    path: Path
    model_hash: str
    guid: str
    dt: float
    trim: Any
    variables: tuple[str, ...]


def _unit_attr(u: str | None) -> dict[str, str]:
    return {"unit": u} if u and u != "-" else {}


def _model_description(model: Model, res: Any, tr: Any, dt: float, t_end_s: float,
                       freeze: bool, guid: str, margin_names: tuple[str, ...],
                       margin_units: tuple[str, ...], sources: list[str]
                       ) -> tuple[bytes, list[str]]:
    from ..util.version import __version__

    root = ET.Element("fmiModelDescription", {
        "fmiVersion": FMI_VERSION, "modelName": f"casice {model.describe()}",
        "guid": guid, "description": (
            f"casice {__version__}: {model.describe()}. Model hash {res.model_hash}. "
            f"Co-simulation with the generated RK4 step of {dt} s and the ice counter."),
        "generationTool": f"casice {__version__}", "version": res.model_hash[:12],
        "variableNamingConvention": "structured", "numberOfEventIndicators": "0"})
    cs = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": MODEL_IDENTIFIER, "canHandleVariableCommunicationStepSize": "true",
        "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "false",
        "canSerializeFMUstate": "false", "providesDirectionalDerivative": "false",
        "canInterpolateInputs": "false", "maxOutputDerivativeOrder": "0"})
    files = ET.SubElement(cs, "SourceFiles")
    for s in sources:
        if s.endswith(".c"):
            ET.SubElement(files, "File", {"name": s})
    units = ET.SubElement(root, "UnitDefinitions")
    used = sorted({u for u in (*SIM_STATE_UNITS, *INPUT_UNITS, *OUTPUT_UNITS, *margin_units,
                               *(p[1] for p in _PARAMS)) if u and u != "-"})
    for u in used:
        if u not in _UNITS:
            raise CodegenError(f"FMU: no SI definition for the unit {u!r}")
        base = {k: str(v) for k, v in _UNITS[u].items()}
        el = ET.SubElement(units, "Unit", {"name": u})
        ET.SubElement(el, "BaseUnit", base)
    ET.SubElement(root, "DefaultExperiment", {"startTime": "0.0", "stopTime": repr(t_end_s),
                                              "stepSize": repr(dt)})
    ann = ET.SubElement(root, "VendorAnnotations")
    tool = ET.SubElement(ann, "Tool", {"name": "casice"})
    ET.SubElement(tool, "Build", {"casice_version": __version__,
                                  "model_hash": res.model_hash, "build_key": res.key,
                                  "model": model.describe(), "dt_s": repr(dt)})
    mv = ET.SubElement(root, "ModelVariables")
    names: list[str] = []
    outputs: list[int] = []

    def var(name: str, vr: int, causality: str, variability: str, desc: str, unit: str | None,
            initial: str | None = None, start: float | bool | None = None,
            kind: str = "Real", limits: tuple[float, float] | None = None) -> None:
        attrs = {"name": name, "valueReference": str(vr), "description": desc,
                 "causality": causality, "variability": variability}
        if initial:
            attrs["initial"] = initial
        el = ET.SubElement(mv, "ScalarVariable", attrs)
        t: dict[str, str] = {}
        if kind == "Real":
            t.update(_unit_attr(unit))
            if limits is not None:
                t["min"], t["max"] = repr(float(limits[0])), repr(float(limits[1]))
        if start is not None:
            t["start"] = ("true" if start else "false") if kind == "Boolean" else \
                repr(float(start))
        ET.SubElement(el, kind, t)
        names.append(name)
        if causality == "output":
            outputs.append(len(names))

    for i, (n, un) in enumerate(zip(SIM_STATE_NAMES, SIM_STATE_UNITS, strict=True)):
        var(n, i, "output", "continuous", _STATE_DESC[n], un)
    for i, (n, un) in enumerate(zip(OUTPUT_NAMES, OUTPUT_UNITS, strict=True)):
        if n in SIM_STATE_NAMES:
            continue  # alpha, beta and the ice time are states already
        var(n, _VR_Y + i, "output", "continuous", _OUTPUT_DESC[n], un)
    for i, (n, un) in enumerate(zip(margin_names, margin_units, strict=True)):
        var(f"margins.{n}", _VR_M + i, "output", "continuous",
            f"live envelope margin {n} (casice.trimming.margins)", un)
    lo, hi = model.input_bounds()
    for j, (n, un) in enumerate(zip(INPUT_NAMES, INPUT_UNITS, strict=True)):
        var(n, _VR_U + j, "input", "continuous",
            f"{_INPUT_DESC[n]}; held over each step, saturated at the limits", un,
            start=float(tr.u[j]), limits=(float(lo[j]), float(hi[j])))
    par_start = _par_start(tr)
    for k, (n, un, desc) in enumerate(_PARAMS):
        var(n, _VR_P + k, "parameter", "fixed", desc, un, initial="exact", start=par_start[k])
    var("freeze_ice", _VR_FREEZE, "parameter", "fixed",
        "hold the ice counter at t_ice_start_min (no growth, no melting)", None,
        initial="exact", start=freeze, kind="Boolean")
    ms = ET.SubElement(root, "ModelStructure")
    out_el = ET.SubElement(ms, "Outputs")
    init_el = ET.SubElement(ms, "InitialUnknowns")
    for idx in outputs:
        ET.SubElement(out_el, "Unknown", {"index": str(idx)})
        ET.SubElement(init_el, "Unknown", {"index": str(idx)})
    ET.indent(root)
    return (b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8")
            + b"\n"), names


def _par_start(tr: Any) -> list[float]:
    p = np.asarray(tr.p, float)
    return [float(p[0]), float(p[1]), float(p[2]), float(p[3]), float(p[4]),
            float(tr.x[11]), float(tr.x[0]), 1e-10]


def export_fmu(model: Model, out_dir: str | Path, *, altitude_m: float = 4450.0,
               speed_m_s: float = 125.0, t_ice_min: float = 0.0, freeze_ice: bool = False,
               dt: float = 0.02, stop_time_s: float = 60.0, cc: str | None = None,
               opt_level: str = "-O2", name: str | None = None, margins: bool = True,
               cache_dir: str | Path | None = None) -> FmuResult:
    """Export the iced aircraft as an FMI 2.0 co-simulation FMU.

    Parameters
    ----------
    model : Model
        The model.
    out_dir : str or Path
        Folder for the ``.fmu`` (created).
    altitude_m, speed_m_s, t_ice_min : float
        The start: a level trim at this altitude [m], true airspeed [m/s] and ice time [min],
        embedded in the FMU and the default of its parameters ``trim_altitude_m``,
        ``trim_speed_m_s`` and ``t_ice_start_min`` (the FMU trims again in C at
        initialization when they are changed).
    freeze_ice : bool
        Default of the parameter ``freeze_ice``: hold the ice counter (the aircraft after
        exactly ``t_ice_min``), instead of growing it inside the icing band.
    dt : float
        Fixed RK4 step [s]; the communication step must be a multiple of it.
    stop_time_s : float
        Stop time of the FMU's default experiment [s].
    cc, opt_level : optional
        C compiler and optimisation.
    name : str, optional
        File name of the FMU (default ``casice_<aircraft>_<hash8>.fmu``).
    margins : bool
        Include the live envelope margins (``margins.*`` outputs, :mod:`casice.trimming.margins`);
        they make the C about four times larger (about 50 s of compilation instead of 10).
    cache_dir : str or Path, optional
        Build cache of the generated C (default :func:`~casice.codegen.default_cache_dir`).

    Returns
    -------
    FmuResult

    Raises
    ------
    casice.codegen.CodegenError
        No compiler, a failed build, or an unwritable folder (one line).
    casice.trimming.api.TrimError
        The start condition cannot be trimmed.
    """
    from ..trimming.api import trim
    from ..trimming.margins import MARGIN_NAMES, MARGIN_UNITS

    out = Path(out_dir)
    tr = trim(model, altitude_m, speed_m_s, t_ice_min)
    opts = CodegenOptions(dt=dt, cc=cc, opt_level=opt_level, openmp=False)
    cc_path, _ = find_compiler(cc)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CodegenError(f"output folder {out} is not writable: {exc.strerror or exc}") \
            from None
    with tempfile.TemporaryDirectory(prefix="casice-fmu-") as tmp:
        tmpd = Path(tmp)
        # the generated C comes from the build cache (a second export of the model reuses it)
        res = build_cached(model, options=opts, extra=[margins_fn(model)] if margins else [],
                           cache_dir=cache_dir)
        m_names, m_units = (MARGIN_NAMES, MARGIN_UNITS) if margins else ((), ())
        guid = "{" + str(uuid.UUID(hashlib.sha256(res.key.encode()).hexdigest()[:32])) + "}"
        from ..util.version import __version__

        fmu_c = render("fmu2_cs.c.in", DESCRIBE=model.describe().replace("*/", "* /"),
                       VERSION=__version__, MODEL_HASH=res.model_hash, GUID=guid,
                       NM=len(m_names),
                       X_TRIM=", ".join(repr(float(v)) for v in tr.x),
                       U_TRIM=", ".join(repr(float(v)) for v in tr.u),
                       PAR_START=", ".join(repr(v) for v in _par_start(tr)),
                       FREEZE=1 if freeze_ice else 0)
        src = tmpd / "fmu" / "sources"
        src.mkdir(parents=True)
        names = [f"{b}{e}" for b in (GEN_BASENAME, TABLES_BASENAME, API_BASENAME)
                 for e in (".c", ".h")]
        for n in names:
            shutil.copy(res.out_dir / n, src / n)
        (src / "fmu.c").write_text(fmu_c, encoding="utf-8")
        sources = [*names, "fmu.c"]
        plat = fmu_platform()
        ext = {"linux": ".so", "darwin": ".dylib", "win": ".dll"}[plat.rstrip("0123456789")]
        binf = tmpd / "fmu" / "binaries" / plat
        binf.mkdir(parents=True)
        cmd = [cc_path, opt_level, "-fno-math-errno", "-fPIC", "-shared",
               *(s for s in sources if s.endswith(".c")), "-o",
               str(binf / f"{MODEL_IDENTIFIER}{ext}"), "-lm"]
        try:
            r = subprocess.run(cmd, cwd=src, capture_output=True, text=True, timeout=600)
        except (OSError, subprocess.SubprocessError) as exc:
            raise CodegenError(f"compiler {cc_path} failed to run: {exc}") from None
        if r.returncode != 0:
            msg = [ln for ln in r.stderr.splitlines() if "error" in ln] or ["no output"]
            raise CodegenError(f"compiling the FMU failed ({cc_path}): {msg[0]}")
        xml, var_names = _model_description(
            model, res, tr, dt, float(stop_time_s), freeze_ice, guid, m_names, m_units, sources)
        (tmpd / "fmu" / "modelDescription.xml").write_bytes(xml)
        resources = tmpd / "fmu" / "resources"
        resources.mkdir()
        build = {"casice_version": __version__, "model": model.describe(),
                 "model_hash": res.model_hash, "build_key": res.key, "fmi_version": FMI_VERSION,
                 "kind": "co-simulation", "dt_s": dt, "guid": guid,
                 "trim": {"altitude_m": altitude_m, "speed_m_s": speed_m_s,
                          "t_ice_min": t_ice_min, "x": [float(v) for v in tr.x],
                          "u": [float(v) for v in tr.u]},
                 "compiler": res.compiler, "flags": [opt_level, "-fno-math-errno"],
                 "rebuild": f"cc {opt_level} -fno-math-errno -fPIC -shared "
                            f"{' '.join(s for s in sources if s.endswith('.c'))} "
                            f"-o {MODEL_IDENTIFIER}{ext} -lm"}
        (resources / "casice_build.json").write_text(json.dumps(build, indent=2) + "\n",
                                                     encoding="utf-8")
        fname = name or f"casice_{model.aircraft.name}_{res.model_hash[:8]}.fmu"
        buf = tmpd / "out.fmu"
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
            root = tmpd / "fmu"
            for f in sorted(root.rglob("*")):
                if f.is_file():
                    z.write(f, f.relative_to(root).as_posix())
        path = out / fname
        atomic_write_bytes(path, buf.read_bytes())
    return FmuResult(path=path, model_hash=res.model_hash, guid=guid, dt=float(dt), trim=tr,
                     variables=tuple(var_names))
