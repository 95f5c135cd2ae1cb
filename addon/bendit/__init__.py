"""Bend-It: design and fabrication of kinetic wire characters.

Everything in this package except :mod:`bendit.blender` runs without Blender.
"""

__version__ = "0.1.0"

bl_info = {
    "name": "Bend-It",
    "author": "Bend-It team",
    "version": (0, 1, 0),
    "blender": (4, 2, 0),
    "location": "View3D > Sidebar > Bend-It",
    "description": "Design cable-driven kinetic wire characters from rigs or curves",
    "category": "Animation",
}


def register() -> None:
    """Blender entry point (extension and legacy add-on)."""
    from .blender import register as _register

    _register()


def unregister() -> None:
    from .blender import unregister as _unregister

    _unregister()
