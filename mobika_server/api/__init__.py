"""The HTTP and WebSocket API (v1) served from the robot process."""
