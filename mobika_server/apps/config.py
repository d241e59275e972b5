"""The [apps] section: where registered apps are kept, how long an app's control lease lasts, the audit log, and
the apps' own webhooks."""

from __future__ import annotations

import re

from pydantic import Field, field_validator

from ..config_base import Section

ORIGIN = re.compile(r"^https?://(\[[0-9a-fA-F:.]+\]|[A-Za-z0-9.-]+)(:\d{1,5})?$")


class AppWebhooksConfig(Section):
    hosts: list[str] = Field(
        [], max_length=100, description="host names or addresses an app's webhook URL may point at ('*': any); "
        "empty, the default: apps register no webhooks (an app's URL must not reach the care home's own network "
        "unless staff allow that host)"
    )
    max_per_app: int = Field(5, ge=1, le=50, description="webhooks one app may register")
    timeout: float = Field(15.0, ge=0.5, le=60, description="[s] per request")
    attempts: int = Field(8, ge=1, le=30, description="attempts per delivery before it is marked failed")
    backoff_initial: float = Field(5.0, ge=0.1, le=3600, description="[s] wait before the first retry")
    backoff_factor: float = Field(4.0, ge=1.0, le=10, description="each further wait is this many times longer")
    backoff_max: float = Field(3600.0, ge=1, le=86400, description="[s] longest wait between two attempts")
    jitter: float = Field(0.1, ge=0, le=0.5, description="relative random spread of each wait")
    keep: int = Field(1000, ge=10, le=100_000, description="deliveries kept per webhook (older ones go)")

    @field_validator("hosts")
    @classmethod
    def _hosts(cls, hosts: list[str]) -> list[str]:
        out = []
        for host in hosts:
            name = host.strip("[]").lower()  # an IPv6 address as the URL's host name has it, without brackets
            if not name or any(c in name for c in "/@ ") or (":" in name and not host.startswith("[")):
                raise ValueError(f"{host!r}: a host name or address ('[::1]' for IPv6, '*' for any), without "
                                 "scheme, port or path")
            out.append(name)
        return out


class AppsConfig(Section):
    enabled: bool = Field(True, description="false turns app tokens and the /apps routes off")
    file: str = Field("apps.json", min_length=1, max_length=200,
                      description="the app file (names, scopes, token hashes), relative to [server] data_dir")
    max_apps: int = Field(100, ge=1, le=1000, description="apps registered at once at most (revoked ones not counted)")
    lease_ttl: float = Field(
        2.0, ge=0.5, le=60, description="[s] an app's control lease lapses this long after its last motion request"
    )
    audit_keep: int = Field(10000, ge=100, le=1_000_000, description="audit log rows kept per app (older ones go)")
    audit_limit: int = Field(500, ge=1, le=10000, description="audit log rows GET /apps/{id}/audit returns at most")
    watch_period: float = Field(
        1.0, ge=0.1, le=60, description="[s] robot time between two looks for person, battery and device events"
    )
    page_origins: list[str] = Field(
        [], max_length=50, description="origins ('http://192.0.2.7:8100') apps' kiosk pages may be served from; "
        "the kiosk's content security policy frames only these (empty, the default: no app pages)"
    )
    webhooks: AppWebhooksConfig = AppWebhooksConfig()

    @field_validator("page_origins")
    @classmethod
    def _origins(cls, origins: list[str]) -> list[str]:
        for origin in origins:
            if not ORIGIN.match(origin):
                raise ValueError(f"{origin!r}: an origin is scheme://host[:port], without path or '/'")
        return [o.lower() for o in origins]
