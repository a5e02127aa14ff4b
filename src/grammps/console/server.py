"""The console's web server: one page and a JSON API over a :class:`LiveSource`.

The standard library's :class:`~http.server.ThreadingHTTPServer` (one thread per connection;
the page holds one for its event stream and opens short ones for commands) is all it needs: no
dependency, nothing to build. Every request is answered with JSON (or the page, or an event
stream); a bad one gets a 4xx JSON ``{"error": ...}``, never a traceback, and nothing a
client sends can stop the run.

Routes (``docs/console.md`` has the bodies):

* ``GET /`` the page; ``GET /api/state`` the latest snapshot; ``GET /api/map`` the known map;
* ``GET /api/events`` a Server-Sent Events stream: ``state`` (each snapshot), ``log`` (each of
  the run's events), ``end`` (the run is over);
* ``POST /api/amend`` ``{"mission": TEXT, "goals": [{"name", "position": [x, y]}]}``;
* ``POST /api/pause``, ``POST /api/resume``, ``POST /api/fail`` ``{"robot": NAME}``.

Beyond loopback the page is served only over HTTPS (:func:`serving_security`: a certificate
and key, wrapped with the standard library's :mod:`ssl`) and every request needs the login
token made at start (``Authorization: Bearer TOKEN``, or ``?token=TOKEN`` for the page and the
event stream); a request without it is answered 401 JSON. On loopback neither is needed unless
asked for.
"""

from __future__ import annotations

import errno
import hmac
import ipaddress
import json
import math
import secrets
import socket
import ssl
import sys
import threading
import time
from collections.abc import Callable, Mapping
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any
from urllib.parse import parse_qs

from grammps.console.source import CommandError, LiveSource, Point, encode
from grammps.errors import InputError

__all__ = [
    "MAX_BODY",
    "MAX_MISSION",
    "MAX_NEW_GOALS",
    "ConsoleServer",
    "is_loopback",
    "new_token",
    "parse_address",
    "read_goals",
    "serving_security",
    "tls_context",
]

#: the largest request body taken (bytes)
MAX_BODY = 1 << 20
#: the longest mission text an amendment may have (characters)
MAX_MISSION = 100_000
#: the most new goals one amendment may bring (each gets a path planner on the shared map)
MAX_NEW_GOALS = 100


def parse_address(text: str) -> tuple[str, int]:
    """``[HOST:]PORT`` -> ``(host, port)`` (host default ``127.0.0.1``; ``[::1]:8000`` for an
    IPv6 address; port 0 picks a free one).

    >>> parse_address("8000"), parse_address("0.0.0.0:0"), parse_address("[::1]:80")
    (('127.0.0.1', 8000), ('0.0.0.0', 0), ('::1', 80))

    Raises
    ------
    InputError
        Not that form, or a port outside 0..65535.
    """
    shown = text if len(text) <= 80 else text[:40] + "…" + text[-30:]
    where = f"--serve {shown!r}"
    host, sep, port = text.rpartition(":")
    if not sep:
        host = "127.0.0.1"
    elif host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    elif ":" in host:
        raise InputError(f"{where}: write an IPv6 host in brackets, as [::1]:8000")
    if sep and not host:
        raise InputError(f"{where}: the host before ':' is empty; give HOST:PORT or PORT")
    if not (port.isascii() and port.isdigit()):
        raise InputError(f"{where}: the port must be a number 0..65535 ([HOST:]PORT)")
    if int(port) > 65535:
        raise InputError(f"{where}: the port must be a number 0..65535, got {int(port)}")
    if len(host) > 253 or any(c.isspace() or c in "/?#@" for c in host) or "\0" in host:
        raise InputError(f"{where}: the host is not a host name or address")
    return host, int(port)


