"""The myCobot's Atom serial frames: ``FE FE LEN CMD DATA... FA``, LEN = len(DATA) + 2.

Shared by the arm adapter (reading replies itself, so no reply is ever mistaken for
another and no command is sent twice) and the virtual arm (parsing commands).
"""

from __future__ import annotations

import struct

GET_ANGLES = 0x20
SEND_ANGLES = 0x22
IS_POWER_ON = 0x12
POWER_ON = 0x10
POWER_OFF = 0x11
STOP = 0x29
RELEASE_ALL = 0x13
FOCUS_SERVO = 0x57
SET_FRESH_MODE = 0x16
GET_FRESH_MODE = 0x17
MAX_LEN = 40


def encode(cmd: int, data: bytes) -> bytes:
    return bytes([0xFE, 0xFE, len(data) + 2, cmd]) + data + b"\xfa"


def split_frames(buffer: bytes) -> tuple[list[tuple[int, bytes]], bytes]:
    """The complete frames in ``buffer`` as (cmd, data), and the bytes left over."""
    frames: list[tuple[int, bytes]] = []
    buf = buffer
    while True:
        start = buf.find(b"\xfe\xfe")
        if start < 0:
            return frames, (buf[-1:] if buf.endswith(b"\xfe") else b"")
        if len(buf) < start + 4:
            return frames, buf[start:]
        length = buf[start + 2]
        end = start + length + 2  # the index of the closing FA
        if length < 2 or length > MAX_LEN:
            buf = buf[start + 2 :]
            continue
        if len(buf) <= end:
            return frames, buf[start:]
        if buf[end] != 0xFA:
            buf = buf[start + 2 :]
            continue
        frames.append((buf[start + 3], buf[start + 4 : end]))
        buf = buf[end + 1 :]


def encode_angles(angles: list[float]) -> bytes:
    return struct.pack(">6h", *(round(a * 100) for a in angles))


def decode_angles(data: bytes) -> list[float]:
    return [v / 100 for v in struct.unpack(">6h", data[:12])]
