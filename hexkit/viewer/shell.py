""":class:`ViewerShell`: what the live and the replay viewer share.

- the scene set-up (:func:`setup_scene`) and the :class:`~hexkit.viewer.scene.HexapodScene`;
- the Display, Readouts, "Legs and pose" and Plots folders, in that order, after the viewer's
  own controls;
- the readiness marker: the last GUI element, an empty hidden ``<span>`` with the attribute
  :data:`READY_ATTRIBUTE` (value ``"live"`` or ``"replay"``). viser sends a browser the GUI in
  the order it was built, on the websocket that also carries the scene, so once the marker is in
  the page's DOM every control and every scene node has arrived (drawing the first WebGL frame
  may take longer). Tests and benchmarks wait on it (:mod:`hexkit.viewer.headless`);
- one display thread on a fixed frame clock (a slow frame shortens the next wait, a stall skips
  frames), timing each scene update in wall and CPU time;
- errors of that thread kept in :attr:`ViewerShell.last_error`, printed, notified to every
  browser once per distinct message and shown in the readouts; the thread goes on.
"""

from __future__ import annotations

import collections
import contextlib
import threading
import time

from ..model.loader import HexapodModel
from .display import DisplayControls
from .panels import PlotPanel, notify_all, readouts_markdown
from .scene import HexapodScene

__all__ = ["READY_ATTRIBUTE", "ViewerShell", "setup_scene"]

READY_ATTRIBUTE = "data-hexkit-ready"
_ERROR_BACKOFF = 0.1  # [s] between frames after an error, so a broken frame does not spin


def setup_scene(server) -> None:
    """z up, a ground grid under the base plate, a camera that frames the SRS, no shadows
    (software WebGL spends a third of its time on the shadow pass; "Shadows" turns them on)."""
    server.scene.set_up_direction("+z")
    server.scene.configure_default_lights(cast_shadow=False)
    server.scene.add_grid("/ground", width=10.0, height=10.0, cell_size=0.5, position=(0.0, 0.0, -0.101))
    # A wide coarse grid as a horizon for the pilot's-eye camera.
    server.scene.add_grid("/ground_far", width=80.0, height=80.0, cell_size=4.0, section_size=20.0,
                          position=(0.0, 0.0, -0.102))
    server.initial_camera.position = (5.2, -5.2, 3.6)
    server.initial_camera.look_at = (0.0, 0.0, 1.3)


class ViewerShell:
    """Base of :class:`~hexkit.viewer.live.LiveViewer` and :class:`~hexkit.viewer.replay.ReplayViewer`.

    A subclass builds its own controls, then calls :meth:`_add_panels` and :meth:`_mark_ready`;
    it implements :meth:`_frame` (one display tick), :meth:`_show_error` and :meth:`_closables`.

    Args:
        server: A running :class:`viser.ViserServer`.
        hexapod: The model drawn.
        visuals: Pre-loaded URDF visuals (default: read from the model's URDF).
        display_hz: Scene refresh rate [Hz].
    """

    kind = "viewer"  # the readiness marker's value
    error_title = "Display error"

    def __init__(self, server, hexapod: HexapodModel, visuals=None, display_hz: float = 30.0):
        self.server = server
        self._period = 1.0 / display_hz
        self.last_error: Exception | None = None
        self._problem = ""  # last error (or refused change) shown, notified once per distinct text
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.frame_costs = collections.deque(maxlen=300)  # scene update per frame, wall time [s]
        self.frame_cpu = collections.deque(maxlen=300)  # the same, CPU time of the display thread [s]
        self.frames_drawn = 0
        setup_scene(server)
        self.scene = HexapodScene(server.scene, hexapod, visuals)

    # ----- GUI -----
    def _add_panels(self) -> None:
        gui = self.server.gui
        self.display = DisplayControls(self.server, self.scene)
        with gui.add_folder("Readouts"):
            self.readouts = gui.add_markdown(readouts_markdown([]))
        with gui.add_folder("Legs and pose", expand_by_default=False):
            self.legs = gui.add_markdown("")
            self.pose = gui.add_markdown("")
        self.plots = PlotPanel(gui)

    def _mark_ready(self) -> None:
        self.server.gui.add_html(f'<span {READY_ATTRIBUTE}="{self.kind}" hidden></span>')

    # ----- drawing -----
    def _draw(self, pose, F, ref_pose) -> None:
        """Pose the scene in one ``server.atomic()`` block, timed."""
        t0, c0 = time.perf_counter(), time.thread_time()
        with self.server.atomic():
            self.scene.update(pose, F, ref_pose)
            self.display.drawn(pose)
        self.frame_cpu.append(time.thread_time() - c0)
        self.frame_costs.append(time.perf_counter() - t0)
        self.frames_drawn += 1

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

    # ----- thread -----
    def start(self) -> None:
        """Start the display thread (idempotent)."""
        if self._thread is None:
            self._stop.clear()
            self._thread = threading.Thread(target=self._loop, name=f"hexkit-{self.kind}", daemon=True)
            self._thread.start()

    def stop(self) -> None:
        """Stop the display thread (idempotent). The server is the caller's to stop."""
        self._stop.set()
        for field in self._closables():
            field.close()
        if self._thread is not None:
            self._thread.join(5.0)
            self._thread = None

    def _loop(self) -> None:
        next_frame = time.perf_counter()
        while not self._stop.is_set():
            try:
                self._frame(time.perf_counter())
            except Exception as exc:  # keep displaying; a removed handle during shutdown, say
                if self._stop.is_set():
                    break
                self._report(exc)
                self._stop.wait(_ERROR_BACKOFF)
            next_frame += self._period
            now = time.perf_counter()
            if next_frame < now - self._period:
                next_frame = now
            self._stop.wait(max(0.0, next_frame - now))

    def _report(self, exc: Exception) -> None:
        """An error of the display thread: kept, printed, notified (once per distinct message) and
        shown in the readouts."""
        self.last_error = exc
        text = f"{type(exc).__name__}: {exc}"
        if text == self._problem:
            return
        self._problem = text
        where = self._error_context()
        print(f"hexkit viewer: {self.error_title.lower()}{' ' + where if where else ''}: {text}", flush=True)
        notify_all(self.server, self.error_title, f"{where}: {text}" if where else text, color="red")
        with contextlib.suppress(Exception):  # the GUI itself may be what is broken
            self._show_error(text)

    # ----- for subclasses -----
    def _frame(self, now: float) -> None:
        raise NotImplementedError

    def _show_error(self, text: str) -> None:
        raise NotImplementedError

    def _error_context(self) -> str:
        return ""

    def _closables(self) -> tuple:
        return (self.display,)
