"""Start points for the C example: a small text file of named values and the model hash."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..io.fileio import atomic_write_text
from ..model.symbolic_model import INPUT_NAMES, PARAM_NAMES
from ..simulation.simulate import SIM_STATE_NAMES
from .options import CodegenError

__all__ = ["read_trim_point", "write_trim_point"]


def write_trim_point(path: str | Path, xs: Any, u: Any, p: Any, *, key: str,
                     comment: str = "") -> Path:
    """Write a start point for the C example: ``kind name value`` lines and the model hash.

    ``xs`` has 13 values (12 states and the ice counter [min]), ``u`` 7, ``p`` 5; SI units.
    """
    xs, u, p = (np.asarray(v, dtype=float).ravel() for v in (xs, u, p))
    if xs.size != 13 or u.size != 7 or p.size != 5:
        raise CodegenError("a trim point needs xs[13], u[7] and p[5]")
    lines = ["# casice start point (SI units, radians, ice time in minutes)"]
    if comment:
        lines.append(f"# {comment}")
    lines.append(f"model_hash {key}")
    for kind, names, vals in (("xs", SIM_STATE_NAMES, xs), ("u", INPUT_NAMES, u),
                              ("p", PARAM_NAMES, p)):
        lines += [f"{kind} {n} {v!r}" for n, v in zip(names, map(float, vals), strict=True)]
    path = Path(path)
    atomic_write_text(path, "\n".join(lines) + "\n")
    return path


def read_trim_point(path: str | Path) -> dict[str, Any]:
    """Read a file from :func:`write_trim_point`: ``{"model_hash", "xs", "u", "p"}``."""
    vals: dict[str, dict[str, float]] = {"xs": {}, "u": {}, "p": {}}
    key = None
    for ln in Path(path).read_text(encoding="utf-8").splitlines():
        parts = ln.split()
        if not parts or parts[0].startswith("#"):
            continue
        if parts[0] == "model_hash" and len(parts) == 2:
            key = parts[1]
        elif parts[0] in vals and len(parts) == 3:
            vals[parts[0]][parts[1]] = float(parts[2])
        else:
            raise CodegenError(f"{path}: cannot read line {ln!r}")
    out: dict[str, Any] = {"model_hash": key}
    for kind, names in (("xs", SIM_STATE_NAMES), ("u", INPUT_NAMES), ("p", PARAM_NAMES)):
        missing = [n for n in names if n not in vals[kind]]
        if missing:
            raise CodegenError(f"{path}: missing {kind} {', '.join(missing)}")
        out[kind] = np.array([vals[kind][n] for n in names])
    return out

