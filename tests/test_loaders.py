"""The shared TOML reader (casice.io.tomlio) and the hardened loaders, case by case.

Each case below was accepted silently or crashed with a bare Python exception before the
loaders shared one reader; each now fails on one line naming the file, the key, the value
and what is expected, raised as the loader's documented error class.
"""

from __future__ import annotations

import copy
import math
import os
import re
import sys
import warnings
from pathlib import Path

import pytest
from tomlwrite import dumps

import casice
from casice.hq.criteria import CriteriaDataError, criteria_path, load_criteria
from casice.io.tomlio import DataFileError, Range, ranges_markdown, suggest
from casice.model import aircraft as aircraft_mod
from casice.model import icing as icing_mod
from casice.model.aircraft import AircraftDataError, load_aircraft
from casice.model.icing import IcingDataError, load_icing_params
from casice.simulation import scenarios as scenarios_mod
from casice.simulation.scenarios import (
    DT_MAX_S,
    MAX_STEPS,
    ScenarioError,
    ScenarioWarning,
    load_scenario,
    parse_scenario,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

DATA = Path(casice.__file__).parent / "data"
DOCS = Path(__file__).parent.parent / "docs"
LOADERS = {
    "aircraft": (load_aircraft, AircraftDataError, DATA / "aircraft" / "citation2.toml"),
    "icing": (load_icing_params, IcingDataError, DATA / "icing" / "cunningham2012.toml"),
    "scenario": (load_scenario, ScenarioError, DATA / "scenarios" / "doublets_thesis.toml"),
    "criteria": (load_criteria, CriteriaDataError, criteria_path()),
}


def _doc(path: Path) -> dict:
    return tomllib.loads(path.read_text(encoding="utf-8"))


def _one_line_error(kind: str, path: Path, pattern: str) -> str:
    loader, error, _ = LOADERS[kind]
    with pytest.raises(error) as exc:
        loader(path)
    msg = str(exc.value)
    assert "\n" not in msg and str(path) in msg, msg
    assert re.search(pattern, msg), msg
    assert isinstance(exc.value, DataFileError) and isinstance(exc.value, ValueError)
    return msg


# --------------------------------------------------------------------------- reading
@pytest.mark.parametrize("kind", list(LOADERS))
def test_unreadable_files_are_one_line_errors_of_the_loaders_class(kind, tmp_path):
    shipped = LOADERS[kind][2].read_bytes()
    cases = {
        "missing.toml": (None, r"missing\.toml: no such file$"),
        "dir.toml": ("dir", r"dir\.toml: is a directory"),
        "loop.toml": ("loop", r"loop\.toml: cannot read: symbolic link loop"),
        "broken.toml": ("broken", r"broken\.toml: no such file \(broken symbolic link"),
        "empty.toml": (b"", r"empty\.toml: is empty"),
        "blank.toml": (b"  \n\n\t\n", r"blank\.toml: is empty"),
        "syntax.toml": (b"a = = 1\n", r"syntax\.toml: not valid TOML: Invalid value "
                                      r"\(at line 1, column 5\)"),
        "binary.toml": (shipped[:40] + b"\xff" + shipped[40:],
                        r"binary\.toml: not UTF-8 text: byte 0xff at line \d+, column \d+"),
        "latin1.toml": ('title = "Caf\u00e9"\n'.encode("latin-1"),
                        r"latin1\.toml: not UTF-8 text: byte 0xe9 at line 1, column 13"),
        "deep.toml": (b"a = " + b"[" * 5000 + b"]" * 5000, r"deep\.toml: .*nested too deeply"),
        "bigint.toml": (b"a = " + b"9" * 5000, r"bigint\.toml: not valid TOML for casice"),
    }
    for name, (content, pattern) in cases.items():
        p = tmp_path / name
        if content == "dir":
            p.mkdir()
        elif content == "loop":
            os.symlink(p, p)
        elif content == "broken":
            os.symlink(tmp_path / "nowhere.toml", p)
        elif content is not None:
            p.write_bytes(content)
        _one_line_error(kind, p, pattern)


@pytest.mark.parametrize("kind", list(LOADERS))
def test_a_utf8_byte_order_mark_is_accepted(kind, tmp_path):
    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + LOADERS[kind][2].read_bytes())
    LOADERS[kind][0](p)


