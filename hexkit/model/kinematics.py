"""Kinematics of the 6-UPS platform: analytic IK (Eq. 2), the leg Jacobian H (Eqs. 6-7), its
velocity-product term U (Eq. 8), the map to Pinocchio's closed tree configuration, and forward
kinematics by Newton-Raphson. Euler angles follow :mod:`hexkit.model.rotations` (z-y-x).

Conventions: a pose is (``position``, ``rotation``) = T_base_platform (platform origin in the base
frame [m], rotation matrix). A twist is (``velocity``, ``omega``): velocity of the platform origin
and angular velocity, both in the base frame [m/s, rad/s]. H maps leg forces to the wrench on the
platform in the base frame, about the platform origin; L_dot = H^T [velocity; omega].
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .._kernel.fastmath import cross_rows, skew
from .._kernel.tree import fk_newton, pose_defect, tree_state
from ..errors import ConvergenceError, ParameterError, SingularPoseError, StrokeError
from ..validate import integer, number, rotation, vector
from .loader import HexapodModel
from .rotations import euler_to_rotation

__all__ = [
    "ForwardKinematicsResult",
    "LegKinematics",
    "Pose",
    "Twist",
    "checked_pose",
    "configuration",
    "forward_kinematics",
    "inverse_kinematics",
    "leg_jacobian",
    "leg_velocity_product",
    "platform_state",
    "pose_from_configuration",
    "pose_from_offset",
]


class Pose(NamedTuple):
    """T_base_platform.

    Attributes:
        position: Platform origin in the base frame, shape (3,), [m].
        rotation: Platform orientation in the base frame, shape (3, 3).
    """

    position: np.ndarray
    rotation: np.ndarray


class Twist(NamedTuple):
    """Platform velocity, both parts in the base frame.

    Attributes:
        velocity: Velocity of the platform origin, shape (3,), [m/s].
        omega: Angular velocity, shape (3,), [rad/s].
    """

    velocity: np.ndarray
    omega: np.ndarray

    @staticmethod
    def zero() -> "Twist":
        return Twist(np.zeros(3), np.zeros(3))

    def vector(self) -> np.ndarray:
        """[velocity; omega], shape (6,)."""
        return np.concatenate([self.velocity, self.omega])


class LegKinematics(NamedTuple):
    """Result of :func:`inverse_kinematics`.

    Attributes:
        lengths: Gimbal-to-gimbal leg lengths L_i, shape (6,), [m].
        units: Unit leg vectors s_i (lower to upper gimbal) in the base frame, shape (6, 3).
        upper_world: Upper gimbal centres in the base frame, shape (6, 3), [m].
        arms: R p_i, upper gimbal relative to the platform origin in the base frame, (6, 3), [m].
        gimbal_angles: Universal-joint angles (u1, u2) per leg, shape (6, 2), [rad].
    """

    lengths: np.ndarray
    units: np.ndarray
    upper_world: np.ndarray
    arms: np.ndarray
    gimbal_angles: np.ndarray


def pose_from_offset(hexapod: HexapodModel, offset) -> Pose:
    """Pose from an offset ``[x, y, z, roll, pitch, yaw]`` relative to neutral, [m, rad]:
    position = neutral position + (x, y, z), rotation = R(roll, pitch, yaw) @ neutral rotation.

    Raises:
        ParameterError: ``offset`` is not six finite numbers.
    """
    offset = vector(offset, "offset", 6)
    g = hexapod.geometry
    return Pose(g.neutral_position + offset[:3], euler_to_rotation(*offset[3:]) @ g.neutral_rotation)


def checked_pose(pose, field: str = "pose") -> Pose:
    """``pose`` as a :class:`Pose` of float arrays, or :class:`ParameterError` when its position
    is not a finite (3,) vector or its rotation not a 3x3 rotation matrix (orthonormal within
    1e-6, det +1). Any (position, rotation) pair is accepted. Costs < 1 us for a valid Pose."""
    if type(pose) is Pose:
        p, R = pose
        if (type(p) is np.ndarray and type(R) is np.ndarray and p.shape == (3,) and R.shape == (3, 3)
                and p.dtype == np.float64 and R.dtype == np.float64 and 0.0 <= pose_defect(p, R) <= 1e-6):
            return pose

    try:
        position, R = pose
    except (TypeError, ValueError):
        raise ParameterError(field, f"must be a Pose (position (3,), rotation (3, 3)), got {type(pose).__name__}") from None
    return Pose(vector(position, f"{field}.position", 3), rotation(R, f"{field}.rotation"))


def _to_leg_frames(hexapod: HexapodModel, vectors: np.ndarray) -> np.ndarray:
    """Express one vector per leg, (6, 3) in the base frame, in that leg's lower gimbal frame."""
    return (hexapod.geometry.leg_frames_transpose_block @ vectors.reshape(18)).reshape(6, 3)


