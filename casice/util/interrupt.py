"""Prompt, clean stops on Ctrl-C and SIGTERM, even inside IPOPT and CasADi evaluations.

CasADi catches the ``KeyboardInterrupt`` that Python's default SIGINT handler raises inside a
solve or an evaluation, prints ``KeyboardInterruptException`` and carries on (an IPOPT solve
returns ``NonIpopt_Exception_Thrown``), so a plain Python program interrupted during a sweep
finishes the sweep. :func:`install` (called by the ``casice`` command line, not on import)
replaces the handlers of SIGINT and SIGTERM: the first signal records itself and raises
``KeyboardInterrupt``; the library calls :func:`check` after every solve and between chunks of
work, which re-raises it wherever CasADi swallowed it. A watchdog thread ends the process with
status 128 + signal number (130 for SIGINT, 143 for SIGTERM) after a grace period if the
exception still has not reached the top, removing the temporary files of unfinished atomic
writes (:func:`register_temp`), so that finished files are kept and nothing is half-written.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = [
    "EXIT_CODES",
    "check",
    "exit_status",
    "install",
    "pending",
    "register_temp",
    "unregister_temp",
]

#: Exit status for each handled signal (128 + the signal number, the shell convention).
EXIT_CODES: dict[int, int] = {signal.SIGINT: 130, signal.SIGTERM: 143}

_pending: int | None = None
_temps: set[str] = set()
_lock = threading.Lock()
_installed = False
_on_exit: Callable[[int], None] | None = None


def pending() -> int | None:
    """The signal number received, or None."""
    return _pending


def exit_status() -> int:
    """The exit status for the pending signal (130 if none was recorded)."""
    return EXIT_CODES.get(_pending or signal.SIGINT, 130)


class _QuietStderr:
    """sys.stderr without CasADi's notes that the user cannot act on, and each other CasADi
    warning once.

    CasADi writes ``CasADi - <date> WARNING("...") [file:line]`` through Python's
    ``sys.stderr``. Muted: its note of a caught interrupt (the command line says the same in
    one line of its own) and "NLP is overconstrained" (a fixed-throttle trim at a fixed speed
    has one equation more than free unknowns; its outcome, a trim or the limit that binds, is
    what the command reports, and the warning used to repeat once per point). Any other CasADi
    warning is written the first time its text appears (the date stripped for the
    comparison), not once per solve. Everything else passes through unchanged.
    """

    _MUTED = ('WARNING("KeyboardInterruptException")', 'WARNING("NLP is overconstrained')

    def __init__(self, stream: Any):
        self._stream = stream
        self._held = ""  # a CasADi message arrives in pieces: held until its line ends
        self._seen: set[str] = set()

    def _emit(self, line: str) -> None:
        if any(m in line for m in self._MUTED):
            return
        key = line.split("WARNING", 1)[-1] if "WARNING" in line else line
        if key in self._seen:
            return
        if len(self._seen) < 1000:
            self._seen.add(key)
        self._stream.write(line)

    def write(self, text: str) -> int:
        n = len(text)
        if self._held or text.startswith("CasADi"):
            self._held += text
            if "\n" not in self._held and len(self._held) < 4096:
                return n
            line, self._held = self._held, ""
            self._emit(line)
            return n
        return self._stream.write(text)

    def flush(self) -> None:
        if self._held:
            self._emit(self._held)
        self._held = ""
        self._stream.flush()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def check() -> None:
    """Raise ``KeyboardInterrupt`` if a handled signal arrived (cheap: one global read)."""
    if _pending is not None:
        raise KeyboardInterrupt


def register_temp(path: str | Path) -> None:
    """Note a temporary file of an atomic write in progress (removed if the watchdog fires)."""
    with _lock:
        _temps.add(str(path))


def unregister_temp(path: str | Path) -> None:
    """The atomic write finished or cleaned up after itself."""
    with _lock:
        _temps.discard(str(path))


def _remove_temps() -> None:
    with _lock:
        temps = list(_temps)
        _temps.clear()
    for t in temps:
        try:
            os.unlink(t)
        except OSError:
            pass  # already renamed into place or removed: nothing half-written is left


def _watchdog(grace_s: float) -> None:
    time.sleep(grace_s)
    _remove_temps()
    code = exit_status()
    if _on_exit is not None:
        try:
            _on_exit(code)
        except Exception:  # the process is ending; say nothing more
            pass
    try:
        sys.stderr.flush()
        sys.stdout.flush()
    except Exception:  # stdout may be a closed pipe
        pass
    os._exit(code)


def _handler(signum: int, frame: Any) -> None:
    global _pending
    first = _pending is None
    _pending = signum
    if first:
        threading.Thread(target=_watchdog, args=(_GRACE_S,), daemon=True,
                         name="casice-interrupt-watchdog").start()
    raise KeyboardInterrupt


_GRACE_S = 0.7
_previous_unraisable: Callable[[Any], None] = sys.__unraisablehook__


def _unraisable(info: Any) -> None:
    """An interrupt that lands where Python cannot raise it (a weakref callback, ``__del__``,
    a garbage-collector run) is not printed as "Exception ignored in ... Traceback" (the user
    asked to stop; the command says so in one line): it is delivered again to the main thread,
    which raises it at the next safe point, and the watchdog bounds the stop either way.
    Anything else goes to the previous hook."""
    if issubclass(info.exc_type, KeyboardInterrupt) and _pending is not None:
        import _thread

        # from another thread, a moment later: raised here, inside the hook, it would be
        # "ignored" (and printed) once more
        threading.Timer(0.01, _thread.interrupt_main, args=(_pending,)).start()
        return
    _previous_unraisable(info)


def install(grace_s: float = 0.7, on_exit: Callable[[int], None] | None = None) -> None:
    """Handle SIGINT and SIGTERM as described in the module docstring (main thread only).

    Parameters
    ----------
    grace_s
        Time [s] the ``KeyboardInterrupt`` has to reach the top before the watchdog ends the
        process (the whole stop stays within 1 s).
    on_exit
        Called with the exit status just before the watchdog ends the process (e.g. to print
        one line saying so).
    """
    global _installed, _GRACE_S, _on_exit
    _GRACE_S, _on_exit = float(grace_s), on_exit
    if threading.current_thread() is not threading.main_thread():
        return
    signal.signal(signal.SIGINT, _handler)
    signal.signal(signal.SIGTERM, _handler)
    if sys.unraisablehook is not _unraisable:
        global _previous_unraisable
        _previous_unraisable = sys.unraisablehook
        sys.unraisablehook = _unraisable
    if not isinstance(sys.stderr, _QuietStderr):
        sys.stderr = _QuietStderr(sys.stderr)
    _installed = True
