"""The MIL-F-8785C criteria file: read and validate it for :mod:`casice.hq`.

``casice/data/criteria/mil_f_8785c.toml`` holds the modal handling-qualities rule tables.
:func:`load_criteria` reads it with the shared reader (:mod:`casice.io.tomlio`) and checks what
:mod:`casice.hq` relies on, so a damaged file fails at load, on one line naming the file and
the key, instead of a ``KeyError`` or ``RuntimeError`` in the middle of a grading:

- every table and key is known (a misspelt key is refused with a suggestion);
- every rule row has its ``source``, ``class`` (a list drawn from :data:`CLASSES`),
  ``category`` (from :data:`CATEGORIES`) and ``level`` (1-3) where the table has levels;
- every limit is a finite number within :data:`RANGES`, minima not above maxima;
- each (class, category, level) has exactly one row in the tables ``casice.hq`` looks up with
  one row (damping, CAP, phugoid, speed stability, Dutch roll; roll mode and spiral per
  class and category), and at most one short-period floor row.

The document is returned unchanged (the parsed dict), so ``casice.hq`` reads it as before.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

from ..io.tomlio import DataFileError, Range, Table, read_toml

__all__ = [
    "CATEGORIES",
    "CLASSES",
    "RANGES",
    "CriteriaDataError",
    "criteria_path",
    "load_criteria",
]

#: Airplane classes and flight-phase categories of MIL-F-8785C (1.3, 1.4).
CLASSES: tuple[str, ...] = ("I", "II-L", "II-C", "III", "IV")
CATEGORIES: tuple[str, ...] = ("A", "B", "C")
_LEVELS = (1, 2, 3)


class CriteriaDataError(DataFileError):
    """The criteria file is unreadable or does not have the tables casice.hq needs."""


#: Plausible range of every kind of limit in the criteria file (by key name; ``N`` = 1-3).
RANGES: dict[str, Range] = {
    "zeta_min": Range(0.0, 10.0, "", "damping ratio minimum (0-0.4 in the spec)"),
    "zeta_max": Range(0.0, 10.0, "", "damping ratio maximum (1.3-2 in the spec)"),
    "zeta_omega_min": Range(0.0, 10.0, "rad/s", "zeta*omega minimum (0.05-0.35)"),
    "omega_min": Range(0.0, 20.0, "rad/s", "frequency minimum (0.4-1 rad/s)"),
    "cap_min": Range(0.0, 100.0, "(rad/s)^2/(g/rad)", "CAP minimum (0.038-0.28)"),
    "cap_max": Range(0.0, 100.0, "(rad/s)^2/(g/rad)", "CAP maximum (3.6-10)"),
    "n_alpha_min": Range(0.0, 1000.0, "g/rad", "n/alpha minimum (1-2.7)"),
    "t2_min_s": Range(0.0, 1000.0, "s", "time-to-double minimum (6-55 s)"),
    "tau_max_levelN": Range(0.0, 100.0, "s", "roll-mode time constant maximum (1-10 s)",
                            lo_open=True),
    "t2_min_levelN": Range(0.0, 1000.0, "s", "spiral time-to-double minimum (4-20 s)"),
    "zeta_omega_min_levelN": Range(0.0, 10.0, "rad/s", "roll-spiral zeta*omega minimum"),
    "delay_max_levelN": Range(0.0, 10.0, "s", "response delay maximum (0.1-0.25 s)"),
    "phi_beta_trigger": Range(0.0, 1000.0, "(rad/s)^2", "omega^2 |phi/beta| threshold (20)"),
    "phi_beta_increment_levelN": Range(0.0, 1.0, "", "zeta*omega increment per unit (0.005-0.014)"),
    "class_III_zeta_cap": Range(0.0, 10.0, "", "largest zeta required for Class III (0.7)"),
    "levelN_chr[i]": Range(1.0, 10.0, "", "Cooper-Harper ratings are 1 to 10"),
    "figure_n_alpha_range[i]": Range(0.0, 1e4, "g/rad", "n/alpha range of Figures 1-3",
                                     lo_open=True),
}

# key kinds: "str", "strs" (list of strings), "classes", "categories", "level", "bool",
# "exactness", "int13" (an integer level), or a Range key of RANGES (with "pair:" for [lo, hi])
_ROW = {"source": "str", "class": "classes", "category": "categories", "level": "level",
        "note": "str", "exactness": "exactness", "uncertainty": "str"}
_PER_LEVEL = {f"{k}{n}": k.replace("level", "levelN") for n in _LEVELS
              for k in ("tau_max_level", "t2_min_level", "zeta_omega_min_level",
                        "delay_max_level", "phi_beta_increment_level")}
_ROW_TABLES: dict[str, dict[str, str]] = {
    "speed_stability": {**_ROW, "aperiodic_divergence_allowed": "bool", "t2_min_s": "t2_min_s"},
    "phugoid": {**_ROW, "zeta_min": "zeta_min", "t2_min_s": "t2_min_s"},
    "short_period.damping": {**_ROW, "zeta_min": "zeta_min", "zeta_max": "zeta_max"},
    "short_period.cap": {**_ROW, "cap_min": "cap_min", "cap_max": "cap_max"},
    "short_period.floor": {**_ROW, "omega_min": "omega_min", "n_alpha_min": "n_alpha_min"},
    "dutch_roll": {**_ROW, "phases": "strs", "zeta_min": "zeta_min",
                   "zeta_omega_min": "zeta_omega_min", "omega_min": "omega_min",
                   "omega_min_class_III_waivable": "bool"},
    "roll_mode": {k: v for k, v in {**_ROW, **{f"tau_max_level{n}": "tau_max_levelN"
                                              for n in _LEVELS}}.items() if k != "level"},
    "spiral": {k: v for k, v in {**_ROW, **{f"t2_min_level{n}": "t2_min_levelN"
                                           for n in _LEVELS}}.items() if k != "level"},
}
_REQUIRED: dict[str, tuple[str, ...]] = {
    "speed_stability": ("aperiodic_divergence_allowed",),
    "short_period.floor": ("exactness",),
    "dutch_roll": ("zeta_min",),
    "roll_mode": tuple(f"tau_max_level{n}" for n in _LEVELS),
    "spiral": tuple(f"t2_min_level{n}" for n in _LEVELS),
}
_PLAIN_TABLES: dict[str, dict[str, str]] = {
    "dutch_roll_rules": {"source": "str", "governing_damping": "str",
                         "class_III_zeta_cap": "class_III_zeta_cap",
                         "class_III_omega_min_waivable": "bool",
                         "phi_beta_trigger": "phi_beta_trigger", "phi_beta_definition": "str",
                         "level3_base_note": "str",
                         **{f"phi_beta_increment_level{n}": "phi_beta_increment_levelN"
                            for n in _LEVELS}},
    "roll_spiral": {"source": "str", "not_permitted": "str",
                    "not_permitted_phases_examples": "strs", "permitted_categories": "categories",
                    **{f"zeta_omega_min_level{n}": "zeta_omega_min_levelN" for n in _LEVELS}},
    "response_delay": {"source": "str",
                       **{f"delay_max_level{n}": "delay_max_levelN" for n in _LEVELS}},
    "short_period.frequency_meta": {"source": "str",
                                    "figure_n_alpha_range": "pair:figure_n_alpha_range[i]",
                                    "relaxation": "str", "equivalent_system": "str"},
    "levels": {"source": "str", "level1": "str", "level2": "str", "level3": "str",
               "normal_state_operational_envelope": "int13",
               "normal_state_service_envelope": "int13", "failure_states_floor": "str",
               "cooper_harper": "table"},
    "levels.cooper_harper": {"verified": "bool", "note": "str",
                             **{f"level{n}_chr": "pair:levelN_chr[i]" for n in _LEVELS}},
}
_PLAIN_REQUIRED: dict[str, tuple[str, ...]] = {
    "dutch_roll_rules": ("phi_beta_trigger", "class_III_zeta_cap",
                         *(f"phi_beta_increment_level{n}" for n in _LEVELS)),
    "roll_spiral": ("source", "permitted_categories",
                    *(f"zeta_omega_min_level{n}" for n in _LEVELS)),
    "response_delay": tuple(f"delay_max_level{n}" for n in _LEVELS),
    "levels.cooper_harper": tuple(f"level{n}_chr" for n in _LEVELS),
}
_RESOLVED: dict[str, str] = {
    "class": "class", "category": "category", "level": "level",
    "sp_zeta_min": "zeta_min", "sp_zeta_max": "zeta_max", "sp_cap_min": "cap_min",
    "sp_cap_max": "cap_max", "sp_omega_min": "omega_min", "sp_n_alpha_min": "n_alpha_min",
    "sp_floor_exactness": "exactness", "ph_zeta_min": "zeta_min", "ph_t2_min_s": "t2_min_s",
    "speed_aperiodic_divergence_allowed": "bool", "speed_t2_min_s": "t2_min_s",
    "dr_zeta_min": "zeta_min", "dr_zeta_omega_min": "zeta_omega_min",
    "dr_omega_min": "omega_min", "dr_omega_min_waivable": "bool",
    "dr_co_ga_zeta_min": "zeta_min", "dr_co_ga_omega_min": "omega_min",
    "roll_tau_max": "tau_max_levelN", "spiral_t2_min": "t2_min_levelN",
    "roll_spiral_permitted": "bool", "roll_spiral_zeta_omega_min": "zeta_omega_min_levelN",
    "response_delay_max": "delay_max_levelN",
}
_TOP = ("schema_version", "all_classes", "all_categories", "casice_derivation", "units",
        "sources", "levels", "speed_stability", "phugoid", "short_period", "dutch_roll_rules",
        "dutch_roll", "roll_mode", "spiral", "roll_spiral", "response_delay", "resolved",
        "flight_phases")
#: Row tables looked up with exactly one row per (class, category[, level]) by casice.hq.
_ONE_ROW = ("speed_stability", "phugoid", "short_period.damping", "short_period.cap",
            "dutch_roll", "roll_mode", "spiral")


def criteria_path() -> Path:
    """The packaged criteria file, ``casice/data/criteria/mil_f_8785c.toml``."""
    return Path(str(resources.files("casice") / "data" / "criteria" / "mil_f_8785c.toml"))


def load_criteria(path: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """Read and validate the MIL-F-8785C criteria file.

    Parameters
    ----------
    path
        The file; default :func:`criteria_path` (casice.hq reads only that one).

    Returns
    -------
    dict
        The parsed document, unchanged.

    Raises
    ------
    CriteriaDataError
        Unreadable file, unknown table or key (with a suggestion), a missing required key, a
        wrong type, a limit outside :data:`RANGES` or a minimum above its maximum, or a
        (class, category, level) with no row or several rows where casice.hq needs one; one
        line naming the file and the key.
    """
    p = str(criteria_path() if path is None else os.fspath(path))
    data = read_toml(p, CriteriaDataError)
    top = Table(data, p, "", CriteriaDataError)
    top.only(_TOP)
    if top.num("schema_version", integer=True) != 1:
        raise top.fail_value("schema_version", "1")
    for key, canon in (("all_classes", CLASSES), ("all_categories", CATEGORIES)):
        v = top.items(key)
        if v != list(canon):
            raise top.fail_value(key, f"the MIL-F-8785C list {list(canon)!r}", v)
    for k in ("casice_derivation", "units"):
        top.strings(k)
    fp = top.sub("flight_phases")
    fp.only(("source", *CATEGORIES, "names"))
    fp.text("source")
    seen: dict[str, str] = {}
    for cat in CATEGORIES:
        for i, code in enumerate(fp.items(cat)):
            if not (isinstance(code, str) and code.isalpha() and code.isupper()):
                raise fp.fail(f"{cat}[{i}]", f"must be a Flight Phase code (capitals), got "
                                             f"{code!r}")
            if code in seen:
                raise fp.fail(f"{cat}[{i}]", f"{code!r} is already in category {seen[code]}")
            seen[code] = cat
    names = fp.sub("names")
    names.only(tuple(seen))
    for code in seen:
        names.text(code)
    srcs = top.sub("sources", required=False)
    for name in srcs:
        st = srcs.sub(name)
        for k, v in st.data.items():
            if not (isinstance(v, str) or (isinstance(v, list)
                                           and all(isinstance(e, str) for e in v))):
                raise st.fail_value(k, "a string or a list of strings", v)

    for dotted, spec in _PLAIN_TABLES.items():
        t = _dig(top, dotted)
        _check_row(t, spec, _PLAIN_REQUIRED.get(dotted, ()))

    rows: dict[str, list[dict[str, Any]]] = {}
    for dotted, spec in _ROW_TABLES.items():
        parent = _dig(top, dotted.rsplit(".", 1)[0]) if "." in dotted else top
        leaf = dotted.rsplit(".", 1)[-1]
        arr = parent.array(leaf)
        if not arr:
            raise top.fail(dotted, f"is missing or empty (needs [[{dotted}]] rows)")
        req = ("source", "class", "category",
               *(() if dotted in ("roll_mode", "spiral") else ("level",)),
               *_REQUIRED.get(dotted, ()))
        for r in arr:
            _check_row(r, spec, req)
            if r.has("phases") and not r.has("omega_min"):
                raise r.missing("omega_min", "a row with phases needs zeta_min and omega_min")
        rows[dotted] = [r.data for r in arr]
    sp = top.sub("short_period")
    sp.only(("damping", "frequency_meta", "cap", "floor"))

    for dotted in (*_ONE_ROW, "short_period.floor"):
        levels: tuple[int | None, ...] = (None,) if dotted in ("roll_mode", "spiral") else _LEVELS
        for cls in CLASSES:
            for cat in CATEGORIES:
                for lv in levels:
                    n = sum(1 for r in rows[dotted] if cls in r["class"] and cat in r["category"]
                            and "phases" not in r and (lv is None or r["level"] == lv))
                    one = dotted in _ONE_ROW
                    if (one and n != 1) or n > 1:
                        lvt = "" if lv is None else f", Level {lv}"
                        raise top.fail(dotted, f"has {n} rows for class {cls}, category "
                                               f"{cat}{lvt}; casice.hq needs "
                                               f"{'exactly' if one else 'at most'} one")

    for r in top.array("resolved"):
        _check_row(r, _RESOLVED, ("class", "category", "level"))
    return data


def _dig(top: Table, dotted: str) -> Table:
    t = top
    for part in dotted.split("."):
        t = t.sub(part)
    return t


def _check_row(t: Table, spec: dict[str, str], required: tuple[str, ...]) -> None:
    """Check one table against ``spec`` (key -> kind) and its required keys."""
    t.only(spec)
    for k in required:
        if not t.has(k):
            raise t.missing(k)
    kinds: dict[str, Callable[[str], Any]] = {
        "str": lambda k: t.text(k),
        "strs": lambda k: [_str_entry(t, k, i, e) for i, e in enumerate(t.items(k))],
        "classes": lambda k: _members(t, k, CLASSES),
        "categories": lambda k: _members(t, k, CATEGORIES),
        "class": lambda k: t.text(k, choices=CLASSES),
        "category": lambda k: t.text(k, choices=CATEGORIES),
        "level": lambda k: _level(t, k),
        "int13": lambda k: _level(t, k),
        "bool": lambda k: t.flag(k),
        "exactness": lambda k: t.text(k, choices=("printed", "figure_read")),
        "table": lambda k: t.sub(k),
    }
    for k in t:
        kind = spec[k]
        if kind.startswith("pair:"):
            lo, hi = t.nums(k, RANGES[kind[5:]], length=2)
            t.check(lo < hi, k, f"must have min < max, got [{lo:g}, {hi:g}]")
        elif kind in kinds:
            kinds[kind](k)
        else:
            t.num(k, RANGES[kind])
    for lo_k, hi_k in (("zeta_min", "zeta_max"), ("cap_min", "cap_max"),
                       ("sp_zeta_min", "sp_zeta_max"), ("sp_cap_min", "sp_cap_max")):
        if t.has(lo_k) and t.has(hi_k) and t.data[lo_k] > t.data[hi_k]:
            raise t.fail(lo_k, f"= {t.data[lo_k]:g} must not exceed {hi_k} = {t.data[hi_k]:g}")


def _str_entry(t: Table, k: str, i: int, e: Any) -> str:
    if not isinstance(e, str):
        raise t.fail_value(f"{k}[{i}]", "a string", e)
    return e


def _members(t: Table, k: str, valid: tuple[str, ...]) -> list[str]:
    v = t.items(k, what=f"a list drawn from {', '.join(valid)}")
    for i, e in enumerate(v):
        if e not in valid:
            raise t.fail_value(f"{k}[{i}]", f"one of {', '.join(valid)}", e)
    if len(set(v)) != len(v):
        raise t.fail(k, f"lists an entry twice: {v!r}")
    return v


def _level(t: Table, k: str) -> int:
    v = t.num(k, Range(1, 3), integer=True)
    if not isinstance(t.data[k], int):
        raise t.fail_value(k, "an integer 1, 2 or 3")
    return int(v)
