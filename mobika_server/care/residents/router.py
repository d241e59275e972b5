"""/api/v1/residents: operators write, the tablet and apps read."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Path, Request, Response

from ...api.deps import allow, component
from ...api.v1 import V1
from ...auth import Role
from ...scopes import Scope
from .model import ResidentBody, ResidentCreate
from .photos import PHOTO_ID

PUBLIC = ("id", "name", "room", "language")  # what a third-party app sees (no contacts, no notes)

router = APIRouter(prefix=V1 + "/residents", tags=["residents"])
ResidentsRead = Annotated[Role, allow(Scope.RESIDENTS_READ)]
ResidentsReadAny = Annotated[Role, allow(Scope.RESIDENTS_READ, Scope.RESIDENTS_DIRECTORY)]
ResidentsWrite = Annotated[Role, allow(Scope.RESIDENTS_WRITE)]
ResidentsDep = Annotated[Any, component("residents")]
PhotoId = Annotated[str, Path(pattern=PHOTO_ID, description="the id POST …/photos answered")]


def _one(residents: Any, resident_id: str) -> dict[str, Any]:
    found = residents.find(resident_id)
    if found is None:
        raise HTTPException(404, f"no resident {resident_id!r}")
    return found


def _for(request: Request, resident: dict[str, Any]) -> dict[str, Any]:
    """The whole record with ``residents:read``; with ``residents:directory`` alone, the public fields."""
    whole = Scope.RESIDENTS_READ in request.state.principal.scopes
    return resident if whole else {k: resident[k] for k in PUBLIC}


@router.get("")
async def list_residents(request: Request, residents: ResidentsDep, _: ResidentsReadAny) -> list[dict[str, Any]]:
    return [_for(request, r) for r in residents.all()]


@router.post("", status_code=201)
async def create_resident(body: ResidentCreate, residents: ResidentsDep, _: ResidentsWrite) -> dict[str, Any]:
    return await residents.create(body, body.id)


@router.get("/{resident_id}")
async def get_resident(
    request: Request, resident_id: str, residents: ResidentsDep, _: ResidentsReadAny
) -> dict[str, Any]:
    return _for(request, _one(residents, resident_id))


@router.put("/{resident_id}")
async def put_resident(
    resident_id: str, body: ResidentBody, residents: ResidentsDep, _: ResidentsWrite
) -> dict[str, Any]:
    _one(residents, resident_id)
    return await residents.replace(resident_id, body)


@router.delete("/{resident_id}", status_code=204)
async def delete_resident(resident_id: str, residents: ResidentsDep, _: ResidentsWrite) -> None:
    _one(residents, resident_id)
    await residents.delete(resident_id)


@router.post("/{resident_id}/photos", status_code=201, summary="Upload a contact's photo (the body: a JPEG, PNG or "
             "WebP image, Content-Type saying which); a contact's photo field names the id answered")
async def add_photo(resident_id: str, request: Request, residents: ResidentsDep, _: ResidentsWrite) -> dict[str, Any]:
    _one(residents, resident_id)
    data = await request.body()
    return await residents.add_photo(resident_id, data, request.headers.get("content-type", ""))


@router.get("/{resident_id}/photos/{photo_id}", summary="A contact's photo (for the kiosk's ringing screen)")
async def get_photo(resident_id: str, photo_id: PhotoId, residents: ResidentsDep, _: ResidentsRead) -> Response:
    _one(residents, resident_id)
    mime, data = await residents.photo(resident_id, photo_id)
    headers = {"Cache-Control": "private, max-age=3600", "X-Content-Type-Options": "nosniff",
               "Content-Security-Policy": "default-src 'none'"}
    return Response(data, media_type=mime, headers=headers)
