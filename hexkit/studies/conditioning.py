"""The workspace report behind ``hexkit condition``: cond(G) and the INDI margins over pose sets.

:func:`condition_report` evaluates the pose sets (:mod:`hexkit.studies.pose_sets`) through the batched
maps (:func:`hexkit.studies.workspace.conditioning_map`, :func:`hexkit.studies.margins.margin_map` for every
G_n of :data:`hexkit.studies.margins.NOMINALS`) and returns one frozen :class:`ConditionReport`: its
tables (:meth:`~ConditionReport.format_text`), its JSON (:meth:`~ConditionReport.to_json`, the
contract of DESIGN.md section 5 plus the margin fields) and its CSV, one row per pose
(:meth:`~ConditionReport.write_csv`); the figure is :func:`hexkit.report.figures.plot_condition`.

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

import csv
import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .._version import __version__
from ..choices import DOFS
from ..control.nominal import NominalG
from ..control.protocol import LoopGains
from ..errors import UnknownOptionError
from ..io import atomic_write
from ..model.loader import load
from ..validate import limited
from .margins import NOMINALS, SCHEMES, margin_map, stable_lambda_interval
from .pose_sets import pose_sets
from .workspace import UNITS, Workspace, WorkspaceError, conditioning_map, reach_limits, sample_workspace

__all__ = ["ConditionReport", "K_KEYS", "Margins", "PoseSetResult", "condition_report"]

K_KEYS = ("true", "loop_true", "sync", "loop_sync")
"""Margins with a stable k interval: inner recursion ("true", "sync") and loop ("loop_*")."""
_SCHEMES = ("true", "sync")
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
class Margins:
    """INDI margins of one G_n over a pose set; arrays of shape (N,), NaN where unreachable.

    Attributes:
        rho, rho_loop: scheme ("true", "sync") -> inner-recursion / frozen-pose-loop spectral radius [-].
        k_lower, k_upper: key of :data:`K_KEYS` -> the stable interval of the mass scale k [-].
    """

    rho: dict
    rho_loop: dict
    k_lower: dict
    k_upper: dict

    @classmethod
    def empty(cls, n: int) -> "Margins":
        return cls({s: _nan(n) for s in _SCHEMES}, {s: _nan(n) for s in _SCHEMES},
                   {k: _nan(n) for k in K_KEYS}, {k: _nan(n) for k in K_KEYS})

    def fill(self, idx: np.ndarray, mm) -> None:
        """Write a :class:`hexkit.studies.margins.MarginMap` of the poses ``idx`` into the arrays."""
        for s in _SCHEMES:
            self.rho[s][idx], self.rho_loop[s][idx] = mm.rho[s], mm.rho_loop[s]
        for k in K_KEYS:
            self.k_lower[k][idx], self.k_upper[k][idx] = mm.k_bounds[k]

    @classmethod
    def concatenate(cls, parts: list["Margins"]) -> "Margins":
        return cls(*({key: np.concatenate([getattr(p, name)[key] for p in parts]) for key in getattr(parts[0], name)}
                     for name in ("rho", "rho_loop", "k_lower", "k_upper")))

    def at(self, i: int) -> dict:
        """The four spectral radii at pose ``i`` (JSON keys ``rho_true`` ... ``rho_loop_sync``)."""
        return {**{f"rho_{s}": float(self.rho[s][i]) for s in _SCHEMES},
                **{f"rho_loop_{s}": float(self.rho_loop[s][i]) for s in _SCHEMES}}

    def summary(self) -> dict:
        """Median and max of each radius; the k interval stable at every pose (max of the lower
        ends, min of the upper ends)."""
        out = {}
        for s in _SCHEMES:
            for kind, values in (("rho", self.rho[s]), ("rho_loop", self.rho_loop[s])):
                _, out[f"{kind}_{s}_median"], out[f"{kind}_{s}_max"] = _stats(values)
            for k in (s, f"loop_{s}"):
                out[f"k_lower_{k}"] = float(np.nanmax(self.k_lower[k]))
                out[f"k_upper_{k}"] = float(np.nanmin(self.k_upper[k]))
        return out


@dataclass(frozen=True)
class PoseSetResult:
    """One pose set and its maps; arrays have one row per pose, NaN where unreachable.

    Attributes:
        name: The set's name. workspace: Its poses (:class:`hexkit.studies.workspace.Workspace`).
        source: The :class:`~hexkit.studies.pose_sets.GridSlice` or :class:`~hexkit.studies.pose_sets.RandomSet`
            it came from (None for the neutral pose and the union).
        cond, cond_platform: cond(G), cond(G_s), (N,). singular_values,
            singular_values_platform: descending, (N, 6) [1/kg].
        margins: G_n name -> :class:`Margins`.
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
        margins = {n: Margins.concatenate([p.margins[n] for p in parts]) for n in parts[0].margins}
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
    margins = {g: Margins.empty(n) for g in nominals}
    if progress:
        progress(n - ok.size)
    for a in range(0, ok.size, _CHUNK):
        idx = ok[a:a + _CHUNK]
        sub = Workspace(workspace.offsets[idx], np.ones(idx.size, bool), workspace.lengths[idx])
        cm = conditioning_map(hexapod, sub)
        cond[idx], cond_p[idx], sv[idx], sv_p[idx] = cm.cond, cm.cond_platform, cm.singular_values, cm.singular_values_platform
        for g, m in margins.items():
            m.fill(idx, margin_map(hexapod, sub, NominalG.parse(g, mass_scale), gains, dt))
        if progress:
            progress(idx.size)
    return PoseSetResult(name, workspace, source, cond, cond_p, sv, sv_p, margins)


