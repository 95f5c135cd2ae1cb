"""Settings of "Play on hardware" (``scene.bendit.hardware``) and the serial port list.

The port menu's items come from :func:`bendit.hardware.ports.available_ports`, read once and
cached (listing ports scans the system, too slow for every redraw); the refresh operator
(:func:`refresh_ports`) reads them again. A typed port (``custom_port``: a device path or a
pyserial URL) wins over the menu, for ports the system does not list (pseudo-terminals).
No ``from __future__ import annotations`` here: Blender reads these annotations as objects.
"""

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty
from bpy.types import PropertyGroup

from . import compat

NO_PORT = "NONE"
# Blender keeps only pointers to the item strings: they must stay referenced here.
_PORT_ITEMS: list[tuple[str, str, str]] = []
_LISTED: list[bool] = [False]


def refresh_ports() -> list[str]:
    """List the serial ports again; return their device names."""
    missing = False
    try:
        from ..hardware import ports as hardware_ports  # needs pyserial

        found = hardware_ports.available_ports()
    except ImportError:
        found, missing = [], True
    except Exception:  # a broken list_ports backend must not break the panel
        found = []
    _PORT_ITEMS[:] = [(p.device, p.device, p.description or p.hardware_id or p.device)
                      for p in found]
    if missing:
        _PORT_ITEMS.append((NO_PORT, "pyserial missing", "Install pyserial in Blender's Python "
                            "to list and use serial ports"))
    elif not _PORT_ITEMS:
        _PORT_ITEMS.append((NO_PORT, "No serial ports", "None found: plug the controller in "
                            "and press refresh, or type the port below"))
    _LISTED[0] = True
    return [p.device for p in found]


def port_items(_self: PropertyGroup, _context: bpy.types.Context) -> list[tuple[str, str, str]]:
    if not _LISTED[0]:
        refresh_ports()
    return _PORT_ITEMS


class BenditHardwareSettings(PropertyGroup):
    port: EnumProperty(name="Port", items=port_items,
                       description="Serial port of the servo controller")
    custom_port: StringProperty(name="Typed port", default="",
                                description="Device path or pyserial URL; used instead of "
                                            "the menu when set")
    protocol: EnumProperty(name="Protocol", default="maestro", items=[
        ("maestro", "Maestro", "Pololu Maestro compact protocol (set target 0x84)"),
        ("ssc32", "SSC-32", "Lynxmotion SSC-32 group moves timed by the frame")])
    trajectory_path: StringProperty(
        name="Trajectory", subtype="FILE_PATH", default="", options=compat.RELATIVE_PATH_OPTIONS,
        description="Servo trajectory CSV (bendit servo); empty: from the last design result")
    baud: IntProperty(name="Baud", default=9600, min=300,
                      description="Serial speed (the Maestro's USB port ignores it)")
    multi_target: BoolProperty(name="Multi-target", default=False,
                               description="Maestro Mini 12/18/24: one 0x9F command per frame")
    speed_us_s: FloatProperty(name="Speed limit (µs/s)", default=0.0, min=0.0,
                              description="Maestro speed limit per channel; 0 is unlimited")
    acceleration: IntProperty(name="Acceleration", default=0, min=0, max=255,
                              description="Maestro acceleration limit; 0 is unlimited")


def chosen_port(settings: BenditHardwareSettings) -> str:
    """The port to open: the typed one, else the menu's ('' when there is none)."""
    typed = settings.custom_port.strip()
    if typed:
        return typed
    port = settings.port
    return "" if port in ("", NO_PORT) else port
