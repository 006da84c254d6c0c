"""The FMU (issue 27): FMPy validates it, flies the elevator doublet from a trim, clean and at
3 min of ice, equal to ``casice simulate`` to 1e-12, and loads from a fresh folder in a Python
that can import neither casice nor CasADi."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile

import numpy as np
import pytest

pytestmark = [pytest.mark.fmi,
              pytest.mark.skipif(shutil.which("gcc") is None and shutil.which("cc") is None,
                                 reason="needs a C compiler")]
fmpy = pytest.importorskip("fmpy", reason="needs the fmi extra: pip install 'casice[fmi]'")

STATES = ("V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "x_N", "y_E", "h",
          "t_ice_min")
INPUTS = ("de_L", "de_R", "da_L", "da_R", "dr", "thr_L", "thr_R")


@pytest.fixture(scope="module")
def model():
    from casice import build_model

    return build_model("citation2", icing="all")


@pytest.fixture(scope="module")
def fmu(model, tmp_path_factory):
    from casice.codegen.fmu import export_fmu

    return export_fmu(model, tmp_path_factory.mktemp("fmu"), altitude_m=4450.0,
                      speed_m_s=125.0, t_ice_min=0.0,
                      cache_dir=tmp_path_factory.mktemp("fmu_cache"))


def test_fmpy_validates_the_fmu_and_its_contents(fmu, model):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu.path)) == []
    md = read_model_description(str(fmu.path))
    assert md.fmiVersion == "2.0" and md.coSimulation is not None
    assert md.coSimulation.modelIdentifier == "casice_aircraft"
    assert fmu.model_hash in md.description and md.generationTool.startswith("casice ")
    byname = {v.name: v for v in md.modelVariables}
    for n in INPUTS:
        assert byname[n].causality == "input" and byname[n].unit in ("rad", None)
    for n in (*STATES, "n_z", "margins.stall_margin", "margins.V_stall_1g_m_s"):
        assert byname[n].causality == "output", n
    assert byname["V"].unit == "m/s" and byname["t_ice_min"].unit == "min"
    assert byname["t_ice_start_min"].causality == "parameter"
    assert byname["freeze_ice"].type == "Boolean"
    assert all(v.description for v in md.modelVariables)
    with zipfile.ZipFile(fmu.path) as z:
        names = set(z.namelist())
        build = json.loads(z.read("resources/casice_build.json"))
    assert "binaries/linux64/casice_aircraft.so" in names
    for s in ("casice_gen.c", "casice_tables.c", "casice_model.c", "casice_model.h", "fmu.c"):
        assert f"sources/{s}" in names
    assert build["model_hash"] == fmu.model_hash and build["kind"] == "co-simulation"


def _signal(u: np.ndarray, dt: float) -> np.ndarray:
    sig = np.zeros(len(u), dtype=[("time", float)] + [(n, float) for n in INPUTS])
    sig["time"] = np.arange(len(u)) * dt
    for j, n in enumerate(INPUTS):
        sig[n] = u[:, j]
    return sig


@pytest.mark.parametrize("scenario,t_ice", [("elevator_doublet_clean", 0.0),
                                            ("elevator_doublet_ice_3min", 3.0)])
def test_fmpy_doublet_equals_casice_simulate(fmu, model, scenario, t_ice):
    """The doublet's inputs (as simulate() applied them) through FMPy's simulate_fmu with the
    FMU's step: the states equal casice simulate's to 1e-12 relative (absolute below 1).
    The FMU runs the same generated RK4 step, so the difference is compiled-C rounding
    (measured about 2e-16); the FMU trims in C (casice_trim_level) at its parameters, equal
    to casice trim's to about 1e-16."""
    from fmpy import simulate_fmu

    from casice.simulation.scenarios import load_scenario
    from casice.simulation.simulate import simulate

    sc = load_scenario(scenario)
    py = simulate(model, sc)
    assert py.completed
    n = py.z.shape[0] - 1
    res = simulate_fmu(str(fmu.path), stop_time=n * fmu.dt, step_size=fmu.dt,
                       output_interval=fmu.dt, input=_signal(py.u[:n + 1], fmu.dt),
                       start_values={"t_ice_start_min": t_ice, "freeze_ice": True},
                       output=[*STATES, "n_z", "margins.stall_margin"])
    Z = np.column_stack([res[n_] for n_ in STATES])
    assert Z.shape == py.z[:, :13].shape
    err = np.abs(Z - py.z[:, :13]) / np.maximum(np.abs(py.z[:, :13]), 1.0)
    print(f"{scenario}: FMU vs casice simulate, max error {err.max():.2e} over {n} steps")
    assert err.max() <= 1e-12
    assert np.all(Z[:, 12] == t_ice)  # frozen counter
    # the doublet moved the aircraft (not a trivial pass), and n_z is an output
    assert np.ptp(Z[:, 4]) > 0.01 and np.ptp(res["n_z"]) > 0.05


def test_fmu_errors_are_reported(fmu):
    from fmpy import simulate_fmu

    with pytest.raises(Exception, match="Error|error|failed"):
        simulate_fmu(str(fmu.path), stop_time=0.1, output_interval=0.015)  # not k * dt
    with pytest.raises(Exception, match="Error|error|failed"):  # no trim at 250 m/s
        simulate_fmu(str(fmu.path), stop_time=0.1, start_values={"trim_speed_m_s": 250.0})


_ISOLATED = r"""
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("casice", "casadi"):
            raise ImportError(f"{name} is blocked: the FMU must not need it")
        return None
sys.meta_path.insert(0, Block())
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu
assert validate_fmu(sys.argv[1]) == []
r = simulate_fmu(sys.argv[1], stop_time=1.0, output=["V", "h", "t_ice_min"])
try:
    import casadi  # noqa
    print("casadi importable")
except ImportError:
    pass
print(len(r), r["V"][-1], r["h"][-1])
"""


def test_fmu_loads_from_a_fresh_folder_without_casice_or_casadi(fmu, tmp_path):
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    path = fresh / "aircraft.fmu"
    shutil.copy(fmu.path, path)
    # -I: isolated mode, no PYTHONPATH (the worktree's casice) and no user site
    r = subprocess.run([sys.executable, "-I", "-c", _ISOLATED, str(path)], cwd=fresh,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "casadi importable" not in r.stdout
    n, V, h = r.stdout.split()
    assert int(n) >= 2 and abs(float(V) - 125.0) < 1.0 and abs(float(h) - 4450.0) < 5.0
    with zipfile.ZipFile(path) as z:
        z.extract("binaries/linux64/casice_aircraft.so", tmp_path / "x")
    if shutil.which("ldd"):
        libs = subprocess.run(["ldd", str(tmp_path / "x" / "binaries" / "linux64" /
                                          "casice_aircraft.so")], capture_output=True,
                              text=True).stdout
        assert "casadi" not in libs and "python" not in libs


def test_cli_fmu_with_check(tmp_path, capsys, monkeypatch):
    from casice.cli import main

    monkeypatch.setenv("CASICE_CACHE_DIR", str(tmp_path / "cache"))
    assert main(["fmu", "--out", str(tmp_path / "f"), "--icing", "nominal", "--check",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["check"]["problems"] == 0 and out["kind"] == "co-simulation"
    assert abs(out["check"]["V_end_m_s"] - 125.0) < 1.0
    (tmp_path / "file").write_text("")
    assert main(["fmu", "--out", str(tmp_path / "file" / "sub")]) == 2
    err = capsys.readouterr().err
    assert "not writable" in err and len(err.strip().splitlines()) == 1
