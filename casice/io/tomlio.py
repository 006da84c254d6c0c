"""One reader and validator for casice's TOML data files (aircraft, icing, scenario, criteria).

Every loader reads its file with :func:`read_toml` and walks it with :class:`Table`, so every
problem is reported the same way, on one line that names the file, the key, the value and what
was expected::

    my_jet.toml: key 'geometry.b_m' must be in [1, 120] m, got 1e+200
    my_jet.toml: key 'engines.throtle' is unknown (did you mean 'throttle'?); valid keys ...
    my_jet.toml: not UTF-8 text: byte 0xff at line 3, column 7 (TOML files must be UTF-8)

Each loader raises its own subclass of :class:`DataFileError` (``AircraftDataError``,
``IcingDataError``, ``ScenarioError``, ``CriteriaDataError``), so callers can catch one class
for all data files or the loader's class for one kind.
"""

from __future__ import annotations

import difflib
import errno
import math
import os
import stat
import sys
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "MAX_FILE_BYTES",
    "DataFileError",
    "Range",
    "Table",
    "locate",
    "parse_toml_bytes",
    "ranges_markdown",
    "read_toml",
    "show",
    "suggest",
]

#: Largest data file read [bytes]. The largest shipped file (the criteria) is about 30 kB; the
#: limit keeps a wrong path (a log, a device, a disk image) from being read into memory.
MAX_FILE_BYTES: int = 4 * 1024 * 1024

_MISSING: Any = object()


class DataFileError(ValueError):
    """A casice data file that cannot be used; the message is one line naming file and key."""


# --------------------------------------------------------------------------- ranges
@dataclass(frozen=True)
class Range:
    """A finite, physically plausible interval for one numeric key.

    Parameters
    ----------
    lo, hi : float
        Bounds, in the key's unit (``-inf``/``inf`` for a one-sided range; the value itself
        must be finite in any case).
    unit : str
        Unit shown in messages and the docs ("" for non-dimensional).
    why : str
        One phrase: why the bounds are where they are (for the docs table).
    lo_open, hi_open : bool
        Exclude the bound itself (``(0, 0.1]`` is ``Range(0, 0.1, lo_open=True)``).
    """

    lo: float
    hi: float
    unit: str = ""
    why: str = ""
    lo_open: bool = False
    hi_open: bool = False

    def contains(self, v: float) -> bool:
        """True if the finite number ``v`` lies in the range."""
        above = v > self.lo if self.lo_open else v >= self.lo
        below = v < self.hi if self.hi_open else v <= self.hi
        return math.isfinite(v) and above and below

    def text(self) -> str:
        """The range as written in messages and docs: ``[1, 120] m``, ``> 0 s``, ``>= 0``."""
        u = f" {self.unit}" if self.unit else ""
        if math.isinf(self.hi) and math.isinf(self.lo):
            return "finite"
        if math.isinf(self.hi):
            return f"{'>' if self.lo_open else '>='} {_g(self.lo)}{u}"
        if math.isinf(self.lo):
            return f"{'<' if self.hi_open else '<='} {_g(self.hi)}{u}"
        return (f"{'(' if self.lo_open else '['}{_g(self.lo)}, {_g(self.hi)}"
                f"{')' if self.hi_open else ']'}{u}")

    def violation(self, v: float) -> str | None:
        """What is wrong with the finite number ``v`` ("must be ..., got v"), or None."""
        if self.contains(v):
            return None
        positive = self.lo > 0 or (self.lo == 0 and self.lo_open)
        if positive and v <= 0:
            if self.lo == 0 and math.isinf(self.hi):
                return f"must be > 0, got {_g(v)}"
            return f"must be positive, got {_g(v)} (allowed: {self.text()})"
        if math.isinf(self.lo) or math.isinf(self.hi):
            return f"must be {self.text()}, got {_g(v)}"
        if self.lo_open or self.hi_open:  # say which bound is excluded, in words
            u = f" {self.unit}" if self.unit else ""
            lo = f"{_g(self.lo)}" + (" (exclusive)" if self.lo_open and not self.hi_open
                                     else "")
            hi = f"{_g(self.hi)}{u}" + (" (exclusive)" if self.hi_open and not self.lo_open
                                        else "")
            both = " (both exclusive)" if self.lo_open and self.hi_open else ""
            return f"must be between {lo} and {hi}{both}, got {_g(v)}"
        return f"must be in {self.text()}, got {_g(v)}"


