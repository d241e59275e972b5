"""Loop-closure search: old keyframes near the current one, a wide correlative match, a score gate, consistency."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..messages import Pose2D
from .config import LOOP_MATCHER, SlamConfig
from .loop_maps import LoopMaps
from .se2 import between, compose, inverse

MAX_SIGMA = 1.0  # [m, rad] a loop edge's std dev in its least fixed direction at most


@dataclass(frozen=True, slots=True)
class LoopCandidate:
    """Keyframe i seen from keyframe j: measured z = x_j⁻¹ ⊕ x_i with the match quality."""

    i: int
    j: int
    z: np.ndarray
    score: float
    inliers: float
    sqrt_info: np.ndarray | None = None  # (3, 3) of the edge, shaped by the match (None: the configured σ)


def candidates(poses: np.ndarray, travel: np.ndarray, i: int, cfg: SlamConfig) -> list[int]:
    """Keyframes within loop_search_radius of keyframe i that lie loop_min_travel of path behind it, nearest first."""
    old = np.nonzero(travel[i] - travel[: i + 1] >= cfg.loop_min_travel)[0]
    if not len(old):
        return []
    d = np.hypot(*(poses[old, :2] - poses[i, :2]).T)
    near = old[d <= cfg.loop_search_radius]
    near = near[np.argsort(np.hypot(*(poses[near, :2] - poses[i, :2]).T))]
    picked: list[int] = []
    for j in near:  # spread the tries: skip candidates next to one already picked
        if all(abs(int(j) - k) > cfg.loop_window for k in picked):
            picked.append(int(j))
        if len(picked) == cfg.loop_candidates:
            break
    return picked


def match_candidate(
    poses: np.ndarray, clouds: list[np.ndarray], i: int, j: int, cfg: SlamConfig, maps: LoopMaps
) -> LoopCandidate | None:
    """Match keyframe i's cloud in the local map around keyframe j (±loop_window keyframes, from ``maps``): the wide
    correlative search and robust refinement on the likelihood field, gated by score, inliers and the search's
    uniqueness (its best score must beat every position loop_unique_distance away by loop_min_unique), then
    point-to-line ICP; in the map's frame (its first keyframe's)."""
    lo, hi = maps.window(i, j, cfg.loop_window)
    if hi <= j or lo > j:
        return None
    m = maps.get(poses, clouds, lo, hi)
    res, unique = m.matcher.match_unique(clouds[i], Pose2D(*between(poses[lo], poses[i])), cfg.loop_unique_distance)
    ambiguous = cfg.loop_min_unique > 0 and unique < cfg.loop_min_unique
    if res.score < cfg.loop_min_score or res.inlier_fraction < cfg.loop_min_inliers or ambiguous:
        return None
    icp = m.point_to_line()
    pose, _ = icp.refine(clouds[i], np.array(res.pose.as_tuple()))  # sub-cell, as the front end
    z = between(m.shape[j - lo], pose)
    info = match_information(icp.hessian(clouds[i], pose), pose[2], cfg.loop_sigma_xy, cfg.loop_sigma_theta)
    return LoopCandidate(i, j, z, res.score, res.inlier_fraction, info)


def match_information(h: np.ndarray, theta: float, sigma_xy: float, sigma_theta: float) -> np.ndarray:
    """Square-root information (3 x 3, upper triangular) of a loop edge from its match's Hessian ``h`` [map] at a
    pose of heading ``theta``: the covariance h⁻¹ turned into the edge's frame keeps the match's shape (a corridor
    fixes the pose across, hardly along its axis), scaled so that its best-fixed direction has std dev
    ``sigma_xy`` and its heading at least ``sigma_theta``; no direction looser than MAX_SIGMA. An isotropic σ
    instead lets closures along corridors pull the graph by their unfixed, along-axis error."""
    c, s = np.cos(theta), np.sin(theta)
    g = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    cov = np.linalg.inv(g.T @ h @ g + 1e-9 * np.eye(3))
    cov *= sigma_xy**2 / max(float(np.linalg.eigvalsh(cov[:2, :2])[0]), 1e-18)
    cov[2, 2] = max(cov[2, 2], sigma_theta**2)
    w, v = np.linalg.eigh(cov)
    info = v @ np.diag(1.0 / np.clip(w, 1e-12, MAX_SIGMA**2)) @ v.T
    return np.linalg.cholesky(info).T


def correction(poses: np.ndarray, c: LoopCandidate) -> np.ndarray:
    """The map-frame transform T that moves keyframe i onto where the closure puts it: T ⊕ x_i = x_j ⊕ z."""
    return compose(compose(poses[c.j], c.z), inverse(poses[c.i]))


def consistent(poses: np.ndarray, a: LoopCandidate, b: LoopCandidate, cfg: SlamConfig) -> bool:
    """Two closures agree if their corrections, applied to the later keyframe, differ by less than the tolerances."""
    if abs(a.i - b.i) > cfg.loop_consistency_window:
        return False
    k = max(a.i, b.i)
    d = between(compose(correction(poses, a), poses[k]), compose(correction(poses, b), poses[k]))
    return bool(np.hypot(d[0], d[1]) <= cfg.loop_consistency_xy and abs(d[2]) <= cfg.loop_consistency_theta)


@dataclass(frozen=True, slots=True)
class LoopSearch:
    """What one keyframe's loop search found: the closures it accepts, the candidates it tried, maps built so far."""

    accepted: list[LoopCandidate]
    tried: int
    maps_built: int


class LoopSearcher:
    """The loop search with its own state (closures waiting for a partner, the local maps) over keyframe clouds
    (base_link) ``clouds``, a list the mapper appends to; it may run beside the front end, in a thread or another
    process (:mod:`.pipelined`)."""

    def __init__(self, cfg: SlamConfig, clouds: list[np.ndarray]) -> None:
        self.cfg, self.clouds = cfg, clouds
        self.maps = LoopMaps(cfg.resolution, LOOP_MATCHER)
        self.pending: list[LoopCandidate] = []

    def search(self, k: int, poses: np.ndarray, travel: np.ndarray) -> LoopSearch:
        """Keyframe k's search at ``poses`` (N, 3) [map] and ``travel`` (N,) [m]: a closure that another one nearby
        in time agrees with is accepted with its partner, the others wait loop_consistency_window keyframes. A
        partner, waiting or just accepted, must be another keyframe's: the same scan matched in two overlapping
        windows agrees with itself, right or wrong (Intel: keyframe 288 closed twice, both 52° off)."""
        cfg = self.cfg
        accepted: list[LoopCandidate] = []
        tried = 0
        for j in candidates(poses, travel, k, cfg):
            tried += 1
            c = match_candidate(poses, self.clouds, k, j, cfg, self.maps)
            if c is None:
                continue
            partners = [p for p in self.pending if p.i != c.i and consistent(poses, p, c, cfg)]
            if partners or any(a.i != c.i and consistent(poses, a, c, cfg) for a in accepted):
                accepted.extend(p for p in partners if p not in accepted)
                accepted.append(c)
            else:
                self.pending.append(c)
        self.pending = [p for p in self.pending if k - p.i <= cfg.loop_consistency_window and p not in accepted]
        return LoopSearch(accepted, tried, self.maps.built)
