"""Generated C: equal to the CasADi Functions with both table kernels, the specialised stall-table
kernels equal to CasADi's bspline, the batched step equal to the single step, a 10-minute closed
loop equal to the Python run, the cache, the C example and clear errors."""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess
import warnings

import numpy as np
import pytest

from casice import build_model
from casice import codegen as cg

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                                reason="needs a C compiler")


@pytest.fixture(scope="module")
def model():
    return build_model("citation2", icing="all")


@pytest.fixture(scope="module")
def built(model, tmp_path_factory):
    return cg.generate(model, tmp_path_factory.mktemp("codegen") / "gen")


@pytest.fixture(scope="module")
def built_generic(model, tmp_path_factory):
    """The same model with CasADi's generic de Boor code for the tables."""
    return cg.generate(model, tmp_path_factory.mktemp("codegen") / "generic",
                       options=cg.CodegenOptions(fast_bspline=False))


@pytest.fixture(scope="module", params=["fast_bspline", "casadi_bspline"])
def any_build(request, built, built_generic):
    return built if request.param == "fast_bspline" else built_generic


def _random_points(model, n, seed=1):
    rng = np.random.default_rng(seed)
    t_max = model.t_model_max_min
    for i in range(n):
        # alpha from -17 to 40 deg: both stall tables (lift -5..30 deg, moment 0..30 deg) are
        # also evaluated beyond their grids, where the model's clip and clamp act
        x = model.x(V=rng.uniform(60, 220), alpha=rng.uniform(-0.3, 0.7),
                    beta=rng.uniform(-0.2, 0.2), p=rng.normal(0, 0.3), q=rng.normal(0, 0.2),
                    r=rng.normal(0, 0.2), phi=rng.uniform(-1.2, 1.2),
                    theta=rng.uniform(-0.6, 0.6), psi=rng.uniform(-3, 3),
                    x_N=rng.uniform(-1e4, 1e4), y_E=rng.uniform(-1e4, 1e4),
                    h=rng.uniform(100, 9000))
        # ice times across the tables, including the grid ends where the clamps act
        t_ice = [0.0, t_max, 1.0][i % 3] if i % 4 == 0 else rng.uniform(0, 1.2 * t_max)
        u = np.r_[rng.uniform(-0.3, 0.3, 5), rng.uniform(0, 1, 2)]
        p = model.p(t_ice_min=t_ice, mass_kg=rng.uniform(5000, 6500))
        yield x, u, p, t_ice


#: The generated Functions that take the simulation state xs[13] (the others take x[12]).
_XS_FUNCTIONS = ("casice_step", "casice_sim_outputs", "casice_sim_dynamics")
#: A pilot station 4 m ahead, 0.5 m right and 0.5 m above the centre of gravity [m].
_R_PILOT = np.array([4.0, 0.5, -0.5])


def _args(name, x, xs, u, p):
    if name == "casice_pilot_accel":
        return (xs, u, p, _R_PILOT)
    return (xs, u, p) if name in _XS_FUNCTIONS else (x, u, p)


def _args(name, x, xs, u, p):
    """The inputs of one library Function at a point (x without, xs with the ice counter)."""
    if name == "casice_pilot_accel":  # a pilot station 3 m ahead of the c.g., 0.5 m above it
        return (xs, u, p, np.r_[3.0, 0.0, -0.5])
    return (xs, u, p) if name in _XS_FUNCTIONS else (x, u, p)


def _rel(a, b):
    a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300), initial=0.0))


def test_generated_c_equals_casadi_on_every_output(model, any_build):
    built = any_build
    funcs = {f.name(): f for f in cg.codegen_functions(model, built.dt)}
    ext = {n: cg.load_external(built, n) for n in built.functions}
    cm = cg.CompiledModel(built)
    worst = {n: 0.0 for n in built.functions}
    for x, u, p, t_ice in _random_points(model, 100):
        xs = np.r_[x, t_ice]
        for name in built.functions:
            args = _args(name, x, xs, u, p)
            ref = funcs[name](*args)
            ref = ref if isinstance(ref, tuple) else (ref,)
            got_ext = ext[name](*args)
            got_ext = got_ext if isinstance(got_ext, tuple) else (got_ext,)
            got_ct = cm.call(name, *args)
            for r, e, c in zip(ref, got_ext, got_ct, strict=True):
                r = np.asarray(r)
                assert np.all(np.isfinite(r))
                worst[name] = max(worst[name], _rel(e, r), _rel(c, r))
    print(f"max relative error C vs CasADi (tables: {built.tables or 'CasADi'}):", worst)
    assert max(worst.values()) <= 1e-12, worst


