"""Closed-form dynamics of the 6-UPS platform (Eq. 6), independent of Pinocchio.

This is the reference against which the Pinocchio plant is checked. Every body's velocity and
acceleration is written out analytically from the platform motion:

- leg i: upper gimbal q_i = c + R p_i, leg vector S_i = q_i - b_i = L_i s_i (Eq. 2), so
  s_dot = (q_dot - L_dot s) / L and s_ddot = (q_ddot - L_ddot s - 2 L_dot s_dot) / L;
- the leg's angular velocity is s x s_dot plus a spin about s fixed by the universal joint: with
  a_1 the first (base-fixed) gimbal axis and u = s x a_1, the spin is -(a_1.s)(s_dot.u)/|u|^2
  (the second gimbal axis is parallel to u). The spin vanishes at neutral, where a_1 is normal to
  the leg, so the leg model of the paper (no spin) agrees there;
- cylinder CoG at b + r_1 s, piston CoG at b + (L - r_2) s, both rotating with the leg;
  axisymmetric inertias i (I - s s^T) + i_axial s s^T about their CoGs;
- the platform CoG at c + R c_p with inertia R I_p R^T.

With each body's velocity linear in the platform twist x_dot = [c_dot; omega] (base frame), the
principle of virtual power gives M(x) x_ddot + eta(x, x_dot) = H F (Eq. 6) with
M = sum_b J_b^T M_b J_b and eta = sum_b J_b^T w_b, w_b the Newton-Euler wrench of body b at zero
platform acceleration (including gravity). Everything about the platform origin, in the base
frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .kinematics import Pose, Twist, inverse_kinematics, leg_jacobian, leg_velocity_product
from .loader import HexapodModel
from .params import SRSParams

__all__ = ["MassProperties", "closed_form_accelerations", "closed_form_energy", "closed_form_terms", "joint_space_terms"]


@dataclass(frozen=True)
class MassProperties:
    """Inertial parameters used by the closed-form model (a subset of :class:`SRSParams`).

    Attributes:
        platform_mass: [kg]. platform_cog: CoG in the platform frame (3,) [m].
        platform_inertia: about the CoG, platform frame, (3, 3) [kg m^2].
        cylinder_mass, cylinder_cog, cylinder_inertia, cylinder_axial_inertia: lower leg part:
            [kg], distance of the CoG from the lower gimbal [m], transverse and axial inertia
            about the CoG [kg m^2].
        piston_mass, piston_cog, piston_inertia, piston_axial_inertia: upper leg part, CoG
            distance measured from the upper gimbal.
        gravity: [m/s^2] along -z of the base frame.
    """

    platform_mass: float
    platform_cog: np.ndarray
    platform_inertia: np.ndarray
    cylinder_mass: float
    cylinder_cog: float
    cylinder_inertia: float
    cylinder_axial_inertia: float
    piston_mass: float
    piston_cog: float
    piston_inertia: float
    piston_axial_inertia: float
    gravity: float = 9.81

    @staticmethod
    def from_model(hexapod: HexapodModel, gravity: float | None = None) -> "MassProperties":
        """Read from the Pinocchio model's body inertias (as loaded from the URDF); legs from leg 0."""
        m = hexapod.model
        P = m.inertias[hexapod.platform_joint_id]
        cyl = m.inertias[hexapod.u2_joint_ids[0]]
        pis = m.inertias[hexapod.act_joint_ids[0]]
        g = -float(m.gravity.linear[2]) if gravity is None else gravity
        return MassProperties(
            float(P.mass), P.lever.copy(), P.inertia.copy(),
            float(cyl.mass), float(cyl.lever[2]), float(cyl.inertia[0, 0]), float(cyl.inertia[2, 2]),
            float(pis.mass), float(-pis.lever[2]), float(pis.inertia[0, 0]), float(pis.inertia[2, 2]), g,
        )

    @staticmethod
    def from_params(p: SRSParams) -> "MassProperties":
        """Straight from the parameter set (not through the URDF or Pinocchio)."""
        return MassProperties(
            p.platform_mass, np.array(p.platform_cog, dtype=float), p.platform_inertia,
            p.cylinder_mass, p.cylinder_cog, p.cylinder_inertia, p.cylinder_axial_inertia,
            p.piston_mass, p.piston_cog, p.piston_inertia, p.piston_axial_inertia, p.gravity,
        )


