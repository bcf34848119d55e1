"""The viewer refuses requests from other origins and hosts (DNS rebinding, other web pages),
accepts its own page and opted-in origins, and warns when it listens beyond loopback."""

from __future__ import annotations

import argparse
import http.client
import threading

import pytest

from hexkit.cli import main as cli_main
from hexkit.viewer.app import add_arguments, serve
from hexkit.viewer.guard import allowed_hosts, is_loopback


@pytest.fixture(scope="module")
def viewer():
    """A live viewer on a free loopback port, opted in to one extra origin; yields its port."""
    p = argparse.ArgumentParser()
    add_arguments(p)
    args = p.parse_args(["--port", "0", "--paused", "--allow-origin", "http://trusted.example:9000"])
    ready, stop = threading.Event(), threading.Event()
    port = {}

    import hexkit.viewer.app as app

    real_print = print

    def capture(*a, **k):
        text = " ".join(str(x) for x in a)
        if text.startswith("hexkit viewer ("):
            port["p"] = int(text.rsplit(":", 1)[1].split()[0])
        real_print(*a, **k)

    app.print = capture  # the module's print (the URL line)
    t = threading.Thread(target=serve, args=(args, ready, stop), daemon=True)
    t.start()
    try:
        assert ready.wait(60)
        yield port["p"]
    finally:
        stop.set()
        t.join(20)
        del app.print


def _get(port: int, headers: dict) -> int:
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    c.request("GET", "/", headers=headers)
    status = c.getresponse().status
    c.close()
    return status


def _ws(port: int, origin: str | None, host: str | None = None):
    """Open a viser WebSocket with the given Origin (and Host); returns the open connection or
    raises websockets' InvalidStatus."""
    import viser
    from websockets.sync.client import connect

    headers = {} if host is None else {"Host": host}
    return connect(f"ws://127.0.0.1:{port}", origin=origin, additional_headers=headers,
                   subprotocols=[f"viser-v{viser.__version__}"], open_timeout=10)


def test_own_page_and_opted_in_origin_are_accepted(viewer):
    """The page itself (Host 127.0.0.1:port or localhost:port, no Origin) loads, and WebSockets
    from the viewer's own origin and from the opted-in origin open."""
    assert _get(viewer, {}) == 200
    assert _get(viewer, {"Host": f"localhost:{viewer}"}) == 200
    for origin in (f"http://127.0.0.1:{viewer}", f"http://localhost:{viewer}", "http://trusted.example:9000"):
        with _ws(viewer, origin) as ws:
            assert ws.protocol.state.name == "OPEN"


def test_other_origins_and_rebinding_hosts_are_refused(viewer):
    """A WebSocket from another web page's origin, and any request whose Host is another name
    (what a DNS-rebinding page sends), get 403 before the handshake."""
    from websockets.exceptions import InvalidStatus

    for origin in ("http://evil.example", f"http://127.0.0.1:{viewer + 1}", "null"):
        with pytest.raises(InvalidStatus) as exc:
            _ws(viewer, origin)
        assert exc.value.response.status_code == 403
    assert _get(viewer, {"Host": f"evil.example:{viewer}"}) == 403
    with pytest.raises(InvalidStatus):
        _ws(viewer, None, host=f"rebind.example:{viewer}")


def test_allowed_hosts_and_loopback():
    """Host names the guard accepts, and what counts as loopback."""
    assert allowed_hosts("127.0.0.1", 8080) >= {"127.0.0.1:8080", "localhost:8080", "[::1]:8080"}
    assert "10.0.0.5:8080" in allowed_hosts("10.0.0.5", 8080) and "0.0.0.0:8080" not in allowed_hosts("0.0.0.0", 8080)
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.2")


def test_non_loopback_host_warns(capsys):
    """Listening on all interfaces prints a warning (the viewer has no authentication)."""
    assert cli_main(["view", "--host", "0.0.0.0", "--port", "0", "--paused", "--max-seconds", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "warning: listening on 0.0.0.0" in out


def test_bad_allow_origin_exits_2(capsys):
    assert cli_main(["view", "--allow-origin", "evil", "--max-seconds", "0.2"]) == 2
    assert "--allow-origin" in capsys.readouterr().err
