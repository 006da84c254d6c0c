"""What the report's stages share, and the stage contract."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..io.fileio import atomic_write_bytes, atomic_write_text, write_csv
from ..model.symbolic_model import Model
from .document import Section

__all__ = ["ReportContext", "Stage", "StageSkipped"]


class StageSkipped(Exception):
    """A stage that does not apply to this aircraft or configuration (the reason is shown)."""


@dataclass
class ReportContext:
    """The model, the options, where files go, and the typed results of the stages so far.

    Attributes
    ----------
    model : Model
        The model the report studies.
    out : pathlib.Path
        Report folder (``data/`` and ``figures/`` below it).
    quick : bool
        Coarse grids (tests, previews).
    aircraft_class, category : str
        MIL-F-8785C class and flight-phase category for every grading.
    results : dict
        Stage key -> the typed result of each stage that finished.
    log : callable
        ``log(message)`` for progress lines (default: silent).
    cache : dict
        Computations stages share beyond their own results (e.g. the model on the other icing
        data set, :mod:`casice.report.sensitivity`).
    """

    model: Model
    out: Path
    quick: bool = False
    aircraft_class: str = "II-L"
    category: str = "B"
    results: dict[str, Any] = field(default_factory=dict)
    log: Callable[[str], None] = lambda msg: None
    cache: dict[str, Any] = field(default_factory=dict)

    @property
    def condition(self) -> tuple[float, float]:
        """The study condition: the aircraft's reference altitude [m] and speed [m/s]."""
        ref = self.model.aircraft.reference
        return float(ref.get("h_m", 4450.0)), float(ref.get("V_m_s", 125.0))

    @property
    def t_held_from_min(self) -> float | None:
        """The ice time [min] the icing data end at, when every effect is held at its value
        beyond it up to the model's last ice time (a modelling device the report names
        wherever it shapes a result); None when nothing is held (extrapolated, or no ice)."""
        m = self.model
        if (m.icing_preset == "nominal" or m.beyond_severe != "hold"
                or not m.t_severe_min < m.t_model_max_min):
            return None
        return float(m.t_severe_min)

    @property
    def data_dir(self) -> Path:
        """``<out>/data``: the CSV and JSON files."""
        return self.out / "data"

    @property
    def figures_dir(self) -> Path:
        """``<out>/figures``: the PNG figures."""
        return self.out / "figures"

    def write_csv(self, name: str, rows: Sequence[Mapping[str, Any]],
                  columns: Sequence[str] | None = None) -> Path:
        """Write ``data/<name>`` from rows (atomic)."""
        return write_csv(self.data_dir / name, rows, columns)

    def write_text(self, name: str, text: str) -> Path:
        """Write ``data/<name>`` (atomic)."""
        path = self.data_dir / name
        atomic_write_text(path, text)
        return path

    def figure(self, sec: Section, fig: Any, name: str, caption: str) -> None:
        """Save a matplotlib figure as ``figures/<name>.png`` and add it to the section."""
        from ..plots import png_bytes

        png = png_bytes(fig)
        atomic_write_bytes(self.figures_dir / f"{name}.png", png)
        sec.fig(f"figures/{name}.png", caption, png)


@dataclass(frozen=True)
class Stage:
    """One report stage: computes a typed result, then writes its files and section.

    Attributes
    ----------
    key : str
        Stage key (``summary.json``, HTML anchor).
    title : str
        Section title, numbered.
    compute : callable
        ``compute(ctx) -> result``: the numbers (no files); may raise :class:`StageSkipped`.
    write : callable
        ``write(ctx, result, section)``: data files, figures and the section's text.
    summary : callable
        ``summary(ctx, result) -> dict``: top-level entries the stage adds to ``summary.json``
        (e.g. ``{"trim": {...}}``; None: none).
    """

    key: str
    title: str
    compute: Callable[[ReportContext], Any]
    write: Callable[[ReportContext, Any, Section], None]
    summary: Callable[[ReportContext, Any], dict[str, Any]] | None = None
