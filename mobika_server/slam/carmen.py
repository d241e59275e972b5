"""CARMEN log reader (FLASER lines) and synthetic wheel odometry made from a reference trajectory."""

from __future__ import annotations

import gzip
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MobikaError
from ..messages import LaserScan
from .se2 import between, compose

NO_RETURN = 80.0  # [m] CARMEN SICK readings at or beyond this (81.9 m) are "no return"


class LogError(MobikaError):
    """A CARMEN log is missing or malformed."""


@dataclass(frozen=True, slots=True)
class CarmenLog:
    """Front-laser scans of a log with the pose the log gives for each (the reference trajectory)."""

    scans: list[LaserScan]
    poses: np.ndarray  # (N, 3) [m, m, rad]


def read_carmen(path: str | os.PathLike[str], max_range: float = NO_RETURN) -> CarmenLog:
    """Read every ``FLASER n r1..rn x y theta odom_x odom_y odom_theta timestamp ...`` line of a (gzipped) log.

    The beams are 1° apart, centred on the laser's axis (-89.5° .. +89.5° for 180 beams), as on the SICK LMS of
    the CARMEN logs; readings ≥ ``max_range`` become +inf.
    """
    p = Path(path)
    opener = gzip.open if p.suffix == ".gz" else open
    scans, poses = [], []
    try:
        with opener(p, "rt", encoding="ascii") as fh:
            for lineno, line in enumerate(fh, 1):
                if line.startswith("FLASER"):
                    scan, pose = _flaser(line.split(), max_range, f"{p}:{lineno}")
                    scans.append(scan)
                    poses.append(pose)
    except (OSError, UnicodeDecodeError, EOFError) as err:
        raise LogError(f"cannot read CARMEN log {p}: {err}") from err
    if not scans:
        raise LogError(f"{p}: no FLASER lines (is it a CARMEN log?)")
    return CarmenLog(scans, np.array(poses))


def _flaser(f: list[str], max_range: float, where: str) -> tuple[LaserScan, tuple[float, float, float]]:
    try:
        n = int(f[1])
        ranges = np.array([float(v) for v in f[2 : 2 + n]])
        x, y, th = (float(v) for v in f[2 + n : 5 + n])
        stamp = float(f[8 + n])
    except (ValueError, IndexError) as err:
        raise LogError(f"{where}: malformed FLASER line ({err})") from err
    if len(ranges) != n or n < 2:
        raise LogError(f"{where}: FLASER announces {n} readings but has {len(ranges)}")
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th) and np.isfinite(ranges).all()):
        raise LogError(f"{where}: non-finite value in a FLASER line")
    ranges = np.where(ranges >= max_range, np.inf, ranges)
    inc = math.radians(1.0)
    scan = LaserScan(stamp, -0.5 * (n - 1) * inc, inc, 0.02, max_range, ranges, scan_time=0.0)
    return scan, (x, y, th)


def synthetic_odometry(
    reference: np.ndarray, rng: np.random.Generator, noise: float = 0.05, drift: float = 0.01
) -> np.ndarray:
    """Wheel odometry from a reference trajectory (N, 3): each step's motion δ = x_{k-1}⁻¹ ⊕ x_k is scaled by
    (1 + drift) in translation, turned by drift·|δ_t| [rad/m] of heading bias, and perturbed by zero-mean
    Gaussian noise with std dev ``noise`` · |δ| (translation by |δ_t| [m], rotation by |δ_θ| + |δ_t| [rad])."""
    steps = between(reference[:-1], reference[1:])
    trans = np.hypot(steps[:, 0], steps[:, 1])
    noisy = steps.copy()
    noisy[:, :2] *= 1.0 + drift
    noisy[:, 2] += drift * trans
    noisy[:, 0] += rng.normal(0.0, 1.0, len(steps)) * noise * trans
    noisy[:, 1] += rng.normal(0.0, 1.0, len(steps)) * noise * trans
    noisy[:, 2] += rng.normal(0.0, 1.0, len(steps)) * noise * (np.abs(steps[:, 2]) + trans)
    out = np.empty_like(reference)
    out[0] = reference[0]
    for k, d in enumerate(noisy, 1):
        out[k] = compose(out[k - 1], d)
    return out
