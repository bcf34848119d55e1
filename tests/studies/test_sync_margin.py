"""The linear model of synchronised INDI with actuators and filters: checked against the ideal
loop's independent model, against the actuator's own interval integrals, and against the
simulation (which scenarios diverge, and where the plant-bandwidth boundary lies)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hexkit.devices.actuators import ActuatorParams, LagActuator
from hexkit.sim.scenarios import SCENARIOS
from hexkit.studies.robustness import loop_radius
from hexkit.studies.sync_margin import (
    SyncLoop,
    _lag_interval,
    plant_bandwidth_limit,
    scenario_lambdas,
    scenario_radius,
    sync_loop_radius,
)


@pytest.mark.parametrize("lam", [0.3, 0.8, 1.0, 1.5, 2.5, 2.9])
def test_reduces_to_the_ideal_sync_loop(lam):
    """Without actuators, filter and delay the model is the ideal loop's second-difference,
    synchronised scheme, whose spectral radius hexkit.studies.robustness computes from its own 4-state
    matrix: equal to 1e-12 (stable at 0.3-2.5, unstable at 2.9)."""
    loop = SyncLoop(plant_hz=None, model_hz=None, filter_hz=None, f0_filter=False, lam=lam)
    assert_allclose(sync_loop_radius(loop), loop_radius(np.array([lam]), "sync")[0], rtol=1e-12)


def test_lag_interval_matches_the_actuator_model():
    """The closed-form rising/falling means and end force of a first-order lag over a period
    equal LagActuator.interval (Gauss-Legendre quadrature of the same profile) to 1e-12."""
    act = LagActuator(ActuatorParams(bandwidth_hz=30.0))
    act.reset(np.full(6, 1000.0))
    iv = act.interval(np.full(6, 4000.0), 1e-3)
    rising, falling, end = _lag_interval(1000.0, 4000.0, 1 / (2 * np.pi * 30.0), 1e-3)
    assert_allclose([rising, falling, end], [iv.rising[0], iv.falling[0], iv.end[0]], rtol=1e-12)


def test_predictions_agree_with_the_story_runs(hexapod):
    """Predicted stable: realistic-sync, each single change (stale, unfiltered F_0, no model);
    predicted unstable: realistic-unsync and unfiltered + no model. The unstable ones diverge
    in simulation within 0.3 s, the stable ones do not (0.3 s runs; the 10 s runs are in the
    closing note)."""
    stable = ["realistic-sync", "realistic-stale-f0", "realistic-unfiltered-f0", "realistic-sync-cmd"]
    base = SCENARIOS["realistic-sync"]
    unstable = [SCENARIOS["realistic-unsync"], base.replace(f0_filter=False, indi_actuator_model=False)]
    for name in stable:
        assert scenario_radius(SCENARIOS[name], hexapod) < 1, name
        assert not SCENARIOS[name].simulation(hexapod).run(0.3).diverged, name
    for sc in unstable:
        assert scenario_radius(sc, hexapod) > 1.05, sc.name
        assert sc.simulation(hexapod).run(0.3).diverged, sc.name


def test_plant_bandwidth_boundary_matches_the_simulation(hexapod):
    """With INDI's 30 Hz actuator model, the predicted lowest stable plant bandwidth is 11.9 Hz;
    in simulation an 11 Hz plant diverges (measured at 4.96 s) and a 12.5 Hz plant holds 6 s at
    the realistic-sync error level (measured 3.1e-5 m over 10 s; bound 1.5x)."""
    sc = SCENARIOS["realistic-sync"]
    limit = plant_bandwidth_limit(SyncLoop.of_scenario(sc), lambdas=scenario_lambdas(sc, hexapod))
    assert 11.5 < limit < 12.3, limit
    model = ActuatorParams(bandwidth_hz=30.0)
    lo = sc.replace(actuator=ActuatorParams(bandwidth_hz=11.0), indi_actuator=model).simulation(hexapod).run(5.5)
    assert lo.diverged and 4.5 < lo.t[-1] < 5.5
    hi = sc.replace(actuator=ActuatorParams(bandwidth_hz=12.5), indi_actuator=model).simulation(hexapod).run(6.0)
    assert not hi.diverged and np.abs(hi.error).max() < 1.5 * 3.13e-5


def test_scenario_lambdas_of_a_platform_only_model(hexapod):
    """The platform-only G_n underestimates the moving mass (legs left out), so every eigenvalue
    of G G_n^-1 is below 1 (0.83-0.89 at neutral); the full model's are 1."""
    lam = scenario_lambdas(SCENARIOS["realistic-sync"], hexapod)
    assert np.all((0.8 < lam) & (lam < 0.9))
    assert_allclose(scenario_lambdas(SCENARIOS["paper-nominal"], hexapod), np.ones(6), atol=1e-9)
