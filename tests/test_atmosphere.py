"""Tests of casice.model.atmosphere against published and independent 1976 standard values."""

import math

import casadi as ca
import numpy as np
import pytest

from casice.model.atmosphere import (
    G0_M_S2,
    GAMMA_AIR,
    H_MAX_M,
    R_AIR,
    Atmosphere,
    altitude_for_density,
    check_altitude,
    isa,
    isa_function,
)

# --------------------------------------------------------------------------------------------
# Reference 1: the published tables.
# U.S. Standard Atmosphere, 1976, NOAA-S/T 76-1562 / NASA-TM-X-74335 (NOAA, NASA, USAF,
# U.S. Government Printing Office, October 1976), Part 4, Table I, geometric-altitude pages
# (metric, 50 m steps), values as printed: T [K] to 3 decimals, P [mb] and rho [kg/m^3] to
# 5 significant figures. Read from two independent public transcriptions of Table I, which
# agree wherever they overlap (0, 1, 2, 5 km); the 4.5, 15 and 20 km rows come from one of
# them. No reproduction of the 4450 m row was found: 4450 m is checked against Reference 2,
# and the nearest published row (4500 m) is checked here.
# The printed P column is truncated, not rounded, to 5 figures (e.g. 11 km: 226.9996 mb is
# printed 226.99), so pressure is allowed one unit of the last printed figure, T and rho half
# a unit. This print precision (up to 7e-5 relative) is coarser than 1e-5, so the 1e-5
# relative test is made against Reference 2.
# --------------------------------------------------------------------------------------------
PUBLISHED_TABLE_I = [
    # (geometric altitude [m], T [K], P [mb], rho [kg/m^3], document page)
    (0.0, "288.150", "1013.25", "1.2250", 53),
    (1000.0, "281.651", "898.76", "1.1117", 53),
    (2000.0, "275.154", "795.01", "1.0066", 53),
    (4500.0, "258.921", "577.52", "0.77704", 55),
    (5000.0, "255.676", "540.48", "0.73643", 55),
    (11000.0, "216.774", "226.99", "0.36480", 59),
    (15000.0, "216.650", "121.11", "0.19476", 59),
    (20000.0, "216.650", "55.293", "0.088910", 61),
]

# --------------------------------------------------------------------------------------------
# Reference 2: an independent implementation, to full precision.
# The `ambiance` package, version 1.3.1 (PyPI), which implements the ICAO Standard
# Atmosphere 1993 (Doc 7488/3); the 1976 U.S. standard is identical to it below 32 km.
# Values printed to 12 significant figures by `ambiance.Atmosphere(h)` and pasted here;
# ambiance is not needed to run these tests.
# --------------------------------------------------------------------------------------------
AMBIANCE_1_3_1 = [
    # (geometric altitude [m], T [K], p [Pa], rho [kg/m^3], a [m/s])
    (0.0, 288.15, 101325.0, 1.22500001812, 340.293988026),
    (1000.0, 281.651022372, 89876.2776023, 1.1116596737, 336.434582102),
    (2000.0, 275.154088844, 79501.4110685, 1.00655375361, 332.531621433),
    (4450.0, 259.245234535, 58134.0409646, 0.781192089783, 322.7753461),
    (5000.0, 255.675543222, 54048.2622376, 0.736428613369, 320.54540686),
    (11000.0, 216.773512704, 22699.936837, 0.364801436835, 295.153591451),
    (15000.0, 216.65, 12111.7861321, 0.194754547315, 295.069493509),
    (20000.0, 216.65, 5529.29077788, 0.088909638155, 295.069493509),
]

REL_TOL = 1e-5


