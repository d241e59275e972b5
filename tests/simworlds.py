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

# Until issue 9 section 1 lands (localization/, another branch: a body on the floor makes 20-25 % of the beams miss
# the map and the robot "lost"), tests of approaching a lying person lower the inlier fraction that counts as a
# good match; they are about the approach. Drop this once localization judges quality by the pose's consistency.
LYING_LOCALIZATION = "[localization]\nok_inlier_fraction = 0.6\n"
