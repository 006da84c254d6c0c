"""Figures (matplotlib, Agg backend), one module per area; ``save_figure`` writes atomically."""

from __future__ import annotations

import io
import sys
from pathlib import Path

import matplotlib

if "ipykernel" not in sys.modules:  # a notebook keeps its inline backend (examples/notebooks)
    matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

from ..io.fileio import atomic_write_bytes  # noqa: E402

__all__ = ["CLEAN_ICED_COLORS", "png_bytes", "save_figure"]

#: Colours from clean (dark blue) to heavily iced (light red), for series over ice time.
CLEAN_ICED_COLORS: tuple[str, ...] = ("#1f3b73", "#3b7dd8", "#7fb3e6", "#f2a65a", "#d9534f",
                                      "#8b1e1e")


def png_bytes(fig: plt.Figure, dpi: int = 120) -> bytes:
    """A figure as PNG bytes (tight bounding box); the figure is closed, also on error.

    Parameters
    ----------
    fig
        The figure.
    dpi
        Resolution [dots per inch].

    Returns
    -------
    bytes
    """
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    finally:
        plt.close(fig)
    return buf.getvalue()


def save_figure(fig: plt.Figure, path: str | Path, dpi: int = 120) -> Path:
    """Save a figure as PNG atomically and close it.

    Parameters
    ----------
    fig
        The figure (closed afterwards, also on error).
    path
        Destination ``.png``; written through :func:`casice.io.fileio.atomic_write_bytes`.
    dpi
        Resolution [dots per inch].

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    atomic_write_bytes(path, png_bytes(fig, dpi))
    return path
