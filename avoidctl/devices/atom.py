"""The myCobot's Atom serial frames: ``FE FE LEN CMD DATA... FA``, LEN = len(DATA) + 2.

Shared by the arm adapter (reading replies itself, so no reply is ever mistaken for
another and no command is sent twice) and the virtual arm (parsing commands). The codes
are pymycobot's ``ProtocolCode``; each reply's layout is the one pymycobot 4.0.7 parses
for the 280 (noted per code).
"""

from __future__ import annotations

import struct

SOFTWARE_VERSION = 0x02  # get_system_version: one byte, the Atom firmware's version x 10
GET_ERROR_INFO = 0x07  # get_error_information: one byte, 0 = no error (ERROR_CODES)
POWER_ON = 0x10
POWER_OFF = 0x11
IS_POWER_ON = 0x12  # one byte: 1 on, 0 off
RELEASE_ALL = 0x13
SET_FRESH_MODE = 0x16
GET_FRESH_MODE = 0x17
GET_ANGLES = 0x20  # six int16 of degrees x 100
SEND_ANGLE = 0x21  # joint id, one int16 of degrees x 100, speed
SEND_ANGLES = 0x22  # six int16 of degrees x 100, speed
STOP = 0x29
IS_MOVING = 0x2B  # one byte: 1 moving, 0 still
IS_SERVO_ENABLE = 0x50  # sent with a joint id; two bytes: the id, 1 connected / 0 not
IS_ALL_SERVO_ENABLE = 0x51  # one byte: 1 all six servos connected, 0 not
FOCUS_SERVO = 0x57
GET_SERVO_VOLTAGES = 0xE3  # six bytes, volts x 10
GET_SERVO_TEMPS = 0xE5  # six bytes, degrees Celsius
MAX_LEN = 40

# get_error_information's codes (pymycobot's MyCobot280 docstring): what each means
ERROR_CODES = {
    **{j: f"joint J{j} is beyond its limit position" for j in range(1, 7)},
    **{c: "collision protection tripped" for c in range(16, 20)},
    32: "no inverse-kinematics solution for a coordinate move",
    33: "no adjacent solution for a linear move",
    34: "no adjacent solution for a linear move",
}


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


def decode_angle(data: bytes) -> tuple[int, float, int]:
    """send_angle's data: the joint's id (1-6), its angle in degrees, the speed."""
    joint, value, speed = struct.unpack(">BhB", data[:4])
    return joint, value / 100, speed
