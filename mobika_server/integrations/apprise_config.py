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
    def _schemes(cls, urls: list[str]) -> list[str]:
        for i, url in enumerate(urls):
            if "://" not in url:
                raise ValueError(f"urls[{i}]: {url[:40]!r} is not a URL (scheme://...)")
        return urls
