"""Live pilot through the generated C: net_ctrls in, net_fdm out over loopback, the flown run
against an offline replay; the turbulent closed loop with failures in C against Python."""

from __future__ import annotations

import math
import shutil
import socket
import threading
import time

import numpy as np
import pytest

from casice import codegen as cg
from casice.codegen import fgnet
from casice.codegen.realtime import (
    StickMapping,
    read_pilot_log,
    run_piloted_realtime,
    write_pilot_log,
)
from casice.simulation.scenarios import load_scenario
from casice.simulation.simulate import build_closed_loop, model_for_scenario, simulate

needs_cc = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                              reason="needs a C compiler")

SCENARIO = """
title = "live-controls test: turbulence, wind, lag, failures, ice mass, detector"
duration_s = 60.0
linearize_every_s = 0.0

[initial]
altitude_m = 4450.0
speed_m_s = 125.0
t_ice_min = 1.0

[autopilot]
altitude_hold = true
speed_hold = true
roll_hold = true

[turbulence]
intensity = "moderate"
seed = 77

[wind]
speed_m_s = 15.0
from_deg = 300.0
shear_m_s_per_m = 0.002

[gust]
w_m_s = -4.0
length_m = 150.0
start_s = 40.0

[engines]
lag = true

[ice_mass]

[ice_detector]

[[failures]]
kind = "sensor"
sensor = "alpha"
bias_deg = 0.8
start_s = 10.0

[[failures]]
kind = "surface_jam"
surface = "de_L"
start_s = 20.0

[[failures]]
kind = "engine_out"
engine = "left"
start_s = 30.0

[[failures]]
kind = "surface_jam"
surface = "dr"
trigger = "external"
name = "rudder_jam"
"""


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    d = tmp_path_factory.mktemp("live")
    path = d / "live_test.toml"
    path.write_text(SCENARIO, encoding="utf-8")
    sc = load_scenario(path)
    model = model_for_scenario(sc)
    cl = build_closed_loop(model, sc, piloted=True)
    return {"path": path, "sc": sc, "model": model, "cl": cl, "cache": d / "cache"}


def _library(setup):
    cl = setup["cl"]
    return cg.build_cached(setup["model"], extra=[cl.step, cl.piloted, cl.outputs], dt=cl.dt,
                           cache_dir=setup["cache"])


@needs_cc
def test_c_equals_python_for_a_turbulent_run_with_failures(setup):
    """60 s of moderate turbulence in a sheared wind with a gust, engine lag, ice mass, an alpha
    bias, an elevator jam and an engine failure: the generated C and CasADi agree to 1e-12
    (relative, every closed-loop state), and the same seed gives the same run."""
    cl, model = setup["cl"], setup["model"]
    cm = cg.CompiledModel(_library(setup))
    Z, U = cm.closed_loop_run(cl.z0, cl.n_steps)
    Z2, _ = cm.closed_loop_run(cl.z0, cl.n_steps)
    assert np.array_equal(Z, Z2)
    py = simulate(model, setup["sc"], closed_loop=cl)
    assert py.completed
    err = np.abs(Z - py.z) / np.maximum(1.0, np.abs(py.z))
    assert err.max() <= 1e-12, cl.z_names[int(np.argmax(err.max(axis=0)))]
    assert np.abs(U - py.u[:-1]).max() <= 1e-12
    # the failures fired, the turbulence moved the aircraft
    ix = {n: i for i, n in enumerate(cl.z_names)}
    assert [Z[-1, ix[f"fail_{i}_s"]] for i in range(3)] == pytest.approx([10.0, 20.0, 30.0])
    assert Z[-1, ix["fail_3_s"]] == -1.0  # external: never triggered here
    assert np.std(py.outputs["n_z"]) > 0.05
    y = cm.call("casice_closed_loop_outputs", Z[1000], 1000.0, U[1000])[0]
    np.testing.assert_allclose(y, np.asarray(cl.outputs(Z[1000], 1000.0, U[1000])).ravel(),
                               rtol=1e-12, atol=1e-15)


