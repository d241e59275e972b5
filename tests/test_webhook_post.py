"""The webhook connection on real sockets: keep-alive, a connection the server closed while idle, long, chunked and
missing answers, Basic auth from the URL, HTTPS checked against a CA file."""

from __future__ import annotations

import base64
import socket
import ssl
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from alerts_receivers import light_config, webhook_target
from mqttbroker import certificates

from mobika_server.config import load_config
from mobika_server.errors import ConfigError
from mobika_server.integrations.webhooks.post import MAX_BODY, Connection, Endpoint, PostError, parse_endpoint

UA = "mobika-server/test"


def read_request(f) -> tuple[list[str], bytes]:
    """The request line and headers (lowercased names) and the body of one HTTP/1.1 request; ([], b"") at EOF."""
    lines = []
    while (line := f.readline()) not in (b"\r\n", b""):
        lines.append(line.decode("latin-1").rstrip("\r\n"))
    if not lines:
        return [], b""
    length = next((int(v) for k, _, v in (h.partition(":") for h in lines[1:]) if k.lower() == "content-length"), 0)
    return lines, f.read(length)


class Server:
    """A loopback TCP server running ``serve(conn, requests)`` per connection in a thread; ``requests`` collects
    each request's (connection number, header lines, body)."""

    def __init__(self, serve: Callable[..., None], tls: ssl.SSLContext | None = None) -> None:
        self.serve, self.tls = serve, tls
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.requests: list[tuple[int, list[str], bytes]] = []
        self.connections = 0

    def _accept(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.connections += 1
            if self.tls is not None:
                try:
                    conn = self.tls.wrap_socket(conn, server_side=True)
                except (ssl.SSLError, OSError):
                    conn.close()
                    continue
            threading.Thread(target=self._serve, args=(conn, self.connections), daemon=True).start()

    def _serve(self, conn: socket.socket, n: int) -> None:
        with conn, conn.makefile("rb") as f:
            self.serve(conn, f, n, self.requests)

    @contextmanager
    def running(self) -> Iterator[Server]:
        threading.Thread(target=self._accept, daemon=True).start()
        try:
            yield self
        finally:
            self.sock.close()


def answering(*responses: bytes, then_close: bool = False) -> Callable[..., None]:
    """Answer each request, on whichever connection, with the next of ``responses``; close a connection after
    each answer with ``then_close``, without saying so (a server's idle timeout)."""
    pending = iter(responses)

    def serve(conn, f, n, requests) -> None:
        while (lines_body := read_request(f))[0] and (response := next(pending, None)) is not None:
            requests.append((n, *lines_body))
            conn.sendall(response)
            if then_close:
                return
    return serve


OK = b"HTTP/1.1 200 OK\r\ncontent-length: 2\r\n\r\nok"


def connection(port: int, url_extra: str = "", timeout: float = 5.0, context=None, scheme="http") -> Connection:
    return Connection(parse_endpoint(f"{scheme}://{url_extra}127.0.0.1:{port}/hook?a=1"), timeout, UA, context)


def test_the_url_gives_host_port_target_and_basic_auth():
    e = parse_endpoint("http://st%40ff:p%3Ass@hooks.example.org/v1/alert?key=1#frag")
    assert e == Endpoint(False, "hooks.example.org", 80, "/v1/alert?key=1",
                         "Basic " + base64.b64encode(b"st@ff:p:ss").decode())
    assert parse_endpoint("HTTPS://[::1]:8443") == Endpoint(True, "::1", 8443, "/", None)
    assert parse_endpoint("http://h/alarm stufe/ä?q=a b&x=1").target == "/alarm%20stufe/%C3%A4?q=a%20b&x=1"
    for bad, says in (("ftp://x/y", "http:// or https://"), ("http://x:port/", "Port"), ("http:///path", "no host"),
                      ("http://x:0/", "port 0")):
        with pytest.raises(ValueError, match=says):
            parse_endpoint(bad)


def test_posts_share_one_kept_alive_connection_with_auth_and_user_agent():
    with Server(answering(OK, OK, OK)).running() as server:
        conn = connection(server.port, "staff:pw@")
        answers = [conn.post(b'{"n":%d}' % i, {"content-type": "application/json"}) for i in range(3)]
        conn.close()
    assert [(a.status, a.text) for a in answers] == [(200, "ok")] * 3
    assert server.connections == 1 and [n for n, _, _ in server.requests] == [1, 1, 1]
    lines, body = server.requests[2][1:]
    assert lines[0] == "POST /hook?a=1 HTTP/1.1" and body == b'{"n":2}'
    hdrs = {k.lower(): v.strip() for k, _, v in (h.partition(":") for h in lines[1:])}
    assert hdrs["authorization"] == "Basic " + base64.b64encode(b"staff:pw").decode()
    assert hdrs["user-agent"] == UA and hdrs["content-type"] == "application/json" and hdrs["content-length"] == "7"


def test_a_connection_the_server_closed_while_idle_is_opened_again_and_the_request_sent_once(tmp_path: Path):
    """Over plain HTTP and over TLS (where the second of http.client's two writes meets the closed connection)."""
    tls = ssl.create_default_context(ssl.Purpose.CLIENT_AUTH)
    ca = certificates(tmp_path)
    tls.load_cert_chain(tmp_path / "server.pem", tmp_path / "server.key")
    for server_tls, client_tls, scheme in ((None, None, "http"), (tls, ssl.create_default_context(cafile=ca), "https")):
        closed = threading.Event()
        inner = answering(OK, OK, then_close=True)

        def serve(conn, f, n, requests, inner=inner, closed=closed) -> None:
            inner(conn, f, n, requests)
            conn.close()
            closed.set()

        with Server(serve, server_tls).running() as server:
            conn = connection(server.port, context=client_tls, scheme=scheme)
            first = conn.post(b"1", {})
            assert closed.wait(5.0)
            second = conn.post(b"2", {})
            conn.close()
        assert first.status == second.status == 200, scheme
        assert server.connections == 2, scheme
        assert [(n, body) for n, _, body in server.requests] == [(1, b"1"), (2, b"2")], scheme


def test_odd_answers_an_interim_one_a_charset_that_is_no_text_encoding_and_a_close_from_another_thread():
    base64_body = b"HTTP/1.1 200 OK\r\ncontent-type: text/plain; charset=base64\r\ncontent-length: 3\r\n\r\nok!"
    early = b"HTTP/1.1 103 Early Hints\r\nlink: </x>\r\n\r\n" + OK
    with Server(answering(base64_body)).running() as server:
        answer = connection(server.port).post(b"1", {})
    assert (answer.status, answer.text) == (200, "ok!")
    with Server(answering(early, OK)).running() as server:
        conn = connection(server.port)
        with pytest.raises(PostError, match="interim answer 103"):
            conn.post(b"1", {})
        assert conn.post(b"2", {}).status == 200  # on a new connection
    assert [n for n, _, _ in server.requests] == [1, 2]

    waited = threading.Event()

    def slow(conn, f, n, requests) -> None:
        read_request(f)
        threading.Event().wait(5.0)
        waited.set()

    with Server(slow).running() as server:
        conn = connection(server.port, timeout=10.0)
        threading.Timer(0.3, conn.close).start()
        with pytest.raises(PostError):
            conn.post(b"x", {})
        assert not waited.is_set()  # the close woke the worker: it did not wait for the server's answer
        with pytest.raises(PostError, match="closed"):
            conn.post(b"x", {})


def test_a_long_answer_is_cut_and_its_connection_not_reused_and_a_chunked_one_is_decoded_by_its_charset():
    long_body = b"x" * (MAX_BODY + 5000)
    long = b"HTTP/1.1 503 Busy\r\ncontent-length: %d\r\nretry-after: 30\r\n\r\n" % len(long_body) + long_body
    chunked = (b"HTTP/1.1 200 OK\r\ntransfer-encoding: chunked\r\ncontent-type: text/plain; charset=latin-1\r\n\r\n"
               b"4\r\nGr\xfc\xdf\r\n2\r\ne!\r\n0\r\n\r\n")
    with Server(answering(long, chunked, chunked)).running() as server:
        conn = connection(server.port)
        cut = conn.post(b"1", {})
        decoded = conn.post(b"2", {})
        again = conn.post(b"3", {})
        conn.close()
    assert (cut.status, len(cut.text), cut.retry_after) == (503, MAX_BODY, "30")
    assert decoded.text == again.text == "Grüße!"
    assert [n for n, _, _ in server.requests] == [1, 2, 2]  # a fresh connection after the cut one, then kept


def test_no_answer_is_a_post_error_naming_why_and_a_first_request_is_not_sent_twice():
    def reset(conn, f, n, requests) -> None:
        lines, body = read_request(f)
        requests.append((n, lines, body))
        conn.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, b"\x01\x00\x00\x00\x00\x00\x00\x00")  # RST on close

    def silent(conn, f, n, requests) -> None:
        read_request(f)
        threading.Event().wait(3.0)

    refused = socket.create_server(("127.0.0.1", 0))
    port = refused.getsockname()[1]
    refused.close()
    with pytest.raises(PostError, match="ConnectionRefusedError"):
        connection(port).post(b"x", {})
    with Server(reset).running() as server:
        with pytest.raises(PostError, match="RemoteDisconnected|ConnectionResetError"):
            connection(server.port).post(b"x", {})
    assert len(server.requests) == 1
    with Server(silent).running() as server, pytest.raises(PostError, match="TimeoutError|timed out"):
        connection(server.port, timeout=0.5).post(b"x", {})
    with Server(answering(b"SMTP ready\r\n\r\n")).running() as server, pytest.raises(PostError, match="BadStatusLine"):
        connection(server.port).post(b"x", {})


