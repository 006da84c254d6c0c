"""FlightGear native links: the simulation state as net_fdm v24 packets, the pilot's controls
from net_ctrls v27 packets (UDP, network byte order)."""

from __future__ import annotations

import math
import socket
import struct
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model.atmosphere import H_MAX_M, calibrated_airspeed

__all__ = [
    "CTRLS_PORT",
    "CTRLS_SIZE",
    "CTRLS_VERSION",
    "FDM_PORT",
    "FDM_SIZE",
    "FDM_VERSION",
    "FgControls",
    "FgCtrlsReceiver",
    "FgFdmSender",
    "FgPose",
    "ctrls_fields",
    "decode_ctrls",
    "decode_fdm",
    "encode_ctrls",
    "encode_fdm",
    "fdm_fields",
    "flightgear_python_available",
    "pose_from_state",
    "resolve_backend",
]

#: net_fdm protocol version and packet size [bytes] (FlightGear src/Network/net_fdm.hxx).
FDM_VERSION = 24
FDM_SIZE = 408
#: Default UDP port of ``--native-fdm=socket,in,50,,5550,udp``.
FDM_PORT = 5550

_FT = 0.3048  # [m/ft]
_KT = 0.514444  # [(m/s)/kt]
_R_EARTH_M = 6378137.0  # WGS-84 equatorial radius [m], flat-earth position offsets

# net_fdm v24 in network byte order; the names follow flightgear-python's fdm_v24 struct.
_FIELDS: tuple[tuple[str, str, int], ...] = (
    ("version", "I", 1), ("_padding", "I", 1),
    ("lon_rad", "d", 1), ("lat_rad", "d", 1), ("alt_m", "d", 1),
    ("agl_m", "f", 1), ("phi_rad", "f", 1), ("theta_rad", "f", 1), ("psi_rad", "f", 1),
    ("alpha_rad", "f", 1), ("beta_rad", "f", 1),
    ("phidot_rad_per_s", "f", 1), ("thetadot_rad_per_s", "f", 1), ("psidot_rad_per_s", "f", 1),
    ("vcas", "f", 1), ("climb_rate_ft_per_s", "f", 1),
    ("v_north_ft_per_s", "f", 1), ("v_east_ft_per_s", "f", 1), ("v_down_ft_per_s", "f", 1),
    ("v_body_u", "f", 1), ("v_body_v", "f", 1), ("v_body_w", "f", 1),
    ("A_X_pilot_ft_per_s_per_s", "f", 1), ("A_Y_pilot_ft_per_s_per_s", "f", 1),
    ("A_Z_pilot_ft_per_s_per_s", "f", 1),
    ("stall_warning", "f", 1), ("slip_deg", "f", 1),
    ("num_engines", "I", 1), ("eng_state", "I", 4),
    ("rpm", "f", 4), ("fuel_flow_gal_per_hr", "f", 4), ("fuel_px_psi", "f", 4),
    ("egt_deg_F", "f", 4), ("cht_deg_F", "f", 4), ("mp_osi", "f", 4), ("tit", "f", 4),
    ("oil_temp_deg_F", "f", 4), ("oil_px_psi", "f", 4),
    ("num_tanks", "I", 1), ("fuel_quantity", "f", 4),
    ("num_wheels", "I", 1), ("wow", "I", 3), ("gear_pos", "f", 3), ("gear_steer", "f", 3),
    ("gear_compression", "f", 3),
    ("cur_time_s", "I", 1), ("warp_s", "i", 1), ("visibility_m", "f", 1),
    ("elevator", "f", 1), ("elevator_trim_tab", "f", 1), ("left_flap", "f", 1),
    ("right_flap", "f", 1), ("left_aileron", "f", 1), ("right_aileron", "f", 1),
    ("rudder", "f", 1), ("nose_wheel", "f", 1), ("speedbrake", "f", 1), ("spoilers", "f", 1),
)  # fmt: skip
_STRUCT = struct.Struct(">" + "".join(f"{n}{c}" if n > 1 else c for _, c, n in _FIELDS))
assert _STRUCT.size == FDM_SIZE


def fdm_fields() -> tuple[str, ...]:
    """Field names of the packet, in order."""
    return tuple(n for n, _, _ in _FIELDS)


