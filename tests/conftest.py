"""Shared fixtures (models are built once per session) and the optional extras.

A test that needs an optional extra of ``pyproject.toml`` carries the extra's marker
(``@pytest.mark.dist``, ``explore``, ``browser``, ``fg``, ``bench``, ...). Where the extra's
packages are missing it is skipped with a reason naming the extra, so the README's test command
(``pip install '.[test]'`` only) passes on a fresh machine; ``.ci/run`` then installs the extras
and selects exactly these tests with ``-m``. With ``CASICE_REQUIRE_EXTRAS=dist,explore,...`` (set
by ``.ci/run`` in that second step) a named extra that cannot be imported is an error instead of
a skip, so a broken install cannot pass as skips.
"""

from __future__ import annotations

import importlib.util
import os

import pytest

import casice

#: The import names that each optional extra of pyproject.toml provides (its test needs).
EXTRAS: dict[str, tuple[str, ...]] = {
    "dist": ("distributed", "SALib"),
    "explore": ("dash", "plotly", "gunicorn"),
    "browser": ("dash", "playwright"),
    "fg": ("flightgear_python",),
    "bench": ("jsbsim",),
    "fmi": ("fmpy",),
    "notebooks": ("jupytext", "nbclient", "ipykernel", "nbformat"),
    "docs": ("mkdocs", "material", "mkdocstrings", "mkdocs_jupyter"),
}


def missing_modules(extra: str) -> list[str]:
    """The import names of ``extra`` that cannot be found in this environment."""
    return [m for m in EXTRAS[extra] if importlib.util.find_spec(m) is None]


def skip_reason(extra: str) -> str:
    """The one-line reason of a test skipped for a missing extra."""
    return (f"needs the {extra} extra: pip install 'casice[{extra}]' "
            f"(missing: {', '.join(missing_modules(extra))})")


def _required_extras() -> set[str]:
    return {e.strip() for e in os.environ.get("CASICE_REQUIRE_EXTRAS", "").split(",")
            if e.strip()}


def pytest_configure(config: pytest.Config) -> None:
    for extra in sorted(_required_extras()):
        if extra not in EXTRAS:
            raise pytest.UsageError(f"CASICE_REQUIRE_EXTRAS names {extra!r}, which is not an "
                                    f"extra the tests know ({', '.join(EXTRAS)})")
        if missing_modules(extra):
            raise pytest.UsageError(f"CASICE_REQUIRE_EXTRAS names {extra!r} but "
                                    f"{skip_reason(extra)}")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        for extra in EXTRAS:
            if item.get_closest_marker(extra) is not None and missing_modules(extra):
                item.add_marker(pytest.mark.skip(reason=skip_reason(extra)))


@pytest.fixture(scope="session")
def citation():
    """Default model: Citation II, icing 'all' with control-surface icing."""
    return casice.build_model("citation2", icing="all", control_icing=True)


@pytest.fixture(scope="session")
def ce500():
    """Ce500 lecture-notes verification aircraft, clean."""
    return casice.build_model("ce500", icing="nominal")
