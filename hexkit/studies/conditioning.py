"""The workspace report behind ``hexkit condition``: cond(G) and the INDI margins over pose sets.

:func:`condition_report` evaluates the pose sets (:mod:`hexkit.studies.pose_sets`) through the batched
maps (:func:`hexkit.studies.workspace.conditioning_map`, :func:`hexkit.studies.margins.margin_map` for every
G_n of :data:`hexkit.studies.margins.NOMINALS`) and returns one frozen :class:`ConditionReport`: its
JSON (:meth:`~ConditionReport.to_json`, the contract of DESIGN.md section 5 plus the margin
fields); its tables are :func:`hexkit.report.tables.condition_text`, its CSV, one row per pose,
:func:`hexkit.report.outputs.write_condition_csv` and its figure
:func:`hexkit.report.figures.plot_condition`.

CSV columns (unreachable poses are kept: ``reachable`` 0 and the metrics NaN):
``set`` (the pose set's name); ``x_m`` ... ``yaw_rad``, the offset from neutral; ``reachable``
(every leg within its stroke); ``cond`` = cond(G) of the full model (platform and legs) [-];
``sigma_min_per_kg``, ``sigma_max_per_kg``, its extreme singular values [1/kg];
``cond_platform`` = cond(G_s), the platform-only G of Eq. 24; for the report's G_n:
``rho_true`` / ``rho_sync``, the spectral radius of the incremental force recursion (Eq. 23)
with the ideal acceleration and F_0 = F_k-1 / with the second-difference acceleration and the
synchronised F_0 (below 1: converges); ``rho_loop_*``, the same for the frozen-pose loop with
the outer PD loop; ``k_lower_loop_*`` / ``k_upper_loop_*``, the platform-mass scales k
(nominal / true) between which that loop converges at the pose.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .._version import __version__
from ..control.nominal import NominalG
from ..control.protocol import LoopGains
from ..errors import UnknownOptionError
from ..model.loader import load
from ..validate import limited
from .margins import NOMINALS, SCHEMES, MarginMap, margin_map, stable_lambda_interval
from .pose_sets import pose_sets
from .workspace import Workspace, WorkspaceError, conditioning_map, reach_limits, sample_workspace

__all__ = ["ConditionReport", "K_KEYS", "PoseSetResult", "condition_report"]

K_KEYS = ("true", "loop_true", "sync", "loop_sync")
"""Margins with a stable k interval: inner recursion ("true", "sync") and loop ("loop_*")."""
_CHUNK = 4096  # poses per batched evaluation (bounds the memory of the 6 x 6 stacks)


def _nan(n: int, *shape: int) -> np.ndarray:
    return np.full((n, *shape), np.nan)


def _stats(x: np.ndarray) -> tuple[float, float, float]:
    """(min, median, max) over the finite values (NaN when there are none)."""
    x = x[np.isfinite(x)]
    if x.size == 0:
        return (math.nan,) * 3
    return float(x.min()), float(np.median(x)), float(x.max())


@dataclass(frozen=True)
class PoseSetResult:
    """One pose set and its maps; arrays have one row per pose, NaN where unreachable.

    Attributes:
        name: The set's name. workspace: Its poses (:class:`hexkit.studies.workspace.Workspace`).
        source: The :class:`~hexkit.studies.pose_sets.GridSlice` or :class:`~hexkit.studies.pose_sets.RandomSet`
            it came from (None for the neutral pose and the union).
        cond, cond_platform: cond(G), cond(G_s), (N,). singular_values,
            singular_values_platform: descending, (N, 6) [1/kg].
        margins: G_n name -> :class:`hexkit.studies.margins.MarginMap` (one row per pose).
    """

    name: str
    workspace: object
    source: object
    cond: np.ndarray
    cond_platform: np.ndarray
    singular_values: np.ndarray
    singular_values_platform: np.ndarray
    margins: dict

    @property
    def is_grid(self) -> bool:
        return bool(getattr(self.source, "axes", None))

    @classmethod
    def union(cls, name: str, parts: list["PoseSetResult"]) -> "PoseSetResult":
        ws = Workspace(*(np.concatenate([getattr(p.workspace, f) for p in parts]) for f in ("offsets", "reachable", "lengths")))
        arrays = (np.concatenate([getattr(p, f) for p in parts])
                  for f in ("cond", "cond_platform", "singular_values", "singular_values_platform"))
        margins = {n: MarginMap.concatenate([p.margins[n] for p in parts]) for n in parts[0].margins}
        return cls(name, ws, None, *arrays, margins)

    def summary(self, nominal: str) -> dict:
        """The JSON of the set: counts, cond statistics and where its extremes are, the
        margins of G_n ``nominal``, and a grid's axes."""
        ws, c = self.workspace, self.cond
        i_min, i_max = int(np.nanargmin(c)), int(np.nanargmax(c))
        lo, med, hi = _stats(c)
        out = {"name": self.name, "n_poses": int(len(ws.reachable)), "n_reachable": int(ws.reachable.sum()),
               "n_unreachable": int((~ws.reachable).sum()), "cond_min": lo, "cond_median": med, "cond_max": hi,
               "cond_min_offset": [float(x) for x in ws.offsets[i_min]],
               "cond_max_offset": [float(x) for x in ws.offsets[i_max]]}
        out.update(zip(("cond_platform_min", "cond_platform_median", "cond_platform_max"), _stats(self.cond_platform)))
        out["sigma_min_min"] = float(np.nanmin(self.singular_values[:, -1]))
        out["sigma_max_max"] = float(np.nanmax(self.singular_values[:, 0]))
        out.update(self.margins[nominal].summary())
        if self.is_grid:
            out.update(axes={d: list(r) for d, r in self.source.axes.items()}, fixed=dict(self.source.fixed),
                       shape=list(ws.shape))
        return out


