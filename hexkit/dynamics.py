"""The plant: forward dynamics of the closed chain from Pinocchio's constrained solver, and its
integration with RK4 on the platform state.

The plant state is the platform pose and twist only (the mechanism has 6 DOF): at every
evaluation the closed tree configuration (q, v) is rebuilt through the analytic IK, so the
configuration never leaves the constraint manifold (DESIGN.md section 3, "project through the
platform pose"). The state vector, shape (13,), is
``[position (3) [m], quaternion xyzw (4), velocity (3) [m/s], omega (3) [rad/s]]``, all in the base
frame (velocity of the platform origin). The quaternion is integrated as a 4-vector with classical
RK4 (its kinematics q_dot = 0.5 [omega; 0] (x) q is linear in q, so this is fourth order) and
renormalised after each step.

Pinocchio's free-flyer velocity and acceleration are in the platform (LOCAL) frame; the
classical acceleration of the platform origin in the base frame is R (dv + w x v).
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np
import pinocchio as pin

from ._fastmath import cross3
from .errors import HexkitError
from .kinematics import Pose, Twist, configuration
from .model import HexapodModel
from .params import FrictionParams

__all__ = [
    "ConstrainedDynamics",
    "PlantAcceleration",
    "state_from_pose",
    "state_to_pose_twist",
]


class PlantAcceleration(NamedTuple):
    """Result of :meth:`ConstrainedDynamics.accelerations`.

    Attributes:
        linear: Classical acceleration of the platform origin in the base frame, (3,), [m/s^2].
        angular: Angular acceleration of the platform in the base frame, (3,), [rad/s^2].
        leg: Leg length accelerations L_ddot, shape (6,), [m/s^2].
        q: Closed tree configuration used, shape (nq,).
        v: Tree velocity used, shape (nv,).
    """

    linear: np.ndarray
    angular: np.ndarray
    leg: np.ndarray
    q: np.ndarray
    v: np.ndarray


def state_from_pose(pose: Pose, twist: Twist | None = None) -> np.ndarray:
    """Plant state vector (13,) from a pose and twist."""
    twist = twist or Twist.zero()
    quat = pin.Quaternion(pose.rotation).coeffs()
    return np.concatenate([pose.position, quat, twist.velocity, twist.omega])


def state_to_pose_twist(x: np.ndarray) -> tuple[Pose, Twist]:
    """Inverse of :func:`state_from_pose` (the quaternion need not be normalised)."""
    R = pin.Quaternion(x[3:7]).normalized().matrix()  # the 4-vector is xyzw
    return Pose(x[0:3], R), Twist(x[7:10], x[10:13])


def _quat_derivative(quat_xyzw: np.ndarray, omega: np.ndarray) -> np.ndarray:
    # d/dt q = 0.5 [omega; 0] (x) q, omega in the base frame (Hamilton product, xyzw storage).
    x, y, z, w = quat_xyzw
    ox, oy, oz = omega
    return 0.5 * np.array([
        ox * w + oy * z - oz * y,
        oy * w + oz * x - ox * z,
        oz * w + ox * y - oy * x,
        -ox * x - oy * y - oz * z,
    ])


class ConstrainedDynamics:
    """Constrained forward dynamics of the closed chain (Pinocchio ``constraintDynamics``).

    Args:
        hexapod: The loaded model.
        friction: Joint friction on the prismatic and universal joints; None for frictionless.
            (The spherical joints are closures, not tree joints; they are frictionless here.)
    """

    def __init__(self, hexapod: HexapodModel, friction: FrictionParams | None = None):
        self.hexapod = hexapod
        self.friction = friction
        self.workspace = hexapod.create_data()
        self._tau = np.zeros(hexapod.nv)
        nc = 3 * len(hexapod.constraint_models)
        self._unit = np.zeros((nc + hexapod.nv, 6))
        self._unit[nc + hexapod.act_idx_v, np.arange(6)] = 1.0
        self._nc = nc
        self._gimbal_idx_v = np.concatenate([hexapod.u1_idx_v, hexapod.u2_idx_v])

    def friction_torques(self, v: np.ndarray) -> np.ndarray:
        """Generalised friction forces at tree velocity ``v``, shape (nv,), [N or N m]."""
        tau = np.zeros(self.hexapod.nv)
        f = self.friction
        if f is None:
            return tau
        ia, ig = self.hexapod.act_idx_v, self._gimbal_idx_v
        tau[ia] = -(f.prismatic_viscous * v[ia] + f.prismatic_coulomb * np.tanh(v[ia] / f.smoothing_velocity))
        tau[ig] = -(f.gimbal_viscous * v[ig] + f.gimbal_coulomb * np.tanh(v[ig] / f.smoothing_velocity))
        return tau

    def accelerations(self, pose: Pose, twist: Twist, forces: np.ndarray,
                      check_stroke: bool = False) -> PlantAcceleration:
        """Accelerations for actuator ``forces`` (6,) [N] (positive extends the leg)."""
        h = self.hexapod
        q, v = configuration(h, pose, twist, check_stroke=check_stroke)
        tau = self._tau
        if self.friction is None:
            tau[:] = 0.0
        else:
            tau[:] = self.friction_torques(v)
        tau[h.act_idx_v] += forces
        ws = self.workspace
        a = pin.constraintDynamics(h.model, ws.data, q, v, tau, h.constraint_models, ws.constraint_datas, ws.prox)
        j = h.ff_idx_v
        R = pose.rotation
        lin = R @ (a[j:j + 3] + cross3(v[j + 3:j + 6], v[j:j + 3]))
        ang = R @ a[j + 3:j + 6]
        return PlantAcceleration(lin, ang, a[h.act_idx_v].copy(), q, v)

    def closure_residual(self) -> float:
        """Largest closure gap [m] of the configuration used by the last :meth:`accelerations`."""
        gaps = np.array([cd.c1Mc2.translation for cd in self.workspace.constraint_datas])
        return float(np.sqrt((gaps * gaps).sum(axis=1).max()))

    def effectiveness(self) -> np.ndarray:
        """G = d(L_ddot)/dF, shape (6, 6), [1/kg], from the factorisation of the last
        :meth:`accelerations` call (Eq. 18, constrained model route)."""
        X = self.workspace.data.constraint_chol.solve(self._unit)
        G = X[self._nc + self.hexapod.act_idx_v]
        return 0.5 * (G + G.T)

    def derivative(self, x: np.ndarray, forces: np.ndarray) -> np.ndarray:
        """Time derivative of the plant state vector (13,)."""
        pose, twist = state_to_pose_twist(x)
        acc = self.accelerations(pose, twist, forces)
        out = np.empty(13)
        out[0:3] = twist.velocity
        out[3:7] = _quat_derivative(x[3:7], twist.omega)
        out[7:10] = acc.linear
        out[10:13] = acc.angular
        return out

    def step(self, x: np.ndarray, forces: np.ndarray | Callable[[float, np.ndarray], np.ndarray],
             dt: float, t: float = 0.0) -> np.ndarray:
        """One classical RK4 step of length ``dt`` [s].

        Args:
            forces: Actuator forces held over the step (6,) [N], or a function
                ``forces(t, x) -> (6,)`` evaluated at each stage (for conservative-force checks).
        """
        f = forces if callable(forces) else (lambda _t, _x: forces)
        k1 = self.derivative(x, f(t, x))
        x2 = x + 0.5 * dt * k1
        k2 = self.derivative(x2, f(t + 0.5 * dt, x2))
        x3 = x + 0.5 * dt * k2
        k3 = self.derivative(x3, f(t + 0.5 * dt, x3))
        x4 = x + dt * k3
        k4 = self.derivative(x4, f(t + dt, x4))
        out = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[3:7] /= np.linalg.norm(out[3:7])
        if not np.all(np.isfinite(out)):
            raise HexkitError(f"plant state became non-finite at t = {t + dt:.4f} s")
        return out

    def energy(self, pose: Pose, twist: Twist) -> tuple[float, float]:
        """(kinetic, potential) energy in [J] from Pinocchio; potential is zero at the base
        origin height."""
        h = self.hexapod
        q, v = configuration(h, pose, twist, check_stroke=False)
        data = self.workspace.data
        kin = pin.computeKineticEnergy(h.model, data, q, v)
        pot = pin.computePotentialEnergy(h.model, data, q)
        return float(kin), float(pot)
