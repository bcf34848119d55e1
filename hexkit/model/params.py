"""Frozen, validated parameter sets: the SRS hexapod geometry and inertia, joint friction.

Values come from Table 1 of Huang et al. (the INDI paper in ``shared/seed``) unless a field says
"from SRS literature" or "assumed". Frames (z-up): the base frame sits at the centre of the lower
gimbal plane, the platform frame at the centre of the upper gimbal plane, x towards the middle
of upper joint pair 0.

Leg numbering (assumed, as in DESIGN.md section 1): upper pair k is centred at k*120 deg and lower
pair k at 60 + k*120 deg. Leg 2k runs from the upper joint at k*120 - du to the lower joint at
k*120 - 60 + dl; leg 2k+1 from k*120 + du to k*120 + 60 - dl, where du = asin(d_u / 2 r_a) and
dl = asin(d_l / 2 r_b). Rotating by 120 deg about z maps leg i to leg i + 2 (mod 6).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..validate import finite_array, number

__all__ = ["FrictionParams", "SRSParams"]


def _require(cond: bool, field: str, message: str) -> None:
    if not cond:
        raise ParameterError(field, message)


def _finite_positive(obj, names: tuple[str, ...]) -> None:
    for name in names:
        number(getattr(obj, name), name, minimum=0.0)


@dataclass(frozen=True)
class SRSParams:
    """Geometry and inertia of a 6-6 UPS Stewart platform (defaults: the SIMONA Research Simulator).

    Attributes:
        upper_radius: Upper gimbal radius r_a in [m] (Table 1).
        lower_radius: Lower gimbal radius r_b in [m] (Table 1).
        upper_spacing: Chord d_u between the two upper joints of a pair in [m] (Table 1).
        lower_spacing: Chord d_l between the two lower joints of a pair in [m] (Table 1).
        piston_mass: Mass m_2 of the piston (upper, moving rod) in [kg] (Table 1).
        cylinder_mass: Mass m_1 of the cylinder (lower part) in [kg] (Table 1).
        piston_inertia: Transverse inertia i_2 of the piston about its CoG in [kg m^2] (Table 1).
        cylinder_inertia: Transverse inertia i_1 of the cylinder about its CoG in [kg m^2] (Table 1).
        piston_cog: Distance r_2 of the piston CoG from the upper gimbal in [m] (Table 1).
        cylinder_cog: Distance r_1 of the cylinder CoG from the lower gimbal in [m] (Table 1).
        piston_axial_inertia: Piston inertia about the leg axis in [kg m^2]. Assumed: small but
            never zero (a zero-inertia link makes Pinocchio's constrained solve return NaN).
        cylinder_axial_inertia: Cylinder inertia about the leg axis in [kg m^2]. Assumed, as above.
        platform_mass: Platform mass M_p in [kg] (Table 1).
        platform_ixx, platform_iyy, platform_izz: Platform principal-ish inertias about its CoG,
            in the platform frame, in [kg m^2] (Table 1).
        platform_ixz: Platform product of inertia I_xz in [kg m^2] (Table 1). Assumed: aerospace
            sign convention, so the inertia tensor entry (0, 2) is -I_xz.
        platform_cog: Platform CoG in the platform frame in [m]. Assumed: the centre of the
            upper gimbal plane.
        min_length, max_length: Gimbal-to-gimbal leg length range in [m] (from SRS literature).
        neutral_length: Leg length at the neutral pose in [m] (mid-stroke, SRS literature).
        gravity: Gravitational acceleration in [m/s^2], pointing along -z of the base frame.
        upper_pair_angle0_deg, lower_pair_angle0_deg: Angle of the centre of pair 0 in [deg].
    """

    upper_radius: float = 1.6
    lower_radius: float = 1.65
    upper_spacing: float = 0.2
    lower_spacing: float = 0.6
    piston_mass: float = 120.0
    cylinder_mass: float = 150.0
    piston_inertia: float = 20.0
    cylinder_inertia: float = 36.0
    piston_cog: float = 0.7
    cylinder_cog: float = 0.5
    piston_axial_inertia: float = 1.0
    cylinder_axial_inertia: float = 1.0
    platform_mass: float = 3200.0
    platform_ixx: float = 7000.0
    platform_iyy: float = 7000.0
    platform_izz: float = 8000.0
    platform_ixz: float = 500.0
    platform_cog: tuple[float, float, float] = (0.0, 0.0, 0.0)
    min_length: float = 2.131
    max_length: float = 3.281
    neutral_length: float = 2.706
    gravity: float = 9.81
    upper_pair_angle0_deg: float = 0.0
    lower_pair_angle0_deg: float = 60.0

    def __post_init__(self) -> None:
        _finite_positive(
            self,
            (
                "upper_radius", "lower_radius", "upper_spacing", "lower_spacing",
                "piston_mass", "cylinder_mass", "piston_inertia", "cylinder_inertia",
                "piston_cog", "cylinder_cog", "piston_axial_inertia", "cylinder_axial_inertia",
                "platform_mass", "platform_ixx", "platform_iyy", "platform_izz",
                "min_length", "max_length", "neutral_length",
            ),
        )
        for name in ("platform_ixz", "gravity", "upper_pair_angle0_deg", "lower_pair_angle0_deg"):
            number(getattr(self, name), name)
        _require(self.gravity >= 0, "gravity", f"must be >= 0, got {self.gravity}")
        finite_array(self.platform_cog, "platform_cog", 3)
        _require(self.upper_spacing < 2 * self.upper_radius, "upper_spacing",
                 f"chord {self.upper_spacing} m must be < upper diameter {2 * self.upper_radius} m")
        _require(self.lower_spacing < 2 * self.lower_radius, "lower_spacing",
                 f"chord {self.lower_spacing} m must be < lower diameter {2 * self.lower_radius} m")
        _require(self.min_length < self.max_length, "min_length",
                 f"min_length {self.min_length} m must be < max_length {self.max_length} m")
        _require(self.min_length < self.neutral_length < self.max_length, "neutral_length",
                 f"{self.neutral_length} m is outside the stroke [{self.min_length}, {self.max_length}] m")
        _require(self.cylinder_cog < self.min_length and self.piston_cog < self.min_length,
                 "piston_cog", "leg CoG distances must be shorter than the minimum leg length")
        # The triangle inequality of the inertia tensor (physical realisability).
        eig = np.linalg.eigvalsh(self.platform_inertia)
        _require(eig.min() > 0 and 2 * eig.max() <= eig.sum() * (1 + 1e-12), "platform_ixz",
                 f"platform inertia tensor is not physically realisable (eigenvalues {eig})")
        horizontal = np.linalg.norm(self.upper_joints[:, :2] - self.lower_joints[:, :2], axis=1)
        _require(bool(horizontal.max() < self.neutral_length), "neutral_length",
                 f"{self.neutral_length} m is shorter than the horizontal joint offset "
                 f"{horizontal.max():.4f} m: no neutral pose exists")

    def replace(self, **changes) -> "SRSParams":
        """Return a copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    @property
    def stroke(self) -> tuple[float, float]:
        """Leg length range (min, max) in [m]."""
        return (self.min_length, self.max_length)

    @property
    def platform_inertia(self) -> np.ndarray:
        """Platform inertia tensor about its CoG in the platform frame, shape (3, 3), [kg m^2]."""
        return np.array(
            [
                [self.platform_ixx, 0.0, -self.platform_ixz],
                [0.0, self.platform_iyy, 0.0],
                [-self.platform_ixz, 0.0, self.platform_izz],
            ]
        )

    def _joint_angles(self) -> tuple[np.ndarray, np.ndarray]:
        du = math.asin(self.upper_spacing / (2 * self.upper_radius))
        dl = math.asin(self.lower_spacing / (2 * self.lower_radius))
        a_up, a_lo = [], []
        for k in range(3):
            cu = math.radians(self.upper_pair_angle0_deg) + k * 2 * math.pi / 3
            cl = math.radians(self.lower_pair_angle0_deg) + k * 2 * math.pi / 3
            # Leg 2k joins upper (cu - du) to the nearer joint of the lower pair before it.
            a_up += [cu - du, cu + du]
            a_lo += [cl - 2 * math.pi / 3 + dl, cl - dl]
        return np.array(a_up), np.array(a_lo)

    @property
    def upper_joints(self) -> np.ndarray:
        """Upper gimbal centres p_i in the platform frame, shape (6, 3), [m]."""
        a_up, _ = self._joint_angles()
        r = self.upper_radius
        return np.stack([r * np.cos(a_up), r * np.sin(a_up), np.zeros(6)], axis=1)

    @property
    def lower_joints(self) -> np.ndarray:
        """Lower gimbal centres b_i in the base frame, shape (6, 3), [m]."""
        _, a_lo = self._joint_angles()
        r = self.lower_radius
        return np.stack([r * np.cos(a_lo), r * np.sin(a_lo), np.zeros(6)], axis=1)

    @property
    def neutral_height(self) -> float:
        """Height of the upper gimbal plane above the lower one at neutral (all legs at
        ``neutral_length``, platform level, yaw 0) in [m]."""
        d = self.upper_joints[:, :2] - self.lower_joints[:, :2]
        return float(math.sqrt(self.neutral_length**2 - np.dot(d[0], d[0])))


@dataclass(frozen=True)
class FrictionParams:
    """Joint friction: viscous plus smoothed Coulomb, tau = -(c_v qd + c_c tanh(qd / v_s)).

    The paper's detailed SRS model includes joint friction without giving values; the defaults
    here are assumed, of the order of servo-hydraulic actuator seals and gimbal bearings.

    Attributes:
        prismatic_viscous: Viscous coefficient of each actuator in [N s/m].
        prismatic_coulomb: Coulomb force of each actuator in [N].
        gimbal_viscous: Viscous coefficient of each universal-joint axis in [N m s/rad].
        gimbal_coulomb: Coulomb torque of each universal-joint axis in [N m].
        smoothing_velocity: Velocity scale v_s of the tanh smoothing in [m/s] or [rad/s].
    """

    prismatic_viscous: float = 200.0
    prismatic_coulomb: float = 50.0
    gimbal_viscous: float = 5.0
    gimbal_coulomb: float = 2.0
    smoothing_velocity: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("prismatic_viscous", "prismatic_coulomb", "gimbal_viscous", "gimbal_coulomb"):
            number(getattr(self, name), name, minimum=0.0, inclusive_min=True)
        _finite_positive(self, ("smoothing_velocity",))
