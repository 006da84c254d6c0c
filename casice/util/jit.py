"""What ``jit=True`` means everywhere in casice: compile a CasADi Function with the system C
compiler (CasADi's ``shell`` JIT, ``-O2``) when it is built.

Used by :class:`casice.trimming.api.TrimSettings` (the trim NLP and the Newton fast path) and
:class:`casice.simulation.simulate.SimSettings` (the closed-loop chunk of a simulation); the
generated-C
path (:mod:`casice.codegen`) compiles ahead of time instead.
"""

from __future__ import annotations

import shutil
from typing import Any

__all__ = ["JIT_FLAGS", "JitError", "jit_options"]


class JitError(ValueError):
    """``jit=True`` was asked for where no C compiler can be run (one line, exit 2 in the CLI)."""

#: Compiler flags of the JIT (no fast-math: results stay identical to the virtual machine's
#: to rounding).
JIT_FLAGS: tuple[str, ...] = ("-O2",)


def jit_options(enabled: bool) -> dict[str, Any]:
    """CasADi Function options that JIT-compile it when ``enabled`` (else an empty dict).

    Raises
    ------
    JitError
        ``enabled`` and no ``gcc`` on PATH (CasADi's shell JIT calls it): one line, raised
        before CasADi would fail with its own multi-line error.
    """
    if not enabled:
        return {}
    if shutil.which("gcc") is None:
        raise JitError("jit=True needs a C compiler: 'gcc' was not found on PATH (install it, "
                       "or run without --jit)")
    return {"jit": True, "compiler": "shell",
            "jit_options": {"flags": list(JIT_FLAGS), "verbose": False}}
