"""Distributed sweeps on a real two-process Dask LocalCluster: same numbers as serial, resume,
a killed worker, an unreachable scheduler, and running without Dask."""

from __future__ import annotations

import os
import signal
import sys
import time
from dataclasses import dataclass

import numpy as np
import pytest

pytestmark = pytest.mark.dist
dd = pytest.importorskip("dask.distributed",
                         reason="needs the dist extra: pip install 'casice[dist]'")

from casice.analysis.distributed import (  # noqa: E402
    DIST_HINT,
    DistributedError,
    ModelSpec,
    ModesGridKernel,
    chunk_size_for,
    modes_grid_items,
    require_dask,
    run_sweep,
)
from casice.analysis.uq import UQKernel, load_uq_config  # noqa: E402

N_POINTS = 200


class Interrupt(Exception):
    """Stands for a run stopped part way (Ctrl-C, a lost login, a batch time limit)."""


@pytest.fixture(scope="module")
def kernel():
    cfg = load_uq_config()
    return UQKernel(ModelSpec(), cfg.names, cfg.ice_times_min, cfg.sobol_times_min, full=False)


@pytest.fixture(scope="module")
def items():
    cfg = load_uq_config()
    rng = np.random.default_rng(12)
    U = rng.random((N_POINTS, len(cfg.parameters)))
    X = np.column_stack([p.ppf(U[:, j]) for j, p in enumerate(cfg.parameters)])
    return [tuple(r) for r in X]


@pytest.fixture(scope="module")
def serial(kernel, items):
    return run_sweep(kernel, items, workers=0, chunk_size=10, progress=False)


@pytest.fixture(scope="module")
def client(kernel, items):
    import logging

    cluster = dd.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                              dashboard_address=":0", silence_logs=logging.ERROR)
    c = dd.Client(cluster)
    run_sweep(kernel, items[:4], scheduler=c, chunk_size=2, progress=False)  # warm both
    yield c
    c.close()
    cluster.close()


def test_chunks_last_at_least_half_a_second():
    assert chunk_size_for(0.018, 10_000) * 0.018 >= 0.5
    assert chunk_size_for(2.0, 10) == 1
    assert chunk_size_for(1e-4, 30) == 30


def test_same_numbers_as_serial(client, kernel, items, serial, tmp_path):
    assert serial.n_items == N_POINTS and serial.data["scalars"].shape == (N_POINTS, 5)
    assert np.isfinite(serial.data["scalars"]).all()
    r = run_sweep(kernel, items, scheduler=client, chunk_size=10, out_dir=tmp_path / "run",
                  progress=False)
    assert r.workers == 2 and r.n_chunks == 20
    np.testing.assert_array_equal(r.data["scalars"], serial.data["scalars"])
    assert len(list((tmp_path / "run").glob("chunk-*.npz"))) == 20


def test_interrupted_run_resumes(client, kernel, items, serial, tmp_path):
    d = tmp_path / "run"

    def stop(done, total):
        if done >= 5:
            raise Interrupt

    with pytest.raises(Interrupt):
        run_sweep(kernel, items, scheduler=client, chunk_size=10, out_dir=d, progress=False,
                  on_chunk=stop)
    kept = len(list(d.glob("chunk-*.npz")))
    assert 5 <= kept < 20
    with pytest.raises(DistributedError, match="--resume"):  # never silently overwritten
        run_sweep(kernel, items, scheduler=client, chunk_size=10, out_dir=d, progress=False)
    with pytest.raises(DistributedError, match="different run"):
        run_sweep(kernel, items, scheduler=client, chunk_size=20, out_dir=d, resume=True,
                  progress=False)
    r = run_sweep(kernel, items, scheduler=client, chunk_size=10, out_dir=d, resume=True,
                  progress=False)
    assert r.resumed_chunks == kept
    np.testing.assert_array_equal(r.data["scalars"], serial.data["scalars"])


