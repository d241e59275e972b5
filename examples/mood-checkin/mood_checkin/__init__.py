"""A daily mood check-in for MobiKa, written only against the robot's public API (REST and JSON-RPC)."""
