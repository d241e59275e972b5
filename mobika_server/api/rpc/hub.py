"""Methods apps register on the stream and the calls forwarded to them: the caller waits for the owner's answer."""

from __future__ import annotations

import asyncio
import itertools
import re
from dataclasses import dataclass, field
from typing import Any

from ...scopes import Scope

METHOD_NAME = re.compile(r"^[a-z][a-z0-9_]{0,31}(\.[a-z][a-z0-9_]{0,31}){1,3}$")
ANSWER_TIMEOUT = 10.0  # [s] an app's method answers within this, or the caller gets an error


@dataclass
class AppMethod:
    name: str
    owner: Any  # the registering app's stream session
    scope: Scope  # what a caller must hold
    description: str


@dataclass
class RpcHub:
    """App-registered methods by name, and forwarded calls waiting for their answer."""

    methods: dict[str, AppMethod] = field(default_factory=dict)
    pending: dict[str, tuple[Any, asyncio.Future[dict[str, Any]]]] = field(default_factory=dict)
    _ids: Any = field(default_factory=lambda: itertools.count(1))

    def gone(self, session: Any) -> None:
        """A session closed: its methods go, calls waiting on it fail."""
        self.methods = {k: m for k, m in self.methods.items() if m.owner is not session}
        for key, (owner, fut) in list(self.pending.items()):
            if owner is session and not fut.done():
                fut.set_exception(ConnectionError("the app providing this method went away"))
                self.pending.pop(key, None)

    async def forward(self, method: AppMethod, params: Any) -> dict[str, Any]:
        """Send the call to the owner and wait for its response object (TimeoutError, ConnectionError)."""
        call_id = f"fwd-{next(self._ids)}"
        fut: asyncio.Future[dict[str, Any]] = asyncio.get_running_loop().create_future()
        self.pending[call_id] = (method.owner, fut)
        request = {"jsonrpc": "2.0", "method": method.name, "id": call_id}
        if params is not None:
            request["params"] = params
        try:
            await method.owner.send(request)
            return await asyncio.wait_for(fut, ANSWER_TIMEOUT)
        finally:
            self.pending.pop(call_id, None)

    def answer(self, session: Any, response: dict[str, Any]) -> bool:
        """A response object from ``session``: resolves the forwarded call it answers (False if none)."""
        entry = self.pending.get(str(response.get("id")))
        if entry is None or entry[0] is not session or entry[1].done():
            return False
        entry[1].set_result(response)
        return True
