"""Studies on the study engine (:mod:`hexkit.studies.sensitivity`): a scenario study whose rows
are the direct runs' numbers, with an error row for a value the scenario rejects."""

from __future__ import annotations

from hexkit.sim.scenarios import get_scenario
from hexkit.studies.sensitivity import scenario_study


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
