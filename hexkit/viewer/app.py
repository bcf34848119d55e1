"""The viewer application behind ``hexkit view`` and ``apps/viewer.py``: options, server start-up
and the run loop.

viser 1.1.1 facts it relies on (DESIGN.md section 6): the default host is 0.0.0.0, so loopback is
passed explicitly; a busy port is silently replaced by the next free one, so the URL printed is
built from ``server.get_port()``; an address that cannot be bound makes the server retry
forever, so the host is checked with a plain socket first. Heavy imports (viser) happen in
:func:`serve`, so building the ``hexkit`` parser stays fast.
"""

from __future__ import annotations

import argparse
import math
import signal
import socket
import sys
import threading

from .._lazy import optional
from ..errors import HexkitError, ParameterError

__all__ = ["add_arguments", "main", "serve"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The viewer's command-line options (shared by ``hexkit view`` and ``apps/viewer.py``)."""
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1; 0.0.0.0 for all)")
    p.add_argument("--port", type=int, default=8080,
                   help="port (default 8080; the next free one if busy, 0 for any); the real URL is printed")
    p.add_argument("--urdf", metavar="FILE", help="hexapod URDF with <loop_joint> closures (default: the SRS)")
    p.add_argument("--scenario", default="paper-nominal", help="initial scenario (see 'hexkit scenarios')")
    p.add_argument("--replay", metavar="FILE.npz", help="replay a saved result instead of simulating live")
    p.add_argument("--paused", action="store_true", help="start paused")
    p.add_argument("--save-dir", metavar="DIR",
                   help="directory for the 'Save run' button's .npz files (default: a new temporary directory)")
    p.add_argument("--display-hz", type=float, default=30.0, metavar="HZ",
                   help="scene refresh rate (default 30; lower it for slow software-WebGL browsers)")
    p.add_argument("--allow-origin", action="append", default=[], metavar="ORIGIN",
                   help="also accept connections from this browser origin (e.g. http://myhost:8080); by default "
                        "only the viewer's own address is accepted, so other web pages cannot drive it")
    p.add_argument("--max-seconds", type=float, metavar="S",
                   help="exit by itself after S seconds of wall time (CI, scripts)")


def _check_host(host: str) -> None:
    try:
        infos = socket.getaddrinfo(host, None, type=socket.SOCK_STREAM)
    except socket.gaierror as exc:
        raise ParameterError("--host", f"cannot resolve {host!r}: {exc}") from None
    family, _, _, _, address = infos[0]
    with socket.socket(family, socket.SOCK_STREAM) as s:
        try:
            s.bind((address[0], 0))
        except OSError as exc:
            raise ParameterError("--host", f"cannot listen on {host!r}: {exc}") from None


def _check_args(args) -> None:
    if not 0 <= args.port <= 65535:
        raise ParameterError("--port", f"must be in 0-65535, got {args.port}")
    if not (math.isfinite(args.display_hz) and 1.0 <= args.display_hz <= 60.0):
        raise ParameterError("--display-hz", f"must be in [1, 60], got {args.display_hz}")
    if args.max_seconds is not None and not (math.isfinite(args.max_seconds) and args.max_seconds > 0):
        raise ParameterError("--max-seconds", f"must be a finite number > 0, got {args.max_seconds}")
    if getattr(args, "save_dir", None) is not None:
        from pathlib import Path

        d = Path(args.save_dir)
        try:
            d.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ParameterError("--save-dir", f"cannot create {d}: {exc}") from None
        if not d.is_dir():
            raise ParameterError("--save-dir", f"{d} is not a directory")
    for origin in getattr(args, "allow_origin", []) or []:
        if not (isinstance(origin, str) and origin.startswith(("http://", "https://")) and len(origin) > 8):
            raise ParameterError("--allow-origin", f"must be an origin such as http://host:8080, got {origin!r}")
    _check_host(args.host)


def serve(args, ready: threading.Event | None = None, stop: threading.Event | None = None) -> int:
    """Load the model, start the server and the viewer, print the URL and run until
    ``--max-seconds`` elapse, ``stop`` is set, Ctrl-C or SIGTERM (which prints a line and
    returns 0 after a clean shutdown; handled when called from the main thread).

    Args:
        args: Parsed options of :func:`add_arguments`.
        ready: Set once the URL is printed (for callers running this in a thread).
        stop: Set it to make the viewer exit.

    Raises:
        HexkitError: bad options, URDF or result file (nothing is served).
    """
    from ..model.loader import load
    from ..sim.scenarios import get_scenario
    from .visuals import load_visuals

    _check_args(args)
    hexapod = load(args.urdf)
    visuals = load_visuals(hexapod)
    result = None
    if args.replay:
        from ..sim.results import SimResult
        from .replay import check_result

        result = SimResult.load(args.replay)
        check_result(result)  # before any server starts
    else:
        get_scenario(args.scenario)

    viser = optional("viser", "the viewer")

    from .guard import guarded_server, is_loopback
    from .live import LiveViewer
    from .replay import ReplayViewer
    from .state import RunnerSettings

    if not is_loopback(args.host):
        print(f"hexkit viewer: warning: listening on {args.host}, reachable from other machines on the network; "
              "it has no authentication (use the default 127.0.0.1 unless you need this)", flush=True)
    with guarded_server(args.host, tuple(getattr(args, "allow_origin", []) or ())):
        server = viser.ViserServer(host=args.host, port=args.port, verbose=False)
    viewer = None
    stop = stop or threading.Event()
    previous = None
    if threading.current_thread() is threading.main_thread():
        def on_sigterm(signum, frame):
            print("hexkit viewer: SIGTERM received, stopping", flush=True)
            stop.set()

        previous = signal.signal(signal.SIGTERM, on_sigterm)
    try:
        if result is not None:
            viewer = ReplayViewer(server, hexapod, result, visuals, start_paused=args.paused,
                                  display_hz=args.display_hz)
        else:
            viewer = LiveViewer(server, hexapod, RunnerSettings(scenario=args.scenario), visuals,
                                start_paused=args.paused, display_hz=args.display_hz,
                                save_dir=getattr(args, "save_dir", None))
        viewer.start()
        port = server.get_port()
        busy = f" (port {args.port} was busy)" if args.port not in (0, port) else ""
        what = f"replay of {args.replay}" if result is not None else f"live, scenario {args.scenario}"
        print(f"hexkit viewer ({what}): http://{args.host}:{port}{busy}", flush=True)
        if ready is not None:
            ready.set()
        stop.wait(args.max_seconds)  # None: until Ctrl-C or SIGTERM
    finally:
        if viewer is not None:
            viewer.stop()
        server.stop()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    return 0


def main(argv: list[str] | None = None) -> int:
    """``apps/viewer.py`` entry point: parse ``argv`` and :func:`serve`; exit 0, or 2 on bad
    input (one line on stderr), 130 on Ctrl-C."""
    parser = argparse.ArgumentParser(prog="viewer", description="hexkit live browser viewer (viser)")
    add_arguments(parser)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        return serve(args)
    except HexkitError as exc:
        print(f"viewer: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
