"""Tables: Markdown tables and writers (atomic) for study outputs; CSV from
:mod:`casice.io.fileio`."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .fileio import atomic_write_text, write_csv

__all__ = ["markdown_table", "write_csv", "write_markdown"]  # write_csv: from casice.fileio


def _fmt(v: Any, digits: int = 4) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        if not math.isfinite(v):
            return ""
        return f"{v:.{digits}g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.3e}"
    if isinstance(v, (list, tuple)):
        return " / ".join(_fmt(x, digits) for x in v)
    return str(v)


def markdown_table(rows: Sequence[Mapping[str, Any]], columns: Sequence[str] | None = None,
                   headers: Sequence[str] | None = None, digits: int = 4) -> str:
    """A GitHub-flavoured Markdown table (numbers to ``digits`` significant figures)."""
    cols = list(columns or (rows[0].keys() if rows else []))
    hdr = list(headers or cols)
    lines = ["| " + " | ".join(hdr) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r.get(c), digits) for c in cols) + " |")
    return "\n".join(lines) + "\n"


def write_markdown(path: str | Path, text: str) -> Path:
    """Write Markdown text atomically."""
    atomic_write_text(path, text)
    return Path(path)
