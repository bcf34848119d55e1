"""Pose sets of the workspace reports: grid slices and seeded random sets, and their text specs.

Spec syntax (what ``hexkit condition --grid`` and ``--range`` take): a grid slice
``x=-0.6:0.6:41,y=-0.6:0.6:41,z=0.1`` has ``DOF=MIN:MAX:POINTS`` per grid axis (one or two) and
``DOF=VALUE`` for a DOF held fixed; a range ``yaw_deg=-30:30`` is ``DOF=MIN:MAX``. DOFs x, y, z
in [m]; roll, pitch, yaw in [rad], or roll_deg, pitch_deg, yaw_deg in [deg]. Specs are converted
to SI on parsing; the sets hold SI values only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..errors import ParameterError, UnknownOptionError

__all__ = ["DEFAULT_GRIDS", "DEFAULT_RANDOM", "DEFAULT_RANGES", "GridSlice", "MAX_GRID_POINTS", "RandomSet",
           "dof_display", "dof_label", "parse_grid", "parse_range", "pose_sets"]

DEFAULT_GRIDS = ("x=-1.1:1.3:61,y=-1.2:1.2:61", "z=-0.7:0.7:41,yaw_deg=-45:45:41")
"""Surge x sway at neutral height and heave x yaw: the two slices of ``hexkit condition``."""
DEFAULT_RANGES = ("x=-0.4:0.4", "y=-0.4:0.4", "z=-0.3:0.3", "roll=-0.2:0.2", "pitch=-0.2:0.2", "yaw=-0.3:0.3")
DEFAULT_RANDOM = 10_000
MAX_GRID_POINTS = 10_000  # per grid axis; the total over all sets is bounded by validate.MAX_POSES

_LINEAR = ("x", "y", "z")


@dataclass(frozen=True)
class GridSlice:
    """A regular grid over one or two DOFs, the others held fixed (0 unless given).

    Attributes:
        axes: DOF -> (min, max, points), in [m] or [rad]; the first axis varies slowest.
        fixed: DOF -> offset held on the slice, [m] or [rad].
    """

    axes: dict
    fixed: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        held = ", ".join(f"{d}={v:g}" for d, v in self.fixed.items())
        return "grid " + "-".join(self.axes) + (f" ({held})" if held else "")

    @property
    def n_poses(self) -> int:
        return math.prod(n for _, _, n in self.axes.values())

    def sample(self, hexapod):
        """The slice as a :class:`hexkit.studies.workspace.Workspace` (shape and axes set)."""
        from .workspace import grid_offsets, sample_workspace

        offsets, shape = grid_offsets(self.axes, self.fixed)
        return sample_workspace(hexapod, offsets, shape, tuple(self.axes))


@dataclass(frozen=True)
class RandomSet:
    """``n`` poses uniform in per-DOF ranges (DOFs not in ``ranges`` stay 0), seeded.

    Attributes:
        n: Number of poses. ranges: DOF -> (min, max) in [m] or [rad]. seed: Generator seed.
    """

    n: int
    ranges: dict
    seed: int = 0

    @property
    def name(self) -> str:
        return f"random {self.n} (seed {self.seed})"

    @property
    def n_poses(self) -> int:
        return self.n

    def sample(self, hexapod):
        from .workspace import random_offsets, sample_workspace

        return sample_workspace(hexapod, random_offsets(self.n, self.ranges, self.seed))


def _dof(token: str) -> tuple[str, float]:
    """DOF name and the factor to SI: "yaw_deg" -> ("yaw", pi / 180)."""
    from ..choices import DOFS
    from .workspace import dof_index

    name, scale = token.strip(), 1.0
    if name.endswith("_deg"):
        name, scale = name[:-4], math.pi / 180
        if name not in DOFS[3:]:
            raise UnknownOptionError("angular degree of freedom", token, [d + "_deg" for d in DOFS[3:]])
    dof_index(name)
    return name, scale


def _numbers(text: str, what: str) -> list[float]:
    try:
        vals = [float(v) for v in text.split(":")]
    except ValueError:
        raise ParameterError(what, f"expected numbers separated by ':', got {text!r}") from None
    if not all(math.isfinite(v) for v in vals):
        raise ParameterError(what, f"values must be finite, got {text!r}")
    return vals


def parse_grid(spec: str) -> GridSlice:
    """``"x=-0.6:0.6:41,y=...,z=0.1"`` -> :class:`GridSlice` (SI units)."""
    axes, fixed = {}, {}
    for item in filter(None, (s.strip() for s in spec.split(","))):
        if "=" not in item:
            raise ParameterError("grid", f"item {item!r} of {spec!r} is not DOF=MIN:MAX:POINTS or DOF=VALUE")
        key, text = item.split("=", 1)
        name, scale = _dof(key)
        if name in axes or name in fixed:
            raise ParameterError("grid", f"{name} appears twice in {spec!r}")
        vals = _numbers(text, f"grid {key}")
        if len(vals) == 1:
            fixed[name] = vals[0] * scale
        elif len(vals) == 3:
            n = vals[2]
            if n != int(n) or n < 2 or n > MAX_GRID_POINTS:
                raise ParameterError(f"grid {key}", f"needs an integer number of points in [2, {MAX_GRID_POINTS}], "
                                                    f"got {text.split(':')[2]!r}")
            axes[name] = (vals[0] * scale, vals[1] * scale, int(n))
        else:
            raise ParameterError(f"grid {key}", f"expected MIN:MAX:POINTS or a single value, got {text!r}")
    if not axes:
        raise ParameterError("grid", f"{spec!r} has no DOF=MIN:MAX:POINTS axis")
    if len(axes) > 2:
        raise ParameterError("grid", f"{spec!r} has {len(axes)} axes; a slice has 1 or 2 (use --random for more)")
    return GridSlice(axes, fixed)


def parse_range(spec: str) -> tuple[str, tuple[float, float]]:
    """``"yaw_deg=-30:30"`` -> ("yaw", (min, max)) in SI."""
    if "=" not in spec:
        raise ParameterError("range", f"{spec!r} is not DOF=MIN:MAX")
    key, text = spec.split("=", 1)
    name, scale = _dof(key)
    vals = _numbers(text, f"range {key}")
    if len(vals) != 2:
        raise ParameterError(f"range {key}", f"expected MIN:MAX, got {text!r}")
    return name, (vals[0] * scale, vals[1] * scale)


def pose_sets(grids=None, n_random: int | None = None, ranges=None, seed: int = 0) -> list:
    """The pose sets of a report, with ``hexkit condition``'s defaults.

    Args:
        grids: Grid specs or :class:`GridSlice` objects. n_random: Random poses (None: none, or
            :data:`DEFAULT_RANDOM` when there are no grids or ``ranges`` are given).
        ranges: Range specs or a {DOF: (min, max)} dict for the random set (default
            :data:`DEFAULT_RANGES`). seed: Of the random set.

    Raises:
        ParameterError: a bad spec, or more poses in all than :data:`hexkit.validate.MAX_POSES`.
    """
    from ..validate import MAX_POSES, integer

    slices = [g if isinstance(g, GridSlice) else parse_grid(g) for g in (grids or [])]
    if isinstance(ranges, dict):
        given = dict(ranges)
    else:
        given = dict(parse_range(r) for r in (ranges or []))
    if not slices and n_random is None:
        slices = [parse_grid(g) for g in DEFAULT_GRIDS]
        n_random = DEFAULT_RANDOM
    if given and n_random is None:
        n_random = DEFAULT_RANDOM
    if n_random is not None:
        integer(n_random, "--random", minimum=1, maximum=MAX_POSES)
    total = sum(s.n_poses for s in slices) + (n_random or 0)
    if total > MAX_POSES:
        raise ParameterError("--grid" if grids else "--random", f"{total:.3g} poses in all; the limit is "
                             f"{MAX_POSES:.0e} (about {0.4e-9 * MAX_POSES:.1f} GB); use coarser grids or fewer poses")
    sets: list = list(slices)
    if n_random:
        sets.append(RandomSet(int(n_random), given or dict(parse_range(r) for r in DEFAULT_RANGES), seed))
    return sets


def dof_label(dof: str) -> str:
    """Axis label of a DOF in the units figures show: "x [m]", "yaw [deg]"."""
    return f"{dof} [m]" if dof in _LINEAR else f"{dof} [deg]"


def dof_display(dof: str, value):
    """A DOF value in the units figures and tables show ([m], or [deg] for angles)."""
    import numpy as np

    return value if dof in _LINEAR else np.degrees(value)