@dataclass(frozen=True)
class SlowKernel:
    """The kernel, 0.03 s slower per item: a worker is sure to be busy when it is killed."""

    inner: UQKernel
    cost_s: float = 0.05

    def __call__(self, items):
        time.sleep(0.03 * len(items))
        return self.inner(items)


def test_killed_worker_is_rescheduled(client, kernel, items, serial, tmp_path):
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # workers cannot import tests
    killed = []

    def kill_one(done, total):
        if done == 1 and not killed:
            busy = {w for w, keys in client.processing().items() if keys}
            nannies = sorted(client.cluster.workers.values(),
                             key=lambda nn: nn.worker_address not in busy)
            pid = nannies[0].process.process.pid  # a busy worker's process
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    r = run_sweep(SlowKernel(kernel), items, scheduler=client, chunk_size=20,
                  out_dir=tmp_path / "run", progress=False, on_chunk=kill_one)
    assert killed
    np.testing.assert_array_equal(r.data["scalars"], serial.data["scalars"])


def test_serial_run_streams_and_resumes(kernel, items, serial, tmp_path):
    d = tmp_path / "run"
    sub = items[:40]

    def stop(done, total):
        if done == 2:
            raise Interrupt

    with pytest.raises(Interrupt):
        run_sweep(kernel, sub, workers=0, chunk_size=10, out_dir=d, progress=False,
                  on_chunk=stop)
    assert sorted(p.name for p in d.glob("chunk-*.npz")) == ["chunk-000000.npz",
                                                             "chunk-000001.npz"]
    assert not list(d.glob(".*"))  # no temporary file left behind
    r = run_sweep(kernel, sub, workers=0, chunk_size=10, out_dir=d, resume=True,
                  progress=False)
    assert r.resumed_chunks == 2
    np.testing.assert_array_equal(r.data["scalars"], serial.data["scalars"][:40])


def test_modes_grid_kernel_matches_the_modal_study(citation):
    from casice import modes_vs_ice

    items = modes_grid_items([0.0, 4.0], [125.0], [4450.0])
    r = run_sweep(ModesGridKernel(ModelSpec.from_model(citation)), items, workers=0,
                  progress=False)
    g = r.data["grid"]
    st = modes_vs_ice(citation, ice_times_min=[0.0, 4.0])
    for row, pt in zip(g, st.points, strict=True):
        assert row[3] == (0.0 if pt.trim_kind == "level" else 1.0)
        assert row[13] == pytest.approx(pt.modes["dutch_roll"].zeta, rel=1e-9)
        assert row[18] == pt.levels["dutch_roll"]


def test_scenario_batch():
    from casice.analysis.distributed import SCENARIO_COLUMNS, ScenarioKernel

    r = run_sweep(ScenarioKernel(), ["doublets_clean"], workers=0, progress=False)
    row = dict(zip(SCENARIO_COLUMNS, r.data["summary"][0], strict=True))
    assert row["completed"] == 1.0 and row["duration_s"] == 60.0
    assert row["t_ice_max_min"] == 0.0


def test_unreachable_scheduler_one_line_exit_2(tmp_path, capsys):
    from casice.cli import main

    rc = main(["uq", "--n", "8", "--scheduler", "tcp://127.0.0.1:1", "--connect-timeout", "1",
               "--out", str(tmp_path / "uq"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:1" in err


def test_without_dask_one_line_naming_the_extra(monkeypatch, kernel, items):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    with pytest.raises(DistributedError, match="casice\\[dist\\]") as exc:
        require_dask()
    assert DIST_HINT in str(exc.value) and "\n" not in str(exc.value)
    with pytest.raises(DistributedError, match="pip install"):
        run_sweep(kernel, items[:2], workers=1, progress=False)
    r = run_sweep(kernel, items[:2], workers=0, progress=False)  # serial needs no Dask
    assert r.data["scalars"].shape == (2, 5)
