"""The emergency response acts only on a fresh lying observation (issue 24): a track last seen lying long ago is not
taken, a person taken for lying and then seen up is dropped and the search goes on, and a resolved emergency's person
no longer counts as lying unless seen lying again; a tracker keeps when each person was last seen lying."""

from types import SimpleNamespace

from mobika_server.care.emergencies.falls import FallDetector
from mobika_server.care.emergencies.freshness import lying_now, seen_up, to_clear, with_ages
from mobika_server.care.emergencies.response import NOBODY_FOUND, ResponseBehaviour, ResponsePlan
from mobika_server.messages import Pose2D, Twist
from mobika_server.perception.persons import Detection, PersonsConfig, PersonTracker
from mobika_server.tasks.manager import Behaviour, Outcome
from mobika_server.tasks.model import TaskState

SOUTH = Pose2D(0.0, -1.8, 0.0)
OK = SimpleNamespace(quality="ok")


class _Forever(Behaviour):
    """A drive or approach that has not ended yet."""

    def step(self, t: float, ctx: object) -> Twist | Outcome:
        return Twist(0.2, 0.0)


class _Reached(Behaviour):
    def step(self, t: float, ctx: object) -> Twist | Outcome:
        return Outcome(TaskState.SUCCEEDED, None, "reached")


def _bernd(posture: str, age: float, lying_age: float | None) -> dict:
    return {"id": "bernd", "x": 1.95, "y": 0.6, "theta": 1.57, "posture": posture, "age": age, "lying_age": lying_age}


def _response(tracks: list[list[dict]], named: str | None = None) -> tuple[ResponseBehaviour, list, list]:
    """A door report at the south; ``tracks`` what each step's tracks() gives (the last one repeated)."""
    events: list[tuple[str, dict]] = []
    approached: list[str] = []
    calls = iter(tracks)
    last: list[list[dict]] = [tracks[0]]

    def now_tracks() -> list[dict]:
        last[0] = next(calls, last[0])
        return last[0]

    def approach(pid: str) -> Behaviour:
        approached.append(pid)
        return _Forever()

    plan = ResponsePlan((0.0, -1.8), [("south", SOUTH)], None, 4.0, 0.6, 2, lying_fresh=2.0)
    b = ResponseBehaviour(plan, now_tracks, lambda: named, lambda x, y: False, lambda goal: _Reached(), approach,
                          lambda event, detail: events.append((event, detail)))
    return b, events, approached


def _run(b: ResponseBehaviour, steps: int) -> Outcome | None:
    for i in range(steps):
        out = b.step(0.5 * i, OK)
        if isinstance(out, Outcome):
            return out
    return None


def test_a_track_remembers_when_it_was_last_seen_lying() -> None:
    tracker = PersonTracker(PersonsConfig())
    tracker.update([Detection("bernd", 1.95, 0.6, 1.57, "lying", 0.9, 100.0)])
    tracker.update([Detection("bernd", 2.3, 1.1, 0.0, "sitting", 0.9, 100.5)])
    tracker.update([Detection("bernd", 1.95, 0.6, 1.57, "lying", 0.9, 100.2)])  # late: not newer than the last
    (track,) = tracker.tracks(101.0)
    view = track.as_dict()
    assert view["posture"] == "sitting" and view["last_seen"] == 100.5 and view["lying_seen"] == 100.0
    tracker.update([Detection("anna", 0.0, 2.0, 0.0, "standing", 0.9, 100.6)])
    assert tracker.get("anna", 101.0).as_dict()["lying_seen"] is None


def test_ages_and_a_resolved_persons_earlier_lying_no_longer_counts() -> None:
    raw = [{"id": "bernd", "posture": "lying", "last_seen": 99.9, "lying_seen": 99.9}]
    (fresh,) = with_ages(raw, 100.0, {})
    assert abs(fresh["age"] - 0.1) < 1e-9 and abs(fresh["lying_age"] - 0.1) < 1e-9 and lying_now(fresh, 2.0)
    (cleared,) = with_ages(raw, 100.0, {"bernd": 100.0})  # staff resolved his fall at 100.0: that lying was before
    assert cleared["lying_age"] is None and not lying_now(cleared, 2.0)
    (again,) = with_ages([{**raw[0], "last_seen": 101.0, "lying_seen": 101.0}], 101.5, {"bernd": 100.0})
    assert lying_now(again, 2.0)  # seen lying after the resolution: lying again
    assert seen_up(_bernd("sitting", 0.1, 2.5), 2.0) and not seen_up(_bernd("sitting", 0.1, 1.0), 2.0)
    assert not seen_up(_bernd("sitting", 2.5, 4.0), 2.0)  # not seen for 2.5 s: nothing says they are up


