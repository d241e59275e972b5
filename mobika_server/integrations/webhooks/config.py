"""Config of one outbound webhook target (Standard Webhooks signing secret, timeouts, retry schedule)."""

from __future__ import annotations

import base64
import binascii
import ssl
from typing import Literal

from pydantic import Field, field_validator, model_validator

from ...config_base import Section
from .post import parse_endpoint

SECRET_PREFIX = "whsec_"


def decode_secret(secret: str) -> bytes:
    """The HMAC key of a ``whsec_<base64>`` secret (24 to 64 bytes, as the Standard Webhooks spec asks)."""
    if not secret.startswith(SECRET_PREFIX):
        raise ValueError(f"must start with {SECRET_PREFIX!r}")
    try:
        key = base64.b64decode(secret[len(SECRET_PREFIX):], validate=True)
    except binascii.Error as err:
        raise ValueError(f"is not base64 after {SECRET_PREFIX!r}: {err}") from err
    if not 24 <= len(key) <= 64:
        raise ValueError(f"decodes to {len(key)} bytes; the key must have 24 to 64 bytes")
    return key


class WebhookTarget(Section):
    type: Literal["webhook"]
    url: str = Field(..., min_length=8, max_length=2000, description="http(s) URL the alert events are POSTed to")
    secret: str = Field(..., description="signing secret 'whsec_<base64 of 24..64 random bytes>'")
    timeout: float = Field(15.0, ge=0.5, le=60, description="[s] per request (the spec recommends 15-30 s)")
    attempts: int = Field(8, ge=1, le=30, description="attempts per delivery before it is marked failed")
    backoff_initial: float = Field(5.0, ge=0.1, le=3600, description="[s] wait before the first retry")
    backoff_factor: float = Field(4.0, ge=1.0, le=10, description="each further wait is this many times longer")
    backoff_max: float = Field(3600.0, ge=1, le=86400, description="[s] longest wait between two attempts")
    jitter: float = Field(0.1, ge=0, le=0.5, description="relative random spread of each wait")
    concurrency: int = Field(
        8, ge=1, le=64, description="requests in flight to this endpoint at most (worker threads, each with its own "
        "keep-alive connection): many alerts escalating at once are not sent one after another"
    )
    ca_file: str | None = Field(
        None, max_length=4096, description="CA certificates (PEM) an https endpoint's certificate is checked against "
        "(default: the system's CAs)"
    )

    @field_validator("url")
    @classmethod
    def _http(cls, url: str) -> str:
        parse_endpoint(url)
        return url

    @field_validator("ca_file")
    @classmethod
    def _ca(cls, path: str | None) -> str | None:
        if path is not None:
            try:
                ssl.create_default_context(cafile=path)
            except (OSError, ssl.SSLError) as err:
                raise ValueError(f"{path!r} is not a readable PEM file of CA certificates: {err}") from err
        return path

    @field_validator("secret")
    @classmethod
    def _secret(cls, secret: str) -> str:
        decode_secret(secret)
        return secret

    @model_validator(mode="after")
    def _consistent(self) -> WebhookTarget:
        if self.backoff_initial > self.backoff_max:
            raise ValueError("backoff_initial must not exceed backoff_max")
        if self.ca_file is not None and not parse_endpoint(self.url).https:
            raise ValueError("ca_file needs an https:// url")
        return self
