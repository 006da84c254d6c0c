"""Load test of ``casice explore --serve``: many loopback users for a fixed time, memory and
latency (issue 22, item 7).

Starts ``casice explore --serve --workers W`` (gunicorn) on 127.0.0.1 and runs ``--users``
threads for ``--seconds``. Each user behaves like a person at the page: mostly ice-time
slider moves (the panels callback and the envelope callback, random ice times), now and then
a new Setup (a random altitude, speed, manoeuvre and icing channels: the update_config
callback, then the panels and envelope of the new configuration, which the server must
compute), sometimes a page load. Every request has a 30 s timeout; a user stops at the
deadline, so the test ends by itself. Loopback only.

Reported: users, requests, errors (non-200, or "internal error" in the answer), median, p95
and max latency, requests per second, and the server's memory before and after - the sum of
RSS and of PSS (proportional set size: shared pages counted once, the honest total of
forked workers) of the gunicorn master and its workers, from /proc.

Run: ``python benchmarks/explore_load.py [--users 50] [--seconds 60] [--workers 4]``
(needs the explore extra). Prints one summary line and a JSON record; asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import statistics
import sys
import threading
import time
import urllib.request
from pathlib import Path
from typing import Any

OUT_PANELS = ("..status.children...trim-message.children...trim-table.children..."
              "throttle-graph.figure...poles-graph.figure...modes-table.children..."
              "modes-note.children...cap-graph.figure...aero-graph.figure..")
OUT_ENVELOPE = "envelope-graph.figure"
OUT_CONFIG = "..config.data...setup-error.children...control-icing.options.."
CONFIG_INPUTS = ("aircraft", "altitude", "speed", "maneuver", "gamma", "bank", "failed-engine",
                 "icing-model", "channels", "control-icing", "hq-class", "hq-category",
                 "fallback")
CHANNELS = ["lift", "drag", "moment", "lateral"]


def _body(output: str, inputs: list[tuple[str, str, Any]]) -> bytes:
    outs = [{"id": o.split(".")[0], "property": o.split(".")[1]}
            for o in output.strip(".").split("...")]
    return json.dumps({
        "output": output, "outputs": outs if output.startswith("..") else outs[0],
        "inputs": [{"id": i, "property": p, "value": v} for i, p, v in inputs],
        "state": [], "changedPropIds": [f"{inputs[0][0]}.{inputs[0][1]}"]}).encode()


def _server_pids(root: int) -> list[int]:
    """The process ``root`` and its descendants (the CLI process is the gunicorn master)."""
    pids, todo = [], [root]
    while todo:
        p = todo.pop()
        pids.append(p)
        try:
            kids = Path(f"/proc/{p}/task/{p}/children").read_text().split()
        except OSError:
            kids = []
        todo += [int(k) for k in kids]
    return pids


def memory_mb(root: int) -> dict[str, Any]:
    """Sum of RSS and PSS [MB] of ``root`` and its descendants, and the per-process RSS."""
    rss, pss, each = 0.0, 0.0, []
    for p in _server_pids(root):
        try:
            for line in Path(f"/proc/{p}/smaps_rollup").read_text().splitlines():
                if line.startswith("Rss:"):
                    r = int(line.split()[1]) / 1024
                    rss += r
                    each.append(round(r, 1))
                elif line.startswith("Pss:"):
                    pss += int(line.split()[1]) / 1024
        except OSError:
            continue
    return {"rss_mb": round(rss, 1), "pss_mb": round(pss, 1), "processes": len(each),
            "rss_each_mb": each}


def _p(xs: list[float], q: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, int(round(q * (len(s) - 1))))]


def run_load(url: str, users: int, seconds: float, seed: int = 0,
             timeout_s: float = 30.0, max_requests_per_user: int = 100_000,
             think_s: float = 0.0) -> dict[str, Any]:
    """Run the users against ``url`` (loopback) for ``seconds``; latencies and errors.

    ``think_s``: mean pause of a user between requests [s] (uniform on 0 to twice it); 0 is
    a stress test (every user sends its next request as soon as the last is answered).
    """
    assert url.startswith("http://127.0.0.1:"), "loopback only"
    lat: list[float] = []
    kinds: dict[str, int] = {}
    per_kind: dict[str, list[float]] = {}
    errors: list[str] = []
    lock = threading.Lock()
    t_end = time.monotonic() + seconds

    def send(kind: str, data: bytes | None) -> bytes:
        path = "" if data is None else "_dash-update-component"
        req = urllib.request.Request(url + path, data=data,
                                     headers={"Content-Type": "application/json"})
        t0 = time.perf_counter()
        try:
            with urllib.request.urlopen(req, timeout=timeout_s) as resp:
                payload = resp.read()
                ok = resp.status in (200, 204) and b"internal error" not in payload
        except OSError as exc:
            ok, payload = False, f"{type(exc).__name__}: {exc}".encode()
        dt = 1000 * (time.perf_counter() - t0)
        with lock:
            lat.append(dt)
            kinds[kind] = kinds.get(kind, 0) + 1
            per_kind.setdefault(kind, []).append(dt)
            if not ok:
                errors.append(f"{kind}: {payload[:160].decode(errors='replace')}")
        return payload

    def user(k: int) -> None:
        rng = random.Random(seed * 1000 + k)
        config = None  # the default configuration (the page's initial store)
        for _ in range(max_requests_per_user):
            if think_s > 0:
                time.sleep(rng.uniform(0.0, 2.0 * think_s))
            if time.monotonic() > t_end:
                return
            r = rng.random()
            t = round(rng.uniform(0.0, 10.0), 1)
            if r < 0.03:
                send("page", None)
            elif r < 0.10:  # a new Setup: the server computes a new trajectory
                man = rng.choice(["level", "level", "turn", "climb"])
                vals = {"aircraft": "citation2",
                        "altitude": rng.choice(range(1000, 8001, 250)),
                        "speed": rng.choice(range(100, 181, 5)), "maneuver": man,
                        "gamma": rng.choice([-3.0, -2.0, 2.0]), "bank": 30.0,
                        "failed-engine": "left", "icing-model": "cunningham2012",
                        "channels": rng.sample(CHANNELS, rng.randint(1, 4)),
                        "control-icing": ["on"], "hq-class": "II-L", "hq-category": "B",
                        "fallback": "none"}
                ans = send("setup", _body(OUT_CONFIG, [(i, "value", vals[i])
                                                        for i in CONFIG_INPUTS]))
                try:
                    config = json.loads(ans)["response"]["config"]["data"]
                except (ValueError, KeyError, TypeError):
                    pass
            elif r < 0.30:
                send("envelope", _body(OUT_ENVELOPE, [("config", "data", config),
                                                      ("ice-slider", "value", t)]))
            else:
                send("panels", _body(OUT_PANELS, [("config", "data", config),
                                                  ("ice-slider", "value", t),
                                                  ("poles-focus", "value", "dutch_roll")]))

    threads = [threading.Thread(target=user, args=(k,), daemon=True) for k in range(users)]
    t0 = time.perf_counter()
    for th in threads:
        th.start()
    for th in threads:
        th.join(seconds + timeout_s + 5)
    wall = time.perf_counter() - t0
    return {"users": users, "seconds": seconds, "think_s": think_s, "requests": len(lat),
            "by_kind": kinds,
            "errors": len(errors), "error_samples": errors[:5],
            "median_ms": statistics.median(lat) if lat else None,
            "p95_ms": _p(lat, 0.95) if lat else None, "max_ms": max(lat) if lat else None,
            "wall_s": wall, "requests_per_s": len(lat) / wall if wall else None,
            "by_kind_ms": {k: {"n": len(v), "median": round(statistics.median(v)),
                               "p95": round(_p(v, 0.95)), "max": round(max(v))}
                           for k, v in per_kind.items()}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--users", type=int, default=50)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--workers", type=int, default=4)
    ap.add_argument("--think", type=float, default=0.0, metavar="S",
                    help="mean pause of a user between requests [s] (default 0: stress)")
    ap.add_argument("--rounds", type=int, default=1,
                    help="repeat the load this many times (memory after each)")
    a = ap.parse_args(argv)
    if not (1 <= a.users <= 200 and 0 < a.seconds <= 600 and 1 <= a.rounds <= 10
            and 0 <= a.think <= 60):
        ap.error("bounded: 1-200 users, at most 600 s, 1-10 rounds, think 0-60 s")
    from casice.explore import extra_missing

    if extra_missing() is not None:
        print(f"explore_load: skipped: {extra_missing()} is not installed")
        return 0
    from casice.explore.browser import running_server

    with running_server(["--serve", "--workers", str(a.workers)]) as (url, proc):
        time.sleep(2.0)  # the workers have forked and settled
        before = memory_mb(proc.pid)
        rounds = []
        for i in range(a.rounds):
            res = run_load(url, a.users, a.seconds, seed=i, think_s=a.think)
            res["memory_after"] = memory_mb(proc.pid)
            rounds.append(res)
            print(f"round {i + 1}: {res['users']} users x {res['seconds']:g} s (think "
                  f"{a.think:g} s), gunicorn "
                  f"{a.workers} workers on 127.0.0.1: {res['requests']} requests "
                  f"({res['requests_per_s']:.1f}/s; {res['by_kind']}), {res['errors']} errors,"
                  f" median {res['median_ms']:.0f} ms, p95 {res['p95_ms']:.0f} ms, max "
                  f"{res['max_ms']:.0f} ms; server RSS {before['rss_mb']:.0f} -> "
                  f"{res['memory_after']['rss_mb']:.0f} MB (PSS {before['pss_mb']:.0f} -> "
                  f"{res['memory_after']['pss_mb']:.0f} MB)", flush=True)
            for k, v in res["by_kind_ms"].items():
                print(f"  {k:8s} {v['n']:5d} requests: median {v['median']} ms, p95 "
                      f"{v['p95']} ms, max {v['max']} ms")
            if res["errors"]:
                print("  error samples:", res["error_samples"])
    print(f"machine load average (1 min) {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(json.dumps({"workers": a.workers, "memory_before": before, "rounds": rounds},
                     default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
