"""EKF localization in the map frame: wheel-odometry prediction, scan-to-map pose correction, quality monitor.

Quality is judged from the pose's consistency with the map (:mod:`.consistency`), never from how much of the scan
hits mapped walls nor from how late a correction came: beams on people and moved furniture are outliers of the
match; beams that pass through mapped walls, a match far from the prediction and a growing covariance are not.
A match far from a prediction that itself agrees with the map was pulled (by a person, a moved chair): rejected,
but no evidence against the pose. A standing robot sees the same view scan after scan: those matches are one
measurement, not hundreds, so while the odometry has not moved since the last fused one the covariance is kept
at least the match's own (AMCL's update_min_d / update_min_a: no new information without motion).
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..geometry import compose, inverse, wrap_angle
from ..mapping.grid import OccupancyGrid
from ..messages import LaserScan, Odometry, Pose2D
from .config import LocalizationConfig
from .consistency import Consistency, MapConsistency
from .likelihood_field import LikelihoodField
from .scan_matcher import MatchResult, ScanMatcher, scan_points

H = np.eye(3)  # the matcher measures the state (x, y, theta) directly
I3 = np.eye(3)


@dataclass(frozen=True, slots=True)
class Correction:
    """Outcome of one correction: status accepted | rejected_match | rejected_gate | skipped | stale (prepared
    before the pose was declared: dropped), gate d^2, the match.

    ``evidence`` is what the correction says about the pose: consistent, inconsistent (contradicts the map), or
    none (too little mapped structure in view, or skipped); ``consistency`` the beam counts it was judged by.
    """

    status: str
    d2: float = math.nan
    match: MatchResult | None = None
    evidence: str = "none"
    consistency: Consistency | None = None

    @property
    def accepted(self) -> bool:
        return self.status == "accepted"


@dataclass(frozen=True, slots=True)
class Measurement:
    """What a scan says about the pose: the match and the map consistency at the match and at the guess."""

    match: MatchResult
    at_match: Consistency
    at_guess: Consistency


@dataclass(frozen=True, slots=True, eq=False)
class MatchJob:
    """A correction prepared on the filter's thread: its ``measure`` reads only this snapshot and the map."""

    ekf: EkfLocalizer
    generation: int  # the filter's pose generation when prepared
    t: float  # [s] the correction's time
    odom: Odometry | None  # the odometry the state was predicted to when prepared
    u: tuple[float, float, float]  # odometry increment (robot frame) from the scan's stamp to ``odom``
    guess: Pose2D  # [map] the predicted pose at the scan's stamp
    points: np.ndarray  # (N, 2) [m] base_link scan points
    laser: tuple[float, float]  # [m] the laser's position in base_link

    def measure(self) -> Measurement:
        """Scan match around the guess and map consistency: pure, thread-safe (the map is never changed)."""
        ekf, pts, guess = self.ekf, self.points, self.guess
        match = ekf.matcher.match(pts, guess)
        at_match = ekf.consistency.check(pts, self.laser, match.pose)
        cfg = ekf.cfg
        if at_match.structure_beams >= cfg.min_structure_beams and at_match.fraction >= cfg.min_consistency:
            return Measurement(match, at_match, at_match)  # fused: the guess's own counts are not needed
        at_guess = at_match if match.pose == guess else ekf.consistency.check(pts, self.laser, guess)
        return Measurement(match, at_match, at_guess)


def motion_noise(u: tuple[float, float, float], cfg: LocalizationConfig) -> np.ndarray:
    """Covariance [m^2, m rad, rad^2] of an odometry increment u = (dx, dy, dtheta) in the previous robot frame.

    The increment is split as in Thrun's odometry model into rot1 (turn towards the travel direction), trans and
    rot2; their variances grow linearly with the motion (a random walk), so the sum over many small steps does
    not depend on the predict rate, unlike the per-step squared form of sample_motion_model_odometry.
    """
    dx, dy, dth = u
    trans = math.hypot(dx, dy)  # [m]
    rot1 = math.atan2(dy, dx) if trans > 1e-9 else 0.0  # [rad]
    if abs(rot1) > 0.5 * math.pi:  # driving backwards: turn towards -x, travel negative
        rot1, trans = wrap_angle(rot1 - math.pi), -trans
    rot2 = wrap_angle(dth - rot1)  # [rad]
    a1, a2, a3, a4 = cfg.alpha1, cfg.alpha2, cfg.alpha3, cfg.alpha4
    m = np.diag(
        [
            a1 * abs(rot1) + a2 * abs(trans),  # [rad^2] rot1: from turning and from driving
            a3 * abs(trans) + a4 * (abs(rot1) + abs(rot2)),  # [m^2] trans: from driving and from turning
            a1 * abs(rot2) + a2 * abs(trans),  # [rad^2] rot2: from turning and from driving
        ]
    )
    c1, s1 = math.cos(rot1), math.sin(rot1)
    v = np.array(
        [
            [-trans * s1, c1, 0.0],  # d dx / d(rot1, trans, rot2)
            [trans * c1, s1, 0.0],  # d dy / d(rot1, trans, rot2)
            [1.0, 0.0, 1.0],  # d dtheta / d(rot1, trans, rot2)
        ]
    )
    return v @ m @ v.T