def is_loopback(host: str) -> bool:
    """Whether ``host`` is this machine only: a loopback address (``127.0.0.0/8``, ``::1``)
    or ``localhost``. Any other name, and the wildcard ``0.0.0.0``/``::``, is not.

    >>> is_loopback("127.0.0.1"), is_loopback("::1"), is_loopback("0.0.0.0"), is_loopback("a")
    (True, True, False, False)
    """
    if host.lower().rstrip(".") == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _resolves_to_loopback(host: str) -> bool:
    """Whether every address ``host`` names is a loopback one. A name that does not resolve
    counts as loopback here: listening there fails next, with its own message."""
    if is_loopback(host):
        return True
    try:
        ipaddress.ip_address(host)
    except ValueError:
        pass
    else:
        return False
    try:
        infos = socket.getaddrinfo(host, None, type=socket.SOCK_STREAM)
    except (OSError, UnicodeError):
        return True
    addrs = {str(i[4][0]) for i in infos}
    return bool(addrs) and all(is_loopback(a.split("%", 1)[0]) for a in addrs)


def new_token() -> str:
    """A fresh login token (256 random bits, URL-safe)."""
    return secrets.token_urlsafe(32)


def tls_context(
    certificate: str, key: str, *, where: str = "--tls-cert/--tls-key"
) -> ssl.SSLContext:
    """A server's TLS context from a PEM certificate (chain) and its key.

    Raises
    ------
    InputError
        A file is missing or unreadable, or the key does not match the certificate.
    """
    for p, what in ((certificate, "certificate"), (key, "key")):
        try:
            with open(p, "rb"):
                pass
        except OSError as exc:
            raise InputError(
                f"{where}: cannot read the {what} {p} ({exc.strerror or exc})"
            ) from None
    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
    ctx.minimum_version = ssl.TLSVersion.TLSv1_2
    encrypted: list[bool] = []

    def no_passphrase() -> bytes:
        # never OpenSSL's own prompt on the terminal: an encrypted key is bad input
        encrypted.append(True)
        return b""

    try:
        ctx.load_cert_chain(certificate, key, password=no_passphrase)
    except (ssl.SSLError, OSError) as exc:
        if encrypted:
            raise InputError(
                f"{where}: the key {key} is encrypted; give an unencrypted key (the console "
                "asks for no pass phrase)"
            ) from None
        raise InputError(
            f"{where}: {certificate} and {key} are not a PEM certificate and its key "
            f"({getattr(exc, 'reason', None) or exc})"
        ) from None
    return ctx


def serving_security(
    host: str,
    port: int,
    *,
    certificate: str | None = None,
    key: str | None = None,
    token: bool = False,
    hint: str = "--tls-cert FILE --tls-key FILE",
) -> tuple[ssl.SSLContext | None, str | None]:
    """The TLS context and login token for serving at ``host`` (checked before the run).

    A ``host`` that is not loopback (:func:`is_loopback`) needs a certificate and key: it is
    served over HTTPS with a login token. On loopback: HTTPS when a certificate is given, a
    token only when ``token`` asks for one.

    Returns
    -------
    (context or None, token or None)

    Raises
    ------
    InputError
        Beyond loopback without a certificate; a certificate without its key (or the reverse);
        files that cannot be used.
    """
    shown = f"[{host}]:{port}" if ":" in host else f"{host}:{port}"
    shown = shown if len(shown) <= 80 else shown[:40] + "…" + shown[-30:]
    if (certificate is None) != (key is None):
        raise InputError("--tls-cert and --tls-key go together: give both files")
    loopback = _resolves_to_loopback(host)
    if certificate is None or key is None:
        if not loopback:
            raise InputError(
                f"--serve {shown}: the console is served beyond loopback (127.0.0.1) only "
                f"over HTTPS with a login token; give {hint}, or serve on 127.0.0.1"
            )
        return None, (new_token() if token else None)
    ctx = tls_context(certificate, key)
    return ctx, (new_token() if token or not loopback else None)


