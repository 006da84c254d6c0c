"""linear: see docs/architecture.md."""
