"""A cueing run in the viewer: `hexkit cue --simulate --run-out` saves the run with the
aircraft's and the platform's cues at the pilot's head, and the replay viewer plots them."""

from __future__ import annotations

import numpy as np
import pytest
import viser
from numpy.testing import assert_allclose

from hexkit.cli import main
from hexkit.sim.results import SimResult
from hexkit.viewer.panels import CUE_KEYS
from hexkit.viewer.replay import ReplayViewer
from hexkit.viewer.visuals import load_visuals


@pytest.fixture(scope="module")
def cue_run(tmp_path_factory):
    """2 s of a hand-made surge pulse (at rest, then +1 m/s^2 for 1 s) cued and simulated on
    srs-setpoint, saved with --run-out."""
    d = tmp_path_factory.mktemp("cue")
    t = np.arange(0.0, 2.0 + 1e-9, 0.01)
    fx = np.where((t > 0.3) & (t < 1.3), 1.0, 0.0)
    rows = np.column_stack([t, fx, 0 * t, -9.81 + 0 * t, 0 * t, 0 * t, 0 * t])
    src = d / "pulse.csv"
    np.savetxt(src, rows, delimiter=",", header="t,fx,fy,fz,p,q,r", comments="")
    run = d / "run.npz"
    assert main(["cue", "--input", str(src), "--out", str(d / "ref.csv"), "--simulate", "--scenario", "srs-setpoint",
                 "--run-out", str(run)]) == 0
    return SimResult.load(run), t, fx


def test_run_carries_the_cues(cue_run):
    """The saved run has the four cue arrays, one row per sample; the aircraft's is the input
    interpolated to the run's times (surge 0 then 1 m/s^2, heave -9.81), and the platform's
    resting specific force is 1 g, down, at the start."""
    r, t, fx = cue_run
    assert all(k in r.extras and r.extras[k].shape == (r.steps, 3) for k in CUE_KEYS)
    assert_allclose(r.extras["cue_aircraft_specific_force"][:, 0], np.interp(r.t, t, fx), atol=1e-12)
    assert_allclose(r.extras["cue_aircraft_specific_force"][:, 2], -9.81, atol=1e-12)
    assert_allclose(r.extras["cue_platform_specific_force"][0], [0, 0, -9.81], atol=0.05)


def test_replay_plots_the_cues(cue_run, hexapod):
    """The replay viewer of a cueing run has the cue plots and fills them (aircraft dashed and
    platform solid, three axes each); a plain run has none."""
    r, _, _ = cue_run
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        v = ReplayViewer(server, hexapod, r, load_visuals(hexapod), start_paused=True)
        assert v.cue_plots is not None
        v.seek(r.t[-1])
        v.render()
        force = v.cue_plots.force.data
        assert len(force) == 7 and force[0].size > 10
        assert_allclose(force[3], -9.81, atol=1e-9)  # aircraft z, z-down: -1 g
        v.stop()
        plain = SimResult(**{**r.__dict__, "extras": {}})
        v2 = ReplayViewer(server, hexapod, plain, load_visuals(hexapod), start_paused=True)
        assert v2.cue_plots is None
        v2.stop()
    finally:
        server.stop()


def test_run_out_needs_simulate(tmp_path, capsys):
    src = tmp_path / "a.csv"
    src.write_text("t,fx,fy,fz,p,q,r\n0,0,0,-9.81,0,0,0\n0.01,0,0,-9.81,0,0,0\n0.02,0,0,-9.81,0,0,0\n0.03,0,0,-9.81,0,0,0\n")
    assert main(["cue", "--input", str(src), "--out", str(tmp_path / "r.csv"), "--run-out", str(tmp_path / "x.npz")]) == 2
    assert "--simulate" in capsys.readouterr().err
