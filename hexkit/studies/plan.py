"""What a sweep or study runs, built and validated before anything runs: axes (how a value
changes a :class:`hexkit.sim.scenarios.Scenario`) and plans (the cases, each a scenario and the
identity its stored result is keyed by).

Two kinds of plan: :func:`plan_sweep`, one scenario along one axis of :data:`AXES` (data
driven: ``rate_hz`` -> ``scenario.replace(rate_hz=v)``, ``noise_std_m`` -> the sensor's
``noise_std``, ...); and :func:`plan_scenarios`, a list of named scenarios (the error budget,
the synchronisation and margin studies). Both run on :func:`hexkit.studies.sweeps.run_plan`.

The key of a case is a stable hash of (scenario name, scenario fingerprint, axis, value,
duration, seed, hexkit version); the fingerprint (a hash of the scenario's repr) makes a
changed preset recompute instead of reusing stale numbers. ``seed`` is the seed of the
sensor-noise generator (:attr:`hexkit.devices.sensors.SensorParams.seed`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass
from typing import Callable, Sequence

from ..errors import ParameterError, UnknownOptionError

__all__ = ["AXES", "Axis", "SweepCase", "SweepPlan", "get_axis", "plan_scenarios", "plan_sweep",
           "scenario_fingerprint"]


def _sensor_field(field_name: str):
    def apply(s, v):
        return s.replace(sensor=dataclasses.replace(s.sensor, **{field_name: v}))
    return apply


def _actuator_bandwidth(s, v):
    from ..devices.actuators import ActuatorParams

    current = s.actuator
    params = dataclasses.replace(current, bandwidth_hz=v) if current is not None else ActuatorParams(bandwidth_hz=v)
    return s.replace(actuator=params)


@dataclass(frozen=True)
class Axis:
    """A sweep axis: how a value changes a scenario.

    Attributes:
        name: Axis name, with its unit as suffix where it has one.
        unit: Unit of the values ("" for ratios).
        description: One line.
        apply: (scenario, value) -> the scenario of that case.
        minimum: Values must be > minimum (>= with ``inclusive``).
        inclusive: Whether ``minimum`` itself is allowed.
        maximum: Values must be <= maximum (a physical bound, well below overflow).
        log: Plot the axis on a log scale (positive values only).
        default_values: The study's values when none are given.
        label: Words for figure axes (unit added there).
    """

    name: str
    unit: str
    description: str
    apply: Callable
    minimum: float = 0.0
    inclusive: bool = False
    log: bool = True
    default_values: tuple[float, ...] = ()
    maximum: float = math.inf
    label: str = ""

    def check(self, value: float) -> float:
        """``value`` as a float (Python or numpy number), or :class:`ParameterError` if not a
        number, non-finite or out of range."""
        from ..validate import number

        maximum = None if math.isinf(self.maximum) else self.maximum
        return number(value, f"sweep value of {self.name}", minimum=self.minimum, maximum=maximum,
                      inclusive_min=self.inclusive, unit=self.unit)


AXES: dict[str, Axis] = {a.name: a for a in (
    Axis("rate_hz", "Hz", "control (and plant step) rate", lambda s, v: s.replace(rate_hz=v),
         default_values=(100, 200, 500, 1000, 2000, 5000, 10000), maximum=1e5, label="control rate"),
    Axis("noise_std_m", "m", "white noise std on each measured leg length", _sensor_field("noise_std"),
         inclusive=True, default_values=(0.0, 1e-8, 1e-7, 1e-6, 1e-5), maximum=1.0, label="leg-length noise (std)"),
    Axis("quantisation_m", "m", "leg-length sensor resolution", _sensor_field("quantisation"), inclusive=True,
         default_values=(0.0, 1e-7, 1e-6, 2e-6, 1e-5), maximum=1.0, label="leg-length resolution"),
    Axis("accel_filter_hz", "Hz", "cut-off of the acceleration (and synchronised F_0) filter",
         _sensor_field("accel_filter_hz"), default_values=(10, 20, 50, 100, 200), maximum=1e5,
         label="acceleration filter cut-off"),
    Axis("actuator_bandwidth_hz", "Hz", "first-order actuator force bandwidth", _actuator_bandwidth,
         default_values=(5, 10, 20, 50, 100, 200, 500), maximum=1e5, label="actuator bandwidth"),
    Axis("mass_scale", "", "controller's platform mass / true mass", lambda s, v: s.replace(mass_scale=v),
         log=False, default_values=(0.5, 0.7, 1.0, 1.5, 2.0, 3.0), maximum=1e3,
         label="model platform mass / true mass"),
    Axis("loop_bandwidth_hz", "Hz", "outer-loop (Eq. 17) natural frequency",
         lambda s, v: s.replace(gains=dataclasses.replace(s.gains, bandwidth_hz=v)),
         default_values=(2, 4, 8, 16, 32), maximum=1e4, label="outer-loop bandwidth"),
)}


def get_axis(name: str) -> Axis:
    """The sweep axis called ``name`` (:data:`AXES`).

    Raises:
        UnknownOptionError: no such axis; the message lists the valid ones.
    """
    try:
        return AXES[name]
    except KeyError:
        raise UnknownOptionError("sweep axis", name, AXES) from None


def scenario_fingerprint(scenario) -> str:
    """Short stable hash of a scenario's definition (its dataclass repr)."""
    return hashlib.sha256(repr(scenario).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class SweepCase:
    """One case of a plan and the identity its stored result is keyed by.

    Attributes:
        scenario: Scenario name. fingerprint: :func:`scenario_fingerprint` of the base scenario
            (of the case's own scenario in a plan of named scenarios).
        axis, value: What this case changes (value in the axis unit; "" and None in a plan of
            named scenarios).
        duration: Run length [s]. seed: Sensor-noise seed. version: hexkit version.
    """

    scenario: str
    fingerprint: str
    axis: str
    value: float | None
    duration: float
    seed: int
    version: str

    def identity(self) -> dict:
        return {"scenario": self.scenario, "scenario_fingerprint": self.fingerprint, "axis": self.axis,
                "value": None if self.value is None else float(self.value), "duration_s": float(self.duration),
                "seed": int(self.seed), "hexkit_version": self.version}

    @property
    def key(self) -> str:
        """Stable across processes and runs: sha256 of the canonical JSON of :meth:`identity`."""
        blob = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:24]


