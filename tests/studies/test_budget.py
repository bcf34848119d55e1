"""The error budget: its cases (one factor each), its JSON contract, and the CLI."""

from __future__ import annotations

import json

import pytest

from hexkit.cli import main
from hexkit.errors import UnknownOptionError
from hexkit.sim.loops import FACTORS
from hexkit.studies.budget import budget_scenarios, error_budget


@pytest.mark.parametrize("name", ["srs-nominal", "paper-nominal"])
def test_budget_cases_change_one_factor_each(name):
    """A budget of srs-nominal (or of its ideal twin, the same budget): each "removed" case is
    srs-nominal with one factor back at the ideal baseline's value, each "alone" case the
    baseline with only that factor from srs-nominal (the factor copied back restores the
    other loop's scenario exactly). The mass mismatch is skipped: 1.0 in both loops."""
    srs, ideal, baseline, cases, skipped = budget_scenarios(name)
    assert (srs.name, ideal.name) == ("srs-nominal", "paper-nominal")
    assert baseline.mass_scale == 1.0 and baseline.replace(name=ideal.name) == ideal
    assert [f.name for f, _, _ in cases] == [f.name for f in FACTORS if f.name != "mass mismatch"]
    assert list(skipped) == ["mass mismatch"]
    for f, removed, alone in cases:
        assert f.copy(removed, srs).replace(name=srs.name) == srs, f.name
        assert f.copy(alone, baseline).replace(name=baseline.name) == baseline, f.name
        assert removed != srs.replace(name=removed.name) and alone != baseline.replace(name=alone.name)


def test_mass_budget_has_an_exact_mass_baseline():
    """srs-mass50's budget compares against paper-mass50 with an exact model mass, and lists
    the mass mismatch as a factor; PID budgets skip the Eq. 17 factors."""
    srs, ideal, baseline, cases, _ = budget_scenarios("srs-mass50")
    assert ideal.name == "paper-mass50" and ideal.mass_scale == 1.5 and baseline.mass_scale == 1.0
    assert "mass mismatch" in [f.name for f, _, _ in cases]
    _, _, _, cases, skipped = budget_scenarios("srs-pid-nominal")
    assert {"gains", "feed-forward"} <= set(skipped) and "gains" not in [f.name for f, _, _ in cases]


def test_budget_of_an_unpaired_scenario_is_refused():
    with pytest.raises(UnknownOptionError, match="budget scenario"):
        budget_scenarios("realistic-sync")


def test_short_budget_json_contract():
    """A 0.2 s budget in-process: the JSON has the contract's keys, the whole is the srs run,
    and each factor's effect is whole - removed and alone - baseline."""
    b = error_budget("srs-nominal", duration=0.2, workers=0)
    j = b.to_json()
    assert j["scenario"] == "srs-nominal" and j["max_abs_leg_error_m"] == b.whole["max_abs_leg_error_m"]
    assert j["ideal_max_abs_leg_error_m"] == b.ideal["max_abs_leg_error_m"]
    names = [f["name"] for f in j["factors"]]
    assert names == [f.name for f in FACTORS if f.name != "mass mismatch"]
    for f, row in zip(j["factors"], b.rows):
        assert f["effect_removed_m"] == pytest.approx(j["max_abs_leg_error_m"] - f["removed_max_abs_leg_error_m"])
        assert f["effect_alone_m"] == pytest.approx(f["alone_max_abs_leg_error_m"] - j["baseline_max_abs_leg_error_m"])
    json.dumps(j)  # serialisable
    assert "sum of effects" in b.table()


def test_budget_cli_writes_json_and_plot(tmp_path, capsys):
    """`hexkit budget` prints the table and writes the JSON and the tornado chart; a bad name
    exits 2 before running anything."""
    j, p = tmp_path / "b.json", tmp_path / "b.png"
    assert main(["budget", "--scenario", "srs-pid-nominal", "--duration", "0.05", "--workers", "0", "--json", str(j),
                 "--plot", str(p), "--no-progress"]) == 0
    assert "error budget of srs-pid-nominal" in capsys.readouterr().out
    obj = json.loads(j.read_text())
    assert obj["scenario"] == "srs-pid-nominal" and obj["factors"] and p.stat().st_size > 10_000
    assert main(["budget", "--scenario", "nope"]) == 2
    assert "nope" in capsys.readouterr().err
