"""Doors on a guide: the robot goes through first and waits beyond until the follower is through — in lockstep in
the flat (its 1.0 m doors), on the simulator's truth; and the pure passage counting the eval reports."""

from __future__ import annotations

from mobika_server.evaluation import services
from mobika_server.evaluation.doors import Door, passages

DOOR = Door("door", (5.0, 3.0), (5.0, 4.0))  # a wall at x = 5 with a door from y 3.0 to 4.0


def _line(t0: float, t1: float, x0: float, x1: float, y: float, dt: float = 0.1) -> list[tuple[float, float, float]]:
    n = round((t1 - t0) / dt)
    return [(t0 + i * dt, x0 + (x1 - x0) * i / n, y) for i in range(n + 1)]


def test_a_robot_through_first_that_waits_beyond_is_counted_so() -> None:
    robot = _line(0.0, 10.0, 3.0, 6.0, 3.5) + [(10.0 + 0.1 * i, 6.0, 3.5) for i in range(1, 80)]  # then stands
    person = _line(0.0, 17.9, 1.5, 5.2, 3.5)
    track = [(t, x, y, px, py) for (t, x, y), (_, px, py) in zip(robot, person)]
    [p] = passages(track, [DOOR])
    assert p["robot_first"] and p["stood_in_door_s"] == 0.0
    assert p["robot_beyond_m"] == 1.0 and 10.0 < p["follower_through"] < 11.0  # 1 m beyond as they came through


def test_a_robot_that_stands_in_the_door_or_comes_after_the_follower_is_counted_so() -> None:
    robot = _line(0.0, 5.0, 3.0, 5.05, 3.5) + [(5.0 + 0.1 * i, 5.05, 3.5) for i in range(1, 50)]
    robot += _line(10.0, 12.0, 5.05, 6.0, 3.5)[1:]
    person = [(t, None, None) for t, _, _ in robot[:60]] + [(t, 5.0 + 0.01 * i, 3.5) for i, (t, _, _) in
                                                              enumerate(robot[60:], 1)]
    track = [(t, x, y, px, py) for (t, x, y), (_, px, py) in zip(robot, person)]
    [p] = passages(track, [DOOR])
    assert p["stood_in_door_s"] >= 4.5  # stood 5 s with its centre 5 cm past the door's line
    assert passages([(0.0, 3.0, 3.5, 6.0, 3.5), (1.0, 6.0, 3.5, 6.0, 3.5)], [DOOR])[0]["follower_through"] is None
    side = [(0.0, 3.0, 2.0, None, None), (1.0, 6.0, 2.0, None, None)]  # through the wall beside the door: no passage
    assert passages(side, [DOOR]) == []
    late = [(t, x, y, px, 3.5) for (t, x, y), px in zip(_line(0.0, 4.0, 3.0, 6.0, 3.5), [4.0] * 20 + [6.0] * 21)]
    assert passages(late, [DOOR])[0]["robot_first"] is False  # the follower was through before the robot


def test_on_a_guide_through_the_flats_door_the_robot_is_through_first_and_waits_beyond() -> None:
    home = services.Home(services.FLAT, 1)
    try:
        label, walker = services.PROFILES[2]  # with a walker, 0.3 m/s: the slowest, who falls back the most
        g = services._guide(home, 0, walker, label, 240.0)  # living room -> bedroom through the south door
        gap_max = home.comp.cfg.guide.gap_max
    finally:
        home.close()
    assert g["state"] == "succeeded" and g["collisions"] == 0, g
    [p] = g["doors"]
    assert p["door"] == "south door" and p["robot_first"]
    assert p["follower_through"] is not None and p["follower_through"] > 0.0
    assert 0.3 <= p["robot_beyond_m"] <= gap_max + 0.5  # beyond the door, not run off
    assert p["stood_in_door_s"] == 0.0  # it never stood in the door: it went on and waited beyond
