"""The report's text follows its data: every sentence function against hand-made data, a
sentence that contradicts its data fails :func:`casice.report.verify`, and a report run from
Python names the class, the category and the measured loss of level flight."""

from __future__ import annotations

import copy
import json
from dataclasses import replace

import pytest

import casice
from casice.report import Sentence, prose, run_report, verify
from casice.report.prose import GENERATORS


# ------------------------------------------------------------------------- compare
@pytest.mark.parametrize("iced, word", [(12.52, "1.8 % stronger"), (12.08, "1.8 % weaker")])
def test_compare_both_directions(iced, word):
    s = prose.compare("the roll-rate peak", 12.3, iced, "deg/s", higher_is="stronger")
    assert s.text == f"The roll-rate peak is {word} with ice (12.3 -> {iced:g} deg/s)."
    assert s.kind == "compare" and verify(s)


def test_compare_tie_and_missing():
    assert "unchanged" in prose.compare("x", 1.0, 1.004).text
    assert "higher" in prose.compare("x", 1.0, 1.006).text
    assert prose.compare("x", 0.0, 0.0).text.startswith("X is unchanged")
    assert prose.compare("x", None, 1.0).text == "X cannot be compared with ice: no clean value."
    assert "no iced value" in prose.compare("x", 1.0, float("nan")).text
    assert "no clean and iced value" in prose.compare("x", None, None).text
    with pytest.raises(ValueError, match="higher_is"):
        prose.compare("x", 1.0, 2.0, higher_is="bigger-ish")


def test_compare_negative_values_and_words():
    # a spiral time constant of -124 s becoming -177 s is lower (more negative)
    s = prose.compare("the spiral time constant", -123.7, -176.8, "s", higher_is="higher",
                      when="at 3.14 min")
    assert s.text == "The spiral time constant is 42.9 % lower at 3.14 min (-123.7 -> -176.8 s)."
    assert "longer" in prose.compare("t", 1.0, 2.0, higher_is="longer").text
    assert "shorter" in prose.compare("t", 2.0, 1.0, higher_is="longer").text


def test_compare_series_mixed_directions_and_gaps():
    s = prose.compare_series("the pitch-rate peak", 10.0, [[2, 9.0], [4, 10.02], [6, 11.0],
                                                           [8, None]], "deg/s",
                             higher_is="stronger")
    assert s.text == ("The pitch-rate peak (clean 10 deg/s) is 10.0 % weaker after 2 min, "
                      "unchanged after 4 min, 10.0 % stronger after 6 min and not available "
                      "after 8 min of ice.")
    assert "no iced case" in prose.compare_series("x", 1.0, []).text
    assert "no clean value" in prose.compare_series("x", None, [[1, 2.0]]).text


# ---------------------------------------------------------------------- modes, levels
def test_most_degraded_single_tie_none_and_missing():
    one = prose.most_degraded({"dutch_roll": [0.1316, 0.1261], "phugoid": [0.0543, 0.1425]},
                              t_ice_min=3.14)
    assert one.text == ("The Dutch-roll damping ratio degrades most between clean and 3.14 min: "
                        "by -4.2 % (0.1316 -> 0.1261).")
    tie = prose.most_degraded({"dutch_roll": [0.1, 0.09], "phugoid": [0.2, 0.181],
                               "short_period": [0.5, 0.6]})
    assert tie.text.startswith("The Dutch-roll and phugoid damping ratios degrade most with ice")
    none = prose.most_degraded({"dutch_roll": [0.1, 0.11], "phugoid": [0.05, 0.0499]})
    assert none.text == ("No damping ratio degrades with ice: the smallest change is the "
                         "phugoid damping ratio's -0.2 %.")
    assert prose.most_degraded({"roll": [None, 1.0]}).text == (
        "No damping ratio can be compared with ice.")


def test_level_changes_drop_improve_none_missing():
    s = prose.level_changes({"short_period": [1, 2], "spiral": [2, 1], "roll": [1, 1]}, 3.14)
    assert s.text == ("Between clean and 3.14 min, the short-period mode drops from Level 1 to "
                      "Level 2; the spiral mode improves from Level 2 to Level 1.")
    assert prose.level_changes({"roll": [2, 2]}).text == (
        "No mode changes Level with ice (worst Level 2).")
    assert prose.level_changes({"roll": [None, 1]}).text == "No mode can be graded with ice."


@pytest.mark.parametrize("cls, cat", [("II-L", "B"), ("I", "A"), ("IV", "C")])
def test_grading_basis_names_the_class_and_category(cls, cat):
    s = prose.grading_basis(cls, cat)
    assert f"Class {cls} (" in s.text and f"Category {cat} (" in s.text
    assert s.text.count("(") == 2 and verify(s)


