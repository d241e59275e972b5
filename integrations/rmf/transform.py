"""The 2-D similarity transform between Open-RMF's map frame and a robot's map (rotation, scale, translation),
estimated from reference point pairs by least squares, as fleet_adapter_template does with nudged."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

Point = Sequence[float]


def _wrap(a: float) -> float:
    """An angle wrapped to (-pi, pi]."""
    w = math.atan2(math.sin(a), math.cos(a))
    return math.pi if w == -math.pi else w


@dataclass(frozen=True)
class Similarity:
    """p_robot = scale * R(rotation) * p_rmf + translation; yaw_robot = yaw_rmf + rotation."""

    rotation: float = 0.0  # [rad]
    scale: float = 1.0
    translation: tuple[float, float] = (0.0, 0.0)  # [m] in the robot's map

    def to_robot(self, x: float, y: float, yaw: float = 0.0) -> tuple[float, float, float]:
        c, s = math.cos(self.rotation) * self.scale, math.sin(self.rotation) * self.scale
        tx, ty = self.translation
        return c * x - s * y + tx, s * x + c * y + ty, _wrap(yaw + self.rotation)

    def to_rmf(self, x: float, y: float, yaw: float = 0.0) -> tuple[float, float, float]:
        tx, ty = self.translation
        dx, dy = (x - tx) / self.scale, (y - ty) / self.scale
        c, s = math.cos(self.rotation), math.sin(self.rotation)
        return c * dx + s * dy, -s * dx + c * dy, _wrap(yaw - self.rotation)


IDENTITY = Similarity()


def estimate(rmf: Sequence[Point], robot: Sequence[Point]) -> Similarity:
    """The similarity mapping the ``rmf`` points onto the ``robot`` points with the least squared error.

    In complex numbers the transform is w = a z + b; the least-squares a is sum((w - w_mean) conj(z - z_mean)) /
    sum(|z - z_mean|^2), and b = w_mean - a z_mean (the closed form nudged uses). ValueError for fewer than two
    pairs, lists of different lengths or points that all coincide.
    """
    if len(rmf) != len(robot):
        raise ValueError(f"{len(rmf)} rmf points but {len(robot)} robot points: they are pairs")
    if len(rmf) < 2:
        raise ValueError("at least two point pairs are needed")
    z = [complex(p[0], p[1]) for p in rmf]
    w = [complex(p[0], p[1]) for p in robot]
    zm, wm = sum(z) / len(z), sum(w) / len(w)
    den = sum(abs(zi - zm) ** 2 for zi in z)
    if den < 1e-12:
        raise ValueError("the rmf points all coincide: no rotation or scale follows from them")
    a = sum((wi - wm) * (zi - zm).conjugate() for zi, wi in zip(z, w, strict=True)) / den
    if abs(a) < 1e-12:
        raise ValueError("the robot points all coincide: no rotation or scale follows from them")
    b = wm - a * zm
    return Similarity(rotation=math.atan2(a.imag, a.real), scale=abs(a), translation=(b.real, b.imag))


def mean_squared_error(tf: Similarity, rmf: Sequence[Point], robot: Sequence[Point]) -> float:
    """[m²] the mean squared distance between the transformed rmf points and their robot points."""
    errors = []
    for p, q in zip(rmf, robot, strict=True):
        x, y, _ = tf.to_robot(p[0], p[1])
        errors.append((x - q[0]) ** 2 + (y - q[1]) ** 2)
    return sum(errors) / len(errors)
