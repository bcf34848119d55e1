""":class:`LiveViewer`: the GUI and the display loop of a live simulation on a viser server.

The simulation runs in a :class:`hexkit.viewer.runner.SimulationRunner` thread. A display
thread reads its latest snapshot about 30 times a second and poses the scene (one
``server.atomic()`` block per frame); readouts and plots are refreshed at about 10 Hz. GUI
callbacks (viser's thread pool) only queue requests to the runner. All browsers share one
simulation and one GUI state; any of them may join or leave at any time.

What runs is a :class:`hexkit.sim.scenarios.Scenario` (see :mod:`hexkit.viewer.runner`): the
Scenario dropdown lists :data:`hexkit.sim.scenarios.SCENARIOS` as it is when the viewer starts,
and the controller a scenario runs is shown (and printed on stdout) with the text of
``Simulation.controller.name``, the ``controller`` of ``hexkit simulate``'s meta. Number
widgets go through :class:`hexkit.viewer.inputs.CheckedNumber`: what they show is what runs.
"""

from __future__ import annotations

import re
import tempfile
import threading
import time
from pathlib import Path

from ..errors import HexkitError
from ..model.loader import HexapodModel
from ..sim.scenarios import SCENARIOS, get_scenario
from .inputs import CheckedNumber, ProgrammaticWrites
from .panels import fmt, legs_markdown, notify_all, pose_markdown, readouts_markdown
from .presets import TRAJECTORIES, mass_scale_range, speed_range
from .runner import SimulationRunner
from .shell import ViewerShell
from .state import RunnerSettings

__all__ = ["LiveViewer"]


