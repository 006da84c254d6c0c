"""Probe: CasADi 3.8's DaeBuilder FMI 3.0 model-exchange export of casice (issue 27).

Builds a DaeBuilder with the 13 simulation states (``casice_sim_dynamics``: the ice counter
integrated too), the 7 inputs and the 5 parameters, exports, compiles and packs the FMU with
``export_fmu``/``compile_fmu``/``pack_fmu``, then asks FMPy to validate it and evaluates the
state derivatives at the trim against casice's.

Measured with CasADi 3.8.2 and FMPy 0.3.32 (why casice ships the FMI 2.0 co-simulation FMU of
``casice fmu`` instead, docs/fmu.md):

- FMPy's validate_fmu reports 13 problems: the exported names ``__assign__der(V)__`` are not
  legal under the naming convention "structured" the export declares;
- the states carry no start values in modelDescription.xml;
- the derivatives the FMU returns at the trim are NaN for V, alpha, beta, p, q, r and the ice
  counter (the kinematic rows are right), so CVode fails at t = 0.

Run: ``python studies/fmi3_daebuilder_probe.py OUT_DIR`` (needs the fmi extra and a compiler).
"""

from __future__ import annotations

import ctypes
import os
import sys
from pathlib import Path

import casadi as ca
import numpy as np

from casice import build_model
from casice.model.symbolic_model import INPUT_NAMES, PARAM_NAMES
from casice.simulation.simulate import SIM_STATE_NAMES, augmented_dynamics
from casice.trimming.api import trim


def main(out: Path) -> int:
    import fmpy
    from fmpy import extract, read_model_description
    from fmpy.fmi3 import FMU3Model
    from fmpy.validation import validate_fmu

    m = build_model("citation2", icing="all")
    tr = trim(m, 4450.0, 125.0, 3.0)
    F = augmented_dynamics(m)
    dae = ca.DaeBuilder("casice_me")
    X = [dae.add(n, "output", "continuous", {}) for n in SIM_STATE_NAMES]
    U = [dae.add(n, "input", "continuous", {}) for n in INPUT_NAMES]
    pnames = ["t_ice_param_min", *PARAM_NAMES[1:]]  # t_ice_min is the counter state's name
    P = [dae.add(n, "parameter", "fixed", {}) for n in pnames]
    xdot = F(ca.vertcat(*X), ca.vertcat(*U), ca.vertcat(*P))
    for i, x in enumerate(X):
        dae.eq(dae.der(x), xdot[i], {})
    x0 = np.r_[tr.x, 3.0]
    p = tr.p.copy()
    p[2], p[3], p[4] = 1e9, 2e9, 0.0
    for names, vals in ((SIM_STATE_NAMES, x0), (INPUT_NAMES, tr.u), (pnames, p)):
        for n, v in zip(names, vals, strict=True):
            dae.set_start(n, float(v))
    out.mkdir(parents=True, exist_ok=True)
    cwd = os.getcwd()
    os.chdir(out)  # export_fmu writes into the working directory
    try:
        files = dae.export_fmu({"no_warning": True})
        inc = str(Path(fmpy.__file__).parent / "c-code")  # the FMI 3 headers
        files = dae.compile_fmu(files, {"include_dirs": [inc]})
        dae.pack_fmu(files, {})
    finally:
        os.chdir(cwd)
    path = out / "casice_me.fmu"
    problems = validate_fmu(str(path))
    print(f"validate_fmu: {len(problems)} problem(s)")
    for pr in problems[:3]:
        print("  ", pr.splitlines()[0])
    md = read_model_description(str(path), validate=False)
    starts = {v.name: v.start for v in md.modelVariables if v.name in SIM_STATE_NAMES}
    print("state start values:", starts)
    fmu = FMU3Model(guid=md.instantiationToken, unzipDirectory=extract(str(path)),
                    modelIdentifier=md.modelExchange.modelIdentifier)
    fmu.instantiate()
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    dx = (ctypes.c_double * 13)()
    fmu.fmi3GetContinuousStateDerivatives(fmu.component, dx, 13)
    ref = np.asarray(F(x0, tr.u, p)).ravel()
    for n, a, b in zip(SIM_STATE_NAMES, dx, ref, strict=True):
        print(f"  d{n}/dt  FMU {a: .6e}  casice {b: .6e}")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1] if len(sys.argv) > 1 else "fmi3_probe")))
