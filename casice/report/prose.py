"""Sentences generated from the numbers they describe.

Every qualitative statement the report makes about a result (weaker or stronger, degrades or
improves, which mode degrades most, when level flight is lost, the class and category the
modes are graded for) is made here, by a small pure function of the numbers. Each returns a
:class:`Sentence` holding its text, the name of the function that made it and the arguments
it was made from, in JSON form. :func:`verify` regenerates the text from data and compares:
a sentence that contradicts its data (or data changed after the sentence was written) fails.

Conventions: ``None`` or a non-finite number is missing data and is said so; a relative
change within ``tol`` (default 0.5 %) is "unchanged"; numbers are printed to 4 significant
figures, percentages to 0.1 %.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..io.fileio import json_ready

__all__ = [
    "ANTONYMS",
    "CATEGORY_DESCRIPTIONS",
    "CLASS_DESCRIPTIONS",
    "GENERATORS",
    "Sentence",
    "abnormal",
    "agreement",
    "agrees_level_drop",
    "agrees_level_flight",
    "agrees_most_degraded",
    "agrees_trim_loss",
    "compare",
    "compare_series",
    "consensus",
    "descent_start",
    "dominant_channel",
    "drag_caveat",
    "encounter",
    "escape_weather",
    "escape_weather_count",
    "factor_changes",
    "finding",
    "grading_basis",
    "level_changes",
    "level_flight_run",
    "level_timeline",
    "mode_label",
    "most_degraded",
    "other_path",
    "phugoid_damping",
    "pockets",
    "recovery",
    "speed_range",
    "thesis_why",
    "trend",
    "trim_loss",
    "uncertainty",
    "verify",
    "weather_map",
    "weather_map_count",
    "windows",
]

#: Word for "higher than clean" -> word for "lower than clean" (and back).
ANTONYMS: dict[str, str] = {
    "higher": "lower", "stronger": "weaker", "larger": "smaller", "faster": "slower",
    "longer": "shorter", "better": "worse", "more damped": "less damped", "steeper": "flatter",
}
ANTONYMS.update({v: k for k, v in list(ANTONYMS.items())})

#: MIL-F-8785C aircraft classes (spec 1.3).
CLASS_DESCRIPTIONS: dict[str, str] = {
    "I": "small, light aircraft",
    "II-L": "medium weight, low-to-medium manoeuvrability, land-based",
    "II-C": "medium weight, low-to-medium manoeuvrability, carrier-based",
    "III": "large, heavy, low-to-medium manoeuvrability",
    "IV": "high manoeuvrability",
}
#: MIL-F-8785C flight-phase categories (spec 1.4).
CATEGORY_DESCRIPTIONS: dict[str, str] = {
    "A": "non-terminal flight phases with rapid manoeuvring or precision tracking",
    "B": "non-terminal flight phases with gradual manoeuvres: climb, cruise, descent",
    "C": "terminal flight phases: take-off, approach, landing",
}

_MODE_LABELS = {"short_period": "short-period", "dutch_roll": "Dutch-roll",
                "roll_spiral": "roll-spiral"}


@dataclass(frozen=True)
class Sentence:
    """One generated sentence and the data it was made from.

    Attributes
    ----------
    text : str
        The sentence (Markdown inline markup allowed).
    kind : str
        Name of the generator in :data:`GENERATORS` that made it.
    data : dict
        The generator's keyword arguments, JSON-ready; ``GENERATORS[kind](**data).text`` is
        ``text``.
    """

    text: str
    kind: str
    data: dict[str, Any] = field(default_factory=dict)

    def __str__(self) -> str:
        return self.text

    def to_dict(self) -> dict[str, Any]:
        """``{"text", "kind", "data"}`` (the record in ``summary.json``)."""
        return {"text": self.text, "kind": self.kind, "data": self.data}


def _sentence(kind: str, text: str, cap: bool = True, /, **data: Any) -> Sentence:
    text = text.strip()
    if cap:
        text = text[0].upper() + text[1:]
    return Sentence(text, kind, json_ready(data))


def _num(v: Any) -> float | None:
    """A finite float, or None for missing data."""
    if v is None or isinstance(v, bool):
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _g(v: float, digits: int = 4) -> str:
    """A number to ``digits`` significant figures (no exponent for ordinary magnitudes)."""
    if v == 0:
        return "0"
    if 1e-3 <= abs(v) < 1e6:
        s = f"{v:.{digits}g}"
        return s if "e" not in s else f"{v:.0f}"
    return f"{v:.{digits - 1}e}"


def _u(unit: str) -> str:
    return f" {unit}" if unit and unit != "-" else ""


def _pct(rel: float) -> str:
    return f"{100 * abs(rel):.1f} %"


def join_words(items: Sequence[str]) -> str:
    """"a", "a and b", "a, b and c"."""
    items = list(items)
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]


def mode_label(mode: str) -> str:
    """``"dutch_roll"`` -> ``"Dutch-roll"`` (as an adjective: "the Dutch-roll damping")."""
    return _MODE_LABELS.get(mode, mode.replace("_", " "))


def _rel(clean: float, iced: float) -> float:
    if clean == 0:
        return 0.0 if iced == 0 else math.copysign(math.inf, iced)
    return (iced - clean) / abs(clean)


def _direction(rel: float, higher_is: str, tol: float) -> str | None:
    """The word for a change, or None within ``tol`` (unchanged)."""
    if abs(rel) <= tol:
        return None
    if higher_is not in ANTONYMS:
        raise ValueError(f"higher_is={higher_is!r}; valid: {', '.join(sorted(ANTONYMS))}")
    return higher_is if rel > 0 else ANTONYMS[higher_is]


# ------------------------------------------------------------------------------- comparisons
def compare(name: str, clean: float | None, iced: float | None, unit: str = "", *,
            higher_is: str = "higher", when: str = "with ice", tol: float = 0.005) -> Sentence:
    """A quantity clean and iced: "The roll-rate peak is 1.8 % stronger with ice (a -> b)."

    Parameters
    ----------
    name
        What is compared ("the roll-rate peak after the aileron doublet").
    clean, iced
        Its value clean and iced (None or non-finite: missing).
    unit
        Unit of both values ("-" or "" for none).
    higher_is
        The word for an iced value above the clean one ("stronger"); its antonym
        (:data:`ANTONYMS`) is used below.
    when
        Where the iced value is taken ("with ice", "after 5 min of ice").
    tol
        Relative change [-] within which the quantity is "unchanged".

    Returns
    -------
    Sentence
    """
    c, i = _num(clean), _num(iced)
    data = {"name": name, "clean": clean, "iced": iced, "unit": unit, "higher_is": higher_is,
            "when": when, "tol": tol}
    if c is None or i is None:
        miss = " and ".join(k for k, v in (("clean", c), ("iced", i)) if v is None)
        return _sentence("compare", f"{name} cannot be compared {when}: no {miss} value.",
                         **data)
    rel = _rel(c, i)
    word = _direction(rel, higher_is, tol)
    if word is None:
        return _sentence("compare", f"{name} is unchanged {when} ({_g(c)}{_u(unit)}; within "
                         f"{_pct(tol)}).", **data)
    amount = _pct(rel) if math.isfinite(rel) else "much"
    return _sentence("compare", f"{name} is {amount} {word} {when} ({_g(c)} -> {_g(i)}"
                     f"{_u(unit)}).", **data)


def compare_series(name: str, clean: float | None,
                   iced: Sequence[Sequence[Any]], unit: str = "", *,
                   higher_is: str = "higher", tol: float = 0.005) -> Sentence:
    """A quantity clean and after several ice times, in one sentence.

    Parameters
    ----------
    name
        What is compared.
    clean
        Its clean value.
    iced
        ``[t_ice_min, value]`` pairs, in the order to report.
    unit, higher_is, tol
        As :func:`compare`.

    Returns
    -------
    Sentence
        E.g. "The pitch-rate peak (clean 4.5 deg/s) is 1.2 % weaker after 2 min, unchanged
        after 4 min and 3.0 % stronger after 6 min of ice."
    """
    data = {"name": name, "clean": clean, "iced": [list(p) for p in iced], "unit": unit,
            "higher_is": higher_is, "tol": tol}
    c = _num(clean)
    if c is None or not iced:
        why = "no clean value" if c is None else "no iced case"
        return _sentence("compare_series", f"{name} cannot be compared with ice: {why}.",
                         **data)
    parts = []
    for t, v in iced:
        x = _num(v)
        at = f"after {float(t):g} min"
        if x is None:
            parts.append(f"not available {at}")
            continue
        rel = _rel(c, x)
        word = _direction(rel, higher_is, tol)
        amount = _pct(rel) if math.isfinite(rel) else "much"
        parts.append(f"unchanged {at}" if word is None else f"{amount} {word} {at}")
    return _sentence("compare_series", f"{name} (clean {_g(c)}{_u(unit)}) is {join_words(parts)} "
                     "of ice.", **data)


def trend(name: str, xs: Sequence[float], ys: Sequence[float], x_name: str, x_unit: str = "",
          y_unit: str = "", *, tol: float = 0.005) -> Sentence:
    """How a quantity varies along another: grows, falls, stays, or not monotonic.

    Parameters
    ----------
    name
        The quantity ("the drag factor kD after 5 min of ice").
    xs, ys
        Abscissae (increasing) and values.
    x_name, x_unit, y_unit
        Name and unit of the abscissa, unit of the values.
    tol
        Relative change [-] (first to last, and between neighbours) ignored.

    Returns
    -------
    Sentence
    """
    data = {"name": name, "xs": list(xs), "ys": list(ys), "x_name": x_name, "x_unit": x_unit,
            "y_unit": y_unit, "tol": tol}
    pts = [(float(x), _num(y)) for x, y in zip(xs, ys, strict=True)]
    pts = [(x, y) for x, y in pts if y is not None]
    if len(pts) < 2:
        return _sentence("trend", f"{name} cannot be traced along the {x_name}: fewer than two "
                         "values.", **data)
    (x0, y0), (x1, y1) = pts[0], pts[-1]
    span = f"({_g(y0)}{_u(y_unit)} at {_g(x0)}{_u(x_unit)} -> {_g(y1)}{_u(y_unit)} at " \
           f"{_g(x1)}{_u(x_unit)})"
    scale = max(abs(y) for _, y in pts) or 1.0
    steps = [(b - a) / scale for (_, a), (_, b) in zip(pts[:-1], pts[1:], strict=True)]
    up = any(s > tol for s in steps)
    down = any(s < -tol for s in steps)
    if not up and not down:
        verb = "does not change with"
    elif up and not down:
        verb = "grows with"
    elif down and not up:
        verb = "falls with"
    else:
        verb = "is not monotonic in"
    return _sentence("trend", f"{name} {verb} the {x_name} {span}.", **data)


def factor_changes(factors: Mapping[str, float], t_ice_min: float, *,
                   tol: float = 0.005) -> Sentence:
    """Which icing factors fall below 1 and which grow, at one ice time.

    Parameters
    ----------
    factors
        Alteration factor k [-] of each derivative (name -> k; 1 is the clean value).
    t_ice_min
        The ice time [min] the factors are taken at.
    tol
        |k - 1| within which a factor is unchanged.

    Returns
    -------
    Sentence
        E.g. "After 5 min of ice, Cm_alpha and Cn_beta are weakened by 10-20 % (k 0.8-0.9);
        Cl_beta grows by 10 %; the others are unchanged."
    """
    data = {"factors": dict(factors), "t_ice_min": t_ice_min, "tol": tol}
    vals = {k: _num(v) for k, v in factors.items()}
    down = sorted((k for k, v in vals.items() if v is not None and v < 1 - tol),
                  key=lambda k: vals[k])  # type: ignore[arg-type,return-value]
    up = sorted((k for k, v in vals.items() if v is not None and v > 1 + tol),
                key=lambda k: -vals[k])  # type: ignore[arg-type,operator]
    same = [k for k, v in vals.items() if v is not None and abs(v - 1) <= tol]
    at = f"After {float(t_ice_min):g} min of ice"
    if not down and not up:
        return _sentence("factor_changes", f"{at} no icing factor differs from 1: the "
                         "derivatives keep their clean values.", **data)
    parts = []
    if down:
        lo, hi = vals[down[-1]], vals[down[0]]  # smallest and largest loss
        rng = (f"by {_pct(1 - lo)}" if len(down) == 1 or abs(hi - lo) < 5e-4 else
               f"by {100 * (1 - lo):.0f}-{100 * (1 - hi):.0f} %")
        parts.append(f"{join_words(down)} {'is' if len(down) == 1 else 'are'} weakened {rng}")
    if up:
        parts.append(join_words(f"{k} grows by {_pct(vals[k] - 1)}" for k in up))  # type: ignore
    if same:
        parts.append("the others are unchanged")
    return _sentence("factor_changes", f"{at}, {'; '.join(parts)}.", **data)


def agreement(name: str, max_rel_diff: float | None, tol: float, where: str = "") -> Sentence:
    """Two ways of computing the same numbers agree (within ``tol``) or differ.

    Parameters
    ----------
    name
        The two things compared, plural ("AD and the data file").
    max_rel_diff
        Largest relative difference [-] (None: nothing to compare).
    tol
        Largest difference [-] still called agreement.
    where
        Where the largest difference is ("for CX_alpha").

    Returns
    -------
    Sentence
    """
    data = {"name": name, "max_rel_diff": max_rel_diff, "tol": tol, "where": where}
    d = _num(max_rel_diff)
    w = f" {where}" if where else ""
    if d is None:
        return _sentence("agreement", f"{name} cannot be compared: no common values.", **data)
    amount = f"{100 * d:.2g} %" if d >= 1e-4 else f"{d:.1e}"
    if d <= tol:
        return _sentence("agreement", f"{name} agree: the largest relative difference is "
                         f"{amount}{w}.", **data)
    return _sentence("agreement", f"{name} differ by up to {amount}{w}.", **data)


# ------------------------------------------------------------------------------------ modes
def most_degraded(changes: Mapping[str, Sequence[float | None]], *,
                  quantity: str = "damping ratio", t_ice_min: float | None = None,
                  tol: float = 0.005, window: str = "") -> Sentence:
    """Which mode's quantity degrades (falls) most between clean and iced.

    Parameters
    ----------
    changes
        Mode -> ``[clean, iced]`` values of the quantity (a fall is a degradation).
    quantity
        The quantity ("damping ratio").
    t_ice_min
        The iced ice time [min], named in the sentence.
    tol
        Relative changes within ``tol`` of the largest fall tie with it; a fall of at most
        ``tol`` is no degradation.
    window
        The trims the comparison spans ("level flight 0-3.14 min; full-throttle descent
        3.5-10 min"), named after the ice times.

    Returns
    -------
    Sentence
    """
    data = {"changes": {k: list(v) for k, v in changes.items()}, "quantity": quantity,
            "t_ice_min": t_ice_min, "tol": tol}
    if window:
        data["window"] = window
    rel = {}
    for mode, (a, b) in changes.items():
        a, b = _num(a), _num(b)
        if a is not None and b is not None and a != 0:
            rel[mode] = (b - a) / abs(a)
    at = "with ice" if t_ice_min is None else f"between clean and {float(t_ice_min):.2f} min"
    if window:
        at += f" ({window})"
    if not rel:
        return _sentence("most_degraded", f"No {quantity} can be compared {at}.", **data)
    worst = min(rel.values())
    if worst >= -tol:
        best = min(rel, key=lambda m: rel[m])
        return _sentence("most_degraded", f"No {quantity} degrades {at}: the smallest change is "
                         f"the {mode_label(best)} {quantity}'s {100 * rel[best]:+.1f} %.", **data)
    tied = [m for m in changes if m in rel and rel[m] <= worst + tol]

    def span(m: str) -> str:
        return f"{_g(float(changes[m][0]))} -> {_g(float(changes[m][1]))}"  # type: ignore

    if len(tied) == 1:
        return _sentence("most_degraded", f"The {mode_label(tied[0])} {quantity} degrades most "
                         f"{at}: by {100 * worst:+.1f} % ({span(tied[0])}).", **data)
    vals = "; ".join(f"{mode_label(m)} {span(m)}" for m in tied)
    names = join_words([mode_label(m) for m in tied])
    return _sentence("most_degraded", f"The {names} {quantity}s "
                     f"degrade most {at}, by about {100 * worst:+.1f} % ({vals}).", **data)


def phugoid_damping(clean: float | None, iced: float | None, t_ice_min: float,
                    drag_iced: bool) -> Sentence:
    """The phugoid damping ratio clean and iced, and why it grows when the drag is iced.

    Parameters
    ----------
    clean, iced
        Phugoid damping ratio [-] clean and at ``t_ice_min``.
    t_ice_min
        The iced ice time [min].
    drag_iced
        Whether the preset ices the drag (the phugoid damping grows with the drag-to-lift
        ratio, so more drag damps it).

    Returns
    -------
    Sentence
    """
    base = compare("the phugoid damping ratio", clean, iced, "", higher_is="higher",
                   when=f"at {float(t_ice_min):.2f} min")
    text = base.text
    c, i = _num(clean), _num(iced)
    if drag_iced and c is not None and i is not None and c != 0 and (i - c) / abs(c) > 0.01:
        text = text[:-1] + ": the extra drag damps it."
    return _sentence("phugoid_damping", text, clean=clean, iced=iced, t_ice_min=t_ice_min,
                     drag_iced=drag_iced)


def level_changes(levels: Mapping[str, Sequence[int | None]],
                  t_ice_min: float | None = None) -> Sentence:
    """Which modes change MIL-F-8785C Level between clean and iced (a higher Level is worse).

    Parameters
    ----------
    levels
        Mode -> ``[level_clean, level_iced]`` (None: not graded).
    t_ice_min
        The iced ice time [min].

    Returns
    -------
    Sentence
    """
    data = {"levels": {k: list(v) for k, v in levels.items()}, "t_ice_min": t_ice_min}
    at = "with ice" if t_ice_min is None else f"between clean and {float(t_ice_min):.2f} min"
    graded = {m: (a, b) for m, (a, b) in levels.items() if a is not None and b is not None}
    if not graded:
        return _sentence("level_changes", f"No mode can be graded {at}.", **data)
    moves = []
    for m, (a, b) in graded.items():
        if b > a:
            moves.append(f"the {mode_label(m)} mode drops from Level {a} to Level {b}")
        elif b < a:
            moves.append(f"the {mode_label(m)} mode improves from Level {a} to Level {b}")
    if not moves:
        worst = max(max(a, b) for a, b in graded.values())
        return _sentence("level_changes", f"No mode changes Level {at} (worst Level "
                         f"{worst}).", **data)
    return _sentence("level_changes", f"{at[0].upper() + at[1:]}, {'; '.join(moves)}.",
                     **data)


def grading_basis(aircraft_class: str, category: str) -> Sentence:
    """The handling-qualities basis: "MIL-F-8785C, Class II-L (...), Category B (...)".

    Parameters
    ----------
    aircraft_class, category
        MIL-F-8785C class and flight-phase category.

    Returns
    -------
    Sentence
    """
    cls = CLASS_DESCRIPTIONS.get(aircraft_class, "not a MIL-F-8785C class")
    cat = CATEGORY_DESCRIPTIONS.get(category, "not a MIL-F-8785C category")
    return _sentence("grading_basis", f"The modes are graded against MIL-F-8785C for Class "
                     f"{aircraft_class} ({cls}) in Category {category} ({cat}).",
                     aircraft_class=aircraft_class, category=category)


# ------------------------------------------------------------------------------ trim, flight
def trim_loss(t_lost_min: float | None, binding: str | None, t_studied_max_min: float,
              altitude_m: float, speed_m_s: float) -> Sentence:
    """When level flight is lost with ice, or that it never is in the studied range.

    Parameters
    ----------
    t_lost_min
        Longest trimmable ice time [min] (None: trimmable throughout).
    binding
        The limit that ends level flight ("throttle", ...).
    t_studied_max_min
        End of the ice-time range studied [min].
    altitude_m, speed_m_s
        The condition [m], [m/s].

    Returns
    -------
    Sentence
    """
    data = {"t_lost_min": t_lost_min, "binding": binding,
            "t_studied_max_min": t_studied_max_min, "altitude_m": altitude_m,
            "speed_m_s": speed_m_s}
    cond = f"level flight at {float(speed_m_s):g} m/s and {float(altitude_m):g} m"
    t = _num(t_lost_min)
    if t is None or binding is None:
        return _sentence("trim_loss", f"{cond} is never lost in the studied range: it stays "
                         f"trimmable from clean to {float(t_studied_max_min):g} min of ice.",
                         **data)
    if t <= 0:
        return _sentence("trim_loss", f"{cond} cannot be trimmed even clean: the {binding} "
                         "limit binds.", **data)
    return _sentence("trim_loss", f"{cond} is lost after **{t:.2f} min** in icing, when the "
                     f"{binding} reaches its limit.", **data)


def drag_caveat(t_lost_min: float | None, binding: str | None, drag_iced: bool,
                a_D_per_min: float) -> Sentence:
    """How far the loss-of-trim result rests on the drag factor, the least certain number.

    Parameters
    ----------
    t_lost_min, binding
        The loss of level flight [min] and its binding limit (None: never lost).
    drag_iced
        Whether the preset ices the drag (kD grows with ice time).
    a_D_per_min
        The drag factor's growth rate a_D [1/min] of the icing model.

    Returns
    -------
    Sentence
    """
    data = {"t_lost_min": t_lost_min, "binding": binding, "drag_iced": drag_iced,
            "a_D_per_min": a_D_per_min}
    basis = (f"the drag factor kD, the least certain number in the model: its rate a_D = "
             f"{a_D_per_min:g} /min comes from section (airfoil) drag and is applied to the whole "
             "aircraft's CD0 (docs/model.md, 'Caveat')")
    if not drag_iced:
        return _sentence("drag_caveat", "This preset does not ice the drag, so the trim results "
                         "do not depend on the drag factor kD, the least certain number in the "
                         "model.", **data)
    if _num(t_lost_min) is None or binding is None:
        return _sentence("drag_caveat", f"**Caveat.** The trim results depend on {basis}.",
                         **data)
    if binding == "throttle":
        return _sentence("drag_caveat", f"**Caveat.** This loss-of-trim time depends on {basis}; "
                         "a smaller whole-aircraft drag growth would delay it (the thesis's "
                         "three minutes rest on the same kind of assumption).", **data)
    return _sentence("drag_caveat", f"**Caveat.** The trim results depend on {basis}; here "
                     f"level flight ends at the {binding} limit, not the throttle's.", **data)


def pockets(altitude_m: float, t_pocket_min: Sequence[float]) -> Sentence:
    """Whether a low-speed pocket (a slower trimmable range below a thrust-limited gap) exists.

    Parameters
    ----------
    altitude_m
        Altitude [m].
    t_pocket_min
        Ice times [min] at which the envelope has such a pocket.

    Returns
    -------
    Sentence
    """
    data = {"altitude_m": altitude_m, "t_pocket_min": list(t_pocket_min)}
    if not t_pocket_min:
        return _sentence("pockets", f"At {float(altitude_m):g} m no studied ice time has a "
                         "low-speed pocket (a slower trimmable range cut off by a thrust-limited "
                         "gap).", **data)
    ts = join_words([f"{float(t):g}" for t in t_pocket_min])
    return _sentence("pockets", f"At {float(altitude_m):g} m the envelope has a low-speed pocket "
                     f"(a slower trimmable range cut off by a thrust-limited gap) at {ts} min of "
                     "ice.", **data)


def speed_range(altitude_m: float, points: Sequence[Sequence[float | None]]) -> Sentence:
    """How the level-flight speed range changes with ice time at one altitude.

    Parameters
    ----------
    altitude_m
        Altitude [m].
    points
        ``[t_ice_min, v_min_m_s, v_max_m_s]`` in ice-time order (None/NaN: no level flight).

    Returns
    -------
    Sentence
    """
    data = {"altitude_m": altitude_m, "points": [list(p) for p in points]}
    pts = [(float(t), _num(a), _num(b)) for t, a, b in points]
    ok = [(t, a, b) for t, a, b in pts if a is not None and b is not None]
    at = f"at {float(altitude_m):g} m"
    if not ok:
        return _sentence("speed_range", f"There is no level flight {at} at any studied ice "
                         "time.", **data)
    (t0, a0, b0), (t1, a1, b1) = ok[0], ok[-1]
    gone = [t for t, a, b in pts if (a is None or b is None) and t > t1]
    if t1 == t0:
        text = f"Level flight {at} is possible from {_g(a0)} to {_g(b0)} m/s at {t0:g} min only"
    else:
        def move(name: str, x0: float, x1: float) -> str:
            rel = _rel(x0, x1)
            if abs(rel) <= 0.005:
                return f"the {name} speed stays at {_g(x0)} m/s"
            return f"the {name} speed {'rises' if rel > 0 else 'falls'} from {_g(x0)} to " \
                   f"{_g(x1)} m/s"

        width0, width1 = b0 - a0, b1 - a1
        verb = ("shrinks" if width1 < width0 * 0.995 else "grows" if width1 > width0 * 1.005
                else "keeps its width")
        text = (f"The level-flight speed range {at} {verb} between {t0:g} and {t1:g} min of "
                f"ice: {move('lowest', a0, a1)} and {move('highest', b0, b1)}")
    if gone:
        text += f"; from {gone[0]:g} min on there is no level flight {at}"
    return _sentence("speed_range", text + ".", **data)


def descent_start(cases: Sequence[Sequence[float]], t_lost_min: float | None) -> Sentence:
    """Why some doublet cases start from a descent rather than level flight.

    Parameters
    ----------
    cases
        ``[t_ice_min, gamma_deg]`` of each iced case (flight-path angle of its initial trim).
    t_lost_min
        When level flight is lost at that speed [min] (None: never in the studied range).

    Returns
    -------
    Sentence
    """
    data = {"cases": [list(c) for c in cases], "t_lost_min": t_lost_min}
    desc = [(float(t), float(g)) for t, g in cases if float(g) < 0]
    if not desc:
        return _sentence("descent_start", "Every case starts from level flight.", **data)
    which = join_words([f"{t:g}" for t, _ in desc])
    ang = join_words([f"{g:g}" for _, g in desc])
    s = "s" if len(desc) > 1 else ""
    head = f"The {which} min case{s} start{'' if s else 's'} from a steady descent ({ang} deg)"
    t = _num(t_lost_min)
    if t is None:
        return _sentence("descent_start", f"{head}, as the scenario file{s} set{'' if s else 's'}"
                         ", although level flight stays trimmable at this speed.", **data)
    after = [tc for tc, _ in desc if tc > t]
    if len(after) == len(desc):
        why = f"level flight at this speed is lost after {t:.2f} min of ice"
    else:
        why = (f"as the scenario file{s} set{'' if s else 's'}; level flight at this speed is "
               f"lost only after {t:.2f} min")
    return _sentence("descent_start", f"{head}: {why}.", **data)


def level_flight_run(t_saturated_ice_min: float | None, t_trim_lost_min: float | None,
                     V_initial_m_s: float, V_min_m_s: float, altitude_lost_m: float,
                     stop_reason: str) -> Sentence:
    """The outcome of the level-flight-under-icing run.

    Parameters
    ----------
    t_saturated_ice_min
        Ice time at which the throttle first saturated [min] (None: never).
    t_trim_lost_min
        The trim study's loss of level flight [min] (None: never).
    V_initial_m_s, V_min_m_s
        Initial and lowest speed [m/s].
    altitude_lost_m
        Initial minus lowest altitude [m].
    stop_reason
        How the run ended ("completed" or the safety stop).

    Returns
    -------
    Sentence
    """
    data = {"t_saturated_ice_min": t_saturated_ice_min, "t_trim_lost_min": t_trim_lost_min,
            "V_initial_m_s": V_initial_m_s, "V_min_m_s": V_min_m_s,
            "altitude_lost_m": altitude_lost_m, "stop_reason": stop_reason}
    ts, tl = _num(t_saturated_ice_min), _num(t_trim_lost_min)
    if ts is None:
        txt = "the throttle does not saturate during the run"
    else:
        txt = f"the autopilot holds altitude and speed until the throttle saturates at t_ice = " \
              f"{ts:.2f} min"
        if tl is not None:
            txt += f" (trim: level flight lost after {tl:.2f} min)"
    after = []
    if V_initial_m_s - V_min_m_s > 1.0:
        after.append(f"the speed falls to {V_min_m_s:.0f} m/s")
    if altitude_lost_m > 1.0:
        after.append(f"{altitude_lost_m:.0f} m of altitude are lost")
    end = ("the run completes" if stop_reason == "completed" else
           f"the run ends: {stop_reason}")
    rest = join_words([*after, end])
    txt += "; then " + rest if ts is not None else "; " + rest
    return _sentence("level_flight_run", txt + ".", **data)


def recovery(name: str, clean: float | None, peak: float | None, final: float | None,
             t_peak_min: float, t_final_min: float, unit: str = "",
             h_start_m: float | None = None, h_end_m: float | None = None) -> Sentence:
    """A quantity clean, at the peak ice time and at the end of a run in which the ice melts.

    Parameters
    ----------
    name
        The quantity ("the Dutch-roll damping ratio (online)").
    clean, peak, final
        Its value at the start (clean), at the peak ice time and at the end.
    t_peak_min, t_final_min
        Peak and final ice time [min].
    unit
        Unit of the values.
    h_start_m, h_end_m
        Altitude [m] at the start and the end; when they differ by more than 50 m the sentence
        says that part of the difference is the altitude, not the ice.

    Returns
    -------
    Sentence
        How much of the change at the peak is undone at the end ("recovers 95 %").
    """
    data = {"name": name, "clean": clean, "peak": peak, "final": final,
            "t_peak_min": t_peak_min, "t_final_min": t_final_min, "unit": unit,
            "h_start_m": h_start_m, "h_end_m": h_end_m}
    h0, h1 = _num(h_start_m), _num(h_end_m)
    note = ""
    if h0 is not None and h1 is not None and abs(h1 - h0) > 50.0:
        note = (f"; the run ends at {h1:.0f} m, not at the starting {h0:.0f} m, so part of the "
                "difference from the clean value is the altitude, not the ice")
    c, p, f = _num(clean), _num(peak), _num(final)
    if c is None or p is None or f is None:
        return _sentence("recovery", f"{name} cannot be followed through the run: missing "
                         "values.", **data)
    path = (f"{_g(c)} clean, {_g(p)}{_u(unit)} at the peak ice time ({float(t_peak_min):.2f} "
            f"min) and {_g(f)}{_u(unit)} at the end ({float(t_final_min):.2f} min of ice)")
    if abs(_rel(c, p)) <= 0.005:
        return _sentence("recovery", f"{name} hardly changes along the run: {path}{note}.",
                         **data)
    frac = (f - p) / (c - p)
    verb = ("recovers fully" if abs(frac - 1) <= 0.05 else
            f"recovers {100 * frac:.0f} % of its change" if frac > 0.05 else
            "does not recover" if frac >= -0.05 else "moves further from its clean value")
    return _sentence("recovery", f"{name} {verb} as the ice melts: {path}{note}.", **data)


# --------------------------------------------------------------------- windows and levels
def windows(windows: Sequence[Mapping[str, Any]], subject: str = "the analysis") -> Sentence:
    """The ice-time windows a modal analysis covers, each named (requested trim, fallback,
    online), with the flight-path angle along a fallback descent.

    Parameters
    ----------
    windows
        Records of :class:`casice.analysis.modes_study.Window` (``part``, ``label``,
        ``t_start_min``,
        ``t_end_min``, ``end_reason``, ``gamma_deg_range``, ``n_points``), in order.
    subject
        What covers the windows ("the analysis", "the level_flight_icing run").

    Returns
    -------
    Sentence
        E.g. "The analysis covers level flight 0-3.14 min; full-throttle descent to 10 min
        (flight-path angle -0.96 to -5.13 deg); online to the stall at 4.9 min."
    """
    from ..analysis.modes_study import Window, window_sentence

    ws = [Window(w["part"], w["label"], float(w["t_start_min"]), float(w["t_end_min"]),
                 w.get("end_reason"),
                 tuple(w["gamma_deg_range"]) if w.get("gamma_deg_range") else None,
                 int(w.get("n_points", 0))) for w in windows]
    data = {"windows": [dict(w) for w in windows], "subject": subject}
    if not ws:
        return _sentence("windows", f"{subject} covers no ice time: no point could be "
                         "trimmed.", **data)
    clauses = window_sentence(ws).split("; ")
    out = []
    for w, c in zip([w for w in ws], clauses, strict=False):
        g = w.gamma_deg_range
        if w.part == "fallback" and g is not None and abs(g[1] - g[0]) > 1e-3:
            c += f" (flight-path angle {g[0]:.2f} to {g[1]:.2f} deg)"
        elif w.part == "fallback" and g is not None:
            c += f" (flight-path angle {g[0]:.2f} deg)"
        out.append(c)
    return _sentence("windows", f"{subject} covers {'; '.join(out)}.", **data)


def level_timeline(name: str, xs: Sequence[float], levels: Mapping[str, Sequence[int | None]],
                   x_name: str = "ice time", x_unit: str = "min") -> Sentence:
    """Where each mode's MIL-F-8785C Level differs from its first (clean) Level.

    Parameters
    ----------
    name
        What is graded ("the whole-exposure study", "the level-flight run").
    xs
        Abscissae of the points (ice time [min] or simulated time [s]), in order.
    levels
        Mode -> its Level at each point (None: not graded there).
    x_name, x_unit
        Name and unit of the abscissa.

    Returns
    -------
    Sentence
        E.g. "Along the whole-exposure study the phugoid mode is Level 2 from 3.5 to 10 min;
        the other modes keep their first Level (1)."
    """
    data = {"name": name, "xs": list(xs), "levels": {k: list(v) for k, v in levels.items()},
            "x_name": x_name, "x_unit": x_unit}
    parts, same = [], []
    u = _u(x_unit)
    for mode, lv in levels.items():
        pts = [(float(x), v) for x, v in zip(xs, lv, strict=True) if v is not None]
        if not pts:
            continue
        first = pts[0][1]
        runs: list[list[Any]] = []
        for x, v in pts:
            if runs and runs[-1][2] == v:
                runs[-1][1] = x
            else:
                runs.append([x, x, v])
        off = [r for r in runs if r[2] != first]
        if not off:
            same.append((mode, first))
            continue
        spans = [f"Level {v} at {_g(a)}{u}" if a == b else f"Level {v} from {_g(a)} to {_g(b)}{u}"
                 for a, b, v in off]
        parts.append(f"the {mode_label(mode)} mode (first Level {first}) is {join_words(spans)}")
    if not parts and not same:
        return _sentence("level_timeline", f"Along {name} no mode is graded.", **data)
    if not parts:
        lv = sorted({v for _, v in same})
        return _sentence("level_timeline", f"Along {name} every mode keeps its first Level "
                         f"({', '.join(str(v) for v in lv)}).", **data)
    tail = ""
    if same:
        lv = sorted({v for _, v in same})
        tail = (f"; the other modes keep their first Level ({', '.join(str(v) for v in lv)})")
    return _sentence("level_timeline", f"Along {name} {'; '.join(parts)}{tail}.", **data)


def dominant_channel(quantity: str, by_channel: Mapping[str, float | None],
                     actual: float | None, t_ice_min: float, unit: str = "") -> Sentence:
    """Which icing channel moves a modal quantity most, and by how much of the total change.

    Parameters
    ----------
    quantity
        The quantity ("the Dutch-roll damping ratio").
    by_channel
        Channel -> its share of the change (first order, in the quantity's unit).
    actual
        The actual clean-to-iced change.
    t_ice_min
        Ice time [min].
    unit
        Unit of the changes.

    Returns
    -------
    Sentence
    """
    data = {"quantity": quantity, "by_channel": dict(by_channel), "actual": actual,
            "t_ice_min": t_ice_min, "unit": unit}
    vals = {k: _num(v) for k, v in by_channel.items()}
    vals = {k: v for k, v in vals.items() if v is not None}
    a = _num(actual)
    at = f"After {float(t_ice_min):g} min of ice"
    if not vals or a is None:
        return _sentence("dominant_channel", f"{at} the change of {quantity} cannot be split "
                         "over the channels.", **data)
    total = sum(abs(v) for v in vals.values())
    if total == 0 or abs(a) == 0:
        return _sentence("dominant_channel", f"{at} {quantity} does not change.", **data)
    ranked = sorted(vals, key=lambda k: -abs(vals[k]))
    top = ranked[0]
    share = abs(vals[top]) / total
    text = (f"{at} the {top} channel moves {quantity} most: {vals[top]:+.3g}{_u(unit)} of the "
            f"{a:+.3g}{_u(unit)} change ({100 * share:.0f} % of the channels' summed magnitude)")
    if len(ranked) > 1 and abs(vals[ranked[1]]) >= 0.2 * total:
        text += f", then {ranked[1]} ({vals[ranked[1]]:+.3g}{_u(unit)})"
    opposite = [k for k in ranked if vals[k] * vals[top] < 0 and abs(vals[k]) >= 0.1 * total]
    if opposite:
        text += f"; {join_words(opposite)} work{'s' if len(opposite) == 1 else ''} against it"
    return _sentence("dominant_channel", text + ".", **data)


def consensus(finding: str, values: Mapping[str, str | None], reference: str) -> Sentence:
    """Which methods share the reference method's finding and which do not.

    Parameters
    ----------
    finding
        What is found, with ``{}`` for the value ("the {} damping ratio degrades most").
    values
        Method -> its value of the finding (e.g. a mode name; None: no value).
    reference
        The method the others are compared with.

    Returns
    -------
    Sentence
    """
    data = {"finding": finding, "values": dict(values), "reference": reference}
    ref = values.get(reference)
    if ref is None:
        return _sentence("consensus", f"The {reference} method gives no value for "
                         f"{finding.format('...')}.", **data)
    others = {k: v for k, v in values.items() if k != reference}
    differ = {k: v for k, v in others.items() if v != ref}
    what = finding.format(mode_label(ref))
    if not differ:
        return _sentence("consensus", f"Every method finds that {what}.", **data)
    exc = join_words([f"{k} ({mode_label(v) if v else 'none'})" for k, v in differ.items()])
    if len(differ) == len(others):
        return _sentence("consensus", f"Only the {reference} method finds that {what}; "
                         f"{exc} differ.", **data)
    return _sentence("consensus", f"Every method finds that {what}, except {exc}.", **data)


# --------------------------------------------------------------------- thesis agreement cells
def agrees_trim_loss(t_lost_min: float | None, binding: str | None) -> Sentence:
    """Thesis: level flight cannot be maintained after about 3 min, the throttle saturating.

    "yes" for a throttle-limited loss between 2.5 and 4 min, otherwise "no".
    """
    t = _num(t_lost_min)
    ok = t is not None and 2.5 <= t <= 4.0 and binding == "throttle"
    return _sentence("agrees_trim_loss", "yes" if ok else "no", False, t_lost_min=t_lost_min,
                     binding=binding)


def agrees_most_degraded(worst_mode: str | None, phugoid_change: float | None) -> Sentence:
    """Thesis: the phugoid and Dutch-roll damping degrade most.

    "yes" when the most degraded damping is the phugoid's or the Dutch roll's and the other
    does not improve; "partly (...)" when it is the Dutch roll's while the phugoid damping
    grows; otherwise "no".
    """
    ph = _num(phugoid_change)
    data = {"worst_mode": worst_mode, "phugoid_change": phugoid_change}
    if worst_mode == "dutch_roll" and ph is not None and ph > 0:
        return _sentence("agrees_most_degraded", "partly (Dutch roll yes, phugoid no)", False,
                         **data)
    ok = worst_mode in ("phugoid", "dutch_roll")
    return _sentence("agrees_most_degraded", "yes" if ok else "no", False, **data)


def agrees_level_drop(levels: Mapping[str, Sequence[int | None]]) -> Sentence:
    """Thesis: the short period drops one Level. "yes" if its Level number grows."""
    a, b = (list(levels.get("short_period", [None, None])) + [None, None])[:2]
    ok = a is not None and b is not None and b > a
    return _sentence("agrees_level_drop", "yes" if ok else "no", False,
                     levels={k: list(v) for k, v in levels.items()})


def agrees_level_flight(t_saturated_ice_min: float | None, altitude_lost_m: float,
                        V_initial_m_s: float, V_min_m_s: float) -> Sentence:
    """Thesis: holding level flight, the throttle saturates; then speed and altitude are lost.

    "yes" when the throttle saturates and speed and altitude are lost after it.
    """
    ok = (_num(t_saturated_ice_min) is not None and altitude_lost_m > 1.0
          and V_initial_m_s - V_min_m_s > 1.0)
    return _sentence("agrees_level_flight", "yes" if ok else "no", False,
                     t_saturated_ice_min=t_saturated_ice_min, altitude_lost_m=altitude_lost_m,
                     V_initial_m_s=V_initial_m_s, V_min_m_s=V_min_m_s)


#: Generator of each sentence kind (:attr:`Sentence.kind`).
def encounter(numbers: Mapping[str, Any], index: int) -> Sentence:
    """Sentence ``index`` of the "During the encounter" section, made from the section's
    numbers (:func:`casice.analysis.encounter.sentences_from`: margins, protection runs, escape)."""
    from ..analysis.encounter import sentences_from

    return _sentence("encounter", sentences_from(dict(numbers))[index], False,
                     numbers=numbers, index=index)


def abnormal(numbers: Mapping[str, Any], index: int) -> Sentence:
    """Sentence ``index`` of the abnormal-conditions section, made from its numbers
    (:func:`casice.analysis.abnormal_study.sentences_from`: turbulence, jam, engine failure)."""
    from ..analysis.abnormal_study import sentences_from

    return _sentence("abnormal", sentences_from(dict(numbers))[index], False,
                     numbers=numbers, index=index)


def uncertainty(numbers: Mapping[str, Any], index: int) -> Sentence:
    """Sentence ``index`` of the uncertainty study's findings, made from its numbers
    (:func:`casice.analysis.uq.sentences_from`: loss-of-trim spread, probabilities, Sobol
    indices)."""
    from ..analysis.uq import sentences_from

    return _sentence("uncertainty", sentences_from(dict(numbers))[index], False,
                     numbers=numbers, index=index)


def _weather_map_texts(n: Mapping[str, Any]) -> list[str]:
    """The sentences of the "Ice from the weather" section, from its numbers
    (:func:`casice.report.stages.weather.map_numbers`)."""
    t, tb, b = _num(n["t_ice_loss_min"]), _num(n["t_ice_loss_bleed_min"]), n["bleed"]
    where = f"at {_g(n['altitude_m'])} m and {_g(n['speed_m_s'])} m/s"
    bind = {None: "", "throttle": " (the throttle binds)", "alpha": " (the stall binds)"}
    out = []
    if t is None:
        out.append(f"{where} level flight is never lost within the model's range: it holds at "
                   f"every ice time up to {_g(n['t_range_min'])} min, so no cloud on the map "
                   "ends it and the map shows the accretion rate alone.")
    elif t == 0:
        out.append(f"{where} level flight cannot be held even clean, whatever the weather.")
    else:
        out.append(f"{where} level flight is lost at an ice time of {t:.3f} min"
                   f"{bind.get(n['binding'], '')}; the weather only sets how fast the ice "
                   "counter gets there, so the minutes of flight are that ice time divided by "
                   "the accretion rate.")
    env_ft = n.get("envelope_altitude_ft")
    if env_ft is not None and not env_ft[0] <= n["altitude_m"] / 0.3048 <= env_ft[1]:
        out.append(f"The study altitude, {n['altitude_m'] / 0.3048:.0f} ft, lies outside the "
                   f"continuous maximum's {env_ft[0]:.0f}-{env_ft[1]:.0f} ft: the map puts "
                   "Appendix C's clouds there as if they reached it.")
    for s in n["sats"]:
        sat, fa, sl = s["sat_C"], s["fastest"], s["slowest"]
        if t is not None and t > 0 and fa["rate_min_per_min"] > 0:
            slow = ("never (no ice grows there)" if sl["rate_min_per_min"] <= 0 else
                    f"{t / sl['rate_min_per_min']:.2f} min (MVD {sl['mvd_um']:.0f} um, LWC "
                    f"{sl['lwc_g_m3']:.3g} g/m^3)")
            out.append(f"On the Appendix C continuous maximum's edge at {sat:g} C (its largest "
                       f"LWC at each MVD) level flight is lost after "
                       f"{t / fa['rate_min_per_min']:.2f} min at the shortest (MVD "
                       f"{fa['mvd_um']:.0f} um, LWC {fa['lwc_g_m3']:.3g} g/m^3, "
                       f"{fa['rate_min_per_min']:.3f} min of ice per minute) and {slow} at the "
                       "longest.")
        rime = list(zip(s["edge"]["mvd_um"], s["rime_lwc_g_m3"], strict=True))
        (m0, r0), (m1, r1) = rime[0], rime[-1]
        if all(r is None for _, r in rime):
            kind = ("rime" if min(s["edge"]["freezing_fraction"]) >= 1.0 - 1e-9 else "glaze")
            out.append(f"At {sat:g} C the accretion is {kind} over the whole map "
                       f"(LWC up to {_g(n['lwc_max_g_m3'])} g/m^3).")
        elif r0 is not None and r1 is not None:
            out.append(f"At {sat:g} C the accretion is rime (freezing fraction 1) below LWC "
                       f"{r0:.3f} g/m^3 at {m0:.0f} um and {r1:.3f} g/m^3 at {m1:.0f} um, glaze "
                       "above.")
        else:
            known = [(m, r) for m, r in rime if r is not None]
            out.append(f"At {sat:g} C the rime/glaze boundary (freezing fraction 1) crosses the "
                       f"map only from MVD {known[0][0]:.0f} to {known[-1][0]:.0f} um.")
        th = [(m, r) for m, r in zip(s["edge"]["mvd_um"], s["thesis_lwc_g_m3"], strict=True)
              if r is not None]
        reach = s["edge_mvd_at_thesis_rate_um"]
        if not th:
            out.append(f"The thesis band's 1 min of ice per minute is not reached at {sat:g} C "
                       f"at any MVD from {m0:.0f} to {m1:.0f} um up to LWC "
                       f"{_g(n['lwc_max_g_m3'])} g/m^3: the envelope's fastest accretion there "
                       f"is {fa['rate_min_per_min']:.3f} min of ice per minute.")
        else:
            edge = ("nowhere on the envelope's edge" if reach is None else
                    f"on the envelope's edge from MVD {reach[0]:.0f} to {reach[1]:.0f} um"
                    if reach[0] != reach[1] else f"on the envelope's edge at MVD {reach[0]:.0f} um")
            out.append(f"The thesis band's 1 min of ice per minute is, at {sat:g} C, LWC "
                       f"{th[0][1]:.3f} g/m^3 at {th[0][0]:.0f} um"
                       + (f" to {th[-1][1]:.3f} g/m^3 at {th[-1][0]:.0f} um" if len(th) > 1
                          else "")
                       + f"; the Appendix C continuous maximum reaches it {edge}.")
    if tb is None:
        out.append(f"With anti-ice on from the start level flight is never lost anywhere on "
                   f"the map: the counter does not grow, and with the bleed (thrust x "
                   f"{1 - b:g}) the aircraft holds level flight at every ice time up to "
                   f"{_g(n['t_range_min'])} min, so anti-ice switched on at any time keeps it.")
    elif tb == 0:
        out.append(f"Anti-ice loses level flight at once everywhere: the bleed alone (thrust x "
                   f"{1 - b:g}) is too much at this speed and altitude.")
    else:
        late = [f"{tb / s['fastest']['rate_min_per_min']:.2f} min at {s['sat_C']:g} C"
                for s in n["sats"] if s["fastest"]["rate_min_per_min"] > 0]
        out.append(f"With anti-ice on from the start level flight is never lost anywhere on "
                   f"the map: the counter does not grow, and with the bleed (thrust x "
                   f"{1 - b:g}) the aircraft holds level flight up to {tb:.3f} min of ice"
                   + (f" instead of {t:.3f}" if t is not None and t > 0 else "")
                   + ("; switched on late it must be on within " + join_words(late)
                      + " of entering the envelope's fastest cloud" if late else "") + ".")
    return out


def weather_map_count(numbers: Mapping[str, Any]) -> int:
    """How many sentences :func:`weather_map` makes from these numbers."""
    return len(_weather_map_texts(numbers))


def weather_map(numbers: Mapping[str, Any], index: int) -> Sentence:
    """Sentence ``index`` of the "Ice from the weather" section, made from its numbers: the
    loss ice times, the shortest and longest time on the Appendix C edge, the rime/glaze and
    thesis-band boundaries, and whether anti-ice ever loses level flight."""
    return _sentence("weather_map", _weather_map_texts(numbers)[index], True,
                     numbers=numbers, index=index)


_ESCAPE_KINDS = {"descent": "the weather-aware descent", "anti-ice": "anti-ice",
                 "climb": "the full-throttle attempt to climb"}


def _escape_weather_texts(w: Mapping[str, Any]) -> list[str]:
    """The sentences comparing the escape strategies in a weather, from their numbers
    (:func:`casice.report.stages.encounter.weather_strategies`)."""
    out = []
    crit = (("t_ice_final_min", "least ice at the end", "{:.2f} min", 0.005),
            ("altitude_lost_m", "least altitude lost", "{:.0f} m", 0.5),
            ("exit_t_s", "first out of the icing layer", "{:.0f} s", 0.5),
            ("throttle_mean", "least thrust (mean throttle)", "{:.3f}", 5e-4),
            ("ice_rate_end_min_per_min", "ice going away fastest at the end",
             "{:+.3f} min/min", 5e-4))
    for st in w["starts"]:
        lo, hi = st["layer_m"]
        parts = []
        for r in st["runs"]:
            who = _ESCAPE_KINDS[r["kind"]]
            tail = (f"{r['altitude_lost_m']:.0f} m lost, {r['t_ice_final_min']:.2f} min of ice "
                    f"at the end, changing at {r['ice_rate_end_min_per_min']:+.3f} min/min")
            if r["kind"] == "climb" and r["exit_t_s"] is None:
                parts.append(f"{who} cannot leave the cloud top: holding the start speed it "
                             f"ends at {r['h_final_m']:.0f} m ({tail})")
            elif r["exit_t_s"] is None:
                parts.append(f"{who} stays in the icing layer at mean throttle "
                             f"{r['throttle_mean']:.3f} ({tail})")
            else:
                way = "down" if r["h_final_m"] < lo else "up"
                parts.append(f"{who} leaves it {way}wards at {r['exit_t_s']:.0f} s and ends at "
                             f"{r['h_final_m']:.0f} m ({tail})")
        out.append(f"From {st['label']} the icing layer is {lo:.1f}-{hi:.1f} m: "
                   + "; ".join(parts) + ".")
        wins = []
        for key, what, fmt, tol in crit:
            vals = [(r[key], r["kind"]) for r in st["runs"] if _num(r[key]) is not None]
            if not vals:
                wins.append("none leaves the icing layer" if key == "exit_t_s" else
                            f"{what}: no data")
                continue
            best = min(v for v, _ in vals)
            who = [_ESCAPE_KINDS[k] for v, k in vals if v <= best + tol]
            wins.append(f"{what}: {join_words(who)} ({fmt.format(best)})")
        out.append(f"From {st['label']}, " + "; ".join(wins) + ".")
    t = w.get("timed")
    if t is not None:
        out.append(f"One IPOPT escape was solved in this comparison ({t['what']}): "
                   f"{t['n_solves']} solve(s), {t['iterations']} iterations, "
                   f"{t['solve_s']:.1f} s of IPOPT and {t['wall_s']:.1f} s with building and "
                   "re-simulating it; the other strategies are simulations.")
    out += list(w.get("notes", ()))
    return out


def escape_weather_count(numbers: Mapping[str, Any]) -> int:
    """How many sentences :func:`escape_weather` makes from these numbers."""
    return len(_escape_weather_texts(numbers))


def escape_weather(numbers: Mapping[str, Any], index: int) -> Sentence:
    """Sentence ``index`` comparing the escape strategies in a weather (descent below the
    freezing level, anti-ice, climb out of the cloud top): what each does and which wins on
    final ice, altitude, time in the layer and thrust."""
    return _sentence("escape_weather", _escape_weather_texts(numbers)[index], True,
                     numbers=numbers, index=index)


def other_path(what: str, path: str, quantity: str, here: float | None,
               level: float | None, where_level: str) -> Sentence:
    """A section flown on another path than level flight says so, with the clean value that
    differs because of it.

    Parameters
    ----------
    what
        What is flown on the other path ("every variant of this section").
    path
        The path ("the full-throttle descent at -5.13 deg").
    quantity
        A clean quantity that differs ("the phugoid damping ratio").
    here, level
        Its clean value on this path and in level flight.
    where_level
        Where the level-flight value is given ("the modes section").
    """
    data = {"what": what, "path": path, "quantity": quantity, "here": here, "level": level,
            "where_level": where_level}
    h, lv = _num(here), _num(level)
    text = (f"{what} is flown on {path}, not in level flight, so its 'clean' values are the "
            "clean aircraft on that path")
    if h is not None and lv is not None:
        text += (f": {quantity} is {_g(h)} clean here against {_g(lv)} in level flight "
                 f"({where_level})")
    return _sentence("other_path", text + ".", **data)


def finding(topic: str, numbers: Mapping[str, Any]) -> Sentence:
    """One of the report's key findings (:mod:`casice.report.findings`), made from the
    numbers :func:`casice.report.findings.numbers_from_summary` reads out of ``summary.json``.
    """
    from .findings import finding_text

    return _sentence("finding", finding_text(topic, numbers), False, topic=topic,
                     numbers=dict(numbers))


def thesis_why(which: str, numbers: Mapping[str, Any]) -> Sentence:
    """Why casice differs from the thesis on one finding ("phugoid": the X_u drag term;
    "short_period": its Level 1 margins), from the thesis-method and attribution numbers."""
    from .findings import phugoid_why, short_period_why

    fn = {"phugoid": phugoid_why, "short_period": short_period_why}.get(which)
    if fn is None:
        raise ValueError(f"unknown difference {which!r}; valid: phugoid, short_period")
    text = fn(**dict(numbers))
    if not text:
        return _sentence("thesis_why", "No numbers explain this difference.", False,
                         which=which, numbers=dict(numbers))
    return _sentence("thesis_why", text + ".", True, which=which, numbers=dict(numbers))


GENERATORS: dict[str, Callable[..., Sentence]] = {
    f.__name__: f for f in (
        agreement, agrees_level_drop, agrees_level_flight, agrees_most_degraded,
        agrees_trim_loss, compare, compare_series, descent_start, drag_caveat, factor_changes,
        grading_basis, level_changes, level_flight_run, most_degraded, phugoid_damping, pockets,
        recovery, speed_range, trend, trim_loss, windows, level_timeline, dominant_channel,
        consensus, encounter, abnormal, uncertainty, weather_map,
        escape_weather, finding, thesis_why, other_path)
}


def verify(sentence: Sentence | Mapping[str, Any],
           data: Mapping[str, Any] | None = None) -> bool:
    """Does the sentence say what its data say?

    Parameters
    ----------
    sentence
        A :class:`Sentence` or its :meth:`~Sentence.to_dict` record (from ``summary.json``).
    data
        The numbers to check it against, as the generator's keyword arguments (default: the
        data the sentence was made from).

    Returns
    -------
    bool
        True if the generator of the sentence's kind, given ``data``, writes the same text.
    """
    if isinstance(sentence, Mapping):
        sentence = Sentence(sentence["text"], sentence["kind"], dict(sentence.get("data", {})))
    gen = GENERATORS.get(sentence.kind)
    if gen is None:
        return False
    try:
        again = gen(**(sentence.data if data is None else data))
    except (TypeError, ValueError, KeyError):
        return False
    return again.text == sentence.text
