"""A saved trim map is read back only when it holds together (issue 22, item 3).

:meth:`TrimGrid.load` checks the sidecar's schema, every array's dtype and shape against the
dims, the coordinates, the ``complete`` flag and the counts against the arrays; every failure
is one :class:`TrimGridError` naming the file and the field. The named cases are the ones a
probe found loading silently or with a raw exception; the property-based tests (hypothesis,
fixed budget) damage a saved map field-wise (the sidecar's keys, the arrays) and byte-wise
(flips and truncation of either file): the result is a map whose invariants hold, or a
TrimGridError, never another exception.
"""

from __future__ import annotations

import io
import json
import shutil
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from casice.trimming.api import Trimmer
from casice.trimming.grid import TrimGrid, TrimGridError, trim_grid

SETTINGS = settings(max_examples=150, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])


@pytest.fixture(scope="module")
def saved(citation, tmp_path_factory):
    """A 3 x 2 map (3 points trimmed, 3 beyond the throttle), saved once."""
    g = trim_grid(Trimmer(citation), {"t_ice_min": [0.0, 3.0, 5.0],
                                      "speed_m_s": [110.0, 200.0]})
    d = tmp_path_factory.mktemp("map")
    g.save(d / "map")
    return d, g


@pytest.fixture
def work(saved, tmp_path):
    d = tmp_path / "w"
    shutil.copytree(saved[0], d)
    return d


def _meta(d: Path) -> dict:
    return json.loads((d / "map.json").read_text())


def _write_meta(d: Path, meta: dict) -> None:
    (d / "map.json").write_text(json.dumps(meta))


def _arrays(d: Path) -> dict[str, np.ndarray]:
    with np.load(d / "map.npz") as z:
        return {k: z[k] for k in z.files}


def _write_arrays(d: Path, arrays: dict) -> None:
    np.savez_compressed(d / "map.npz", **arrays)


def _error(d: Path) -> TrimGridError:
    with pytest.raises(TrimGridError) as exc:
        TrimGrid.load(d / "map")
    assert "\n" not in str(exc.value)
    return exc.value


def test_saved_map_round_trips_with_its_counts(saved, work):
    g = TrimGrid.load(work / "map")
    assert g.dims == ("t_ice_min", "speed_m_s") and g.shape == (3, 2) and g.complete
    assert _meta(work)["counts"] == {"solved": 6, "trimmed": 3, "feasible": 3, "fallback": 0}
    np.testing.assert_array_equal(g["x"], saved[1]["x"])


def test_swapped_dims_are_refused(work):
    m = _meta(work)
    m["dims"] = m["dims"][::-1]
    _write_meta(work, m)
    e = _error(work)
    assert e.field == "shape" and str(work / "map.json") in str(e)
    m["shape"] = m["shape"][::-1]  # consistent sidecar, arrays of the other order
    _write_meta(work, m)
    e = _error(work)
    assert e.field == "solved" and "expected (2, 3)" in str(e) and e.path.name == "map.npz"


def test_all_nan_states_are_not_reported_trimmed(work):
    a = _arrays(work)
    a["x"] = np.full_like(a["x"], np.nan)
    a["u"] = np.full_like(a["u"], np.nan)
    _write_arrays(work, a)
    e = _error(work)
    assert e.field == "x" and "3 trimmed points have non-finite" in str(e)


@pytest.mark.parametrize("value", ["no", "yes", 1, 0, None, [True]])
def test_complete_must_be_a_boolean(work, value):
    m = _meta(work)
    m["complete"] = value
    _write_meta(work, m)
    e = _error(work)
    assert e.field == "complete" and "true or false" in str(e)


def test_counts_must_be_the_arrays(work):
    m = _meta(work)
    m["counts"]["trimmed"] = 6
    _write_meta(work, m)
    assert _error(work).field == "counts.trimmed"


@pytest.mark.parametrize("damage, field", [
    (lambda d: (d / "map.npz").write_bytes(b""), "file"),
    (lambda d: (d / "map.npz").write_bytes((d / "map.npz").read_bytes()[:300]), "file"),
    (lambda d: (d / "map.json").write_text('{"format": "casice-trim-grid"'), "file"),
    (lambda d: (d / "map.json").write_text("[]"), "file"),
    (lambda d: (d / "map.json").write_bytes(b"\xff\xfe{}"), "file"),
    (lambda d: (d / "map.npz").unlink(), "file"),
    (lambda d: _write_meta(d, {k: v for k, v in _meta(d).items() if k != "coords"}), "coords"),
    (lambda d: _write_meta(d, {**_meta(d), "dims": "t_ice_min"}), "dims"),
    (lambda d: _write_meta(d, {**_meta(d), "version": 2}), "version"),
    (lambda d: _write_meta(d, {**_meta(d), "seconds": "fast"}), "seconds"),
    (lambda d: _write_meta(d, {**_meta(d), "condition": None}), "condition"),
    (lambda d: _write_meta(d, {**_meta(d), "coords": {"t_ice_min": [0, 3, 3],
                                                      "speed_m_s": [110, 200]}}),
     "coords.t_ice_min"),
    (lambda d: _write_meta(d, {**_meta(d), "coords": {"t_ice_min": [0, 3, 5],
                                                      "speed_m_s": [110, -200]}}),
     "coords.speed_m_s"),
    (lambda d: _write_meta(d, {**_meta(d), "coords": {"t_ice_min": [0, 3, 6],
                                                      "speed_m_s": [110, 200]}}),
     "coord_t_ice_min"),
    (lambda d: _write_arrays(d, {**_arrays(d), "solved": np.ones((3, 2))}), "solved"),
    (lambda d: _write_arrays(d, {**_arrays(d), "binding": np.zeros((3, 2))}), "binding"),
    (lambda d: _write_arrays(d, {k: v for k, v in _arrays(d).items() if k != "u"}), "u"),
    (lambda d: _write_arrays(d, {**_arrays(d), "extra": np.zeros(3)}), "extra"),
    (lambda d: _write_arrays(d, {**_arrays(d), "trimmed": np.ones((3, 2), bool)}), "trimmed"),
])
def test_damaged_maps_name_the_file_and_field(work, damage, field):
    damage(work)
    e = _error(work)
    assert e.field == field, str(e)
    assert str(e.path) in str(e) and e.path.parent == work