def _g(v: float) -> str:
    """A number for a message: short, exact for the round numbers people type."""
    if isinstance(v, int) and not isinstance(v, bool):
        return str(v) if abs(v) < 10**15 else f"{float(v):g}"
    return f"{v:g}" if math.isfinite(v) and (v == 0 or 1e-4 <= abs(v) < 1e15) else repr(v)


def show(v: Any, limit: int = 60) -> str:
    """A value for a message, on one line and at most ``limit`` characters."""
    if isinstance(v, float):
        return _g(v)
    if isinstance(v, dict):
        s = "a table {" + ", ".join(map(str, list(v)[:4])) + (", ..." if len(v) > 4 else "") + "}"
    else:
        s = repr(v)
    s = s.replace("\n", "\\n")
    return s if len(s) <= limit else s[: limit - 3] + "..."


def suggest(key: str, valid: Iterable[str]) -> str | None:
    """The valid key closest to a misspelt one (difflib; case-insensitive), or None."""
    valid = list(valid)
    lower = {v.lower(): v for v in valid}
    if key.lower() in lower:
        return lower[key.lower()]
    hit = difflib.get_close_matches(key, valid, n=1, cutoff=0.7)
    if not hit:
        hit = difflib.get_close_matches(key.lower(), list(lower), n=1, cutoff=0.7)
        hit = [lower[h] for h in hit]
    return hit[0] if hit else None


def ranges_markdown(ranges: dict[str, Range]) -> str:
    """A markdown table ``| key | unit | range | why |`` of ``ranges`` (for the docs)."""
    rows = ["| key | unit | range | why |", "|---|---|---|---|"]
    for key, r in ranges.items():
        plain = Range(r.lo, r.hi, "", "", r.lo_open, r.hi_open).text()
        rows.append(f"| `{key}` | {r.unit or '-'} | {plain} | {r.why} |")
    return "\n".join(rows)


# --------------------------------------------------------------------------- reading
def locate(name_or_path: str | os.PathLike[str], directory: Path, kind: str,
           error: type[DataFileError]) -> Path:
    """The file a loader argument means: a shipped name in ``directory`` or a path.

    A string that ends in ``.toml``, contains a path separator or names an existing file or
    directory is a path; anything else is the stem of a shipped file.

    Raises
    ------
    DataFileError
        (as ``error``) an unknown shipped name; the message lists the available ones.
    """
    s = os.fspath(name_or_path)
    path = Path(s)
    try:
        if s.endswith(".toml") or "/" in s or "\\" in s or os.path.lexists(s):
            return path
        cand = directory / f"{s}.toml"
        if cand.is_file():
            return cand
    except (OSError, ValueError):  # an embedded NUL byte, a name too long for the system
        return path  # read_toml reports it, naming the file
    names = sorted(p.stem for p in directory.glob("*.toml"))
    close = suggest(s, names)
    hint = f" (did you mean {close!r}?)" if close else ""
    raise error(f"unknown {kind} {s!r}{hint}; available: {', '.join(names)} "
                f"(or give the path of a .toml file)")


