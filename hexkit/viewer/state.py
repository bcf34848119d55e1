"""The data the simulation runner shares with the display: the user's settings and the
:class:`hexkit.sim.scenarios.Scenario` they stand for (:func:`scenario_for`), the published
:class:`Snapshot`, the rolling plot window (:class:`History`) and the real-time factor's window
(:class:`RateWindow`)."""

from __future__ import annotations

import collections
import dataclasses
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..errors import ParameterError, UnknownOptionError
from ..model.dynamics import state_to_pose_twist
from ..model.effectiveness import conditioning
from ..model.kinematics import Pose, inverse_kinematics
from ..motion.trajectories import leg_reference
from ..sim.scenarios import SCENARIOS, Scenario, get_scenario
from .presets import (
    SCENARIO_TRAJECTORY,
    TRAJECTORIES,
    describe_sensor,
    has_noise,
    mass_scale_range,
    noisy,
    quiet,
    speed_range,
)

__all__ = ["History", "RateWindow", "RunnerSettings", "Snapshot", "resolve_settings", "scenario_for",
           "validate_changes"]


@dataclass(frozen=True)
class RunnerSettings:
    """What the user chose: a scenario and the few changes the GUI makes to it (the run is
    always ``get_scenario(scenario).replace(...).simulation(hexapod)``).

    Attributes:
        scenario: Name in :data:`hexkit.sim.scenarios.SCENARIOS`.
        trajectory: Key of :data:`hexkit.viewer.presets.TRAJECTORIES` (default: the scenario's).
        mass_scale: Controller's platform mass and inertia / true ones [-]; None: the scenario's.
        speed: Target simulation seconds per wall second [-].
        noise: Sensor noise and quantisation on (:func:`hexkit.viewer.presets.noisy`) or off
            (:func:`~hexkit.viewer.presets.quiet`); None: the scenario's sensor as it is.

    The runner publishes its settings with ``mass_scale`` and ``noise`` resolved (never None).
    """

    scenario: str = "paper-nominal"
    trajectory: str = SCENARIO_TRAJECTORY
    mass_scale: float | None = None
    speed: float = 1.0
    noise: bool | None = None


def validate_changes(changes: dict) -> None:
    """Check settings values (and the runner's "running" / "reset" flags) as a browser may send
    them; numbers against the ranges the GUI widgets have.

    Raises:
        UnknownOptionError, ParameterError: naming the value and the valid choices or range.
    """
    checks = {"scenario": SCENARIOS, "trajectory": TRAJECTORIES}
    for key, choices in checks.items():
        if key in changes and (not isinstance(changes[key], str) or changes[key] not in choices):
            raise UnknownOptionError(key, str(changes[key]), choices)
    for key, r in (("mass_scale", mass_scale_range()), ("speed", speed_range())):
        if key in changes and not r.contains(changes[key]):
            raise ParameterError(key, f"must be a number from {r.text()}, got {changes[key]!r}")
    for key in ("noise", "running", "reset"):
        if key in changes and not isinstance(changes[key], bool):
            raise ParameterError(key, f"must be True or False, got {changes[key]!r}")


def resolve_settings(s: RunnerSettings) -> RunnerSettings:
    """``s`` with mass_scale and noise taken from its scenario where they are None."""
    sc = get_scenario(s.scenario)
    mass = float(sc.mass_scale) if s.mass_scale is None else float(s.mass_scale)
    noise = has_noise(sc.sensor) if s.noise is None else bool(s.noise)
    return dataclasses.replace(s, mass_scale=mass, noise=noise, speed=float(s.speed))


def scenario_for(s: RunnerSettings) -> Scenario:
    """The named scenario with the settings' changes (``Scenario.replace``); every other field
    stays the scenario's, whatever fields a Scenario has. Without changes it is the preset
    object itself."""
    sc = get_scenario(s.scenario)
    changes = {}
    if s.mass_scale != sc.mass_scale:
        changes["mass_scale"] = float(s.mass_scale)
    if TRAJECTORIES[s.trajectory] is not None:
        changes["trajectory"] = TRAJECTORIES[s.trajectory]
    if s.noise != has_noise(sc.sensor):
        changes["sensor"] = noisy(sc.sensor) if s.noise else quiet(sc.sensor)
    return sc.replace(**changes) if changes else sc