def flightgear_python_available() -> bool:
    """True if the optional ``flightgear-python`` package (extra ``fg``) can be imported."""
    try:
        import flightgear_python.fdm_v24  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass(frozen=True)
class FgPose:
    """What FlightGear draws: position, attitude, rates and speeds (SI, rad).

    Attributes
    ----------
    lat_rad, lon_rad, alt_m : float
        Geodetic latitude, longitude [rad] and altitude [m].
    phi_rad, theta_rad, psi_rad : float
        Euler angles [rad].
    alpha_rad, beta_rad : float
        Aerodynamic angles [rad].
    phidot, thetadot, psidot : float
        Euler angle rates [rad/s].
    v_north, v_east, v_down : float
        Earth-axis velocity [m/s].
    u_body, v_body, w_body : float
        Body-axis velocity [m/s].
    vcas_kt : float
        Calibrated airspeed [kt], from the true airspeed and the model's 1976 atmosphere
        (:func:`casice.model.atmosphere.calibrated_airspeed`).
    n_z : float
        Load factor [g] (the pilot z acceleration is -n_z g when ``accel_pilot`` is not given).
    stall_warning : float
        0 .. 1.
    elevator, aileron, rudder : float
        Normalised surface positions -1 .. 1.
    accel_pilot : tuple of float or None
        Specific force at the pilot station in body axes [m/s^2] (x forward, y right, z down;
        what an accelerometer there measures; ``casice_pilot_accel``): net_fdm's
        ``A_X/A_Y/A_Z_pilot``. None: A_X = A_Y = 0 and A_Z = -n_z g.
    """

    lat_rad: float
    lon_rad: float
    alt_m: float
    phi_rad: float
    theta_rad: float
    psi_rad: float
    alpha_rad: float = 0.0
    beta_rad: float = 0.0
    phidot: float = 0.0
    thetadot: float = 0.0
    psidot: float = 0.0
    v_north: float = 0.0
    v_east: float = 0.0
    v_down: float = 0.0
    u_body: float = 0.0
    v_body: float = 0.0
    w_body: float = 0.0
    vcas_kt: float = 0.0
    n_z: float = 1.0
    stall_warning: float = 0.0
    elevator: float = 0.0
    aileron: float = 0.0
    rudder: float = 0.0
    accel_pilot: tuple[float, float, float] | None = None


