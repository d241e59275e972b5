"""The emergency's drive home lost on the way: the robot turns on the spot while the global search relocalizes it,
then drives home again, instead of giving the drive home up (issue 24); it gives up after relocalize_wait."""

from types import SimpleNamespace

from mobika_server.care.emergencies.response import ResponseBehaviour, ResponsePlan
from mobika_server.messages import Pose2D, Twist
from mobika_server.tasks.manager import Behaviour, Outcome
from mobika_server.tasks.model import Reason, TaskState

HOME = Pose2D(-1.9, 0.0, 0.0)


class _Drive(Behaviour):
    """A navigate task that drives for ``steps`` periods, then ends with ``outcome``."""

    def __init__(self, outcome: Outcome, steps: int = 2) -> None:
        self.outcome, self.left = outcome, steps

    def step(self, t: float, ctx: object) -> Twist | Outcome:
        self.left -= 1
        return Twist(0.2, 0.0) if self.left > 0 else self.outcome


def _response(wait: float, drives: list[Outcome]) -> tuple[ResponseBehaviour, list[tuple[str, dict]], list[Pose2D]]:
    events: list[tuple[str, dict]] = []
    goals: list[Pose2D] = []

    def navigate(goal: Pose2D) -> Behaviour:
        goals.append(goal)
        return _Drive(drives[len(goals) - 1])

    plan = ResponsePlan(None, [], HOME, 4.0, 0.6, 2, relocalize_wait=wait)
    b = ResponseBehaviour(plan, list, lambda: None, lambda x, y: False, navigate, lambda pid: None,
                          lambda event, detail: events.append((event, detail)))
    b.release()  # staff are there: home
    return b, events, goals


LOST = Outcome(TaskState.FAILED, Reason.LOCALIZATION_LOST, "the robot does not know where it is")
REACHED = Outcome(TaskState.SUCCEEDED, None, "reached")


def test_lost_on_the_way_home_the_robot_turns_until_relocalized_and_drives_home_again() -> None:
    b, events, goals = _response(60.0, [LOST, REACHED])
    t, out = 0.0, None
    lost = SimpleNamespace(quality="lost")
    for _ in range(4):  # the drive, then lost
        out = b.step(t, lost)
        t += 0.1
    turning = [b.step(t + 0.1 * i, lost) for i in range(20)]  # 2 s of the global search
    assert all(isinstance(c, Twist) and c.linear == 0.0 and c.angular == 0.6 for c in turning), turning
    ok = SimpleNamespace(quality="ok")
    for i in range(5):
        out = b.step(t + 3.0 + 0.1 * i, ok)
        if isinstance(out, Outcome):
            break
    assert isinstance(out, Outcome) and out.state is TaskState.SUCCEEDED, out
    assert goals == [HOME, HOME]
    assert [e for e, _ in events] == ["returning", "relocalizing", "returning", "returned"]
    assert events[-1][1]["reached"] is True


def test_still_lost_after_relocalize_wait_the_drive_home_is_given_up() -> None:
    b, events, goals = _response(5.0, [LOST])
    lost = SimpleNamespace(quality="lost")
    out = None
    for i in range(100):
        out = b.step(0.1 * i, lost)
        if isinstance(out, Outcome):
            break
    assert isinstance(out, Outcome) and 5.0 < 0.1 * i < 5.5, (out, i)
    assert goals == [HOME] and events[-1] == ("returned", {"reached": False, "detail": "still lost"})