def test_non_utf8_file_before_and_after(tmp_path):
    # before: "'utf-8' codec can't decode byte 0xff in position ...", a UnicodeDecodeError
    # without the file name
    p = tmp_path / "jet.toml"
    p.write_bytes((DATA / "aircraft" / "citation2.toml").read_bytes().replace(b"N", b"\xff", 1))
    with pytest.raises(AircraftDataError, match=r"jet\.toml: not UTF-8 text: byte 0xff at "
                                                r"line \d+, column \d+ \(TOML files must be"):
        load_aircraft(p)


def test_unknown_shipped_names_suggest_the_closest():
    with pytest.raises(AircraftDataError, match=r"unknown aircraft 'citation' \(did you mean "
                                                r"'citation2'\?\); available: ce500"):
        load_aircraft("citation")
    with pytest.raises(IcingDataError, match=r"unknown icing model 'brag2000' \(did you mean "
                                             r"'bragg2000'\?\)"):
        load_icing_params("brag2000")
    with pytest.raises(ScenarioError, match="unknown scenario 'turn'"):
        load_scenario("turn")
    with pytest.raises(AircraftDataError, match="file name too long"):
        load_aircraft("x" * 5000)


def test_shipped_files_all_load_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in casice.available_aircraft():
            load_aircraft(name)
        for name in casice.available_icing_models():
            load_icing_params(name)
        for name in scenarios_mod.available_scenarios():
            load_scenario(name)
    assert load_criteria() == _doc(criteria_path())  # returned unchanged for casice.hq


# --------------------------------------------------------------------------- unknown keys
def _write(tmp_path: Path, doc: dict, name: str = "bad.toml") -> Path:
    p = tmp_path / name
    p.write_text(dumps(doc), encoding="utf-8")
    return p


def _misspell(key: str) -> str:
    """Double a middle character: 'lapse_sigma_exponent' -> 'lapse_sigmma_exponent'."""
    i = len(key) // 2
    return key[:i] + key[i] + key[i:]


def _own_stall(doc: dict) -> dict:
    doc = copy.deepcopy(doc)
    doc["meta"]["stall_tables"] = "own"
    doc["stall"] = copy.deepcopy(_doc(DATA / "icing" / "cunningham2012.toml")["stall"])
    return doc


def _aircraft_tables() -> list[tuple[str, str]]:
    """(file stem, dotted table) for every table of every shipped aircraft, and [stall.*]."""
    out = []
    for p in sorted((DATA / "aircraft").glob("*.toml")):
        for t, v in _doc(p).items():
            if isinstance(v, dict) and t != "sources":
                out.append((p.stem, t))
    out += [("citation2+own", "stall"), ("citation2+own", "stall.lift"),
            ("citation2+own", "stall.moment"), ("citation2", "")]
    return out


@pytest.mark.parametrize(("stem", "table"), _aircraft_tables())
def test_a_misspelt_key_in_each_aircraft_table_is_an_error_with_a_suggestion(
        tmp_path, stem, table):
    doc = _doc(DATA / "aircraft" / f"{stem.split('+')[0]}.toml")
    if stem.endswith("+own"):
        doc = _own_stall(doc)
    tbl = doc
    for part in filter(None, table.split(".")):
        tbl = tbl[part]
    key = max(tbl, key=len)  # the longest: a doubled letter keeps it the closest match
    bad = _misspell(key)
    tbl[bad] = tbl.pop(key)
    p = _write(tmp_path, doc)
    name = f"{table}.{bad}" if table else bad
    _one_line_error("aircraft", p, rf"key '{re.escape(name)}' (is unknown|is not a \w+-"
                                   rf"convention derivative name) \(did you mean "
                                   rf"'{re.escape(key)}'\?\); valid")


def test_sources_are_free_form_but_must_be_strings(tmp_path):
    doc = _doc(DATA / "aircraft" / "citation2.toml")
    doc["sources"]["anything_at_all"] = "a note"
    assert load_aircraft(_write(tmp_path, doc)).sources["anything_at_all"] == "a note"
    doc["sources"]["year"] = 2023
    _one_line_error("aircraft", _write(tmp_path, doc), r"key 'sources\.year' must be a string, "
                                                       r"got 2023")


