"""Parameter studies built on scenarios: plain functions of (scenario, values) -> list of dicts.

Each study is a plan of named scenarios on the sweep engine (:mod:`hexkit.studies.sweeps`: local
processes by default, in-process with ``workers=0``, or any executor). It runs one simulation
per value, from a copy of the scenario with one thing changed, and returns the JSON summary of :meth:`hexkit.sim.results.SimResult.summary` per run, plus the
value and ``meets_2mm`` (the paper's max leg error bound, 2e-3 m, met over the whole run without
divergence). A value the scenario cannot take (e.g. a filter cut-off above the Nyquist frequency
of a low control rate) gives an entry with ``"error"`` instead of failing the whole study.

:func:`rate_study` is the time-scale-separation question of the paper ("at a practical sampling
rate the time scale separation principle holds"): measured, not assumed.
:func:`hexkit.studies.margins.predicted_rate_limit` is the second route to the same number: the
rate at which the INDI-linearised, sampled outer loop loses stability.
"""

from __future__ import annotations

import dataclasses
import math

from ..devices.actuators import ActuatorParams
from ..errors import HexkitError, ParameterError
from ..model.loader import HexapodModel, load
from ..sim.scenarios import Scenario, get_scenario
from .margins import scenario_radius
from .paper import PAPER_BOUND_M
from .sweeps import map_scenarios

__all__ = [
    "SYNC_VARIANTS",
    "actuator_mismatch_study",
    "rate_study",
    "scenario_study",
    "synchronisation_study",
]


def scenario_study(scenario: Scenario, field: str, values, duration: float | None = None,
                   hexapod: HexapodModel | None = None, workers: int | None = None, executor=None) -> list[dict]:
    """Run ``scenario`` with ``field`` set to each of ``values``, as one plan of the sweep engine
    (:func:`hexkit.studies.sweeps.map_scenarios`).

    Args:
        scenario: The base preset.
        field: A :class:`hexkit.sim.scenarios.Scenario` field name (e.g. "rate_hz", "actuator").
        values: The values to try.
        duration: Run length [s] (default: the scenario's).
        hexapod: The model (default: the shipped SRS URDF).
        workers, executor: Where the runs go (:func:`hexkit.studies.sweeps.run_plan`).

    Returns:
        One dict per value: ``{field: value (repr for non-numbers), **summary, "meets_2mm": bool}``,
        or ``{field: value, "error": message}`` when the scenario rejects the value.
    """
    if field not in Scenario.__dataclass_fields__:
        raise ParameterError("field", f"not a Scenario field: {field!r}")
    keys = [v if isinstance(v, (int, float, str, bool)) or v is None else repr(v) for v in values]
    cases = []
    for v in values:
        try:
            cases.append(scenario.replace(**{field: v}))
        except HexkitError as exc:
            cases.append(exc)
    return _study(field, keys, cases, duration, hexapod, workers, executor)


def _study(field: str, keys: list, cases: list, duration, hexapod, workers, executor) -> list[dict]:
    """Rows of a study: each case a scenario (run) or the error that stopped building it."""
    runnable = [c for c in cases if not isinstance(c, Exception)]
    outs = iter(map_scenarios(runnable, duration, executor=executor, workers=workers, hexapod=hexapod)
                if runnable else [])
    rows = []
    for key, case in zip(keys, cases):
        out = case if isinstance(case, Exception) else next(outs)
        if isinstance(out, Exception):
            rows.append({field: key, "error": str(out)})
            continue
        ok = (not out["diverged"]) and math.isfinite(out["max_abs_leg_error_m"]) \
            and out["max_abs_leg_error_m"] <= PAPER_BOUND_M
        rows.append({field: key, **out, "meets_2mm": bool(ok)})
    return rows


