"""The equations of motion reproduce the TU Delft lecture-notes Ce500 eigenvalues.

Reference (shared/reference/aircraft/cessna_ce500_citation_i.toml): symmetric eigenvalues as quoted
in course material (units of V/c) and asymmetric eigenvalues of the `computed` block (the textbook
4x4 equations with the same derivatives, units of V/b). The nonlinear model is trimmed at the
lecture-notes condition, linearized by AD, and its decoupled 4x4 blocks compared in real and
imaginary part separately, each within 1 % (a tolerance on |lambda - lambda_ref| relative to
|lambda| hides errors in the small real part of a lightly damped pair: the old side force
Fy = -D sin(beta) + Y put the Dutch-roll real part 3.5 % off inside a 2 % magnitude band).

What remains (up to 0.46 %, the Dutch-roll real part) is the reference's rounding, not the model:
the lecture notes print mu_b = 15.5, the reference eigenvalues use it, while casice derives the
density from mu_c = 102.7 and so flies mu_b = mu_c c/b = 15.543. The textbook equations with
mu_b = 15.5 reproduce the reference to 1e-5 (tests/test_textbook.py).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from oracles import CE500_ASYMMETRIC_QUOTED, CE500_SYMMETRIC_QUOTED

from casice.model.atmosphere import altitude_for_density

SYMMETRIC, ASYMMETRIC = CE500_SYMMETRIC_QUOTED, CE500_ASYMMETRIC_QUOTED


def _trim_and_jacobian(model):
    ac = model.aircraft
    V = ac.reference["V_m_s"]
    h = float(altitude_for_density(ac.reference["rho_kg_m3"]))
    z = ca.SX.sym("z", 3)  # alpha (= theta, level flight), elevator, throttle
    x = ca.vertcat(V, z[0], 0, 0, 0, 0, 0, z[0], 0, 0, 0, h)
    u = ca.vertcat(z[1], z[1], 0, 0, 0, z[2], z[2])
    xd = model.f(x, u, model.p())
    solve = ca.rootfinder("trim_ce500", "newton", ca.Function("g", [z], [xd[[0, 1, 4]]]))
    a, de, thr = np.asarray(solve([0.0, 0.0, 0.5])).ravel()
    xs = np.array([V, a, 0, 0, 0, 0, 0, a, 0, 0, 0, h])
    us = np.array([de, de, 0, 0, 0, thr, thr])
    res = np.asarray(model.f(xs, us, model.p())).ravel()
    assert np.linalg.norm(res[[0, 1, 4]]) < 1e-10
    xsym = ca.SX.sym("x", 12)
    A = np.array(ca.Function("A", [xsym], [ca.jacobian(model.f(xsym, us, model.p()), xsym)])(xs))
    return A, V


def _closest(eigs, ref):
    return eigs[np.argmin(np.abs(eigs - ref))]


def _check_parts(got, ref, name, rel=0.01):
    """Real and imaginary parts separately within ``rel``; a real reference root must come out
    real (imaginary part below 1e-9 of its magnitude)."""
    assert abs(got.real - ref.real) <= rel * abs(ref.real), (name, "real part", got, ref)
    if ref.imag:
        assert abs(got.imag - ref.imag) <= rel * abs(ref.imag), (name, "imaginary part", got, ref)
    else:
        assert abs(got.imag) <= 1e-9 * abs(got), (name, "not real", got)


def test_symmetric_eigenvalues(ce500):
    A, V = _trim_and_jacobian(ce500)
    lon = [0, 1, 4, 7]  # V, alpha, q, theta
    eig_c = np.linalg.eigvals(A[np.ix_(lon, lon)]) * ce500.aircraft.c_m / V
    for name, ref in SYMMETRIC.items():
        _check_parts(_closest(eig_c, ref), ref, name)


def test_asymmetric_eigenvalues(ce500):
    A, V = _trim_and_jacobian(ce500)
    lat = [2, 3, 5, 6]  # beta, p, r, phi
    eig_b = np.linalg.eigvals(A[np.ix_(lat, lat)]) * ce500.aircraft.b_m / V
    for name, ref in ASYMMETRIC.items():
        _check_parts(_closest(eig_b, ref), ref, name)
    # the spiral is divergent for this data set (Clb Cnr - Cnb Clr < 0)
    assert np.sum(eig_b.real > 0) == 1


def test_coupling_terms_vanish_in_symmetric_flight(ce500):
    A, _ = _trim_and_jacobian(ce500)
    lon, lat = [0, 1, 4, 7], [2, 3, 5, 6]
    assert np.abs(A[np.ix_(lon, lat)]).max() < 1e-12
    assert np.abs(A[np.ix_(lat, lon)]).max() < 1e-12
