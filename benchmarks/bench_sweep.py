"""Sweep benchmark: wall time of one sweep in-process, on local worker processes and (optionally)
on a loopback Dask cluster, as ratios to the in-process run measured in the same session.

Run on demand: ``python benchmarks/bench_sweep.py [--workers N] [--duration S] [--dask]``. Every
run writes to a fresh temporary directory, so nothing is reused; the numbers of the runs are
compared too (they must be identical). Timings are for this machine only; tests never assert
them (STYLE.md 18).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from hexkit.studies.executors import dask_executor
from hexkit.studies.sweeps import run_sweep

VALUES = [500.0, 750.0, 1000.0, 1250.0, 1500.0, 2000.0]


def timed(label: str, out: Path, **kwargs):
    start = time.perf_counter()
    r = run_sweep("paper-setpoint", "rate_hz", VALUES, out=out, **kwargs)
    wall = time.perf_counter() - start
    assert not r.failed, r.failed
    return label, wall, [row["max_abs_leg_error_m"] for row in r.rows()]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    parser.add_argument("--duration", type=float, default=0.5, help="run length per case [s]")
    parser.add_argument("--dask", action="store_true", help="also run on a loopback LocalCluster")
    args = parser.parse_args(argv)
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        runs.append(timed("in-process (workers=0)", tmp / "a", duration=args.duration, workers=0))
        runs.append(timed(f"process pool ({args.workers})", tmp / "b", duration=args.duration, workers=args.workers))
        if args.dask:
            from distributed import LocalCluster

            with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                              dashboard_address=None) as cluster:
                with dask_executor(cluster.scheduler_address) as ex:
                    runs.append(timed(f"dask LocalCluster ({args.workers})", tmp / "c", duration=args.duration,
                                      executor=ex))
    base = runs[0][1]
    print(f"{len(VALUES)} cases of {args.duration:g} s (rate sweep {VALUES[0]:g}-{VALUES[-1]:g} Hz)")
    print(f"{'executor':<28} {'wall [s]':>9} {'speed-up':>9}  same numbers")
    for label, wall, numbers in runs:
        print(f"{label:<28} {wall:>9.2f} {base / wall:>9.2f}  {numbers == runs[0][2]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
