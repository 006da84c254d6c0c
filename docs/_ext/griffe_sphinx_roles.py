"""A griffe extension for the documentation site: numpydoc docstrings use Sphinx roles
(``:func:`casice.trimming.api.trim```, ``:data:`FALLBACKS```), which mkdocstrings would print as
they
are; this turns each into a code span (``casice.trimming.api.trim``)."""

from __future__ import annotations

import re
from typing import Any

import griffe

_ROLE = re.compile(r":(?:py:)?(?:func|meth|class|data|attr|mod|obj|exc|const):`~?([^`]+)`")


class SphinxRoles(griffe.Extension):
    """Replace Sphinx cross-reference roles in every docstring by code spans."""

    def on_instance(self, *, obj: Any, **kwargs: Any) -> None:  # noqa: D102
        doc = getattr(obj, "docstring", None)
        if doc is not None and doc.value and ":" in doc.value:
            doc.value = _ROLE.sub(lambda m: f"`{m.group(1).lstrip('.')}`", doc.value)
