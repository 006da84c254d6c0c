"""The modal study: trim, linearize and grade the modes along the ice time; its tables and windows.

:func:`modes_vs_ice` trims (one warm-started :class:`~casice.trimming.api.Trimmer`), linearizes
exactly
(:mod:`casice.linear.linearize`) and grades the modes (MIL-F-8785C, :mod:`casice.hq`) at each ice
time.
Past the loss of the requested trim (level flight at 4450 m and 125 m/s loses it at 3.14 min:
the throttle saturates) it continues on a declared **fallback** trim
(:data:`casice.trimming.api.FALLBACKS`; default the shallowest steady descent at full throttle and
the
same speed), so the modes cover the whole exposure up to the model's ``t_model_max``. Every
point says which trim it is (:attr:`ModalPoint.trim_kind`).

:func:`exposure_windows` and :func:`window_sentence` describe, from the numbers, the ice-time
window each part of a study covers (and that of an online linearization along a simulation), so
findings can state the window they hold for. :func:`modes_csv` and :func:`changes_tables` are
the study's tables; the study script, ``casice modes`` and the report reuse them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..hq.grading import (
    level_limits,
)
from ..linear.linearize import linearizer as model_linearizer
from ..linear.modal import (
    MODAL_PARAMETERS,
    TRIM_KINDS,
    ModalPoint,
    grade_modes,
    modal_point,
)
from ..model.symbolic_model import Model
from ..trimming.api import DEFAULT_FALLBACK, FALLBACKS, TrimError, Trimmer, TrimResult, max_exposure
from ..trimming.grid import trim_grid

__all__ = [
    "MODAL_PARAMETERS",
    "TRIM_KINDS",
    "ModalPoint",
    "ModalStudy",
    "Window",
    "changes_tables",
    "exposure_windows",
    "fallback_label",
    "grade_modes",
    "modal_point",
    "modes_csv",
    "modes_vs_ice",
    "relative_changes",
    "window_sentence",
]

# --------------------------------------------------------------------------- study
@dataclass(frozen=True)
class ModalStudy:
    """Result of :func:`modes_vs_ice`.

    Attributes
    ----------
    points : tuple of ModalPoint
        In ice-time order.
    t_max_min : float or None
        Longest ice time [min] the requested trim holds (None when explicit ice times were
        given).
    binding : str or None
        The limit that ends the requested trim at ``t_max_min`` (None if trimmable throughout).
    condition : dict
        Aircraft, altitude, speed, manoeuvre, fallback, class and category.
    """

    points: tuple[ModalPoint, ...]
    t_max_min: float | None
    binding: str | None
    condition: dict[str, Any]

    @property
    def feasible(self) -> tuple[ModalPoint, ...]:
        """The points where the requested trim exists."""
        return tuple(pt for pt in self.points if pt.feasible)

    @property
    def graded(self) -> tuple[ModalPoint, ...]:
        """Every point with modes and levels: requested and fallback trims."""
        return tuple(pt for pt in self.points if pt.graded)

    @property
    def fallback_points(self) -> tuple[ModalPoint, ...]:
        """The points graded on the fallback trim."""
        return tuple(pt for pt in self.points if pt.graded and not pt.feasible)


def _grid(t_end: float, step_min: float, extra: Iterable[float]) -> list[float]:
    n = int(math.floor(t_end / step_min + 1e-9))
    times = [round(i * step_min, 10) for i in range(n + 1)]
    if t_end - times[-1] > 1e-6:
        times.append(t_end)
    for t in extra:
        if 0.0 <= t <= t_end and min(abs(t - s) for s in times) > 1e-6:
            times.append(t)
    return sorted(times)


def modes_vs_ice(model: Model, altitude_m: float | None = None, speed_m_s: float | None = None,
                 *, ice_times_min: Iterable[float] | None = None, step_s: float = 10.0,
                 maneuver: str = "level", fallback: str = DEFAULT_FALLBACK,
                 t_end_min: float | None = None, aircraft_class: str = "II-L",
                 category: str = "B", flight_phase: str | None = None,
                 progress: Callable[[int, int], None] | None = None,
                 warm_chain: bool = False, **condition: Any) -> ModalStudy:
    """Trim, linearize and grade the modes along the ice time, past the loss of trim.

    Parameters
    ----------
    model
        The casice model.
    altitude_m, speed_m_s
        Condition [m], [m/s]; default the aircraft's reference (4450 m, 125 m/s for citation2).
    ice_times_min
        Explicit ice times [min]. Without them: every ``step_s`` from 0 to ``t_end_min``, and
        the longest time the requested trim holds (:func:`casice.trimming.api.max_exposure`) itself.
    step_s
        Ice-time step [s] when ``ice_times_min`` is not given.
    maneuver, condition
        The requested trim (``gamma_deg``, ``bank_deg``, ``failed_engine``, ...).
    fallback
        Where the requested trim is lost: a name in :data:`casice.trimming.api.FALLBACKS`; default
        "full-throttle-descent" (the shallowest steady descent at full throttle and the same
        speed). "none" keeps such points infeasible (and, without explicit times, stops the
        grid at the loss of trim, as before fallbacks existed).
    t_end_min
        End of the default grid [min]; default the model's ``t_model_max`` (10 min), or the
        loss of trim with ``fallback="none"``.
    aircraft_class, category, flight_phase
        MIL-F-8785C class, category and (optional) Flight Phase code in it; checked before
        the first trim (:func:`casice.hq.grading.level_limits`).
    progress
        Called as ``progress(done, total)`` after each point.
    warm_chain
        Trim point by point, each warm-started from the previous one (the study before trim
        maps). By default every ice time is trimmed at once by
        :func:`casice.trimming.grid.trim_grid`
        (the same trims to 1e-9: each is the root of its own square system); the chain is used
        only for points the grid leaves as solver failures.

    Returns
    -------
    ModalStudy
        Points where neither trim exists are kept with ``trim_kind`` "infeasible" and the
        binding limits.
    """
    from ..trimming.api import SOLVE_KEYWORDS, check_keywords

    check_keywords("modes_vs_ice", condition, SOLVE_KEYWORDS + (
        "altitude_m", "speed_m_s", "ice_times_min", "step_s", "maneuver", "fallback",
        "t_end_min", "aircraft_class", "category", "flight_phase", "progress", "warm_chain"))
    if not (isinstance(step_s, (int, float)) and math.isfinite(step_s) and step_s > 0):
        raise ValueError(f"step_s must be a positive number of seconds, got {step_s!r}")
    if fallback not in FALLBACKS:
        raise ValueError(f"unknown fallback {fallback!r}; valid: {', '.join(FALLBACKS)}")
    level_limits(aircraft_class, category, 1, flight_phase)  # fail before trimming
    ref = model.aircraft.reference
    h = float(altitude_m if altitude_m is not None else ref.get("h_m", 4450.0))
    V = float(speed_m_s if speed_m_s is not None else ref.get("V_m_s", 125.0))
    tr = Trimmer(model)
    t_max = binding = None
    if ice_times_min is None:
        exp = max_exposure(tr, altitude_m=h, speed_m_s=V, maneuver=maneuver, **condition)
        t_max, binding = exp.t_max_min, exp.binding
        if fallback == "none":
            t_end = t_max if t_end_min is None else min(t_end_min, t_max)
        else:
            t_end = model.t_model_max_min if t_end_min is None else t_end_min
        if not 0.0 <= t_end <= model.t_model_max_min:
            raise ValueError(f"t_end_min = {t_end_min!r} min is outside the model range "
                             f"0-{model.t_model_max_min:g} min")
        times = _grid(t_end, step_s / 60.0, [t_max] if binding is not None else [])
    else:
        times = [float(t) for t in ice_times_min]
    lin = model_linearizer(model)
    points: list[ModalPoint] = []
    if warm_chain:
        trims = _chain_trims(tr, h, V, times, maneuver, fallback, condition)
    else:
        grid = trim_grid(tr, {"t_ice_min": times}, maneuver=maneuver, fallback=fallback,
                         altitude_m=h, speed_m_s=V, **condition)
        trims = grid.results()
        if any(isinstance(r, TrimError) and r.binding is None for r in trims):
            trims = _chain_trims(tr, h, V, times, maneuver, fallback, condition, trims)
    for i, (t, r) in enumerate(zip(times, trims, strict=True)):
        if isinstance(r, TrimResult):
            points.append(modal_point(model, r, aircraft_class, category, lin,
                                      flight_phase=flight_phase))
        elif fallback == "none" or r.primary is None:
            points.append(ModalPoint(t, False, r.binding, str(r)))
        else:  # the fallback failed too
            points.append(ModalPoint(t, False, r.primary.binding, str(r),
                                     fallback_binding=r.binding))
        if progress:
            progress(i + 1, len(times))
    if t_max is None and any(not p.feasible for p in points):
        # explicit ice times: where the requested trim is lost still comes from the exact
        # bisection, so that windows and findings name the loss time, not a grid point
        exp = max_exposure(tr, altitude_m=h, speed_m_s=V, maneuver=maneuver, **condition)
        t_max, binding = exp.t_max_min, exp.binding
    cond = {"aircraft": model.aircraft.name, "altitude_m": h, "speed_m_s": V,
            "maneuver": maneuver, "fallback": fallback, "aircraft_class": aircraft_class,
            "category": category, "flight_phase": flight_phase,
            "beyond_severe": model.beyond_severe, "t_severe_min": model.t_severe_min,
            **condition}
    return ModalStudy(tuple(points), t_max, binding, cond)


def _chain_trims(tr: Trimmer, h: float, V: float, times: Sequence[float], maneuver: str,
                 fallback: str, condition: dict[str, Any],
                 known: Sequence[TrimResult | TrimError] | None = None
                 ) -> list[TrimResult | TrimError]:
    """The trims along the ice times, each warm-started from its predecessor (the requested
    trim from the last requested trim or its limit-free solution, the fallback from the last
    fallback or requested trim). With ``known`` (the grid's), only the points the grid left as
    solver failures are solved again, the others seed the chain."""
    out: list[TrimResult | TrimError] = []
    prev: TrimResult | TrimError | None = None  # the requested trim's last result or error
    prev_fb: TrimResult | None = None
    last_ok: TrimResult | None = None
    for i, t in enumerate(times):
        k = None if known is None else known[i]
        if k is not None and not (isinstance(k, TrimError) and k.binding is None):
            out.append(k)  # the grid's point seeds the chain
            if isinstance(k, TrimResult):
                if k.fallback is None:
                    prev = last_ok = k
                else:
                    prev_fb = k
            else:
                req = k.primary if k.primary is not None else k
                prev = req if req.z_relaxed is not None else prev
            continue
        try:
            r = tr.solve(h, V, t, maneuver, warm_start=prev, **condition)
        except TrimError as exc:
            prev = exc if exc.z_relaxed is not None else prev
            if fallback == "none":
                out.append(exc)
                continue
            try:
                fb = tr.solve_fallback(h, V, t, maneuver, fallback=fallback, reason=exc,
                                       warm_start=prev_fb or last_ok, **condition)
            except TrimError as fexc:
                out.append(fexc)
            else:
                prev_fb = fb
                out.append(fb)
        else:
            prev = last_ok = r
            out.append(r)
    return out




def relative_changes(study: ModalStudy, last: str = "requested") -> list[dict[str, Any]]:
    """Relative change of each modal parameter between the first and a last point.

    Parameters
    ----------
    study
        A modal study.
    last
        "requested": the last point of the requested trim (clean vs the loss of level trim);
        "graded": the last graded point (the end of the fallback, e.g. 10 min).

    Returns
    -------
    list of dict
        Keys ``mode``, ``parameter``, ``label``, ``unit``, ``t0_min``, ``t1_min``, ``clean``,
        ``last``, ``relative_change`` ((last - clean)/|clean|), ``level_clean``, ``level_last``,
        ``trim_kind_last``.
    """
    if last not in ("requested", "graded"):
        raise ValueError(f"last must be 'requested' or 'graded', got {last!r}")
    first_pts = study.feasible
    pts = first_pts if last == "requested" else study.graded
    if not first_pts or not pts:
        return []
    a, b = first_pts[0], pts[-1]
    rows = []
    for mode, attr, label, unit in MODAL_PARAMETERS:
        ma, mb = a.modes.get(mode), b.modes.get(mode)
        va = getattr(ma, attr) if ma is not None else None
        vb = getattr(mb, attr) if mb is not None else None
        rel = (vb - va) / abs(va) if (va is not None and vb is not None and va != 0) else None
        rows.append({"mode": mode, "parameter": attr, "label": label, "unit": unit,
                     "t0_min": a.t_ice_min, "t1_min": b.t_ice_min, "clean": va, "last": vb,
                     "relative_change": rel, "level_clean": a.levels.get(mode),
                     "level_last": b.levels.get(mode), "trim_kind_last": b.trim_kind})
    return rows


# --------------------------------------------------------------------------- windows
_FALLBACK_LABELS = {"full-throttle-descent": "full-throttle descent", "none": "no fallback"}


def fallback_label(name: str | None) -> str:
    """Readable name of a fallback of :data:`casice.trimming.api.FALLBACKS` ("full-throttle
    descent")."""
    if name is None:
        return "fallback"
    return _FALLBACK_LABELS.get(name, f"fallback {name}")


@dataclass(frozen=True)
class Window:
    """The ice-time window one part of a modal analysis covers.

    Attributes
    ----------
    part : str
        "requested" (the requested trim), "fallback", "infeasible" (no trim) or "online"
        (linearization along a simulation).
    label : str
        Readable name: "level flight", "full-throttle descent", "no trim", "online".
    t_start_min, t_end_min : float
        First and last ice time [min] of the part.
    end_reason : str or None
        Why the part ends: the binding limit ("throttle", "stall", ...), "stall" or
        "departure" for an online window stopped by the safety checks, "end of run", or None
        at the end of the study's range.
    gamma_deg_range : tuple of float or None
        Flight-path angles [deg] at the window's ends (trim windows).
    n_points : int
        Points (or online records) in the window.
    """

    part: str
    label: str
    t_start_min: float
    t_end_min: float
    end_reason: str | None = None
    gamma_deg_range: tuple[float, float] | None = None
    n_points: int = 0


def _requested_label(cond: dict[str, Any]) -> str:
    man = cond.get("maneuver", "level")
    g = cond.get("gamma_deg") or 0.0
    if man in ("level", "climb"):
        if g == 0:
            return "level flight"
        return f"{abs(g):g} deg {'climb' if g > 0 else 'descent'}"
    if man == "turn":
        b = cond.get("bank_deg")
        return f"{b:g} deg turn" if b is not None else "turn"
    return f"{man} flight"


def exposure_windows(study: ModalStudy | None, online: Any = None) -> list[Window]:
    """The ice-time windows the parts of a modal study (and an online analysis) cover.

    Parameters
    ----------
    study
        A :class:`ModalStudy` (or None: only the online window).
    online
        Optional online linearization along a simulation: a
        :class:`casice.simulation.simulate.SimResult` (its ``modal`` records, its final ice time and
        its stop reason) or a sequence of :class:`casice.simulation.simulate.ModalRecord`.

    Returns
    -------
    list of Window
        Consecutive points of the same part (requested trim, fallback, no trim) form one
        window, in ice-time order; the online window last.
    """
    out: list[Window] = []
    if study is not None:
        pts = sorted(study.points, key=lambda p: p.t_ice_min)
        req = _requested_label(study.condition)
        fb_name = study.condition.get("fallback", DEFAULT_FALLBACK)
        fb_label = fallback_label(fb_name)

        def part(p: ModalPoint) -> str:
            return "requested" if p.feasible else "fallback" if p.graded else "infeasible"

        groups: list[list[ModalPoint]] = []
        for p in pts:
            if groups and part(groups[-1][-1]) == part(p):
                groups[-1].append(p)
            else:
                groups.append([p])
        for j, grp in enumerate(groups):
            kind = part(grp[0])
            nxt = groups[j + 1][0] if j + 1 < len(groups) else None
            if nxt is None:
                reason = None
            elif kind == "requested":
                reason = nxt.binding
            elif kind == "fallback":
                reason = nxt.fallback_binding if not nxt.feasible else "requested trim regained"
            else:
                reason = "trim regained"
            gam = ((grp[0].gamma_deg, grp[-1].gamma_deg) if grp[0].trim is not None
                   and grp[-1].trim is not None else None)
            if kind == "infeasible":
                causes = [p.fallback_binding or p.binding for p in grp]
                label = f"no trim ({causes[0]})" if causes[0] else "no trim"
            else:
                label = req if kind == "requested" else fb_label
            t_end = grp[-1].t_ice_min
            if kind == "requested" and reason is not None and study.t_max_min is not None \
                    and t_end - 1e-6 <= study.t_max_min <= nxt.t_ice_min + 1e-6:
                t_end = study.t_max_min  # the exact loss of trim, between two grid points
            out.append(Window(kind, label, grp[0].t_ice_min, t_end, reason, gam, len(grp)))
    if online is not None:
        recs = list(getattr(online, "modal", online))
        if recs:
            t0 = recs[0].t_ice_min
            stop = getattr(online, "stop_reason", None)
            xs = getattr(online, "xs", None)
            t1 = float(np.max(xs[:, 12])) if xs is not None else recs[-1].t_ice_min
            if stop is None:
                reason = None
            elif stop == "completed":
                reason = "end of run"
            else:
                reason = stop.split(":")[0].split(" ")[0]
            out.append(Window("online", "online", t0, t1, reason, None, len(recs)))
    return out


def _num(t: float) -> str:
    s = f"{t:.2f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def window_sentence(windows: Sequence[Window]) -> str:
    """One clause per window, from the numbers.

    E.g. "level flight 0-3.14 min; full-throttle descent to 10 min; online to the stall at
    4.9 min". A trim window that follows another says only "to" (it starts at the next point
    of the study); a no-trim window names its limit.
    """
    parts: list[str] = []
    prev: Window | None = None
    for w in windows:
        if w.part == "online":
            if w.end_reason in ("stall", "departure"):
                start = "" if w.t_start_min == 0 else f" from {_num(w.t_start_min)}"
                the = "the " if w.end_reason == "stall" else "a "
                parts.append(f"online{start} to {the}{w.end_reason} at {_num(w.t_end_min)} min")
            else:
                parts.append(f"online {_num(w.t_start_min)}-{_num(w.t_end_min)} min")
            continue
        label = w.label
        if prev is not None and w.t_start_min > prev.t_end_min:  # follows on: "to ..."
            parts.append(f"{label} to {_num(w.t_end_min)} min")
        elif w.t_start_min == w.t_end_min:
            parts.append(f"{label} at {_num(w.t_start_min)} min")
        else:
            parts.append(f"{label} {_num(w.t_start_min)}-{_num(w.t_end_min)} min")
        prev = w
    return "; ".join(parts)


# --------------------------------------------------------------------------- tables
def _fmt(v: object, spec: str = ".6g") -> str:
    return "" if v is None else format(v, spec)


def modes_csv(study: ModalStudy) -> str:
    """One row per ice time: trim kind and flight-path angle, modal parameters, CAP, levels."""
    cols = ["t_ice_min", "feasible", "trim_kind", "gamma_deg", "binding", "alpha_deg",
            "elevator_deg", "throttle", "n_alpha_g_per_rad", "cap"]
    cols += [f"{m}.{a}" for m, a, _, _ in MODAL_PARAMETERS]
    cols += ["short_period.t_double_s", "spiral.t_double_s"]
    modes = ("short_period", "phugoid", "dutch_roll", "roll", "spiral")
    cols += [f"level.{m}" for m in modes]
    lines = [",".join(cols)]
    for p in study.points:
        head = [_fmt(p.t_ice_min), str(p.feasible), p.trim_kind, _fmt(p.gamma_deg),
                p.binding or ""]
        if not p.graded:
            lines.append(",".join(head + [""] * (len(cols) - len(head))))
            continue
        row = head + [_fmt(p.trim.alpha_deg), _fmt(p.trim.elevator_deg),
                      _fmt(p.trim.throttle[0]), _fmt(p.n_alpha_g_per_rad), _fmt(p.cap)]
        for m, a, _, _ in MODAL_PARAMETERS:
            row.append(_fmt(getattr(p.modes[m], a)) if m in p.modes else "")
        for m in ("short_period", "spiral"):
            row.append(_fmt(p.modes[m].t_double_s) if m in p.modes else "")
        row += [_fmt(p.levels.get(m), "d") for m in modes]
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def changes_tables(study: ModalStudy, last: str = "requested") -> tuple[str, str]:
    """Relative change clean -> last requested (or graded, ``last="graded"``) point, as CSV and
    Markdown."""
    rows = relative_changes(study, last)
    csv = ["mode,parameter,unit,t0_min,t1_min,clean,last,relative_change,level_clean,level_last"]
    md = ["| parameter | unit | clean | last trimmable | relative change | Level clean -> last |",
          "|---|---|---:|---:|---:|---|"]
    for r in rows:
        csv.append(f"{r['mode']},{r['parameter']},{r['unit']},{r['t0_min']:.6g},"
                   f"{r['t1_min']:.6g},{_fmt(r['clean'])},{_fmt(r['last'])},"
                   f"{_fmt(r['relative_change'])},{_fmt(r['level_clean'], 'd')},"
                   f"{_fmt(r['level_last'], 'd')}")
        rel = "" if r["relative_change"] is None else f"{100 * r['relative_change']:+.2f} %"
        md.append(f"| {r['label']} | {r['unit']} | {_fmt(r['clean'], '.4g')} | "
                  f"{_fmt(r['last'], '.4g')} | {rel} | {r['level_clean']} -> {r['level_last']} |")
    t1 = rows[0]["t1_min"] if rows else float("nan")
    if last == "requested":
        head = (f"Relative change of the modal parameters between clean (t_ice = 0) and the last "
                f"trimmable ice time t_ice = {t1:.3f} min (trim lost: {study.binding} limit).\n\n")
    else:
        kind = rows[0]["trim_kind_last"] if rows else ""
        head = (f"Relative change of the modal parameters between clean (t_ice = 0) and the last "
                f"graded ice time t_ice = {t1:.3f} min ({kind}).\n\n")
    return "\n".join(csv) + "\n", head + "\n".join(md) + "\n"
