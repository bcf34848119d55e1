""":class:`ReplayViewer`: play a saved :class:`hexkit.sim.results.SimResult` (``hexkit simulate
--out``, ``hexkit paper``) in the browser with a time slider.

Row k of a result is the state at t_k and the force held over [t_k, t_k+1). The scene shows the
logged platform pose of row k; the reference pose (not logged) is recovered from the logged
reference leg lengths L_ref by the library's forward kinematics, warm-started at the true pose.
cond(G) is the plant's G at the logged pose (frictionless constrained model).

A result with non-finite values in the arrays drawn (NaN rows, say from a hand-edited or
foreign file) is refused at load with the rows named. An error while playing is not swallowed:
it is kept in :attr:`ReplayViewer.last_error`, shown in every browser as a notification (once
per distinct message) and in the readouts.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pinocchio as pin

from ..errors import HexkitError
from ..model.dynamics import ConstrainedDynamics
from ..model.effectiveness import conditioning, effectiveness_pinocchio
from ..model.kinematics import Pose, forward_kinematics
from ..model.loader import HexapodModel
from ..sim.results import SimResult
from .inputs import CheckedNumber
from .panels import CuePlotPanel, fmt, legs_markdown, pose_markdown, readouts_markdown
from .presets import SliderRange, speed_range
from .shell import ViewerShell

__all__ = ["ReplayViewer", "check_result"]

_DRAWN = ("t", "platform_position", "platform_quat_xyzw", "L", "L_ref", "F")
_PLOT_POINTS = 300
_PLOT_HZ = 60.0  # plot window sampling [Hz]


def check_result(result: SimResult) -> None:
    """Refuse a result the replay cannot show: no samples, wrong shapes, non-finite rows.

    Raises:
        HexkitError: saying what is wrong (for NaN rows: which rows, in which arrays).
    """
    n = result.steps
    if n < 1:
        raise HexkitError("the result holds no samples to replay")
    shapes = {"platform_position": (n, 3), "platform_quat_xyzw": (n, 4), "L": (n, 6), "L_ref": (n, 6),
              "F": (n, 6)}
    for name, shape in shapes.items():
        if getattr(result, name).shape != shape:
            raise HexkitError(f"result array {name!r} has shape {getattr(result, name).shape}, expected {shape}")
    bad = np.zeros(n, dtype=bool)
    where = []
    for name in _DRAWN:
        a = np.asarray(getattr(result, name), dtype=float).reshape(n, -1)
        rows = ~np.all(np.isfinite(a), axis=1)
        if rows.any():
            where.append(name)
            bad |= rows
    if bad.any():
        rows = np.flatnonzero(bad)
        raise HexkitError(f"the result has non-finite values (NaN or inf) in {rows.size} of {n} rows, "
                          f"rows {_ranges(rows)} (0-based), in {', '.join(where)}; a replay needs every row finite")


def _ranges(rows: np.ndarray, limit: int = 8) -> str:
    """Sorted row indices as "3-5, 9, 12-40", the first ``limit`` runs."""
    runs, start = [], rows[0]
    for a, b in zip(rows[:-1], rows[1:]):
        if b != a + 1:
            runs.append((start, a))
            start = b
    runs.append((start, rows[-1]))
    text = ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in runs[:limit])
    return text + (f" and {len(runs) - limit} more runs" if len(runs) > limit else "")


class ReplayViewer(ViewerShell):
    """Replay of a saved run with a time slider, play/pause and speed.

    Args:
        server: A running :class:`viser.ViserServer`.
        hexapod: The model the run used (for drawing and the reference pose).
        result: The run.
        visuals: Pre-loaded URDF visuals (default: read from the model's URDF).
        start_paused: Start at t_0 without playing.
        display_hz: Refresh rate [Hz].
    """

    kind = "replay"
    error_title = "Replay error"

    def __init__(self, server, hexapod: HexapodModel, result: SimResult, visuals=None,
                 start_paused: bool = False, display_hz: float = 30.0):
        check_result(result)
        self.hexapod, self.result = hexapod, result
        self._plant = ConstrainedDynamics(hexapod)
        if result.dt > 0:
            self._dt = float(result.dt)
        else:  # an old file without dt_s in its meta
            self._dt = float(np.median(np.diff(result.t))) if result.steps > 1 else 1e-3
        self._decimation = max(1, int(round(1.0 / (self._dt * _PLOT_HZ))))
        self._lock = threading.Lock()
        self._k = 0
        self._playing = not start_paused
        self._clock = (time.perf_counter(), float(result.t[0]))  # (wall, sim) time of the last anchor
        self._next_panels = 0.0
        self._drawn = None
        super().__init__(server, hexapod, visuals, display_hz)
        self._build_gui()

    def _build_gui(self) -> None:
        gui, r = self.server.gui, self.result
        t0, t1 = float(r.t[0]), float(r.t[-1])
        with gui.add_folder("Replay"):
            gui.add_markdown(
                f"**{r.scenario}**, {r.meta.get('controller', '?')}: {r.steps} samples, "
                f"{t1 - t0 + self._dt:.3f} s" + (f"  \n**diverged**: {r.message}" if r.diverged else ""))
            self.pause_button = gui.add_button("Pause" if self._playing else "Play",
                                               icon="player-pause" if self._playing else "player-play")
            self.time_slider = gui.add_slider("Time [s]", min=t0, max=max(t1, t0 + self._dt), step=self._dt,
                                              initial_value=t0)
            self.step_buttons = gui.add_button_group("Step", ("< sample", "sample >"))
            self.loop = gui.add_checkbox("Loop", initial_value=False)
            sr = speed_range()
            self.speed = gui.add_slider("Speed factor", min=sr.lo, max=sr.hi, step=sr.step, initial_value=1.0)
        self._add_panels()
        self.cue_plots = CuePlotPanel(gui) if CuePlotPanel.available(self.result.extras) else None
        self.pause_button.on_click(lambda _: self.set_playing(not self._playing))
        self.step_buttons.on_click(lambda e: self.step(-1 if str(e.target.value).startswith("<") else 1))
        self.time_input = CheckedNumber(self.time_slider, "Time [s]",
                                        SliderRange(t0, max(t1, t0 + self._dt), self._dt), self._on_time,
                                        lambda: float(self.result.t[self._k]), clamp=True)
        self._speed = 1.0
        self.speed_input = CheckedNumber(self.speed, "Speed factor", sr, self._on_speed, lambda: self._speed)
        self._mark_ready()

    # ----- control -----
    @property
    def index(self) -> int:
        """Row of the result on display."""
        return self._k

    def index_at(self, t: float) -> int:
        """Row shown at time ``t`` [s]: the last sample at or before t, clipped to the run."""
        if not math.isfinite(t):
            return self._k
        return int(np.clip(np.searchsorted(self.result.t, t + 1e-9 * self._dt, side="right") - 1,
                           0, self.result.steps - 1))

    def seek(self, t: float) -> None:
        """Show the sample at time ``t`` [s] and move the slider there."""
        with self._lock:
            self._k = self.index_at(float(t))
            self._clock = (time.perf_counter(), float(self.result.t[self._k]))
        self.time_input.set(float(self.result.t[self._k]))

    def step(self, n: int) -> None:
        """Pause and move ``n`` samples on (back for n < 0), clipped to the run."""
        self.set_playing(False)
        with self._lock:
            self._k = int(np.clip(self._k + n, 0, self.result.steps - 1))
            self._clock = (time.perf_counter(), float(self.result.t[self._k]))
        self.time_input.set(float(self.result.t[self._k]))

    def set_playing(self, playing: bool) -> None:
        with self._lock:
            if playing and self._k >= self.result.steps - 1:
                self._k = 0  # replay from the start
            self._playing = bool(playing)
            self._clock = (time.perf_counter(), float(self.result.t[self._k]))
        self.pause_button.label = "Pause" if playing else "Play"
        self.pause_button.icon = "player-pause" if playing else "player-play"

    def _on_time(self, t: float) -> float:
        """A time typed or dragged by a user: pause there; returns the time of the row shown."""
        self.set_playing(False)
        with self._lock:
            self._k = self.index_at(float(t))
            return float(self.result.t[self._k])

    def _on_speed(self, speed: float) -> float:
        with self._lock:
            wall0, sim0 = self._clock
            now = time.perf_counter()  # re-anchor, so the new speed applies from now on
            self._clock = (now, sim0 + (now - wall0) * self._speed)
            self._speed = float(speed)
        return self._speed

    # ----- drawing -----
    def pose_at(self, k: int) -> Pose:
        """Logged platform pose of row k (T_base_platform)."""
        quat_xyzw = self.result.platform_quat_xyzw[k]
        R = pin.Quaternion(np.asarray(quat_xyzw, dtype=float)).normalized().matrix()
        return Pose(np.asarray(self.result.platform_position[k], dtype=float), R)

    def _reference_at(self, k: int, pose: Pose) -> Pose | None:
        try:
            return forward_kinematics(self.hexapod, self.result.L_ref[k], initial=pose, tol=1e-10).pose
        except HexkitError:
            return None

    def render(self, force: bool = False) -> bool:
        """Pose the scene at the current row (if it changed); returns whether it drew."""
        k = self._k
        key = (k,) + self.display.key
        if not force and key == self._drawn:
            return False
        pose = self.pose_at(k)
        self._draw(pose, self.result.F[k], self._reference_at(k, pose))
        self._drawn = key
        now = time.perf_counter()
        if force or not self._playing or now >= self._next_panels:  # about 10 Hz while playing
            self._refresh_panels(k, pose)
            self._next_panels = now + 0.1
        return True

    def _refresh_panels(self, k: int, pose: Pose) -> None:
        r = self.result
        err = np.abs(r.L_ref[k] - r.L[k])
        try:
            cond = conditioning(effectiveness_pinocchio(self._plant, pose)).cond
        except HexkitError:
            cond = float("nan")
        rows = [
            ("sim time", fmt(float(r.t[k]), ".3f", "s")),
            ("max \\|leg error\\|", fmt(1e3 * float(err.max()), ".3f", "mm")),
            ("cond(G) now", f"{fmt(cond, '.2f')} (plant G)"),
            ("closure residual", fmt(float(r.closure_residual[k]), ".1e", "m")),
            ("max \\|force\\|", fmt(1e-3 * float(np.abs(r.F[k]).max()), ".2f", "kN")),
            ("sample", f"{k + 1} / {r.steps}"),
        ]
        status = "playing" if self._playing else "paused"
        if self._problem:
            status = f"**ERROR**: {self._problem}  \n{status}"
        self.readouts.content = readouts_markdown(rows, status)
        g = self.hexapod.geometry
        self.legs.content = legs_markdown(r.L[k], r.L_ref[k], r.F[k], g.min_length, g.max_length)
        self.pose.content = pose_markdown(pose, self._reference_at(k, pose), self.scene.neutral_pose)
        lo = max(0, k - _PLOT_POINTS * self._decimation)
        idx = np.arange(lo, k + 1, self._decimation)
        self.plots.update(r.t[idx], (r.L_ref - r.L)[idx], r.F[idx])
        if self.cue_plots is not None:
            self.cue_plots.update(r.t[idx], r.extras, idx)

    def _advance_clock(self) -> None:
        with self._lock:
            if not self._playing:
                return
            wall0, sim0 = self._clock
            t = sim0 + (time.perf_counter() - wall0) * self._speed
            k = self.index_at(t)
            at_end = k >= self.result.steps - 1
            if at_end and self.loop.value and t > float(self.result.t[-1]) + self._dt:
                k = 0  # loop: from the start, once the last sample has been shown for its period
                self._clock = (time.perf_counter(), float(self.result.t[0]))
                at_end = False
            self._k = k
        self.time_input.set(float(self.result.t[k]))
        if at_end and not self.loop.value:
            self.set_playing(False)

    def _error_context(self) -> str:
        return f"at sample {self._k + 1}"

    def _show_error(self, text: str) -> None:
        self.readouts.content = readouts_markdown([("sample", f"{self._k + 1} / {self.result.steps}")],
                                                  f"**ERROR**: {text}")

    def start(self) -> None:
        """Start the playback thread."""
        self._clock = (time.perf_counter(), float(self.result.t[self._k]))
        super().start()

    def _closables(self) -> tuple:
        return (self.time_input, self.speed_input, self.display)

    def _frame(self, now: float) -> None:
        self._advance_clock()
        self.render()
