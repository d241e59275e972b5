"""eval care's simulated tablet: a resident's answer is drawn from the scenario's names, not the store's ids."""

from conftest import WORLDS

from mobika_server.evaluation import care
from mobika_server.evaluation.home import load_home
from mobika_server.sim.residents import SimResidents
from mobika_server.sim.world import load_world


def test_a_residents_answer_delay_is_the_same_whatever_id_the_store_gave_the_reminder() -> None:
    # the reminder ids are uuid4: keyed by them, Anna's dose in the arena's day was answered 9-39 s after the show
    # from run to run, and past the day's end in about 1 of 4 (tests/test_eval_home.py failed 2 of 9)
    home = load_home(WORLDS / "turtlebot3_world.toml")
    life = SimResidents(home.routines, home.places, seed=1)
    life.attach(load_world(home.world), care.hm(11, 34))
    show = {"event": "show", "title": "Metformin 500 mg", "due": "2026-12-17T10:32:00Z", "resident": {"id": "anna"}}
    delays = {life.answer("resident_anna", care.answer_key({**show, "reminder_id": rid})) for rid in ("3f2a", "9c1d")}
    assert len(delays) == 1 and next(iter(delays))[0] == "confirm"
    other = life.answer("resident_anna", care.answer_key({**show, "due": "2026-12-18T10:32:00Z"}))
    assert other is not None and other not in delays  # another occurrence, another draw
