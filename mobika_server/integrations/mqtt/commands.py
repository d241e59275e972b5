"""Commands over MQTT: the payloads, and which role may give each (the API's rules for the same action) (pure)."""

from __future__ import annotations

import json
from typing import Annotated, Literal

from pydantic import Field, TypeAdapter, ValidationError

from ...api.schemas import LOCATION_NAME, Strict
from ...auth import Role
from ...errors import Conflict, DeviceError, InvalidRequest, MobikaError, StoreError
from ...scopes import ROLE_SCOPES, Scope

# the scope each command needs, as its REST operation (POST /tasks, POST /stop, POST /stop/release)
NEEDS = {"go_to": Scope.TASKS_WRITE, "stop": Scope.ESTOP_TRIGGER, "release": Scope.ESTOP_RELEASE}
MAX_PAYLOAD = 4096  # [bytes] a command is a small JSON object


class CommandRefused(MobikaError):
    """A command that is not carried out: ``code`` as the API's error codes, ``message`` says why."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code

    @classmethod
    def of(cls, err: MobikaError) -> CommandRefused:
        """The refusal for an error the robot raised, with the code the API answers it with."""
        codes = ((InvalidRequest, "invalid_request"), (Conflict, "conflict"), (DeviceError, "device_unavailable"),
                 (StoreError, "store_unavailable"))
        return cls(next((c for t, c in codes if isinstance(err, t)), "error"), str(err))


class _Base(Strict):
    id: str | None = Field(None, min_length=1, max_length=64, description="echoed in the reply")


class GoTo(_Base):
    command: Literal["go_to"]
    location: str = Field(..., pattern=LOCATION_NAME, description="a named location")
    priority: int = Field(50, ge=0, le=100, description="task priority, as POST /tasks (higher preempts lower)")


class Stop(_Base):
    command: Literal["stop"]
    reason: str = Field("mqtt", min_length=1, max_length=200)


class Release(_Base):
    command: Literal["release"]


Command = Annotated[GoTo | Stop | Release, Field(discriminator="command")]
_ADAPTER: TypeAdapter[GoTo | Stop | Release] = TypeAdapter(Command)


def correlation(payload: bytes) -> str | None:
    """The ``id`` of a payload that is a JSON object with a short text id (to answer a refused command by)."""
    try:
        value = json.loads(payload).get("id")
    except (ValueError, AttributeError):
        return None
    return value if isinstance(value, str) and 0 < len(value) <= 64 else None


def parse(payload: bytes) -> GoTo | Stop | Release:
    """The command in a payload; CommandRefused('invalid_request', naming the field) for anything else."""
    if len(payload) > MAX_PAYLOAD:
        raise CommandRefused("invalid_request", f"payload: {len(payload)} bytes, more than {MAX_PAYLOAD}")
    try:
        return _ADAPTER.validate_json(payload)
    except ValidationError as err:
        first = err.errors()[0]
        if first["type"] in ("union_tag_invalid", "union_tag_not_found"):
            where = "command"
        else:  # the first level is the command's tag
            where = ".".join(str(p) for p in first["loc"][1:]) or "payload"
        raise CommandRefused("invalid_request", f"{where}: {first['msg']}") from err


def authorise(cmd: GoTo | Stop | Release, role: Role, allow_release: bool) -> None:
    """CommandRefused('forbidden') unless the bridge's role holds the command's scope (and release is allowed over
    MQTT)."""
    needed = NEEDS[cmd.command]
    if needed not in ROLE_SCOPES[role]:
        raise CommandRefused("forbidden", f"role '{role.value}' may not do this (needs scope: {needed})")
    if isinstance(cmd, Release) and not allow_release:
        raise CommandRefused("forbidden", "release is not allowed over MQTT ([mqtt] allow_release = false)")
