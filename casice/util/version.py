"""The package's version, on the bottom floor so that every floor can stamp it into what it
writes (generated C, the report) without importing the public API above it."""

__version__ = "0.1.0"
