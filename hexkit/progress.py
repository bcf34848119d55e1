"""Progress of long runs: a bar on stderr.

The protocol is a plain callback ``progress(done)`` called with the amount of work finished
since its last call (poses for ``hexkit condition``, simulated seconds for ``hexkit paper``):
increments add up whatever runs report them and in whatever order, so a runner may call it
once per finished run (what :class:`hexkit.studies.executors.ReportingExecutor` does) or once per
chunk of a run. It
may be called from another thread (an executor's callback thread); :func:`progress_bar`'s
callback, tqdm's ``update``, is safe for that.
"""

from __future__ import annotations

import contextlib
import sys
from typing import Callable, Iterator

__all__ = ["progress_bar"]


@contextlib.contextmanager
def progress_bar(total: float, desc: str, unit: str, enabled: bool = True) -> Iterator[Callable | None]:
    """A tqdm bar on stderr; yields its ``update(done)`` callback, or None when ``enabled`` is
    false, ``total`` is 0, or stderr is not a terminal. With ``unit="s"`` it counts simulated
    seconds and shows the simulated-per-wall-clock rate."""
    if not enabled or total <= 0 or not _is_terminal(sys.stderr):
        yield None
        return
    from tqdm import tqdm

    fmt = "{l_bar}{bar}| {n:.1f}/{total:.1f} s simulated [{elapsed}<{remaining}, {rate_fmt}]" if unit == "s" else None
    with tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, mininterval=0.3, bar_format=fmt) as bar:
        yield bar.update


def _is_terminal(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError, OSError):
        return False
