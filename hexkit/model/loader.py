"""Load a Stewart-platform URDF with closure elements into Pinocchio: :class:`HexapodModel`.

Convention (see :mod:`hexkit.model.urdf`): six legs, each ``universe -> revolute (x) -> revolute (y)
-> prismatic (z, coordinate = leg length L_i [m])``, a free-flying platform, and one
``<loop_joint type="spherical">`` per leg naming a frame on the piston (``frame1``) and one on
the platform (``frame2``). The loader reads the closures, builds
``pin.RigidConstraintModel(CONTACT_3D, ...)`` for each and validates the model on load.

Pinocchio's ``data.oMf[i]`` is ``T_world_<frame i>``; the world frame of the model is the base
frame of the hexapod (centre of the lower gimbal plane, z up).
"""

from __future__ import annotations

import dataclasses
import functools
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from .._kernel.layout import KernelLayout
from ..errors import ModelError
from ..validate import limited, number
from .urdf_check import check_urdf, parse_closures

__all__ = ["HexapodGeometry", "HexapodModel", "default_urdf_path", "load"]

_NEUTRAL_TOL = 1e-9  # [m] closure frames must coincide this well at the neutral configuration


def default_urdf_path() -> Path:
    """Path of the SRS URDF shipped as package data."""
    return Path(str(resources.files("hexkit.data").joinpath("srs_hexapod.urdf")))


@dataclass(frozen=True)
class HexapodGeometry:
    """Joint layout of a 6-6 platform as read from its URDF (everything the kinematics needs).

    Attributes:
        lower_joints: Lower gimbal centres b_i in the base frame, shape (6, 3), [m].
        upper_joints: Upper gimbal centres p_i in the platform frame, shape (6, 3), [m].
        leg_frames: Rotation R0_i of each lower universal-joint frame in the base frame (column
            0 = first gimbal axis, column 2 = leg axis at neutral), shape (6, 3, 3).
        neutral_position: Platform origin in the base frame at neutral, shape (3,), [m].
        neutral_rotation: Platform orientation in the base frame at neutral, shape (3, 3).
        min_length, max_length: Actuator stroke per leg, shape (6,), [m].
        neutral_lengths: Leg lengths at neutral, shape (6,), [m].
    """

    lower_joints: np.ndarray
    upper_joints: np.ndarray
    leg_frames: np.ndarray
    neutral_position: np.ndarray
    neutral_rotation: np.ndarray
    min_length: np.ndarray
    max_length: np.ndarray
    neutral_lengths: np.ndarray

    @property
    def neutral_height(self) -> float:
        """Height of the platform origin above the base origin at neutral in [m]."""
        return float(self.neutral_position[2])

    @functools.cached_property
    def leg_frames_transpose_block(self) -> np.ndarray:
        """Block diagonal of the R0_i^T, shape (18, 18): maps stacked base-frame leg vectors to
        their gimbal frames in one product (the hot path of the plant)."""
        B = np.zeros((18, 18))
        for i, R in enumerate(self.leg_frames):
            B[3 * i:3 * i + 3, 3 * i:3 * i + 3] = R.T
        return B


