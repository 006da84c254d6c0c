"""C templates of the generated code (package data in ``casice/codegen/templates``).

A template is C with ``@NAME@`` placeholders; Python fills in names, sizes and data only.
"""

from __future__ import annotations

import hashlib
import re
from functools import cache
from importlib import resources

from .options import CodegenError

__all__ = ["TEMPLATE_NAMES", "render", "template_text", "templates_digest"]

#: The template files, in the order they are hashed into the cache key.
TEMPLATE_NAMES: tuple[str, ...] = (
    "casice_model.h.in", "casice_model.c.in", "eval_wrapper.c.in", "closed_loop.c.in",
    "closed_loop.h.in", "casice_tables.h.in", "casice_tables.c.in", "table.c.in",
    "table_value.c.in", "table_fwd.c.in", "trim.c.in", "scenario.h.in", "scenario.c.in",
    "CMakeLists.txt.in", "fmu2_cs.c.in",
)  # fmt: skip

_TOKEN = re.compile(r"@([A-Z][A-Z0-9_]*)@")


@cache
def template_text(name: str) -> str:
    """The text of template ``name`` (a file in ``casice/codegen/templates``)."""
    if name not in TEMPLATE_NAMES:
        raise CodegenError(f"unknown C template {name!r}")
    try:
        return (resources.files("casice.codegen") / "templates" / name).read_text("utf-8")
    except OSError as exc:  # pragma: no cover - a broken installation
        raise CodegenError(f"C template {name} is missing from the installation: {exc}") from None


def render(name: str, **values: object) -> str:
    """Template ``name`` with every ``@KEY@`` replaced by ``str(values[KEY])``.

    Raises
    ------
    CodegenError
        A placeholder without a value, or a value without a placeholder (a template and its
        caller out of step).
    """
    text = template_text(name)
    wanted = set(_TOKEN.findall(text))
    given = set(values)
    if wanted != given:
        raise CodegenError(f"template {name}: missing values {sorted(wanted - given)}, "
                           f"unused values {sorted(given - wanted)}")
    return _TOKEN.sub(lambda m: str(values[m.group(1)]), text)


@cache
def templates_digest() -> str:
    """SHA-256 over all templates and the generator's Python modules (part of the cache key:
    editing either rebuilds)."""
    h = hashlib.sha256()
    for name in TEMPLATE_NAMES:
        h.update(name.encode())
        h.update(template_text(name).encode())
    pkg = resources.files("casice.codegen")
    for mod in sorted(p.name for p in pkg.iterdir() if p.name.endswith(".py")):
        h.update(mod.encode())
        h.update((pkg / mod).read_bytes())
    return h.hexdigest()
