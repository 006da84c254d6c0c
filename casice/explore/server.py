"""Running the explore app: the development server, or gunicorn for ``--serve``.

``--serve`` runs the Flask application under gunicorn with several synchronous worker
processes. The app (and the default configuration's trajectory and envelope) is built before
the workers are forked, so each starts with warm caches; later configurations are cached per
worker. A worker is a process, so nothing one user computes is shared with another user except
the pure, configuration-keyed caches.
"""

from __future__ import annotations

import threading
import webbrowser
from collections.abc import Sequence
from typing import Any

__all__ = ["MAX_REQUESTS", "build", "is_loopback", "remove_shared", "run_dev", "run_gunicorn",
           "warm"]


#: Requests a gunicorn worker serves before it is replaced by a fresh fork of the master.
MAX_REQUESTS = 2000


def is_loopback(host: str) -> bool:
    """True for 127.0.0.0/8, ::1 and localhost."""
    import ipaddress

    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def build(aircraft_files: Sequence[str] = (), shared: bool = False) -> tuple[Any, Any]:
    """The Dash app and its engine, offering the shipped aircraft and ``aircraft_files``.

    ``shared``: the worker processes (gunicorn, forked after this) share the speed envelopes
    they compute through a temporary folder, so that each is computed once, not once per
    worker (:func:`remove_shared` removes it).
    """
    from .app import create_app
    from .engine import AircraftRegistry, Engine

    registry = AircraftRegistry(aircraft_files)
    engine = Engine(registry, shared_dir=_shared_dir() if shared else None)
    return create_app(registry, engine), engine


_SHARED_OWNER: dict[str, int] = {}


def _shared_dir() -> str:
    import os
    import tempfile

    d = tempfile.mkdtemp(prefix="casice-explore-")
    _SHARED_OWNER[d] = os.getpid()
    return d


def remove_shared(engine: Any) -> None:
    """Remove the engine's shared folder, in the process that made it only (a forked worker
    leaving passes through the same code)."""
    import os
    import shutil

    d = getattr(engine, "shared_dir", None)
    if d is not None and _SHARED_OWNER.get(str(d)) == os.getpid():
        shutil.rmtree(d, ignore_errors=True)


def warm(engine: Any, envelope: bool = True) -> None:
    """Compute the default configuration's trajectory (and envelope) into the caches."""
    from .config import ExploreConfig, parse_config

    cfg = parse_config(ExploreConfig().to_dict(), engine.registry.keys)
    engine.trajectory(cfg)
    engine.aero_curves(cfg, 0.0)
    if envelope:
        engine.envelope(cfg)


def _open_later(url: str) -> None:
    threading.Timer(1.0, lambda: webbrowser.open(url)).start()


def run_dev(app: Any, host: str, port: int, open_browser: bool = False) -> None:
    """Serve with Flask's threaded development server (single process)."""
    if open_browser:
        _open_later(f"http://{_url_host(host)}:{port}/")
    app.run(host=host, port=port, debug=False, threaded=True)


def _url_host(host: str) -> str:
    return f"[{host}]" if ":" in host else host


def run_gunicorn(app: Any, host: str, port: int, workers: int = 4, timeout_s: int = 120,
                 open_browser: bool = False) -> None:
    """Serve the app's Flask application with gunicorn (``workers`` sync processes)."""
    from gunicorn.app.base import BaseApplication

    wsgi = app.server

    class _App(BaseApplication):
        def load_config(self) -> None:
            opts = {"bind": f"{_url_host(host)}:{port}", "workers": int(workers),
                    "worker_class": "sync", "timeout": int(timeout_s), "preload_app": True,
                    "accesslog": None, "errorlog": "-", "loglevel": "warning",
                    "graceful_timeout": 5,
                    # a worker is replaced (forked again from the warm master) after this
                    # many requests: whatever a library keeps, a worker's memory stays
                    # within its caches' bound (the jitter keeps them from all restarting
                    # at once)
                    "max_requests": MAX_REQUESTS, "max_requests_jitter": MAX_REQUESTS // 10}
            for k, v in opts.items():
                self.cfg.set(k, v)

        def load(self) -> Any:
            return wsgi

    if open_browser:
        _open_later(f"http://{_url_host(host)}:{port}/")
    _App().run()
