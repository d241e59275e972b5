"""An SE(2) pose graph solved by sparse nonlinear least squares (scipy) with a robust loss."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import csr_matrix, diags
from scipy.sparse.linalg import spsolve

from ..geometry import wrap_angles
from .se2 import between


@dataclass(slots=True)
class Edge:
    """A relative-pose measurement z = x_i⁻¹ ⊕ x_j with its information's square root (3x3, upper triangular)."""

    i: int
    j: int
    z: np.ndarray  # (3,) [m, m, rad]
    sqrt_info: np.ndarray  # (3, 3) [1/m, 1/m, 1/rad]
    loop: bool = False


def sqrt_information(sigma_xy: float, sigma_theta: float) -> np.ndarray:
    """Square-root information of independent errors with std devs sigma_xy [m] and sigma_theta [rad]."""
    return np.diag([1.0 / sigma_xy, 1.0 / sigma_xy, 1.0 / sigma_theta])


@dataclass(slots=True)
class PoseGraph:
    """Nodes x_k (N, 3) in the map frame and edges; node 0 is held fixed (the gauge)."""

    nodes: list[np.ndarray] = field(default_factory=list)
    edges: list[Edge] = field(default_factory=list)

    def add_node(self, pose: np.ndarray) -> int:
        self.nodes.append(np.asarray(pose, dtype=float).copy())
        return len(self.nodes) - 1

    def add_edge(self, edge: Edge) -> None:
        self.edges.append(edge)

    @property
    def loop_edges(self) -> int:
        return sum(1 for e in self.edges if e.loop)

    def optimise(self, loss: str = "huber", f_scale: float = 1.0, max_nfev: int = 50) -> OptimiseResult:
        """Minimise Σ ρ(|S_ij e_ij|²) over nodes 1..N-1: Levenberg-Marquardt on the sparse normal equations with
        the robust loss as iteratively reweighted least squares (as g2o; scipy's 'trf' with lsmr took 3x as long).

        e_ij = (R_z^T (R_i^T (t_j - t_i) - t_z), wrap(θ_j - θ_i - θ_z)); ρ is scipy's robust loss, per residual, with scale
        ``f_scale`` in units of the whitened residual (1 = one standard deviation of the edge). From a start
        drifted by tens of σ a robust loss barely moves (true closures look like outliers), so the scale is
        graduated (GNC-style): solved at 100, 10 and then 1 times ``f_scale``, each from the last result.
        """
        n = len(self.nodes)
        if n < 2 or not self.edges:
            return OptimiseResult(0.0, 0.0, 0, True)
        ii = np.array([e.i for e in self.edges], dtype=np.intp)
        jj = np.array([e.j for e in self.edges], dtype=np.intp)
        z = np.array([e.z for e in self.edges])
        s = np.array([e.sqrt_info for e in self.edges])
        x0 = np.array(self.nodes)
        problem = _Problem(ii, jj, z, s, x0[0])
        v = x0[1:].ravel()
        cost0 = 0.5 * float(np.sum(problem.residuals(v) ** 2))
        nfev, success = 0, True
        for scale in (100.0 * f_scale, 10.0 * f_scale, f_scale) if loss != "linear" else (f_scale,):
            v, evaluations, success = _levenberg_marquardt(problem, v, loss, scale, max_nfev)
            nfev += evaluations
        x = v.reshape(-1, 3)
        x[:, 2] = wrap_angles(x[:, 2])
        for k in range(1, n):
            self.nodes[k] = x[k - 1]
        return OptimiseResult(cost0, 0.5 * float(np.sum(problem.residuals(v) ** 2)), nfev, success)

    def edge_errors(self) -> np.ndarray:
        """Whitened error norm |S e| of every edge at the current nodes."""
        x = np.array(self.nodes)
        out = []
        for e in self.edges:
            err = between(e.z, between(x[e.i], x[e.j]))
            out.append(float(np.linalg.norm(e.sqrt_info @ err)))
        return np.array(out)


def _rho(z: np.ndarray, loss: str) -> tuple[np.ndarray, np.ndarray]:
    """scipy's robust losses ρ(z) of squared whitened residuals z and their derivatives ρ'(z) (the IRLS weights)."""
    if loss == "huber":
        root = np.sqrt(np.maximum(z, 1.0))
        return np.where(z <= 1.0, z, 2.0 * root - 1.0), 1.0 / root
    if loss == "cauchy":
        return np.log1p(z), 1.0 / (1.0 + z)
    if loss == "soft_l1":
        root = np.sqrt(1.0 + z)
        return 2.0 * (root - 1.0), 1.0 / root
    return z, np.ones_like(z)


