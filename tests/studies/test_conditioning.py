"""Tests of the library behind ``hexkit condition``: pose-set specs, the frozen report, its JSON,
CSV and figure."""

from __future__ import annotations

import csv
import dataclasses
import json
import math

import numpy as np
import pytest

import hexkit as hk
from hexkit.errors import ParameterError, UnknownOptionError
from hexkit.report.outputs import write_condition_csv
from hexkit.studies.conditioning import ConditionReport, condition_report
from hexkit.studies.pose_sets import GridSlice, RandomSet, parse_grid, parse_range, pose_sets


@pytest.fixture(scope="module")
def hexapod():
    return hk.load()


@pytest.fixture(scope="module")
def report(hexapod) -> ConditionReport:
    """A 5 x 3 slice (x, yaw in degrees, z held) and 50 random poses, seeded."""
    sets = pose_sets(["x=-0.4:0.4:5,yaw_deg=-20:20:3,z=0.05"], 50, ["z=-0.2:0.2", "roll=-0.1:0.1"], seed=3)
    return condition_report(hexapod, sets, "setpoint-platform", 1.0, "sync")


def test_parse_grid_converts_degrees_and_keeps_fixed_values():
    """``yaw_deg=-20:20:3`` becomes radians; a single value is held fixed; names say both."""
    g = parse_grid("x=-0.4:0.4:5,yaw_deg=-20:20:3,z=0.05")
    assert g.axes == {"x": (-0.4, 0.4, 5), "yaw": (math.radians(-20), math.radians(20), 3)}
    assert g.fixed == {"z": 0.05} and g.n_poses == 15 and g.name == "grid x-yaw (z=0.05)"
    assert parse_range("pitch_deg=-10:10") == ("pitch", (math.radians(-10), math.radians(10)))


@pytest.mark.parametrize("spec, message", [("x=1:2:3,y=1:2:3,z=1:2:3", "1 or 2"), ("x_deg=0:1:3", "valid choices"),
                                           ("x", "DOF=MIN:MAX:POINTS"), ("z=0.1", "no DOF=MIN:MAX:POINTS")])
def test_bad_grid_specs_are_refused(spec, message):
    """A slice with three axes, degrees on a linear DOF, a bare name or no axis: a named error."""
    with pytest.raises((ParameterError, UnknownOptionError), match=message.replace("[", r"\[")):
        parse_grid(spec)


def test_pose_sets_defaults():
    """With nothing given: the two default slices and 10^4 random poses; ranges alone add the
    default random count; a grid alone has no random set."""
    default = pose_sets()
    assert [type(s) for s in default] == [GridSlice, GridSlice, RandomSet] and default[2].n == 10_000
    assert isinstance(pose_sets(["x=-0.1:0.1:3"], ranges=["z=-0.1:0.1"])[1], RandomSet)
    assert [type(s) for s in pose_sets(["x=-0.1:0.1:3"])] == [GridSlice]


def test_report_is_frozen_and_counts_every_pose(report):
    """The report cannot be changed after the fact; its sets keep every pose (15 + 50), the
    union is their concatenation, and each array has one row per pose."""
    with pytest.raises(dataclasses.FrozenInstanceError):
        report.nominal = "neutral-full"
    assert [len(s.workspace.offsets) for s in report.sets] == [15, 50]
    u = report.union
    assert u.cond.shape == (65,) and u.singular_values.shape == (65, 6)
    for m in u.margins.values():
        assert all(a.shape == (65,) for d in (m.rho, m.rho_loop) for a in d.values())
        assert all(a.shape == (65,) for pair in m.k_bounds.values() for a in pair)


def test_neutral_cond_matches_pinocchio(report, hexapod):
    """cond(G) at neutral from the batched closed-form route equals cond of G from Pinocchio's
    constrained model (an independent route, effectiveness_pinocchio) to 1e-9."""
    pose = hk.model.pose_from_offset(hexapod, np.zeros(6))
    G = hk.effectiveness_pinocchio(hk.model.ConstrainedDynamics(hexapod), pose)
    assert report.neutral.cond[0] == pytest.approx(np.linalg.cond(G), rel=1e-9)


def test_exact_nominal_has_zero_inner_radius(report):
    """With G_n = G (setpoint-full, k = 1) the recursion matrix I - G G_n^-1 vanishes, so rho is
    0 at every pose, in both schemes (algebra; the numbers are rounding, measured up to 3.2e-8
    because G_n is assembled by another route than G, so the bound is 1e-7)."""
    m = report.union.margins["setpoint-full"]
    assert report.union.workspace.reachable.all()
    for s in ("true", "sync"):
        assert np.max(np.abs(m.rho[s])) < 1e-7


def test_json_carries_version_parameters_and_no_nan(report, tmp_path):
    """The JSON has the DESIGN.md keys, hexkit_version and the resolved parameters (the slice in
    radians, the seed); written by hexkit.io it is strict JSON (no NaN)."""
    path = hk.io.write_json(tmp_path / "r.json", report.to_json())
    data = json.loads(path.read_text(), parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert {"neutral", "workspace", "sets", "margin", "hexkit_version", "parameters"} <= set(data)
    assert data["hexkit_version"] == hk.__version__
    p = data["parameters"]
    assert p["sets"][0]["grid"]["axes"]["yaw"] == [math.radians(-20), math.radians(20), 3]
    assert p["sets"][1]["random"]["seed"] == 3 and p["nominal"] == "setpoint-platform"


def test_csv_rows_follow_the_sets(report, tmp_path):
    """One row per pose, neutral first, then the sets in order; unreachable rows are NaN."""
    write_condition_csv(report, tmp_path / "r.csv")
    with open(tmp_path / "r.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["set"] for r in rows] == ["neutral"] + [report.sets[0].name] * 15 + [report.sets[1].name] * 50
    assert all((r["reachable"] == "1") == (r["cond"] != "nan") for r in rows)


def test_unknown_nominal_fails_before_any_work():
    """An unknown G_n is refused with the valid names (before the model is loaded)."""
    with pytest.raises(UnknownOptionError, match="setpoint-platform"):
        condition_report(None, [], "state-full")


def test_condition_figure_is_written(report, tmp_path):
    """plot_condition writes a PNG for a report with a 2-D slice and a random set."""
    from hexkit.report.figures import plot_condition

    assert plot_condition(report, tmp_path / "c.png").read_bytes()[:4] == b"\x89PNG"
