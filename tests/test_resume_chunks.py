"""Resumed sweeps trust only chunks they can verify (issue 22, item 1).

Every chunk file carries the sweep's fingerprint (kernel, model spec, item list, chunk size),
its own index range, its row count and a checksum of its arrays. On ``--resume`` a chunk that
fails any check is recomputed with one line naming the file; a damaged manifest is refused in
one line naming the file. The property-based test damages random chunks of a finished run in
random ways: resuming never returns a result that differs from the clean run's.

The sweeps here use the Ishigami kernel (microseconds per item) serially, so that hundreds of
resumes run in seconds; the CLI tests run ``casice sweep`` and ``casice uq`` on small grids.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from casice.analysis.distributed import (
    CHUNK_FORMAT,
    DistributedError,
    ModelSpec,
    ModesGridKernel,
    modes_grid_items,
    run_sweep,
)
from casice.analysis.uq import IshigamiKernel

KERNEL = IshigamiKernel()
N, CHUNK = 60, 10
N_CHUNKS = N // CHUNK


def _items(seed: int) -> list[tuple[float, float, float]]:
    rng = np.random.default_rng(seed)
    return [tuple(r) for r in rng.uniform(-np.pi, np.pi, (N, 3))]


ITEMS = _items(1)
OTHER = _items(2)  # another sweep: the same kernel and chunk size on other items


def _run(d: Path, items=ITEMS, resume: bool = False, notes: list | None = None):
    return run_sweep(KERNEL, items, workers=0, chunk_size=CHUNK, out_dir=d, resume=resume,
                     progress=False, on_notice=(notes.append if notes is not None else None))


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """A finished run and a finished run of another sweep (the source of foreign chunks)."""
    base = tmp_path_factory.mktemp("clean")
    r = _run(base / "run")
    _run(base / "other", OTHER)
    return base, r.data["scalars"]


def _copy(clean, tmp_path: Path) -> Path:
    base, _ = clean
    d = tmp_path / "run"
    shutil.rmtree(d, ignore_errors=True)
    shutil.copytree(base / "run", d)
    return d


def test_every_chunk_carries_its_fingerprint_rows_and_checksum(clean):
    base, _ = clean
    with np.load(base / "run" / "chunk-000002.npz") as z:
        meta = json.loads(str(z["__casice_chunk__"][()]))
        assert z["scalars"].shape == (CHUNK, 1)
    man = json.loads((base / "run" / "manifest.json").read_text())
    assert meta["format"] == CHUNK_FORMAT and meta["sweep"] == man["fingerprint"]
    assert (meta["chunk"], meta["start"], meta["stop"], meta["rows"]) == (2, 20, 30, CHUNK)
    assert len(meta["arrays_sha256"]) == 64 and len(meta["items_sha256"]) == 64


def test_clean_resume_verifies_every_chunk(clean, tmp_path):
    d = _copy(clean, tmp_path)
    notes: list[str] = []
    r = _run(d, resume=True, notes=notes)
    assert (r.resumed_chunks, r.recomputed_chunks, r.computed_chunks) == (N_CHUNKS, 0, 0)
    assert notes == [] and f"{N_CHUNKS} verified, 0 recomputed, 0 computed" in r.summary()
    np.testing.assert_array_equal(r.data["scalars"], clean[1])


def _damage_foreign(d: Path, base: Path, j: int) -> None:
    shutil.copy(base / "other" / f"chunk-{j:06d}.npz", d / f"chunk-{j:06d}.npz")


def _damage_short(d: Path, base: Path, j: int) -> None:
    """Fewer rows than the range, written as an older casice wrote chunks (no metadata)."""
    np.savez(d / f"chunk-{j:06d}.npz", scalars=np.zeros((CHUNK - 3, 1)))


def _damage_nan(d: Path, base: Path, j: int) -> None:
    np.savez(d / f"chunk-{j:06d}.npz", scalars=np.full((CHUNK, 1), np.nan))


def _damage_forged(d: Path, base: Path, j: int) -> None:
    """The right metadata on altered numbers."""
    p = d / f"chunk-{j:06d}.npz"
    try:
        with np.load(p) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception:  # noqa: BLE001 - already damaged past reading: nothing to forge
        return
    if "scalars" not in arrays:
        return
    arrays["scalars"] = arrays["scalars"] + 1.0
    np.savez(p, **arrays)


def _damage_truncated(d: Path, base: Path, j: int) -> None:
    p = d / f"chunk-{j:06d}.npz"
    if p.exists():
        p.write_bytes(p.read_bytes()[:200])


def _damage_empty(d: Path, base: Path, j: int) -> None:
    (d / f"chunk-{j:06d}.npz").write_bytes(b"")


def _damage_foreign_format(d: Path, base: Path, j: int) -> None:
    (d / f"chunk-{j:06d}.npz").write_text("time,value\n0,1\n")


def _damage_npy(d: Path, base: Path, j: int) -> None:
    with open(d / f"chunk-{j:06d}.npz", "wb") as f:
        np.save(f, np.zeros((CHUNK, 1)))


def _damage_swapped(d: Path, base: Path, j: int) -> None:
    shutil.copy(base / "run" / f"chunk-{(j + 1) % N_CHUNKS:06d}.npz", d / f"chunk-{j:06d}.npz")


DAMAGES = {
    "foreign": (_damage_foreign, "belongs to another sweep"),
    "short": (_damage_short, "carries no chunk fingerprint"),
    "nan": (_damage_nan, "carries no chunk fingerprint"),
    "forged": (_damage_forged, "checksum"),
    "truncated": (_damage_truncated, "not a readable .npz archive"),
    "empty": (_damage_empty, "is empty"),
    "foreign_format": (_damage_foreign_format, "not a readable .npz archive"),
    "npy": (_damage_npy, "not a chunk file"),
    "swapped": (_damage_swapped, "not chunk 3"),
}


@pytest.mark.parametrize("kind", sorted(DAMAGES))
def test_a_bad_chunk_is_recomputed_with_one_line_naming_it(clean, tmp_path, kind):
    d = _copy(clean, tmp_path)
    damage, why = DAMAGES[kind]
    damage(d, clean[0], 3)
    notes: list[str] = []
    r = _run(d, resume=True, notes=notes)
    assert len(notes) == 1 and "\n" not in notes[0]
    assert str(d / "chunk-000003.npz") in notes[0] and why in notes[0]
    assert notes[0].endswith("recomputing it")
    assert (r.resumed_chunks, r.recomputed_chunks) == (N_CHUNKS - 1, 1)
    assert f"{N_CHUNKS - 1} verified, 1 recomputed, 0 computed" in r.summary()
    np.testing.assert_array_equal(r.data["scalars"], clean[1])
    # the recomputed chunk was written again, with its fingerprint: the next resume trusts it
    notes.clear()
    assert _run(d, resume=True, notes=notes).recomputed_chunks == 0 and notes == []


@pytest.mark.parametrize("text", [b"", b'{"fingerprint": ', b"[1, 2]", b'{"n_chunks": 6}',
                                  b"\xff\xfe\x00garbage", b'{"fingerprint": 7}'])
def test_a_damaged_manifest_is_one_line_naming_it(clean, tmp_path, text):
    d = _copy(clean, tmp_path)
    (d / "manifest.json").write_bytes(text)
    with pytest.raises(DistributedError) as exc:
        _run(d, resume=True)
    msg = str(exc.value)
    assert "\n" not in msg and str(d / "manifest.json") in msg and "manifest" in msg


OPS = ("foreign", "short", "nan", "forged", "truncated", "empty", "foreign_format", "npy",
       "swapped", "delete", "flip", "manifest")


@settings(max_examples=120, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=st.data())
def test_random_damage_never_gives_another_result(clean, tmp_path, data):
    """Property: after any damage to any chunks (and sometimes the manifest), a resume either
    refuses with a DistributedError or returns exactly the clean run's numbers."""
    d = _copy(clean, tmp_path)
    chunks = data.draw(st.lists(st.integers(0, N_CHUNKS - 1), min_size=1, max_size=4))
    for j in chunks:
        op = data.draw(st.sampled_from(OPS))
        p = d / f"chunk-{j:06d}.npz"
        if op == "delete":
            p.unlink(missing_ok=True)
        elif op == "flip":
            if p.exists() and p.stat().st_size:
                b = bytearray(p.read_bytes())
                for _ in range(data.draw(st.integers(1, 8))):
                    i = data.draw(st.integers(0, len(b) - 1))
                    b[i] ^= data.draw(st.integers(1, 255))
                p.write_bytes(bytes(b))
        elif op == "manifest":
            m = d / "manifest.json"
            raw = m.read_bytes()
            m.write_bytes(raw[: data.draw(st.integers(0, len(raw) - 1))])
        else:
            DAMAGES[op][0](d, clean[0], j)
    try:
        r = _run(d, resume=True, notes=[])
    except DistributedError as exc:
        assert "\n" not in str(exc)
        return
    np.testing.assert_array_equal(r.data["scalars"], clean[1])


