"""The guard's refusals from a request's head are answered by the connection protocol, before any ASGI task starts."""

from __future__ import annotations

import asyncio
import json
import socket

import uvicorn
import uvicorn.server
from conftest import TOKENS

from mobika_server.api.connections import ConnectionTable, guarded_protocol
from mobika_server.api.guard import RequestGuard
from mobika_server.api.head import HeadCheck
from mobika_server.api.hosts import HostCheck
from mobika_server.auth import Role
from mobika_server.config import ServerConfig

ROLE_OF = {TOKENS["operator"]: Role.OPERATOR, TOKENS["detector"]: Role.DETECTOR}.get
PUBLIC = ("/api/v1/pairing/redeem",)
HEAD = HeadCheck(limits=ServerConfig, hosts=HostCheck(["localhost"]), public=PUBLIC)


def _answers(port: int, requests: list[bytes]) -> list[bytes]:
    """Each request on its own connection; what the server sent before closing it (or its first answer)."""
    got = []
    for request in requests:
        with socket.create_connection(("127.0.0.1", port), timeout=5.0) as s:
            s.sendall(request)
            data = b""
            try:
                while b"\r\n\r\n" not in data or len(data) < data.index(b"\r\n\r\n") + 4 + _length(data):
                    chunk = s.recv(65536)
                    if not chunk:
                        break
                    data += chunk
            except ConnectionResetError:
                pass
            got.append(data)
    return got


def _length(data: bytes) -> int:
    for line in data.split(b"\r\n\r\n")[0].split(b"\r\n")[1:]:
        name, _, value = line.partition(b":")
        if name.lower() == b"content-length":
            return int(value)
    return 0


def _serve(requests: list[bytes], guard: bool = False) -> tuple[list[bytes], list[str], ConnectionTable]:
    """Serve ``requests`` through the guarded protocol (with the head checks) in front of an app that records
    each request it is called for (behind the request guard if ``guard``)."""
    called: list[str] = []

    async def app(scope, receive, send) -> None:
        called.append(scope["path"])
        if scope["type"] == "websocket":  # refused before the handshake: an HTTP 403
            await receive()
            await send({"type": "websocket.close", "code": 1008})
            return
        while (await receive()).get("more_body"):
            pass
        await send({"type": "http.response.start", "status": 204, "headers": []})
        await send({"type": "http.response.body", "body": b""})

    served = RequestGuard(app, role_of=ROLE_OF, head=HEAD) if guard else app
    table = ConnectionTable(64, 64)

    async def scenario() -> list[bytes]:
        protocol = guarded_protocol(table, 5.0, 5.0, ROLE_OF, head=HEAD)
        config = uvicorn.Config(served, http=protocol, log_config=None, lifespan="off")
        config.load()
        state = uvicorn.server.ServerState()
        server = await asyncio.get_running_loop().create_server(
            lambda: protocol(config=config, server_state=state, app_state={}), "127.0.0.1", 0
        )
        try:
            return await asyncio.to_thread(_answers, server.sockets[0].getsockname()[1], requests)
        finally:
            server.close()
            await server.wait_closed()

    return asyncio.run(scenario()), called, table


def _get(path: str, *headers: bytes, host: bytes = b"localhost") -> bytes:
    return b"".join([b"GET %s HTTP/1.1\r\nHost: %s\r\n" % (path.encode(), host), *(h + b"\r\n" for h in headers),
                     b"\r\n"])


def _headers(answer: bytes) -> dict[bytes, bytes]:
    lines = answer.split(b"\r\n\r\n")[0].split(b"\r\n")[1:]
    return {name.lower(): value.strip() for name, _, value in (line.partition(b":") for line in lines)}


def _error(answer: bytes) -> dict:
    return json.loads(answer.split(b"\r\n\r\n", 1)[1])["error"]


def test_refused_heads_are_answered_and_closed_without_calling_the_app():
    bearer = b"Authorization: Bearer " + TOKENS["detector"].encode()
    answers, called, table = _serve([
        _get("/api/v1/status"),  # no token
        _get("/api/v1/status", b"Authorization: Bearer not-a-token"),
        _get("/api/v1/status", bearer, host=b"evil.example"),
        b"POST /api/v1/pairing/redeem HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\n"
        b"Content-Length: 50000000\r\n\r\n{\"code\": \"",
        b"POST /api/v1/persons HTTP/1.1\r\nHost: localhost\r\n" + bearer + b"\r\nContent-Type: application/json\r\n"
        b"Content-Length: 70000\r\n\r\n",
    ])
    assert called == []
    assert [a.split(b"\r\n")[0] for a in answers] == [
        b"HTTP/1.1 401 Unauthorized", b"HTTP/1.1 401 Unauthorized", b"HTTP/1.1 400 Bad Request",
        b"HTTP/1.1 413 Request Entity Too Large", b"HTTP/1.1 413 Request Entity Too Large",
    ]
    assert [_error(a)["code"] for a in answers] == [
        "unauthorized", "unauthorized", "host_not_allowed", "payload_too_large", "payload_too_large"]
    assert "public_max_body_bytes" in _error(answers[3])["message"] and "of 65536 bytes" in _error(answers[4])["message"]
    first = _headers(answers[0])
    assert first[b"www-authenticate"] == b"Bearer" and first[b"connection"] == b"close"
    assert first[b"x-content-type-options"] == b"nosniff" and first[b"x-frame-options"] == b"DENY"
    assert first[b"content-security-policy"].startswith(b"default-src 'self'")
    assert table.stats()["answered_early"] == 5


def test_the_protocol_answers_as_the_guard_would():
    """The same refused requests, the protocol without its head checks: the guard behind it gives the same."""
    requests = [_get("/api/v1/status"), _get("/api/v1/status", host=b"evil.example"),
                b"POST /api/v1/pairing/redeem HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\n"
                b"Content-Length: 5000\r\n\r\n"]
    early, called, _ = _serve(requests)
    assert called == []

    guard = RequestGuard(None, role_of=ROLE_OF, head=HEAD)
    for request, answer in zip(requests, early, strict=True):
        path = request.split(b" ")[1].decode()
        headers = dict((n.lower(), v.strip()) for n, _, v in (
            line.partition(b":") for line in request.split(b"\r\n\r\n")[0].split(b"\r\n")[1:]))
        refused = guard.head.refusal(path, headers, None)
        assert refused is not None and _error(answer) == json.loads(refused.body())["error"]
        assert answer.split(b"\r\n")[0].split(b" ")[1] == str(refused.status).encode()


def test_requests_the_head_checks_pass_reach_the_app():
    bearer = b"Authorization: Bearer " + TOKENS["detector"].encode()
    answers, called, table = _serve([
        _get("/api/v1/status", bearer),
        _get("/dashboard/"),  # a page: public
        b"POST /api/v1/pairing/redeem HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\n"
        b"Content-Length: 2\r\n\r\n{}",
        b"GET /api/v1/ws HTTP/1.1\r\nHost: localhost\r\nConnection: Upgrade\r\nUpgrade: websocket\r\n"
        b"Sec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\r\n",
    ], guard=True)
    assert called == ["/api/v1/status", "/dashboard/", "/api/v1/pairing/redeem", "/api/v1/ws"]
    assert all(a.startswith(b"HTTP/1.1 204") for a in answers[:3]) and answers[3].startswith(b"HTTP/1.1 403")
    assert table.stats()["answered_early"] == 0  # a WebSocket handshake is the guard's (and the app's) to check
