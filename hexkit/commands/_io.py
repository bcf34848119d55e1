"""What the subcommands share: output checks and writers (:mod:`hexkit.io`), the parameters a
command's JSON records, and progress bars (:mod:`hexkit.progress`)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..io import OutputError, check_outputs, provenance, save_figure, write_json, write_text
from ..progress import progress_bar

__all__ = ["OutputError", "check_output", "check_outputs", "cli_parameters", "progress_bar", "provenance",
           "save_figure", "write_json", "write_text", "wrote"]


def check_output(path: str | Path | None, option: str, kind: str | None = None) -> Path | None:
    """Check one output before a run (see :func:`hexkit.io.check_outputs`; ``--plot`` is a
    figure). Prefer :func:`check_outputs` with every output of a command at once: it also
    refuses two options naming one file."""
    kind = kind or ("figure" if option == "--plot" else "file")
    return check_outputs((option, path, kind)).get(option)


def cli_parameters(args, **resolved) -> dict:
    """The command line as parsed (``command`` and every option, defaults filled in), with
    ``resolved`` values replacing what the command worked out from them."""
    out = {k: v for k, v in vars(args).items() if k != "run" and not callable(v)}
    out.update(resolved)
    return out


def wrote(*paths) -> None:
    """One ``wrote PATH`` line on stderr per output given."""
    for path in paths:
        if path:
            print(f"wrote {path}", file=sys.stderr)