class _Bodies(NamedTuple):
    # Per body b (platform, 6 cylinders, 6 pistons): mass (13,), inertia in base frame (13,3,3),
    # CoG velocity (13,3), angular velocity (13,3), CoG acceleration (13,3), angular acc (13,3).
    mass: np.ndarray
    inertia: np.ndarray
    vel: np.ndarray
    omega: np.ndarray
    acc: np.ndarray
    alpha: np.ndarray


def _dot(a, b):
    return np.einsum("ij,ij->i", a, b)


def _bodies(hexapod: HexapodModel, mp: MassProperties, pose: Pose, twist: Twist,
            lin_acc: np.ndarray, ang_acc: np.ndarray) -> _Bodies:
    g = hexapod.geometry
    legs = inverse_kinematics(hexapod, pose, check_stroke=False)
    s, L, r = legs.units, legs.lengths, legs.arms
    v, w = twist.velocity, twist.omega
    qd = v + np.cross(w, r)
    qdd = lin_acc + np.cross(ang_acc, r) + np.cross(w, np.cross(w, r))
    Ld = _dot(s, qd)
    sd = (qd - Ld[:, None] * s) / L[:, None]
    Ldd = _dot(s, qdd) + L * _dot(sd, sd)
    sdd = (qdd - Ldd[:, None] * s - 2 * Ld[:, None] * sd) / L[:, None]
    a1 = g.leg_frames[:, :, 0]
    u = np.cross(s, a1)
    n, c, wu = _dot(u, u), _dot(a1, s), _dot(sd, u)
    spin = -c * wu / n
    ud = np.cross(sd, a1)
    spin_d = -(_dot(a1, sd) * wu + c * _dot(sdd, u)) / n + c * wu * 2 * _dot(u, ud) / n**2
    omega_leg = np.cross(s, sd) + spin[:, None] * s
    alpha_leg = np.cross(s, sdd) + spin_d[:, None] * s + spin[:, None] * sd

    R = pose.rotation
    rc = R @ mp.platform_cog
    p_vel = v + np.cross(w, rc)
    p_acc = lin_acc + np.cross(ang_acc, rc) + np.cross(w, np.cross(w, rc))
    ss = np.einsum("ni,nj->nij", s, s)
    eye = np.eye(3)
    I_cyl = mp.cylinder_inertia * (eye - ss) + mp.cylinder_axial_inertia * ss
    I_pis = mp.piston_inertia * (eye - ss) + mp.piston_axial_inertia * ss
    dp = (L - mp.piston_cog)[:, None]
    return _Bodies(
        mass=np.concatenate([[mp.platform_mass], np.full(6, mp.cylinder_mass), np.full(6, mp.piston_mass)]),
        inertia=np.concatenate([(R @ mp.platform_inertia @ R.T)[None], I_cyl, I_pis]),
        vel=np.vstack([p_vel, mp.cylinder_cog * sd, Ld[:, None] * s + dp * sd]),
        omega=np.vstack([w, omega_leg, omega_leg]),
        acc=np.vstack([p_acc, mp.cylinder_cog * sdd, Ldd[:, None] * s + 2 * Ld[:, None] * sd + dp * sdd]),
        alpha=np.vstack([ang_acc, alpha_leg, alpha_leg]),
    )