def evaluate_set(hexapod, name: str, workspace, source, nominals, mass_scale: float, gains, dt: float,
                 progress: Callable[[int], None] | None = None) -> PoseSetResult:
    """The maps of one pose set: reachable poses in chunks through the batched library maps.

    Raises:
        WorkspaceError: no pose of the set is reachable.
    """
    ok = np.flatnonzero(workspace.reachable)
    n = len(workspace.offsets)
    if ok.size == 0:
        raise WorkspaceError(n, f"poses of {name}")
    cond, cond_p, sv, sv_p = _nan(n), _nan(n), _nan(n, 6), _nan(n, 6)
    chunks = {g: [] for g in nominals}
    if progress:
        progress(n - ok.size)
    for a in range(0, ok.size, _CHUNK):
        idx = ok[a:a + _CHUNK]
        sub = Workspace(workspace.offsets[idx], np.ones(idx.size, bool), workspace.lengths[idx])
        cm = conditioning_map(hexapod, sub)
        cond[idx], cond_p[idx], sv[idx], sv_p[idx] = cm.cond, cm.cond_platform, cm.singular_values, cm.singular_values_platform
        for g, parts in chunks.items():
            parts.append(margin_map(hexapod, sub, NominalG.parse(g, mass_scale), gains, dt))
        if progress:
            progress(idx.size)
    margins = {g: MarginMap.concatenate(parts).scatter(ok, n) for g, parts in chunks.items()}
    return PoseSetResult(name, workspace, source, cond, cond_p, sv, sv_p, margins)


