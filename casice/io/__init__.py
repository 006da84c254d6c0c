"""Floor 1: files - the TOML reader, atomic writes, CSV and Markdown tables.

Re-exports the public names of its modules, imported on first use (docs/architecture.md).
"""

from importlib import import_module as _import_module

#: public name -> the module of this package that defines it
_EXPORTS: dict[str, str] = {
    "DataFileError": "tomlio",
    "MAX_FILE_BYTES": "tomlio",
    "OutputFolderError": "fileio",
    "Range": "tomlio",
    "Table": "tomlio",
    "atomic_write_bytes": "fileio",
    "atomic_write_text": "fileio",
    "check_writable_dir": "fileio",
    "check_writable_file": "fileio",
    "csv_text": "fileio",
    "json_ready": "fileio",
    "locate": "tomlio",
    "markdown_table": "tables",
    "parse_toml_bytes": "tomlio",
    "ranges_markdown": "tomlio",
    "read_toml": "tomlio",
    "recording": "fileio",
    "show": "tomlio",
    "suggest": "tomlio",
    "write_csv": "fileio",
    "write_json": "fileio",
    "write_markdown": "tables",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    return getattr(_import_module(f".{module}", __name__), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
