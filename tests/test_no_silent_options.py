"""No option silently ignored (issue 22, item 4): each is honoured or refused in one line
before anything is computed.

- ``envelope --banks`` (and ``--bank-deg``) outside a turn or engine-out trim used to write
  bank-labelled rows flown wings level;
- ``simulate --pilot-log`` replaced the scenario's step and duration without a word (a log
  written at 0.05 s was replayed at 0.02 s): it now replays at the log's own times, says so,
  and refuses a log longer than the scenario or not evenly stepped;
- two failures acting on the same surface (engine, sensor) at the same moment were accepted
  (one of them is ignored): refused in the scenario file and on ``realtime --trigger``.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import pytest

from casice.cli import main
from casice.codegen.realtime import PILOT_LOG_COLUMNS
from casice.simulation.scenarios import ScenarioError, load_scenario
from casice.simulation.simext import ICE_SWITCH_NAMES


def _one_line_error(capsys, rc: int) -> str:
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    return err


@pytest.mark.parametrize("args, text", [
    (["--banks", "10,20"], "--banks applies to --maneuver turn or engine-out only (got "
                           "--maneuver level, which is flown wings level)"),
    (["--bank-deg", "20"], "--bank-deg applies to --maneuver turn or engine-out only"),
    (["--maneuver", "climb", "--banks", "10"], "got --maneuver climb"),
    (["--maneuver", "turn"], "--maneuver turn needs --banks or --bank-deg"),
    (["--maneuver", "turn", "--banks", "10", "--bank-deg", "20"], "not both"),
    (["--maneuver", "turn", "--banks", "0,10"], "non-zero bank angles"),
    (["--maneuver", "turn", "--banks", "10", "--gammas", "0,3"], "level turns"),
])
def test_envelope_bank_options_outside_a_turn_are_refused(tmp_path, capsys, args, text):
    out = tmp_path / "env"
    rc = main(["envelope", "--ice-times", "0", "--speeds", "125", *args, "--out", str(out),
               "--no-progress"])
    assert text in _one_line_error(capsys, rc)
    assert not list(tmp_path.iterdir())  # refused before anything was computed or written


def test_envelope_banks_in_a_turn_are_flown(tmp_path, capsys):
    out = tmp_path / "turn"
    assert main(["envelope", "--ice-times", "0", "--speeds", "125", "--maneuver", "turn",
                 "--banks", "20,30", "--out", str(out), "--no-progress", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["feasible"] == 2
    from casice.trimming.grid import TrimGrid

    g = TrimGrid.load(out)
    assert g["phi_deg"].ravel() == pytest.approx([20.0, 30.0], abs=2.0)  # banked, not level


def _log(path: Path, n: int, dt: float, n_fail: int, jitter: float = 0.0) -> Path:
    """A pilot log as realtime --record writes it: the 5 increments, one trigger per failure,
    the ice-protection switches (issue 24)."""
    head = [*PILOT_LOG_COLUMNS, *(f"trigger:f{i}" for i in range(n_fail)), *ICE_SWITCH_NAMES]
    lines = [",".join(head)]
    for k in range(n):
        t = k * dt + (jitter if k == n - 1 else 0.0)
        lines.append(",".join([str(k), repr(t)] + ["0.0"] * (5 + n_fail + len(ICE_SWITCH_NAMES))))
    path.write_text("\n".join(lines) + "\n")
    return path


N_FAIL = len(load_scenario("piloted_icing").ext.failures)


@pytest.mark.parametrize("n, dt, jitter, text", [
    (4, 0.5, 0.0, "its step is 0.5 s; a replay step must be between 0 (exclusive) and 0.1 s"),
    (40_000, 0.05, 0.0, "the log lasts 2000 s (40000 steps of 0.05 s), longer than scenario "
                        "piloted_icing (1800 s)"),
    (10, 0.02, 0.003, "the times t_s must be k * dt from 0"),
])
def test_pilot_log_that_cannot_be_replayed_is_refused(tmp_path, capsys, n, dt, jitter, text):
    log = _log(tmp_path / "log.csv", n, dt, N_FAIL, jitter)
    rc = main(["simulate", "piloted_icing", "--pilot-log", str(log), "--no-plots", "--out",
               str(tmp_path / "sim")])
    err = _one_line_error(capsys, rc)
    assert str(log) in err and text in err
    assert not (tmp_path / "sim").exists()


def test_pilot_log_is_replayed_at_its_own_times(tmp_path, capsys):
    """A log written at 0.05 s steps (not the scenario's 0.02 s) replays at 0.05 s, for its
    own 1 s, and says so."""
    log = _log(tmp_path / "log.csv", 20, 0.05, N_FAIL)
    assert main(["simulate", "piloted_icing", "--pilot-log", str(log), "--no-plots", "--out",
                 str(tmp_path / "sim"), "--json"]) == 0
    cap = capsys.readouterr()
    assert (f"replaying --pilot-log {log} at its own times: 20 steps of 0.05 s (1 s; scenario "
            "piloted_icing: steps of 0.02 s for 1800 s)") in cap.err
    hist = (tmp_path / "sim" / "piloted_icing" / "time_history.csv").read_text().splitlines()
    t = [float(r.split(",")[0]) for r in hist[1:]]
    assert len(t) == 21 and t[1] == pytest.approx(0.05) and t[-1] == pytest.approx(1.0)


SCENARIO = """
title = "two jams"
duration_s = 10.0
[initial]
altitude_m = 4450.0
speed_m_s = 125.0
[[failures]]
kind = "surface_jam"
surface = "{a}"
start_s = 2.0
name = "first"
[[failures]]
kind = "surface_jam"
surface = "{b}"
start_s = {t}
deflection_deg = 3.0
name = "second"
"""


@pytest.mark.parametrize("a, b", [("de_L", "de_L"), ("de", "de_R"), ("da_R", "da")])
def test_two_failures_on_one_surface_at_one_moment_are_refused(tmp_path, a, b):
    p = tmp_path / "jams.toml"
    p.write_text(SCENARIO.format(a=a, b=b, t="2.0"))
    with pytest.raises(ScenarioError) as exc:
        load_scenario(p)
    msg = str(exc.value)
    assert "\n" not in msg and str(p) in msg and "failures[1]" in msg
    assert "at the same moment as failures[0] (first)" in msg
    p.write_text(SCENARIO.format(a=a, b=b, t="3.0"))  # at another time: a second jam
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert len(load_scenario(p).ext.failures) == 2
    p.write_text(SCENARIO.format(a="de_L", b="de_R", t="2.0"))  # two halves: both jam
    assert len(load_scenario(p).ext.failures) == 2


def test_realtime_trigger_twice_is_refused(capsys):
    rc = main(["realtime", "--trigger", "rudder_jam@1", "--trigger", "rudder_jam@2", "--fast"])
    assert "--trigger rudder_jam is given twice (@1 and @2)" in _one_line_error(capsys, rc)


def test_realtime_triggers_on_one_surface_at_one_moment_are_refused(tmp_path, capsys):
    p = tmp_path / "jams.toml"
    p.write_text(SCENARIO.format(a="dr", b="dr", t="5.0").replace('start_s = 2.0',
                                                                  'trigger = "external"')
                 .replace("start_s = 5.0", 'trigger = "external"'))
    rc = main(["realtime", str(p), "--trigger", "first@1", "--trigger", "second@1", "--fast"])
    err = _one_line_error(capsys, rc)
    assert "both fail surface dr at the same moment" in err
