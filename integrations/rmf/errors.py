"""The adapter's own errors: a robot's API refused or could not be reached; a fleet config that does not hold."""

from __future__ import annotations


class RobotApiError(Exception):
    """A request to a robot's API failed: ``status`` is the HTTP status (0: no answer), ``code`` the error code."""

    def __init__(self, status: int, code: str, message: str) -> None:
        super().__init__(f"{code} ({status}): {message}" if status else f"{code}: {message}")
        self.status, self.code, self.message = status, code, message


class FleetConfigError(Exception):
    """The fleet config file cannot be read or names a wrong value; the message names the field."""