def test_phugoid_damping_explains_drag_only_when_it_applies():
    assert prose.phugoid_damping(0.05, 0.14, 3.14, True).text.endswith(
        "(0.05 -> 0.14): the extra drag damps it.")
    assert "drag" not in prose.phugoid_damping(0.05, 0.14, 3.14, False).text
    assert "drag" not in prose.phugoid_damping(0.05, 0.04, 3.14, True).text
    assert "unchanged" in prose.phugoid_damping(0.05, 0.05, 3.14, True).text


# ------------------------------------------------------------------ trim and flight
def test_trim_loss_lost_never_and_clean():
    lost = prose.trim_loss(3.1433, "throttle", 10.0, 4450.0, 125.0)
    assert lost.text == ("Level flight at 125 m/s and 4450 m is lost after **3.14 min** in "
                         "icing, when the throttle reaches its limit.")
    never = prose.trim_loss(None, None, 10.0, 12192.0, 206.35)
    assert "never lost" in never.text and "0" in never.text and "10 min" in never.text
    assert "even clean" in prose.trim_loss(0.0, "throttle", 10.0, 4450.0, 125.0).text


def test_drag_caveat_follows_the_preset_and_the_binding_limit():
    assert "**Caveat.** This loss-of-trim time depends on the drag factor kD" in \
        prose.drag_caveat(3.14, "throttle", True, 0.4375).text
    assert "do not depend" in prose.drag_caveat(None, None, False, 0.4375).text
    assert "elevator limit" in prose.drag_caveat(2.0, "elevator", True, 0.4375).text
    assert "0.4375 /min" in prose.drag_caveat(None, None, True, 0.4375).text


def test_speed_range_and_pockets():
    s = prose.speed_range(4450, [[0, 70, 210], [1, 75, 200], [3, 95, 120], [3.5, None, None]])
    assert s.text == ("The level-flight speed range at 4450 m shrinks between 0 and 3 min of ice: "
                      "the lowest speed rises from 70 to 95 m/s and the highest speed falls from "
                      "210 to 120 m/s; from 3.5 min on there is no level flight at 4450 m.")
    same = prose.speed_range(1500, [[0, 70, 210], [5, 70, 210]])
    assert "keeps its width" in same.text and "stays at 70" in same.text
    assert "no level flight" in prose.speed_range(1500, [[0, None, None]]).text
    assert "no studied ice time" in prose.pockets(4450, []).text
    assert "at 2 and 2.5 min" in prose.pockets(4450, [2.0, 2.5]).text


def test_descent_start_says_why():
    s = prose.descent_start([[2, 0], [4, -3], [6, -9]], 3.14)
    assert s.text == ("The 4 and 6 min cases start from a steady descent (-3 and -9 deg): level "
                      "flight at this speed is lost after 3.14 min of ice.")
    assert "stays trimmable" in prose.descent_start([[4, -3]], None).text
    assert "only after 5.00 min" in prose.descent_start([[4, -3]], 5.0).text
    assert prose.descent_start([[2, 0]], 3.14).text == "Every case starts from level flight."


def test_level_flight_run_with_and_without_saturation():
    s = prose.level_flight_run(3.15, 3.14, 125.0, 77.2, 28.2, "stall: alpha ... at t = 293 s")
    assert s.text.startswith("The autopilot holds altitude and speed until the throttle "
                             "saturates at t_ice = 3.15 min (trim: level flight lost after 3.14 "
                             "min); then the speed falls to 77 m/s, 28 m of altitude are lost")
    assert prose.level_flight_run(None, None, 125.0, 124.8, 0.2, "completed").text == (
        "The throttle does not saturate during the run; the run completes.")


def test_factor_changes_trend_agreement_recovery():
    f = prose.factor_changes({"Cm_alpha": 0.9, "Cn_beta": 0.8, "Cl_beta": 1.1, "CY_p": 1.0}, 5)
    assert f.text == ("After 5 min of ice, Cn_beta and Cm_alpha are weakened by 10-20 %; Cl_beta "
                      "grows by 10.0 %; the others are unchanged.")
    assert "no icing factor differs" in prose.factor_changes({"Cl_p": 1.0}, 5).text
    assert "grows with" in prose.trend("kD", [0, 4, 8], [1, 2, 3], "angle of attack").text
    assert "falls with" in prose.trend("kD", [0, 4, 8], [3, 2, 1], "angle of attack").text
    assert "does not change" in prose.trend("kD", [0, 8], [1, 1], "angle of attack").text
    assert "not monotonic" in prose.trend("kD", [0, 4, 8], [1, 3, 1], "angle of attack").text
    assert "fewer than two" in prose.trend("kD", [0], [1], "angle of attack").text
    assert " agree: " in prose.agreement("A and B", 1e-12, 1e-9).text
    assert "differ by up to 3.2 %" in prose.agreement("A and B", 0.032, 0.01).text
    assert "cannot be compared" in prose.agreement("A and B", None, 0.01).text
    r = prose.recovery("the damping", 0.13, 0.12, 0.13, 2.2, 0.0)
    assert "recovers fully" in r.text
    r = prose.recovery("the damping", 0.1287, 0.1244, 0.1239, 2.2, 0.0, "", 4800.0, 5400.0)
    assert "moves further" in r.text and "part of the difference" in r.text


