"""Workspace sampling and conditioning maps of the control-effectiveness matrix G, batched.

Poses are offsets ``[x, y, z, roll, pitch, yaw]`` [m, rad] from the neutral pose, as in
:func:`hexkit.model.kinematics.pose_from_offset`: position = neutral position + (x, y, z), rotation
= Rz(yaw) Ry(pitch) Rx(roll) @ neutral rotation, both in the base frame.

Everything here works on arrays of N poses at once (numpy broadcasting, no Python loop over
poses), so a 10^4-pose map costs tens of milliseconds:

- :func:`grid_offsets` / :func:`random_offsets` build pose sets, :func:`sample_workspace`
  checks them against the actuator stroke (poses outside are flagged, never dropped) and
  :func:`reach_limits` finds the boundary of the reachable workspace along each DOF;
- :func:`cartesian_mass_batch` is the Cartesian mass of Eq. (6) about the platform origin in the
  base frame, split into platform and legs. Each leg adds, at its upper gimbal,
  m2 s s^T + (i1 + m1 r1^2 + i2 + m2 (L - r2)^2) / L^2 (I - s s^T) (DESIGN.md section 3 (c));
  this neglects only the legs' spin about their own axis (axial inertia, about 1 kg m^2 each,
  set by the universal joints away from neutral), so G agrees with Pinocchio's constrained
  model to ~1e-12 at neutral and to ~1e-4 relative elsewhere (tests/studies/test_workspace.py);
- :func:`effectiveness_batch` gives G = H^T M^-1 H (Eq. 18) and :func:`conditioning_map` its
  singular values and condition number (G is symmetric positive definite, so its singular
  values are its eigenvalues), for the full and the platform-only (M_s of Eq. 24) mass.

The INDI robustness margins over the same pose sets, and their check against closed-loop
simulation, are in :mod:`hexkit.studies.margins`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..choices import DOFS
from ..errors import HexkitError, ParameterError, UnknownOptionError
from ..model.batch import batch_kinematics, cartesian_mass_batch, effectiveness_batch
from ..model.loader import HexapodModel
from ..model.newton_euler import MassProperties
from ..validate import MAX_POSES, integer, number

__all__ = [
    "ConditioningMap",
    "UNITS",
    "Workspace",
    "WorkspaceError",
    "conditioning_map",
    "dof_index",
    "grid_offsets",
    "random_offsets",
    "reach_limits",
    "reachable_mass_batch",
    "sample_workspace",
]


UNITS = ("m", "m", "m", "rad", "rad", "rad")


class WorkspaceError(HexkitError, ValueError):
    """A pose set has no pose inside the workspace (every pose puts a leg outside its stroke).

    Attributes:
        n_poses: Size of the pose set.
    """

    def __init__(self, n_poses: int, what: str = "poses"):
        self.n_poses = n_poses
        super().__init__(f"all {n_poses} {what} are outside the workspace (a leg leaves its stroke at each)")


def dof_index(name: str) -> int:
    """Index 0-5 of a DOF name; :class:`UnknownOptionError` lists the valid names."""
    try:
        return DOFS.index(name)
    except ValueError:
        raise UnknownOptionError("degree of freedom", name, DOFS) from None


def _check_range(dof: str, lo: float, hi: float) -> None:
    lo, hi = number(lo, f"{dof} range min"), number(hi, f"{dof} range max")
    if not lo < hi:
        raise ParameterError(dof, f"range [{lo}, {hi}] is empty or inverted (need min < max)")


def grid_offsets(axes: dict[str, tuple[float, float, int]], fixed: dict[str, float] | None = None
                 ) -> tuple[np.ndarray, tuple[int, ...]]:
    """Offsets on a regular grid over one or more DOFs, the others held at ``fixed`` (default 0).

    Args:
        axes: DOF name -> (min, max, points), e.g. ``{"x": (-0.4, 0.4, 41), "y": (...)}``, in
            [m] or [rad]; the first axis varies slowest (``indexing="ij"``).
        fixed: DOF name -> offset in [m] or [rad] for DOFs not on the grid.

    Returns:
        offsets: shape (N, 6) with N the product of the point counts; shape: the grid shape.

    Raises:
        ParameterError: an empty or inverted range, fewer than 1 point (2 for a range), a DOF
            both on the grid and fixed. UnknownOptionError: an unknown DOF name.
    """
    if not axes:
        raise ParameterError("grid", "needs at least one DOF")
    base = np.zeros(6)
    for name, value in (fixed or {}).items():
        if name in axes:
            raise ParameterError(name, "is both a grid axis and a fixed offset")
        base[dof_index(name)] = number(value, f"{name} fixed offset")
    lines, idx = [], []
    for name, (lo, hi, n) in axes.items():
        i = dof_index(name)
        if i in idx:
            raise ParameterError(name, "appears twice in the grid")
        if int(n) != n or n < 2:
            raise ParameterError(name, f"grid needs at least 2 points, got {n!r}")
        _check_range(name, lo, hi)
        lines.append(np.linspace(lo, hi, int(n)))
        idx.append(i)
    mesh = np.meshgrid(*lines, indexing="ij")
    offsets = np.tile(base, (mesh[0].size, 1))
    for i, m in zip(idx, mesh):
        offsets[:, i] = m.ravel()
    return offsets, tuple(len(l) for l in lines)


def random_offsets(n: int, ranges: dict[str, tuple[float, float]], seed: int = 0) -> np.ndarray:
    """``n`` offsets uniform in per-DOF ranges (DOFs not in ``ranges`` stay 0), shape (n, 6).

    Raises:
        ParameterError: n < 1, an empty or inverted range. UnknownOptionError: unknown DOF.
    """
    n = integer(n, "random", minimum=1, maximum=MAX_POSES)
    rng = np.random.default_rng(integer(seed, "seed", minimum=0))
    offsets = np.zeros((int(n), 6))
    for name, (lo, hi) in ranges.items():
        _check_range(name, lo, hi)
        offsets[:, dof_index(name)] = rng.uniform(lo, hi, int(n))
    return offsets


class Workspace(NamedTuple):
    """A pose set checked against the actuator stroke.

    Attributes:
        offsets: Offsets from neutral, shape (N, 6), [m, rad].
        reachable: Whether every leg is within its stroke, shape (N,).
        lengths: Leg lengths, shape (N, 6), [m].
        shape: Grid shape for a grid (offsets in C order), None for random poses.
        axes: Names of the grid DOFs (empty for random poses).
    """

    offsets: np.ndarray
    reachable: np.ndarray
    lengths: np.ndarray
    shape: tuple[int, ...] | None = None
    axes: tuple[str, ...] = ()


def sample_workspace(hexapod: HexapodModel, offsets: np.ndarray, shape=None, axes=()) -> Workspace:
    """Check N offsets (N, 6) against the actuator stroke (all of them are kept)."""
    try:
        offsets = np.atleast_2d(np.asarray(offsets, dtype=float))
    except (TypeError, ValueError):
        raise ParameterError("offsets", f"must be numbers of shape (N, 6), got {type(offsets).__name__}") from None
    if offsets.ndim != 2 or offsets.shape[1] != 6 or offsets.shape[0] == 0:
        raise ParameterError("offsets", f"need shape (N >= 1, 6), got {offsets.shape}")
    L = batch_kinematics(hexapod, offsets).lengths
    g = hexapod.geometry
    ok = np.all((L >= g.min_length) & (L <= g.max_length), axis=1) & np.all(np.isfinite(offsets), axis=1)
    return Workspace(offsets, ok, L, tuple(shape) if shape is not None else None, tuple(axes))


def reach_limits(hexapod: HexapodModel, tol: float = 1e-9, span: float = 3.0) -> dict[str, tuple[float, float]]:
    """Boundary of the reachable workspace along each DOF from neutral (the others held at 0).

    For each DOF and direction, the first offset at which a leg leaves its stroke, found by a
    scan (so a reachable set that is not an interval is cut at its first exit) and bisection.

    Args:
        tol: Bisection tolerance in [m] or [rad].
        span: Largest offset searched in [m] and [rad].

    Returns:
        DOF name -> (min, max) offset in [m] or [rad].
    """
    g = hexapod.geometry
    steps = np.linspace(0.0, span, 3001)[1:]
    out = {}
    for i, name in enumerate(DOFS):
        lim = []
        for sign in (-1.0, 1.0):
            off = np.zeros((steps.size, 6))
            off[:, i] = sign * steps
            L = batch_kinematics(hexapod, off).lengths
            bad = np.flatnonzero(~np.all((L >= g.min_length) & (L <= g.max_length), axis=1))
            if bad.size == 0:
                lim.append(sign * span)
                continue
            lo, hi = (steps[bad[0] - 1] if bad[0] else 0.0), steps[bad[0]]
            while hi - lo > tol:
                mid = 0.5 * (lo + hi)
                o = np.zeros((1, 6))
                o[0, i] = sign * mid
                L = batch_kinematics(hexapod, o).lengths
                if np.all((L >= g.min_length) & (L <= g.max_length)):
                    lo = mid
                else:
                    hi = mid
            lim.append(sign * lo)
        out[name] = (lim[0], lim[1])
    return out


class ConditioningMap(NamedTuple):
    """Conditioning of G over a workspace; arrays have one row per pose, NaN where unreachable.

    Attributes:
        workspace: The pose set (see :class:`Workspace`).
        singular_values: Of G (full model), descending, shape (N, 6), [1/kg].
        cond: cond(G) = sigma_max / sigma_min, shape (N,).
        singular_values_platform: Of the platform-only G_s, shape (N, 6), [1/kg].
        cond_platform: cond(G_s), shape (N,).
    """

    workspace: Workspace
    singular_values: np.ndarray
    cond: np.ndarray
    singular_values_platform: np.ndarray
    cond_platform: np.ndarray

    def extremes(self, platform: bool = False) -> dict:
        """min / median / max of cond over the reachable poses and the offsets where the extremes
        are attained (``*_offset`` lists in [m, rad])."""
        c = self.cond_platform if platform else self.cond
        ok = self.workspace.reachable
        if not ok.any():
            raise WorkspaceError(len(ok))
        i_min, i_max = int(np.nanargmin(c)), int(np.nanargmax(c))
        return {"cond_min": float(c[i_min]), "cond_median": float(np.nanmedian(c)), "cond_max": float(c[i_max]),
                "cond_min_offset": [float(v) for v in self.workspace.offsets[i_min]],
                "cond_max_offset": [float(v) for v in self.workspace.offsets[i_max]]}


def _spd_singular_values(G: np.ndarray) -> np.ndarray:
    return np.linalg.eigvalsh(G)[:, ::-1]  # symmetric positive definite: singular values = eigenvalues


def reachable_mass_batch(hexapod: HexapodModel, workspace: Workspace, mp: MassProperties | None = None):
    """(reachable mask, batched kinematics, platform and leg Cartesian masses) of the reachable
    poses of ``workspace``, the common start of every workspace map.

    Raises:
        WorkspaceError: no pose of the set is reachable.
    """
    ok = workspace.reachable
    if not ok.any():
        raise WorkspaceError(len(ok))
    mp = mp or MassProperties.from_model(hexapod)
    kin = batch_kinematics(hexapod, workspace.offsets[ok])
    Mp, Ml = cartesian_mass_batch(kin, mp)
    return ok, kin, mp, Mp, Ml


def conditioning_map(hexapod: HexapodModel, workspace: Workspace, mp: MassProperties | None = None
                     ) -> ConditioningMap:
    """cond(G) and the singular values of G and of the platform-only G_s at every pose.

    Raises:
        WorkspaceError: no pose of the set is reachable.
    """
    ok, kin, mp, Mp, Ml = reachable_mass_batch(hexapod, workspace, mp)
    n = len(ok)
    out = []
    for M in (Mp + Ml, Mp):
        sv = np.full((n, 6), np.nan)
        sv[ok] = _spd_singular_values(effectiveness_batch(kin, M))
        out += [sv, sv[:, 0] / sv[:, -1]]
    return ConditioningMap(workspace, out[0], out[1], out[2], out[3])
