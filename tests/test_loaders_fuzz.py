"""Every data loader fed random mutations of the shipped files (hypothesis, fixed budget).

The contract under test: a loader either returns a usable object or raises its documented
error class (AircraftDataError, IcingDataError, ScenarioError, CriteriaDataError) with a
one-line message naming the file. Any other exception (OverflowError, ZeroDivisionError,
RecursionError, UnicodeDecodeError, KeyError, LinAlgError, ...) fails the test.

Mutations: deleted, renamed and misspelt keys, type swaps, extreme and non-finite numbers,
list truncation, whole-file truncation and random byte edits. Budget: about 1,000 examples in
all, well under a minute on two cores.
"""

from __future__ import annotations

import json
import math
import os
import sys
import warnings
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from tomlwrite import dumps

import casice
from casice.hq.criteria import CriteriaDataError, criteria_path, load_criteria
from casice.model.aircraft import AircraftDataError, load_aircraft
from casice.model.icing import IcingDataError, IcingModel, load_icing_params, resolve_channels
from casice.simulation.scenarios import MAX_STEPS, ScenarioError, ScenarioWarning, load_scenario

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

DATA = Path(casice.__file__).parent / "data"
#: Examples per loader and test (raise it locally for a longer hunt: CASICE_FUZZ_EXAMPLES=3000).
N_EXAMPLES = int(os.environ.get("CASICE_FUZZ_EXAMPLES", "150"))
SETTINGS = settings(max_examples=N_EXAMPLES, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow])

KINDS = {
    "aircraft": (sorted((DATA / "aircraft").glob("*.toml")), load_aircraft, AircraftDataError),
    "icing": (sorted((DATA / "icing").glob("*.toml")), load_icing_params, IcingDataError),
    "scenario": (sorted((DATA / "scenarios").glob("*.toml")), load_scenario, ScenarioError),
    "criteria": ([criteria_path()], load_criteria, CriteriaDataError),
}
PARSED = {k: [tomllib.loads(p.read_text(encoding="utf-8")) for p in v[0]]
          for k, v in KINDS.items()}


def test_writer_round_trips_the_shipped_files():
    for docs in PARSED.values():
        for d in docs:
            assert tomllib.loads(dumps(d)) == d


# --------------------------------------------------------------------------- mutations
EXTREMES = [0, 0.0, -0.0, 1, -1, 2, 1e-310, 5e-324, 1e-300, 1e308, -1e308, 1e200, 10**20,
            -(10**20), 10**400, math.nan, math.inf, -math.inf, 0.5, 1e9, -1e9]
SWAPS = ["", "x", "nan", True, False, [], [1.0], [[1.0]], {}, {"a": 1}, [math.nan, 1.0],
         [math.inf, -math.inf], ["a", "b"]]


def _slots(obj: Any, path: tuple = ()) -> list[tuple]:
    """Paths of every value in a nested dict/list document."""
    out = []
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, list) \
        else ()
    for k, v in items:
        out.append((*path, k))
        out.extend(_slots(v, (*path, k)))
    return out


def _parent(doc: Any, path: tuple) -> Any:
    for k in path[:-1]:
        doc = doc[k]
    return doc


def _misspell(draw: Any, k: str) -> str:
    how = draw(st.sampled_from(["drop", "double", "swap", "case", "suffix"]))
    if not k:
        return "x"
    i = draw(st.integers(0, len(k) - 1))
    if how == "drop":
        return k[:i] + k[i + 1:] or "x"
    if how == "double":
        return k[:i] + k[i] + k[i:]
    if how == "swap" and len(k) > 1:
        j = min(i + 1, len(k) - 1)
        return k[:i] + k[j] + k[i] + k[j + 1:] if i != j else k + "_"
    if how == "case":
        return k.swapcase()
    return k + draw(st.sampled_from(["_", "s", "2", "_old"]))


