"""Trimmers of one model share its solver and fast-path buffers (casice.trimming.api._core): two
threads trimming at once must each get the answer a single thread gets.

The explorer runs its trajectory and its speed envelope in two threads on one model; before
the core had a lock, the second thread's Newton step overwrote the first's buffers and IPOPT
then started from NaN ("internal error: KeyError: 'x'" in the page).
"""

from __future__ import annotations

import sys
import threading

import numpy as np

from casice import TrimError, Trimmer

#: ice times and speeds the two threads trim (each thread its own speed list)
T_ICE_MIN = np.linspace(0.0, 3.5, 15)
SPEEDS = ((125.0, 140.0), (110.0, 160.0))


def _run(tr: Trimmer, speeds: tuple[float, ...]) -> list[object]:
    out: list[object] = []
    for v in speeds:
        for t in T_ICE_MIN:
            try:
                r = tr.solve(4450.0, v, float(t))
                out.append(np.concatenate([r.x, r.u]))
            except TrimError as exc:
                out.append(exc.binding)
    return out


def _same(a: list[object], b: list[object]) -> bool:
    if len(a) != len(b):
        return False
    for x, y in zip(a, b, strict=True):
        if isinstance(x, np.ndarray) and isinstance(y, np.ndarray):
            # the same solve from the same start: agreement far below the 1e-8 trim tolerance
            # shows no buffer was shared mid-solve
            if not np.allclose(x, y, rtol=1e-7, atol=1e-9):
                return False
        elif x != y:
            return False
    return True


def test_two_threads_on_one_model_get_the_serial_answers(citation):
    serial = [_run(Trimmer(citation), s) for s in SPEEDS]
    results: list[object] = [None, None]
    errors: list[BaseException] = []

    def work(i: int) -> None:
        try:
            results[i] = _run(Trimmer(citation), SPEEDS[i])
        except BaseException as exc:  # reported below, with the thread's exception
            errors.append(exc)

    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # switch threads as often as possible: races show up
    try:
        threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
    finally:
        sys.setswitchinterval(old)
    assert not errors, errors
    for i in range(2):
        assert _same(results[i], serial[i]), f"thread {i} differs from the serial trims"
