"""The packed interface of the plant kernel (:mod:`hexkit._kernel.reduced`): the open tree read from a
Pinocchio model (:class:`JointTable`), the whole model as two flat arrays (:func:`pack`,
unpacked in compiled code by :func:`_unpack`), and :func:`packed_eval`, the one compiled call
behind :class:`hexkit.model.dynamics.ReducedDynamics`.

The kernels of :mod:`hexkit._kernel.reduced` take about 45 arguments; numba's dispatcher costs about
0.3 us per argument, more than the arithmetic, hence two arrays.
"""

from __future__ import annotations

import numpy as np

from .reduced import JOINT_CODES, _placements, closure_gap, reduced_derivative, reduced_rk4
from .tree import cholesky, njit, tree_map

__all__ = ["JointTable", "effectiveness_of", "pack", "packed_eval", "same_geometry"]


class JointTable:
    """The open tree as flat arrays for the kernel, read from a Pinocchio model.

    Attributes (nj = model.njoints, joint 0 the universe): parent (nj,), jtype (nj,) codes of
    :data:`JOINT_CODES`, axis (nj, 3) unit axis in the joint frame, iq / iv (nj,) first q / v
    index, Rp (nj, 3, 3) and pp (nj, 3) the joint placement in its parent joint's frame, mass
    (nj,), lever (nj, 3) CoM in the joint frame, inertia (nj, 3, 3) rotational inertia about the
    CoM in the joint frame, gravity (3,) in the world frame.

    Raises:
        ModelError: a joint type the kernel does not handle, naming the joint.
    """

    _AXES = {"RX": 0, "RY": 1, "RZ": 2, "PX": 0, "PY": 1, "PZ": 2}

    def __init__(self, model):
        from ..errors import ModelError

        nj = model.njoints
        self.parent = np.zeros(nj, dtype=np.int64)
        self.jtype = np.zeros(nj, dtype=np.int64)
        self.axis = np.zeros((nj, 3))
        self.iq = np.zeros(nj, dtype=np.int64)
        self.iv = np.zeros(nj, dtype=np.int64)
        self.Rp = np.zeros((nj, 3, 3))
        self.pp = np.zeros((nj, 3))
        self.mass = np.zeros(nj)
        self.lever = np.zeros((nj, 3))
        self.inertia = np.zeros((nj, 3, 3))
        for j in range(1, nj):
            jm = model.joints[j]
            name = jm.shortname()
            kind = name.replace("JointModel", "")
            if kind in ("RX", "RY", "RZ"):
                self.jtype[j] = JOINT_CODES["revolute"]
                self.axis[j, self._AXES[kind]] = 1.0
            elif kind in ("PX", "PY", "PZ"):
                self.jtype[j] = JOINT_CODES["prismatic"]
                self.axis[j, self._AXES[kind]] = 1.0
            elif kind in ("RevoluteUnaligned", "PrismaticUnaligned"):
                self.jtype[j] = JOINT_CODES["revolute" if kind.startswith("Revolute") else "prismatic"]
                self.axis[j] = np.asarray(jm.extract().axis, dtype=float)
            elif kind == "FreeFlyer":
                self.jtype[j] = JOINT_CODES["freeflyer"]
            else:
                raise ModelError(f"joint {model.names[j]!r} is a {name}; the reduced kernel handles revolute, "
                                 "prismatic and free-flyer joints (use the Pinocchio plant)")
            self.parent[j] = model.parents[j]
            self.iq[j], self.iv[j] = jm.idx_q, jm.idx_v
            M = model.jointPlacements[j]
            self.Rp[j], self.pp[j] = M.rotation, M.translation
            I = model.inertias[j]
            self.mass[j], self.lever[j], self.inertia[j] = I.mass, I.lever, I.inertia
        self.gravity = np.asarray(model.gravity.linear, dtype=float).copy()

    def args(self) -> tuple:
        return (self.parent, self.jtype, self.axis, self.iq, self.iv, self.Rp, self.pp, self.mass, self.lever,
                self.inertia, self.gravity)


