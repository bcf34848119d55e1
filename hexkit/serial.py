"""Serial arms: the paper's INDI idea on a torque-controlled fixed-base arm, in joint space.

INDI: tau = tau_0 + M_n(q) (nu - qdd_0), nu = qdd_d + Kp (q_d - q) + Kd (qd_d - qd) with the
outer loop of :class:`hexkit.controllers.LoopGains`. qdd_0 is the second difference of the sampled
joint angles, which for a zero-order-hold torque equals the mean of the accelerations produced by
tau_{k-1} and tau_{k-2}; tau_0 is therefore their mean ("synchronised", as in
:mod:`hexkit.controllers.indi`), or tau_{k-1} when not synchronised. The baseline is computed
torque, tau = M_n(q) nu + h_n(q, qd), with the same measurements.

The plant is the true model's articulated-body forward dynamics (``pin.aba``), one RK4 step per
control period with the torque held (joint coordinates must be Euclidean: nq == nv, revolute or
prismatic joints). The robots come from the installed example-robot-data package, located
through :mod:`hexkit.serial_robots` (the installed distribution's file list), never a
hard-coded path.

Mismatch convention (as :attr:`hexkit.scenarios.Scenario.mass_scale`): ``inertia_scale`` is the
controller's nominal inertia / the true one, applied to the whole spatial inertia (mass, first
moment, rotational inertia) of the bodies chosen.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple, Sequence

import numpy as np
import pinocchio as pin

from .controllers.base import LoopGains
from .errors import HexkitError, ModelError, ParameterError, UnknownOptionError
from .sensors import SensorParams
from .serial_robots import ROBOTS, load_robot, robots_dir

__all__ = ["JointMeasurement", "JointSensor", "JointSines", "SerialComputedTorqueController",
           "SerialIndiController", "SerialRobot", "SerialSimResult", "add_payload", "compare_mismatch",
           "load_serial_robot", "scale_inertias", "simulate_serial"]

class SerialRobot(NamedTuple):
    """A fixed-base arm. Attributes: name; model (pin.Model, nq == nv); urdf_path."""

    name: str
    model: pin.Model
    urdf_path: Path


def load_serial_robot(name: str = "ur5") -> SerialRobot:
    """Load a fixed-base arm: a name of :data:`hexkit.serial_robots.ROBOTS` (grippers locked, the
    catalogue shared with ``hexkit condition --robot``) or a path to a URDF file.

    Raises:
        UnknownOptionError: unknown name. ModelError: file missing or unreadable, or a joint with
            non-Euclidean coordinates (nq != nv).
    """
    if name in ROBOTS:
        try:
            model = load_robot(name)
        except UnknownOptionError:
            raise
        except HexkitError as exc:
            raise ModelError(str(exc)) from None
        path = robots_dir() / ROBOTS[name][0]
    elif str(name).endswith(".urdf"):
        path = Path(name)
        if not path.is_file():
            raise ModelError(f"URDF file not found: {path}")
        try:
            model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"{path}: {exc}") from None
    else:
        raise UnknownOptionError("robot", name, ROBOTS)
    if model.nq != model.nv or model.nv == 0:
        raise ModelError(f"{path}: needs nq == nv > 0 (revolute / prismatic joints), got nq={model.nq}, nv={model.nv}")
    return SerialRobot(path.stem if name not in ROBOTS else name, model, path)


def _joint_ids(model: pin.Model, joints) -> list[int]:
    if isinstance(joints, str):
        if joints == "all":
            return list(range(1, model.njoints))
        if joints == "last":
            return [model.njoints - 1]
        raise UnknownOptionError("joint selection", joints, ("all", "last"))
    ids = [int(j) for j in joints]
    if not ids or any(j < 1 or j >= model.njoints for j in ids):
        raise ParameterError("joints", f"joint ids must be in 1..{model.njoints - 1}, got {list(joints)!r}")
    return ids


def scale_inertias(model: pin.Model, scale: float, joints: str | Sequence[int] = "all") -> pin.Model:
    """A copy of ``model`` whose bodies on ``joints`` ("all", "last", or joint ids) have their
    spatial inertia multiplied by ``scale`` (mass and inertia tensor; centre of mass unchanged)."""
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
        raise ParameterError("inertia_scale", f"must be a finite number > 0, got {scale!r}")
    out = pin.Model(model)
    for j in _joint_ids(model, joints):
        Y = model.inertias[j]
        out.inertias[j] = pin.Inertia(scale * Y.mass, Y.lever.copy(), scale * Y.inertia)
    return out


def add_payload(model: pin.Model, mass: float, offset: Sequence[float] = (0.0, 0.0, 0.1),
                radius: float = 0.05) -> pin.Model:
    """A copy of ``model`` carrying a solid sphere of ``mass`` [kg] and ``radius`` [m] at
    ``offset`` [m] in the last joint's frame (a payload the controller may not know about)."""
    if not (math.isfinite(mass) and mass >= 0 and math.isfinite(radius) and radius > 0):
        raise ParameterError("payload", f"mass must be >= 0 and radius > 0, got {mass!r}, {radius!r}")
    out = pin.Model(model)
    j = model.njoints - 1
    ball = pin.Inertia.FromSphere(mass, radius)
    out.inertias[j] = model.inertias[j] + pin.SE3(np.eye(3), np.asarray(offset, dtype=float)).act(ball)
    return out


