"""Compiled reduced-coordinate dynamics of a 6-UPS hexapod (numba), every number read from the
loaded Pinocchio model.

The mechanism has 6 DOF: the platform twist x_dot = [c_dot; omega] (origin velocity and angular
velocity, base frame) fixes every joint rate of the open tree through the closure, v = T(x) x_dot
(:func:`hexkit._kernel.tree.tree_map`, the analytic IK), and every joint
acceleration, a = T x_ddot + c(x, x_dot) with c the joint accelerations at zero platform
acceleration (second derivatives of the same IK, also from :func:`hexkit._kernel.tree.tree_map`). For ideal (workless) closures, the
principle of virtual power on the open tree gives the reduced equations

    (T^T M_tree T) x_ddot = T^T (tau - b(q, v, c)),

with b(q, v, a) = M_tree a + C v + g the inverse dynamics of the tree (:func:`_rnea_fast`, the
recursive Newton-Euler algorithm on Pinocchio's joint placements, axes and spatial inertias)
and tau the actuator forces plus friction (:func:`hexkit._kernel.tree.joint_forces`). The reduced
mass matrix is sum_b J_b^T I_b J_b over the bodies, J_b the body's spatial velocity per unit
platform twist (one forward pass with six columns). This is the same
physics as Pinocchio's constrained solve (Lagrange multipliers on the 18 closure equations) and
agrees with it to rounding (tests: 1000 random states, with friction).

Joint types handled: revolute and prismatic about x, y, z or an unaligned axis, and the
free-flyer (motion subspace identity, local velocity). Spatial vectors are [linear; angular],
each body's in its own joint frame (Pinocchio's convention).
"""

from __future__ import annotations

import math

import numpy as np

from .tree import joint_forces, njit, rotation, spd_solve, tree_map

__all__ = ["JOINT_CODES", "closure_gap", "placements", "reduced_derivative", "reduced_mass", "reduced_rk4"]

# Joint type codes of the kernel's joint table.
JOINT_CODES = {"revolute": 0, "prismatic": 1, "freeflyer": 2}


@njit(cache=True)
def _axis_angle(u, th, R):
    c, s = math.cos(th), math.sin(th)
    t = 1.0 - c
    x, y, z = u[0], u[1], u[2]
    R[0, 0], R[0, 1], R[0, 2] = c + x * x * t, x * y * t - z * s, x * z * t + y * s
    R[1, 0], R[1, 1], R[1, 2] = y * x * t + z * s, c + y * y * t, y * z * t - x * s
    R[2, 0], R[2, 1], R[2, 2] = z * x * t - y * s, z * y * t + x * s, c + z * z * t


@njit(cache=True)
def _inertia_times(m, cx, cy, cz, Ic, lx, ly, lz, wx, wy, wz):
    """The spatial inertia (mass m, CoM c, rotational inertia Ic about the CoM, joint frame)
    times the motion (l; w): (m (l + w x c); Ic w + c x m (l + w x c)), as 6 scalars."""
    hx = m * (lx + wy * cz - wz * cy)
    hy = m * (ly + wz * cx - wx * cz)
    hz = m * (lz + wx * cy - wy * cx)
    nx = Ic[0, 0] * wx + Ic[0, 1] * wy + Ic[0, 2] * wz + cy * hz - cz * hy
    ny = Ic[1, 0] * wx + Ic[1, 1] * wy + Ic[1, 2] * wz + cz * hx - cx * hz
    nz = Ic[2, 0] * wx + Ic[2, 1] * wy + Ic[2, 2] * wz + cx * hy - cy * hx
    return hx, hy, hz, nx, ny, nz


