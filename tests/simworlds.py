"""Small world files shared by the simulator tests."""

TABLE_ROOM = """
[start]
x = 1.0
y = 2.0
[structure]
extent = [-0.5, -0.5, 6.5, 4.5]
[[structure.walls]]
points = [[-0.1, -0.1], [6.1, -0.1], [6.1, 4.1], [-0.1, 4.1], [-0.1, -0.1]]
thickness = 0.2
[[objects]]
type = "table"
name = "t"
center = [3.0, 2.0]
size = [1.6, 0.9]
"""

# A 4 x 3 m room; the robot at (1.0, 0.8) facing +x: 3.0 m ahead, 1.0 m behind, 2.2 m left, 0.8 m right.
LIDAR_ROOM = """
[start]
x = 1.0
y = 0.8
[structure]
extent = [-0.5, -0.5, 4.5, 3.5]
[[structure.walls]]
points = [[-0.1, -0.1], [4.1, -0.1], [4.1, 3.1], [-0.1, 3.1], [-0.1, -0.1]]
thickness = 0.2
"""


def quiet_room_sim(directory):
    """The simulator in LIDAR_ROOM without lidar noise or dropouts (every beam sees a wall)."""
    from mobika_server.config import load_config
    from mobika_server.sim.simulator import Simulator
    from mobika_server.sim.world import load_world

    path = directory / "room.toml"
    path.write_text(LIDAR_ROOM, encoding="utf-8")
    cfg = load_config()
    quiet = cfg.sim.model_copy(update={"lidar_range_noise": 0.0, "lidar_dropout": 0.0})
    return Simulator(cfg.model_copy(update={"sim": quiet}), load_world(path))
