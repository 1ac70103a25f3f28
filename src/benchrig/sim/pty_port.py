"""A pseudo-terminal whose slave path a driver opens like a USB serial port; the twin holds the
master end (raw mode, so no echo or line editing gets between the bytes)."""

from __future__ import annotations

import contextlib
import errno
import os
import select
import threading
import tty


class PtyPort:
    """Master/slave pty pair: ``path`` for the driver, byte I/O for the twin."""

    def __init__(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        self._master: int | None = master
        self._slave: int | None = slave
        self.path = os.ttyname(slave)
        self._lock = threading.Lock()
        self.dropped_bytes = 0

    @property
    def connected(self) -> bool:
        """False once hung up or closed."""
        return self._master is not None

    def read(self, timeout_s: float) -> bytes:
        """Bytes the driver wrote, waiting up to ``timeout_s`` (b"" if none or hung up)."""
        master = self._master
        if master is None:
            return b""
        try:
            ready, _, _ = select.select([master], [], [], timeout_s)
        except (OSError, ValueError):
            return b""
        if not ready:
            return b""
        try:
            return os.read(master, 4096)
        except BlockingIOError:
            return b""
        except OSError as err:
            if err.errno == errno.EIO:  # no one has the slave open: nothing to read
                return b""
            raise

    def write(self, data: bytes) -> bool:
        """Write to the driver; False (bytes dropped) if the pty buffer is full or hung up."""
        with self._lock:
            master = self._master
            if master is None:
                return False
            try:
                written = os.write(master, data)
            except (BlockingIOError, OSError):
                self.dropped_bytes += len(data)
                return False
            if written < len(data):
                self.dropped_bytes += len(data) - written
            return True

    def hangup(self) -> None:
        """The device vanishes: close both ends (the driver's reads fail with EIO)."""
        with self._lock:
            for name in ("_master", "_slave"):
                fd = getattr(self, name)
                setattr(self, name, None)
                if fd is not None:
                    with contextlib.suppress(OSError):
                        os.close(fd)

    def close(self) -> None:
        """Close every fd (safe to call twice)."""
        self.hangup()
