"""Deprecated: moved to :mod:`casice.model.ice_protection`.

This path warns and goes in the next release (docs/architecture.md).
"""

from ._deprecated import shim as _shim

__getattr__, __dir__ = _shim(__name__)
