"""The controller's nominal effectiveness matrix G_n, specified in one place: where it is
evaluated, with which model, with which platform mass. The INDI controller, the scenarios, the
robustness analysis (``hexkit condition``, the margin study) and the viewer (through the
scenarios) all take a :class:`NominalG`.

G_n = H^T M_n^-1 H (Eq. 18) with M_n the nominal Cartesian mass:

- ``source``: "state" (at the measured pose, every sample), "setpoint" (at the reference pose,
  Eq. 24) or "neutral" (one constant G_n at the neutral pose). A static analysis at a pose
  cannot tell "state" from "setpoint" (under perfect tracking they are the same pose), so it
  uses :attr:`NominalG.static_source`;
- ``model``: "full" (platform and legs, the nominal Pinocchio model) or "platform" (the
  platform alone, the simplified M_s of Eq. 24);
- ``mass_scale``: the nominal platform mass and inertia / the true ones (1.5: a model 50 %
  heavier than the platform).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import UnknownOptionError
from ..validate import limited

__all__ = ["G_MODELS", "G_SOURCES", "GnEvaluator", "NominalG", "STATIC_NOMINALS"]

G_SOURCES = ("state", "setpoint", "neutral")
G_MODELS = ("full", "platform")
# The G_n a static analysis at a pose tells apart (robustness maps, hexkit condition).
STATIC_NOMINALS = tuple(f"{s}-{m}" for s in ("setpoint", "neutral") for m in G_MODELS)


@dataclass(frozen=True)
class NominalG:
    """Where G_n is evaluated, with which model and platform mass (module docstring).

    Attributes:
        source: "state", "setpoint" or "neutral".
        model: "full" or "platform".
        mass_scale: Nominal / true platform mass and inertia [-].
    """

    source: str = "state"
    model: str = "full"
    mass_scale: float = 1.0

    def __post_init__(self):
        if self.source not in G_SOURCES:
            raise UnknownOptionError("G source", self.source, G_SOURCES)
        if self.model not in G_MODELS:
            raise UnknownOptionError("G model", self.model, G_MODELS)
        object.__setattr__(self, "mass_scale", limited(self.mass_scale, "mass_scale", "mass_scale"))

    @property
    def name(self) -> str:
        """e.g. "setpoint-platform" (the mass scale is not part of the name)."""
        return f"{self.source}-{self.model}"

    @property
    def label(self) -> str:
        """e.g. "state G, full model, mass x1.5" (the INDI controller's name)."""
        return f"{self.source} G, {self.model} model, mass x{self.mass_scale:g}"

    @property
    def static_source(self) -> str:
        """The source of a static analysis at a pose: "neutral", or "setpoint" for both
        per-sample sources."""
        return "neutral" if self.source == "neutral" else "setpoint"

    def static(self) -> "NominalG":
        """This G_n as a static analysis sees it (:attr:`static_source`)."""
        return NominalG(self.static_source, self.model, self.mass_scale)

    @staticmethod
    def parse(name: str, mass_scale: float = 1.0) -> "NominalG":
        """From a name such as "setpoint-platform" (``source-model``)."""
        names = tuple(f"{s}-{m}" for s in G_SOURCES for m in G_MODELS)
        if name not in names:
            raise UnknownOptionError("nominal G_n", name, names)
        source, model = name.split("-")
        return NominalG(source, model, mass_scale)

    def nominal_model(self, hexapod):
        """The controller's model: ``hexapod`` with its platform mass and inertia scaled."""
        return hexapod.with_platform_scale(self.mass_scale) if self.mass_scale != 1.0 else hexapod

    def evaluator(self, hexapod) -> "GnEvaluator":
        """G_n of this specification on ``hexapod`` (the true geometry, inertias scaled by
        ``mass_scale``), as a function of the pose (:class:`GnEvaluator`)."""
        return GnEvaluator(self, hexapod)


class GnEvaluator:
    """pose -> G_n (6, 6) [1/kg] of a :class:`NominalG` on a hexapod. The "full" model runs on
    the compiled plant kernel (the same physics as Pinocchio's constrained solve), "platform"
    is H^T M_p^-1 H with the platform's mass properties alone. The caller chooses the pose
    (that is the ``source``).

    Attributes:
        spec: The :class:`NominalG`.
        plant: The nominal plant (:class:`hexkit.model.dynamics.ReducedDynamics`) of the "full"
            model, else None.
        mass_properties: The nominal platform mass properties (the "platform" model's).
    """

    def __init__(self, spec: NominalG, hexapod):
        from ..model.newton_euler import MassProperties

        self.spec, self.hexapod = spec, hexapod
        nominal = spec.nominal_model(hexapod)
        self.plant = None
        if spec.model == "full":
            from ..model.dynamics import ReducedDynamics

            self.plant = ReducedDynamics(nominal)
        self.mass_properties = MassProperties.from_model(nominal)

    def __call__(self, pose) -> np.ndarray:
        from ..model.effectiveness import effectiveness_pinocchio, effectiveness_platform_only

        if self.plant is not None:
            return effectiveness_pinocchio(self.plant, pose)
        return effectiveness_platform_only(self.hexapod, self.mass_properties, pose)
