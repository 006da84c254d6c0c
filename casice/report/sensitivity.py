"""The answer on the other icing data set: the same aircraft and channels with the other
shipped parameter set (cunningham2012 <-> bragg2000), for the figures and findings that show how
far the headline numbers rest on the icing data.

Computed once per report and kept in :attr:`casice.report.context.ReportContext.cache`; a
failure (an aircraft the other set cannot fly) is recorded as a one-line reason, and the
figures then show the report's set alone.
"""

from __future__ import annotations

from typing import Any

from .context import ReportContext

__all__ = ["OTHER_ICING_MODELS", "other_icing_model", "other_modes", "other_name",
           "other_trim"]

#: The report's icing data set -> the set it is compared with.
OTHER_ICING_MODELS: dict[str, str] = {"cunningham2012": "bragg2000",
                                      "bragg2000": "cunningham2012"}


def other_name(ctx: ReportContext) -> str | None:
    """The other shipped icing data set (None: the report's is a file of its own, or the
    preset ices nothing, so there is nothing to compare)."""
    if ctx.model.icing_preset == "nominal":
        return None
    return OTHER_ICING_MODELS.get(ctx.model.icing_model)


def _cached(ctx: ReportContext, key: str, make: Any) -> Any:
    if key not in ctx.cache:
        try:
            ctx.cache[key] = make()
        except Exception as exc:  # the comparison is optional: say why it is missing
            ctx.cache[key] = None
            ctx.cache[key + ".error"] = f"{type(exc).__name__}: {exc}".splitlines()[0]
    return ctx.cache[key]


def other_icing_model(ctx: ReportContext) -> Any:
    """The report's model rebuilt on the other icing data set (None if there is none)."""
    name = other_name(ctx)
    if name is None:
        return None

    def make() -> Any:
        from ..model.symbolic_model import build_model

        m = ctx.model
        return build_model(m.unbled_aircraft, icing=m.icing_preset,
                           control_icing=m.control_icing, icing_model=name,
                           anti_ice=m.anti_ice)

    return _cached(ctx, "other_icing.model", make)


def other_trim(ctx: ReportContext, step_min: float) -> Any:
    """Level-flight trim vs ice time at the report's condition on the other data set
    (:class:`casice.trimming.envelope.TrimTable`, or None)."""
    m = other_icing_model(ctx)
    if m is None:
        return None

    def make() -> Any:
        from ..trimming.envelope import trim_vs_ice

        h, V = ctx.condition
        return trim_vs_ice(m, h, V, step_min=step_min)

    return _cached(ctx, "other_icing.trim", make)


def other_modes(ctx: ReportContext, step_s: float) -> Any:
    """The whole-exposure modal study (level trim, then the fallback descent) at the report's
    condition on the other data set (:class:`casice.analysis.modes_study.ModalStudy`, or None)."""
    m = other_icing_model(ctx)
    if m is None:
        return None

    def make() -> Any:
        from ..analysis.modes_study import modes_vs_ice

        h, V = ctx.condition
        return modes_vs_ice(m, h, V, step_s=step_s, aircraft_class=ctx.aircraft_class,
                            category=ctx.category)

    return _cached(ctx, "other_icing.modes", make)


def error(ctx: ReportContext) -> str | None:
    """Why the other data set's results are missing (None: they are there or not asked)."""
    for k in ("other_icing.model.error", "other_icing.trim.error", "other_icing.modes.error"):
        if k in ctx.cache:
            return ctx.cache[k]
    return None