@dataclass
class HexapodModel:
    """A closed-chain hexapod in Pinocchio.

    Attributes:
        model: The open-tree Pinocchio model (nq = 25, nv = 24 for a 6-UPS platform).
        constraint_models: The six spherical closures, ``pin.RigidConstraintModel`` (CONTACT_3D).
        geometry: Joint layout, see :class:`HexapodGeometry`.
        urdf_path: File the model was loaded from.
        platform_joint_id: Id of the free-flyer joint.
        platform_frame_id: Id of the platform body frame.
        leg_names: Names of the six closures, in leg order.
        u1_joint_ids, u2_joint_ids, act_joint_ids: Joint ids per leg (6 ints).
        act_idx_v, u1_idx_v, u2_idx_v: Velocity indices per leg, shape (6,).
        act_idx_q, u1_idx_q, u2_idx_q: Configuration indices per leg, shape (6,).
        ff_idx_q, ff_idx_v: First configuration / velocity index of the free-flyer.
        leg_frame_ids, platform_sph_frame_ids: Closure frame ids per leg (6 ints).
        T_world_ffjoint: Placement of the free-flyer joint frame (the neutral platform pose).
    """

    model: pin.Model
    constraint_models: list
    geometry: HexapodGeometry
    urdf_path: Path
    platform_joint_id: int
    platform_frame_id: int
    leg_names: list[str]
    u1_joint_ids: tuple[int, ...]
    u2_joint_ids: tuple[int, ...]
    act_joint_ids: tuple[int, ...]
    leg_frame_ids: tuple[int, ...]
    platform_sph_frame_ids: tuple[int, ...]
    T_world_ffjoint: pin.SE3
    act_idx_v: np.ndarray = field(init=False)
    u1_idx_v: np.ndarray = field(init=False)
    u2_idx_v: np.ndarray = field(init=False)
    act_idx_q: np.ndarray = field(init=False)
    u1_idx_q: np.ndarray = field(init=False)
    u2_idx_q: np.ndarray = field(init=False)
    ff_idx_q: int = field(init=False)
    ff_idx_v: int = field(init=False)

    def __post_init__(self) -> None:
        joints = self.model.joints
        for name in ("act", "u1", "u2"):
            ids = getattr(self, f"{name}_joint_ids")
            setattr(self, f"{name}_idx_v", np.array([joints[j].idx_v for j in ids]))
            setattr(self, f"{name}_idx_q", np.array([joints[j].idx_q for j in ids]))
        self.ff_idx_q = joints[self.platform_joint_id].idx_q
        self.ff_idx_v = joints[self.platform_joint_id].idx_v

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @functools.cached_property
    def kernel_layout(self) -> "KernelLayout":
        """Contiguous geometry and index arrays for the compiled kernels of :mod:`hexkit._kernel.tree`."""
        g = self.geometry
        i64 = lambda a: np.ascontiguousarray(a, dtype=np.int64)  # noqa: E731
        f64 = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
        return KernelLayout(
            f64(g.upper_joints), f64(g.lower_joints), f64(g.leg_frames),
            f64(self.T_world_ffjoint.rotation), f64(self.T_world_ffjoint.translation),
            int(self.ff_idx_q), int(self.ff_idx_v),
            i64(self.u1_idx_q), i64(self.u2_idx_q), i64(self.act_idx_q),
            i64(self.u1_idx_v), i64(self.u2_idx_v), i64(self.act_idx_v),
            i64(np.concatenate([self.u1_idx_v, self.u2_idx_v])),
        )

    def with_platform_scale(self, scale: float) -> "HexapodModel":
        """A copy whose platform mass and inertia tensor are multiplied by ``scale`` (a uniform
        density change: the model a controller with a mass mismatch believes in)."""
        scale = limited(scale, "mass_scale", "mass_scale")
        model = pin.Model(self.model)
        j = self.platform_joint_id
        I = model.inertias[j]
        model.inertias[j] = pin.Inertia(I.mass * scale, I.lever.copy(), I.inertia * scale)
        return dataclasses.replace(self, model=model)

    def actuator_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(force [N], velocity [m/s]) limits of the six actuators, each (6,): the ``effort`` and
        ``velocity`` of the prismatic joints' URDF ``<limit>`` (Pinocchio's ``effortLimit`` and
        ``velocityLimit``).

        Raises:
            ModelError: a limit is missing (zero or infinite), naming the joint.
        """
        force = np.asarray(self.model.effortLimit, dtype=float)[self.act_idx_v]
        velocity = np.asarray(self.model.velocityLimit, dtype=float)[self.act_idx_v]
        for kind, values in (("effort", force), ("velocity", velocity)):
            bad = np.flatnonzero(~(np.isfinite(values) & (values > 0)))
            if bad.size:
                i = int(bad[0])
                raise ModelError(f"actuator of leg {i} has no usable <limit {kind}=...> in the URDF (got {values[i]!r})")
        return force.copy(), velocity.copy()

    def create_data(self) -> "ModelData":
        """Fresh Pinocchio data and constraint data (one per thread), initialised for
        ``pin.constraintDynamics``."""
        return ModelData(self)

    def neutral_configuration(self) -> np.ndarray:
        """The closed configuration q at the neutral pose, shape (nq,)."""
        q = pin.neutral(self.model)
        q[self.act_idx_q] = self.geometry.neutral_lengths
        return q

    def closure_residuals(self, data: "ModelData", q: np.ndarray) -> np.ndarray:
        """Distance between the two frames of each closure at ``q``, shape (6,), [m]."""
        pin.framesForwardKinematics(self.model, data.data, q)
        oMf = data.data.oMf
        return np.array([
            np.linalg.norm(oMf[a].translation - oMf[b].translation)
            for a, b in zip(self.leg_frame_ids, self.platform_sph_frame_ids)
        ])

    def constraint_jacobian(self, data: "ModelData", q: np.ndarray) -> np.ndarray:
        """Stacked closure Jacobian, shape (18, nv), in the LOCAL frames of the closures."""
        pin.computeJointJacobians(self.model, data.data, q)
        pin.forwardKinematics(self.model, data.data, q)
        for cm, cd in zip(self.constraint_models, data.constraint_datas):
            cm.calc(self.model, data.data, cd)  # else the Jacobian below is stale
        return pin.getConstraintsJacobian(self.model, data.data, self.constraint_models,
                                          data.constraint_datas)


class ModelData:
    """Mutable Pinocchio workspace for one :class:`HexapodModel` (not thread-safe; make one
    per thread)."""

    def __init__(self, hexapod: HexapodModel):
        self.data = hexapod.model.createData()
        self.constraint_datas = pin.StdVec_RigidConstraintData()
        for cm in hexapod.constraint_models:
            self.constraint_datas.append(cm.createData())
        pin.initConstraintDynamics(hexapod.model, self.data, hexapod.constraint_models, self.constraint_datas)
        # mu = 0: an exact KKT solve (the closures are validated full rank on load); any
        # proximal damping shows up as a 1e-9 relative error against the closed form.
        self.prox = pin.ProximalSettings(1e-12, 0.0, 1)


def load(path: str | Path | None = None, gravity: float = 9.81) -> HexapodModel:
    """Load a hexapod URDF with ``<loop_joint>`` closures into a validated :class:`HexapodModel`.

    Args:
        path: URDF file; default: the SRS URDF shipped with hexkit.
        gravity: Gravitational acceleration in [m/s^2] along -z of the base frame.

    Raises:
        ModelError: missing file, malformed XML, a bad element (non-physical inertia, non-finite
            origin, missing link, a mesh path outside the URDF's directory; see
            :mod:`hexkit.model.urdf_check`), a link with two parents, a closure naming a
            missing link, closure frames apart at neutral, a chain that is not
            revolute-revolute-prismatic, or a number of actuated prismatic joints other than six.
        ParameterError: ``gravity`` not a finite number in [0, 1000] m/s^2.
    """
    gravity = number(gravity, "gravity", minimum=0.0, maximum=1e3, inclusive_min=True, unit="m/s^2")
    if isinstance(path, str) and not path.strip():
        raise ModelError("URDF path is empty")
    if path is not None and not isinstance(path, (str, Path)):
        raise ModelError(f"URDF path must be a str or Path, got {type(path).__name__}")
    path = Path(path) if path is not None else default_urdf_path()
    if not path.is_file():
        raise ModelError(f"URDF file not found: {path}")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ModelError(f"{path}: malformed XML: {exc}") from None
    if root.tag != "robot":
        raise ModelError(f"{path}: root element is <{root.tag}>, expected <robot>")

    check_urdf(root, path)  # inertias, origins, links, tree, mesh paths: errors that name the element
    closures = parse_closures(root, path)
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"{path}: Pinocchio could not parse the URDF: {exc}") from None

    model.gravity.linear = np.array([0.0, 0.0, -float(gravity)])
    prismatic = [j for j in range(1, model.njoints) if model.joints[j].shortname().startswith("JointModelP")]
    if len(prismatic) != 6:
        raise ModelError(f"{path}: found {len(prismatic)} prismatic (actuated) joints, expected 6")
    if len(closures) != 6:
        raise ModelError(f"{path}: found {len(closures)} <loop_joint> closures, expected 6 (one per leg)")
    ff = [j for j in range(1, model.njoints) if model.joints[j].shortname() == "JointModelFreeFlyer"]
    if len(ff) != 1:
        raise ModelError(f"{path}: expected one floating platform joint, found {len(ff)}")
    ff_id = ff[0]

    u1_ids, u2_ids, act_ids, leg_fids, plat_fids, names = [], [], [], [], [], []
    for name, link1, link2 in closures:
        fids = []
        for link in (link1, link2):
            if not model.existFrame(link):
                raise ModelError(f"{path}: closure {name!r} names link {link!r}, which does not exist")
            fids.append(model.getFrameId(link))
        j_act = model.frames[fids[0]].parentJoint
        if model.frames[fids[1]].parentJoint != ff_id:
            raise ModelError(f"{path}: closure {name!r}: frame2 {link2!r} is not on the floating platform")
        j_u2 = model.parents[j_act]
        j_u1 = model.parents[j_u2]
        kinds = [model.joints[j].shortname() for j in (j_u1, j_u2, j_act)]
        if kinds != ["JointModelRX", "JointModelRY", "JointModelPZ"] or model.parents[j_u1] != 0:
            raise ModelError(
                f"{path}: closure {name!r}: frame1 {link1!r} must hang off a chain "
                f"universe -> revolute x -> revolute y -> prismatic z, found {kinds}"
            )
        for j in (j_u2, j_act):
            if not model.jointPlacements[j].isIdentity(1e-12):
                raise ModelError(f"{path}: joint {model.names[j]!r} must have an identity origin")
        u1_ids.append(j_u1); u2_ids.append(j_u2); act_ids.append(j_act)
        leg_fids.append(fids[0]); plat_fids.append(fids[1]); names.append(name)
    if len(set(act_ids)) != 6:
        raise ModelError(f"{path}: two closures share one leg; each leg needs its own closure")

    T_ff = model.jointPlacements[ff_id]
    lower = np.array([model.jointPlacements[j].translation for j in u1_ids])
    R0 = np.array([model.jointPlacements[j].rotation for j in u1_ids])
    upper = np.array([model.frames[f].placement.translation for f in plat_fids])
    for f in leg_fids:
        if np.linalg.norm(model.frames[f].placement.translation) > 1e-12:
            raise ModelError(f"{path}: frame {model.frames[f].name!r} must sit at its piston's origin")
    # Neutral leg lengths: the platform closure frame seen from the lower gimbal frame must lie on
    # its z axis (both gimbal angles zero at neutral, by convention).
    q_up = T_ff.translation + upper @ T_ff.rotation.T
    local = np.einsum("nji,nj->ni", R0, q_up - lower)
    lateral = np.linalg.norm(local[:, :2], axis=1)
    for i in np.flatnonzero(lateral > _NEUTRAL_TOL):
        raise ModelError(
            f"{path}: closure {names[i]!r} does not close at the neutral configuration: the frames are "
            f"{lateral[i]:.3e} m apart across the leg axis"
        )
    geometry = HexapodGeometry(
        lower_joints=lower,
        upper_joints=upper,
        leg_frames=R0,
        neutral_position=T_ff.translation.copy(),
        neutral_rotation=T_ff.rotation.copy(),
        min_length=np.array([model.lowerPositionLimit[model.joints[j].idx_q] for j in act_ids]),
        max_length=np.array([model.upperPositionLimit[model.joints[j].idx_q] for j in act_ids]),
        neutral_lengths=local[:, 2].copy(),
    )
    bad = np.flatnonzero((geometry.neutral_lengths <= geometry.min_length) | (geometry.neutral_lengths >= geometry.max_length))
    for i in bad:
        raise ModelError(f"{path}: leg {i} neutral length {geometry.neutral_lengths[i]:.4f} m is outside its stroke limits")

    constraint_models = pin.StdVec_RigidConstraintModel()
    for name, f1, f2 in zip(names, leg_fids, plat_fids):
        fr1, fr2 = model.frames[f1], model.frames[f2]
        cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, model, fr1.parentJoint, fr1.placement,
                                      fr2.parentJoint, fr2.placement, pin.ReferenceFrame.LOCAL)
        cm.name = name
        constraint_models.append(cm)

    hexapod = HexapodModel(
        model=model, constraint_models=constraint_models, geometry=geometry, urdf_path=path,
        platform_joint_id=ff_id,
        platform_frame_id=next(i for i, f in enumerate(model.frames)
                               if f.parentJoint == ff_id and f.type == pin.FrameType.BODY),
        leg_names=names, u1_joint_ids=tuple(u1_ids), u2_joint_ids=tuple(u2_ids),
        act_joint_ids=tuple(act_ids), leg_frame_ids=tuple(leg_fids),
        platform_sph_frame_ids=tuple(plat_fids), T_world_ffjoint=T_ff,
    )
    _validate(hexapod, path)
    return hexapod


def _validate(hexapod: HexapodModel, path: Path) -> None:
    data = hexapod.create_data()
    q0 = hexapod.neutral_configuration()
    res = hexapod.closure_residuals(data, q0)
    worst = int(np.argmax(res))
    if res[worst] > _NEUTRAL_TOL:
        raise ModelError(f"{path}: closure {hexapod.leg_names[worst]!r} residual {res[worst]:.3e} m at neutral")
    J = hexapod.constraint_jacobian(data, q0)
    rank = np.linalg.matrix_rank(J, tol=1e-9)
    if J.shape[0] != 18 or rank != 18:
        raise ModelError(f"{path}: closure Jacobian has rank {rank} of {J.shape[0]} rows, expected 18 "
                         "(redundant or degenerate closures)")
    zero_mass = [hexapod.model.names[j] for j in range(1, hexapod.model.njoints)
                 if hexapod.model.inertias[j].mass <= 0 and hexapod.model.nvs[j] > 0
                 and j not in hexapod.u1_joint_ids]
    if zero_mass:
        raise ModelError(f"{path}: bodies moved by joints {zero_mass} have no mass; Pinocchio's constrained "
                         "solve would return NaN")
