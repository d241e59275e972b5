"""eval emergency on the flat (Erna alone, no building camera) with hourly rounds: a fall that no camera sees is
found by the next planned round, and the whole response follows (the robot beside her, tablet lying, asked)."""

from conftest import WORLDS

from mobika_server.evaluation import emergency
from mobika_server.evaluation.home import load_home


def test_a_fall_no_camera_sees_is_found_by_the_next_round_and_answered() -> None:
    sc = emergency.Scenario(falls=1, false_alarms=0, ladder=(0.0, 10.0), staff_after=15.0,
                            home=load_home(WORLDS / "flat.toml"), rounds="FREQ=HOURLY")
    r = emergency.run(sc)
    (fall,) = r["falls"]
    assert fall["reporter"] == "detector" and fall["condition"] == "idle", fall
    assert fall["success"], fall
    assert fall["found_by"].startswith("round at "), fall  # the robot's camera at home never saw her
    # she fell before the first round (planned five minutes after the start): it found her on its way
    assert 10.0 < fall["detection_latency_s"] < 330.0, fall
    assert r["summary"]["found_by_rounds"] == 1 and r["summary"]["collisions"] == 0


def test_without_rounds_the_eval_says_why_a_fall_no_camera_sees_is_never_reported() -> None:
    sc = emergency.Scenario(falls=1, false_alarms=0, ladder=(0.0, 10.0), staff_after=15.0,
                            home=load_home(WORLDS / "flat.toml"))
    r = emergency.run(sc)
    (fall,) = r["falls"]
    assert fall["reporter"] == "detector" and not fall["success"], fall
    # Erna lies in the bedroom behind the wall; the idle robot in the living room cannot see her, nothing else could
    assert fall["failure"].startswith("no emergency: no sensor, no building camera and no rounds"), fall
    assert "--rounds" in fall["failure"] and r["summary"]["never_reported"] == [fall["failure"]]
