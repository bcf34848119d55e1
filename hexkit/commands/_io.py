"""Output files of the subcommands: checked before any work starts, written atomically."""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import ParameterError


def check_output(path: str | Path | None, option: str) -> Path | None:
    """Fail before a run, not after it, when ``path`` cannot be written: its directory must
    exist (``hexkit paper --outdir`` creates its own)."""
    if path is None:
        return None
    path = Path(path)
    if path.is_dir():
        raise ParameterError(option, f"{path} is a directory, expected a file name")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ParameterError(option, f"directory {parent} does not exist")
    return path


def write_json(path: str | Path, obj) -> None:
    """Write ``obj`` as indented JSON atomically (temporary file, then rename)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2) + "\n")
    tmp.replace(path)
