"""The notebooks of examples/notebooks (issue 27): every Jupytext percent file is converted to a
notebook and executed with nbclient on a fresh kernel; an error in any cell fails the test, and
every notebook draws at least one figure."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.notebooks
jupytext = pytest.importorskip("jupytext", reason="needs the notebooks extra: pip install "
                                                  "'casice[notebooks]'")
nbclient = pytest.importorskip("nbclient", reason="needs the notebooks extra: pip install "
                                                  "'casice[notebooks]'")
pytest.importorskip("ipykernel", reason="needs the notebooks extra: pip install "
                                        "'casice[notebooks]'")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "examples" / "notebooks").glob("[0-9][0-9]_*.py"))
#: The classroom budget of one notebook [s] (issue 27: "runs in under a minute"); the test
#: allows a loaded machine 4x before nbclient's timeout stops a cell.
CELL_TIMEOUT_S = 240


def test_every_notebook_is_listed():
    assert len(NOTEBOOKS) == 6
    readme = (ROOT / "examples" / "notebooks" / "README.md").read_text(encoding="utf-8")
    for nb in NOTEBOOKS:
        assert nb.name in readme, nb.name


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes_without_errors(path, tmp_path, monkeypatch):
    if path.name.startswith("06_"):
        pytest.importorskip("fmpy", reason="needs the fmi extra: pip install 'casice[fmi]'")
    nb = jupytext.read(path)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    # the kernel imports casice from this checkout, and the FMU's build cache is private
    env_path = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    monkeypatch.setenv("PYTHONPATH", env_path)
    monkeypatch.setenv("CASICE_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    client = nbclient.NotebookClient(nb, timeout=CELL_TIMEOUT_S, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    t0 = time.perf_counter()
    client.execute()  # raises CellExecutionError on the first error cell
    wall = time.perf_counter() - t0
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors, errors
    pngs = [o["data"]["image/png"] for c in nb.cells if c.cell_type == "code"
            for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert pngs, f"{path.name} drew no figure"
    out = os.environ.get("CASICE_NOTEBOOK_OUT")  # keep the executed notebooks (docs site)
    if out:
        import nbformat

        Path(out).mkdir(parents=True, exist_ok=True)
        nbformat.write(nb, Path(out) / f"{path.stem}.ipynb")
    print(f"{path.name}: {wall:.1f} s, {len(pngs)} figures", file=sys.stderr)
