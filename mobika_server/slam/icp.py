"""Point-to-line ICP: sub-cell refinement of a scan pose against the raw points of a submap (scipy cKDTree)."""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from ..geometry import wrap_angle

MIN_PAIRS = 10


class PointToLine:
    """Reference points with unit normals from the principal axes of their ``k`` nearest neighbours."""

    def __init__(self, points: np.ndarray, k: int = 6) -> None:
        self.points = points
        self.tree = cKDTree(points)
        _, nb = self.tree.query(points, k=min(k, len(points)))
        q = points[nb] - points[nb].mean(axis=1, keepdims=True)  # (N, k, 2)
        a, b, c = (q[..., 0] ** 2).sum(1), (q[..., 0] * q[..., 1]).sum(1), (q[..., 1] ** 2).sum(1)
        phi = 0.5 * np.arctan2(2.0 * b, a - c)  # [rad] the 2 x 2 scatter's major axis, in closed form
        self.normals = np.column_stack((-np.sin(phi), np.cos(phi)))  # its minor axis: across the local line

    def refine(
        self, scan: np.ndarray, pose: np.ndarray, max_pair: float = 0.2, huber: float = 0.03, iterations: int = 10,
        prior: np.ndarray | None = None, prior_sigma: np.ndarray | None = None,
    ) -> tuple[np.ndarray, float]:
        """Gauss-Newton on Σ ρ(n_q · (R p + t - q)) / huber² from ``pose`` (x, y, θ); returns (pose, paired fraction).

        With a ``prior`` pose x̂ (the odometry prediction) and its std devs ``prior_sigma`` (σ_x, σ_y [m], σ_θ [rad])
        the cost gains ‖(x − x̂) / σ‖² (θ residual wrapped), as Cartographer's scan matcher weighs its translation and
        rotation against the map: along a corridor, where the walls say little, the prediction holds the pose.
        """
        x = np.asarray(pose, dtype=float).copy()
        info = None if prior is None else np.diag(1.0 / np.square(np.asarray(prior_sigma, dtype=float)))
        frac = 0.0
        for _ in range(iterations):
            c, s = math.cos(x[2]), math.sin(x[2])
            rx = c * scan[:, 0] - s * scan[:, 1]
            ry = s * scan[:, 0] + c * scan[:, 1]
            world = np.column_stack((rx + x[0], ry + x[1]))
            d, idx = self.tree.query(world, distance_upper_bound=max_pair)
            ok = np.isfinite(d)
            frac = float(np.count_nonzero(ok)) / max(len(scan), 1)
            if np.count_nonzero(ok) < MIN_PAIRS:
                break
            n = self.normals[idx[ok]]
            r = np.einsum("ij,ij->i", n, world[ok] - self.points[idx[ok]])  # [m] signed point-to-line distance
            jac = np.column_stack((n[:, 0], n[:, 1], n[:, 1] * rx[ok] - n[:, 0] * ry[ok]))
            w = np.minimum(1.0, huber / np.maximum(np.abs(r), 1e-12))
            jw = jac * (w / huber**2)[:, None]  # a point's residual in units of the Huber width
            hessian, gradient = jw.T @ jac, jw.T @ r
            if info is not None:
                e = x - prior
                e[2] = wrap_angle(e[2])
                hessian, gradient = hessian + info, gradient + info @ e
            step = np.linalg.solve(hessian + 1e-9 * np.eye(3), -gradient)
            x += step
            if abs(step[0]) < 1e-4 and abs(step[1]) < 1e-4 and abs(step[2]) < 1e-5:
                break
        return x, frac

    def hessian(self, scan: np.ndarray, pose: np.ndarray, max_pair: float = 0.2, huber: float = 0.03) -> np.ndarray:
        """Gauss-Newton Hessian JᵀWJ / huber² of the point-to-line cost at ``pose`` (x, y, θ) [map]: large along
        the directions the walls fix, small along a corridor's axis."""
        c, s = math.cos(pose[2]), math.sin(pose[2])
        rx = c * scan[:, 0] - s * scan[:, 1]
        ry = s * scan[:, 0] + c * scan[:, 1]
        world = np.column_stack((rx + pose[0], ry + pose[1]))
        d, idx = self.tree.query(world, distance_upper_bound=max_pair)
        ok = np.isfinite(d)
        n = self.normals[idx[ok]]
        r = np.einsum("ij,ij->i", n, world[ok] - self.points[idx[ok]])
        jac = np.column_stack((n[:, 0], n[:, 1], n[:, 1] * rx[ok] - n[:, 0] * ry[ok]))
        w = np.minimum(1.0, huber / np.maximum(np.abs(r), 1e-12))
        return (jac * (w / huber**2)[:, None]).T @ jac
