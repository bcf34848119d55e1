"""``hexkit urdf [--out FILE]``: print or write the generated SRS URDF."""

from __future__ import annotations

import sys


def add_parser(sub) -> None:
    p = sub.add_parser("urdf", help="print or write the SRS URDF (with loop closures)")
    p.add_argument("--out", metavar="FILE", help="write to FILE instead of stdout")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..io import check_outputs, wrote
    from ..model.urdf import generate_urdf, write_urdf

    if args.out is None:
        sys.stdout.write(generate_urdf())
    else:
        wrote(write_urdf(check_outputs(("--out", args.out, "file"))["--out"]))  # checked, then written atomically
    return 0
