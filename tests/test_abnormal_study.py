"""The report's section on turbulence and failures under icing: typed results, figures and
sentences made from the numbers."""

from __future__ import annotations

import pytest

from casice.analysis.abnormal_study import (
    ABNORMAL_SCENARIOS,
    AbnormalRun,
    AbnormalSection,
    abnormal_section,
    sentences,
)


@pytest.fixture(scope="module")
def section(tmp_path_factory):
    return abnormal_section(tmp_path_factory.mktemp("abnormal"))


def test_runs_trims_and_figures(section):
    assert isinstance(section, AbnormalSection)
    assert set(section.runs) == set(ABNORMAL_SCENARIOS)
    assert all(isinstance(r, AbnormalRun) for r in section.runs.values())
    c, i = section.runs["turbulence_clean"], section.runs["turbulence_ice_3min"]
    assert c.completed and i.completed and c.n_z_rms_g > 0.1
    assert i.stall_margin_min_deg < c.stall_margin_min_deg  # ice eats the margin
    jam = section.runs["elevator_jam_icing"]
    assert jam.failures[0][0] == "left_elevator_jam"
    assert jam.failures[0][2] == pytest.approx(1.0, abs=1e-3)
    lo, hi = jam.elevator_deg["de_L"]
    assert hi - lo < 0.05  # the jammed half barely moved before, not at all after
    eng = section.runs["engine_failure_ice_2min"]
    assert not eng.completed and "stall" in eng.stop_reason
    tr = {t.failure: t for t in section.trims}
    assert not tr["left_engine"].feasible and tr["left_engine"].binding == "throttle"
    assert tr["left_engine"].required["throttle"] > 1.0
    assert tr["left_engine"].descent_deg is not None and tr["left_engine"].descent_deg < 0
    assert tr["left_elevator_jam"].feasible
    assert section.turbulence["intensity"] == "moderate"
    for p in section.figures.values():
        assert p.exists() and p.stat().st_size > 10_000


def test_sentences_carry_the_numbers(section):
    text = " ".join(section.text)
    assert list(section.text) == sentences(section)
    c, i = section.runs["turbulence_clean"], section.runs["turbulence_ice_3min"]
    assert f"{c.n_z_rms_g:.3f} g RMS clean and {i.n_z_rms_g:.3f} g iced" in text
    assert f"{c.stall_margin_min_deg:.2f} deg clean to {i.stall_margin_min_deg:.2f} deg" in text
    need = {t.failure: t for t in section.trims}["left_engine"].required["throttle"]
    assert f"throttle {need:.2f}" in text
    eng = section.runs["engine_failure_ice_2min"]
    assert f"{eng.V_initial_m_s - eng.V_min_m_s:.0f} m/s" in text


def test_sentences_are_checkable_against_their_numbers(section):
    """The sentences regenerate from the section's numbers; a changed RMS fails the check."""
    from casice.analysis.abnormal_study import section_numbers
    from casice.report import prose

    numbers = section_numbers(section)
    said = [prose.abnormal(numbers, i) for i in range(len(section.text))]
    assert [s.text for s in said] == list(section.text)
    assert all(prose.verify(s) for s in said)
    numbers["runs"]["turbulence_clean"]["n_z_rms_g"] *= 1.5
    assert not prose.verify(said[0], {"numbers": numbers, "index": 0})
