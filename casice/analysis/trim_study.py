"""The trim-envelope study: trim vs ice time, loss of trim, speed envelope (figures + tables).

:func:`trim_study` computes the study (a :class:`TrimStudy`, no files); :meth:`TrimStudy.write`
writes its figures and tables; :func:`run_trim_study` does both and returns the summary dict.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..io.tables import markdown_table, write_csv, write_markdown
from ..model.symbolic_model import Model
from ..trimming.api import Trimmer
from ..trimming.envelope import (
    EnvelopePoint,
    TrimTable,
    required_throttle,
    speed_envelope,
    trim_vs_ice,
)

__all__ = ["TrimStudy", "run_trim_study", "trim_study"]

_TRIM_COLUMNS = ["t_ice_min", "feasible", "alpha_deg", "theta_deg", "elevator_deg", "throttle",
                 "throttle_required", "binding"]
_TRIM_HEADERS = ["t_ice [min]", "trim", "alpha [deg]", "theta [deg]", "elevator [deg]",
                 "throttle", "throttle needed", "binding limit"]


@dataclass(frozen=True)
class TrimStudy:
    """Trim vs ice time, speed envelopes and required throttle at one condition.

    Attributes
    ----------
    model_title, model_description : str
        The aircraft's title and :meth:`Model.describe`.
    altitude_m, speed_m_s : float
        The condition [m], [m/s].
    table : TrimTable
        Level-flight trim at each ice time.
    envelopes : dict of float to list of EnvelopePoint
        Altitude [m] -> level-flight speed range at each ice time.
    speeds_m_s : numpy.ndarray
        Speeds [m/s] of the required-throttle curves.
    throttle_curves : dict of float to numpy.ndarray
        Ice time [min] -> throttle required at each speed (NaN: no level flight).
    """

    model_title: str
    model_description: str
    altitude_m: float
    speed_m_s: float
    table: TrimTable
    envelopes: dict[float, list[EnvelopePoint]]
    speeds_m_s: np.ndarray
    throttle_curves: dict[float, np.ndarray]

    @property
    def rows(self) -> list[dict[str, Any]]:
        """Trim rows (:meth:`TrimTable.rows`)."""
        return self.table.rows()

    @property
    def t_trim_lost_min(self) -> float | None:
        """Longest trimmable ice time [min], None if level flight is never lost."""
        exp = self.table.exposure
        return exp.t_max_min if exp.binding else None

    @property
    def binding(self) -> str | None:
        """The limit that ends level flight (None if it is never lost)."""
        return self.table.exposure.binding

    @property
    def message(self) -> str:
        """The trim's explanation of the loss of level flight (or that there is none)."""
        return self.table.exposure.message

    @property
    def throttle_clean(self) -> float | None:
        """Throttle [-] of the first trimmable point (clean), or None."""
        feas = [r for r in self.rows if r["feasible"]]
        return feas[0]["throttle"] if feas else None

    @property
    def throttle_last(self) -> float | None:
        """Throttle [-] of the last trimmable point, or None."""
        feas = [r for r in self.rows if r["feasible"]]
        return feas[-1]["throttle"] if feas else None

    @property
    def envelope_rows(self) -> list[dict[str, Any]]:
        """One row per altitude and ice time of the speed envelopes."""
        return [{"altitude_m": p.altitude_m, "t_ice_min": p.t_ice_min, "v_min_m_s": p.v_min_m_s,
                 "v_min_limit": p.v_min_limit, "v_max_m_s": p.v_max_m_s,
                 "v_max_limit": p.v_max_limit, "alpha_stall_deg": p.alpha_stall_deg,
                 "low_speed_pocket": p.low_pocket}
                for pts in self.envelopes.values() for p in pts]

    @property
    def throttle_rows(self) -> list[dict[str, Any]]:
        """One row per speed: the throttle required at each ice time."""
        return [{"speed_m_s": float(v), **{f"throttle_t{t:g}": float(c[i])
                                           for t, c in self.throttle_curves.items()}}
                for i, v in enumerate(self.speeds_m_s)]

    def trim_markdown_table(self) -> str:
        """The trim rows as a Markdown table."""
        return markdown_table(self.rows, _TRIM_COLUMNS, _TRIM_HEADERS)

    def trim_markdown(self) -> str:
        """``trim_vs_ice.md``: a heading line, the table and the exposure message."""
        return (f"Level-flight trim at {self.altitude_m:g} m and {self.speed_m_s:g} m/s "
                f"({self.model_description}).\n\n" + self.trim_markdown_table()
                + f"\n{self.message}\n")

    def envelope_markdown(self) -> str:
        """``speed_envelope.md``."""
        return ("Level-flight speed envelope (NaN/blank: no level flight).\n\n" + markdown_table(
            self.envelope_rows, None, ["altitude [m]", "t_ice [min]", "V_min [m/s]",
                                       "V_min limit", "V_max [m/s]", "V_max limit",
                                       "alpha_stall [deg]", "pocket below a gap"]))

    def figures(self) -> dict[str, Any]:
        """The study's figures: file stem -> matplotlib figure (the caller saves them)."""
        from ..plots.trim import fig_required_throttle, fig_speed_envelope, fig_trim_vs_ice

        title = self.model_title
        return {
            "trim_vs_ice": fig_trim_vs_ice(self.table, title),
            "speed_envelope": fig_speed_envelope(self.envelopes, title),
            "required_throttle": fig_required_throttle(self.speeds_m_s, self.throttle_curves,
                                                       self.altitude_m, title),
        }

    def summary(self) -> dict[str, Any]:
        """Loss of trim, binding limit, throttle clean and last, rows and envelope."""
        return {"t_trim_lost_min": self.t_trim_lost_min, "binding": self.binding,
                "message": self.message, "throttle_clean": self.throttle_clean,
                "throttle_last": self.throttle_last, "rows": self.rows,
                "envelope": self.envelope_rows}

    def write(self, out_dir: str | Path) -> dict[str, str]:
        """Write the figures (PNG) and tables (CSV, Markdown) into ``out_dir``.

        Returns
        -------
        dict
            Kind -> file name written.
        """
        from ..plots import save_figure

        out = Path(out_dir)
        files = {
            "trim_csv": write_csv(out / "trim_vs_ice.csv", self.rows).name,
            "trim_md": write_markdown(out / "trim_vs_ice.md", self.trim_markdown()).name,
            "envelope_csv": write_csv(out / "speed_envelope.csv", self.envelope_rows).name,
            "envelope_md": write_markdown(out / "speed_envelope.md",
                                          self.envelope_markdown()).name,
            "required_csv": write_csv(out / "required_throttle.csv", self.throttle_rows).name,
        }
        names = {"trim_vs_ice": "trim_png", "speed_envelope": "envelope_png",
                 "required_throttle": "required_png"}
        for stem, fig in self.figures().items():
            files[names[stem]] = save_figure(fig, out / f"{stem}.png").name
        return files


