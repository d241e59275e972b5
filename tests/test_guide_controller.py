"""The guide's pace controller (pure): the gap band, waiting, doors, looking for a lost follower, giving up."""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from mobika_server.care.services.config import GuideConfig
from mobika_server.care.services.guide import LEAD, LOOK, LOST, WAIT, GuideController, Seen, turn_toward

CFG = GuideConfig(gap_min=1.0, gap_max=1.8, max_speed=0.5, lost_grace=3.0, reask_interval=10.0, lost_timeout=30.0)


def walk(ctl: GuideController, gap: float, speed: float, seconds: float, dt: float = 0.5):
    """The robot at x = s + gap ahead of a follower at x = s walking at ``speed``; the last pace."""
    t0 = ctl.last.t + dt if ctl.last is not None else 0.0
    pace = None
    for i in range(int(seconds / dt)):
        t = t0 + i * dt
        s = speed * t
        pace = ctl.update(t, (s + gap, 0.0, math.pi), Seen(s, 0.0, t))
    return pace


def test_speed_matches_the_follower_and_holds_the_gap_in_the_band():
    near, far = GuideController(CFG), GuideController(CFG)
    p_near = walk(near, 1.05, 0.4, 10.0)
    p_far = walk(far, 1.6, 0.4, 10.0)
    assert near.speed == pytest.approx(0.4, abs=0.02)  # the follower's speed, estimated from sightings
    assert p_near.mode == LEAD and p_near.speed > 0.4  # close behind: draw ahead
    assert p_far.mode == LEAD and 0.0 < p_far.speed < 0.4  # dropping back: ease off
    assert p_near.gap == pytest.approx(1.05)


def test_never_faster_than_max_speed():
    ctl = GuideController(CFG)
    assert walk(ctl, 0.5, 1.0, 10.0).speed == CFG.max_speed


def test_waits_beyond_the_band_and_goes_on_at_its_middle():
    ctl = GuideController(CFG)
    walk(ctl, 1.4, 0.3, 4.0)
    pace = walk(ctl, 2.2, 0.0, 2.0)
    assert (pace.mode, pace.speed) == (WAIT, 0.0) and ctl.waits == 1
    assert walk(ctl, 1.6, 0.0, 1.0).mode == WAIT  # inside the band again, but not back at its middle yet
    assert walk(ctl, 1.3, 0.3, 1.0).mode == LEAD


def test_in_a_door_it_does_not_wait_but_crawls_through():
    ctl = GuideController(CFG)
    walk(ctl, 2.5, 0.0, 2.0)
    pace = ctl.update(ctl.last.t + 0.1, (2.5, 0.0, 0.0), None, narrow=True)
    assert (pace.mode, pace.speed) == (LEAD, CFG.min_speed)


def test_lost_follower_turns_to_look_asks_again_and_is_refound():
    ctl = GuideController(CFG)
    walk(ctl, 1.4, 0.3, 4.0)
    seen = ctl.last
    robot = (seen.x + 1.4, 0.0, 0.0)  # facing away from the follower
    assert ctl.update(seen.t + 1.0, robot, None).mode == LEAD  # a moment unseen: not lost yet
    pace = ctl.update(seen.t + 3.5, robot, None)
    assert pace.mode == LOOK and pace.say == "follow_me" and ctl.lost_count == 1
    assert pace.heading == pytest.approx(math.pi)  # toward where they were last seen
    assert ctl.update(seen.t + 8.0, robot, None).say is None
    assert ctl.update(seen.t + 14.0, robot, None).say == "follow_me"  # asked again after reask_interval
    back = ctl.update(seen.t + 15.0, robot, Seen(seen.x + 0.2, 0.0, seen.t + 15.0))
    assert back.say == "found" and ctl.refound == 1 and back.mode == LEAD


def test_lost_for_the_timeout_gives_up():
    ctl = GuideController(CFG)
    walk(ctl, 1.4, 0.3, 2.0)
    t = ctl.last.t
    ctl.update(t + 3.5, (0.0, 0.0, 0.0), None)
    assert ctl.update(t + 3.5 + CFG.lost_timeout - 0.1, (0.0, 0.0, 0.0), None).mode == LOOK
    assert ctl.update(t + 3.5 + CFG.lost_timeout, (0.0, 0.0, 0.0), None).mode == LOST


def test_turn_toward_is_proportional_and_bounded():
    assert turn_toward(0.0, math.pi / 2, 0.8, 0.1) == (0.8, False)
    w, done = turn_toward(0.0, -0.2, 0.8, 0.1)
    assert done is False and w == pytest.approx(-0.3)
    assert turn_toward(0.0, 0.05, 0.8, 0.1) == (0.0, True)
    assert turn_toward(0.0, None, 0.8, 0.1) == (0.0, True)


def test_config_gap_band_must_be_ordered():
    with pytest.raises(ValidationError, match="gap_min"):
        GuideConfig(gap_min=1.8, gap_max=1.5)
    with pytest.raises(ValidationError):
        GuideConfig(max_speed=2.0)


def test_a_follower_who_kept_up_keeps_their_pace_through_a_turn_on_the_spot():
    """They walked at 0.45 m/s, then stood 2 s while the robot turned: the robot sets off at their pace again,
    not at their standing speed; once they fall back past the band's middle only their current speed counts."""
    cfg = CFG.model_copy(update={"gain": 0.6})  # a gentle gain, so the pace shown is what sets the speed
    held, fresh = GuideController(cfg), GuideController(cfg.model_copy(update={"pace_memory": 0.0}))
    for ctl in (held, fresh):
        walk(ctl, 1.2, 0.45, 8.0)
        x = ctl.last.x
        for i in range(1, 5):  # the robot turns on the spot, the follower stands 1.2 m behind
            t = ctl.last.t + 0.5
            pace = ctl.update(t, (x + 1.2, 0.0, math.pi), Seen(x, 0.0, t))
    assert held.speed < 0.3 and fresh.speed == held.speed  # their speed estimate dropped while they stood
    assert pace.speed == pytest.approx(fresh.speed + cfg.gain * 0.2) and pace.speed < 0.4  # fresh: from standing
    t = held.last.t + 0.5
    again = held.update(t, (x + 1.2, 0.0, math.pi), Seen(x, 0.0, t))
    assert again.speed == pytest.approx(min(held.held_pace(t) + cfg.gain * 0.2, cfg.max_speed)) and again.speed > 0.45
    t += 0.5
    behind = held.update(t, (x + 1.7, 0.0, math.pi), Seen(x, 0.0, t))  # fell back: the held pace does not count
    assert behind.speed == pytest.approx(max(held.speed + cfg.gain * (held.middle - 1.7), 0.0), abs=1e-6)


def test_the_held_pace_is_forgotten_after_pace_memory_and_never_exceeds_max_speed():
    ctl = GuideController(CFG)
    walk(ctl, 1.2, 0.45, 8.0)
    t = ctl.last.t
    assert 0.4 < ctl.held_pace(t) <= 0.46 and ctl.held_pace(t + CFG.pace_memory + 0.1) == 0.0
    assert walk(ctl, 1.0, 0.45, 4.0).speed <= CFG.max_speed
