"""Tests of hexkit.model.params: SRS geometry derived from the parameters, and validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import hexkit as hk


def test_neutral_height_matches_published_srs_figure():
    """SRSParams.neutral_height is the published SRS neutral height, 2.39 m +- 0.005 m.

    Reference: the published SIMONA figure quoted in DESIGN.md section 1 (2.39 m, two decimals,
    hence the 5 mm tolerance).
    """
    h = hk.SRSParams().neutral_height
    assert abs(h - 2.39) < 0.005, f"neutral height {h:.4f} m"


def test_neutral_height_is_pythagoras_of_every_leg():
    """At neutral height every leg (lower joint -> upper joint raised by h) has the neutral length.

    Reference: |p_i + h e_z - b_i| recomputed here from the joint coordinates.
    """
    p = hk.SRSParams()
    S = p.upper_joints + [0.0, 0.0, p.neutral_height] - p.lower_joints
    assert_allclose(np.linalg.norm(S, axis=1), p.neutral_length, rtol=0, atol=1e-12)


def test_joint_layout_matches_table_1():
    """Joints lie on the Table 1 radii, pairs have the Table 1 chords, and pair half-angles are
    the DESIGN.md values 3.58 deg (upper) and 10.48 deg (lower), given to 2 decimals."""
    p = hk.SRSParams()
    up, lo = p.upper_joints, p.lower_joints
    assert_allclose(np.linalg.norm(up[:, :2], axis=1), 1.6, rtol=0, atol=1e-12)
    assert_allclose(np.linalg.norm(lo[:, :2], axis=1), 1.65, rtol=0, atol=1e-12)
    assert_allclose(np.linalg.norm(up[0::2] - up[1::2], axis=1), 0.2, rtol=0, atol=1e-12)
    # lower pair k holds the joints of legs 2k+1 and 2k+2 (mod 6)
    assert_allclose(np.linalg.norm(lo[1::2] - np.roll(lo, -1, axis=0)[1::2], axis=1), 0.6, rtol=0, atol=1e-12)
    ang_up = np.degrees(np.arctan2(up[:, 1], up[:, 0]))
    ang_lo = np.degrees(np.arctan2(lo[:, 1], lo[:, 0]))
    assert_allclose(ang_up[:2], [-3.58, 3.58], atol=0.005)
    assert_allclose(ang_lo[1:3], [60 - 10.48, 60 + 10.48], atol=0.005)


def test_joint_layout_is_120_degree_symmetric():
    """Rotating the joint layout by +120 deg about z maps the joints of leg i onto those of leg
    i + 2 (mod 6), upper and lower alike."""
    p = hk.SRSParams()
    c, s = math.cos(2 * math.pi / 3), math.sin(2 * math.pi / 3)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    perm = (np.arange(6) + 2) % 6
    assert_allclose((p.upper_joints @ Rz.T), p.upper_joints[perm], rtol=0, atol=1e-12)
    assert_allclose((p.lower_joints @ Rz.T), p.lower_joints[perm], rtol=0, atol=1e-12)


def test_platform_inertia_uses_aerospace_ixz_sign():
    """The inertia tensor entry (0, 2) is -I_xz (assumed aerospace convention, DESIGN.md)."""
    I = hk.SRSParams().platform_inertia
    assert_allclose(I, [[7000, 0, -500], [0, 7000, 0], [-500, 0, 8000]], rtol=0, atol=0)


def test_replace_returns_changed_copy():
    """replace() changes only the named field and leaves the original untouched."""
    p = hk.SRSParams()
    q = p.replace(platform_mass=1000.0)
    assert (p.platform_mass, q.platform_mass) == (3200.0, 1000.0)
    assert q.replace(platform_mass=3200.0) == p


@pytest.mark.parametrize(
    "field, value",
    [
        ("platform_mass", 0.0),
        ("piston_mass", -120.0),
        ("cylinder_mass", 0.0),
        ("piston_inertia", -1.0),
        ("cylinder_axial_inertia", 0.0),
        ("upper_radius", 0.0),
        ("lower_radius", -1.65),
        ("upper_spacing", 0.0),
        ("min_length", 0.0),
        ("max_length", -3.281),
        ("neutral_length", 0.0),
        ("platform_mass", float("nan")),
        ("platform_ixx", float("inf")),
    ],
)
def test_non_positive_field_raises_parameter_error(field, value):
    """A non-positive or non-finite mass, inertia, radius or stroke gives ParameterError naming
    the field."""
    with pytest.raises(hk.ParameterError, match=rf"^{field}: must be (a finite number|> 0)") as info:
        hk.SRSParams(**{field: value})
    assert info.value.field == field


@pytest.mark.parametrize("min_length, max_length", [(3.0, 3.0), (3.3, 3.281)])
def test_min_length_not_below_max_raises(min_length, max_length):
    """min_length >= max_length gives ParameterError naming min_length."""
    with pytest.raises(hk.ParameterError, match=r"^min_length: .* must be < max_length"):
        hk.SRSParams(min_length=min_length, max_length=max_length)


@pytest.mark.parametrize("neutral", [2.0, 2.131, 3.281, 3.5])
def test_neutral_outside_stroke_raises(neutral):
    """A neutral length outside (or on the edge of) the stroke gives ParameterError naming
    neutral_length."""
    with pytest.raises(hk.ParameterError, match=r"^neutral_length: .* is outside the stroke"):
        hk.SRSParams(neutral_length=neutral)


def test_spacing_wider_than_diameter_raises():
    """A pair chord at least the gimbal diameter gives ParameterError naming the spacing."""
    with pytest.raises(hk.ParameterError, match=r"^lower_spacing: chord 3.3 m must be < lower diameter"):
        hk.SRSParams(lower_spacing=3.3)


def test_unrealisable_inertia_raises():
    """An inertia tensor violating the triangle inequality gives ParameterError (platform_ixz)."""
    with pytest.raises(hk.ParameterError, match=r"^platform_ixz: platform inertia tensor is not physically"):
        hk.SRSParams(platform_izz=20000.0)


def test_neutral_shorter_than_horizontal_offset_raises():
    """A neutral leg shorter than the horizontal joint offset (no neutral pose) is rejected."""
    with pytest.raises(hk.ParameterError, match=r"^neutral_length: .* shorter than the horizontal joint offset"):
        hk.SRSParams(min_length=0.8, neutral_length=1.0)


def test_replace_validates_again():
    """replace() re-runs validation."""
    with pytest.raises(hk.ParameterError, match=r"^platform_mass:"):
        hk.SRSParams().replace(platform_mass=-1.0)


@pytest.mark.parametrize("field", ["prismatic_viscous", "prismatic_coulomb", "gimbal_viscous", "gimbal_coulomb"])
def test_negative_friction_raises(field):
    """A negative friction coefficient gives ParameterError naming the field."""
    with pytest.raises(hk.ParameterError, match=rf"^{field}: must be >= 0"):
        hk.FrictionParams(**{field: -1.0})


def test_zero_smoothing_velocity_raises():
    """A zero Coulomb smoothing velocity gives ParameterError naming it."""
    with pytest.raises(hk.ParameterError, match=r"^smoothing_velocity: must be > 0"):
        hk.FrictionParams(smoothing_velocity=0.0)
