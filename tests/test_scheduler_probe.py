"""A --scheduler address that answers but is not Dask (issue 22, item 2).

Loopback listeners (127.0.0.1, an ephemeral port, each closed after its test) that send
garbage, a length prefix claiming exabytes, an HTTP server that waits for a request, and a
peer that closes at once. Every case ends within --connect-timeout (plus process start-up) in
one line naming the address and what was wrong, exit status 2; a real scheduler still passes
the probe.
"""

from __future__ import annotations

import http.server
import logging
import socket
import struct
import subprocess
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

dd = pytest.importorskip("dask.distributed",
                         reason="needs the dist extra: pip install 'casice[dist]'")

from casice.analysis.distributed import (  # noqa: E402
    MAX_HANDSHAKE_BYTES,
    DistributedError,
    probe_scheduler,
)

ROOT = Path(__file__).resolve().parents[1]


@contextmanager
def listener(reply: bytes | None, close: bool = False) -> Iterator[str]:
    """A loopback TCP server: each connection gets ``reply`` (None: nothing), then stays open
    (or is closed at once with ``close``) until the test ends."""
    srv = socket.create_server(("127.0.0.1", 0))
    srv.settimeout(0.2)
    stop = threading.Event()
    conns: list[socket.socket] = []

    def serve() -> None:
        while not stop.is_set():
            try:
                c, _ = srv.accept()
            except (TimeoutError, OSError):
                continue
            conns.append(c)
            if reply:
                c.sendall(reply)
            if close:
                c.close()

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    try:
        yield f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    finally:
        stop.set()
        t.join(5)
        for c in conns:
            c.close()
        srv.close()


@contextmanager
def http_server() -> Iterator[str]:
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0),
                                            http.server.SimpleHTTPRequestHandler)
    t = threading.Thread(target=httpd.serve_forever, kwargs={"poll_interval": 0.1},
                         daemon=True)
    t.start()
    try:
        yield f"tcp://127.0.0.1:{httpd.server_address[1]}"
    finally:
        httpd.shutdown()
        httpd.server_close()
        t.join(5)


GARBAGE = bytes(range(256)) * 4
HUGE = struct.pack("<Q", 3 << 60) + b"\x00" * 64  # a length prefix of 3 EiB


@pytest.mark.parametrize("reply, close, why", [
    (GARBAGE, False, "not a Dask handshake"),
    (HUGE, False, "a first message of 3458764513820540928 bytes"),
    (None, False, "sent nothing within 1 s"),
    (None, True, "closed the connection after 0 bytes"),
    (b"HTTP/1.1 400 Bad Request\r\n\r\n", False, "it starts b'HTTP/1.1'"),
    (struct.pack("<Q", 24) + struct.pack("<QQ", 1, 8) + b"\xc1" * 8, False,
     "no msgpack map"),
    (struct.pack("<Q", 24) + struct.pack("<QQ", 1, 9) + b"\x80" * 8, False,
     "do not add up"),
])
def test_probe_names_the_address_and_what_was_wrong(reply, close, why):
    with listener(reply, close) as addr:
        with pytest.raises(DistributedError) as exc:
            probe_scheduler(addr, 1.0)
    msg = str(exc.value)
    assert "\n" not in msg and addr in msg and why in msg, msg


def test_probe_never_reads_past_its_cap():
    """A peer that claims a message just past the cap is refused before anything is read."""
    reply = struct.pack("<Q", MAX_HANDSHAKE_BYTES + 1) + b"\x00" * 1024
    with listener(reply) as addr, pytest.raises(DistributedError, match="a first message"):
        probe_scheduler(addr, 1.0)


def test_probe_http_server():
    with http_server() as addr, pytest.raises(DistributedError, match="sent nothing") as exc:
        probe_scheduler(addr, 1.0)
    assert "HTTP server" in str(exc.value)


def test_probe_accepts_a_real_scheduler():
    cluster = dd.LocalCluster(n_workers=0, dashboard_address=":0",
                              silence_logs=logging.ERROR)
    try:
        probe_scheduler(cluster.scheduler_address, 5.0)
        with dd.Client(cluster.scheduler_address, timeout="5s") as c:  # still usable after
            assert c.scheduler_info()["type"] == "Scheduler"
    finally:
        cluster.close()


def _cli(args: list[str], timeout_s: float) -> subprocess.CompletedProcess:
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    return subprocess.run([sys.executable, "-m", "casice.cli", *args], capture_output=True,
                          text=True, timeout=timeout_s, env=env, cwd=ROOT)


@pytest.mark.parametrize("command", ["sweep", "uq"])
@pytest.mark.parametrize("peer", ["http", "garbage"])
def test_cli_ends_within_the_connect_timeout(tmp_path, command, peer):
    """`sweep` and `uq` against an HTTP server (which used to hang far past
    --connect-timeout) and a garbage sender (which used to end in a 3 EiB allocation): one
    line, exit 2. The subprocess timeout (60 s: the model build plus 1 s) catches a hang."""
    extra = ["--n", "8"] if command == "uq" else ["--ice-times", "0:1:1"]
    ctx = http_server() if peer == "http" else listener(HUGE)
    with ctx as addr:
        r = _cli([command, *extra, "--scheduler", addr, "--connect-timeout", "1", "--quiet",
                  "--out", str(tmp_path / "out")], timeout_s=60)
    err = r.stderr.strip()
    assert r.returncode == 2, err
    assert len(err.splitlines()) == 1 and addr in err and "Traceback" not in err
    assert ("sent nothing" if peer == "http" else "not a Dask handshake") in err