def test_grid_kernel_rejects_rows_not_of_its_items(citation):
    """The modes-grid kernel's own check: a stored row's ice time, speed and altitude are its
    item's (a table is written under those labels)."""
    items = modes_grid_items([0.0, 1.0], [125.0], [4450.0])
    k = ModesGridKernel(ModelSpec.from_model(citation))
    g = np.full((2, 21), np.nan)
    g[:, :3] = items
    assert k.check_chunk(items, {"grid": g}) is None
    g[1, 0] = 7.0
    assert "not its items" in k.check_chunk(items, {"grid": g})
    assert "shape" in k.check_chunk(items, {"grid": g[:1]})


def _sweep(out: Path, *extra: str) -> int:
    from casice.cli import main

    return main(["sweep", "--ice-times", "0:2:1", "--speeds", "125", "--altitudes", "4450",
                 "--workers", "0", "--chunk-size", "1", "--quiet", "--out", str(out), *extra])


def test_cli_sweep_recomputes_a_chunk_of_another_sweep(tmp_path, capsys):
    pytest.importorskip("dask.distributed")
    a, b = tmp_path / "a", tmp_path / "b"
    assert _sweep(a) == 0
    from casice.cli import main

    assert main(["sweep", "--ice-times", "5:7:1", "--speeds", "125", "--altitudes", "4450",
                 "--workers", "0", "--chunk-size", "1", "--quiet", "--out", str(b)]) == 0
    clean = (a / "sweep.csv").read_text()
    capsys.readouterr()
    shutil.copy(b / "chunks" / "chunk-000001.npz", a / "chunks" / "chunk-000001.npz")
    (a / "chunks" / "chunk-000002.npz").write_bytes(b"PK\x03\x04")
    assert _sweep(a, "--resume") == 0
    err = capsys.readouterr().err.splitlines()
    assert any(str(a / "chunks" / "chunk-000001.npz") in e and "another sweep" in e
               for e in err)
    assert any(str(a / "chunks" / "chunk-000002.npz") in e and "not a readable" in e
               for e in err)
    assert "1 verified, 2 recomputed, 0 computed" in err[-1]
    assert (a / "sweep.csv").read_text() == clean  # the right ice times under the labels
    (a / "chunks" / "manifest.json").write_text("{")
    assert _sweep(a, "--resume") == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "manifest.json: damaged manifest" in err


def test_cli_uq_recomputes_a_damaged_chunk(tmp_path, capsys):
    pytest.importorskip("dask.distributed")
    from casice.cli import main

    out = tmp_path / "uq"
    args = ["uq", "--n", "8", "--workers", "0", "--chunk-size", "4", "--quiet", "--no-plots",
            "--out", str(out)]
    assert main(args) == 0
    clean = (out / "uq_samples.csv").read_text()
    capsys.readouterr()
    bad = out / "chunks" / "mc" / "chunk-000001.npz"
    np.savez(bad, scalars=np.full((4, 5), np.nan), grid=np.full((4, 21, 12), np.nan))
    assert main([*args, "--resume"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert any(str(bad) in e and "recomputing it" in e for e in err)
    assert "recomputed" in err[-1] and "1 recomputed" in err[-1]
    assert (out / "uq_samples.csv").read_text() == clean
