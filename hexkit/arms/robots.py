"""Fixed-base arms from example-robot-data: the catalogue, loading, and edits of the inertias.

example-robot-data >= 6 ships only the data files (no Python module): they are located from the
installed distribution's file list (``importlib.metadata``), never from a hard-coded path.

Mismatch convention (as :attr:`hexkit.sim.scenarios.Scenario.mass_scale`): an ``inertia_scale`` is the
controller's nominal inertia / the true one, applied to the whole spatial inertia (mass, first
moment, rotational inertia) of the bodies chosen.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path
from typing import NamedTuple, Sequence

import numpy as np
import pinocchio as pin

from ..errors import HexkitError, ModelError, ParameterError, UnknownOptionError
from ..validate import MAX_POSES, finite_array, integer, number

__all__ = ["ROBOTS", "SerialRobot", "add_payload", "load_robot", "load_serial_robot", "mass_matrix",
           "random_configurations", "robots_dir", "scale_inertias"]

# name -> (URDF path under example-robot-data's robots/ directory, joints locked at 0, description)
ROBOTS: dict[str, tuple[str, tuple[str, ...], str]] = {
    "double_pendulum": ("double_pendulum_description/urdf/double_pendulum.urdf", (), "planar 2-link pendulum"),
    "finger_edu": ("finger_edu_description/robots/finger_edu.urdf", (), "TriFinger finger, 3 DOF"),
    "kinova": ("kinova_description/robots/kinova.urdf", (), "Kinova Jaco 2, 6 DOF"),
    "panda": ("panda_description/urdf/panda.urdf", ("panda_finger_joint1", "panda_finger_joint2"),
              "Franka Emika Panda, 7 DOF (fingers locked)"),
    "ur3": ("ur_description/urdf/ur3_robot.urdf", (), "Universal Robots UR3, 6 DOF"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", (), "Universal Robots UR5, 6 DOF"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", (), "Universal Robots UR10, 6 DOF"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", (), "UFactory xArm 7, 7 DOF"),
    "z1": ("z1_description/urdf/z1.urdf", ("jointGripper",), "Unitree Z1, 6 DOF (gripper locked)"),
}

_ROBOTS_SUBDIR = "share/example-robot-data/robots"


def robots_dir() -> Path:
    """The ``robots`` directory of the installed example-robot-data.

    Raises:
        HexkitError: example-robot-data is not installed or ships no robots directory.
    """
    try:
        dist = distribution("example-robot-data")
    except PackageNotFoundError:
        raise HexkitError("example-robot-data is not installed (pip install example-robot-data)") from None
    for f in dist.files or ():
        s = str(f).replace("\\", "/")
        i = s.find(_ROBOTS_SUBDIR + "/")
        if i >= 0:
            return Path(dist.locate_file(s[: i + len(_ROBOTS_SUBDIR)]))
    raise HexkitError(f"example-robot-data {dist.version} has no {_ROBOTS_SUBDIR} directory")


def _build(path: Path, what: str):
    if not path.is_file():
        raise ModelError(f"{what}: URDF file not found: {path}")
    try:
        return pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"{what}: Pinocchio could not parse {path}: {exc}") from None


def load_robot(name: str):
    """The Pinocchio model (``pin.Model``) of a robot in :data:`ROBOTS`, its listed joints locked.

    Raises:
        UnknownOptionError: ``name`` is not in :data:`ROBOTS` (the message lists the valid names).
        ModelError: the URDF is missing or does not parse. HexkitError: no example-robot-data.
    """
    if name not in ROBOTS:
        raise UnknownOptionError("robot", name, ROBOTS)
    rel, locked, _ = ROBOTS[name]
    model = _build(robots_dir() / rel, f"robot {name!r}")
    if locked:
        ids = [model.getJointId(j) for j in locked]
        model = pin.buildReducedModel(model, ids, pin.neutral(model))
    return model


class SerialRobot(NamedTuple):
    """A fixed-base arm. Attributes: name; model (pin.Model, nq == nv); urdf_path."""

    name: str
    model: object
    urdf_path: Path


def load_serial_robot(name: str = "ur5") -> SerialRobot:
    """Load a fixed-base arm for simulation: a name of :data:`ROBOTS` (grippers locked, the
    catalogue shared with ``hexkit condition --robot``) or a path to a URDF file.

    Raises:
        UnknownOptionError: unknown name. ModelError: file missing or unreadable, or a joint with
            non-Euclidean coordinates (nq != nv).
    """
    if name in ROBOTS:
        model, path = load_robot(name), robots_dir() / ROBOTS[name][0]
    elif str(name).endswith(".urdf"):
        path = Path(name)
        model = _build(path, "robot")
    else:
        raise UnknownOptionError("robot", name, ROBOTS)
    if model.nq != model.nv or model.nv == 0:
        raise ModelError(f"{path}: needs nq == nv > 0 (revolute / prismatic joints), got nq={model.nq}, nv={model.nv}")
    return SerialRobot(name if name in ROBOTS else path.stem, model, path)


def mass_matrix(model, data, q: np.ndarray) -> np.ndarray:
    """Joint-space mass matrix M(q) (nv, nv) from ``pin.crba``, made symmetric (crba fills at
    least the upper triangle) [kg, kg m, kg m^2 per joint pair]."""
    M = pin.crba(model, data, q)
    return np.triu(M) + np.triu(M, 1).T


def _joint_ids(model, joints) -> list[int]:
    if isinstance(joints, str):
        if joints == "all":
            return list(range(1, model.njoints))
        if joints == "last":
            return [model.njoints - 1]
        raise UnknownOptionError("joint selection", joints, ("all", "last"))
    ids = [int(j) for j in joints]
    if not ids or any(j < 1 or j >= model.njoints for j in ids):
        raise ParameterError("joints", f"joint ids must be in 1..{model.njoints - 1}, got {list(joints)!r}")
    return ids


def scale_inertias(model, scale: float, joints: str | Sequence[int] = "all"):
    """A copy of ``model`` whose bodies on ``joints`` ("all", "last", or joint ids) have their
    spatial inertia multiplied by ``scale`` (mass and inertia tensor; centre of mass unchanged)."""
    scale = number(scale, "inertia_scale", minimum=0.0)
    out = pin.Model(model)
    for j in _joint_ids(model, joints):
        Y = model.inertias[j]
        out.inertias[j] = pin.Inertia(scale * Y.mass, Y.lever.copy(), scale * Y.inertia)
    return out


def add_payload(model, mass: float, offset: Sequence[float] = (0.0, 0.0, 0.1), radius: float = 0.05):
    """A copy of ``model`` carrying a solid sphere of ``mass`` [kg] and ``radius`` [m] at
    ``offset`` [m] in the last joint's frame (a payload the controller may not know about)."""
    mass = number(mass, "payload mass", minimum=0.0, inclusive_min=True, unit="kg")
    radius = number(radius, "payload radius", minimum=0.0, unit="m")
    out = pin.Model(model)
    j = model.njoints - 1
    ball = pin.Inertia.FromSphere(mass, radius)
    out.inertias[j] = model.inertias[j] + pin.SE3(np.eye(3), finite_array(offset, "payload offset", 3)).act(ball)
    return out


