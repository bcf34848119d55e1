"""Who may talk to the viewer: refuse HTTP and WebSocket requests whose ``Host`` or ``Origin``
header is not the viewer's own address, unless the user opted in.

Why: viser 1.1.1 accepts a WebSocket from any origin, so any web page open in the user's
browser could connect to ``ws://127.0.0.1:8080`` and drive the controls, and a DNS-rebinding
page could reach it under its own host name. Browsers always send ``Origin`` on WebSocket
handshakes and cross-origin requests, and ``Host`` on every request, so checking both before
the handshake closes that door. Requests without an ``Origin`` (scripts, curl, plain page
loads) are checked on ``Host`` only.

How: viser builds its server with ``websockets.asyncio.server.serve(..., process_request=...)``
inside :class:`viser.ViserServer`'s constructor; :func:`guarded_server` wraps that call for the
duration of the constructor so that our check runs before viser's own request handler. This
relies on viser 1.1.1's internals; ``tests/viewer/test_guard.py`` fails if that changes.
"""

from __future__ import annotations

import contextlib
import ipaddress
from http import HTTPStatus

import websockets.asyncio.server as wss

__all__ = ["LOOPBACK_NAMES", "allowed_hosts", "guarded_server", "is_loopback"]

LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]", "::1")


def is_loopback(host: str) -> bool:
    """Whether ``host`` is a loopback address (what the viewer binds to by default)."""
    if host in ("localhost",):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def allowed_hosts(bind_host: str, port: int, extra: tuple[str, ...] = ()) -> set[str]:
    """The ``Host`` header values the viewer answers to: its loopback names (and the bind host,
    when it is not a wildcard) with the port, plus ``extra`` (``--allow-origin`` hosts)."""
    names = set(LOOPBACK_NAMES)
    if bind_host not in ("0.0.0.0", "::", ""):
        names.add(bind_host if ":" not in bind_host or bind_host.startswith("[") else f"[{bind_host}]")
    out = {f"{n}:{port}" for n in names}
    return out | set(extra)


def _check(request, local_port: int, bind_host: str, origins: tuple[str, ...], any_origin: bool) -> str | None:
    """Why ``request`` is refused, or None."""
    if any_origin:
        return None
    extra_hosts = tuple(o.split("://", 1)[-1] for o in origins)
    hosts = allowed_hosts(bind_host, local_port, extra_hosts)
    host = request.headers.get("Host")
    if host not in hosts:
        return f"Host {host!r} is not this viewer's address"
    origin = request.headers.get("Origin")
    if origin is not None and origin not in {f"http://{h}" for h in hosts} | set(origins):
        return f"Origin {origin!r} is not allowed (start the viewer with --allow-origin {origin} to allow it)"
    return None


@contextlib.contextmanager
def guarded_server(bind_host: str, origins: tuple[str, ...] = (), any_origin: bool = False):
    """Within this context, servers that viser starts refuse requests from other hosts and
    origins with 403 Forbidden (see the module docstring). Construct the ``viser.ViserServer``
    inside it."""
    real = wss.serve

    def serve(handler, *args, process_request=None, **kwargs):
        def check(connection, request):
            why = _check(request, connection.local_address[1], bind_host, origins, any_origin)
            if why is not None:
                print(f"hexkit viewer: refused a connection: {why}", flush=True)
                return connection.respond(HTTPStatus.FORBIDDEN, f"hexkit viewer: {why}\n")
            return process_request(connection, request) if process_request is not None else None

        return real(handler, *args, process_request=check, **kwargs)

    wss.serve = serve
    try:
        yield
    finally:
        wss.serve = real