def test_both_table_kernels_compiled_and_agree(model, built, built_generic):
    """The specialised kernels replace CasADi's table functions in the fast build only, and
    the two libraries give the same numbers on every output (not only the same strings)."""
    assert set(built.tables) == {"stall_lift", "fwd1_stall_lift", "stall_moment",
                                 "fwd1_stall_moment"}
    assert built_generic.tables == ()
    fast_src, gen_src = built.sources[0].read_text(), built_generic.sources[0].read_text()
    assert "casice_table_stall_lift(x ? x[0]" in fast_src
    assert "casice_table_stall_lift" not in gen_src and "nd_boor_eval" in gen_src
    fast, generic = cg.CompiledModel(built), cg.CompiledModel(built_generic)
    worst: dict[str, float] = {}
    for x, u, p, t_ice in _random_points(model, 60, seed=7):
        xs = np.r_[x, t_ice]
        for name in built.functions:
            args = _args(name, x, xs, u, p)
            for a, b in zip(fast.call(name, *args), generic.call(name, *args), strict=True):
                worst[name] = max(worst.get(name, 0.0), _rel(a, b))
    print("max relative difference fast vs CasADi kernels:", worst)
    assert max(worst.values()) <= 1e-12, worst
    xs0 = np.r_[model.x(alpha=0.06), 2.0]
    u0, p0 = model.u(thr=0.5, de=-0.02), model.p()
    a, b = fast.step_n(3000, xs0, u0, p0), generic.step_n(3000, xs0, u0, p0)  # 60 s
    assert _rel(a, b) <= 1e-10, (a, b)


def _table_points(table, n=3000, seed=3):
    """Random points, grid points (the cell boundaries), one rounding unit either side of
    them, and points outside the grid (deg, min)."""
    from casice.codegen.kernels import check_points

    a, t = check_points(table, n_random=n, seed=seed)
    ga, gt = table.grid_alpha_deg, table.grid_t_min
    rng = np.random.default_rng(seed)
    out_a = np.r_[rng.uniform(ga[0] - 20, ga[0], 50), rng.uniform(ga[-1], ga[-1] + 20, 50),
                  rng.uniform(ga[0], ga[-1], 100)]
    out_t = np.r_[rng.uniform(gt[0], gt[-1], 100), rng.uniform(gt[0] - 3, gt[0], 50),
                  rng.uniform(gt[-1], gt[-1] + 10, 50)]
    # one rounding unit either side of every grid point (the cell boundaries are grid points)
    near_a = np.r_[np.nextafter(ga, -np.inf), np.nextafter(ga, np.inf)]
    near_t = np.r_[np.nextafter(gt, -np.inf), np.nextafter(gt, np.inf)]
    na, nt = np.meshgrid(near_a, np.r_[gt, near_t], indexing="ij")
    return np.r_[a, out_a, na.ravel()], np.r_[t, out_t, nt.ravel()]