class LiveViewer(ViewerShell):
    """A live closed-loop simulation with controls, readouts and plots.

    Args:
        server: A running :class:`viser.ViserServer`.
        hexapod: The true plant model (also the drawing).
        settings: Initial runner settings.
        visuals: Pre-loaded URDF visuals (default: read from the model's URDF).
        start_paused: Start with the simulation paused.
        display_hz, plot_hz: Scene and plot/readout refresh rates [Hz].
        save_dir: Where "Save run" writes (default: a temporary directory made on the first
            save). File names are made here, never taken from a browser.
    """

    kind = "live"

    def __init__(self, server, hexapod: HexapodModel, settings: RunnerSettings = RunnerSettings(),
                 visuals=None, start_paused: bool = False, display_hz: float = 30.0, plot_hz: float = 10.0,
                 save_dir: str | Path | None = None):
        self.save_dir = Path(save_dir) if save_dir is not None else None
        self._saves = 0
        self.runner = SimulationRunner(hexapod, settings)
        self._notes: list = []  # divergence notifications still open
        self._notes_lock = threading.Lock()
        if start_paused:
            self.runner.pause()
        super().__init__(server, hexapod, visuals, display_hz)
        self._plot_period = 1.0 / plot_hz
        self._next_panels = 0.0
        self._syncing = ProgrammaticWrites()  # GUI writes of the server's, not a user's
        self._build_gui(self.runner.settings)
        self.runner.add_listener(self._on_runner_event)
        server.on_client_connect(self._on_connect)
        print(f"hexkit viewer: {self.runner.describe()}", flush=True)

    # ----- GUI -----
    def _build_gui(self, s: RunnerSettings) -> None:
        gui = self.server.gui
        mass_r, speed_r = mass_scale_range(), speed_range()
        with gui.add_folder("Simulation"):
            running = self.runner.snapshot().running  # label the state we start in, not only after a frame
            self.pause_button = gui.add_button("Pause" if running else "Play",
                                               icon="player-pause" if running else "player-play")
            self.reset_button = gui.add_button("Reset", icon="refresh")
            self.save_button = gui.add_button("Save run (.npz)", icon="device-floppy",
                                              hint="the last 60 s since the last reset, for --replay")
            self.scenario = gui.add_dropdown("Scenario", tuple(SCENARIOS), initial_value=s.scenario,
                                             hint="the same presets as 'hexkit scenarios' / 'hexkit simulate'")
            self.about = gui.add_markdown(self._about_text())
            self.trajectory = gui.add_dropdown("Trajectory", tuple(TRAJECTORIES), initial_value=s.trajectory)
            self.mass = gui.add_slider("Platform mass (model/true)", min=mass_r.lo, max=mass_r.hi, step=mass_r.step,
                                       initial_value=float(s.mass_scale))
            self.speed = gui.add_slider("Speed factor", min=speed_r.lo, max=speed_r.hi, step=speed_r.step,
                                        initial_value=float(s.speed))
            self.noise = gui.add_checkbox("Sensor noise", initial_value=bool(s.noise),
                                          hint="the scenario's noisy sensor, or 1 um noise and quantisation")
        self._add_panels()
        self.force_scale, self.force_input = self.display.force_scale, self.display.force_input

        self.pause_button.on_click(lambda _: self._toggle_running())
        self.reset_button.on_click(lambda _: self.runner.reset())
        self.save_button.on_click(self._on_save)
        self.scenario.on_update(self._on_scenario)
        for handle, key in ((self.trajectory, "trajectory"), (self.noise, "noise")):
            handle.on_update(self._setting_callback(handle, key))
        self.mass_input = CheckedNumber(self.mass, "Platform mass (model/true)", mass_r,
                                        lambda v: self._request_number("mass_scale", v),
                                        lambda: self.runner.requested().mass_scale)
        self.speed_input = CheckedNumber(self.speed, "Speed factor", speed_r,
                                         lambda v: self._request_number("speed", v),
                                         lambda: self.runner.requested().speed)
        self._mark_ready()

    def save_run(self) -> Path:
        """Write the recorded run (:meth:`SimulationRunner.recording`) to an ``.npz`` in
        :attr:`save_dir`; returns its path.

        Raises:
            HexkitError: nothing recorded yet, or the file cannot be written.
        """
        result = self.runner.recording()
        if result.steps == 0:
            raise HexkitError("nothing to save yet: the run has no samples since the last reset")
        if self.save_dir is None:
            self.save_dir = Path(tempfile.mkdtemp(prefix="hexkit-view-"))
        self._saves += 1
        stem = re.sub(r"[^A-Za-z0-9_.-]", "_", result.scenario)
        path = self.save_dir / f"{stem}-{time.strftime('%Y%m%d-%H%M%S')}-{self._saves}.npz"
        try:
            result.save(path)
        except OSError as exc:
            raise HexkitError(f"cannot write {path}: {exc}") from None
        print(f"hexkit viewer: saved {result.steps} samples ({result.t[-1] - result.t[0] + result.dt:.3f} s) "
              f"to {path}", flush=True)
        return path

    def _on_save(self, event) -> None:
        try:
            path = self.save_run()
        except HexkitError as exc:
            title, body, color = "Not saved", str(exc), "yellow"
        else:
            title, body, color = "Run saved", f"{path} (hexkit view --replay {path})", "green"
        if event.client is not None:
            event.client.add_notification(title, body, color=color, auto_close_seconds=10.0, with_close_button=True)

    def _about_text(self) -> str:
        """The scenario's description and the controller it runs (``Simulation.controller.name``)."""
        sc, sim = self.runner.scenario, self.runner.simulation
        return f"{sc.description}  \n**controller**: {sim.controller.name}"

    def _request_number(self, key: str, value: float) -> float:
        self.runner.request(**{key: float(value)})
        return float(value)


    def _reject(self, event, handle, previous, exc: Exception) -> None:
        """An invalid value from a browser: say so to that browser and put the widget back."""
        if event.client is not None:
            event.client.add_notification("Invalid value", str(exc), color="yellow", auto_close_seconds=6.0,
                                          with_close_button=True)
        with self._syncing():
            handle.value = previous

    def _setting_callback(self, handle, key: str):
        def callback(event) -> None:
            if self._syncing.active:
                return
            value = handle.value
            try:
                self.runner.request(**{key: value})
            except (HexkitError, TypeError, ValueError) as exc:
                self._reject(event, handle, getattr(self.runner.settings, key), exc)
        return callback

    def _on_scenario(self, event) -> None:
        if self._syncing.active:
            return
        try:
            sc = get_scenario(self.scenario.value)
            self.runner.request(scenario=sc.name)
        except (HexkitError, TypeError) as exc:
            self._reject(event, self.scenario, self.runner.settings.scenario, exc)
            return
        self._show_settings(self.runner.requested())

    def _show_settings(self, s: RunnerSettings) -> None:
        """Put the widgets on ``s`` (the scenario brings its own mass, sensor and trajectory)."""
        with self._syncing():
            self.scenario.value = s.scenario
            self.trajectory.value = s.trajectory
            self.noise.value = bool(s.noise)
        self.mass_input.set(s.mass_scale)
        self.speed_input.set(s.speed)

    def _toggle_running(self) -> None:
        self.runner.request(running=not self.runner.snapshot().running)

    # ----- events -----
    def _on_runner_event(self, kind: str, message: str) -> None:
        if kind == "diverged":
            self._close_notes()
            print(f"hexkit viewer: {message}", flush=True)
            notes = notify_all(self.server, "Simulation diverged",
                               f"{message}. Paused at the state that stopped it; Play or Reset starts over.")
            with self._notes_lock:
                self._notes.extend(notes)
        elif kind == "reset":
            self._close_notes()
        elif kind == "applied":
            self._problem = ""
            print(f"hexkit viewer: {message}", flush=True)
            self.about.content = self._about_text()
        else:
            self._problem = f"change not applied: {message}"
            print(f"hexkit viewer: {self._problem}", flush=True)
            notify_all(self.server, "Change not applied", message, color="yellow", auto_close_seconds=8.0)
            self._show_settings(self.runner.requested())

    def _close_notes(self) -> None:
        with self._notes_lock:
            notes, self._notes = self._notes, []
        for note in notes:
            try:
                note.remove()
            except Exception:  # its browser left
                pass

    def _on_connect(self, client) -> None:
        snap = self.runner.snapshot()
        if snap.diverged:
            note = client.add_notification("Simulation diverged",
                                           f"{snap.diverged}. Play or Reset starts over.",
                                           color="red", with_close_button=True)
            with self._notes_lock:
                self._notes.append(note)

    # ----- display -----
    def start(self) -> None:
        """Start the simulation and the display thread."""
        self.runner.start()
        super().start()

    def stop(self) -> None:
        """Stop both threads (idempotent). The server is the caller's to stop."""
        super().stop()
        self.runner.stop()

    def _closables(self) -> tuple:
        return (self.mass_input, self.speed_input, self.display)

    def render(self, force: bool = False) -> bool:
        """Pose the scene from the latest snapshot if it changed; returns whether it did."""
        snap = self.runner.snapshot()
        key = (snap.steps, snap.generation, snap.diverged) + self.display.key
        if not force and key == getattr(self, "_last_key", None):
            return False
        self._draw(snap.pose, snap.F, snap.ref_pose)
        self._last_key = key
        label = "Pause" if snap.running else "Play"
        if self.pause_button.label != label:
            self.pause_button.label = label
            self.pause_button.icon = "player-pause" if snap.running else "player-play"
        return True

    def refresh_panels(self) -> None:
        """Readouts and plots from the latest snapshot."""
        snap = self.runner.snapshot()
        s = snap.settings
        status = ("**DIVERGED**: " + snap.diverged) if snap.diverged else ("running" if snap.running else "paused")
        if self._problem:
            status = f"**ERROR**: {self._problem}  \n{status}"
        rows = [
            ("scenario", s.scenario + ("" if self.runner.scenario is get_scenario(s.scenario) else " (changed)")),
            ("controller", snap.controller_name),
            ("sensor", snap.sensor),
            ("sim time", fmt(snap.t, ".3f", "s")),
            ("max \\|leg error\\|", fmt(1e3 * snap.max_abs_error, ".3f", "mm")),
            ("cond(G) now", f"{fmt(snap.cond_G, '.2f')} ({snap.cond_source})"),
            ("closure residual", f"{fmt(snap.residual, '.1e', 'm')} (max {fmt(snap.max_residual, '.1e')})"),
            ("error ghost", f"x{self.scene.error_gain:g}" + ("" if self.scene.error_ghost_visible else " (hidden)")),
            ("real-time factor", f"{fmt(snap.real_time_factor, '.2f')} (target {s.speed:.2f})"),
            ("display update", f"{fmt(self.display_cost_ms, '.2f', 'ms/frame')} "
                               f"(CPU {fmt(self.display_cpu_ms, '.2f', 'ms')})"),
        ]
        text = readouts_markdown(rows, status)
        if text != self.readouts.content:
            self.readouts.content = text
        g = self.runner.hexapod.geometry
        for handle, text in ((self.legs, legs_markdown(snap.L, snap.L_ref, snap.F, g.min_length, g.max_length)),
                             (self.pose, pose_markdown(snap.pose, snap.ref_pose, self.scene.neutral_pose))):
            if text != handle.content:
                handle.content = text
        if snap.steps != getattr(self, "_plotted", None):
            self.plots.update(*self.runner.history())
            self._plotted = snap.steps

    def _frame(self, now: float) -> None:
        self.render()
        if now >= self._next_panels:
            self.refresh_panels()
            self._next_panels = now + self._plot_period

    def _show_error(self, text: str) -> None:
        self.refresh_panels()  # the status line shows self._problem