@njit(cache=True)
def placements(q, parent, jtype, axis, Rp, pp, iq, Rm, pm):
    """Pose of each joint frame relative to its parent's, Rm (nj, 3, 3) and pm (nj, 3)."""
    Rj = np.empty((3, 3))
    tmp = np.empty(3)
    for j in range(1, parent.shape[0]):
        t = jtype[j]
        i = iq[j]
        for a in range(3):
            tmp[a] = 0.0
        if t == 0:
            _axis_angle(axis[j], q[i], Rj)
        elif t == 1:
            for a in range(3):
                for b in range(3):
                    Rj[a, b] = 1.0 if a == b else 0.0
                tmp[a] = axis[j, a] * q[i]
        else:  # free-flyer: q = [p (3), quaternion xyzw (4)]
            xq = np.zeros(13)
            for a in range(4):
                xq[3 + a] = q[i + 3 + a]
            rotation(xq, Rj)
            for a in range(3):
                tmp[a] = q[i + a]
        for a in range(3):
            s = pp[j, a]
            for b in range(3):
                s += Rp[j, a, b] * tmp[b]
                acc = 0.0
                for k in range(3):
                    acc += Rp[j, a, k] * Rj[k, b]
                Rm[j, a, b] = acc
            pm[j, a] = s


@njit(cache=True)
def reduced_mass(parent, jtype, axis, iv, mass, lever, inertia, Rm, pm, T, Jc, Mred):
    """The reduced mass matrix T^T M_tree T (6, 6) into ``Mred``: the sum over bodies of
    J_b^T I_b J_b, J_b (the columns of ``Jc``) the body's spatial velocity per unit platform
    twist, from the joint placements Rm, pm of :func:`placements` and the velocity map T."""
    nj = parent.shape[0]
    for i in range(6):
        for j in range(6):
            Mred[i, j] = 0.0
    for j in range(1, nj):
        p = parent[j]
        R = Rm[j]
        t = jtype[j]
        u = axis[j]
        i0 = iv[j]
        for k in range(6):
            if p > 0:
                pvx, pvy, pvz = Jc[p, 0, k], Jc[p, 1, k], Jc[p, 2, k]
                pwx, pwy, pwz = Jc[p, 3, k], Jc[p, 4, k], Jc[p, 5, k]
                cx = pwy * pm[j, 2] - pwz * pm[j, 1] + pvx
                cy = pwz * pm[j, 0] - pwx * pm[j, 2] + pvy
                cz = pwx * pm[j, 1] - pwy * pm[j, 0] + pvz
                for r in range(3):
                    Jc[j, r, k] = R[0, r] * cx + R[1, r] * cy + R[2, r] * cz
                    Jc[j, 3 + r, k] = R[0, r] * pwx + R[1, r] * pwy + R[2, r] * pwz
            else:
                for r in range(6):
                    Jc[j, r, k] = 0.0
            if t == 2:
                for r in range(6):
                    Jc[j, r, k] += T[i0 + r, k]
            elif t == 0:
                for r in range(3):
                    Jc[j, 3 + r, k] += u[r] * T[i0, k]
            else:
                for r in range(3):
                    Jc[j, r, k] += u[r] * T[i0, k]
        m = mass[j]
        if m == 0.0 and inertia[j, 0, 0] == 0.0 and inertia[j, 1, 1] == 0.0 and inertia[j, 2, 2] == 0.0:
            continue
        cx, cy, cz = lever[j, 0], lever[j, 1], lever[j, 2]
        Ic = inertia[j]
        for k in range(6):
            hx, hy, hz, nx, ny, nz = _inertia_times(m, cx, cy, cz, Ic, Jc[j, 0, k], Jc[j, 1, k], Jc[j, 2, k],
                                                    Jc[j, 3, k], Jc[j, 4, k], Jc[j, 5, k])
            for i in range(k + 1):
                Mred[i, k] += (Jc[j, 0, i] * hx + Jc[j, 1, i] * hy + Jc[j, 2, i] * hz
                               + Jc[j, 3, i] * nx + Jc[j, 4, i] * ny + Jc[j, 5, i] * nz)
    for k in range(6):
        for i in range(k):
            Mred[k, i] = Mred[i, k]


