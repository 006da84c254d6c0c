"""The generated C as an integrator adopts it (issue 27): the simulation dynamics with the ice
counter, the checked step and the published limits, identity (model hash apart from the build
key), ABI and name accessors, prefixed builds linked into one C++ program, the CMake build,
the scenario's closed loop from C against simulate(), and the C Newton trim against casice
trim."""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from casice import build_model
from casice import codegen as cg

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "realtime_c"


@pytest.fixture(scope="module")
def model():
    return build_model("citation2", icing="all")


@pytest.fixture(scope="module")
def built(model, tmp_path_factory):
    return cg.generate(model, tmp_path_factory.mktemp("api") / "gen")


@pytest.fixture(scope="module")
def cm(built):
    return cg.CompiledModel(built)


def _compile(out: Path, main: Path, gens: list[Path], compiler: str = "gcc") -> Path:
    """Compile the generated C of each folder in ``gens`` to objects and link ``main``."""
    objs = []
    for g in gens:
        for src in ("casice_gen.c", "casice_tables.c", "casice_model.c"):
            o = out / f"{g.name}_{src}.o"
            r = subprocess.run(["gcc", "-O2", "-fno-math-errno", "-c", str(g / src), "-I", str(g),
                                "-o", str(o)], capture_output=True, text=True)
            assert r.returncode == 0, r.stderr
            objs.append(str(o))
    prog = out / main.stem
    incs = [f"-I{g.parent}" for g in gens[:1]] + [f"-I{g}" for g in gens[:1]]
    r = subprocess.run([compiler, "-O2", "-Wall", "-Wextra", *incs, str(main), *objs, "-lm",
                        "-o", str(prog)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "warning" not in r.stderr, r.stderr
    return prog


def test_sim_dynamics_exports_the_ice_counter_rate(model, cm):
    """casice_sim_dynamics is the augmented model: the 12 state derivatives at the counter's
    ice time, and the counter's rate, 1 min/min inside the band, -melt_rate outside."""
    from casice.simulation.simulate import augmented_dynamics

    F = augmented_dynamics(model)
    p = model.p(h_ice_min_m=3000.0, h_ice_max_m=6000.0, melt_rate=0.7)
    for h, rate in ((4450.0, 1.0 / 60.0), (8000.0, -0.7 / 60.0)):
        xs = np.r_[model.x(V=125.0, alpha=0.05, theta=0.05, h=h), 2.5]
        got = cm.sim_dynamics(xs, model.u(thr=0.5), p)
        ref = np.asarray(F(xs, model.u(thr=0.5), p)).ravel()
        assert np.max(np.abs(got - ref) / np.maximum(np.abs(ref), 1e-300)) <= 1e-12
        # the rate in min/s: the counter counts minutes of icing per second of flight
        # (1 min/min inside the band, -melt_rate outside: docs/model.md)
        assert got[12] == pytest.approx(rate, rel=1e-12)
    # the counter's ice time is what the aerodynamics see: p[0] is ignored
    xs = np.r_[model.x(V=125.0, alpha=0.05, theta=0.05, h=4450.0), 2.5]
    a = cm.sim_dynamics(xs, model.u(thr=0.5), model.p(t_ice_min=0.0))
    b = cm.sim_dynamics(xs, model.u(thr=0.5), model.p(t_ice_min=5.0))
    np.testing.assert_array_equal(a, b)


def test_checked_step_refuses_nan_and_out_of_limit_inputs(model, cm, built):
    from casice.trimming.api import trim

    tr = trim(model, 4450, 125, 0)
    xs, u, p = np.r_[tr.x, 0.0], tr.u, tr.p
    code, nxt, idx = cm.step_checked(xs, u, p)
    assert code == 0 and idx == -1
    np.testing.assert_array_equal(nxt, cm.step(xs, u, p))
    lo, hi = model.input_bounds()
    cases = [("u", 0, 2.0, 2, 100), ("u", 5, 5.0, 2, 105),  # the 2 rad and throttle 5
             ("u", 4, np.nan, 1, 104), ("xs", 3, np.inf, 1, 3), ("p", 1, np.nan, 1, 201),
             ("xs", 0, 0.0, 3, 0), ("p", 1, 0.0, 3, 201), ("xs", 11, -5.0, 3, 11),
             ("xs", 12, -1.0, 3, 12), ("u", 2, hi[2] + 1e-9, 2, 102),
             ("u", 6, lo[6] - 1e-9, 2, 106)]
    for kind, i, v, want, where in cases:
        a = {"xs": xs.copy(), "u": u.copy(), "p": p.copy()}
        a[kind][i] = v
        code, nxt, idx = cm.step_checked(a["xs"], a["u"], a["p"])
        assert (code, idx) == (want, where), (kind, i, v, code, idx)
        np.testing.assert_array_equal(nxt, a["xs"])  # unchanged on an error
        assert cm.strerror(code) != "unknown casice error code"
    # an input exactly on its limit is accepted
    a = u.copy()
    a[0] = hi[0]
    assert cm.step_checked(xs, a, p)[0] == 0
    # the unchecked step still gives NaN with code 0 (documented in the header)
    bad = u.copy()
    bad[0] = np.nan
    assert np.isnan(cm.step(xs, bad, p)).any()
    h = built.header.read_text()
    assert "static const double CASICE_U_MIN[7] = {" + ", ".join(repr(float(v)) for v in lo) \
        in h
    assert "static const double CASICE_U_MAX[7] = {" + ", ".join(repr(float(v)) for v in hi) \
        in h
    assert f"#define CASICE_U_MAX_thr_L {float(hi[5])!r}" in h


def test_identity_abi_dt_and_names(model, cm, built):
    import ctypes

    h = built.header.read_text()
    assert f'#define CASICE_MODEL_HASH "{built.model_hash}"' in h
    assert f'#define CASICE_BUILD_KEY "{built.key}"' in h
    assert f"#define CASICE_ABI_VERSION {cg.CODEGEN_FORMAT}" in h
    assert built.model_hash != built.key and len(built.model_hash) == 64
    assert cm.model_hash == built.model_hash and cm.hash == built.key
    assert cm.abi_version == cg.CODEGEN_FORMAT and cm.dt == built.dt == 0.02
    lib = cm._lib
    for fn in ("casice_name", "casice_unit"):
        getattr(lib, fn).restype = ctypes.c_char_p
        getattr(lib, fn).argtypes = [ctypes.c_char, ctypes.c_int]
    lib.casice_size.argtypes = [ctypes.c_char]
    from casice.model.symbolic_model import INPUT_NAMES, OUTPUT_NAMES, OUTPUT_UNITS, PARAM_NAMES
    from casice.simulation.simulate import SIM_STATE_NAMES

    for kind, names in ((b"x", SIM_STATE_NAMES), (b"u", INPUT_NAMES), (b"p", PARAM_NAMES),
                        (b"y", OUTPUT_NAMES)):
        assert lib.casice_size(kind) == len(names)
        assert [lib.casice_name(kind, i).decode() for i in range(len(names))] == list(names)
        assert lib.casice_name(kind, len(names)) is None and lib.casice_name(kind, -1) is None
    assert [lib.casice_unit(b"y", i).decode() for i in range(len(OUTPUT_UNITS))] == \
        list(OUTPUT_UNITS)
    assert lib.casice_size(b"q") == -1 and lib.casice_name(b"q", 0) is None
    # the header states the conventions an integrator needs
    for phrase in ("IGNORE p[0]", "zero-order hold", "trailing edge down", "3-2-1",
                   "x forward, y right, z down"):
        assert phrase in h, phrase


def test_model_hash_is_what_was_built_the_build_key_how(model, built, tmp_path):
    """-O3 and -O2 builds of one model share the model hash (a trim file of one is accepted by
    the example built on the other) and differ in the build key; another model differs."""
    o3 = cg.generate(model, tmp_path / "o3", options=cg.CodegenOptions(opt_level="-O3"))
    assert o3.model_hash == built.model_hash and o3.key != built.key
    pref = cg.generate(model, tmp_path / "pf", options=cg.CodegenOptions(prefix="iced_"))
    assert pref.model_hash == built.model_hash and pref.key != built.key
    other = cg.generate(build_model("citation2", icing="nominal"), tmp_path / "clean")
    assert other.model_hash != built.model_hash
    from casice.trimming.api import trim

    tr = trim(model, 4450, 125, 0)
    trim_file = cg.write_trim_point(tmp_path / "trim_O2.txt", np.r_[tr.x, 0.0], tr.u, tr.p,
                                    key=built.model_hash)
    r = subprocess.run(["make", "-C", str(EXAMPLE), f"GEN={o3.out_dir}", f"BUILD={tmp_path}"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([str(tmp_path / "realtime_demo"), str(trim_file), "--seconds", "1",
                        "--fast"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "50 frames" in r.stdout, r.stdout + r.stderr
    wrong = cg.write_trim_point(tmp_path / "trim_clean.txt", np.r_[tr.x, 0.0], tr.u, tr.p,
                                key=other.model_hash)
    r = subprocess.run([str(tmp_path / "realtime_demo"), str(wrong)], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 1 and "rerun casice codegen" in r.stderr


_CPP = r"""
// One simulator, two aircraft: a clean and an iced build of casice, linked at once.
#include <cmath>
#include <cstdio>
#include "clean/casice_model.h"
#include "iced/casice_model.h"

int main() {
  double xc[CLEAN_NXS], xi[ICED_NXS], nc[CLEAN_NXS], ni[ICED_NXS], u[CLEAN_NU], p[CLEAN_NP];
  static_assert(CLEAN_NXS == ICED_NXS && CLEAN_NU == ICED_NU, "same layout");
  for (int i = 0; i < CLEAN_NXS; ++i) xc[i] = xi[i] = 0.0;
  xc[CLEAN_XS_V] = xi[ICED_XS_V] = 125.0;
  xc[CLEAN_XS_alpha] = xi[ICED_XS_alpha] = 0.05;
  xc[CLEAN_XS_theta] = xi[ICED_XS_theta] = 0.05;
  xc[CLEAN_XS_h] = xi[ICED_XS_h] = 4450.0;
  xc[CLEAN_XS_t_ice_min] = xi[ICED_XS_t_ice_min] = 3.0;
  for (int i = 0; i < CLEAN_NU; ++i) u[i] = 0.0;
  u[CLEAN_U_thr_L] = u[CLEAN_U_thr_R] = 0.5;
  clean_default_params(p);
  for (int k = 0; k < 100; ++k) {
    if (clean_step_checked(xc, u, p, nc, nullptr) != CLEAN_OK) return 1;
    if (iced_step_checked(xi, u, p, ni, nullptr) != ICED_OK) return 1;
    for (int i = 0; i < CLEAN_NXS; ++i) { xc[i] = nc[i]; xi[i] = ni[i]; }
  }
  std::printf("%s %s %d %g\n", clean_model_hash(), iced_model_hash(), iced_abi_version(),
              iced_dt());
  for (int i = 0; i < CLEAN_NXS; ++i) std::printf("%.17g %.17g\n", xc[i], xi[i]);
  return 0;
}
"""


def test_two_prefixed_builds_link_into_one_cpp_program(model, tmp_path):
    gpp = shutil.which("g++")
    if gpp is None:
        pytest.skip("needs g++")
    clean_m = build_model("citation2", icing="nominal")
    base = tmp_path / "gen"
    clean = cg.generate(clean_m, base / "clean", options=cg.CodegenOptions(prefix="clean_"))
    iced = cg.generate(model, base / "iced", options=cg.CodegenOptions(prefix="iced_"))
    src = tmp_path / "two.cpp"
    src.write_text(_CPP)
    objs = []
    for g in (clean.out_dir, iced.out_dir):
        for s in ("casice_gen.c", "casice_tables.c", "casice_model.c"):
            o = tmp_path / f"{g.name}_{s}.o"
            r = subprocess.run(["gcc", "-O2", "-fno-math-errno", "-c", str(g / s), "-o",
                                str(o)], capture_output=True, text=True)
            assert r.returncode == 0, r.stderr
            objs.append(str(o))
    prog = tmp_path / "two"
    r = subprocess.run([gpp, "-std=c++11", "-O2", "-Wall", "-Wextra", f"-I{base}", str(src),
                        *objs, "-lm", "-o", str(prog)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = subprocess.run([str(prog)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].split()[:3] == [clean.model_hash, iced.model_hash, str(cg.CODEGEN_FORMAT)]
    got = np.array([[float(v) for v in ln.split()] for ln in lines[1:]])
    # each build's state after 100 steps equals its own Python library's (the same C)
    xs0 = np.r_[model.x(V=125.0, alpha=0.05, theta=0.05, h=4450.0), 3.0]
    u = model.u(thr=0.5)
    for j, (res, m) in enumerate(((clean, clean_m), (iced, model))):
        ref = cg.CompiledModel(res).step_n(100, xs0, u, m.default_params)
        np.testing.assert_allclose(got[:, j], ref, rtol=1e-13, atol=1e-12)
    # clean and iced really are different aircraft at 3 min of ice
    assert abs(got[1, 0] - got[1, 1]) > 1e-3


def test_cmake_builds_the_shared_library(built, tmp_path):
    cmake = shutil.which("cmake")
    if cmake is None:
        pytest.skip("needs cmake")
    src = tmp_path / "src"
    shutil.copytree(built.out_dir, src)
    r = subprocess.run([cmake, "-S", str(src), "-B", str(tmp_path / "b"),
                        "-DCMAKE_BUILD_TYPE=Release"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    r = subprocess.run([cmake, "--build", str(tmp_path / "b"), "-j", "2"], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    lib = tmp_path / "b" / "libcasice_model.so"
    assert lib.exists()
    nm = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True,
                        text=True).stdout
    exported = {ln.split()[-1] for ln in nm.splitlines() if ln.strip()}
    # the API is exported (CASICE_API); the kernels and CasADi's helpers are hidden
    for sym in ("casice_step_eval", "casice_step_checked", "casice_trim_level",
                "casice_model_hash", "casice_name", "casice_sim_dynamics_eval"):
        assert sym in exported, sym
    assert "casice_table_stall_lift" not in exported


_CL = r"""
#include <stdio.h>
#include "casice_model.h"
int main(void) {
  double z[CASICE_NZ], zn[CASICE_NZ], u[CASICE_NU], k;
  long n;
  int i;
  casice_closed_loop_z0(z);
  for (n = 0; n <= CASICE_CL_N_STEPS; ++n) {
    for (i = 0; i < CASICE_NZ; ++i) printf("%.17g%c", z[i], i + 1 < CASICE_NZ ? ' ' : '\n');
    if (n == CASICE_CL_N_STEPS) break;
    k = (double) n;
    if (casice_closed_loop_step_eval(z, &k, zn, u)) return 1;
    for (i = 0; i < CASICE_NZ; ++i) z[i] = zn[i];
  }
  fprintf(stderr, "%s %d %d\n", CASICE_SCENARIO, CASICE_Z_t_ice_min, CASICE_NZ);
  return 0;
}
"""


# (the 6-minute protected turn, 18,000 steps, reaches 5.1e-12: rounding grows over the run)
@pytest.mark.parametrize("scenario", ["elevator_doublet", "doublets_ice_2min"])
def test_codegen_scenario_closed_loop_from_c_equals_simulate(scenario, tmp_path):
    """``casice codegen --scenario``: a C program that knows only the header (z0, names,
    steps) flies the scenario; equal to simulate() to 1e-12 (relative, absolute below 1: the
    same arithmetic, compiled twice)."""
    from casice.cli import main
    from casice.simulation.scenarios import load_scenario
    from casice.simulation.simulate import model_for_scenario, simulate

    gen = tmp_path / "gen"
    assert main(["codegen", "--out", str(gen), "--scenario", scenario]) == 0
    h = (gen / "casice_model.h").read_text()
    assert f'#define CASICE_SCENARIO "{scenario}"' in h and "casice_closed_loop_z0" in h
    src = tmp_path / "cl.c"
    src.write_text(_CL)
    objs = []
    for s in ("casice_gen.c", "casice_tables.c", "casice_model.c"):
        objs.append(str(gen / s))
    prog = tmp_path / "cl"
    r = subprocess.run(["gcc", "-O2", "-fno-math-errno", "-Wall", f"-I{gen}", str(src), *objs,
                        "-lm", "-o", str(prog)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = subprocess.run([str(prog)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    Z = np.array([[float(v) for v in ln.split()] for ln in out.stdout.splitlines()])
    sc = load_scenario(scenario)
    py = simulate(model_for_scenario(sc), sc)
    assert py.completed and Z.shape == py.z.shape
    err = np.abs(Z - py.z) / np.maximum(np.abs(py.z), 1.0)
    print(f"{scenario}: C closed loop vs simulate() max error {err.max():.2e} over "
          f"{Z.shape[0]} samples of {Z.shape[1]} states")
    assert err.max() <= 1e-12
    from casice.simulation.simulate import build_closed_loop

    names = h.split(f"CASICE_Z_NAMES[{Z.shape[1]}] = ")[1].split(";")[0]
    z_names = build_closed_loop(model_for_scenario(sc), sc).z_names
    assert names == "{" + ", ".join(f'"{n}"' for n in z_names) + "}"
    for i, n in enumerate(z_names):
        assert f"#define CASICE_Z_{cg.csource.c_ident(n)} {i}\n" in h
    trim_pt = cg.read_trim_point(gen / "trim_point.txt")
    np.testing.assert_array_equal(trim_pt["xs"], Z[0, :13])


@pytest.mark.parametrize("t_ice", [0.0, 1.5, 3.0])
def test_c_newton_trim_equals_casice_trim(model, cm, t_ice):
    """The C level trim (Newton on the exported Jacobian, from its built-in guess) equals
    casice trim's (IPOPT / its Newton fast path) to 1e-9 in every state and input (both solve
    the same square system to its rounding; 1e-9 allows for the conditioning)."""
    from casice.trimming.api import trim

    for h, V in ((4450.0, 125.0), (1000.0, 100.0), (6000.0 - 500.0 * t_ice, 140.0 - 5.0 * t_ice)):
        tr = trim(model, h, V, t_ice)
        p = tr.p.copy()
        code, x, u, res = cm.trim_level(h, V, p)
        assert code == 0, cm.strerror(code)
        assert res <= 1e-12
        dx, du = np.max(np.abs(x - tr.x)), np.max(np.abs(u - tr.u))
        print(f"t_ice {t_ice} min, {h:.0f} m, {V:.0f} m/s: |x - trim.x| {dx:.1e}, "
              f"|u - trim.u| {du:.1e}")
        assert dx <= 1e-9 and du <= 1e-9
    # a speed the throttle cannot hold: the trim is returned with CASICE_ERR_U_LIMIT
    code, x, u, _ = cm.trim_level(4450.0, 250.0, model.p(t_ice_min=t_ice))
    assert code == 2 and u[5] > model.input_bounds()[1][5]
    assert cm.trim_level(4450.0, 0.0, model.p())[0] == 3
    assert cm.trim_level(math.nan, 125.0, model.p())[0] == 1


def test_docs_and_example_are_reproducible():
    docs = (Path(__file__).resolve().parents[1] / "docs" / "codegen.md").read_text()
    assert "--opt=-O2" in docs and "--opt -O2" not in docs
    main_c = (EXAMPLE / "main.c").read_text()
    from casice.simulation.scenarios import load_scenario

    sc = load_scenario("elevator_doublet")
    (pi,) = sc.inputs
    assert pi.target == "de" and pi.shape == "doublet" and pi.start_s == 1.0
    assert f"#define DOUBLET_RAD {abs(pi.amplitude)!r}" in main_c
    assert pi.amplitude < 0  # nose up first, as main.c subtracts first
