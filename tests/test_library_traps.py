"""Issue 25's library traps: max_exposure's keywords are named; a misspelt keyword is a
one-line error naming the right one (it was a TypeError from inside the trim solver)."""

from __future__ import annotations

import inspect

import pytest

from casice import build_model
from casice.analysis.modes_study import modes_vs_ice
from casice.trimming.api import SOLVE_KEYWORDS, Trimmer, max_exposure


@pytest.fixture(scope="module")
def model():
    return build_model()


def test_max_exposure_names_its_keywords(model):
    sig = inspect.signature(max_exposure)
    for name in ("altitude_m", "speed_m_s", "maneuver", "t_hi", "tol_min"):
        assert name in sig.parameters, name
    doc = max_exposure.__doc__
    for name in SOLVE_KEYWORDS:
        assert name in doc, name
    # every keyword it forwards is one Trimmer.solve takes
    assert set(SOLVE_KEYWORDS) <= set(inspect.signature(Trimmer.solve).parameters)
    # positional use as documented: the default study's loss of level flight
    exp = max_exposure(model, 4450.0, 125.0, "level", tol_min=0.01)
    assert exp.binding == "throttle" and 3.0 < exp.t_max_min < 3.3


@pytest.mark.parametrize("call, kwargs, right", [
    (modes_vs_ice, {"ice_times": [0.0, 1.0]}, "ice_times_min"),
    (modes_vs_ice, {"gama_deg": -1.0}, "gamma_deg"),
    (max_exposure, {"altitude": 4450.0}, "altitude_m"),
    (max_exposure, {"speed": 125.0}, "speed_m_s"),
])
def test_misspelt_keyword_is_one_line_naming_the_right_one(model, call, kwargs, right):
    with pytest.raises(TypeError) as exc:
        call(model, **kwargs)
    msg = str(exc.value)
    assert "\n" not in msg and f"did you mean {right!r}" in msg, msg
    assert f"{call.__name__}() got an unexpected keyword {next(iter(kwargs))!r}" in msg
