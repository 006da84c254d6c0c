"""The report's key findings: a handful of sentences, each made from numbers in ``summary.json``.

:func:`numbers_from_summary` picks the numbers of each finding out of the summary the report
writes (the same keys a reader finds in ``data/summary.json``); :func:`finding_text` turns one
finding's numbers into its sentence. Both are pure: :func:`casice.report.prose.finding` wraps
them as a checkable :class:`~casice.report.prose.Sentence`, so ``verify`` regenerates every
finding from its data, and a test regenerates them from ``summary.json`` itself.

Every finding names the section it summarises (``SECTION``: the stage key, the HTML anchor).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

__all__ = ["SECTION", "TOPICS", "finding_text", "numbers_from_summary", "short_period_why",
           "phugoid_why"]

#: Topic -> the stage key (section anchor) it summarises.
SECTION: dict[str, str] = {
    "loss": "trim", "modes": "modes", "stall": "trim", "dataset": "trim",
    "uq": "uncertainty", "thesis_agrees": "comparison", "thesis_differs": "comparison",
}
#: The findings in the order they are shown.
TOPICS: tuple[str, ...] = tuple(SECTION)

_LABEL = {"short_period": "short-period", "phugoid": "phugoid", "dutch_roll": "Dutch-roll",
          "roll": "roll", "spiral": "spiral"}


def _f(v: Any) -> float | None:
    if v is None or isinstance(v, bool):
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _g(v: float) -> str:
    return f"{v:.4g}"


def _pct(a: float, b: float) -> str:
    return f"{100 * (b - a) / abs(a):+.1f} %"


# ------------------------------------------------------------------------- from the summary
def _lost_row(trim: Mapping[str, Any]) -> Mapping[str, Any] | None:
    rows = [r for r in trim.get("rows", []) if r.get("feasible")]
    return rows[-1] if rows else None


def numbers_from_summary(summary: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """The numbers of each key finding, read from a report's ``summary.json`` content.

    A topic whose sections did not run is left out.

    Parameters
    ----------
    summary
        The report's summary (``json.load`` of ``data/summary.json``, or the dict the report
        is about to write).

    Returns
    -------
    dict
        Topic (:data:`TOPICS`) -> its numbers (keyword arguments of :func:`finding_text`'s
        topic).
    """
    out: dict[str, dict[str, Any]] = {}
    tr, mo, ex = summary.get("trim"), summary.get("modes"), summary.get("exposure")
    alt = (tr or {}).get("other_icing") or {}
    if tr:
        out["loss"] = {"t_lost_min": tr.get("t_trim_lost_min"), "binding": tr.get("binding"),
                       "altitude_m": tr["altitude_m"], "speed_m_s": tr["speed_m_s"],
                       "t_studied_max_min": tr.get("t_studied_max_min", 10.0),
                       "throttle_clean": tr.get("throttle_clean"),
                       "t_data_end_min": (summary.get("icing") or {}).get("t_severe_min")}
        row, first = _lost_row(tr), (tr.get("rows") or [None])[0]
        if row is not None and first is not None and row.get("alpha_stall_deg") is not None:
            lf = (summary.get("scenarios") or {}).get("level_flight") or {}
            out["stall"] = {"t_min": row["t_ice_min"], "alpha_deg": row["alpha_deg"],
                            "alpha_stall_deg": row["alpha_stall_deg"],
                            "alpha_clean_deg": first["alpha_deg"],
                            "alpha_stall_clean_deg": first["alpha_stall_deg"],
                            "run_stop": lf.get("stop"), "run_t_ice_end_min":
                                lf.get("t_ice_end_min"), "run_V_min_m_s": lf.get("V_min_m_s")}
    if mo:
        d = mo.get("damping", {})
        worst = mo.get("most_degraded_damping")
        out["modes"] = {
            "worst_mode": worst, "t_last_min": mo.get("t_last_trimmable_min"),
            "worst_values": d.get(worst) if worst else None,
            "exposure_worst": (ex or {}).get("most_degraded_damping"),
            "exposure_values": ((ex or {}).get("damping") or {}).get(
                (ex or {}).get("most_degraded_damping") or ""),
            "t_end_min": (ex or {}).get("t_last_graded_min"),
            "exposure_trim": (ex or {}).get("trim_kind_last"),
            "level_changes": mo.get("level_changes", []),
            "worst_levels": (ex or {}).get("worst_levels") or mo["last"].get("levels"),
            "aircraft_class": mo.get("aircraft_class"), "category": mo.get("category")}
    if tr and alt:
        malt = (mo or {}).get("other_icing") or {}
        dr = ((ex or {}).get("damping") or {}).get("dutch_roll")
        out["dataset"] = {"icing_model": summary.get("icing_model"),
                          "other": alt.get("icing_model"),
                          "t_lost_min": tr.get("t_trim_lost_min"),
                          "other_t_lost_min": alt.get("t_trim_lost_min"),
                          "other_t_studied_max_min": alt.get("t_studied_max_min"),
                          "dutch_roll": dr, "other_dutch_roll": malt.get("dutch_roll"),
                          "other_t_end_min": malt.get("t_end_min")}
    uq = summary.get("uncertainty")
    if uq and uq.get("p_loss_before_3min"):
        out["uq"] = {"n": uq.get("n"), "p_loss_3min": list(uq["p_loss_before_3min"]),
                     "p_dr_l2_5min": list(uq.get("p_dutch_roll_level2_at_5min") or []),
                     "t_lost_min": (tr or {}).get("t_trim_lost_min")}
    cmp = summary.get("comparison")
    if cmp:
        rows = [{"thesis": r["thesis"], "agrees": r["agrees"]["text"]} for r in cmp]
        out["thesis_agrees"] = {"rows": rows}
        why = summary.get("comparison_why") or {}
        if why:
            out["thesis_differs"] = {"rows": rows, "phugoid": why.get("phugoid"),
                                     "short_period": why.get("short_period")}
    return out


# ------------------------------------------------------------------------------- the texts
def _loss(t_lost_min: Any, binding: Any, altitude_m: float, speed_m_s: float,
          t_studied_max_min: float, throttle_clean: Any = None, t_data_end_min: Any = None
          ) -> str:
    t = _f(t_lost_min)
    cond = f"level flight at {speed_m_s:g} m/s and {altitude_m:g} m"
    if t is None or binding is None:
        return (f"{cond[0].upper()}{cond[1:]} is never lost: it stays trimmable from clean to "
                f"{t_studied_max_min:g} min of ice.")
    thr = _f(throttle_clean)
    need = f" (clean it needs throttle {thr:.2f})" if thr is not None and binding == "throttle" \
        else ""
    data = _f(t_data_end_min)
    held = (f", before the icing data end at {data:g} min" if data is not None and t < data
            else "")
    return (f"{cond[0].upper()}{cond[1:]} is lost after **{t:.2f} min** of ice, when the "
            f"{binding} reaches its limit{need}{held}.")


def _modes(worst_mode: Any, t_last_min: Any, worst_values: Any, exposure_worst: Any,
           exposure_values: Any, t_end_min: Any, exposure_trim: Any, level_changes: Any,
           worst_levels: Any, aircraft_class: Any, category: Any) -> str:
    if not worst_mode or not worst_values:
        head = "No mode's damping degrades by the loss of level flight"
    else:
        a, b = float(worst_values[0]), float(worst_values[1])
        head = (f"The {_LABEL.get(worst_mode, worst_mode)} damping ratio degrades most: "
                f"{_g(a)} -> {_g(b)} ({_pct(a, b)}) by {float(t_last_min):.2f} min")
        if exposure_worst == worst_mode and exposure_values and _f(t_end_min) is not None:
            c = float(exposure_values[1])
            path = " on the full-throttle descent" if exposure_trim != "level" else ""
            head += f" and {_g(c)} ({_pct(a, c)}) at {float(t_end_min):g} min{path}"
    lv = {k: v for k, v in (worst_levels or {}).items() if v is not None}
    if level_changes:
        tail = "; " + ", ".join(level_changes)
    elif lv and max(lv.values()) == 1:
        tail = "; every mode stays Level 1"
    elif lv:
        tail = "; " + ", ".join(f"{_LABEL.get(m, m)} worst Level {v}" for m, v in lv.items())
    else:
        tail = ""
    return f"{head}{tail} (MIL-F-8785C Class {aircraft_class}, Category {category})."


def _stall(t_min: float, alpha_deg: float, alpha_stall_deg: float, alpha_clean_deg: float,
           alpha_stall_clean_deg: float, run_stop: Any = None, run_t_ice_end_min: Any = None,
           run_V_min_m_s: Any = None) -> str:
    m0, m1 = alpha_stall_clean_deg - alpha_clean_deg, alpha_stall_deg - alpha_deg
    s = (f"The stall margin of level flight shrinks from {m0:.1f} deg clean to {m1:.1f} deg at "
         f"{float(t_min):.2f} min of ice (the last trimmed point): the stall angle falls from "
         f"{alpha_stall_clean_deg:.2f} to {alpha_stall_deg:.2f} deg while the trim angle of "
         f"attack rises from {alpha_clean_deg:.2f} to {alpha_deg:.2f} deg")
    te, v = _f(run_t_ice_end_min), _f(run_V_min_m_s)
    if run_stop == "stall" and te is not None:
        s += ("; holding altitude past the loss, the level-flight run slows"
              + (f" to {v:.0f} m/s" if v is not None else "")
              + f" and stalls at {te:.2f} min of ice")
    return s + "."


def _dataset(icing_model: Any, other: Any, t_lost_min: Any, other_t_lost_min: Any,
             other_t_studied_max_min: Any, dutch_roll: Any, other_dutch_roll: Any,
             other_t_end_min: Any) -> str:
    t, to = _f(t_lost_min), _f(other_t_lost_min)
    here = f"{t:.2f} min" if t is not None else "never"
    there = (f"is lost after {to:.2f} min" if to is not None else
             f"is never lost within {float(other_t_studied_max_min or 10):g} min")
    s = (f"The answer rests on the icing data set: with {other} instead of {icing_model} "
         f"level flight {there} (against {here})")
    if dutch_roll and other_dutch_roll and _f(other_t_end_min) is not None:
        a, b = float(dutch_roll[0]), float(dutch_roll[1])
        c, d = float(other_dutch_roll[0]), float(other_dutch_roll[1])
        s += (f", and the Dutch-roll damping ratio falls {_g(c)} -> {_g(d)} ({_pct(c, d)}) at "
              f"{float(other_t_end_min):g} min against {_g(a)} -> {_g(b)} ({_pct(a, b)})")
    return s + "."


def _uq(n: Any, p_loss_3min: Any, p_dr_l2_5min: Any, t_lost_min: Any) -> str:
    p, lo, hi = (float(x) for x in p_loss_3min)
    s = (f"Over {int(n)} sampled icing models P(level flight lost before 3 min) = {p:.3f} "
         f"(95 % interval {lo:.3f}-{hi:.3f})")
    t = _f(t_lost_min)
    if t is not None:
        s += f", where the nominal model loses it at {t:.2f} min"
    if p_dr_l2_5min:
        q, qlo, qhi = (float(x) for x in p_dr_l2_5min)
        s += (f"; P(Dutch roll at Level 2 or worse at 5 min) = {q:.3f} (95 % interval "
              f"{qlo:.3f}-{qhi:.3f})")
    return s + "."


def _short(thesis: str) -> str:
    return thesis[0].lower() + thesis[1:]


def _thesis_agrees(rows: Any) -> str:
    yes = [r["thesis"] for r in rows if r["agrees"] == "yes"]
    part = [r for r in rows if r["agrees"].startswith("partly")]
    no = [r["thesis"] for r in rows if r["agrees"] == "no"]
    parts = []
    if yes:
        parts.append("with " + " and ".join(f"'{_short(x)}'" for x in yes))
    if part:
        parts.append("partly with " + " and ".join(
            f"'{_short(r['thesis'])}' {r['agrees'][len('partly '):]}" for r in part))
    if no:
        parts.append("not with " + " and ".join(f"'{_short(x)}'" for x in no))
    return (f"casice agrees with {len(yes)} of the thesis's {len(rows)} findings: "
            + "; ".join(parts) + ".")


def phugoid_why(exact_change: Any, frozen_change: Any, drag_share: Any, total_change: Any,
                t_ice_min: Any, path: Any = None, t_last_min: Any = None) -> str:
    """Why the phugoid damping grows here while the thesis found it degrading (numbers of
    the thesis-method comparison and the attribution)."""
    e, f = _f(exact_change), _f(frozen_change)
    s = ""
    if e is not None and f is not None:
        by = f"by {float(t_last_min):.2f} min" if _f(t_last_min) is not None else "in level flight"
        s = (f"the phugoid damping ratio changes by {100 * e:+.1f} % {by} with the iced drag in "
             f"the speed-damping term X_u, but by {100 * f:+.1f} % with X_u frozen at its clean "
             "value (the `thesis_frozen_XV` variant, as a pipeline that does not re-derive X_u "
             "with ice)")
    d, tot = _f(drag_share), _f(total_change)
    if d is not None and tot is not None and _f(t_ice_min) is not None:
        on = f" (on the {path})" if path else ""
        s += ("; " if s else "") + (f"at {float(t_ice_min):g} min{on} the drag channel carries "
                                    f"{d:+.3g} of its {tot:+.3g} change")
    return s


def short_period_why(t_ice_min: Any, cap: Any, cap_bounds: Any, zeta: Any, zeta_bounds: Any,
                     cap_clean: Any = None, zeta_clean: Any = None) -> str:
    """Why the short period keeps its Level: its CAP and damping against the Level 1 bounds."""
    c, z = _f(cap), _f(zeta)
    if c is None or z is None:
        return ""
    lo, hi = cap_bounds
    zlo, zhi = zeta_bounds
    cc, zc = _f(cap_clean), _f(zeta_clean)
    frm = (f" (clean {cc:.3g} and {zc:.3g})" if cc is not None and zc is not None else "")
    return (f"the short period ends at CAP {c:.3g} g^-1 s^-2 within Level 1's {lo:g}-{hi:g} "
            f"and damping ratio {z:.3g} within {zlo:g}-{zhi:g} at {float(t_ice_min):.2f} "
            f"min{frm}, far from a Level boundary")


def _thesis_differs(rows: Any, phugoid: Any = None, short_period: Any = None) -> str:
    why = []
    if phugoid:
        why.append(phugoid_why(**phugoid))
    if short_period:
        why.append(short_period_why(**short_period))
    why = [w for w in why if w]
    if not why:
        return "The report has no numbers explaining its differences from the thesis."
    return "Where it differs: " + "; ".join(why) + "."


_TEXTS = {"loss": _loss, "modes": _modes, "stall": _stall, "dataset": _dataset, "uq": _uq,
          "thesis_agrees": _thesis_agrees, "thesis_differs": _thesis_differs}


def finding_text(topic: str, numbers: Mapping[str, Any]) -> str:
    """The sentence of one key finding.

    Parameters
    ----------
    topic
        One of :data:`TOPICS`.
    numbers
        Its numbers (:func:`numbers_from_summary`).

    Returns
    -------
    str

    Raises
    ------
    ValueError
        An unknown topic.
    """
    if topic not in _TEXTS:
        raise ValueError(f"unknown finding {topic!r}; valid: {', '.join(TOPICS)}")
    return _TEXTS[topic](**dict(numbers))