def _fmt_offset(off) -> str:
    parts = [f"{d}={x:+.3f} m" if i < 3 else f"{d}={math.degrees(x):+.1f} deg"
             for i, (d, x) in enumerate(zip(DOFS, off)) if x != 0]
    return ", ".join(parts) or "neutral"


def _fmt_k(lo: float, hi: float) -> str:
    if not math.isfinite(hi):
        return "none" if math.isnan(hi) else f"({lo:.4g}, inf)"
    return f"({lo:.4g}, {hi:.4g})"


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

    def format_text(self) -> str:
        """The tables ``hexkit condition`` prints (units in the headers)."""
        j = self.to_json()
        n, w = j["neutral"], j["workspace"]
        lines = ["SRS hexapod: G = H^T M^-1 H (platform + legs), G_s = platform only (Eq. 24)",
                 f"neutral pose: cond(G) = {n['cond']:.4f}, sigma(G) = [{n['sigma_min']:.4e}, {n['sigma_max']:.4e}] "
                 f"1/kg, cond(G_s) = {n['cond_platform']:.4f}"]
        cells = [f"{d} {lo:+.3f}..{hi:+.3f} m" if d in "xyz" else f"{d} {math.degrees(lo):+.1f}..{math.degrees(hi):+.1f} deg"
                 for d, (lo, hi) in j["reach_m_rad"].items()]
        lines += ["reachable along each DOF from neutral: " + ", ".join(cells), ""]
        head = (f"{'set':<34}{'poses':>7}{'reach.':>7}{'cond min':>10}{'median':>9}{'max':>9}{'cond_s med':>11}"
                f"{'rho_true max':>13}{'rho_sync max':>13}")
        lines += [head + "   [cond: -, rho: -]", "-" * len(head)]
        for s in j["sets"] + [dict(w, name="all")]:
            lines.append(f"{s['name']:<34}{s['n_poses']:>7}{s['n_reachable']:>7}{s['cond_min']:>10.3f}"
                         f"{s['cond_median']:>9.3f}{s['cond_max']:>9.3f}{s['cond_platform_median']:>11.3f}"
                         f"{s['rho_true_max']:>13.4f}{s['rho_sync_max']:>13.4f}")
        lines += [f"best  cond(G) {w['cond_min']:.3f} at {_fmt_offset(w['cond_min_offset'])}",
                  f"worst cond(G) {w['cond_max']:.3f} at {_fmt_offset(w['cond_max_offset'])}", "",
                  f"INDI margin at mass scale k = {self.mass_scale:g} (k: nominal / true platform mass). Schemes: "
                  "true = ideal acceleration, F_0 = F_k-1;",
                  "sync = second-difference acceleration, F_0 = (F_k-1 + F_k-2)/2. rho < 1 converges; 'inner' is the "
                  "force recursion alone (Eq. 23),",
                  "'loop' the frozen-pose loop with the outer PD loop. k ranges are the stable platform-mass scales over "
                  "all poses.",
                  "The simulate/paper scenarios use the sync scheme; paper-setpoint's G_n is setpoint-platform, so its "
                  "`--mass-scale` is predicted stable within 'k sync loop'."]
        head = (f"{'G_n':<19}{'rho_true@0':>11}{'rho_sync@0':>11}{'rho_true max':>13}{'rho_sync max':>13}"
                f"{'k true inner':>17}{'k true loop':>17}{'k sync inner':>17}{'k sync loop':>17}")
        lines += [head, "-" * len(head)]
        for g, m in j["margin"]["nominals"].items():
            a, b = m["neutral"], m["workspace"]
            mark = " *" if g == self.nominal else ""
            lines.append(f"{g + mark:<19}{a['rho_true']:>11.4f}{a['rho_sync']:>11.4f}{b['rho_true_max']:>13.4f}"
                         f"{b['rho_sync_max']:>13.4f}" + "".join(f"{_fmt_k(b[f'k_lower_{k}'], b[f'k_upper_{k}']):>17}"
                                                                 for k in K_KEYS))
        return "\n".join(lines)

    def write_csv(self, path) -> None:
        """One row per pose, the neutral pose first (columns in the module docstring), atomically."""
        keys = ("rho_true", "rho_sync", "rho_loop_true", "rho_loop_sync")
        bounds = ("k_lower_loop_true", "k_upper_loop_true", "k_lower_loop_sync", "k_upper_loop_sync")
        with atomic_write(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["set", *(f"{d}_{u}" for d, u in zip(DOFS, UNITS)), "reachable", "cond", "sigma_min_per_kg",
                        "sigma_max_per_kg", "cond_platform", *keys, *bounds])
            for s in (self.neutral, *self.sets):
                m = s.margins[self.nominal]
                series = [s.cond, s.singular_values[:, -1], s.singular_values[:, 0], s.cond_platform,
                          m.rho["true"], m.rho["sync"], m.rho_loop["true"], m.rho_loop["sync"],
                          m.k_lower["loop_true"], m.k_upper["loop_true"], m.k_lower["loop_sync"], m.k_upper["loop_sync"]]
                for i, off in enumerate(s.workspace.offsets):
                    w.writerow([s.name, *(f"{x:.9g}" for x in off), int(s.workspace.reachable[i]),
                                *(f"{float(x[i]):.9g}" for x in series)])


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
    import time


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