@pytest.mark.parametrize(("old", "new", "pattern", "silent_before"), [
    ("lapse_sigma_exponent = 0.9596", "lapse_sigma_exponet = 0.9596",
     r"key 'engines\.lapse_sigma_exponet' is unknown \(did you mean 'lapse_sigma_exponent'\?\)",
     "the exponent fell back to 1.0"),
    ("throttle = [0.0, 1.0]", "throtle = [0.0, 0.8]",
     r"key 'limits\.throtle' is unknown \(did you mean 'throttle'\?\)",
     "the 0.8 throttle cap was dropped"),
    ("KXZ = 0.002", "KXZ = 0.002\nKZX = 0.002", r"key 'mass\.KZX' is unknown", "ignored"),
    ("weight_N = 60500.0", "weight_N = 60500.0\nmass_kg = 9000.0",
     r"key 'mass\.mass_kg' and 'mass\.weight_N' are both given; give one of mass_kg, weight_N",
     "mass_kg won, weight_N was ignored"),
    ("KXZ = 0.002", "KXZ = 0.002\nIxx_kgm2 = 30000.0",
     r"key 'mass\.Ixx_kgm2' and 'mass\.KX2' are both given", "the inertia was ignored"),
    ("e = 0.855             # Oswald factor, ref_2023", "",
     r"key 'drag\.e' is missing", "(already an error)"),
    ("alpha0_rad = -0.0176", "alpha0_rad = -0.0176\nCL0 = 0.3",
     r"key 'lift\.alpha0_rad' and 'lift\.CL0' are both given", "CL0 was ignored"),
    ("[reference]", "[stall.lift]\nsource = 'x'\n[reference]",
     r"key 'stall' is given but meta\.stall_tables = 'icing'", "the table was ignored"),
])
def test_keys_that_were_ignored_are_errors(tmp_path, old, new, pattern, silent_before):
    text = (DATA / "aircraft" / "citation2.toml").read_text()
    assert old in text
    p = tmp_path / "bad.toml"
    p.write_text(text.replace(old, new, 1))
    _one_line_error("aircraft", p, pattern)


def test_both_mass_keys_with_the_same_value_are_still_refused(tmp_path):
    text = (DATA / "aircraft" / "citation2.toml").read_text()
    p = tmp_path / "both.toml"
    p.write_text(text.replace("weight_N = 60500.0", f"weight_N = 60500.0\nmass_kg = "
                                                    f"{60500.0 / 9.80665!r}"))
    _one_line_error("aircraft", p, r"both given")


def _icing_tables() -> list[tuple[str, str]]:
    out = []
    for p in sorted((DATA / "icing").glob("*.toml")):
        doc = _doc(p)
        for t, v in doc.items():
            if isinstance(v, dict):
                out.append((p.stem, t))
                out += [(p.stem, f"{t}.{s}") for s, w in v.items() if isinstance(w, dict)]
        out.append((p.stem, ""))
    return out


@pytest.mark.parametrize(("stem", "table"), _icing_tables())
def test_a_misspelt_key_in_each_icing_table_is_an_error(tmp_path, stem, table):
    doc = _doc(DATA / "icing" / f"{stem}.toml")
    tbl = doc
    for part in filter(None, table.split(".")):
        tbl = tbl[part]
    if table == "k":
        pytest.skip("k' set names are free (wing, tail, all)")
    key = max(tbl, key=len)
    bad = _misspell(key)
    tbl[bad] = tbl.pop(key)
    name = f"{table}.{bad}" if table else bad
    pattern = (rf"key '{re.escape(name)}' (is unknown|is not an iceable derivative) "
               rf"\(did you mean '{re.escape(key)}'\?\)")
    _one_line_error("icing", _write(tmp_path, doc), pattern)


def test_icing_tables_of_the_other_model_are_errors(tmp_path):
    doc = _doc(DATA / "icing" / "bragg2000.toml")
    doc["linear"] = {"Cma": -0.1}
    _one_line_error("icing", _write(tmp_path, doc),
                    r"key 'linear' is a table of model = 'linear_time', not used by "
                    r"meta\.model = 'eta_k'")


def test_stall_tables_from_loop_is_an_error_not_a_recursion(tmp_path):
    # before: RecursionError
    doc = _doc(DATA / "icing" / "bragg2000.toml")
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    doc["meta"]["stall_tables_from"] = str(b)
    a.write_text(dumps(doc))
    doc["meta"]["stall_tables_from"] = str(a)
    b.write_text(dumps(doc))
    _one_line_error("icing", a, r"key 'meta\.stall_tables_from' .* loops back to this file")


