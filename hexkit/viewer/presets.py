"""The choices the viewer offers on top of a scenario: trajectories, slider ranges, the noisy
sensor. The controller, sensor, actuator and mass always come from the chosen
:class:`hexkit.sim.scenarios.Scenario` (one source of truth with ``hexkit simulate``); the GUI only
changes a scenario through :meth:`~hexkit.sim.scenarios.Scenario.replace`."""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

from ..devices.sensors import SensorParams
from ..motion.trajectories import Circle, FilteredStep, Sine
from ..sim.scenarios import SCENARIOS

__all__ = [
    "NOISE",
    "SCENARIO_TRAJECTORY",
    "SliderRange",
    "TRAJECTORIES",
    "describe_sensor",
    "has_noise",
    "mass_scale_range",
    "noisy",
    "quiet",
    "speed_range",
]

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


class SliderRange(NamedTuple):
    """Range of a GUI number: the widget and the runner's validation use the same one."""

    lo: float
    hi: float
    step: float

    def contains(self, v) -> bool:
        return (not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)
                and self.lo - 1e-12 <= v <= self.hi + 1e-12)

    def text(self) -> str:
        return f"{self.lo:g} to {self.hi:g}"


def mass_scale_range() -> SliderRange:
    """Controller / true platform mass [-]: 0.25-2, widened to cover every scenario's own
    ``mass_scale`` (read from :data:`hexkit.sim.scenarios.SCENARIOS` when called)."""
    scales = [float(s.mass_scale) for s in SCENARIOS.values()]
    return SliderRange(min([0.25] + scales), max([2.0] + scales), 0.05)


def speed_range() -> SliderRange:
    """Target simulation seconds per wall second [-]."""
    return SliderRange(0.1, 2.0, 0.05)


# "Sensor noise" on a scenario without it: 1 um white noise and 1 um quantisation, the
# resolution of the SRS's magnetostrictive leg-length sensors (hexkit.devices.sensors).
NOISE = dict(noise_std=1e-6, quantisation=1e-6)


def has_noise(sensor: SensorParams) -> bool:
    """Whether the measured lengths carry noise or quantisation."""
    return sensor.noise_std > 0 or sensor.quantisation > 0


def noisy(sensor: SensorParams) -> SensorParams:
    """``sensor`` itself if it is noisy, else with :data:`NOISE` added ("true" acceleration
    mode cannot be noisy and raises :class:`hexkit.errors.ParameterError`)."""
    return sensor if has_noise(sensor) else dataclasses.replace(sensor, **NOISE)


def quiet(sensor: SensorParams) -> SensorParams:
    """``sensor`` without noise and quantisation (filters, delay and bias kept)."""
    return dataclasses.replace(sensor, noise_std=0.0, quantisation=0.0)


def describe_sensor(sensor: SensorParams) -> str:
    """One line for the readouts, e.g. "noise 1 um rms, quantisation 1 um, L_ddot filter 40 Hz"."""
    parts = [f"noise {sensor.noise_std * 1e6:g} um rms" if sensor.noise_std > 0 else "no noise"]
    if sensor.quantisation > 0:
        parts.append(f"quantisation {sensor.quantisation * 1e6:g} um")
    if sensor.acceleration == "true":
        parts.append("true L_dot, L_ddot")
    if sensor.accel_filter_hz is not None:
        parts.append(f"L_ddot filter {sensor.accel_filter_hz:g} Hz")
    if sensor.delay_samples:
        parts.append(f"delay {sensor.delay_samples} samples")
    if sensor.imu is not None:
        parts.append("IMU")
    return ", ".join(parts)
