"""Messages of issue 22, item 5: escape requests that cannot be posed are refused before
IPOPT naming the limit they break; excluded bounds are said in words; CasADi's "NLP is
overconstrained" note of a fixed-throttle trim is not repeated once per point. (SIGTERM's
143 inside IPOPT is tested with real signals in tests/test_interrupt.py.)"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from casice.cli import main

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("args, text", [
    (["--horizon", "2"], "--horizon 2 s is below the 10 s a min-ice escape needs"),
    (["--horizon", "5", "--objective", "climb"], "below the 10 s a climb escape needs"),
    (["--horizon", "3600", "--node", "0.05"],
     "--horizon 3600 s at --node 0.05 s is 72000 nodes, more than 5000"),
    (["--horizon", "5", "--node", "2"], "must be a whole number of --node 2 s (it is 2.5 "
                                        "nodes)"),
    (["--node", "5"], "argument --node: must be in [0.05, 2] s, got 5"),
])
def test_escape_requests_that_cannot_be_posed_are_refused_first(tmp_path, capsys, args, text):
    rc = main(["escape", *args, "--out", str(tmp_path / "esc")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and text in err, err
    assert "LBG" not in err and not (tmp_path / "esc").exists()


def test_escape_library_names_the_free_time_limit(citation):
    from casice.simulation.escape import EscapeError, EscapeRequest, _check_request

    with pytest.raises(EscapeError, match="horizon_s = 4 s is below the 10 s a min-ice"):
        _check_request(citation, EscapeRequest(horizon_s=4.0, node_s=1.0), {})
    with pytest.raises(EscapeError, match="is 72000 nodes, more than 5000"):
        _check_request(citation, EscapeRequest(horizon_s=3600.0, node_s=0.05), {})


def test_exclusive_bounds_are_said_in_words(citation, capsys):
    from casice.trimming.api import trim

    with pytest.raises(ValueError, match=r"bank angle must be between 0 and 80 deg "
                                         r"\(exclusive; either sign\), got 80"):
        trim(citation, 4450.0, 125.0, 0.0, "turn", bank_deg=80.0)
    assert main(["trim", "--maneuver", "turn", "--bank-deg", "80"]) == 2
    assert ("--bank-deg: must be between -80 and 80 deg (both exclusive), got 80"
            in capsys.readouterr().err)
    assert main(["uq", "--connect-timeout", "0"]) == 2
    assert "must be positive, got 0 (allowed: (0, 3600] s)" in capsys.readouterr().err


def test_fixed_throttle_envelope_does_not_repeat_casadi_warnings(tmp_path):
    out = tmp_path / "env"
    r = subprocess.run([sys.executable, "-m", "casice.cli", "envelope", "--throttle", "0.8",
                        "--ice-times", "0:3:1", "--speeds", "125", "--no-progress", "--out",
                        str(out)], capture_output=True, text=True, timeout=300, cwd=ROOT,
                       env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert r.returncode == 0, r.stderr
    assert "overconstrained" not in r.stderr and "CasADi" not in r.stderr, r.stderr
    assert "4 of 4 points solved" in r.stdout
