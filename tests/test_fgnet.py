"""net_fdm v24 packets: layout, round trip, the optional flightgear-python struct, UDP."""

from __future__ import annotations

import math
import socket

import numpy as np
import pytest

from casice.codegen import fgnet


def _state():
    # V, alpha, beta, p, q, r, phi, theta, psi, x_N, y_E, h
    return np.array([125.0, 0.05, 0.01, 0.02, -0.01, 0.005, 0.2, 0.06, 1.1, 1500.0, -800.0,
                     4450.0])


def test_packet_is_408_bytes_version_24_network_order():
    pkt = fgnet.encode_fdm(fgnet.pose_from_state(_state()), backend="struct")
    assert len(pkt) == fgnet.FDM_SIZE == 408
    assert pkt[:4] == b"\x00\x00\x00\x18"  # 24, big-endian


def test_round_trip_position_attitude_speed():
    xs = _state()
    d = fgnet.decode_fdm(fgnet.encode_fdm(fgnet.pose_from_state(xs, lat0_deg=52.0,
                                                                lon0_deg=4.0), backend="struct"))
    assert d["version"] == 24
    assert d["lat_rad"] == pytest.approx(math.radians(52.0) + 1500.0 / 6378137.0, abs=1e-15)
    assert d["lon_rad"] == pytest.approx(
        math.radians(4.0) - 800.0 / (6378137.0 * math.cos(math.radians(52.0))), abs=1e-15)
    assert d["alt_m"] == 4450.0
    for key, v in (("phi_rad", 0.2), ("theta_rad", 0.06), ("psi_rad", 1.1), ("alpha_rad", 0.05),
                   ("beta_rad", 0.01)):
        assert d[key] == pytest.approx(v, rel=1e-7)  # float32 fields
    speed = math.sqrt(d["v_north_ft_per_s"] ** 2 + d["v_east_ft_per_s"] ** 2
                      + d["v_down_ft_per_s"] ** 2) * 0.3048
    body = math.sqrt(d["v_body_u"] ** 2 + d["v_body_v"] ** 2 + d["v_body_w"] ** 2) * 0.3048
    assert speed == pytest.approx(125.0, rel=1e-6) and body == pytest.approx(125.0, rel=1e-6)
    # calibrated, not true airspeed: at 4450 m the indicator reads about a fifth less
    assert d["vcas"] == pytest.approx(fgnet.pose_from_state(xs).vcas_kt, rel=1e-6)
    assert d["vcas"] < 0.85 * 125.0 / 0.514444
    # wings level, level flight: the earth velocity points along the heading
    d2 = fgnet.decode_fdm(fgnet.encode_fdm(fgnet.pose_from_state(
        [100, 0.0, 0, 0, 0, 0, 0, 0.0, 0.5, 0, 0, 1000]), backend="struct"))
    assert math.atan2(d2["v_east_ft_per_s"], d2["v_north_ft_per_s"]) == pytest.approx(0.5)
    assert d2["climb_rate_ft_per_s"] == pytest.approx(0.0, abs=1e-5)


@pytest.mark.fg
def test_flightgear_python_struct_gives_the_same_bytes():
    from flightgear_python.fdm_v24 import fdm_struct

    pose = fgnet.pose_from_state(_state(), np.r_[-0.02, -0.02, 0.05, -0.05, 0.01, 0.5, 0.5],
                                 stall_margin_rad=0.01)
    a = fgnet.encode_fdm(pose, cur_time=1234, backend="struct")
    b = fgnet.encode_fdm(pose, cur_time=1234, backend="flightgear-python")
    assert a == b
    parsed = fdm_struct.parse(a)
    assert parsed.alt_m == 4450.0 and parsed.cur_time_s == 1234
    assert list(parsed.eng_state)[:2] == ["running", "running"]


def test_bad_packets_and_backends_are_clear_errors():
    with pytest.raises(ValueError, match="must be 408 bytes"):
        fgnet.decode_fdm(b"\0" * 100)
    bad = bytearray(fgnet.encode_fdm(fgnet.pose_from_state(_state()), backend="struct"))
    bad[3] = 25
    with pytest.raises(ValueError, match="version 25, expected 24"):
        fgnet.decode_fdm(bytes(bad))
    with pytest.raises(ValueError, match="backend must be"):
        fgnet.resolve_backend("pickle")
    with pytest.raises(ValueError, match="12 finite states"):
        fgnet.pose_from_state([1.0, 2.0])


