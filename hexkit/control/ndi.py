"""Nonlinear dynamic inversion (computed torque) in leg space: Eq. (10) inverted with the
nominal model, F = G_n^-1 (nu - b_n), b_n = L_ddot at F = 0 (gravity, Coriolis, U).

The state comes from the measurements as on the real machine: the pose from forward kinematics
of the measured lengths (warm-started at the previous solution), the twist from
H^-T L_dot. The nominal model knows no friction.
"""

from __future__ import annotations

import numpy as np

from .._kernel.layout import MASS_PROPERTIES, ControllerKind, ControllerParams, Feedforward, option_code
from ..errors import SingularPoseError
from ..model.dynamics import ReducedDynamics
from ..model.kinematics import Pose, Twist, forward_kinematics, inverse_kinematics, leg_jacobian
from ..model.loader import HexapodModel
from .protocol import LoopGains

__all__ = ["NdiController"]


class NdiController:
    """Computed-torque controller with a nominal model.

    Args:
        hexapod: Model; its inertias are the nominal ones.
        gains: Outer loop, Eq. (17).
        mass_scale: Nominal platform mass and inertia / true ones.
    """

    def __init__(self, hexapod: HexapodModel, gains: LoopGains = LoopGains(), mass_scale: float = 1.0):
        self.hexapod, self.gains, self.mass_scale = hexapod, gains, mass_scale
        self.name = f"NDI (mass x{mass_scale:g})"
        nominal = hexapod.with_platform_scale(mass_scale) if mass_scale != 1.0 else hexapod
        self._plant = ReducedDynamics(nominal)  # compiled, same physics as ConstrainedDynamics
        g = hexapod.geometry
        self._pose = Pose(g.neutral_position, g.neutral_rotation)
        self.last_G = None

    fk_tol = 1e-10
    """Tolerance [m] of the forward kinematics of the measured lengths."""

    def reset(self, forces: np.ndarray) -> None:
        g = self.hexapod.geometry
        self._pose = Pose(g.neutral_position, g.neutral_rotation)

    def step(self, measurement, reference) -> np.ndarray:
        fk = forward_kinematics(self.hexapod, measurement.L, initial=self._pose, tol=self.fk_tol)
        self._pose = fk.pose
        H = leg_jacobian(inverse_kinematics(self.hexapod, fk.pose, check_stroke=False))
        try:
            xd = np.linalg.solve(H.T, measurement.Ld)
        except np.linalg.LinAlgError:
            raise SingularPoseError(f"leg Jacobian singular at t = {measurement.t:.4f} s") from None
        acc = self._plant.accelerations(fk.pose, Twist(xd[:3], xd[3:]), np.zeros(6))
        G = self._plant.effectiveness()
        self.last_G = G
        nu = self.gains.virtual_control(measurement, reference)
        try:
            return np.linalg.solve(G, nu - acc.leg)
        except np.linalg.LinAlgError:
            raise SingularPoseError(f"nominal G is singular at t = {measurement.t:.4f} s") from None

    # -- the compiled loop's interface (hexkit._kernel.layout)
    @property
    def kernel_kind(self) -> ControllerKind | None:
        """:attr:`~hexkit._kernel.layout.ControllerKind.NDI` for this class; None for a subclass,
        which may change ``step`` (the compiled loop would not run the change)."""
        return ControllerKind.NDI if type(self) is NdiController else None

    filter = None
    """No F_0 filter."""

    def kernel_params(self, plant) -> ControllerParams:
        """Configuration and nominal model for the compiled loop (``plant``, the simulation's, is
        not used)."""
        config = {"feedforward": option_code(Feedforward, self.gains.feedforward), "kp": self.gains.kp, "kd": self.gains.kd,
                  "fk_tol": self.fk_tol}
        return ControllerParams(config, self._plant, np.zeros((6, 6)), np.zeros(MASS_PROPERTIES.size))

    def kernel_state(self) -> dict:
        """The last forward-kinematics pose (the next solve's start), keyed by
        :class:`hexkit._kernel.layout.ControllerArrays` fields (copies)."""
        return {"fk_position": np.array(self._pose.position, dtype=float),
                "fk_rotation": np.array(self._pose.rotation, dtype=float)}

    def load_kernel_state(self, arrays) -> None:
        """Take the state back from the compiled loop's :class:`hexkit._kernel.layout.ControllerArrays`
        (and its last G, when a sample set it)."""
        if np.isfinite(arrays.G_last).all():
            self.last_G = arrays.G_last.copy()
        self._pose = Pose(arrays.fk_position.copy(), arrays.fk_rotation.copy())
