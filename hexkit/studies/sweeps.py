"""The sweep engine: every sweep and study of hexkit runs a plan of cases on one executor layer.

- A plan (:mod:`hexkit.studies.plan`): one scenario along an axis (:func:`plan_sweep`, ``hexkit
  sweep``, the rate study) or a list of named scenarios (:func:`plan_scenarios`: the error
  budget, the synchronisation, actuator and margin studies, ``hexkit paper``, certification).
- An executor (:mod:`hexkit.studies.executors`): in this process (``workers=0``), a reused pool of local
  processes (the default), or any concurrent.futures executor, e.g. a Dask cluster's
  (:func:`dask_executor`).
- A store (:mod:`hexkit.studies.store`, with ``out``): each finished case is written at once,
  atomically, to ``<out>/cases/<key>.json``, so an interrupted sweep keeps what it computed and
  a restart computes only the missing cases. Two sweeps on one store share it: a case claimed
  by one is waited for, not recomputed, by the other; bad case files are moved aside and
  recomputed.
- The result: :class:`SweepResult` (rows, JSON); its table is :func:`hexkit.report.tables.sweep_table`, its figure
  is :func:`hexkit.report.figures.plot_sweep`.

:func:`run_plan` runs a plan and returns summaries (stored when ``out`` is given);
:func:`map_scenarios` runs named scenarios and returns summaries or whole results in order.

Default executor: local processes, one per CPU, in a pool reused by the process's later calls
(:func:`hexkit.studies.executors.shared_pool`). Cases are whole closed-loop runs that share nothing, so
they scale with processes; stepping them in lockstep in one process (batched) could not use the
second core. Measured on the 2-core development machine, 8 paper-setpoint cases of 10 s on the
compiled loop, quiet (load average 0.3): 3.07 s in this process, 2.92 s on 1 warm worker, 1.88 s
on 2 warm workers (1.6x), 2.45 s on 2 workers started for the call; 4 cases of 2 s: 0.31 s here,
0.16 s on 2 warm workers, 1.08 s on 2 cold ones. With other jobs loading it (load 4-7) the
2-worker gain fell to 1.0-1.4x. Starting a worker (imports, URDF, compiled-kernel cache) costs
1-3 s, so the pool is kept, each worker loads a model once, and a plan too small to pay for it
runs in this process (:data:`hexkit.studies.executors.SMALL_PLAN_STEPS`). The per-case cost of a warm
worker over a run in this process was below the noise (under 20 ms). ``benchmarks/bench_sweep.py``
times a sweep on each executor.
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from tqdm import tqdm

from .._version import __version__
from ..errors import HexkitError, ParameterError
from .executors import Job, model_spec, outcomes
from .plan import SweepPlan, plan_sweep
from .store import ResultStore

__all__ = ["SweepResult", "map_scenarios", "run_plan", "run_sweep"]

_CLAIM_POLL_S = 0.5  # how often a sweep looks for cases another sweep on the store is computing [s]


@dataclass
class SweepResult:
    """Outcome of :func:`hexkit.studies.sweeps.run_plan` (and :func:`hexkit.studies.sweeps.run_sweep`).

    Attributes:
        scenario, axis, unit, duration, seed, version: What was swept (a plan of named
            scenarios has axis "" and ``scenario`` "").
        values: Axis values in the order given (scenario names in a plan of named scenarios).
        records: Stored record per value (None where the case failed), same order.
        computed, reused: Keys computed in this call / taken from the store.
        failed: value -> error message of cases that raised (not stored; a restart retries them).
        directory: Where the case files live (None: not stored).
        wall_time: Seconds this call took [s].
        problems: Bad case files found, moved aside and recomputed (one line each).
    """

    scenario: str
    axis: str
    unit: str
    duration: float | None
    seed: int
    version: str
    values: list
    records: list[dict | None]
    computed: list[str]
    reused: list[str]
    failed: dict
    directory: Path | None
    wall_time: float = 0.0
    problems: list[str] = dataclasses.field(default_factory=list)

    def closing_lines(self, where: str) -> list[str]:
        """What a sweep says when it ends: counts (``where`` the cases ran), bad case files,
        failed cases."""
        lines = [f"{len(self.computed)} computed ({where}), {len(self.reused)} reused, {len(self.failed)} failed; "
                 f"cases in {self.directory}"]
        lines += [f"hexkit sweep: warning: {problem}" for problem in self.problems]
        lines += [f"hexkit sweep: case {self.axis} = {value:g} failed: {message}" for value, message in self.failed.items()]
        return lines

    def rows(self) -> list[dict]:
        """One flat row per value: value, key, status ("ok", "diverged", "failed") and the
        simulation summary's numbers (SI units in key names)."""
        out = []
        for v, rec in zip(self.values, self.records):
            if rec is None:
                out.append({"value": v, "status": "failed", "message": self.failed.get(v, "")})
                continue
            s = rec["summary"]
            out.append({"value": v, "key": rec["key"], "status": "diverged" if s["diverged"] else "ok",
                        "source": "computed" if rec["key"] in self.computed else "reused",
                        **{k: s[k] for k in s if k != "scenario"}})
        return out

    def to_json(self) -> dict:
        return {"scenario": self.scenario, "axis": self.axis, "unit": self.unit, "duration_s": self.duration,
                "seed": self.seed, "hexkit_version": self.version, "n_cases": len(self.values),
                "n_computed": len(self.computed), "n_reused": len(self.reused), "n_failed": len(self.failed),
                "wall_time_s": self.wall_time, "store_problems": list(self.problems), "cases": self.rows()}


def _check_workers(workers) -> None:
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 0):
        raise ParameterError("workers", f"must be an int >= 0, got {workers!r}")


