"""The choices the viewer offers: controller variants, trajectories, slider ranges, the noisy
sensor. Everything here is a name for something in the library (:mod:`hexkit.scenarios`,
:mod:`hexkit.trajectories`, :mod:`hexkit.sensors`)."""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

from ..scenarios import Scenario
from ..sensors import SensorParams
from ..trajectories import Circle, FilteredStep, Sine

__all__ = [
    "CONTROLLER_VARIANTS",
    "ControllerVariant",
    "MASS_SCALE_RANGE",
    "NOISE",
    "SCENARIO_TRAJECTORY",
    "SPEED_RANGE",
    "TRAJECTORIES",
    "noisy",
    "variant_for",
]


class ControllerVariant(NamedTuple):
    """The controller fields of a :class:`hexkit.scenarios.Scenario`."""

    kind: str
    g_source: str = "state"
    g_model: str = "full"
    synchronised: bool = True


# Label shown in the GUI -> variant. The first is the default.
CONTROLLER_VARIANTS: dict[str, ControllerVariant] = {
    "INDI, G at state, full model": ControllerVariant("indi", "state", "full"),
    "INDI, G at set-point, platform M_s (Eq. 24)": ControllerVariant("indi", "setpoint", "platform"),
    "INDI, G at set-point, full model": ControllerVariant("indi", "setpoint", "full"),
    "INDI, G at neutral, full model": ControllerVariant("indi", "neutral", "full"),
    "INDI, unsynchronised F0": ControllerVariant("indi", "state", "full", synchronised=False),
    "NDI (computed torque)": ControllerVariant("ndi"),
    "PID (leg space)": ControllerVariant("pid"),
}

SCENARIO_TRAJECTORY = "scenario's own"
# Label -> trajectory (None: keep the scenario's).
TRAJECTORIES = {
    SCENARIO_TRAJECTORY: None,
    "circle 0.5 m, 5 s (paper)": Circle(),
    "heave sine 0.1 m, 0.5 Hz": Sine("z", 0.1, 0.5),
    "surge sine 0.2 m, 0.3 Hz": Sine("x", 0.2, 0.3),
    "roll sine 5 deg, 0.5 Hz": Sine("roll", math.radians(5.0), 0.5),
    "yaw sine 10 deg, 0.25 Hz": Sine("yaw", math.radians(10.0), 0.25),
    "heave step 0.1 m at 0.5 s": FilteredStep("z", 0.1, 0.5, 1.0),
}

MASS_SCALE_RANGE = (0.25, 2.0)  # controller / true platform mass [-]
SPEED_RANGE = (0.05, 4.0)  # target simulation seconds per wall second [-]

# "Sensors with noise": 1 um white noise and 1 um quantisation, the resolution of the SRS's
# magnetostrictive leg-length sensors (hexkit.sensors).
NOISE = dict(noise_std=1e-6, quantisation=1e-6)


def noisy(sensor: SensorParams) -> SensorParams:
    """``sensor`` with :data:`NOISE` added (differentiated lengths; "true" mode cannot be noisy
    and raises :class:`hexkit.errors.ParameterError`)."""
    return dataclasses.replace(sensor, **NOISE)


def variant_for(scenario: Scenario) -> str:
    """The :data:`CONTROLLER_VARIANTS` label matching a scenario's controller (the default
    variant of its kind if none matches exactly)."""
    if scenario.controller != "indi":
        want = ControllerVariant(scenario.controller)
    else:
        want = ControllerVariant("indi", scenario.g_source, scenario.g_model, scenario.synchronised)
    for label, v in CONTROLLER_VARIANTS.items():
        if v == want:
            return label
    return next(label for label, v in CONTROLLER_VARIANTS.items() if v.kind == scenario.controller)
