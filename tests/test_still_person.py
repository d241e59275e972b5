"""A lying person's position for the approach: the mean of their recent detections (issue 24: the arena's
east fall, where one noisy detection moved the lying search area and sent the robot round a pillar)."""

import math
import random
from types import SimpleNamespace

import numpy as np

from mobika_server.mapping.costmap_grid import Costmap
from mobika_server.messages import Pose2D, Twist
from mobika_server.perception.persons import Detection, PersonsConfig, PersonTracker
from mobika_server.planning.approach import ApproachConfig
from mobika_server.tasks.approach import ApproachBehaviour, ApproachTaskConfig
from mobika_server.tasks.still_person import StillEstimate


def _d(x: float, y: float, theta: float, stamp: float, posture: str = "lying") -> Detection:
    return Detection("bernd", x, y, theta, posture, 0.9, stamp)


def test_noisy_detections_of_a_lying_person_average_to_where_they_lie() -> None:
    rng = random.Random(1)
    est = StillEstimate(0.25, 5.0)
    worst = 0.0
    for i in range(20):  # 2 Hz, 0.06 m and 3 deg of noise, as the camera model's at 3 m
        theta = math.pi / 2 + math.radians(rng.gauss(0, 3))
        d = _d(1.95 + rng.gauss(0, 0.06), 1.35 + rng.gauss(0, 0.06), theta, i * 0.5)
        m = est.update(d)
        if i >= 5:
            worst = max(worst, math.hypot(m.x - 1.95, m.y - 1.35))
    assert worst < 0.04, worst  # one detection alone is off by up to ~0.15 m
    assert est.count == 11  # the last 5 s at 2 Hz
    assert abs(m.theta - math.pi / 2) < math.radians(2.0) and m.posture == "lying" and m.stamp == 9.5


def test_the_same_detection_again_is_counted_once_and_identical_ones_give_it_exactly() -> None:
    est = StillEstimate(0.25, 5.0)
    d = _d(0.3, -1.7, 3.0, 10.0)
    for _ in range(3):
        assert est.update(d) == d
    assert est.count == 1
    e = _d(0.3, -1.7, 3.0, 10.5)
    assert est.update(e) == e and est.count == 2


def test_a_person_who_moves_or_stands_is_taken_as_detected() -> None:
    est = StillEstimate(0.25, 5.0)
    est.update(_d(1.0, 1.0, 0.0, 0.0))
    est.update(_d(1.02, 1.0, 0.0, 0.5))
    moved = _d(1.5, 1.0, 0.0, 1.0)  # 0.49 m from the mean: they moved, the mean starts afresh
    assert est.update(moved) == moved and est.count == 1
    standing = _d(1.52, 1.0, 0.0, 1.5, "standing")  # may walk: never averaged
    assert est.update(standing) == standing and est.count == 0
    seated = _d(1.52, 1.0, 0.0, 2.0, "sitting")  # may lean or get up: never averaged either
    est.update(_d(1.5, 1.0, 0.0, 1.9))
    assert est.update(seated) == seated and est.count == 0
    off = StillEstimate(0.25, 0.0)
    off.update(_d(1.0, 1.0, 0.0, 0.0))
    last = _d(1.1, 1.0, 0.0, 0.5)
    assert off.update(last) == last


def test_headings_either_side_of_pi_average_across_it() -> None:
    est = StillEstimate(0.25, 5.0)
    est.update(_d(0.0, 0.0, math.pi - 0.05, 0.0))
    m = est.update(_d(0.0, 0.0, -math.pi + 0.03, 0.5))
    assert abs(abs(m.theta) - (math.pi - 0.01)) < 1e-9, m.theta


class _Nav:
    """A drive that records the persons it was told to keep clear of."""

    def __init__(self, goal) -> None:
        self.goal, self.seen = goal, []

    def step(self, t, ctx):
        self.seen.append(list(ctx.persons))
        return Twist()

    def retarget(self, goal) -> None:
        self.goal = goal

    def progress(self) -> dict:
        return {}

    def stop(self) -> None:
        pass


def test_the_approached_person_is_left_out_of_the_drives_persons_though_their_mean_is_not_where_last_detected() -> None:
    # ctx.persons holds each track's latest detection; the approach leaves out its own person by that, not by the mean
    tracker = PersonTracker(PersonsConfig())
    now = [0.0]
    navs: list[_Nav] = []

    def navigate(goal, xy, yaw):
        navs.append(_Nav(goal))
        return navs[-1]

    b = ApproachBehaviour("bernd", "auto", None, tracker, lambda: now[0], navigate, ApproachConfig(),
                          ApproachTaskConfig(), lambda posture: None)
    grid = np.zeros((80, 80), dtype=np.uint8)
    costmap = SimpleNamespace(global_costmap=lambda: Costmap(grid.copy(), 0.05, (-2.0, -2.0)),
                              view_blockers=lambda: grid > 0, view_walls=lambda: grid > 0)
    ctx = SimpleNamespace(costmap=costmap, pose=Pose2D(-1.0, 0.0, 0.0), radius=0.25, persons=[])
    for i, x in enumerate((1.0, 1.1, 1.2)):  # the mean ends at 1.1, 0.1 m from the latest detection
        now[0] = i * 0.5
        tracker.update([Detection("bernd", x, 0.0, math.pi / 2, "lying", 0.9, now[0])])
        ctx.persons = [(x, 0.0), (-1.5, 1.5)]
        assert isinstance(b.step(now[0], ctx), Twist)
    assert navs and all(seen == [(-1.5, 1.5)] for seen in navs[0].seen), navs and navs[0].seen