def _joint_ranges(model) -> tuple[np.ndarray, np.ndarray]:
    # Per velocity DOF of a one-DOF joint: (lower, upper) angle; unlimited or degenerate ranges
    # (continuous joints, [0, 0] limits) become [-pi, pi].
    lo, hi = [], []
    for j in range(1, model.njoints):
        jm = model.joints[j]
        if jm.nv != 1:
            raise HexkitError(f"joint {model.names[j]!r} has {jm.nv} DOF; only one-DOF joints are supported")
        a, b = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
        if jm.nq == 2 or not (np.isfinite(a) and np.isfinite(b)) or b <= a or b - a > 4 * np.pi:
            a, b = -np.pi, np.pi
        lo.append(a)
        hi.append(b)
    return np.array(lo), np.array(hi)


def configuration(model, angles: np.ndarray) -> np.ndarray:
    """Pinocchio configuration q (nq,) of joint values (nv,): continuous joints are stored as
    (cos, sin)."""
    q = np.zeros(model.nq)
    for j, a in zip(range(1, model.njoints), angles):
        jm = model.joints[j]
        if jm.nq == 2:
            q[jm.idx_q], q[jm.idx_q + 1] = np.cos(a), np.sin(a)
        else:
            q[jm.idx_q] = a
    return q


def random_configurations(model, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` joint configurations uniform within the joint limits, and the reference one (the
    middle of each range): (angles (n, nv) [rad or m], reference (nv,))."""
    n = integer(n, "random", minimum=1, maximum=MAX_POSES)
    lo, hi = _joint_ranges(model)
    rng = np.random.default_rng(integer(seed, "seed", minimum=0))
    return rng.uniform(lo, hi, (n, lo.size)), 0.5 * (lo + hi)