class Snapshot(NamedTuple):
    """The state published to the display, at most ``publish_hz`` times a second.

    Attributes:
        t: Simulation time [s]. steps: samples taken since the last reset.
        generation: Increments on reset or rebuild (the plots start over).
        running: Not paused. diverged: why the run stopped ("" if it did not).
        pose, ref_pose: True and reference platform pose (T_base_platform).
        L, L_ref, F: Leg lengths, their references [m] and the held forces [N], (6,) each.
        residual: Closure residual of the last step [m]; max_residual: its max since reset [m].
        cond_G: Condition number of the controller's G_n (the plant's G for controllers
            without one, see ``cond_source``).
        real_time_factor: Simulation seconds per wall second over the last second (nan while
            paused or just started).
        settings: The settings in effect. controller_name: the controller's own name
            (``Simulation.controller.name``, the ``controller`` of ``hexkit simulate``'s meta).
        sensor: The sensor model in effect, one line (:func:`hexkit.viewer.presets.describe_sensor`).

    After a divergence, t, pose, ref_pose, L and L_ref are those of the state that stopped the run
    (the one the message quotes), F the force still held.
    """

    t: float
    steps: int
    generation: int
    running: bool
    diverged: str
    pose: Pose
    ref_pose: Pose
    L: np.ndarray
    L_ref: np.ndarray
    F: np.ndarray
    residual: float
    max_residual: float
    cond_G: float
    cond_source: str
    real_time_factor: float
    settings: RunnerSettings
    controller_name: str
    sensor: str = ""

    @property
    def max_abs_error(self) -> float:
        """max_i |L_ref,i - L_i| in [m]."""
        return float(np.max(np.abs(self.L_ref - self.L)))


def snapshot_of(sim, hexapod, sample, *, generation: int, running: bool, diverged: str, max_residual: float,
                rtf: float, settings: RunnerSettings) -> Snapshot:
    """The :class:`Snapshot` of ``sim`` after ``sample`` (the last step's; None: nothing stepped
    since the last reset, the current state is shown)."""
    if sample is not None:
        pose, ref_pose, L, L_ref, F, residual, t = (sample.pose, sample.ref_pose, sample.L, sample.L_ref, sample.F,
                                                    sample.residual, sample.t)
    else:
        pose, _ = state_to_pose_twist(sim.x)
        L = inverse_kinematics(hexapod, pose, check_stroke=False).lengths
        L_ref, _, _, ref_pose = leg_reference(hexapod, sim.trajectory, sim.t, check_stroke=False)
        F, residual, t = sim.F, 0.0, sim.t
    G, source = sim.controller.last_G, "controller G_n"
    if G is None:
        G, source = sim.plant.effectiveness(), "plant G"
    return Snapshot(float(t), sim.k, generation, running, diverged, Pose(np.array(pose.position), np.array(pose.rotation)),
                    Pose(np.array(ref_pose.position), np.array(ref_pose.rotation)), np.array(L), np.array(L_ref),
                    np.array(F), float(residual), max_residual, conditioning(G).cond, source, rtf, settings,
                    sim.controller.name, describe_sensor(sim.sensor_params))


class History:
    """Fixed-size ring buffers of t [s], leg errors L_ref - L [m] and forces [N]."""

    def __init__(self, capacity: int):
        self.t = np.full(capacity, np.nan)
        self.error = np.full((capacity, 6), np.nan)
        self.F = np.full((capacity, 6), np.nan)
        self.n = 0

    def clear(self) -> None:
        self.n = 0

    def add(self, t: float, error: np.ndarray, F: np.ndarray) -> None:
        i = self.n % self.t.size
        self.t[i], self.error[i], self.F[i] = t, error, F
        self.n += 1

    def ordered(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cap = self.t.size
        if self.n <= cap:
            idx = np.arange(self.n)
        else:
            idx = (np.arange(cap) + self.n) % cap
        return self.t[idx].copy(), self.error[idx].copy(), self.F[idx].copy()


class RateWindow:
    """The real-time factor: simulated time over wall time across the last ``span`` [s] of
    (wall, sim) samples (nan until the window covers ``min_span`` [s])."""

    def __init__(self, span: float = 1.0, min_span: float = 0.2):
        self.span, self.min_span = span, min_span
        self._w: collections.deque = collections.deque()

    def clear(self) -> None:
        self._w.clear()

    def add(self, wall: float, sim: float) -> float:
        w = self._w
        w.append((wall, sim))
        while len(w) > 2 and wall - w[0][0] > self.span:
            w.popleft()
        if len(w) >= 2 and w[-1][0] - w[0][0] > self.min_span:
            return (w[-1][1] - w[0][1]) / (w[-1][0] - w[0][0])
        return float("nan")
