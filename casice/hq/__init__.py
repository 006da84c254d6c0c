"""hq: see docs/architecture.md."""
