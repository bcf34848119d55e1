"""Kinematics and mass matrices of N poses at once (numpy broadcasting, no Python loop over
poses), the vectorised twins of :mod:`hexkit.model.kinematics`, :mod:`hexkit.model.newton_euler`
and :mod:`hexkit.model.effectiveness` that the workspace studies, the trajectories and the
cueing evaluate over pose stacks.

Poses are offsets ``[x, y, z, roll, pitch, yaw]`` [m, rad] from the neutral pose, as in
:func:`hexkit.model.kinematics.pose_from_offset`. :func:`cartesian_mass_batch` is the Cartesian
mass of Eq. (6) about the platform origin in the base frame, split into platform and legs. Each
leg adds, at its upper gimbal, m2 s s^T + (i1 + m1 r1^2 + i2 + m2 (L - r2)^2) / L^2 (I - s s^T)
(DESIGN.md section 3 (c)); this neglects only the legs' spin about their own axis (axial inertia,
about 1 kg m^2 each, set by the universal joints away from neutral), so G agrees with Pinocchio's
constrained model to ~1e-12 at neutral and to ~1e-4 relative elsewhere.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._kernel.fastmath import skew
from ..errors import SingularPoseError
from .loader import HexapodModel
from .newton_euler import MassProperties
from .rotations import euler_to_rotation

__all__ = ["BatchKinematics", "batch_kinematics", "cartesian_mass_batch", "effectiveness_batch", "platform_mass_batch", "reduce_to_legs", "rotations_from_offsets"]


def rotations_from_offsets(hexapod: HexapodModel, offsets: np.ndarray) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) @ neutral rotation for each offset, shape (N, 3, 3)."""
    return euler_to_rotation(offsets[:, 3], offsets[:, 4], offsets[:, 5]) @ hexapod.geometry.neutral_rotation


class BatchKinematics(NamedTuple):
    """Inverse kinematics (Eq. 2) of N poses; everything in the base frame.

    Attributes:
        rotation: Platform rotations, shape (N, 3, 3).
        lengths: Leg lengths L_i, shape (N, 6), [m].
        units: Unit leg vectors s_i, shape (N, 6, 3).
        arms: R p_i, upper gimbal relative to the platform origin, shape (N, 6, 3), [m].
        H: Leg Jacobians [s_i; (R p_i) x s_i] (Eqs. 6-7), shape (N, 6, 6), about the platform origin.
    """

    rotation: np.ndarray
    lengths: np.ndarray
    units: np.ndarray
    arms: np.ndarray
    H: np.ndarray


def batch_kinematics(hexapod: HexapodModel, offsets: np.ndarray) -> BatchKinematics:
    """:func:`hexkit.model.kinematics.inverse_kinematics` and H for N offsets (N, 6) at once."""
    offsets = np.atleast_2d(np.asarray(offsets, dtype=float))
    g = hexapod.geometry
    R = rotations_from_offsets(hexapod, offsets)
    arms = np.einsum("nij,kj->nki", R, g.upper_joints)
    S = (g.neutral_position + offsets[:, :3])[:, None, :] + arms - g.lower_joints
    L = np.sqrt(np.einsum("nki,nki->nk", S, S))
    s = S / L[..., None]
    H = np.concatenate([s, np.cross(arms, s)], axis=2).transpose(0, 2, 1)
    return BatchKinematics(R, L, s, arms, H)


def platform_mass_batch(rotation: np.ndarray, mp: MassProperties) -> np.ndarray:
    """Cartesian mass of the platform alone (the M_s of Eq. 24) for platform rotations of shape
    (..., 3, 3): shape (..., 6, 6), about the platform origin in the base frame, for the twist
    [velocity of the origin; omega]. Units as :func:`cartesian_mass_batch`."""
    R = np.asarray(rotation, dtype=float)
    m = mp.platform_mass
    rx = skew(R @ np.asarray(mp.platform_cog, dtype=float))  # [R c_p]x, CoG lever in the base frame
    M = np.zeros(R.shape[:-2] + (6, 6))
    M[..., :3, :3] = m * np.eye(3)
    M[..., :3, 3:] = -m * rx
    M[..., 3:, :3] = m * rx
    M[..., 3:, 3:] = R @ mp.platform_inertia @ np.swapaxes(R, -1, -2) - m * rx @ rx
    return M


def cartesian_mass_batch(kin: BatchKinematics, mp: MassProperties) -> tuple[np.ndarray, np.ndarray]:
    """Cartesian mass (Eq. 6) of the platform and of the six legs, each (N, 6, 6), about the
    platform origin in the base frame, for the twist [velocity of the origin; omega].

    Units: [kg] (translational block), [kg m] (coupling), [kg m^2] (rotational block). The legs
    neglect their axial spin inertia (see the module docstring).
    """
    Mp = platform_mass_batch(kin.rotation, mp)
    s, L = kin.units, kin.lengths
    c = (mp.cylinder_inertia + mp.cylinder_mass * mp.cylinder_cog**2 + mp.piston_inertia
         + mp.piston_mass * (L - mp.piston_cog) ** 2) / L**2
    ss = np.einsum("nki,nkj->nkij", s, s)
    A = mp.piston_mass * ss + c[..., None, None] * (np.eye(3) - ss)  # (N, 6, 3, 3) at each upper gimbal
    ax = skew(kin.arms)
    Aax = A @ ax
    Ml = np.empty_like(Mp)
    Ml[:, :3, :3] = A.sum(axis=1)
    Ml[:, :3, 3:] = -Aax.sum(axis=1)
    Ml[:, 3:, :3] = (ax @ A).sum(axis=1)
    Ml[:, 3:, 3:] = -(ax @ Aax).sum(axis=1)
    return Mp, Ml


def reduce_to_legs(H: np.ndarray, M: np.ndarray) -> np.ndarray:
    """G = H^T M^-1 H (Eq. 18), symmetrised, [1/kg], for one pose (H, M of shape (6, 6)) or a
    stack (..., 6, 6); H and M about the same point, in the same frame.

    Raises:
        SingularPoseError: M is singular (at some pose of the stack).
    """
    try:
        G = np.swapaxes(H, -1, -2) @ np.linalg.solve(M, H)
    except np.linalg.LinAlgError:
        raise SingularPoseError("Cartesian mass matrix is singular" + (" at some pose" if np.ndim(M) > 2 else "")) from None
    return 0.5 * (G + np.swapaxes(G, -1, -2))


def effectiveness_batch(kin: BatchKinematics, M: np.ndarray) -> np.ndarray:
    """G = H^T M^-1 H (Eq. 18) at each pose of ``kin``, shape (N, 6, 6), [1/kg], symmetrised
    (:func:`reduce_to_legs`).

    Raises:
        SingularPoseError: M is singular at some pose.
    """
    return reduce_to_legs(kin.H, M)
