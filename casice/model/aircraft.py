"""Aircraft data: load, validate and convert casice aircraft files to one internal convention."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..io.tomlio import DataFileError, Range, Table, locate, read_toml
from .atmosphere import H_MAX_M
from .icing import STALL_RANGES, read_stall_tables

__all__ = [
    "DERIVED_CHECKS",
    "INTERNAL_DERIVATIVES",
    "RANGES",
    "Aircraft",
    "AircraftDataError",
    "Engine",
    "available_aircraft",
    "load_aircraft",
]

G0 = 9.80665

#: Internal derivative names (US convention, per rad; rates made non-dimensional with c/2V and
#: b/2V; speed derivatives per (V - V_ref)/V_ref, without the dynamic-pressure term).
INTERNAL_DERIVATIVES: tuple[str, ...] = (
    "CLadot", "CLq", "CLde", "CLu",
    "CDadot", "CDq", "CDde", "CDu",
    "Cm0", "Cma", "Cmadot", "Cmq", "Cmde", "Cmu",
    "CYb", "CYbdot", "CYp", "CYr", "CYda", "CYdr",
    "Clb", "Clp", "Clr", "Clda", "Cldr",
    "Cnb", "Cnbdot", "Cnp", "Cnr", "Cnda", "Cndr",
)  # fmt: skip

_TUDELFT_KEYS = {
    "CXu", "CXa", "CXadot", "CXq", "CXde", "CX0", "CZu", "CZa", "CZadot", "CZq", "CZde", "CZ0",
    "Cm0", "Cmu", "Cma", "Cmadot", "Cmq", "Cmde",
    "CYb", "CYbdot", "CYp", "CYr", "CYda", "CYdr",
    "Clb", "Clp", "Clr", "Clda", "Cldr",
    "Cnb", "Cnbdot", "Cnp", "Cnr", "Cnda", "Cndr",
}  # fmt: skip
_US_KEYS = set(INTERNAL_DERIVATIVES) | {"CLa", "CDa", "CL0"}
_AILERON_DERIVS = ("CYda", "Clda", "Cnda")
_TOP_KEYS = {
    "format", "meta", "sources", "mass", "geometry", "lift", "drag", "derivatives",
    "check_derivatives", "engines", "limits", "reference", "stall", "ice",
}  # fmt: skip
#: Defaults of the optional ``[ice]`` table (accretion geometry and anti-ice bleed), with their
#: basis (docs/weather.md): the accretion chord defaults to the mean aerodynamic chord; the
#: thickness ratio 0.12 is the FAA Icing Handbook's projected height h = 0.12 c (DOT/FAA/CT-88/8-1
#: Example 2-3); the bleed fraction 0.03 is JSBSim's engine/BR710.xml <bleed>0.03</bleed>
#: (an Aero-Matic default, not a measured figure; a Dash 8 manual figure quoted by pilots is
#: +1.5 % power; no business-jet flight-manual figure was found).
ICE_DEFAULTS: dict[str, float] = {"thickness_ratio": 0.12, "anti_ice_bleed": 0.03}
_REFERENCE_KEYS = ("V_m_s", "h_m", "rho_kg_m3", "CL", "CD", "alpha_rad")
_META_KEYS = ("name", "title", "description", "derivative_convention", "aileron_convention",
              "stall_tables")
_KRADII = ("KX2", "KY2", "KZ2", "KXZ")
_INERTIAS = ("Ixx_kgm2", "Iyy_kgm2", "Izz_kgm2", "Ixz_kgm2")


class AircraftDataError(DataFileError):
    """An aircraft file is missing a key, has a wrong type or a non-physical value."""


#: Finite, physically plausible range of every numeric key of an aircraft file: generous
#: enough for any business or transport jet (and the shipped Ce500, Learjet 24 and Citation II),
#: tight enough that a typo of a few orders of magnitude is refused. ``<name>`` stands for any
#: derivative name, ``[i]`` for each entry of a list; docs/aircraft-format.md shows this table.
RANGES: dict[str, Range] = {
    "mass.mass_kg": Range(200.0, 700_000.0, "kg", "very light jet (~2 t) to the heaviest "
                          "transport (An-225, 640 t)"),
    "mass.weight_N": Range(200.0 * G0, 700_000.0 * G0, "N", "the mass range times g0"),
    "mass.KX2": Range(1e-4, 1.0, "", "Ixx/(m b^2); jets 0.01-0.05"),
    "mass.KY2": Range(0.01, 20.0, "", "Iyy/(m c^2); jets 0.5-3"),
    "mass.KZ2": Range(1e-4, 1.0, "", "Izz/(m b^2); jets 0.03-0.1"),
    "mass.KXZ": Range(-1.0, 1.0, "", "Ixz/(m b^2); jets abs(KXZ) < 0.01; Ixx Izz > Ixz^2 is "
                      "checked as well"),
    "mass.inertia_alpha_deg": Range(-20.0, 20.0, "deg", "angle of attack at which stability-axis "
                                    "inertias hold: a cruise or flight-test trim"),
    "mass.Ixx_kgm2": Range(10.0, 1e9, "kg m^2", "light jet ~1e4, An-225 ~1e8"),
    "mass.Iyy_kgm2": Range(10.0, 1e9, "kg m^2", "as Ixx"),
    "mass.Izz_kgm2": Range(10.0, 1e9, "kg m^2", "as Ixx"),
    "mass.Ixz_kgm2": Range(-1e9, 1e9, "kg m^2", "as Ixx; Ixx Izz > Ixz^2 is checked as well"),
    "geometry.S_m2": Range(1.0, 2000.0, "m^2", "light jets ~20, A380 845"),
    "geometry.c_m": Range(0.1, 30.0, "m", "light jets ~2, A380 12"),
    "geometry.b_m": Range(1.0, 120.0, "m", "light jets ~13, An-225 88"),
    "reference.V_m_s": Range(10.0, 400.0, "m/s", "below any stall speed to above the subsonic "
                             "model's range"),
    "reference.h_m": Range(0.0, H_MAX_M, "m", "the atmosphere model's range"),
    "reference.rho_kg_m3": Range(0.05, 1.5, "kg/m^3", "ISA density from 20 km to a cold sea-level "
                                 "day"),
    "reference.CL": Range(0.01, 3.0, "", "divides the polar derivation: 0 is refused"),
    "reference.CD": Range(0.005, 1.0, "", "parasite plus induced drag"),
    "reference.alpha_rad": Range(-0.5, 0.5, "rad", "about +-29 deg"),
    "lift.CLa": Range(0.5, 10.0, "1/rad", "2 pi is the thin-airfoil slope; finite wings less "
                      "(also for a CLa derived from CZa)"),
    "lift.alpha0_rad": Range(-0.35, 0.35, "rad", "+-20 deg (the Ce500's derived value is "
                             "-12.9 deg; also for a derived alpha0)"),
    "lift.CL0": Range(-1.5, 2.0, "", "lift at alpha = 0"),
    "drag.CD0": Range(0.005, 0.5, "", "clean jets 0.015-0.03 (also for a derived CD0)"),
    "drag.e": Range(0.3, 1.5, "", "Oswald factor, jets 0.7-1.0 (the Learjet's derived value is "
                    "1.01; also for a derived e)"),
    "derivatives.<name>": Range(-100.0, 100.0, "per rad", "shipped values within +-18"),
    "check_derivatives.<name>": Range(-100.0, 100.0, "per rad", "as [derivatives]"),
    "engines.thrust_sl_static_N": Range(500.0, 600_000.0, "N", "per engine: small turbojets "
                                        "~1 kN, GE90 513 kN"),
    "engines.lapse_sigma_exponent": Range(0.0, 2.0, "", "turbofans 0.6-1.2"),
    "engines.lapse_mach[i]": Range(-2.0, 2.0, "", "a1, a2; 1 + a1 M + a2 M^2 must stay > 0 for "
                                   "Mach 0-1 (checked)"),
    "engines.y_m[i]": Range(-60.0, 60.0, "m", "within the half span (checked)"),
    "engines.z_m": Range(-10.0, 10.0, "m", "thrust line offset from the centre of gravity"),
    "limits.elevator_deg[i]": Range(-60.0, 60.0, "deg", "surface travel; min <= 0 <= max "
                                    "(checked)"),
    "limits.aileron_deg[i]": Range(-60.0, 60.0, "deg", "as elevator"),
    "limits.rudder_deg[i]": Range(-60.0, 60.0, "deg", "as elevator"),
    "limits.throttle[i]": Range(0.0, 1.0, "", "fraction of the maximum thrust"),
    "ice.chord_m": Range(0.1, 30.0, "m", "chord for droplet impingement (default: geometry.c_m)"),
    "ice.thickness_ratio": Range(0.04, 0.25, "", "t/c of the leading-edge section (default "
                                 "0.12, the handbook's h = 0.12 c)"),
    "ice.anti_ice_bleed": Range(0.0, 0.3, "", "anti-ice bleed: available thrust times (1 - b) "
                                "(default 0.03, JSBSim BR710 Aero-Matic)"),
    **STALL_RANGES,
}

#: Checks on combinations of keys (besides each key's range), as documented.
DERIVED_CHECKS: tuple[tuple[str, str], ...] = (
    ("format", "must be 1"),
    ("mass", "exactly one of mass_kg, weight_N; either all of KX2, KY2, KZ2, KXZ or all of "
             "Ixx_kgm2, Iyy_kgm2, Izz_kgm2, Ixz_kgm2"),
    ("mass", "inertia positive definite: Ixx > 0, Iyy > 0, Izz > 0 and Ixx Izz > Ixz^2"),
    ("geometry", "aspect ratio b^2/S in [1, 40] (Concorde 1.6, sailplanes ~40)"),
    ("engines", "count = 2; total static thrust over weight 2 T/(m g0) in [0.05, 1.5]"),
    ("engines.lapse_mach", "1 + a1 M + a2 M^2 > 0 for every Mach number 0 to 1"),
    ("engines.y_m", "abs(y) <= b/2 for each engine, left <= right"),
    ("limits", "surface limits contain 0 (neutral): min <= 0 <= max"),
    ("lift, drag", "a derived CLa, alpha0, CD0 or Oswald e must lie in the range of the key it "
                   "replaces; CD_ref = -CXu/2 (TU Delft) in the range of reference.CD"),
    ("drag", "CD0 and e together, or neither (then the polar is derived)"),
    ("lift", "at most one of alpha0_rad, CL0"),
    ("stall", "present only with meta.stall_tables = \"own\" (and then required)"),
)


@dataclass(frozen=True)
class Engine:
    """One engine: thrust along the body x-axis at a lateral position.

    Maximum thrust is ``T_max = thrust_sl_static_N * sigma**lapse_sigma_exponent *
    (1 + a1*M + a2*M**2)`` with sigma = rho/rho0 and M the Mach number.
    """

    thrust_sl_static_N: float
    lapse_sigma_exponent: float
    lapse_mach: tuple[float, float]
    y_m: float
    z_m: float


@dataclass(frozen=True)
class Aircraft:
    """Validated aircraft data in SI units and casice's internal derivative convention.

    Internal convention: lift, drag and side-force coefficients in wind axes, moment coefficients
    in stability axes (rotated to body axes in the model); derivatives per rad; p, q, r made
    non-dimensional with b/2V, c/2V, b/2V; alpha-dot with c/2V and beta-dot with b/2V; aileron
    ``da = (da_L - da_R)/2`` with each surface positive trailing edge down, so a positive ``da``
    rolls right and ``Clda > 0``; elevator positive trailing edge down; rudder positive trailing
    edge left. See docs/aircraft-format.md.
    """

    name: str
    title: str
    source_file: str
    mass_kg: float
    inertia_kgm2: tuple[float, float, float, float]  # Ixx, Iyy, Izz, Ixz (body axes)
    S_m2: float
    c_m: float
    b_m: float
    CLa: float
    alpha0_rad: float
    CD0: float
    K_induced: float
    derivatives: dict[str, float]
    engines: tuple[Engine, ...]
    limits: dict[str, tuple[float, float]]
    reference: dict[str, float]
    stall_tables: str | dict[str, Any]
    sources: dict[str, str] = field(default_factory=dict)
    check_derivatives: dict[str, float] = field(default_factory=dict)
    convention: str = "us"
    description: str = ""
    ice_chord_m: float | None = None
    thickness_ratio: float = ICE_DEFAULTS["thickness_ratio"]
    anti_ice_bleed: float = ICE_DEFAULTS["anti_ice_bleed"]

    @property
    def accretion_chord_m(self) -> float:
        """Chord used for droplet impingement [m] (``[ice] chord_m``, else the mean chord)."""
        return self.c_m if self.ice_chord_m is None else self.ice_chord_m

    @property
    def weight_N(self) -> float:
        """Weight at the file's mass [N]."""
        return self.mass_kg * G0

    @property
    def aspect_ratio(self) -> float:
        """Wing aspect ratio b^2/S [-]."""
        return self.b_m**2 / self.S_m2

    @property
    def oswald_e(self) -> float:
        """Oswald efficiency implied by the induced-drag factor [-]."""
        return 1.0 / (math.pi * self.aspect_ratio * self.K_induced)

    def summary(self) -> str:
        """Plain-text summary of the aircraft (mass, geometry, polar, engines)."""
        ixx, iyy, izz, ixz = self.inertia_kgm2
        eng = self.engines[0]
        lines = [
            f"{self.title}  [{self.name}]",
            f"  mass {self.mass_kg:.1f} kg (weight {self.weight_N:.0f} N); "
            f"S {self.S_m2:g} m^2, c {self.c_m:g} m, b {self.b_m:g} m",
            f"  inertia Ixx {ixx:.0f}, Iyy {iyy:.0f}, Izz {izz:.0f}, Ixz {ixz:.0f} kg m^2",
            f"  lift slope {self.CLa:.3f} /rad, zero-lift alpha {math.degrees(self.alpha0_rad):.2f}"
            f" deg; CD0 {self.CD0:.4f}, e {self.oswald_e:.3f}",
            f"  {len(self.engines)} engines, {eng.thrust_sl_static_N:.0f} N static each"
            " (sea level)",
            f"  derivative data: {self.convention} convention; stall tables: "
            f"{self.stall_tables if isinstance(self.stall_tables, str) else 'own'}",
        ]
        return "\n".join(lines)


