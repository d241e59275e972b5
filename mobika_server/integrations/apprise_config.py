"""Config of an apprise target: notification URLs (mailto://, ntfy://, matrix://, signal://, tgram://, ...)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator

from ..config_base import Section


class AppriseTarget(Section):
    type: Literal["apprise"]
    urls: list[str] = Field(..., min_length=1, max_length=20, description="apprise notification URLs")
    timeout: float = Field(30.0, ge=1, le=300, description="[s] longest a notification may take before it fails")

    @field_validator("urls")
    @classmethod
    def _schemes(cls, urls: list[str]) -> list[str]:
        for i, url in enumerate(urls):
            if "://" not in url:
                raise ValueError(f"urls[{i}]: {url[:40]!r} is not a URL (scheme://...)")
        return urls
