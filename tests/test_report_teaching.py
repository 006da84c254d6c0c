"""Issue 25's defects of the report and docs that a student trips over, each checked without a
whole report run (the report-level checks are in tests/test_report.py)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _row(clean_tau: float, last_tau: float) -> dict:
    return {"mode": "spiral", "parameter": "tau_s", "label": "spiral time constant (negative: "
            "divergent)", "unit": "s", "clean": clean_tau, "last": last_tau,
            "level_clean": 1, "level_last": 1}


def test_spiral_change_is_stated_on_the_eigenvalue_not_the_time_constant():
    """The default report's spiral: tau -123.5 -> -176.5 s read "-42.93 %" while |tau| rose;
    on the eigenvalue -1/tau the divergence rate falls 30 % (0.0081 -> 0.00567 1/s)."""
    from casice.report.changes import changes_table, signed_rows

    (r,) = signed_rows([_row(-123.52, -176.54)])
    assert r["unit"] == "1/s" and "eigenvalue" in r["label"]
    assert r["clean"] == pytest.approx(1 / 123.52) and r["last"] == pytest.approx(1 / 176.54)
    # the rate of divergence falls: a negative change of a positive (divergent) root
    assert r["relative_change"] == pytest.approx((1 / 176.54 - 1 / 123.52) * 123.52)
    assert r["change"] == "-30.03 %"
    assert "-42.9" not in changes_table([_row(-123.52, -176.54)], "last")


def test_no_relative_change_across_a_sign_change():
    """Over the whole exposure the spiral root crosses zero (tau -123.5 -> +334.6 s): the
    default report printed "+370.91 %"; the table now says it changes sign."""
    from casice.report.changes import change_cell, changes_table, signed_rows

    (r,) = signed_rows([_row(-123.52, 334.6)])
    assert r["relative_change"] is None and r["change"] == "changes sign"
    md = changes_table([_row(-123.52, 334.6)], "last graded")
    assert "changes sign" in md and "%" not in md.splitlines()[-1]
    assert change_cell(0.12, -0.01) == "changes sign"
    assert change_cell(0.1211, 0.1068) == "-11.81 %"


def test_doublet_start_angles_in_the_docs_are_the_scenario_files():
    """docs/simulation.md said the 4 and 6 min doublets start at -3 and -9 deg; the shipped
    scenarios (and the report) fly -2.4 and -5.2 deg."""
    from casice.simulation.scenarios import load_scenario

    g4 = load_scenario("doublets_ice_4min").initial.gamma_deg
    g6 = load_scenario("doublets_ice_6min").initial.gamma_deg
    text = (ROOT / "docs" / "simulation.md").read_text(encoding="utf-8")
    line = next(ln for ln in text.splitlines() if "doublets_ice_4min" in ln and "gamma" in ln)
    assert f"gamma {g4:g} deg and {g6:g} deg" in line, line
    assert "-9 deg" not in line


def test_glossary_page_carries_every_entry():
    """docs/glossary.md is the page the report and the explorer link to; it carries every
    entry of casice/util/glossary.py word for word."""
    from casice.util.glossary import GLOSSARY, glossary_html

    page = (ROOT / "docs" / "glossary.md").read_text(encoding="utf-8")
    terms = [t for t, _ in GLOSSARY]
    for need in ("Level 1/2/3", "CAP", "n/alpha", "Category B", "Fallback", "Ice time",
                 "Channels"):
        assert any(need in t for t in terms), need
    for term, text in GLOSSARY:
        assert f"**{term}.** {text}" in page, term
    assert glossary_html().count("<dt") == len(GLOSSARY)


def test_findings_regenerate_and_catch_a_corrupted_number():
    """The key findings are pure functions of summary numbers: the same numbers give the same
    sentence; a changed number changes it."""
    from casice.report.findings import finding_text
    from casice.report.prose import finding, verify

    nums = {"t_lost_min": 3.143, "binding": "throttle", "altitude_m": 4450.0,
            "speed_m_s": 125.0, "t_studied_max_min": 10.0, "throttle_clean": 0.3664,
            "t_data_end_min": 5.0}
    s = finding("loss", nums)
    assert verify(s) and "**3.14 min**" in s.text and "before the icing data end" in s.text
    assert not verify(s, {"topic": "loss", "numbers": {**nums, "t_lost_min": 3.6}})
    assert finding_text("loss", {**nums, "t_lost_min": None}).endswith("10 min of ice.")
    with pytest.raises(ValueError, match="unknown finding 'los'; valid: loss"):
        finding_text("los", nums)


def test_throttle_saturation_has_a_stated_tolerance():
    """The speed hold brings the throttle to its stop asymptotically: 0.99995 from 56 s is
    saturated (within 1e-3 of full travel), where the old exact test waited for 1.0."""
    from types import SimpleNamespace

    from casice.analysis.abnormal_study import THROTTLE_SATURATION_TOL, _first_saturated, _t

    t = np.arange(0.0, 300.0, 0.5)
    thr = np.where(t >= 56.0, 0.99995, 0.97)
    thr[t >= 295.0] = 1.0
    u = np.zeros((t.size, 7))
    u[:, 5] = u[:, 6] = thr
    assert THROTTLE_SATURATION_TOL == 1e-3
    assert _first_saturated(SimpleNamespace(t=t, u=u)) == 56.0
    # flight times are labelled as flight time, never printed as minutes that read as ice
    assert _t(295.0) == "t = 295 s of flight"
    assert not re.search(r"\d min\)", _t(295.0))
