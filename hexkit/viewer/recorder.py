""":class:`RunRecorder`: the last seconds of a live run in fixed-size ring buffers, turned into a
:class:`hexkit.sim.results.SimResult` (the rows of ``hexkit simulate --out``: state at t_k, force
held over [t_k, t_k+1)) so that a live run can be saved and replayed.

The buffers are allocated and touched once (so recording never grows the process); a reset
empties them.
"""

from __future__ import annotations

import numpy as np

from ..model.dynamics import state_to_pose_twist
from ..motion.trajectories import platform_reference
from ..sim.results import LOG_SHAPES, SimResult
from ..sim.simulation import Sample

__all__ = ["RunRecorder", "sample_of"]

_SHAPES = {"t": (), **LOG_SHAPES}  # the rows of a run (hexkit.sim.results)


class RunRecorder:
    """Ring buffers of the last ``capacity`` samples.

    Args:
        capacity: Rows kept (the newest).
    """

    def __init__(self, capacity: int):
        self.capacity = int(capacity)
        self._a = {k: np.full((self.capacity,) + s, np.nan) for k, s in _SHAPES.items()}
        self.n = 0

    def clear(self) -> None:
        self.n = 0

    def add(self, sample, x: np.ndarray) -> None:
        """Record a :class:`hexkit.sim.simulation.Sample` and the plant state x (13,) it was taken at."""
        i, a = self.n % self.capacity, self._a
        a["t"][i], a["L"][i], a["Ldot"][i], a["L_ref"][i], a["Ldot_ref"][i] = (
            sample.t, sample.L, sample.Ld, sample.L_ref, sample.Ld_ref)
        a["F"][i] = sample.F
        a["F_cmd"][i] = sample.F if sample.F_cmd is None else sample.F_cmd
        a["platform_position"][i] = x[:3]
        a["platform_quat_xyzw"][i] = x[3:7] / np.linalg.norm(x[3:7])
        a["platform_velocity"][i], a["platform_omega"][i] = x[7:10], x[10:13]
        a["closure_residual"][i] = sample.residual
        self.n += 1

    def add_rows(self, run: SimResult) -> None:
        """Record every row of a run (a chunk the compiled loop ran; rows as :meth:`add`'s)."""
        m = run.steps
        i = (self.n + np.arange(m)) % self.capacity
        a = self._a
        for key in _SHAPES.keys() - {"F_cmd"}:
            a[key][i] = getattr(run, key)
        a["F_cmd"][i] = run.F if run.F_cmd is None else run.F_cmd
        self.n += m

    def result(self, scenario: str, dt: float, meta: dict, diverged: bool = False, message: str = "",
               with_commands: bool = False) -> SimResult:
        """The recorded rows, oldest first, as a SimResult (``F_cmd`` only ``with_commands``)."""
        n = min(self.n, self.capacity)
        idx = np.arange(n) if self.n <= self.capacity else (np.arange(n) + self.n) % self.capacity
        rows = {k: v[idx].copy() for k, v in self._a.items()}
        F_cmd = rows.pop("F_cmd")
        return SimResult(scenario, dt, **rows, diverged=diverged, message=message, meta=meta,
                         F_cmd=F_cmd if with_commands else None)


def sample_of(run: SimResult, j: int, hexapod, trajectory) -> Sample:
    """Row ``j`` of a run as the :class:`hexkit.sim.simulation.Sample` a step returns (pose and
    twist from the logged state, the reference pose from ``trajectory``)."""
    x = np.concatenate([run.platform_position[j], run.platform_quat_xyzw[j], run.platform_velocity[j],
                        run.platform_omega[j]])
    pose, twist = state_to_pose_twist(x)
    ref_pose = platform_reference(hexapod, trajectory, float(run.t[j]))[0]
    F_cmd = None if run.F_cmd is None else run.F_cmd[j]
    return Sample(float(run.t[j]), run.L[j], run.Ldot[j], run.L_ref[j], run.Ldot_ref[j], run.F[j], pose, twist,
                  ref_pose, float(run.closure_residual[j]), F_cmd)