def pack(layout, friction, table, closures) -> tuple[np.ndarray, np.ndarray]:
    """(ints, floats): the kernel layout, friction, joint table and closures as flat arrays."""
    (upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q, act_q, u1_v, u2_v, act_v, gimbal_v) = layout
    parent, jtype, axis, iq, iv, Rp, pp, mass, lever, inertia, gravity = table
    cj1, cp1, cj2, cp2 = closures
    nj, nc = parent.shape[0], cj1.shape[0]
    ints = np.concatenate([[nj, nc, friction.shape[0], ff_q, ff_v], u1_q, u2_q, act_q, u1_v, u2_v, act_v, gimbal_v,
                           parent, jtype, iq, iv, cj1, cj2]).astype(np.int64)
    floats = np.concatenate([np.ravel(a) for a in (upper, lower, leg_frames, ff_rot, ff_trans, friction, axis, Rp, pp,
                                                   mass, lever, inertia, gravity, cp1, cp2)]).astype(np.float64)
    return ints, floats


# Entries of the _unpack tuple that are not geometry: friction, mass, lever, inertia.
_INERTIA_AND_FRICTION = (14, 22, 23, 24)


def same_geometry(a: tuple, b: tuple) -> bool:
    """Whether two packed models (ints, floats) have the same tree and geometry (joints,
    placements, axes, legs, closures, gravity) and differ at most in inertias and friction: the
    velocity map and joint placements of one then serve the other."""
    A, B = _unpack(*a), _unpack(*b)
    return all(np.array_equal(x, y) for n, (x, y) in enumerate(zip(A, B)) if n not in _INERTIA_AND_FRICTION)


@njit(cache=True)
def _unpack(ints, floats):
    nj, nc, nf, ff_q, ff_v = ints[0], ints[1], ints[2], ints[3], ints[4]
    o = 5
    u1_q = ints[o:o + 6]
    u2_q = ints[o + 6:o + 12]
    act_q = ints[o + 12:o + 18]
    u1_v = ints[o + 18:o + 24]
    u2_v = ints[o + 24:o + 30]
    act_v = ints[o + 30:o + 36]
    gimbal_v = ints[o + 36:o + 48]
    o += 48
    parent = ints[o:o + nj]
    jtype = ints[o + nj:o + 2 * nj]
    iq = ints[o + 2 * nj:o + 3 * nj]
    iv = ints[o + 3 * nj:o + 4 * nj]
    o += 4 * nj
    cj1 = ints[o:o + nc]
    cj2 = ints[o + nc:o + 2 * nc]
    f = 0
    upper = floats[f:f + 18].reshape((6, 3))
    lower = floats[f + 18:f + 36].reshape((6, 3))
    leg_frames = floats[f + 36:f + 90].reshape((6, 3, 3))
    ff_rot = floats[f + 90:f + 99].reshape((3, 3))
    ff_trans = floats[f + 99:f + 102]
    f = 102
    friction = floats[f:f + nf]
    f += nf
    axis = floats[f:f + 3 * nj].reshape((nj, 3))
    f += 3 * nj
    Rp = floats[f:f + 9 * nj].reshape((nj, 3, 3))
    f += 9 * nj
    pp = floats[f:f + 3 * nj].reshape((nj, 3))
    f += 3 * nj
    mass = floats[f:f + nj]
    f += nj
    lever = floats[f:f + 3 * nj].reshape((nj, 3))
    f += 3 * nj
    inertia = floats[f:f + 9 * nj].reshape((nj, 3, 3))
    f += 9 * nj
    gravity = floats[f:f + 3]
    f += 3
    cp1 = floats[f:f + 3 * nc].reshape((nc, 3))
    cp2 = floats[f + 3 * nc:f + 6 * nc].reshape((nc, 3))
    return (upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q, act_q, u1_v, u2_v, act_v, gimbal_v,
            friction, parent, jtype, axis, iq, iv, Rp, pp, mass, lever, inertia, gravity, cj1, cp1, cj2, cp2)


