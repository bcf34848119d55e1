"""``hexkit paper [--outdir DIR] [--json FILE] [--duration S] [--scenarios NAME ...] [--workers N]``:
every paper scenario (Figs. 4-7) and the NDI / PID baselines on the ideal and the SRS-like loop,
plus ``realistic-sync``; a table with a reading of each run, and the figures, one ``.npz`` per run
and the ``summary.json`` manifest in DIR (:mod:`hexkit.studies.paper`). The bar counts simulated seconds.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..io import check_outputs, cli_parameters, write_json
from ..progress import progress_bar


def add_parser(sub) -> None:
    p = sub.add_parser("paper", help="reproduce the paper: all scenarios on the ideal and SRS-like loops, table and figures")
    p.add_argument("--outdir", default="paper_out", help="directory for figures and results (default: paper_out)")
    p.add_argument("--json", metavar="FILE", help="also write the summaries to FILE")
    p.add_argument("--duration", type=float, default=10.0, help="run length per scenario [s] (default 10)")
    p.add_argument("--scenarios", nargs="+", metavar="NAME",
                   help="subset of paper scenarios, each run on both loops (default: all)")
    p.add_argument("--workers", type=int, help="worker processes (default: one per CPU; 0: in this process)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars (off anyway when stderr is not a terminal)")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..report.outputs import write_paper_outputs
    from ..report.tables import format_paper_table
    from ..studies import paper
    from ..validate import check_steps, integer, limited

    check_steps(limited(args.duration, "--duration", "duration"), 1000.0, "--duration")
    if args.workers is not None:
        integer(args.workers, "--workers", minimum=0, maximum=1024)
    check_outputs(("--outdir", args.outdir, "dir"), ("--json", args.json, "file"))
    extra = [] if args.scenarios else ["realistic-sync"]
    total = len(paper.paper_plan(args.scenarios, extra)) * args.duration
    with progress_bar(total, "hexkit paper", "s", not args.no_progress) as progress:
        rep = paper.reproduce_paper(args.duration, args.scenarios, extra, workers=args.workers, progress=progress)
    obj = write_paper_outputs(rep, args.outdir, {**cli_parameters(args), **rep.parameters}, workers=args.workers)
    if args.json:
        write_json(args.json, obj)
    print()
    print(format_paper_table(obj["scenarios"]))
    print(f"\nfigures and results in {Path(args.outdir).resolve()}", file=sys.stderr)
    return 1 if rep.diverged else 0
