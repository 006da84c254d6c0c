"""Options and errors of code generation."""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass
from typing import Any

__all__ = ["OPT_LEVELS", "CodegenError", "CodegenOptions", "StaleCacheWarning"]

#: Accepted optimisation flags.
OPT_LEVELS: tuple[str, ...] = ("-O0", "-O1", "-O2", "-O3", "-Os")
_PREFIX_RE = re.compile(r"[A-Za-z][A-Za-z0-9]*_")


class CodegenError(RuntimeError):
    """Code generation or compilation failed; the message is one line naming the cause."""


class StaleCacheWarning(UserWarning):
    """A cached library did not match its model and was rebuilt."""


@dataclass(frozen=True)
class CodegenOptions:
    """How the C is generated and compiled.

    Attributes
    ----------
    dt : float
        Step of ``casice_step`` [s], > 0 (default 0.02 s, 50 Hz).
    cc : str or None
        C compiler; None: ``$CC``, else ``cc`` or ``gcc`` on the PATH.
    opt_level : str
        Optimisation flag, one of :data:`OPT_LEVELS` (default ``-O2``).
    fast_bspline : bool
        Evaluate the bspline stall tables with the specialised per-cell polynomial kernels of
        ``casice_tables.c`` (default True; equal to CasADi's bspline to about 1e-15). False
        keeps CasADi's generic n-D de Boor code.
    openmp : bool
        Compile with ``-fopenmp`` so that ``casice_step_batch`` runs its chunks on several
        threads (default True; silently off when the compiler does not support it).
    batch_chunk : int
        Aircraft per chunk of ``casice_step_batch`` (default 8), 1-4096.
    extra_cflags : tuple of str
        More compiler flags (part of the cache key). Flags that change floating-point results
        (``-ffast-math``, ``-ffp-contract=fast`` with FMA) break the agreement with CasADi.
    prefix : str
        Prefix of every C symbol and macro (default ``casice_``: ``casice_step_eval``,
        ``CASICE_NX``). Another prefix (``iced_``: ``iced_step_eval``, ``ICED_NX``) lets two
        builds link into one program. Letters and digits, starting with a letter, ending
        in ``_``.
    """

    dt: float = 0.02
    cc: str | None = None
    opt_level: str = "-O2"
    fast_bspline: bool = True
    openmp: bool = True
    batch_chunk: int = 8
    extra_cflags: tuple[str, ...] = ()
    prefix: str = "casice_"

    def __post_init__(self) -> None:
        dt = self.dt
        if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(dt) \
                or dt <= 0:
            raise CodegenError(f"dt must be a positive number of seconds, got {dt!r}")
        if self.opt_level not in OPT_LEVELS:
            raise CodegenError(f"opt_level must be one of {' '.join(OPT_LEVELS)}, "
                               f"got {self.opt_level!r}")
        if isinstance(self.batch_chunk, bool) or not isinstance(self.batch_chunk, int) \
                or not 1 <= self.batch_chunk <= 4096:
            raise CodegenError(f"batch_chunk must be an integer in 1-4096, got "
                               f"{self.batch_chunk!r}")
        if not isinstance(self.prefix, str) or not _PREFIX_RE.fullmatch(self.prefix):
            raise CodegenError(f"prefix must be letters and digits starting with a letter and "
                               f"ending in one '_' (e.g. iced_), got {self.prefix!r}")
        object.__setattr__(self, "dt", float(dt))
        object.__setattr__(self, "extra_cflags", tuple(str(f) for f in self.extra_cflags))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (part of the cache key and the manifest)."""
        d = asdict(self)
        d["extra_cflags"] = list(self.extra_cflags)
        return d
