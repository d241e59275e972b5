"""Global relocalization when lost (and a declared pose's check): search the whole map, reject ambiguous fits,
verify before "ok"; pure.

The robot stands still (its tasks have failed); when the view is ambiguous (symmetric rooms) or blocked it turns
in place for other scans, merged into one by odometry. A place is taken only if it is the one distinct place that
fits (no other within the ambiguity ratio) and agrees with the map beam by beam, or, among places that agree
about equally, the one whose match scores best by score_margin in distinct_views searches from different headings
in a row (the same place followed by odometry from view to view: as AMCL's particles gather in the room that
fits a little better while the robot turns). The EKF then keeps it "lost" until recover_matches of the following
corrections agree with it and with the odometry, so a false lock is dropped before it is ever reported "ok".
After turning give_up_angle with no place to take, the robot says it cannot find itself and stops turning and
searching until it has been moved (a declared pose ends it at once).

A declared pose (an operator's, or after the robot was carried) is checked the same way once merge_scans scans
have come in after it: kept "degraded" until then, confirmed when no distinct place fits clearly better (within
rival_beams of the best, so a declaration settles a symmetric room), else contradicted: relocalized to the place
that fits, or lost (searching, turning) when several do.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
from pydantic import Field

from ..config_base import Section
from ..geometry import compose, inverse
from ..messages import LaserScan, Odometry, Pose2D, Twist
from .global_search import GlobalSearch, GlobalSearchConfig, subsample
from .scan_matcher import scan_points

if TYPE_CHECKING:
    from .ekf import EkfLocalizer

MAX_POINTS = 2048  # every return of a scan is checked against a candidate place
CHECK_HEADING = 0.5  # [rad] a place turned further than this from a declared pose is another place
VIEW_HEADING = 0.5  # [rad] a search counts as another view once the robot has turned this far since the last one
MOVED = (0.3, 0.5)  # [m, rad] moved this far since giving up: search again


class RelocalizationConfig(Section):
    """Options of the global relocalization ([localization.relocalization])."""

    enabled: bool = Field(True, description="search the whole map by itself when lost")
    retry_period: float = Field(3.0, gt=0.0, le=600.0, description="[s] between searches while still lost")
    merge_scans: int = Field(4, ge=1, le=32, description="recent scans merged (by odometry) into one search")
    turn_angle: float = Field(1.57, ge=0.0, le=6.3, description="[rad] turn in place for more view (0: never turn)")
    turn_speed: float = Field(0.4, gt=0.0, le=2.0, description="[rad/s] angular speed of that turn")
    rival_beams: float = Field(
        0.95, gt=0.0, le=1.0,
        description="another place explaining this share of the beams the best one explains makes the view ambiguous",
    )
    min_explained: float = Field(
        0.75, ge=0.0, le=1.0,
        description="share of all returns a place must explain (end on mapped structure) to be taken",
    )
    verify_timeout: float = Field(8.0, gt=0.0, le=120.0, description="[s] a candidate not confirmed by then is dropped")
    score_margin: float = Field(
        0.02, gt=0.0, le=1.0,
        description="mean match likelihood (0..1) by which one of several equally agreeing places must fit best in "
        "each of distinct_views views to be taken",
    )
    distinct_views: int = Field(
        3, ge=2, le=32, description="searches in a row, each from a heading turned 0.5 rad on, that one place must "
        "lead by score_margin (followed by odometry from one to the next)",
    )
    give_up_angle: float = Field(
        6.3, ge=0.0, le=62.9, description="[rad] turned in place while lost with no place to take, after which the "
        "robot says it cannot find itself and stops (until moved or its pose is set; 0: never give up)",
    )
    check_declared: bool = Field(
        True, description="check a declared pose with a search of the whole map before it may be 'ok'"
    )
    check_distance: float = Field(
        0.5, gt=0.0, le=10.0,
        description="[m] a place fitting clearly better this far from a declared pose (or 0.5 rad off) contradicts it",
    )
    search: GlobalSearchConfig = GlobalSearchConfig()


@dataclass(frozen=True, slots=True)
class Candidate:
    """A place refined by the local matcher: pose [map], covariance, match score, beam consistency."""

    pose: Pose2D
    covariance: np.ndarray
    score: float
    consistency: float
    structure_beams: int
    agree: int  # beams ending on mapped structure at this pose (of the newest scan)
    explained: float  # agree / all returns of the newest scan


@dataclass(frozen=True, slots=True)
class SearchResult:
    """What one search found: the candidates (best first), the odometry of the scan searched, wall time [s]."""

    candidates: list[Candidate]
    odom: Odometry
    seconds: float
    nodes: int
    current: Candidate | None = None  # a declared pose under check, refined and counted like the candidates


@dataclass
class SearchJob:
    """The heavy part, run in a worker thread: global search, then each place refined and checked beam by beam."""

    ekf: EkfLocalizer
    search: GlobalSearch
    merged: np.ndarray  # (N, 2) [m] points of the merged scans in the newest scan's base_link
    points: np.ndarray  # (M, 2) [m] points of the newest scan alone
    laser: tuple[float, float]
    odom: Odometry  # odometry at the newest scan's stamp
    current: Pose2D | None = None  # [map] a declared pose to check at the newest scan's stamp
    check_distance: float = 0.5  # [m] the current pose's refinement may move it this far at most

    def run(self) -> SearchResult:
        t0 = time.perf_counter()
        cfg = self.search.cfg
        places = self.search.search(subsample(self.merged, cfg.beams, cfg.max_range, self.laser))
        out = sorted((self._candidate(p.pose) for p in places), key=lambda k: (-k.agree, -k.score))
        current = None if self.current is None else self._candidate(self.current, self.check_distance)
        return SearchResult(out, self.odom, time.perf_counter() - t0, self.search.last_stats.nodes, current)

    def _candidate(self, pose: Pose2D, reach: float = math.inf) -> Candidate:
        """The pose refined by the local matcher (kept where it was if that moves it beyond ``reach`` [m]), counted
        beam by beam against the map."""
        m = self.ekf.matcher.match(self.points, pose)
        if math.hypot(m.pose.x - pose.x, m.pose.y - pose.y) > reach:
            m = replace(m, pose=pose)
        c = self.ekf.consistency.check(self.points, self.laser, m.pose)
        frac = c.fraction if c.structure_beams else 0.0
        total = max(1, c.agree + c.through + c.other)
        return Candidate(m.pose, m.covariance, m.score, frac, c.structure_beams, c.agree, c.agree / total)


@dataclass
class _Turn:
    last_theta: float  # [rad] odometry heading at the previous period
    turned: float = 0.0  # [rad] turned so far


@dataclass
class _Lead:
    frame: tuple[float, float, float]  # the leading place's odom frame in the map (fixed while the robot turns)
    theta: float  # [rad] odometry heading of its latest view
    views: int = 1


def _same_frame(a: tuple[float, float, float], b: tuple[float, float, float], cfg: GlobalSearchConfig) -> bool:
    dth = abs(math.remainder(a[2] - b[2], 2 * math.pi))
    return math.hypot(a[0] - b[0], a[1] - b[1]) < cfg.distinct_xy and dth < cfg.distinct_theta


class _Scan:
    """A remembered scan with the odometry of its stamp; its points are made when a search first merges it."""

    def __init__(self, scan: Callable[[], LaserScan], odom: Odometry, max_range: float) -> None:
        self._scan, self.odom, self._max_range = scan, odom, max_range

    @cached_property
    def points(self) -> np.ndarray:
        return scan_points(self._scan(), MAX_POINTS, self._max_range)


@dataclass
class RelocalizationStatus:
    """What the relocalizer does and found, for status and diagnostics."""

    state: str = "idle"  # idle | checking (a declared pose) | searching | turning | verifying | gave_up
    message: str | None = None
    attempts: int = 0
    searches: int = 0
    relocalized: int = 0
    last_search_s: float | None = None
    candidates: list[dict] = field(default_factory=list)
    fits_map: bool | None = None  # False: no place on the map fits the scan
    declared: str | None = None  # the last declared pose's check: confirmed | contradicted (None: none done)


class Relocalizer:
    """Decides when to search, what a search means, when to turn; the service runs the jobs it hands out."""

    def __init__(self, ekf: EkfLocalizer, search: GlobalSearch, cfg: RelocalizationConfig = RelocalizationConfig()):
        self.ekf, self.global_search, self.cfg = ekf, search, cfg
        self.status = RelocalizationStatus()
        self._scans: list[_Scan] = []
        self._next_search = -math.inf  # [s]
        self._turn: _Turn | None = None
        self._want_turn = False
        self._verify_since: float | None = None
        self._lost_since: float | None = None
        self._laser = (0.0, 0.0)  # [m] the laser in base_link, from the scans
        self._check = False  # a declared pose waits for its whole-map check
        self._scans_since = -math.inf  # [s] scans stamped before this (taken before the declaration) are not kept
        self._lead: _Lead | None = None  # the place that fitted best among equals in the latest views
        self._turned = 0.0  # [rad] turned in place since lost (or since the robot was last moved)
        self._gave_up_at: Odometry | None = None  # where the robot stood when it said it cannot find itself

    def reset(self, check: bool = False, stamp: float = -math.inf) -> None:
        """The pose was declared by hand: forget the search; with ``check``, check the pose against the whole map
        with the scans stamped from ``stamp`` [s] on (kept "degraded" until then)."""
        self.status = RelocalizationStatus(relocalized=self.status.relocalized, searches=self.status.searches)
        self._scans.clear()
        self._turn, self._want_turn, self._verify_since, self._lost_since = None, False, None, None
        self._next_search = -math.inf
        self._lead, self._turned, self._gave_up_at = None, 0.0, None
        self._check = check and self.cfg.enabled and self.cfg.check_declared
        self._scans_since = stamp
        if self._check:
            self.ekf.require_check()
            self.status.state, self.status.message = "checking", "declared pose: checking it against the whole map"

    def add_scan(self, scan: LaserScan, masked: Callable[[], LaserScan] | None = None) -> None:
        """Remember a scan with the odometry of its stamp, for merging into the next search (``masked``: the scan
        to merge instead, made only if a search merges it)."""
        if scan.stamp < self._scans_since:
            return
        odom = self.ekf.odometry_at(scan.stamp)
        if odom is None:
            return
        self._scans.append(_Scan(masked or (lambda: scan), odom, self.ekf.cfg.matcher.max_range))
        del self._scans[: -self.cfg.merge_scans]
        self._laser = (scan.mount.x, scan.mount.y)

    def step(self, t: float, odom: Odometry | None) -> SearchJob | None:
        """Advance at robot time t [s]; a job to run when a search is due."""
        st, quality = self.status, self.ekf.quality
        if not self.cfg.enabled:
            return None
        if self._check and quality != "lost":
            return self._check_job(t, odom)
        if self._check:  # the scans made it lost before the check: the search when lost takes over
            self._check = False
            self.ekf.pass_check()
        if st.state == "verifying":
            if quality != "lost":
                st.state, st.relocalized = "idle", st.relocalized + 1
                took = t - self._lost_since if self._lost_since is not None else 0.0
                p = self.ekf.pose()
                deg = math.degrees(p.theta)
                st.message = f"relocalized at ({p.x:.2f}, {p.y:.2f}) m, {deg:.0f} deg after {took:.1f} s"
                st.fits_map, self._lost_since = True, None
                return None
            if self.ekf.lost_streak >= 2 or t - self._verify_since > self.cfg.verify_timeout:
                st.state, st.message = "idle", "the place found did not hold against the next scans: searching again"
                self._next_search = t
            else:
                return None
        if quality != "lost":
            if st.state != "idle":
                self.reset()
            self._lost_since = None
            return None
        if self._lost_since is None:
            self._lost_since = t
        if st.state == "searching":
            return None
        if st.state == "gave_up":
            if not self._moved(odom):
                return None
            st.state, self._turned, self._gave_up_at, self._lead = "idle", 0.0, None, None
            st.message = "moved since giving up: searching the whole map again"
        if self._turn is not None:
            return None
        if t < self._next_search or not self._scans or odom is None:
            return None
        return self._job(t)

    def _check_job(self, t: float, odom: Odometry | None) -> SearchJob | None:
        """The declared pose's check, once merge_scans scans came in after it (one search at a time)."""
        if t < self._next_search or len(self._scans) < self.cfg.merge_scans or odom is None:
            return None
        job = self._job(t, "checking")
        job.current = Pose2D(*compose(self.ekf.map_T_odom, job.odom.pose.as_tuple()))
        job.check_distance = self.cfg.check_distance
        return job

    def _job(self, t: float, state: str = "searching") -> SearchJob:
        st = self.status
        st.state, st.attempts, st.searches = state, st.attempts + 1, st.searches + 1
        st.message = st.message or "lost: searching the whole map for the scan"
        newest = self._scans[-1]
        back = inverse(newest.odom.pose.as_tuple())
        merged = [newest.points]
        for s in self._scans[:-1]:
            rel = compose(back, s.odom.pose.as_tuple())  # older base frame in the newest one
            c, sn = math.cos(rel[2]), math.sin(rel[2])
            p = s.points
            merged.append(np.column_stack((rel[0] + c * p[:, 0] - sn * p[:, 1], rel[1] + sn * p[:, 0] + c * p[:, 1])))
        return SearchJob(self.ekf, self.global_search, np.vstack(merged), newest.points, self._laser, newest.odom)

    def finish(self, t: float, result: SearchResult) -> None:
        """Take a finished search's result at robot time t [s]."""
        st, lc = self.status, self.ekf.cfg
        st.last_search_s = round(result.seconds, 3)
        st.candidates = [
            {"x": round(c.pose.x, 3), "y": round(c.pose.y, 3), "theta": round(c.pose.theta, 4),
             "score": round(c.score, 3), "consistency": round(c.consistency, 3), "agreeing_beams": c.agree,
             "explained": round(c.explained, 3)}
            for c in result.candidates
        ]
        self._next_search = t + self.cfg.retry_period
        st.state = "idle"
        good = [c for c in result.candidates if self._fits(c)]
        if result.current is not None:
            if self._check:
                self._finish_check(t, result, good)
            return
        if not good:
            best = max(result.candidates, key=lambda c: c.explained * c.consistency, default=None)
            found = "no place found" if best is None else (
                f"the best place explains {best.explained * 100:.0f} % of the returns "
                f"({self.cfg.min_explained * 100:.0f} % needed) and agrees on {best.consistency * 100:.0f} % of the "
                f"beams that should see mapped walls ({lc.ok_consistency * 100:.0f} % needed)"
            )
            st.fits_map, self._lead = False, None
            self._ask_turn(result.odom, f"the scan does not fit the map here: {found}")
            return
        rivals = [c for c in good[1:] if c.agree >= self.cfg.rival_beams * good[0].agree]
        if rivals:
            st.fits_map = True
            equal = [good[0], *rivals]
            best = self._leader(equal, result.odom)
            if best is not None:
                self._take(t, result, best, f" (it fitted best of {len(equal)} in {self.cfg.distinct_views} views)")
                return
            where = ", ".join(f"({c.pose.x:.1f}, {c.pose.y:.1f})" for c in equal)
            why = f"{len(rivals) + 1} places fit the scan about equally (a symmetric view): {where} m"
            self._ask_turn(result.odom, why, "; turning for more view (or set the pose)")
            return
        self._take(t, result, good[0])

    def _take(self, t: float, result: SearchResult, best: Candidate, why: str = "") -> None:
        st = self.status
        self.ekf.relocalize(best.pose, result.odom, best.covariance + np.diag([0.02**2, 0.02**2, 0.01**2]))
        st.state, st.fits_map, self._lead = "verifying", True, None
        st.message = (
            f"found a place at ({best.pose.x:.2f}, {best.pose.y:.2f}) m{why}: checking it against the next scans"
        )
        self._verify_since = t

    def _leader(self, equal: list[Candidate], odom: Odometry) -> Candidate | None:
        """The place to take among ``equal`` ones: the one that has fitted best by score_margin in distinct_views
        views in a row, each from another heading; None until then (the lead is counted here)."""
        ranked = sorted(equal, key=lambda c: -c.score)
        if ranked[0].score - ranked[1].score < self.cfg.score_margin:
            self._lead = None
            return None
        frame = compose(ranked[0].pose.as_tuple(), inverse(odom.pose.as_tuple()))  # its odom frame in the map
        lead = self._lead
        if lead is not None and _same_frame(lead.frame, frame, self.global_search.cfg):
            if abs(math.remainder(odom.pose.theta - lead.theta, 2 * math.pi)) < VIEW_HEADING:
                return None  # the same view again: no new evidence
            lead.views, lead.theta = lead.views + 1, odom.pose.theta
        else:
            self._lead = lead = _Lead(frame, odom.pose.theta)
        return ranked[0] if lead.views >= self.cfg.distinct_views else None

    def _moved(self, odom: Odometry | None) -> bool:
        a = self._gave_up_at
        if odom is None or a is None:
            return False
        dx, dy, dth = compose(inverse(a.pose.as_tuple()), odom.pose.as_tuple())
        return math.hypot(dx, dy) >= MOVED[0] or abs(math.remainder(dth, 2 * math.pi)) >= MOVED[1]

    def _fits(self, c: Candidate) -> bool:
        """A place agrees with the map enough to be taken."""
        lc = self.ekf.cfg
        return (
            c.consistency >= lc.ok_consistency and c.structure_beams >= lc.min_structure_beams
            and c.explained >= self.cfg.min_explained
        )

    def _finish_check(self, t: float, result: SearchResult, good: list[Candidate]) -> None:
        """Confirm the declared pose, or take the place that fits clearly better, or search as lost."""
        st, cur = self.status, result.current
        near = [c for c in good if self._near(c.pose, cur.pose)]
        far = [c for c in good if not self._near(c.pose, cur.pose)]
        here = f"the declared pose ({cur.pose.x:.2f}, {cur.pose.y:.2f}) m explains {cur.explained * 100:.0f} %"
        if not good and not self._fits(cur):
            st.state = "checking"
            st.message = f"declared pose not confirmed yet: no place fits the scans well ({here} of the returns)"
            return
        best_far = far[0] if far else None
        if best_far is None or max([cur.agree, *(c.agree for c in near)]) >= self.cfg.rival_beams * best_far.agree:
            self._check, st.declared = False, "confirmed"
            st.message = f"declared pose confirmed by a search of the whole map ({here} of the returns)"
            self.ekf.pass_check()
            return
        self._check, st.declared = False, "contradicted"
        rivals = [
            c for c in far[1:]
            if c.agree >= self.cfg.rival_beams * best_far.agree and not self._near(c.pose, best_far.pose)
        ]
        there = f"({best_far.pose.x:.2f}, {best_far.pose.y:.2f}) m explains {best_far.explained * 100:.0f} %"
        if rivals:
            self.ekf.contradict()
            self._lost_since = t
            st.message = f"declared pose contradicted by the scans: {here} of the returns, {there}; searching"
            self._next_search = -math.inf
            return
        self.ekf.relocalize(best_far.pose, result.odom, best_far.covariance + np.diag([0.02**2, 0.02**2, 0.01**2]))
        st.state, st.fits_map, self._verify_since, self._lost_since = "verifying", True, t, t
        st.message = f"declared pose contradicted by the scans: {here} of the returns, {there}: checking it"

    def _near(self, a: Pose2D, b: Pose2D) -> bool:
        dth = abs(math.remainder(a.theta - b.theta, 2 * math.pi))
        return math.hypot(a.x - b.x, a.y - b.y) <= self.cfg.check_distance and dth <= CHECK_HEADING

    def _ask_turn(self, odom: Odometry, why: str, then: str = "") -> None:
        """Turn for more view (the message: ``why`` and ``then``), or, after give_up_angle of turning, say that the
        robot cannot find itself (``why``) and stop."""
        st, limit = self.status, self.cfg.give_up_angle
        if limit > 0.0 and self._turned >= limit - 1e-3:
            st.state, self._gave_up_at, self._want_turn = "gave_up", odom, False
            st.message = (
                f"cannot find itself: after turning {math.degrees(self._turned):.0f} deg, {why}; "
                "stopped: set the pose (POST /localization/pose) or move the robot"
            )
            return
        st.message = why + then
        self._want_turn = self.cfg.turn_angle > 0.0

    def turn_command(self, odom: Odometry | None) -> Twist | None:
        """The turn in place this period, while one is wanted (the runtime asks only when the robot is idle)."""
        if odom is None or (self._turn is None and not self._want_turn):
            return None
        th = odom.pose.theta
        if self._turn is None:
            self._turn, self._want_turn = _Turn(th), False
            self.status.state = "turning"
        turn = self._turn
        step = abs(math.remainder(th - turn.last_theta, 2 * math.pi))
        turn.turned += step
        self._turned += step
        turn.last_theta = th
        if turn.turned >= self.cfg.turn_angle:
            self._turn = None
            self.status.state = "idle"
            self._next_search = -math.inf
            return Twist()
        return Twist(0.0, self.cfg.turn_speed)

    def cancel_turn(self) -> None:
        """A task, teleop or the e-stop took over: stop asking for the turn."""
        if self._turn is not None:
            self._turn = None
            self.status.state = "idle"
