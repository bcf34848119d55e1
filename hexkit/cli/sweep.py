"""``hexkit sweep --scenario NAME --axis AXIS [--values V ...] [--duration S] [--out DIR]
[--seed N] [--workers N | --scheduler ADDRESS [--connect-timeout S] [--worker-timeout S]] [--plot F.png]
[--json F]``:
max and rms leg error of one scenario against one parameter (:func:`hexkit.studies.sweeps.run_sweep`).

Each finished case is stored in ``DIR/cases/<key>.json`` as it completes, so re-running the same
command after an interruption (or a lost Dask scheduler) computes only the missing cases; a
second sweep on the same DIR waits for the cases the first is computing instead of repeating
them; a bad case file is reported, moved aside and recomputed. The sweep summary always goes to
``DIR/sweep_<scenario>_<axis>.json`` (and to ``--json`` when given).

Exit 0 when every case has a result (diverged runs are results, shown as DIVERGED), 1 when a case
failed (an error inside the simulation; not stored, so a re-run retries it), 2 on bad input
(unknown scenario or axis, no or non-finite values, unreachable scheduler).
"""

from __future__ import annotations

import sys
from pathlib import Path

from ._executors import add_executor_options, check_executor_options, open_executor, where


def add_parser(sub) -> None:
    from ..studies.plan import AXES

    axes = "; ".join(f"{a.name} [{a.unit or '-'}]: {a.description}" for a in AXES.values())
    p = sub.add_parser("sweep", help="max / rms leg error of a scenario against one parameter",
                       description=f"Axes: {axes}.")
    p.add_argument("--scenario", required=True, help="base scenario (see 'hexkit scenarios')")
    p.add_argument("--axis", required=True, help=f"parameter to sweep, one of: {', '.join(AXES)}")
    p.add_argument("--values", type=float, nargs="+", metavar="V",
                   help="axis values, in the axis unit (default: the axis' standard study values)")
    p.add_argument("--seed", type=int, default=0, help="sensor-noise seed (default 0)")
    p.add_argument("--out", default="sweep_out", metavar="DIR", help="result directory (default: sweep_out)")
    add_executor_options(p)
    p.add_argument("--plot", metavar="FILE.png", help="write the error-versus-value figure")
    p.add_argument("--json", metavar="FILE", help="also write the sweep summary to FILE")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..errors import HexkitError
    from ..io import check_outputs, write_json
    from ..report.figures import plot_sweep
    from ..report.tables import sweep_table
    from ..studies.executors import SchedulerLostError
    from ..studies.plan import plan_sweep
    from ..studies.sweeps import run_plan

    check_executor_options(args)
    check_outputs(("--out", args.out, "dir"), ("--plot", args.plot, "figure"), ("--json", args.json, "file"))
    plan = plan_sweep(args.scenario, args.axis, args.values, args.duration, args.seed)  # before any cluster
    out = Path(args.out)
    with open_executor(args) as executor:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise HexkitError(f"cannot create the result directory {out}: {exc.strerror or exc}") from None
        try:
            result = run_plan(plan, out, executor, args.workers, progress=not args.no_progress)
        except (KeyboardInterrupt, SchedulerLostError) as exc:
            stored = len(list((out / "cases").glob("*.json")))
            why = "interrupted" if isinstance(exc, KeyboardInterrupt) else f"error: {exc}"
            print(f"hexkit sweep: {why}; {stored} finished case file(s) kept in {out / 'cases'}; "
                  "run the same command again to compute only the missing cases", file=sys.stderr)
            return 130 if isinstance(exc, KeyboardInterrupt) else 1
    obj = result.to_json()  # files first: a closed or full stdout must not lose them
    write_json(out / f"sweep_{result.scenario}_{result.axis}.json", obj)
    if args.json:
        write_json(args.json, obj)
    if args.plot:
        plot_sweep(result, args.plot)
    print(sweep_table(result))
    print("\n".join(result.closing_lines(where(args))), file=sys.stderr)
    return 1 if result.failed else 0