def read_goals(data: object) -> dict[str, Point]:
    """The ``goals`` of an amend body: ``[{"name": str, "position": [x, y]}]`` -> name ->
    position (names and positions checked further by the mission planner).

    Raises
    ------
    InputError
        Not a list of such objects, a position that is not two finite numbers, a name twice,
        more than :data:`MAX_NEW_GOALS` goals.
    """
    if data is None:
        return {}
    if not isinstance(data, list):
        raise InputError("goals: must be a list of {name, position}")
    if len(data) > MAX_NEW_GOALS:
        raise InputError(
            f"goals: {len(data)} new goals; an amendment brings at most {MAX_NEW_GOALS}"
        )
    out: dict[str, Point] = {}
    for i, g in enumerate(data):
        if not isinstance(g, dict) or set(g) - {"name", "position"}:
            raise InputError(f"goals.{i}: must be an object {{name, position}}")
        name, pos = g.get("name"), g.get("position")
        if not isinstance(name, str) or not name:
            raise InputError(f"goals.{i}.name: must be a goal name (a string)")
        if (
            not isinstance(pos, list)
            or len(pos) != 2
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in pos)
            or not all(math.isfinite(v) for v in pos)
        ):
            raise InputError(f"goals.{i}.position: must be two finite numbers [x, y]")
        if name in out:
            raise InputError(f"goals.{i}.name: goal {name!r} is given twice")
        out[name] = (float(pos[0]), float(pos[1]))
    return out


class _Server(ThreadingHTTPServer):
    daemon_threads = True
    allow_reuse_address = False  # a port in use is an error, not shared

    def __init__(
        self,
        address: tuple[str, int],
        console: ConsoleServer,
        tls: ssl.SSLContext | None = None,
    ) -> None:
        if ":" in address[0]:
            self.address_family = socket.AF_INET6
        self.console = console
        super().__init__(address, _Handler)
        if tls is not None:
            # the handshake is made in the request's thread (_Handler.handle), so that a
            # slow or hostile client cannot hold up the accepting thread
            self.socket = tls.wrap_socket(
                self.socket, server_side=True, do_handshake_on_connect=False
            )

    def handle_error(self, request: Any, client_address: Any) -> None:
        """A client that goes away or fails the TLS handshake is no error of the console."""
        if isinstance(sys.exc_info()[1], OSError):
            return
        super().handle_error(request, client_address)