def test_udp_stream_to_a_local_socket():
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(5.0)
    port = rx.getsockname()[1]
    try:
        with fgnet.FgFdmSender("127.0.0.1", port) as tx:
            for k in range(3):
                xs = _state()
                xs[11] += k
                tx.send_state(xs)
            assert tx.sent == 3 and tx.errors == 0
        pkts = [rx.recv(2048) for _ in range(3)]
    finally:
        rx.close()
    decoded = [fgnet.decode_fdm(p) for p in pkts]
    assert [d["alt_m"] for d in decoded] == [4450.0, 4451.0, 4452.0]
    assert decoded[0]["psi_rad"] == pytest.approx(1.1, rel=1e-7)


# U.S. Standard Atmosphere, 1976 (NOAA-S/T 76-1562), Part 4, Table I, geometric altitude: T [K]
# and P [mb] as printed (the rows tests/test_atmosphere.py transcribes, pages 55 and 59);
# sea level 288.150 K, 1013.25 mb.
_USSA76 = {0.0: (288.150, 1013.25), 4500.0: (258.921, 577.52), 11000.0: (216.774, 226.99),
           15000.0: (216.650, 121.11)}


def _cas_standard(V, h):
    """Calibrated airspeed from the standard subsonic pitot relation (isentropic flow,
    gamma = 1.4, R = 287.05287 J/(kg K)): qc = p ((1 + M^2/5)^3.5 - 1),
    CAS = a0 sqrt(5 ((qc/p0 + 1)^(2/7) - 1)), with p and T from the printed 1976 table, not
    from casice's atmosphere."""
    T, p = _USSA76[h]
    T0, p0 = _USSA76[0.0]
    a, a0 = math.sqrt(1.4 * 287.05287 * T), math.sqrt(1.4 * 287.05287 * T0)
    qc = p * ((1.0 + 0.2 * (V / a) ** 2) ** 3.5 - 1.0)
    return a0 * math.sqrt(5.0 * ((qc / p0 + 1.0) ** (2.0 / 7.0) - 1.0))


@pytest.mark.parametrize("h", [4500.0, 11000.0, 15000.0])
@pytest.mark.parametrize("V", [110.0, 180.0, 240.0])
def test_vcas_is_the_calibrated_airspeed_of_the_1976_atmosphere(h, V):
    """net_fdm's vcas at three altitudes against CAS computed from the printed table: its
    pressure, truncated to 5 figures (up to 7e-5 relative), and the float32 field allow
    about 1e-4 relative."""
    xs = np.array([V, 0.05, 0, 0, 0, 0, 0, 0.05, 0, 0, 0, h])
    d = fgnet.decode_fdm(fgnet.encode_fdm(fgnet.pose_from_state(xs), backend="struct"))
    ref_kt = _cas_standard(V, h) / 0.514444
    assert d["vcas"] == pytest.approx(ref_kt, rel=1e-4)
    assert d["vcas"] < V / 0.514444  # CAS below TAS above sea level


def test_vcas_equals_tas_at_sea_level_and_the_issue_case():
    for V in (60.0, 125.0, 200.0):
        assert fgnet.pose_from_state([V, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.0]).vcas_kt == \
            pytest.approx(V / 0.514444, rel=1e-12)
    # issue 27: 110 m/s TAS at 4450 m was shown as 214.7 kt (TAS), about 25 % over CAS
    cas_kt = fgnet.pose_from_state([110.0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 4450.0]).vcas_kt
    assert 110.0 / 0.514444 == pytest.approx(213.8, abs=0.1)
    assert 1.2 < 110.0 / 0.514444 / cas_kt < 1.3


def test_pilot_accelerations_are_sent():
    pose = fgnet.pose_from_state(_state(), accel_pilot=(0.49, -0.3, -9.9))
    d = fgnet.decode_fdm(fgnet.encode_fdm(pose, backend="struct"))
    assert d["A_X_pilot_ft_per_s_per_s"] == pytest.approx(0.49 / 0.3048, rel=1e-6)
    assert d["A_Y_pilot_ft_per_s_per_s"] == pytest.approx(-0.3 / 0.3048, rel=1e-6)
    assert d["A_Z_pilot_ft_per_s_per_s"] == pytest.approx(-9.9 / 0.3048, rel=1e-6)
    with pytest.raises(ValueError, match="pilot_station_m"):
        fgnet.FgFdmSender(pilot_station_m=(1.0, 2.0))


def test_fg_help_and_docs_say_50_hz():
    from pathlib import Path

    from casice.cli import _parser

    root = Path(__file__).resolve().parents[1]
    sub = _parser()._subparsers._group_actions[0].choices["realtime"].format_help()
    for text in ((root / "docs" / "realtime.md").read_text(),
                 (root / "docs" / "codegen.md").read_text(), sub):
        assert "socket,in,60" not in text
    assert "socket,in,50,,5550,udp" in sub and "50 Hz" in sub
