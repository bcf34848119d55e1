"""The control-effectiveness matrix G = d(L_ddot)/dF = H^T M^-1 H (Eq. 18), in leg-length
coordinates, three ways, and its conditioning.

- :func:`effectiveness_pinocchio`: from the constrained multibody model (reduced 6 x 6 block of
  the constrained inverse inertia at the prismatic joints), the plant's own G;
- :func:`effectiveness_closed_form`: H^T M^-1 H with the Cartesian mass of Eq. (6) including the
  legs (the paper's "full" model);
- :func:`effectiveness_platform_only`: H^T M_p^-1 H with the platform alone (the simplified M_s of
  Eq. 24).

G is symmetric positive definite, in [1/kg] (m/s^2 per N). H and M are about the platform origin
in the base frame; G does not depend on the frame since it maps leg forces to leg accelerations.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..validate import vector
from .batch import platform_mass_batch, reduce_to_legs
from .dynamics import ConstrainedDynamics
from .kinematics import Pose, Twist, inverse_kinematics, leg_jacobian
from .loader import HexapodModel
from .newton_euler import MassProperties, closed_form_terms

__all__ = [
    "Conditioning",
    "conditioning",
    "effectiveness_closed_form",
    "effectiveness_pinocchio",
    "effectiveness_platform_only",
    "platform_mass_matrix",
]

class Conditioning(NamedTuple):
    """Singular values of G.

    Attributes:
        cond: sigma_max / sigma_min.
        sigma_min, sigma_max: extreme singular values in [1/kg].
        singular_values: all six, descending, [1/kg].
    """

    cond: float
    sigma_min: float
    sigma_max: float
    singular_values: np.ndarray


def conditioning(G: np.ndarray) -> Conditioning:
    """Singular values and condition number of G (a finite square matrix).

    Raises:
        ParameterError: G is not a finite square matrix.
    """
    n = np.shape(G)[0] if np.ndim(G) == 2 else 0
    G = vector(G, "G", (n, n)) if n else vector(G, "G", (6, 6))
    sv = np.linalg.svd(G, compute_uv=False)
    return Conditioning(float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf"), float(sv[-1]), float(sv[0]), sv)


def effectiveness_pinocchio(plant: ConstrainedDynamics, pose: Pose) -> np.ndarray:
    """G from the constrained Pinocchio model at ``pose`` (velocity does not enter G)."""
    plant.accelerations(pose, Twist.zero(), np.zeros(6))
    return plant.effectiveness()


def platform_mass_matrix(mp: MassProperties, pose: Pose) -> np.ndarray:
    """Platform-only Cartesian mass M_p (6, 6) about the platform origin, base frame (one pose of
    :func:`hexkit.model.batch.platform_mass_batch`)."""
    return platform_mass_batch(pose.rotation, mp)


def effectiveness_closed_form(hexapod: HexapodModel, mp: MassProperties | None, pose: Pose) -> np.ndarray:
    """G = H^T M^-1 H with the closed-form Cartesian mass of platform and legs (Eq. 6).

    Args:
        mp: inertial parameters; None reads them from the model (``MassProperties.from_model``).
    """
    mp = mp or MassProperties.from_model(hexapod)
    M, _, H = closed_form_terms(hexapod, mp, pose, Twist.zero())
    return reduce_to_legs(H, M)


def effectiveness_platform_only(hexapod: HexapodModel, mp: MassProperties | None, pose: Pose,
                                legs=None) -> np.ndarray:
    """G_s = H^T M_p^-1 H with the platform alone (simplified M_s of Eq. 24).

    Args:
        mp: inertial parameters; None reads them from the model (``MassProperties.from_model``).
    """
    mp = mp or MassProperties.from_model(hexapod)
    legs = legs or inverse_kinematics(hexapod, pose, check_stroke=False)
    return reduce_to_legs(leg_jacobian(legs), platform_mass_matrix(mp, pose))