def inverse_kinematics(hexapod: HexapodModel, pose: Pose, check_stroke: bool = True,
                       time: float | None = None) -> LegKinematics:
    """Analytic inverse kinematics, Eq. (2): S_i = c + R p_i - b_i.

    Raises:
        StrokeError: a leg leaves its actuator stroke (when ``check_stroke``).
        ParameterError: ``pose`` is not a finite position and a rotation matrix.
    """
    pose = checked_pose(pose)
    g = hexapod.geometry
    arms = g.upper_joints @ pose.rotation.T
    upper = arms + pose.position
    S = upper - g.lower_joints
    L = np.sqrt((S * S).sum(axis=1))
    if check_stroke:
        bad = np.flatnonzero((L < g.min_length) | (L > g.max_length) | ~np.isfinite(L))
        if bad.size:
            i = int(bad[0])
            raise StrokeError(i, float(L[i]), (float(g.min_length[i]), float(g.max_length[i])), time)
    s = S / L[:, None]
    local = _to_leg_frames(hexapod, s)
    angles = np.empty((6, 2))
    angles[:, 0] = np.arctan2(-local[:, 1], local[:, 2])
    angles[:, 1] = np.arcsin(local[:, 0].clip(-1.0, 1.0))
    return LegKinematics(L, s, upper, arms, angles)


def leg_jacobian(legs: LegKinematics) -> np.ndarray:
    """H = [s_i; (R p_i) x s_i], shape (6, 6), column i for leg i (Eqs. 6-7): L_dot = H^T x_dot."""
    if not isinstance(legs, LegKinematics):
        raise ParameterError("legs", f"must be the LegKinematics of inverse_kinematics, got {type(legs).__name__}")
    return np.vstack([legs.units.T, cross_rows(legs.arms, legs.units).T])


def leg_velocity_product(legs: LegKinematics, twist: Twist) -> np.ndarray:
    """U = H_dot^T x_dot of Eq. (8): the leg accelerations at zero platform acceleration, (6,), [m/s^2]."""
    W = skew(twist.omega)
    qd = twist.velocity + legs.arms @ W.T
    Ld = np.einsum("ij,ij->i", legs.units, qd)
    sd = (qd - Ld[:, None] * legs.units) / legs.lengths[:, None]
    centripetal = legs.arms @ (W @ W).T
    return np.einsum("ij,ij->i", legs.units, centripetal) + legs.lengths * np.einsum("ij,ij->i", sd, sd)


def platform_state(pose: Pose, twist: Twist | None = None) -> np.ndarray:
    """Plant state vector (13,): ``[position (3), quaternion xyzw (4), velocity (3), omega (3)]``,
    base frame, velocity of the platform origin [m, -, m/s, rad/s]."""
    x = np.zeros(13)
    x[0:3] = pose.position
    # Fortran order: pin 4.1.0's Quaternion(R) leaks 80 B per call on a C-order 3x3 array.
    x[3:7] = pin.Quaternion(np.asfortranarray(pose.rotation, dtype=float)).coeffs()
    if twist is not None:
        x[7:10] = twist.velocity
        x[10:13] = twist.omega
    return x


