"""The glossary: the terms a student meets on the report's first page and in the explorer.

One source for three places: the report's glossary appendix, the explorer's ``/glossary`` page,
and ``docs/glossary.md`` (a test checks that the page carries every entry word for word).
"""

from __future__ import annotations

import html
import re

__all__ = ["GLOSSARY", "glossary_html", "glossary_markdown"]

#: (term, definition) in reading order. Definitions are Markdown inline text.
GLOSSARY: tuple[tuple[str, str], ...] = (
    ("Ice time (t_ice)",
     "Minutes the aircraft has spent accreting ice: the icing model's clock. It grows inside "
     "the icing band and melts outside it, so it is not the flight time t (seconds since the "
     "run started). A run with a *frozen* counter holds t_ice fixed while t advances; the "
     "report writes flight times in s and ice times in min, and says which."),
    ("Icing data end (5 min), effects held",
     "The shipped icing data sets give the icing factors up to 5 min of ice. Beyond it every "
     "effect is held at its 5-min value (`beyond_severe = \"hold\"` in the icing file): a "
     "modelling device, not physics. Results past 5 min change only through the flight path; "
     "the figures shade that range."),
    ("Icing data set",
     "The parameters behind the icing factors: `cunningham2012` (the thesis's model, the "
     "default) or `bragg2000` (the UIUC eta-k model). The headline results depend on the "
     "choice; the report draws both."),
    ("Channels",
     "Groups of derivatives the ice changes: *lift* (lift-curve slope, maximum lift, stall), "
     "*drag* (parasite drag), *moment* (pitch stiffness and damping), *lateral* (the "
     "side-force, roll and yaw derivatives) and *controls* (the control derivatives, the "
     "control-surface icing box). A preset names a set of channels: `all`, `lift+drag`, ...; "
     "`nominal` ices nothing."),
    ("Trim",
     "A steady flight condition (level, climbing or turning) found by IPOPT: the state and "
     "controls at which the nonlinear model's accelerations vanish within the control limits. "
     "Level flight is *lost* at the first ice time with no such trim; the *binding limit* is "
     "the control at its stop (usually the throttle)."),
    ("Fallback (full-throttle descent)",
     "Where level flight no longer exists the modal study keeps a trim to grade by declaring "
     "a fallback: the shallowest steady descent at full throttle and the same speed. It is a "
     "device of the analysis, not what a crew would fly; every fallback point is labelled."),
    ("Band melt rule",
     "The thesis's icing band (200-5000 m by default): inside it the ice time grows at 1 min "
     "per minute, outside it melts at the model's melt rate (1 min per minute) whatever the "
     "air above or below is like. Climbing into colder air above the band therefore melts "
     "ice in the model: a device until the weather model replaces it."),
    ("Mode",
     "A pattern of the linearized motion: the *short period* (fast pitch oscillation), the "
     "*phugoid* (slow speed-altitude exchange), the *Dutch roll* (yaw-roll oscillation), the "
     "*roll* subsidence and the *spiral* (slow bank divergence or convergence). Each has a "
     "natural frequency wn and a damping ratio zeta, or a time constant tau."),
    ("Spiral eigenvalue",
     "The spiral mode's real root lambda_s [1/s], positive when divergent. Its time constant "
     "tau = -1/lambda_s jumps through infinity where the root crosses zero, so the report "
     "gives the eigenvalue, which passes smoothly."),
    ("MIL-F-8785C Level 1/2/3",
     "The US military flying-qualities specification grades each mode: *Level 1* is "
     "clearly adequate for the mission flight phase, *Level 2* adequate with some increase "
     "in pilot workload or degradation of mission effectiveness, *Level 3* controllable "
     "with excessive workload or inadequate effectiveness. A higher number is worse."),
    ("Class II-L",
     "The specification's aircraft class of medium weight, low-to-medium manoeuvrability, "
     "land-based aircraft: a business jet."),
    ("Category B",
     "The flight-phase category of non-terminal phases with gradual manoeuvres and no "
     "precision tracking: climb, cruise, descent. (Category A: rapid manoeuvring or precision "
     "tracking; Category C: take-off, approach, landing.)"),
    ("n/alpha",
     "Load-factor sensitivity [g/rad]: the steady change in normal load factor per radian of "
     "angle of attack, about V L_alpha / g. It sets where the short-period frequency "
     "boundaries lie."),
    ("CAP",
     "Control Anticipation Parameter, wn_sp^2 / (n/alpha) [1/(g s^2)]: how much initial pitch "
     "acceleration the pilot gets per g of steady load factor. MIL-F-8785C 3.2.2.1.1 bounds "
     "it per Level (Category B Level 1: 0.085-3.6)."),
    ("Online modes",
     "Modes of the Jacobian at the simulated state along a run, with no trim: they follow "
     "the flight as it slows or descends, and are graded like the trim-based points."),
    ("X_u (speed damping)",
     "The drag force's change with speed in the small-perturbation equations. Iced drag "
     "makes it larger, which damps the phugoid; a pipeline that freezes X_u at its clean "
     "value sees the phugoid degrade instead."),
    ("Stall margin",
     "The iced stall angle (angle of attack of maximum static lift at the current ice time) "
     "minus the angle of attack flown [deg]."),
)


def _anchor(term: str) -> str:
    return "g-" + re.sub(r"[^a-z0-9]+", "-", term.lower()).strip("-")


def glossary_markdown() -> str:
    """The glossary as Markdown (``**term**: definition`` paragraphs)."""
    return "\n\n".join(f"**{t}.** {d}" for t, d in GLOSSARY) + "\n"


def _inline(text: str) -> str:
    t = html.escape(text)
    t = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", t)
    t = re.sub(r"\*(.+?)\*", r"<em>\1</em>", t)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", t)


def glossary_html() -> str:
    """The glossary as an HTML definition list (for the explorer's page)."""
    items = "".join(f"<dt id='{_anchor(t)}'>{html.escape(t)}</dt><dd>{_inline(d)}</dd>"
                    for t, d in GLOSSARY)
    return f"<dl class='glossary'>{items}</dl>"
