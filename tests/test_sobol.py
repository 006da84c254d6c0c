"""The core Sobol indices (scipy.stats.qmc design, numpy Saltelli/Jansen estimators) against
things nobody here wrote: Ishigami's exact indices, scipy.stats.sobol_indices, and SALib (the
estimator the study used before; the ``dist`` extra) on Ishigami and on the casice study."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from casice.analysis.uq import (
    IshigamiKernel,
    Parameter,
    UQKernel,
    ishigami_indices,
    load_uq_config,
    scalar_outputs,
    sobol_design,
    sobol_indices,
    sobol_sweep,
)

NAMES3 = ["x1", "x2", "x3"]


def _ishigami(x: np.ndarray, a: float = 7.0, b: float = 0.1) -> np.ndarray:
    """Ishigami & Homma (1990) on rows of x in [-pi, pi]^3."""
    return np.sin(x[..., 0]) + a * np.sin(x[..., 1]) ** 2 + b * x[..., 2] ** 4 * np.sin(x[..., 0])


def _ishigami_on_design(n_base: int, seed: int) -> np.ndarray:
    return _ishigami(sobol_design(n_base, 3, seed) * 2 * math.pi - math.pi)


def test_design_blocks_are_A_mixed_B():
    """Rows come as A, AB_1..AB_d (A with column i from B), B - the layout the estimators
    read."""
    d = 4
    U = sobol_design(8, d, 5).reshape(8, d + 2, d)
    A, B = U[:, 0], U[:, -1]
    for i in range(d):
        expect = A.copy()
        expect[:, i] = B[:, i]
        np.testing.assert_array_equal(U[:, i + 1], expect)
    assert np.all((U >= 0) & (U < 1))
    # scrambled Sobol' points of dimension 2d: A and B are its two halves
    from scipy.stats import qmc

    base = qmc.Sobol(d=2 * d, scramble=True, seed=5).random(8)
    np.testing.assert_array_equal(np.hstack([A, B]), base)


def test_ishigami_exact_indices_within_the_intervals():
    """Against the analytic indices (S1 = 0.3139, 0.4424, 0; ST = 0.5576, 0.4424, 0.2437): each
    estimate within 2.5 of its own 95 % half-widths plus 0.005 (the bootstrap interval of a
    scrambled QMC sample is conservative but not a guarantee)."""
    S1, ST = ishigami_indices()
    s = sobol_indices(_ishigami_on_design(2048, 1), NAMES3, seed=1)
    assert np.all(np.abs(s.S1 - S1) <= 2.5 * s.S1_conf + 0.005), (s.S1, s.S1_conf)
    assert np.all(np.abs(s.ST - ST) <= 2.5 * s.ST_conf + 0.005), (s.ST, s.ST_conf)
    assert np.all(s.S1_conf > 0) and np.all(s.S1_conf < 0.1)


def test_against_scipy_sobol_indices_on_ishigami():
    """scipy.stats.sobol_indices (its own sampling, its own normalisation) on the same function
    and size: the two estimates agree within their combined 95 % half-widths."""
    n = 2048
    ref = stats.sobol_indices(
        func=lambda x: _ishigami(x.T), n=n,
        dists=[stats.uniform(loc=-math.pi, scale=2 * math.pi)] * 3, rng=np.random.default_rng(4))
    boot = ref.bootstrap(confidence_level=0.95, n_resamples=200)
    ref_half_s1 = (boot.first_order.confidence_interval.high
                   - boot.first_order.confidence_interval.low) / 2
    ref_half_st = (boot.total_order.confidence_interval.high
                   - boot.total_order.confidence_interval.low) / 2
    s = sobol_indices(_ishigami_on_design(n, 2), NAMES3, seed=2)
    assert np.all(np.abs(s.S1 - ref.first_order) <= s.S1_conf + ref_half_s1)
    assert np.all(np.abs(s.ST - ref.total_order) <= s.ST_conf + ref_half_st)


def test_same_evaluations_as_scipy_sobol_indices():
    """Fed the same evaluations (a power-of-two sample, every output finite), scipy's
    saltelli_2010 estimates differ from ours only by the centring (scipy subtracts the mean
    of A and B, we standardise over all rows): within a small fraction of the intervals."""
    n, d = 1024, 3
    Y = _ishigami_on_design(n, 3).reshape(n, d + 2)
    ref = stats.sobol_indices(func={"f_A": Y[:, 0][None], "f_B": Y[:, -1][None],
                                    "f_AB": Y[:, 1:-1].T[:, None, :]}, n=n)
    s = sobol_indices(Y.ravel(), NAMES3, seed=3)
    np.testing.assert_allclose(s.ST, ref.total_order, atol=0.2 * s.ST_conf.max())
    np.testing.assert_allclose(s.S1, ref.first_order, atol=0.5 * s.S1_conf.max())


def test_non_finite_blocks_are_dropped_and_constant_outputs_are_zero():
    Y = _ishigami_on_design(64, 4)
    Y[7] = np.nan  # in base block 1
    s = sobol_indices(Y, NAMES3)
    assert s.n_base == 63
    c = sobol_indices(np.full(64 * 5, 2.0), NAMES3)
    assert np.all(c.S1 == 0) and np.all(c.ST == 0) and c.variance == 0
    few = sobol_indices(np.full(3 * 5, 1.0), NAMES3)
    assert np.all(np.isnan(few.S1))


# --------------------------------------------------------------------------- SALib (dist extra)
def _salib():
    """SALib's sampler and analyser (the tests that call this are marked ``dist``)."""
    import warnings

    from SALib.analyze import sobol as analyze
    from SALib.sample import sobol as sample
    return warnings, sample, analyze


