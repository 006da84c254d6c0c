"""Subcommands of the ``casice`` CLI, one module each.

Each module defines ``register(subparsers)`` that adds its parser and sets ``func`` to a callable
``(args) -> int``. Shared option helpers live in :mod:`casice.commands.common`.
"""

#: Command modules, in the order ``casice --help`` lists them.
__all__ = ["MODULES"]

MODULES: tuple[str, ...] = ("report", "trim", "envelope", "modes", "simulate", "codegen",
                            "fmu", "realtime", "explore", "uq", "sweep", "escape",
                            "encounter", "scenarios")
