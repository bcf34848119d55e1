"""The options shared by the commands that run many cases (``--duration``, ``--workers``,
``--scheduler``, ``--connect-timeout``, ``--worker-timeout``, ``--no-progress``), their checks,
and the executor they open."""

from __future__ import annotations

import contextlib


def add_executor_options(p, duration_help: str | None = "run length of every case [s] (default: the scenario's)") -> None:
    """The shared options (``duration_help`` None: no ``--duration``)."""
    if duration_help is not None:
        p.add_argument("--duration", type=float, help=duration_help)
    p.add_argument("--workers", type=int, help="local worker processes (default: CPUs; 0: in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on the Dask cluster at ADDRESS (tcp://host:port)")
    p.add_argument("--connect-timeout", type=float, default=10.0, metavar="S",
                   help="seconds to wait for the Dask scheduler (default 10)")
    p.add_argument("--worker-timeout", type=float, default=60.0, metavar="S",
                   help="with --scheduler: stop when the cluster has had no worker for S seconds (default 60)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def check_executor_options(args) -> None:
    """Bad values exit 2 before any work starts."""
    from ..errors import ParameterError
    from ..validate import integer, limited, name, number

    if getattr(args, "duration", None) is not None:
        limited(args.duration, "--duration", "duration")
    if args.workers is not None:
        integer(args.workers, "--workers", minimum=0, maximum=1024)
    if args.scheduler is not None:
        name(args.scheduler, "--scheduler")
        number(args.connect_timeout, "--connect-timeout", minimum=0, maximum=3600, unit="s")
        number(args.worker_timeout, "--worker-timeout", minimum=0, maximum=86400, unit="s")
        if args.workers is not None:
            raise ParameterError("--workers", "does not apply with --scheduler (the cluster has its workers)")


def open_executor(args):
    """A context manager giving the Dask executor of ``--scheduler``, or None (local processes)."""
    if not args.scheduler:
        return contextlib.nullcontext()
    from ..studies.executors import dask_executor

    return dask_executor(args.scheduler, args.connect_timeout, args.worker_timeout)


def where(args) -> str:
    """Where the cases ran, for the closing line."""
    return (f"Dask scheduler {args.scheduler}" if args.scheduler else
            "in this process" if args.workers == 0 else "local processes")
