"""The packed interface of the plant kernel (:mod:`hexkit._kernel.reduced`): the open tree read from a
Pinocchio model (:class:`JointTable`), the whole model as two flat arrays (:func:`pack`,
unpacked in compiled code by :func:`unpack`), and :func:`packed_eval`, the one compiled call
behind :class:`hexkit.model.dynamics.ReducedDynamics`.

The kernels of :mod:`hexkit._kernel.reduced` take about 45 arguments; numba's dispatcher costs about
0.3 us per argument, more than the arithmetic, hence two arrays. Their fields are declared once
(:data:`PACKED_INTS`, :data:`PACKED_FLOATS`, :class:`hexkit._kernel.layout.Layout`): :func:`pack`
writes every field at the offset the declaration gives, :func:`unpack` reads it back by name
into a :class:`PackedModel` (``P.act_v``), so a new field is one line in a declaration, one in
:class:`PackedModel` and its read in :func:`unpack`.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from ..errors import ModelError
from .layout import AUX, AUX_STOP, KernelLayout, Layout
from .reduced import JOINT_CODES, closure_gap, placements, reduced_derivative, reduced_rk4
from .tree import cholesky, njit, tree_map

__all__ = ["JointTable", "PACKED_FLOATS", "PACKED_INTS", "PackedModel", "effectiveness_of", "pack", "packed_eval",
           "same_geometry", "unpack"]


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


PACKED_INTS = Layout("packed ints", [
    ("nj", 1), ("nc", 1), ("nf", 1),  # joints (universe included), closures, friction entries
    ("ff_q", 1), ("ff_v", 1),  # the free flyer's first q / v index
    ("u1_q", 6), ("u2_q", 6), ("act_q", 6), ("u1_v", 6), ("u2_v", 6), ("act_v", 6), ("gimbal_v", 12),
    ("parent", "nj"), ("jtype", "nj"), ("iq", "nj"), ("iv", "nj"),  # JointTable
    ("cj1", "nc"), ("cj2", "nc"),  # the closures' joints
], dims=("nj", "nc", "nf"))
"""The integer array of a packed model (:func:`pack`)."""

PACKED_FLOATS = Layout("packed floats", [
    ("upper", (6, 3)), ("lower", (6, 3)), ("leg_frames", (6, 3, 3)), ("ff_rot", (3, 3)), ("ff_trans", 3),
    ("friction", "nf"),
    ("axis", ("nj", 3)), ("Rp", ("nj", 3, 3)), ("pp", ("nj", 3)), ("mass", "nj"), ("lever", ("nj", 3)),
    ("inertia", ("nj", 3, 3)), ("gravity", 3),  # JointTable
    ("cp1", ("nc", 3)), ("cp2", ("nc", 3)),  # the closures' points
], dims=("nj", "nc", "nf"))
"""The float array of a packed model (:func:`pack`)."""

_INT_SPANS, _INT = PACKED_INTS.spans, PACKED_INTS.number  # frozen into the kernels by numba
_FLOAT_SPANS, _FLOAT = PACKED_FLOATS.spans, PACKED_FLOATS.number
_HEAD = PACKED_INTS.index


_FRICTION = ("friction",)
_TABLE = ("parent", "jtype", "axis", "iq", "iv", "Rp", "pp", "mass", "lever", "inertia", "gravity")  # JointTable
_CLOSURES = ("cj1", "cp1", "cj2", "cp2")

PackedModel = namedtuple("PackedModel", KernelLayout._fields + _FRICTION + _TABLE + _CLOSURES)
PackedModel.__doc__ = """A packed model as the kernels read it (:func:`unpack`: views into the two arrays).

Attributes: the fields of :class:`hexkit._kernel.layout.KernelLayout` (upper, lower (6, 3),
leg_frames (6, 3, 3), ff_rot (3, 3), ff_trans (3,), ff_q, ff_v, the leg joints' q / v indices (6,)
each, gimbal_v (12,)), friction (nf,), the :class:`JointTable` (parent, jtype, axis, iq, iv, Rp,
pp, mass, lever, inertia, gravity) and the closures (cj1, cp1, cj2, cp2: joint and point (nc, 3)
of each side).
"""


def pack(layout, friction, table, closures) -> tuple[np.ndarray, np.ndarray]:
    """(ints, floats): the kernel layout, friction, joint table and closures as flat arrays
    (:data:`PACKED_INTS`, :data:`PACKED_FLOATS`)."""
    values = dict(zip(KernelLayout._fields, layout))
    values["friction"] = friction
    values.update(zip(_TABLE, table))
    values.update(zip(_CLOSURES, closures))
    dims = dict(nj=values["parent"].shape[0], nc=values["cj1"].shape[0], nf=friction.shape[0])
    values.update(dims)
    return PACKED_INTS.pack(values, np.int64, **dims), PACKED_FLOATS.pack(values, np.float64, **dims)


# Fields of a packed model that are not geometry.
_INERTIA_AND_FRICTION = ("friction", "mass", "lever", "inertia")


def same_geometry(a: tuple, b: tuple) -> bool:
    """Whether two packed models (ints, floats) have the same tree and geometry (joints,
    placements, axes, legs, closures, gravity) and differ at most in inertias and friction: the
    velocity map and joint placements of one then serve the other."""
    A, B = unpack(*a), unpack(*b)
    return all(np.array_equal(getattr(A, n), getattr(B, n)) for n in PackedModel._fields
               if n not in _INERTIA_AND_FRICTION)


@njit(cache=True)
def _span(spans, field, dims):
    """(start, stop) of field number ``field`` of a layout's ``spans`` for dims = (1, *sizes)."""
    start = stop = 0
    for d in range(len(dims)):
        start += spans[field, 0, d] * dims[d]
        stop += spans[field, 1, d] * dims[d]
    return start, stop


