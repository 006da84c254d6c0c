"""An interrupt that lands inside a weakref callback (where Python cannot raise it) is neither
printed as "Exception ignored ... Traceback" nor lost: it reaches the main code again (CI saw
the traceback once in test_sigterm_during_the_report_gives_143)."""

from __future__ import annotations

import subprocess
import sys

CODE = """
import signal, weakref
from casice.util import interrupt
interrupt.install(grace_s=30.0)
interrupt._handler_calls = 0
class C: pass
def cb(_ref):
    interrupt._pending = signal.SIGTERM  # as the handler sets it, then raises:
    raise KeyboardInterrupt
c = C(); r = weakref.ref(c, cb)
try:
    del c
    for _ in range(10_000_000):
        pass
    print("not delivered")
except KeyboardInterrupt:
    print("delivered", interrupt.exit_status())
"""


def test_interrupt_in_a_weakref_callback_is_silent_and_delivered_again():
    r = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, timeout=60)
    assert r.stdout.strip() == "delivered 143", (r.stdout, r.stderr)
    assert "Traceback" not in r.stderr and "Exception ignored" not in r.stderr, r.stderr


def test_other_unraisable_errors_still_reach_the_previous_hook():
    code = CODE.replace("raise KeyboardInterrupt", "raise ValueError('boom')").replace(
        "interrupt._pending = signal.SIGTERM  # as the handler sets it, then raises:", "pass")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.stdout.strip() == "not delivered"
    assert "ValueError: boom" in r.stderr
