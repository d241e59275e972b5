"""The simulator asks whether the robot touches a dock's pads once per pose, not every physics step it stands."""

from __future__ import annotations

from test_dock_detector import _sim

from mobika_server.autonomy.dock_shape import DEFAULT_SHAPE, docked_pose
from mobika_server.sim.dock import SimDock


def test_a_standing_robot_is_checked_against_the_docks_once_and_again_when_it_moves(monkeypatch) -> None:
    sim = _sim()
    calls = []
    contact = SimDock.contact
    monkeypatch.setattr(SimDock, "contact", lambda self, robot, cfg: calls.append(robot) or contact(self, robot, cfg))
    sim.step(1.0)  # standing away from the dock: one check for the pose, however many physics steps
    assert len(calls) == len(sim.world.docks)
    assert sim.docked() is None
    sim.set_truth(docked_pose(sim.world.docks[0].pose, DEFAULT_SHAPE))
    assert sim.docked() == "dock"
    sim.step(1.0)
    assert sim.battery().charging
    assert len(calls) == 2 * len(sim.world.docks)
