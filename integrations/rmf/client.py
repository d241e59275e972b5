"""A small asynchronous client of one robot's public REST API (/api/v1), with its token; errors as RobotApiError."""

from __future__ import annotations

from typing import Any

import httpx

from .errors import RobotApiError

API = "/api/v1"


class RobotClient:
    """The calls the fleet adapter makes on one robot. ``transport`` replaces the network (tests: the app itself)."""

    def __init__(self, base_url: str, token: str, timeout: float = 5.0,
                 transport: httpx.AsyncBaseTransport | None = None) -> None:
        self._http = httpx.AsyncClient(
            base_url=base_url.rstrip("/") + API, headers={"Authorization": f"Bearer {token}"}, timeout=timeout,
            transport=transport,
        )

    async def close(self) -> None:
        await self._http.aclose()

    async def _call(self, method: str, path: str, body: Any = None, params: dict[str, Any] | None = None) -> Any:
        try:
            r = await self._http.request(method, path, json=body, params=params)
        except httpx.HTTPError as err:
            raise RobotApiError(0, "unreachable", f"{method} {path}: {err or type(err).__name__}") from err
        if r.status_code >= 400:
            try:
                error = r.json()["error"]
                code, message = str(error["code"]), str(error["message"])
            except (ValueError, KeyError, TypeError):
                code, message = "http_error", r.text[:200]
            raise RobotApiError(r.status_code, code, message)
        return None if r.status_code == 204 else r.json()

    async def status(self) -> dict[str, Any]:
        """GET /status: pose, battery, e-stop, mode, the map's name and level, the running task with its path."""
        return await self._call("GET", "/status")

    async def task(self, task_id: str) -> dict[str, Any]:
        """GET /tasks/{id}: the task's state, reason, detail and progress."""
        return await self._call("GET", f"/tasks/{task_id}")

    async def navigate(self, x: float, y: float, theta: float, priority: int) -> dict[str, Any]:
        """POST /tasks: a navigate task to a pose in the robot's map [m, rad]."""
        body = {"type": "navigate", "goal": {"x": x, "y": y, "theta": theta}, "priority": priority}
        return await self._call("POST", "/tasks", body)

    async def care_task(self, body: dict[str, Any]) -> dict[str, Any]:
        """POST /tasks with a care service's body (guide, transport, drinks_round)."""
        return await self._call("POST", "/tasks", body)

    async def autonomy_task(self, kind: str, priority: int) -> dict[str, Any]:
        """POST /autonomy/tasks: dock onto the charger or undock."""
        return await self._call("POST", "/autonomy/tasks", {"type": kind, "priority": priority})

    async def cancel(self, task_id: str) -> dict[str, Any] | None:
        """DELETE /tasks/{id}; None when the task had already ended (409)."""
        try:
            return await self._call("DELETE", f"/tasks/{task_id}")
        except RobotApiError as err:
            if err.status == 409:
                return None
            raise

    async def create_reminder(self, body: dict[str, Any]) -> dict[str, Any]:
        """POST /reminders."""
        return await self._call("POST", "/reminders", body)

    async def occurrences(self, resident_id: str) -> list[dict[str, Any]]:
        """GET /reminders/occurrences?resident=: the resident's occurrences with their states."""
        return await self._call("GET", "/reminders/occurrences", params={"resident": resident_id})
