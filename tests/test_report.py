"""``casice report --quick``: every section, figure and table exists and agrees with the CLI."""

from __future__ import annotations

import csv
import json
import re

import pytest

from casice.cli import main


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    assert main(["report", "--quick", "--out", str(out)]) == 0
    return out


def test_report_files_exist(report):
    html = (report / "index.html").read_text()
    md = (report / "report.md").read_text()
    summary = json.loads((report / "data" / "summary.json").read_text())
    for key, status in summary["stages"].items():  # a default install has every section
        assert status == "ok", (key, status, summary["skipped_stages"].get(key))
    assert summary["skipped_stages"] == {}
    for title in ("The aircraft and the icing model", "Trim vs ice time",
                  "Comparison with the thesis", "Performance of this run"):
        assert title in html and title in md
    # every figure the Markdown references exists and is embedded in the HTML
    figs = re.findall(r"!\[[^\]]*\]\((figures/[^)]+\.png)\)", md)
    assert len(figs) >= 6
    for f in figs:
        assert (report / f).stat().st_size > 1000
    assert html.count("data:image/png;base64,") == len(figs)
    assert not re.search(r"<img[^>]+src='(?!data:)", html)  # no external image references
    for name in ("trim_vs_ice.csv", "speed_envelope.csv", "aero_curves.csv", "icing_factors.csv",
                 "timings.csv"):
        with open(report / "data" / name) as f:
            assert len(list(csv.reader(f))) > 2, name


def test_summary_agrees_with_trim_cli(report, capsys):
    summary = json.loads((report / "data" / "summary.json").read_text())
    rows = summary["trim"]["rows"]
    times = [r["t_ice_min"] for r in rows]
    assert main(["trim", "--ice-times", f"0:{times[-1]}:{times[1] - times[0]}", "--json"]) == 0
    pts = json.loads(capsys.readouterr().out)
    assert [p["t_ice_min"] for p in pts] == pytest.approx(times)
    for r, p in zip(rows, pts, strict=True):
        assert r["feasible"] == p["feasible"]
        if r["feasible"]:
            assert r["throttle"] == pytest.approx(p["throttle"][0], rel=1e-9)
            assert r["alpha_deg"] == pytest.approx(p["alpha_deg"], rel=1e-9)
        else:
            assert r["binding"] == p["binding"] == "throttle"
    assert summary["trim"]["binding"] == "throttle"
    assert times[sum(r["feasible"] for r in rows) - 1] <= summary["trim"]["t_trim_lost_min"]


def test_report_unwritable_folder(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["report", "--quick", "--out", str(blocker / "sub")]) == 2
    # the check every command makes (casice.io.fileio.check_writable_dir), before the model
    err = capsys.readouterr().err
    assert "--out: output folder" in err and f"{blocker} is a file, not a folder" in err


def test_summary_agrees_with_modes_cli(report, capsys):
    summary = json.loads((report / "data" / "summary.json").read_text())["modes"]
    for key in ("clean", "last"):
        ref = summary[key]
        assert main(["modes", "--ice-time", repr(ref["t_ice_min"]), "--json"]) == 0
        (pt,) = json.loads(capsys.readouterr().out)
        assert pt["feasible"] and pt["levels"] == ref["levels"]
        assert pt["cap"] == pytest.approx(ref["cap"], rel=1e-9)
        for mode, vals in ref["modes"].items():
            for q in ("wn_rad_s", "zeta", "tau_s", "t_double_s", "period_s"):
                if q in vals:
                    assert pt["modes"][mode][q] == pytest.approx(vals[q], rel=1e-9), (mode, q)
    assert summary["t_last_trimmable_min"] == pytest.approx(
        json.loads((report / "data" / "summary.json").read_text())["trim"]["t_trim_lost_min"])


def test_report_sections_all_present(report):
    """The main flow first, then the reference material in the appendix (issue 25)."""
    md = (report / "report.md").read_text()
    main = ["The aircraft and the icing model", "Trim vs ice time", "Modes and handling qualities",
            "Flight scenarios", "Modes over the whole exposure",
            "Which icing channel moves which mode", "Comparison with the thesis",
            "What the answer is worth: uncertain icing factors",
            "During the encounter: live margins, protection and the escape",
            "Abnormal conditions in icing: turbulence and failures", "Ice from the weather"]
    appendix = ["Derivative verification", "Nominal modes vs textbooks",
                "The thesis's method beside the exact one", "Glossary", "Performance of this run"]
    for n, title in enumerate(main, start=1):
        assert f"## {n}. {title}" in md, title
    for n, title in enumerate(appendix):
        assert f"## {chr(ord('A') + n)}. {title}" in md, title
    assert md.index("## Key findings") < md.index("## 1. ") < md.index("# Appendix") \
        < md.index("## A. Derivative verification")
    for name in ("derivatives_clean.csv", "modes_vs_ice.csv", "relative_change.csv",
                 "scenario_level_flight_icing.csv", "scenario_doublets_clean.csv",
                 "modes_whole_exposure.csv", "online_levels.csv", "nominal_modes.md",
                 "thesis_method_side_by_side.csv", "attribution.csv"):
        assert (report / "data" / name).stat().st_size > 100, name