class EkfLocalizer:
    """(x [m], y [m], theta [rad]) of base_link in the map frame and its covariance; pure and time-explicit.

    ``predict`` composes the wheel-odometry increment since the previous odometry; ``correct`` matches a scan
    against the map around the pose predicted for the scan's own stamp and fuses the matched pose, carried forward
    by the odometry since then, as a direct measurement.
    """

    def __init__(self, grid: OccupancyGrid, cfg: LocalizationConfig = LocalizationConfig(), initial: Pose2D = Pose2D()):
        self.cfg = cfg
        self.field = LikelihoodField(grid, cfg.matcher.max_dist)
        self.matcher = ScanMatcher(self.field, cfg.matcher)
        self.consistency = MapConsistency(grid, self.field, cfg.matcher.inlier_distance, cfg.through_margin)
        self._x = np.array(initial.as_tuple(), dtype=float)  # state [m, m, rad]
        self._p = cfg.initial_covariance()  # covariance [m^2, m^2, rad^2]
        self._odom: Odometry | None = None  # odometry the state was last predicted to
        self._history: deque[Odometry] = deque()  # recent odometry, oldest first
        self._generation = 0  # bumped when the pose is declared or odometry restarts: prepared jobs go stale
        self._stale = 0  # prepared corrections dropped as stale
        self._unchecked = False  # a declared pose not yet checked against the whole map (see require_check)
        self._reset_monitor(None)

    def _reset_monitor(self, t: float | None, lost: bool = False) -> None:
        self._now = t  # [s] latest time seen
        self._last_good_t = t  # [s] last good correction (or the last set_pose)
        self._last_match_t = -math.inf  # [s] last correction attempt
        self._match_odom: Odometry | None = None  # odometry at the last correction attempt
        self._fused_odom: Odometry | None = None  # odometry at the last fused scan correction
        self._lost = lost
        self._rejected_streak = 0
        self._good_streak = 0
        self._bad_streak = 0  # corrections contradicting the map since the last good one
        self._confirmed = False  # a good correction since the pose was set
        self._contradicted = False  # lost by a whole-map check: only a relocalization or a declared pose ends it
        self._last: Correction | None = None
        self._counts = {"accepted": 0, "rejected_match": 0, "rejected_gate": 0}

    # ---- state -----------------------------------------------------------------------------------

    def set_pose(self, pose: Pose2D, odom: Odometry | None, cov: np.ndarray | None = None) -> None:
        """Declare the robot to be at ``pose`` [map] at ``odom`` (or at the next odometry if None)."""
        self._place(pose, odom, cov)
        self._reset_monitor(odom.stamp if odom is not None else None)
        self._unchecked = False

    def relocalize(self, pose: Pose2D, odom: Odometry, cov: np.ndarray) -> None:
        """Take ``pose`` [map] at ``odom`` (the searched scan's, carried to the newest odometry) from a global search:
        still lost until recover_matches good corrections.

        The gate stays active, so the candidate must keep agreeing with the scans and the odometry before "ok".
        """
        self._place(pose, odom, cov, carry=True)
        self._reset_monitor(max(self._now or odom.stamp, odom.stamp), lost=True)
        self._unchecked = False

    def require_check(self) -> None:
        """Keep the pose at most "degraded" until :meth:`pass_check`: a declared pose is checked against a search of
        the whole map, as a wrong one can agree with the scans locally (half the beams ending short of the walls
        they point at are no evidence either way, so 1.8 m along a room passed every local test)."""
        self._unchecked = True

    def pass_check(self) -> None:
        """The whole-map check found no place that fits the scans clearly better than this pose."""
        self._unchecked = False

    def contradict(self) -> None:
        """The pose is contradicted by the scans (a far better fit elsewhere): lost, until relocalized."""
        self._unchecked = False
        self._lost, self._contradicted, self._confirmed, self._good_streak = True, True, False, 0

    def on_map(self, xy: np.ndarray) -> np.ndarray:
        """True for the map points xy [m] (N, 2) within the matcher's inlier distance of mapped structure."""
        return np.abs(self.field.distance_at(xy)) <= self.cfg.matcher.inlier_distance

    @property
    def checking(self) -> bool:
        """A declared pose awaits its check against the whole map (quality at most "degraded")."""
        return self._unchecked

    def _place(self, pose: Pose2D, odom: Odometry | None, cov: np.ndarray | None, carry: bool = False) -> None:
        self._generation += 1
        self._x = np.array([pose.x, pose.y, wrap_angle(pose.theta)], dtype=float)
        self._p = self.cfg.initial_covariance() if cov is None else _symmetric(np.asarray(cov, dtype=float))
        if carry and odom is not None and self._odom is not None and odom.stamp < self._odom.stamp:
            u = compose(inverse(odom.pose.as_tuple()), self._odom.pose.as_tuple())  # carried to the newest odometry
            self._x = np.array(compose(self._state(), u))
            odom = self._odom
        self._odom = odom

    def pose(self, odom: Odometry | None = None) -> Pose2D:
        """The estimate [map], extrapolated with ``odom`` if it is newer than the last prediction."""
        if odom is None or self._odom is None:
            return Pose2D(*self._state())
        u = compose(inverse(self._odom.pose.as_tuple()), odom.pose.as_tuple())
        return Pose2D(*compose(self._state(), u))

    @property
    def map_T_odom(self) -> tuple[float, float, float]:
        """The odom frame's pose in the map (x [m], y [m], yaw [rad]) implied by the estimate."""
        if self._odom is None:
            return self._state()
        return compose(self._state(), inverse(self._odom.pose.as_tuple()))

    def _state(self) -> tuple[float, float, float]:
        return (float(self._x[0]), float(self._x[1]), float(self._x[2]))

    @property
    def covariance(self) -> np.ndarray:
        """3x3 covariance [m^2, m^2, rad^2] of (x, y, theta)."""
        return self._p.copy()

    def odometry_at(self, stamp: float) -> Odometry | None:
        """The odometry interpolated at ``stamp`` [s] from the recent history (None when outside it)."""
        h = self._history
        if not h or not h[0].stamp - 1e-9 <= stamp <= h[-1].stamp + 1e-9:
            return None
        i = bisect.bisect_left([o.stamp for o in h], stamp)
        if i == 0 or i >= len(h):
            return h[min(i, len(h) - 1)]
        older, newer = h[i - 1], h[i]
        f = (stamp - older.stamp) / max(newer.stamp - older.stamp, 1e-12)
        a, b = older.pose, newer.pose
        th = wrap_angle(a.theta + f * wrap_angle(b.theta - a.theta))
        pose = Pose2D(a.x + f * (b.x - a.x), a.y + f * (b.y - a.y), th)
        return Odometry(stamp, pose, newer.twist)

    # ---- filter ----------------------------------------------------------------------------------

    def predict(self, odom: Odometry) -> None:
        """Advance the state by the odometry increment since the previous odometry (composed in the robot frame)."""
        self._see(odom.stamp)
        prev, self._odom = self._odom, odom
        self._remember(odom)
        if prev is None or odom.stamp < prev.stamp:  # first odometry or an odometry restart: rebase only
            self._generation += prev is not None
            return
        if odom.pose == prev.pose:  # not moved: the increment is the identity, state and covariance stay
            return
        u = compose(inverse(prev.pose.as_tuple()), odom.pose.as_tuple())  # increment in the previous base frame
        dx, dy, _ = u
        c, s = math.cos(self._x[2]), math.sin(self._x[2])
        f = np.array(
            [
                [1.0, 0.0, -s * dx - c * dy],  # d x' / d(x, y, theta): the increment swings with the heading
                [0.0, 1.0, c * dx - s * dy],  # d y' / d(x, y, theta)
                [0.0, 0.0, 1.0],  # d theta' / d(x, y, theta)
            ]
        )
        g = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])  # d state' / d increment: robot to map frame
        q = g @ motion_noise(u, self.cfg) @ g.T  # [m^2, m rad, rad^2] odometry noise in the map frame
        self._x = np.array(compose(self._state(), u))
        self._p = _symmetric(f @ self._p @ f.T + q)

    def _remember(self, odom: Odometry) -> None:
        h = self._history
        if h and odom.stamp < h[-1].stamp:
            h.clear()  # an odometry restart: the old stamps mean nothing now
        h.append(odom)
        while len(h) > 1 and h[0].stamp < odom.stamp - self.cfg.odometry_history:
            h.popleft()

    def correct(self, scan: LaserScan, t: float, masked: Callable[[], LaserScan] | None = None) -> Correction:
        """Match ``scan`` around the pose predicted for its stamp and fuse it; at most match_rate times per s of t.

        A scan older than the newest odometry (a late correction) is matched at the pose of its own stamp; the
        matched pose is carried to the state's time with the odometry increment in between. The same as
        ``apply(job, job.measure())`` for ``job = prepare(scan, t, masked)``, all at once.
        """
        job = self.prepare(scan, t, masked)
        if job is None:
            return Correction("skipped")
        return self.apply(job, job.measure())

    def prepare(self, scan: LaserScan, t: float, masked: Callable[[], LaserScan] | None = None) -> MatchJob | None:
        """Snapshot what a correction with ``scan`` needs (None when the match rate skips it), for ``apply``.

        The job's ``measure`` (scan match and map consistency, the costly part) reads only the map and the
        snapshot, so the runtime can run it in a worker thread while the filter goes on predicting. ``masked``:
        the scan to match instead (``scan`` with beams left out), made only when the rate takes the scan.
        """
        self._see(t)
        rate = self._still_rate() if self._standing_confirmed() else self.cfg.match_rate
        if t - self._last_match_t < 0.95 / rate:
            return None
        self._last_match_t, self._match_odom = t, self._odom
        u = self._since(scan.stamp)  # odometry increment from the scan's stamp to the state's
        guess = Pose2D(*compose(self._state(), inverse(u)))
        pts = scan_points(scan if masked is None else masked(), self.cfg.matcher.beams, self.cfg.matcher.max_range)
        return MatchJob(self, self._generation, t, self._odom, u, guess, pts, (scan.mount.x, scan.mount.y))

    def _standing_confirmed(self) -> bool:
        """True when nothing asks for full-rate corrections: the pose is confirmed, the last match agreed with the
        map, the odometry has not moved since the last correction (a standing robot sees the same scan) and its
        velocity would not move it still_distance / still_angle before the next standing correction (a slow turn
        is corrected at match_rate, not once it has turned still_angle)."""
        a, b = self._match_odom, self._odom
        if not self._confirmed or self._lost or self._bad_streak or self._rejected_streak:
            return False
        if b is None or not self._slow(b.twist.linear, b.twist.angular):
            return False
        return self._still_between(a, b)

    def _slow(self, v: float, w: float) -> bool:
        """Velocity v [m/s], w [rad/s] moves less than still_distance and still_angle in a standing period."""
        period, cfg = 1.0 / self._still_rate(), self.cfg
        return abs(v) * period < cfg.still_distance and abs(w) * period < cfg.still_angle

    def _still_rate(self) -> float:
        """[Hz] the standing correction rate: still_match_rate, never above match_rate."""
        return min(self.cfg.still_match_rate, self.cfg.match_rate)

    def _still_between(self, a: Odometry | None, b: Odometry | None) -> bool:
        """Odometry ``b`` (not older than ``a``) has moved less than still_distance and still_angle from ``a``."""
        if a is None or b is None or b.stamp < a.stamp:
            return False
        dx, dy, dth = compose(inverse(a.pose.as_tuple()), b.pose.as_tuple())
        return math.hypot(dx, dy) < self.cfg.still_distance and abs(wrap_angle(dth)) < self.cfg.still_angle

    def apply(self, job: MatchJob, m: Measurement) -> Correction:
        """Fuse the measurement of a prepared job; "stale" (nothing changes) if the pose was declared since.

        Between ``prepare`` and ``apply`` the filter may have predicted further. The match is a measurement of
        the pose at the scan's stamp; like a late scan it is carried to the state's time by the odometry increment
        since that stamp, now the one up to the newest odometry (stamp -> prepare -> now), and fused as a direct
        measurement of the current state. Chosen over re-fusing at the scan's stamp and re-propagating the
        predictions since, which would need the state and covariance history: the delay is a few control ticks
        (centimetres of motion), over which the odometry increment is exact for the mean and the covariance a
        measurement gains from it is far below the matcher's own. A set_pose, relocalize or odometry restart in
        between (a new generation) makes the snapshot meaningless: the result is dropped.
        """
        if job.generation != self._generation or job.ekf is not self:
            self._stale += 1
            return Correction("stale")
        t, u = job.t, job.u
        if self._odom is not None and self._odom is not job.odom:
            if job.odom is None:
                self._stale += 1  # no odometry when prepared: the increment since is unknown
                return Correction("stale")
            u = compose(u, compose(inverse(job.odom.pose.as_tuple()), self._odom.pose.as_tuple()))
        match, at_match = m.match, m.at_match
        informative = at_match.structure_beams >= self.cfg.min_structure_beams
        if not informative or at_match.fraction < self.cfg.min_consistency:
            return self._record(Correction("rejected_match", math.nan, match, self._judge(m.at_guess), at_match), t)
        z = Pose2D(*compose(match.pose.as_tuple(), u))
        d2 = self._gate(z, match.covariance)[2]
        if not d2 <= self.cfg.gate_chi2:
            at_guess = m.at_guess
            if at_guess is at_match:  # not counted when measured (the match was fit to be fused): count it now
                at_guess = self.consistency.check(job.points, job.laser, job.guess)
            if self._judge(at_guess) == "consistent":  # the prediction agrees with the map: the match was pulled
                return self._record(Correction("rejected_gate", d2, match, "none", at_match), t)
        floor = match.covariance if self._standing_since_fused() else None
        c = self.fuse(z, match.covariance, t, match, at_match, floor)
        if c.accepted:
            self._fused_odom = self._odom
        return c

    def _standing_since_fused(self) -> bool:
        """The odometry has not moved (still_distance, still_angle) since the last fused scan correction."""
        return self._still_between(self._fused_odom, self._odom)

    def _since(self, stamp: float) -> tuple[float, float, float]:
        """Odometry increment (robot frame) from ``stamp`` [s] to the last prediction; identity if unknown."""
        if self._odom is None or stamp >= self._odom.stamp:
            return (0.0, 0.0, 0.0)
        then = self.odometry_at(stamp)
        if then is None:
            return (0.0, 0.0, 0.0)
        return compose(inverse(then.pose.as_tuple()), self._odom.pose.as_tuple())

    def _judge(self, c: Consistency) -> str:
        """consistent | inconsistent | none: what beam counts at a pose say about it."""
        if c.structure_beams < self.cfg.min_structure_beams:
            return "none"
        if c.fraction >= self.cfg.ok_consistency:
            return "consistent"
        return "inconsistent" if c.fraction < self.cfg.min_consistency else "none"

    def _gate(self, z: Pose2D, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Innovation, inverse innovation covariance and the squared Mahalanobis distance of z [map], r (3x3)."""
        nu = np.array([z.x - self._x[0], z.y - self._x[1], wrap_angle(z.theta - self._x[2])])  # innovation
        s = H @ self._p @ H.T + r  # innovation covariance [m^2, m^2, rad^2]
        s_inv = np.linalg.inv(_symmetric(s))
        return nu, s_inv, float(nu @ s_inv @ nu)  # d^2: chi^2 with 3 dof if consistent

    def fuse(
        self, z: Pose2D, r: np.ndarray, t: float, match: MatchResult | None = None, cons: Consistency | None = None,
        floor: np.ndarray | None = None,
    ) -> Correction:
        """Fuse a pose measurement z [map] with covariance r (3x3) at t [s]: gated, Joseph-form update; with
        ``floor`` (3x3), the updated covariance is kept at least that (in every direction).

        A plain pose measurement (no consistency given) counts as consistent evidence when it passes the gate.
        """
        self._see(t)
        nu, s_inv, d2 = self._gate(z, r)
        if not d2 <= self.cfg.gate_chi2:
            # the match disagrees with the prediction: evidence against the pose unless too little is in view
            seen = cons is None or cons.structure_beams >= self.cfg.min_structure_beams
            evidence = "inconsistent" if seen else "none"
            return self._record(Correction("rejected_gate", d2, match, evidence, cons), t)
        k = self._p @ H.T @ s_inv  # Kalman gain
        x = self._x + k @ nu
        x[2] = wrap_angle(float(x[2]))
        a = I3 - k @ H
        self._x = x
        self._p = _symmetric(a @ self._p @ a.T + k @ r @ k.T)  # Joseph form: stays symmetric positive-definite
        if floor is not None:
            self._p = _at_least(self._p, _symmetric(np.asarray(floor, dtype=float)))
        evidence = "consistent" if cons is None else self._judge(cons)
        return self._record(Correction("accepted", d2, match, evidence, cons), t)

    # ---- quality ---------------------------------------------------------------------------------

    def _see(self, t: float) -> None:
        self._now = t if self._now is None else max(self._now, t)
        if self._last_good_t is None:
            self._last_good_t = t
        self._update_lost()

    def _record(self, c: Correction, t: float) -> Correction:
        self._last = c
        self._counts[c.status] += 1
        good = c.accepted and c.evidence == "consistent"
        self._rejected_streak = 0 if c.accepted else self._rejected_streak + 1
        self._good_streak = self._good_streak + 1 if good else 0
        if good:
            self._last_good_t = t
            self._bad_streak = 0
            self._confirmed = True
            recovered = self._good_streak >= self.cfg.recover_matches and not self._contradicted
            if self._lost and recovered and not self._sigma_lost():
                self._lost = False
        elif c.evidence == "inconsistent":
            self._bad_streak += 1
        if self._bad_streak >= self.cfg.lost_matches:
            self._lost = True
        self._update_lost()
        return c

    def _sigmas(self) -> tuple[float, float, float]:
        xx, yy, tt = self._p.diagonal().tolist()  # asked every control step: floats, not array operations
        return math.sqrt(max(xx, 0.0)), math.sqrt(max(yy, 0.0)), math.sqrt(max(tt, 0.0))

    def _sigma_lost(self) -> bool:
        return not math.sqrt(max(self._p[0, 0] + self._p[1, 1], 0.0)) <= self.cfg.lost_sigma_xy

    def _update_lost(self) -> None:
        if self._sigma_lost():
            self._lost = True

    @property
    def lost_streak(self) -> int:
        """Corrections in a row (no good one between) that contradicted the map."""
        return self._bad_streak

    @property
    def quality(self) -> str:
        """ok, degraded, or lost: how well the pose is known, from its consistency with the map.

        Lost: lost_matches corrections in a row contradict the map (beams through mapped walls, a match far from
        the prediction) or the position sigma exceeds lost_sigma_xy; late or missing corrections alone never
        make it lost (the covariance grows with the motion instead). Lost latches until recover_matches good
        corrections in a row (after a set_pose or a verified global relocalization); the gate stays active.
        Degraded: no good correction since the pose was set, a declared pose not yet checked against the whole
        map, the last informative correction contradicted the map, or the sigmas are above the degraded thresholds.
        """
        if self._lost:
            return "lost"
        sx, sy, st = self._sigmas()
        cfg = self.cfg
        if (
            not self._confirmed
            or self._unchecked
            or self._bad_streak > 0
            or math.hypot(sx, sy) > cfg.degraded_sigma_xy
            or st > cfg.degraded_sigma_theta
        ):
            return "degraded"
        return "ok"

    def diagnostics(self) -> dict[str, object]:
        """Quality signals of the last correction and the current uncertainty, JSON-ready."""
        c, sx, sy, st = self._last, *self._sigmas()
        m = c.match if c is not None else None
        cons = c.consistency if c is not None else None
        return {
            "quality": self.quality,
            "last_status": c.status if c is not None else None,
            "last_evidence": c.evidence if c is not None else None,
            "score": m.score if m is not None else None,
            "inlier_fraction": m.inlier_fraction if m is not None else None,
            "consistency": None if cons is None or not cons.structure_beams else cons.fraction,
            "structure_beams": None if cons is None else cons.structure_beams,
            "through_beams": None if cons is None else cons.through,
            "unmapped_beams": None if cons is None else cons.other,
            "mean_residual": m.mean_residual if m is not None and math.isfinite(m.mean_residual) else None,
            "gate_d2": c.d2 if c is not None and math.isfinite(c.d2) else None,
            "rejected_streak": self._rejected_streak,
            "good_streak": self._good_streak,
            "contradicting_streak": self._bad_streak,
            "since_good": None if self._now is None or self._last_good_t is None else self._now - self._last_good_t,
            "sigma_x": sx,
            "sigma_y": sy,
            "sigma_theta": st,
            "counts": dict(self._counts),
            "stale_corrections": self._stale,
            "checking_declared_pose": self._unchecked,
        }


def _symmetric(m: np.ndarray) -> np.ndarray:
    return 0.5 * (m + m.T)


def _at_least(p: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """p plus the positive part of (floor - p): a covariance at least p and at least floor in every direction."""
    w, v = np.linalg.eigh(floor - p)
    return _symmetric(p + (v * np.maximum(w, 0.0)) @ v.T)
