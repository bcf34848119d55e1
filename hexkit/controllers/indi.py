"""Incremental Nonlinear Dynamic Inversion in leg space (Eqs. 13-17, 20, 24).

F = F_0 + G_n^-1 (nu - L_ddot_0). G_n is the controller's nominal effectiveness matrix, from
the true state ("state"), the reference set-point (Eq. 24, "setpoint") or the neutral pose
("neutral"), with the full model (legs included, the nominal Pinocchio model) or the platform
only (the simplified M_s). ``mass_scale`` multiplies the nominal platform mass and inertia.

F_0 is the force that produced the measured acceleration L_ddot_0. With the second-difference
estimate of :mod:`hexkit.sensors` that is the mean of F_{k-1-d} and F_{k-2-d} (d: sensor delay);
with the true acceleration, F_{k-1}. ``synchronised=False`` uses F_{k-1} whatever the sensor (the
naive choice, kept to show why alignment matters). With G_n = G the loop then has the companion
eigenvalues of z^2 - mu (z + 1) / 2 (synchronised) or z - mu (naive) per eigenvalue mu of
I - G_n^-1 G; see :mod:`hexkit.analysis` for the margin.
"""

from __future__ import annotations

import numpy as np

from ..dynamics import ConstrainedDynamics
from ..effectiveness import effectiveness_pinocchio, effectiveness_platform_only
from ..errors import SingularPoseError, UnknownOptionError
from ..kinematics import Pose
from ..model import HexapodModel
from ..newton_euler import MassProperties
from ..sensors import SensorParams
from .base import LoopGains

__all__ = ["IndiController", "G_MODELS", "G_SOURCES"]

G_SOURCES = ("state", "setpoint", "neutral")
G_MODELS = ("full", "platform")


class IndiController:
    """INDI leg-force controller.

    Args:
        hexapod: The (true-geometry) model; its inertias are the nominal ones.
        gains: Outer loop, Eq. (17).
        g_source: Where G_n is evaluated: "state", "setpoint" or "neutral".
        g_model: "full" (legs included) or "platform" (platform only, simplified M_s).
        mass_scale: Nominal platform mass and inertia / true ones.
        sensor: The sensor the measured acceleration comes from (for the F_0 alignment).
        synchronised: Align F_0 with the acceleration estimate (default) or use F_{k-1}.
    """

    def __init__(self, hexapod: HexapodModel, gains: LoopGains = LoopGains(), g_source: str = "state",
                 g_model: str = "full", mass_scale: float = 1.0, sensor: SensorParams = SensorParams(),
                 synchronised: bool = True):
        if g_source not in G_SOURCES:
            raise UnknownOptionError("G source", g_source, G_SOURCES)
        if g_model not in G_MODELS:
            raise UnknownOptionError("G model", g_model, G_MODELS)
        self.hexapod, self.gains = hexapod, gains
        self.g_source, self.g_model, self.mass_scale = g_source, g_model, mass_scale
        self.name = f"INDI ({g_source} G, {g_model} model, mass x{mass_scale:g})"
        nominal = hexapod.with_platform_scale(mass_scale) if mass_scale != 1.0 else hexapod
        self._plant = ConstrainedDynamics(nominal) if g_model == "full" else None
        self._mp = MassProperties.from_model(nominal)
        if sensor.acceleration == "true" or not synchronised:
            self._weights = {1: 1.0}
        else:
            d = sensor.delay_samples
            self._weights = {1 + d: 0.5, 2 + d: 0.5}
        self._history = [np.zeros(6)] * (max(self._weights) + 1)
        g = hexapod.geometry
        self._neutral = Pose(g.neutral_position, g.neutral_rotation)
        self._G_neutral = None
        self.last_G = None

    def nominal_effectiveness(self, pose: Pose) -> np.ndarray:
        """G_n at ``pose`` (6, 6) [1/kg]."""
        if self._plant is not None:
            return effectiveness_pinocchio(self._plant, pose)
        return effectiveness_platform_only(self.hexapod, self._mp, pose)

    def reset(self, forces: np.ndarray) -> None:
        self._history = [np.asarray(forces, dtype=float).copy() for _ in self._history]

    def force_base(self) -> np.ndarray:
        """F_0 (6,) [N], aligned with the acceleration measurement."""
        h = self._history
        return sum(w * h[-j] for j, w in self._weights.items())

    def step(self, measurement, reference) -> np.ndarray:
        if self.g_source == "neutral":
            if self._G_neutral is None:
                self._G_neutral = self.nominal_effectiveness(self._neutral)
            G = self._G_neutral
        else:
            pose = measurement.pose if self.g_source == "state" else reference.pose
            G = self.nominal_effectiveness(pose)
        self.last_G = G
        nu = self.gains.virtual_control(measurement, reference)
        try:
            dF = np.linalg.solve(G, nu - measurement.Ldd)
        except np.linalg.LinAlgError:
            raise SingularPoseError(f"nominal G is singular at t = {measurement.t:.4f} s") from None
        F = self.force_base() + dF
        self._history.append(F)
        del self._history[0]
        return F
