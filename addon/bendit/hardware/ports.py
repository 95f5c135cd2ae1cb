"""The serial ports this computer has, for choosing ``--port``."""

from __future__ import annotations

from dataclasses import dataclass

from serial.tools import list_ports


@dataclass(frozen=True)
class PortInfo:
    device: str
    description: str
    hardware_id: str


def available_ports() -> list[PortInfo]:
    return [PortInfo(p.device, p.description or "", p.hwid or "")
            for p in sorted(list_ports.comports(), key=lambda p: p.device)]