def _levenberg_marquardt(
    problem: _Problem, v: np.ndarray, loss: str, scale: float, max_nfev: int
) -> tuple[np.ndarray, int, bool]:
    """Minimise Σ scale² ρ(r²/scale²) from ``v``; returns (solution, residual evaluations, converged)."""
    def cost(r: np.ndarray) -> float:
        return float(np.sum(_rho(r**2 / scale**2, loss)[0])) * scale**2

    r = problem.residuals(v)
    f, lam, nfev = cost(r), 1e-4, 1
    while nfev < max_nfev:
        jac = problem.jacobian(v)
        w = _rho(r**2 / scale**2, loss)[1]
        h = (jac.T @ diags(w) @ jac).tocsc()
        g = jac.T @ (w * r)
        d = h.diagonal()
        while nfev < max_nfev:
            step = spsolve(h + diags(lam * d + 1e-12), -g, permc_spec="MMD_AT_PLUS_A")
            r_new = problem.residuals(v + step)
            f_new, nfev = cost(r_new), nfev + 1
            if f_new <= f:
                break
            lam *= 10.0
        if f_new > f:
            return v, nfev, False
        v, r, done = v + step, r_new, f - f_new <= 1e-6 * f or np.abs(step).max() < 1e-8
        f, lam = f_new, max(lam / 10.0, 1e-9)
        if done:
            return v, nfev, True
    return v, nfev, False


@dataclass(frozen=True, slots=True)
class OptimiseResult:
    initial_cost: float
    final_cost: float
    evaluations: int
    converged: bool


class _Problem:
    """Residuals and the analytic sparse Jacobian of the pose graph, node 0 fixed at ``anchor``."""

    def __init__(self, ii: np.ndarray, jj: np.ndarray, z: np.ndarray, s: np.ndarray, anchor: np.ndarray) -> None:
        self.ii, self.jj, self.z, self.s, self.anchor = ii, jj, z, s, anchor
        self.m, self.nvar = len(ii), 0
        self._layout: tuple[np.ndarray, ...] | None = None
        cz, sz = np.cos(z[:, 2]), np.sin(z[:, 2])
        self.rzt = np.stack((np.stack((cz, sz), -1), np.stack((-sz, cz), -1)), axis=1)  # (M, 2, 2) R_z^T

    def _poses(self, v: np.ndarray) -> np.ndarray:
        return np.vstack((self.anchor[None, :], v.reshape(-1, 3)))

    def _parts(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        x = self._poses(v)
        xi, xj = x[self.ii], x[self.jj]
        c, s = np.cos(xi[:, 2]), np.sin(xi[:, 2])
        rit = np.stack((np.stack((c, s), -1), np.stack((-s, c), -1)), axis=1)  # (M, 2, 2) R_i^T
        dt = xj[:, :2] - xi[:, :2]
        return xi, xj, rit, dt

    def residuals(self, v: np.ndarray) -> np.ndarray:
        xi, xj, rit, dt = self._parts(v)
        et = np.einsum("mab,mb->ma", self.rzt, np.einsum("mab,mb->ma", rit, dt) - self.z[:, :2])
        eth = wrap_angles(xj[:, 2] - xi[:, 2] - self.z[:, 2])
        e = np.column_stack((et, eth))
        return np.einsum("mab,mb->ma", self.s, e).ravel()

    def jacobian(self, v: np.ndarray) -> csr_matrix:
        xi, _, rit, dt = self._parts(v)
        c, s = np.cos(xi[:, 2]), np.sin(xi[:, 2])
        drit = np.stack((np.stack((-s, c), -1), np.stack((-c, -s), -1)), axis=1)  # d R_i^T / d θ_i
        a = np.einsum("mab,mbc->mac", self.rzt, rit)  # R_z^T R_i^T
        ji = np.zeros((self.m, 3, 3))
        jj = np.zeros((self.m, 3, 3))
        ji[:, :2, :2] = -a
        ji[:, :2, 2] = np.einsum("mab,mbc,mc->ma", self.rzt, drit, dt)
        ji[:, 2, 2] = -1.0
        jj[:, :2, :2] = a
        jj[:, 2, 2] = 1.0
        ji = np.einsum("mab,mbc->mac", self.s, ji)
        jj = np.einsum("mab,mbc->mac", self.s, jj)
        if self._layout is None:
            self._layout = self._csr_layout(len(v))
        keep_i, keep_j, order, indices, indptr = self._layout
        data = np.concatenate((ji[keep_i].ravel(), jj[keep_j].ravel()))[order]
        return csr_matrix((data, indices, indptr), shape=(3 * self.m, len(v)))

    def _csr_layout(self, nvar: int) -> tuple[np.ndarray, ...]:
        """The Jacobian's sparsity, the same at every evaluation: its blocks' kept rows, and where each of their
        entries goes in the CSR arrays."""
        rows = (np.arange(self.m)[:, None] * 3 + np.arange(3)[None, :])[:, :, None].repeat(3, axis=2)
        r_idx, c_idx, keeps = [], [], []
        for nodes in (self.ii, self.jj):
            keep = nodes > 0
            cols = ((nodes[:, None] - 1) * 3 + np.arange(3)[None, :])[:, None, :].repeat(3, axis=1)
            r_idx.append(rows[keep].ravel())
            c_idx.append(cols[keep].ravel())
            keeps.append(keep)
        r, c = np.concatenate(r_idx), np.concatenate(c_idx)
        pattern = csr_matrix((np.arange(1, len(r) + 1, dtype=float), (r, c)), shape=(3 * self.m, nvar))
        return keeps[0], keeps[1], pattern.data.astype(np.intp) - 1, pattern.indices, pattern.indptr