@njit(cache=True)
def _ints(ints, field, dims):
    a, b = _span(_INT_SPANS, field, dims)
    return ints[a:b]


@njit(cache=True)
def _floats(floats, field, dims):
    a, b = _span(_FLOAT_SPANS, field, dims)
    return floats[a:b]


@njit(cache=True)
def unpack(ints, floats):
    """The :class:`PackedModel` of a packed model (views, no copies)."""
    nj, nc = ints[_HEAD.nj], ints[_HEAD.nc]
    d = (1, nj, nc, ints[_HEAD.nf])  # (1, *PACKED_INTS.dims)
    return PackedModel(
        _floats(floats, _FLOAT.upper, d).reshape((6, 3)),
        _floats(floats, _FLOAT.lower, d).reshape((6, 3)),
        _floats(floats, _FLOAT.leg_frames, d).reshape((6, 3, 3)),
        _floats(floats, _FLOAT.ff_rot, d).reshape((3, 3)),
        _floats(floats, _FLOAT.ff_trans, d),
        ints[_HEAD.ff_q], ints[_HEAD.ff_v],
        _ints(ints, _INT.u1_q, d), _ints(ints, _INT.u2_q, d), _ints(ints, _INT.act_q, d),
        _ints(ints, _INT.u1_v, d), _ints(ints, _INT.u2_v, d), _ints(ints, _INT.act_v, d),
        _ints(ints, _INT.gimbal_v, d),
        _floats(floats, _FLOAT.friction, d),
        _ints(ints, _INT.parent, d), _ints(ints, _INT.jtype, d),
        _floats(floats, _FLOAT.axis, d).reshape((nj, 3)),
        _ints(ints, _INT.iq, d), _ints(ints, _INT.iv, d),
        _floats(floats, _FLOAT.Rp, d).reshape((nj, 3, 3)),
        _floats(floats, _FLOAT.pp, d).reshape((nj, 3)),
        _floats(floats, _FLOAT.mass, d),
        _floats(floats, _FLOAT.lever, d).reshape((nj, 3)),
        _floats(floats, _FLOAT.inertia, d).reshape((nj, 3, 3)),
        _floats(floats, _FLOAT.gravity, d),
        _ints(ints, _INT.cj1, d),
        _floats(floats, _FLOAT.cp1, d).reshape((nc, 3)),
        _ints(ints, _INT.cj2, d),
        _floats(floats, _FLOAT.cp2, d).reshape((nc, 3)),
    )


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
    q (nq,) and v (nv,), and in ``aux`` (:data:`~hexkit._kernel.layout.PLANT_AUX`): G (mode 0: at ``x``) and the
    closure gap [m] (mode 0: at ``x``; mode 1: at the state the step ended at, whose
    configuration is then left in q). Returns 0, 1 (T^T M T not positive definite) or 2
    (non-finite state)."""
    (upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q, act_q, u1_v, u2_v, act_v, gimbal_v,
     friction, parent, jtype, axis, iq, iv, Rp, pp, mass, lever, inertia, gravity, cj1, cp1, cj2, cp2) = unpack(ints, floats)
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
        effectiveness_of(T_out, M_out, act_v, aux[AUX.G:AUX_STOP.G].reshape((6, 6)))
        aux[AUX.gap] = closure_gap(parent, Rm, pm, cj1, cp1, cj2, cp2)
        return 0
    code = reduced_rk4(x, F0, Fm, F1, dt, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q,
                       act_q, u1_v, u2_v, act_v, gimbal_v, friction, parent, jtype, axis, iq, iv, Rp, pp, mass,
                       lever, inertia, gravity, q, v, T_out, cb, ddq_out, M_out, xdd, Rm, pm, V, A, Fb, Jc, out)
    if code == 0:
        Tq = np.empty((nv, 6))
        tree_map(out, upper, lower, leg_frames, ff_rot, ff_trans, ff_q, ff_v, u1_q, u2_q, act_q, u1_v, u2_v, act_v,
                 q, Tq, cb, False)
        placements(q, parent, jtype, axis, Rp, pp, iq, Rm, pm)
        aux[AUX.gap] = closure_gap(parent, Rm, pm, cj1, cp1, cj2, cp2)
    return code
