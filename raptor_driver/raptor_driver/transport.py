"""Serial transport on pyserial `serial_for_url`: a tty (optionally RS-485), a pty, `loop://`."""

from __future__ import annotations

import io
import os
import select
import time

import serial
from serial.rs485 import RS485Settings

#: Bits on the wire per byte with 8N1 character framing.
BITS_PER_BYTE = 10


def wire_time(n_bytes: int, baud: int) -> float:
    """Seconds to send `n_bytes` at `baud` (8N1: 10 bits per byte)."""
    return n_bytes * BITS_PER_BYTE / baud


class PortOpenError(OSError):
    """The serial port could not be opened (missing device, no permission, bad URL, no RS-485)."""


class SerialTransport:
    """A byte pipe over one pyserial port.

    `url` is a device path (`/dev/ttyUSB0`, a pty) or a pyserial URL (`loop://`).
    With `rs485=True` the kernel drives the transceiver's RTS (DE) line around
    each transmission (serial.rs485.RS485Settings); only real ttys support it.
    """

    def __init__(
        self,
        url: str,
        baud: int,
        rs485: bool = False,
        rs485_delay_before_tx: float = 0.0,
        rs485_delay_before_rx: float = 0.0,
    ) -> None:
        try:
            self.port = serial.serial_for_url(url, baudrate=baud, timeout=0.002, write_timeout=1.0)
        except (serial.SerialException, ValueError) as exc:
            raise PortOpenError(f'cannot open serial port {url!r}: {exc}') from exc
        self.url = url
        self.baud = baud
        if rs485:
            try:
                self.port.rs485_mode = RS485Settings(
                    rts_level_for_tx=True,
                    rts_level_for_rx=False,
                    delay_before_tx=rs485_delay_before_tx,
                    delay_before_rx=rs485_delay_before_rx,
                )
            except (ValueError, OSError, NotImplementedError, serial.SerialException) as exc:
                self.port.close()
                raise PortOpenError(f'{url!r} does not support RS-485 mode: {exc}') from exc
        try:
            self._fd: int | None = self.port.fileno()
        except (io.UnsupportedOperation, AttributeError):
            self._fd = None

    def write(self, data: bytes) -> None:
        """Queue `data` for transmission."""
        self.port.write(data)

    def read(self, timeout: float) -> bytes:
        """Bytes that arrive within `timeout` s (returns as soon as any are there; b'' if none)."""
        if self._fd is None:
            end = time.monotonic() + timeout
            while True:
                n = self.port.in_waiting
                if n:
                    return self.port.read(n)
                if time.monotonic() >= end:
                    return b''
                time.sleep(min(0.0005, max(0.0, end - time.monotonic())))
        ready, _, _ = select.select([self._fd], [], [], max(0.0, timeout))
        if not ready:
            return b''
        try:
            return os.read(self._fd, 4096)
        except BlockingIOError:
            return b''

    def reset_input(self) -> None:
        """Discard bytes waiting in the input buffer."""
        self.port.reset_input_buffer()

    def close(self) -> None:
        """Close the port."""
        self.port.close()
