"""The report's stages, in order: each computes a typed result, then writes its section.

A stage module has ``compute(ctx) -> result``, ``write(ctx, result, section)`` and
``summary(ctx, result) -> dict`` (its entries in ``summary.json``); :data:`STAGES` lists them
with their keys and titles. Later stages read earlier results from ``ctx.results``.
"""

from __future__ import annotations

from ..context import Stage
from . import (
    abnormal,
    aircraft,
    attribution,
    comparison,
    derivatives,
    encounter,
    exposure,
    modes,
    scenarios,
    textbook,
    thesis_method,
    trim,
    uncertainty,
    weather,
)

__all__ = ["STAGES", "abnormal", "aircraft", "attribution", "comparison", "derivatives",
           "encounter", "exposure", "modes", "scenarios", "textbook", "thesis_method", "trim",
           "uncertainty", "weather"]


def _stage(key: str, title: str, mod: object) -> Stage:
    return Stage(key, title, mod.compute, mod.write, mod.summary)  # type: ignore[attr-defined]


STAGES: list[Stage] = [
    _stage("aircraft", "1. The aircraft and the icing model", aircraft),
    _stage("derivatives", "2. Derivative verification", derivatives),
    _stage("trim", "3. Trim vs ice time and the loss of level flight", trim),
    _stage("modes", "4. Modes and handling qualities vs ice time", modes),
    _stage("scenarios", "5. Flight scenarios", scenarios),
    _stage("exposure", "6. Modes over the whole exposure", exposure),
    _stage("textbook", "7. Nominal modes vs textbooks", textbook),
    _stage("thesis_method", "8. The thesis's method beside the exact one", thesis_method),
    _stage("attribution", "9. Which icing channel moves which mode", attribution),
    _stage("comparison", "10. Comparison with the thesis", comparison),
    _stage("uncertainty", "11. What the answer is worth: uncertain icing factors", uncertainty),
    _stage("encounter", "12. During the encounter: live margins, protection and the escape",
           encounter),
    _stage("abnormal", "13. Abnormal conditions in icing: turbulence and failures", abnormal),
    _stage("weather", "14. Ice from the weather", weather),
]
