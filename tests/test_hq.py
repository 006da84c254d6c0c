"""Tests for casice.hq: eigenvector mode identification and MIL-F-8785C grading."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from casice.hq import grading as hq
from casice.hq.grading import Mode, grade, lateral_modes, longitudinal_modes

LN2 = math.log(2.0)


# --------------------------------------------------------------------------- builders
def osc(name: str, zeta: float, wn: float) -> Mode:
    """Mode with exactly this (zeta, wn) [-, rad/s]."""
    return Mode.from_eigenvalues(name, [complex(-zeta * wn, wn * math.sqrt(1.0 - zeta**2))])


def real(name: str, lam: float) -> Mode:
    return Mode.from_eigenvalues(name, [lam])


def pair(zeta: float, wn: float) -> complex:
    return complex(-zeta * wn, wn * math.sqrt(1.0 - zeta**2))


def from_modes(columns: list[tuple[complex, np.ndarray]]) -> np.ndarray:
    """Real A = T M T^-1 with the given (eigenvalue, eigenvector) per pair or real root."""
    t_cols, blocks = [], []
    for lam, v in columns:
        if lam.imag:
            t_cols += [v.real, v.imag]
            blocks.append(np.array([[lam.real, lam.imag], [-lam.imag, lam.real]]))
        else:
            t_cols.append(v.real)
            blocks.append(np.array([[lam.real]]))
    T = np.column_stack(t_cols)
    M = np.zeros((4, 4))
    i = 0
    for b in blocks:
        n = b.shape[0]
        M[i:i + n, i:i + n] = b
        i += n
    return T @ M @ np.linalg.inv(T)


def sp_vector(lam: complex) -> np.ndarray:
    """Short-period-like eigenvector (V [m/s], alpha, q, theta): alpha/q, little speed."""
    q = lam * (0.9 + 0.2j)
    return np.array([0.3 * (1 + 0.5j), 1.0, q, q / lam])


def ph_vector(lam: complex) -> np.ndarray:
    """Phugoid-like eigenvector: V (~60 m/s per rad of theta) and theta, tiny alpha."""
    return np.array([60.0 * (0.2 + 1j), 0.01 * (1 - 0.5j), lam, 1.0])


def lon_A(sp: complex, ph: complex) -> np.ndarray:
    return from_modes([(sp, sp_vector(sp)), (ph, ph_vector(ph))])


def lat_A(dr: complex, lam_roll: float, lam_spiral: float) -> np.ndarray:
    """Lateral A (beta, p, r, phi) with airplane-like eigenvectors, phi_dot = p."""
    phi_dr = 1.5 * np.exp(0.8j)
    v_dr = np.array([1.0, dr * phi_dr, -0.9 * dr, phi_dr])
    v_roll = np.array([0.02, lam_roll, 0.05, 1.0])
    v_spiral = np.array([0.01, lam_spiral, 0.16, 1.0])
    return from_modes([(dr, v_dr), (complex(lam_roll), v_roll), (complex(lam_spiral), v_spiral)])


def level(g: hq.Grading, mode: str, quantity: str) -> int | None:
    rows = [r for r in g.requirements if r.mode == mode and r.quantity == quantity]
    assert len(rows) == 1, (mode, quantity, g.requirements)
    return rows[0].level


def clause_row(g: hq.Grading, mode: str, clause: str) -> hq.Requirement:
    rows = [r for r in g.requirements if r.mode == mode and r.clause == clause]
    assert len(rows) == 1, (mode, clause, g.requirements)
    return rows[0]


# --------------------------------------------------------------------------- modal parameters
def test_mode_formulas_oscillatory_and_real() -> None:
    m = Mode.from_eigenvalues("dutch_roll", [complex(-0.3, 2.0)])
    assert m.kind == "oscillatory"
    assert m.wn_rad_s == pytest.approx(math.hypot(0.3, 2.0), rel=1e-12)
    assert m.zeta == pytest.approx(0.3 / math.hypot(0.3, 2.0), rel=1e-12)
    assert m.period_s == pytest.approx(2 * math.pi / 2.0, rel=1e-12)
    assert m.t_half_s == pytest.approx(LN2 / 0.3, rel=1e-12)
    assert m.t_double_s is None and m.tau_s is None
    u = Mode.from_eigenvalues("phugoid", [complex(0.01, 0.2), complex(0.01, -0.2)])
    assert u.t_double_s == pytest.approx(LN2 / 0.01) and u.t_half_s is None and u.zeta < 0
    r = real("roll", -2.0)
    assert (r.tau_s, r.t_half_s, r.t_double_s, r.period_s) == (0.5, LN2 / 2.0, None, None)
    s = real("spiral", 0.05)  # divergent: tau signed negative, t_double set
    assert s.tau_s == pytest.approx(-20.0) and s.t_double_s == pytest.approx(LN2 / 0.05)
    assert s.t_half_s is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.tau_s = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="'dutchroll'"):
        Mode.from_eigenvalues("dutchroll", [-1.0])


# --------------------------------------------------------------------------- longitudinal id
@pytest.mark.parametrize("sp, ph", [((0.7, 3.0), (0.05, 0.12)), ((0.35, 1.2), (0.02, 0.25))])
def test_longitudinal_round_trip(sp: tuple[float, float], ph: tuple[float, float]) -> None:
    modes = longitudinal_modes(lon_A(pair(*sp), pair(*ph)))
    for name, (zeta, wn) in (("short_period", sp), ("phugoid", ph)):
        assert modes[name].identified, modes[name].note
        assert modes[name].zeta == pytest.approx(zeta, abs=1e-9)
        assert modes[name].wn_rad_s == pytest.approx(wn, abs=1e-9)


def test_longitudinal_identification_is_by_eigenvector_not_by_sort() -> None:
    # Heavily damped, slow "short period" and a faster, better-damped "phugoid": sorting by
    # |lambda|, by -Re(lambda) or by Im(lambda) would all swap them.
    sp, ph = pair(0.9, 0.5), pair(0.5, 1.2)
    assert abs(ph) > abs(sp) and ph.real < sp.real and ph.imag > sp.imag
    modes = longitudinal_modes(lon_A(sp, ph))
    assert modes["short_period"].zeta == pytest.approx(0.9, abs=1e-9)
    assert modes["short_period"].wn_rad_s == pytest.approx(0.5, abs=1e-9)
    assert modes["phugoid"].zeta == pytest.approx(0.5, abs=1e-9)
    assert modes["phugoid"].identified and modes["short_period"].identified
    # same eigenvalues, structures swapped -> labels follow the eigenvectors
    swapped = from_modes([(sp, ph_vector(sp)), (ph, sp_vector(ph))])
    modes = longitudinal_modes(swapped)
    assert modes["short_period"].wn_rad_s == pytest.approx(1.2, abs=1e-9)
    assert modes["phugoid"].wn_rad_s == pytest.approx(0.5, abs=1e-9)


def test_longitudinal_v_ref_scaling_matters() -> None:
    # with V_ref = 0.01 m/s a 0.3 m/s speed component dominates the short-period vector
    modes = longitudinal_modes(lon_A(pair(0.7, 3.0), pair(0.05, 0.12)), V_ref_m_s=0.01)
    assert not modes["short_period"].identified and "ambiguous" in modes["short_period"].note
    with pytest.raises(ValueError, match="V_ref_m_s"):
        longitudinal_modes(np.eye(4), V_ref_m_s=0.0)


def test_phugoid_two_real_roots_graded_by_3212_and_speed_stability() -> None:
    # Until the hq audit this test asserted the old behaviour: the real phugoid came back
    # identified=False and 3.2.1.2 was "not graded". It is identified by its eigenvectors and
    # graded now (3.2.1.2 Level 3 needs T2 >= 55 s; T2 = 34.7 s is beyond Level 3).
    sp = pair(0.6, 2.5)
    A = from_modes([(sp, sp_vector(sp)),
                    (complex(-0.01), np.array([50.0, 0.01, -0.01 * 0.4, 0.4])),
                    (complex(0.02), np.array([40.0, -0.02, 0.02 * 1.0, 1.0]))])
    modes = longitudinal_modes(A)
    ph = modes["phugoid"]
    assert ph.identified and ph.kind == "real"
    assert ph.note == "phugoid: two real roots -0.01, +0.02 /s instead of a complex pair"
    assert modes["short_period"].identified
    assert modes["short_period"].zeta == pytest.approx(0.6, abs=1e-9)
    g = grade(modes)
    speed = [r for r in g.requirements if r.mode == "phugoid" and r.quantity == "t_double_s"]
    assert speed[0].level == 3  # 3.2.1.1: aperiodic divergence, T2 = 34.7 s >= 6 s
    assert speed[0].value == pytest.approx(LN2 / 0.02)
    assert g.levels["phugoid"] == 4 and g.worst_level == 4
    assert clause_row(g, "phugoid", "3.2.1.2").level == 4  # T2 = 34.7 s < 55 s


def test_overdamped_short_period_is_two_real_roots() -> None:
    ph = pair(0.05, 0.12)
    A = from_modes([(complex(-0.8), np.array([0.1, 1.0, -0.8 * 0.5, 0.5])),
                    (complex(-5.0), np.array([0.05, 1.0, -5.0 * 0.1, 0.1])),
                    (ph, ph_vector(ph))])
    modes = longitudinal_modes(A)
    sp = modes["short_period"]
    assert sp.kind == "real" and sp.identified and "overdamped" in sp.note
    assert sp.wn_rad_s == pytest.approx(2.0, rel=1e-9)
    assert sp.zeta == pytest.approx(5.8 / 4.0, rel=1e-9)
    assert modes["phugoid"].zeta == pytest.approx(0.05, abs=1e-9)


# Cessna Ce500 Citation I, TU Delft flight dynamics reader Table 5-1 (p.133), as stored in
# /work/shared/reference/aircraft/cessna_ce500_citation_i.toml. TU Delft symmetric EOM,
# stability axes, q made non-dimensional as q c/V.
CE500 = dict(V0=59.9, c=2.022, b=13.36, muc=102.7, mub=15.5, KY2=0.98, KX2=0.012, KZ2=0.037,
             KXZ=0.002, CL=1.136, CX0=0.0, CXu=-0.2199, CXa=0.4653, CXq=0.0, CZ0=-1.136,
             CZu=-2.272, CZa=-5.16, CZadot=-1.43, CZq=-3.86, Cmu=0.0, Cma=-0.43,
             Cmadot=-3.7, Cmq=-7.04, CYb=-0.9896, CYp=-0.087, CYr=0.43, Clb=-0.0772,
             Clp=-0.3444, Clr=0.28, Cnb=0.1638, Cnp=-0.0108, Cnr=-0.193)


def ce500_lon() -> np.ndarray:
    d = CE500
    V, c, mu = d["V0"], d["c"], d["muc"]
    # C1 xdot + C2 x = 0 for x = (u [m/s], alpha, theta, q [rad/s])
    C1 = np.array([[-2 * mu * c / V**2, 0, 0, 0],
                   [0, (d["CZadot"] - 2 * mu) * c / V, 0, 0],
                   [0, 0, -c / V, 0],
                   [0, d["Cmadot"] * c / V, 0, -2 * mu * d["KY2"] * c**2 / V**2]])
    C2 = np.array([[d["CXu"] / V, d["CXa"], d["CZ0"], d["CXq"] * c / V],
                   [d["CZu"] / V, d["CZa"], -d["CX0"], (d["CZq"] + 2 * mu) * c / V],
                   [0, 0, 0, c / V],
                   [d["Cmu"] / V, d["Cma"], 0, d["Cmq"] * c / V]])
    A = -np.linalg.solve(C1, C2)
    order = [0, 1, 3, 2]  # -> (V, alpha, q, theta)
    return A[np.ix_(order, order)]


def ce500_lat() -> np.ndarray:
    d = CE500
    V, b, mu = d["V0"], d["b"], d["mub"]
    k = 4 * mu * b**2 / (2 * V**2)
    # C1 xdot + C2 x = 0 for x = (beta, phi, p, r), p and r in rad/s (CYbdot = Cnbdot = 0)
    C1 = np.array([[-2 * mu * b / V, 0, 0, 0], [0, -b / (2 * V), 0, 0],
                   [0, 0, -k * d["KX2"], k * d["KXZ"]], [0, 0, k * d["KXZ"], -k * d["KZ2"]]])
    h = b / (2 * V)
    C2 = np.array([[d["CYb"], d["CL"], d["CYp"] * h, (d["CYr"] - 4 * mu) * h],
                   [0, 0, h, 0],
                   [d["Clb"], 0, d["Clp"] * h, d["Clr"] * h],
                   [d["Cnb"], 0, d["Cnp"] * h, d["Cnr"] * h]])
    A = -np.linalg.solve(C1, C2)
    order = [0, 2, 3, 1]  # -> (beta, p, r, phi)
    return A[np.ix_(order, order)]


def test_ce500_longitudinal_modes_match_quoted_eigenvalues() -> None:
    # Quoted lambda_c = lambda c/V (cessna_ce500_citation_i.toml [quoted_eigenvalues], from
    # DominikStiller/tudelft-svv-flight-dynamics tests/test_simulation/test_eigenvalues.py):
    sp_c, ph_c = complex(-0.039161, 0.0379), complex(-0.00029107, 0.0066006)
    modes = longitudinal_modes(ce500_lon())
    to_c = CE500["c"] / CE500["V0"]
    for name, ref in (("short_period", sp_c), ("phugoid", ph_c)):
        lam = modes[name].eigenvalues[0] * to_c
        assert modes[name].identified
        assert lam.real == pytest.approx(ref.real, rel=0.02)
        assert lam.imag == pytest.approx(ref.imag, rel=0.02)


def test_ce500_lateral_modes_match_computed_eigenvalues() -> None:
    # lambda_b = lambda b/V from [computed_here] of cessna_ce500_citation_i.toml (computed for
    # casice from the same derivatives, NOT published values): roll -0.498076,
    # Dutch roll -0.041575 +/- 0.395524j, spiral +0.017032 (divergent).
    modes = lateral_modes(ce500_lat())
    to_b = CE500["b"] / CE500["V0"]
    dr = modes["dutch_roll"].eigenvalues[0] * to_b
    assert dr.real == pytest.approx(-0.041575, rel=1e-3)
    assert dr.imag == pytest.approx(0.395524, rel=1e-3)
    assert modes["roll"].eigenvalues[0].real * to_b == pytest.approx(-0.498076, rel=1e-3)
    assert modes["spiral"].eigenvalues[0].real * to_b == pytest.approx(0.017032, rel=1e-3)
    assert modes["spiral"].tau_s < 0 and modes["spiral"].t_double_s > 0
    assert all(m.identified for m in modes.values())


# --------------------------------------------------------------------------- lateral id
@pytest.mark.parametrize("dr, tau_r, tau_s", [((0.1, 1.8), 0.45, 50.0), ((0.3, 0.9), 2.5, -30.0)])
def test_lateral_round_trip(dr: tuple[float, float], tau_r: float, tau_s: float) -> None:
    modes = lateral_modes(lat_A(pair(*dr), -1.0 / tau_r, -1.0 / tau_s))
    assert set(modes) == {"dutch_roll", "roll", "spiral"}
    assert all(m.identified for m in modes.values())
    assert modes["dutch_roll"].zeta == pytest.approx(dr[0], abs=1e-9)
    assert modes["dutch_roll"].wn_rad_s == pytest.approx(dr[1], abs=1e-9)
    assert modes["dutch_roll"].phi_beta == pytest.approx(1.5, rel=1e-9)
    assert modes["roll"].tau_s == pytest.approx(tau_r, rel=1e-9)
    assert modes["spiral"].tau_s == pytest.approx(tau_s, rel=1e-9)


def test_roll_spiral_coupled_pair() -> None:
    dr, rs = pair(0.15, 1.5), pair(0.51, 0.6)
    phi_dr = 1.5 * np.exp(0.8j)
    A = from_modes([(dr, np.array([1.0, dr * phi_dr, -0.9 * dr, phi_dr])),
                    (rs, np.array([0.03 * (1 + 1j), rs, 0.1 + 0.05j, 1.0]))])
    modes = lateral_modes(A)
    assert set(modes) == {"dutch_roll", "roll_spiral"}
    m = modes["roll_spiral"]
    assert not m.identified and "coupled roll-spiral" in m.note
    assert m.zeta == pytest.approx(0.51, abs=1e-9) and m.wn_rad_s == pytest.approx(0.6, abs=1e-9)
    assert modes["dutch_roll"].zeta == pytest.approx(0.15, abs=1e-9)
    g = grade(modes, category="B")  # zeta*wn = 0.306: Level 2 (>= 0.3), Level 1 needs 0.5
    assert level(g, "roll_spiral", "zeta_wn") == 2
    assert level(g, "roll", "tau_s") is None and level(g, "spiral", "t_double_s") is None
    assert grade(modes, category="A").levels["roll_spiral"] == 4  # not permitted


def test_lateral_identification_is_by_eigenvector_not_by_sort() -> None:
    # slow Dutch roll, faster and more damped roll-spiral pair: sorting by |lambda|, Re or Im
    # would swap them; the sideslip content decides
    dr, rs = pair(0.1, 0.5), pair(0.6, 1.4)
    assert abs(rs) > abs(dr) and rs.real < dr.real and rs.imag > dr.imag
    phi_dr = 1.5 * np.exp(0.8j)
    A = from_modes([(dr, np.array([1.0, dr * phi_dr, -0.9 * dr, phi_dr])),
                    (rs, np.array([0.03 * (1 + 1j), rs, 0.1 + 0.05j, 1.0]))])
    modes = lateral_modes(A)
    assert modes["dutch_roll"].wn_rad_s == pytest.approx(0.5, abs=1e-9)
    assert modes["roll_spiral"].wn_rad_s == pytest.approx(1.4, abs=1e-9)
    # real roots (method check, structure deliberately not phi_dot = p): the p-dominated
    # eigenvector is the roll mode even when its root is the slower one
    d = pair(0.1, 1.8)
    A = from_modes([(d, np.array([1.0, d * phi_dr, -0.9 * d, phi_dr])),
                    (complex(-0.3), np.array([0.02, 3.0, 0.05, 1.0])),
                    (complex(-2.0), np.array([0.01, 0.05, 0.16, 1.0]))])
    modes = lateral_modes(A)
    assert modes["roll"].eigenvalues[0].real == pytest.approx(-0.3, abs=1e-9)
    assert modes["spiral"].eigenvalues[0].real == pytest.approx(-2.0, abs=1e-9)


def test_sideslip_dominated_spiral_is_flagged() -> None:
    d = pair(0.1, 1.8)
    phi_dr = 1.5 * np.exp(0.8j)
    A = from_modes([(d, np.array([1.0, d * phi_dr, -0.9 * d, phi_dr])),
                    (complex(-2.0), np.array([0.02, -2.0, 0.05, 1.0])),
                    (complex(-0.05), np.array([3.0, -0.05, 0.5, 1.0]))])
    spiral = lateral_modes(A)["spiral"]
    assert not spiral.identified and "sideslip dominated" in spiral.note


def test_bad_matrix() -> None:
    with pytest.raises(ValueError, match=r"\(3, 3\)"):
        longitudinal_modes(np.eye(3))
    with pytest.raises(ValueError, match="finite"):
        lateral_modes(np.full((4, 4), np.nan))


# --------------------------------------------------------------------------- boundaries, II-L B
def sp_level(zeta: float, category: str = "B") -> int | None:
    return level(grade({"short_period": osc("short_period", zeta, 3.0)}, "II-L", category),
                 "short_period", "zeta")


@pytest.mark.parametrize("zeta, lvl", [(0.301, 1), (0.299, 2), (0.201, 2), (0.199, 3),
                                       (0.151, 3), (0.149, 4)])
def test_short_period_damping_boundaries(zeta: float, lvl: int) -> None:
    assert sp_level(zeta) == lvl


@pytest.mark.parametrize("zeta, lvl", [(1.99, 1), (2.01, 3)])
def test_short_period_overdamped_zeta_max(zeta: float, lvl: int) -> None:
    lam1, lam2 = -zeta + math.sqrt(zeta**2 - 1), -zeta - math.sqrt(zeta**2 - 1)  # wn = 1
    m = Mode.from_eigenvalues("short_period", [lam1, lam2])
    assert m.zeta == pytest.approx(zeta)
    assert level(grade({"short_period": m}), "short_period", "zeta") == lvl


def cap_level(cap_value: float, category: str = "B", n_alpha: float = 10.0) -> int | None:
    m = osc("short_period", 0.5, math.sqrt(cap_value * n_alpha))
    return level(grade({"short_period": m}, "II-L", category, n_alpha=n_alpha),
                 "short_period", "cap")


@pytest.mark.parametrize("cap_value, lvl", [(0.0851, 1), (0.0849, 2), (0.0381, 2), (0.0379, 4),
                                            (3.59, 1), (3.61, 2), (9.99, 2), (10.01, 3)])
def test_cap_boundaries_category_b(cap_value: float, lvl: int) -> None:
    assert cap_level(cap_value) == lvl


@pytest.mark.parametrize("cap_value, lvl", [(0.161, 1), (0.159, 2), (0.097, 2), (0.095, 4)])
def test_cap_category_c_lower_line_is_0096(cap_value: float, lvl: int) -> None:
    # Fig. 3 prints 0.096 for Level 2 (a public implementation wrongly uses 0.036)
    assert cap_level(cap_value, "C") == lvl


def test_cap_and_floors() -> None:
    assert hq.cap(2.0, 8.0) == pytest.approx(0.5)
    assert hq.n_alpha_g_per_rad(5000.0, 20.0, 5.0, 50000.0) == pytest.approx(10.0)
    with pytest.raises(ValueError, match="weight_N"):
        hq.n_alpha_g_per_rad(5000.0, 20.0, 5.0, 0.0)
    g = grade({"short_period": osc("short_period", 0.5, 0.65)}, "II-L", "C", n_alpha=1.5)
    # Cat C II-L floors: Level 1 wn >= 0.7 and n/alpha >= 2.0; Level 2 wn >= 0.4, n/alpha >= 1
    assert level(g, "short_period", "wn") == 2
    assert level(g, "short_period", "n_alpha") == 2
    g = grade({"short_period": osc("short_period", 0.5, 0.55)}, "II-C", "C", n_alpha=5.0)
    assert level(g, "short_period", "wn") == 4  # Class II-C: wn_sp > 0.6 always (Level 3)
    g = grade({"short_period": osc("short_period", 0.5, 3.0)})  # Category B: no floors
    assert {r.quantity for r in g.requirements} == {"zeta", "cap"}


def test_missing_n_alpha_skips_cap_with_note() -> None:
    g = grade({"short_period": osc("short_period", 0.5, 3.0)})
    row = next(r for r in g.requirements if r.quantity == "cap")
    assert row.level is None and row.value is None and "n_alpha not given" in row.note
    assert g.levels == {"short_period": 1}


@pytest.mark.parametrize("zeta, lvl", [(0.041, 1), (0.039, 2), (0.001, 2), (-0.001, 3)])
def test_phugoid_damping_boundaries(zeta: float, lvl: int) -> None:
    (row,) = grade({"phugoid": osc("phugoid", zeta, 0.2)}).requirements
    assert row.level == lvl
    # below zeta = 0 the Level 3 rule (T2 >= 55 s; here T2 = 3466 s) decides
    assert row.quantity == ("zeta" if zeta >= 0 else "t_double_s")


@pytest.mark.parametrize("t2, lvl", [(55.1, 3), (54.9, 4)])
def test_phugoid_t2_boundary(t2: float, lvl: int) -> None:
    m = Mode.from_eigenvalues("phugoid", [complex(LN2 / t2, 0.2)])
    g = grade({"phugoid": m})
    assert level(g, "phugoid", "t_double_s") == lvl
    assert g.requirements[0].limit == 55.0


@pytest.mark.parametrize("zeta, wn, lvl", [
    (0.081, 3.0, 1), (0.079, 3.0, 2), (0.021, 3.0, 2), (0.019, 3.0, 3), (-0.001, 3.0, 4),
    (0.151, 1.0, 1), (0.149, 1.0, 2), (0.051, 1.0, 2), (0.049, 1.0, 3),  # zeta*wn governs
])
def test_dutch_roll_damping_boundaries(zeta: float, wn: float, lvl: int) -> None:
    assert level(grade({"dutch_roll": osc("dutch_roll", zeta, wn)}), "dutch_roll", "zeta") == lvl


@pytest.mark.parametrize("wn, lvl", [(0.401, 1), (0.399, 4)])
def test_dutch_roll_frequency_boundary(wn: float, lvl: int) -> None:
    assert level(grade({"dutch_roll": osc("dutch_roll", 0.5, wn)}), "dutch_roll", "wn") == lvl


def test_dutch_roll_phi_beta_rule_changes_level() -> None:
    modes = {"dutch_roll": osc("dutch_roll", 0.2, 1.0)}  # zeta*wn = 0.2 >= 0.15: Level 1
    assert level(grade(modes), "dutch_roll", "zeta") == 1
    assert level(grade(modes, phi_beta=20.0), "dutch_roll", "zeta") == 1  # X = 20, not > 20
    # X = 40: min zeta*wn 0.15 + 0.014*20 = 0.43 (L1), 0.05 + 0.009*20 = 0.23 (L2),
    # 0.005*20 = 0.10 (L3) -> Level 3
    g = grade(modes, phi_beta=40.0)
    row = next(r for r in g.requirements if r.quantity == "zeta")
    assert row.level == 3 and row.limit == pytest.approx(0.10)
    assert "raised" in row.note


def test_dutch_roll_class_iii_zeta_cap() -> None:
    modes = {"dutch_roll": osc("dutch_roll", 0.71, 0.2)}  # 0.15/0.2 = 0.75 required, cap 0.7
    assert level(grade(modes, "III"), "dutch_roll", "zeta") == 1
    assert level(grade(modes, "II-L"), "dutch_roll", "zeta") == 2


@pytest.mark.parametrize("zeta, lvl", [(0.191, 1), (0.189, 2), (0.17, 2)])
def test_dutch_roll_category_a_is_019(zeta: float, lvl: int) -> None:
    g = grade({"dutch_roll": osc("dutch_roll", zeta, 3.0)}, "II-L", "A")
    assert level(g, "dutch_roll", "zeta") == lvl


@pytest.mark.parametrize("tau, lvl", [(1.39, 1), (1.41, 2), (2.99, 2), (3.01, 3), (9.99, 3),
                                      (10.01, 4)])
def test_roll_mode_boundaries(tau: float, lvl: int) -> None:
    assert level(grade({"roll": real("roll", -1.0 / tau)}), "roll", "tau_s") == lvl


def test_divergent_roll_mode_is_level_4() -> None:
    assert level(grade({"roll": real("roll", 0.1)}), "roll", "tau_s") == 4


@pytest.mark.parametrize("t2, lvl", [(20.1, 1), (19.9, 2), (8.1, 2), (7.9, 3), (4.1, 3),
                                     (3.9, 4)])
def test_spiral_boundaries(t2: float, lvl: int) -> None:
    assert level(grade({"spiral": real("spiral", LN2 / t2)}), "spiral", "t_double_s") == lvl


def test_convergent_spiral_passes_level_1() -> None:
    assert level(grade({"spiral": real("spiral", -0.01)}), "spiral", "t_double_s") == 1


def test_limit_and_limit_text() -> None:
    g = grade({"short_period": osc("short_period", 0.25, 3.0)})
    r = g.requirements[0]
    assert (r.level, r.limit, r.quantity) == (2, 0.2, "zeta")
    assert "zeta_sp 0.25 >= 0.2 (Level 2 min, Category B)" in r.limit_text
    assert "fails Level 1 min 0.3" in r.limit_text and "Table IV p.13" in r.source
    r = grade({"short_period": osc("short_period", 0.1, 3.0)}).requirements[0]
    assert (r.level, r.limit) == (4, 0.15) and "< 0.15 (Level 3 min" in r.limit_text


def test_unidentified_mode_is_reported_not_graded() -> None:
    m = dataclasses.replace(osc("short_period", 0.5, 3.0), identified=False, note="ambiguous")
    g = grade({"short_period": m})
    assert [r.level for r in g.requirements] == [None]
    assert "not identified" in g.requirements[0].note and "short_period" not in g.levels


def test_bad_class_and_category_messages() -> None:
    modes = {"roll": real("roll", -2.0)}
    with pytest.raises(ValueError, match=r"'II-X'.*I, II-L, II-C, III, IV"):
        grade(modes, aircraft_class="II-X")
    with pytest.raises(ValueError, match=r"'D'.*A, B, C"):
        grade(modes, category="D")
    with pytest.raises(ValueError, match="n_alpha"):
        grade(modes, n_alpha=-1.0)
    with pytest.raises(ValueError, match="'yaw'"):
        grade({"yaw": real("roll", -2.0)})


# --------------------------------------------------------------------------- criteria data
def test_rule_lookup_matches_resolved_grid() -> None:
    grid = hq._criteria()["resolved"]
    assert len(grid) == 45
    for entry in grid:
        ref = {k: v for k, v in entry.items() if k not in ("class", "category", "level")}
        got = {k: v for k, v in hq._limits(entry["class"], entry["category"],
                                           entry["level"]).items() if k != "_src"}
        assert got == ref, (entry["class"], entry["category"], entry["level"])


@pytest.mark.parametrize("cls, cat, lvl, key, value", [
    ("II-L", "C", 2, "sp_cap_min", 0.096),       # not 0.036
    ("II-L", "A", 1, "dr_zeta_min", 0.19),       # not 0.16
    ("II-L", "C", 1, "dr_zeta_min", 0.08),       # not 0.04
    ("IV", "A", 1, "roll_tau_max", 1.0),         # classes [I, IV] ...
    ("II-L", "A", 1, "roll_tau_max", 1.4),       # ... and [II, III]
    ("IV", "C", 1, "roll_tau_max", 1.0),         # Class IV is in the Category C row
    ("II-C", "C", 1, "dr_omega_min", 1.0),       # II-C is not II-L in Category C
    ("II-L", "C", 1, "dr_omega_min", 0.4),
])
def test_known_public_mistakes_are_avoided(cls: str, cat: str, lvl: int, key: str,
                                           value: float) -> None:
    assert hq._limits(cls, cat, lvl)[key] == value


def test_criteria_come_from_the_package_file() -> None:
    assert "casice_derivation" in hq._criteria()  # only in the packaged, derived copy


def test_levels_table_and_cooper_harper() -> None:
    modes = {**longitudinal_modes(ce500_lon()), **lateral_modes(ce500_lat())}
    g = grade(modes, n_alpha=5.0)
    assert g.cooper_harper == {1: (1.0, 3.5), 2: (3.5, 6.5), 3: (6.5, 9.0)}
    assert "conventional" in g.cooper_harper_note
    assert g.levels["spiral"] == 2 and g.worst_level == 2  # T2 = 9.1 s: 8 <= T2 < 20
    text = hq.levels_table(g)
    for name in ("short_period", "phugoid", "dutch_roll", "roll", "spiral", "conventional"):
        assert name in text


# --------------------------------------------------------------------------- modes that change kind
def sp_real_A(lam1: float, lam2: float) -> np.ndarray:
    """Longitudinal A with two real short-period roots (alpha/q vectors) and a phugoid pair."""
    ph = pair(0.05, 0.12)
    return from_modes([(complex(lam1), np.array([0.1, 1.0, lam1 * 0.5, 0.5])),
                       (complex(lam2), np.array([0.05, 1.0, lam2 * 0.1, 0.1])),
                       (ph, ph_vector(ph))])


def test_statically_unstable_short_period_is_beyond_level_3_by_3211() -> None:
    # roots +0.8 and -3.0: aperiodic pitch divergence, T2 = ln2/0.8 = 0.87 s < 6 s. Before the
    # audit this gave levels {} and worst_level None ("not graded").
    m = Mode.from_eigenvalues("short_period", [0.8, -3.0])
    assert m.zeta is None and m.wn_rad_s is None  # no equivalent values for opposite signs
    g = grade({"short_period": m})
    assert g.levels == {"short_period": 4} and g.worst_level == 4
    row = clause_row(g, "short_period", "3.2.1.1")
    assert (row.level, row.quantity, row.limit) == (4, "t_double_s", 6.0)
    assert row.value == pytest.approx(LN2 / 0.8)
    assert "3.2.1.1" in row.source and "< 6 (Level 3 min" in row.limit_text
    assert "pitch divergence" in row.note and "3.2.2.2" in row.note
    # the same from a state matrix: identified by eigenvector, graded, in worst_level
    modes = longitudinal_modes(sp_real_A(0.8, -3.0))
    sp = modes["short_period"]
    assert sp.identified and sp.kind == "real" and "divergent" in sp.note
    g = grade(modes)
    assert g.levels["short_period"] == 4 and g.worst_level == 4


@pytest.mark.parametrize("t2, lvl", [(6.5, 3), (6.0, 3), (5.9, 4), (30.0, 3)])
def test_slow_pitch_divergence_is_level_3(t2: float, lvl: int) -> None:
    # 3.2.1.1 Level 3: "In no event shall its time to double amplitude be less than 6 seconds"
    g = grade({"short_period": Mode.from_eigenvalues("short_period", [LN2 / t2, -3.0])})
    assert g.worst_level == lvl
    assert clause_row(g, "short_period", "3.2.1.1").level == lvl


def test_static_instability_with_another_level_3_quality_is_beyond_level_3() -> None:
    # 3.2.1.1: "In the presence of one or more other Level 3 flying qualities, no static
    # longitudinal instability will be permitted unless ... demonstrated"
    sp = Mode.from_eigenvalues("short_period", [LN2 / 10.0, -3.0])
    g = grade({"short_period": sp, "spiral": real("spiral", LN2 / 5.0)})  # spiral Level 3
    row = clause_row(g, "short_period", "3.2.1.1")
    assert row.level == 4 and "in combination" in row.limit_text and "spiral" in row.limit_text
    g = grade({"short_period": sp, "spiral": real("spiral", LN2 / 30.0)})  # spiral Level 1
    assert clause_row(g, "short_period", "3.2.1.1").level == 3


def test_overdamped_short_period_uses_the_equivalent_values() -> None:
    # two stable real roots -1 and -4: wn = sqrt(4) = 2, zeta = 5/4 (exact for a real pair)
    modes = longitudinal_modes(sp_real_A(-1.0, -4.0))
    sp = modes["short_period"]
    assert sp.zeta == pytest.approx(1.25, rel=1e-9) and sp.wn_rad_s == pytest.approx(2.0)
    g = grade(modes, n_alpha=10.0)  # CAP = 4/10 = 0.4: Level 1 in Category B
    assert level(g, "short_period", "zeta") == 1 and level(g, "short_period", "cap") == 1
    assert level(grade(modes, "II-L", "A"), "short_period", "zeta") == 1  # 1.25 <= 1.30
    assert all(r.clause != "3.2.1.1" for r in g.requirements if r.mode == "short_period")


@pytest.mark.parametrize("t2, lvl", [(60.0, 3), (55.0, 3), (50.0, 4)])
def test_phugoid_turned_real_is_graded_by_3212(t2: float, lvl: int) -> None:
    # 3.2.1.2 (p.12): Level 1 zeta_p >= 0.04, Level 2 zeta_p >= 0, Level 3 T2 >= 55 s
    m = Mode.from_eigenvalues("phugoid", [LN2 / t2, -0.2])
    g = grade({"phugoid": m})
    rows = [r for r in g.requirements if "3.2.1.2" in r.source]
    assert [r.level for r in rows] == [lvl]
    row = clause_row(g, "phugoid", "3.2.1.2")
    assert row.level == lvl and row.quantity == "t_double_s" and row.value == pytest.approx(t2)
    assert clause_row(g, "phugoid", "3.2.1.1").level == 3  # airspeed divergence, T2 >= 6 s
    assert g.levels["phugoid"] == lvl


def test_phugoid_two_convergent_real_roots_are_level_1() -> None:
    # aperiodic return to the trim speed: equivalent zeta = 0.21/(2 sqrt(0.002)) = 2.35 >= 0.04
    g = grade({"phugoid": Mode.from_eigenvalues("phugoid", [-0.01, -0.2])})
    rows = [r for r in g.requirements if "3.2.1.2" in r.source]
    assert [r.level for r in rows] == [1]
    row = clause_row(g, "phugoid", "3.2.1.2")
    assert row.level == 1 and row.quantity == "zeta"
    assert row.value == pytest.approx(0.21 / (2 * math.sqrt(0.002)))
    assert "aperiodic" in row.note
    assert clause_row(g, "phugoid", "3.2.1.1").level == 1 and g.worst_level == 1


def test_dutch_roll_turned_real() -> None:
    g = grade({"dutch_roll": Mode.from_eigenvalues("dutch_roll", [0.05, -0.5])})
    assert g.worst_level == 4
    row = clause_row(g, "dutch_roll", "3.3.1.1")
    assert row.level == 4 and "zeta_d >= 0" in row.limit_text
    # both convergent: equivalent wn = sqrt(0.2 * 0.5) = 0.316 < 0.4 rad/s (Level 4), zeta >= 1
    g = grade({"dutch_roll": Mode.from_eigenvalues("dutch_roll", [-0.2, -0.5])})
    assert level(g, "dutch_roll", "zeta") == 1 and level(g, "dutch_roll", "wn") == 4
    # from a state matrix with four real roots: identified by the sideslip share, graded
    v = np.array
    A = from_modes([(complex(0.05), v([1.0, 0.05, -0.3, 0.4])),
                    (complex(-0.5), v([1.0, -0.5, 0.6, 0.5])),
                    (complex(-2.0), v([0.02, -2.0, 0.05, 1.0])),
                    (complex(-0.02), v([0.01, -0.02, 0.16, 1.0]))])
    modes = lateral_modes(A)
    assert modes["dutch_roll"].identified and modes["dutch_roll"].kind == "real"
    assert grade(modes).levels["dutch_roll"] == 4


def test_coupled_roll_spiral_is_in_worst_level_with_its_clause() -> None:
    # 3.3.1.4 (p.23; the brief's "3.3.1.3" is spiral stability): permitted in Categories B
    # and C if zeta_RS wn_RS exceeds 0.5, 0.3, 0.15 rad/s; not permitted in Category A
    rs = osc("roll_spiral", 0.3, 0.4)  # zeta*wn = 0.12 < 0.15: beyond Level 3
    g = grade({"roll_spiral": dataclasses.replace(rs, identified=False)})
    assert g.worst_level == 4
    assert clause_row(g, "roll_spiral", "3.3.1.4").level == 4
    assert grade({"roll_spiral": rs}, category="A").worst_level == 4


# --------------------------------------------------------------------------- phi/beta from the mode
def test_grade_applies_the_phi_beta_rule_from_the_mode() -> None:
    # zeta = 0.2, wn = 1: Level 1 without the rule; |phi/beta| = 40 gives X = 40 > 20 and the
    # minimum zeta*wn 0.15 + 0.014*20 = 0.43 (L1), 0.23 (L2), 0.10 (L3): Level 3
    m = Mode.from_eigenvalues("dutch_roll", [pair(0.2, 1.0)], phi_beta=40.0)
    row = next(r for r in grade({"dutch_roll": m}).requirements if r.quantity == "zeta")
    assert row.level == 3 and row.limit == pytest.approx(0.10) and "of the mode" in row.note
    # an explicit argument overrides the mode's value
    assert level(grade({"dutch_roll": m}, phi_beta=0.0), "dutch_roll", "zeta") == 1
    # end to end: the eigenvector ratio of lateral_modes reaches the grading
    d = pair(0.2, 1.0)
    phi_dr = 40.0 * np.exp(0.8j)
    A = from_modes([(d, np.array([1.0, d * phi_dr, -0.9 * d, phi_dr])),
                    (complex(-2.0), np.array([0.02, -2.0, 0.05, 1.0])),
                    (complex(-0.02), np.array([0.01, -0.02, 0.16, 1.0]))])
    modes = lateral_modes(A)
    assert modes["dutch_roll"].phi_beta == pytest.approx(40.0, rel=1e-9)
    assert level(grade(modes), "dutch_roll", "zeta") == 3


# --------------------------------------------------------------------------- boundaries, rounding
@pytest.mark.parametrize("name, zeta, wn, cls, cat, quantity, lvl", [
    ("short_period", 0.35, 3.0, "II-L", "A", "zeta", 1),   # rebuilt as 0.34999999999999992
    ("short_period", 0.25, 3.0, "II-L", "A", "zeta", 2),   # 0.24999999999999997
    ("short_period", 0.15, 1.2, "II-L", "B", "zeta", 3),   # 0.14999999999999997
    ("dutch_roll", 0.19, 2.85, "I", "A", "zeta", 1),       # 0.18999999999999997
    ("dutch_roll", 0.08, 3.9, "II-L", "B", "zeta", 1),     # 0.07999999999999999
])
def test_boundary_value_rebuilt_from_its_eigenvalue_grades_as_the_boundary(
        name: str, zeta: float, wn: float, cls: str, cat: str, quantity: str, lvl: int) -> None:
    m = Mode.from_eigenvalues(name, [pair(zeta, wn)])
    assert zeta * (1 - 1e-14) < m.zeta < zeta  # floating point puts it a hair below
    assert level(grade({name: m}, cls, cat), name, quantity) == lvl


@pytest.mark.parametrize("cap_value, n_alpha, lvl", [(0.085, 5.0, 1), (0.038, 5.0, 2),
                                                     (3.6, 5.0, 1)])
def test_cap_on_the_line_grades_as_the_line(cap_value: float, n_alpha: float, lvl: int) -> None:
    m = osc("short_period", 0.5, math.sqrt(cap_value * n_alpha))
    assert hq.cap(m.wn_rad_s, n_alpha) != cap_value  # floating point puts it a hair off
    assert cap_level(cap_value, "B", n_alpha) == lvl


def test_boundary_tolerance_is_relative_and_small() -> None:
    assert hq.BOUNDARY_RTOL == 1e-9
    z = 0.35 * (1 - 1e-7)  # a real difference, not rounding: Level 2
    assert sp_level(z, "A") == 2
    modes = longitudinal_modes(lon_A(pair(0.35, 3.0), pair(0.05, 0.12)))
    assert level(grade(modes, "II-L", "A"), "short_period", "zeta") == 1


# --------------------------------------------------------------------------- CO/GA Dutch-roll row
def test_class_iv_co_ga_dutch_roll_row_is_applied() -> None:
    # Table VI (p.22), Level 1, "A (CO and GA)", Class IV: zeta_d 0.4, no zeta*wn, wn_d 1.0
    modes = {"dutch_roll": osc("dutch_roll", 0.3, 2.0)}
    assert level(grade(modes, "IV", "A"), "dutch_roll", "zeta") == 1  # 0.3 >= 0.19, 0.175
    g = grade(modes, "IV", "A", flight_phase="CO")
    row = next(r for r in g.requirements if r.quantity == "zeta")
    assert row.level == 2 and "fails Level 1 min 0.4" in row.limit_text
    assert "CO and GA" in row.note and g.flight_phase == "CO"
    assert level(grade({"dutch_roll": osc("dutch_roll", 0.4, 2.0)}, "IV", "A",
                       flight_phase="GA"), "dutch_roll", "zeta") == 1
    assert level(grade(modes, "II-L", "A", flight_phase="CO"), "dutch_roll", "zeta") == 1
    lim = hq.level_limits("IV", "A", 1, "GA")
    assert (lim.dr_zeta_min, lim.dr_zeta_wn_min_rad_s, lim.dr_wn_min_rad_s) == (0.4, None, 1.0)
    assert lim.dr_flight_phase_row == ("CO", "GA")
    assert hq.level_limits("IV", "A", 2, "CO").dr_zeta_min == 0.02  # Level 2: all-Category row
    # the |phi/beta| raise adds to a base of 0 (Table VI has no zeta*wn entry in the row)
    assert hq.dutch_roll_zeta_wn_min(lim, 2.0, 10.0) == pytest.approx(0.014 * 20.0)
    with pytest.raises(ValueError, match="Category A"):
        grade(modes, "IV", "B", flight_phase="CO")
    with pytest.raises(ValueError, match="'XX'"):
        grade(modes, "IV", "A", flight_phase="XX")
    assert hq.FLIGHT_PHASES["CR"] == "B" and hq.FLIGHT_PHASES["PA"] == "C"


# --------------------------------------------------------------------------- public limits API
def test_level_limits_match_the_rule_lookup() -> None:
    for entry in hq._criteria()["resolved"]:
        d = hq._limits(entry["class"], entry["category"], entry["level"])
        L = hq.level_limits(entry["class"], entry["category"], entry["level"])
        assert L.sp_zeta == hq.Bound(d["sp_zeta_min"], d.get("sp_zeta_max"))
        assert L.sp_cap == hq.Bound(d["sp_cap_min"], d.get("sp_cap_max"))
        assert L.sp_wn_min_rad_s == d.get("sp_omega_min")
        assert L.aperiodic_divergence_allowed == d["speed_aperiodic_divergence_allowed"]
        assert L.aperiodic_t2_min_s == d.get("speed_t2_min_s")
        assert (L.ph_zeta_min, L.ph_t2_min_s) == (d.get("ph_zeta_min"), d.get("ph_t2_min_s"))
        assert (L.dr_zeta_min, L.dr_zeta_wn_min_rad_s, L.dr_wn_min_rad_s) == (
            d["dr_zeta_min"], d.get("dr_zeta_omega_min"), d["dr_omega_min"])
        assert (L.roll_tau_max_s, L.spiral_t2_min_s) == (d["roll_tau_max"], d["spiral_t2_min"])
        assert L.roll_spiral_zeta_wn_min_rad_s == d.get("roll_spiral_zeta_omega_min")
    lim = hq.level_limits("II-L", "B", 3)
    assert lim.aperiodic_t2_min_s == 6.0 and lim.ph_t2_min_s == 55.0
    assert "3.2.1.1" in lim.sources["speed"]
    with pytest.raises(ValueError, match="level"):
        hq.level_limits("II-L", "B", 4)


def test_dutch_roll_zeta_min_rules() -> None:
    L1 = hq.level_limits("II-L", "B", 1)
    d = hq.dutch_roll_zeta_min(L1, 1.0)
    assert (d.zeta_min, d.governed_by, d.raised) == (0.15, "zeta_wn_min", False)
    assert hq.dutch_roll_zeta_min(L1, 3.0).governed_by == "zeta_min"  # 0.08 > 0.15/3
    d = hq.dutch_roll_zeta_min(L1, 1.0, phi_beta=40.0)
    assert d.raised and d.zeta_wn_min_rad_s == pytest.approx(0.43)
    assert d.phi_beta_term_rad2_s2 == pytest.approx(40.0)
    cap3 = hq.dutch_roll_zeta_min(hq.level_limits("III", "B", 1), 0.2)
    assert (cap3.zeta_min, cap3.governed_by) == (0.7, "class_III_cap")
    with pytest.raises(ValueError, match="wn_rad_s"):
        hq.dutch_roll_zeta_min(L1, 0.0)


def test_no_private_hq_names_imported_by_other_modules() -> None:
    # plots/modes.py used hq._criteria and hq._limits; it now uses level_limits and
    # dutch_roll_zeta_min
    import ast
    from pathlib import Path

    root = Path(hq.__file__).parent
    bad = []
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[-1] == "hq":
                bad += [f"{path.name}: {a.name}" for a in node.names if a.name.startswith("_")]
    assert not bad


def test_not_graded_modes_are_listed() -> None:
    m = dataclasses.replace(osc("short_period", 0.5, 3.0), identified=False, note="ambiguous")
    g = grade({"short_period": m, "roll": real("roll", -2.0)})
    assert g.not_graded == ("short_period",) and g.worst_level == 1
    assert "not graded: short_period" in hq.levels_table(g)
