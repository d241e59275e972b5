"""Relative pose error of Kümmerle et al. (2009): ε(δ) = Σ (δ_ij ⊖ δ*_ij)² over pose pairs, per component."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .se2 import between


@dataclass(frozen=True, slots=True)
class RelativePoseError:
    """Mean and std dev of the translational [m] and absolute rotational [rad] error over ``pairs`` pose pairs."""

    trans_mean: float
    trans_std: float
    rot_mean: float
    rot_std: float
    pairs: int

    def as_dict(self) -> dict[str, float | int]:
        return {
            "trans_mean_m": round(self.trans_mean, 4), "trans_std_m": round(self.trans_std, 4),
            "rot_mean_deg": round(float(np.degrees(self.rot_mean)), 3),
            "rot_std_deg": round(float(np.degrees(self.rot_std)), 3), "pairs": self.pairs,
        }


def relative_pose_error(estimate: np.ndarray, reference: np.ndarray, pairs: np.ndarray) -> RelativePoseError:
    """Compare the relative motions δ_ij = x_i⁻¹ ⊕ x_j of ``estimate`` with those of ``reference`` (both (N, 3))
    on the index pairs (P, 2); the error of a pair is δ*_ij⁻¹ ⊕ δ_ij (translation norm, |angle|)."""
    i, j = pairs[:, 0], pairs[:, 1]
    err = between(between(reference[i], reference[j]), between(estimate[i], estimate[j]))
    t = np.hypot(err[:, 0], err[:, 1])
    r = np.abs(err[:, 2])
    return RelativePoseError(float(t.mean()), float(t.std()), float(r.mean()), float(r.std()), len(pairs))


def consecutive_pairs(n: int, step: int = 1) -> np.ndarray:
    """Pose pairs (k, k + step) for k = 0 .. n - step - 1."""
    k = np.arange(n - step)
    return np.column_stack((k, k + step))


def far_pairs(n: int, rng: np.random.Generator, count: int = 2000, gap: int = 100) -> np.ndarray:
    """Up to ``count`` random pose pairs (i, j) at least ``gap`` poses apart (where drift and missed loops show)."""
    if n <= gap:
        return np.zeros((0, 2), dtype=np.int64)
    i = rng.integers(0, n - gap, count)
    j = np.minimum(n - 1, i + gap + rng.integers(0, max(1, n - gap), count))
    return np.column_stack((i, j))[j > i]
