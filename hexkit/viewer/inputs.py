""":class:`CheckedNumber`: a viser number or slider whose shown value is always the value in
effect.

viser 1.1.1's number boxes (the box of a slider too) send the parsed value on every keystroke,
so typing "0.5" sends 0 first, then 0.5. Refusing the 0 at once (writing the old value back)
races the typing: the browser ends up showing the old value while the server runs the new one.
So a value outside the range only arms a timer; a valid value arriving within ``grace`` [s]
(the rest of the typing) disarms it; when it fires, the widget is put back to the value in
effect and the browser that sent the value gets a notification naming the widget's range (the
same :class:`hexkit.viewer.presets.SliderRange` the runner validates with). A valid value is
applied at once; if what was applied differs from what the widget shows (rounding, clamping),
the widget is rewritten with it.

On a loaded machine (software WebGL) keystrokes can still reach the server more than ``grace``
apart, so a refusal's write-back may cross a valid value the user typed after it: the browser
would then show the refused-over value while the server runs the typed one. A valid value that
arrives within ``echo_window`` [s] of a write-back is therefore echoed to the browsers (viser
sends a value only when it changes, so the echo writes the next float up and then the value).
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from typing import Callable

from ..errors import HexkitError
from .presets import SliderRange

__all__ = ["CheckedNumber", "ProgrammaticWrites"]


class ProgrammaticWrites:
    """A per-thread flag: GUI values written by the server inside ``with writes():`` are not user
    input, so the handle's ``on_update`` callback (which viser runs for them too) can ignore them
    by checking :attr:`active`."""

    def __init__(self):
        self._local = threading.local()

    @contextlib.contextmanager
    def __call__(self):
        self._local.active = True
        try:
            yield
        finally:
            self._local.active = False

    @property
    def active(self) -> bool:
        return getattr(self._local, "active", False)


class CheckedNumber:
    """Validation and write-back for one numeric GUI handle.

    Args:
        handle: A viser slider or number handle.
        label: Name used in messages (e.g. "Platform mass").
        valid: The range the widget allows.
        apply: Called with a valid value [widget units]; returns the value now in effect
            (may differ, e.g. rounded); may raise :class:`hexkit.errors.HexkitError`.
        current: The value in effect now [widget units].
        grace: Seconds an out-of-range value may stand while the user is still typing.
        clamp: Out-of-range values are clamped into the range and applied (replay time)
            instead of refused.
    """

    def __init__(self, handle, label: str, valid: SliderRange, apply: Callable[[float], float],
                 current: Callable[[], float], grace: float = 1.5, clamp: bool = False,
                 echo_window: float = 5.0):
        self.handle, self.label, self.valid = handle, label, valid
        self._apply, self._current = apply, current
        self.grace, self.clamp, self.echo_window = grace, clamp, echo_window
        self._written_at = -math.inf  # monotonic time of the last refusal write-back
        self.writing = ProgrammaticWrites()  # ``with self.writing():`` writes that are not user input
        self._lock = threading.Lock()
        self._timer: threading.Timer | None = None
        self._seq = 0  # counts user updates, so a timer knows whether another value came
        self.messages: list[str] = []  # every refusal, newest last (tests, logs)
        handle.on_update(self._on_update)

    def set(self, value: float) -> None:
        """Show ``value`` (a value already in effect)."""
        with self.writing():
            self.handle.value = float(value)

    def _on_update(self, event) -> None:
        if self.writing.active:
            return
        value = self.handle.value
        self._disarm()
        with self._lock:
            self._seq += 1
            seq = self._seq
        if self.valid.contains(value):
            self._commit(float(value), event.client)
        else:
            with self._lock:
                self._timer = threading.Timer(self.grace, self._expire, args=(seq, value, event.client))
                self._timer.daemon = True
                self._timer.start()

    def _disarm(self) -> None:
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
                self._timer = None

    def _commit(self, value: float, client) -> None:
        try:
            applied = float(self._apply(value))
        except HexkitError as exc:
            self._refuse(client, f"{self.label}: {exc}")
            return
        if not math.isclose(applied, value, rel_tol=1e-9, abs_tol=1e-12):
            self.set(applied)
        elif time.monotonic() - self._written_at < self.echo_window:
            with self.writing():
                self.handle.value = math.nextafter(applied, math.inf)
                self.handle.value = applied

    def _expire(self, seq: int, value, client) -> None:
        with self._lock:
            if seq != self._seq:  # another value came meanwhile
                return
            self._timer = None
        if self.clamp and isinstance(value, (int, float)) and not math.isnan(value):
            clamped = min(max(float(value), self.valid.lo), self.valid.hi)
            self._notify(client, f"{self.label}: {value!r} is outside {self.valid.text()}; "
                                 f"clamped to {clamped:g}")
            self._written_at = time.monotonic()
            with self.writing():
                self.handle.value = clamped
            self._commit(clamped, client)
            return
        self._refuse(client, f"{self.label}: {value!r} is not a number from {self.valid.text()}")

    def _refuse(self, client, message: str) -> None:
        kept = float(self._current())
        self._notify(client, f"{message}; kept {kept:g}")
        self._written_at = time.monotonic()
        self.set(kept)

    def _notify(self, client, message: str) -> None:
        self.messages.append(message)
        if client is None:
            return
        try:
            client.add_notification("Invalid value", message, color="yellow", auto_close_seconds=8.0,
                                    with_close_button=True)
        except Exception:  # the browser left meanwhile
            pass

    def close(self) -> None:
        self._disarm()