def test_a_track_seen_lying_long_ago_is_not_taken_the_place_is_searched() -> None:
    b, events, approached = _response([[_bernd("lying", 0.2, 2.6)]])  # posture lying, but its lying not fresh
    out = _run(b, 40)
    assert approached == [] and isinstance(out, Outcome) and out.detail.startswith(NOBODY_FOUND), (out, events)
    b, events, approached = _response([[_bernd("lying", 0.2, 0.2)]])
    _run(b, 2)
    assert approached == ["bernd"]


def test_a_person_taken_for_lying_then_seen_up_is_dropped_and_the_search_ends_nobody_found() -> None:
    lying = [_bernd("lying", 0.1, 0.1)]
    up = [_bernd("sitting", 0.1, 2.1)]  # helped up: sitting in his chair, not seen lying for 2.1 s
    b, events, approached = _response([lying, lying, lying, *[up] * 200])
    out = _run(b, 200)
    names = [e for e, _ in events]
    assert approached == ["bernd"] and "not_lying" in names and "arrived" not in names, names
    assert names.index("not_lying") < names.index("searching") and names[-1] == "nobody_found", names
    assert isinstance(out, Outcome) and out.detail == NOBODY_FOUND + ": searched south", out


def test_a_named_person_seen_sitting_is_still_approached() -> None:
    b, events, approached = _response([[_bernd("sitting", 0.1, None)]], named="bernd")
    assert _run(b, 20) is None
    assert approached == ["bernd"] and "not_lying" not in [e for e, _ in events]


def test_no_suspected_fall_from_lying_seen_before_staff_resolved_it_only_from_lying_seen_again() -> None:
    # the camera run: Bernd's track still lying (out of view, 1 s old) just after staff resolved his fall, and the
    # fall detector's 10 s ran out then: it raised a fall that merged into the next report and named him
    falls = FallDetector(10.0, [], 0.3)
    raw = {"id": "bernd", "x": 2.0, "y": 1.4, "posture": "lying", "last_seen": 90.0, "lying_seen": 90.0}
    assert falls.update(with_ages([raw], 90.0, {}), 90.0) == []
    assert falls.update(with_ages([{**raw, "last_seen": 99.0, "lying_seen": 99.0}], 99.5, {}), 99.5) == []
    resolved = with_ages([{**raw, "last_seen": 99.0, "lying_seen": 99.0}], 100.0, {"bernd": 99.5})
    assert falls.update(resolved, 100.0) == []  # 10 s lying, but all of it before staff resolved it
    again = [{**raw, "last_seen": 101.0, "lying_seen": 101.0}]  # seen lying after the resolution: counts again
    assert falls.update(with_ages(again, 101.0, {"bernd": 99.5}), 101.0) == []
    (fall,) = falls.update(with_ages([{**again[0], "last_seen": 111.0, "lying_seen": 111.0}], 111.0, {"bernd": 99.5}),
                           111.0)
    assert fall.person_id == "bernd" and fall.since == 101.0


def test_resolving_ends_the_lying_of_the_persons_track_and_of_an_id_switch_on_the_same_body() -> None:
    tracks = [
        {"id": "bernd", "x": 2.0, "y": -0.55, "posture": "sitting"},  # back in his chair
        {"id": "bernd~2", "x": 2.05, "y": 1.35, "posture": "lying"},  # the detector's other id for him, at the spot
        {"id": "anna", "x": 2.0, "y": 3.0, "posture": "lying"},  # someone else, 1.6 m away
    ]
    assert to_clear(tracks, "bernd", (2.0, 1.4)) == ["bernd", "bernd~2"]
    assert to_clear(tracks, "bernd", None) == ["bernd"]
