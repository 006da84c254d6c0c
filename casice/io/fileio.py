"""File output for the library: atomic writes, CSV and JSON-ready values.

Every file casice writes goes through :func:`atomic_write_bytes`: the data go to a temporary
file in the destination folder, which then replaces the destination in one ``os.replace``, so
a reader (or an interrupted run) never sees half a file. The temporary file is created by
``tempfile.mkstemp`` (mode 0600); before the rename it gets the mode an ordinary ``open`` would
have given it, ``0o666 & ~umask`` (0644 under the usual umask 022).

This module is below the command line: the CLI (:mod:`casice.commands`) and the report use it,
it imports nothing from them.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import stat
import tempfile
import threading
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..util import interrupt
from .tomlio import show

__all__ = [
    "recording",
    "OutputFolderError",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_writable_dir",
    "check_writable_file",
    "csv_text",
    "json_ready",
    "write_csv",
    "write_json",
]

_UMASK_LOCK = threading.Lock()


def _umask() -> int:
    """The process umask, read without changing it where the system allows (Linux /proc)."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass  # no /proc (not Linux) or an unreadable line: read it the portable way below
    with _UMASK_LOCK:  # elsewhere: set and restore (a short window other threads could see)
        old = os.umask(0o022)
        os.umask(old)
    return old


_RECORDERS: list[set[Path]] = []


class recording:  # noqa: N801 - used as a context manager, like open()
    """Collect the paths of every file written atomically inside the ``with`` block.

    ``with recording() as written: ...`` leaves the resolved paths in the set ``written``
    (the report's manifest of the files it owns).
    """

    def __enter__(self) -> set[Path]:
        self.files: set[Path] = set()
        _RECORDERS.append(self.files)
        return self.files

    def __exit__(self, *exc: object) -> None:
        _RECORDERS.remove(self.files)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write bytes to a file atomically: a temporary file in the same folder, then rename.

    Parameters
    ----------
    path
        Destination file; missing parent folders are created.
    data
        The file's content.

    Notes
    -----
    The file gets mode ``0o666 & ~umask`` (0644 under umask 022), like a file opened with
    ``open(path, "w")``. On any error, including ``KeyboardInterrupt``, the temporary file is
    removed and the destination is left as it was; the temporary file is registered with
    :mod:`casice.util.interrupt`, whose watchdog removes it if it ends the process mid-write.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    interrupt.register_temp(tmp)  # removed by the interrupt watchdog if it ends the process
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
        for rec in _RECORDERS:
            rec.add(Path(path).resolve())
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    finally:
        interrupt.unregister_temp(tmp)


def atomic_write_text(path: str | Path, text: str, encoding: str = "utf-8") -> None:
    """Write text to a file atomically (see :func:`atomic_write_bytes`).

    Parameters
    ----------
    path
        Destination file; missing parent folders are created.
    text
        The file's content, written as is (no newline translation).
    encoding
        Text encoding (default UTF-8).
    """
    atomic_write_bytes(path, text.encode(encoding))