@njit(cache=True)
def _reduced_solve(x, forces, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v,
                   u1_q, u2_q, act_q, u1_v, u2_v, act_v, gimbal_v, friction,
                   parent, jtype, axis, iq, iv, Rp, pp, mass, lever, inertia, gravity,
                   q, v, T, cb, ddq, Mred, xdd, Rm, pm, V, A, F, Jc):
    """Shared body of the kernels: fills q, v, T, cb, Mred, xdd and ddq; False if T^T M T is
    not positive definite."""
    nv = v.shape[0]
    tree_map(x, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q, act_q, u1_v, u2_v, act_v,
             q, T, cb)
    for r in range(nv):
        s = 0.0
        for j in range(6):
            s += T[r, j] * x[7 + j]
        v[r] = s
    placements(q, parent, jtype, axis, Rp, pp, iq, Rm, pm)
    tau = np.empty(nv)
    joint_forces(v, forces, act_v, gimbal_v, friction, tau)
    b = np.empty(nv)
    _rnea_fast(parent, jtype, axis, iv, mass, lever, inertia, Rm, pm, v, cb, gravity, V, A, F, b)
    reduced_mass(parent, jtype, axis, iv, mass, lever, inertia, Rm, pm, T, Jc, Mred)
    rhs = np.empty(6)
    for j in range(6):
        s = 0.0
        for r in range(nv):
            s += T[r, j] * (tau[r] - b[r])
        rhs[j] = s
    if not spd_solve(Mred, rhs, xdd):
        return False
    for r in range(nv):
        s = cb[r]
        for j in range(6):
            s += T[r, j] * xdd[j]
        ddq[r] = s
    return True