@pytest.mark.parametrize("key", ["F_L", "F_m"])
def test_table_kernels_equal_casadi_bspline(model, built, key):
    """Each compiled kernel against CasADi's bspline to 1e-12 over the whole grid, on every
    grid point and cell boundary, and outside the grid (where it clamps, as the model does
    before calling the table)."""
    import casadi as ca

    table = model.icing.tables[key]
    cm = cg.CompiledModel(built)
    a, t = _table_points(table)
    ga, gt = table.grid_alpha_deg, table.grid_t_min
    ac, tc = np.clip(a, ga[0], ga[-1]), np.clip(t, gt[0], gt[-1])
    ref = np.asarray(table.fn.map(len(a))(np.vstack([ac, tc]))).ravel()
    x = ca.MX.sym("x", 2)
    jac = ca.Function("g", [x], [ca.jacobian(table.fn(x), x)])
    gref = np.asarray(jac.map(len(a))(np.vstack([ac, tc]))).reshape(len(a), 2)
    got = np.array([cm.table(table.fn.name(), ai, ti)[0] for ai, ti in zip(a, t, strict=True)])
    grad = np.array([cm.table(table.fn.name(), ai, ti)[1] for ai, ti in zip(a, t, strict=True)])
    err = np.max(np.abs(got - ref))
    print(f"{key}: max |kernel - bspline| = {err:.2e} over {len(a)} points")
    assert err <= 1e-12
    # gradient: inside the grid, off the cell boundaries (where the third derivative jumps,
    # the first does not, but CasADi's side is decided by rounding); 0 outside
    inside = (a > ga[0]) & (a < ga[-1]) & (t > gt[0]) & (t < gt[-1])
    gscale = np.max(np.abs(gref[inside]), axis=0)
    gerr = np.max(np.abs(grad[inside] - gref[inside]) / gscale)
    assert gerr <= 1e-12, gerr
    assert np.all(grad[a < ga[0], 0] == 0) and np.all(grad[t > gt[-1], 1] == 0)
    # the model's own clamping around the table: smooth clip then hard clamp of alpha,
    # hard clamp of t, through the generated dynamics (alpha outside both grids)
    alpha = np.radians(np.r_[a[:200], -25.0, 45.0, ga[0], ga[-1]])
    for al in alpha[::10]:
        xx = model.x(alpha=float(al), V=120.0)
        for tt in (-1.0, 0.0, 2.0, 5.0, 12.0):
            p = model.p(t_ice_min=min(max(tt, 0.0), model.t_model_max_min))
            pp = p.copy()
            pp[0] = tt  # the C takes any ice time; the model clamps it
            ref_xdot = np.asarray(model.f(xx, model.u(), pp)).ravel()
            got_xdot = cm.dynamics(xx, model.u(), pp)
            assert _rel(got_xdot, ref_xdot) <= 1e-12


def test_batched_step_equals_single_step(model, built):
    """N aircraft with different ice times, masses and inputs: the batch gives each the same
    bits as casice_step_n, on 1 and 2 threads and for N not a multiple of the chunk."""
    cm = cg.CompiledModel(built)
    rng = np.random.default_rng(5)
    n = 37
    xs0 = np.array([np.r_[model.x(V=rng.uniform(90, 180), alpha=rng.uniform(-0.05, 0.2),
                                  q=rng.normal(0, 0.05), h=rng.uniform(500, 8000)),
                          rng.uniform(0, 6)] for _ in range(n)])
    u = np.array([np.r_[rng.uniform(-0.1, 0.1, 5), rng.uniform(0.2, 1, 2)] for _ in range(n)])
    p = np.array([model.p(mass_kg=rng.uniform(5000, 6500), melt_rate=rng.uniform(0.5, 2))
                  for _ in range(n)])
    single = np.array([cm.step_n(40, xs0[k], u[k], p[k]) for k in range(n)])
    for threads in (1, 2):
        res = cg.simulate_batch(cm, xs0, u, p, 40, threads=threads, record_every=25)
        assert res.xs.shape == (n, 13) and res.trajectory.shape == (3, n, 13)
        np.testing.assert_array_equal(res.xs, single)
        np.testing.assert_array_equal(res.trajectory[0], xs0)
        np.testing.assert_allclose(res.t_s, [0.0, 0.5, 0.8])
        assert res.aircraft_steps_per_s > 0
    one = cg.simulate_batch(cm, xs0[0], u[0], p[0], 40)
    np.testing.assert_array_equal(one.xs[0], single[0])
    wide = cg.simulate_batch(cm, xs0[0], u[:3], p[0], 5)  # one start state, three inputs
    assert wide.xs.shape == (3, 13)
    with pytest.raises(cg.CodegenError, match="rows"):
        cg.simulate_batch(cm, xs0[:2], u[:3], p[0], 5)
    with pytest.raises(cg.CodegenError, match="n_steps"):
        cg.simulate_batch(cm, xs0, u, p, -1)


