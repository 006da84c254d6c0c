"""Ice protection: anti-ice bleed, pneumatic de-ice boots and the ice detector.

- **Anti-ice** (``on``/``off``/``auto``): with it on, the protected surfaces grow no ice (the
  counter's growth is zero; melting and sublimation go on) and the engine bleed multiplies the
  available thrust by ``1 - b`` (:func:`bled_aircraft`; ``b`` is the aircraft's
  ``[ice] anti_ice_bleed``, default 0.03: JSBSim's FGTurbine multiplies thrust by ``1 - bleed``
  and its engine/BR710.xml ships ``<bleed>0.03</bleed>``, an Aero-Matic default; no
  business-jet flight-manual figure was found). ``auto`` turns it on when the detector trips.
- **The ice detector** trips on accreted ice: the stagnation-line ice the counter stands for
  (1.27 mm per minute of ice time) reaching ``detector_mm`` (default 0.5 mm, the order of a
  vibrating-probe detector's trip thickness; a labelled assumption). It latches.
- **Pneumatic boots** (NACA TN-3564): every ``period_s`` (1-2 min typical; about 1 min gives
  the least cycle-averaged drag) the boots inflate and the counter drops to ``residual``
  times its value (the residual ice that stays from cycle to cycle: TN-3564 measured it to
  raise section drag 7-37 %); between inflations the ice grows again (inter-cycle ice). A
  failed boot never sheds. The UIUC FDM resets eta to 0 at each cycle; casice keeps a
  residual.

All of it acts on the thesis's single ice counter (the whole aircraft): per-surface ice is
not modelled (see docs/weather.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import casadi as ca

from .aircraft import Aircraft

__all__ = [
    "ANTI_ICE_MODES",
    "BootSpec",
    "ProtectionSpec",
    "bled_aircraft",
    "boot_shed",
    "boot_times_s",
]

#: Anti-ice modes.
ANTI_ICE_MODES: tuple[str, ...] = ("off", "on", "auto")


def bled_aircraft(ac: Aircraft, bleed: float | None = None) -> Aircraft:
    """The aircraft with its engines' available thrust multiplied by ``1 - bleed``.

    Parameters
    ----------
    ac : Aircraft
        The aircraft.
    bleed : float, optional
        Bleed fraction [-] in [0, 1); default the aircraft's ``anti_ice_bleed``.
    """
    b = ac.anti_ice_bleed if bleed is None else float(bleed)
    if not 0.0 <= b < 1.0:
        raise ValueError(f"anti-ice bleed must be in [0, 1), got {b:g}")
    engines = tuple(replace(e, thrust_sl_static_N=e.thrust_sl_static_N * (1.0 - b))
                    for e in ac.engines)
    return replace(ac, engines=engines)


@dataclass(frozen=True)
class BootSpec:
    """Pneumatic de-ice boots (scenario ``[ice_protection]``).

    Attributes
    ----------
    period_s : float
        Time between inflations [s] (60-120 typical).
    residual : float
        Fraction of the ice left after each inflation [-].
    failed : bool
        An inoperative boot: never sheds.
    first_s : float
        Time of the first inflation [s] (default: one period).
    """

    period_s: float = 60.0
    residual: float = 0.2
    failed: bool = False
    first_s: float | None = None


@dataclass(frozen=True)
class ProtectionSpec:
    """Anti-ice mode, detector threshold and boots of a scenario."""

    anti_ice: str = "off"
    detector_mm: float = 0.5
    boots: BootSpec | None = None


def boot_times_s(spec: BootSpec, duration_s: float) -> list[float]:
    """Inflation times [s] within ``duration_s`` (none for a failed boot)."""
    if spec.failed:
        return []
    t0 = spec.period_s if spec.first_s is None else spec.first_s
    n = int(math.floor((duration_s - t0) / spec.period_s + 1e-9)) + 1 if duration_s >= t0 else 0
    return [t0 + i * spec.period_s for i in range(max(n, 0))]


def boot_shed(spec: BootSpec, t_s: Any, dt_s: float, t_ice: Any) -> Any:
    """The counter after a step that ends at ``t_s + dt_s`` [s]: shed at an inflation.

    CasADi: ``residual * t_ice`` if an inflation time falls in ``(t_s, t_s + dt_s]``, else
    ``t_ice`` (a failed boot: always ``t_ice``).
    """
    if spec.failed:
        return t_ice
    t0 = spec.period_s if spec.first_s is None else spec.first_s
    P = spec.period_s
    # number of inflations up to a time (0 before the first)
    def count(t: Any) -> Any:
        return ca.if_else(t >= t0 - 1e-9, ca.floor((t - t0) / P + 1e-9) + 1, 0)

    fired = count(t_s + dt_s) > count(t_s)
    return ca.if_else(fired, spec.residual * t_ice, t_ice)
