"""trimming: see docs/architecture.md."""
