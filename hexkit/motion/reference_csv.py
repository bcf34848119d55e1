"""Reading a pose time series ``t,x,y,z,roll,pitch,yaw`` [s, m, rad] from a CSV file.

The format (``hexkit simulate --reference``):

- text in UTF-8 (a byte-order mark is allowed and dropped) or UTF-16 with its byte-order mark;
  other encodings and binary files are refused, naming the first offending line;
- ``#`` starts a comment (a whole line or the end of a line); blank lines are skipped;
- the first other line is the header: exactly the seven columns ``t, x, y, z, roll, pitch, yaw``
  in any order, separated by commas (surrounding blanks ignored). An unknown column is refused,
  not dropped: a misspelt ``Yaw`` would otherwise silently run without yaw;
- every data line has one finite number per column.

Errors are :class:`hexkit.errors.ReferenceFileError` naming the file, the line (counted from 1,
comments and header included, as an editor shows it) and the column. Parsing goes through
:func:`numpy.loadtxt` (10^6 rows in about a second); only a file that fails is scanned line by
line to say where.
"""

from __future__ import annotations

import codecs
import math
from pathlib import Path

import numpy as np

from ..errors import ReferenceFileError

__all__ = ["COLUMNS", "MAX_BYTES", "MAX_LINE", "read_pose_csv"]

COLUMNS = ("t", "x", "y", "z", "roll", "pitch", "yaw")
MAX_BYTES = 512 << 20  # a 10^6-row file is ~50 MB
MAX_LINE = 4096  # characters; seven numbers need < 200


def _decode(path: Path, raw: bytes) -> str:
    for bom, enc in ((codecs.BOM_UTF32_LE, "utf-32"), (codecs.BOM_UTF32_BE, "utf-32"), (codecs.BOM_UTF8, "utf-8-sig"),
                     (codecs.BOM_UTF16_LE, "utf-16"), (codecs.BOM_UTF16_BE, "utf-16")):
        if raw.startswith(bom):
            try:
                return raw.decode(enc)
            except UnicodeDecodeError as exc:
                raise ReferenceFileError(path, f"is not valid {enc.upper()} ({exc.reason} at byte {exc.start})") from None
    nul = raw.find(b"\0")
    if nul >= 0:
        raise ReferenceFileError(path, f"is a binary file, not CSV text (NUL byte at offset {nul})",
                                 raw.count(b"\n", 0, nul) + 1)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise ReferenceFileError(path, f"is not UTF-8 text (byte 0x{raw[exc.start]:02x}); save it as UTF-8", line) from None


def _header(path: Path, lineno: int, text: str) -> list[str]:
    cells = [c.strip() for c in text.split(",")]
    if len(cells) == 1:
        for sep, name in ((";", "semicolons"), ("\t", "tabs"), ("|", "bars")):
            if sep in text:
                raise ReferenceFileError(path, f"columns are separated by {name}; use commas "
                                               f"(header {','.join(COLUMNS)})", lineno)
    if all(_is_number(c) for c in cells if c):
        raise ReferenceFileError(path, f"has no header line (this line holds numbers); the first line must be "
                                       f"{','.join(COLUMNS)}", lineno)
    unknown = [c for c in cells if c not in COLUMNS]
    if unknown:
        raise ReferenceFileError(path, f"unknown column(s) {', '.join(repr(c) for c in unknown)}; the header must "
                                       f"be exactly {','.join(COLUMNS)} (in any order)", lineno)
    dup = sorted({c for c in cells if cells.count(c) > 1})
    if dup:
        raise ReferenceFileError(path, f"column(s) {', '.join(dup)} appear twice", lineno)
    missing = [c for c in COLUMNS if c not in cells]
    if missing:
        raise ReferenceFileError(path, f"missing column(s) {', '.join(missing)}; header must be {','.join(COLUMNS)}",
                                 lineno)
    return cells


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _locate(path: Path, header: list[str], rows: list[tuple[int, str]]) -> None:
    """Raise the error of the first bad data line (the slow path, run only on failure)."""
    for lineno, text in rows:
        cells = text.split(",")
        if len(cells) != len(header):
            raise ReferenceFileError(path, f"has {len(cells)} fields, the header has {len(header)}", lineno)
        for name, cell in zip(header, cells):
            try:
                v = float(cell)
            except ValueError:
                shown = cell.strip() if len(cell) < 40 else cell.strip()[:37] + "..."
                raise ReferenceFileError(path, f"not a number: {shown!r}", lineno, name) from None
            if not math.isfinite(v):
                raise ReferenceFileError(path, f"not a finite number: {cell.strip()!r}", lineno, name)


def read_pose_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a reference file (format in the module docstring).

    Returns:
        t: Times, (N,), [s]. offsets: ``[x, y, z, roll, pitch, yaw]`` per row, (N, 6), [m, rad],
        as written (no frame change).

    Raises:
        ReferenceFileError: anything wrong with the file, naming line and column.
    """
    path = Path(path)
    if not path.is_file():
        raise ReferenceFileError(path, "reference file not found" if not path.exists() else "is not a regular file")
    size = path.stat().st_size
    if size > MAX_BYTES:
        raise ReferenceFileError(path, f"is {size / 2**20:.0f} MiB; the limit is {MAX_BYTES >> 20} MiB")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ReferenceFileError(path, f"cannot be read: {exc.strerror or exc}") from None
    if not raw.strip():
        raise ReferenceFileError(path, f"is empty; expected a header {','.join(COLUMNS)} and data lines")
    lines = _decode(path, raw).splitlines()
    header, first = None, 0
    for lineno, text in enumerate(lines, start=1):
        stripped = text.strip()
        if stripped and not stripped.startswith("#"):
            if len(text) > MAX_LINE:
                raise ReferenceFileError(path, f"is {len(text)} characters long (limit {MAX_LINE})", lineno)
            header, first = _header(path, lineno, text.split("#", 1)[0]), lineno
            break
    if header is None:
        raise ReferenceFileError(path, f"has only comments; expected a header {','.join(COLUMNS)} and data lines")
    body = lines[first:]

    def rows() -> list[tuple[int, str]]:  # (line number, text) of the data lines, for messages
        return [(n, text) for n, text in enumerate(body, start=first + 1)
                if text.strip() and not text.lstrip().startswith("#")]

    if max(map(len, body), default=0) > MAX_LINE:
        n, text = next((n, text) for n, text in rows() if len(text) > MAX_LINE)
        raise ReferenceFileError(path, f"is {len(text)} characters long; a data line has 7 numbers "
                                       f"(limit {MAX_LINE})", n)
    if not any(text.strip() and not text.lstrip().startswith("#") for text in body):  # stops at the first row
        raise ReferenceFileError(path, "has a header but no data lines")
    try:
        data = np.loadtxt(body, delimiter=",", dtype=float, ndmin=2, comments="#")
    except ValueError:
        _locate(path, header, rows())
        raise ReferenceFileError(path, "could not be parsed as CSV numbers") from None
    if data.size == 0:
        raise ReferenceFileError(path, "has a header but no data lines")
    if data.shape[1] != len(header) or not np.all(np.isfinite(data)):
        _locate(path, header, rows())
    order = [header.index(c) for c in COLUMNS]
    data = data[:, order]
    t = data[:, 0]
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        raise ReferenceFileError(path, f"times must increase strictly; t = {t[k]:g} s follows t = {t[k - 1]:g} s",
                                 rows()[k][0], "t")
    return t, data[:, 1:]