def test_header_layout_hash_and_trim_file(model, built, tmp_path):
    h = built.header.read_text()
    assert f'#define CASICE_MODEL_HASH "{built.model_hash}"' in h
    assert f'#define CASICE_BUILD_KEY "{built.key}"' in h
    for name in (*model.state_names, "t_ice_min", *model.input_names, *model.param_names):
        assert f'"{name}"' in h
    assert "#define CASICE_XS_h 11 /* [m] */" in h
    assert "#define CASICE_Y_CL 3" in h and "#define CASICE_Y_Cl 6" in h
    assert '"rad/s"' in h and '"min"' in h
    cm = cg.CompiledModel(built)
    assert cm.hash == built.key
    xs = np.r_[model.x(alpha=0.05), 1.5]
    path = cg.write_trim_point(tmp_path / "t.txt", xs, model.u(thr=0.4), model.p(),
                               key=built.model_hash)
    back = cg.read_trim_point(path)
    assert back["model_hash"] == built.model_hash
    np.testing.assert_array_equal(back["xs"], xs)


def test_unchanged_model_is_cached_not_regenerated(model, built):
    again = cg.generate(model, built.out_dir)
    assert again.status == "cached" and again.key == built.key
    assert again.compile_s == 0.0


def test_stale_cache_is_rebuilt_with_a_message(model, built, tmp_path):
    d = tmp_path / "gen"
    shutil.copytree(built.out_dir, d)
    lib = d / built.library.name
    lib.write_bytes(lib.read_bytes()[:1000])  # a truncated library from an interrupted build
    with pytest.warns(cg.StaleCacheWarning, match="modified since it was built"):
        res = cg.generate(model, d)
    assert res.status.startswith("rebuilt:")
    assert cg.cache_state(d, res.key, lib.name) == (True, None)
    # a cache for another model in the same folder is reported as such
    usable, why = cg.cache_state(d, "0" * 64, lib.name)
    assert not usable and "model or options changed" in why
    # other options in the same folder: rebuilt, and the manifest says which tables
    with pytest.warns(cg.StaleCacheWarning, match="model or options changed"):
        generic = cg.generate(model, d, fast_bspline=False)
    assert generic.key != res.key and generic.tables == ()
    assert json.loads((d / "manifest.json").read_text())["tables"] == []
    assert cg.generate(model, d, fast_bspline=False).status == "cached"


def test_missing_compiler_is_a_clear_error(model, tmp_path):
    with pytest.raises(cg.CodegenError, match="not found: install gcc"):
        cg.generate(model, tmp_path / "x", cc="/nonexistent/bin/cc")


