"""The G_n specification (hexkit.control.nominal): one object used by INDI, the scenarios and the
robustness analysis."""

from __future__ import annotations

import numpy as np
import pytest

import hexkit as hk
from hexkit.control import IndiController
from hexkit.control.nominal import STATIC_NOMINALS, NominalG
from hexkit.errors import ParameterError, UnknownOptionError
from hexkit.model.dynamics import ConstrainedDynamics
from hexkit.sim.scenarios import get_scenario


def test_options_are_checked():
    with pytest.raises(UnknownOptionError, match="G source"):
        NominalG("measured")
    with pytest.raises(UnknownOptionError, match="G model"):
        NominalG("state", "legs")
    with pytest.raises(ParameterError, match="mass_scale"):
        NominalG(mass_scale=0.0)
    with pytest.raises(UnknownOptionError, match="nominal G_n"):
        NominalG.parse("state")
    assert NominalG.parse("setpoint-platform", 1.5) == NominalG("setpoint", "platform", 1.5)


def test_static_analysis_sees_state_as_setpoint():
    assert NominalG("state", "full").static() == NominalG("setpoint", "full")
    assert NominalG("neutral", "platform", 2.0).static() == NominalG("neutral", "platform", 2.0)
    assert set(STATIC_NOMINALS) == {n.static().name for n in (NominalG(s, m) for s in ("state", "neutral")
                                                             for m in ("full", "platform"))}


def test_full_model_is_the_plants_G_and_platform_model_scales_with_one_over_k(hexapod):
    pose = hk.model.pose_from_offset(hexapod, [0.1, -0.2, 0.05, 0.03, -0.02, 0.1])
    # independent route: Pinocchio's constrained solve of the true plant (unit forces give G)
    ref = ConstrainedDynamics(hexapod)
    ref.accelerations(pose, hk.Twist.zero(), np.zeros(6))
    G_pin = ref.effectiveness()
    np.testing.assert_allclose(NominalG("state", "full").evaluator(hexapod)(pose), G_pin, rtol=1e-10,
                               atol=1e-12 * np.abs(G_pin).max())
    # M_p is linear in the platform mass and inertia, so G_s = H^T M_p^-1 H scales with 1 / k
    G1 = NominalG("setpoint", "platform").evaluator(hexapod)(pose)
    G2 = NominalG("setpoint", "platform", 2.0).evaluator(hexapod)(pose)
    np.testing.assert_allclose(G2, G1 / 2.0, rtol=1e-12)


def test_controller_and_scenario_take_the_spec(hexapod):
    spec = NominalG("setpoint", "platform", 1.5)
    c = IndiController(hexapod, nominal=spec)
    assert c.nominal is spec and c.g_source == "setpoint" and c.mass_scale == 1.5
    assert c.name == "INDI (setpoint G, platform model, mass x1.5)"
    assert IndiController(hexapod, g_source="setpoint", g_model="platform", mass_scale=1.5).name == c.name
    with pytest.raises(ParameterError, match="not both"):
        IndiController(hexapod, g_source="neutral", nominal=spec)
    assert get_scenario("paper-mass50").nominal == spec
