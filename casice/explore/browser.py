"""Headless Chromium for the explore app's browser tests, benchmark and screenshots.

Uses the system's Chromium (Debian's ``chromium`` package, ``/usr/bin/chromium``) through
Playwright's Python API (``pip install playwright``; its own browser download is never used),
with a fresh, empty user-data directory per launch. Also runs the app in a subprocess on a free
loopback port and waits until it answers.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "CHROMIUM",
    "CHROMIUM_ARGS",
    "browser_unavailable",
    "chromium",
    "free_port",
    "move_slider",
    "running_app",
    "running_server",
    "wait_for_panels",
]

#: The system Chromium.
CHROMIUM = os.environ.get("CASICE_CHROMIUM", "/usr/bin/chromium")
#: Flags for a quiet, sandbox-free headless run with no network of its own.
CHROMIUM_ARGS: tuple[str, ...] = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
)


def browser_unavailable() -> str | None:
    """Why the browser tests cannot run here (None when they can)."""
    if not Path(CHROMIUM).exists():
        return (f"{CHROMIUM} not found: install Debian's chromium package "
                "(apt-get install -y chromium)")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright is not installed: pip install '.[browser]'"
    from . import extra_missing

    missing = extra_missing()
    if missing:
        return f"{missing} is not installed: pip install '.[explore]'"
    return None


@contextlib.contextmanager
def chromium() -> Iterator[Any]:
    """A Playwright Chromium browser context (fresh profile), closed on exit."""
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory(prefix="casice-chromium-") as profile, \
            sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(
            profile, executable_path=CHROMIUM, headless=True, args=list(CHROMIUM_ARGS),
            viewport={"width": 1366, "height": 768}, accept_downloads=True)
        try:
            yield ctx
        finally:
            ctx.close()


def free_port() -> int:
    """A free TCP port on 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextlib.contextmanager
def running_app(args: Sequence[str] = (), timeout_s: float = 180.0,
                log_path: str | Path | None = None) -> Iterator[str]:
    """Run ``casice explore ARGS --port P`` on 127.0.0.1 in a subprocess; yield its URL.

    The process is stopped (SIGTERM, then SIGKILL) on exit.
    """
    with running_server(args, timeout_s, log_path) as (url, _proc):
        yield url


@contextlib.contextmanager
def running_server(args: Sequence[str] = (), timeout_s: float = 180.0,
                   log_path: str | Path | None = None
                   ) -> Iterator[tuple[str, subprocess.Popen]]:
    """:func:`running_app`, yielding ``(url, process)`` (the process's id is the server's:
    with ``--serve`` the gunicorn master, whose children are the workers)."""
    port = free_port()
    cmd = [sys.executable, "-m", "casice.cli", "explore", "--host", "127.0.0.1", "--port",
           str(port), *args]
    log = open(log_path, "w") if log_path else subprocess.DEVNULL  # noqa: SIM115
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}/"
    try:
        t_end = time.monotonic() + timeout_s
        while True:
            if proc.poll() is not None:
                raise RuntimeError(f"casice explore exited with status {proc.returncode}")
            try:
                with urllib.request.urlopen(url, timeout=2) as r:
                    if r.status == 200:
                        break
            except OSError:
                pass  # not listening yet: poll again until the deadline
            if time.monotonic() > t_end:
                raise RuntimeError(f"casice explore did not answer on {url} in {timeout_s} s")
            time.sleep(0.25)
        yield url, proc
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)
        if log is not subprocess.DEVNULL:
            log.close()


#: Graph ids updated by a slider move (the Fly graph runs on its button).
SLIDER_GRAPHS: tuple[str, ...] = ("throttle-graph", "poles-graph", "cap-graph", "aero-graph",
                                  "envelope-graph")

_WAIT_JS = """
([ids, t]) => ids.every(id => {
    const gd = document.querySelector('#' + id + ' .js-plotly-plot');
    return gd && gd.layout && gd.layout.meta && Math.abs(gd.layout.meta.t_ice_min - t) < 1e-9
        && gd._fullLayout;
}) && !document.querySelector('[data-dash-is-loading="true"]')
"""


def wait_for_panels(page: Any, t_ice_min: float, timeout_ms: float = 60000,
                    ids: Sequence[str] = SLIDER_GRAPHS) -> None:
    """Wait until every slider-driven figure shows ``t_ice_min`` and nothing is loading."""
    page.wait_for_function(_WAIT_JS, arg=[list(ids), float(t_ice_min)], timeout=timeout_ms,
                           polling="raf")


def which_chromium() -> str | None:
    """Path of the Chromium binary if present."""
    return CHROMIUM if Path(CHROMIUM).exists() else shutil.which("chromium")


def move_slider(page: Any, value: float, selector: str = "#ice-slider") -> None:
    """Move the ice-time slider as a user does: a click on the track at the value's position,
    then arrow keys for the last step(s) if the click landed a step off.

    Waits until the thumb reports the value (``aria-valuenow``).
    """
    thumb = page.locator(f"{selector} [role=slider]")
    track = page.locator(f"{selector} .dash-slider-track").bounding_box()
    vmin = float(thumb.get_attribute("aria-valuemin"))
    vmax = float(thumb.get_attribute("aria-valuemax"))
    half = thumb.bounding_box()["width"] / 2
    x = track["x"] + half + (track["width"] - 2 * half) * (value - vmin) / (vmax - vmin)
    page.mouse.click(x, track["y"] + track["height"] / 2)
    for _ in range(5):
        now = float(thumb.get_attribute("aria-valuenow"))
        n = round((value - now) / 0.1)
        if n == 0:
            break
        thumb.focus()
        for _ in range(abs(n)):
            page.keyboard.press("ArrowRight" if n > 0 else "ArrowLeft")
    page.wait_for_function(
        "([sel, v]) => Math.abs(parseFloat(document.querySelector(sel + ' [role=slider]')"
        ".getAttribute('aria-valuenow')) - v) < 1e-9", arg=[selector, float(value)])
