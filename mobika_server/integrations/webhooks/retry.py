"""Delivery outcomes and the retry schedule (pure): what a response means and how long to wait before retrying."""

from __future__ import annotations

from datetime import UTC, datetime
from email.utils import parsedate_to_datetime

DELIVERED, GONE, RETRY = "delivered", "gone", "retry"


def outcome(status: int | None) -> str:
    """2xx delivered; 410 Gone disables the endpoint; anything else (3xx too, no response) is retried."""
    if status is not None and 200 <= status <= 299:
        return DELIVERED
    if status == 410:
        return GONE
    return RETRY


def backoff(failures: int, initial: float, factor: float, maximum: float, u: float, jitter: float) -> float:
    """Wait [s] after the ``failures``-th failed attempt: initial·factor^(failures-1), at most ``maximum``, spread by
    ``jitter`` (relative) with ``u`` in [0, 1) drawn by the caller."""
    if failures < 1:
        raise ValueError("failures counts from 1")
    base = min(maximum, initial * factor ** (failures - 1))
    return min(maximum, base * (1.0 + jitter * (2.0 * u - 1.0)))


def retry_after(value: str | None, now: float) -> float | None:
    """A Retry-After header as a wait [s] (delta-seconds or an HTTP date), or None if absent or unreadable."""
    if not value:
        return None
    value = value.strip()
    if value.isdigit():
        return float(value)
    try:
        when = parsedate_to_datetime(value)
    except (TypeError, ValueError):
        return None
    if when.tzinfo is None:
        when = when.replace(tzinfo=UTC)
    return max(0.0, when.timestamp() - now) if when > datetime(1970, 1, 2, tzinfo=UTC) else None