@pytest.mark.parametrize(("data", "needle"), [
    ({"duration_s": 10, "titel": "x"}, "key 'titel' is unknown (did you mean 'title'?)"),
    ({"duration_s": 10, "model": {"icng": "all"}}, "key 'model.icng' is unknown (did you mean "
                                                   "'icing'?)"),
    ({"duration_s": 10, "initial": {"speed": 3}}, "key 'initial.speed' is unknown (did you "
                                                  "mean 'speed_m_s'?)"),
    ({"duration_s": 10, "params": {"mass": 5000}}, "key 'params.mass' is unknown (did you mean "
                                                   "'mass_kg'?)"),
    ({"duration_s": 10, "autopilot": {"altitude_hld": True}},
     "key 'autopilot.altitude_hld' is unknown (did you mean 'altitude_hold'?)"),
    ({"duration_s": 10, "autopilot": {"gains": {"rol": {}}}},
     "key 'autopilot.gains.rol' is unknown (did you mean 'roll'?)"),
    ({"duration_s": 10, "autopilot": {"gains": {"roll": {"k_ph": 1}}}},
     "key 'autopilot.gains.roll.k_ph' is unknown (did you mean 'k_phi'?)"),
    ({"duration_s": 10, "inputs": [{"target": "de", "shape": "step", "start_s": 1,
                                    "amplitude_deg": 1, "durration_s": 1}]},
     "key 'inputs[0].durration_s' is unknown"),
    ({"duration_s": 10, "safety": {"max_bank": 60}}, "key 'safety.max_bank' is unknown (did "
                                                     "you mean 'max_bank_deg'?)"),
    ({"duration_s": 10, "ice_counter": "froze"}, "must be one of live, frozen, got 'froze' "
                                                 "(did you mean 'frozen'?)"),
])
def test_a_misspelt_key_in_each_scenario_table_is_an_error(data, needle):
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(data, source="x.toml")
    msg = str(exc.value)
    assert needle in msg and msg.startswith("x.toml: key '") and "\n" not in msg, msg


# --------------------------------------------------------------------------- ranges
def _variant(tmp_path: Path, stem: str, old: str, new: str) -> Path:
    text = (DATA / "aircraft" / f"{stem}.toml").read_text()
    assert old in text, old
    p = tmp_path / f"{stem}_bad.toml"
    p.write_text(text.replace(old, new, 1))
    return p


