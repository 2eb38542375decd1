"""Attitude helpers on unit quaternions ``(w, x, y, z)`` (body -> world), in numpy.

The compiled kernels carry their own copy of :func:`quat_matrix` (``ocnet.sim.physics``) with the
same arithmetic, term for term, so a rotation computed here and one computed there agree bit for bit.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np


def quat_matrix(q: Sequence[float]) -> np.ndarray:
    """Rotation matrix (body -> world) of the unit quaternion ``q = (w, x, y, z)``."""
    w, x, y, z = (float(c) for c in q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def quat_from_y_to(axis: Sequence[float]) -> np.ndarray:
    """Unit quaternion rotating the body y axis onto ``axis`` (the shortest rotation)."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    y = np.array([0.0, 1.0, 0.0])
    c = float(np.dot(y, a))
    if c < -1.0 + 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0])  # half-turn about z
    v = np.cross(y, a)
    q = np.array([1.0 + c, v[0], v[1], v[2]])
    return q / np.linalg.norm(q)


def rotation_angle(q: Sequence[float]) -> float:
    """Angle (rad, 0 … π) of the rotation ``q``."""
    w, x, y, z = (float(c) for c in q)
    return float(2.0 * np.arctan2(np.linalg.norm([x, y, z]), abs(w)))
