"""Tests of hexkit.model.urdf: the committed URDF is current, the CLI writes it, yourdfpy reads it."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import hexkit as hk
from hexkit.cli import main
from hexkit.model.urdf import write_urdf

REPO = Path(__file__).resolve().parents[2]
EXPECTED_LINKS = (
    {"world", "platform"}
    | {f"platform_sph{i}" for i in range(6)}
    | {f"leg{i}_{part}" for i in range(6) for part in ("cross", "cylinder", "piston", "sph")}
)


def test_committed_urdf_is_current():
    """hexkit/data/srs_hexapod.urdf is byte-for-byte a fresh generate_urdf() (regenerate it with
    ``hexkit urdf --out hexkit/data/srs_hexapod.urdf`` if this fails)."""
    assert hk.model.default_urdf_path().read_text() == hk.generate_urdf()


def test_repo_urdf_symlink_points_at_package_data():
    """urdf/srs_hexapod.urdf (the DESIGN.md location) resolves to the packaged URDF."""
    link = REPO / "urdf" / "srs_hexapod.urdf"
    assert link.resolve() == hk.model.default_urdf_path().resolve()
    assert link.read_text() == hk.generate_urdf()


def test_cli_urdf_writes_generated_urdf(tmp_path):
    """``hexkit urdf --out FILE`` returns 0 and writes exactly generate_urdf()."""
    out = tmp_path / "srs.urdf"
    assert main(["urdf", "--out", str(out)]) == 0
    assert out.read_text() == hk.generate_urdf()
    assert not list(tmp_path.glob("*.tmp")), "write_urdf left its temporary file behind"


def test_cli_urdf_prints_to_stdout(capsys):
    """``hexkit urdf`` without --out prints the URDF to stdout."""
    assert main(["urdf"]) == 0
    assert capsys.readouterr().out == hk.generate_urdf()


def test_generated_urdf_encodes_parameters_losslessly(tmp_path):
    """Numbers survive the text round trip: the platform joint origin parses back to the exact
    neutral height, the upper gimbal origins to the exact joint coordinates."""
    p = hk.SRSParams(upper_radius=1.55, neutral_length=2.7)
    root = ET.fromstring(write_urdf(tmp_path / "x.urdf", p).read_text())
    joints = {j.get("name"): j for j in root.iter("joint")}
    z = float(joints["platform_free"].find("origin").get("xyz").split()[2])
    assert z == p.neutral_height
    for i in range(6):
        xyz = [float(t) for t in joints[f"platform_sph{i}_fixed"].find("origin").get("xyz").split()]
        assert_allclose(xyz, p.upper_joints[i], rtol=0, atol=0)


def test_generated_urdf_has_six_spherical_closures():
    """The URDF has one spherical <loop_joint> per leg joining leg{i}_sph to platform_sph{i}."""
    root = ET.fromstring(hk.generate_urdf())
    loops = [(el.get("name"), el.get("type"), el.find("frame1").get("link"), el.find("frame2").get("link"))
             for el in root.iter("loop_joint")]
    assert loops == [(f"leg{i}_sph", "spherical", f"leg{i}_sph", f"platform_sph{i}") for i in range(6)]


@pytest.fixture
def yourdf():
    """A fresh yourdfpy model per test (update_cfg mutates it)."""
    yourdfpy = pytest.importorskip("yourdfpy")
    return yourdfpy.URDF.load(str(hk.model.default_urdf_path()))


def test_yourdfpy_loads_expected_links(yourdf):
    """yourdfpy (an independent URDF parser) loads the URDF with its 32 expected links and the
    six actuated prismatic joints."""
    assert set(yourdf.link_map) == EXPECTED_LINKS
    prismatic = sorted(n for n, j in yourdf.joint_map.items() if j.type == "prismatic")
    assert prismatic == [f"leg{i}_act" for i in range(6)]
    assert yourdf.joint_map["platform_free"].type == "floating"


def test_yourdfpy_closures_coincide_at_neutral(yourdf):
    """With yourdfpy's own forward kinematics (gimbals at 0, legs at the neutral 2.706 m), each
    closure's two frames coincide to 1e-12 m, at the neutral height 2.39 m +- 0.005."""
    yourdf.update_cfg({f"leg{i}_act": 2.706 for i in range(6)})
    for i in range(6):
        a = yourdf.get_transform(f"leg{i}_sph", "world")[:3, 3]
        b = yourdf.get_transform(f"platform_sph{i}", "world")[:3, 3]
        assert_allclose(a, b, rtol=0, atol=1e-12, err_msg=f"closure leg{i}_sph")
        assert abs(b[2] - 2.39) < 0.005
    assert np.isfinite(yourdf.cfg).all()
