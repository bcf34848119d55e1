"""The sweep result store: one JSON file per finished case, claims that let concurrent sweeps on
one store share the work, and the lifetime of worker processes.

``<directory>/<key>.json`` holds a finished case, written atomically (:func:`hexkit.io.write_text`).
A file that cannot be read or is not the case it is named after (truncated by a crash of an
older hexkit, edited, copied from elsewhere) is moved aside to ``<key>.json.bad-<time>``,
reported in :attr:`ResultStore.problems`, and the case is computed again.

``<directory>/<key>.claim`` says that a sweep is computing that case (``pid@host token``, created
with ``O_EXCL``, so exactly one sweep wins it). Another sweep on the same store waits for the
result instead of computing it again. A claim whose process is gone (same host) or that is older
than :data:`STALE_CLAIM_S` (another host) is taken over.
"""

from __future__ import annotations

import json
import os
import socket
import time
import uuid
from pathlib import Path

from ..io import write_text

__all__ = ["STALE_CLAIM_S", "ResultStore"]

STALE_CLAIM_S = 3600.0  # a claim from another host older than this is abandoned [s]

_SUMMARY_NUMBERS = ("max_abs_leg_error_m", "rms_leg_error_m", "max_abs_force_N", "wall_time_s")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, another user's
        return True
    return True


class ResultStore:
    """One JSON file per finished case, ``<directory>/<key>.json``, each written atomically.

    Attributes:
        directory: Where the case files live.
        problems: One line per bad case file moved aside (in the order found).
    """

    def __init__(self, directory: str | Path):
        self.directory = Path(directory)
        self.problems: list[str] = []
        self._claimed: set[str] = set()
        # pid@host for liveness, plus a token: two stores in one process are two claimants
        self._me = f"{os.getpid()}@{socket.gethostname()} {uuid.uuid4().hex}"

    def path(self, case) -> Path:
        return self.directory / f"{case.key}.json"

    def _quarantine(self, path: Path, why: str) -> None:
        aside = path.with_name(f"{path.name}.bad-{time.strftime('%Y%m%dT%H%M%S')}-{os.getpid()}")
        try:
            os.replace(path, aside)
        except FileNotFoundError:  # another sweep moved or replaced it meanwhile
            return
        except OSError as exc:
            self.problems.append(f"bad case file {path} ({why}); could not move it aside: {exc.strerror or exc}")
            return
        self.problems.append(f"bad case file {path} ({why}); moved to {aside.name}, the case is computed again")

    def load(self, case) -> dict | None:
        """The stored record of ``case``; None if absent, or if the file is bad (then it is moved
        aside and reported in :attr:`problems`)."""
        path = self.path(case)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return None
        except (OSError, UnicodeDecodeError) as exc:
            self._quarantine(path, f"unreadable: {getattr(exc, 'strerror', None) or exc}")
            return None
        try:
            record = json.loads(text)
        except ValueError as exc:
            self._quarantine(path, f"not JSON: {exc}")
            return None
        why = self._mismatch(record, case)
        if why:
            self._quarantine(path, why)
            return None
        return record

    @staticmethod
    def _mismatch(record, case) -> str:
        if not isinstance(record, dict):
            return "not a JSON object"
        if record.get("key") != case.key:
            return f"holds key {record.get('key')!r}, not {case.key!r}"
        for k, v in case.identity().items():
            if record.get(k) != v:
                return f"{k} is {record.get(k)!r}, expected {v!r}"
        s = record.get("summary")
        if not isinstance(s, dict):
            return "no summary"
        for k in _SUMMARY_NUMBERS:
            if not isinstance(s.get(k), (int, float)) or isinstance(s.get(k), bool):
                return f"summary.{k} is {s.get(k)!r}"
        if not isinstance(s.get("diverged"), bool) or not isinstance(s.get("steps"), int):
            return "summary lacks diverged / steps"
        return ""

    def save(self, case, summary: dict) -> dict:
        record = {"key": case.key, **case.identity(), "summary": summary}
        self.directory.mkdir(parents=True, exist_ok=True)
        write_text(self.path(case), json.dumps(record, indent=1) + "\n")
        self.release(case)
        return record

    # ------------------------------------------------------------------- claims

    def _claim_path(self, case) -> Path:
        return self.directory / f"{case.key}.claim"

    def claim(self, case) -> bool:
        """Take the claim of ``case``; False when a live sweep holds it."""
        self.directory.mkdir(parents=True, exist_ok=True)
        path = self._claim_path(case)
        for _ in range(2):
            try:
                fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                if not self._stale(path):
                    return False
                try:
                    path.unlink()
                except FileNotFoundError:
                    pass
                continue
            with os.fdopen(fd, "w") as fh:
                fh.write(self._me + "\n")
            self._claimed.add(case.key)
            return True
        return False

    def _stale(self, path: Path) -> bool:
        try:
            owner = path.read_text().strip()
            age = time.time() - path.stat().st_mtime
        except (OSError, UnicodeDecodeError):
            return False  # being written or just removed; look again later
        pid, _, host = owner.split(" ")[0].partition("@")
        if host == socket.gethostname() and pid.isdigit():
            return not _pid_alive(int(pid))
        return age > STALE_CLAIM_S

    def claimed_elsewhere(self, case) -> bool:
        """Whether another live sweep holds the claim of ``case``."""
        path = self._claim_path(case)
        return path.exists() and case.key not in self._claimed and not self._stale(path)

    def release(self, case) -> None:
        if case.key in self._claimed:
            self._claimed.discard(case.key)
            try:
                self._claim_path(case).unlink()
            except FileNotFoundError:
                pass

    def release_all(self) -> None:
        """Give up every claim this store object holds (a sweep that stops early)."""
        for key in list(self._claimed):
            self._claimed.discard(key)
            try:
                (self.directory / f"{key}.claim").unlink()
            except FileNotFoundError:
                pass
