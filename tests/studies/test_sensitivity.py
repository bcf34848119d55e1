"""Studies on the study engine (:mod:`hexkit.studies.sensitivity`): the dimensionless sampled-loop radius
against a separately written 6-state model of the same loop, and a scenario study whose rows
are the direct runs' numbers, with an error row for a value the scenario rejects."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hexkit.sim.scenarios import get_scenario
from hexkit.studies.sensitivity import sampled_loop_radius, scenario_study


def _six_state_radius(omega_dt: float, damping: float, lam: float) -> float:
    """The loop written on the lengths instead of the errors (the former studies model): state
    (L_k, L_dot_k, L_k-1, L_k-2, a_k-1, a_k-2), dt = 1; a_k = (1 - lam)(a_k-1 + a_k-2)/2 + lam nu_k,
    nu_k the PD law on L_k and the rate estimate (1.5 L_k - 2 L_k-1 + 0.5 L_k-2); L, L_dot integrate
    a_k exactly over the sample."""
    kp, kd = omega_dt**2, 2.0 * damping * omega_dt
    nu = np.array([-kp - 1.5 * kd, 0.0, 2.0 * kd, -0.5 * kd, 0.0, 0.0])
    meas = np.array([0.0, 0.0, 0.0, 0.0, 0.5, 0.5])
    a = meas + lam * (nu - meas)
    A = np.zeros((6, 6))
    A[0] = np.array([1.0, 1.0, 0, 0, 0, 0]) + 0.5 * a
    A[1] = np.array([0.0, 1.0, 0, 0, 0, 0]) + a
    A[2, 0] = A[3, 2] = 1.0
    A[4] = a
    A[5, 4] = 1.0
    return float(max(abs(np.linalg.eigvals(A))))


@pytest.mark.parametrize("omega_dt", [0.05, 0.3, 0.73, 2.0])
@pytest.mark.parametrize("lam", [0.5, 1.0, 1.7])
def test_sampled_loop_radius_matches_the_length_state_model(omega_dt, lam):
    """sampled_loop_radius (robustness.loop_radius's 4-state error loop, dt = 1) equals the
    radius of the 6-state length model to 1e-12 (the two extra states add zero eigenvalues)."""
    assert_allclose(sampled_loop_radius(omega_dt, 0.9, lam), _six_state_radius(omega_dt, 0.9, lam), rtol=1e-12)


def test_scenario_study_rows_are_direct_runs(hexapod):
    """Two mass scales on 2 worker processes give the numbers of direct in-process runs; a value
    the scenario rejects (a negative mass scale) is an error row, the others still run."""
    base = get_scenario("paper-setpoint")
    rows = scenario_study(base, "mass_scale", [0.8, -1.0, 1.2], duration=0.05, workers=2)
    assert [r["mass_scale"] for r in rows] == [0.8, -1.0, 1.2]
    assert "error" in rows[1] and "mass_scale" in rows[1]["error"]
    for row, k in ((rows[0], 0.8), (rows[2], 1.2)):
        ref = base.replace(mass_scale=k).simulation(hexapod).run(0.05).summary()
        assert row["max_abs_leg_error_m"] == ref["max_abs_leg_error_m"] and row["steps"] == ref["steps"] == 50
        assert row["meets_2mm"] is True