class ConsoleServer:
    """The console's HTTP server over ``source``, in a thread of its own.

    Parameters
    ----------
    source
        The mission.
    host, port
        Where to listen (port 0: a free one; :attr:`url` says which).
    tls
        Serve HTTPS with this context (:func:`serving_security`); required beyond loopback.
    token
        The login token every request must carry (``Authorization: Bearer TOKEN`` or
        ``?token=TOKEN``); required beyond loopback. It is never logged: only
        :attr:`login_url` holds it.

    Raises
    ------
    InputError
        The address cannot be used (port in use, unknown host, no permission), or it is not
        loopback and ``tls`` or ``token`` is missing.
    """

    def __init__(
        self,
        source: LiveSource,
        host: str = "127.0.0.1",
        port: int = 0,
        *,
        tls: ssl.SSLContext | None = None,
        token: str | None = None,
    ) -> None:
        self.source = source
        self.tls = tls is not None
        self._token = token.encode() if token else None
        try:
            self._httpd = _Server((host, port), self, tls)
        except OSError as exc:
            shown = f"[{host}]:{port}" if ":" in host else f"{host}:{port}"
            shown = shown if len(shown) <= 80 else shown[:40] + "…" + shown[-30:]
            if exc.errno == errno.EADDRINUSE:
                why = "the port is in use (choose another, or 0 for a free one)"
            elif exc.errno == errno.EACCES:
                why = "permission denied (ports below 1024 need privileges)"
            elif isinstance(exc, socket.gaierror):
                why = "unknown host"
            else:
                why = exc.strerror or str(exc)
            raise InputError(f"--serve {shown}: cannot listen there: {why}") from None
        bound = str(self._httpd.server_address[0]).split("%", 1)[0]
        if not is_loopback(bound) and (tls is None or not token):
            self._httpd.server_close()
            shown = f"[{host}]:{port}" if ":" in host else f"{host}:{port}"
            shown = shown if len(shown) <= 80 else shown[:40] + "…" + shown[-30:]
            raise InputError(
                f"--serve {shown}: the console is served beyond loopback (127.0.0.1) only "
                "over HTTPS with a login token"
            )
        self._thread: threading.Thread | None = None
        self._stopping = threading.Event()
        self._cpu_lock = threading.Lock()
        #: CPU seconds spent in the server's request threads
        self.cpu_seconds = 0.0
        self._page: bytes | None = None
        self._encoded: tuple[int, bytes] = (-1, b"")
        self._encoded_map: tuple[int, bytes] = (-2, b"")

    @property
    def address(self) -> tuple[str, int]:
        """``(host, port)`` it listens on."""
        host, port = self._httpd.server_address[:2]
        return str(host), int(port)

    @property
    def url(self) -> str:
        """The page's address (without the token)."""
        host, port = self.address
        scheme = "https" if self.tls else "http"
        return f"{scheme}://[{host}]:{port}/" if ":" in host else f"{scheme}://{host}:{port}/"

    @property
    def login_url(self) -> str:
        """The page's address with the login token (``?token=...``) when one is needed: the
        one line to print at start, and nowhere else."""
        if self._token is None:
            return self.url
        return f"{self.url}?token={self._token.decode()}"

    @property
    def needs_token(self) -> bool:
        """Whether requests must carry the login token."""
        return self._token is not None

    def authorized(self, header: str | None, query: str) -> bool:
        """Whether a request carries the token: ``Authorization: Bearer TOKEN`` or the query
        parameter ``token`` (compared in constant time)."""
        if self._token is None:
            return True
        given: list[str] = []
        if header:
            scheme, _, value = header.strip().partition(" ")
            if scheme.lower() == "bearer":
                given.append(value.strip())
        given += parse_qs(query, keep_blank_values=True).get("token", [])
        ok = False
        for g in given[:4]:
            try:
                ok |= hmac.compare_digest(g.encode(), self._token)
            except UnicodeEncodeError:
                continue
        return ok

    def start(self) -> None:
        """Serve in a background thread."""
        self._thread = threading.Thread(
            target=self._httpd.serve_forever,
            kwargs={"poll_interval": 0.2},
            daemon=True,
            name="grammps-console",
        )
        self._thread.start()

    def stop(self) -> None:
        """Stop serving (event streams end) and close the socket."""
        self._stopping.set()
        if self._thread is not None:  # shutdown() waits for a serve_forever that runs
            self._httpd.shutdown()
            self._thread.join(timeout=5)
        self._httpd.server_close()

    @property
    def stopping(self) -> bool:
        """Whether :meth:`stop` was called."""
        return self._stopping.is_set()

    # -- cached bodies (any request thread) ------------------------------------------------

    def page(self) -> bytes:
        """The HTML page (read once from the package)."""
        if self._page is None:
            self._page = resources.files("grammps.console").joinpath("page.html").read_bytes()
        return self._page

    def state_body(self) -> bytes:
        """The latest snapshot as JSON, encoded once per version."""
        snap = self.source.snapshot()
        version = int(snap.get("version", 0))
        cached = self._encoded
        if cached[0] != version:
            cached = (version, encode(snap).encode())
            self._encoded = cached
        return cached[1]

    def map_body(self) -> bytes:
        """The known map as JSON, encoded once per version."""
        m = self.source.known_map()
        version = int(m.get("version", -1))
        cached = self._encoded_map
        if cached[0] != version:
            cached = (version, encode(m).encode())
            self._encoded_map = cached
        return cached[1]

    def add_cpu(self, seconds: float) -> None:
        """Count ``seconds`` of a request thread's CPU."""
        with self._cpu_lock:
            self.cpu_seconds += seconds