def _bar(total: int, label: str | None, unit: str):
    if not (label and total):
        return None

    return tqdm(total=total, desc=label, unit=unit, disable=None)


def run_plan(plan: SweepPlan, out: str | Path | None = None, executor: Executor | None = None,
             workers: int | None = None, progress: bool = False, on_result: Callable[[dict], None] | None = None,
             hexapod=None) -> SweepResult:
    """Run a plan, reusing stored cases and storing each new one as it finishes.

    Args:
        plan: From :func:`plan_sweep` or :func:`plan_scenarios`.
        out: Output directory; case files go to ``out/cases`` (None: nothing is stored).
        executor: Any concurrent.futures executor (e.g. from :func:`dask_executor`); left open.
        workers: Without ``executor``: local worker processes (None: CPUs), 0 runs in-process.
        progress: tqdm bar over cases.
        on_result: Called with each new record (in the calling process); an exception from it
            stops the run (pending cases are cancelled; stored ones stay).
        hexapod: The model (None: the shipped SRS URDF; see :func:`hexkit.studies.executors.model_spec`).

    Returns:
        A :class:`SweepResult`; failed cases are listed, not raised.
    """
    _check_workers(workers)
    store = ResultStore(Path(out) / "cases") if out is not None else None
    labels = [c.value if plan.axis is not None else c.scenario for c in plan.cases]
    records: list[dict | None] = [store.load(c) if store else None for c in plan.cases]
    reused = [r["key"] for r in records if r is not None]
    todo = [i for i, r in enumerate(records) if r is None]
    computed, failed = [], {}
    spec = model_spec(hexapod)
    start = time.perf_counter()
    name = plan.base.name if plan.base is not None else "plan"
    bar = _bar(len(todo) if progress else 0, f"{name} {plan.axis.name if plan.axis else ''}".strip(), "case")

    def run(indices):
        jobs = {i: Job(plan.scenarios[i], plan.cases[i].duration, plan.cases[i].version, spec) for i in indices}
        with contextlib.closing(outcomes(jobs, executor, workers, hexapod=hexapod)) as done:
            for i, summary, error in done:
                case = plan.cases[i]
                if error is not None:
                    failed[labels[i]] = f"{type(error).__name__}: {error}"
                    if store:
                        store.release(case)  # another sweep (or a re-run) may retry it
                else:
                    records[i] = store.save(case, summary) if store else {"key": case.key, **case.identity(),
                                                                          "summary": summary}
                    computed.append(case.key)
                    if on_result is not None:
                        on_result(records[i])
                if bar is not None:
                    bar.update(1)

    def take_over(indices):
        """Cases another sweep has meanwhile stored (reused) or abandoned (claimed here)."""
        if store is None:
            return list(indices), []
        mine, waiting = [], []
        for i in indices:
            rec = store.load(plan.cases[i])
            if rec is not None:
                records[i] = rec
                reused.append(rec["key"])
                if bar is not None:
                    bar.update(1)
            elif store.claim(plan.cases[i]):
                mine.append(i)
            else:
                waiting.append(i)
        return mine, waiting

    try:
        mine, waiting = take_over(todo)  # a concurrent sweep on this store computes the rest
        run(mine)
        while waiting:
            time.sleep(_CLAIM_POLL_S)
            mine, waiting = take_over(waiting)
            run(mine)
    finally:
        if store:
            store.release_all()
        if bar is not None:
            bar.close()
    return SweepResult(plan.base.name if plan.base is not None else "", plan.axis.name if plan.axis else "",
                       plan.axis.unit if plan.axis else "", plan.duration, plan.seed, plan.cases[0].version, labels,
                       records, computed, reused, failed, store.directory if store else None,
                       time.perf_counter() - start, list(store.problems) if store else [])


def run_sweep(scenario, axis: str, values: Sequence[float] | None = None, duration: float | None = None,
              out: str | Path = "sweep_out", seed: int = 0, executor: Executor | None = None,
              workers: int | None = None, progress: bool = False,
              on_result: Callable[[dict], None] | None = None) -> SweepResult:
    """One scenario along one axis (:func:`plan_sweep`), run and stored by :func:`run_plan`."""
    _check_workers(workers)
    return run_plan(plan_sweep(scenario, axis, values, duration, seed), out, executor, workers, progress, on_result)


def map_scenarios(scenarios: Sequence, duration: float | None = None, executor: Executor | None = None,
                  workers: int | None = None, full: bool = False, progress: str | None = None,
                  hexapod=None) -> list:
    """Run several scenarios at once and return their outcomes in the given order (nothing is
    stored; see :func:`run_plan` for executor, workers and hexapod).

    Args:
        scenarios: :class:`hexkit.sim.scenarios.Scenario` objects.
        duration: Run length [s] (None: each scenario's own).
        full: Return :class:`hexkit.sim.results.SimResult` objects instead of summaries.
        progress: A tqdm bar with this label (None: none).

    Returns:
        One entry per scenario: its summary (or result), or a ``HexkitError`` for a case that
        failed (the others still run).
    """
    _check_workers(workers)
    spec = model_spec(hexapod)
    jobs = {i: Job(s, duration or s.duration, __version__, spec) for i, s in enumerate(scenarios)}
    out: list = [None] * len(jobs)
    bar = _bar(len(jobs), progress, "run")
    try:
        with contextlib.closing(outcomes(jobs, executor, workers, full, hexapod)) as done:
            for i, value, error in done:
                if error is not None and not isinstance(error, HexkitError):
                    error = HexkitError(f"{type(error).__name__}: {error}")
                out[i] = value if error is None else error
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return out
