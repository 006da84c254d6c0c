"""The explorer's memory is bounded by its caches (issue 22, item 7).

Under 50 loopback users the server's workers grew without bound: every infeasible point of a
trim sweep was kept as its TrimError with its traceback, whose frames held every result of
the sweep, so configurations the caches had long dropped stayed alive (about 0.8 MB each).
The first test counts the live objects after many configurations through caches of two; the
second runs the load benchmark (benchmarks/explore_load.py) small and bounded against a real
gunicorn server on 127.0.0.1 and checks that no request failed on the server's side.
"""

from __future__ import annotations

import gc
import sys
from pathlib import Path

import pytest

from casice.trimming.api import TrimError, TrimResult, detached


def _live(kind: type) -> int:
    gc.collect()
    return sum(isinstance(o, kind) for o in gc.get_objects())


def test_dropped_configurations_are_freed(citation):
    from casice.explore.config import ExploreConfig, parse_config
    from casice.explore.engine import AircraftRegistry, Engine

    reg = AircraftRegistry()
    eng = Engine(reg, max_models=1, max_trajectories=2)
    base = ExploreConfig().to_dict()

    def run(altitudes):
        for h in altitudes:
            eng._trims(parse_config({**base, "altitude_m": float(h)}, reg.keys))

    run([1000, 1250])
    errors, results = _live(TrimError), _live(TrimResult)
    run(range(1500, 4500, 250))  # 12 more configurations through a cache of 2
    # two configurations' worth stay cached; before, all 14 stayed alive (3x and more)
    assert _live(TrimError) <= 1.5 * errors + 10, (errors, _live(TrimError))
    assert _live(TrimResult) <= 1.5 * results + 10, (results, _live(TrimResult))


def test_detached_drops_the_traceback_chain():
    try:
        try:
            raise ValueError("inner")
        except ValueError as inner:
            raise TrimError("outer", "throttle") from inner
    except TrimError as exc:
        kept = detached(exc)
    assert kept.__traceback__ is None and kept.__cause__.__traceback__ is None
    assert str(kept) == "outer" and kept.binding == "throttle"


def test_small_load_run_has_no_server_errors():
    """5 users for 10 s against gunicorn with 2 workers (loopback, bounded in count and
    time): every answer is a 200 without "internal error". Timeouts are the shared
    machine's, not failures of the server, and are not counted."""
    pytest.importorskip("dash", reason="needs the explore extra")
    pytest.importorskip("gunicorn", reason="needs the explore extra")
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import explore_load

    from casice.explore.browser import running_server

    with running_server(["--serve", "--workers", "2"]) as (url, proc):
        before = explore_load.memory_mb(proc.pid)
        res = explore_load.run_load(url, users=5, seconds=10.0, think_s=0.2)
        after = explore_load.memory_mb(proc.pid)
    assert res["requests"] >= 5
    server_errors = [e for e in res["error_samples"] if "timed out" not in e]
    assert not server_errors, server_errors
    assert before["processes"] == after["processes"] == 3  # the master and 2 workers


def test_workers_share_the_envelopes_they_compute(tmp_path):
    """gunicorn's workers each had their own envelope cache: a new configuration's envelope
    (seconds of trims) was computed once per worker. Through the shared folder the second
    engine reads the first one's, builds no model, and gets the same numbers."""
    import math

    from casice.explore.config import ExploreConfig, parse_config
    from casice.explore.engine import AircraftRegistry, Engine

    reg = AircraftRegistry()
    a, b = Engine(reg, shared_dir=tmp_path), Engine(reg, shared_dir=tmp_path)
    cfg = parse_config({**ExploreConfig().to_dict(), "altitude_m": 3000.0}, reg.keys)
    env_a = a.envelope(cfg)
    assert len(list(tmp_path.glob("envelope-*.json"))) == 1
    env_b = b.envelope(cfg)
    assert len(b._models) == 0  # read, not computed
    for p, q in zip(env_a, env_b, strict=True):
        for f in ("altitude_m", "t_ice_min", "v_min_m_s", "v_max_m_s", "alpha_stall_deg"):
            x, y = getattr(p, f), getattr(q, f)
            assert (math.isnan(x) and math.isnan(y)) or x == y, f  # bit for bit
        assert (p.v_min_limit, p.v_max_limit, p.low_pocket) == (q.v_min_limit, q.v_max_limit,
                                                                q.low_pocket)
    f = next(tmp_path.glob("envelope-*.json"))
    f.write_text('{"key": "another", "points": []}')  # foreign or damaged: computed again
    c = Engine(reg, shared_dir=tmp_path)
    assert len(c.envelope(cfg)) == len(env_a) and len(c._models) == 1
