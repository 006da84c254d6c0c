"""Model.f_dist: the dynamics in wind, gusts and with a c.g. shift, from the same equations."""

from __future__ import annotations

import numpy as np
import pytest

from casice.model.symbolic_model import DIST_NAMES, OUTPUT_NAMES

IW = {n: i for i, n in enumerate(DIST_NAMES)}
IY = {n: i for i, n in enumerate(OUTPUT_NAMES)}


def _points(m, n=12, seed=1):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        x = m.x(V=rng.uniform(80, 200), alpha=rng.uniform(-0.05, 0.2),
                beta=rng.uniform(-0.1, 0.1), p=rng.normal(0, 0.1), q=rng.normal(0, 0.1),
                r=rng.normal(0, 0.1), phi=rng.normal(0, 0.3), theta=rng.normal(0, 0.1),
                psi=rng.uniform(-3, 3), h=rng.uniform(100, 8000))
        u = m.u(de=rng.normal(0, 0.05), da=rng.normal(0, 0.05), dr=rng.normal(0, 0.05),
                thr=rng.uniform(0, 1))
        yield x, u, m.p(t_ice_min=rng.uniform(0, 10))


def _w(**kw):
    w = np.zeros(len(DIST_NAMES))
    for k, v in kw.items():
        w[IW[k]] = v
    return w


def test_zero_disturbance_is_the_undisturbed_model_to_the_last_bit(citation):
    for x, u, p in _points(citation, 25):
        f = np.asarray(citation.f(x, u, p)).ravel()
        fd = np.asarray(citation.f_dist(x, u, p, np.zeros(13))).ravel()
        assert np.array_equal(f, fd)
        y = np.asarray(citation.out(x, u, p)).ravel()
        yd = np.asarray(citation.out_dist(x, u, p, np.zeros(13))).ravel()
        assert np.array_equal(y, yd)


def test_steady_wind_moves_only_the_position(citation):
    w = _w(W_N=12.0, W_E=-7.0, W_D=-1.5)
    for x, u, p in _points(citation, 6):
        f = np.asarray(citation.f(x, u, p)).ravel()
        fd = np.asarray(citation.f_dist(x, u, p, w)).ravel()
        np.testing.assert_array_equal(fd[:9], f[:9])
        np.testing.assert_allclose(fd[9:] - f[9:], [12.0, -7.0, 1.5], rtol=0, atol=1e-12)


def test_a_gust_is_seen_as_the_relative_wind(citation):
    """The aerodynamic angles, speed and dynamic pressure with a gust equal those of the
    undisturbed model at the relative velocity."""
    for x, u, p in _points(citation, 6, seed=2):
        V, a, b = x[:3]
        vb = V * np.array([np.cos(a) * np.cos(b), np.sin(b), np.sin(a) * np.cos(b)])
        g = np.array([-4.0, 2.5, 3.0])  # air moving back, right, down
        vr = vb - g
        Vr = np.linalg.norm(vr)
        x2 = x.copy()
        x2[:3] = Vr, np.arctan2(vr[2], vr[0]), np.arcsin(vr[1] / Vr)
        yd = np.asarray(citation.out_dist(x, u, p, _w(u_g=g[0], v_g=g[1], w_g=g[2]))).ravel()
        y2 = np.asarray(citation.out(x2, u, p)).ravel()
        for n in ("alpha", "beta", "qbar_Pa", "mach", "thrust_N", "stall_margin"):
            assert yd[IY[n]] == pytest.approx(y2[IY[n]], rel=1e-12, abs=1e-14), n


def test_rotary_gust_is_seen_as_the_relative_rate(citation):
    for x, u, p in _points(citation, 6, seed=3):
        x0 = x.copy()
        x0[3] = 0.0
        yd = np.asarray(citation.out_dist(x, u, p, _w(p_g=x[3]))).ravel()
        y0 = np.asarray(citation.out(x0, u, p)).ravel()
        assert yd[IY["Cl"]] == pytest.approx(y0[IY["Cl"]], rel=1e-12, abs=1e-15)


def test_cg_shift_adds_the_lift_moment(citation):
    """An aft c.g. shift dx adds -dx F_z to the pitching moment: q_dot rises by
    dx * (lift) / I_yy at the same state."""
    for x, u, p in _points(citation, 4, seed=4):
        x = x.copy()
        x[3:6] = 0.0
        f = np.asarray(citation.f(x, u, p)).ravel()
        fd = np.asarray(citation.f_dist(x, u, p, _w(dx_cg_aft_m=0.05))).ravel()
        y = np.asarray(citation.out(x, u, p)).ravel()
        Fz = -y[IY["n_z"]] * p[1] * 9.80665
        iyy = citation.aircraft.inertia_kgm2[1] * p[1] / citation.aircraft.mass_kg
        assert fd[4] - f[4] == pytest.approx(-0.05 * Fz / iyy, rel=1e-9)


def test_wind_shear_in_a_climb_accelerates_the_air(citation):
    """A headwind that grows with height in a climb: the airspeed gains what the wind
    gains, dV/dt ~ -(velocity unit vector) . R^T dW/dt (to the alpha-dot coupling)."""
    x = citation.x(V=125.0, alpha=0.05, theta=0.15, psi=0.0, h=3000.0)  # climbing north
    u = citation.u(de=-0.02, thr=0.8)
    p = citation.p()
    f = np.asarray(citation.f(x, u, p)).ravel()
    k = -0.01  # (m/s)/m: the wind towards the south (a headwind) grows by 1 m/s per 100 m
    fd = np.asarray(citation.f_dist(x, u, p, _w(dW_N_dh=k))).ravel()
    h_dot = f[11]
    th, a = x[7], x[1]
    a_n = np.array([k * h_dot, 0.0, 0.0])
    R = np.array([[np.cos(th), 0, np.sin(th)], [0, 1, 0], [-np.sin(th), 0, np.cos(th)]])
    a_b = R.T @ a_n
    vhat = np.array([np.cos(a), 0.0, np.sin(a)])
    assert h_dot > 5.0
    assert fd[0] - f[0] == pytest.approx(-vhat @ a_b, rel=0.05)
