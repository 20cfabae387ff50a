"""Every fact about the suite's robots, in one package at the bottom of the layering (docs/architecture.md)."""
