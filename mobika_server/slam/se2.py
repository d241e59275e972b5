"""Vectorised SE(2) algebra on (..., 3) arrays of poses (x [m], y [m], theta [rad])."""

from __future__ import annotations

import numpy as np

from ..geometry import wrap_angles


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a ⊕ b for broadcastable (..., 3) pose arrays."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = a[..., 0] + c * b[..., 0] - s * b[..., 1]
    y = a[..., 1] + s * b[..., 0] + c * b[..., 1]
    return np.stack((x, y, wrap_angles(a[..., 2] + b[..., 2])), axis=-1)


def inverse(a: np.ndarray) -> np.ndarray:
    """⊖a for (..., 3) pose arrays."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = -c * a[..., 0] - s * a[..., 1]
    y = s * a[..., 0] - c * a[..., 1]
    return np.stack((x, y, wrap_angles(-a[..., 2])), axis=-1)


def between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The motion a⁻¹ ⊕ b from pose a to pose b, expressed in a's frame."""
    return compose(inverse(a), b)


def transform_points(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N, 2) points [m] of the frame ``pose`` expressed in the parent frame."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    x = pose[0] + c * points[:, 0] - s * points[:, 1]
    y = pose[1] + s * points[:, 0] + c * points[:, 1]
    return np.column_stack((x, y))
