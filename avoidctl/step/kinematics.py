"""Forward kinematics of the myCobot 280 (standard DH), for stick-figure previews.

Pure Python: a preview needs six 4x4 products, not numpy.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

# (d mm, a mm, alpha rad, theta offset rad) per joint, from the myCobot 280's DH table.
DH_280: tuple[tuple[float, float, float, float], ...] = (
    (131.22, 0.0, math.pi / 2, 0.0),
    (0.0, -110.4, 0.0, -math.pi / 2),
    (0.0, -96.0, 0.0, 0.0),
    (63.4, 0.0, math.pi / 2, -math.pi / 2),
    (75.05, 0.0, -math.pi / 2, math.pi / 2),
    (45.6, 0.0, 0.0, 0.0),
)

Matrix = list[list[float]]


def _dh(d: float, a: float, alpha: float, theta: float) -> Matrix:
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return [
        [ct, -st * ca, st * sa, a * ct],
        [st, ct * ca, -ct * sa, a * st],
        [0.0, sa, ca, d],
        [0.0, 0.0, 0.0, 1.0],
    ]


def _mul(x: Matrix, y: Matrix) -> Matrix:
    return [[sum(x[i][k] * y[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def joint_positions(angles_deg: Sequence[float]) -> list[tuple[float, float, float]]:
    """Base, then the origin of each joint frame through the flange: seven (x, y, z) in mm."""
    frame: Matrix = [[1.0 if i == j else 0.0 for j in range(4)] for i in range(4)]
    points = [(0.0, 0.0, 0.0)]
    for (d, a, alpha, offset), angle in zip(DH_280, angles_deg, strict=True):
        frame = _mul(frame, _dh(d, a, alpha, math.radians(angle) + offset))
        points.append((frame[0][3], frame[1][3], frame[2][3]))
    return points