@pytest.mark.parametrize(("stem", "old", "new", "pattern"), [
    # before: OverflowError (b^2 in the aspect ratio)
    ("citation2", "b_m = 15.911", "b_m = 1e200", r"key 'geometry\.b_m' must be in \[1, 120\] m, "
                                                 r"got 1e\+200"),
    # before: OverflowError
    ("citation2", "weight_N = 60500.0", "weight_N = 1e308",
     r"key 'mass\.weight_N' must be in \[1961\.33, 6\.86466e\+06\] N, got 1e\+308"),
    # before: numpy LinAlgError "Eigenvalues did not converge"
    ("citation2", "KXZ = 0.002", "KXZ = 1e308", r"key 'mass\.KXZ' must be in \[-1, 1\], got "
                                                r"1e\+308"),
    ("citation2", "KXZ = 0.002", "KXZ = 0.05",
     r"table \[mass\] inertia matrix is not positive definite: Ixx Izz must exceed Ixz\^2 "
     r"\(Ixx 3\.83e\+04, Izz 5\.697e\+04, Ixz 7\.958e\+04 kg m\^2\)"),  # body axes
    ("learjet24", "Ixz_kgm2 = 1762.6", "Ixz_kgm2 = 1e5", r"inertia matrix is not positive "
                                                         r"definite"),
    # before: ZeroDivisionError in K = CDa/(2 CL CLa)
    ("ce500", "CL = 1.1360", "CL = 0.0", r"key 'reference\.CL' must be positive, got 0 "
                                         r"\(allowed: \[0\.01, 3\]\)"),
    ("learjet24", "CL = 0.410", "CL = 0.0", r"key 'reference\.CL' must be positive, got 0"),
    # before: accepted
    ("citation2", "V_m_s = 125.0", "V_m_s = 1e-300", r"key 'reference\.V_m_s' must be in "
                                                     r"\[10, 400\] m/s, got 1e-300"),
    ("citation2", "e = 0.855", "e = 1e-310", r"key 'drag\.e' must be in \[0\.3, 1\.5\], got "
                                             r"1e-310"),
    ("citation2", "lapse_mach = [-0.4428, 0.6157]", "lapse_mach = [nan, 0.6157]",
     r"key 'engines\.lapse_mach\[0\]' must be a finite number, got nan"),
    ("citation2", "lapse_mach = [-0.4428, 0.6157]", "lapse_mach = [-3.0, 2.0]",
     r"key 'engines\.lapse_mach\[0\]' must be in \[-2, 2\], got -3"),
    ("citation2", "lapse_mach = [-0.4428, 0.6157]", "lapse_mach = [-1.9, 0.5]",
     r"key 'engines\.lapse_mach' = \[-1\.9, 0\.5\] makes the thrust factor .* <= 0 at Mach 1"),
    ("citation2", "y_m = [-1.6, 1.6]", "y_m = [-1.6, inf]",
     r"key 'engines\.y_m\[1\]' must be a finite number, got inf"),
    ("citation2", "y_m = [-1.6, 1.6]", "y_m = [-1.6, 9.0]",
     r"key 'engines\.y_m\[1\]' = 9 m lies outside the half span b/2 = 7\.9555 m"),
    ("citation2", "rudder_deg = [-25.0, 25.0]", "rudder_deg = [-inf, inf]",
     r"key 'limits\.rudder_deg\[0\]' must be a finite number, got -inf"),
    ("citation2", "elevator_deg = [-20.0, 15.0]", "elevator_deg = [5.0, 15.0]",
     r"key 'limits\.elevator_deg' must contain 0"),
    ("citation2", "throttle = [0.0, 1.0]", "throttle = [0.0, 1e9]",
     r"key 'limits\.throttle\[1\]' must be in \[0, 1\], got 1e\+09"),
    ("citation2", "thrust_sl_static_N = 11121.0", "thrust_sl_static_N = 1e5",
     r"thrust-to-weight ratio 2 T/\(m g0\) = 3\.31, outside \[0\.05, 1\.5\]"),
    ("citation2", "S_m2 = 30.00", "S_m2 = 1.5", r"aspect ratio b\^2/S = 168\.8, outside"),
    ("citation2", "weight_N = 60500.0", "weight_N = 1" + "0" * 400,
     r"key 'mass\.weight_N' must be a finite number, got an integer of 401 digits"),
    ("citation2", "count = 2", "count = 3", r"key 'engines\.count' must be 2"),
    ("citation2", "Cmq    = -8.79415", "Cmq    = -1e6",
     r"key 'derivatives\.Cmq' must be in \[-100, 100\] per rad, got -1e\+06"),
    # derived values are range-checked as the keys they replace
    ("ce500", "CZa = -5.1600", "CZa = -50.0",
     r"key 'derivatives\.CZa' gives a derived CLa = -CZa - CD_ref = 49\.89, outside "
     r"\[0\.5, 10\] 1/rad \(the range of 'lift\.CLa'\)"),
    ("ce500", "CXu = -0.2199", "CXu = 0.2199", r"key 'derivatives\.CXu' gives a derived "
                                               r"CD_ref = -CXu/2 = -0\.1\d*, outside"),
])
def test_numbers_that_broke_the_physics_are_refused(tmp_path, stem, old, new, pattern):
    _one_line_error("aircraft", _variant(tmp_path, stem, old, new), pattern)


