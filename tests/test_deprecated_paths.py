"""The old flat module paths (issue 23) still work for one release, with a DeprecationWarning."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from casice._deprecated import MOVED


@pytest.mark.parametrize("old", sorted(MOVED))
def test_an_old_path_warns_and_hands_out_the_new_names(old):
    code = (f"import warnings, importlib\nwarnings.simplefilter('error')\n"
            f"import casice\n"
            f"try:\n    importlib.import_module('casice.{old}')\n"
            f"except DeprecationWarning as w:\n    print(w)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith(f"casice.{old} moved to {MOVED[old][0]};"), out.stdout
    with pytest.warns(DeprecationWarning):
        sys.modules.pop(f"casice.{old}", None)
        mod = importlib.import_module(f"casice.{old}")
    new = importlib.import_module(MOVED[old][0])
    for name in getattr(new, "__all__", [])[:5]:
        assert getattr(mod, name) is getattr(new, name)


def test_the_readme_import_of_old_still_works_and_casice_trim_stays_callable():
    code = ("import warnings; warnings.simplefilter('ignore')\nimport casice\n"
            "from casice.trim import trim, max_exposure\nimport casice.trim as t\n"
            "from casice.trimming.api import trim as new\n"
            "assert trim is new and casice.trim.max_exposure is max_exposure\n"
            "assert callable(casice.trim) and callable(t)\n"
            "from casice.linearize import modal_point\n"
            "from casice.linear.modal import modal_point as mp\nassert modal_point is mp\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
