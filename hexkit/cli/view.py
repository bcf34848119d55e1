"""``hexkit view``: the live browser viewer (viser), or the replay of a saved run; the
application is :mod:`hexkit.viewer.app` (``apps/viewer.py`` calls the same code)."""

from __future__ import annotations


def add_parser(sub) -> None:
    from ..viewer.app import add_arguments

    p = sub.add_parser("view", help="live browser viewer (viser): simulation with controls, or --replay FILE.npz")
    add_arguments(p)
    p.set_defaults(run=run)


def run(args) -> int:
    from ..viewer.app import serve

    return serve(args)