@njit(cache=True)
def effectiveness_of(T, Mred, act_v, G):
    """G = T_a (T^T M T)^-1 T_a^T (6, 6) into ``G``, T_a the actuator rows of the velocity map T
    (= H^T), as Y^T Y with Y = C^-1 T_a^T and T^T M T = C C^T (one Cholesky factor for the six
    columns; G symmetric by construction); False if T^T M T is not positive definite."""
    C = np.empty((6, 6))
    if not cholesky(Mred, C):
        return False
    Y = np.empty((6, 6))  # Y = C^-1 T_a^T, so that G = Y^T Y (symmetric by construction)
    for j in range(6):
        for r in range(6):
            s = T[act_v[j], r]
            for k in range(r):
                s -= C[r, k] * Y[k, j]
            Y[r, j] = s / C[r, r]
    for i in range(6):
        for j in range(i, 6):
            s = 0.0
            for r in range(6):
                s += Y[r, i] * Y[r, j]
            G[i, j] = G[j, i] = s
    return True


@njit(cache=True)
def packed_eval(ints, floats, x, F0, Fm, F1, dt, mode, out, T_out, M_out, ddq_out, aux, q, v):
    """One compiled call: ``mode`` 0 evaluates the state derivative at ``x`` for forces ``F0``
    into ``out`` (13,); mode 1 takes an RK4 step of ``dt`` with forces F0 / Fm / F1 into ``out``.
    Leaves the velocity map T (nv, 6), the reduced mass matrix (6, 6) and the tree accelerations
    (nv,) of the last evaluation in T_out, M_out, ddq_out, its tree configuration and velocity in
    q (nq,) and v (nv,), and in ``aux`` (37,): G (6 x 6, row-major; mode 0: at ``x``) and the
    closure gap [m] (mode 0: at ``x``; mode 1: at the state the step ended at, whose
    configuration is then left in q). Returns 0, 1 (T^T M T not positive definite) or 2
    (non-finite state)."""
    (upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q, act_q, u1_v, u2_v, act_v, gimbal_v,
     friction, parent, jtype, axis, iq, iv, Rp, pp, mass, lever, inertia, gravity, cj1, cp1, cj2, cp2) = _unpack(ints, floats)
    nj = parent.shape[0]
    nv = T_out.shape[0]
    cb = np.empty(nv)
    xdd = np.empty(6)
    Rm = np.empty((nj, 3, 3))
    pm = np.empty((nj, 3))
    V = np.empty((nj, 6))
    A = np.empty((nj, 6))
    Fb = np.empty((nj, 6))
    Jc = np.empty((nj, 6, 6))
    if mode == 0:
        ok = reduced_derivative(x, F0, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q, act_q,
                                u1_v, u2_v, act_v, gimbal_v, friction, parent, jtype, axis, iq, iv, Rp, pp, mass,
                                lever, inertia, gravity, q, v, T_out, cb, ddq_out, M_out, xdd, Rm, pm, V, A, Fb, Jc,
                                out)
        if not ok:
            return 1
        effectiveness_of(T_out, M_out, act_v, aux[:36].reshape((6, 6)))
        aux[36] = closure_gap(parent, Rm, pm, cj1, cp1, cj2, cp2)
        return 0
    code = reduced_rk4(x, F0, Fm, F1, dt, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q,
                       act_q, u1_v, u2_v, act_v, gimbal_v, friction, parent, jtype, axis, iq, iv, Rp, pp, mass,
                       lever, inertia, gravity, q, v, T_out, cb, ddq_out, M_out, xdd, Rm, pm, V, A, Fb, Jc, out)
    if code == 0:
        Tq = np.empty((nv, 6))
        tree_map(out, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q, act_q, u1_v, u2_v, act_v,
                 q, Tq, cb, False)
        _placements(q, parent, jtype, axis, Rp, pp, iq, Rm, pm)
        aux[36] = closure_gap(parent, Rm, pm, cj1, cp1, cj2, cp2)
    return code