def read_toml(path: str | os.PathLike[str], error: type[DataFileError] = DataFileError
              ) -> dict[str, Any]:
    """Read one TOML file; every failure is one line naming the file, raised as ``error``.

    Handles a missing file, a broken symbolic link or a link loop, a directory or other
    non-regular file, an unreadable or oversized file (> :data:`MAX_FILE_BYTES`), an empty
    file, text that is not UTF-8 (a UTF-8 byte-order mark is accepted) and TOML syntax errors.

    Parameters
    ----------
    path
        The file.
    error
        The loader's error class (a :class:`DataFileError` subclass).

    Returns
    -------
    dict
        The parsed document.
    """
    p = os.fspath(path)
    try:
        st = os.stat(p)
    except OSError as exc:
        shown = p if len(p) <= 255 else f"{p[:60]}...({len(p)} characters)"
        raise error(f"{shown}: {_os_reason(p, exc)}") from None
    except ValueError:  # embedded NUL byte
        raise error(f"{p!r}: not a valid file name (it contains a NUL byte)") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"{p}: is a directory, not a TOML file")
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{p}: is not a regular file (a device, socket or pipe)")
    if st.st_size > MAX_FILE_BYTES:
        raise error(f"{p}: is {st.st_size} bytes, larger than a casice data file can be "
                    f"({MAX_FILE_BYTES} bytes)")
    try:
        with open(p, "rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise error(f"{p}: {_os_reason(p, exc)}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise error(f"{p}: larger than a casice data file can be ({MAX_FILE_BYTES} bytes)")
    return parse_toml_bytes(raw, p, error)


def parse_toml_bytes(raw: bytes, name: str, error: type[DataFileError] = DataFileError
                     ) -> dict[str, Any]:
    """Decode and parse TOML bytes read from ``name`` (see :func:`read_toml`)."""
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        col = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise error(f"{name}: not UTF-8 text: byte 0x{raw[exc.start]:02x} at line {line}, "
                    f"column {col} (TOML files must be UTF-8)") from None
    if not text.strip():
        raise error(f"{name}: is empty")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{name}: not valid TOML: {_one_line(str(exc))}") from None
    except RecursionError:
        raise error(f"{name}: not valid TOML for casice: arrays or tables nested too deeply"
                    ) from None
    except ValueError as exc:  # e.g. an integer with more than 4300 digits
        raise error(f"{name}: not valid TOML for casice: {_one_line(str(exc))}") from None
    return data


def _os_reason(p: str, exc: OSError) -> str:
    if exc.errno == errno.ELOOP:
        return "cannot read: symbolic link loop"
    if exc.errno == errno.ENAMETOOLONG:
        return "file name too long"
    if isinstance(exc, FileNotFoundError):
        if os.path.islink(p):
            return f"no such file (broken symbolic link to {os.readlink(p)!r})"
        return "no such file"
    if isinstance(exc, PermissionError):
        return "cannot read: permission denied"
    return f"cannot read: {exc.strerror or exc}"


def _one_line(s: str) -> str:
    return " ".join(s.split())


# --------------------------------------------------------------------------- tables
class Table:
    """Typed, range-checked access to one TOML table, with errors in the common format.

    Parameters
    ----------
    data
        The table (a dict); anything else is an error naming ``key``.
    file
        The file name for messages.
    key
        Dotted key of the table ("" for the top level, ``inputs[0]`` for an array element).
    error
        The loader's error class.
    header
        How the table is named in "valid keys in ..." (default ``[key]``; "" for the top
        level).
    """

    def __init__(self, data: Any, file: str, key: str = "",
                 error: type[DataFileError] = DataFileError, header: str | None = None):
        self.file, self.key, self.error = file, key, error
        self.header = header if header is not None else (f"[{key}]" if key else "")
        if not isinstance(data, dict):
            raise error(f"{file}: key '{key}' must be a table, got {show(data)}")
        self.data: dict[str, Any] = data

    # -- naming and errors
    def path(self, k: str) -> str:
        """Dotted name of key ``k`` of this table."""
        return f"{self.key}.{k}" if self.key else k

    def fail(self, k: str, what: str) -> DataFileError:
        """Error ``FILE: key 'table.k' WHAT`` (WHAT says what was expected and what was got)."""
        return self.error(f"{self.file}: key '{self.path(k)}' {what}")

    def fail_value(self, k: str, expected: str, value: Any = _MISSING) -> DataFileError:
        """Error ``FILE: key 'table.k' must be EXPECTED, got VALUE``."""
        v = self.data.get(k) if value is _MISSING else value
        return self.fail(k, f"must be {expected}, got {show(v)}")

    def missing(self, k: str, why: str = "") -> DataFileError:
        """Error for a required key that is absent."""
        return self.fail(k, "is missing" + (f" ({why})" if why else ""))

    # -- presence
    def has(self, k: str) -> bool:
        """True if key ``k`` is present."""
        return k in self.data

    def __contains__(self, k: object) -> bool:
        return k in self.data

    def __iter__(self) -> Iterator[str]:
        return iter(self.data)

    def keys(self) -> list[str]:
        """The keys present, in file order."""
        return list(self.data)

    def only(self, allowed: Iterable[str], hint: str = "", what: str = "is unknown") -> None:
        """Refuse any key not in ``allowed``, suggesting the closest valid one.

        The message is ``FILE: key 'table.k' WHAT (did you mean 'x'?)HINT; valid keys in
        [table]: ...``.

        Parameters
        ----------
        allowed
            The valid keys of this table.
        hint
            Appended after the suggestion (e.g. ``"; target 'de' takes 'amplitude_deg'"``).
        what
            What the key is ("is unknown", "is not a us-convention derivative name").
        """
        allowed = list(allowed)
        for k in self.data:
            if k not in allowed:
                close = suggest(k, allowed)
                maybe = f" (did you mean '{close}'?)" if close else ""
                where = f"valid keys in {self.header}" if self.header else "valid top-level keys"
                raise self.fail(k, f"{what}{maybe}{hint}; {where}: "
                                   f"{', '.join(sorted(allowed)) or 'none'}")

    def exclusive(self, *keys: str) -> None:
        """Refuse more than one of ``keys`` being present (alternatives for one quantity)."""
        there = [k for k in keys if k in self.data]
        if len(there) > 1:
            raise self.fail(there[0], f"and '{self.path(there[1])}' are both given; give one of "
                                      f"{', '.join(keys)}")

    # -- scalars
    def num(self, k: str, rng: Range | None = None, default: Any = _MISSING, *,
            integer: bool = False, why_missing: str = "") -> float:
        """A finite number (int or float, not bool) within ``rng``.

        Parameters
        ----------
        k
            Key.
        rng
            Allowed range (None: any finite number).
        default
            Returned when the key is absent (not range-checked); absent and no default is an
            error.
        integer
            Require a whole number.
        why_missing
            Appended to the "is missing" message.
        """
        if k not in self.data:
            if default is _MISSING:
                raise self.missing(k, why_missing)
            return default
        return self.check_num(k, self.data[k], rng, integer=integer)

    def opt_num(self, k: str, rng: Range | None = None, *, integer: bool = False
                ) -> float | None:
        """:meth:`num`, or None when the key is absent."""
        return self.num(k, rng, None, integer=integer)

    def check_num(self, name: str, v: Any, rng: Range | None = None, *,
                  integer: bool = False) -> float:
        """Check one value ``v`` reported as key ``name`` of this table (``name`` may carry an
        index, ``y_m[1]``)."""
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.fail_value(name, "a whole number" if integer else "a number", v)
        try:
            f = float(v)
        except OverflowError:
            raise self.fail(name, f"must be a finite number, got an integer of {len(str(v))} "
                                  "digits") from None
        if not math.isfinite(f):
            raise self.fail_value(name, "a finite number", v)
        if integer and f != int(f):
            raise self.fail_value(name, "a whole number", v)
        if rng is not None:
            bad = rng.violation(f)
            if bad:
                raise self.fail(name, bad)
        return f

    def text(self, k: str, default: Any = _MISSING, choices: Iterable[str] | None = None,
             max_len: int = 10_000) -> str:
        """A string (one of ``choices`` if given; a near miss is suggested)."""
        if k not in self.data:
            if default is _MISSING:
                raise self.missing(k)
            return default
        v = self.data[k]
        if not isinstance(v, str):
            raise self.fail_value(k, "a string", v)
        if len(v) > max_len:
            raise self.fail(k, f"must be at most {max_len} characters, got {len(v)}")
        if choices is not None:
            choices = list(choices)
            if v not in choices:
                close = suggest(v, choices)
                hint = f" (did you mean {close!r}?)" if close else ""
                raise self.fail(k, f"must be one of {', '.join(choices)}, got {show(v)}{hint}")
        return v

    def flag(self, k: str, default: Any = _MISSING) -> bool:
        """A boolean (``true``/``false``)."""
        if k not in self.data:
            if default is _MISSING:
                raise self.missing(k)
            return default
        v = self.data[k]
        if not isinstance(v, bool):
            raise self.fail_value(k, "true or false", v)
        return v

    # -- lists
    def items(self, k: str, default: Any = _MISSING, *, length: int | None = None,
              min_len: int = 1, max_len: int = 100_000, what: str = "a list") -> list[Any]:
        """A list of raw entries with a checked length."""
        if k not in self.data:
            if default is _MISSING:
                raise self.missing(k)
            return default
        v = self.data[k]
        n = "" if length is None else f" of {length}"
        if not isinstance(v, list):
            raise self.fail_value(k, f"{what}{n}", v)
        if length is not None and len(v) != length:
            raise self.fail(k, f"must have {length} entries, got {len(v)}: {show(v)}")
        if len(v) < min_len:
            raise self.fail(k, f"must have at least {min_len} entries, got {len(v)}")
        if len(v) > max_len:
            raise self.fail(k, f"must have at most {max_len} entries, got {len(v)}")
        return v

    def nums(self, k: str, rng: Range | None = None, default: Any = _MISSING, *,
             length: int | None = None, min_len: int = 1, max_len: int = 100_000,
             increasing: bool = False) -> tuple[float, ...]:
        """A list of finite numbers, each within ``rng`` (errors name ``k[i]``)."""
        if k not in self.data:
            if default is _MISSING:
                raise self.missing(k)
            return default
        v = self.items(k, length=length, min_len=min_len, max_len=max_len,
                       what="a list of numbers")
        out = tuple(self.check_num(f"{k}[{i}]", e, rng) for i, e in enumerate(v))
        if increasing:
            for i in range(1, len(out)):
                if not out[i] > out[i - 1]:
                    raise self.fail(k, f"must be strictly increasing, got {_g(out[i - 1])} "
                                       f"then {_g(out[i])} at entries {i - 1}, {i}")
        return out

    def pair(self, k: str, rng: Range | None = None, default: Any = _MISSING
             ) -> tuple[float, float]:
        """``[min, max]``: two finite numbers within ``rng`` with min < max."""
        if k not in self.data:
            if default is _MISSING:
                raise self.missing(k)
            return default
        v = self.data[k]
        if not isinstance(v, list) or len(v) != 2:
            raise self.fail_value(k, "a list of two numbers [min, max]", v)
        lo, hi = (self.check_num(f"{k}[{i}]", e, rng) for i, e in enumerate(v))
        if not lo < hi:
            raise self.fail(k, f"must have min < max, got [{_g(lo)}, {_g(hi)}]")
        return lo, hi

    def matrix(self, k: str, rows: int, cols: int, rng: Range | None = None,
               row_what: str = "", col_what: str = "") -> tuple[tuple[float, ...], ...]:
        """A list of ``rows`` lists of ``cols`` finite numbers within ``rng``."""
        v = self.items(k, what="a list of rows")
        rw = f" ({row_what})" if row_what else ""
        cw = f" ({col_what})" if col_what else ""
        if len(v) != rows:
            raise self.fail(k, f"must have {rows} rows{rw}, got {len(v)}")
        out = []
        for i, row in enumerate(v):
            if not isinstance(row, list) or len(row) != cols:
                raise self.fail_value(f"{k}[{i}]", f"a list of {cols} numbers{cw}", row)
            out.append(tuple(self.check_num(f"{k}[{i}][{j}]", e, rng) for j, e in
                             enumerate(row)))
        return tuple(out)

    # -- nesting
    def sub(self, k: str, required: bool = True, header: str | None = None) -> Table:
        """Sub-table ``k`` (an empty one when absent and not required)."""
        if k not in self.data:
            if required:
                raise self.error(f"{self.file}: table [{self.path(k)}] is missing")
            return Table({}, self.file, self.path(k), self.error, header)
        return Table(self.data[k], self.file, self.path(k), self.error, header)

    def array(self, k: str, max_len: int = 10_000) -> list[Table]:
        """Array of tables ``[[k]]`` (empty when absent); elements are named ``k[i]``."""
        if k not in self.data:
            return []
        v = self.data[k]
        if not isinstance(v, list):
            raise self.fail_value(k, f"an array of tables ([[{self.path(k)}]])", v)
        if len(v) > max_len:
            raise self.fail(k, f"must have at most {max_len} entries, got {len(v)}")
        return [Table(e, self.file, f"{self.path(k)}[{i}]", self.error,
                      f"[[{self.path(k)}]]") for i, e in enumerate(v)]

    def strings(self, k: str | None = None) -> dict[str, str]:
        """A table of free-form strings (``[sources]``): any key, every value a string."""
        t = self if k is None else self.sub(k, required=False)
        for key, v in t.data.items():
            if not isinstance(v, str):
                raise t.fail_value(key, "a string", v)
        return dict(t.data)

    def check(self, ok: bool, k: str, what: str) -> None:
        """Raise ``FILE: key 'table.k' WHAT`` unless ``ok``."""
        if not ok:
            raise self.fail(k, what)