def _stub_stages(monkeypatch, failing_key, exc):
    """Keep the report fast: the aircraft stage runs for real, the others are stand-ins."""
    from dataclasses import replace

    import casice.report.stages as st

    def boom(ctx):
        raise exc

    def quiet(ctx, result, sec):
        sec.p("stand-in stage")

    stages = []
    for s in st.STAGES:
        if s.key == failing_key:
            stages.append(replace(s, compute=boom))
        elif s.key == "aircraft":
            stages.append(s)
        else:
            stages.append(replace(s, compute=lambda ctx: None, write=quiet, summary=None))
    monkeypatch.setattr(st, "STAGES", stages)


def test_failing_stage_is_named_and_the_rest_is_written(monkeypatch, tmp_path, capsys):
    _stub_stages(monkeypatch, "modes", RuntimeError("eigenvalues on fire"))
    assert main(["report", "--quick", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "stage(s) failed: modes" in err
    summary = json.loads((tmp_path / "data" / "summary.json").read_text())
    assert summary["failed_stages"] == ["modes"] and summary["stages"]["aircraft"] == "ok"
    html = (tmp_path / "index.html").read_text()
    assert "This stage failed: RuntimeError: eigenvalues on fire" in html
    assert (tmp_path / "figures" / "icing_factors.png").stat().st_size > 1000
    assert not list(tmp_path.rglob(".*.png")) and not list(tmp_path.rglob(".*.tmp*"))


def test_interrupted_run_exits_130_and_keeps_finished_stages(monkeypatch, tmp_path, capsys):
    _stub_stages(monkeypatch, "trim", KeyboardInterrupt())
    assert main(["report", "--quick", "--out", str(tmp_path)]) == 130
    assert "interrupted during stage 'trim'" in capsys.readouterr().err
    summary = json.loads((tmp_path / "data" / "summary.json").read_text())
    assert summary["interrupted_stage"] == "trim"
    assert summary["stages"]["aircraft"] == "ok"
    assert summary["stages"]["modes"] == "not run"
    assert (tmp_path / "data" / "aero_curves.csv").stat().st_size > 100
    # no temporary files left behind by the atomic writers
    assert not [p for p in tmp_path.rglob("*") if p.name.startswith(".")]


#: The sections that genuinely cannot run for an aircraft, each with the start of its one-line
#: reason (the Learjet 24 has neither the TU Delft textbook data nor stall tables).
DOCUMENTED_SKIPS = {
    "learjet24": {"textbook": "the TU Delft textbook models and the flight-test data are those "
                              "of the Citation II",
                  "encounter": "aircraft 'learjet24' has no stall tables"},
    "lateral": {},
}


@pytest.mark.slow
@pytest.mark.parametrize("argv", [["--aircraft", "learjet24"], ["--icing", "lateral"]])
def test_report_for_other_aircraft_and_presets(tmp_path, argv):
    """Exactly the documented sections skip, each saying why in one line; the rest are ok."""
    assert main(["report", "--quick", "--out", str(tmp_path), *argv]) == 0
    summary = json.loads((tmp_path / "data" / "summary.json").read_text())
    expect = DOCUMENTED_SKIPS[argv[1]]
    assert {k for k, s in summary["stages"].items() if s != "ok"} == set(expect)
    assert set(summary["skipped_stages"]) == set(expect)
    for key, start in expect.items():
        assert summary["skipped_stages"][key].startswith(start), key
        assert "\n" not in summary["skipped_stages"][key]
    assert (tmp_path / "index.html").stat().st_size > 10000


def test_every_generated_sentence_matches_its_data_and_is_in_the_report(report):
    from casice.report import verify

    md = (report / "report.md").read_text()
    summary = json.loads((report / "data" / "summary.json").read_text())
    sentences = [s for group in summary["sentences"].values() for s in group]
    assert len(sentences) >= 20
    kinds = {s["kind"] for s in sentences}
    assert {"trim_loss", "most_degraded", "grading_basis", "compare_series"} <= kinds
    for s in sentences:
        assert verify(s), s
        assert s["text"] in md, s["text"]
    # the headline numbers and the sentences that state them are the same numbers
    # (one trim_loss sentence states the other icing data set's loss, issue 25: it is that
    # set's number, from summary["trim"]["other_icing"])
    other = (summary["trim"].get("other_icing") or {}).get("t_trim_lost_min", "none")
    losses = [s for s in sentences if s["kind"] == "trim_loss"]
    own = [s for s in losses if s["data"]["t_lost_min"] != other]
    assert own and all(s["data"]["t_lost_min"] == summary["trim"]["t_trim_lost_min"]
                       for s in own)
    assert len(losses) - len(own) == (other != "none")
    assert "Class II-L" in md and "Category B" in md


def test_report_files_are_ordinary_files(report):
    import os
    import stat

    umask = os.umask(0)
    os.umask(umask)
    modes = {stat.S_IMODE(p.stat().st_mode) for p in report.rglob("*") if p.is_file()}
    assert modes == {0o666 & ~umask}


def test_during_the_encounter_section(report):
    """Section 12 carries the encounter's numbers: the summary, the tables and the sentences
    agree (the sentences are built from the same results)."""
    md = (report / "report.md").read_text()
    enc = json.loads((report / "data" / "summary.json").read_text())["encounter"]
    body = md.split("During the encounter", 1)[1]
    assert f"lost in {enc['margins']['predicted_loss_s']:.0f} s" in body
    prot = enc["protection"]
    assert prot["level_flight_icing"]["stalled"]
    assert not prot["level_flight_icing_protected"]["stalled"]
    assert f"{prot['level_flight_icing_protected']['altitude_lost_m']:.0f} m of altitude" in body
    esc = enc["escape"]
    assert f"at {esc['exit_t_s']:.0f} s with {esc['t_ice_exit_min']:.2f} min of ice" in body
    assert any("climb objective" in n for n in esc["notes"])
    for name in ("encounter_protection.csv", "encounter_escape.csv"):
        with open(report / "data" / name) as f:
            assert len(list(csv.reader(f))) >= 4, name
    for fig in ("margins", "protection_level", "protection_turn", "escape"):
        assert f"figures/encounter/{fig}.png" in md


def test_encounter_compares_the_escapes_in_a_weather_where_each_wins(report):
    """In freezing_level_2000m the weather-aware descent (one IPOPT solve) ends 20 m under the
    freezing level (test_escape's number), anti-ice holds the ice and the altitude, the climb
    leaves the cloud top only from near it; each wins on some criterion, said from the
    numbers."""
    md = (report / "report.md").read_text()
    w = json.loads((report / "data" / "summary.json").read_text())["encounter"][
        "weather_escape"]
    body = md.split("Which escape wins in a weather", 1)[1]
    a, b = w["starts"]
    runs_a = {r["kind"]: r for r in a["runs"]}
    runs_b = {r["kind"]: r for r in b["runs"]}
    assert runs_a["descent"]["h_final_m"] == pytest.approx(w["freezing_level_m"] - 20.0, abs=1.0)
    assert runs_a["climb"]["exit_t_s"] is None and runs_b["climb"]["exit_t_s"] is not None
    # anti-ice holds the start's ice (in the cloud below 0 C nothing melts either)
    ai = runs_a["anti-ice"]
    assert ai["t_ice_final_min"] == pytest.approx(ai["t_ice0_min"], abs=1e-9)
    assert "first out of the icing layer: the weather-aware descent" in body
    assert "first out of the icing layer: the full-throttle attempt to climb" in body
    assert "least ice at the end: anti-ice" in body
    assert w["timed"]["n_solves"] == 1
    with open(report / "data" / "encounter_escape_weather.csv") as f:
        assert len(list(csv.reader(f))) == 1 + len(a["runs"]) + len(b["runs"])


def test_abnormal_conditions_section(report):
    """Section 13 flies the turbulence, jam and engine-failure runs: the table, the summary and
    the sentences carry the same numbers."""
    md = (report / "report.md").read_text()
    ab = json.loads((report / "data" / "summary.json").read_text())["abnormal"]
    body = md.split("Abnormal conditions in icing", 1)[1]
    clean, iced = ab["runs"]["turbulence_clean"], ab["runs"]["turbulence_ice_3min"]
    assert f"{clean['n_z_rms_g']:.3f} g RMS clean and {iced['n_z_rms_g']:.3f} g iced" in body
    assert ab["turbulence"]["sigma_m_s"] > 0
    with open(report / "data" / "abnormal_runs.csv") as f:
        assert len(list(csv.reader(f))) == 1 + len(ab["runs"])
    for fig in ("abnormal_turbulence", "abnormal_failures"):
        assert f"figures/abnormal/{fig}.png" in md


def test_ice_from_the_weather_section(report):
    """Section 14 maps the minutes of level flight over the Appendix C continuous maximum: the
    summary, the table and the sentences carry the same numbers."""
    md = (report / "report.md").read_text()
    summary = json.loads((report / "data" / "summary.json").read_text())
    wx = summary["weather"]
    body = md.split(". Ice from the weather", 1)[1]
    assert f"lost at an ice time of {wx['t_ice_loss_min']:.3f} min" in body
    fast = wx["edge"]["-20"]["fastest"]
    assert f"{wx['t_ice_loss_min'] / fast['rate_min_per_min']:.2f} min at the shortest" in body
    assert "figures/weather_map.png" in body
    assert summary["sentences"]["weather"]
    # the loss ice time is the trim stage's (both bisect level trims at the same condition;
    # 2e-3 min: two bisections to 1e-3 min)
    assert wx["t_ice_loss_min"] == pytest.approx(summary["trim"]["t_trim_lost_min"], abs=2e-3)


def test_key_findings_regenerate_from_summary_json(report):
    """Each key finding is regenerated from the numbers in summary.json (as verify does for
    every sentence), and a corrupted number there changes the sentence."""
    import copy

    from casice.report.findings import finding_text, numbers_from_summary

    summary = json.loads((report / "data" / "summary.json").read_text())
    found = summary["findings"]
    assert 5 <= len(found) <= 7
    topics = [f["topic"] for f in found]
    assert {"loss", "modes", "stall", "dataset", "uq", "thesis_agrees",
            "thesis_differs"} <= set(topics)
    nums = numbers_from_summary(summary)
    md = (report / "report.md").read_text()
    for f in found:
        assert finding_text(f["topic"], nums[f["topic"]]) == f["text"], f["topic"]
        assert f["text"] in md
    corrupt = {"loss": ("trim", "t_trim_lost_min", 0.5),
               "uq": ("uncertainty", "p_loss_before_3min", 0.1)}
    for topic, (sec, key, delta) in corrupt.items():
        bad = copy.deepcopy(summary)
        v = bad[sec][key]
        bad[sec][key] = [v[0] + delta, *v[1:]] if isinstance(v, list) else v + delta
        text = next(f["text"] for f in found if f["topic"] == topic)
        assert finding_text(topic, numbers_from_summary(bad)[topic]) != text, topic
    bad = copy.deepcopy(summary)
    bad["modes"]["damping"]["dutch_roll"][1] *= 0.9
    assert finding_text("modes", numbers_from_summary(bad)["modes"]) != \
        next(f["text"] for f in found if f["topic"] == "modes")
    # the first page: the findings come before the setup and the contents, each linked
    html = (report / "index.html").read_text()
    assert html.index("Key findings") < html.index("<nav>")
    for f in found:
        assert f"href='#{f['section']}'" in html and f"id='{f['section']}'" in html
    assert "href='#glossary'" in html.split("<nav>")[0]


def test_sentences_agree_with_their_figures(report):
    """Issue 25's contradictions, each against today's default report."""
    md = (report / "report.md").read_text()
    summary = json.loads((report / "data" / "summary.json").read_text())
    # spiral: no "-42.93 %" while |tau| rises, no "+370.91 %" across the sign change
    spiral = [ln for ln in md.splitlines() if ln.startswith("| spiral")]
    assert spiral and all("time constant" not in ln for ln in spiral[:2])
    assert any("changes sign" in ln for ln in spiral)
    # section 13: saturation with a stated tolerance, flight time labelled (was "295 s (4.92 min)")
    ab = md.split("Abnormal conditions in icing", 1)[1]
    m = re.search(r"first reaches the limit \(within 0.001 of full travel\) at t = (\d+) s of "
                  r"flight", ab)
    assert m, ab[:2000]
    t_sat = float(m.group(1))
    assert t_sat < 120.0  # the figure shows the throttle at the stop from about 25 s
    # section 9 (encounter): the naive full-throttle run that descends is not called a climb
    enc = md.split("During the encounter", 1)[1].split("Abnormal conditions", 1)[0]
    assert "full-throttle climb" not in enc and "attempt to climb" in enc
    # the attribution flown on the descent path says so, with the clean value it changes
    att = md.split("Which icing channel moves which mode", 1)[1].split("## ", 1)[0]
    if summary["attribution"]["flight_condition"] != "level":
        assert "not in level flight" in att and "'clean' values" in att
    # the icing data's end and the fallback are named where they shape a result
    assert "icing data end at 5 min" in md and "a modelling device" in md
    assert "not what a crew would fly" in md
