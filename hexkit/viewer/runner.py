""":class:`SimulationRunner`: a closed-loop :class:`hexkit.sim.simulation.Simulation` stepped in a
background thread at (up to) real time, with lock-protected settings and snapshots.

Timing: the simulation advances in fixed steps of ``sim.dt``; simulation time never depends on
wall time. The thread aims at ``sim time = speed * wall time`` from the last (re-)anchoring and
steps in chunks of at most one publishing period (1/60 s of wall time; one call of the compiled
loop, :meth:`hexkit.sim.simulation.Simulation.run`, where it applies), then publishes a
:class:`Snapshot` (at twice the display rate, so that every display frame finds a fresh one).
When it falls behind by more than ``max_lag`` [s] of simulation time it drops the debt
(re-anchors) instead of racing to catch up, so a slow machine runs slower than real time and
says so through :attr:`Snapshot.real_time_factor`.

Threads: only the runner thread touches the Simulation (or the caller of :meth:`advance` when no
thread runs). Other threads (viser's GUI callbacks) only queue changes with :meth:`request`;
the runner applies the latest value of each at the next chunk boundary, so dragging a slider
builds at most one controller per chunk.

One source of truth: the run is always ``scenario.simulation(hexapod)`` of
:attr:`SimulationRunner.scenario`, the named Scenario with the GUI's changes applied by
``Scenario.replace`` (mass scale, trajectory, sensor noise): the controller, sensor, actuator and
mass ``hexkit simulate`` gives it. A mass change mid-run swaps in the controller of such a
rebuilt simulation, a noise toggle its sensor; each sends ``("applied", describe())``.

Divergence (:class:`hexkit.errors.DivergenceError`, any other error a step raises, such as a
singular matrix in a controller) pauses the run and keeps the state it stopped at; the snapshot
shows that state (so the readouts quote the error the message quotes); listeners get
``("diverged", message)``. Play after a divergence starts over (reset) instead of diverging again
at once. A change that cannot be applied (for instance a trajectory that leaves the stroke)
keeps the current run and sends ``("error", message)``.

A noise toggle keeps the state and seeds the new sensor from the current leg motion
(:meth:`hexkit.sim.simulation.Simulation.set_sensor`), so the switch does not kick the loop.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from typing import Callable

import numpy as np

from ..errors import DivergenceError, UnknownOptionError
from ..model.loader import HexapodModel
from ..sim.engine import unsupported
from ..sim.results import SimResult
from ..sim.scenarios import Scenario, get_scenario
from ..sim.simulation import Simulation
from .presets import SCENARIO_TRAJECTORY, describe_sensor, has_noise
from .recorder import RunRecorder, sample_of
from .state import (
    History,
    RateWindow,
    RunnerSettings,
    Snapshot,
    resolve_settings,
    scenario_for,
    snapshot_of,
    validate_changes,
)

__all__ = ["SimulationRunner"]


class SimulationRunner:
    """Runs a scenario live; see the module docstring for the timing and threading contract.

    Args:
        hexapod: The true plant model.
        settings: Initial settings.
        publish_hz: Snapshot rate [Hz] (at least twice the display rate).
        history_points: Length of the rolling plot window [samples].
        history_hz: Rate at which samples enter the plot window [Hz].
        max_lag: Simulation time [s] the runner may fall behind before it re-anchors.
        record_seconds: Simulation time [s] kept for :meth:`recording` (the newest).
        clock: The wall clock the thread paces against [s] (tests pass a manual one).
    """

    def __init__(self, hexapod: HexapodModel, settings: RunnerSettings = RunnerSettings(),
                 publish_hz: float = 60.0, history_points: int = 300, history_hz: float = 60.0,
                 max_lag: float = 0.1, record_seconds: float = 60.0,
                 clock: Callable[[], float] = time.perf_counter):
        self.hexapod = hexapod
        self._clock = clock
        self.publish_period = 1.0 / publish_hz
        self.max_lag = max_lag
        self._history_hz = history_hz
        self._lock = threading.Lock()  # pending, snapshot, history, listeners
        self._sim_lock = threading.RLock()  # the Simulation itself
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._pending: dict = {}
        self._listeners: list[Callable[[str, str], None]] = []
        self._history = History(history_points)
        self._record_seconds = record_seconds
        validate_changes({k: v for k, v in dataclasses.asdict(settings).items() if v is not None})
        settings = resolve_settings(settings)
        self._settings = settings
        self._scenario_now = scenario_for(settings)
        self._sim = self._build(self._scenario_now)
        self._recorder = RunRecorder(max(1, int(round(record_seconds / self._sim.dt))))
        self._running = True
        self._diverged = ""
        self._generation = 0
        self._dirty = False  # something changed that the next snapshot must show
        self._last_sample = None
        self._max_residual = 0.0
        self._rtf = RateWindow()
        self._anchor()
        self._snapshot = self._make_snapshot()

    # ----- public API (any thread) -----
    def add_listener(self, callback: Callable[[str, str], None]) -> None:
        """Call ``callback(kind, message)`` on "diverged", "error", "applied" and "reset" (from the
        runner thread, or the caller of :meth:`advance`)."""
        with self._lock:
            self._listeners.append(callback)

    def request(self, **changes) -> None:
        """Queue changes: any :class:`RunnerSettings` field, ``running`` (bool) or ``reset``
        (True). Choosing a scenario also selects its controller, mass scale and trajectory
        unless given in the same call.

        Raises:
            UnknownOptionError, ParameterError: an invalid name or value (nothing is queued).
        """
        unknown = set(changes) - {f.name for f in dataclasses.fields(RunnerSettings)} - {"running", "reset"}
        changes = {k: v for k, v in changes.items() if not (k in ("mass_scale", "noise") and v is None)}
        if unknown:
            raise UnknownOptionError("runner setting", sorted(unknown)[0],
                                     [f.name for f in dataclasses.fields(RunnerSettings)] + ["running", "reset"])
        validate_changes(changes)
        if "scenario" in changes:  # the scenario brings its own mass, sensor and trajectory
            sc = get_scenario(changes["scenario"])
            changes.setdefault("mass_scale", float(sc.mass_scale))
            changes.setdefault("noise", has_noise(sc.sensor))
            changes.setdefault("trajectory", SCENARIO_TRAJECTORY)
        with self._lock:
            self._pending.update(changes)
        self._wake.set()

    def play(self) -> None:
        self.request(running=True)

    def pause(self) -> None:
        self.request(running=False)

    def reset(self) -> None:
        self.request(reset=True)

    def snapshot(self) -> Snapshot:
        """The latest published snapshot."""
        with self._lock:
            return self._snapshot

    def history(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The plot window, oldest first: t (n,) [s], errors L_ref - L (n, 6) [m], forces (n, 6) [N]."""
        with self._lock:
            return self._history.ordered()

    @property
    def scenario(self) -> Scenario:
        """The scenario being run: the named one with the GUI's changes (``Scenario.replace``)."""
        with self._lock:
            return self._scenario_now

    def requested(self) -> RunnerSettings:
        """The settings once the queued requests are applied (what the GUI asked for last)."""
        with self._lock:
            pending = {k: v for k, v in self._pending.items() if k not in ("running", "reset")}
            return dataclasses.replace(self._snapshot.settings, **pending)

    @property
    def settings(self) -> RunnerSettings:
        """The settings in effect (pending requests not included)."""
        return self.snapshot().settings

    def start(self) -> None:
        """Start the runner thread (idempotent)."""
        if self._thread is not None and self._thread.is_alive():
            return
        self._stop.clear()
        self._anchor()
        self._thread = threading.Thread(target=self._loop, name="hexkit-sim", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        """Stop and join the runner thread (idempotent)."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    @property
    def simulation(self) -> Simulation:
        """The Simulation being run (for inspection; only the runner thread may step it)."""
        return self._sim

    @property
    def alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def advance(self, steps: int) -> Snapshot:
        """Apply pending requests and take up to ``steps`` steps now, in the calling thread
        (tests, benchmarks; not while the thread runs). Stops early on divergence or pause."""
        with self._sim_lock:
            self._apply_pending()
            for _ in range(int(steps)):
                if not self._running or not self._step():
                    break
            self._publish()
        return self.snapshot()

    # ----- runner thread -----
    def _loop(self) -> None:
        next_publish = self._clock()
        while not self._stop.is_set():
            with self._sim_lock:
                self._apply_pending()
                if self._running:
                    now = self._clock()
                    target = self._anchor_sim + (now - self._anchor_wall) * self._settings.speed
                    if target - self._sim.t > self.max_lag:
                        self._anchor(keep_rtf=True)  # behind: drop the debt, report it through the RTF
                        target = self._sim.t + self.publish_period * self._settings.speed
                    deadline = now + self.publish_period
                    while self._running and self._sim.t < target and self._clock() < deadline:
                        n = int(math.ceil((target - self._sim.t) / self._sim.dt - 1e-9))
                        if not self._steps(max(1, min(n, self._chunk))):
                            break
                        # Hand the GIL over between steps: otherwise the display and viser's
                        # threads wait up to the 5 ms switch interval for each of their many
                        # acquisitions, and a frame takes tens of milliseconds.
                        time.sleep(0)
                now = self._clock()
                if self._dirty or (self._running and now >= next_publish):
                    self._publish()
                    next_publish = now + self.publish_period
                ahead = (self._sim.t - self._anchor_sim) / self._settings.speed - (now - self._anchor_wall)
            if not self._running:
                self._wake.wait(self.publish_period)
            elif ahead > 0:
                self._wake.wait(min(ahead, self.publish_period))
            self._wake.clear()

    def _steps(self, n: int) -> bool:
        """``n`` samples, recorded as :meth:`_step` does: one compiled call (costs 2-3 Python
        steps, then 30-70 us a sample) where the simulation allows it, else :meth:`_step`s."""
        sim = self._sim
        if n < 4 or sim.engine == "python" or unsupported(sim) is not None:
            for _ in range(n):
                if not self._step():
                    return False
            return True
        try:
            res = sim.run(n * sim.dt)
        except Exception as exc:  # e.g. the reference leaves the stroke: the run stops as in _step
            return self._failed(exc)
        if (m := res.steps):
            self._recorder.add_rows(res)
            self._max_residual = max(self._max_residual, float(res.closure_residual.max()))
            k = np.rint(res.t / sim.dt).astype(np.int64)
            with self._lock:
                for j in np.flatnonzero((k + 1) % self._decimation == 0):
                    self._history.add(res.t[j], res.L_ref[j] - res.L[j], res.F[j])
            self._last_sample = sample_of(res, m - 1, self.hexapod, sim.trajectory)
        if res.diverged:
            self._running, self._diverged, self._dirty = False, res.message, True
            self._emit("diverged", res.message)
            return False
        return True

    def _failed(self, exc: Exception) -> bool:
        """Stop the run on ``exc`` (the thread and the state stay)."""
        msg = str(exc) if isinstance(exc, DivergenceError) else f"{type(exc).__name__}: {exc}"
        self._running, self._diverged, self._dirty = False, msg, True
        if np.all(np.isfinite(self._sim.x)):
            self._last_sample = None  # show the state that stopped the run, as the message does
        self._emit("diverged", msg)
        return False

    def _step(self) -> bool:
        x = self._sim.x  # replaced, not mutated, by step()
        try:
            s = self._sim.step()
        except Exception as exc:  # the run stops, the thread and the state stay
            return self._failed(exc)
        self._last_sample = s
        self._recorder.add(s, x)
        self._max_residual = max(self._max_residual, s.residual)
        if self._sim.k % self._decimation == 0:
            with self._lock:
                self._history.add(s.t, s.L_ref - s.L, s.F)
        return True

    def _emit(self, kind: str, message: str) -> None:
        with self._lock:
            listeners = list(self._listeners)
        for cb in listeners:
            try:
                cb(kind, message)
            except Exception:  # a broken listener must not stop the simulation
                pass

    def _anchor(self, keep_rtf: bool = False) -> None:
        """Aim at sim time = anchor + speed * (wall time since now)."""
        self._anchor_wall = self._clock()
        self._anchor_sim = self._sim.t
        if not keep_rtf:
            self._rtf.clear()

    # ----- applying settings (runner thread, under _sim_lock) -----
    def _build(self, sc: Scenario) -> Simulation:
        sim = sc.simulation(self.hexapod)
        self._decimation = max(1, round(1.0 / (sim.dt * self._history_hz)))
        self._chunk = max(1, int(round(self.publish_period / sim.dt)))  # samples per compiled call at most
        return sim

    def recording(self) -> SimResult:
        """The last ``record_seconds`` of the run since the last reset or scenario change, as
        ``Simulation.run`` would have logged them (meta: the scenario's, plus controller, rate,
        hexkit version, URDF and ``"source": "hexkit view"``)."""
        with self._sim_lock:
            sim = self._sim
            meta = sim.run_meta(source="hexkit view")
            return self._recorder.result(sim.name, sim.dt, meta, bool(self._diverged), self._diverged,
                                         with_commands=sim.actuator_params is not None)

    def _dt_changed(self, sim) -> bool:
        return self._recorder.capacity != max(1, int(round(self._record_seconds / sim.dt)))

    def describe(self) -> str:
        """One line: scenario, its controller (``Simulation.controller.name``) and sensor."""
        sc, sim = self._scenario_now, self._sim
        return f"scenario {sc.name}: controller {sim.controller.name}; sensor {describe_sensor(sim.sensor_params)}"

    def _apply_pending(self) -> None:
        with self._lock:
            pending, self._pending = self._pending, {}
        if not pending:
            return
        self._dirty = True
        running = pending.pop("running", None)
        reset = pending.pop("reset", False)
        if running and self._diverged:
            reset = True  # stepping on from the state that diverged would diverge again at once
        old = self._settings
        new = dataclasses.replace(old, **pending)
        applied = dataclasses.replace(old, speed=new.speed)  # grows as each change succeeds
        changed = False
        try:
            if (new.scenario, new.trajectory) != (old.scenario, old.trajectory):
                sc = scenario_for(new)
                self._sim = self._build(sc)
                if self._dt_changed(self._sim):  # another control rate: another row count
                    self._recorder = RunRecorder(max(1, int(round(self._record_seconds / self._sim.dt))))
                applied, reset, changed = new, True, True
                with self._lock:
                    self._scenario_now = sc
            else:
                if new.mass_scale != old.mass_scale:
                    trial = dataclasses.replace(applied, mass_scale=new.mass_scale)
                    sc = scenario_for(trial)
                    self._sim.set_controller(sc.simulation(self.hexapod).controller)
                    applied, changed = trial, True
                    with self._lock:
                        self._scenario_now = sc
                if new.noise != old.noise:
                    trial = dataclasses.replace(applied, noise=new.noise)
                    sc = scenario_for(trial)
                    self._sim.set_sensor(sc.sensor)
                    applied, changed = trial, True
                    with self._lock:
                        self._scenario_now = sc
        except Exception as exc:  # HexkitError mostly; the run goes on with what did apply
            self._emit("error", f"could not apply {', '.join(sorted(pending))}: {exc}")
        self._settings = applied
        if changed:
            self._emit("applied", self.describe())
        if reset:
            self._emit("reset", "")
            self._sim.reset()
            self._recorder.clear()
            self._diverged, self._last_sample, self._max_residual = "", None, 0.0
            self._generation += 1
            with self._lock:
                self._history.clear()
        if running is not None:
            self._running = running
            if running:
                self._diverged = ""
        self._anchor()

    # ----- snapshots -----
    def _make_snapshot(self) -> Snapshot:
        rtf = self._rtf.add(self._clock(), self._sim.t) if self._running else float("nan")
        return snapshot_of(self._sim, self.hexapod, self._last_sample, generation=self._generation,
                           running=self._running, diverged=self._diverged, max_residual=self._max_residual,
                           rtf=rtf, settings=self._settings)

    def _publish(self) -> None:
        snap = self._make_snapshot()
        with self._lock:
            self._snapshot = snap
        self._dirty = False