@dataclass(frozen=True)
class JointSines:
    """Joint reference q_d(t) = center + amplitude sin(2 pi f t + phase), per joint.

    Attributes:
        center, amplitude: (n,) [rad or m]. frequency_hz: (n,) [Hz]. phase: (n,) [rad].
    """

    center: tuple[float, ...]
    amplitude: tuple[float, ...]
    frequency_hz: tuple[float, ...]
    phase: tuple[float, ...] | None = None

    def __post_init__(self):
        n = len(self.center)
        for name in ("center", "amplitude", "frequency_hz") + (("phase",) if self.phase is not None else ()):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (n,) or not np.all(np.isfinite(v)):
                raise ParameterError(name, f"must be {n} finite numbers, got {getattr(self, name)!r}")
            object.__setattr__(self, name, tuple(float(x) for x in v))

    @classmethod
    def default(cls, model: pin.Model, amplitude: float = 0.4) -> "JointSines":
        """Sines of ``amplitude`` at 0.3, 0.4, ... Hz about zero, moved inside the joint limits."""
        n = model.nv
        lo, hi = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
        margin = amplitude + 0.05
        center = np.where(hi - lo > 2 * margin, np.clip(0.0, lo + margin, hi - margin), 0.5 * (lo + hi))
        amp = np.where(hi - lo > 2 * margin, amplitude, 0.4 * (hi - lo))
        return cls(tuple(center), tuple(amp), tuple(0.3 + 0.1 * np.arange(n)))

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, qd_d, qdd_d) at ``t`` [s], each (n,)."""
        w = 2 * np.pi * np.asarray(self.frequency_hz)
        ph = w * t + (np.asarray(self.phase) if self.phase is not None else 0.0)
        a = np.asarray(self.amplitude)
        return np.asarray(self.center) + a * np.sin(ph), a * w * np.cos(ph), -a * w * w * np.sin(ph)


class JointMeasurement(NamedTuple):
    """t [s]; q (n,) measured; qd, qdd (n,) estimated (or true) rates and accelerations."""

    t: float
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


class JointSensor:
    """Joint encoders with the formulas of :mod:`hexkit.sensors` for n joints (noise,
    quantisation, bias, delay of :class:`SensorParams`; second-difference acceleration)."""

    def __init__(self, params: SensorParams, dt: float, n: int):
        if getattr(params, "accel_filter_hz", None):
            raise ParameterError("accel_filter_hz", "the serial-arm sensor has no acceleration filter")
        self.params, self.dt, self.n = params, dt, n
        self._hist: list[np.ndarray] = []
        self._rng = np.random.default_rng(params.seed)

    def _corrupt(self, q):
        p = self.params
        y = q + p.bias
        if p.noise_std:
            y = y + self._rng.normal(0.0, p.noise_std, size=self.n)
        if p.quantisation:
            y = np.round(y / p.quantisation) * p.quantisation
        return y

    def reset(self, q0, qd0, qdd0) -> None:
        """History as if the joints had moved with (qd0, qdd0) before t = 0."""
        self._rng = np.random.default_rng(self.params.seed)
        dt, m = self.dt, 2 + self.params.delay_samples
        self._hist = [self._corrupt(q0 - j * dt * qd0 + 0.5 * (j * dt) ** 2 * qdd0) for j in range(m, 0, -1)]

    def measure(self, t, q, qd, qdd) -> JointMeasurement:
        if self.params.acceleration == "true":
            return JointMeasurement(t, q.copy(), qd.copy(), qdd.copy())
        h, d = self._hist, self.params.delay_samples
        h.append(self._corrupt(q))
        if len(h) > 3 + d:
            del h[0]
        y0, y1, y2 = h[-1 - d], h[-2 - d], h[-3 - d]
        acc = (y0 - 2.0 * y1 + y2) / self.dt**2
        return JointMeasurement(t, y0, (y0 - y1) / self.dt + 0.5 * self.dt * acc, acc)


def _mass_matrix(model, data, q) -> np.ndarray:
    M = pin.crba(model, data, q)
    return np.triu(M) + np.triu(M, 1).T  # crba fills at least the upper triangle


class SerialIndiController:
    """Joint-space INDI: tau = tau_0 + M_n(q) (nu - qdd_0).

    Args:
        nominal: The controller's model (its inertias may differ from the plant's).
        gains: Outer loop (per joint, Eq. 17 in joint space).
        sensor: The sensor qdd_0 comes from (for the tau_0 alignment).
        synchronised: tau_0 = mean of tau_{k-1-d}, tau_{k-2-d} (default) or tau_{k-1}.
        m_source: M_n at the measured ("measured") or the reference ("setpoint") angles.
    """

    name = "INDI"

    def __init__(self, nominal: pin.Model, gains: LoopGains = LoopGains(), sensor: SensorParams = SensorParams(),
                 synchronised: bool = True, m_source: str = "measured"):
        if m_source not in ("measured", "setpoint"):
            raise UnknownOptionError("M_n source", m_source, ("measured", "setpoint"))
        self.model, self.data, self.gains, self.m_source = nominal, nominal.createData(), gains, m_source
        if sensor.acceleration == "true" or not synchronised:
            self._weights = {1: 1.0}
        else:
            d = sensor.delay_samples
            self._weights = {1 + d: 0.5, 2 + d: 0.5}
        self._history = [np.zeros(nominal.nv)] * (max(self._weights) + 1)

    def reset(self, tau: np.ndarray) -> None:
        self._history = [np.asarray(tau, dtype=float).copy() for _ in self._history]

    def torque_base(self) -> np.ndarray:
        """tau_0 (n,) [N m], aligned with the acceleration estimate."""
        return sum(w * self._history[-j] for j, w in self._weights.items())

    def step(self, meas: JointMeasurement, ref: tuple) -> np.ndarray:
        q_d, qd_d, qdd_d = ref
        nu = qdd_d + self.gains.kp * (q_d - meas.q) + self.gains.kd * (qd_d - meas.qd)
        M = _mass_matrix(self.model, self.data, meas.q if self.m_source == "measured" else q_d)
        tau = self.torque_base() + M @ (nu - meas.qdd)
        self._history.append(tau)
        del self._history[0]
        return tau


class SerialComputedTorqueController:
    """Computed torque (NDI): tau = M_n(q) nu + h_n(q, qd) (Coriolis, centrifugal, gravity)."""

    name = "computed torque"

    def __init__(self, nominal: pin.Model, gains: LoopGains = LoopGains()):
        self.model, self.data, self.gains = nominal, nominal.createData(), gains

    def reset(self, tau: np.ndarray) -> None:
        pass

    def step(self, meas: JointMeasurement, ref: tuple) -> np.ndarray:
        q_d, qd_d, qdd_d = ref
        nu = qdd_d + self.gains.kp * (q_d - meas.q) + self.gains.kd * (qd_d - meas.qd)
        return pin.rnea(self.model, self.data, meas.q, meas.qd, nu)


@dataclass
class SerialSimResult:
    """Time histories, one row per control sample k (state at t_k, torque over [t_k, t_k+1)).

    Attributes:
        robot, controller: names. dt: control period [s]. t: (N,) [s].
        q, qd, q_ref, qd_ref: (N, n) true joint angles / rates and their references [rad, rad/s].
        tau: (N, n) applied torques [N m]. effort_limit: (n,) [N m] from the URDF.
        diverged, message, wall_time [s].
    """

    robot: str
    controller: str
    dt: float
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    tau: np.ndarray
    effort_limit: np.ndarray
    diverged: bool = False
    message: str = ""
    wall_time: float = 0.0
    meta: dict = field(default_factory=dict)

    @property
    def error(self) -> np.ndarray:
        """q_ref - q, (N, n) [rad]."""
        return self.q_ref - self.q

    def summary(self) -> dict:
        e = np.abs(self.error) if self.t.size else np.zeros((1, self.effort_limit.size))
        tmax = np.abs(self.tau).max(axis=0) if self.t.size else np.zeros(self.effort_limit.size)
        return {"robot": self.robot, "controller": self.controller, "duration_s": float(self.t.size * self.dt),
                "dt_s": float(self.dt), "steps": int(self.t.size), "max_abs_joint_error_rad": float(e.max()),
                "rms_joint_error_rad": float(np.sqrt(np.mean(e**2))),
                "max_abs_joint_error_per_joint_rad": [float(x) for x in e.max(axis=0)],
                "max_abs_torque_per_joint_Nm": [float(x) for x in tmax],
                "torque_limit_exceeded": bool(np.any(tmax > self.effort_limit)),
                "wall_time_s": float(self.wall_time), "diverged": bool(self.diverged), "message": self.message,
                **self.meta}


def _rk4(model, data, q, v, tau, dt):
    def f(q_, v_):
        return pin.aba(model, data, q_, v_, tau).copy()

    a1 = f(q, v)
    q2, v2 = q + 0.5 * dt * v, v + 0.5 * dt * a1
    a2 = f(q2, v2)
    q3, v3 = q + 0.5 * dt * v2, v + 0.5 * dt * a2
    a3 = f(q3, v3)
    q4, v4 = q + dt * v3, v + dt * a3
    a4 = f(q4, v4)
    return (q + dt / 6 * (v + 2 * v2 + 2 * v3 + v4), v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4))


def simulate_serial(model: pin.Model, controller, reference: JointSines, duration: float, rate_hz: float = 1000.0,
                    sensor: SensorParams = SensorParams(), divergence_limit: float = 0.5,
                    name: str = "robot") -> SerialSimResult:
    """Closed loop of ``controller`` on the true ``model`` (ZOH torque, RK4 on ``pin.aba``).

    Starts on the reference with the torque the true plant needs (inverse dynamics at t = 0),
    as :class:`hexkit.simulation.Simulation` does. Stops, keeping the log, on a non-finite state
    or a joint error above ``divergence_limit`` [rad].
    """
    for key, v in (("duration", duration), ("rate_hz", rate_hz), ("divergence_limit", divergence_limit)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ParameterError(key, f"must be a finite number > 0, got {v!r}")
    if len(reference.center) != model.nv:
        raise ParameterError("reference", f"has {len(reference.center)} joints, the robot {model.nv}")
    dt = 1.0 / rate_hz
    n = int(round(duration / dt))
    data = model.createData()
    q, v, a = reference.sample(0.0)
    tau = pin.rnea(model, data, q, v, a).copy()
    meter = JointSensor(sensor, dt, model.nv)
    meter.reset(q, v, a)
    controller.reset(tau)
    log = {k: np.zeros((n, model.nv)) for k in ("q", "qd", "q_ref", "qd_ref", "tau")}
    diverged, message, done = False, "", 0
    start = time.perf_counter()
    for k in range(n):
        t = k * dt
        ref = reference.sample(t)
        err = np.abs(ref[0] - q).max()
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))) or err > divergence_limit:
            diverged, message = True, f"diverged at t = {t:.4f} s: joint error {err:.3g} rad"
            break
        qdd_true = pin.aba(model, data, q, v, tau).copy() if sensor.acceleration == "true" else None
        tau_next = np.asarray(controller.step(meter.measure(t, q, v, qdd_true), ref), dtype=float)
        if not np.all(np.isfinite(tau_next)):
            diverged, message = True, f"diverged at t = {t:.4f} s: non-finite torque"
            break
        tau = tau_next
        for key, val in (("q", q), ("qd", v), ("q_ref", ref[0]), ("qd_ref", ref[1]), ("tau", tau)):
            log[key][k] = val
        q, v = _rk4(model, data, q, v, tau, dt)
        done = k + 1
    wall = time.perf_counter() - start
    return SerialSimResult(name, getattr(controller, "name", type(controller).__name__), dt, np.arange(done) * dt,
                           *(log[k][:done] for k in ("q", "qd", "q_ref", "qd_ref", "tau")),
                           effort_limit=np.asarray(model.effortLimit, dtype=float).copy(), diverged=diverged,
                           message=message, wall_time=wall)


def compare_mismatch(robot: str = "ur5", inertia_scale: float = 1.3, joints: str | Sequence[int] = "all",
                     payload_kg: float = 0.0, duration: float = 5.0, rate_hz: float = 1000.0,
                     gains: LoopGains = LoopGains(), sensor: SensorParams = SensorParams(),
                     reference: JointSines | None = None) -> dict[str, dict]:
    """INDI and computed torque on ``robot`` with the same model mismatch and reference.

    The true plant is the URDF (plus an unmodelled ``payload_kg`` sphere at the last joint); the
    controllers' model has the inertias of ``joints`` scaled by ``inertia_scale``. Returns
    ``{"indi": summary, "computed_torque": summary}`` (summaries of :class:`SerialSimResult`).
    """
    arm = load_serial_robot(robot)
    true = add_payload(arm.model, payload_kg) if payload_kg else arm.model
    nominal = scale_inertias(arm.model, inertia_scale, joints)
    ref = reference or JointSines.default(arm.model)
    meta = {"inertia_scale": inertia_scale, "scaled_joints": joints if isinstance(joints, str) else list(joints),
            "payload_kg": payload_kg, "rate_hz": rate_hz}
    out = {}
    for key, ctl in (("indi", SerialIndiController(nominal, gains, sensor)),
                     ("computed_torque", SerialComputedTorqueController(nominal, gains))):
        r = simulate_serial(true, ctl, ref, duration, rate_hz, sensor, name=arm.name)
        r.meta = meta
        out[key] = r.summary()
    return out
