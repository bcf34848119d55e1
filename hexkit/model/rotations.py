"""The rotation convention of hexkit, in one place: z-y-x Euler angles (roll, pitch, yaw).

R = Rz(yaw) Ry(pitch) Rx(roll) (the aerospace order, as URDF's ``rpy`` and Pinocchio's
``pin.rpy.rpyToMatrix``), angles in [rad]. A platform offset ``[x, y, z, roll, pitch, yaw]``
rotates the platform by R(roll, pitch, yaw) @ neutral rotation, base frame.

Every function broadcasts: scalar angles give one (3, 3) matrix, arrays of angles of shape S a
stack of shape S + (3, 3), so the 1 kHz scalar path and the 10^4-pose batched maps use the same
formulas.

- :func:`euler_to_rotation` / :func:`rotation_to_euler`: angles <-> matrix (the inverse returns
  pitch in [-pi/2, pi/2]; at |pitch| = pi/2, where only roll - yaw or roll + yaw is defined, it
  returns yaw = 0);
- :func:`euler_angular_motion`: angular velocity and acceleration (base frame) from the angle
  rates and accelerations, omega = E(angles) angle_rates.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["euler_angular_motion", "euler_to_rotation", "rotation_to_euler"]

_SCALARS = (float, int, np.floating, np.integer)


def _matrix_entries(cr, sr, cp, sp, cy, sy) -> tuple:
    # The nine entries of Rz(yaw) Ry(pitch) Rx(roll), row by row (c*, s*: cosines and sines).
    return (cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
            sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
            -sp, cp * sr, cp * cr)


def euler_to_rotation(roll, pitch, yaw) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), angles in [rad]; shape (3, 3), or S + (3, 3) for angle
    arrays of (broadcast) shape S."""
    if all(isinstance(x, _SCALARS) for x in (roll, pitch, yaw)):  # one rotation: math is ~10x faster
        r, p, y = float(roll), float(pitch), float(yaw)
        entries = _matrix_entries(math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y))
        return np.array(entries).reshape(3, 3)
    a = np.stack(np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (roll, pitch, yaw))), axis=-1)
    c, s = np.cos(a), np.sin(a)
    entries = _matrix_entries(c[..., 0], s[..., 0], c[..., 1], s[..., 1], c[..., 2], s[..., 2])
    return np.stack(entries, axis=-1).reshape(a.shape[:-1] + (3, 3))


def rotation_to_euler(R) -> np.ndarray:
    """Inverse of :func:`euler_to_rotation`: (roll, pitch, yaw) [rad], shape (3,) or S + (3,)
    for a stack of rotations S + (3, 3); pitch in [-pi/2, pi/2], roll and yaw in [-pi, pi]."""
    R = np.asarray(R, dtype=float)
    cp = np.hypot(R[..., 0, 0], R[..., 1, 0])
    pitch = np.arctan2(-R[..., 2, 0], cp)
    lock = cp < 1e-12  # |pitch| = pi/2: only roll -/+ yaw is defined; yaw := 0, roll from the 2x2 block
    roll = np.where(lock, np.arctan2(-R[..., 1, 2], R[..., 1, 1]), np.arctan2(R[..., 2, 1], R[..., 2, 2]))
    yaw = np.where(lock, 0.0, np.arctan2(R[..., 1, 0], R[..., 0, 0]))
    return np.stack([roll, pitch, yaw], axis=-1)


def euler_angular_motion(angles, rates, accelerations) -> tuple[np.ndarray, np.ndarray]:
    """Angular velocity and acceleration, base frame, of R(roll, pitch, yaw) moving with the
    given angle rates and accelerations: omega = E rates, alpha = E accelerations + E_dot rates,
    E = [[cy cp, -sy, 0], [sy cp, cy, 0], [-sp, 0, 1]].

    Args:
        angles, rates, accelerations: (roll, pitch, yaw) and their derivatives, shape (..., 3),
            [rad, rad/s, rad/s^2].

    Returns:
        (omega, alpha), each of shape (..., 3), [rad/s, rad/s^2].
    """
    angles, rates, accelerations = (np.asarray(x, dtype=float) for x in (angles, rates, accelerations))
    c, s = np.cos(angles), np.sin(angles)
    cp, cy, sp, sy = c[..., 1], c[..., 2], s[..., 1], s[..., 2]
    dp, dy = rates[..., 1], rates[..., 2]
    zero, one = np.zeros_like(cp), np.ones_like(cp)
    E = np.stack([cy * cp, -sy, zero, sy * cp, cy, zero, -sp, zero, one], axis=-1).reshape(cp.shape + (3, 3))
    dE = np.stack([-sy * dy * cp - cy * sp * dp, -cy * dy, zero,
                   cy * dy * cp - sy * sp * dp, -sy * dy, zero,
                   -cp * dp, zero, zero], axis=-1).reshape(cp.shape + (3, 3))
    omega = np.einsum("...ij,...j->...i", E, rates)
    alpha = np.einsum("...ij,...j->...i", E, accelerations) + np.einsum("...ij,...j->...i", dE, rates)
    return omega, alpha