def _data_dir() -> Path:
    return Path(str(resources.files("casice") / "data" / "aircraft"))


def available_aircraft() -> list[str]:
    """Names of the aircraft shipped with casice."""
    return sorted(p.stem for p in _data_dir().glob("*.toml"))


def load_aircraft(name_or_path: str | Path = "citation2") -> Aircraft:
    """Load and validate an aircraft file.

    Parameters
    ----------
    name_or_path
        A shipped aircraft name (see :func:`available_aircraft`) or the path of a TOML file in
        the casice aircraft format (docs/aircraft-format.md).

    Returns
    -------
    Aircraft
        Validated data, converted once to SI and the internal derivative convention.

    Raises
    ------
    AircraftDataError
        Unknown name (the message lists the available ones), unreadable file (missing, a
        directory, not UTF-8, empty, not TOML), unknown table or key (with a suggestion),
        missing key, non-numeric value, a value outside :data:`RANGES` or a failed
        :data:`DERIVED_CHECKS` check; one line naming the file, the key and the value.
    """
    path = locate(name_or_path, _data_dir(), "aircraft", AircraftDataError)
    return _parse(str(path), read_toml(path, AircraftDataError))


def _parse(path: str, data: dict[str, Any]) -> Aircraft:
    R = RANGES
    top = Table(data, path, "", AircraftDataError)
    top.only(_TOP_KEYS)
    fmt = top.num("format")
    if fmt != 1:
        raise top.fail_value("format", "1 (the only aircraft format version)")
    meta = top.sub("meta")
    meta.only(_META_KEYS)
    conv = meta.text("derivative_convention", choices=("tudelft", "us"))
    ail = meta.text("aileron_convention", choices=("right_te_down", "right_te_up"))
    stall_sel = meta.text("stall_tables", "none", choices=("icing", "none", "own"))
    name = meta.text("name")
    title = meta.text("title", name)
    description = meta.text("description", "")
    srcs = top.strings("sources")

    # --- geometry, mass and inertia -----------------------------------------------------------
    geo = top.sub("geometry")
    geo.only(("S_m2", "c_m", "b_m"))
    S = geo.num("S_m2", R["geometry.S_m2"])
    c = geo.num("c_m", R["geometry.c_m"])
    b = geo.num("b_m", R["geometry.b_m"])
    A = b**2 / S
    geo.check(1.0 <= A <= 40.0, "b_m", f"and geometry.S_m2 give an aspect ratio b^2/S = {A:.4g}, "
                                       "outside [1, 40] (Concorde 1.6, sailplanes ~40)")
    mass = top.sub("mass")
    mass.only(("mass_kg", "weight_N", *_KRADII, *_INERTIAS, "inertia_axes", "inertia_alpha_deg"))
    mass.exclusive("mass_kg", "weight_N")
    if mass.has("mass_kg"):
        m = mass.num("mass_kg", R["mass.mass_kg"])
    else:
        m = mass.num("weight_N", R["mass.weight_N"], why_missing="or give mass.mass_kg") / G0
    radii = [k for k in _KRADII if mass.has(k)]
    inert = [k for k in _INERTIAS if mass.has(k)]
    if radii and inert:
        raise mass.fail(inert[0], f"and 'mass.{radii[0]}' are both given; give the radii of "
                                  "gyration KX2, KY2, KZ2, KXZ or the inertias Ixx_kgm2, "
                                  "Iyy_kgm2, Izz_kgm2, Ixz_kgm2")
    if radii or not inert:
        ixx = mass.num("KX2", R["mass.KX2"]) * m * b**2
        iyy = mass.num("KY2", R["mass.KY2"]) * m * c**2
        izz = mass.num("KZ2", R["mass.KZ2"]) * m * b**2
        ixz = mass.num("KXZ", R["mass.KXZ"]) * m * b**2
    else:
        ixx = mass.num("Ixx_kgm2", R["mass.Ixx_kgm2"])
        iyy = mass.num("Iyy_kgm2", R["mass.Iyy_kgm2"])
        izz = mass.num("Izz_kgm2", R["mass.Izz_kgm2"])
        ixz = mass.num("Ixz_kgm2", R["mass.Ixz_kgm2"])
    if mass.text("inertia_axes", "body", ("body", "stability")) == "stability":
        # Stability-axis values (the TU Delft lecture notes' asymmetric equations use K_X^2,
        # K_Z^2, K_XZ in stability axes) at the reference angle of attack: rotate to body axes,
        # I_b = R^T I_s R with x_s = cos(a) x_b + sin(a) z_b (Etkin & Reid, Dynamics of Flight,
        # 3rd ed., §4.7: the inertia transformation between body and stability axes).
        a = math.radians(mass.num("inertia_alpha_deg", R["mass.inertia_alpha_deg"]))
        rot = np.array([[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0],
                        [-math.sin(a), 0.0, math.cos(a)]])
        i_b = rot.T @ np.array([[ixx, 0, -ixz], [0, iyy, 0], [-ixz, 0, izz]]) @ rot
        ixx, iyy, izz, ixz = (float(i_b[0, 0]), float(i_b[1, 1]), float(i_b[2, 2]),
                              float(-i_b[0, 2]))
    elif mass.has("inertia_alpha_deg"):
        raise mass.fail("inertia_alpha_deg", "is only used with inertia_axes = \"stability\"")
    # [[Ixx, 0, -Ixz], [0, Iyy, 0], [-Ixz, 0, Izz]] is positive definite exactly when its
    # diagonal is positive (the ranges ensure it) and Ixx Izz > Ixz^2.
    if not ixx * izz > ixz**2:
        raise AircraftDataError(
            f"{path}: table [mass] inertia matrix is not positive definite: Ixx Izz must exceed "
            f"Ixz^2 (Ixx {ixx:.4g}, Izz {izz:.4g}, Ixz {ixz:.4g} kg m^2)"
        )

    # --- reference condition ----------------------------------------------------------------
    refr = top.sub("reference", required=False)
    refr.only(_REFERENCE_KEYS)
    reference = {k: refr.num(k, R[f"reference.{k}"]) for k in _REFERENCE_KEYS if refr.has(k)}

    # --- derivatives, converted to the internal convention ---------------------------------
    der = top.sub("derivatives")
    allowed = sorted(_TUDELFT_KEYS if conv == "tudelft" else _US_KEYS)
    der.only(allowed, what=f"is not a {conv}-convention derivative name")
    raw = {k: der.num(k, R["derivatives.<name>"]) for k in der}
    lift = top.sub("lift", required=False)
    lift.only(("CLa", "alpha0_rad", "CL0"))
    lift.exclusive("alpha0_rad", "CL0")
    drag = top.sub("drag", required=False)
    drag.only(("CD0", "e"))
    if drag.has("e") and not drag.has("CD0"):
        raise drag.missing("CD0", "drag.e is given: give both CD0 and e, or neither to derive "
                                  "the polar")
    CL_ref = reference.get("CL")

    def need_ref(what: str, key: str) -> float:
        if key not in reference:
            raise refr.missing(key, f"needed for {what}")
        return reference[key]

    def derived(value: float, key: str, what: str, via: Table, via_key: str) -> float:
        if not R[key].contains(value):
            raise via.fail(via_key, f"gives a derived {what} = {value:.4g}, outside "
                                    f"{R[key].text()} (the range of '{key}')")
        return value

    d = dict.fromkeys(INTERNAL_DERIVATIVES, 0.0)
    if conv == "tudelft":
        # Stability-axis X/Z forces with rates per c/V: L = -Z, D = -X at the reference.
        if drag.has("CD0"):
            CD_ref = None
        elif "CXu" in raw:
            CD_ref = derived(-raw["CXu"] / 2.0, "reference.CD", "CD_ref = -CXu/2", der, "CXu")
        else:
            CD_ref = reference.get("CD")
        if lift.has("CLa"):
            CLa = lift.num("CLa", R["lift.CLa"])
        else:
            if "CZa" not in raw:
                raise der.missing("CZa", "or give lift.CLa")
            if CD_ref is None:
                raise der.missing("CXu", "or reference.CD: needed to convert CZa")
            CLa = derived(-raw["CZa"] - CD_ref, "lift.CLa", "CLa = -CZa - CD_ref", der, "CZa")
        d["CLadot"] = -2.0 * raw.get("CZadot", 0.0)
        d["CLq"] = -2.0 * raw.get("CZq", 0.0)
        d["CLde"] = -raw.get("CZde", 0.0)
        d["CDadot"] = -2.0 * raw.get("CXadot", 0.0)
        d["CDq"] = -2.0 * raw.get("CXq", 0.0)
        d["CDde"] = -raw.get("CXde", 0.0)
        if "CZu" in raw:
            d["CLu"] = -raw["CZu"] - 2.0 * need_ref("converting CZu", "CL")
        if "CXu" in raw and CD_ref is not None:
            d["CDu"] = -raw["CXu"] - 2.0 * CD_ref
        d["Cmu"] = raw.get("Cmu", 0.0)
        for k in ("Cm0", "Cma", "Cmde", "CYb", "CYp", "CYr", "CYda", "CYdr", "Clb", "Clp", "Clr",
                  "Clda", "Cldr", "Cnb", "Cnp", "Cnr", "Cnda", "Cndr"):
            d[k] = raw.get(k, 0.0)
        d["Cmq"] = 2.0 * raw.get("Cmq", 0.0)
        d["Cmadot"] = 2.0 * raw.get("Cmadot", 0.0)
        d["CYbdot"] = 2.0 * raw.get("CYbdot", 0.0)
        d["Cnbdot"] = 2.0 * raw.get("Cnbdot", 0.0)
        CDa = (CL_ref - raw["CXa"]) if ("CXa" in raw and CL_ref is not None) else None
    else:
        CD_ref = reference.get("CD")
        if lift.has("CLa"):
            CLa = lift.num("CLa", R["lift.CLa"])
        else:
            if "CLa" not in raw:
                raise der.missing("CLa", "or give lift.CLa")
            CLa = der.num("CLa", R["lift.CLa"])
        for k in INTERNAL_DERIVATIVES:
            d[k] = raw.get(k, 0.0)
        CDa = raw.get("CDa")
    if ail == "right_te_down":
        for k in _AILERON_DERIVS:
            d[k] = -d[k]

    # --- lift curve ---------------------------------------------------------------------------
    if lift.has("alpha0_rad"):
        alpha0 = lift.num("alpha0_rad", R["lift.alpha0_rad"])
    elif lift.has("CL0"):
        alpha0 = derived(-lift.num("CL0", R["lift.CL0"]) / CLa, "lift.alpha0_rad",
                         "alpha0 = -CL0/CLa", lift, "CL0")
    elif conv == "us" and "CL0" in raw:
        alpha0 = derived(-der.num("CL0", R["lift.CL0"]) / CLa, "lift.alpha0_rad",
                         "alpha0 = -CL0/CLa", der, "CL0")
    else:
        CL = need_ref("the zero-lift angle", "CL")
        alpha0 = derived(reference.get("alpha_rad", 0.0) - CL / CLa, "lift.alpha0_rad",
                         "alpha0 = alpha_ref - CL/CLa", refr, "CL")

    # --- drag polar ---------------------------------------------------------------------------
    if drag.has("CD0"):
        CD0 = drag.num("CD0", R["drag.CD0"])
        e = drag.num("e", R["drag.e"])
        K = 1.0 / (math.pi * A * e)
    else:
        if CDa is None:
            raise AircraftDataError(
                f"{path}: table [drag] with CD0 and e is missing, and the polar cannot be derived "
                "(needs reference.CL and CXa or CDa)"
            )
        CL = need_ref("deriving the polar", "CL")
        if CD_ref is None:
            CD_ref = need_ref("deriving the polar", "CD")
        K = CDa / (2.0 * CL * CLa)
        CD0 = CD_ref - K * CL**2
        if K <= 0 or CD0 <= 0:
            raise AircraftDataError(
                f"{path}: derived polar is non-physical (CD0 {CD0:.4g}, K {K:.4g}); "
                "give [drag] CD0, e"
            )
        derived(CD0, "drag.CD0", "CD0 = CD_ref - K CL^2", refr, "CL")
        derived(1.0 / (math.pi * A * K), "drag.e", "Oswald factor e = 1/(pi A K)", refr, "CL")

    # --- engines --------------------------------------------------------------------------
    eng = top.sub("engines")
    eng.only(("count", "thrust_sl_static_N", "lapse_sigma_exponent", "lapse_mach", "y_m", "z_m"))
    n = eng.num("count", integer=True)
    if n != 2:
        raise eng.fail("count", f"must be 2 (casice models twin-engine aircraft), got {n:g}")
    n = 2
    T = eng.num("thrust_sl_static_N", R["engines.thrust_sl_static_N"])
    tw = n * T / (m * G0)
    eng.check(0.05 <= tw <= 1.5, "thrust_sl_static_N",
              f"= {T:g} N gives a static thrust-to-weight ratio {n} T/(m g0) = {tw:.3g}, "
              "outside [0.05, 1.5]")
    ys = eng.nums("y_m", R["engines.y_m[i]"], (0.0,) * n, length=n)
    for i, y in enumerate(ys):
        eng.check(abs(y) <= b / 2, f"y_m[{i}]", f"= {y:g} m lies outside the half span "
                                                f"b/2 = {b / 2:g} m")
    eng.check(ys[0] <= ys[1], "y_m", f"must be [left, right] with left <= right, got "
                                     f"[{ys[0]:g}, {ys[1]:g}]")
    lm = eng.nums("lapse_mach", R["engines.lapse_mach[i]"], (0.0, 0.0), length=2)
    a1, a2 = lm
    # minimum of 1 + a1 M + a2 M^2 over M in [0, 1]: the ends or the vertex
    cands = [0.0, 1.0] + ([-a1 / (2 * a2)] if a2 > 0 and 0 < -a1 / (2 * a2) < 1 else [])
    worst = min(cands, key=lambda M: 1 + a1 * M + a2 * M * M)
    eng.check(1 + a1 * worst + a2 * worst**2 > 0, "lapse_mach",
              f"= [{a1:g}, {a2:g}] makes the thrust factor 1 + a1 M + a2 M^2 = "
              f"{1 + a1 * worst + a2 * worst**2:.3g} <= 0 at Mach {worst:.3g}")
    sig = eng.num("lapse_sigma_exponent", R["engines.lapse_sigma_exponent"], 1.0)
    z = eng.num("z_m", R["engines.z_m"], 0.0)
    engines = tuple(Engine(thrust_sl_static_N=T, lapse_sigma_exponent=sig,
                           lapse_mach=(a1, a2), y_m=y, z_m=z) for y in ys)

    # --- limits -------------------------------------------------------------------------------
    lim = top.sub("limits")
    lim.only(("elevator_deg", "aileron_deg", "rudder_deg", "throttle"))
    limits: dict[str, tuple[float, float]] = {}
    for surf in ("elevator", "aileron", "rudder"):
        key = f"{surf}_deg"
        lo, hi = lim.pair(key, R[f"limits.{key}[i]"])
        lim.check(lo <= 0.0 <= hi, key, f"must contain 0 (the neutral position), got "
                                        f"[{lo:g}, {hi:g}]")
        limits[surf] = (math.radians(lo), math.radians(hi))
    limits["throttle"] = lim.pair("throttle", R["limits.throttle[i]"], (0.0, 1.0))

    # --- stall tables ------------------------------------------------------------------------
    stall: str | dict[str, Any] = stall_sel
    if stall_sel == "own":
        stall = read_stall_tables(top.sub("stall"))
    elif top.has("stall"):
        raise top.fail("stall", f"is given but meta.stall_tables = {stall_sel!r}; set "
                                "stall_tables = \"own\" to use it, or remove it")

    chk = top.sub("check_derivatives", required=False)
    chk.only(allowed, what=f"is not a {conv}-convention derivative name")
    check = {k: chk.num(k, R["check_derivatives.<name>"]) for k in chk}

    ice = top.sub("ice", required=False)
    ice.only(("chord_m", "thickness_ratio", "anti_ice_bleed"))
    ice_chord = ice.opt_num("chord_m", R["ice.chord_m"])
    tc = ice.num("thickness_ratio", R["ice.thickness_ratio"], ICE_DEFAULTS["thickness_ratio"])
    bleed = ice.num("anti_ice_bleed", R["ice.anti_ice_bleed"], ICE_DEFAULTS["anti_ice_bleed"])

    return Aircraft(
        name=name,
        title=title,
        source_file=path,
        mass_kg=m,
        inertia_kgm2=(ixx, iyy, izz, ixz),
        S_m2=S,
        c_m=c,
        b_m=b,
        CLa=CLa,
        alpha0_rad=alpha0,
        CD0=CD0,
        K_induced=K,
        derivatives=d,
        engines=engines,
        limits=limits,
        reference=reference,
        stall_tables=stall,
        sources=srcs,
        check_derivatives=check,
        convention=conv,
        description=description,
        ice_chord_m=ice_chord,
        thickness_ratio=tc,
        anti_ice_bleed=bleed,
    )
