"""Scan-to-map matching: a coarse correlative search, then robust Levenberg-Marquardt on the likelihood field."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydantic import Field

from ..config_base import Section
from ..geometry import wrap_angle
from ..messages import LaserScan, Pose2D
from .likelihood_field import LikelihoodField

MIN_POINTS = 10  # fewer usable returns than this and no match is attempted
HUGE_VARIANCE = 1.0e4  # [m^2 | rad^2] covariance reported for a failed match
DAMPING_FLOOR = 1e-9 * np.eye(3)  # added to the damped normal matrix, so that it stays invertible


class ScanMatcherConfig(Section):
    """Options of the scan matcher ([localization.matcher])."""

    beams: int = Field(120, ge=16, le=2048, description="scan points used per match (valid returns, evenly subsampled)")
    max_range: float = Field(10.0, gt=0.5, le=40.0, description="[m] returns beyond this are not matched")
    max_dist: float = Field(0.5, gt=0.05, le=5.0, description="[m] cap of the likelihood field's distance")
    search_xy: float = Field(0.15, ge=0.0, le=1.0, description="[m] half-width of the coarse search in x and y")
    search_xy_step: float = Field(0.05, gt=0.005, le=0.5, description="[m] coarse search step in x and y")
    search_theta: float = Field(0.105, ge=0.0, le=0.8, description="[rad] half-width of the coarse heading search")
    search_theta_step: float = Field(0.035, gt=0.002, le=0.4, description="[rad] coarse heading search step")
    score_sigma: float = Field(0.05, gt=0.005, le=1.0, description="[m] std dev of the coarse likelihood score")
    coarse_margin: float = Field(
        0.02, ge=0.0, le=1.0, description="mean score a coarse offset must gain over the prediction to be used"
    )
    huber_delta: float = Field(0.05, gt=0.001, le=1.0, description="[m] residual where the Huber loss turns linear")
    iterations: int = Field(12, ge=1, le=100, description="Levenberg-Marquardt iterations at most")
    inlier_distance: float = Field(0.1, gt=0.005, le=2.0, description="[m] a point within this of the map is an inlier")
    covariance_scale: float = Field(
        4.0, ge=1.0, le=1000.0, description="inflation of s^2 H^-1 for spatially correlated point errors"
    )
    min_sigma_xy: float = Field(0.01, gt=0.0, le=1.0, description="[m] floor of the match's position std dev")
    min_sigma_theta: float = Field(0.005, gt=0.0, le=1.0, description="[rad] floor of the match's heading std dev")


@dataclass(frozen=True, slots=True)
class MatchResult:
    """A matched robot pose [map] with its 3x3 covariance [m^2, m rad, rad^2] and the match quality signals."""

    pose: Pose2D
    covariance: np.ndarray
    inlier_fraction: float  # share of used points within inlier_distance of the map
    mean_residual: float  # [m] mean |distance| of the inliers
    score: float  # mean likelihood exp(-d^2 / 2 sigma^2) of the used points, 0..1
    points: int  # points used
    iterations: int  # Levenberg-Marquardt iterations run


def scan_points(scan: LaserScan, beams: int, max_range: float) -> np.ndarray:
    """Valid returns within max_range [m] of the laser as (<= beams, 2) points [m] in base_link, evenly subsampled."""
    pts = scan.points_base()
    m = scan.mount
    pts = pts[np.hypot(pts[:, 0] - m.x, pts[:, 1] - m.y) <= max_range]
    if len(pts) > beams:
        pts = pts[np.linspace(0, len(pts) - 1, beams).round().astype(np.intp)]
    return pts


def _huber(r: np.ndarray, delta: float) -> tuple[np.ndarray, np.ndarray]:
    """Huber cost and IRLS weight per residual."""
    a = np.abs(r)
    quad = a <= delta
    cost = np.where(quad, 0.5 * r * r, delta * (a - 0.5 * delta))
    weight = np.where(quad, 1.0, delta / np.maximum(a, 1e-12))
    return cost, weight


class ScanMatcher:
    """Matches base_link scan points against a :class:`LikelihoodField` around a predicted pose."""

    def __init__(
        self, field: LikelihoodField, cfg: ScanMatcherConfig = ScanMatcherConfig(),
        score_lookup: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    ) -> None:
        self.field, self.cfg = field, cfg
        if score_lookup is None:
            score_lookup = field.nearest_table(np.exp(-0.5 * (field.distance / cfg.score_sigma) ** 2))
        self.score_lookup = score_lookup  # nearest-cell likelihood for the coarse search
        nxy = int(math.floor(cfg.search_xy / cfg.search_xy_step + 1e-9))
        nth = int(math.floor(cfg.search_theta / cfg.search_theta_step + 1e-9))
        self._dxy = cfg.search_xy_step * np.arange(-nxy, nxy + 1)  # [m] coarse offsets in x and in y
        self._dth = cfg.search_theta_step * np.arange(-nth, nth + 1)  # [rad] coarse heading offsets

    def widened(self, **search: float) -> ScanMatcher:
        """A matcher on the same field and score (same score_sigma) with other search_* options, e.g. a wider
        coarse search for a match that failed."""
        return ScanMatcher(self.field, self.cfg.model_copy(update=search), self.score_lookup)

    def match_scan(self, scan: LaserScan, guess: Pose2D) -> MatchResult:
        """Match a scan (subsampled per the config) around the predicted pose ``guess`` [map]."""
        return self.match(scan_points(scan, self.cfg.beams, self.cfg.max_range), guess)

    def match(self, points: np.ndarray, guess: Pose2D) -> MatchResult:
        """Match (N, 2) base_link points [m] around ``guess`` [map]: coarse search, then robust LM refinement."""
        return self.match_unique(points, guess, math.inf)[0]

    def match_unique(self, points: np.ndarray, guess: Pose2D, distance: float) -> tuple[MatchResult, float]:
        """:meth:`match` and its coarse search's uniqueness at ``distance`` [m] (:meth:`coarse_unique`; 0 without
        a match)."""
        n = len(points)
        if n < MIN_POINTS:
            return MatchResult(guess, np.eye(3) * HUGE_VARIANCE, 0.0, math.inf, 0.0, n, 0), 0.0
        start, gap = self.coarse_unique(points, guess, distance)
        pose, iters = self.refine(points, start)
        return self._evaluate(points, pose, iters), gap

    def coarse(self, points: np.ndarray, guess: Pose2D) -> np.ndarray:
        """Best (x, y, theta) of the correlative grid around ``guess``; the guess itself unless beaten by the margin."""
        return self.coarse_unique(points, guess, math.inf)[0]

    def coarse_unique(self, points: np.ndarray, guess: Pose2D, distance: float) -> tuple[np.ndarray, float]:
        """:meth:`coarse` and how much its score beats the best of the grid's positions farther than ``distance``
        [m] from it (any heading; 1 when there are none): near 0 the match is ambiguous, e.g. a corridor's doors
        repeating, or a scan looking back along a corridor sliding into the part of the map it overlaps."""
        th = guess.theta + self._dth  # (T,) [rad]
        c, s = np.cos(th)[:, None], np.sin(th)[:, None]
        bx, by = points[:, 0], points[:, 1]
        rx = c * bx - s * by  # (T, N) [m] points rotated, relative to the robot
        ry = s * bx + c * by
        xs = guess.x + self._dxy
        ys = guess.y + self._dxy
        wx = rx[:, None, None, :] + xs[None, :, None, None]  # (T, X, 1, N)
        wy = ry[:, None, None, :] + ys[None, None, :, None]  # (T, 1, Y, N)
        scores = self.score_lookup(wx, wy).mean(axis=-1)  # (T, X, Y)
        centre = (len(self._dth) // 2, len(self._dxy) // 2, len(self._dxy) // 2)
        best = np.unravel_index(int(np.argmax(scores)), scores.shape)
        if scores[best] <= scores[centre] + self.cfg.coarse_margin:
            best = centre
        pose = np.array([xs[best[1]], ys[best[2]], th[best[0]]])
        if math.isinf(distance):
            return pose, 1.0
        far = np.hypot(*np.meshgrid(xs - pose[0], ys - pose[1], indexing="ij")) > distance
        return pose, float(scores[best] - scores.max(axis=0)[far].max()) if far.any() else 1.0

    def residuals(self, points: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed field distance [m] of each point at pose x and its (N, 3) Jacobian w.r.t. (x, y, theta)."""
        c, s = math.cos(x[2]), math.sin(x[2])
        px, py = points[:, 0], points[:, 1]
        rx = c * px - s * py  # [m] rotated point, relative to the robot
        ry = s * px + c * py
        d, g = self.field.lookup_xy(rx + x[0], ry + x[1])
        jac = np.empty((len(d), 3))
        jac[:, :2] = g
        jac[:, 2] = g[:, 1] * rx - g[:, 0] * ry  # d(q)/d(theta) = (-ry, rx)
        return d, jac

    def refine(self, points: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, int]:
        """Levenberg-Marquardt on the Huber cost of the point-to-field distances from ``start``; (pose, iterations)."""
        cfg = self.cfg
        x = start.copy()
        d, jac = self.residuals(points, x)
        cost, w = _huber(d, cfg.huber_delta)
        total, lam, it = float(cost.sum()), 1e-3, 0
        hess = grad = None  # the normal equations at x, kept while rejected steps only raise the damping
        for it in range(1, cfg.iterations + 1):
            if hess is None or grad is None:
                jw = jac * w[:, None]
                hess, grad = jw.T @ jac, jw.T @ d
            step = np.linalg.solve(hess + np.diag(lam * hess.diagonal()) + DAMPING_FLOOR, -grad)
            x_new = x + step
            d_new, jac_new = self.residuals(points, x_new)
            cost_new, w_new = _huber(d_new, cfg.huber_delta)
            total_new = float(cost_new.sum())
            if total_new < total:
                x, d, jac, w, total, hess = x_new, d_new, jac_new, w_new, total_new, None
                lam = max(lam * 0.1, 1e-7)
                if abs(step[0]) < 1e-4 and abs(step[1]) < 1e-4 and abs(step[2]) < 1e-4:
                    break
            else:
                lam *= 10.0
                if lam > 1e4:
                    break
        return x, it

    def _evaluate(self, points: np.ndarray, x: np.ndarray, iters: int) -> MatchResult:
        """Quality signals and covariance s^2 (J_in^T J_in)^-1 (inflated, floored) of the inliers at pose x."""
        cfg = self.cfg
        d, jac = self.residuals(points, x)
        a = np.abs(d)
        inl = a <= cfg.inlier_distance
        n, k = len(d), int(np.count_nonzero(inl))
        pose = Pose2D(float(x[0]), float(x[1]), wrap_angle(float(x[2])))
        score = float(np.exp(-0.5 * (d / cfg.score_sigma) ** 2).mean())
        if k <= 3:
            return MatchResult(pose, np.eye(3) * HUGE_VARIANCE, k / n, math.inf, score, n, iters)
        s2 = float(d[inl] @ d[inl]) / (k - 3)  # [m^2] residual variance of the inliers
        j = jac[inl]
        info = j.T @ j  # information of the inliers per unit residual variance
        cov = cfg.covariance_scale * s2 * np.linalg.inv(info + 1e-9 * np.eye(3))
        floor = np.array([cfg.min_sigma_xy, cfg.min_sigma_xy, cfg.min_sigma_theta]) ** 2
        cov = cov + np.diag(np.maximum(floor - np.diag(cov), 0.0))
        evals, evecs = np.linalg.eigh(cov)
        cov = (evecs * np.minimum(evals, HUGE_VARIANCE)) @ evecs.T  # a degenerate (corridor) axis stays finite
        cov = 0.5 * (cov + cov.T)
        return MatchResult(pose, cov, k / n, float(a[inl].mean()), score, n, iters)
