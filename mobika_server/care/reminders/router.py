"""/api/v1/reminders: schedules (operator), occurrences (read: viewers) and answers (tablet, operator)."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from fastapi import APIRouter, HTTPException, Path, Query, Request

from ...api.deps import actor, allow, component, staff_name
from ...api.params import RowId
from ...api.v1 import V1
from ...auth import Role
from ...errors import InvalidRequest
from ...scopes import Scope
from .model import GivenBody, NotFound, ReminderBody, SnoozeBody, State

router = APIRouter(prefix=V1 + "/reminders", tags=["reminders"])
RemindersAnswer = Annotated[Role, allow(Scope.REMINDERS_ANSWER)]
RemindersRead = Annotated[Role, allow(Scope.REMINDERS_READ)]
RemindersWrite = Annotated[Role, allow(Scope.REMINDERS_WRITE)]
RemindersDep = Annotated[Any, component("reminders")]


def _instant(value: str | None, field: str) -> float | None:
    if value is None:
        return None
    try:
        dt = datetime.fromisoformat(value.replace("Z", "+00:00"))
    except ValueError as err:
        raise InvalidRequest(field, f"not an ISO 8601 date-time: {value!r}") from err
    if dt.tzinfo is None:
        raise InvalidRequest(field, f"give an offset or Z: {value!r}")
    return dt.timestamp()


async def _call(coro: Any) -> Any:
    try:
        return await coro
    except NotFound as err:
        raise HTTPException(404, str(err)) from err


@router.get("")
async def list_reminders(
    reminders: RemindersDep, _: RemindersRead, resident: str | None = None
) -> list[dict[str, Any]]:
    return await reminders.list(resident)


@router.post("", status_code=201)
async def create_reminder(
    request: Request, body: ReminderBody, reminders: RemindersDep, role: RemindersWrite
) -> dict[str, Any]:
    return await reminders.create(body, by=actor(request, role))


@router.get("/occurrences")
async def list_occurrences(
    reminders: RemindersDep,
    _: RemindersRead,
    from_: Annotated[str | None, Query(alias="from", description="ISO 8601 with offset: due at or after")] = None,
    to: Annotated[str | None, Query(description="ISO 8601 with offset: due before")] = None,
    resident: str | None = None,
    state: State | None = None,
) -> list[dict[str, Any]]:
    t0, t1 = _instant(from_, "from"), _instant(to, "to")
    return await reminders.occurrences(t0, t1, resident, None if state is None else state.value)


OccurrenceId = Annotated[RowId, Path(description="the occurrence's id")]


@router.get("/occurrences/{oid}")
async def get_occurrence(oid: OccurrenceId, reminders: RemindersDep, _: RemindersRead) -> dict[str, Any]:
    return await _call(reminders.occurrence(oid))


@router.post("/occurrences/{oid}/given", summary="Staff gave the dose themselves (recorded as confirmed, by name)")
async def given_occurrence(
    request: Request, oid: OccurrenceId, reminders: RemindersDep, _: RemindersWrite, body: GivenBody | None = None
) -> dict[str, Any]:
    """Any open or escalated occurrence that is due (409 for a future one); ``at`` defaults to now."""
    body = body or GivenBody()
    by = staff_name(request) or body.by
    if by is None:
        raise InvalidRequest("by", "who gave it? A device token has no name: sign in as staff or give 'by'")
    return await _call(reminders.answer(oid, "given", by, at=body.at))


@router.post("/occurrences/{oid}/{action}")
async def answer_occurrence(
    request: Request,
    oid: OccurrenceId,
    action: Literal["confirm", "snooze", "decline"],
    reminders: RemindersDep,
    role: RemindersAnswer,
    body: SnoozeBody | None = None,
) -> dict[str, Any]:
    if action != "snooze" and body is not None and body.seconds is not None:
        raise InvalidRequest("seconds", "only a snooze takes seconds")
    seconds = None if body is None else body.seconds
    return await _call(reminders.answer(oid, action, actor(request, role), seconds))


@router.post("/import", status_code=201)
async def import_calendar(
    request: Request,
    reminders: RemindersDep,
    role: RemindersWrite,
    resident: Annotated[str, Query(description="the resident the calendar belongs to")],
    kind: Literal["appointment", "medication", "drink", "custom"] = "appointment",
    days: Annotated[float, Query(gt=0, le=366, description="[days] how far ahead recurrences are expanded")] = 90.0,
    lead: Annotated[float, Query(ge=0, le=86400, description="[s] remind this long before the event")] = 900.0,
) -> dict[str, Any]:
    """Body: an .ics file (text/calendar), at most 1 MB; every event becomes a reminder for ``resident``."""
    data = await request.body()
    if len(data) > 1 << 20:
        raise InvalidRequest("calendar", f"{len(data)} bytes: 1 MB at most")
    done = await reminders.import_ics(data, resident, kind, days, lead, actor(request, role))
    counts = {how: sum(1 for h, _ in done if h == how) for how in ("created", "updated", "unchanged")}
    return {**counts, "reminders": [{**r, "imported": how} for how, r in done]}


PreviewDays = Annotated[int, Query(ge=1, le=366, description="days ahead to list (1–366)")]


@router.post("/preview", summary="The occurrences a reminder not saved yet would have (the form's preview)")
async def preview_body(
    body: ReminderBody, reminders: RemindersDep, _: RemindersWrite, days: PreviewDays = 14
) -> dict[str, Any]:
    return await _call(_sync(reminders.preview_body, body, days))


@router.get("/{rid}/preview", summary="The coming occurrences as the scheduler will make them (DST included)")
async def preview_reminder(
    rid: str, reminders: RemindersDep, _: RemindersRead, days: PreviewDays = 14
) -> dict[str, Any]:
    return await _call(reminders.preview(rid, days))


@router.get("/{rid}")
async def get_reminder(rid: str, reminders: RemindersDep, _: RemindersRead) -> dict[str, Any]:
    return await _call(reminders.get(rid))


@router.put("/{rid}")
async def put_reminder(
    request: Request, rid: str, body: ReminderBody, reminders: RemindersDep, role: RemindersWrite
) -> dict[str, Any]:
    return await _call(reminders.replace(rid, body, actor(request, role)))


@router.delete("/{rid}", status_code=204)
async def delete_reminder(request: Request, rid: str, reminders: RemindersDep, role: RemindersWrite) -> None:
    await _call(reminders.delete(rid, by=actor(request, role)))


async def _sync(fn: Any, *args: Any) -> Any:
    return fn(*args)
