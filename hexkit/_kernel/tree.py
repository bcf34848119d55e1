"""Compiled hot-path kernels (numba) of the plant evaluation, four per 1 kHz RK4 step.

- :func:`tree_map`: plant state vector (13,) -> Pinocchio's closed tree configuration q, the
  velocity map T (v = T x_dot) and the joint accelerations at zero platform acceleration: the
  analytic IK of Eq. (2) and its derivatives, the single implementation behind
  :func:`tree_state`, :func:`hexkit.model.kinematics.configuration` and the reduced plant;
- :func:`tree_state`: (q, v) from it;
- :func:`joint_forces`: actuator forces plus joint friction -> tau;
- :func:`platform_rates`: Pinocchio's ddq -> time derivative of the plant state.

State vector: ``[position (3) [m], quaternion xyzw (4), velocity (3) [m/s], omega (3) [rad/s]]``,
base frame, velocity of the platform origin. Pinocchio's free-flyer velocity and acceleration are
in the platform (LOCAL) frame. Without numba the same functions run as plain Python (correct,
about 50x slower).
"""

from __future__ import annotations

import math

import numpy as np

try:
    from numba import njit
except ImportError:  # pragma: no cover - numba is a declared dependency
    def njit(*args, **kwargs):
        if args and callable(args[0]):
            return args[0]
        return lambda f: f

__all__ = ["cholesky", "joint_forces", "platform_rates", "pose_defect", "quaternion_xyzw", "rotation",
           "solve_pivot", "spd_solve", "tree_map", "tree_state"]


@njit(cache=True)
def rotation(x, R):
    """R (3, 3) from the (not necessarily normalised) xyzw quaternion x[3:7]; returns the norm."""
    qx, qy, qz, qw = x[3], x[4], x[5], x[6]
    n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    qx, qy, qz, qw = qx / n, qy / n, qz / n, qw / n
    R[0, 0] = 1.0 - 2.0 * (qy * qy + qz * qz)
    R[0, 1] = 2.0 * (qx * qy - qz * qw)
    R[0, 2] = 2.0 * (qx * qz + qy * qw)
    R[1, 0] = 2.0 * (qx * qy + qz * qw)
    R[1, 1] = 1.0 - 2.0 * (qx * qx + qz * qz)
    R[1, 2] = 2.0 * (qy * qz - qx * qw)
    R[2, 0] = 2.0 * (qx * qz - qy * qw)
    R[2, 1] = 2.0 * (qy * qz + qx * qw)
    R[2, 2] = 1.0 - 2.0 * (qx * qx + qy * qy)
    return n


