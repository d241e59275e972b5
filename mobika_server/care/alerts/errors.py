"""Errors of the alerts service (the API maps them: unknown alert → 404, a refused transition → 409)."""

from __future__ import annotations

from ...errors import Conflict, MobikaError


class AlertNotFound(MobikaError):
    """No alert (or delivery) has this id."""


class TransitionError(Conflict):
    """An acknowledge or resolve that the alert's state does not allow."""