def _csv_cell(v: Any) -> Any:
    if isinstance(v, (list, tuple)):
        return ";".join(repr(float(x)) if isinstance(x, float) else str(x) for x in v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    if v is None:
        return ""
    return v


def csv_text(rows: Sequence[Mapping[str, Any]], columns: Sequence[str] | None = None) -> str:
    """Rows (dicts) as CSV text at full precision.

    Parameters
    ----------
    rows
        One mapping per row; a missing key is an empty cell.
    columns
        Column order (default: the keys of the first row).

    Returns
    -------
    str
        Header line and one line per row. Floats are written with ``repr`` (round-trip
        precision), non-finite floats and None as empty cells, lists as ``a;b``.
    """
    cols = list(columns or (rows[0].keys() if rows else []))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([_csv_cell(r.get(c)) for c in cols])
    return buf.getvalue()


def write_csv(path: str | Path, rows: Sequence[Mapping[str, Any]],
              columns: Sequence[str] | None = None) -> Path:
    """Write rows (dicts) as CSV atomically (see :func:`csv_text`); returns the path."""
    atomic_write_text(path, csv_text(rows, columns))
    return Path(path)


def json_ready(obj: Any) -> Any:
    """A copy of ``obj`` that ``json.dumps`` writes as standard JSON.

    Non-finite floats become None (``null``), NumPy scalars and arrays become Python numbers
    and lists, tuples become lists, mapping keys become strings; dataclass-like objects with a
    ``to_dict()`` method are converted through it.
    """
    if isinstance(obj, bool) or obj is None or isinstance(obj, (str, int)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, Mapping):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if hasattr(obj, "to_dict"):
        return json_ready(obj.to_dict())
    if hasattr(obj, "tolist"):  # numpy scalar or array
        return json_ready(obj.tolist())
    return obj


def write_json(path: str | Path, obj: Any, indent: int = 2) -> Path:
    """Write ``json_ready(obj)`` as indented JSON atomically; returns the path."""
    atomic_write_text(path, json.dumps(json_ready(obj), indent=indent) + "\n")
    return Path(path)


# --------------------------------------------------------------------------- output folders
class OutputFolderError(ValueError):
    """An output folder files cannot be written into; the message is one line with the reason."""


def _dangling(path: Path) -> str | None:
    """The target of ``path`` if it is a symbolic link to nothing, else None."""
    try:
        if stat.S_ISLNK(os.lstat(path).st_mode):
            return os.readlink(path)
    except (OSError, ValueError):
        pass  # nothing there, or not a path the system can stat: not a dangling link
    return None


def _kind(mode: int) -> str:
    """What a non-folder is, for a message."""
    if stat.S_ISREG(mode):
        return "a file"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISFIFO(mode):
        return "a named pipe"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a folder"


def check_writable_file(path: str | os.PathLike[str]) -> Path:
    """Check, before any work, that the file ``path`` can be written (created or replaced
    atomically).

    Refused: an empty path, a folder, a device (``/dev/null``), a named pipe or socket, a
    symbolic link to nothing, and a path whose folder :func:`check_writable_dir` refuses.
    Nothing is created or left behind.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    OutputFolderError
        One line naming the path and the reason.
    """
    text = os.fspath(path)
    text = text if isinstance(text, str) else os.fsdecode(text)
    if not text:
        raise OutputFolderError("the output file must not be empty")
    bad = f"output file {_path_text(text)} cannot be written"
    target = Path(text)
    if text.endswith(os.sep) or target.name in ("", ".", ".."):
        raise OutputFolderError(f"{bad}: it names a folder, not a file")
    dangling = _dangling(target)
    if dangling is not None and not os.path.exists(target):
        raise OutputFolderError(f"{bad}: it is a symbolic link to {_path_text(dangling)}, "
                                "which does not exist")
    try:
        st = os.stat(target)
    except (FileNotFoundError, NotADirectoryError):
        st = None
    except (OSError, ValueError) as exc:
        raise OutputFolderError(f"{bad}: {getattr(exc, 'strerror', None) or exc}") from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise OutputFolderError(f"{bad}: it is a folder")
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise OutputFolderError(f"{bad}: it is {_kind(st.st_mode)}, not a file")
    check_writable_dir(target.parent)
    return target


def _path_text(path: str | os.PathLike[str]) -> str:
    """A path for a message: whole, quoted only if it has spaces or unprintable characters."""
    s = os.fspath(path)
    s = s if isinstance(s, str) else os.fsdecode(s)
    if s and s.isprintable() and " " not in s and len(s) <= 1000:
        return s
    return show(s, limit=1000)


def check_writable_dir(path: str | os.PathLike[str]) -> Path:
    """Check, before any work, that files can be written into the folder ``path``.

    Nothing is created or left behind: the folder itself, or the deepest folder on the way to
    it that exists, is probed with a temporary file or folder that is removed at once. This
    finds what a permission check alone misses as root (``/proc``, ``/sys``, read-only mounts).

    Parameters
    ----------
    path
        The output folder (it may not exist yet).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    OutputFolderError
        One line naming the path and the reason: empty, a file (or a path below one), not
        writable, or a name the system refuses (too long, a symlink loop, a NUL byte).
    """
    text = os.fspath(path)
    text = text if isinstance(text, str) else os.fsdecode(text)
    if not text:
        raise OutputFolderError("the output folder must not be empty")
    bad = f"output folder {_path_text(text)} is not writable"
    target = Path(text)  # relative stays relative: the messages name what the user wrote
    cur = target
    while True:
        try:
            st = os.stat(cur)
            break
        except (FileNotFoundError, NotADirectoryError):
            dangling = _dangling(cur)
            if dangling:  # mkdir would fail on it after the whole run
                where = "it" if cur == target else _path_text(cur)
                raise OutputFolderError(f"{bad}: {where} is a symbolic link to "
                                        f"{_path_text(dangling)}, which does not exist"
                                        ) from None
            if cur.parent == cur:  # "/" or "." (the working folder) itself is missing
                raise OutputFolderError(f"{bad}: {_path_text(cur)} does not exist") from None
            cur = cur.parent
        except (OSError, ValueError) as exc:  # too long, symlink loop, NUL byte, no access
            raise OutputFolderError(f"{bad}: {getattr(exc, 'strerror', None) or exc}") from None
    if not stat.S_ISDIR(st.st_mode):
        where = "it" if cur == target else _path_text(cur)
        raise OutputFolderError(f"{bad}: {where} is {_kind(st.st_mode)}, not a folder")
    try:
        if cur == target:
            fd, probe = tempfile.mkstemp(prefix=".casice-probe-", dir=cur)
            os.close(fd)
            os.unlink(probe)
        else:
            os.rmdir(tempfile.mkdtemp(prefix=".casice-probe-", dir=cur))
    except OSError as exc:
        what = ("files cannot be written in it" if cur == target
                else f"no folder can be created in {_path_text(cur)}")
        raise OutputFolderError(f"{bad}: {what} ({exc.strerror or exc})") from None
    return Path(text)