@njit(cache=True)
def _rnea_fast(parent, jtype, axis, iv, mass, lever, inertia, Rm, pm, v, a, gravity, V, A, F, out):
    """Inverse dynamics of the open tree with gravity: out (nv,) = M a + C v + g, scalar
    arithmetic on preallocated V, A, F (nj, 6)."""
    nj = parent.shape[0]
    for r in range(6):
        V[0, r] = 0.0
        A[0, r] = 0.0
    A[0, 0], A[0, 1], A[0, 2] = -gravity[0], -gravity[1], -gravity[2]
    for j in range(1, nj):
        p = parent[j]
        R = Rm[j]
        px_, py_, pz_ = pm[j, 0], pm[j, 1], pm[j, 2]
        # parent motion at the child origin, child coordinates
        for src, dst in ((V, V), (A, A)):
            wx, wy, wz = src[p, 3], src[p, 4], src[p, 5]
            cx = wy * pz_ - wz * py_ + src[p, 0]
            cy = wz * px_ - wx * pz_ + src[p, 1]
            cz = wx * py_ - wy * px_ + src[p, 2]
            for r in range(3):
                dst[j, r] = R[0, r] * cx + R[1, r] * cy + R[2, r] * cz
                dst[j, 3 + r] = R[0, r] * wx + R[1, r] * wy + R[2, r] * wz
        t = jtype[j]
        i = iv[j]
        u0, u1, u2 = axis[j, 0], axis[j, 1], axis[j, 2]
        if t == 2:
            for r in range(6):
                V[j, r] += v[i + r]
            wx, wy, wz = V[j, 3], V[j, 4], V[j, 5]
            lx, ly, lz = V[j, 0], V[j, 1], V[j, 2]
            qlx, qly, qlz, qax, qay, qaz = v[i], v[i + 1], v[i + 2], v[i + 3], v[i + 4], v[i + 5]
            A[j, 0] += a[i] + (wy * qlz - wz * qly) + (ly * qaz - lz * qay)
            A[j, 1] += a[i + 1] + (wz * qlx - wx * qlz) + (lz * qax - lx * qaz)
            A[j, 2] += a[i + 2] + (wx * qly - wy * qlx) + (lx * qay - ly * qax)
            A[j, 3] += a[i + 3] + (wy * qaz - wz * qay)
            A[j, 4] += a[i + 4] + (wz * qax - wx * qaz)
            A[j, 5] += a[i + 5] + (wx * qay - wy * qax)
        elif t == 0:
            qd = v[i]
            V[j, 3] += u0 * qd
            V[j, 4] += u1 * qd
            V[j, 5] += u2 * qd
            lx, ly, lz = V[j, 0], V[j, 1], V[j, 2]
            wx, wy, wz = V[j, 3], V[j, 4], V[j, 5]
            A[j, 0] += qd * (ly * u2 - lz * u1)
            A[j, 1] += qd * (lz * u0 - lx * u2)
            A[j, 2] += qd * (lx * u1 - ly * u0)
            A[j, 3] += u0 * a[i] + qd * (wy * u2 - wz * u1)
            A[j, 4] += u1 * a[i] + qd * (wz * u0 - wx * u2)
            A[j, 5] += u2 * a[i] + qd * (wx * u1 - wy * u0)
        else:
            qd = v[i]
            V[j, 0] += u0 * qd
            V[j, 1] += u1 * qd
            V[j, 2] += u2 * qd
            wx, wy, wz = V[j, 3], V[j, 4], V[j, 5]
            A[j, 0] += u0 * a[i] + qd * (wy * u2 - wz * u1)
            A[j, 1] += u1 * a[i] + qd * (wz * u0 - wx * u2)
            A[j, 2] += u2 * a[i] + qd * (wx * u1 - wy * u0)
        m = mass[j]
        cx, cy, cz = lever[j, 0], lever[j, 1], lever[j, 2]
        Ic = inertia[j]
        # I A
        F[j, 0], F[j, 1], F[j, 2], F[j, 3], F[j, 4], F[j, 5] = _inertia_times(
            m, cx, cy, cz, Ic, A[j, 0], A[j, 1], A[j, 2], A[j, 3], A[j, 4], A[j, 5])
        # V x* (I V)
        lx, ly, lz, wx, wy, wz = V[j, 0], V[j, 1], V[j, 2], V[j, 3], V[j, 4], V[j, 5]
        hx, hy, hz, nx, ny, nz = _inertia_times(m, cx, cy, cz, Ic, lx, ly, lz, wx, wy, wz)
        F[j, 0] += wy * hz - wz * hy
        F[j, 1] += wz * hx - wx * hz
        F[j, 2] += wx * hy - wy * hx
        F[j, 3] += (wy * nz - wz * ny) + (ly * hz - lz * hy)
        F[j, 4] += (wz * nx - wx * nz) + (lz * hx - lx * hz)
        F[j, 5] += (wx * ny - wy * nx) + (lx * hy - ly * hx)
    for j in range(nj - 1, 0, -1):
        t = jtype[j]
        i = iv[j]
        if t == 2:
            for r in range(6):
                out[i + r] = F[j, r]
        elif t == 0:
            out[i] = axis[j, 0] * F[j, 3] + axis[j, 1] * F[j, 4] + axis[j, 2] * F[j, 5]
        else:
            out[i] = axis[j, 0] * F[j, 0] + axis[j, 1] * F[j, 1] + axis[j, 2] * F[j, 2]
        p = parent[j]
        if p > 0:
            R = Rm[j]
            flx = R[0, 0] * F[j, 0] + R[0, 1] * F[j, 1] + R[0, 2] * F[j, 2]
            fly = R[1, 0] * F[j, 0] + R[1, 1] * F[j, 1] + R[1, 2] * F[j, 2]
            flz = R[2, 0] * F[j, 0] + R[2, 1] * F[j, 1] + R[2, 2] * F[j, 2]
            F[p, 0] += flx
            F[p, 1] += fly
            F[p, 2] += flz
            F[p, 3] += R[0, 0] * F[j, 3] + R[0, 1] * F[j, 4] + R[0, 2] * F[j, 5] + pm[j, 1] * flz - pm[j, 2] * fly
            F[p, 4] += R[1, 0] * F[j, 3] + R[1, 1] * F[j, 4] + R[1, 2] * F[j, 5] + pm[j, 2] * flx - pm[j, 0] * flz
            F[p, 5] += R[2, 0] * F[j, 3] + R[2, 1] * F[j, 4] + R[2, 2] * F[j, 5] + pm[j, 0] * fly - pm[j, 1] * flx


