"""``hexkit scenarios``: list the named simulation presets (light: no Pinocchio or numba)."""

from __future__ import annotations


def add_parser(sub) -> None:
    sub.add_parser("scenarios", help="list the named simulation scenarios").set_defaults(run=run)


def run(args) -> int:
    from ..sim.scenarios import SCENARIOS

    width = max(map(len, SCENARIOS))
    print("\n".join(f"{name:<{width}}  {s.description}" for name, s in SCENARIOS.items()))
    return 0