@dataclass(frozen=True)
class ConditionReport:
    """cond(G) and the INDI margins of the SRS hexapod over pose sets (module docstring).

    Attributes:
        neutral: The neutral pose as a one-pose set. sets: The pose sets, in order.
        reach: DOF -> (min, max) reachable from neutral along that DOF alone [m, rad].
        nominal: G_n of the headline margins and the maps. mass_scale: k of the margins [-].
        scheme: Margin shown in the maps ("sync" or "true"). gains, dt: Outer loop and sample
            time [s] of the loop margins. parameters: The inputs, JSON-ready.
        verification: A :class:`hexkit.studies.margins.MarginVerification`, or None.
        wall_time_s: Time taken [s].
    """

    neutral: PoseSetResult
    sets: tuple
    reach: dict
    nominal: str
    mass_scale: float
    scheme: str
    gains: object
    dt: float
    parameters: dict = field(default_factory=dict)
    verification: object = None
    wall_time_s: float = 0.0

    @property
    def union(self) -> PoseSetResult:
        """All sets as one (the report's "workspace"; the neutral pose is not in it)."""
        return PoseSetResult.union("all", list(self.sets))

    def to_json(self) -> dict:
        """The report as JSON (DESIGN.md section 5 keys first; non-finite numbers become null
        when written by :func:`hexkit.io.write_json`)."""
        nv, m0 = self.neutral, self.neutral.margins[self.nominal]
        union = self.union
        workspace = union.summary(self.nominal)
        workspace.pop("name")
        out = {
            "robot": "srs",
            "neutral": {"cond": float(nv.cond[0]), "sigma_min": float(nv.singular_values[0, -1]),
                        "sigma_max": float(nv.singular_values[0, 0]),
                        "singular_values_per_kg": [float(x) for x in nv.singular_values[0]],
                        "cond_platform": float(nv.cond_platform[0]),
                        "rho_true": float(m0.rho["true"][0]), "rho_sync": float(m0.rho["sync"][0])},
            "workspace": workspace,
            "sets": [s.summary(self.nominal) for s in self.sets],
            "reach_m_rad": {d: [float(a), float(b)] for d, (a, b) in self.reach.items()},
            "margin": {
                "nominal": self.nominal, "mass_scale": self.mass_scale, "map_scheme": self.scheme, "dt_s": self.dt,
                "outer_loop": {"bandwidth_hz": self.gains.bandwidth_hz, "damping": self.gains.damping},
                "stable_lambda": {k: list(stable_lambda_interval(k.removeprefix("loop_"),
                                                                 self.gains if k.startswith("loop_") else None, self.dt))
                                  for k in ("true", "sync", "loop_true", "loop_sync")},
                "nominals": {g: {"neutral": nv.margins[g].at(0), "workspace": union.margins[g].summary()}
                             for g in NOMINALS},
            },
        }
        if self.verification is not None:
            out["verification"] = self.verification.to_json()
        out.update(wall_time_s=self.wall_time_s, hexkit_version=__version__, parameters=self.parameters)
        return out


def condition_report(hexapod=None, sets=None, nominal: str = "setpoint-platform", mass_scale: float = 1.0,
                     scheme: str = "sync", progress: Callable[[int], None] | None = None) -> ConditionReport:
    """Evaluate cond(G) and the INDI margins of all four G_n over pose sets.

    Args:
        hexapod: The model (default :func:`hexkit.load`). sets: :class:`~hexkit.studies.pose_sets.GridSlice`
            / :class:`~hexkit.studies.pose_sets.RandomSet` objects (default :func:`hexkit.studies.pose_sets.pose_sets`).
        nominal: G_n of the headline margins, one of :data:`hexkit.studies.margins.NOMINALS`.
        mass_scale: k, nominal / true platform mass [-]. scheme: "sync" or "true", for the maps.
        progress: Called with the number of poses done since the last call.

    Raises:
        UnknownOptionError: an unknown nominal or scheme. WorkspaceError: a set with no
        reachable pose. ParameterError: a bad mass scale.
    """
    if nominal not in NOMINALS:
        raise UnknownOptionError("nominal G_n", nominal, NOMINALS)
    if scheme not in SCHEMES:
        raise UnknownOptionError("scheme", scheme, SCHEMES)
    mass_scale = limited(mass_scale, "--mass-scale", "mass_scale")
    start = time.perf_counter()
    hexapod = hexapod or load()
    sets = list(pose_sets() if sets is None else sets)
    gains, dt = LoopGains(), 1e-3  # the scenarios' outer loop and rate
    args = (NOMINALS, mass_scale, gains, dt, progress)
    neutral = evaluate_set(hexapod, "neutral", sample_workspace(hexapod, np.zeros((1, 6))), None, *args)
    results = tuple(evaluate_set(hexapod, s.name, s.sample(hexapod), s, *args) for s in sets)
    parameters = {"sets": [{"grid": {"axes": {d: list(r) for d, r in s.axes.items()}, "fixed": dict(s.fixed)}}
                           if hasattr(s, "axes") else {"random": {"n": s.n, "seed": s.seed,
                                                                  "ranges": {d: list(r) for d, r in s.ranges.items()}}}
                           for s in sets],
                  "nominal": nominal, "mass_scale": mass_scale, "scheme": scheme, "dt_s": dt,
                  "outer_loop": {"bandwidth_hz": gains.bandwidth_hz, "damping": gains.damping},
                  "urdf": str(hexapod.urdf_path)}
    return ConditionReport(neutral, results, reach_limits(hexapod), nominal, mass_scale, scheme, gains, dt,
                           parameters, wall_time_s=time.perf_counter() - start)
