"""The [apps] section: where registered apps are kept, how long an app's control lease lasts, the audit log."""

from __future__ import annotations

from pydantic import Field

from ..config_base import Section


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