def test_unwritable_output_folder_is_a_clear_error(model, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(cg.CodegenError, match="is not writable"):
        cg.generate(model, blocker / "gen")


def test_ten_minute_scenario_in_c_matches_python(tmp_path_factory):
    from casice.simulation.scenarios import load_scenario
    from casice.simulation.simulate import build_closed_loop, model_for_scenario, simulate

    sc = load_scenario("exit_icing_climb")  # icing, climb out of the band, melting
    sc = dataclasses.replace(sc, duration_s=600.0, linearize_every_s=0.0)
    m = model_for_scenario(sc)
    cl = build_closed_loop(m, sc)
    res = cg.build_cached(m, extra=[cl.step], dt=cl.dt,
                          cache_dir=tmp_path_factory.mktemp("cl_cache"))
    Z, U = cg.CompiledModel(res).closed_loop_run(cl.z0, cl.n_steps)
    py = simulate(m, sc, closed_loop=cl)
    assert py.completed and py.z.shape == Z.shape == (30001, len(cl.z_names))
    err = np.abs(Z - py.z) / np.maximum(np.abs(py.z), 1.0)  # relative, absolute below 1
    print("10-min C vs Python max error per state:",
          dict(zip(cl.z_names, err.max(axis=0).round(16), strict=True)))
    assert err.max() <= 1e-9
    np.testing.assert_allclose(U[:-1], py.u[:-2], rtol=1e-9, atol=1e-12)
    assert Z[:, 12].max() > 0.5  # ice accumulated (and the counter is inside the step)


def test_c_example_builds_and_runs(built, tmp_path):
    import pathlib

    ex = pathlib.Path(__file__).resolve().parents[1] / "examples" / "realtime_c"
    trim = tmp_path / "trim_point.txt"
    from casice import build_model as bm
    from casice.trimming.api import trim as do_trim

    m = bm()
    tr = do_trim(m, 4450, 125, 0)
    cg.write_trim_point(trim, np.r_[tr.x, 0.0], tr.u, tr.p, key=built.model_hash)
    shutil.copy(trim, built.out_dir / "trim_point.txt")
    r = subprocess.run(["make", "-C", str(ex), f"GEN={built.out_dir}", f"BUILD={tmp_path}"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    prog = tmp_path / "realtime_demo"
    r = subprocess.run([str(prog), str(trim), "--seconds", "4", "--fast"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "200 frames" in r.stdout and "t   4.00 s" in r.stdout
    r = subprocess.run([str(prog), str(trim), "--seconds", "0.5"], capture_output=True,
                       text=True, timeout=60)  # paced: half a second of wall clock
    assert r.returncode == 0 and "25 frames" in r.stdout
    bad = tmp_path / "bad.txt"
    bad.write_text(trim.read_text().replace(built.model_hash, "f" * 64))
    r = subprocess.run([str(prog), str(bad)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "rerun casice codegen" in r.stderr


def test_cli_codegen_and_errors(tmp_path, capsys):
    from casice.cli import main

    assert main(["codegen", "--out", str(tmp_path / "g"), "--json"]) == 0
    out = capsys.readouterr().out
    assert '"status": "built"' in out and (tmp_path / "g" / "trim_point.txt").exists()
    assert main(["codegen", "--out", str(tmp_path / "g"), "--no-trim"]) == 0
    out = capsys.readouterr().out
    assert "status    cached" in out and "tables    stall_lift, fwd1_stall_lift" in out
    (tmp_path / "f").write_text("")
    assert main(["codegen", "--out", str(tmp_path / "f" / "g"), "--no-trim"]) == 2
    err = capsys.readouterr().err
    assert "not writable" in err and len(err.strip().splitlines()) == 1
    assert main(["codegen", "--out", str(tmp_path / "h"), "--cc", "nocc-xyz", "--no-trim"]) == 2
    assert "not found" in capsys.readouterr().err


def test_fresh_clone_make_runs_codegen(tmp_path):
    import os
    import pathlib
    import sys

    ex = pathlib.Path(__file__).resolve().parents[1] / "examples" / "realtime_c"
    casice = f"{sys.executable} -m casice.cli"
    gen = tmp_path / "gen"
    r = subprocess.run(["make", "-C", str(ex), f"GEN={gen}", f"BUILD={tmp_path}",
                        f"CASICE={casice}"], capture_output=True, text=True,
                       env={**os.environ, "CASICE_CACHE_DIR": str(tmp_path / "c")})
    assert r.returncode == 0, r.stderr
    r = subprocess.run([str(tmp_path / "realtime_demo"), str(gen / "trim_point.txt"),
                        "--seconds", "1", "--fast"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "50 frames" in r.stdout, r.stderr


warnings.simplefilter("default", cg.StaleCacheWarning)


def test_compiler_that_writes_nothing_leaves_the_previous_build_intact(model, built, tmp_path):
    # a "compiler" that exits 0 and writes nothing: one line, and the cache untouched
    import shutil

    out = tmp_path / "gen"
    shutil.copytree(built.out_dir, out)
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    fake = tmp_path / "fakecc"
    fake.write_text("#!/bin/sh\necho 'fake cc 1.0'\nexit 0\n")
    fake.chmod(0o755)
    with pytest.raises(cg.CodegenError) as exc:
        cg.generate(model, out, cc=str(fake), options=cg.CodegenOptions(opt_level="-O1"))
    msg = str(exc.value)
    assert "\n" not in msg and "unchanged" in msg, msg
    after = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    assert after == before


def test_jit_without_a_compiler_is_one_line(monkeypatch, tmp_path):
    from casice.util.jit import JitError, jit_options

    monkeypatch.setenv("PATH", str(tmp_path))  # no gcc here
    with pytest.raises(JitError, match="needs a C compiler") as exc:
        jit_options(True)
    assert "\n" not in str(exc.value)
    assert jit_options(False) == {}
