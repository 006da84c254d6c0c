"""Library and command-line traps a student meets (issue 25): the shipped scenarios are found
and copied from the command line, and ``casice trim --fallback`` gives the trim that ``casice
modes`` grades."""

from __future__ import annotations

import json

import pytest

import casice
from casice.cli import main
from casice.simulation.scenarios import available_scenarios, load_scenario


def test_scenarios_list_names_every_shipped_scenario(capsys):
    assert main(["scenarios", "--list", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == available_scenarios()
    assert all(r["title"] for r in rows)
    assert main(["scenarios", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(rows) and lines[0].split()[0] == rows[0]["name"]


def test_scenarios_copy_writes_the_shipped_file_and_never_overwrites(tmp_path, monkeypatch,
                                                                       capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["scenarios", "--copy", "level_flight_icing"]) == 0
    copy = tmp_path / "level_flight_icing.toml"
    a, b = load_scenario(copy), load_scenario("level_flight_icing")
    assert (a.duration_s, a.dt_s, a.title) == (b.duration_s, b.dt_s, b.title)
    assert "casice simulate level_flight_icing.toml" in capsys.readouterr().out
    copy.write_text("edited")
    assert main(["scenarios", "--copy", "level_flight_icing"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exists" in err[0] and copy.read_text() == "edited"
    assert main(["scenarios", "--copy", "level_flight_icin", "--to", "x.toml"]) == 2
    err = capsys.readouterr().err.strip()
    assert "did you mean 'level_flight_icing'" in err and not (tmp_path / "x.toml").exists()
    assert main(["scenarios", "--list", "--to", "x.toml"]) == 2
    assert "--to goes with --copy" in capsys.readouterr().err


@pytest.mark.parametrize("t_ice", [2.0, 4.0, 6.0])
def test_trim_fallback_option_is_the_library_fallback(citation, capsys, t_ice):
    """Past the loss of level trim the command gives the full-throttle descent that trim(...,
    fallback=...) gives; before it, the level trim."""
    assert main(["trim", "--ice-times", f"{t_ice}:{t_ice}:1", "--fallback",
                 "full-throttle-descent", "--json"]) == 0
    (d,) = json.loads(capsys.readouterr().out)
    r = casice.trim(citation, 4450, 125, t_ice, fallback="full-throttle-descent")
    assert d["trim_kind"] == r.kind
    assert d["gamma_deg"] == pytest.approx(r.gamma_deg, abs=1e-6)
    assert d["alpha_deg"] == pytest.approx(r.alpha_deg, abs=1e-6)
    assert (d["trim_kind"] == "level") == (t_ice < 3.14)


def test_trim_fallback_refused_outside_level_flight(capsys):
    assert main(["trim", "--fallback", "full-throttle-descent", "--maneuver", "turn",
                 "--bank-deg", "20"]) == 2
    assert "--fallback full-throttle-descent applies to level flight" in capsys.readouterr().err
