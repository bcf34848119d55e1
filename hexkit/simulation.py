"""Sampled-data closed loop: a controller at a fixed rate (default 1000 Hz) on the constrained
plant, forces held over each period (zero-order hold), the plant integrated by RK4
(:meth:`hexkit.dynamics.ConstrainedDynamics.step`, one step per control period, or
``substeps`` equal steps).

Simulation time is independent of wall time. Two starts (``start``):

- ``"reference"`` (the ideal loop): at t = 0 the plant sits on the reference pose and twist,
  the actuators hold the force the *true* plant needs to follow the reference acceleration,
  and the sensor history is seeded as if the legs had followed the reference before t = 0, so
  the run starts without any transient. An idealisation: no real controller knows that force.
- ``"rest"`` (the SRS-like loop): the plant is at rest at the reference pose of t = 0 (the
  neutral pose for a :class:`hexkit.trajectories.FadeIn` reference), the actuators hold the
  static force that ``trim_hexapod`` (the controller's nominal model) says holds it there, and
  the sensor has been reading the resting legs. A mass mismatch then shows as a start transient.

Actuator limits (``force_limit``, ``velocity_limit``, per leg, e.g. the URDF's ``effort`` and
``velocity`` of the prismatic joints, :meth:`hexkit.model.HexapodModel.actuator_limits`): the
force limit clips the command (before any actuator dynamics); the velocity limit is monitored,
not imposed: the summary counts the samples where a leg moved faster. What physically limits
the speed of a hydraulic leg is its valve's flow, and the hydraulic actuator model has that
(:class:`hexkit.actuators.HydraulicParams`: about 1.44 m/s unloaded with the default valve,
against the SRS URDF's 1.5 m/s); a penalty force standing in for it would either be too soft
to hold the limit against INDI, which compensates any force it sees, or too stiff for the
explicit RK4 step.

A run stops, keeping what it logged, when it diverges: a non-finite value, a leg outside its
stroke, or a leg error above ``divergence_limit``.

With an actuator model (:mod:`hexkit.actuators`) the *command* is held over the period and the
applied force evolves inside it: for the lag model the plant's RK4 stages evaluate its
closed-form response at their own times; the hydraulic model's state is integrated with the
plant state by one joint RK4 (:func:`hexkit.actuators.rk4_coupled`), since its pressure depends
on the leg velocity. ``Sample.F`` and ``SimResult.F`` are then the applied force averaged over
[t_k, t_k+1) (what the legs get; for a held force that is the force itself, so the row meaning
of DESIGN.md is kept), ``F_cmd`` the command issued at t_k. Without an actuator model they are
the same array, as before. ``Simulation.F`` is the force applied at the current time.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .actuators import ActuatorParams, HydraulicActuator, make_actuator, rk4_coupled
from .controllers.base import Controller, ReferenceSample
from .dynamics import ConstrainedDynamics, make_plant, state_from_pose, state_to_pose_twist
from .errors import DivergenceError, HexkitError, ParameterError, StrokeError, UnknownOptionError
from .kinematics import Pose, Twist, configuration, inverse_kinematics, leg_jacobian
from .model import HexapodModel
from .params import FrictionParams
from .sensors import LegSensor, SensorParams
from .trajectories import Trajectory, leg_reference, platform_reference, sample_leg_reference

__all__ = ["STARTS", "Sample", "SimResult", "Simulation", "saturation_notes"]

STARTS = ("reference", "rest")


def _limit(value, name: str) -> np.ndarray | None:
    """An actuator limit as a (6,) array of finite positive numbers, or None."""
    if value is None:
        return None
    arr = np.broadcast_to(np.asarray(value, dtype=float), (6,)) if np.ndim(value) == 0 else np.asarray(value, dtype=float)
    if arr.shape != (6,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ParameterError(name, f"must be None, or a finite number > 0 (or six of them), got {value!r}")
    return arr.copy()


class Sample(NamedTuple):
    """One control sample k: state at t_k and the force held over [t_k, t_k+1).

    Attributes:
        t: [s]. L, Ld: true leg lengths and rates (6,). L_ref, Ld_ref: references (6,).
        F: applied forces (6,) [N], mean over [t_k, t_k+1). pose, twist: true platform state.
        ref_pose: reference pose.
        residual: closure residual of the plant configuration [m].
        F_cmd: force command issued at t_k (6,) [N] (equals F without an actuator model).
    """

    t: float
    L: np.ndarray
    Ld: np.ndarray
    L_ref: np.ndarray
    Ld_ref: np.ndarray
    F: np.ndarray
    pose: Pose
    twist: object
    ref_pose: Pose
    residual: float
    F_cmd: np.ndarray | None = None


_ARRAYS = ("t", "L", "Ldot", "L_ref", "Ldot_ref", "F", "platform_position", "platform_quat_xyzw",
           "platform_velocity", "platform_omega", "closure_residual")


@dataclass
class SimResult:
    """Time histories of a run, one row per control sample k (state at t_k, force over
    [t_k, t_k+1)). Shapes (N,) or (N, 6) / (N, 3) / (N, 4); SI units.

    Attributes:
        scenario: Name of the scenario (or "custom").
        dt: Control period [s].
        t, L, Ldot, L_ref, Ldot_ref, F: times [s], true leg lengths [m] and rates [m/s], their
            references, forces [N].
        platform_position, platform_quat_xyzw, platform_velocity, platform_omega: platform
            origin [m] and orientation in the base frame, origin velocity [m/s], angular
            velocity [rad/s], base frame.
        closure_residual: closure gap of the plant configuration per sample [m].
        F_cmd: force commands [N] (N, 6) when the run had an actuator model (F is then the applied
            force averaged over the period), else None. Saved as the optional npz key ``F_cmd``.
        diverged: whether the run stopped early; message: why.
        wall_time: [s]. meta: scenario, parameters, controller, hexkit version.
        saturation: actuator limits and how often they were reached (see :meth:`summary`).
        extras: further time histories, name -> array with one row per sample (e.g. the
            aircraft cues of a ``hexkit cue --simulate`` run), saved as npz keys ``extra_<name>``.
    """

    scenario: str
    dt: float
    t: np.ndarray
    L: np.ndarray
    Ldot: np.ndarray
    L_ref: np.ndarray
    Ldot_ref: np.ndarray
    F: np.ndarray
    platform_position: np.ndarray
    platform_quat_xyzw: np.ndarray
    platform_velocity: np.ndarray
    platform_omega: np.ndarray
    closure_residual: np.ndarray
    diverged: bool = False
    message: str = ""
    wall_time: float = 0.0
    meta: dict = field(default_factory=dict)
    F_cmd: np.ndarray | None = None
    saturation: dict = field(default_factory=dict)
    extras: dict = field(default_factory=dict)

    @property
    def error(self) -> np.ndarray:
        """Leg tracking error L_ref - L, (N, 6), [m]."""
        return self.L_ref - self.L

    @property
    def steps(self) -> int:
        return int(self.t.size)

    def summary(self) -> dict:
        """The JSON summary of DESIGN.md section 5 (SI units in key names)."""
        e = np.abs(self.error) if self.steps else np.zeros((1, 6))
        return {
            "scenario": self.scenario,
            "duration_s": float(self.steps * self.dt),
            "dt_s": float(self.dt),
            "steps": self.steps,
            "max_abs_leg_error_m": float(e.max()),
            "rms_leg_error_m": float(np.sqrt(np.mean(e**2))),
            "max_abs_leg_error_per_leg_m": [float(x) for x in e.max(axis=0)],
            "max_abs_force_N": float(np.abs(self.F).max()) if self.steps else 0.0,
            "max_closure_residual_m": float(self.closure_residual.max()) if self.steps else 0.0,
            "wall_time_s": float(self.wall_time),
            "diverged": bool(self.diverged),
            "message": self.message,
            "max_abs_leg_rate_m_per_s": float(np.abs(self.Ldot).max()) if self.steps else 0.0,
            "force_limit_N": self.saturation.get("force_limit_N"),
            "force_saturated_samples": int(self.saturation.get("force_saturated_samples", 0)),
            "velocity_limit_m_per_s": self.saturation.get("velocity_limit_m_per_s"),
            "velocity_limited_samples": int(self.saturation.get("velocity_limited_samples", 0)),
            "plant": self.saturation.get("plant", self.meta.get("plant", "pinocchio")),
            "plant_checks": int(self.saturation.get("plant_checks", 0)),
            "max_plant_mismatch": float(self.saturation.get("max_plant_mismatch", 0.0)),
        }

    def save(self, path: str | Path) -> Path:
        """Write an ``.npz`` atomically (:func:`hexkit.io.save_npz`: unique temporary file, then rename)."""
        from .io import save_npz

        meta = dict(self.meta, scenario=self.scenario, dt_s=self.dt, diverged=self.diverged, message=self.message,
                    wall_time_s=self.wall_time, saturation=self.saturation)
        extra = {} if self.F_cmd is None else {"F_cmd": self.F_cmd}
        for name, arr in self.extras.items():
            arr = np.asarray(arr, dtype=float)
            if not (name.isidentifier() and arr.ndim >= 1 and arr.shape[0] == self.steps):
                raise HexkitError(f"extra array {name!r} must be named like an identifier and have one row per "
                                  f"sample ({self.steps}), got shape {arr.shape}")
            extra[f"extra_{name}"] = arr
        return save_npz(path, **{k: getattr(self, k) for k in _ARRAYS}, **extra, meta=json.dumps(meta))

    @classmethod
    def load(cls, path: str | Path) -> "SimResult":
        """Read a file written by :meth:`save`."""
        path = Path(path)
        if not path.is_file():
            raise HexkitError(f"result file not found: {path}")
        import zipfile
        import zlib

        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in _ARRAYS}
                F_cmd = z["F_cmd"] if "F_cmd" in z.files else None
                extras = {k[len("extra_"):]: z[k] for k in z.files if k.startswith("extra_")}
                meta = json.loads(str(z["meta"]))
        except (KeyError, ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            # BadZipFile / zlib.error / EOFError: a truncated or corrupted file (an interrupted copy)
            detail = "it holds no arrays of a hexkit run" if "pickle" in str(exc) else str(exc) or type(exc).__name__
            raise HexkitError(f"{path}: not a hexkit result file (.npz written by hexkit simulate/paper), or it is "
                              f"truncated or corrupted: {detail}") from None
        n = arrays["t"].shape[0] if arrays["t"].ndim == 1 else -1
        widths = {"L": 6, "Ldot": 6, "L_ref": 6, "Ldot_ref": 6, "F": 6, "platform_position": 3,
                  "platform_quat_xyzw": 4, "platform_velocity": 3, "platform_omega": 3, "closure_residual": None}
        for k, w in widths.items():
            want = (n,) if w is None else (n, w)
            if n < 0 or arrays[k].shape != want or not np.issubdtype(arrays[k].dtype, np.floating):
                raise HexkitError(f"{path}: array {k!r} has shape {arrays[k].shape} and type {arrays[k].dtype}, "
                                  f"expected {want} floats; not a consistent hexkit result file")
        if not isinstance(meta, dict):
            raise HexkitError(f"{path}: its 'meta' entry is not a JSON object; not a hexkit result file")
        for k, arr in extras.items():
            if arr.ndim < 1 or arr.shape[0] != n or not np.issubdtype(arr.dtype, np.floating):
                raise HexkitError(f"{path}: extra array {k!r} has shape {arr.shape}, expected {n} rows of floats")
        return cls(scenario=meta.get("scenario", "?"), dt=float(meta.get("dt_s", 0.0)), **arrays,
                   diverged=bool(meta.get("diverged", False)), message=meta.get("message", ""),
                   wall_time=float(meta.get("wall_time_s", 0.0)), meta=meta, F_cmd=F_cmd,
                   saturation=dict(meta.get("saturation") or {}), extras=extras)


class Simulation:
    """A closed-loop run that can be stepped sample by sample (the viewer) or run whole.

    Args:
        hexapod: The true plant model.
        controller: Any :class:`hexkit.controllers.Controller`.
        trajectory: Platform reference.
        rate_hz: Control rate [Hz]; the plant takes ``substeps`` RK4 steps per period.
        sensor: Leg-length sensor model.
        friction: Joint friction of the true plant (None: frictionless).
        divergence_limit: Leg error [m] beyond which the run counts as diverged.
        actuator: Actuator model between command and leg force (None: ideal force generators).
        substeps: RK4 plant steps per control period (>= 1; 1 is the paper's set-up).
        start: "reference" (on the reference, true trim force) or "rest" (see the module docstring).
        trim_hexapod: The model whose static force holds the plant at a "rest" start (the
            controller's nominal model; default: the true one).
        force_limit, velocity_limit: Actuator limits [N], [m/s], scalar or (6,) (None: none).
        plant: "kernel" (the compiled reduced-coordinate plant, :class:`hexkit.dynamics.ReducedDynamics`)
            or "pinocchio" (``pin.constraintDynamics``, :class:`hexkit.dynamics.ConstrainedDynamics`).
        verify_every: With the kernel plant, compare its state derivative with
            ``pin.constraintDynamics`` every this many samples (0: never; default 1000, once per
            simulated second at 1 kHz); a relative disagreement above ``verify_tol`` stops the run.
        verify_tol: That tolerance (relative to the largest derivative component).
        engine: How :meth:`run` steps: "auto" (the compiled loop of :mod:`hexkit.engine` when
            the set-up allows it, else the Python loop), "compiled" (refuse a set-up it cannot
            run) or "python" (:meth:`step` per sample). :meth:`step` is always the Python loop.
    """

    def __init__(self, hexapod: HexapodModel, controller: Controller, trajectory: Trajectory,
                 rate_hz: float = 1000.0, sensor: SensorParams = SensorParams(),
                 friction: FrictionParams | None = None, divergence_limit: float = 0.1,
                 name: str = "custom", meta: dict | None = None, actuator: ActuatorParams | None = None,
                 substeps: int = 1, start: str = "reference", trim_hexapod: HexapodModel | None = None,
                 force_limit=None, velocity_limit=None, plant: str = "kernel", verify_every: int = 1000,
                 verify_tol: float = 1e-9, engine: str = "auto"):
        if not (np.isfinite(rate_hz) and rate_hz > 0):
            raise ParameterError("rate_hz", f"must be finite and > 0, got {rate_hz!r}")
        if isinstance(substeps, bool) or not (isinstance(substeps, int) and substeps >= 1):
            raise ParameterError("substeps", f"must be an int >= 1, got {substeps!r}")
        if actuator is not None and not isinstance(actuator, ActuatorParams):
            raise ParameterError("actuator", f"must be None or an ActuatorParams, got {type(actuator).__name__}")
        self.actuator_params, self.substeps = actuator, substeps
        if not (np.isfinite(divergence_limit) and divergence_limit > 0):
            raise ParameterError("divergence_limit", f"must be finite and > 0, got {divergence_limit!r}")
        self.hexapod, self.controller, self.trajectory = hexapod, controller, trajectory
        self.dt = 1.0 / rate_hz
        self.sensor_params = sensor
        if isinstance(verify_every, bool) or not (isinstance(verify_every, int) and verify_every >= 0):
            raise ParameterError("verify_every", f"must be an int >= 0, got {verify_every!r}")
        if not (isinstance(verify_tol, (int, float)) and np.isfinite(verify_tol) and verify_tol > 0):
            raise ParameterError("verify_tol", f"must be a finite number > 0, got {verify_tol!r}")
        self.plant = make_plant(hexapod, friction, plant)
        self.plant_name = plant
        self.verify_every, self.verify_tol = verify_every if plant == "kernel" else 0, float(verify_tol)
        self._reference_plant = ConstrainedDynamics(hexapod, friction) if self.verify_every else None
        self.divergence_limit = divergence_limit
        self.name, self.meta = name, dict(meta or {})
        if start not in STARTS:
            raise UnknownOptionError("start", start, STARTS)
        self.start, self.trim_hexapod = start, trim_hexapod or hexapod
        self.force_limit = _limit(force_limit, "force_limit")
        self.velocity_limit = _limit(velocity_limit, "velocity_limit")
        from .engine import ENGINES

        if engine not in ENGINES:
            raise UnknownOptionError("engine", engine, ENGINES)
        self.engine = engine
        self.reset()

    def reset(self) -> None:
        """Back to t = 0: on the reference, or at rest at its initial pose (``start``)."""
        self.k = 0
        self._ref_chunk = None
        self.n_force_saturated = self.n_velocity_limited = 0
        self.n_verified, self.max_mismatch = 0, 0.0
        pose, twist, _ = platform_reference(self.hexapod, self.trajectory, 0.0)
        L, Ld, Ldd, _ = leg_reference(self.hexapod, self.trajectory, 0.0)
        if self.start == "rest":
            twist = Twist.zero()
            Ld, Ldd = np.zeros(6), np.zeros(6)
            plant = self.plant if self.trim_hexapod is self.hexapod else ConstrainedDynamics(self.trim_hexapod)
        else:
            plant = self.plant
        self.x = state_from_pose(pose, twist)
        acc = plant.accelerations(pose, twist, np.zeros(6))
        self.F = np.linalg.solve(plant.effectiveness(), Ldd - acc.leg)
        if self.force_limit is not None:
            self.F = np.clip(self.F, -self.force_limit, self.force_limit)
        self.actuator = None
        if self.actuator_params is not None:
            self.actuator = make_actuator(self.actuator_params)
            self.actuator.reset(self.F, Ld)
            self.F = self.actuator.force.copy()
        self.F_cmd = self.F.copy()
        self.sensor = LegSensor(self.sensor_params, self.dt, self.hexapod.model.gravity.linear)
        self.sensor.reset(L, Ld, Ldd)
        self.controller.reset(self.F)

    @property
    def t(self) -> float:
        return self.k * self.dt

    def set_controller(self, controller: Controller) -> None:
        """Swap the controller mid-run (it starts from the forces currently held)."""
        controller.reset(self.F)
        self.controller = controller

    def set_sensor(self, params: SensorParams) -> None:
        """Swap the sensor model mid-run; its history is seeded from the current true leg
        motion (rates from the state, accelerations from the reference)."""
        pose, twist = state_to_pose_twist(self.x)
        legs = inverse_kinematics(self.hexapod, pose, check_stroke=False)
        Ld = leg_jacobian(legs).T @ twist.vector()
        Ldd = leg_reference(self.hexapod, self.trajectory, self.t, check_stroke=False)[2]
        sensor = LegSensor(params, self.dt, self.hexapod.model.gravity.linear)
        sensor.reset(legs.lengths, Ld, Ldd)
        self.sensor_params, self.sensor = params, sensor

    def step(self, reference: ReferenceSample | None = None) -> Sample:
        """Measure, control, and advance the plant by one period.

        Raises:
            DivergenceError: non-finite values, a leg outside the stroke, a leg error above
                ``divergence_limit``, or a controller failure such as a singular G (the state is
                left at the last good sample).
        """
        t = self.t
        h = self.hexapod
        if reference is None:  # the same computation as run()'s, so stepping and running agree to the bit
            reference = self._reference_at(t)
        pose, twist = state_to_pose_twist(self.x)
        L, Ld = self.plant.leg_state(self.x)
        Ldd = platform = None
        if self.sensor_params.acceleration == "true" or self.sensor_params.imu is not None:
            acc = self.plant.accelerations(pose, twist, self.F)
            Ldd = acc.leg
            platform = (pose.rotation, twist.omega, acc.linear, acc.angular)
        if self.verify_every and self.k % self.verify_every == 0:
            self._verify(t)
        err = np.abs(reference.L - L)
        g = h.geometry
        out = (L < g.min_length) | (L > g.max_length)
        if not np.isfinite(L.sum()) or out.any() or err.max() > self.divergence_limit:
            if out.any():
                i = int(np.flatnonzero(out)[0])
                why = f"leg {i} length {L[i]:.4f} m left the stroke"
            elif not np.isfinite(L.sum()):
                why = "non-finite state"
            else:
                why = f"leg error {err.max() * 1e3:.1f} mm above the {self.divergence_limit * 1e3:.0f} mm limit"
            raise DivergenceError(f"diverged at t = {t:.4f} s: {why}", t)
        meas = self.sensor.measure(t, L, Ld, Ldd, pose, platform)
        try:
            F = np.asarray(self.controller.step(meas, reference), dtype=float)
        except HexkitError as exc:  # e.g. SingularPoseError, ConvergenceError of NDI's FK
            raise DivergenceError(f"stopped at t = {t:.4f} s: controller failed: {exc}", t) from None
        if not np.isfinite(F.sum()):
            raise DivergenceError(f"diverged at t = {t:.4f} s: controller returned non-finite forces", t)
        if self.force_limit is not None and np.any(np.abs(F) > self.force_limit):
            F = np.clip(F, -self.force_limit, self.force_limit)
            self.n_force_saturated += 1
        if self.velocity_limit is not None and np.any(np.abs(Ld) > self.velocity_limit):
            self.n_velocity_limited += 1
        try:
            x_next, applied = self._advance(F, t)
        except HexkitError as exc:
            raise DivergenceError(f"diverged at t = {t:.4f} s: {exc}", t) from None
        residual = self.plant.closure_residual()
        self.x, self.F_cmd = x_next, F
        self.F = F if self.actuator is None else self.actuator.force.copy()
        self.k += 1
        return Sample(t, L, Ld, reference.L, reference.Ld, applied, pose, twist, reference.pose, residual, F)

    _CHUNK = 500  # samples of reference computed at once when stepping (numpy's per-call cost)

    def _reference_at(self, t: float) -> ReferenceSample:
        """The reference at sample k = self.k (time ``t``), from a chunk of samples computed at
        once with :func:`sample_leg_reference`, the function :meth:`run` uses (same times, same
        arithmetic per row). A chunk that would leave the stroke later is not used: the sample is
        then computed alone, so a StrokeError still names this sample's time only when it is bad."""
        cache = self._ref_chunk
        k = self.k
        if cache is None or cache[0] is not self.trajectory or not cache[1] <= k < cache[1] + cache[2].t.size:
            times = (k + np.arange(self._CHUNK)) * self.dt
            try:
                cache = (self.trajectory, k, sample_leg_reference(self.hexapod, self.trajectory, times))
            except StrokeError:
                cache = (self.trajectory, k, sample_leg_reference(self.hexapod, self.trajectory, times[:1]))
            self._ref_chunk = cache
        r, i = cache[2], k - cache[1]
        return ReferenceSample(t, r.L[i], r.Ld[i], r.Ldd[i], Pose(r.position[i], r.rotation[i]))

    def _verify(self, t: float) -> None:
        """Cross-check the compiled plant against ``pin.constraintDynamics`` at the current state."""
        rel = self.plant.verify(self.x, self.F, self._reference_plant)
        self.n_verified += 1
        self.max_mismatch = max(self.max_mismatch, rel)
        if not rel <= self.verify_tol:
            raise DivergenceError(f"stopped at t = {t:.4f} s: the compiled plant disagrees with pin.constraintDynamics "
                                  f"by {rel:.2e} (relative; tolerance {self.verify_tol:g}); rerun with the Pinocchio "
                                  "plant (--plant pinocchio) and report this", t)

    def _advance(self, F: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The plant (and actuator) state one control period on, the command ``F`` held, and the
        mean applied force over the period."""
        n, act = self.substeps, self.actuator
        h = self.dt / n
        x = self.x
        if act is None:
            for i in range(n):
                x = self.plant.step(x, F, h, t + i * h)
            return x, F
        if isinstance(act, HydraulicActuator):
            u = act.clip_command(F)
            z = act.z
            mean = np.zeros(6)
            for _ in range(n):
                x, z, m = rk4_coupled(lambda xs, zs: self.plant.derivative(xs, act.force_of(zs)),
                                      lambda xs, zs: act.derivative(zs, u, self._leg_rates(xs)), x, z, h,
                                      mean_of=act.force_of)
                mean += m / n
            if not (np.all(np.isfinite(x)) and np.all(np.isfinite(z))):
                raise HexkitError(f"plant or actuator state became non-finite at t = {t + self.dt:.4f} s")
            act.z = z
            return x, mean
        profile = act.profile(F)
        fast = getattr(self.plant, "step_profile", None)
        for i in range(n):
            if fast is not None:  # the lag's force depends on time only: give RK4 its stage values
                s0 = i * h
                x = fast(x, profile(s0), profile(s0 + 0.5 * h), profile(s0 + h), h, t + s0)
            else:
                x = self.plant.step(x, lambda ts, _x: profile(ts - t), h, t + i * h)
        iv = act.advance(F, self.dt)
        return x, 0.5 * (iv.rising + iv.falling)

    def _leg_rates(self, x: np.ndarray) -> np.ndarray:
        """L_dot (6,) [m/s] at plant state ``x`` (the compiled tree map, H^T x_dot)."""
        return self.plant.leg_state(np.asarray(x, dtype=float))[1].copy()

    def _log_final_row(self, log: dict, i: int, x: np.ndarray, ref, t: float) -> int:
        """Log the state at which a run stopped (so the summary includes the error that stopped
        it); the force is the one still held. Returns 1 if logged, 0 if the state is unusable."""
        if not np.all(np.isfinite(x)):
            return 0
        pose, twist = state_to_pose_twist(x)
        legs = inverse_kinematics(self.hexapod, pose, check_stroke=False)
        if not np.all(np.isfinite(legs.lengths)):
            return 0
        q, _ = configuration(self.hexapod, pose, check_stroke=False)
        log["L"][i], log["Ldot"][i] = legs.lengths, leg_jacobian(legs).T @ twist.vector()
        log["L_ref"][i], log["Ldot_ref"][i] = ref.L[i], ref.Ld[i]
        log["F"][i], log["F_cmd"][i] = self.F, self.F_cmd
        log["platform_position"][i], log["platform_quat_xyzw"][i] = x[:3], x[3:7] / np.linalg.norm(x[3:7])
        log["platform_velocity"][i], log["platform_omega"][i] = x[7:10], x[10:13]
        log["closure_residual"][i] = self.hexapod.closure_residuals(self.plant.workspace, q).max()
        return 1

    def _compiled_loop(self):
        """The compiled loop for :meth:`run` (None: the Python loop), per ``engine``."""
        if self.engine == "python":
            return None
        from .engine import CompiledLoop, unsupported

        why = unsupported(self)
        if why is None:
            return CompiledLoop(self)
        if self.engine == "compiled":
            raise ParameterError("engine", f"the compiled loop cannot run this simulation: {why}")
        return None

    def run(self, duration: float, progress: bool = False, raise_on_divergence: bool = False) -> SimResult:
        """Run ``duration`` [s] from the current state; checks the whole reference against the
        stroke before the first step.

        Raises:
            StrokeError: the reference leaves the stroke (before anything runs).
            DivergenceError: only with ``raise_on_divergence``; its ``result`` holds the log.
        """
        from .validate import check_steps, limited

        duration = limited(duration, "duration", "duration")
        check_steps(duration, 1.0 / self.dt)  # before allocating the log
        n = int(round(duration / self.dt))
        if n == 0:
            raise ParameterError("duration", f"{duration!r} s is shorter than one control period ({self.dt:g} s)")
        times = (self.k + np.arange(n)) * self.dt
        ref = sample_leg_reference(self.hexapod, self.trajectory, times)
        log = {k: np.zeros((n,) + s) for k, s in (
            ("L", (6,)), ("Ldot", (6,)), ("L_ref", (6,)), ("Ldot_ref", (6,)), ("F", (6,)),
            ("platform_position", (3,)), ("platform_quat_xyzw", (4,)), ("platform_velocity", (3,)),
            ("platform_omega", (3,)), ("closure_residual", ()), ("F_cmd", (6,)))}
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=n, desc=self.name, unit="step", leave=False, mininterval=0.5, disable=None)
        diverged, message, done = False, "", 0
        compiled = self._compiled_loop()
        start = time.perf_counter()
        if compiled is not None:
            done, message = compiled.run(ref, log, n, bar)
            diverged = bool(message)
            if diverged and done < n:
                done += self._log_final_row(log, done, self.x, ref, times[done])
        for i in range(n if compiled is None else 0):
            x = self.x
            try:
                s = self.step(ReferenceSample(times[i], ref.L[i], ref.Ld[i], ref.Ldd[i], Pose(ref.position[i], ref.rotation[i])))
            except DivergenceError as exc:
                diverged, message = True, str(exc)
                done = i + self._log_final_row(log, i, x, ref, times[i])
                break
            log["L"][i], log["Ldot"][i], log["L_ref"][i], log["Ldot_ref"][i], log["F"][i] = s.L, s.Ld, s.L_ref, s.Ld_ref, s.F
            log["platform_position"][i], log["platform_quat_xyzw"][i] = x[:3], x[3:7] / np.linalg.norm(x[3:7])
            log["platform_velocity"][i], log["platform_omega"][i] = x[7:10], x[10:13]
            log["closure_residual"][i] = s.residual
            log["F_cmd"][i] = s.F_cmd
            done = i + 1
            if bar is not None:
                bar.update(1)
        wall = time.perf_counter() - start
        if bar is not None:
            bar.close()
        from . import __version__

        meta = dict(self.meta, controller=getattr(self.controller, "name", type(self.controller).__name__),
                    rate_hz=1.0 / self.dt, hexkit_version=__version__, urdf=str(self.hexapod.urdf_path))
        if self.substeps != 1:
            meta["plant_substeps"] = self.substeps
        meta["plant"] = self.plant_name
        meta["engine"] = "python" if compiled is None else "compiled"
        F_cmd = None if self.actuator is None else log["F_cmd"][:done]
        saturation = {"force_limit_N": None if self.force_limit is None else float(self.force_limit.min()),
                      "force_saturated_samples": self.n_force_saturated,
                      "velocity_limit_m_per_s": None if self.velocity_limit is None else float(self.velocity_limit.min()),
                      "velocity_limited_samples": self.n_velocity_limited,
                      "plant": self.plant_name, "plant_checks": self.n_verified,
                      "max_plant_mismatch": self.max_mismatch}
        result = SimResult(self.name, self.dt, times[:done], *(log[k][:done] for k in _ARRAYS[1:]),
                           diverged=diverged, message=message, wall_time=wall, meta=meta, F_cmd=F_cmd,
                           saturation=saturation)
        if diverged and raise_on_divergence:
            raise DivergenceError(message, float(times[done]) if done < n else float(times[-1]), result)
        return result


def saturation_notes(summary: dict) -> list[str]:
    """One line per actuator limit the run reached (empty when none was reached)."""
    out = []
    if summary.get("force_saturated_samples"):
        out.append(f"force limit {summary['force_limit_N'] / 1e3:g} kN reached in {summary['force_saturated_samples']} "
                   f"of {summary['steps']} samples (commands clipped)")
    if summary.get("velocity_limited_samples"):
        out.append(f"leg speed above the {summary['velocity_limit_m_per_s']:g} m/s limit in "
                   f"{summary['velocity_limited_samples']} of {summary['steps']} samples "
                   f"(max {summary['max_abs_leg_rate_m_per_s']:.3g} m/s)")
    return out
