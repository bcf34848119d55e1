"""Tests of ``hexkit condition`` through hexkit.cli.main: outputs, their contract, bad input."""

from __future__ import annotations

import csv
import json

import pytest

from hexkit.cli import main

SMALL = ["condition", "--grid", "x=-0.3:0.3:5,y=-0.3:0.3:5", "--random", "200", "--no-progress"]


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """One small run writing JSON, CSV and PNG (shared read-only by the tests below)."""
    d = tmp_path_factory.mktemp("cond")
    paths = {k: d / f"out.{k}" for k in ("json", "csv", "png")}
    rc = main(SMALL + ["--json", str(paths["json"]), "--csv", str(paths["csv"]), "--plot", str(paths["png"])])
    return rc, paths


def test_small_run_succeeds_and_writes_files(small_run):
    """Exit code 0; the PNG is a PNG."""
    rc, paths = small_run
    assert rc == 0
    assert paths["png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_json_follows_design_contract(small_run):
    """The JSON has the DESIGN.md section 5 keys (neutral cond / sigma_min / sigma_max; workspace
    n_poses, cond_min / median / max) plus the margin fields; neutral cond is 8.05; the pose
    counts add up (25 grid + 200 random, reachable + unreachable) and min <= median <= max."""
    data = json.loads(small_run[1]["json"].read_text())
    n, w = data["neutral"], data["workspace"]
    assert round(n["cond"], 2) == 8.05 and 0 < n["sigma_min"] < n["sigma_max"]
    assert abs(n["rho_true"] - 0.17) < 0.01 and n["rho_true"] < 1
    assert w["n_poses"] == 225 and w["n_reachable"] + w["n_unreachable"] == 225
    assert w["cond_min"] <= w["cond_median"] <= w["cond_max"]
    for key in ("rho_true_max", "rho_sync_max", "k_lower_loop_true", "k_upper_loop_true", "k_upper_true", "k_upper_sync"):
        assert key in w
    assert set(data["margin"]["nominals"]) == {"setpoint-full", "setpoint-platform", "neutral-full", "neutral-platform"}
    assert [s["n_poses"] for s in data["sets"]] == [25, 200]
    assert set(data["reach_m_rad"]) == {"x", "y", "z", "roll", "pitch", "yaw"}
    # Added keys (issue 12): the version and the run's parameters, the options and the resolved sets.
    assert data["hexkit_version"] and data["parameters"]["command"] == "condition"
    rand = data["parameters"]["sets"][1]["random"]
    assert rand["n"] == 200 and rand["seed"] == 0 and rand["ranges"]["yaw"] == [-0.3, 0.3]  # the default range


def test_csv_has_one_row_per_pose(small_run):
    """The CSV has a header with units and one row per pose (neutral + 25 + 200), unreachable
    poses included (reachable = 0, metrics NaN)."""
    with open(small_run[1]["csv"]) as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 226
    assert "x_m" in rows[0] and "yaw_rad" in rows[0] and "sigma_min_per_kg" in rows[0]
    assert round(float(rows[0]["cond"]), 2) == 8.05
    for r in rows:
        assert (r["reachable"] == "1") == (r["cond"] != "nan")


def test_robot_run(tmp_path):
    """``--robot ur5`` analyses the arm's G = M^-1 (exit 0): its condition numbers exceed the
    hexapod's by far, and the hexapod comparison is in the JSON."""
    out = tmp_path / "ur5.json"
    assert main(["condition", "--robot", "ur5", "--random", "100", "--json", str(out), "--no-progress"]) == 0
    data = json.loads(out.read_text())
    assert data["robot"] == "ur5" and data["nv"] == 6 and data["workspace"]["n_poses"] == 100
    assert data["workspace"]["cond_min"] > data["hexapod"]["cond_max"]


@pytest.mark.parametrize("args, message", [
    (["--grid", "x=0.2:0.2:5"], "empty or inverted"),
    (["--grid", "x=0.3:-0.3:5"], "empty or inverted"),
    (["--grid", "x=-0.1:0.1:0"], "points in [2, 10000]"),
    (["--grid", "x=-0.1:0.1"], "MIN:MAX:POINTS"),
    (["--grid", "w=-0.1:0.1:3"], "valid choices"),
    (["--grid", "x=a:b:3"], "numbers"),
    (["--grid", "z=1.0:1.2:5"], "outside the workspace"),
    (["--random", "0"], ">= 1"),
    (["--random", "10", "--range", "yaw_deg=10:-10"], "empty or inverted"),
    (["--robot", "r2d2"], "ur5"),
    (["--nominal", "state-full"], "setpoint-platform"),
    (["--scheme", "naive"], "sync, true"),
    (["--mass-scale", "-1"], "> 0"),
])
def test_bad_input_exits_2_with_a_clear_message(args, message, capsys):
    """Bad input (empty / inverted range, zero points, unknown DOF, robot or option, a pose set
    entirely outside the workspace) exits with code 2 and a one-line error, no traceback."""
    assert main(["condition", "--no-progress"] + args) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


@pytest.mark.slow
def test_verify_margin_upper_true(tmp_path):
    """``--verify-margin`` (true scheme, upper side, coarse bisection) confirms the predicted
    boundary and puts the simulated one within 10 % of it."""
    out = tmp_path / "v.json"
    rc = main(SMALL[:1] + ["--grid", "x=-0.1:0.1:3", "--verify-margin", "--verify-scheme", "true",
                           "--verify-side", "upper", "--verify-tol", "0.03", "--verify-duration", "0.4",
                           "--json", str(out), "--no-progress"])
    assert rc == 0
    (b,) = json.loads(out.read_text())["verification"]["boundaries"]
    assert b["confirmed"] and abs(b["relative_difference_loop"]) < 0.1
