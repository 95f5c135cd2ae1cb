"""A device on a real pseudo-terminal: pyserial opens the slave, the emulator owns the master.

Subclasses implement ``on_bytes(data, t)`` (called from the emulator thread with each chunk
and its arrival time, ``time.monotonic()``) and may ``reply(bytes)``.
"""

from __future__ import annotations

import os
import pty
import select
import threading
import time
import tty

import serial


class PtyDevice:
    def __init__(self) -> None:
        self.master, self.slave = pty.openpty()
        tty.setraw(self.slave)
        self.path = os.ttyname(self.slave)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self.closed = False

    def open_serial(self, **kwargs) -> serial.Serial:
        return serial.Serial(self.path, timeout=0.05, write_timeout=1.0, **kwargs)

    def start(self) -> PtyDevice:
        self._thread.start()
        return self

    def reply(self, data: bytes) -> None:
        if not self.closed:
            os.write(self.master, data)

    def vanish(self) -> None:
        """The device goes away: the master closes, the port sees a hang-up."""
        self.closed = True
        os.close(self.master)

    def on_bytes(self, data: bytes, t: float) -> None:
        raise NotImplementedError

    def _run(self) -> None:
        while not self._stop.is_set() and not self.closed:
            try:
                ready, _, _ = select.select([self.master], [], [], 0.02)
                if not ready:
                    continue
                data = os.read(self.master, 4096)
            except OSError:
                return
            self.on_bytes(data, time.monotonic())

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        if not self.closed:
            self.closed = True
            os.close(self.master)
        os.close(self.slave)