class FlightGearRole:
    """Plays FlightGear over loopback: sends net_ctrls at about 50 Hz from a stick function,
    reads net_fdm, stops by itself."""

    def __init__(self, port: int, stick, seconds: float, gap: tuple[float, float] = (0, 0)):
        self.port, self.stick, self.seconds, self.gap = port, stick, seconds, gap
        self.fdm = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.fdm.bind(("127.0.0.1", 0))
        self.fdm.setblocking(False)
        self.fdm_port = self.fdm.getsockname()[1]
        self.ready = threading.Event()
        self.sent: list[tuple[float, fgnet.FgControls]] = []
        self.got: list[bytes] = []
        self.thread = threading.Thread(target=self._run, daemon=True)

    def message(self, text: str) -> None:
        if "listening" in text:
            self.ready.set()

    def _run(self) -> None:
        out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            if not self.ready.wait(120):
                return
            t0 = time.monotonic()
            while (t := time.monotonic() - t0) < self.seconds:
                if not (self.gap[0] <= t < self.gap[1]):
                    c = self.stick(t)
                    out.sendto(fgnet.encode_ctrls(c), ("127.0.0.1", self.port))
                    self.sent.append((t, c))
                self._drain()
                time.sleep(0.02)
            end = time.monotonic() + 1.0
            while time.monotonic() < end:
                self._drain()
                time.sleep(0.02)
        finally:
            out.close()

    def _drain(self) -> None:
        while True:
            try:
                self.got.append(self.fdm.recv(2048))
            except BlockingIOError:
                return

    def close(self) -> None:
        self.thread.join(10)
        self.fdm.close()


def _stick(t: float) -> fgnet.FgControls:
    el = 0.25 if 0.5 <= t < 1.0 else (-0.25 if 1.0 <= t < 1.5 else 0.0)
    return fgnet.FgControls(aileron=0.2 * math.sin(2 * math.pi * 0.5 * t), elevator=el,
                            rudder=0.1 if 2.0 <= t < 2.3 else 0.0, throttle=(0.7, 0.7, 0, 0))


def _fly(setup, seconds_fg, duration, gap=(0, 0), timeout_s=0.5, triggers=None):
    rx = fgnet.FgCtrlsReceiver("127.0.0.1", 0)
    fg = FlightGearRole(rx.port, _stick, seconds_fg, gap)
    fg.thread.start()
    try:
        rep = run_piloted_realtime(setup["path"], controls=rx, fg=("127.0.0.1", fg.fdm_port),
                                   duration_s=duration, timeout_s=timeout_s,
                                   triggers=triggers, cache_dir=setup["cache"],
                                   message=fg.message)
    finally:
        fg.ready.set()
        fg.close()
        rx.close()
    return rep, fg


def _replay_matches(setup, rep) -> None:
    off = simulate(setup["model"], setup["sc"], pilot=rep.c_log)
    assert off.z.shape == rep.z_log.shape
    err = np.abs(off.z - rep.z_log) / np.maximum(1.0, np.abs(rep.z_log))
    assert err.max() <= 1e-12


