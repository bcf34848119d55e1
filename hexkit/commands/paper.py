"""``hexkit paper [--outdir DIR] [--json FILE] [--duration S]``: reproduce the paper.

Runs every paper scenario (Figs. 4-7), the NDI / PID baselines and, beyond the paper,
``realistic-sync`` (sensor noise, actuator lag) on the paper's circle, prints
a summary table, and writes one tracking figure per scenario plus a comparison figure and
``summary.json`` into DIR.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path


def add_parser(sub) -> None:
    p = sub.add_parser("paper", help="reproduce the paper: all scenarios, table and figures")
    p.add_argument("--outdir", default="paper_out", help="directory for figures and results (default: paper_out)")
    p.add_argument("--json", metavar="FILE", help="also write the summaries to FILE")
    p.add_argument("--duration", type=float, default=10.0, help="run length per scenario [s] (default 10)")
    p.add_argument("--scenarios", nargs="+", metavar="NAME", help="subset of scenarios (default: all)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars (off anyway when stderr is not a terminal)")
    p.set_defaults(run=run)


def run(args) -> int:
    from .. import load
    from ..errors import ParameterError
    from ..plots import plot_comparison, plot_tracking
    from ..scenarios import PAPER_SCENARIOS, get_scenario
    from ._io import check_output, write_json
    from .simulate import print_table, run_scenario

    if not (math.isfinite(args.duration) and args.duration > 0):
        raise ParameterError("--duration", f"must be a finite number > 0, got {args.duration}")
    check_output(args.json, "--json")
    # Beyond the paper, one row: the same loop with realistic sensors and actuators.
    names = args.scenarios or list(PAPER_SCENARIOS) + ["realistic-sync"]
    scenarios = [get_scenario(n) for n in names]  # validate all names before running anything
    outdir = Path(args.outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    hexapod = load()
    results, summaries = [], []
    iterator = scenarios
    if not args.no_progress:
        from tqdm import tqdm

        iterator = tqdm(scenarios, desc="paper scenarios", unit="scenario", disable=None)
    for sc in iterator:
        r = run_scenario(sc, hexapod, args.duration, progress=not args.no_progress)
        results.append(r)
        summaries.append(r.summary())
        r.save(outdir / f"{sc.name}.npz")
        plot_tracking(r, outdir / f"{sc.name}.png", title=f"{sc.name}: {sc.description}")
    plot_comparison(results, outdir / "comparison.png")
    print()
    print_table(summaries)
    _print_findings(summaries)
    obj = {"scenarios": summaries}
    write_json(outdir / "summary.json", obj)
    if args.json:
        write_json(args.json, obj)
    print(f"\nfigures and results in {outdir.resolve()}", file=sys.stderr)
    return 1 if any(s["diverged"] for s in summaries) else 0


def _print_findings(summaries: list[dict]) -> None:
    by = {s["scenario"]: s for s in summaries}
    print("\nPaper claim: INDI keeps every leg within 2 mm (Figs. 5-7).")
    for name in ("paper-nominal", "paper-setpoint", "paper-mass50", "paper-mass50-light"):
        if name in by:
            e = 1e3 * by[name]["max_abs_leg_error_m"]
            print(f"  {name:<20} max error {e:8.4f} mm  {'meets' if e < 2 and not by[name]['diverged'] else 'MISSES'} the 2 mm bound")
    if "ndi-mass50" in by and "paper-mass50" in by:
        ratio = by["ndi-mass50"]["max_abs_leg_error_m"] / max(by["paper-mass50"]["max_abs_leg_error_m"], 1e-15)
        print(f"  NDI / INDI max error with +50 % model mass: {ratio:.1f}x")
    print("  (ideal force actuators and length sensors: INDI's error here is its one-sample delay, ~dt)")
    if "realistic-sync" in by:
        e = 1e3 * by["realistic-sync"]["max_abs_leg_error_m"]
        print(f"Beyond the paper: 1 um sensor noise + quantisation, 30 Hz actuators, synchronised filtering "
              f"(realistic-sync): max error {e:.4f} mm")