def test_a_zip_bomb_member_is_not_unpacked(work):
    a = _arrays(work)
    buf = io.BytesIO()
    np.save(buf, np.zeros((3, 2, 12)))
    big = buf.getvalue()[:128] + b"\x00" * (64 << 20)  # claims 64 MB for a 576-byte array
    with zipfile.ZipFile(work / "map.npz", "w", zipfile.ZIP_DEFLATED) as z:
        for k, v in a.items():
            b = io.BytesIO()
            np.save(b, v)
            z.writestr(f"{k}.npy", big if k == "x" else b.getvalue())
    e = _error(work)
    assert e.field == "x" and "unpacks to" in str(e)


def _invariants(g: TrimGrid) -> None:
    """What a loaded map promises: its arrays have the dims' shape and hold together."""
    assert g.shape == tuple(len(g.coords[d]) for d in g.dims)
    assert isinstance(g.complete, bool)
    t = g["trimmed"]
    assert t.shape == g.shape and t.dtype == bool
    assert np.array_equal(t, g["feasible"] | g["fallback"])
    assert np.isfinite(g["x"][t]).all() and not np.isfinite(g["x"][~t]).any()
    assert not g.complete or g["solved"].all()


JSON_VALUES = st.one_of(st.none(), st.booleans(), st.integers(-(10**400), 10**400),
                        st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
                        st.lists(st.integers(-5, 300), max_size=4),
                        st.dictionaries(st.text(max_size=4), st.integers(), max_size=2))


def _paths(obj, prefix=()):
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _paths(v, (*prefix, i))


@SETTINGS
@given(data=st.data())
def test_field_damage_gives_a_valid_map_or_a_trim_grid_error(saved, tmp_path, data):
    d = tmp_path / "f"
    shutil.rmtree(d, ignore_errors=True)
    shutil.copytree(saved[0], d)
    meta = _meta(d)
    arrays = _arrays(d)
    for _ in range(data.draw(st.integers(1, 3))):
        if data.draw(st.booleans()):  # a sidecar field
            paths = [p for p in _paths(meta) if p]
            p = data.draw(st.sampled_from(paths))
            parent = meta
            for k in p[:-1]:
                parent = parent[k]
            if data.draw(st.booleans()):
                del parent[p[-1]]
            else:
                parent[p[-1]] = data.draw(JSON_VALUES)
        else:  # an array
            k = data.draw(st.sampled_from(sorted(arrays)))
            op = data.draw(st.sampled_from(["drop", "nan", "dtype", "shape", "flip"]))
            a = arrays[k]
            if op == "drop":
                del arrays[k]
            elif op == "nan" and a.dtype.kind == "f":
                arrays[k] = np.full_like(a, np.nan)
            elif op == "dtype":
                to = data.draw(st.sampled_from(["f4", "i8", "U3", "?"]))
                with np.errstate(invalid="ignore"), warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    try:
                        arrays[k] = a.astype(to)
                    except ValueError:  # text that is not a number: another damage
                        arrays[k] = np.zeros(a.shape, to)
            elif op == "shape":
                arrays[k] = a.reshape(-1)
            elif op == "flip" and a.dtype.kind == "b":
                arrays[k] = ~a
    try:
        text = json.dumps(meta)
    except ValueError:
        return
    (d / "map.json").write_text(text)
    _write_arrays(d, arrays)
    try:
        g = TrimGrid.load(d / "map")
    except TrimGridError as exc:
        assert "\n" not in str(exc) and str(exc.path) in str(exc)
        return
    _invariants(g)


@SETTINGS
@given(data=st.data())
def test_byte_damage_gives_a_valid_map_or_a_trim_grid_error(saved, tmp_path, data):
    d = tmp_path / "b"
    shutil.rmtree(d, ignore_errors=True)
    shutil.copytree(saved[0], d)
    p = d / data.draw(st.sampled_from(["map.npz", "map.json"]))
    b = bytearray(p.read_bytes())
    if data.draw(st.booleans()):
        b = b[: data.draw(st.integers(0, len(b) - 1))]
    else:
        for _ in range(data.draw(st.integers(1, 16))):
            b[data.draw(st.integers(0, len(b) - 1))] ^= data.draw(st.integers(1, 255))
    p.write_bytes(bytes(b))
    try:
        g = TrimGrid.load(d / "map")
    except TrimGridError as exc:
        assert "\n" not in str(exc) and str(exc.path) in str(exc)
        return
    _invariants(g)