def rate_study(scenario: Scenario, rates, duration: float | None = 2.0, hexapod: HexapodModel | None = None,
               plant_substeps: int | None = None, filter_cap: float | None = None, workers: int | None = None,
               executor=None) -> list[dict]:
    """The scenario at each control rate in ``rates`` [Hz].

    Args:
        scenario, duration, hexapod, workers, executor: as :func:`scenario_study` (duration
            defaults to 2 s here).
        plant_substeps: If given, overrides the scenario's RK4 plant steps per control period
            (to keep the plant integration fine while the controller is slow).
        filter_cap: If given, the acceleration filter cut-off is capped at ``filter_cap`` x rate
            (e.g. 0.3), so that rates whose Nyquist frequency is below the scenario's cut-off still
            run; without it those rates give an ``"error"`` entry.

    Returns:
        As :func:`scenario_study`, plus ``accel_filter_hz`` (the cut-off used, or None).
    """
    if plant_substeps is not None:
        scenario = scenario.replace(plant_substeps=plant_substeps)
    cases, cutoffs = [], []
    for r in rates:
        s, fc = scenario, scenario.sensor.accel_filter_hz
        if filter_cap is not None and fc is not None and fc > filter_cap * float(r):
            fc = filter_cap * float(r)
            s = s.replace(sensor=dataclasses.replace(s.sensor, accel_filter_hz=fc))
        try:
            cases.append(s.replace(rate_hz=float(r)))
        except HexkitError as exc:
            cases.append(exc)
        cutoffs.append(fc)
    rows = _study("rate_hz", [float(r) for r in rates], cases, duration, hexapod, workers, executor)
    return [{**row, "accel_filter_hz": fc} for row, fc in zip(rows, cutoffs)]


# The realistic-unsync story, one difference at a time: (label, changes to realistic-sync).
SYNC_VARIANTS = (
    ("synchronised (realistic-sync)", {}),
    ("stale F_0 only (realistic-stale-f0)", {"f0_timing": "last"}),
    ("unfiltered F_0 only (realistic-unfiltered-f0)", {"f0_filter": False}),
    ("no actuator model only (realistic-sync-cmd)", {"indi_actuator_model": False}),
    ("stale + no model", {"f0_timing": "last", "indi_actuator_model": False}),
    ("unfiltered + stale", {"f0_filter": False, "f0_timing": "last"}),
    ("unfiltered + no model", {"f0_filter": False, "indi_actuator_model": False}),
    ("all three (realistic-unsync)", {"f0_filter": False, "f0_timing": "last", "indi_actuator_model": False}),
)


def synchronisation_study(duration: float = 10.0, hexapod: HexapodModel | None = None, workers: int | None = None,
                          executor=None) -> list[dict]:
    """realistic-sync with each of the three parts of F_0 synchronisation (timing, filter,
    actuator model) undone alone, in pairs and all together: the simulated outcome next to the
    linear prediction (:func:`hexkit.studies.margins.scenario_radius`, stable when < 1).

    Returns:
        One dict per :data:`SYNC_VARIANTS` entry: ``variant``, ``predicted_radius``,
        ``predicted_stable`` and the run's summary.
    """
    hexapod = hexapod or _load()
    base = get_scenario("realistic-sync")
    scenarios = [base.replace(name=f"realistic-sync:{label}", **changes) for label, changes in SYNC_VARIANTS]
    return _predicted_vs_simulated(scenarios, [label for label, _ in SYNC_VARIANTS], "variant", duration, hexapod,
                                   workers, executor)


def actuator_mismatch_study(plant_hz, model_hz: float = 30.0, duration: float = 10.0,
                            hexapod: HexapodModel | None = None, workers: int | None = None, executor=None) -> list[dict]:
    """realistic-sync with the plant's first-order actuator at each of ``plant_hz`` [Hz] while
    INDI keeps its ``model_hz`` model: simulated outcome next to the linear prediction."""
    hexapod = hexapod or _load()
    base = get_scenario("realistic-sync").replace(indi_actuator=ActuatorParams(bandwidth_hz=model_hz))
    scenarios = [base.replace(name=f"realistic-sync:plant {f:g} Hz", actuator=ActuatorParams(bandwidth_hz=float(f)))
                 for f in plant_hz]
    return _predicted_vs_simulated(scenarios, [float(f) for f in plant_hz], "plant_hz", duration, hexapod, workers,
                                   executor)


def _load():
    return load()


def _predicted_vs_simulated(scenarios, keys, key_name, duration, hexapod, workers, executor) -> list[dict]:
    outs = map_scenarios(scenarios, duration, executor=executor, workers=workers, hexapod=hexapod)
    rows = []
    for key, s, out in zip(keys, scenarios, outs):
        rho = scenario_radius(s, hexapod)
        row = {key_name: key, "predicted_radius": rho, "predicted_stable": bool(rho < 1.0)}
        row.update({"error": str(out)} if isinstance(out, Exception) else out)
        rows.append(row)
    return rows
