"""The documentation site (issue 27): ``mkdocs build --strict`` (warnings are errors: a broken
link, a missing page, a docstring mkdocstrings cannot parse, a notebook cell that raises) builds
every docs page, the API reference from the docstrings and the executed notebooks."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.docs
for _mod in ("mkdocs", "material", "mkdocstrings", "mkdocs_jupyter", "jupytext"):
    pytest.importorskip(_mod, reason="needs the docs extra: pip install 'casice[docs]'")

ROOT = Path(__file__).resolve().parents[1]


def _pages(site: Path) -> list[Path]:
    return sorted(p for p in site.rglob("index.html") if "search" not in p.parts)


def test_site_builds_strict_with_api_and_notebooks(tmp_path):
    site = tmp_path / "site"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get(
        "PYTHONPATH", "")]), "CASICE_CACHE_DIR": str(tmp_path / "cache"),
        "NO_MKDOCS_2_WARNING": "1", "CASICE_DOCS_EXECUTE": "true",
        "CASICE_DOCS_CACHE": "false"}  # execute every notebook: no cached results
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir",
                        str(site)], cwd=ROOT, env=env, capture_output=True, text=True,
                       timeout=1500)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    # mkdocs warnings ("WARNING -  ..."), not the kernel's own TCP notice
    assert not re.search(r"^WARNING\s+-", r.stderr, re.M), r.stderr[-3000:]
    pages = _pages(site)
    print(f"{len(pages)} HTML pages", file=sys.stderr)
    # every Markdown page of docs/ is on the site
    for md in sorted((ROOT / "docs").glob("*.md")):
        name = md.stem
        assert (site / "index.html").exists() if name == "index" else \
            (site / name / "index.html").exists(), name
    # the README tour is the home page
    home = (site / "index.html").read_text(encoding="utf-8")
    assert "A short tour" in home and "max_exposure" in home
    # the API reference: the docstrings, their parameters and units, no Sphinx role left over
    api = (site / "api" / "trim" / "index.html").read_text(encoding="utf-8")
    assert "trim_sweep" in api and "TrimResult" in api and "Parameters:" in api or \
        "Parameters" in api
    assert ":func:" not in api and ":class:" not in api
    fmu = (site / "api" / "codegen_fmu" / "index.html").read_text(encoding="utf-8")
    assert "export_fmu" in fmu and "co-simulation" in fmu
    # the notebooks are rendered with their figures
    nb_dir = site / "notebooks"
    nbs = sorted(p for p in nb_dir.iterdir() if p.is_dir() and re.match(r"\d\d_", p.name))
    assert len(nbs) == 6
    for p in nbs:
        html = (p / "index.html").read_text(encoding="utf-8")
        assert "data:image/png;base64" in html, f"{p.name}: no figure"
        assert "Traceback" not in html, p.name
