"""Aircraft files: conversion of both derivative conventions, and errors that name file and key."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import casice
from casice.model.aircraft import AircraftDataError, load_aircraft

DATA = Path(casice.__file__).parent / "data" / "aircraft"


def test_shipped_aircraft_load():
    assert {"citation2", "ce500", "learjet24"} <= set(casice.available_aircraft())
    for name in ("citation2", "ce500", "learjet24"):
        ac = load_aircraft(name)
        assert ac.mass_kg > 0 and ac.S_m2 > 0 and ac.K_induced > 0


def test_citation_values_from_the_issue():
    ac = load_aircraft("citation2")
    assert ac.weight_N == pytest.approx(60500.0)
    assert ac.CLa == 4.55 and ac.CD0 == 0.0218 and ac.oswald_e == pytest.approx(0.855)
    assert ac.derivatives["Cma"] == -0.542 and ac.derivatives["Cmde"] == -1.208
    assert ac.derivatives["Cm0"] == 0.0297
    assert ac.check_derivatives["CXa"] == 0.47966 and ac.check_derivatives["CXu"] == -0.095
    assert all(e.thrust_sl_static_N == 11121.0 for e in ac.engines)


def test_tudelft_conversion_to_internal():
    # TU Delft: CZ ~ -CL, CX ~ -CD, rates per c/V -> internal per c/2V (factor 2);
    # aileron positive right-TE-down -> internal positive rolls right (sign flip).
    ac = load_aircraft("citation2")
    d = ac.derivatives
    assert d["CLq"] == pytest.approx(-2 * -5.66290)
    assert d["CLadot"] == pytest.approx(-2 * -0.00350)
    assert d["CLde"] == pytest.approx(0.69612)
    assert d["CDq"] == pytest.approx(-2 * -0.28170)
    assert d["CDde"] == pytest.approx(0.03728)
    assert d["Cmq"] == pytest.approx(2 * -8.79415)
    assert d["Cmadot"] == pytest.approx(2 * 0.17800)
    assert d["Clp"] == -0.71085  # p*b/2V in both conventions
    assert d["Clda"] == pytest.approx(0.23088) and d["Cnda"] == pytest.approx(0.0120)
    assert d["CYda"] == pytest.approx(0.0400)
    assert d["Cndr"] == -0.0939


def test_ce500_polar_derived_from_reference():
    ac = load_aircraft("ce500")
    CD_ref = 0.2199 / 2  # CXu = -2 CD with speed-independent thrust
    assert ac.CLa == pytest.approx(5.16 - CD_ref)  # CZa = -CLa - CD
    K = (1.136 - 0.4653) / (2 * 1.136 * ac.CLa)  # CXa = CL - CDa, CDa = 2 K CL CLa
    assert ac.K_induced == pytest.approx(K)
    assert ac.CD0 == pytest.approx(CD_ref - K * 1.136**2)
    assert ac.alpha0_rad == pytest.approx(-1.136 / ac.CLa)
    assert ac.derivatives["CLu"] == pytest.approx(0.0, abs=1e-12)  # CZu = -2 CL exactly
    assert ac.derivatives["CDu"] == pytest.approx(0.0, abs=1e-12)


def test_us_and_tudelft_files_of_the_same_aircraft_agree(tmp_path):
    """One aircraft written in both conventions converts to the same internal numbers."""
    us = (DATA / "learjet24.toml").read_text()
    ac_us = load_aircraft(DATA / "learjet24.toml")
    d = ac_us.derivatives
    CL, CD = 0.410, 0.0335
    tud = {
        "CXa": CL - 0.30, "CZa": -(5.84 + CD), "CZadot": -2.2 / 2, "CZq": -4.7 / 2,
        "CZde": -0.46, "CXde": 0.0, "CZu": -(0.40 + 2 * CL), "CXu": -(0.104 + 2 * CD),
        "Cm0": 0.05, "Cma": -0.64, "Cmadot": -6.7 / 2, "Cmq": -15.5 / 2, "Cmde": -1.24,
        "Cmu": 0.05, "CYb": -0.73, "CYp": 0.0, "CYr": 0.40, "CYda": 0.0, "CYdr": 0.14,
        "Clb": -0.11, "Clp": -0.45, "Clr": 0.16, "Clda": -0.178, "Cldr": 0.019, "Cnb": 0.127,
        "Cnp": -0.008, "Cnr": -0.20, "Cnda": 0.020, "Cndr": -0.074,
    }
    head, _, rest = us.partition("[derivatives]")
    tail = rest[rest.index("[engines]"):]
    head = head.replace('derivative_convention = "us"', 'derivative_convention = "tudelft"')
    head = head.replace('aileron_convention = "right_te_up"',
                        'aileron_convention = "right_te_down"')
    head = head.replace("[lift]\nCL0 = 0.13", "[lift]\nCL0 = 0.13\nCLa = 5.84\n[drag]\n"
                        f"CD0 = {ac_us.CD0!r}\ne = {ac_us.oswald_e!r}")
    body = "\n".join(f"{k} = {v!r}" for k, v in tud.items())
    f = tmp_path / "lj_tudelft.toml"
    f.write_text(head + "[derivatives]\n" + body + "\n\n" + tail)
    ac_td = load_aircraft(f)
    for k, v in d.items():
        if k == "CDu":  # needs CD_ref = CD of the polar; both files carry the same polar
            continue
        assert ac_td.derivatives[k] == pytest.approx(v, abs=1e-12), k
    assert ac_td.alpha0_rad == pytest.approx(ac_us.alpha0_rad)


def test_unknown_name_lists_available():
    with pytest.raises(AircraftDataError) as exc:
        load_aircraft("cessna172")
    msg = str(exc.value)
    assert "unknown aircraft 'cessna172'" in msg and "citation2" in msg and "ce500" in msg
    assert "\n" not in msg


def _variant(tmp_path: Path, old: str, new: str) -> Path:
    text = (DATA / "citation2.toml").read_text()
    assert old in text
    f = tmp_path / "bad.toml"
    f.write_text(text.replace(old, new, 1))
    return f


@pytest.mark.parametrize(
    ("old", "new", "pattern"),
    [
        ("S_m2 = 30.00", "", r"bad\.toml: key 'geometry\.S_m2' is missing"),
        ("S_m2 = 30.00", 'S_m2 = "thirty"', r"key 'geometry\.S_m2' must be a number, got 'thirty'"),
        ("S_m2 = 30.00", "S_m2 = 0.0", r"key 'geometry\.S_m2' must be positive, got 0"),
        ("weight_N = 60500.0", "weight_N = -60500.0", r"key 'mass\.weight_N' must be positive"),
        ("KXZ = 0.002", "KXZ = 0.5", r"\[mass\] inertia matrix is not positive definite"),
        ('derivative_convention = "tudelft"', 'derivative_convention = "nasa"',
         r"key 'meta\.derivative_convention' must be one of tudelft, us"),
        ("Cnr    = -0.2061", "Cnr    = -0.2061\nCnrr = 1.0",
         r"key 'derivatives\.Cnrr' is not a tudelft-convention derivative name"),
        ("elevator_deg = [-20.0, 15.0]", "elevator_deg = [15.0, -20.0]",
         r"key 'limits\.elevator_deg' must have min < max"),
        ("[limits]", "[limitz]", r"key 'limitz' is unknown \(did you mean 'limits'\?\)"),
    ],
)
def test_bad_files_give_one_line_errors(tmp_path, old, new, pattern):
    f = _variant(tmp_path, old, new)
    with pytest.raises(AircraftDataError, match=pattern) as exc:
        load_aircraft(f)
    assert "\n" not in str(exc.value)
    assert str(f) in str(exc.value)


def test_mass_negative_via_mass_kg(tmp_path):
    f = _variant(tmp_path, "weight_N = 60500.0", "mass_kg = -10.0")
    with pytest.raises(AircraftDataError, match=r"key 'mass\.mass_kg' must be positive, got -10"):
        load_aircraft(f)


def test_not_toml(tmp_path):
    f = tmp_path / "x.toml"
    f.write_text("this is = = not toml")
    with pytest.raises(AircraftDataError, match="not valid TOML"):
        load_aircraft(f)


def test_limits_in_radians():
    ac = load_aircraft("citation2")
    assert ac.limits["elevator"] == (math.radians(-20), math.radians(15))