def pose_from_state(xs: Any, u: Any = None, *, lat0_deg: float = 51.9569,
                    lon0_deg: float = 4.4375, n_z: float = 1.0,
                    stall_margin_rad: float | None = None,
                    surface_limit_rad: float = math.radians(20.0), wind_ned: Any = None,
                    accel_pilot: Any = None) -> FgPose:
    """Map a casice state to a FlightGear pose (flat earth around ``lat0``, ``lon0``).

    Parameters
    ----------
    xs : array_like
        ``V, alpha, beta, p, q, r, phi, theta, psi, x_N, y_E, h`` (12 or 13 values; SI, rad).
    u : array_like, optional
        Inputs ``de_L, de_R, da_L, da_R, dr, thr_L, thr_R`` [rad, -] for the surface display.
    lat0_deg, lon0_deg : float
        Geodetic origin of ``x_N, y_E`` [deg] (default Rotterdam The Hague airport, EHRD).
    n_z : float
        Load factor [g].
    stall_margin_rad : float, optional
        Stall margin [rad]; the warning ramps from 0 at 2 deg margin to 1 at 0.
    surface_limit_rad : float
        Deflection shown as full scale [rad].
    wind_ned : array_like, optional
        Steady wind [m/s] (NED): the earth-axis velocity is the air-relative one plus it (the
        position ``x_N, y_E`` already includes the drift).
    accel_pilot : array_like, optional
        Specific force at the pilot station, body axes [m/s^2] (``casice_pilot_accel``).

    Notes
    -----
    The calibrated airspeed is computed from ``V`` and ``h`` with the model's 1976 atmosphere
    (:func:`casice.model.atmosphere.calibrated_airspeed`); with a wind the air-relative ``V`` is
    still the one the airspeed indicator sees.
    """
    s = np.asarray(xs, dtype=float).ravel()
    if s.size < 12 or not np.all(np.isfinite(s[:12])):
        raise ValueError("pose_from_state needs 12 finite states V ... h")
    V, al, be, p, q, r, phi, th, psi, xn, ye, h = (float(v) for v in s[:12])
    ub = V * math.cos(al) * math.cos(be)
    vb = V * math.sin(be)
    wb = V * math.sin(al) * math.cos(be)
    cph, sph, cth, sth, cps, sps = (math.cos(phi), math.sin(phi), math.cos(th), math.sin(th),
                                    math.cos(psi), math.sin(psi))
    # body to NED (3-2-1 Euler angles)
    vn = (cth * cps) * ub + (sph * sth * cps - cph * sps) * vb + (cph * sth * cps + sph * sps) * wb
    ve = (cth * sps) * ub + (sph * sth * sps + cph * cps) * vb + (cph * sth * sps - sph * cps) * wb
    vd = (-sth) * ub + (sph * cth) * vb + (cph * cth) * wb
    if wind_ned is not None:
        wn, we, wd = (float(v) for v in np.asarray(wind_ned, dtype=float).ravel()[:3])
        vn, ve, vd = vn + wn, ve + we, vd + wd
    phid = p + math.tan(th) * (q * sph + r * cph)
    thd = q * cph - r * sph
    psid = (q * sph + r * cph) / cth
    lat0 = math.radians(lat0_deg)
    lat = lat0 + xn / _R_EARTH_M
    lon = math.radians(lon0_deg) + ye / (_R_EARTH_M * math.cos(lat0))
    warn = 0.0
    if stall_margin_rad is not None:
        warn = min(max(1.0 - stall_margin_rad / math.radians(2.0), 0.0), 1.0)
    vcas = float(calibrated_airspeed(V, min(max(h, 0.0), H_MAX_M)))
    acc = None
    if accel_pilot is not None:
        acc = tuple(float(v) for v in np.asarray(accel_pilot, dtype=float).ravel()[:3])
    el = ail = rud = 0.0
    if u is not None:
        uu = np.asarray(u, dtype=float).ravel()
        el = 0.5 * (uu[0] + uu[1]) / surface_limit_rad
        ail = 0.5 * (uu[2] - uu[3]) / surface_limit_rad
        rud = uu[4] / surface_limit_rad
    def clip(v: float) -> float:
        return min(max(v, -1.0), 1.0)

    return FgPose(lat, lon, h, phi, th, psi, al, be, phid, thd, psid, vn, ve, vd, ub, vb, wb,
                  vcas / _KT, n_z, warn, clip(el), clip(ail), clip(rud), acc)


def _values(pose: FgPose, cur_time: int) -> dict[str, Any]:
    g = 9.80665
    return {
        "lon_rad": pose.lon_rad, "lat_rad": pose.lat_rad, "alt_m": pose.alt_m,
        "agl_m": pose.alt_m, "phi_rad": pose.phi_rad, "theta_rad": pose.theta_rad,
        "psi_rad": pose.psi_rad, "alpha_rad": pose.alpha_rad, "beta_rad": pose.beta_rad,
        "phidot_rad_per_s": pose.phidot, "thetadot_rad_per_s": pose.thetadot,
        "psidot_rad_per_s": pose.psidot, "vcas": pose.vcas_kt,
        "climb_rate_ft_per_s": -pose.v_down / _FT,
        "v_north_ft_per_s": pose.v_north / _FT, "v_east_ft_per_s": pose.v_east / _FT,
        "v_down_ft_per_s": pose.v_down / _FT,
        "v_body_u": pose.u_body / _FT, "v_body_v": pose.v_body / _FT,
        "v_body_w": pose.w_body / _FT,
        "A_X_pilot_ft_per_s_per_s": pose.accel_pilot[0] / _FT if pose.accel_pilot else 0.0,
        "A_Y_pilot_ft_per_s_per_s": pose.accel_pilot[1] / _FT if pose.accel_pilot else 0.0,
        "A_Z_pilot_ft_per_s_per_s": (pose.accel_pilot[2] if pose.accel_pilot
                                     else -pose.n_z * g) / _FT,
        "stall_warning": pose.stall_warning, "num_engines": 2, "eng_state": [2, 2, 0, 0],
        "num_tanks": 1, "fuel_quantity": [1000.0, 0.0, 0.0, 0.0], "num_wheels": 3,
        "gear_pos": [0.0, 0.0, 0.0], "cur_time_s": cur_time, "visibility_m": 20000.0,
        "elevator": pose.elevator, "left_aileron": pose.aileron,
        "right_aileron": -pose.aileron, "rudder": pose.rudder,
    }


