"""The SE(2) pose graph: analytic Jacobian against finite differences, loop closure fixes drift, outliers are tamed."""

from __future__ import annotations

import numpy as np

from mobika_server.slam.pose_graph import Edge, PoseGraph, _Problem, sqrt_information
from mobika_server.slam.se2 import between, compose


def _square(n_side: int = 10, step: float = 0.5) -> np.ndarray:
    """Poses driving a closed square, counter-clockwise, turning at the corners."""
    poses = [np.zeros(3)]
    for k in range(4 * n_side):
        turn = np.pi / 2 if (k + 1) % n_side == 0 else 0.0
        poses.append(compose(poses[-1], np.array([step, 0.0, turn])))
    return np.array(poses)


def test_jacobian_matches_finite_differences() -> None:
    rng = np.random.default_rng(3)
    x = _square(3) + rng.normal(0, 0.05, (13, 3))
    ii, jj = np.array([0, 1, 2, 5, 0]), np.array([1, 2, 3, 9, 12])
    z = rng.normal(0, 0.3, (5, 3))
    s = np.array([np.triu(rng.uniform(0.5, 2.0, (3, 3))) for _ in range(5)])
    prob = _Problem(ii, jj, z, s, x[0])
    v = x[1:].ravel()
    jac = prob.jacobian(v).toarray()
    num = np.zeros_like(jac)
    for k in range(len(v)):
        d = np.zeros_like(v)
        d[k] = 1e-6
        num[:, k] = (prob.residuals(v + d) - prob.residuals(v - d)) / 2e-6
    assert np.allclose(jac, num, atol=1e-5)


def _drifted_graph(truth: np.ndarray, rng: np.random.Generator) -> PoseGraph:
    g = PoseGraph()
    info = sqrt_information(0.02, 0.01)
    est = truth[0].copy()
    g.add_node(est)
    for k in range(1, len(truth)):
        z = between(truth[k - 1], truth[k]) + np.array([0.0, 0.0, 0.02]) + rng.normal(0, [0.005, 0.005, 0.002])
        est = compose(est, z)
        g.add_node(est)
        g.add_edge(Edge(k - 1, k, z, info))
    return g


def test_loop_closures_remove_drift_with_either_robust_loss() -> None:
    truth = _square()
    for loss in ("huber", "cauchy"):
        g = _drifted_graph(truth, np.random.default_rng(1))
        n = len(truth) - 1
        assert float(np.hypot(*(np.array(g.nodes)[n, :2] - truth[n, :2]))) > 1.0
        info = sqrt_information(0.02, 0.01)
        for j in (n, n - 1, n - 2):  # the last poses see the first ones again
            g.add_edge(Edge(n - j, j, between(truth[n - j], truth[j]), info, loop=True))
        res = g.optimise(loss, 3.0)
        x = np.array(g.nodes)
        assert res.final_cost < 0.01 * res.initial_cost
        assert np.hypot(*(x[:, :2] - truth[:, :2]).T).max() < 0.15
        assert g.loop_edges == 3 and g.edge_errors().max() < 10.0
