"""Output paths refused before computing, for every command that writes (issue 22, item 6).

An empty path (``report --out ""`` wrote into the working folder, ``realtime --record ""``
was ignored), a device (``envelope --out /dev/null`` wrote ``/dev/null.npz``; a folder
option given ``/dev/null``) and a symbolic link to nothing (it passed the up-front check and
failed when the first file was written, after the whole run) are each one line naming the
option, exit status 2, and nothing is created.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from casice.cli import main
from casice.io.fileio import OutputFolderError, check_writable_dir, check_writable_file

#: Each command with the options that make it write into ``{out}`` (a folder, or the stem
#: of envelope's files, or realtime's record file).
COMMANDS = {
    "simulate": ["simulate", "doublets_clean", "--out", "{out}"],
    "codegen": ["codegen", "--out", "{out}"],
    "escape": ["escape", "--out", "{out}"],
    "uq": ["uq", "--n", "8", "--workers", "0", "--out", "{out}"],
    "sweep": ["sweep", "--workers", "0", "--out", "{out}"],
    "report": ["report", "--quick", "--out", "{out}"],
    "modes": ["modes", "--attribution", "--attribution-out", "{out}"],
    "realtime-cache": ["realtime", "doublets_clean", "--fast", "--cache-dir", "{out}"],
}


@pytest.fixture
def paths(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "dangling").symlink_to(tmp_path / "missing" / "folder")
    return tmp_path


def _refused(capsys, argv: list[str], option: str) -> str:
    rc = main(argv)
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert f"error: {option}" in err, err
    return err


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("out, why", [("", "must not be empty"),
                                      ("/dev/null", "is a device, not a folder"),
                                      ("dangling", "is a symbolic link to")])
def test_bad_output_folders_are_refused_first(paths, capsys, command, out, why):
    argv = [a.format(out=out) for a in COMMANDS[command]]
    option = argv[argv.index(out) - 1]
    err = _refused(capsys, argv, option)
    assert why in err
    assert sorted(p.name for p in paths.iterdir()) == ["dangling"]  # nothing was made
    assert not os.path.exists(paths / "missing")


@pytest.mark.parametrize("out, why", [("/dev/null", "is a device or other special file"),
                                      ("", "must name the output files"),
                                      (".", "must name the output files")])
def test_envelope_out_must_be_a_path_for_its_files(paths, capsys, out, why):
    err = _refused(capsys, ["envelope", "--ice-times", "0", "--out", out], "--out")
    assert why in err
    assert not Path("/dev/null.npz").exists() or Path("/dev/null.npz").stat().st_size == 0


def test_envelope_out_beside_a_dangling_link(paths, capsys):
    (paths / "map.npz").symlink_to(paths / "missing" / "map.npz")
    err = _refused(capsys, ["envelope", "--ice-times", "0", "--out", "map"], "--out")
    assert "map.npz cannot be written: it is a symbolic link to" in err


@pytest.mark.parametrize("record, why", [("", "must not be empty"),
                                         ("/dev/null", "is a device, not a file"),
                                         ("dangling", "is a symbolic link to"),
                                         (".", "names a folder")])
def test_realtime_record_is_checked(paths, capsys, record, why):
    err = _refused(capsys, ["realtime", "--record", record, "--fast", "--duration", "0.1"],
                   "--record")
    assert why in err


def test_library_checks(tmp_path):
    f = tmp_path / "f.csv"
    assert check_writable_file(f) == f  # a new file in a writable folder
    f.write_text("x")
    assert check_writable_file(f) == f  # an existing file is replaced atomically
    for bad in ("", "/dev/null", str(tmp_path)):
        with pytest.raises(OutputFolderError):
            check_writable_file(bad)
    (tmp_path / "link").symlink_to(tmp_path)  # a link to a folder is a folder
    assert check_writable_dir(tmp_path / "link" / "sub") == tmp_path / "link" / "sub"
    with pytest.raises(OutputFolderError, match="is a file, not a folder"):
        check_writable_dir(f / "sub")
