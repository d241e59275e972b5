"""Standard Webhooks signatures (pure): ``v1,<base64 HMAC-SHA256 of "msg_id.timestamp.body">`` and the headers."""

from __future__ import annotations

import base64
import hashlib
import hmac

from .config import decode_secret


def sign(key: bytes, msg_id: str, timestamp: int, body: bytes) -> str:
    """The ``v1`` signature of one attempt: HMAC-SHA256 over ``{msg_id}.{timestamp}.{body}`` [key: raw bytes]."""
    if "." in msg_id:
        raise ValueError("a message id must not contain '.'")
    mac = hmac.new(key, f"{msg_id}.{timestamp}.".encode() + body, hashlib.sha256).digest()
    return "v1," + base64.b64encode(mac).decode("ascii")


def headers(secret: str, msg_id: str, timestamp: int, body: bytes) -> dict[str, str]:
    """The request headers of one attempt, for a ``whsec_`` secret (timestamp: UNIX seconds at sending)."""
    return {
        "webhook-id": msg_id,
        "webhook-timestamp": str(timestamp),
        "webhook-signature": sign(decode_secret(secret), msg_id, timestamp, body),
        "content-type": "application/json",
    }