@st.composite
def mutated(draw: Any, kind: str) -> dict[str, Any]:
    doc = json.loads(json.dumps(draw(st.sampled_from(PARSED[kind]))))  # deep copy
    for _ in range(draw(st.integers(1, 3))):
        slots = _slots(doc)
        if not slots:
            break
        path = draw(st.sampled_from(slots))
        parent, last = _parent(doc, path), path[-1]
        op = draw(st.sampled_from(["delete", "rename", "extreme", "swap", "truncate",
                                   "extreme", "extreme"]))
        value = parent[last]
        if op == "delete":
            del parent[last]
        elif op == "rename" and isinstance(last, str):
            new = _misspell(draw, last)
            parent[new] = parent.pop(last)
        elif op == "truncate" and isinstance(value, (list, str)):
            parent[last] = value[: draw(st.integers(0, max(0, len(value) - 1)))]
        elif op == "swap":
            parent[last] = json.loads(json.dumps(draw(st.sampled_from(SWAPS))))  # a copy
        else:
            parent[last] = draw(st.one_of(st.sampled_from(EXTREMES),
                                          st.floats(allow_nan=True, allow_infinity=True),
                                          st.integers(-(10**6), 10**6)))
    return doc


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One directory for the whole module (hypothesis reruns the test body many times)."""
    return tmp_path_factory.mktemp("fuzz")


def _write(work: Path, kind: str, text: str | bytes) -> Path:
    p = work / f"{kind}.toml"
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, encoding="utf-8")
    return p


def _load(kind: str, path: Path) -> Any:
    """The loader's result or None for its documented error; anything else propagates."""
    _, loader, error = KINDS[kind]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ScenarioWarning)
            return loader(path)
    except error as exc:
        msg = str(exc)
        assert "\n" not in msg, msg
        assert str(path) in msg, msg
        return None


def _usable(kind: str, obj: Any) -> None:
    """What an accepted file guarantees beyond not raising."""
    if kind == "aircraft":
        nums = [obj.mass_kg, *obj.inertia_kgm2, obj.S_m2, obj.c_m, obj.b_m, obj.CLa,
                obj.alpha0_rad, obj.CD0, obj.K_induced, *obj.derivatives.values(),
                *(v for lim in obj.limits.values() for v in lim)]
        assert all(math.isfinite(v) for v in nums)
        assert obj.mass_kg > 0 and obj.K_induced > 0 and obj.CD0 > 0
        ixx, _, izz, ixz = obj.inertia_kgm2
        assert ixx * izz > ixz**2
    elif kind == "icing":
        IcingModel(obj, resolve_channels("all"))  # the stall tables must build
    elif kind == "scenario":
        assert 1 <= obj.n_steps <= MAX_STEPS
        assert abs(obj.n_steps * obj.dt_s - obj.duration_s) <= 1e-9 * obj.duration_s


@pytest.mark.parametrize("kind", list(KINDS))
@SETTINGS
@given(data=st.data())
def test_mutated_files_load_or_raise_the_documented_error(work, kind, data):
    doc = data.draw(mutated(kind))
    obj = _load(kind, _write(work, kind, dumps(doc)))
    if obj is not None:
        _usable(kind, obj)


@pytest.mark.parametrize("kind", list(KINDS))
@settings(max_examples=max(60, N_EXAMPLES // 3), deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_damaged_bytes_load_or_raise_the_documented_error(work, kind, data):
    raw = data.draw(st.sampled_from(KINDS[kind][0])).read_bytes()
    op = data.draw(st.sampled_from(["truncate", "flip", "insert", "random"]))
    if op == "truncate":
        raw = raw[: data.draw(st.integers(0, len(raw)))]
    elif op == "flip":
        for _ in range(data.draw(st.integers(1, 5))):
            i = data.draw(st.integers(0, len(raw) - 1))
            raw = raw[:i] + bytes([data.draw(st.integers(0, 255))]) + raw[i + 1:]
    elif op == "insert":
        i = data.draw(st.integers(0, len(raw)))
        raw = raw[:i] + data.draw(st.binary(min_size=1, max_size=8)) + raw[i:]
    else:
        raw = data.draw(st.binary(max_size=300))
    obj = _load(kind, _write(work, kind, raw))
    if obj is not None:
        _usable(kind, obj)