def test_nan_and_inf_inside_stall_tables_are_refused(tmp_path):
    for where in ("aircraft", "icing"):
        base = (_own_stall(_doc(DATA / "aircraft" / "citation2.toml")) if where == "aircraft"
                else _doc(DATA / "icing" / "cunningham2012.toml"))
        for bad, pat in ((math.nan, "a finite number, got nan"),
                         (math.inf, "a finite number, got inf"), (-0.5, r"in \[0, 2\]")):
            doc = copy.deepcopy(base)
            doc["stall"]["lift"]["values"][2][7] = bad
            _one_line_error(where, _write(tmp_path, doc),
                            rf"key 'stall\.lift\.values\[2\]\[7\]' must be {pat}")
        doc = copy.deepcopy(base)
        doc["stall"]["moment"]["alpha_deg"][3] = math.nan
        _one_line_error(where, _write(tmp_path, doc),
                        r"key 'stall\.moment\.alpha_deg\[3\]' must be a finite number")
        doc = copy.deepcopy(base)
        doc["stall"]["lift"]["t_min"] = [0.0, 1.0]
        doc["stall"]["lift"]["values"] = doc["stall"]["lift"]["values"][:2]
        _one_line_error(where, _write(tmp_path, doc),
                        r"key 'stall\.lift\.t_min' must have at least 4 entries, got 2")
        doc = copy.deepcopy(base)
        doc["stall"]["moment"]["resample"] = [1e-6, 1e-6]
        _one_line_error(where, _write(tmp_path, doc),
                        r"key 'stall\.moment\.resample\[0\]' must be in \[0\.05, 10\] deg")


@pytest.mark.parametrize(("key", "value", "pattern"), [
    ("time.t_model_max_min", math.nan, r"must be a finite number, got nan"),
    ("band.melt_rate", -1.0, r"must be in \[0, 100\] min/min, got -1"),
    ("band.h_min_m", 6000.0, r"must be below band\.h_max_m = 5000 m"),
    ("drag.corner_width_deg", 0.0, r"must be positive, got 0"),
    ("lift.kL_per_min", -0.5, r"= -0\.5 gives a lift-curve factor 1 \+ kL t = -1\.5 <= 0"),
    ("linear.Cma", -1.0, r"must be between -1 \(exclusive\) and 10, got -1"),
])
def test_icing_numbers_are_range_checked(tmp_path, key, value, pattern):
    doc = _doc(DATA / "icing" / "cunningham2012.toml")
    t, k = key.split(".")
    doc[t][k] = value
    _one_line_error("icing", _write(tmp_path, doc), rf"key '{re.escape(key)}' {pattern}")


def test_eta_k_factor_must_stay_positive(tmp_path):
    doc = _doc(DATA / "icing" / "bragg2000.toml")
    doc["k"]["all"]["CD0"] = -20.0
    doc["eta"]["eta_final"] = 0.3
    _one_line_error("icing", _write(tmp_path, doc), r"key 'k\.all\.CD0' = -20 gives a factor "
                                                    r"1 \+ eta_final k' = -5 <= 0")


# --------------------------------------------------------------------------- scenarios
def _sc_error(data: dict, needle: str) -> str:
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(data, source="x.toml")
    msg = str(exc.value)
    assert msg.startswith("x.toml: key '") and "\n" not in msg, msg
    assert re.search(needle, msg), msg
    return msg


TABLE = {"target": "h_ref", "shape": "table", "start_s": 0.0, "times_s": [0.0, 10.0, 20.0],
         "values_m": [0.0, 10.0, 20.0]}


@pytest.mark.parametrize(("bad", "needle"), [
    ({"values_m": [0.0, math.nan, 1.0]}, r"'inputs\[0\]\.values_m\[1\]' must be a finite number, "
                                         r"got nan"),
    ({"times_s": [0.0, math.inf, 1.0]}, r"'inputs\[0\]\.times_s\[1\]' must be a finite number, "
                                        r"got inf"),
    ({"times_s": [-5.0, 10.0, 20.0]}, r"'inputs\[0\]\.times_s\[0\]' must be in \[0, 1e\+06\] s"),
    ({"times_s": [0.0, 20.0, 10.0]}, r"'inputs\[0\]\.times_s' must be strictly increasing"),
    ({"values_m": [0.0, 1.0]}, r"'inputs\[0\]\.values_m' must have 3 entries, got 2"),
])
def test_non_finite_or_malformed_input_tables_are_refused(bad, needle):
    _sc_error({"duration_s": 60.0, "inputs": [{**TABLE, **bad}]}, needle)


def test_ice_time_triggers_outside_the_model_range_are_refused():
    step = {"target": "de", "shape": "step", "amplitude_deg": 1.0}
    _sc_error({"duration_s": 900.0, "inputs": [{**step, "at_ice_min": 12.0}]},
              r"'inputs\[0\]\.at_ice_min' must be at most the icing model's t_model_max_min = "
              r"10 min, got 12")
    _sc_error({"duration_s": 60.0, "inputs": [{**step, "at_ice_min": -1.0}]},
              r"'inputs\[0\]\.at_ice_min' must be in \[0, 60\] min, got -1")
    _sc_error({"duration_s": 60.0, "initial": {"t_ice_min": 30.0}},
              r"'initial\.t_ice_min' must be at most the icing model's t_model_max_min")


