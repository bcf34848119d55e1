"""What the subcommands share: output checks and writers (:mod:`hexkit.io`), the parameters a
command's JSON records, and progress bars (:mod:`hexkit.progress`)."""

from __future__ import annotations

import sys

from ..io import OutputError, check_outputs, provenance, save_figure, write_json, write_text
from ..progress import progress_bar

__all__ = ["OutputError", "check_outputs", "cli_parameters", "progress_bar", "provenance", "save_figure",
           "write_json", "write_text", "wrote"]


def cli_parameters(args, **resolved) -> dict:
    """The command line as parsed (``command`` and every option, defaults filled in), with
    ``resolved`` values replacing what the command worked out from them."""
    return {**{k: v for k, v in vars(args).items() if not callable(v)}, **resolved}


def wrote(*paths) -> None:
    """One ``wrote PATH`` line on stderr per output given."""
    for path in filter(None, paths):
        print(f"wrote {path}", file=sys.stderr)
