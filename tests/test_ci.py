"""CI runs the README's test command as written, before it installs any extra (an old green CI
hid a failing README command because it installed extras the README does not)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _readme_commands() -> list[str]:
    """The commands of the README's first code block."""
    text = (ROOT / "README.md").read_text()
    block = re.search(r"```bash\n(.*?)```", text, re.S)
    assert block, "README.md has no bash block"
    return [ln.strip() for ln in block.group(1).splitlines() if ln.strip()]


def test_readme_starts_with_the_two_commands():
    cmds = _readme_commands()
    assert len(cmds) == 2
    report, tests = cmds
    assert report.endswith("casice report") and "pip install . " in report
    assert tests.endswith("-m pytest") and "pip install '.[test]'" in tests
    assert "[" not in report  # the main job needs no extra


def test_ci_runs_the_readme_test_command_verbatim_before_any_extra():
    test_cmd = _readme_commands()[1]
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    hits = [i for i, ln in enumerate(ci) if ln.strip() == test_cmd]
    assert hits, f".ci/run does not run the README's test command {test_cmd!r}"
    extras = [i for i, ln in enumerate(ci)
              if re.search(r"pip install .*\.\[(?!test\])", ln) and not ln.lstrip().startswith("#")]
    assert extras, ".ci/run never installs the extras"
    assert hits[0] < min(extras), "the README's test command must run before the extras install"
    # and a fresh environment for it
    assert any(ln.strip() == "rm -rf .venv" for ln in ci[:hits[0]])


def test_every_extra_marker_is_registered_and_selected_in_ci():
    from conftest import EXTRAS

    from casice.io.tomlio import tomllib

    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    markers = {m.split(":")[0] for m in cfg["tool"]["pytest"]["ini_options"]["markers"]}
    extras = set(cfg["project"]["optional-dependencies"])
    ci = (ROOT / ".ci" / "run").read_text()
    for extra in EXTRAS:
        assert extra in markers, extra
        assert extra in extras, extra
    selected = re.search(r'pytest -m "([^"]+)"', ci).group(1).split(" or ")
    required = re.search(r"CASICE_REQUIRE_EXTRAS=(\S+)", ci).group(1).split(",")
    for extra in EXTRAS:
        if extra == "bench":  # the benchmarks are scripts, not tests (benchmarks/)
            continue
        assert extra in selected and extra in required, extra
