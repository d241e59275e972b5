"""Simulated residents: routines walk persons through doors at their speed, leave the building, answer or sleep."""

import math

from mobika_server.evaluation.care import PLACES, ROUTINES, hm
from mobika_server.sim.residents import AWAY, SimResidents
from mobika_server.sim.world import World, wall_grid


def world() -> World:
    return World(wall_grid((-0.5, -0.5, 15.5, 10.5), [([(0.0, 0.0), (15.0, 0.0)], 0.1)]))


def test_a_resident_walks_to_breakfast_through_the_doors_and_sits_down():
    w, life = world(), SimResidents(ROUTINES, PLACES, seed=3)
    life.attach(w, hm(7, 44))
    anna = w.person("resident_anna")
    assert (anna.x, anna.y, anna.posture) == (3.8, 8.0, "sitting")
    track, t = [], hm(7, 44)
    for _ in range(240):
        life.step(w, t, 1.0)
        t += 1.0
        p = w.person("resident_anna")
        track.append((p.x, p.y, p.posture))
    steps = [math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(track, track[1:])]
    assert max(steps) <= 0.5 + 1e-9  # 0.5 m/s
    walking = [s for s in track if s[2] == "standing"]
    assert walking and all(5.0 <= y <= 5.2 for x, y, _ in walking if 3.0 < x < 10.0 and 4.5 < y < 6.1)  # corridor
    assert any(10.0 < x < 11.2 and 3.6 <= y < 4.5 for x, y, _ in track)  # through the dining room door
    assert track[-1] == (11.6, 1.3, "sitting")


def test_out_of_the_building_and_back_and_answers_are_seeded():
    w, life = world(), SimResidents(ROUTINES, PLACES, seed=3)
    life.attach(w, hm(9, 49))
    t = hm(9, 49)
    for _ in range(1200):
        life.step(w, t, 1.0)
        t += 1.0
    assert "resident_anna" not in {p.id for p in w.persons} and life.where("resident_anna")[0] == AWAY
    for _ in range(3600):
        life.step(w, t, 1.0)
        t += 1.0
    assert w.person("resident_anna").posture == "sitting"
    ans = life.answer("resident_anna", "r1:2026-12-17T07:00:00Z")
    assert ans[0] == "confirm" and 5.0 <= ans[1] <= 40.0
    assert SimResidents(ROUTINES, PLACES, seed=3).answer("resident_anna", "x") is None  # not attached yet
    assert life.answer("resident_anna", "r1:2026-12-17T07:00:00Z") == ans
    assert life.answer("resident_bernd", "r2:any") is None  # never answers
    life2 = SimResidents(ROUTINES, PLACES, seed=3)
    life2.attach(w, hm(13, 30))
    assert life2.where("resident_dora")[1] == "lying" and life2.answer("resident_dora", "r3:x") is None  # asleep
