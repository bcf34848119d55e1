"""Where study cases run: in this process, on a reused pool of local worker processes, or on a
Dask cluster; and the one loop that runs cases on any of them (:func:`outcomes`).

The simulation holds the GIL, so cases scale with processes, not threads. The local pool is
created on first use and reused by every later sweep or study of the process (a spawned worker
pays its imports and the URDF load once, a few seconds, and then only the runs); it grows on
demand up to its size, so a two-case study starts two workers, not one per CPU. Workers exit
with the process that started them (:func:`die_with_parent`). By default a
single case, or a plan smaller than :data:`SMALL_PLAN_STEPS` while no pool is warm, runs in this
process: starting workers would cost more than it saves.

A case names its model by :func:`model_spec`: None for the shipped URDF, or (URDF path,
gravity); each worker loads a model once and keeps it. A model changed in memory after loading
(e.g. :meth:`HexapodModel.with_platform_scale`) has no such name and runs in this process.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from typing import Callable, Iterator, NamedTuple

import numpy as np

from .. import _version
from .._lazy import optional
from ..errors import HexkitError
from ..model.loader import default_urdf_path, load
from ..validate import name, number

__all__ = ["InlineExecutor", "Job", "ReportingExecutor", "SchedulerError", "SchedulerLostError", "dask_executor",
           "die_with_parent", "local_executor", "model_spec", "outcomes", "run_case", "run_case_result", "shared_pool"]

IN_PROCESS = "in-process"  # model_spec of a model that cannot be reloaded from its URDF


class SchedulerError(HexkitError):
    """A Dask scheduler cannot be reached (address, timeout and the underlying error)."""


class SchedulerLostError(SchedulerError):
    """The Dask scheduler went away, or had no workers for too long, during a run (finished cases
    stay in the store; the same command resumes)."""

    exit_code = 1


class InlineExecutor(Executor):
    """Runs each submitted call at once, in this process, and returns its finished future."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:  # the caller reads it from the future, as from a worker's
            future.set_exception(exc)
        return future


class ReportingExecutor:
    """Forwards to ``inner`` (any concurrent.futures-style executor) and calls ``on_done()``
    when each submitted call finishes, successfully or not. Other attributes (e.g. a Dask
    executor's ``health``) are the inner executor's."""

    def __init__(self, inner, on_done: Callable[[], None]):
        self._inner, self._on_done = inner, on_done

    def submit(self, fn, /, *args, **kwargs):
        future = self._inner.submit(fn, *args, **kwargs)
        future.add_done_callback(lambda _future: self._on_done())
        return future

    def __getattr__(self, name: str):
        return getattr(self._inner, name)


# ----------------------------------------------------------------------------------- models

_MODELS: dict = {}


def _model(spec):
    """The model named by ``spec`` (see :func:`model_spec`), loaded once per process."""
    if spec not in _MODELS:
        _MODELS[spec] = load() if spec is None else load(spec[0], gravity=spec[1])
    return _MODELS[spec]


def model_spec(hexapod):
    """How a worker process gets ``hexapod``: None (the shipped URDF), (path, gravity), or
    :data:`IN_PROCESS` when the model differs from what its URDF loads to."""
    if hexapod is None:
        return None
    gravity = float(-hexapod.model.gravity.linear[2])
    spec = (str(hexapod.urdf_path), gravity)
    if os.path.realpath(spec[0]) == os.path.realpath(default_urdf_path()) and gravity == 9.81:
        spec = None
    fresh = _model(spec)
    if fresh is hexapod:
        return spec

    def params(h):
        return np.array([inertia.toDynamicParameters() for inertia in h.model.inertias])

    same = hexapod.model.nv == fresh.model.nv and np.array_equal(params(hexapod), params(fresh))
    return spec if same else IN_PROCESS


class Job(NamedTuple):
    """One case to run: the scenario, its run length [s], the hexkit version that planned it
    and the :func:`model_spec` of its model."""

    scenario: object
    duration: float
    version: str | None = None
    model: object = None


def _check_version(version: str | None) -> None:
    # The version read at call time: the running process's, whatever it was when this module loaded.
    if version is not None and version != _version.__version__:
        raise HexkitError(f"worker runs hexkit {_version.__version__}, the case was planned with hexkit {version}")


