"""``hexkit scenarios``: list the named simulation presets."""

from __future__ import annotations


def add_parser(sub) -> None:
    p = sub.add_parser("scenarios", help="list the named simulation scenarios")
    p.set_defaults(run=run)


def run(args) -> int:
    from ..scenarios import SCENARIOS

    width = max(len(n) for n in SCENARIOS)
    for name, s in SCENARIOS.items():
        print(f"{name:<{width}}  {s.description}")
    return 0