def resolve_backend(backend: str = "auto") -> str:
    """``"auto"`` -> ``"flightgear-python"`` if installed, else ``"struct"``; others checked."""
    if backend == "auto":
        return "flightgear-python" if flightgear_python_available() else "struct"
    if backend not in ("struct", "flightgear-python"):
        raise ValueError(f"FlightGear packing backend must be auto, struct or "
                         f"flightgear-python, got {backend!r}")
    return backend


def encode_fdm(pose: FgPose, *, cur_time: int | None = None, backend: str = "auto") -> bytes:
    """The 408-byte net_fdm v24 packet (network byte order) for ``pose``.

    Parameters
    ----------
    pose : FgPose
        What to send.
    cur_time : int, optional
        Unix time [s] for ``cur_time_s`` (default now).
    backend : {"auto", "struct", "flightgear-python"}
        ``flightgear-python`` builds with that package's ``fdm_v24`` construct definition (the
        maintained layout; about 0.1 ms a packet); ``struct`` packs the same bytes with the
        standard library (about 0.03 ms, no dependency). ``auto`` (default) uses the package
        when it is installed.
    """
    now = int(time.time()) if cur_time is None else int(cur_time)
    vals = _values(pose, now)
    backend = resolve_backend(backend)
    if backend == "flightgear-python":
        try:
            from flightgear_python.fdm_v24 import fdm_struct
        except ImportError:
            raise ValueError("backend 'flightgear-python' needs the optional package "
                             "flightgear-python (pip install 'casice[fg]')") from None
        full = {n: ([0] * k if k > 1 else 0) for n, _, k in _FIELDS if n != "version"}
        full["_padding"] = b"\0\0\0\0"
        full["eng_state"] = ["off"] * 4
        for k, v in vals.items():
            full[k] = v
        full["eng_state"] = [{0: "off", 1: "cranking", 2: "running"}[int(e)]
                             for e in vals["eng_state"]]
        return bytes(fdm_struct.build(full))
    flat: list[Any] = []
    for name, code, n in _FIELDS:
        if name == "version":
            v: Any = FDM_VERSION
        else:
            v = vals.get(name, [0] * n if n > 1 else 0)
        if n > 1:
            flat.extend(int(x) if code in "Ii" else float(x) for x in v)
        else:
            flat.append(int(v) if code in "Ii" else float(v))
    return _STRUCT.pack(*flat)


def decode_fdm(data: bytes) -> dict[str, Any]:
    """Decode a net_fdm v24 packet into a dict keyed by :func:`fdm_fields`.

    Raises
    ------
    ValueError
        Wrong size or version.
    """
    if len(data) != FDM_SIZE:
        raise ValueError(f"net_fdm v{FDM_VERSION} packet must be {FDM_SIZE} bytes, "
                         f"got {len(data)}")
    flat = list(_STRUCT.unpack(data))
    out: dict[str, Any] = {}
    i = 0
    for name, _, n in _FIELDS:
        out[name] = flat[i] if n == 1 else flat[i:i + n]
        i += n
    if out["version"] != FDM_VERSION:
        raise ValueError(f"net_fdm version {out['version']}, expected {FDM_VERSION}")
    return out


