"""Serial robots from example-robot-data, for comparing their INDI effectiveness with the hexapod's.

For a torque-controlled arm, INDI's control-effectiveness matrix (joint accelerations per joint
torque) is G = M(q)^-1, the inverse of the joint-space mass matrix from ``pin.crba``; its
units are mixed ([1/kg] or [1/(kg m^2)] per joint), so its condition number compares shapes of
the response, not physical magnitudes. The INDI margin of a constant nominal G_n = M(q_0)^-1 at
a reference configuration q_0 (middle of each joint's range) is rho(I - G G_n^-1) =
rho(I - M^-1 M_0), the "true" scheme of :mod:`hexkit.robustness` (and its "sync" companion).

example-robot-data >= 6 ships only the data files (no Python module): they are located from the
installed distribution's file list (``importlib.metadata``), never from a hard-coded path.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .errors import HexkitError, ParameterError, UnknownOptionError
from .robustness import inner_radius

__all__ = [
    "ROBOTS",
    "SerialMap",
    "load_robot",
    "random_configurations",
    "robots_dir",
    "serial_conditioning",
]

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


def load_robot(name: str):
    """The Pinocchio model (``pin.Model``) of a robot in :data:`ROBOTS`, its listed joints locked.

    Raises:
        UnknownOptionError: ``name`` is not in :data:`ROBOTS` (the message lists the valid names).
        HexkitError: the URDF is missing or does not parse.
    """
    import pinocchio as pin

    if name not in ROBOTS:
        raise UnknownOptionError("robot", name, ROBOTS)
    rel, locked, _ = ROBOTS[name]
    path = robots_dir() / rel
    if not path.is_file():
        raise HexkitError(f"robot {name!r}: URDF not found at {path}")
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        raise HexkitError(f"robot {name!r}: Pinocchio could not parse {path}: {exc}") from None
    if locked:
        ids = [model.getJointId(j) for j in locked]
        model = pin.buildReducedModel(model, ids, pin.neutral(model))
    return model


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


def _configuration(model, angles: np.ndarray) -> np.ndarray:
    q = np.zeros(model.nq)
    for j, a in zip(range(1, model.njoints), angles):
        jm = model.joints[j]
        if jm.nq == 2:  # continuous joint stored as (cos, sin)
            q[jm.idx_q], q[jm.idx_q + 1] = np.cos(a), np.sin(a)
        else:
            q[jm.idx_q] = a
    return q


def random_configurations(model, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` joint configurations uniform within the joint limits, and the reference one (the
    middle of each range): (angles (n, nv) [rad or m], reference (nv,))."""
    if int(n) != n or n < 1:
        raise ParameterError("random", f"number of configurations must be an integer >= 1, got {n!r}")
    lo, hi = _joint_ranges(model)
    rng = np.random.default_rng(seed)
    return rng.uniform(lo, hi, (int(n), lo.size)), 0.5 * (lo + hi)


class SerialMap(NamedTuple):
    """Conditioning of G = M^-1 over random configurations of a serial robot.

    Attributes:
        name: Robot name. nv: Number of joints.
        angles: Joint values, (N, nv). reference: q_0, (nv,).
        singular_values: Of G, descending, (N, nv). cond: cond(G) = cond(M), (N,).
        reference_singular_values: Of G(q_0), (nv,).
        rho: scheme -> rho of the constant G_n = M(q_0)^-1 per configuration, (N,).
    """

    name: str
    nv: int
    angles: np.ndarray
    reference: np.ndarray
    singular_values: np.ndarray
    cond: np.ndarray
    reference_singular_values: np.ndarray
    rho: dict


def serial_conditioning(name: str, n: int = 1000, seed: int = 0) -> SerialMap:
    """cond(M^-1) and the constant-G_n INDI margin of robot ``name`` at ``n`` random configurations."""
    import pinocchio as pin

    model = load_robot(name)
    data = model.createData()
    angles, ref = random_configurations(model, n, seed)

    def mass(a):
        M = pin.crba(model, data, _configuration(model, a))
        return np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle

    M0 = mass(ref)
    Ms = np.array([mass(a) for a in angles])
    ev = np.linalg.eigvalsh(Ms)  # G = M^-1 is SPD: its singular values are 1 / eig(M)
    sv = 1.0 / ev
    ev0 = np.linalg.eigvalsh(M0)
    # Spectrum of G G_n^-1 = M^-1 M_0: generalised symmetric eigenvalues of (M_0, M).
    Linv = np.linalg.inv(np.linalg.cholesky(Ms))
    lam = np.linalg.eigvalsh(Linv @ M0 @ np.swapaxes(Linv, -1, -2))
    rho = {s: inner_radius(lam, s).max(axis=1) for s in ("true", "sync")}
    return SerialMap(name, model.nv, angles, ref, sv, ev[:, -1] / ev[:, 0], 1.0 / ev0, rho)
