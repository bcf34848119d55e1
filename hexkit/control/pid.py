"""PID in leg space, the industry default: F = F_ff + Kp e + Ki int(e) + Kd e_dot per leg.

Gains by pole placement on one leg seen as a mass m_eff = 1 / mean(diag G) at neutral:
m s^3 + Kd s^2 + Kp s + Ki = m (s + w)^3, i.e. Kd = 3 m w, Kp = 3 m w^2, Ki = m w^3. The leg
coupling (off-diagonal G) and the pose dependence are what PID ignores. Optional feed-forward
F_ff of the static forces holding the platform at the reference pose (nominal model).
"""

from __future__ import annotations

import math

import numpy as np

from .._kernel.layout import MASS_PROPERTIES, PID_STATE, ControllerKind, ControllerParams
from ..errors import SingularPoseError
from ..model.dynamics import ReducedDynamics
from ..model.effectiveness import effectiveness_pinocchio
from ..model.kinematics import Pose, Twist
from ..model.loader import HexapodModel
from .protocol import PidGains  # defined with the other gains, where it imports light

__all__ = ["PidController"]


class PidController:
    """Decentralised leg-space PID."""

    def __init__(self, hexapod: HexapodModel, gains: PidGains = PidGains(), mass_scale: float = 1.0):
        self.hexapod, self.gains = hexapod, gains
        self.name = f"PID ({gains.bandwidth_hz:g} Hz{', gravity ff' if gains.gravity_feedforward else ''})"
        nominal = hexapod.with_platform_scale(mass_scale) if mass_scale != 1.0 else hexapod
        self._plant = ReducedDynamics(nominal)  # compiled, same physics as ConstrainedDynamics
        g = hexapod.geometry
        G0 = effectiveness_pinocchio(self._plant, Pose(g.neutral_position, g.neutral_rotation))
        m = 1.0 / float(np.mean(np.diag(G0)))
        w = 2 * math.pi * gains.bandwidth_hz
        self.kp, self.ki, self.kd = 3 * m * w * w, m * w**3, 3 * m * w
        self._integral = np.zeros(6)
        self._last_t = None
        self.last_G = None

    def reset(self, forces: np.ndarray) -> None:
        self._integral = np.zeros(6)
        self._last_t = None

    def step(self, measurement, reference) -> np.ndarray:
        e = reference.L - measurement.L
        if self._last_t is not None:
            self._integral += e * (measurement.t - self._last_t)
        self._last_t = measurement.t
        F = self.kp * e + self.ki * self._integral + self.kd * (reference.Ld - measurement.Ld)
        if self.gains.gravity_feedforward:
            acc = self._plant.accelerations(reference.pose, Twist.zero(), np.zeros(6))
            try:
                F = F + np.linalg.solve(self._plant.effectiveness(), -acc.leg)
            except np.linalg.LinAlgError:
                raise SingularPoseError(f"G is singular at the reference pose, t = {measurement.t:.4f} s") from None
        return F

    # -- the compiled loop's interface (hexkit._kernel.layout)
    @property
    def kernel_kind(self) -> ControllerKind | None:
        """:attr:`~hexkit._kernel.layout.ControllerKind.PID` for this class; None for a subclass,
        which may change ``step`` (the compiled loop would not run the change)."""
        return ControllerKind.PID if type(self) is PidController else None

    filter = None
    """No filter."""

    def kernel_params(self, plant) -> ControllerParams:
        """Configuration and nominal model (for the feed-forward) for the compiled loop
        (``plant``, the simulation's, is not used)."""
        config = {"pid_ff": self.gains.gravity_feedforward, "kp": self.kp, "kd": self.kd, "ki": self.ki}
        return ControllerParams(config, self._plant, np.zeros((6, 6)), np.zeros(MASS_PROPERTIES.size))

    def kernel_state(self) -> dict:
        """The state (:data:`hexkit._kernel.layout.PID_STATE`), keyed by
        :class:`hexkit._kernel.layout.ControllerArrays` fields."""
        has_last = self._last_t is not None
        pid = PID_STATE.pack({"integral": self._integral, "last_t": self._last_t if has_last else 0.0,
                              "has_last": 1.0 if has_last else 0.0}, float)
        return {"pid": pid}

    def load_kernel_state(self, arrays) -> None:
        """Take the state back from the compiled loop's :class:`hexkit._kernel.layout.ControllerArrays`."""
        pid = PID_STATE.read(arrays.pid)
        self._integral = pid["integral"].copy()
        self._last_t = float(pid["last_t"][0]) if pid["has_last"][0] else None