def closed_form_terms(hexapod: HexapodModel, mp: MassProperties, pose: Pose,
                      twist: Twist) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M (6, 6) [kg, kg m, kg m^2], eta (6,) [N, N m] and H (6, 6) of Eq. (6), about the platform
    origin in the base frame."""
    zero = np.zeros(3)
    M = np.zeros((6, 6))
    J = []
    for k in range(6):
        e = np.zeros(6)
        e[k] = 1.0
        b = _bodies(hexapod, mp, pose, Twist(e[:3], e[3:]), zero, zero)
        J.append(np.concatenate([b.vel, b.omega], axis=1))  # (13, 6): body b's [v; w] per unit twist
    J = np.stack(J, axis=2)  # (13, 6 [v, w], 6 twist)
    Jv, Jw = J[:, :3, :], J[:, 3:, :]
    M = np.einsum("b,bik,bil->kl", _bodies_mass(mp), Jv, Jv) + np.einsum("bik,bij,bjl->kl", Jw, _inertias(hexapod, mp, pose), Jw)
    b = _bodies(hexapod, mp, pose, twist, zero, zero)
    gvec = np.array([0.0, 0.0, -mp.gravity])
    force = b.mass[:, None] * (b.acc - gvec)
    torque = np.einsum("bij,bj->bi", b.inertia, b.alpha) + np.cross(b.omega, np.einsum("bij,bj->bi", b.inertia, b.omega))
    eta = np.einsum("bik,bi->k", Jv, force) + np.einsum("bik,bi->k", Jw, torque)
    H = leg_jacobian(inverse_kinematics(hexapod, pose, check_stroke=False))
    return M, eta, H


def _bodies_mass(mp: MassProperties) -> np.ndarray:
    return np.concatenate([[mp.platform_mass], np.full(6, mp.cylinder_mass), np.full(6, mp.piston_mass)])


def _inertias(hexapod: HexapodModel, mp: MassProperties, pose: Pose) -> np.ndarray:
    zero = np.zeros(3)
    return _bodies(hexapod, mp, pose, Twist(zero, zero), zero, zero).inertia


def closed_form_accelerations(hexapod: HexapodModel, mp: MassProperties, pose: Pose, twist: Twist,
                              forces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Platform acceleration [c_ddot; omega_dot] (6,) and leg accelerations L_ddot (6,) from
    Eq. (6) and Eq. (8): x_ddot = M^-1 (H F - eta), L_ddot = H^T x_ddot + U."""
    M, eta, H = closed_form_terms(hexapod, mp, pose, twist)
    xdd = np.linalg.solve(M, H @ np.asarray(forces, dtype=float) - eta)
    b = _bodies(hexapod, mp, pose, twist, xdd[:3], xdd[3:])
    legs = inverse_kinematics(hexapod, pose, check_stroke=False)
    # L_ddot of each leg is s . (acceleration of its upper gimbal) + L |s_dot|^2; recover it from
    # the piston CoG acceleration's axial component: a_pis . s = L_ddot - (L - r2) |s_dot|^2.
    vel_p, acc_p = b.vel[7:], b.acc[7:]
    s, L = legs.units, legs.lengths
    sd = (vel_p - _dot(vel_p, s)[:, None] * s) / (L - mp.piston_cog)[:, None]
    Ldd = _dot(acc_p, s) + (L - mp.piston_cog) * _dot(sd, sd)
    return xdd, Ldd


def closed_form_energy(hexapod: HexapodModel, mp: MassProperties, pose: Pose, twist: Twist) -> tuple[float, float]:
    """(kinetic, potential) energy in [J]; potential zero at the base origin height."""
    zero = np.zeros(3)
    b = _bodies(hexapod, mp, pose, twist, zero, zero)
    kin = 0.5 * float(np.sum(b.mass * _dot(b.vel, b.vel)) + np.einsum("bi,bij,bj->", b.omega, b.inertia, b.omega))
    legs = inverse_kinematics(hexapod, pose, check_stroke=False)
    g = hexapod.geometry
    z_cog = np.concatenate([
        [(pose.position + pose.rotation @ mp.platform_cog)[2]],
        g.lower_joints[:, 2] + mp.cylinder_cog * legs.units[:, 2],
        g.lower_joints[:, 2] + (legs.lengths - mp.piston_cog) * legs.units[:, 2],
    ])
    return kin, float(mp.gravity * np.sum(_bodies_mass(mp) * z_cog))


def joint_space_terms(hexapod: HexapodModel, mp: MassProperties, pose: Pose,
                      twist: Twist) -> tuple[np.ndarray, np.ndarray]:
    """The joint-space form of Eq. (10): L_ddot = G F + b with G = H^T M^-1 H (Eq. 18) [1/kg] and
    b = -H^T M^-1 eta + U [m/s^2] (gravity, Coriolis/centripetal and the H_dot term of Eq. 8)."""
    M, eta, H = closed_form_terms(hexapod, mp, pose, twist)
    MinvH = np.linalg.solve(M, H)
    G = H.T @ MinvH
    legs = inverse_kinematics(hexapod, pose, check_stroke=False)
    b = -MinvH.T @ eta + leg_velocity_product(legs, twist)
    return 0.5 * (G + G.T), b
