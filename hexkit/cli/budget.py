"""``hexkit budget --scenario NAME [--duration S] [--json F] [--plot F.png] [--workers N | --scheduler ADDR]``:
the error budget of an SRS-like scenario (:func:`hexkit.studies.budget.error_budget`).

Each factor in which the SRS-like and the ideal loop differ is removed from the SRS-like loop and
added alone to the ideal loop; the table and the tornado chart give each one's effect on the max
(and rms) leg error. Runs on local processes, or on a Dask cluster with ``--scheduler``.
"""

from __future__ import annotations

import sys

from ._executors import add_executor_options, check_executor_options, open_executor


def add_parser(sub) -> None:
    p = sub.add_parser("budget", help="error budget: what each SRS-like non-ideality costs")
    p.add_argument("--scenario", required=True,
                   help="an SRS-like scenario (srs-*) or its ideal twin (paper-nominal, ...); see 'hexkit scenarios'")
    p.add_argument("--json", metavar="FILE", help="write the budget as JSON")
    p.add_argument("--plot", metavar="FILE.png", help="write the tornado chart")
    add_executor_options(p, "run length of every case [s] (default: the scenario's, 10)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..io import check_outputs, write_json
    from ..studies.budget import budget_scenarios, error_budget

    check_executor_options(args)
    check_outputs(("--json", args.json, "file"), ("--plot", args.plot, "figure"))
    budget_scenarios(args.scenario)  # unknown or unpaired names fail before anything runs
    with open_executor(args) as executor:
        budget = error_budget(args.scenario, args.duration, executor=executor, workers=args.workers,
                              progress=not args.no_progress)
    print(budget.table())
    if args.json:
        write_json(args.json, budget.to_json())
    if args.plot:
        from ..report.figures import plot_budget

        plot_budget(budget, args.plot)
    if budget.whole["diverged"]:
        print(f"hexkit budget: the SRS-like run diverged: {budget.whole['message']}", file=sys.stderr)
        return 1
    return 0