@njit(cache=True)
def reduced_derivative(x, forces, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v,
                       u1_q, u2_q, act_q, u1_v, u2_v, act_v, gimbal_v, friction,
                       parent, jtype, axis, iq, iv, Rp, pp, mass, lever, inertia, gravity,
                       q, v, T, cb, ddq, Mred, xdd, Rm, pm, V, A, F, Jc, out):
    """Plant state derivative (13,) into ``out`` at state ``x`` for actuator ``forces`` (6,) [N];
    also leaves q, v, T, the tree accelerations ddq (nv,) and T^T M T (6, 6) in their buffers.
    Returns False when T^T M T is not positive definite."""
    ok = _reduced_solve(x, forces, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v,
                        u1_q, u2_q, act_q, u1_v, u2_v, act_v, gimbal_v, friction,
                        parent, jtype, axis, iq, iv, Rp, pp, mass, lever, inertia, gravity,
                        q, v, T, cb, ddq, Mred, xdd, Rm, pm, V, A, F, Jc)
    if not ok:
        return False
    qx, qy, qz, qw = x[3], x[4], x[5], x[6]
    wx, wy, wz = x[10], x[11], x[12]
    out[0], out[1], out[2] = x[7], x[8], x[9]
    out[3] = 0.5 * (wx * qw + wy * qz - wz * qy)
    out[4] = 0.5 * (wy * qw + wz * qx - wx * qz)
    out[5] = 0.5 * (wz * qw + wx * qy - wy * qx)
    out[6] = 0.5 * (-wx * qx - wy * qy - wz * qz)
    for r in range(6):
        out[7 + r] = xdd[r]
    return True


@njit(cache=True)
def closure_gap(parent, Rm, pm, c_j1, c_p1, c_j2, c_p2):
    """Largest distance [m] between the two points of each closure (joint ids c_j1 / c_j2 and
    points c_p1 / c_p2 in those joint frames), from the relative placements Rm, pm of the last
    :func:`placements` (world placements composed along the tree)."""
    nj = parent.shape[0]
    Rw = np.empty((nj, 3, 3))
    pw = np.empty((nj, 3))
    for a in range(3):
        for b in range(3):
            Rw[0, a, b] = 1.0 if a == b else 0.0
        pw[0, a] = 0.0
    for j in range(1, nj):
        p = parent[j]
        for a in range(3):
            s = pw[p, a]
            for b in range(3):
                s += Rw[p, a, b] * pm[j, b]
                acc = 0.0
                for k in range(3):
                    acc += Rw[p, a, k] * Rm[j, k, b]
                Rw[j, a, b] = acc
            pw[j, a] = s
    worst = 0.0
    for i in range(c_j1.shape[0]):
        d2 = 0.0
        for a in range(3):
            x1 = pw[c_j1[i], a]
            x2 = pw[c_j2[i], a]
            for b in range(3):
                x1 += Rw[c_j1[i], a, b] * c_p1[i, b]
                x2 += Rw[c_j2[i], a, b] * c_p2[i, b]
            d2 += (x1 - x2) * (x1 - x2)
        worst = max(worst, math.sqrt(d2))
    return worst


@njit(cache=True)
def reduced_rk4(x, F0, Fm, F1, dt, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v,
                u1_q, u2_q, act_q, u1_v, u2_v, act_v, gimbal_v, friction,
                parent, jtype, axis, iq, iv, Rp, pp, mass, lever, inertia, gravity,
                q, v, T, cb, ddq, Mred, xdd, Rm, pm, V, A, F, Jc, out):
    """One classical RK4 step of length ``dt`` [s] from state ``x`` into ``out`` (13,), the
    actuator forces F0 / Fm / F1 (6,) at the start, middle and end of the step (held force: all
    three the same). The quaternion is renormalised. Returns 0 on success, 1 if T^T M T lost
    positive definiteness, 2 if the state became non-finite."""
    k = np.empty((4, 13))
    xs = x.copy()
    for stage in range(4):
        if stage > 0:
            h = dt if stage == 3 else 0.5 * dt
            for i in range(13):
                xs[i] = x[i] + h * k[stage - 1, i]
        Fs = F0 if stage == 0 else (F1 if stage == 3 else Fm)
        if not reduced_derivative(xs, Fs, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q, act_q,
                                  u1_v, u2_v, act_v, gimbal_v, friction, parent, jtype, axis, iq, iv, Rp, pp, mass,
                                  lever, inertia, gravity, q, v, T, cb, ddq, Mred, xdd, Rm, pm, V, A, F, Jc, k[stage]):
            return 1
    n = 0.0
    for i in range(13):
        out[i] = x[i] + dt / 6.0 * (k[0, i] + 2.0 * k[1, i] + 2.0 * k[2, i] + k[3, i])
        if not math.isfinite(out[i]):
            return 2
    for i in range(3, 7):
        n += out[i] * out[i]
    n = math.sqrt(n)
    for i in range(3, 7):
        out[i] /= n
    return 0