@dataclass(frozen=True)
class SweepPlan:
    """Validated cases and the scenario each one runs (built before anything runs).

    Attributes:
        axis: The :class:`Axis` swept (None: a plan of named scenarios).
        base: The base scenario (None: a plan of named scenarios).
        cases, scenarios: One entry per case, in order.
        duration: Run length of every case [s] (None when they differ). seed: Sensor-noise seed.
    """

    axis: Axis | None
    base: object
    cases: tuple[SweepCase, ...]
    scenarios: tuple[object, ...]
    duration: float | None
    seed: int


def plan_sweep(scenario, axis: str, values: Sequence[float] | None = None, duration: float | None = None,
               seed: int = 0) -> SweepPlan:
    """Validate a sweep of one scenario along one axis and build its cases.

    Args:
        scenario: A scenario name or :class:`hexkit.sim.scenarios.Scenario`.
        axis: A key of :data:`AXES`.
        values: Axis values (None: the axis' default study values); duplicates are run once.
        duration: Run length of every case [s] (None: the scenario's).
        seed: Sensor-noise seed (int >= 0).

    Raises:
        UnknownOptionError: unknown scenario or axis. ParameterError: empty, non-finite or
            out-of-range values, bad duration or seed, a value the scenario cannot take.
    """
    from .._version import __version__
    from ..sim.scenarios import get_scenario
    from ..validate import check_steps, integer, limited

    base = get_scenario(scenario) if isinstance(scenario, str) else scenario
    ax = get_axis(axis)
    if values is None:
        values = ax.default_values
    if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
        raise ParameterError(ax.name, f"sweep values must be a sequence of numbers, got {values!r} "
                                      f"({type(values).__name__})")
    values = list(dict.fromkeys(ax.check(v) for v in values))
    if not values:
        raise ParameterError(ax.name, "needs at least one sweep value")
    duration = limited(base.duration if duration is None else duration, "duration", "duration")
    seed = integer(seed, "seed", minimum=0)
    fp = scenario_fingerprint(base)
    seeded = base.replace(sensor=dataclasses.replace(base.sensor, seed=seed))
    cases = tuple(SweepCase(base.name, fp, ax.name, v, float(duration), seed, __version__) for v in values)
    scenarios = tuple(ax.apply(seeded, v) for v in values)  # raises on invalid combinations, up front
    for sc in scenarios:
        check_steps(duration, sc.rate_hz)
    return SweepPlan(ax, base, cases, scenarios, float(duration), seed)


def plan_scenarios(scenarios: Sequence, duration: float | None = None) -> SweepPlan:
    """A plan of named scenarios, each run as it is (its own sensor seed) for ``duration`` [s]
    (None: each scenario's own).

    Raises:
        ParameterError: no scenarios, or a bad duration.
    """
    from .._version import __version__
    from ..validate import check_steps, limited

    scenarios = tuple(scenarios)
    if not scenarios:
        raise ParameterError("scenarios", "a plan needs at least one scenario")
    if duration is not None:
        duration = limited(duration, "duration", "duration")
    cases = []
    for s in scenarios:
        d = float(duration if duration is not None else s.duration)
        check_steps(d, s.rate_hz)
        cases.append(SweepCase(s.name, scenario_fingerprint(s), "", None, d, int(s.sensor.seed), __version__))
    same = {c.duration for c in cases}
    return SweepPlan(None, None, tuple(cases), scenarios, same.pop() if len(same) == 1 else None, 0)
