""":class:`LiveViewer`: the GUI and the display loop of a live simulation on a viser server.

The simulation runs in a :class:`hexkit.viewer.runner.SimulationRunner` thread. A display
thread reads its latest snapshot about 30 times a second and poses the scene (one
``server.atomic()`` block per frame); readouts and plots are refreshed at about 10 Hz. GUI
callbacks (viser's thread pool) only queue requests to the runner. All browsers share one
simulation and one GUI state; any of them may join or leave at any time.
"""

from __future__ import annotations

import collections
import contextlib
import threading
import time

from ..errors import HexkitError
from ..model import HexapodModel
from ..scenarios import SCENARIOS, get_scenario
from .panels import PlotPanel, fmt, notify_all, readouts_markdown
from .presets import CONTROLLER_VARIANTS, MASS_SCALE_RANGE, SCENARIO_TRAJECTORY, TRAJECTORIES, variant_for
from .runner import RunnerSettings, SimulationRunner
from .scene import HexapodScene

__all__ = ["LiveViewer", "setup_scene"]


def setup_scene(server) -> None:
    """z up, a ground grid under the base plate, a camera that frames the SRS, no shadows
    (software WebGL spends a third of its time on the shadow pass; "Shadows" turns them on)."""
    server.scene.set_up_direction("+z")
    server.scene.configure_default_lights(cast_shadow=False)
    server.scene.add_grid("/ground", width=10.0, height=10.0, cell_size=0.5, position=(0.0, 0.0, -0.101))
    server.initial_camera.position = (5.2, -5.2, 3.6)
    server.initial_camera.look_at = (0.0, 0.0, 1.3)