def test_unreachable_triggers_are_reported():
    step = {"target": "de", "shape": "step", "amplitude_deg": 1.0}
    with pytest.warns(ScenarioWarning, match=r"x\.toml: key 'inputs\[0\]\.at_ice_min' = 5 min is "
                                             r"unreachable: the counter reaches at most 1 min"):
        parse_scenario({"duration_s": 60.0, "inputs": [{**step, "at_ice_min": 5.0}]},
                       source="x.toml")
    with pytest.warns(ScenarioWarning, match=r"the counter is frozen at 2 min"):
        parse_scenario({"duration_s": 60.0, "ice_counter": "frozen", "initial": {"t_ice_min": 2.0},
                        "inputs": [{**step, "at_ice_min": 3.0}]}, source="x.toml")
    with pytest.warns(ScenarioWarning, match=r"is below initial\.t_ice_min = 4 min: the input "
                                             r"fires at t = 0"):
        parse_scenario({"duration_s": 60.0, "initial": {"t_ice_min": 4.0},
                        "inputs": [{**step, "at_ice_min": 3.0}]}, source="x.toml")
    with pytest.warns(ScenarioWarning, match=r"'inputs\[0\]\.start_s' = 90 s is after the end"):
        parse_scenario({"duration_s": 60.0, "inputs": [{**step, "start_s": 90.0}]},
                       source="x.toml")


@pytest.mark.parametrize(("params", "needle"), [
    ({"h_ice_min_m": 6000.0}, r"'params\.h_ice_min_m' gives an empty icing band: h_ice_min_m = "
                              r"6000 m must be below h_ice_max_m = 5000 m"),
    ({"h_ice_min_m": 3000.0, "h_ice_max_m": 3000.0}, r"empty icing band"),
    ({"h_ice_max_m": 100.0}, r"'params\.h_ice_max_m' gives an empty icing band"),
    ({"mass_kg": 0.0}, r"'params\.mass_kg' must be positive, got 0 \(allowed: \[200, 700000\] "
                       r"kg\)"),
    ({"mass_kg": 1e30}, r"'params\.mass_kg' must be in \[200, 700000\] kg"),
    ({"melt_rate": math.nan}, r"'params\.melt_rate' must be a finite number"),
])
def test_meaningless_parameters_are_refused(params, needle):
    _sc_error({"duration_s": 60.0, "params": params}, needle)


def test_dt_beyond_rk4_stability_is_refused():
    # before: accepted; 5 s gave a numerical "departure" at 282,000 deg/s
    assert DT_MAX_S == 0.1
    _sc_error({"duration_s": 60.0, "dt_s": 5.0},
              r"'dt_s' must be between 0 \(exclusive\) and 0\.1 s, got 5")
    _sc_error({"duration_s": 60.0, "dt_s": 0.0}, r"'dt_s' must be positive, got 0 \(allowed: "
                                                 r"\(0, 0\.1\] s\)")
    assert parse_scenario({"duration_s": 60.0, "dt_s": 0.1}).n_steps == 600


def test_duration_must_be_a_whole_number_of_steps():
    # before: 10 s at 0.03 s ran 333 steps (9.99 s) without a word
    _sc_error({"duration_s": 10.0, "dt_s": 0.03},
              r"'duration_s' = 10 s is not a whole number of steps dt_s = 0\.03 s \(333\.333 "
              r"steps\); use 9\.99 s or 10\.02 s")
    assert parse_scenario({"duration_s": 60.0, "dt_s": 0.02}).n_steps == 3000  # 60/0.02 rounds


@pytest.mark.parametrize(("data", "steps"), [
    ({"duration_s": 1e9}, "5e\\+10"), ({"duration_s": 60.0, "dt_s": 1e-9}, "6e\\+10"),
    ({"duration_s": 60.0, "dt_s": 1e-300}, "6e\\+301"),
    ({"duration_s": 20_000.04, "dt_s": 0.02}, "1e\\+06"),
])
def test_runs_too_long_for_memory_are_refused_with_the_step_count(data, steps):
    _sc_error(data, rf"'duration_s' = .* would take {steps} steps, more than {MAX_STEPS}")
    ok = parse_scenario({"duration_s": MAX_STEPS * 0.02, "linearize_every_s": 0})
    assert ok.n_steps == MAX_STEPS


