"""Floor 0: process plumbing (Ctrl-C and SIGTERM, JIT options, the version) and the glossary
the report and the explorer share.

Re-exports the public names of its modules, imported on first use (docs/architecture.md).
"""

from importlib import import_module as _import_module

#: public name -> the module of this package that defines it
_EXPORTS: dict[str, str] = {
    "EXIT_CODES": "interrupt",
    "GLOSSARY": "glossary",
    "JIT_FLAGS": "jit",
    "JitError": "jit",
    "check": "interrupt",
    "exit_status": "interrupt",
    "glossary_html": "glossary",
    "glossary_markdown": "glossary",
    "install": "interrupt",
    "jit_options": "jit",
    "pending": "interrupt",
    "register_temp": "interrupt",
    "unregister_temp": "interrupt",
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
