"""The error raised when a wire piece cannot be made on the machine."""

from __future__ import annotations


class FabricationError(ValueError):
    """A piece violates a machine limit or a fabrication input is unusable; the message says
    which rod, bend or file and by how much."""
