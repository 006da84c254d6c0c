"""The paced loop (a simulated clock), scenarios through the compiled step, the 60 s check."""

from __future__ import annotations

import shutil
import socket

import numpy as np
import pytest

from casice.codegen import fgnet
from casice.codegen.realtime import run_paced, run_scenario_realtime

needs_cc = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                              reason="needs a C compiler")


class FakeClock:
    """A clock that advances only by sleeping and by the work each frame declares."""

    def __init__(self):
        self.t = 100.0

    def __call__(self):
        self.t += 1e-7  # every read costs a little, so busy waits terminate
        return self.t

    def sleep(self, s):
        self.t += s


def test_paced_loop_counts_overruns_and_keeps_an_absolute_schedule():
    clk = FakeClock()
    work = {3: 0.05, 7: 0.012}  # frame 3 overruns by far, frame 7 fits

    def frame(k):
        clk.t += work.get(k, 0.001)

    st = run_paced(frame, 10, 0.02, clock=clk, sleep=clk.sleep, spin_s=0.0)
    # frame 3 ends 0.05 s after its release: it and frame 4 (released 0.02 s later, started
    # 0.03 s late) miss their deadlines; frame 5 starts 0.011 s late and makes it
    assert st.n_frames == 10 and st.overruns == 2
    assert st.worst_frame == 4 and st.jitter_max_s == pytest.approx(0.03, abs=1e-4)
    assert st.wall_s == pytest.approx(0.181, abs=1e-4)  # no drift from the late frames
    assert st.compute_max_s == pytest.approx(0.05, abs=1e-5)


def test_paced_loop_stops_early_and_rejects_bad_periods():
    st = run_paced(lambda k: k == 4, 100, 0.02, paced=False)
    assert st.n_frames == 5
    with pytest.raises(ValueError, match="positive"):
        run_paced(lambda k: None, 1, 0.0)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("rt_cache")


@needs_cc
def test_scenario_through_compiled_step_streams_to_flightgear(cache):
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(5.0)
    port = rx.getsockname()[1]
    try:
        rep = run_scenario_realtime("doublets_clean", duration_s=2.0, paced=False,
                                    fg=("127.0.0.1", port), cache_dir=cache)
        pkts = [rx.recv(2048) for _ in range(rep.packets_sent)]
    finally:
        rx.close()
    assert rep.stop_reason == "completed" and rep.pacing.n_frames == 100
    assert rep.packets_sent == 100 and rep.packet_errors == 0
    last = fgnet.decode_fdm(pkts[-1])
    assert last["alt_m"] == pytest.approx(rep.final_xs[11], abs=5.0)
    assert np.isfinite(rep.final_xs).all()
    again = run_scenario_realtime("doublets_clean", duration_s=0.1, paced=False, cache_dir=cache)
    assert again.library.status == "cached"


@needs_cc
def test_cli_realtime_interactive_and_bad_input(cache, capsys):
    from casice.cli import main

    assert main(["realtime", "--interactive", "--duration", "1", "--fast",
                 "--cache-dir", str(cache)]) == 0
    assert "50 frames" in capsys.readouterr().out
    assert main(["realtime"]) == 2
    assert "SCENARIO or --interactive" in capsys.readouterr().err
    assert main(["realtime", "no_such_scenario", "--cache-dir", str(cache)]) == 2
    assert "unknown scenario" in capsys.readouterr().err


@needs_cc
@pytest.mark.slow
def test_sixty_seconds_at_50_hz_in_real_time(cache):
    """A measured property of this machine: <= 0.1 % overrunning frames over 60 s."""
    rep = run_scenario_realtime("doublets_clean", duration_s=60.0, paced=True, cache_dir=cache)
    print(rep.pacing.describe())
    assert rep.pacing.n_frames == 3000
    assert rep.pacing.overrun_fraction <= 0.001