def test_windows_name_each_part_and_the_descent():
    ws = [{"part": "requested", "label": "level flight", "t_start_min": 0.0,
           "t_end_min": 3.1433, "end_reason": "throttle", "gamma_deg_range": [0.0, 0.0],
           "n_points": 8},
          {"part": "fallback", "label": "full-throttle descent", "t_start_min": 3.5,
           "t_end_min": 10.0, "end_reason": None, "gamma_deg_range": [-0.96, -5.13],
           "n_points": 14},
          {"part": "online", "label": "online", "t_start_min": 0.0, "t_end_min": 4.89,
           "end_reason": "stall", "gamma_deg_range": None, "n_points": 30}]
    s = prose.windows(ws)
    assert s.text == ("The analysis covers level flight 0-3.14 min; full-throttle descent to 10 "
                      "min (flight-path angle -0.96 to -5.13 deg); online to the stall at 4.89 "
                      "min.")
    assert prose.windows(ws[:1], "the run").text == "The run covers level flight 0-3.14 min."
    assert "no ice time" in prose.windows([]).text
    assert verify(s)


def test_level_timeline_changes_none_and_missing():
    s = prose.level_timeline("the study", [0, 1, 2, 3, 4],
                             {"phugoid": [1, 1, 2, 3, 1], "dutch_roll": [1, 1, 1, 1, 1]})
    assert s.text == ("Along the study the phugoid mode (first Level 1) is Level 2 at 2 min and "
                      "Level 3 at 3 min; the other modes keep their first Level (1).")
    assert prose.level_timeline("x", [0, 1], {"roll": [2, 2]}).text == (
        "Along x every mode keeps its first Level (2).")
    assert prose.level_timeline("x", [0, 1], {"roll": [None, None]}).text == (
        "Along x no mode is graded.")
    t = prose.level_timeline("the run", [0, 10, 20], {"spiral": [None, 1, 2]}, "time", "s")
    assert "Level 2 at 20 s" in t.text and "first Level 1" in t.text


def test_dominant_channel_share_runner_up_and_opposition():
    s = prose.dominant_channel("the Dutch-roll damping ratio",
                               {"lift": 0.0018, "drag": -0.0002, "lateral": -0.0144}, -0.0131, 5)
    assert s.text.startswith("After 5 min of ice the lateral channel moves the Dutch-roll "
                             "damping ratio most: -0.0144 of the -0.0131 change")
    assert s.text.endswith("lift works against it.")
    two = prose.dominant_channel("x", {"lift": 0.5, "drag": 0.4}, 0.9, 3)
    assert "then drag (+0.4)" in two.text
    assert "does not change" in prose.dominant_channel("x", {"lift": 0.0}, 0.0, 3).text
    assert "cannot be split" in prose.dominant_channel("x", {"lift": None}, None, 3).text


def test_consensus_all_some_none():
    f = "the {} damping ratio degrades most"
    assert prose.consensus(f, {"exact": "dutch_roll", "thesis": "dutch_roll"}, "exact").text \
        == "Every method finds that the Dutch-roll damping ratio degrades most."
    s = prose.consensus(f, {"exact": "dutch_roll", "thesis": "dutch_roll", "frozen": "phugoid"},
                        "exact")
    assert s.text.endswith("degrades most, except frozen (phugoid).")
    assert prose.consensus(f, {"exact": "dutch_roll", "frozen": "phugoid"}, "exact").text == (
        "Only the exact method finds that the Dutch-roll damping ratio degrades most; frozen "
        "(phugoid) differ.")
    assert "gives no value" in prose.consensus(f, {"exact": None}, "exact").text


