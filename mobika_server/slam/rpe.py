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
    """Up to ``count`` pose pairs (i, j), i < j, drawn uniformly from all pairs at least ``gap`` poses apart (where
    drift and missed loops show): (i, j) uniform over i < j, those closer than ``gap`` drawn again."""
    return _uniform_pairs(n, rng, count, lambda i, j: j - i >= gap)


def distant_pairs(
    reference: np.ndarray, rng: np.random.Generator, count: int = 2000, distance: float = 10.0
) -> np.ndarray:
    """Up to ``count`` pose pairs drawn uniformly from all pairs whose reference positions lie ≥ ``distance`` [m]
    apart (the benchmark's "far pairs")."""
    xy = reference[:, :2]
    return _uniform_pairs(len(reference), rng, count, lambda i, j: np.hypot(*(xy[j] - xy[i]).T) >= distance)


def _uniform_pairs(n: int, rng: np.random.Generator, count: int, keep, rounds: int = 50) -> np.ndarray:
    """Rejection sampling of ``count`` pairs uniform over the pairs i < j of n poses that ``keep`` accepts."""
    got: list[np.ndarray] = []
    have = 0
    for _ in range(rounds if n >= 2 else 0):
        a, b = rng.integers(0, n, 4 * count), rng.integers(0, n, 4 * count)
        i, j = np.minimum(a, b), np.maximum(a, b)
        ok = (i < j) & keep(i, j)
        got.append(np.column_stack((i[ok], j[ok])))
        have += int(ok.sum())
        if have >= count:
            break
    pairs = np.vstack(got) if got else np.zeros((0, 2), dtype=np.int64)
    return pairs[:count].astype(np.int64)


def scale_error(estimate: np.ndarray, reference: np.ndarray) -> float:
    """s − 1 for the scale s of the similarity (Umeyama 1991) that best maps the reference positions onto the
    estimated ones: < 0 the estimated map is too small (−0.1: 10 % too small), > 0 too large."""
    a = estimate[:, :2] - estimate[:, :2].mean(axis=0)
    b = reference[:, :2] - reference[:, :2].mean(axis=0)
    u, d, vt = np.linalg.svd(b.T @ a / len(a))
    sign = np.diag([1.0, np.sign(np.linalg.det(u @ vt))])
    var_b = float((b**2).sum() / len(b))
    return float(np.trace(np.diag(d) @ sign) / var_b - 1.0) if var_b > 0 else 0.0


def edge_components(
    estimate: np.ndarray, reference: np.ndarray, keys: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The motions between consecutive ``keys`` (scan indices) of ``estimate`` and ``reference`` (both (N, 3)), each
    in its own frame of the earlier scan: along its heading (2, E) [m] (row 0 the estimate's, row 1 the
    reference's), across it (2, E) [m] (to the left) and the reference's turn (E,) [rad]."""
    a, b = keys[:-1], keys[1:]
    est, ref = between(estimate[a], estimate[b]), between(reference[a], reference[b])
    return np.stack((est[:, 0], ref[:, 0])), np.stack((est[:, 1], ref[:, 1])), ref[:, 2]
