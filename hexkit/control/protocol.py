"""The controller protocol, reference samples, and the controllers' gains in physical terms.

Light on purpose (numpy only): the scenario presets are built from these types, and
``hexkit scenarios`` lists them without loading Pinocchio or numba.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple, Protocol

import numpy as np

from ..devices.sensors import Measurement
from ..errors import UnknownOptionError
from ..validate import limited

if TYPE_CHECKING:  # annotations only; kinematics loads Pinocchio
    from ..model.kinematics import Pose

__all__ = ["Controller", "FEEDFORWARDS", "LoopGains", "PidGains", "ReferenceSample"]

FEEDFORWARDS = ("acceleration", "none", "printed")


class ReferenceSample(NamedTuple):
    """The reference at one control sample.

    Attributes:
        t: [s]. L, Ld, Ldd: leg length, rate, acceleration references (6,) [m, m/s, m/s^2].
        pose: Reference platform pose (the set-point of Eq. 24).
    """

    t: float
    L: np.ndarray
    Ld: np.ndarray
    Ldd: np.ndarray
    pose: Pose


class Controller(Protocol):
    """A leg-force controller: ``reset`` before a run, then ``step`` once per control sample.

    Attributes:
        name: One line naming the controller and its options (logged with every run).
        last_G: The G_n (6, 6) [1/kg] the last ``step`` inverted, or None (before the first
            step, or a controller without one, e.g. PID). Read by the viewer's condition
            readout; after a compiled :meth:`hexkit.sim.simulation.Simulation.run` it is the G_n of
            the run's last sample.
    """

    name: str
    last_G: np.ndarray | None

    def reset(self, forces: np.ndarray) -> None:
        """Start a run with the actuators holding ``forces`` (6,) [N]."""
        ...

    def step(self, measurement: Measurement, reference: ReferenceSample) -> np.ndarray:
        """Actuator force command (6,) [N], held until the next sample."""
        ...


@dataclass(frozen=True)
class LoopGains:
    """Linear outer loop of Eq. (17) for the double integrator L_ddot = nu, in physical terms.

    nu = ff + Kp (L_d - L) + Kd (L_dot_d - L_dot), with Kp = w^2, Kd = 2 zeta w,
    w = 2 pi ``bandwidth_hz``.

    The feed-forward term ``ff`` is a labelled choice (``feedforward``), because Eq. (17) as
    printed has L_dot_d [m/s] where a term in [m/s^2] belongs:

    - ``"acceleration"``: ff = L_ddot_d, the dimensionally consistent reading, which makes the
      tracking error of the linearised loop vanish for any reference (the ideal loop);
    - ``"none"``: ff = 0, a PD loop on the leg lengths alone (the error is then the reference
      acceleration filtered by the loop, of order L_ddot_d / Kp);
    - ``"printed"``: ff = L_dot_d taken literally, its number in [m/s] used as [m/s^2] (kept only
      to show what the typo would do; no physical meaning).

    Attributes:
        bandwidth_hz: Closed-loop natural frequency in [Hz].
        damping: Damping ratio zeta [-].
        feedforward: "acceleration", "none" or "printed".
    """

    bandwidth_hz: float = 8.0
    damping: float = 0.9
    feedforward: str = "acceleration"

    def __post_init__(self):
        for name in ("bandwidth_hz", "damping"):
            object.__setattr__(self, name, limited(getattr(self, name), name, name))
        if self.feedforward not in FEEDFORWARDS:
            raise UnknownOptionError("feed-forward", self.feedforward, FEEDFORWARDS)

    @property
    def kp(self) -> float:
        """[1/s^2]."""
        return (2 * math.pi * self.bandwidth_hz) ** 2

    @property
    def kd(self) -> float:
        """[1/s]."""
        return 2 * self.damping * 2 * math.pi * self.bandwidth_hz

    def virtual_control(self, measurement: Measurement, reference: ReferenceSample) -> np.ndarray:
        """nu of Eq. (17), (6,) [m/s^2]."""
        ff = self.feedforward
        if ff == "acceleration":
            return reference.Ldd + self.kp * (reference.L - measurement.L) + self.kd * (reference.Ld - measurement.Ld)
        e = self.kp * (reference.L - measurement.L) + self.kd * (reference.Ld - measurement.Ld)
        return e if ff == "none" else reference.Ld + e


@dataclass(frozen=True)
class PidGains:
    """Gains of :class:`hexkit.control.PidController`.

    Attributes:
        bandwidth_hz: Triple-pole frequency w / 2 pi in [Hz].
        gravity_feedforward: Add the static holding forces at the reference pose.
    """

    bandwidth_hz: float = 4.0
    gravity_feedforward: bool = True

    def __post_init__(self):
        object.__setattr__(self, "bandwidth_hz", limited(self.bandwidth_hz, "bandwidth_hz", "bandwidth_hz"))
