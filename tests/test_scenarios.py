"""Scenario files: every shipped one loads and runs from the CLI; broken files fail in one line."""

from __future__ import annotations

import csv
import json

import pytest

from casice.cli import main
from casice.simulation.scenarios import (
    ScenarioError,
    available_scenarios,
    load_scenario,
    parse_scenario,
)

THESIS_SET = {"doublets_clean", "doublets_ice_2min", "doublets_ice_4min", "doublets_ice_6min",
              "level_flight_icing", "turn_icing", "exit_icing_climb", "doublets_thesis",
              "phugoid_response"}


def test_shipped_set_loads():
    names = set(available_scenarios())
    assert THESIS_SET <= names
    for n in names:
        sc = load_scenario(n)
        assert sc.duration_s > 0 and sc.title


def test_units_converted_at_load():
    sc = load_scenario("doublets_clean")
    de = next(i for i in sc.inputs if i.target == "de")
    assert de.amplitude == pytest.approx(0.034906585, rel=1e-8)  # 2 deg in rad


@pytest.mark.parametrize("data, needle", [
    ({"duration_s": 10, "durration": 3}, "key 'durration' is unknown (did you mean 'duration_s'?)"),
    ({"duration_s": 10, "initial": {"altitude": 3}},
     "key 'initial.altitude' is unknown (did you mean 'altitude_m'?)"),
    ({"duration_s": 10, "inputs": [{"target": "de", "shape": "step", "amplitude_m": 1,
                                    "start_s": 1}]}, "takes 'amplitude_deg'"),
    ({"duration_s": 10, "inputs": [{"target": "de", "shape": "step", "amplitude_deg": 1}]},
     "exactly one of start_s or at_ice_min"),
    ({"duration_s": 10, "inputs": [{"target": "flaps", "shape": "step"}]}, "inputs[0].target"),
    ({"duration_s": -1}, "'duration_s' must be > 0"),
    ({"duration_s": 10, "autopilot": {"gains": {"roll": {"kp": 1}}}},
     "key 'autopilot.gains.roll.kp' is unknown"),
    ({"duration_s": 10, "safety": {"stall_margin_deg": "big"}}, "safety.stall_margin_deg"),
])
def test_bad_scenarios_name_the_key(data, needle):
    with pytest.raises(ScenarioError) as e:
        parse_scenario(data, source="x.toml")
    msg = str(e.value)
    assert needle in msg and msg.startswith("x.toml: ") and "\n" not in msg


def test_cli_broken_file_one_line(tmp_path, capsys):
    f = tmp_path / "broken.toml"
    f.write_text('duration_s = 10\n[initial]\nspeed_m_s = 125\nwind = 3\n')
    assert main(["simulate", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "initial.wind" in err and "broken.toml" in err
    f.write_text("duration_s = [\n")
    assert main(["simulate", str(f), "--out", str(tmp_path / "o")]) == 2
    assert "not valid TOML" in capsys.readouterr().err
    assert main(["simulate", "no_such_scenario"]) == 2
    assert "available:" in capsys.readouterr().err


def _check_outputs(d, name):
    rows = list(csv.DictReader((d / name / "time_history.csv").open()))
    for col in ("t_s", "V_m_s", "alpha_deg", "h_m", "t_ice_min", "de_L_deg", "thr_L", "n_z_g",
                "CL", "CD", "alpha_stall_deg"):
        assert col in rows[0]
    assert (d / name / "time_history.png").stat().st_size > 10000
    s = json.loads((d / name / "summary.json").read_text())
    assert s["scenario"] == name and float(rows[-1]["t_s"]) == pytest.approx(s["duration_s"])
    return rows, s


def test_cli_doublets_clean(tmp_path, capsys):
    assert main(["simulate", "doublets_clean", "--out", str(tmp_path)]) == 0
    rows, s = _check_outputs(tmp_path, "doublets_clean")
    assert s["stop_reason"] == "completed" and len(rows) == 3001
    assert "peak alpha" in capsys.readouterr().out


@pytest.mark.slow
def test_cli_every_shipped_scenario(tmp_path):
    names = sorted(THESIS_SET)
    assert main(["simulate", *names, "--out", str(tmp_path)]) == 0
    for n in names:
        _check_outputs(tmp_path, n)
    assert (tmp_path / "comparison.png").exists()
    assert (tmp_path / "level_flight_icing" / "modes.png").exists()
