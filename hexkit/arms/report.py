"""A serial robot's INDI effectiveness against the hexapod's (``hexkit condition --robot NAME``).

:func:`robot_report` evaluates G = M^-1 of an example-robot-data arm at random configurations
(:func:`hexkit.arms.serial_conditioning`) and cond(G) of the SRS hexapod over its
default random poses, and returns one frozen :class:`RobotReport` with its table, JSON and CSV
(one row per configuration: ``q0`` ... joint values [rad or m], ``cond``, ``sigma_min``,
``sigma_max`` of G, ``rho_true`` / ``rho_sync`` of the constant G_n = M(q_0)^-1); the figure is
:func:`hexkit.report.figures.plot_robot_condition`.
"""

from __future__ import annotations

import csv
import time
from dataclasses import dataclass, field

import numpy as np

from .._version import __version__
from ..io import atomic_write
from ..model.loader import load
from ..studies.pose_sets import DEFAULT_RANGES, parse_range
from ..studies.workspace import conditioning_map, random_offsets, sample_workspace
from . import ROBOTS, serial_conditioning

__all__ = ["RobotReport", "robot_report"]

HEXAPOD_POSES = 2000  # random hexapod poses the arm is compared with


def _stats(x) -> tuple[float, float, float]:
    x = np.asarray(x)[np.isfinite(x)]
    return float(x.min()), float(np.median(x)), float(x.max())


@dataclass(frozen=True)
class RobotReport:
    """Attributes:
        map: The arm's :class:`hexkit.arms.SerialMap`. description: The robot's.
        seed: Of the random configurations. hexapod_cond: cond(G) of the hexapod at the random
            poses (NaN where unreachable). hexapod_cond_neutral: At neutral.
        parameters: The inputs, JSON-ready. wall_time_s: Time taken [s].
    """

    map: object
    description: str
    seed: int
    hexapod_cond: np.ndarray
    hexapod_cond_neutral: float
    parameters: dict = field(default_factory=dict)
    wall_time_s: float = 0.0

    def to_json(self) -> dict:
        m = self.map
        lo, med, hi = _stats(m.cond)
        ref_sv = m.reference_singular_values
        rho_t, rho_s = m.rho["true"], m.rho["sync"]
        return {
            "robot": m.name, "description": self.description, "nv": m.nv,
            "neutral": {"cond": float(ref_sv[0] / ref_sv[-1]), "sigma_min": float(ref_sv[-1]),
                        "sigma_max": float(ref_sv[0]), "configuration": [float(x) for x in m.reference]},
            "workspace": {"n_poses": int(len(m.cond)), "seed": self.seed, "cond_min": lo, "cond_median": med,
                          "cond_max": hi, "cond_min_configuration": [float(x) for x in m.angles[int(np.argmin(m.cond))]],
                          "cond_max_configuration": [float(x) for x in m.angles[int(np.argmax(m.cond))]],
                          "rho_true_median": float(np.median(rho_t)), "rho_true_max": float(rho_t.max()),
                          "rho_sync_median": float(np.median(rho_s)), "rho_sync_max": float(rho_s.max()),
                          "fraction_rho_true_below_1": float(np.mean(rho_t < 1)),
                          "fraction_rho_sync_below_1": float(np.mean(rho_s < 1))},
            "hexapod": {"cond_neutral": self.hexapod_cond_neutral,
                        **dict(zip(("cond_min", "cond_median", "cond_max"), _stats(self.hexapod_cond)))},
            "wall_time_s": self.wall_time_s, "hexkit_version": __version__, "parameters": self.parameters,
        }

    def format_text(self) -> str:
        j = self.to_json()
        m, w, h, n = self.map, j["workspace"], j["hexapod"], j["neutral"]
        head = (f"{'robot':<16}{'nv':>4}{'cond@q0':>11}{'cond min':>11}{'median':>11}{'max':>11}"
                f"{'rho_true med':>14}{'rho<1 [%]':>11}")
        return "\n".join([
            f"{m.name}: {self.description}; G = M^-1 (joint space), {w['n_poses']} random configurations "
            f"(seed {self.seed})",
            "constant G_n = M(q_0)^-1 at q_0 = middle of the joint ranges; rho = rho(I - G G_n^-1) [-]",
            head, "-" * len(head),
            f"{m.name:<16}{m.nv:>4}{n['cond']:>11.2f}{w['cond_min']:>11.2f}{w['cond_median']:>11.2f}"
            f"{w['cond_max']:>11.2f}{w['rho_true_median']:>14.3f}{100 * w['fraction_rho_true_below_1']:>11.1f}",
            f"{'srs (hexapod)':<16}{6:>4}{h['cond_neutral']:>11.2f}{h['cond_min']:>11.2f}{h['cond_median']:>11.2f}"
            f"{h['cond_max']:>11.2f}{'(see hexkit condition)':>25}"])

    def write_csv(self, path) -> None:
        m = self.map
        with atomic_write(path, "w", newline="") as fh:
            wr = csv.writer(fh)
            wr.writerow([f"q{i}" for i in range(m.nv)] + ["cond", "sigma_min", "sigma_max", "rho_true", "rho_sync"])
            for i in range(len(m.cond)):
                wr.writerow([f"{x:.9g}" for x in m.angles[i]] + [f"{x:.9g}" for x in (
                    m.cond[i], m.singular_values[i, -1], m.singular_values[i, 0], m.rho["true"][i], m.rho["sync"][i])])


def robot_report(name: str, n: int = 1000, seed: int = 0, hexapod=None) -> RobotReport:
    """The arm ``name`` (a key of :data:`hexkit.arms.ROBOTS`) at ``n`` random
    configurations, with the hexapod for comparison.

    Raises:
        UnknownOptionError: an unknown robot. ParameterError: a bad ``n`` or ``seed``.
    """
    start = time.perf_counter()
    m = serial_conditioning(name, n, seed)
    hexapod = hexapod or load()
    ranges = dict(parse_range(r) for r in DEFAULT_RANGES)
    hx = conditioning_map(hexapod, sample_workspace(hexapod, random_offsets(HEXAPOD_POSES, ranges, seed)))
    hx0 = conditioning_map(hexapod, sample_workspace(hexapod, np.zeros((1, 6))))
    parameters = {"robot": name, "n": int(n), "seed": int(seed), "hexapod_poses": HEXAPOD_POSES,
                  "hexapod_ranges": {d: list(r) for d, r in ranges.items()}}
    return RobotReport(m, ROBOTS[name][2], seed, hx.cond, float(hx0.cond[0]), parameters,
                       time.perf_counter() - start)
