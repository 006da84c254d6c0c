"""The floors of casice (docs/architecture.md): every import points down, and there are no circles.

casice/ is one subpackage per floor of the data flow::

    util -> io -> hq -> model -> trimming -> linear -> simulation -> analysis -> plots
         -> report | explore | codegen -> commands -> cli -> casice (the public API)

A module may import its own floor and the floors below it, never one above; the three packages
on one floor (report, explore, codegen) do not import each other. Every import counts: at the top
of a module, inside a function (a lazy import is still an arrow), ``import casice.x`` and
``importlib.import_module("casice.x")``. The old flat modules (``casice/trim.py``, ...) are
deprecation shims at the top, above the CLI, that only re-export.
"""

from __future__ import annotations

import ast
import shutil
from pathlib import Path

import pytest

import casice

PKG = Path(casice.__file__).parent

#: The floors, bottom first. Packages in one tuple share a floor and may not import each other.
FLOORS: tuple[tuple[str, ...], ...] = (
    ("util",), ("io",), ("hq",), ("model",), ("trimming",), ("linear",), ("simulation",),
    ("analysis",), ("plots",), ("report", "explore", "codegen"), ("commands",), ("cli",),
    ("",),  # casice/__init__.py and the deprecated flat modules
)
FLOOR_OF = {pkg: i for i, floor in enumerate(FLOORS) for pkg in floor}


def _absolute(module: str, level: int, here: str) -> str:
    """The absolute name of an import ``from <level dots><module>`` in package ``here``."""
    if level == 0:
        return module
    base = here.split(".")[: len(here.split(".")) - level + 1]
    return ".".join([*base, module] if module else base)


def modules(root: Path = PKG) -> dict[str, Path]:
    """Every module of the package at ``root`` by dotted name (a package by its own name)."""
    out = {}
    for p in sorted(root.rglob("*.py")):
        parts = list(p.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def imports(source: str, module: str, is_package: bool) -> list[tuple[int, str]]:
    """(line, dotted name) of every casice import in ``source``, functions included."""
    here = module if is_package else module.rsplit(".", 1)[0]
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            mod = _absolute(node.module or "", node.level, here)
            found += [(node.lineno, f"{mod}.{a.name}") for a in node.names]
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(
                node.func, "id", None)) == "import_module" and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            found.append((node.lineno, node.args[0].value))
    return [(ln, n) for ln, n in found if n == "casice" or n.startswith("casice.")]


def graph(root: Path = PKG) -> dict[str, dict[str, int]]:
    """module -> {imported module: first line}: each import resolved to the deepest module that
    exists (``from .x import name`` is an arrow to ``x``; ``from . import x`` to ``x``)."""
    mods = modules(root)
    edges: dict[str, dict[str, int]] = {}
    for name, path in mods.items():
        out: dict[str, int] = {}
        for line, target in imports(path.read_text(), name, path.name == "__init__.py"):
            while target not in mods and "." in target:
                target = target.rsplit(".", 1)[0]
            if target != name and target in mods:
                out.setdefault(target, line)
        edges[name] = out
    return edges


def floor(module: str) -> int:
    """The floor of a module (casice.model.icing: model's; casice.trim, a shim: the top)."""
    parts = module.split(".")
    if len(parts) == 1:
        return FLOOR_OF[""]
    if len(parts) == 2 and parts[1] not in FLOOR_OF:
        return FLOOR_OF[""]  # a flat module: a deprecation shim
    return FLOOR_OF[parts[1]]


def package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in FLOOR_OF else ""


def upward(edges: dict[str, dict[str, int]]) -> list[str]:
    """Every arrow that points up a floor, or across to a sibling on the same floor."""
    bad = []
    for src, outs in edges.items():
        for dst, line in outs.items():
            up = floor(dst) > floor(src)
            across = (floor(dst) == floor(src) and package(dst) != package(src)
                      and package(src) != "")
            if up or across:
                bad.append(f"{src} (line {line}) imports {dst}, "
                           f"{'a floor above' if up else 'a sibling on its floor'}")
    return sorted(bad)


