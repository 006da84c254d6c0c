"""Modes from eigenvalues and eigenvectors, and grading against MIL-F-8785C."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np

from .criteria import load_criteria

__all__ = ["BOUNDARY_RTOL", "CATEGORIES", "CLASSES", "FLIGHT_PHASES", "MODE_NAMES", "Bound",
           "DutchRollDampingMin", "Grading", "LevelLimits", "Mode", "Requirement", "cap",
           "dutch_roll_zeta_min", "dutch_roll_zeta_wn_min", "grade", "lateral_modes",
           "level_limits", "levels_table", "longitudinal_modes", "n_alpha_g_per_rad"]

CLASSES: tuple[str, ...] = ("I", "II-L", "II-C", "III", "IV")
CATEGORIES: tuple[str, ...] = ("A", "B", "C")
MODE_NAMES: tuple[str, ...] = ("short_period", "phugoid", "dutch_roll", "roll", "spiral",
                               "roll_spiral")
_LEVELS: tuple[int, ...] = (1, 2, 3)
_LN2 = math.log(2.0)
_INF = math.inf
#: Relative tolerance of every comparison of a value with a MIL-F-8785C limit [-]. A value
#: within this fraction of a limit counts as on it, and limits are inclusive, so it meets it.
#: It protects a value that equals the limit in exact arithmetic but comes back through
#: floating point a hair on the wrong side (zeta = 0.35 rebuilt from its own eigenvalue is
#: 0.34999999999999992) from being graded a Level worse. 1e-9 is far above double rounding
#: (~1e-16) and the eigen-solver error of the 4x4 systems (~1e-13 relative) and far below any
#: difference that matters in a modal parameter. A zero limit (phugoid zeta >= 0 at Level 2,
#: Dutch roll zeta >= 0 at Level 3) has no relative scale and is compared exactly.
BOUNDARY_RTOL: float = 1e-9
#: Identification threshold: the short period must have an alpha share above it, the phugoid below.
_ALPHA_SHARE = 0.5


@dataclass(frozen=True)
class Mode:
    """One eigenmotion and its modal parameters.

    Attributes
    ----------
    name : str
        One of :data:`MODE_NAMES` ("roll_spiral" = coupled roll-spiral oscillation).
    eigenvalues : tuple of complex
        Roots [1/s]: a conjugate pair (Im > 0 first), one real root, or two real roots (least
        stable first) where a pair was expected.
    kind : str
        "oscillatory" or "real".
    wn_rad_s, zeta : float or None
        |lambda| [rad/s] and -sigma/wn [-]. Two real roots: equivalent second-order values
        sqrt(l1 l2) and -(l1 + l2)/(2 wn) (None if l1 l2 <= 0). One real root: None.
    period_s : float or None
        Damped period 2 pi/omega_d [s]; None for real roots.
    t_half_s, t_double_s : float or None
        ln2/(-sigma) if the (least stable) root converges, ln2/sigma if it diverges [s]; else None.
    tau_s : float or None
        -1/lambda [s] of a single real root, SIGNED (negative = divergent; use ``t_double_s``
        for divergence). None for oscillatory modes and two real roots.
    identified : bool
        False when the eigenvector structure did not match the expected mode.
    note : str
        What was found when identification was doubtful (else "").
    phi_beta : float or None
        Dutch roll: eigenvector |phi/beta| [-]; :func:`grade` applies the
        wn_d^2 |phi/beta| rule with it unless its ``phi_beta`` argument overrides it.
    """

    name: str
    eigenvalues: tuple[complex, ...]
    kind: str
    wn_rad_s: float | None
    zeta: float | None
    period_s: float | None
    t_half_s: float | None
    t_double_s: float | None
    tau_s: float | None
    identified: bool = True
    note: str = ""
    phi_beta: float | None = None

    @classmethod
    def from_eigenvalues(cls, name: str, eigenvalues: Sequence[complex], identified: bool = True,
                         note: str = "", phi_beta: float | None = None) -> Mode:
        """Build a mode from one complex root (conjugate implied), a pair, or real root(s).

        Parameters
        ----------
        name : str
            One of :data:`MODE_NAMES`.
        eigenvalues : sequence of complex
            One or two roots [1/s].
        identified, note, phi_beta
            Stored as given.
        """
        if name not in MODE_NAMES:
            raise ValueError(f"unknown mode name {name!r}; valid: {', '.join(MODE_NAMES)}")
        lams = [complex(x) for x in eigenvalues]
        if not 1 <= len(lams) <= 2 or not all(map(np.isfinite, lams)):
            raise ValueError(f"eigenvalues {eigenvalues!r}: give one or two finite roots")
        tol = 1e-9 * max(1.0, max(abs(x) for x in lams))
        if any(abs(x.imag) > tol for x in lams):
            lam = max(lams, key=lambda x: x.imag)
            if len(lams) == 2 and abs(lams[0] - lams[1].conjugate()) > tol:
                raise ValueError(f"eigenvalues {eigenvalues!r} are not a conjugate pair")
            sig, wd, wn = lam.real, abs(lam.imag), abs(lam)
            return cls(name, (complex(sig, wd), complex(sig, -wd)), "oscillatory", wn, -sig / wn,
                       2.0 * math.pi / wd, _LN2 / -sig if sig < 0 else None,
                       _LN2 / sig if sig > 0 else None, None, identified, note, phi_beta)
        roots = sorted((x.real for x in lams), reverse=True)
        lead, wn, zeta, tau = roots[0], None, None, None
        if len(roots) == 1:
            tau = -1.0 / lead if lead != 0 else None
        elif roots[0] * roots[1] > 0:
            wn = math.sqrt(roots[0] * roots[1])
            zeta = -(roots[0] + roots[1]) / (2.0 * wn)
        return cls(name, tuple(complex(r) for r in roots), "real", wn, zeta, None,
                   _LN2 / -lead if lead < 0 else None, _LN2 / lead if lead > 0 else None,
                   tau, identified, note, phi_beta)


# --------------------------------------------------------------------------- identification
def _eig(A: Any) -> tuple[list[tuple[complex, np.ndarray]], list[tuple[complex, np.ndarray]]]:
    """Eigen-decompose a real 4x4 matrix: complex pairs (Im > 0 member) and real roots."""
    a = np.asarray(A)
    if a.shape != (4, 4):
        raise ValueError(f"A has shape {a.shape}; expected (4, 4)")
    if np.iscomplexobj(a) or not np.all(np.isfinite(a)):
        raise ValueError("A must be a real, finite 4x4 matrix")
    lam, vec = np.linalg.eig(a.astype(float))
    tol = 1e-9 * max(1.0, float(np.max(np.abs(lam))))
    pairs = [(complex(lam[i]), vec[:, i]) for i in range(4) if lam[i].imag > tol]
    reals = [(complex(lam[i].real), vec[:, i].real) for i in range(4) if abs(lam[i].imag) <= tol]
    return pairs, reals


def _fmt_roots(roots: Sequence[complex]) -> str:
    return ", ".join(f"{r.real:.4g} +/- {r.imag:.4g}j" if r.imag else f"{r.real:+.4g}"
                     for r in roots if r.imag >= 0) + " /s"


def longitudinal_modes(A: Any, V_ref_m_s: float = 100.0) -> dict[str, Mode]:
    """Short period and phugoid of a longitudinal 4x4 system, identified by eigenvector.

    Each eigenvector (V, alpha, q, theta) is scaled to (V/V_ref, alpha, q, theta), so a speed
    change of V_ref [m/s] weighs like 1 rad; its alpha share s = |alpha|/(|alpha| + |V|/V_ref)
    decides (eigenvalues are never sorted). Short period = the complex pair with the largest s
    (alpha/q motion at almost constant speed); phugoid = the other pair (V/theta motion, small
    alpha). Both are ``identified=False`` unless s_sp > 0.5 > s_ph. With one pair and two real
    roots the pair goes where its s points; the two real roots are the other mode, with a note
    and their equivalent wn/zeta when l1 l2 > 0 (``grade`` grades an overdamped or divergent
    short period and a phugoid split into real roots). Four real roots: the two with the
    largest s are the short period.

    Parameters
    ----------
    A : array_like, shape (4, 4)
        State matrix [1/s], states (V [m/s], alpha [rad], q [rad/s], theta [rad]).
    V_ref_m_s : float
        Reference speed normalising the V component [m/s].

    Returns
    -------
    dict
        ``{"short_period": Mode, "phugoid": Mode}``.
    """
    if not V_ref_m_s > 0:
        raise ValueError(f"V_ref_m_s = {V_ref_m_s!r}; must be > 0")
    pairs, reals = _eig(A)
    scale = np.array([1.0 / V_ref_m_s, 1.0, 1.0, 1.0])

    def share(v: np.ndarray) -> float:
        w = np.abs(scale * v)
        return float(w[1] / (w[1] + w[0])) if w[1] + w[0] > 0 else 0.0

    if len(pairs) == 2:
        (sp, v_sp), (ph, v_ph) = sorted(pairs, key=lambda u: -share(u[1]))
        s_sp, s_ph = share(v_sp), share(v_ph)
        ok = s_sp > _ALPHA_SHARE > s_ph
        note = "" if ok else (f"ambiguous: alpha shares {s_sp:.2f} (short period) and "
                              f"{s_ph:.2f} (phugoid) do not separate at {_ALPHA_SHARE}")
        return {"short_period": Mode.from_eigenvalues("short_period", (sp,), ok, note),
                "phugoid": Mode.from_eigenvalues("phugoid", (ph,), ok, note)}
    rr = [lam for lam, _ in sorted(reals, key=lambda u: -share(u[1]))]
    if not pairs:
        sp_roots, ph_roots = rr[:2], rr[2:]
    elif share(pairs[0][1]) >= share(reals[0][1]) and share(pairs[0][1]) >= share(reals[1][1]):
        sp_roots, ph_roots = [pairs[0][0]], rr
    else:
        sp_roots, ph_roots = rr, [pairs[0][0]]
    sp_note = ph_note = ""
    if len(sp_roots) == 2:
        kind = ("divergent: aperiodic pitch divergence"
                if max(r.real for r in sp_roots) > 0 else "overdamped")
        sp_note = (f"short period: two real roots {_fmt_roots(sorted(sp_roots, key=abs))} "
                   f"({kind}); wn and zeta are the equivalent second-order values")
    if len(ph_roots) == 2:
        ph_note = (f"phugoid: two real roots {_fmt_roots(sorted(ph_roots, key=lambda z: z.real))}"
                   " instead of a complex pair")
    return {"short_period": Mode.from_eigenvalues("short_period", sp_roots, True, sp_note),
            "phugoid": Mode.from_eigenvalues("phugoid", ph_roots, True, ph_note)}


def lateral_modes(A: Any) -> dict[str, Mode]:
    """Dutch roll, roll and spiral of a lateral 4x4 system, identified by eigenvector.

    The states (angles, rates) are used unscaled. With w = |eigenvector| = (beta, p, r, phi),
    the sideslip share is b = w_beta/(w_beta + w_phi). Dutch roll = the complex pair with the
    largest b (beta/r motion); roll = the real root with the largest |p/phi| (fast, rate
    dominated); spiral = the other real root (bank dominated, small beta). Doubt flags
    (``identified=False``): a Dutch-roll pair with a smaller b than both real roots; a spiral
    root with |beta| > |phi|. Two complex pairs: the one with the smaller b is the coupled
    roll-spiral oscillation, returned as "roll_spiral" (``identified=False``, wn/zeta kept; no
    "roll"/"spiral" entries; ``grade`` grades it by 3.3.1.4). Four real roots: the two with
    the largest b are the Dutch roll, with a note and its equivalent wn/zeta when l1 l2 > 0
    (``grade`` grades them by Table VI, a divergent root as Level 4).

    Parameters
    ----------
    A : array_like, shape (4, 4)
        State matrix [1/s], states (beta [rad], p [rad/s], r [rad/s], phi [rad]).

    Returns
    -------
    dict
        Keys "dutch_roll", "roll", "spiral" (or "dutch_roll", "roll_spiral").
    """
    pairs, reals = _eig(A)

    def bshare(v: np.ndarray) -> float:
        w = np.abs(v)
        return float(w[0] / (w[0] + w[3])) if w[0] + w[3] > 0 else 0.0

    def phi_beta(v: np.ndarray) -> float | None:
        return float(abs(v[3]) / abs(v[0])) if abs(v[0]) > 0 else None

    out: dict[str, Mode] = {}
    if len(pairs) == 2:
        (dr, vd), (rs, _) = sorted(pairs, key=lambda u: -bshare(u[1]))
        out["dutch_roll"] = Mode.from_eigenvalues("dutch_roll", (dr,), phi_beta=phi_beta(vd))
        out["roll_spiral"] = Mode.from_eigenvalues(
            "roll_spiral", (rs,), False, f"roll and spiral: coupled roll-spiral oscillation "
            f"{_fmt_roots((rs,))} instead of two real roots")
        return out
    if pairs:
        (dr, vd), rest = pairs[0], reals
        ok = bshare(vd) >= min(bshare(v) for _, v in reals)
        note = "" if ok else (f"dutch roll: complex pair has sideslip share {bshare(vd):.2f}, "
                              "less than both real roots")
        out["dutch_roll"] = Mode.from_eigenvalues("dutch_roll", (dr,), ok, note, phi_beta(vd))
    else:
        by_b = sorted(reals, key=lambda u: -bshare(u[1]))
        roots, rest = [lam for lam, _ in by_b[:2]], by_b[2:]
        out["dutch_roll"] = Mode.from_eigenvalues("dutch_roll", roots, True, f"dutch roll: two "
                                                  f"real roots {_fmt_roots(roots)} instead of a "
                                                  "complex pair")

    def p_phi(v: np.ndarray) -> float:
        return float(abs(v[1]) / abs(v[3])) if abs(v[3]) > 0 else _INF

    (lr, _), (ls, vs) = sorted(rest, key=lambda u: -p_phi(u[1]))
    out["roll"] = Mode.from_eigenvalues("roll", (lr,))
    ok = bool(abs(vs[0]) <= abs(vs[3]))
    note = "" if ok else f"spiral: real root {ls.real:+.4g} /s is sideslip dominated"
    out["spiral"] = Mode.from_eigenvalues("spiral", (ls,), ok, note)
    return out


# --------------------------------------------------------------------------- short-period helpers
def n_alpha_g_per_rad(qbar_Pa: float, S_m2: float, CL_alpha_per_rad: float,
                      weight_N: float) -> float:
    """Normal-load-factor sensitivity n/alpha = qbar S CL_alpha / W [g/rad].

    Parameters
    ----------
    qbar_Pa : float
        Dynamic pressure [Pa].
    S_m2 : float
        Wing reference area [m^2].
    CL_alpha_per_rad : float
        Lift-curve slope [1/rad].
    weight_N : float
        Weight [N].
    """
    for name, val in (("qbar_Pa", qbar_Pa), ("S_m2", S_m2),
                      ("CL_alpha_per_rad", CL_alpha_per_rad), ("weight_N", weight_N)):
        if not (math.isfinite(val) and val > 0):
            raise ValueError(f"{name} = {val!r}; must be finite and > 0")
    return qbar_Pa * S_m2 * CL_alpha_per_rad / weight_N


def cap(wn_sp: float, n_alpha: float) -> float:
    """Control anticipation parameter CAP = wn_sp^2 / (n/alpha) [(rad/s)^2/(g/rad)].

    Parameters
    ----------
    wn_sp : float
        Short-period natural frequency [rad/s].
    n_alpha : float
        Load-factor sensitivity [g/rad].
    """
    if not (math.isfinite(wn_sp) and wn_sp >= 0):
        raise ValueError(f"wn_sp = {wn_sp!r}; must be finite and >= 0")
    if not (math.isfinite(n_alpha) and n_alpha > 0):
        raise ValueError(f"n_alpha = {n_alpha!r}; must be finite and > 0")
    return wn_sp**2 / n_alpha


# --------------------------------------------------------------------------- criteria data
@cache
def _criteria() -> dict[str, Any]:
    """The packaged MIL-F-8785C rule tables (never read from outside the package), validated
    by the same reader as every other data file (:func:`casice.hq.criteria.load_criteria`)."""
    return load_criteria()


#: Flight Phase code -> Category, MIL-F-8785C 1.4 (pp.2-3): e.g. "CO" (air-to-air combat) and
#: "GA" (ground attack) -> "A", "CR" (cruise) -> "B", "PA" (approach) -> "C".
FLIGHT_PHASES: Mapping[str, str] = MappingProxyType(
    {phase: cat for cat in CATEGORIES for phase in _criteria()["flight_phases"][cat]})

#: MIL-F-8785C paragraph of each requirement group (``LevelLimits.sources`` keys).
_CLAUSES: dict[str, str] = {"sp_zeta": "3.2.2.1.2", "sp_cap": "3.2.2.1.1",
                            "sp_floor": "3.2.2.1.1", "speed": "3.2.1.1", "ph": "3.2.1.2",
                            "dr": "3.3.1.1", "roll": "3.3.1.2", "spiral": "3.3.1.3",
                            "roll_spiral": "3.3.1.4"}


def _rows(rows: list[dict], cls: str, cat: str, level: int | None = None,
          one: bool = False) -> list[dict]:
    """Rule rows for (class, category[, level]), phase-specific rows excluded."""
    found = [r for r in rows if cls in r["class"] and cat in r["category"]
             and "phases" not in r and (level is None or r.get("level") == level)]
    if one and len(found) != 1:
        raise RuntimeError(f"criteria file: {len(found)} rows for {cls}/{cat}/Level {level}")
    return found


def _one(rows: list[dict], cls: str, cat: str, level: int | None = None) -> dict:
    return _rows(rows, cls, cat, level, one=True)[0]


@cache
def _limits(cls: str, cat: str, level: int) -> dict[str, Any]:
    """Limits of one (class, category, level), keyed like the file's [[resolved]] grid.

    Sources are under key "_src" (requirement group -> paragraph and page). The public,
    typed view is :func:`level_limits`.
    """
    d, out, src = _criteria(), {}, {}
    sp = d["short_period"]

    def take(group: str, row: dict, prefix: str, keys: tuple[str, ...]) -> None:
        src[group] = row["source"]
        out.update({prefix + k: row[k] for k in keys if k in row})

    take("sp_zeta", _one(sp["damping"], cls, cat, level), "sp_", ("zeta_min", "zeta_max"))
    take("sp_cap", _one(sp["cap"], cls, cat, level), "sp_", ("cap_min", "cap_max"))
    for row in _rows(sp["floor"], cls, cat, level):
        take("sp_floor", row, "sp_", ("omega_min", "n_alpha_min"))
        out["sp_floor_exactness"] = row["exactness"]
    take("ph", _one(d["phugoid"], cls, cat, level), "ph_", ("zeta_min", "t2_min_s"))
    take("speed", _one(d["speed_stability"], cls, cat, level), "speed_",
         ("aperiodic_divergence_allowed", "t2_min_s"))
    row = _one(d["dutch_roll"], cls, cat, level)
    take("dr", row, "dr_", ("zeta_min", "zeta_omega_min", "omega_min"))
    if cls == "III" and row.get("omega_min_class_III_waivable"):
        out["dr_omega_min_waivable"] = True
    for row in d["dutch_roll"]:  # Class IV CO/GA row (level_limits applies it for CO and GA)
        if "phases" in row and cls in row["class"] and cat in row["category"] \
                and row["level"] == level:
            out["dr_co_ga_zeta_min"], out["dr_co_ga_omega_min"] = row["zeta_min"], row["omega_min"]
    row = _one(d["roll_mode"], cls, cat)
    take("roll", row, "", ())
    out["roll_tau_max"] = row[f"tau_max_level{level}"]
    row = _one(d["spiral"], cls, cat)
    take("spiral", row, "", ())
    out["spiral_t2_min"] = row[f"t2_min_level{level}"]
    rs = d["roll_spiral"]
    take("roll_spiral", rs, "", ())
    out["roll_spiral_permitted"] = cat in rs["permitted_categories"]
    if out["roll_spiral_permitted"]:
        out["roll_spiral_zeta_omega_min"] = rs[f"zeta_omega_min_level{level}"]
    out["response_delay_max"] = d["response_delay"][f"delay_max_level{level}"]
    out["_src"] = src
    return out


# --------------------------------------------------------------------------- public limits
class Bound(NamedTuple):
    """A closed interval of one parameter; None = no bound on that side.

    Attributes
    ----------
    minimum, maximum : float or None
        In the unit of the :class:`LevelLimits` field holding the bound.
    """

    minimum: float | None = None
    maximum: float | None = None


@dataclass(frozen=True)
class LevelLimits:
    """The MIL-F-8785C modal limits of one class, category (flight phase) and Level.

    A value meets a limit when it lies on the limit or on its good side (all limits
    inclusive, to :data:`BOUNDARY_RTOL`). None = no requirement of that kind at this Level.

    Attributes
    ----------
    aircraft_class, category : str
        One of :data:`CLASSES`, one of :data:`CATEGORIES`.
    level : int
        1, 2 or 3.
    flight_phase : str or None
        Flight Phase code (:data:`FLIGHT_PHASES`) the limits were selected for.
    sp_zeta : Bound
        Equivalent short-period damping ratio zeta_sp [-] (3.2.2.1.2, Table IV).
    sp_cap : Bound
        CAP = wn_sp^2/(n/alpha) [(rad/s)^2/(g/rad)] (3.2.2.1.1, Figures 1-3).
    sp_wn_min_rad_s, sp_n_alpha_min_g_per_rad : float or None
        Figure 1 and 3 floors of wn_sp [rad/s] and n/alpha [g/rad] (read off the figure where
        ``sp_floor_exactness`` is "figure_read").
    sp_floor_exactness : str or None
        "figure_read" or "printed" when a floor exists.
    aperiodic_divergence_allowed : bool
        3.2.1.1 (longitudinal static stability): False at Levels 1 and 2.
    aperiodic_t2_min_s : float or None
        3.2.1.1 Level 3: least time to double amplitude of an aperiodic divergence [s] (6).
    ph_zeta_min : float or None
        Phugoid damping ratio minimum [-] (3.2.1.2, Levels 1 and 2).
    ph_t2_min_s : float or None
        Phugoid least time to double amplitude [s] (3.2.1.2, Level 3: 55).
    dr_zeta_min : float
        Table VI minimum zeta_d [-] (3.3.1.1).
    dr_zeta_wn_min_rad_s : float or None
        Table VI minimum zeta_d*wn_d [rad/s]; None where the table has "-" (taken as 0).
    dr_wn_min_rad_s : float
        Table VI minimum wn_d [rad/s].
    dr_wn_min_waivable : bool
        Class III: wn_d minimum may be excepted, subject to approval.
    dr_flight_phase_row : tuple of str or None
        The phases of the phase-specific Table VI row applied (("CO", "GA") for Class IV,
        Category A, Level 1, CO or GA), else None.
    dr_phi_beta_trigger_rad2_s2 : float
        wn_d^2 |phi/beta|_d above which the zeta_d*wn_d minimum is raised [(rad/s)^2] (20).
    dr_phi_beta_increment_s_rad : float
        k of the raise Delta(zeta_d wn_d) = k (wn_d^2 |phi/beta|_d - 20) [s/rad].
    dr_zeta_cap : float or None
        Largest zeta_d ever required (Class III: 0.7), else None.
    roll_tau_max_s : float
        Largest roll-mode time constant [s] (3.3.1.2, Table VII).
    spiral_t2_min_s : float
        Least spiral time to double bank angle [s] (3.3.1.3, Table VIII).
    roll_spiral_permitted : bool
        Whether a coupled roll-spiral oscillation is permitted (3.3.1.4: Categories B, C).
    roll_spiral_zeta_wn_min_rad_s : float or None
        Least zeta_RS*wn_RS [rad/s] when permitted.
    response_delay_max_s : float
        Largest equivalent time delay [s] (3.5.3, Table XIV; not graded by :func:`grade`).
    sources : mapping of str to str
        Requirement group ("sp_zeta", "sp_cap", "sp_floor", "speed", "ph", "dr", "roll",
        "spiral", "roll_spiral") -> MIL-F-8785C paragraph, table or figure and page.
    """

    aircraft_class: str
    category: str
    level: int
    flight_phase: str | None
    sp_zeta: Bound
    sp_cap: Bound
    sp_wn_min_rad_s: float | None
    sp_n_alpha_min_g_per_rad: float | None
    sp_floor_exactness: str | None
    aperiodic_divergence_allowed: bool
    aperiodic_t2_min_s: float | None
    ph_zeta_min: float | None
    ph_t2_min_s: float | None
    dr_zeta_min: float
    dr_zeta_wn_min_rad_s: float | None
    dr_wn_min_rad_s: float
    dr_wn_min_waivable: bool
    dr_flight_phase_row: tuple[str, ...] | None
    dr_phi_beta_trigger_rad2_s2: float
    dr_phi_beta_increment_s_rad: float
    dr_zeta_cap: float | None
    roll_tau_max_s: float
    spiral_t2_min_s: float
    roll_spiral_permitted: bool
    roll_spiral_zeta_wn_min_rad_s: float | None
    response_delay_max_s: float
    sources: Mapping[str, str]


def _check_phase(aircraft_class: str, category: str, flight_phase: str | None) -> None:
    if aircraft_class not in CLASSES:
        raise ValueError(f"unknown aircraft class {aircraft_class!r}; valid: {', '.join(CLASSES)}")
    if category not in CATEGORIES:
        raise ValueError(f"unknown category {category!r}; valid: {', '.join(CATEGORIES)}")
    if flight_phase is None:
        return
    if flight_phase not in FLIGHT_PHASES:
        raise ValueError(f"unknown flight phase {flight_phase!r}; valid: "
                         f"{', '.join(FLIGHT_PHASES)} (MIL-F-8785C 1.4)")
    if FLIGHT_PHASES[flight_phase] != category:
        raise ValueError(f"flight phase {flight_phase} is Category {FLIGHT_PHASES[flight_phase]} "
                         f"(MIL-F-8785C 1.4), not Category {category}")


def level_limits(aircraft_class: str, category: str, level: int,
                 flight_phase: str | None = None) -> LevelLimits:
    """The MIL-F-8785C modal limits of one class, flight-phase category and Level.

    Parameters
    ----------
    aircraft_class : str
        One of :data:`CLASSES` (a business jet is "II-L").
    category : str
        One of :data:`CATEGORIES`.
    level : int
        1, 2 or 3.
    flight_phase : str, optional
        Flight Phase code of :data:`FLIGHT_PHASES`, in ``category``. "CO" and "GA" select the
        Class IV Category A Level 1 Dutch-roll row of Table VI (zeta_d >= 0.4, wn_d >= 1.0,
        no zeta_d*wn_d entry); no other phase changes a modal limit.

    Returns
    -------
    LevelLimits

    Raises
    ------
    ValueError
        Unknown class, category, Level or flight phase, or a phase outside the category.
    """
    _check_phase(aircraft_class, category, flight_phase)
    if level not in _LEVELS or isinstance(level, bool):
        raise ValueError(f"level {level!r}; valid: 1, 2, 3")
    return _level_limits(aircraft_class, category, int(level), flight_phase)


@cache
def _level_limits(cls: str, cat: str, level: int, phase: str | None) -> LevelLimits:
    d, rules = _limits(cls, cat, level), _criteria()["dutch_roll_rules"]
    dr_zeta, dr_zw, dr_wn, dr_row = (d["dr_zeta_min"], d.get("dr_zeta_omega_min"),
                                     d["dr_omega_min"], None)
    for row in _criteria()["dutch_roll"]:
        if phase in row.get("phases", ()) and cls in row["class"] and cat in row["category"] \
                and row["level"] == level:
            dr_zeta, dr_zw, dr_wn = row["zeta_min"], row.get("zeta_omega_min"), row["omega_min"]
            dr_row = tuple(row["phases"])
    allowed = bool(d["speed_aperiodic_divergence_allowed"])
    return LevelLimits(
        cls, cat, level, phase,
        sp_zeta=Bound(d["sp_zeta_min"], d.get("sp_zeta_max")),
        sp_cap=Bound(d["sp_cap_min"], d.get("sp_cap_max")),
        sp_wn_min_rad_s=d.get("sp_omega_min"), sp_n_alpha_min_g_per_rad=d.get("sp_n_alpha_min"),
        sp_floor_exactness=d.get("sp_floor_exactness"),
        aperiodic_divergence_allowed=allowed,
        aperiodic_t2_min_s=d.get("speed_t2_min_s") if allowed else None,
        ph_zeta_min=d.get("ph_zeta_min"), ph_t2_min_s=d.get("ph_t2_min_s"),
        dr_zeta_min=dr_zeta, dr_zeta_wn_min_rad_s=dr_zw, dr_wn_min_rad_s=dr_wn,
        dr_wn_min_waivable=bool(d.get("dr_omega_min_waivable", False)),
        dr_flight_phase_row=dr_row,
        dr_phi_beta_trigger_rad2_s2=float(rules["phi_beta_trigger"]),
        dr_phi_beta_increment_s_rad=float(rules[f"phi_beta_increment_level{level}"]),
        dr_zeta_cap=float(rules["class_III_zeta_cap"]) if cls == "III" else None,
        roll_tau_max_s=d["roll_tau_max"], spiral_t2_min_s=d["spiral_t2_min"],
        roll_spiral_permitted=bool(d["roll_spiral_permitted"]),
        roll_spiral_zeta_wn_min_rad_s=d.get("roll_spiral_zeta_omega_min"),
        response_delay_max_s=d["response_delay_max"],
        sources=MappingProxyType(dict(d["_src"])))


class DutchRollDampingMin(NamedTuple):
    """The governing minimum Dutch-roll damping ratio of one Level (3.3.1.1, Table VI notes).

    Attributes
    ----------
    zeta_min : float
        Required zeta_d [-]: the larger of the Table VI zeta_d and zeta_wn_min/wn_d, at most
        ``LevelLimits.dr_zeta_cap`` (Class III: 0.7).
    governed_by : str
        "zeta_min" (the Table VI zeta_d), "zeta_wn_min" (zeta_wn_min/wn_d) or "class_III_cap".
    zeta_wn_min_rad_s : float
        Minimum zeta_d*wn_d after the |phi/beta| raise [rad/s] (base 0 where Table VI has "-").
    phi_beta_term_rad2_s2 : float or None
        X = wn_d^2 |phi/beta|_d [(rad/s)^2]; None without |phi/beta|.
    raised : bool
        X > 20 (rad/s)^2 raised the zeta_d*wn_d minimum by k (X - 20).
    """

    zeta_min: float
    governed_by: str
    zeta_wn_min_rad_s: float
    phi_beta_term_rad2_s2: float | None
    raised: bool


def _check_dr_args(wn_rad_s: float, phi_beta: float | None) -> None:
    if not (math.isfinite(wn_rad_s) and wn_rad_s > 0):
        raise ValueError(f"wn_rad_s = {wn_rad_s!r}; must be finite and > 0 [rad/s]")
    if phi_beta is not None and not (math.isfinite(phi_beta) and phi_beta >= 0):
        raise ValueError(f"phi_beta = {phi_beta!r}; must be finite and >= 0")


def dutch_roll_zeta_wn_min(limits: LevelLimits, wn_rad_s: float,
                           phi_beta: float | None = None) -> float:
    """Minimum Dutch-roll zeta_d*wn_d of one Level with the |phi/beta| rule (3.3.1.1) [rad/s].

    Table VI's minimum (0 where it has "-"), raised by k (wn_d^2 |phi/beta|_d - 20) when
    wn_d^2 |phi/beta|_d > 20 (rad/s)^2, k = 0.014, 0.009, 0.005 s/rad at Levels 1, 2, 3.

    Parameters
    ----------
    limits : LevelLimits
        From :func:`level_limits`.
    wn_rad_s : float
        Dutch-roll natural frequency wn_d [rad/s].
    phi_beta : float, optional
        Dutch-roll |phi/beta|_d [-] (bank to sideslip amplitude ratio, 6.2.6); without it no
        raise is applied.

    Returns
    -------
    float
        [rad/s].
    """
    _check_dr_args(wn_rad_s, phi_beta)
    zw = limits.dr_zeta_wn_min_rad_s or 0.0
    if phi_beta is not None:
        x = wn_rad_s**2 * phi_beta
        if x > limits.dr_phi_beta_trigger_rad2_s2:
            zw += limits.dr_phi_beta_increment_s_rad * (x - limits.dr_phi_beta_trigger_rad2_s2)
    return zw


def dutch_roll_zeta_min(limits: LevelLimits, wn_rad_s: float,
                        phi_beta: float | None = None) -> DutchRollDampingMin:
    """Governing minimum Dutch-roll damping ratio of one Level (3.3.1.1, Table VI).

    "The governing damping requirement is that yielding the larger value of zeta_d, except
    that a zeta_d of 0.7 is the maximum required for Class III": max(min zeta_d,
    :func:`dutch_roll_zeta_wn_min` / wn_d), capped for Class III.

    Parameters
    ----------
    limits : LevelLimits
        From :func:`level_limits`.
    wn_rad_s : float
        Dutch-roll natural frequency wn_d [rad/s].
    phi_beta : float, optional
        Dutch-roll |phi/beta|_d [-].

    Returns
    -------
    DutchRollDampingMin
    """
    zw = dutch_roll_zeta_wn_min(limits, wn_rad_s, phi_beta)
    x = wn_rad_s**2 * phi_beta if phi_beta is not None else None
    if limits.dr_zeta_min >= zw / wn_rad_s:
        req, by = limits.dr_zeta_min, "zeta_min"
    else:
        req, by = zw / wn_rad_s, "zeta_wn_min"
    if limits.dr_zeta_cap is not None and req > limits.dr_zeta_cap:
        req, by = limits.dr_zeta_cap, "class_III_cap"
    return DutchRollDampingMin(req, by, zw, x,
                               x is not None and x > limits.dr_phi_beta_trigger_rad2_s2)


# --------------------------------------------------------------------------- grading
@dataclass(frozen=True)
class Requirement:
    """One graded (or skipped) requirement.

    Attributes
    ----------
    mode, quantity : str
        Mode name; "zeta", "cap", "wn", "n_alpha", "zeta_wn", "tau_s" or "t_double_s".
    value : float or None
        Value graded, in the quantity's unit ([-], (rad/s)^2/(g/rad), rad/s, g/rad, rad/s, s);
        ``inf`` = no divergence (or a divergent roll root); None when skipped.
    level : int or None
        1, 2, 3, or 4 (worse than Level 3); None when skipped or the mode was not identified.
    limit : float or None
        Bound that set the level: the tightest bound met at that level; at Level 4, the
        Level 3 bound violated (``inf`` where Level 3 allows no divergence at all).
    limit_text : str
        Plain words, e.g. "zeta_sp 0.25 >= 0.2 (Level 2 min, Category B); fails Level 1 min 0.3".
    source : str
        MIL-F-8785C paragraph, table or figure, page.
    note : str
        Why it was skipped, or what needs care.
    clause : str
        The MIL-F-8785C paragraph graded, e.g. "3.2.1.1" (longitudinal static stability).
    """

    mode: str
    quantity: str
    value: float | None
    level: int | None
    limit: float | None
    limit_text: str
    source: str
    note: str = ""
    clause: str = ""


@dataclass(frozen=True)
class Grading:
    """All requirements graded for one set of modes.

    Attributes
    ----------
    requirements : tuple of Requirement
        Every requirement, skipped ones included (level None).
    levels : dict of str to int
        Worst level per mode over its graded requirements (modes with none graded are absent,
        see :attr:`not_graded`).
    aircraft_class, category : str
        MIL-F-8785C class and flight-phase category.
    cooper_harper : dict of int to (float, float)
        Level -> Cooper-Harper range: the CONVENTIONAL mapping, MIL-F-8785C gives none.
    cooper_harper_note : str
        Says so.
    flight_phase : str or None
        Flight Phase code graded for (see :func:`level_limits`), if given.
    """

    requirements: tuple[Requirement, ...]
    levels: dict[str, int]
    aircraft_class: str
    category: str
    cooper_harper: dict[int, tuple[float, float]] = field(default_factory=dict)
    cooper_harper_note: str = "conventional mapping; MIL-F-8785C states no Cooper-Harper ratings"
    flight_phase: str | None = None

    @property
    def worst_level(self) -> int | None:
        """Worst level over all modes (None if nothing was graded)."""
        return max(self.levels.values()) if self.levels else None

    @property
    def not_graded(self) -> tuple[str, ...]:
        """Modes with requirement rows but none graded (e.g. not identified), in row order."""
        return tuple(dict.fromkeys(r.mode for r in self.requirements
                                   if r.mode not in self.levels))


def _f(x: float) -> str:
    return "inf" if x == _INF else f"{x:.4g}"


class _Check(NamedTuple):
    """One bound of one Level: ``value op bound`` must hold."""

    quantity: str
    symbol: str
    value: float
    op: str  # ">=" or "<="
    bound: float
    label: str


def _meets(value: float, op: str, bound: float) -> bool:
    """``value op bound`` to the relative tolerance :data:`BOUNDARY_RTOL` (limits inclusive)."""
    if math.isinf(value) or math.isinf(bound):
        return value >= bound if op == ">=" else value <= bound
    tol = BOUNDARY_RTOL * max(abs(value), abs(bound))
    return value >= bound - tol if op == ">=" else value <= bound + tol


def _passes(c: _Check) -> bool:
    return _meets(c.value, c.op, c.bound)


def _margin(c: _Check) -> float:
    """Distance of a met check from its bound (log ratio for positive numbers)."""
    if math.isinf(c.value) or math.isinf(c.bound):
        return 0.0 if c.value == c.bound else _INF
    if c.value > 0 and c.bound > 0:
        d = math.log(c.value / c.bound)
    else:
        d = c.value - c.bound
    return d if c.op == ">=" else -d


def _bound(c: _Check) -> str:
    return c.label if math.isinf(c.bound) else f"{c.label} {_f(c.bound)}"


def _evaluate(mode: str, checks: dict[int, list[_Check]], source: str, cat: str,
              note: str = "", clause: str = "") -> Requirement:
    """Level = first of 1, 2, 3 whose checks all pass (a level without checks passes), else 4."""
    failed: tuple[int, _Check] | None = None
    for lvl in _LEVELS:
        met = checks.get(lvl, [])
        bad = [c for c in met if not _passes(c)]
        if bad:
            failed = (lvl, bad[0])
            continue
        fails = "" if failed is None else f"fails Level {failed[0]} {_bound(failed[1])}"
        if not met:
            assert failed is not None
            c = failed[1]
            text = f"{c.symbol} {_f(c.value)} {fails}; Level {lvl} sets no limit (Category {cat})"
        else:
            c = min(met, key=_margin)
            text = (f"{c.symbol} {_f(c.value)} {c.op} {_f(c.bound)} (Level {lvl} {c.label}, "
                    f"Category {cat})")
            text += f"; {fails}" if fails else ""
        return Requirement(mode, c.quantity, c.value, lvl, c.bound, text, source, note, clause)
    assert failed is not None
    c = failed[1]
    if math.isinf(c.bound):
        text = f"{c.symbol} {_f(c.value)}: fails Level 3 {c.label} (Category {cat})"
    else:
        text = (f"{c.symbol} {_f(c.value)} {'<' if c.op == '>=' else '>'} {_f(c.bound)} "
                f"(Level 3 {c.label}, Category {cat})")
    return Requirement(mode, c.quantity, c.value, 4, c.bound, text, source, note, clause)


def _skip(mode: str, quantity: str, source: str, note: str, clause: str = "") -> Requirement:
    return Requirement(mode, quantity, None, None, None, f"not graded: {note}", source, note,
                       clause)


_Limits = dict[int, LevelLimits]


def _checks(lim: _Limits, get: Callable[[LevelLimits], Bound], quantity: str, sym: str,
            value: float) -> dict[int, list[_Check]]:
    """Checks from the bound ``get(limits)`` of each Level (min first, then max)."""
    out: dict[int, list[_Check]] = {}
    for lv, L in lim.items():
        b = get(L)
        out[lv] = ([_Check(quantity, sym, value, ">=", b.minimum, "min")]
                   if b.minimum is not None else [])
        if b.maximum is not None:
            out[lv].append(_Check(quantity, sym, value, "<=", b.maximum, "max"))
    return out


def _lead(m: Mode) -> float:
    """Real part of the least stable root [1/s]."""
    return max(z.real for z in m.eigenvalues)


def _aperiodic(mode: str, sym: str, m: Mode, lim: _Limits, cat: str, note: str) -> Requirement:
    """3.2.1.1: no aperiodic divergence at Levels 1-2, time to double >= 6 s at Level 3."""
    t2 = m.t_double_s if m.t_double_s is not None else _INF
    checks = {lv: [_Check("t_double_s", sym, t2, ">=",
                          L.aperiodic_t2_min_s if L.aperiodic_t2_min_s is not None else _INF,
                          "min" if L.aperiodic_divergence_allowed else "no aperiodic divergence")]
              for lv, L in lim.items()}
    return _evaluate(mode, checks, lim[1].sources["speed"], cat, note, _CLAUSES["speed"])


def _short_period(m: Mode, lim: _Limits, cat: str, n_alpha: float | None) -> list[Requirement]:
    """Divergence (3.2.1.1), Table IV damping, CAP and the Figure 1/3 floors."""
    src, out = lim[1].sources, []
    lead = _lead(m)

    def add(group: str, checks: dict[int, list[_Check]], note: str = "") -> None:
        out.append(_evaluate("short_period", checks, src[group], cat, note, _CLAUSES[group]))

    if m.kind == "real" and lead > 0:
        t2 = _LN2 / lead
        out.append(_aperiodic(
            "short_period", "T2_sp", m, lim, cat,
            f"aperiodic pitch divergence: real short-period root {lead:+.4g} /s (T2 = "
            f"{t2:.3g} s), statically unstable; graded as longitudinal static stability "
            "(3.2.1.1: none at Levels 1-2; Level 3 subject to procuring-activity approval, "
            "never T2 < 6 s). 3.2.2.2 (p.13) forbids an aperiodic pitch-attitude or "
            "angle-of-attack divergence in steady turns and pull-ups at every Level"))
    if m.zeta is None or m.wn_rad_s is None:
        why = ("real roots of opposite sign have no equivalent wn/zeta; the divergence is "
               "graded by 3.2.1.1" if lead > 0 else f"no wn/zeta: {m.note}")
        out.append(_skip("short_period", "zeta", src["sp_zeta"], why, _CLAUSES["sp_zeta"]))
        return out
    wn, fig = m.wn_rad_s, "floor read off the figure"
    add("sp_zeta", _checks(lim, lambda L: L.sp_zeta, "zeta", "zeta_sp", m.zeta), m.note)
    if n_alpha is None:
        out.append(_skip("short_period", "cap", src["sp_cap"], "n_alpha not given",
                         _CLAUSES["sp_cap"]))
    else:
        add("sp_cap", _checks(lim, lambda L: L.sp_cap, "cap", "CAP", cap(wn, n_alpha)))
    if any(L.sp_wn_min_rad_s is not None for L in lim.values()):
        add("sp_floor", _checks(lim, lambda L: Bound(L.sp_wn_min_rad_s), "wn", "wn_sp", wn),
            fig)
    if any(L.sp_n_alpha_min_g_per_rad is not None for L in lim.values()):
        if n_alpha is None:
            out.append(_skip("short_period", "n_alpha", src["sp_floor"], "n_alpha not given",
                             _CLAUSES["sp_floor"]))
        else:
            add("sp_floor", _checks(lim, lambda L: Bound(L.sp_n_alpha_min_g_per_rad), "n_alpha",
                                    "n/alpha", n_alpha), fig)
    return out


def _phugoid(m: Mode, lim: _Limits, cat: str) -> Requirement:
    """3.2.1.2: zeta_ph minima at Levels 1-2, T2 >= 55 s at Level 3; real roots included."""
    t2 = m.t_double_s if m.t_double_s is not None else _INF
    lead, note = _lead(m), m.note
    if m.kind == "real" and lead > 0:
        def damping(L: LevelLimits) -> _Check:
            return _Check("t_double_s", "T2_ph", t2, ">=", _INF,
                          f"no divergence (zeta_ph min {_f(L.ph_zeta_min or 0.0)})")
        note = "; ".join(filter(None, (note, f"aperiodic: real root {lead:+.4g} /s diverges; "
                                       "3.2.1.2 Level 3 needs T2 >= 55 s")))
    else:
        z = m.zeta if m.zeta is not None else 0.0  # a zero root: neutral, no damping

        def damping(L: LevelLimits) -> _Check:
            return _Check("zeta", "zeta_ph", z, ">=", L.ph_zeta_min, "min")
        if m.kind == "real":
            what = (f"equivalent zeta_ph {z:.4g}" if m.zeta is not None
                    else "neutral root, zeta_ph taken as 0")
            note = "; ".join(filter(None, (note, f"aperiodic: convergent real roots, {what}")))
    checks = {lv: ([damping(L)] if L.ph_zeta_min is not None else [])
              + ([_Check("t_double_s", "T2_ph", t2, ">=", L.ph_t2_min_s, "min")]
                 if L.ph_t2_min_s is not None else [])
              for lv, L in lim.items()}
    return _evaluate("phugoid", checks, lim[1].sources["ph"], cat, note, _CLAUSES["ph"])


def _dutch_roll(m: Mode, lim: _Limits, cat: str, phi_beta: float | None,
                phi_beta_given: bool) -> list[Requirement]:
    """Table VI with the larger-zeta rule, the |phi/beta| raise and the Class III cap."""
    src, clause = lim[1].sources["dr"], _CLAUSES["dr"]
    lead = _lead(m)
    if m.kind == "real" and lead > 0:
        checks = {lv: [_Check("t_double_s", "T2_d", _LN2 / lead, ">=", _INF,
                              "no divergence (Table VI zeta_d >= 0)")] for lv in lim}
        note = "; ".join(filter(None, (m.note, f"aperiodic: real root {lead:+.4g} /s diverges")))
        return [_evaluate("dutch_roll", checks, src, cat, note, clause)]
    z, wn = m.zeta, m.wn_rad_s
    if z is None or wn is None or wn <= 0:
        return [_skip("dutch_roll", "zeta", src, f"no wn/zeta: {m.note}", clause)]
    notes = [m.note] if m.kind == "real" and m.note else []
    checks: dict[int, list[_Check]] = {}
    for lv, L in lim.items():
        d = dutch_roll_zeta_min(L, wn, phi_beta)
        label = {"zeta_min": "min", "zeta_wn_min": f"min = zeta*wn {_f(d.zeta_wn_min_rad_s)}/wn_d",
                 "class_III_cap": f"min (Class III cap {_f(d.zeta_min)})"}[d.governed_by]
        checks[lv] = [_Check("zeta", "zeta_d", z, ">=", d.zeta_min, label)]
        if lv == 1 and d.raised:
            assert d.phi_beta_term_rad2_s2 is not None
            notes.append(f"wn_d^2 |phi/beta| = {d.phi_beta_term_rad2_s2:.4g} > "
                         f"{L.dr_phi_beta_trigger_rad2_s2:g} (|phi/beta| {phi_beta:.4g} "
                         f"{'given' if phi_beta_given else 'of the mode'}): zeta*wn minimum "
                         "raised")
    if lim[1].dr_flight_phase_row:
        notes.append(f"Table VI Level 1 row for Class {lim[1].aircraft_class} "
                     f"{' and '.join(lim[1].dr_flight_phase_row)} applied "
                     f"(flight phase {lim[1].flight_phase})")
    wnote = ("Class III may be excepted from the wn_d minimum (subject to approval)"
             if lim[1].dr_wn_min_waivable else "")
    return [_evaluate("dutch_roll", checks, src, cat, "; ".join(notes), clause),
            _evaluate("dutch_roll", _checks(lim, lambda L: Bound(L.dr_wn_min_rad_s), "wn",
                                            "wn_d", wn), src, cat, wnote, clause)]


def _combination_rule(reqs: list[Requirement]) -> list[Requirement]:
    """3.2.1.1: with another Level 3 quality no static longitudinal instability is permitted.

    "In the presence of one or more other Level 3 flying qualities, no static longitudinal
    instability will be permitted unless the flight safety of that combination of
    characteristics has been demonstrated to the satisfaction of the procuring activity."
    casice cannot demonstrate it: a 3.2.1.1 row at Level 3 becomes Level 4 when a row of
    another mode is at Level 3 or worse.
    """
    out = []
    for r in reqs:
        others = sorted({o.mode for o in reqs if o.mode != r.mode and (o.level or 0) >= 3})
        if r.clause == _CLAUSES["speed"] and r.level == 3 and others:
            r = dataclasses.replace(r, level=4, limit_text=(
                f"{r.limit_text}; beyond Level 3 in combination: with other Level 3 qualities "
                f"({', '.join(others)}) 3.2.1.1 permits no static longitudinal instability "
                "unless the combination is demonstrated safe"))
        out.append(r)
    return out


def grade(modes: Mapping[str, Mode], aircraft_class: str = "II-L", category: str = "B",
          n_alpha: float | None = None, phi_beta: float | None = None,
          flight_phase: str | None = None) -> Grading:
    """Grade modes against the MIL-F-8785C modal requirements.

    Modes that changed kind are graded, not dropped: a short period with a divergent real root
    by 3.2.1.1 (no aperiodic divergence at Levels 1-2, time to double >= 6 s at Level 3, else
    Level 4), two convergent real short-period or Dutch-roll roots with their equivalent
    wn = sqrt(l1 l2), zeta = -(l1 + l2)/(2 wn) (exact for a real pair), a Dutch roll with a
    divergent real root as Level 4 (Table VI Level 3 needs zeta_d >= 0), a phugoid split into
    real roots by 3.2.1.1 (airspeed divergence) and 3.2.1.2 (convergent: equivalent
    zeta >= 1; divergent: Level 3 needs T2 >= 55 s), a coupled roll-spiral oscillation by
    3.3.1.4 (Level 4 in Category A). A 3.2.1.1 Level 3 becomes Level 4 when another mode is
    at Level 3 or worse (3.2.1.1's combination sentence). Limits are inclusive, to
    :data:`BOUNDARY_RTOL`.

    Parameters
    ----------
    modes : mapping of str to Mode
        E.g. ``{**longitudinal_modes(A_lon), **lateral_modes(A_lat)}``; absent modes are not
        graded, modes with ``identified=False`` get a level-None row with the mode's note
        (except "roll_spiral", which has its own requirement, 3.3.1.4) and are listed in
        :attr:`Grading.not_graded`.
    aircraft_class : str
        One of :data:`CLASSES` (a business jet is "II-L").
    category : str
        Flight-phase category, one of :data:`CATEGORIES` (cruise is "B").
    n_alpha : float, optional
        Load-factor sensitivity [g/rad]; without it CAP and the n/alpha floor are skipped.
    phi_beta : float, optional
        Dutch-roll |phi/beta| [-], overriding the Dutch-roll mode's own ``phi_beta`` (used
        when this is None). When wn_d^2 |phi/beta| > 20 [(rad/s)^2] the zeta*wn minimum is
        raised by k (wn_d^2 |phi/beta| - 20), k = 0.014, 0.009, 0.005 s/rad
        (:func:`dutch_roll_zeta_wn_min`).
    flight_phase : str, optional
        Flight Phase code in ``category`` (:data:`FLIGHT_PHASES`); "CO" or "GA" applies the
        Class IV Category A Level 1 Dutch-roll row (zeta_d >= 0.4, wn_d >= 1.0).

    Returns
    -------
    Grading
    """
    _check_phase(aircraft_class, category, flight_phase)
    if n_alpha is not None and not (math.isfinite(n_alpha) and n_alpha > 0):
        raise ValueError(f"n_alpha = {n_alpha!r}; must be finite and > 0 [g/rad]")
    if phi_beta is not None and not (math.isfinite(phi_beta) and phi_beta >= 0):
        raise ValueError(f"phi_beta = {phi_beta!r}; must be finite and >= 0")
    for key, m in modes.items():
        if key not in MODE_NAMES or not isinstance(m, Mode):
            raise ValueError(f"modes[{key!r}]: expected a Mode, key one of {', '.join(MODE_NAMES)}")
    cls, cat = aircraft_class, category
    lim = {lv: level_limits(cls, cat, lv, flight_phase) for lv in _LEVELS}
    src = lim[1].sources
    reqs: list[Requirement] = []

    def add(mode: str, group: str, checks: dict[int, list[_Check]], note: str = "") -> None:
        reqs.append(_evaluate(mode, checks, src[group], cat, note, _CLAUSES[group]))

    def usable(name: str, quantity: str, group: str) -> Mode | None:
        m = modes.get(name)
        if m is not None and not m.identified:
            reqs.append(_skip(name, quantity, src[group], f"mode not identified: {m.note}",
                              _CLAUSES[group]))
            return None
        return m

    m = usable("short_period", "zeta", "sp_zeta")
    if m is not None:
        reqs += _short_period(m, lim, cat, n_alpha)
    m = modes.get("phugoid")
    if m is not None and m.kind == "real":  # 3.2.1.1: aperiodic divergence of airspeed
        reqs.append(_aperiodic("phugoid", "T2_speed", m, lim, cat, "speed stability, real roots"))
    m = usable("phugoid", "zeta", "ph")
    if m is not None:
        reqs.append(_phugoid(m, lim, cat))
    m = usable("dutch_roll", "zeta", "dr")
    if m is not None:
        reqs += _dutch_roll(m, lim, cat, phi_beta if phi_beta is not None else m.phi_beta,
                            phi_beta is not None)
    m = modes.get("roll_spiral")
    if m is not None:
        for name, q in (("roll", "tau_s"), ("spiral", "t_double_s")):
            if name not in modes:
                reqs.append(_skip(name, q, src[name],
                                  "no separate root: coupled roll-spiral oscillation found",
                                  _CLAUSES[name]))
        if not lim[1].roll_spiral_permitted:
            reqs.append(Requirement("roll_spiral", "zeta_wn", None, 4, None, "coupled roll-spiral "
                                    f"oscillation not permitted in Category {cat} (any Level)",
                                    src["roll_spiral"], m.note, _CLAUSES["roll_spiral"]))
        elif m.zeta is not None and m.wn_rad_s is not None:
            add("roll_spiral", "roll_spiral",
                _checks(lim, lambda L: Bound(L.roll_spiral_zeta_wn_min_rad_s), "zeta_wn",
                        "zeta_rs*wn_rs", m.zeta * m.wn_rad_s), m.note)
    m = usable("roll", "tau_s", "roll")
    if m is not None:
        lam = m.eigenvalues[0].real
        add("roll", "roll", _checks(lim, lambda L: Bound(None, L.roll_tau_max_s), "tau_s",
                                    "tau_R", m.tau_s if lam < 0 and m.tau_s else _INF),
            "" if lam < 0 else f"roll root {lam:+.4g} /s not convergent")
    m = usable("spiral", "t_double_s", "spiral")
    if m is not None:
        add("spiral", "spiral", _checks(lim, lambda L: Bound(L.spiral_t2_min_s), "t_double_s",
                                        "T2_spiral", m.t_double_s or _INF),
            "" if m.t_double_s else "convergent spiral")
    reqs = _combination_rule(reqs)
    levels: dict[str, int] = {}
    for r in reqs:
        if r.level is not None:
            levels[r.mode] = max(levels.get(r.mode, 0), r.level)
    ch = _criteria()["levels"]["cooper_harper"]
    chr_map = {lv: (float(ch[f"level{lv}_chr"][0]), float(ch[f"level{lv}_chr"][1]))
               for lv in _LEVELS}
    return Grading(tuple(reqs), levels, cls, cat, chr_map, flight_phase=flight_phase)


def levels_table(grading: Grading) -> str:
    """Render a grading as a plain-text table.

    Parameters
    ----------
    grading : Grading
        Result of :func:`grade`.

    Returns
    -------
    str
        One row per requirement, then the worst level per mode with its Cooper-Harper range
        (labelled conventional) and the modes not graded.
    """
    head = ("mode", "quantity", "value", "level", "limit", "requirement", "source")
    rows = [head] + [(r.mode, r.quantity, "-" if r.value is None else _f(r.value),
                      "-" if r.level is None else str(r.level),
                      "-" if r.limit is None else _f(r.limit), r.limit_text, r.source)
                     for r in grading.requirements]
    widths = [max(len(row[i]) for row in rows) for i in range(len(head) - 1)]
    phase = f", flight phase {grading.flight_phase}" if grading.flight_phase else ""
    lines = [f"MIL-F-8785C grading, Class {grading.aircraft_class}, Category "
             f"{grading.category}{phase}"]
    lines += ["  ".join([c.ljust(w) for c, w in zip(row[:-1], widths, strict=True)] + [row[-1]])
              for row in rows]
    lines += ["", "worst level per mode (Cooper-Harper range: conventional mapping, "
                  "MIL-F-8785C gives none):"]
    for name, lvl in grading.levels.items():
        chr_txt = ("worse than Level 3" if lvl not in grading.cooper_harper
                   else "CHR {:g}-{:g}".format(*grading.cooper_harper[lvl]))
        lines.append(f"  {name:<13} Level {lvl}  ({chr_txt})")
    if grading.not_graded:
        lines.append(f"  not graded: {', '.join(grading.not_graded)} (see the rows above)")
    return "\n".join(lines)
