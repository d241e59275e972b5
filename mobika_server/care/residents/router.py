"""/api/v1/residents: operators write, the tablet and apps read."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, HTTPException

from ...api.deps import Operator, Viewer, component
from ...auth import Role
from .model import ResidentBody, ResidentCreate

PUBLIC = ("id", "name", "room", "language")  # what a third-party app sees (no contacts, no notes)

router = APIRouter(prefix="/residents", tags=["residents"])
ResidentsDep = Annotated[Any, component("residents")]


def _one(residents: Any, resident_id: str) -> dict[str, Any]:
    found = residents.find(resident_id)
    if found is None:
        raise HTTPException(404, f"no resident {resident_id!r}")
    return found


def _for(role: Role, resident: dict[str, Any]) -> dict[str, Any]:
    return resident if role is not Role.APP else {k: resident[k] for k in PUBLIC}


@router.get("")
async def list_residents(residents: ResidentsDep, role: Viewer) -> list[dict[str, Any]]:
    return [_for(role, r) for r in residents.all()]


@router.post("", status_code=201)
async def create_resident(body: ResidentCreate, residents: ResidentsDep, _: Operator) -> dict[str, Any]:
    return await residents.create(body, body.id)


@router.get("/{resident_id}")
async def get_resident(resident_id: str, residents: ResidentsDep, role: Viewer) -> dict[str, Any]:
    return _for(role, _one(residents, resident_id))


@router.put("/{resident_id}")
async def put_resident(resident_id: str, body: ResidentBody, residents: ResidentsDep, _: Operator) -> dict[str, Any]:
    _one(residents, resident_id)
    return await residents.replace(resident_id, body)


@router.delete("/{resident_id}", status_code=204)
async def delete_resident(resident_id: str, residents: ResidentsDep, _: Operator) -> None:
    _one(residents, resident_id)
    await residents.delete(resident_id)