@needs_cc
def test_live_stick_flies_the_offline_trajectory_and_holds_through_lost_packets(setup,
                                                                               tmp_path):
    """FlightGear's part: a recorded stick (elevator doublet, a sine on the ailerons, a rudder
    step, throttles at 0.7) at 50 Hz with 0.2 s of packets dropped; casice flies 3.2 s in real
    time through the generated C and answers with net_fdm. The flown states equal an offline
    simulate of the same inputs; the drop holds the last controls (no fail-safe)."""
    _library(setup)  # compile before the clock starts
    rep, fg = _fly(setup, 3.4, 3.2, gap=(2.5, 2.7), triggers={"rudder_jam": 1.0})
    assert rep.stop_reason == "completed" and rep.pacing.n_frames == 160
    assert rep.controls_received > 100 and rep.controls_bad == 0
    assert not any("fail-safe" in e for e in rep.events)
    assert any("'rudder_jam' triggered" in e for e in rep.events)
    _replay_matches(setup, rep)
    # every applied row is the mapping of a packet that was sent, in the order sent
    stick = StickMapping.for_trim(setup["model"], setup["cl"].u_trim)
    sent = np.array([stick.increments(c) for _, c in fg.sent])
    first = int(np.argmax(np.any(rep.c_log[:, :5] != 0, axis=1)))
    assert np.all(rep.c_log[:first, :5] == 0)
    pos = -1
    for row in rep.c_log[first:, :5]:
        hits = np.flatnonzero(np.all(sent == row, axis=1))
        assert hits.size and hits.max() >= pos
        pos = max(pos, int(hits[hits >= pos].min()))
    # the drop: the longest run of one held row, and it is the last packet before the gap
    rows = rep.c_log[first:, :5]
    same = np.all(rows[1:] == rows[:-1], axis=1)
    best, run_, end = 0, 0, 0
    for i, s in enumerate(same):
        run_ = run_ + 1 if s else 0
        if run_ > best:
            best, end = run_, i + 1
    assert best >= 5
    before = [c for t, c in fg.sent if t < 2.5][-1]
    np.testing.assert_array_equal(rows[end], stick.increments(before))
    assert rep.held_frames >= best
    # the trigger fired the rudder jam at 1.0 s; FlightGear got a packet per frame
    k = int(round(1.0 / 0.02))
    j = rep.control_names.index("trigger:rudder_jam")
    assert j == 8 and np.all(rep.c_log[k:, j] == 1.0) and np.all(rep.c_log[:k, j] == 0.0)
    assert np.all(rep.c_log[:, 5:8] == 0.0)
    assert np.all(rep.u_log[k:, 4] == rep.u_log[k, 4])
    assert rep.packets_sent == 160 and len(fg.got) >= 150
    last = fgnet.decode_fdm(fg.got[-1])
    assert last["alt_m"] == pytest.approx(rep.z_log[-2, 11], abs=0.5)
    # the pilot log round trip (casice simulate --pilot-log)
    p = write_pilot_log(tmp_path / "pilot.csv", rep, 0.02)
    c, names, dt = read_pilot_log(p)
    assert np.array_equal(c, rep.c_log) and names[-3] == "trigger:rudder_jam" and dt == 0.02
    assert names[-2:] == ("switch:anti_ice", "switch:boot_inflate")  # issue 24's switches


@needs_cc
def test_lost_controls_time_out_to_trim_with_a_message(setup):
    """FlightGear stops sending after 1 s: 0.5 s later the controls go to trim, with a
    message; the run goes on and still replays offline."""
    _library(setup)
    rep, fg = _fly(setup, 1.0, 2.4, timeout_s=0.5)
    assert rep.stop_reason == "completed"
    fs = [e for e in rep.events if "fail-safe" in e]
    assert len(fs) == 1 and "no FlightGear controls for 0.5 s" in fs[0]
    t_fs = float(fs[0].split("t = ")[1].split(" s")[0])
    assert 1.3 <= t_fs <= 2.0
    k = int(round(t_fs / 0.02))
    assert np.all(rep.c_log[k:, :5] == 0.0) and np.any(rep.c_log[:k, :5] != 0.0)
    _replay_matches(setup, rep)


