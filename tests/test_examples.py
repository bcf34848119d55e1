"""The example scripts run and agree with the library's own analysis."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_conditioning_example_matches_the_analysis_module():
    """Example 01's hand-computed margin at neutral equals the rho of hexkit.studies.margins.margin_map for the
    set-point platform-only G_n (a second implementation), and cond(G) grows with heave."""
    from hexkit import load
    from hexkit.control.nominal import NominalG
    from hexkit.studies.margins import margin_map
    from hexkit.studies.workspace import sample_workspace

    rows = _load("01_conditioning_along_heave").main(points=5)
    z, cond, _, rho = np.array(rows).T
    assert np.all(np.diff(cond) > 0)
    h = load()
    m = margin_map(h, sample_workspace(h, np.zeros((1, 6))), NominalG("setpoint", "platform"))
    neutral = int(np.argmin(np.abs(z)))
    np.testing.assert_allclose(rho[neutral], m.rho["true"][0], rtol=1e-6)


@pytest.mark.parametrize("duration", [0.3])
def test_custom_trajectory_example_runs(duration):
    """Example 02 runs a user-defined trajectory through the library for each mass scale."""
    out = _load("02_custom_trajectory_study").main(duration=duration, scales=(1.0, 1.5))
    assert [s["steps"] for s in out] == [300, 300]
    # Measured 2.21e-5 and 1.80e-5 m (bounds 1.5x either way: deterministic, seeded noise).
    for s, ref in zip(out, (2.21e-5, 1.80e-5)):
        assert not s["diverged"] and ref / 1.5 < s["max_abs_leg_error_m"] < 1.5 * ref


def test_sample_reference_csv_loads_and_runs():
    """examples/reference_surge_pitch.csv loads through the public API and drives a short run:
    the run's first reference leg lengths are the IK (an independent route) of the file's first
    row, and paper-nominal tracks it without diverging."""
    import hexkit as hk

    path = EXAMPLES / "reference_surge_pitch.csv"
    data = np.loadtxt(path, delimiter=",", comments="#", skiprows=5)  # header on line 5
    series = hk.PoseSeries.from_csv(path)
    np.testing.assert_allclose(series.offset(data[100, 0])[0], data[100, 1:], atol=1e-12)  # a sample is a knot
    hexapod = hk.load()
    result = hk.get_scenario("paper-nominal").replace(trajectory=series).simulation(hexapod).run(0.3)
    first = hk.inverse_kinematics(hexapod, hk.model.pose_from_offset(hexapod, data[0, 1:])).lengths
    np.testing.assert_allclose(result.L_ref[0], first, atol=1e-12)
    summary = result.summary()
    # Measured 3.98e-7 m (the ideal loop, deterministic); the bound allows 2.5x.
    assert not summary["diverged"] and 1e-7 < summary["max_abs_leg_error_m"] < 1e-6
