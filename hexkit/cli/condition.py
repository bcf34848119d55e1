"""``hexkit condition``: conditioning of G and the INDI robustness margin over the workspace.

Pose sets: ``--grid`` slices (repeatable, one slice each) and ``--random N`` poses within
``--range`` per DOF (seeded). With neither, two default slices (surge x sway at neutral
height, heave x yaw) and 10^4 random poses. Poses outside the actuator stroke are counted and
reported as unreachable (NaN in the CSV), never dropped. ``--robot NAME`` analyses a serial robot
from example-robot-data instead (G = M^-1). ``--verify-margin`` simulates the closed loop just
inside and just outside the predicted mass-scale boundaries and bisects the simulated ones.

The spec syntax is :mod:`hexkit.studies.pose_sets`'s; the report is
:class:`hexkit.studies.conditioning.ConditionReport` (whose docstring explains the CSV columns).
"""

from __future__ import annotations

import dataclasses
import time

from ..io import check_outputs, cli_parameters, write_json, wrote
from ..progress import progress_bar


def add_parser(sub) -> None:
    from ..studies import pose_sets  # light: its docstring is the spec syntax

    def text(doc, i):
        return " ".join(doc.split("\n\n")[i].replace("``", "").split())

    p = sub.add_parser("condition", help="conditioning of G and the INDI margin over the workspace",
                       description="Conditioning of the control-effectiveness matrix G and the INDI robustness margin "
                                   "over the workspace. " + text(__doc__, 1), epilog=text(pose_sets.__doc__, 1))
    p.add_argument("--grid", action="append", metavar="SPEC", help="a grid slice, e.g. x=-0.6:0.6:41,y=-0.6:0.6:41,z=0.1 (repeatable)")
    p.add_argument("--random", type=int, metavar="N", help="N random poses (default 10000 when no --grid; "
                   "with --robot: N configurations, default 1000)")
    p.add_argument("--range", action="append", metavar="DOF=MIN:MAX", help="range of a DOF for --random (repeatable)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random poses (default 0)")
    p.add_argument("--nominal", default="setpoint-platform", help="G_n for the maps and headline margin: "
                   "setpoint-full, setpoint-platform, neutral-full, neutral-platform (default setpoint-platform)")
    p.add_argument("--mass-scale", type=float, default=1.0, metavar="K", help="nominal / true platform mass (default 1)")
    p.add_argument("--scheme", default="sync", help="margin shown in the maps: sync (second-difference L_ddot with "
                   "synchronised F_0, what `hexkit simulate` scenarios use; default) or true (ideal acceleration)")
    p.add_argument("--robot", metavar="NAME", help="analyse a serial robot from example-robot-data instead (e.g. ur5, panda)")
    p.add_argument("--verify-margin", action="store_true", help="simulate around the predicted k boundaries (slow)")
    p.add_argument("--verify-scheme", help="true, sync or both (default both)")
    p.add_argument("--verify-side", help="lower, upper or both (default both)")
    p.add_argument("--verify-tol", type=float, metavar="REL", help="bisection tolerance in k (default 0.01)")
    p.add_argument("--verify-duration", type=float, metavar="S", help="length of each run [s] (default 0.6)")
    p.add_argument("--json", metavar="FILE", help="write the summary as JSON")
    p.add_argument("--csv", metavar="FILE", help="write one row per pose")
    p.add_argument("--plot", metavar="FILE.png", help="heat maps of cond(G) and rho, histogram over random poses")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..errors import ParameterError
    from ..validate import integer, name

    integer(args.seed, "--seed", minimum=0, maximum=2**63 - 1)
    check_outputs(("--json", args.json, "file"), ("--csv", args.csv, "file"), ("--plot", args.plot, "figure"))
    _check_requested(args.verify_margin, **{"--verify-scheme": args.verify_scheme, "--verify-side": args.verify_side,
                                           "--verify-tol": args.verify_tol, "--verify-duration": args.verify_duration})
    if args.robot is None:
        report, status = _hexapod(args)
    else:
        name(args.robot, "--robot")
        if args.grid or args.range or args.verify_margin:
            raise ParameterError("--robot", "takes --random N only (no --grid, --range or --verify-margin)")
        from ..arms.report import robot_report

        report, status = robot_report(args.robot, args.random or 1000, args.seed), 0
        print(report.format_text())
    if args.json:
        write_json(args.json, {**report.to_json(), "parameters": cli_parameters(args, **report.parameters)})
    if args.csv:
        if args.robot:
            report.write_csv(args.csv)
        else:
            from ..report.outputs import write_condition_csv

            write_condition_csv(report, args.csv)
    if args.plot:
        from ..report import figures as plots

        (plots.plot_robot_condition if args.robot else plots.plot_condition)(report, args.plot)
    wrote(args.json, args.csv, args.plot)
    return status


def _check_requested(verify_margin: bool, **options) -> None:
    """The ``--verify-*`` options (name -> value, None when not given) apply only with
    ``--verify-margin``.

    Raises:
        ParameterError: one given without it.
    """
    from ..errors import ParameterError

    given = [option for option, value in options.items() if value is not None]
    if given and not verify_margin:
        raise ParameterError(given[0], "only applies together with --verify-margin")


def _verify_options(args) -> dict:
    """The checked ``--verify-*`` options (:func:`hexkit.studies.margins.verification_plan`, its
    errors naming the options), before any work."""
    from ..studies.margins import verification_plan

    return verification_plan(args.verify_scheme or "both", args.verify_side or "both", args.verify_tol,
                             args.verify_duration, names=("--verify-scheme", "--verify-side", "--verify-tol",
                                                          "--verify-duration"))


def _hexapod(args):
    from ..report import tables
    from ..studies import margins as mr
    from ..studies.conditioning import condition_report
    from ..studies.pose_sets import pose_sets

    start = time.perf_counter()
    checked = _verify_options(args) if args.verify_margin else None
    sets = pose_sets(args.grid, args.random, args.range, args.seed)
    total = 1 + sum(s.n_poses for s in sets)
    with progress_bar(total, "condition", "pose", not args.no_progress and total > 8192) as progress:
        report = condition_report(None, sets, args.nominal, args.mass_scale, args.scheme, progress=progress)
    print(tables.condition_text(report))
    if checked is None:
        return report, 0
    print("\n" + tables.verification_intro(checked["duration"]))
    v = mr.verify_margins(None, args.verify_scheme or "both", args.verify_side or "both", checked["bisect_tol"],
                          checked["duration"], progress=lambda r: print(tables.margin_run_line(r), flush=True))
    print("\n" + tables.verification_table(v))
    return dataclasses.replace(report, verification=v, wall_time_s=time.perf_counter() - start), int(not v.confirmed)
