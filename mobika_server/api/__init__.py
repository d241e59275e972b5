"""The HTTP and WebSocket API (v1) served from the robot process."""

from . import fastapi_v1_check  # noqa: F401  (before any route is built: every router imports from this package)
