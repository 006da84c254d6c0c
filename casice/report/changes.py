"""The report's table of modal changes, clean to iced, stated so that no change reads against
its numbers.

Two rules (issue 25): a time constant that changes sign has no relative change, so the spiral
row gives the signed eigenvalue lambda = -1/tau [1/s] (positive: divergent), which passes
smoothly through zero; and a quantity whose clean and iced values differ in sign is "changes
sign", never a percentage.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["change_cell", "changes_table", "signed_rows"]


def _fmt(v: float | None, spec: str = ".4g") -> str:
    return "" if v is None else format(v, spec)


def change_cell(clean: float | None, last: float | None) -> str:
    """"+3.1 %", "changes sign (divergent -> convergent)"-style text, or "" without data."""
    if clean is None or last is None:
        return ""
    if clean == 0:
        return "from zero"
    if clean * last < 0:
        return "changes sign"
    return f"{100 * (last - clean) / abs(clean):+.2f} %"


def signed_rows(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The rows of :func:`casice.analysis.modes_study.relative_changes` with the spiral time
    constant
    replaced by its eigenvalue lambda = -1/tau [1/s] (positive: divergent) and the relative
    change recomputed by :func:`change_cell`'s rule."""
    out = []
    for r in rows:
        r = dict(r)
        if r["mode"] == "spiral" and r["parameter"] == "tau_s":
            inv = [None if v is None or v == 0 else -1.0 / v for v in (r["clean"], r["last"])]
            r.update(parameter="eigenvalue", label="spiral eigenvalue -1/tau (positive: "
                     "divergent)", unit="1/s", clean=inv[0], last=inv[1])
        c, v = r["clean"], r["last"]
        r["relative_change"] = (None if c is None or v is None or c == 0 or c * v < 0
                                else (v - c) / abs(c))
        r["change"] = change_cell(c, v)
        out.append(r)
    return out


def changes_table(rows: Sequence[Mapping[str, Any]], last_label: str) -> str:
    """The Markdown table: parameter, unit, clean, last, change, Level clean -> last.

    Parameters
    ----------
    rows
        :func:`casice.analysis.modes_study.relative_changes` rows.
    last_label
        Header of the iced column ("last trimmable", "last graded").
    """
    md = [f"| parameter | unit | clean | {last_label} | change | Level clean -> last |",
          "|---|---|---:|---:|---:|---|"]
    for r in signed_rows(rows):
        md.append(f"| {r['label']} | {r['unit']} | {_fmt(r['clean'])} | {_fmt(r['last'])} | "
                  f"{r['change']} | {r['level_clean']} -> {r['level_last']} |")
    return "\n".join(md) + "\n"