def _last_figure(printed: str) -> float:
    """Value of one unit in the last printed figure of a decimal string."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return 10.0**-decimals


def _rel(value: float, reference: float) -> float:
    return abs(value - reference) / abs(reference)


def test_constants() -> None:
    assert G0_M_S2 == 9.80665
    assert GAMMA_AIR == 1.4
    assert H_MAX_M == 20000.0
    assert R_AIR == 287.05287
    assert R_AIR == pytest.approx(8314.32 / 28.9644, rel=1e-6)


@pytest.mark.parametrize(("h_m", "t_s", "p_mb_s", "rho_s", "page"), PUBLISHED_TABLE_I)
def test_published_table(h_m: float, t_s: str, p_mb_s: str, rho_s: str, page: int) -> None:
    # Print precision, plus 1e-6 relative on p and rho: R_AIR = 287.05287 (ICAO) differs by
    # 7e-7 from the 1976 tables' R*/M0 = 8314.32/28.9644, which moves p and rho by up to
    # 2e-6 relative here. The 15 km density sits on a rounding boundary: 0.1947549 with
    # R_AIR, 0.1947550 with R*/M0, printed 0.19476.
    atm = isa(h_m)
    t_ref, p_ref, rho_ref = float(t_s), 100.0 * float(p_mb_s), float(rho_s)
    assert abs(atm.T_K - t_ref) <= 0.5 * _last_figure(t_s) + 1e-9, f"T, page {page}"
    p_tol = 100.0 * _last_figure(p_mb_s) + 1e-6 * p_ref
    assert abs(atm.p_Pa - p_ref) <= p_tol, f"p, page {page}"
    rho_tol = 0.5 * _last_figure(rho_s) + 1e-6 * rho_ref
    assert abs(atm.rho_kg_m3 - rho_ref) <= rho_tol, f"rho, page {page}"


@pytest.mark.parametrize(("h_m", "t_ref", "p_ref", "rho_ref", "a_ref"), AMBIANCE_1_3_1)
def test_independent_implementation(
    h_m: float, t_ref: float, p_ref: float, rho_ref: float, a_ref: float
) -> None:
    atm = isa(h_m)
    assert _rel(atm.T_K, t_ref) < REL_TOL
    assert _rel(atm.p_Pa, p_ref) < REL_TOL
    assert _rel(atm.rho_kg_m3, rho_ref) < REL_TOL
    assert _rel(atm.a_m_s, a_ref) < REL_TOL


def test_float_path_returns_floats() -> None:
    atm = isa(4450.0)
    assert isinstance(atm, Atmosphere)
    assert all(type(v) is float for v in atm)
    assert all(type(v) is float for v in isa(1000))  # int input
    assert all(type(v) is float for v in isa(np.float64(1000.0)))


def test_array_path_keeps_shape() -> None:
    h = np.array([[0.0, 1000.0, 4450.0], [11000.0, 15000.0, 20000.0]])
    atm = isa(h)
    for field in atm:
        assert isinstance(field, np.ndarray)
        assert field.shape == h.shape
    for i, j in np.ndindex(h.shape):
        point = isa(float(h[i, j]))
        for field, value in zip(atm, point, strict=True):
            assert field[i, j] == pytest.approx(value, rel=1e-14)


def test_symbolic_sx_matches_float_path() -> None:
    h = ca.SX.sym("h")
    atm = isa(h)
    assert all(isinstance(v, ca.SX) for v in atm)
    f = ca.Function("atm", [h], list(atm))
    for h_m in [0.0, 1000.0, 2000.0, 4450.0, 5000.0, 10990.0, 11100.0, 15000.0, 20000.0]:
        numeric = isa(h_m)
        for sym_value, value in zip(f(h_m), numeric, strict=True):
            assert float(sym_value) == pytest.approx(value, rel=1e-14, abs=0.0)


def test_symbolic_mx_and_dm() -> None:
    h = ca.MX.sym("h")
    atm = isa(h)
    assert all(isinstance(v, ca.MX) for v in atm)
    f = ca.Function("atm_mx", [h], list(atm))
    dm = isa(ca.DM(4450.0))
    assert all(isinstance(v, ca.DM) for v in dm)
    for mx_value, dm_value, value in zip(f(4450.0), dm, isa(4450.0), strict=True):
        assert float(mx_value) == pytest.approx(value, rel=1e-14)
        assert float(dm_value) == pytest.approx(value, rel=1e-14)


def test_isa_function_interface() -> None:
    f = isa_function()
    assert f is isa_function()  # cached
    assert f.name() == "isa"
    assert f.name_in() == ["h_m"]
    assert f.name_out() == ["T_K", "p_Pa", "rho_kg_m3", "a_m_s"]
    out = f(h_m=4450.0)
    assert float(out["rho_kg_m3"]) == isa(4450.0).rho_kg_m3


def test_density_derivative_at_4450_m() -> None:
    h = ca.SX.sym("h")
    rho = isa(h).rho_kg_m3
    drho_dh = ca.Function("drho_dh", [h], [ca.jacobian(rho, h)])
    h0 = 4450.0
    exact = float(drho_dh(h0))
    assert math.isfinite(exact)
    assert exact < 0.0
    step = 1.0  # [m]; central-difference error ~ step^2 rho''' / 6, about 1e-9 relative
    central = (isa(h0 + step).rho_kg_m3 - isa(h0 - step).rho_kg_m3) / (2.0 * step)
    assert exact == pytest.approx(central, rel=1e-6)


def test_derivative_finite_on_both_sides_of_tropopause() -> None:
    h = ca.SX.sym("h")
    atm = isa(h)
    jac = ca.Function("datm_dh", [h], [ca.jacobian(ca.vertcat(*atm), h)])
    for h_m in [0.0, 10000.0, 11100.0, 20000.0]:
        values = np.asarray(jac(h_m).full()).ravel()
        assert np.all(np.isfinite(values))
        assert values[1] < 0.0 and values[2] < 0.0  # p and rho fall with altitude


def test_continuous_at_tropopause() -> None:
    h_trop = 6356766.0 * 11000.0 / (6356766.0 - 11000.0)  # geometric altitude of H = 11 km'
    below, above = isa(h_trop - 1e-6), isa(h_trop + 1e-6)
    for lo, hi in zip(below, above, strict=True):
        assert lo == pytest.approx(hi, rel=1e-9)


def test_isa_is_pure_outside_range() -> None:
    for h_m in [-500.0, 25000.0]:
        assert all(math.isfinite(v) for v in isa(h_m))
    h = ca.SX.sym("h")
    assert isinstance(isa(h).T_K, ca.SX)


def test_check_altitude_accepts_model_range() -> None:
    for h_m in [0.0, 4450.0, H_MAX_M, 0, 20000]:
        assert check_altitude(h_m) == h_m
    h = np.array([0.0, 10000.0, 20000.0])
    assert check_altitude(h) is h
    sym = ca.SX.sym("h")
    assert check_altitude(sym) is sym
    mx = ca.MX.sym("h")
    assert check_altitude(mx) is mx
    check_altitude(ca.DM(1000.0))


def test_check_altitude_rejects_outside_range() -> None:
    with pytest.raises(ValueError) as err:
        check_altitude(25000.0)
    assert str(err.value) == "altitude 25000.0 m is outside the model range 0-20000 m"
    with pytest.raises(ValueError, match=r"^altitude -1\.0 m is outside"):
        check_altitude(-1.0)
    with pytest.raises(ValueError, match=r"^altitude 25000\.0 m is outside"):
        check_altitude(25000)
    with pytest.raises(ValueError, match=r"^altitude 20000\.5 m is outside"):
        check_altitude(np.array([1000.0, 20000.5]))
    with pytest.raises(ValueError, match=r"^altitude 30000\.0 m"):
        check_altitude(ca.DM(30000.0))
    with pytest.raises(ValueError, match=r"^altitude nan m"):
        check_altitude(float("nan"))


def test_altitude_for_density_round_trip() -> None:
    for h_m in [0.0, 1.0, 1000.0, 4450.0, 10980.0, 11100.0, 15000.0, 20000.0]:
        rho = isa(h_m).rho_kg_m3
        assert altitude_for_density(rho) == pytest.approx(h_m, abs=1e-6)
    h = np.array([500.0, 4450.0, 18000.0])
    back = altitude_for_density(isa(h).rho_kg_m3)
    assert isinstance(back, np.ndarray)
    np.testing.assert_allclose(back, h, rtol=0.0, atol=1e-6)


def test_altitude_for_density_published_values() -> None:
    # Published densities are rounded to 5 figures: half a unit is under 3e-5 relative at
    # these rows, i.e. under 0.2 m of altitude (d ln rho / dh is about -1e-4 to -1.6e-4 /m).
    assert isinstance(altitude_for_density(0.73643), float)
    assert altitude_for_density(0.73643) == pytest.approx(5000.0, abs=0.5)
    assert altitude_for_density(0.19476) == pytest.approx(15000.0, abs=0.5)


def test_altitude_for_density_rejects_outside_range() -> None:
    with pytest.raises(ValueError, match="outside the model range"):
        altitude_for_density(1.3)
    with pytest.raises(ValueError, match="outside the model range"):
        altitude_for_density(0.05)
    with pytest.raises(ValueError, match="outside the model range"):
        altitude_for_density(float("nan"))
