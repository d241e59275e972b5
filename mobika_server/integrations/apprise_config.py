"""Config of an apprise target: notification URLs (mailto://, ntfy://, matrix://, signal://, tgram://, ...)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator

from ..config_base import Section


class AppriseTarget(Section):
    type: Literal["apprise"]
    urls: list[str] = Field(..., min_length=1, max_length=20, description="apprise notification URLs")
    timeout: float = Field(30.0, ge=1, le=300, description="[s] longest one notification may take before it fails")
    attempts: int = Field(3, ge=1, le=10, description="attempts per delivery before it is marked failed")
    retry_delay: float = Field(60.0, ge=1, le=3600, description="[s] wait between two attempts (doubling each time)")

    @field_validator("urls")
    @classmethod
    def _accepted(cls, urls: list[str]) -> list[str]:
        """Every URL must be one apprise can send to (checked when the config loads, not at the first alert)."""
        import apprise  # only configs with an apprise target pay for the import

        for i, url in enumerate(urls):
            scheme = url.split("://", 1)[0] if "://" in url else None
            if scheme is None:
                raise ValueError(f"urls[{i}] is not a URL (scheme://...)")
            if not apprise.Apprise().add(url):
                raise ValueError(f"urls[{i}]: apprise does not accept this {scheme}:// URL")
        return urls