class LiveViewer:
    """A live closed-loop simulation with controls, readouts and plots.

    Args:
        server: A running :class:`viser.ViserServer`.
        hexapod: The true plant model (also the drawing).
        settings: Initial runner settings.
        visuals: Pre-loaded URDF visuals (default: read from the model's URDF).
        start_paused: Start with the simulation paused.
        display_hz, plot_hz: Scene and plot/readout refresh rates [Hz].
    """

    def __init__(self, server, hexapod: HexapodModel, settings: RunnerSettings = RunnerSettings(),
                 visuals=None, start_paused: bool = False, display_hz: float = 30.0, plot_hz: float = 10.0):
        self.server = server
        self.runner = SimulationRunner(hexapod, settings)
        if start_paused:
            self.runner.pause()
        setup_scene(server)
        self.scene = HexapodScene(server.scene, hexapod, visuals)
        self._display_period, self._plot_period = 1.0 / display_hz, 1.0 / plot_hz
        self._local = threading.local()  # .syncing: inside a programmatic GUI write
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.frame_costs = collections.deque(maxlen=300)  # scene update per frame, wall time [s]
        self.frame_cpu = collections.deque(maxlen=300)  # the same, CPU time of the display thread [s]
        self.frames_drawn = 0
        self._build_gui(settings)
        self.runner.add_listener(self._on_runner_event)
        server.on_client_connect(self._on_connect)

    # ----- GUI -----
    def _build_gui(self, s: RunnerSettings) -> None:
        gui = self.server.gui
        with gui.add_folder("Simulation"):
            running = self.runner.snapshot().running  # label the state we start in, not only after a frame
            self.pause_button = gui.add_button("Pause" if running else "Play",
                                               icon="player-pause" if running else "player-play")
            self.reset_button = gui.add_button("Reset", icon="refresh")
            self.scenario = gui.add_dropdown("Scenario", tuple(SCENARIOS), initial_value=s.scenario)
            self.trajectory = gui.add_dropdown("Trajectory", tuple(TRAJECTORIES), initial_value=s.trajectory)
            self.controller = gui.add_dropdown("Controller", tuple(CONTROLLER_VARIANTS), initial_value=s.controller)
            self.mass = gui.add_slider("Platform mass (model/true)", min=MASS_SCALE_RANGE[0], max=MASS_SCALE_RANGE[1],
                                       step=0.05, initial_value=float(s.mass_scale))
            self.speed = gui.add_slider("Speed factor", min=0.1, max=2.0, step=0.1, initial_value=float(s.speed))
            self.noise = gui.add_checkbox("Sensor noise (1 um)", initial_value=s.noise)
        with gui.add_folder("Display", expand_by_default=False):
            self.show_reference = gui.add_checkbox("Reference pose (ghost)", initial_value=True)
            self.colour_forces = gui.add_checkbox("Colour legs by force", initial_value=False)
            self.force_scale = gui.add_number("Force colour scale [kN]", initial_value=30.0, min=1.0, max=1000.0,
                                              step=1.0)
            self.shadows = gui.add_checkbox("Shadows", initial_value=False)
        with gui.add_folder("Readouts"):
            self.readouts = gui.add_markdown(readouts_markdown([]))
        self.plots = PlotPanel(gui)

        self.pause_button.on_click(lambda _: self._toggle_running())
        self.reset_button.on_click(lambda _: self.runner.reset())
        self.scenario.on_update(self._on_scenario)
        for handle, key in ((self.trajectory, "trajectory"), (self.controller, "controller"),
                            (self.mass, "mass_scale"), (self.speed, "speed"), (self.noise, "noise")):
            handle.on_update(self._setting_callback(handle, key))
        self.show_reference.on_update(lambda e: setattr(self.scene, "reference_visible", bool(e.target.value)))
        self.colour_forces.on_update(lambda e: setattr(self.scene, "force_colouring", bool(e.target.value)))
        self.force_scale.on_update(self._on_force_scale)
        self.shadows.on_update(
            lambda e: self.server.scene.configure_default_lights(cast_shadow=bool(e.target.value)))

    @contextlib.contextmanager
    def _syncing(self):
        self._local.syncing = True
        try:
            yield
        finally:
            self._local.syncing = False

    def _is_sync(self) -> bool:
        return getattr(self._local, "syncing", False)

    def _reject(self, event, handle, previous, exc: Exception) -> None:
        """An invalid value from a browser: say so to that browser and put the widget back."""
        if event.client is not None:
            event.client.add_notification("Invalid value", str(exc), color="yellow", auto_close_seconds=6.0)
        with self._syncing():
            handle.value = previous

    def _setting_callback(self, handle, key: str):
        def callback(event) -> None:
            if self._is_sync():
                return
            value = handle.value
            try:
                if key in ("mass_scale", "speed") and not isinstance(value, bool):
                    value = float(value)  # viser may hand over an int
                self.runner.request(**{key: value})
            except (HexkitError, TypeError, ValueError) as exc:
                self._reject(event, handle, getattr(self.runner.settings, key), exc)
        return callback

    def _on_scenario(self, event) -> None:
        if self._is_sync():
            return
        try:
            sc = get_scenario(self.scenario.value)
            self.runner.request(scenario=sc.name)
        except (HexkitError, TypeError) as exc:
            self._reject(event, self.scenario, self.runner.settings.scenario, exc)
            return
        with self._syncing():  # the scenario brings its own controller, mass and trajectory
            self.controller.value = variant_for(sc)
            self.mass.value = float(sc.mass_scale)
            self.trajectory.value = SCENARIO_TRAJECTORY

    def _on_force_scale(self, event) -> None:
        if self._is_sync():
            return
        v = self.force_scale.value
        if not (isinstance(v, (int, float)) and 0 < v < float("inf")):
            self._reject(event, self.force_scale, self.scene.force_scale / 1e3,
                         ValueError(f"force colour scale must be a number > 0 kN, got {v!r}"))
            return
        self.scene.force_scale = 1e3 * float(v)

    def _toggle_running(self) -> None:
        self.runner.request(running=not self.runner.snapshot().running)

    # ----- events -----
    def _on_runner_event(self, kind: str, message: str) -> None:
        if kind == "diverged":
            notify_all(self.server, "Simulation diverged",
                       f"{message}. Paused with the last good state kept; press Reset, then Play, to start over.")
        else:
            notify_all(self.server, "Change not applied", message, color="yellow", auto_close_seconds=8.0)

    def _on_connect(self, client) -> None:
        snap = self.runner.snapshot()
        if snap.diverged:
            client.add_notification("Simulation diverged", f"{snap.diverged}. Press Reset, then Play, to start over.",
                                    color="red", with_close_button=True)

    # ----- display -----
    def start(self) -> None:
        """Start the simulation and the display thread."""
        self.runner.start()
        if self._thread is None:
            self._stop.clear()
            self._thread = threading.Thread(target=self._display_loop, name="hexkit-display", daemon=True)
            self._thread.start()

    def stop(self) -> None:
        """Stop both threads (idempotent). The server is the caller's to stop."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
            self._thread = None
        self.runner.stop()

    @property
    def display_cost_ms(self) -> float:
        """Mean wall time of a scene update over the recent frames [ms] (nan before the first);
        includes waiting for the GIL while the simulation thread runs."""
        costs = list(self.frame_costs)
        return 1e3 * sum(costs) / len(costs) if costs else float("nan")

    @property
    def display_cpu_ms(self) -> float:
        """Mean CPU time of a scene update over the recent frames [ms] (nan before the first)."""
        costs = list(self.frame_cpu)
        return 1e3 * sum(costs) / len(costs) if costs else float("nan")

    def render(self, force: bool = False) -> bool:
        """Pose the scene from the latest snapshot if it changed; returns whether it did."""
        snap = self.runner.snapshot()
        key = (snap.steps, snap.generation, self.scene.force_colouring, self.scene.force_scale)
        if not force and key == getattr(self, "_last_key", None):
            return False
        t0, c0 = time.perf_counter(), time.thread_time()
        with self.server.atomic():
            self.scene.update(snap.pose, snap.F, snap.ref_pose)
        self.frame_cpu.append(time.thread_time() - c0)
        self.frame_costs.append(time.perf_counter() - t0)
        self.frames_drawn += 1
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
        rows = [
            ("sim time", fmt(snap.t, ".3f", "s")),
            ("max \\|leg error\\|", fmt(1e3 * snap.max_abs_error, ".3f", "mm")),
            ("cond(G) now", f"{fmt(snap.cond_G, '.2f')} ({snap.cond_source})"),
            ("closure residual", f"{fmt(snap.residual, '.1e', 'm')} (max {fmt(snap.max_residual, '.1e')})"),
            ("real-time factor", f"{fmt(snap.real_time_factor, '.2f')} (target {s.speed:.2f})"),
            ("display update", f"{fmt(self.display_cost_ms, '.2f', 'ms/frame')} "
                               f"(CPU {fmt(self.display_cpu_ms, '.2f', 'ms')})"),
            ("controller", snap.controller_name),
        ]
        text = readouts_markdown(rows, status)
        if text != self.readouts.content:
            self.readouts.content = text
        if snap.steps != getattr(self, "_plotted", None):
            self.plots.update(*self.runner.history())
            self._plotted = snap.steps

    def _display_loop(self) -> None:
        next_frame = next_panels = time.perf_counter()
        while not self._stop.is_set():
            start = time.perf_counter()
            try:
                self.render()
                if start >= next_panels:
                    self.refresh_panels()
                    next_panels = start + self._plot_period
            except Exception as exc:  # keep displaying; a removed handle during shutdown, say
                if self._stop.is_set():
                    break
                notify_all(self.server, "Display error", f"{type(exc).__name__}: {exc}", color="yellow",
                           auto_close_seconds=8.0)
                self._stop.wait(1.0)
            # A fixed frame clock: a slow frame shortens the next wait; a stall skips frames.
            next_frame += self._display_period
            now = time.perf_counter()
            if next_frame < now - self._display_period:
                next_frame = now
            self._stop.wait(max(0.0, next_frame - now))