def run_case(scenario, duration: float, version: str | None = None, model=None) -> dict:
    """Run one case in this process; its :meth:`SimResult.summary`.

    Raises:
        HexkitError: this process runs another hexkit ``version`` than the one that planned the
            case (a cluster worker with a different install); its result would be mis-keyed.
    """
    _check_version(version)
    return scenario.simulation(_model(model)).run(duration).summary()


def run_case_result(scenario, duration: float, version: str | None = None, model=None):
    """Like :func:`run_case`, but the whole :class:`hexkit.sim.results.SimResult` (for figures)."""
    _check_version(version)
    return scenario.simulation(_model(model)).run(duration)


# ----------------------------------------------------------------------------------- executors

def die_with_parent() -> None:
    """Make this (worker) process exit when its parent dies, however the parent dies (SIGKILL
    included): Linux's PR_SET_PDEATHSIG, plus a thread that watches the parent pid elsewhere."""
    spawner = multiprocessing.parent_process()
    parent = spawner.pid if spawner is not None else os.getppid()
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the parent died before the call above
        os._exit(1)

    def watch():
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="hexkit-parent-watch", daemon=True).start()


def _init_worker() -> None:
    """Process-pool initializer: exit with the parent (no orphans when a sweep is killed), then
    load the shipped model once."""
    die_with_parent()
    _model(None)


def local_executor(workers: int | None = None, n_cases: int | None = None) -> ProcessPoolExecutor:
    """A new process pool of ``workers`` (default: CPUs, at most ``n_cases``); the caller shuts
    it down. "spawn" start method: forking a process that holds threads (tqdm, Dask) can deadlock."""
    n = workers or os.cpu_count() or 1
    if n_cases:
        n = min(n, n_cases)
    return ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_init_worker)


_POOL: dict = {}


def shared_pool(workers: int | None = None) -> ProcessPoolExecutor:
    """The process's reused pool of ``workers`` local processes (default: CPUs); a request for
    another size replaces it."""
    n = workers or os.cpu_count() or 1
    pool = _POOL.get("pool")
    if pool is None or _POOL["size"] != n or getattr(pool, "_broken", False):
        _drop_pool()
        _POOL.update(pool=local_executor(n), size=n)
    return _POOL["pool"]


def _drop_pool() -> None:
    pool = _POOL.pop("pool", None)
    if pool is not None:
        pool.shutdown(wait=False, cancel_futures=True)


class _DaskExecutor:
    """The Dask client's executor plus :meth:`health`, which the sweep calls while it waits."""

    def __init__(self, client, address: str, worker_timeout: float):
        self.client, self.address, self.worker_timeout = client, address, worker_timeout
        self._inner = client.get_executor()
        self._no_workers_since: float | None = None

    def submit(self, fn, *args, **kwargs):
        return self._inner.submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, cancel_futures: bool = False):
        self._inner.shutdown(wait=wait)

    def health(self) -> None:
        """Raise :class:`SchedulerLostError` when the scheduler is gone or has had no worker for
        ``worker_timeout`` seconds."""
        status = getattr(self.client, "status", "running")
        if status not in ("running", "connecting", "newly-created"):
            raise SchedulerLostError(f"lost the Dask scheduler at {self.address} (client {status})")
        try:
            n = len(self.client.scheduler_info().get("workers", {}))
        except Exception as exc:  # CommClosedError, OSError, ... from a scheduler that went away
            raise SchedulerLostError(f"lost the Dask scheduler at {self.address} ({type(exc).__name__}: {exc})") from None
        now = time.monotonic()
        if n:
            self._no_workers_since = None
        elif self._no_workers_since is None:
            self._no_workers_since = now
        elif now - self._no_workers_since > self.worker_timeout:
            raise SchedulerLostError(f"the Dask scheduler at {self.address} has had no workers for "
                                     f"{self.worker_timeout:g} s; stopping")