def _salib_indices(Y: np.ndarray, names, seed: int):
    warnings, _, analyze = _salib()
    d = len(names)
    Yb = np.asarray(Y, float).reshape(-1, d + 2)
    Yb = Yb[np.all(np.isfinite(Yb), axis=1)]
    problem = {"num_vars": d, "names": list(names), "bounds": [[0, 1]] * d}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return analyze.analyze(problem, Yb.ravel(), calc_second_order=False, num_resamples=200,
                               conf_level=0.95, seed=int(seed) + 1)


def _assert_same_as_salib(s, r):
    """Same estimators, same resamples: equal to rounding; a fortiori within the intervals."""
    for ours, theirs in ((s.S1, r["S1"]), (s.ST, r["ST"]), (s.S1_conf, r["S1_conf"]),
                         (s.ST_conf, r["ST_conf"])):
        np.testing.assert_allclose(ours, theirs, rtol=1e-9, atol=1e-12)
    assert np.all(np.abs(s.S1 - r["S1"]) <= np.minimum(s.S1_conf, r["S1_conf"]))
    assert np.all(np.abs(s.ST - r["ST"]) <= np.minimum(s.ST_conf, r["ST_conf"]))


@pytest.mark.dist
def test_design_equals_salib():
    warnings, sample, _ = _salib()
    for n, d, seed in ((64, 3, 0), (100, 13, 7), (16, 5, 3)):
        problem = {"num_vars": d, "names": [f"x{i}" for i in range(d)], "bounds": [[0, 1]] * d}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            X = sample.sample(problem, n, calc_second_order=False, scramble=True, seed=seed)
        np.testing.assert_array_equal(sobol_design(n, d, seed), X)


@pytest.mark.dist
def test_ishigami_equals_salib():
    ps = [Parameter(f"x{i}", f"x{i}", "uniform", -math.pi, math.pi, nominal=0.0)
          for i in range(3)]
    sw = sobol_sweep(IshigamiKernel(), IshigamiKernel(), ps, 1024, 1, ["y"], workers=0,
                     progress=False)
    _assert_same_as_salib(sw.indices["y"], _salib_indices(sw.Y[:, 0], NAMES3, 1))


@pytest.mark.dist
def test_casice_study_equals_salib():
    """The uncertainty study's own design and kernels (8 base samples of the 13 icing
    parameters: 120 aircraft), every scalar output."""
    _salib()
    cfg = load_uq_config().with_grid([0.0, 3.0, 5.0])
    from casice.analysis.distributed import ModelSpec

    common = dict(spec=ModelSpec(), names=cfg.names, ice_times_min=cfg.ice_times_min,
                  sobol_times_min=cfg.sobol_times_min, altitude_m=cfg.altitude_m,
                  speed_m_s=cfg.speed_m_s, aircraft_class=cfg.aircraft_class,
                  category=cfg.category)
    keys = [k for k, _, _ in scalar_outputs(cfg.sobol_times_min)]
    sw = sobol_sweep(UQKernel(**common, full=False), UQKernel(**common, full=False),
                     cfg.parameters, 8, 3, keys, workers=0, progress=False)
    assert np.isfinite(sw.Y).all()
    for j, k in enumerate(keys):
        s = sw.indices[k]
        assert s.variance > 0, k
        _assert_same_as_salib(s, _salib_indices(sw.Y[:, j], cfg.names, 3))
