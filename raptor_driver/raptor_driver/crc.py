"""Parametrised CRC-16 (Rocksoft model: poly, init, refin, refout, xorout)."""

from __future__ import annotations

import binascii
from dataclasses import dataclass
from functools import cached_property

#: Named CRC-16 variants (check value of b'123456789' in the comment).
PRESETS: dict[str, dict[str, int | bool]] = {
    'CCITT-FALSE': {
        'poly': 0x1021,
        'init': 0xFFFF,
        'refin': False,
        'refout': False,
        'xorout': 0x0000,
    },  # 0x29B1
    'XMODEM': {
        'poly': 0x1021,
        'init': 0x0000,
        'refin': False,
        'refout': False,
        'xorout': 0x0000,
    },  # 0x31C3
    'KERMIT': {
        'poly': 0x1021,
        'init': 0x0000,
        'refin': True,
        'refout': True,
        'xorout': 0x0000,
    },  # 0x2189
    'MODBUS': {
        'poly': 0x8005,
        'init': 0xFFFF,
        'refin': True,
        'refout': True,
        'xorout': 0x0000,
    },  # 0x4B37
}


def _reflect(value: int, width: int) -> int:
    return int(f'{value:0{width}b}'[::-1], 2)


@dataclass(frozen=True)
class Crc16:
    """A CRC-16 algorithm; `compute(data)` returns the 16-bit check value."""

    poly: int
    init: int
    refin: bool
    refout: bool
    xorout: int

    @classmethod
    def preset(cls, name: str) -> 'Crc16':
        """One of PRESETS by name (case-insensitive)."""
        try:
            return cls(**PRESETS[name.upper()])
        except KeyError as exc:
            raise ValueError(f'unknown CRC preset {name!r}; known: {", ".join(PRESETS)}') from exc

    def __post_init__(self) -> None:
        for name in ('poly', 'init', 'xorout'):
            value = getattr(self, name)
            if not isinstance(value, int) or not 0 <= value <= 0xFFFF:
                raise ValueError(f'crc.{name} must be an integer in 0..0xFFFF, got {value!r}')
        if self.poly & 1 == 0:
            raise ValueError(
                f'crc.poly {self.poly:#06x} must be odd (x^0 term) to detect single-bit errors'
            )

    @cached_property
    def _table(self) -> tuple[int, ...]:
        table = []
        if self.refin:
            rpoly = _reflect(self.poly, 16)
            for byte in range(256):
                crc = byte
                for _ in range(8):
                    crc = (crc >> 1) ^ rpoly if crc & 1 else crc >> 1
                table.append(crc)
        else:
            for byte in range(256):
                crc = byte << 8
                for _ in range(8):
                    crc = (
                        ((crc << 1) ^ self.poly) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
                    )
                table.append(crc)
        return tuple(table)

    @cached_property
    def _fast_hqx(self) -> bool:
        """binascii.crc_hqx is exactly poly 0x1021, unreflected (C speed)."""
        return self.poly == 0x1021 and not self.refin and not self.refout

    def compute(self, data: bytes) -> int:
        """CRC of `data` (16-bit unsigned)."""
        if self._fast_hqx:
            return binascii.crc_hqx(data, self.init) ^ self.xorout
        table = self._table
        if self.refin:
            crc = _reflect(self.init, 16)
            for b in data:
                crc = (crc >> 8) ^ table[(crc ^ b) & 0xFF]
            if not self.refout:
                crc = _reflect(crc, 16)
        else:
            crc = self.init
            for b in data:
                crc = ((crc << 8) & 0xFFFF) ^ table[(crc >> 8) ^ b]
            if self.refout:
                crc = _reflect(crc, 16)
        return crc ^ self.xorout
