"""SLAM without ROS: record drives to MCAP, build maps online and offline (scan matching, loop closure, pose graph)."""
