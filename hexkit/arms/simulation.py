"""Closed loop of an arm controller on the true arm: zero-order-hold torque, RK4 on ``pin.aba``.

The plant is the true model's articulated-body forward dynamics, one classical RK4 step per
control period with the torque held (joint coordinates must be Euclidean: nq == nv, revolute or
prismatic joints). The loop is the hexapod's (:class:`hexkit.sim.simulation.Simulation`) in
miniature: start on the reference with the torque the true plant needs, sample the sensor,
step the controller, integrate; stop, keeping the log, on a non-finite state or torque or a
joint error above ``divergence_limit``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import pinocchio as pin

from ..control.protocol import LoopGains
from ..devices.sensors import SensorParams
from ..errors import ParameterError
from ..validate import limited, number
from .control import JointSines, SerialComputedTorqueController, SerialIndiController, joint_sensor
from .robots import add_payload, load_serial_robot, scale_inertias

__all__ = ["SerialSimResult", "compare_mismatch", "rk4_step", "simulate_serial"]


@dataclass
class SerialSimResult:
    """Time histories, one row per control sample k (state at t_k, torque over [t_k, t_k+1)).

    Attributes:
        robot, controller: names. dt: control period [s]. t: (N,) [s].
        q, qd, q_ref, qd_ref: (N, n) true joint values / rates and their references [rad, rad/s].
        tau: (N, n) applied torques [N m]. effort_limit: (n,) [N m] from the URDF.
        diverged, message, wall_time [s], meta (run parameters, merged into the summary).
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
        """Errors and torques of the run (SI units in the key names), plus :attr:`meta`."""
        n = self.effort_limit.size
        e = np.abs(self.error) if self.t.size else np.zeros((1, n))
        tmax = np.abs(self.tau).max(axis=0) if self.t.size else np.zeros(n)
        return {"robot": self.robot, "controller": self.controller, "duration_s": float(self.t.size * self.dt),
                "dt_s": float(self.dt), "steps": int(self.t.size), "max_abs_joint_error_rad": float(e.max()),
                "rms_joint_error_rad": float(np.sqrt(np.mean(e**2))),
                "max_abs_joint_error_per_joint_rad": [float(x) for x in e.max(axis=0)],
                "max_abs_torque_per_joint_Nm": [float(x) for x in tmax],
                "torque_limit_exceeded": bool(np.any(tmax > self.effort_limit)),
                "wall_time_s": float(self.wall_time), "diverged": bool(self.diverged), "message": self.message,
                **self.meta}


def rk4_step(model, data, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One classical RK4 step of length ``dt`` [s] of (q, v) under the held torque ``tau``.

    (The hexapod's integrators step its 13-vector plant state with a quaternion renormalisation,
    compiled; an arm's state is (q, v) in Euclidean coordinates and its derivative ``pin.aba``.)
    """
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


def simulate_serial(model, controller, reference: JointSines, duration: float, rate_hz: float = 1000.0,
                    sensor: SensorParams = SensorParams(), divergence_limit: float = 0.5,
                    name: str = "robot") -> SerialSimResult:
    """Closed loop of ``controller`` (a :class:`hexkit.control.protocol.Controller` on joint
    channels) on the true ``model`` for ``duration`` [s] at ``rate_hz`` [Hz]; the run stops on
    a joint error above ``divergence_limit`` [rad] (see the module docstring)."""
    duration = limited(duration, "duration", "duration")
    rate_hz = limited(rate_hz, "rate_hz", "rate_hz")
    divergence_limit = number(divergence_limit, "divergence_limit", minimum=0.0)
    if len(reference.center) != model.nv:
        raise ParameterError("reference", f"has {len(reference.center)} joints, the robot {model.nv}")
    dt = 1.0 / rate_hz
    n = int(round(duration / dt))
    data = model.createData()
    _, q, v, a, _ = reference.sample(0.0)
    tau = pin.rnea(model, data, q, v, a).copy()
    meter = joint_sensor(sensor, dt, model.nv)
    meter.reset(q, v, a)
    controller.reset(tau)
    log = {k: np.zeros((n, model.nv)) for k in ("q", "qd", "q_ref", "qd_ref", "tau")}
    diverged, message, done = False, "", 0
    start = time.perf_counter()
    for k in range(n):
        t = k * dt
        ref = reference.sample(t)
        err = np.abs(ref.L - q).max()
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))) or err > divergence_limit:
            diverged, message = True, f"diverged at t = {t:.4f} s: joint error {err:.3g} rad"
            break
        qdd_true = pin.aba(model, data, q, v, tau).copy() if sensor.acceleration == "true" else None
        tau_next = np.asarray(controller.step(meter.measure(t, q, v, qdd_true), ref), dtype=float)
        if not np.all(np.isfinite(tau_next)):
            diverged, message = True, f"diverged at t = {t:.4f} s: non-finite torque"
            break
        tau = tau_next
        for key, val in (("q", q), ("qd", v), ("q_ref", ref.L), ("qd_ref", ref.Ld), ("tau", tau)):
            log[key][k] = val
        q, v = rk4_step(model, data, q, v, tau, dt)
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
