"""casice.io.fileio: atomic writes with ordinary file modes, CSV and JSON-ready values."""

from __future__ import annotations

import csv
import json
import math
import os
import stat

import numpy as np
import pytest

from casice.io.fileio import (
    atomic_write_bytes,
    atomic_write_text,
    csv_text,
    json_ready,
    write_csv,
    write_json,
)


@pytest.fixture
def umask022():
    old = os.umask(0o022)
    try:
        yield
    finally:
        os.umask(old)


def _mode(p) -> int:
    return stat.S_IMODE(p.stat().st_mode)


def test_atomic_writes_get_the_mode_of_an_ordinary_file(tmp_path, umask022):
    atomic_write_text(tmp_path / "a" / "b.txt", "hello\n")
    atomic_write_bytes(tmp_path / "c.bin", b"\x00\x01")
    assert (tmp_path / "a" / "b.txt").read_text() == "hello\n"
    assert (tmp_path / "c.bin").read_bytes() == b"\x00\x01"
    assert _mode(tmp_path / "a" / "b.txt") == _mode(tmp_path / "c.bin") == 0o644
    os.umask(0o077)
    atomic_write_text(tmp_path / "private.txt", "x")
    assert _mode(tmp_path / "private.txt") == 0o600


def test_atomic_write_replaces_and_leaves_no_temporary_file(tmp_path):
    p = tmp_path / "f.txt"
    atomic_write_text(p, "old")
    atomic_write_text(p, "new")
    assert p.read_text() == "new"
    assert [q.name for q in tmp_path.iterdir()] == ["f.txt"]


def test_failed_write_keeps_the_old_file(tmp_path, monkeypatch):
    p = tmp_path / "f.txt"
    atomic_write_text(p, "old")

    def boom(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_text(p, "new")
    assert p.read_text() == "old"
    assert [q.name for q in tmp_path.iterdir()] == ["f.txt"]


def test_csv_full_precision_blanks_and_lists(tmp_path):
    rows = [{"a": 0.1 + 0.2, "b": None, "c": [1.0, 2.5]}, {"a": math.nan, "c": "x"}]
    text = csv_text(rows)
    assert text.splitlines()[0] == "a,b,c"
    got = list(csv.DictReader(text.splitlines()))
    assert float(got[0]["a"]) == 0.1 + 0.2 and got[0]["b"] == "" and got[0]["c"] == "1.0;2.5"
    assert got[1]["a"] == "" and got[1]["b"] == ""
    p = write_csv(tmp_path / "t.csv", rows, ["c", "a"])
    assert p.read_text().splitlines()[0] == "c,a"


def test_json_ready(tmp_path):
    obj = {1: (np.float64(2.0), math.inf), "n": np.int64(3), "arr": np.array([1.0, np.nan])}
    assert json_ready(obj) == {"1": [2.0, None], "n": 3, "arr": [1.0, None]}
    p = write_json(tmp_path / "s.json", obj)
    assert json.loads(p.read_text())["arr"] == [1.0, None]