@needs_cc
def test_flightgear_gets_calibrated_airspeed_and_pilot_accelerations(cache):
    """The real-time loop's packets: vcas is the calibrated airspeed of the model's atmosphere
    and A_X/A_Y/A_Z the specific force at the pilot station (casice_pilot_accel). In the trim
    (steady, unaccelerated flight) the specific force is minus gravity in body axes:
    (g sin theta, -g sin phi cos theta, -g cos phi cos theta) - an identity of the rigid body,
    not of the model."""
    import math

    from casice.model.atmosphere import calibrated_airspeed

    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(5.0)
    sender = fgnet.FgFdmSender("127.0.0.1", rx.getsockname()[1], backend="struct",
                               pilot_station_m=(4.0, 0.0, -0.5))
    try:
        rep = run_scenario_realtime("elevator_doublet_clean", duration_s=0.6, paced=False,
                                    fg=sender, cache_dir=cache)
        pkts = [fgnet.decode_fdm(rx.recv(2048)) for _ in range(rep.packets_sent)]
    finally:
        rx.close()
        sender.close()
    assert rep.packets_sent == 30
    first = pkts[0]  # the trim, before the doublet at 1 s
    g = 9.80665
    th, ph = first["theta_rad"], first["phi_rad"]
    ft = 0.3048
    assert first["A_X_pilot_ft_per_s_per_s"] * ft == pytest.approx(g * math.sin(th), abs=2e-4)
    assert first["A_Y_pilot_ft_per_s_per_s"] * ft == pytest.approx(
        -g * math.sin(ph) * math.cos(th), abs=2e-4)
    assert first["A_Z_pilot_ft_per_s_per_s"] * ft == pytest.approx(
        -g * math.cos(ph) * math.cos(th), abs=2e-4)
    assert first["A_X_pilot_ft_per_s_per_s"] > 0.1  # nose up in level flight: not the old 0
    V = math.sqrt(first["v_body_u"] ** 2 + first["v_body_v"] ** 2 + first["v_body_w"] ** 2) * ft
    cas_kt = float(calibrated_airspeed(V, first["alt_m"])) / 0.514444
    assert first["vcas"] == pytest.approx(cas_kt, rel=1e-5)  # float32 fields
    assert first["vcas"] < 0.85 * V / 0.514444


@needs_cc
def test_pilot_station_acceleration_adds_the_rotation_terms(tmp_path):
    """casice_pilot_accel at a station r: f_cg + dw/dt x r + w x (w x r), checked against the
    acceleration of the station computed by central differences of its velocity in a
    non-rotating frame along a simulated trajectory (independent of the formula)."""
    from casice import build_model
    from casice import codegen as cg

    m = build_model("citation2", icing="all")
    res = cg.build_cached(m, cache_dir=tmp_path)
    cm = cg.CompiledModel(res)
    xs = np.r_[m.x(V=120.0, alpha=0.08, q=0.15, p=0.3, r=-0.1, theta=0.1, phi=0.4, h=4000.0),
               1.0]
    u, p = m.u(thr=0.6, de=-0.05, da=0.03), m.p(h_ice_min_m=1e9, h_ice_max_m=2e9, melt_rate=0.0)
    r = np.array([4.0, 0.5, -0.5])
    a0 = cm.call("casice_pilot_accel", xs, u, p, np.zeros(3))[0]
    ar = cm.call("casice_pilot_accel", xs, u, p, r)[0]
    # inertial (NED, flat earth) position of the station: x_NED + C_bn r; its second derivative
    # by central differences of the simulated states, minus gravity, in body axes

    def dcm(phi, th, psi):  # body to NED, 3-2-1
        cph, sph, cth, sth, cps, sps = (np.cos(phi), np.sin(phi), np.cos(th), np.sin(th),
                                        np.cos(psi), np.sin(psi))
        return np.array([[cth * cps, sph * sth * cps - cph * sps, cph * sth * cps + sph * sps],
                         [cth * sps, sph * sth * sps + cph * cps, cph * sth * sps - sph * cps],
                         [-sth, sph * cth, cph * cth]])

    def pos(s):
        return np.array([s[9], s[10], -s[11]]) + dcm(s[6], s[7], s[8]) @ r

    def cg_pos(s):
        return np.array([s[9], s[10], -s[11]])

    F = lambda s: cm.sim_dynamics(s, u, p)  # noqa: E731
    h = 1e-3  # RK4 steps of h: their error (h^4) is far below the differencing's (h^2)

    def rk4(s, dt):
        k1 = F(s)
        k2 = F(s + 0.5 * dt * k1)
        k3 = F(s + 0.5 * dt * k2)
        k4 = F(s + dt * k3)
        return s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    sp, sm = rk4(xs, h), rk4(xs, -h)
    C = dcm(xs[6], xs[7], xs[8])
    gvec = np.array([0.0, 0.0, 9.80665])
    for f, p_of in ((a0, cg_pos), (ar, pos)):
        acc_ned = (p_of(sp) - 2 * p_of(xs) + p_of(sm)) / h**2
        ref = C.T @ (acc_ned - gvec)
        assert np.max(np.abs(f - ref)) <= 1e-3, (f, ref)  # O(h^2) differencing error
    assert np.max(np.abs(ar - a0)) > 0.1  # the rotation terms matter at 4 m