def test_thesis_agreement_cells():
    assert prose.agrees_trim_loss(3.14, "throttle").text == "yes"
    assert prose.agrees_trim_loss(None, None).text == "no"
    assert prose.agrees_trim_loss(3.14, "elevator").text == "no"
    assert prose.agrees_most_degraded("dutch_roll", 1.6).text.startswith("partly")
    assert prose.agrees_most_degraded("phugoid", None).text == "yes"
    assert prose.agrees_most_degraded("short_period", -0.1).text == "no"
    assert prose.agrees_level_drop({"short_period": [1, 2]}).text == "yes"
    assert prose.agrees_level_drop({"short_period": [1, 1]}).text == "no"
    assert prose.agrees_level_flight(3.15, 28.0, 125.0, 77.0).text == "yes"
    assert prose.agrees_level_flight(None, 28.0, 125.0, 77.0).text == "no"


def test_every_generator_is_registered_and_exported():
    assert set(GENERATORS) <= set(prose.__all__)
    for name, fn in GENERATORS.items():
        assert fn.__name__ == name


# ------------------------------------------------------------------ verify
def test_verify_catches_a_sentence_that_contradicts_its_data():
    # the old hand-written doublet sentence beside the measured roll-rate peak that grows
    data = {"name": "the roll-rate peak", "clean": 12.3, "iced": 12.52, "unit": "deg/s",
            "higher_is": "stronger", "when": "with ice", "tol": 0.005}
    said = Sentence("The roll-rate peak is 1.8 % weaker with ice (12.3 -> 12.52 deg/s).",
                    "compare", data)
    assert not verify(said)
    assert verify(GENERATORS["compare"](**data))
    assert not verify(Sentence("x", "no_such_kind", {}))
    assert not verify(Sentence("x", "compare", {"bad": 1}))


@pytest.fixture(scope="module")
def modes_result():
    """A real modal study (clean and the last trimmable point) as the report's stage has it."""
    from casice.analysis.modes_study import modes_vs_ice, relative_changes
    from casice.report.stages.modes import ModesResult
    from casice.trimming.api import max_exposure

    m = casice.build_model("citation2")
    t = max_exposure(m, altitude_m=4450.0, speed_m_s=125.0).t_max_min
    study = modes_vs_ice(m, 4450.0, 125.0, ice_times_min=[0.0, t])
    return ModesResult(study, relative_changes(study), 60.0, "II-L", "B", True)


def test_findings_from_real_data_fail_when_one_number_is_corrupted(modes_result):
    from casice.report.stages import modes as stage

    said = stage.sentences(None, modes_result)
    assert all(verify(s) for s in said.values())
    assert "Dutch-roll damping ratio degrades most" in said["worst"].text
    # corrupt one number of the data: the iced Dutch-roll damping ratio, 20 % higher
    rows = copy.deepcopy(modes_result.changes)
    (dr,) = [r for r in rows if r["mode"] == "dutch_roll" and r["parameter"] == "zeta"]
    dr["last"] *= 1.2
    fresh = stage.sentences(None, replace(modes_result, changes=rows))
    # the sentences that state the Dutch-roll damping no longer match the (corrupted) data ...
    assert not verify(said["worst"], fresh["worst"].data)
    assert not verify(said["agrees_worst"], fresh["agrees_worst"].data)
    # ... the ones about other numbers still do
    assert verify(said["phugoid"], fresh["phugoid"].data)
    assert verify(said["levels"], fresh["levels"].data)
    assert verify(said["basis"], fresh["basis"].data)


# ------------------------------------------------------------------ a report from Python
@pytest.fixture(scope="module")
def lateral_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("lj")
    model = casice.build_model("learjet24", icing="lateral")
    return run_report(model, out, quick=True, aircraft_class="I", category="A")


def test_report_from_python_follows_class_category_and_the_trim(lateral_report):
    res = lateral_report
    assert res.exit_code == 0 and res.ok, res.summary["stages"]
    # the glossary appendix defines every class and category; the rest follows the run's
    md = res.report_md.read_text().split('<a id="glossary"></a>')[0]
    assert "Class I (" in md and "Category A (" in md
    assert "Class II-L" not in md and "Category B" not in md
    tr = res.summary["trim"]
    if tr["t_trim_lost_min"] is None:  # the lateral preset leaves the drag clean
        assert "is never lost in the studied range" in md
        assert "do not depend on the drag factor kD" in md
    else:
        assert f"**{tr['t_trim_lost_min']:.2f} min**" in md
    assert "level flight cannot be trimmed beyond about 3 minutes" not in md
    assert res.summary["modes"]["aircraft_class"] == "I"
    assert json.loads(res.summary_json.read_text())["category"] == "A"
    for group in res.summary["sentences"].values():
        for s in group:
            assert verify(s) and s["text"] in md