@contextlib.contextmanager
def dask_executor(address: str, timeout: float = 10.0, worker_timeout: float = 60.0) -> Iterator[Executor]:
    """A concurrent.futures executor on the Dask cluster at ``address``. Closes the client on exit.

    Workers need the same hexkit installed (a case run by another version fails rather than
    being stored under this version's key). Run workers with one thread each and scale with
    processes (``--nthreads 1 --nworkers N``).

    Args:
        timeout: Seconds to wait for the scheduler to answer.
        worker_timeout: Seconds a run may go without any worker (at the start: for the first
            worker to join) before it stops with :class:`SchedulerLostError`.

    Raises:
        SchedulerError: nothing answers at ``address`` within ``timeout`` [s], or the address is
            malformed. SchedulerLostError: (while running cases) the scheduler went away or had
            no workers for ``worker_timeout`` [s]. HexkitError: dask distributed not installed.
    """
    Client = optional("distributed", "--scheduler").Client

    name(address, "scheduler address")
    timeout = number(timeout, "timeout", minimum=0.0, maximum=3600.0, unit="s")
    worker_timeout = number(worker_timeout, "worker_timeout", minimum=0.0, maximum=86400.0, unit="s")
    try:
        client = Client(address, timeout=timeout)
    except Exception as exc:  # OSError, TimeoutError, ValueError for a malformed address, ...
        raise SchedulerError(f"cannot reach the Dask scheduler at {address!r} within {timeout:g} s "
                             f"({type(exc).__name__}: {exc})") from None
    try:
        try:
            client.wait_for_workers(1, timeout=worker_timeout)
        except Exception:  # TimeoutError (its type differs across distributed versions)
            raise SchedulerLostError(f"no worker joined the Dask scheduler at {address} within {worker_timeout:g} s; "
                                     "start workers (dask worker ADDRESS) or raise --worker-timeout") from None
        yield _DaskExecutor(client, address, worker_timeout)
    finally:
        try:
            client.close(timeout=2)
        except Exception:  # closing a client whose scheduler is gone may itself time out
            pass


# ----------------------------------------------------------------------------------- running


# A plan this small runs in this process by default when no pool is warm yet: starting a worker
# (imports, URDF, compiled-kernel cache) takes 1-3 s, about 50 000 plant steps of the compiled loop.
SMALL_PLAN_STEPS = 50_000


def _small(jobs: dict) -> bool:
    """One case, or a plan of fewer than :data:`SMALL_PLAN_STEPS` RK4 plant steps with no warm pool."""
    if len(jobs) <= 1:
        return True
    if _POOL.get("pool") is not None and not getattr(_POOL["pool"], "_broken", False):
        return False
    steps = sum(j.duration * j.scenario.rate_hz * j.scenario.plant_substeps for j in jobs.values())
    return steps < SMALL_PLAN_STEPS


def outcomes(jobs: dict, executor: Executor | None = None, workers: int | None = None, full: bool = False,
             hexapod=None) -> Iterator[tuple[object, object, Exception | None]]:
    """Run ``jobs`` (key -> :class:`Job`) and yield (key, summary or SimResult, None) or
    (key, None, the exception it raised) as each finishes. Stopping early (an exception in the caller, a lost
    cluster) cancels the cases not yet started.

    Args:
        executor: Any concurrent.futures executor (left open); a Dask one is health-checked.
        workers: Without ``executor``: 0 runs here; N uses :func:`shared_pool` of N processes;
            None uses the pool of one process per CPU, except for a plan that is too small to
            pay for starting it (:func:`_small`). A model only this process has runs here.
        full: Yield whole :class:`hexkit.sim.results.SimResult` objects instead of summaries.
        hexapod: The model object to use for cases run in this process.
    """
    fn = run_case_result if full else run_case
    here = executor is None and (workers == 0 or (workers is None and _small(jobs))
                                 or any(j.model == IN_PROCESS for j in jobs.values()))
    if here:
        for key, job in jobs.items():
            try:
                _check_version(job.version)
                h = hexapod if hexapod is not None else _model(job.model)
                sim = job.scenario.simulation(h).run(job.duration)
                yield key, (sim if full else sim.summary()), None
            except Exception as exc:  # reported per case, as from a worker
                yield key, None, exc
        return
    ex = executor if executor is not None else shared_pool(workers)
    health = getattr(ex, "health", None)  # a Dask executor: stop when the cluster is lost
    futures, clean = {}, False
    try:
        futures = {ex.submit(fn, *job): key for key, job in jobs.items()}
        pending = set(futures)
        while pending:
            done, pending = wait(pending, timeout=None if health is None else 1.0, return_when=FIRST_COMPLETED)
            if not done and health is not None:
                health()
            for fut in done:
                try:
                    value = fut.result()
                except Exception as exc:  # a worker's failure, reported per case
                    if health is not None:
                        health()  # a lost cluster is one error, not a failure per case
                    yield futures[fut], None, exc
                else:
                    yield futures[fut], value, None
        clean = True
    finally:
        if not clean:
            for fut in futures:
                fut.cancel()
            if executor is None:
                _drop_pool()  # its workers may still run cancelled-too-late cases