@njit(cache=True)
def quaternion_xyzw(R, out, o):
    """Unit quaternion (xyzw) of rotation matrix R into out[o:o+4] (Shepperd's method)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        w, x, y, z = 0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        w, x, y, z = (R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        w, x, y, z = (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        w, x, y, z = (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s
    out[o], out[o + 1], out[o + 2], out[o + 3] = x, y, z, w


@njit(cache=True)
def tree_map(x, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q, act_q, u1_v, u2_v, act_v,
             q, T, c, with_bias=True):
    """The closed tree at plant state ``x`` (13,) in one pass: configuration q (nq,), the velocity
    map T (nv, 6) with v = T x_dot, and, when ``with_bias``, c (nv,) = T_dot x_dot (joint
    accelerations at zero platform acceleration; left zero otherwise). The single implementation of the analytic IK of Eq. (2) and its first
    two derivatives for the tree (:func:`tree_state` is v = T x_dot of it)."""
    R = np.empty((3, 3))
    rotation(x, R)
    vx, vy, vz = x[7], x[8], x[9]
    wx, wy, wz = x[10], x[11], x[12]
    T[:, :] = 0.0
    c[:] = 0.0
    Rl = np.empty((3, 3))
    for i in range(3):
        q[ff_q + i] = (ff_rot[0, i] * (x[0] - ff_trans[0]) + ff_rot[1, i] * (x[1] - ff_trans[1])
                       + ff_rot[2, i] * (x[2] - ff_trans[2]))
        for j in range(3):
            Rl[i, j] = ff_rot[0, i] * R[0, j] + ff_rot[1, i] * R[1, j] + ff_rot[2, i] * R[2, j]
            T[ff_v + i, j] = R[j, i]  # local linear velocity R^T v
            T[ff_v + 3 + i, 3 + j] = R[j, i]  # local angular velocity R^T w
    quaternion_xyzw(Rl, q, ff_q + 3)
    vl0 = R[0, 0] * vx + R[1, 0] * vy + R[2, 0] * vz
    vl1 = R[0, 1] * vx + R[1, 1] * vy + R[2, 1] * vz
    vl2 = R[0, 2] * vx + R[1, 2] * vy + R[2, 2] * vz
    wl0 = R[0, 0] * wx + R[1, 0] * wy + R[2, 0] * wz
    wl1 = R[0, 1] * wx + R[1, 1] * wy + R[2, 1] * wz
    wl2 = R[0, 2] * wx + R[1, 2] * wy + R[2, 2] * wz
    if with_bias:
        c[ff_v] = -(wl1 * vl2 - wl2 * vl1)
        c[ff_v + 1] = -(wl2 * vl0 - wl0 * vl2)
        c[ff_v + 2] = -(wl0 * vl1 - wl1 * vl0)
    for k in range(6):
        px, py, pz = upper[k, 0], upper[k, 1], upper[k, 2]
        ax = R[0, 0] * px + R[0, 1] * py + R[0, 2] * pz
        ay = R[1, 0] * px + R[1, 1] * py + R[1, 2] * pz
        az = R[2, 0] * px + R[2, 1] * py + R[2, 2] * pz
        Sx, Sy, Sz = x[0] + ax - lower[k, 0], x[1] + ay - lower[k, 1], x[2] + az - lower[k, 2]
        L = math.sqrt(Sx * Sx + Sy * Sy + Sz * Sz)
        sx, sy, sz = Sx / L, Sy / L, Sz / L
        Fk = leg_frames[k]
        s0 = Fk[0, 0] * sx + Fk[1, 0] * sy + Fk[2, 0] * sz
        s1 = Fk[0, 1] * sx + Fk[1, 1] * sy + Fk[2, 1] * sz
        s2 = Fk[0, 2] * sx + Fk[1, 2] * sy + Fk[2, 2] * sz
        q[u1_q[k]] = math.atan2(-s1, s2)
        q[u2_q[k]] = math.asin(min(1.0, max(-1.0, s0)))
        q[act_q[k]] = L
        D = s1 * s1 + s2 * s2
        r = 1.0 - s0 * s0
        sr = math.sqrt(r)
        # T rows: for a unit twist column j, the upper gimbal moves with e_j or e_j x arm.
        for j in range(6):
            if j < 3:
                gx, gy, gz = (1.0 if j == 0 else 0.0), (1.0 if j == 1 else 0.0), (1.0 if j == 2 else 0.0)
            else:
                ex_, ey_, ez_ = (1.0 if j == 3 else 0.0), (1.0 if j == 4 else 0.0), (1.0 if j == 5 else 0.0)
                gx, gy, gz = ey_ * az - ez_ * ay, ez_ * ax - ex_ * az, ex_ * ay - ey_ * ax
            ld = sx * gx + sy * gy + sz * gz
            dx, dy, dz = (gx - ld * sx) / L, (gy - ld * sy) / L, (gz - ld * sz) / L
            d0 = Fk[0, 0] * dx + Fk[1, 0] * dy + Fk[2, 0] * dz
            d1 = Fk[0, 1] * dx + Fk[1, 1] * dy + Fk[2, 1] * dz
            d2 = Fk[0, 2] * dx + Fk[1, 2] * dy + Fk[2, 2] * dz
            T[u1_v[k], j] = (s1 * d2 - d1 * s2) / D
            T[u2_v[k], j] = d0 / sr
            T[act_v[k], j] = ld
        if not with_bias:
            continue
        # bias: the same at the actual twist, plus the second-derivative terms
        qdx, qdy, qdz = vx + wy * az - wz * ay, vy + wz * ax - wx * az, vz + wx * ay - wy * ax
        wax, way, waz = wy * az - wz * ay, wz * ax - wx * az, wx * ay - wy * ax
        qax, qay, qaz = wy * waz - wz * way, wz * wax - wx * waz, wx * way - wy * wax
        Ld = sx * qdx + sy * qdy + sz * qdz
        dx, dy, dz = (qdx - Ld * sx) / L, (qdy - Ld * sy) / L, (qdz - Ld * sz) / L
        Ldd = sx * qax + sy * qay + sz * qaz + L * (dx * dx + dy * dy + dz * dz)
        ex = (qax - Ldd * sx - 2.0 * Ld * dx) / L
        ey = (qay - Ldd * sy - 2.0 * Ld * dy) / L
        ez = (qaz - Ldd * sz - 2.0 * Ld * dz) / L
        d0 = Fk[0, 0] * dx + Fk[1, 0] * dy + Fk[2, 0] * dz
        d1 = Fk[0, 1] * dx + Fk[1, 1] * dy + Fk[2, 1] * dz
        d2 = Fk[0, 2] * dx + Fk[1, 2] * dy + Fk[2, 2] * dz
        e0 = Fk[0, 0] * ex + Fk[1, 0] * ey + Fk[2, 0] * ez
        e1 = Fk[0, 1] * ex + Fk[1, 1] * ey + Fk[2, 1] * ez
        e2 = Fk[0, 2] * ex + Fk[1, 2] * ey + Fk[2, 2] * ez
        N = s1 * d2 - d1 * s2
        c[u1_v[k]] = ((s1 * e2 - e1 * s2) * D - N * 2.0 * (s1 * d1 + s2 * d2)) / (D * D)
        c[u2_v[k]] = e0 / sr + d0 * d0 * s0 / (r * sr)
        c[act_v[k]] = Ldd


@njit(cache=True)
def tree_state(x, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v,
               u1_q, u2_q, act_q, u1_v, u2_v, act_v, q, v):
    """Fill q (nq,) and v (nv,) with the closed tree configuration of plant state ``x`` (13,):
    :func:`tree_map`'s configuration and v = T x_dot.

    Args:
        upper: p_i in the platform frame (6, 3). lower: b_i in the base frame (6, 3).
        leg_frames: R0_i of the lower gimbal frames (6, 3, 3). ff_rot, ff_trans: placement of
            the free-flyer joint frame. ff_q, ff_v: its first q / v index. u1_q ... act_v: index
            arrays per leg.
    """
    nv = v.shape[0]
    T = np.empty((nv, 6))
    c = np.empty(nv)
    tree_map(x, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q, act_q, u1_v, u2_v, act_v, q, T, c,
             False)
    for r in range(nv):
        s = 0.0
        for j in range(6):
            s += T[r, j] * x[7 + j]
        v[r] = s


@njit(cache=True)
def joint_forces(v, forces, act_v, gimbal_v, friction, tau):
    """tau (nv,) = actuator ``forces`` (6,) [N] on the prismatic joints plus joint friction.

    Args:
        friction: (prismatic viscous, prismatic Coulomb, gimbal viscous, gimbal Coulomb,
            smoothing velocity), or an empty array for no friction.
    """
    tau[:] = 0.0
    for k in range(act_v.shape[0]):
        tau[act_v[k]] = forces[k]
    if friction.shape[0] == 5:
        pv, pc, gv, gc, vs = friction[0], friction[1], friction[2], friction[3], friction[4]
        for k in range(act_v.shape[0]):
            w = v[act_v[k]]
            tau[act_v[k]] -= pv * w + pc * math.tanh(w / vs)
        for k in range(gimbal_v.shape[0]):
            w = v[gimbal_v[k]]
            tau[gimbal_v[k]] -= gv * w + gc * math.tanh(w / vs)


@njit(cache=True)
def platform_rates(x, ddq, ff_v, out):
    """Time derivative (13,) of the plant state from Pinocchio's joint accelerations ``ddq``.

    The free-flyer part of ddq is the spatial acceleration in the platform frame; the classical
    acceleration of the origin in the base frame is R (dv + w x v).
    """
    R = np.empty((3, 3))
    rotation(x, R)
    vx, vy, vz = x[7], x[8], x[9]
    wx, wy, wz = x[10], x[11], x[12]
    vl = np.empty(3)
    wl = np.empty(3)
    for i in range(3):
        vl[i] = R[0, i] * vx + R[1, i] * vy + R[2, i] * vz
        wl[i] = R[0, i] * wx + R[1, i] * wy + R[2, i] * wz
    al0 = ddq[ff_v] + wl[1] * vl[2] - wl[2] * vl[1]
    al1 = ddq[ff_v + 1] + wl[2] * vl[0] - wl[0] * vl[2]
    al2 = ddq[ff_v + 2] + wl[0] * vl[1] - wl[1] * vl[0]
    out[0], out[1], out[2] = vx, vy, vz
    # d/dt q = 0.5 [w; 0] (x) q, w in the base frame (Hamilton product, xyzw storage)
    qx, qy, qz, qw = x[3], x[4], x[5], x[6]
    out[3] = 0.5 * (wx * qw + wy * qz - wz * qy)
    out[4] = 0.5 * (wy * qw + wz * qx - wx * qz)
    out[5] = 0.5 * (wz * qw + wx * qy - wy * qx)
    out[6] = 0.5 * (-wx * qx - wy * qy - wz * qz)
    for i in range(3):
        out[7 + i] = R[i, 0] * al0 + R[i, 1] * al1 + R[i, 2] * al2
        out[10 + i] = R[i, 0] * ddq[ff_v + 3] + R[i, 1] * ddq[ff_v + 4] + R[i, 2] * ddq[ff_v + 5]


@njit(cache=True)
def cholesky(A, C):
    """The lower Cholesky factor C (n, n) of a symmetric positive definite A, A = C C^T, into
    ``C`` (its upper triangle left as it was); False when A is not numerically positive definite."""
    n = A.shape[0]
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= C[j, k] * C[j, k]
        if not d > 0.0:  # also catches NaN
            return False
        C[j, j] = math.sqrt(d)
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= C[i, k] * C[j, k]
            C[i, j] = s / C[j, j]
    return True


@njit(cache=True)
def spd_solve(A, b, out):
    """Solve A x = b for a symmetric positive definite A (n, n) by Cholesky into ``out`` (n,);
    returns False (``out`` untouched) when A is not numerically positive definite.

    numpy's general ``solve`` costs ~20 us of call overhead on 6 x 6; this about 1 us.
    """
    n = A.shape[0]
    C = np.empty((n, n))
    if not cholesky(A, C):
        return False
    y = np.empty(n)
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= C[i, k] * y[k]
        y[i] = s / C[i, i]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= C[k, i] * out[k]
        out[i] = s / C[i, i]
    return True


@njit(cache=True)
def solve_pivot(A, b, out):
    """Solve A x = b (n, n) by Gaussian elimination with partial pivoting into ``out``; False if
    A is numerically singular (a pivot below 1e-14 of the largest entry)."""
    n = A.shape[0]
    M = A.copy()
    y = b.copy()
    scale = 0.0
    for i in range(n):
        for j in range(n):
            scale = max(scale, abs(M[i, j]))
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(M[i, k]) > abs(M[p, k]):
                p = i
        if not abs(M[p, k]) > 1e-14 * scale:
            return False
        if p != k:
            for j in range(n):
                M[k, j], M[p, j] = M[p, j], M[k, j]
            y[k], y[p] = y[p], y[k]
        for i in range(k + 1, n):
            f = M[i, k] / M[k, k]
            for j in range(k, n):
                M[i, j] -= f * M[k, j]
            y[i] -= f * y[k]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for j in range(i + 1, n):
            s -= M[i, j] * out[j]
        out[i] = s / M[i, i]
    return True


@njit(cache=True)
def fk_newton(target, c, R, upper, lower, tol, max_iterations):
    """Newton-Raphson forward kinematics: updates c (3,) and R (3, 3) in place towards the pose
    whose leg lengths are ``target`` (6,), with steps H^-T (L_target - L) applied as
    c += dc, R = exp(dphi) R. Returns (status, residual [m], iterations): status 0 converged,
    1 singular H, 2 not converged."""
    Ht = np.empty((6, 6))
    err = np.empty(6)
    dx = np.empty(6)
    E = np.empty((3, 3))
    residual = np.inf
    for it in range(max_iterations + 1):
        residual = 0.0
        for k in range(6):
            ax = R[0, 0] * upper[k, 0] + R[0, 1] * upper[k, 1] + R[0, 2] * upper[k, 2]
            ay = R[1, 0] * upper[k, 0] + R[1, 1] * upper[k, 1] + R[1, 2] * upper[k, 2]
            az = R[2, 0] * upper[k, 0] + R[2, 1] * upper[k, 1] + R[2, 2] * upper[k, 2]
            Sx, Sy, Sz = c[0] + ax - lower[k, 0], c[1] + ay - lower[k, 1], c[2] + az - lower[k, 2]
            L = math.sqrt(Sx * Sx + Sy * Sy + Sz * Sz)
            sx, sy, sz = Sx / L, Sy / L, Sz / L
            err[k] = target[k] - L
            residual = max(residual, abs(err[k]))
            Ht[k, 0], Ht[k, 1], Ht[k, 2] = sx, sy, sz  # row k of H^T: [s; arm x s]
            Ht[k, 3], Ht[k, 4], Ht[k, 5] = ay * sz - az * sy, az * sx - ax * sz, ax * sy - ay * sx
        if residual < tol:
            return 0, residual, it
        if it == max_iterations:
            break
        if not solve_pivot(Ht, err, dx):
            return 1, residual, it
        for i in range(3):
            c[i] += dx[i]
        # R <- exp(dphi) R (Rodrigues)
        wx, wy, wz = dx[3], dx[4], dx[5]
        th = math.sqrt(wx * wx + wy * wy + wz * wz)
        if th < 1e-300:
            continue
        ux, uy, uz = wx / th, wy / th, wz / th
        co, si = math.cos(th), math.sin(th)
        t = 1.0 - co
        E[0, 0], E[0, 1], E[0, 2] = co + ux * ux * t, ux * uy * t - uz * si, ux * uz * t + uy * si
        E[1, 0], E[1, 1], E[1, 2] = uy * ux * t + uz * si, co + uy * uy * t, uy * uz * t - ux * si
        E[2, 0], E[2, 1], E[2, 2] = uz * ux * t - uy * si, uz * uy * t + ux * si, co + uz * uz * t
        Rn = E @ R
        for i in range(3):
            for j in range(3):
                R[i, j] = Rn[i, j]
    return 2, residual, max_iterations


@njit(cache=True)
def pose_defect(p, R):
    """max |R^T R - I| of a (3,) position and (3, 3) rotation (compiled: the 1 kHz path of
    :func:`hexkit.model.kinematics.checked_pose` checks every pose); -1 when the position is not finite, -2 for a reflection, inf for a non-finite R."""
    if not math.isfinite(p[0] + p[1] + p[2]):
        return -1.0
    worst = 0.0
    for i in range(3):
        for j in range(3):
            d = R[0, i] * R[0, j] + R[1, i] * R[1, j] + R[2, i] * R[2, j] - (1.0 if i == j else 0.0)
            if not math.isfinite(d):
                return math.inf
            worst = max(worst, abs(d))
    det = (R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1]) - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
           + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0]))
    return -2.0 if det < 0 else worst