def trim_study(model: Model, altitude_m: float = 4450.0, speed_m_s: float = 125.0,
               other_altitudes_m: Sequence[float] = (3000.0, 1500.0), quick: bool = False,
               log: Callable[[str], None] = print) -> TrimStudy:
    """Compute the trim-envelope study (no files).

    Parameters
    ----------
    model
        The casice model.
    altitude_m, speed_m_s
        The condition [m], [m/s].
    other_altitudes_m
        Further altitudes [m] of the speed envelope.
    quick
        Coarse grids (0.5 min ice-time steps instead of 0.25; 10 m/s speed steps).
    log
        Progress lines.

    Returns
    -------
    TrimStudy
    """
    tr = Trimmer(model)
    step = 0.5 if quick else 0.25
    log(f"  trim vs ice time at {altitude_m:g} m, {speed_m_s:g} m/s")
    table = trim_vs_ice(tr, altitude_m, speed_m_s, step_min=step)
    t_end = min(table.exposure.t_max_min + 1.0, model.t_model_max_min)
    t_env = np.round(np.arange(0.0, t_end + 1e-9, 1.0 if quick else 0.5), 10)
    v_grid = np.arange(50.0, 260.01, 10.0 if quick else 5.0)
    envs = {}
    for h in (altitude_m, *other_altitudes_m):
        log(f"  speed envelope at {h:g} m ({len(t_env)} ice times)")
        envs[h] = speed_envelope(tr, h, t_env, v_grid=v_grid)
    speeds = np.arange(60.0, 240.01, 2.5 if not quick else 10.0)
    t_curves = [0.0, 1.0, 2.0, 3.0, 4.0] if not quick else [0.0, 2.0, 4.0]
    log(f"  throttle required vs speed at {altitude_m:g} m")
    curves = {t: required_throttle(tr, altitude_m, speeds, t) for t in t_curves}
    return TrimStudy(model.aircraft.title, model.describe(), altitude_m, speed_m_s, table, envs,
                     speeds, curves)


def run_trim_study(model: Model, out_dir: str | Path, altitude_m: float = 4450.0,
                   speed_m_s: float = 125.0, other_altitudes_m: Sequence[float] = (3000.0, 1500.0),
                   quick: bool = False, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run the study and write its figures (PNG) and tables (CSV, Markdown) into ``out_dir``.

    Returns a summary dict: the ice time at which level flight is lost, the binding limit, the
    clean throttle, and the file names written.
    """
    study = trim_study(model, altitude_m, speed_m_s, other_altitudes_m, quick, log)
    return {**study.summary(), "files": study.write(out_dir)}