def test_scenario_model_keys_are_validated():
    _sc_error({"duration_s": 60.0, "model": {"icing": "everything"}},
              r"'model\.icing' must be one of nominal, all")
    _sc_error({"duration_s": 60.0, "model": {"icing_model": "nasa"}},
              r"'model\.icing_model' names an icing model that cannot be used: unknown icing "
              r"model 'nasa'")
    _sc_error({"duration_s": 60.0, "linearize_every_s": 0.001},
              r"'linearize_every_s' must be 0 \(off\) or at least dt_s = 0\.02 s")


# --------------------------------------------------------------------------- criteria
@pytest.mark.parametrize(("old", "new", "pattern"), [
    ("zeta_min = 0.35\nzeta_max = 1.30", "zeta_mn = 0.35\nzeta_max = 1.30",
     r"key 'short_period\.damping\[0\]\.zeta_mn' is unknown \(did you mean 'zeta_min'\?\)"),
    ("tau_max_level1 = 1.0", "tau_max_level1 = nan",
     r"key 'roll_mode\[0\]\.tau_max_level1' must be a finite number, got nan"),
    ("delay_max_level2 = 0.20\n", "", r"key 'response_delay\.delay_max_level2' is missing"),
    ("level1_chr = [1.0, 3.5]", "level1_chr = [3.5, 1.0]",
     r"key 'levels\.cooper_harper\.level1_chr' must have min < max"),
    ("zeta_min = 0.35\nzeta_max = 1.30", "zeta_min = 1.5\nzeta_max = 1.30",
     r"zeta_min' = 1\.5 must not exceed zeta_max = 1\.3"),
])
def test_criteria_file_is_validated(tmp_path, old, new, pattern):
    text = criteria_path().read_text(encoding="utf-8")
    assert old in text
    p = tmp_path / "crit.toml"
    p.write_text(text.replace(old, new, 1), encoding="utf-8")
    _one_line_error("criteria", p, pattern)


def test_criteria_rule_rows_cover_every_class_category_and_level(tmp_path):
    text = criteria_path().read_text(encoding="utf-8")
    i = text.index("[[short_period.damping]]")
    j = text.index("[[short_period.damping]]", i + 1)
    p = tmp_path / "crit.toml"
    p.write_text(text[:i] + text[j:], encoding="utf-8")  # before: RuntimeError in casice.hq
    _one_line_error("criteria", p, r"key 'short_period\.damping' has 0 rows for class I, "
                                   r"category A, Level 1; casice\.hq needs exactly one")


# --------------------------------------------------------------------------- the reader
def test_range_messages():
    assert Range(1, 120, "m").violation(1e200) == "must be in [1, 120] m, got 1e+200"
    assert Range(1, 120, "m").violation(0.0) == "must be positive, got 0 (allowed: [1, 120] m)"
    assert Range(0, math.inf, "s", lo_open=True).violation(-1) == "must be > 0, got -1"
    assert (Range(0, 0.1, "s", lo_open=True).violation(0.5)
            == "must be between 0 (exclusive) and 0.1 s, got 0.5")
    assert (Range(-80, 80, "deg", lo_open=True, hi_open=True).violation(80.0)
            == "must be between -80 and 80 deg (both exclusive), got 80")
    assert (Range(0, 80, "deg", hi_open=True).violation(80)
            == "must be between 0 and 80 deg (exclusive), got 80")
    assert Range(0, 0.1, "s", lo_open=True).violation(0.1) is None
    assert not Range(-1, 1).contains(math.nan)
    assert suggest("throtle", ["throttle", "rudder_deg"]) == "throttle"
    assert suggest("span_m", ["S_m2", "b_m", "c_m"]) is None  # no misleading guess


def test_docs_state_every_range():
    """docs/aircraft-format.md carries the ranges tables generated from the code."""
    text = (DOCS / "aircraft-format.md").read_text(encoding="utf-8")
    for mod in (aircraft_mod, icing_mod, scenarios_mod):
        assert ranges_markdown(mod.RANGES) in text, mod.__name__
    for key, what in aircraft_mod.DERIVED_CHECKS:
        assert what in text, key
