"""The fleet adapter's pure parts: the similarity fitted to reference points, the fleet config's checks naming the
field, which RMF map a robot's level is, and the ROS binding's conversions (with a stand-in of rmf_easy)."""

from __future__ import annotations

import asyncio
import math
import random
import threading
from pathlib import Path
from types import SimpleNamespace

import pytest

from integrations.rmf.config import load_fleet_config, parse_fleet_config
from integrations.rmf.errors import FleetConfigError
from integrations.rmf.frames import Frames, UnknownMap
from integrations.rmf.interface import Destination, RobotState
from integrations.rmf.ros import EasyHandle, callbacks_for, destination_of
from integrations.rmf.transform import Similarity, estimate, mean_squared_error

EXAMPLE = Path(__file__).resolve().parents[1] / "integrations" / "rmf" / "fleet.example.yaml"


def test_the_fit_recovers_rotation_scale_and_shift_from_noisy_reference_points() -> None:
    truth = Similarity(rotation=2.4, scale=0.05, translation=(-3.0, 7.5))  # e.g. RMF in pixels, robot in metres
    rng = random.Random(3)
    rmf = [(rng.uniform(0, 800), rng.uniform(0, 600)) for _ in range(6)]
    robot = [(x + rng.gauss(0, 0.01), y + rng.gauss(0, 0.01)) for x, y, _ in (truth.to_robot(*p) for p in rmf)]
    tf = estimate(rmf, robot)
    assert abs(tf.rotation - 2.4) < 1e-3 and abs(tf.scale - 0.05) < 1e-4
    assert math.dist(tf.translation, truth.translation) < 0.05
    assert math.sqrt(mean_squared_error(tf, rmf, robot)) < 0.02
    x, y, yaw = tf.to_rmf(*tf.to_robot(120.0, 40.0, 3.0))
    assert abs(x - 120.0) < 1e-9 and abs(y - 40.0) < 1e-9 and abs(yaw - 3.0) < 1e-9
    _, _, wrapped = Similarity(rotation=0.5).to_robot(0.0, 0.0, 3.0)
    assert abs(wrapped - (3.5 - 2 * math.pi)) < 1e-12  # headings stay in (-pi, pi]


@pytest.mark.parametrize(("rmf", "robot", "says"), [
    ([(0, 0)], [(1, 1)], "at least two"),
    ([(0, 0), (1, 0)], [(0, 0)], "pairs"),
    ([(2, 2), (2, 2)], [(0, 0), (1, 0)], "rmf points all coincide"),
])
def test_the_fit_refuses_what_no_similarity_follows_from(rmf, robot, says) -> None:
    with pytest.raises(ValueError, match=says):
        estimate(rmf, robot)


def _config(**maps_l1):
    return {"mobika": {"robots": {"mobika_1": {"base_url": "http://m1:8080", "token": "tablet-token-0123"}},
                       "maps": {"L1": maps_l1}}}


def test_the_example_config_loads_and_its_tokens_come_from_the_environment() -> None:
    cfg = load_fleet_config(EXAMPLE)
    assert set(cfg.robots) == {"mobika_1", "mobika_2"} and cfg.robots["mobika_1"].charger_dock == "mobika_1_charger"
    tf = cfg.maps["L1"].transform()
    x, y, _ = tf.to_robot(12.0, 17.0)
    assert abs(x - 20.0) < 1e-9 and abs(y) < 1e-9
    assert cfg.robots["mobika_2"].resolved_token({"MOBIKA_2_TOKEN": "secret-token-2"}) == "secret-token-2"
    with pytest.raises(FleetConfigError, match="token_env: the variable MOBIKA_1_TOKEN is not set"):
        cfg.robots["mobika_1"].resolved_token({})