def test_https_is_checked_against_the_ca_file_and_a_certificate_it_does_not_trust_is_refused(tmp_path: Path):
    ca = certificates(tmp_path)
    tls = ssl.create_default_context(ssl.Purpose.CLIENT_AUTH)
    tls.load_cert_chain(tmp_path / "server.pem", tmp_path / "server.key")
    with Server(answering(OK), tls).running() as server:
        trusted = connection(server.port, context=ssl.create_default_context(cafile=ca), scheme="https")
        assert trusted.post(b"x", {}).status == 200
        trusted.close()
        with pytest.raises(PostError, match="CERTIFICATE_VERIFY_FAILED"):
            connection(server.port, context=ssl.create_default_context(), scheme="https").post(b"x", {})
    assert len(server.requests) == 1


def test_a_ca_file_that_cannot_be_read_or_goes_with_plain_http_is_refused_naming_the_key(tmp_path: Path):
    (tmp_path / "not.pem").write_text("no certificate here\n", encoding="utf-8")
    for url, ca, says in (
        ("https://127.0.0.1:9/x", str(tmp_path / "missing.pem"), "not a readable PEM file"),
        ("https://127.0.0.1:9/x", str(tmp_path / "not.pem"), "not a readable PEM file"),
        ("http://127.0.0.1:9/x", str(certificates(tmp_path)), "ca_file needs an https:// url"),
    ):
        extra = '[alerts]\nladder = [{after = 0, targets = ["hook"]}]\n' + webhook_target("hook", url, ca_file=ca)
        with pytest.raises(ConfigError, match="alerts.targets.hook") as err:
            load_config(light_config(tmp_path, extra))
        assert says in str(err.value)
