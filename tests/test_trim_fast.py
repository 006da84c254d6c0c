"""The trim's Newton fast path gives IPOPT's trims and IPOPT's diagnoses; solvers are shared."""

from __future__ import annotations

import gc
import math
import weakref

import numpy as np
import pytest

import casice
from casice.trimming.api import _CORES, TrimError, Trimmer, TrimSettings, _core, trim


def _random_conditions(model, n: int, seed: int = 20240611) -> list[tuple]:
    """Random conditions within the flight envelope of the Citation: the whole ice range (so
    the loss of level trim and its fallback descent are sampled), 95-190 m/s, 0-8 km, 80-110 %
    of the mass, turns to 45 deg, climbs and descents to 6 deg, engine out either side."""
    rng = np.random.default_rng(seed)
    m0 = model.aircraft.mass_kg
    out = []
    for _ in range(n):
        kind = str(rng.choice(["level", "climb", "turn", "engine-out", "fallback"]))
        h, V = float(rng.uniform(0.0, 8000.0)), float(rng.uniform(95.0, 190.0))
        t = float(rng.uniform(0.0, model.t_model_max_min))
        kw = {"mass_kg": float(rng.uniform(0.8, 1.1) * m0)}
        man = "level"
        if kind == "climb":
            man, kw["gamma_deg"] = "climb", float(rng.uniform(-6.0, 6.0))
        elif kind == "turn":
            man, kw["bank_deg"] = "turn", float(rng.uniform(5.0, 45.0))
        elif kind == "engine-out":
            man, kw["failed_engine"] = "engine-out", str(rng.choice(["left", "right"]))
        elif kind == "fallback":  # the full-throttle trim with the flight-path angle solved
            kw.update(gamma_deg=None, throttle=1.0)
        out.append((h, V, t, man, kw))
    return out


def _solve(tr: Trimmer, cond: tuple):
    h, V, t, man, kw = cond
    try:
        return tr.solve(h, V, t, man, **kw)
    except TrimError as exc:
        return exc


def test_fast_path_equals_ipopt_on_200_random_conditions(citation):
    fast, slow = Trimmer(citation), Trimmer(citation, TrimSettings(newton=False))
    conds = _random_conditions(citation, 200)
    n_ok = n_fail = n_newton = 0
    for cond in conds:
        a, b = _solve(fast, cond), _solve(slow, cond)
        assert isinstance(a, TrimError) == isinstance(b, TrimError), cond
        if isinstance(a, TrimError):
            n_fail += 1
            assert a.binding == b.binding, cond
            assert str(a) == str(b), cond  # the required value too, to the printed digits
            assert a.required.keys() == b.required.keys()
            for k in a.required:
                assert a.required[k] == pytest.approx(b.required[k], abs=1e-9)
            continue
        n_ok += 1
        n_newton += a.solver == "newton"
        assert b.solver == "ipopt"
        for va, vb in ((a.x, b.x), (a.u, b.u), ([a.gamma_rad, a.turn_rate_rad_s],
                                                [b.gamma_rad, b.turn_rate_rad_s])):
            np.testing.assert_allclose(va, vb, rtol=0, atol=1e-9)
        assert a.load_factor == pytest.approx(b.load_factor, abs=1e-9)
        assert a.residual < 1e-9 and b.residual < 1e-9
        assert a.kind == b.kind
    assert n_ok >= 60 and n_fail >= 40  # both outcomes are exercised
    assert n_newton >= 0.9 * n_ok  # and the fast path does the work


def test_fast_path_result_is_an_exact_equilibrium(citation):
    r = Trimmer(citation).solve(4450.0, 125.0, 2.0, "turn", bank_deg=30.0)
    assert r.solver == "newton" and r.status == "Newton_Converged"
    xd = np.asarray(citation.f(r.x, r.u, r.p)).ravel()
    res = np.r_[xd[:8], xd[8] - r.turn_rate_rad_s, xd[11] - r.x[0] * math.sin(r.gamma_rad)]
    assert np.abs(res).max() <= 1e-12  # IPOPT's constraint tolerance
    assert r.residual == pytest.approx(np.linalg.norm(res[:10]), abs=1e-15)
    assert r.active_bounds == ()
    f = np.asarray(citation.specific_force(r.x, r.u, r.p)).ravel()
    assert np.linalg.norm(f) / 9.80665 == pytest.approx(r.load_factor, abs=1e-12)
    assert r.load_factor == pytest.approx(1.0 / math.cos(math.radians(30.0)), abs=1e-9)


def test_root_on_a_bound_is_left_to_ipopt(citation):
    """At the loss of level trim the throttle sits on its limit: IPOPT decides, as before."""
    tr = Trimmer(citation)
    lo, hi = 3.0, 3.3  # the loss is near 3.14 min; bisect with the IPOPT-only solver
    slow = Trimmer(citation, TrimSettings(newton=False))
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        try:
            slow.solve(4450.0, 125.0, mid)
            lo = mid
        except TrimError:
            hi = mid
    r = tr.solve(4450.0, 125.0, lo)
    assert r.throttle[0] == pytest.approx(1.0, abs=1e-9)
    assert r.solver == "ipopt" and "thr_L at upper limit" in r.active_bounds


def test_solvers_are_built_once_per_model_and_settings(citation):
    a, b = Trimmer(citation), Trimmer(citation)
    assert a._solver is b._solver and a._core is _core(citation, TrimSettings())
    assert Trimmer(citation, TrimSettings(newton=False))._solver is a._solver  # same NLP
    assert Trimmer(citation, TrimSettings(tol=1e-10))._solver is not a._solver
    n = len(_CORES[citation])
    trim(citation, 4450.0, 125.0, 1.0)
    trim(citation, 4450.0, 125.0, 2.0)
    assert len(_CORES[citation]) == n  # trim() reuses the model's solver


def test_solver_cache_does_not_keep_models_alive():
    m = casice.build_model("ce500", icing="nominal")
    Trimmer(m).solve(*m.reference_condition, 0.0)
    assert m in _CORES
    alive = weakref.ref(m)
    del m
    gc.collect()
    assert alive() is None  # the cached solver holds no reference to its model


def test_public_condition_and_relaxed_api(citation):
    tr = Trimmer(citation)
    c = tr.condition(4450.0, 200.0, 1.0)
    assert c.maneuver == "level" and c.speed_m_s == 200.0 and c.gamma_rad == 0.0
    rt = tr.solve_relaxed(c)
    assert rt.converged and not rt.within_limits and rt.binding == "throttle"
    assert rt.throttle[0] > 1.0 and rt.error is not None
    assert rt.error.limit == 1.0 and rt.error.exceedance == pytest.approx(rt.throttle[0] - 1.0)
    with pytest.raises(TrimError) as exc:
        tr.solve_condition(c)
    assert exc.value.binding == "throttle" and str(exc.value) == str(rt.error)
    ok = tr.solve_relaxed(tr.condition(4450.0, 125.0, 1.0))
    assert ok.within_limits and ok.binding is None
    np.testing.assert_allclose(ok.z, tr.solve(4450.0, 125.0, 1.0).z, atol=1e-12)
    with pytest.raises(ValueError, match="mass must be positive"):
        tr.condition(4450.0, 125.0, 0.0, mass_kg=-1.0)