def configuration(hexapod: HexapodModel, pose: Pose, twist: Twist | None = None,
                  check_stroke: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Closed tree configuration (q, v) of Pinocchio's model for a platform pose and twist: the
    analytic IK (Eq. 2) plus the universal-joint angles and rates, compiled
    (:func:`hexkit._kernel.tree.tree_state`; the plant runs it four times per 1 kHz step).

    Returns:
        q: shape (nq,); v: shape (nv,) (zeros if ``twist`` is None). The free-flyer velocity is in
        the platform (LOCAL) frame, as Pinocchio defines it.

    Raises:
        StrokeError: a leg leaves its stroke (when ``check_stroke``).
    """
    pose = checked_pose(pose)
    if twist is not None and not (type(twist) is Twist and all(
            type(a) is np.ndarray and a.shape == (3,) for a in twist) and np.isfinite(twist[0].sum() + twist[1].sum())):
        try:
            velocity, omega = twist
        except (TypeError, ValueError):
            raise ParameterError("twist", f"must be a Twist (velocity (3,), omega (3,)), got {type(twist).__name__}") from None
        twist = Twist(vector(velocity, "twist.velocity", 3), vector(omega, "twist.omega", 3))
    if check_stroke:
        inverse_kinematics(hexapod, pose, check_stroke=True)
    q = np.empty(hexapod.nq)
    v = np.zeros(hexapod.nv)
    tree_state(platform_state(pose, twist), *hexapod.kernel_layout.tree_state_args, q, v)
    return q, v


def pose_from_configuration(hexapod: HexapodModel, q: np.ndarray) -> Pose:
    """Platform pose T_base_platform read from the free-flyer part of ``q``."""
    i = hexapod.ff_idx_q
    T = hexapod.T_world_ffjoint
    R_local = pin.Quaternion(np.asarray(q[i + 3:i + 7])).normalized().matrix()
    return Pose(T.translation + T.rotation @ q[i:i + 3], T.rotation @ R_local)


class ForwardKinematicsResult(NamedTuple):
    """Result of :func:`forward_kinematics`.

    Attributes:
        pose: The platform pose whose IK gives the requested lengths.
        residual: max |L_i(pose) - L_i| in [m].
        iterations: Newton iterations used.
    """

    pose: Pose
    residual: float
    iterations: int


def forward_kinematics(hexapod: HexapodModel, lengths, initial: Pose | None = None,
                       tol: float = 1e-12, max_iterations: int = 50,
                       check_stroke: bool = True) -> ForwardKinematicsResult:
    """Platform pose from six leg lengths by Newton-Raphson on SE(3) (no closed form exists).

    Args:
        lengths: Leg lengths, shape (6,), [m].
        initial: Starting pose (default neutral); the previous solution makes it converge in 2-3
            iterations at 1 kHz.
        tol: Convergence threshold on max |leg length error| in [m].
        check_stroke: Refuse lengths outside the actuator stroke (the solution would be a pose
            the machine cannot reach).

    Raises:
        StrokeError: a length is outside its leg's stroke (when ``check_stroke``).
        ParameterError: ``lengths`` is not 6 numbers, bad ``initial``, ``tol`` or ``max_iterations``.
        ConvergenceError: no convergence in ``max_iterations`` (lengths not assemblable?).
        SingularPoseError: H is singular along the way.
    """
    try:
        target = np.asarray(lengths, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError("lengths", f"must be 6 numbers [m], got {lengths!r}") from None
    if target.shape != (6,):
        raise ParameterError("lengths", f"must have shape (6,), got {target.shape}")
    if not np.all(np.isfinite(target)):
        raise ConvergenceError("forward kinematics got non-finite leg lengths", float("nan"), 0)
    tol = number(tol, "tol", minimum=0.0, maximum=1.0, unit="m")
    max_iterations = integer(max_iterations, "max_iterations", minimum=1, maximum=10_000)
    g = hexapod.geometry
    if check_stroke:
        bad = np.flatnonzero((target < g.min_length) | (target > g.max_length))
        if bad.size:
            i = int(bad[0])
            raise StrokeError(i, float(target[i]), (float(g.min_length[i]), float(g.max_length[i])))
    pose = checked_pose(initial, "initial") if initial is not None else Pose(g.neutral_position.copy(),
                                                                             g.neutral_rotation.copy())
    c = np.array(pose.position, dtype=float)
    R = np.array(pose.rotation, dtype=float)
    # Compiled Newton iteration (hexkit._kernel.tree.fk_newton): steps H^-T (L_target - L),
    # c += dc, R = exp(dphi) R, the same iteration as H = leg_jacobian gives.
    status, residual, iterations = fk_newton(target, c, R, g.upper_joints, g.lower_joints, tol, max_iterations)
    if status == 1:
        raise SingularPoseError(f"forward kinematics hit a singular leg Jacobian at iteration {iterations + 1}")
    if status == 2:
        raise ConvergenceError("forward kinematics did not converge", float(residual), max_iterations)
    return ForwardKinematicsResult(Pose(c, R), float(residual), int(iterations))