def test_net_ctrls_packets_both_backends_and_errors():
    c = fgnet.FgControls(0.1, -0.2, 0.3, 0.0, 0.05, 0.0, (0.6, 0.7, 0.0, 0.0), 2, (1, 0, 1, 1))
    a = fgnet.encode_ctrls(c, backend="struct")
    assert len(a) == fgnet.CTRLS_SIZE == 744 and a[:4] == b"\x00\x00\x00\x1b"
    assert fgnet.decode_ctrls(a, backend="struct") == c
    if fgnet.flightgear_python_available():
        from flightgear_python.ctrls_v27 import ctrls_struct

        assert fgnet.encode_ctrls(c, backend="flightgear-python") == a
        assert fgnet.decode_ctrls(a, backend="flightgear-python") == c
        p = ctrls_struct.parse(a)
        assert p.elevator == -0.2 and list(p.throttle)[:2] == [0.6, 0.7]
        names = [s.name for s in ctrls_struct.subcons]
        assert names == list(fgnet.ctrls_fields())
    with pytest.raises(ValueError, match="must be 744 bytes"):
        fgnet.decode_ctrls(a[:100])
    bad = bytearray(a)
    bad[3] = 26
    with pytest.raises(ValueError, match="version 26, expected 27"):
        fgnet.decode_ctrls(bytes(bad))
    rx = fgnet.FgCtrlsReceiver("127.0.0.1", 0)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        tx.sendto(a, rx.address)
        tx.sendto(b"junk", rx.address)
        tx.sendto(fgnet.encode_ctrls(fgnet.FgControls(elevator=0.5)), rx.address)
        time.sleep(0.2)
        got = rx.poll()
        assert got is not None and got.elevator == 0.5  # the newest valid one
        assert rx.received == 2 and rx.bad == 1 and "must be 744 bytes" in rx.last_error
        assert rx.poll() is None
    finally:
        tx.close()
        rx.close()


def test_stick_mapping_full_travel_reaches_the_limits(citation):
    from casice.trimming.api import trim

    tr = trim(citation, 4450.0, 125.0, 0.0)
    lo, hi = citation.input_bounds()
    m = StickMapping.for_trim(citation, tr.u)
    de0 = tr.u[0]
    up = m.increments(fgnet.FgControls(elevator=-1.0, throttle=(tr.u[5],) * 4))
    assert de0 + up[0] == pytest.approx(lo[0]) and up[3] == pytest.approx(0.0)
    down = m.increments(fgnet.FgControls(elevator=0.7, elevator_trim=0.5))  # clipped at +1
    assert de0 + down[0] == pytest.approx(hi[0])
    right = m.increments(fgnet.FgControls(rudder=1.0))
    assert tr.u[4] + right[2] == pytest.approx(lo[4])  # right pedal: trailing edge right
    one = m.increments(fgnet.FgControls(throttle=(0.9, 0.0, 0, 0), num_engines=1))
    assert one[3] == one[4] == pytest.approx(0.9 - tr.u[5])


@needs_cc
def test_cli_records_a_live_session_and_simulate_replays_it(setup, tmp_path, capsys):
    from casice.cli import main

    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    log = tmp_path / "session.csv"
    assert main(["realtime", str(setup["path"]), "--controls", str(port), "--duration", "0.4",
                 "--fast", "--record", str(log), "--trigger", "rudder_jam@0.1", "--cache-dir",
                 str(setup["cache"])]) == 0
    out = capsys.readouterr()
    assert "live pilot" in out.out and "0 net_ctrls v27 packets" in out.out
    assert "listening for FlightGear controls" in out.err
    assert main(["simulate", str(setup["path"]), "--pilot-log", str(log), "--no-plots",
                 "--out", str(tmp_path / "sim")]) == 0
    assert "simulated 0.4 s" in capsys.readouterr().out
    assert main(["realtime", str(setup["path"]), "--trigger", "nope", "--fast"]) == 2
    assert "--trigger must be NAME@T" in capsys.readouterr().err
    assert main(["realtime", str(setup["path"]), "--trigger", "nope@1", "--fast",
                 "--cache-dir", str(setup["cache"])]) == 2
    assert "no failure named 'nope'" in capsys.readouterr().err
