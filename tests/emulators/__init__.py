"""Emulated machines for the fabrication and hardware tests (no real devices needed)."""