class FgFdmSender:
    """Send net_fdm v24 packets over UDP (default 127.0.0.1:5550), non-blocking.

    FlightGear side: ``fgfs --fdm=null --native-fdm=socket,in,50,,5550,udp`` (50 Hz: casice
    sends one packet per 0.02 s frame).
    A send that the OS refuses (no listener, full buffer) is counted in ``errors``, never
    raised, so the paced loop is not disturbed.

    ``pilot_station_m`` is the pilot's position from the centre of gravity in body axes [m]
    (x forward, y right, z down) where the real-time loop evaluates ``A_X/A_Y/A_Z_pilot``
    (``casice_pilot_accel``); the default (0, 0, 0) is the centre of gravity, as the shipped
    aircraft files give no pilot station.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = FDM_PORT, *,
                 backend: str = "auto", lat0_deg: float = 51.9569, lon0_deg: float = 4.4375,
                 pilot_station_m: Any = (0.0, 0.0, 0.0)):
        if not (0 < int(port) < 65536):
            raise ValueError(f"UDP port must be 1..65535, got {port}")
        self.address = (host, int(port))
        self.backend = resolve_backend(backend)
        self.lat0_deg, self.lon0_deg = lat0_deg, lon0_deg
        self.pilot_station_m = np.array(pilot_station_m, dtype=float).ravel()
        if self.pilot_station_m.shape != (3,) or not np.all(np.isfinite(self.pilot_station_m)):
            raise ValueError(f"pilot_station_m must be 3 finite numbers [m], got "
                             f"{pilot_station_m!r}")
        self.sent = 0
        self.errors = 0
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setblocking(False)

    def send_pose(self, pose: FgPose) -> None:
        """Encode and send one packet."""
        try:
            self._sock.sendto(encode_fdm(pose, backend=self.backend), self.address)
            self.sent += 1
        except OSError:
            self.errors += 1

    def send_state(self, xs: Any, u: Any = None, **kw: Any) -> None:
        """:func:`pose_from_state` then :meth:`send_pose`."""
        self.send_pose(pose_from_state(xs, u, lat0_deg=self.lat0_deg, lon0_deg=self.lon0_deg,
                                       **kw))

    def close(self) -> None:
        """Close the UDP socket."""
        self._sock.close()

    def __enter__(self) -> FgFdmSender:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


# --------------------------------------------------------------------------- net_ctrls v27
#: net_ctrls protocol version and packet size [bytes] (FlightGear src/Network/net_ctrls.hxx).
CTRLS_VERSION = 27
CTRLS_SIZE = 744
#: Default UDP port casice listens on for ``--native-ctrls=socket,out,50,127.0.0.1,5600,udp``.
CTRLS_PORT = 5600

# net_ctrls v27 in network byte order, field for field as flightgear-python's ctrls_v27 struct
# (which follows net_ctrls.hxx); the _padding words are the C compiler's alignment of the
# following doubles. Arrays: 4 engines, 8 tanks, 5 transfer pumps, 25 reserved words.
_CTRLS_FIELDS: tuple[tuple[str, str, int], ...] = (
    ("version", "I", 1), ("_padding0", "I", 1),
    ("aileron", "d", 1), ("elevator", "d", 1), ("rudder", "d", 1),
    ("aileron_trim", "d", 1), ("elevator_trim", "d", 1), ("rudder_trim", "d", 1),
    ("flaps", "d", 1), ("spoilers", "d", 1), ("speedbrake", "d", 1),
    ("flaps_power", "I", 1), ("flap_motor_ok", "I", 1), ("num_engines", "I", 1),
    ("master_bat", "I", 4), ("master_alt", "I", 4), ("magnetos", "I", 4),
    ("starter_power", "I", 4), ("_padding3", "I", 1),
    ("throttle", "d", 4), ("mixture", "d", 4), ("condition", "d", 4),
    ("fuel_pump_power", "I", 4), ("prop_advance", "d", 4), ("feed_tank_to", "I", 4),
    ("reverse", "I", 4), ("engine_ok", "I", 4), ("mag_left_ok", "I", 4),
    ("mag_right_ok", "I", 4), ("spark_plugs_ok", "I", 4), ("oil_press_status", "I", 4),
    ("fuel_pump_ok", "I", 4), ("num_tanks", "I", 1), ("fuel_selector", "I", 8),
    ("xfer_pump", "I", 5), ("cross_feed", "I", 1), ("_padding4", "I", 1),
    ("brake_left", "d", 1), ("brake_right", "d", 1), ("copilot_brake_left", "d", 1),
    ("copilot_brake_right", "d", 1), ("brake_parking", "d", 1),
    ("gear_handle", "I", 1), ("master_avionics", "I", 1),
    ("comm_1_MHz", "d", 1), ("comm_2_MHz", "d", 1), ("nav_1_MHz", "d", 1), ("nav_2_MHz", "d", 1),
    ("wind_speed_kt", "d", 1), ("wind_dir_deg", "d", 1), ("turbulence_norm", "d", 1),
    ("temp_c", "d", 1), ("press_inhg", "d", 1), ("hground_m", "d", 1), ("magvar_deg", "d", 1),
    ("icing", "I", 1), ("speedup", "I", 1), ("freeze", "I", 1), ("_reserved", "I", 25),
)  # fmt: skip
_CTRLS_STRUCT = struct.Struct(">" + "".join(f"{n}{c}" if n > 1 else c
                                            for _, c, n in _CTRLS_FIELDS))
assert _CTRLS_STRUCT.size == CTRLS_SIZE
# enum fields of the flightgear-python struct (names <-> the integers on the wire)
_CTRLS_ENUMS: dict[str, dict[int, str]] = {
    "flaps_power": {0: "unavailable", 1: "available"},
    **{k: {0: "off", 1: "on"} for k in ("master_bat", "master_alt", "starter_power",
                                        "fuel_pump_power", "fuel_selector", "cross_feed",
                                        "master_avionics")},
    "spark_plugs_ok": {0: "fouled", 1: "ok"},
    "oil_press_status": {0: "normal", 1: "low", 2: "full_fail"},
    "gear_handle": {0: "up", 1: "down"},
}


def ctrls_fields() -> tuple[str, ...]:
    """Field names of the net_ctrls v27 packet, in order."""
    return tuple(n for n, _, _ in _CTRLS_FIELDS)


@dataclass(frozen=True)
class FgControls:
    """The pilot's controls from one net_ctrls packet (FlightGear's normalised units).

    Attributes
    ----------
    aileron, elevator, rudder : float
        Stick and pedals, -1 .. 1 (aileron +1 rolls right, elevator +1 is the stick forward,
        nose down; rudder +1 is the right pedal, nose right).
    aileron_trim, elevator_trim, rudder_trim : float
        Trim, -1 .. 1, same senses.
    throttle : tuple of float
        Throttle levers 0 .. 1 of the 4 engine slots.
    num_engines : int
        Engines FlightGear reports.
    engine_ok : tuple of int
        FlightGear's engine serviceability flags (1 = serviceable).
    """

    aileron: float = 0.0
    elevator: float = 0.0
    rudder: float = 0.0
    aileron_trim: float = 0.0
    elevator_trim: float = 0.0
    rudder_trim: float = 0.0
    throttle: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    num_engines: int = 2
    engine_ok: tuple[int, ...] = (1, 1, 1, 1)


def _ctrls_values(c: FgControls) -> dict[str, Any]:
    thr = list(c.throttle) + [0.0] * (4 - len(c.throttle))
    ok = list(c.engine_ok) + [1] * (4 - len(c.engine_ok))
    return {"version": CTRLS_VERSION, "aileron": c.aileron, "elevator": c.elevator,
            "rudder": c.rudder, "aileron_trim": c.aileron_trim,
            "elevator_trim": c.elevator_trim, "rudder_trim": c.rudder_trim,
            "num_engines": c.num_engines, "throttle": thr[:4], "engine_ok": ok[:4],
            "num_tanks": 1, "speedup": 1}


def encode_ctrls(controls: FgControls, *, backend: str = "auto") -> bytes:
    """The 744-byte net_ctrls v27 packet FlightGear would send for ``controls`` (other fields
    zero; used to play FlightGear's part in tests).

    Parameters
    ----------
    controls : FgControls
    backend : {"auto", "struct", "flightgear-python"}
        As :func:`encode_fdm`.
    """
    vals = _ctrls_values(controls)
    if resolve_backend(backend) == "flightgear-python":
        from flightgear_python.ctrls_v27 import ctrls_struct

        full: dict[str, Any] = {}
        for n, code, k in _CTRLS_FIELDS:
            if n == "version":
                continue
            zero: Any = 0.0 if code == "d" else 0
            v = vals.get(n, [zero] * k if k > 1 else zero)
            if n in _CTRLS_ENUMS:
                v = [_CTRLS_ENUMS[n][int(e)] for e in v] if k > 1 else _CTRLS_ENUMS[n][int(v)]
            full[n] = v
        for n in ("_padding0", "_padding3", "_padding4"):
            full[n] = b"\0" * 4
        full["_reserved"] = b"\0" * 100
        full["freeze"] = {"other": 0, "fuel": 0, "position": 0, "master": 0}
        return bytes(ctrls_struct.build(full))
    flat: list[Any] = []
    for n, code, k in _CTRLS_FIELDS:
        zero = 0.0 if code == "d" else 0
        v = vals.get(n, [zero] * k if k > 1 else zero)
        if k > 1:
            flat.extend(float(e) if code == "d" else int(e) for e in v)
        else:
            flat.append(float(v) if code == "d" else int(v))
    return _CTRLS_STRUCT.pack(*flat)


def decode_ctrls(data: bytes, *, backend: str = "auto") -> FgControls:
    """Decode a net_ctrls v27 packet.

    ``backend`` as :func:`encode_fdm`: ``flightgear-python`` parses with that package's
    ``ctrls_v27`` struct, ``struct`` with the standard library (the same layout).

    Raises
    ------
    ValueError
        Wrong size, wrong version, or a non-finite control value.
    """
    if len(data) != CTRLS_SIZE:
        raise ValueError(f"net_ctrls v{CTRLS_VERSION} packet must be {CTRLS_SIZE} bytes, "
                         f"got {len(data)}")
    version = struct.unpack_from(">I", data)[0]
    if version != CTRLS_VERSION:
        raise ValueError(f"net_ctrls version {version}, expected {CTRLS_VERSION}")
    if resolve_backend(backend) == "flightgear-python":
        from flightgear_python.ctrls_v27 import ctrls_struct

        p = ctrls_struct.parse(data)
        get: Any = p.__getitem__
    else:
        flat = _CTRLS_STRUCT.unpack(data)
        d: dict[str, Any] = {}
        i = 0
        for n, _, k in _CTRLS_FIELDS:
            d[n] = flat[i] if k == 1 else flat[i:i + k]
            i += k
        get = d.__getitem__
    c = FgControls(float(get("aileron")), float(get("elevator")), float(get("rudder")),
                   float(get("aileron_trim")), float(get("elevator_trim")),
                   float(get("rudder_trim")), tuple(float(v) for v in get("throttle")),
                   int(get("num_engines")), tuple(int(v) for v in get("engine_ok")))
    vals = (c.aileron, c.elevator, c.rudder, c.aileron_trim, c.elevator_trim, c.rudder_trim,
            *c.throttle)
    if not all(math.isfinite(v) for v in vals):
        raise ValueError("net_ctrls packet with a non-finite control value")
    return c


class FgCtrlsReceiver:
    """Receive net_ctrls v27 packets on a UDP port (default 127.0.0.1:5600), non-blocking.

    FlightGear side: ``fgfs --native-ctrls=socket,out,50,127.0.0.1,5600,udp``.
    :meth:`poll` reads every datagram waiting and returns the newest valid one (None if none
    came); a packet of the wrong size or version is counted in ``bad`` (``last_error`` says
    why), never raised, so the paced loop goes on.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = CTRLS_PORT, *,
                 backend: str = "auto"):
        if not (0 <= int(port) < 65536):
            raise ValueError(f"UDP port must be 0..65535, got {port}")
        self.backend = resolve_backend(backend)
        self.received = 0
        self.bad = 0
        self.last_error = ""
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((host, int(port)))
        except OSError as exc:
            self._sock.close()
            raise ValueError(f"cannot listen for FlightGear controls on {host}:{port}: "
                             f"{exc.strerror or exc}") from None
        self._sock.setblocking(False)
        self.address: tuple[str, int] = self._sock.getsockname()

    @property
    def port(self) -> int:
        """The bound port (useful with port 0)."""
        return int(self.address[1])

    def poll(self) -> FgControls | None:
        """The newest valid controls among the datagrams waiting, or None."""
        newest = None
        while True:
            try:
                data = self._sock.recv(2048)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:
                self.bad += 1
                self.last_error = str(exc)
                break
            try:
                newest = decode_ctrls(data, backend=self.backend)
                self.received += 1
            except ValueError as exc:
                self.bad += 1
                self.last_error = str(exc)
        return newest

    def close(self) -> None:
        """Close the socket."""
        self._sock.close()

    def __enter__(self) -> FgCtrlsReceiver:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
