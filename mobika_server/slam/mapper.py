"""Incremental graph SLAM: scan-to-submap front end, keyframes, loop closures, pose-graph optimisation."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry import wrap_angle
from ..localization.scan_matcher import MatchResult, scan_points
from ..messages import LaserScan, Pose2D
from .config import FRONT_END_MATCHER, RETRY_THETA_STEP, RETRY_XY_STEP, SlamConfig
from .icp import PointToLine
from .loop_closure import LoopCandidate, LoopSearch, LoopSearcher, match_information
from .pose_graph import Edge, PoseGraph, sqrt_information
from .se2 import between, compose
from .submap import local_matcher


@dataclass(slots=True)
class MapperStats:
    scans: int = 0
    matched: int = 0
    filtered: int = 0  # scans the motion filter placed by odometry, unmatched
    retries: int = 0  # poor front-end matches tried again in the wider window
    retried: int = 0  # of them, those the wider match replaced
    keyframes: int = 0
    loop_searches: int = 0
    loop_candidates: int = 0
    loop_closures: int = 0
    loop_maps: int = 0  # local maps the loop search built (the other candidates reused one)
    optimisations: int = 0
    rejected: list[LoopCandidate] = field(default_factory=list)


class GraphSlam:
    """Feed (odometry pose, scan) pairs with :meth:`update`; every scan gets a pose, keyframes form the graph.

    Each scan is matched against a submap of the last ``submap_keyframes`` keyframes around the odometry
    prediction x̂_k = x_{k-1} ⊕ (o_{k-1}⁻¹ ⊕ o_k), which the refinement also keeps as a motion prior; with a motion
    filter only scans that moved motion_filter_* since the last matched one are matched, the others keep x̂_k; a match
    scoring under retry_below_score is tried once more in a wider window (an odometry step far off). A scan that
    moved keyframe_distance/angle from the last keyframe becomes one, with an edge from it. Every loop_every-th
    keyframe searches closures; a closure that another one nearby in time agrees with is added to the graph with
    its partner and the graph is optimised.
    The first scan's pose is ``start`` [map] (default the origin): the map frame is where the drive began.
    """

    def __init__(self, cfg: SlamConfig | None = None, start: np.ndarray | None = None) -> None:
        self.cfg = cfg or SlamConfig()
        self.start = np.zeros(3) if start is None else np.asarray(start, dtype=float).copy()  # first pose [map]
        self.matcher_cfg = FRONT_END_MATCHER.model_copy(update={"max_range": self.cfg.max_range})
        self.graph = PoseGraph()
        self.clouds: list[np.ndarray] = []  # base_link points per keyframe
        self.travel: list[float] = []  # [m] path length at each keyframe
        self.scan_keyframe: list[int] = []  # keyframe each scan hangs off
        self.scan_offset: list[np.ndarray] = []  # pose of each scan in its keyframe's frame
        self.stats = MapperStats()
        self.searcher = LoopSearcher(self.cfg, self.clouds)
        self._matcher = None
        self._icp: PointToLine | None = None
        self._last_odom: np.ndarray | None = None
        self._matched: tuple[np.ndarray, float] | None = None  # odometry pose and time of the last matched scan
        self._pose: np.ndarray | None = None
        self._travel = 0.0
        self._optimised_at = 0  # keyframe at the last optimisation

    @property
    def pose(self) -> np.ndarray | None:
        """Latest scan's pose [map] (x, y, θ)."""
        return None if self._pose is None else self._pose.copy()

    def update(self, odom: np.ndarray, scan: LaserScan) -> np.ndarray:
        """Integrate one scan taken at odometry pose ``odom`` (x, y, θ) [odom]; returns its pose [map]."""
        odom = np.asarray(odom, dtype=float)
        self.stats.scans += 1
        if self._pose is None:
            self._pose, self._last_odom, self._matched = self.start.copy(), odom, (odom, scan.stamp)
            self._add_keyframe(scan_points(scan, self.matcher_cfg.beams, self.cfg.max_range), None)
            return self.pose
        step = between(self._last_odom, odom)
        self._travel += float(np.hypot(step[0], step[1]))
        pred = compose(self._pose, step)
        self._last_odom = odom
        since_matched = between(self._matched[0], odom)
        if not self._moved_enough(since_matched, scan.stamp - self._matched[1]):
            self._pose = pred
            self.stats.filtered += 1
            self._hang_off_keyframe(pred)
            return self.pose
        self._matched = (odom, scan.stamp)
        cloud = scan_points(scan, self.matcher_cfg.beams, self.cfg.max_range)
        pose, sigma, matched = pred, self._prior_sigma(since_matched), False
        if self._matcher is not None and len(cloud) >= 10:
            res = self._match(cloud, Pose2D(*pred))
            if res.score >= self.cfg.min_match_score:
                pose, _ = self._icp.refine(
                    cloud, np.array(res.pose.as_tuple()), prior=None if sigma is None else pred, prior_sigma=sigma
                )
                pose[2] = wrap_angle(pose[2])
                self.stats.matched += 1
                matched = True
        self._pose = pose
        rel = between(self.graph.nodes[-1], pose)
        if np.hypot(rel[0], rel[1]) >= self.cfg.keyframe_distance or abs(rel[2]) >= self.cfg.keyframe_angle:
            info = self._match_information(cloud, pose, sigma) if matched else None
            self._add_keyframe(cloud, rel, info)
        else:
            self._hang_off_keyframe(pose)
        return self.pose

    def _match(self, cloud: np.ndarray, guess: Pose2D) -> MatchResult:
        """The front end's match of ``cloud`` around ``guess``; one scoring under retry_below_score is tried once more
        in the wider retry_search_* window (coarser steps) and replaced if that scores retry_min_gain better and at
        least min_match_score (a wider match that is not used either is not counted as replacing)."""
        cfg = self.cfg
        res = self._matcher.match(cloud, guess)
        if res.score >= cfg.retry_below_score:
            return res
        self.stats.retries += 1
        wide = self._matcher.widened(
            search_xy=cfg.retry_search_xy, search_xy_step=RETRY_XY_STEP, search_theta=cfg.retry_search_theta,
            search_theta_step=RETRY_THETA_STEP,
        ).match(cloud, guess)
        if wide.score < max(res.score + cfg.retry_min_gain, cfg.min_match_score):
            return res
        self.stats.retried += 1
        return wide

    def _moved_enough(self, step: np.ndarray, elapsed: float) -> bool:
        """Whether a scan ``step`` (odometry motion) and ``elapsed`` [s] after the last matched one is matched:
        the motion filter (a threshold of 0 is not checked; all three 0: every scan)."""
        cfg = self.cfg
        limits = (cfg.motion_filter_distance, cfg.motion_filter_angle, cfg.motion_filter_time)
        moved = (float(np.hypot(step[0], step[1])), abs(float(step[2])), elapsed)
        return not any(limits) or any(lim > 0 and m >= lim for lim, m in zip(limits, moved, strict=True))

    def _hang_off_keyframe(self, pose: np.ndarray) -> None:
        """Place a scan that makes no keyframe in the latest keyframe's frame (it moves with it)."""
        self.scan_keyframe.append(len(self.graph.nodes) - 1)
        self.scan_offset.append(between(self.graph.nodes[-1], pose))

    def _prior_sigma(self, step: np.ndarray) -> np.ndarray | None:
        """Std devs (σ_x, σ_y [m], σ_θ [rad]) of the odometry prediction over ``step``, None without a prior."""
        cfg = self.cfg
        if cfg.prior_sigma_xy <= 0:
            return None
        moved = float(np.hypot(step[0], step[1]))
        theta = cfg.prior_sigma_theta + cfg.prior_sigma_rel * abs(float(step[2])) + cfg.prior_sigma_theta_per_m * moved
        xy = cfg.prior_sigma_xy + cfg.prior_sigma_rel * moved
        return np.array([xy, xy, theta])

    def _match_information(self, cloud: np.ndarray, pose: np.ndarray, sigma: np.ndarray | None) -> np.ndarray | None:
        """With ``odom_information = "match"``: a keyframe edge's square-root information shaped by the front end's
        match at ``pose`` (its ICP Hessian plus the motion prior's information ``sigma``), as loop edges' are."""
        cfg = self.cfg
        if cfg.odom_information != "match":
            return None
        h = self._icp.hessian(cloud, pose)
        if sigma is not None:
            h = h + np.diag(1.0 / np.square(sigma))
        return match_information(h, pose[2], cfg.odom_sigma_xy, cfg.odom_sigma_theta)

    def _add_keyframe(self, cloud: np.ndarray, rel: np.ndarray | None, info: np.ndarray | None = None) -> None:
        cfg = self.cfg
        k = self.graph.add_node(self._pose)
        if rel is not None:
            iso = sqrt_information(cfg.odom_sigma_xy, cfg.odom_sigma_theta)
            self.graph.add_edge(Edge(k - 1, k, rel, iso if info is None else info))
        self.clouds.append(cloud)
        self.travel.append(self._travel)
        self.scan_keyframe.append(k)
        self.scan_offset.append(np.zeros(3))
        self.stats.keyframes = k + 1
        if cfg.loop_closure and k % cfg.loop_every == 0:
            self._search_loops(k)
        if k % cfg.submap_every == 0 or self._matcher is None:
            self._rebuild_submap()

    def _rebuild_submap(self) -> None:
        k0 = max(0, len(self.clouds) - self.cfg.submap_keyframes)
        poses = np.array(self.graph.nodes[k0:])
        self._matcher, pts = local_matcher(
            poses, self.clouds[k0:], self.cfg.match_resolution, self.matcher_cfg, centre=self._pose[:2],
            radius=self.cfg.submap_radius,
        )
        self._icp = PointToLine(pts)

    def _search_loops(self, k: int) -> None:
        self._apply_closures(k, self.searcher.search(k, np.array(self.graph.nodes), np.array(self.travel)))

    def _closure_edges(self, search: LoopSearch) -> list[Edge]:
        """The graph edges of a search's closures."""
        cfg = self.cfg
        iso = sqrt_information(cfg.loop_sigma_xy, cfg.loop_sigma_theta)
        return [
            Edge(c.j, c.i, c.z, c.sqrt_info if cfg.loop_information == "match" and c.sqrt_info is not None else iso,
                 loop=True)
            for c in search.accepted
        ]

    def _count(self, search: LoopSearch) -> None:
        st = self.stats
        st.loop_searches += 1
        st.loop_candidates += search.tried
        st.loop_maps = search.maps_built
        st.loop_closures += len(search.accepted)

    def _apply_closures(self, k: int, search: LoopSearch) -> None:
        """Add keyframe k's closures to the graph and optimise it if they call for it."""
        self._count(search)
        new = self._closure_edges(search)
        self.graph.edges.extend(new)
        if new and self._needs_optimising(k, new):
            self.optimise()

    def _needs_optimising(self, k: int, new: list[Edge]) -> bool:
        """Whether closures ``new``, just added at keyframe k, are optimised now: always with optimise_every 1, else
        once optimise_every keyframes passed since the last optimisation or when one of them disagrees with the
        current poses by more than robust_scale std devs (it would move them)."""
        every = self.cfg.optimise_every
        if every <= 1 or k - self._optimised_at >= every:
            return True
        nodes = self.graph.nodes
        return any(
            float(np.linalg.norm(e.sqrt_info @ between(e.z, between(nodes[e.i], nodes[e.j])))) > self.cfg.robust_scale
            for e in new
        )

    def optimise(self) -> None:
        """Solve the pose graph and move the latest scan's pose with its keyframe."""
        self.graph.optimise(self.cfg.robust_loss, self.cfg.robust_scale)
        self.stats.optimisations += 1
        self._optimised_at = len(self.graph.nodes) - 1
        if self.scan_keyframe:
            self._pose = compose(self.graph.nodes[self.scan_keyframe[-1]], self.scan_offset[-1])

    def trajectory(self) -> np.ndarray:
        """(N, 3) poses [map] of every scan, each placed on its (optimised) keyframe."""
        nodes = np.array(self.graph.nodes)
        return compose(nodes[np.array(self.scan_keyframe)], np.array(self.scan_offset))