@pytest.mark.parametrize(("data", "field"), [
    (_config(reference_coordinates={"rmf": [[0, 0], [10, 0], [10, 5]], "robot": [[0, 0], [10, 0], [10, -5]]}),
     "mobika.maps.L1.reference_coordinates: the points fit no rotation"),  # mirrored axes
    (_config(reference_coordinates={"rmf": [[0, 0], [1, 0]], "robot": [[0, 0]]}),
     "mobika.maps.L1.reference_coordinates.robot"),
    (_config(reference_coordinates={"rmf": [[3, 3], [3, 3]], "robot": [[0, 0], [1, 0]]}),
     "mobika.maps.L1.reference_coordinates: the rmf points all coincide"),
    (_config(level="first floor"), "mobika.maps.L1.level"),
    ({"mobika": {"robots": {"m": {"base_url": "http://x", "token": "tab token"}}, "maps": {"L1": {}}}},
     "mobika.robots.m.token"),
    ({"mobika": {"robots": {"m": {"base_url": "ftp://x"}}, "maps": {"L1": {}}}}, "mobika.robots.m.base_url"),
    ({"mobika": {"robots": {"m": {"base_url": "http://x", "token": "abcdefgh", "token_env": "T"}}, "maps": {"L1": {}}}},
     "mobika.robots.m: give exactly one of token and token_env"),
    ({"mobika": {"robots": {}, "maps": {"L1": {}}}}, "mobika.robots"),
    ({"mobika": {"robots": {"m": {"base_url": "http://x", "token": "abcdefgh"}}, "maps": {"L1": {}}, "speed": 1}},
     "mobika.speed: Extra inputs are not permitted"),
    ({"rmf_fleet": {}}, "mobika: the fleet config needs"),
])
def test_a_bad_fleet_config_is_refused_naming_the_field(data, field) -> None:
    with pytest.raises(FleetConfigError) as err:
        parse_fleet_config(data)
    assert str(err.value).startswith(field), str(err.value)


def test_an_unreadable_file_is_a_fleet_config_error(tmp_path: Path) -> None:
    bad = tmp_path / "fleet.yaml"
    bad.write_text("mobika: [unclosed", encoding="utf-8")
    with pytest.raises(FleetConfigError, match="fleet.yaml"):
        load_fleet_config(bad)
    with pytest.raises(FleetConfigError, match="missing.yaml"):
        load_fleet_config(tmp_path / "missing.yaml")


def test_a_robot_level_maps_to_its_rmf_map_and_a_wrong_map_or_level_is_named() -> None:
    frames = Frames(parse_fleet_config(_config(level="EG", robot_map="care_home")).maps)
    assert frames.for_level("EG", "care_home").rmf_map == "L1"
    with pytest.raises(UnknownMap, match="the robot is on map 'home'; RMF map 'L1' of level 'EG' expects"):
        frames.for_level("EG", "home")
    with pytest.raises(UnknownMap, match="level 'L2', which no RMF map"):
        frames.for_level("L2", "care_home")
    with pytest.raises(UnknownMap, match="RMF map 'L3' is not in the fleet config's maps"):
        frames.for_rmf("L3")


def test_the_ros_binding_converts_rmf_objects_and_runs_callbacks_on_the_adapters_loop() -> None:
    easy = SimpleNamespace(RobotState=lambda m, p, soc: ("RobotState", m, p, soc),
                           RobotCallbacks=lambda nav, stop, act: SimpleNamespace(navigate=nav, stop=stop, act=act))
    more = SimpleNamespace(calls=[])
    more.override_status = lambda s: more.calls.append(("status", s))
    more.log_error = lambda t: more.calls.append(("error", t))
    handle = SimpleNamespace(updates=[], more=lambda: more)
    handle.update = lambda state, activity: handle.updates.append((state, activity))
    wrapped = EasyHandle(handle, easy)
    wrapped.update(RobotState("L1", (1.0, 2.0, 0.5), 0.8), None)
    wrapped.override_status("error")
    wrapped.log_error("e-stop")
    assert handle.updates == [(("RobotState", "L1", [1.0, 2.0, 0.5], 0.8), None)]
    assert more.calls == [("status", "error"), ("error", "e-stop")]
    rmf_dest = SimpleNamespace(map="L1", position=[3.0, 4.0, -1.0], dock="", speed_limit=None)
    assert destination_of(rmf_dest) == Destination("L1", 3.0, 4.0, -1.0, None, None)

    class Robot:
        def __init__(self) -> None:
            self.seen: list[tuple] = []

        async def navigate(self, destination, execution) -> None:
            self.seen.append(("navigate", destination, execution))

        async def stop(self, activity) -> None:
            self.seen.append(("stop", activity))

    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    try:
        robot = Robot()
        callbacks = callbacks_for(robot, loop, easy)
        callbacks.navigate(rmf_dest, "ex-1")  # as RMF calls it, from its own thread
        callbacks.stop("act-1")
        asyncio.run_coroutine_threadsafe(asyncio.sleep(0), loop).result(timeout=5)
    finally:
        loop.call_soon_threadsafe(loop.stop)
        thread.join(timeout=5)
        loop.close()
    assert robot.seen == [("navigate", Destination("L1", 3.0, 4.0, -1.0, None, None), "ex-1"), ("stop", "act-1")]