def cycles(edges: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges.get(v, {}):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def height(edges: dict[str, dict[str, int]]) -> int:
    """Modules on the longest chain of imports (a circle counts once): the graph's floors."""
    comp = {}
    for c in cycles(edges):
        for m in c:
            comp[m] = c[0]
    memo: dict[str, int] = {}

    def depth(v: str, seen: frozenset[str]) -> int:
        v = comp.get(v, v)
        if v in memo:
            return memo[v]
        members = [m for m in edges if comp.get(m, m) == v]
        nxt = {comp.get(w, w) for m in members for w in edges[m]} - {v} - seen
        d = 1 + max((depth(w, seen | {v}) for w in nxt), default=0)
        memo[v] = d
        return d

    return max(depth(v, frozenset()) for v in edges)


def counts(root: Path = PKG) -> dict[str, int]:
    """Modules, floors (the longest import chain), circles and upward arrows of the package at
    ``root`` (the numbers of issue 23's note)."""
    e = graph(root)
    shims = [m for m in e if floor(m) == FLOOR_OF[""] and m != "casice"]
    lib = {m: {d: ln for d, ln in o.items() if d not in shims} for m, o in e.items()
           if m not in shims}
    return {"modules": len(lib), "deprecated_shims": len(shims), "floors": height(lib),
            "cycles": len(cycles(e)), "upward_imports": len(upward(e))}


def test_the_checker_sees_every_kind_of_import():
    src = ("from .commands.common import x\nimport casice.cli\nfrom ..report import prose\n"
           "from . import plots\ndef f():\n    from ..analysis.uq import run_uq\n"
           "importlib.import_module('casice.explore.app')\nimport numpy\n")
    assert imports(src, "casice.model.icing", False) == [
        (1, "casice.model.commands.common.x"), (2, "casice.cli"), (3, "casice.report.prose"),
        (4, "casice.model.plots"), (6, "casice.analysis.uq.run_uq"), (7, "casice.explore.app")]
    assert imports(src, "casice.model", True)[0] == (1, "casice.model.commands.common.x")


def test_floors_of_modules():
    assert floor("casice.util.interrupt") < floor("casice.model.icing") < floor(
        "casice.trimming.api") < floor("casice.analysis.uq") < floor("casice.plots.uq") < floor(
        "casice.report.prose") == floor("casice.codegen.build") < floor("casice.commands.trim")
    assert floor("casice.cli") < floor("casice") == floor("casice.linearize")  # a shim


#: Arrows still pointing up, each with the change that removes it (issue 23, not finished: the
#: studies below still draw their own figures). The test fails when one is fixed, so this only
#: shrinks; nothing may be added.
PENDING: dict[tuple[str, str], str] = {
    ("casice.analysis.abnormal_study", "casice.plots"): "figures drawn by report/stages/abnormal",
    ("casice.analysis.abnormal_study", "casice.plots.abnormal"): "same",
    ("casice.analysis.encounter", "casice.plots"): "figures drawn by report/stages/encounter",
    ("casice.analysis.encounter", "casice.plots.protection"): "same",
    ("casice.analysis.trim_study", "casice.plots"): "TrimStudy.write/figures to report/commands",
    ("casice.analysis.trim_study", "casice.plots.trim"): "same",
    ("casice.analysis.uq", "casice.plots"): "UQResult.write(plots=True) to report/commands",
    ("casice.analysis.uq", "casice.plots.uq"): "same (and the uq <-> plots.uq circle with it)",
    ("casice.linear.small_perturbation", "casice.analysis.modes_study"):
        "the method comparison (modes_vs_ice beside the thesis's model) to analysis/",
}
#: Circles still there, by their members (see PENDING).
PENDING_CYCLES = [["casice.analysis.uq", "casice.plots.uq"]]


def _arrow(line: str) -> tuple[str, str]:
    src, rest = line.split(" (line ", 1)
    return src, rest.split(" imports ", 1)[1].split(",", 1)[0]


def test_every_import_points_down_and_there_are_no_circles():
    e = graph()
    assert len(e) > 100 and sum(map(len, e.values())) > 300  # the checker sees the package
    up = [u for u in upward(e) if _arrow(u) not in PENDING]
    assert not up, "imports that point up the floors:\n" + "\n".join(up)
    fixed = sorted(set(PENDING) - {_arrow(u) for u in upward(e)})
    assert not fixed, f"no longer pointing up, remove from PENDING: {fixed}"
    assert cycles(e) == PENDING_CYCLES, f"import circles: {cycles(e)}"


def test_every_module_is_on_a_floor():
    """A new module goes into the subpackage of its floor; casice/ itself only holds the public
    API, the command line and the deprecated flat modules."""
    from casice._deprecated import MOVED

    flat = {m for m in modules() if m.count(".") == 1 and m.split(".")[1] not in FLOOR_OF}
    assert flat - {f"casice.{k}" for k in MOVED} == {"casice._deprecated"}


def test_an_upward_import_fails_the_check(tmp_path):
    """A copy of the package with one temporary module in model/ that imports a study lazily
    (inside a function): the check names it; so does a circle between two floors."""
    root = tmp_path / "casice"
    shutil.copytree(PKG, root, ignore=shutil.ignore_patterns("data", "templates", "__pycache__"))
    before = upward(graph(root))
    assert {_arrow(u) for u in before} == set(PENDING)
    for src in {s for s, _ in PENDING}:  # a copy without the pending arrows
        (root / Path(*src.split(".")[1:])).with_suffix(".py").unlink()
    assert not upward(graph(root)) and not cycles(graph(root))
    (root / "model" / "_upward.py").write_text(
        '"""A model module that reaches up."""\n\n\ndef f():\n'
        '    from ..analysis.attribution import attribution_study\n\n'
        '    return attribution_study\n')
    bad = upward(graph(root))
    assert bad == [
        "casice.model._upward (line 5) imports casice.analysis.attribution, a floor above"]
    # and a circle: the model module imported back from the analysis floor
    (root / "analysis" / "_back.py").write_text("from ..model import _upward\n")
    (root / "model" / "_upward.py").write_text("from ..analysis import _back\n")
    assert cycles(graph(root)) == [["casice.analysis._back", "casice.model._upward"]]
    assert counts(root)["cycles"] == 1 and counts(root)["upward_imports"] == 1
    with pytest.raises(AssertionError, match="model._upward"):
        assert not upward(graph(root)), "\n".join(upward(graph(root)))


def test_counts():
    """The numbers of docs/architecture.md: no circles, no upward arrow, floors as designed."""
    c = counts()
    assert c["cycles"] == len(PENDING_CYCLES) and c["upward_imports"] == len(PENDING)
    assert c["modules"] > 100 and c["floors"] >= len(FLOORS) - 1


if __name__ == "__main__":  # pragma: no cover - prints the numbers for the note
    import sys

    print(counts(Path(sys.argv[1]) if len(sys.argv) > 1 else PKG))
