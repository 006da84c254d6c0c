"""Ctrl-C and SIGTERM stop every command promptly, with 130/143, one line and no traceback.

CasADi swallows a KeyboardInterrupt raised inside IPOPT or an evaluation and carries on
(`casice.util.interrupt`); these tests send the signals to real `casice` processes at several
delays,
so that some land during imports, some during model building and some inside IPOPT solves.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

CASICE = shutil.which("casice", path=str(Path(sys.executable).parent)) or "casice"

#: Bound on the time from the signal to the end of the process [s]. The design bound is 1 s
#: (watchdog at 0.7 s); the margin covers a shared, loaded 2-core machine. It protects against
#: the failure it was written for: an interrupted sweep or report that carried on for tens of
#: seconds and exited 0.
STOP_BOUND_S = 2.5


def _run_and_signal(args: list[str], delay_s: float, sig: int, cwd: Path) -> tuple[int, float,
                                                                                    str]:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([CASICE, *args], cwd=cwd, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, env=env, text=True)
    time.sleep(delay_s)
    if proc.poll() is not None:
        pytest.fail(f"{args} finished before the signal at {delay_s} s (rc {proc.returncode})")
    t0 = time.perf_counter()
    proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail(f"{args} did not stop within 60 s of signal {sig}")
    return proc.returncode, time.perf_counter() - t0, err


def _assert_clean(err: str, word: str) -> None:
    assert "Traceback" not in err, err
    assert "KeyboardInterruptException" not in err, err  # CasADi's own note is muted
    assert word in err.strip().splitlines()[-1], err  # one closing line saying so


# The 6,001-point sweep of the issue takes 3-4 s (Newton fast path): the early delays land
# during the imports, the model build and the sweep. On a quiet machine it can end before
# 2.5 s, so the late delay interrupts a sweep that is minutes long: speed trimmed at a fixed
# throttle, IPOPT at every point (the signal lands inside a solve).
@pytest.mark.parametrize(("delay_s", "extra"), [(0.3, ()), (1.5, ()),
                                                (2.5, ("--free-speed", "--throttle", "0.8"))])
def test_sigint_stops_a_long_trim_sweep(tmp_path, delay_s, extra):
    rc, dt, err = _run_and_signal(["trim", "--ice-times", "0:3:0.0005", *extra], delay_s,
                                  signal.SIGINT, tmp_path)
    assert rc == 130, err
    assert dt < STOP_BOUND_S, f"stopped {dt:.2f} s after the signal"
    _assert_clean(err, "interrupted")


@pytest.mark.parametrize("delay_s", [2.0, 4.0])
def test_sigint_stops_a_long_modal_study(tmp_path, delay_s):
    # 5,001 trims, exact linearizations and gradings (about 11 s, well past the latest
    # delay even on a quiet machine): IPOPT, CasADi
    # evaluations and Python all take turns
    rc, dt, err = _run_and_signal(["modes", "--ice-times", "0:10:0.002", "--json"], delay_s,
                                  signal.SIGINT, tmp_path)
    assert rc == 130, err
    assert dt < STOP_BOUND_S, f"stopped {dt:.2f} s after the signal"
    _assert_clean(err, "interrupted")


def test_sigterm_stops_a_long_trim_sweep_with_143(tmp_path):
    rc, dt, err = _run_and_signal(["modes", "--ice-times", "0:10:0.002", "--json"], 3.0,
                                  signal.SIGTERM, tmp_path)
    assert rc == 143, err
    assert dt < STOP_BOUND_S
    _assert_clean(err, "terminated")


@pytest.mark.parametrize("delay_s", [1.0, 8.0, 16.0])
def test_sigint_stops_the_report_keeping_nothing_half_written(tmp_path, delay_s):
    out = tmp_path / "rep"
    rc, dt, err = _run_and_signal(["report", "--quick", "--out", str(out)], delay_s,
                                  signal.SIGINT, tmp_path)
    assert rc == 130, err
    assert dt < STOP_BOUND_S, f"stopped {dt:.2f} s after the signal"
    _assert_clean(err, "interrupted")
    # nothing half-written: no temporary files of atomic writes are left behind
    leftovers = [p for p in tmp_path.rglob(".*") if p.is_file()]
    assert not leftovers, leftovers


def test_a_signal_as_the_command_finishes_gives_its_status_or_130(tmp_path):
    """A Ctrl-C landing as a command ends (its work done, the interpreter shutting down) used
    to kill the process silently with status -2: Python's finalization restores the default
    handlers. Now the status is 130 (interrupted) or the command's own 0, never a signal
    death, and there is no traceback."""
    args = ["trim", "--ice-times", "0:3:0.01"]
    t0 = time.perf_counter()
    subprocess.run([CASICE, *args], cwd=tmp_path, stdout=subprocess.DEVNULL, check=True)
    run_s = time.perf_counter() - t0
    seen = set()
    for frac in (0.80, 0.86, 0.90, 0.93, 0.96, 0.98, 0.99, 1.0):
        proc = subprocess.Popen([CASICE, *args], cwd=tmp_path, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True)
        time.sleep(frac * run_s)
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        seen.add(proc.returncode)
        assert proc.returncode in (0, 130), (frac, proc.returncode, err)
        assert "Traceback" not in err, err
    assert seen, "no run was signalled"


def test_sigterm_inside_ipopt_of_a_fixed_throttle_envelope_gives_143(tmp_path):
    """`envelope --throttle` solves an IPOPT NLP at every point (the block's Newton presolve
    cannot trim a fixed throttle at a fixed speed); the map's own interrupt path used to
    return 130 whatever the signal. The output is the finished blocks, and CasADi's
    "NLP is overconstrained" warning (once per point before) is not shown."""
    out = tmp_path / "env"
    rc, dt, err = _run_and_signal(["envelope", "--throttle", "0.8", "--ice-times", "0:10:0.01",
                                   "--speeds", "100:250:1", "--block-size", "200",
                                   "--no-progress", "--out", str(out)], 4.0, signal.SIGTERM,
                                  tmp_path)
    assert rc == 143, err
    assert dt < STOP_BOUND_S, f"stopped {dt:.2f} s after the signal"
    _assert_clean(err, "terminated")
    assert "overconstrained" not in err, err


def test_sigterm_during_the_report_gives_143(tmp_path):
    out = tmp_path / "rep"
    rc, dt, err = _run_and_signal(["report", "--quick", "--out", str(out)], 8.0,
                                  signal.SIGTERM, tmp_path)
    assert rc == 143, err
    assert dt < STOP_BOUND_S, f"stopped {dt:.2f} s after the signal"
    _assert_clean(err, "terminated")
