"""The "During the encounter" section: typed results, figures, sentences from the numbers."""

from __future__ import annotations

import pytest

from casice.analysis.encounter import EncounterSection, encounter_section


@pytest.fixture(scope="module")
def section(tmp_path_factory) -> EncounterSection:
    return encounter_section(tmp_path_factory.mktemp("encounter"),
                             escape_objectives=("min-ice", "climb"))


def test_figures_exist(section):
    assert set(section.figures) == {"margins", "protection_level", "protection_turn", "escape"}
    for p in section.figures.values():
        assert p.exists() and p.stat().st_size > 10_000


def test_protection_results(section):
    off, iced, clean = section.level
    assert off.stalled and clean.stalled and not iced.stalled and iced.completed
    assert iced.excess_over_limit_deg < 0.0 < clean.excess_over_limit_deg
    t_off, t_iced, t_clean = section.turn
    assert t_off.stalled and t_iced.completed and t_iced.excess_over_limit_deg < 0.0
    assert t_clean.beyond_stall_t_s is not None  # beyond the iced stall angle, stopped or not


def test_sentences_carry_the_numbers(section):
    text = " ".join(section.sentences)
    m = section.margins
    assert f"{m.predicted_loss_s:.0f} s" in text
    off, iced, _ = section.level
    assert f"stalled at {off.duration_s:.0f} s" in text
    assert f"{iced.altitude_lost_m:.0f} m of altitude" in text
    assert f"at least {-iced.excess_over_limit_deg:.2f} deg below" in text
    o = section.escape.optimal
    assert f"at {o.exit_t_s:.0f} s with {o.t_ice_exit_min:.2f} min of ice" in text
    assert any("cannot leave the band upwards" in n for n in section.escape_notes)
    assert len(section.escape_rows) == 2 + len(section.escape.naive)


def test_sentences_are_checkable_against_their_numbers(section):
    """Each sentence is regenerated from the section's numbers (casice.report.prose.verify);
    a changed number no longer matches the text, and a falling stall speed is not said to
    rise."""
    import copy

    from casice.analysis.encounter import sentences_from
    from casice.report import prose

    said = [prose.encounter(section.numbers, i) for i in range(len(section.sentences))]
    assert [s.text for s in said] == list(section.sentences)
    assert all(prose.verify(s) for s in said)
    changed = copy.deepcopy(section.numbers)
    changed["margins"]["predicted_loss_s"] += 10.0
    assert not prose.verify(said[0], {"numbers": changed, "index": 0})
    m = changed["margins"]
    m["V_stall_1g_start_m_s"], m["V_stall_1g_end_m_s"] = 80.0, 70.0
    assert sentences_from(changed)[1].startswith("The 1-g stall speed fell from 80.0 to 70.0")