class _Handler(BaseHTTPRequestHandler):
    server: _Server
    protocol_version = "HTTP/1.1"
    default_request_version = "HTTP/1.0"  # a request line too bad to say: answer with headers
    server_version = "grammps-console"
    timeout = 60.0  # a client that sends nothing (or reads nothing) for a minute is dropped

    def send_error(self, code: int, message: str | None = None, explain: str | None = None) -> None:
        """The standard library's errors (a bad request line, a method it has no ``do_``
        for, a line too long) as JSON, like the console's own."""
        self.close_connection = True
        text = message or self.responses.get(code, ("error",))[0]
        body = json.dumps({"error": f"{code} {text}"}).encode()
        self.send_response(code, message)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Connection", "close")
        self.end_headers()
        if self.command != "HEAD" and code >= 200 and code not in (204, 304):
            self.wfile.write(body)

    def log_message(self, format: str, *args: Any) -> None:
        """Quiet: the run's progress bar owns stderr."""

    def handle(self) -> None:
        c0 = time.thread_time()
        try:
            if isinstance(self.connection, ssl.SSLSocket):
                self.connection.do_handshake()  # under the handler's time-out
            super().handle()
        except (ConnectionError, TimeoutError, ssl.SSLError):
            pass  # the client went away, or is no TLS client; nothing to answer
        finally:
            self.server.console.add_cpu(time.thread_time() - c0)

    # -- replies ---------------------------------------------------------------------------

    def _send(self, status: int, body: bytes, ctype: str = "application/json") -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("Referrer-Policy", "no-referrer")
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, status: int, data: Mapping[str, Any]) -> None:
        self._send(status, encode(data).encode())

    def _error(self, status: int, message: str) -> None:
        self._json(status, {"error": message})

    def _unauthorized(self) -> None:
        body = encode(
            {
                "error": "401 this console needs its login token: open the address with "
                "?token=... printed when it started, or send Authorization: Bearer TOKEN"
            }
        ).encode()
        self.close_connection = True
        self.send_response(401)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body)))
        self.send_header("WWW-Authenticate", 'Bearer realm="grammps-console"')
        self.send_header("Cache-Control", "no-store")
        self.send_header("Connection", "close")
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    # -- GET -------------------------------------------------------------------------------

    def do_GET(self) -> None:
        self._guarded(self._get)

    def do_POST(self) -> None:
        self._guarded(self._post)

    def do_HEAD(self) -> None:
        self._guarded(self._get)

    def _guarded(self, act: Callable[[], None]) -> None:
        """Run ``act`` if the request carries the login token (else 401); an error nobody
        foresaw is a 500 JSON answer, not a traceback."""
        try:
            query = self.path.partition("?")[2]
            if not self.server.console.authorized(self.headers.get("Authorization"), query):
                self._unauthorized()
                return
            act()
        except (ConnectionError, TimeoutError):
            raise  # the client went away (handle() ends quietly)
        except Exception as exc:
            self.close_connection = True
            self._error(500, f"internal error: {type(exc).__name__}: {exc}")

    def _get(self) -> None:
        console = self.server.console
        path = self.path.split("?", 1)[0]
        if path in ("/", "/index.html"):
            self._send(200, console.page(), "text/html; charset=utf-8")
        elif path == "/api/state":
            self._send(200, console.state_body())
        elif path == "/api/map":
            self._send(200, console.map_body())
        elif path == "/api/events":
            self._stream()
        elif path in ("/api/amend", "/api/pause", "/api/resume", "/api/fail"):
            self._error(405, f"{path} takes POST")
        else:
            self._error(404, f"no such page or API: {path}")

    def _stream(self) -> None:
        """Server-Sent Events: each snapshot (``state``), each event (``log``), then ``end``."""
        console, source = self.server.console, self.server.console.source
        self.send_response(200)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.send_header("Connection", "close")
        self.end_headers()
        self.close_connection = True
        if self.command == "HEAD":
            return
        version, cursor = -1, 0
        last = self.headers.get("Last-Event-ID")
        if last and last.isdigit():
            cursor = int(last)
        while not console.stopping:
            version = source.wait(version, timeout=1.0)
            finished = source.finished
            cursor, events = source.events(cursor)
            out = [f"event: log\ndata: {e}\n\n" for e in events]
            if events:
                out.append(f"id: {cursor}\n\n")
            out.append("event: state\ndata: ")
            chunk = "".join(out).encode() + console.state_body() + b"\n\n"
            if finished:
                chunk += b"event: end\ndata: {}\n\n"
            self.wfile.write(chunk)
            self.wfile.flush()
            if finished:
                return

    # -- POST ------------------------------------------------------------------------------

    def _body(self) -> dict[str, Any] | None:
        """The JSON object of the request (an error is answered and None returned)."""
        length = self.headers.get("Content-Length")
        if self.headers.get("Transfer-Encoding"):
            self.close_connection = True  # the body's bytes are not read: do not reuse
            self._error(411, "send the body with a Content-Length")
            return None
        if length is None or not (length.isascii() and length.isdigit()):
            if length is None:
                return {}
            self.close_connection = True
            self._error(400, "Content-Length must be a number")
            return None
        n = int(length)
        if n > MAX_BODY:
            self._error(413, f"the body is larger than {MAX_BODY} bytes")
            self.close_connection = True
            return None
        raw = self.rfile.read(n) if n else b""
        if not raw.strip():
            return {}
        try:
            data = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            self._error(400, f"the body is not JSON: {exc}")
            return None
        except RecursionError:
            self._error(400, "the body is not JSON this console takes: nested too deeply")
            return None
        if not isinstance(data, dict):
            self._error(400, "the body must be a JSON object")
            return None
        return data

    def _post(self) -> None:
        path = self.path.split("?", 1)[0]
        routes = {
            "/api/amend": self._amend,
            "/api/pause": self._pause,
            "/api/resume": self._resume,
            "/api/fail": self._fail,
        }
        act = routes.get(path)
        if act is None:
            self._error(404, f"no such API: POST {path}")
            return
        body = self._body()
        if body is None:
            return
        try:
            status, reply = act(body)
        except InputError as exc:
            self._error(400, str(exc))
        except CommandError as exc:
            self._error(exc.status, str(exc))
        else:
            self._json(status, reply)

    def do_PUT(self) -> None:
        self._guarded(lambda: self._error(405, "the console takes GET and POST"))

    do_DELETE = do_PATCH = do_PUT

    def _amend(self, body: Mapping[str, Any]) -> tuple[int, Mapping[str, Any]]:
        if set(body) - {"mission", "goals"}:
            extra = ", ".join(sorted(set(body) - {"mission", "goals"}))
            raise InputError(f"unknown fields: {extra} (give mission and goals)")
        mission = body.get("mission")
        if not isinstance(mission, str):
            raise InputError("mission: give the new mission as text")
        if len(mission) > MAX_MISSION:
            raise InputError(
                f"mission: {len(mission):,} characters; an amendment has at most {MAX_MISSION:,}"
            )
        goals = read_goals(body.get("goals"))
        return 200, self.server.console.source.amend(mission, goals)

    def _pause(self, body: Mapping[str, Any]) -> tuple[int, Mapping[str, Any]]:
        self.server.console.source.pause()
        return 200, {"paused": True}

    def _resume(self, body: Mapping[str, Any]) -> tuple[int, Mapping[str, Any]]:
        self.server.console.source.resume()
        return 200, {"paused": False}

    def _fail(self, body: Mapping[str, Any]) -> tuple[int, Mapping[str, Any]]:
        robot = body.get("robot")
        if not isinstance(robot, str):
            raise InputError("robot: give the name of the robot to fail")
        self.server.console.source.fail(robot)
        return 200, {"robot": robot, "state": "failed"}
