"""Uncertainty study: the uncertain graph, the exact trims, the Sobol path (Ishigami), the study
and its command."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

import casice
from casice.analysis.uq import (
    GRID_QUANTITIES,
    IshigamiKernel,
    Parameter,
    UQEngine,
    ishigami_indices,
    load_uq_config,
    wilson_interval,
)

_GQ = {k: i for i, (k, _, _) in enumerate(GRID_QUANTITIES)}


@pytest.fixture(scope="module")
def engine(citation):
    return UQEngine(citation)


def test_uncertain_graph_is_the_model_at_nominal(citation):
    th = np.r_[np.ones(len(citation.factor_names)), 1.0, 0.0]
    assert citation.uncertain_names[-2:] == ("b_D_scale", "stall_shift_deg")
    for t in (0.0, 2.0, 5.0, 8.0):
        x = citation.x(V=125, alpha=0.07, q=0.01, beta=0.02)
        u, p = citation.u(de=-0.02, thr=0.6), citation.p(t_ice_min=t)
        a = np.asarray(citation.f(x, u, p)).ravel()
        b = np.asarray(citation.f_uncertain(x, u, p, th)).ravel()
        np.testing.assert_array_equal(a, b)


def test_stall_shift_and_b_D_scale(citation):
    im = citation.icing
    a = math.radians(11.0)
    shifted = im.factors(a + math.radians(1.0), 5.0, stall_shift_deg=1.0)
    base = im.factors(a, 5.0)
    assert float(shifted["F_L"]) == pytest.approx(float(base["F_L"]), abs=1e-12)
    assert float(shifted["F_m"]) == pytest.approx(float(base["F_m"]), abs=1e-12)
    clean = im.factors(a, 0.0, stall_shift_deg=1.0)  # the clean rows do not move
    assert float(clean["F_L"]) == float(im.factors(a, 0.0)["F_L"])
    p = im.params
    k = float(im.factors(math.radians(4.0), 3.0, b_D_scale=1.3)["CD0"])
    assert k == pytest.approx(1 + p.a_D_per_min * 3 * (1 + 1.3 * p.b_D_per_deg2 * 16), rel=1e-3)


def test_engine_matches_trim_and_modal_study(citation, engine):
    th = engine.nominal
    t_loss, lost, _ = engine.loss_time(th)
    assert lost
    ex = casice.max_exposure(citation)  # bisection to 1e-3 min on the same limit
    assert ex.binding == "throttle" and abs(t_loss - ex.t_max_min) < 2e-3
    times = [0.0, 3.0, 5.0]
    _, grid = engine.evaluate(th, times, (3.0, 5.0))
    st = casice.modes_vs_ice(citation, ice_times_min=times)
    for row, pt in zip(grid, st.points, strict=True):
        assert row[_GQ["kind"]] == (0 if pt.trim_kind == "level" else 1)
        assert row[_GQ["gamma_deg"]] == pytest.approx(pt.gamma_deg, abs=1e-7)
        for key, mode in (("dr_zeta", "dutch_roll"), ("ph_zeta", "phugoid"),
                          ("sp_wn_rad_s", "short_period")):
            attr = "zeta" if key.endswith("zeta") else "wn_rad_s"
            assert row[_GQ[key]] == pytest.approx(getattr(pt.modes[mode], attr), rel=1e-8)
        assert row[_GQ["cap"]] == pytest.approx(pt.cap, rel=1e-8)
        for mode, lv in pt.levels.items():
            assert row[_GQ[f"level_{mode}"]] == lv


def test_less_drag_keeps_level_flight_longer(engine):
    th = engine.theta({"CD0": 0.6})
    t1 = engine.loss_time(engine.nominal)[0]
    t2, lost, _ = engine.loss_time(th)
    assert not lost or t2 > t1
    t3, lost3, _ = engine.loss_time(engine.theta({"CD0": 0.2}))
    assert not lost3 and t3 == casice.build_model().t_model_max_min


def test_default_config_and_distributions():
    cfg = load_uq_config()
    assert set(cfg.names) == {"Cma", "CYb", "Clb", "Clp", "Cnb", "Cnr", "Cmde", "Clda", "Cndr",
                              "CLa", "CD0", "b_D_scale", "stall_shift_deg"}
    assert cfg.ice_times_min[0] == 0 and cfg.ice_times_min[-1] == 10 and len(
        cfg.ice_times_min) == 21
    p = {q.name: q for q in cfg.parameters}
    assert p["CD0"].dist == "loguniform" and (p["CD0"].low, p["CD0"].high) == (0.2, 1.3)
    assert p["stall_shift_deg"].nominal == 0.0
    u = np.linspace(0, 1, 11)
    np.testing.assert_allclose(p["Cnb"].ppf(u), 0.5 + u)
    assert p["CD0"].ppf(0.5) == pytest.approx(math.sqrt(0.2 * 1.3))
    tri = Parameter("x", "x", "triangular", 0.0, 2.0, 1.0)
    assert tri.ppf(0.5) == pytest.approx(1.0)


def test_bad_config_is_one_line(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('[parameters.CD0]\ndist = "gamma"\nlow = 0\nhigh = 1\n')
    with pytest.raises(ValueError, match="parameters.CD0.dist"):
        load_uq_config(f)
    with pytest.raises(ValueError, match="available: default"):
        load_uq_config("nope")


def test_wilson_interval():
    lo, hi = wilson_interval(0, 100)
    assert lo == 0 and 0.03 < hi < 0.04
    lo, hi = wilson_interval(50, 100)
    assert lo == pytest.approx(0.4038, abs=1e-3) and hi == pytest.approx(0.5962, abs=1e-3)


def test_ishigami_sobol_indices_through_the_study_path():
    from casice.analysis.uq import sobol_sweep

    S1, ST = ishigami_indices()
    np.testing.assert_allclose(S1, [0.3139, 0.4424, 0.0], atol=1e-4)
    np.testing.assert_allclose(ST, [0.5576, 0.4424, 0.2437], atol=1e-4)
    ps = [Parameter(f"x{i}", f"x{i}", "uniform", -math.pi, math.pi, nominal=0.0)
          for i in range(3)]
    sw = sobol_sweep(IshigamiKernel(), IshigamiKernel(), ps, 4096, 1, ["y"], workers=0,
                     progress=False)
    s = sw.indices["y"]
    np.testing.assert_allclose(s.S1, S1, atol=0.03)
    np.testing.assert_allclose(s.ST, ST, atol=0.03)
    assert np.all(np.abs(s.ST - ST) <= 2 * s.ST_conf + 0.01)


def test_small_study_and_report_section(citation, tmp_path):
    from casice.analysis.uq import report_section, run_uq

    cfg = load_uq_config().with_grid([0.0, 2.5, 3.0, 5.0, 7.5])
    r1 = run_uq(citation, 16, seed=3, config=cfg, workers=0, progress=False)
    assert r1.n == 16 and r1.grid.shape == (16, 5, len(GRID_QUANTITIES))
    assert r1.nominal_scalars[0] == pytest.approx(3.1436, abs=1e-3)
    p, lo, hi = r1.p_loss_before(3.0)
    assert 0 <= lo <= p <= hi <= 1
    r2 = run_uq(citation, 16, seed=3, config=cfg, workers=0, progress=False)
    np.testing.assert_array_equal(r1.scalars, r2.scalars)
    assert set(r1.sobol) == {"t_loss_min", "dr_zeta@3", "dr_zeta@5", "ph_zeta@3", "ph_zeta@5"}
    assert r1.csv("levels").splitlines()[0] == (
        "mode,t_ice_min,level,probability,ci_low,ci_high,n_graded")
    assert {row["n_base"] for row in r1.convergence} == {4, 8}
    text = " ".join(r1.sentences())
    assert f"{r1.p_loss_before(3.0)[0]:.3f}" in text
    sec = report_section(citation, quick=True, out_dir=tmp_path / "uq", n=8)
    assert set(sec.figures) == {"t_loss", "levels", "bands", "sobol", "convergence"}
    assert all(p.stat().st_size > 10_000 for p in sec.figures.values())
    assert sec.sentences and "P(level flight lost before 3 min)" in " ".join(sec.sentences)


def test_cli_uq_serial(tmp_path, capsys):
    from casice.cli import main

    out = tmp_path / "uq"
    rc = main(["uq", "--n", "8", "--workers", "0", "--quiet", "--no-plots", "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0
    assert "P(level flight lost before 3 min) = " in text and "95 % interval" in text
    assert "P(Dutch roll Level >= 2 at 5 min) = " in text
    assert (out / "uq_sobol.csv").exists() and (out / "chunks" / "mc" / "manifest.json").exists()
    rc = main(["uq", "--n", "8", "--workers", "0", "--quiet", "--no-plots", "--out", str(out)])
    assert rc == 2 and "--resume" in capsys.readouterr().err
    assert main(["uq", "--n", "8", "--workers", "0", "--quiet", "--no-plots", "--out",
                 str(out), "--resume"]) == 0


def test_core_imports_without_the_dist_extra():
    code = ("import sys; sys.modules['dask'] = None; sys.modules['dask.distributed'] = None; "
            "sys.modules['SALib'] = None; import casice, casice.analysis.uq; "
            "import casice.analysis.distributed; "
            "from casice.cli import _parser; h = _parser().format_help(); "
            "assert 'uq' in h and 'report' in h; "
            "from casice.analysis.distributed import run_sweep, DistributedError\n"
            "try:\n run_sweep(casice.analysis.uq.IshigamiKernel(), [(0, 0, 0)], workers=1, "
            "progress=False)\nexcept DistributedError as e:\n print(e)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "distributed runs need Dask: pip install 'casice[dist]'"


def test_findings_are_checkable_against_their_numbers(citation):
    """The findings regenerate from their JSON numbers (casice.report.prose.verify); a changed
    probability no longer matches the text."""
    import copy

    from casice.analysis.uq import run_uq
    from casice.report import prose

    cfg = load_uq_config().with_grid([0.0, 2.5, 3.0, 5.0])
    res = run_uq(citation, 8, seed=5, config=cfg, workers=0, progress=False)
    numbers = res.sentence_numbers()
    said = [prose.uncertainty(numbers, i) for i in range(len(res.sentences()))]
    assert [s.text for s in said] == res.sentences()
    assert all(prose.verify(s) for s in said)
    changed = copy.deepcopy(numbers)
    changed["p_loss_3min"][0] = min(1.0, changed["p_loss_3min"][0] + 0.25)
    assert not prose.verify(said[1], {"numbers": changed, "index": 1})


def test_cli_uq_without_dask_runs_serially_and_says_so(tmp_path):
    """The default (a local Dask cluster) in an install without the dist extra: the study runs
    serially, with one line saying so; asking for workers names the extra."""
    out = tmp_path / "uq"
    code = ("import sys; sys.modules['dask'] = None; sys.modules['distributed'] = None; "
            "sys.modules['dask.distributed'] = None; from casice.cli import main; "
            f"sys.exit(main(['uq', '--n', '8', '--quiet', '--no-plots', '--out', {str(out)!r}]))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stderr.strip().splitlines()[0] == (
        "casice: Dask is not installed (pip install 'casice[dist]'), so this runs serially in "
        "this process (--workers 0)")
    assert "P(level flight lost before 3 min) = " in r.stdout
    assert (out / "uq_sobol.csv").exists()
    code = code.replace("'--n', '8'", "'--n', '8', '--workers', '2'").replace(str(out),
                                                                           str(tmp_path / "w"))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "pip install 'casice[dist]'" in r.stderr, r.stderr
