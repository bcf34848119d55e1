"""The viewer without a browser: visuals, scene poses, the simulation runner, replay, the
command line. Servers listen on loopback with port 0 (a free port) and are always stopped."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from conftest import SMALL_PLATFORM
from numpy.testing import assert_allclose

import hexkit as hk
from hexkit.cli import main as cli_main
from hexkit.model.kinematics import inverse_kinematics, pose_from_offset
from hexkit.model.urdf import write_urdf
from hexkit.motion.trajectories import sample_leg_reference
from hexkit.sim.results import SimResult
from hexkit.sim.scenarios import SCENARIOS, get_scenario
from hexkit.viewer.app import main as app_main
from hexkit.viewer.presets import NOISE, TRAJECTORIES, mass_scale_range, speed_range
from hexkit.viewer.runner import SimulationRunner
from hexkit.viewer.scene import HexapodScene, force_colours, wxyz_from_rotation
from hexkit.viewer.state import RunnerSettings

viser = pytest.importorskip("viser")

# From hexkit.model.urdf: cylinder visual centre 0.65 m above the lower gimbal, piston visual centre
# 0.8 m below the upper gimbal, both on the leg axis.
CYLINDER_CENTRE, PISTON_CENTRE = 0.65, 0.8


def test_visuals_cover_the_srs_urdf(hexapod, visuals):
    """Every SRS visual is read, with the right role: base plate static, 6 cylinders and 6
    pistons on legs 0-5, the platform disc and cockpit on the platform."""
    roles = [v.role for v in visuals]
    assert roles.count("static") == 1 and roles.count("leg") == 12 and roles.count("body") == 2
    legs = sorted(v.leg for v in visuals if v.role == "leg")
    assert legs == sorted(list(range(6)) * 2)
    assert {v.link for v in visuals if v.role == "body"} == {"platform"}
    assert len({v.key for v in visuals if v.role == "leg"}) == 2  # two batched groups


def test_scene_poses_legs_on_the_ik_leg_axes(hexapod, visuals, server):
    """The batched leg visuals sit where the analytic IK puts the legs (Pinocchio FK of the
    closed configuration against b_i + 0.65 s_i and upper_i - 0.8 s_i), the universal-joint
    crosses on the lower gimbals b_i, and the platform node at the pose."""
    scene = HexapodScene(server.scene, hexapod, visuals)
    pose = pose_from_offset(hexapod, [0.12, -0.05, 0.08, 0.04, -0.03, 0.1])
    writes = scene.update(pose, np.zeros(6), pose)
    assert writes == 10
    legs = inverse_kinematics(hexapod, pose)
    b = hexapod.geometry.lower_joints
    expected = {round(CYLINDER_CENTRE, 3): b + CYLINDER_CENTRE * legs.units,
                round(PISTON_CENTRE, 3): legs.upper_world - PISTON_CENTRE * legs.units, 0.0: b}
    groups = scene.leg_instance_positions()
    assert len(groups) == 3
    matched = 0
    for positions in groups:
        for centres in expected.values():
            if np.allclose(positions, centres, atol=1e-12):
                matched += 1
    assert matched == 3
    position, wxyz = scene.body_pose("platform")
    assert_allclose(position, pose.position, atol=1e-14)
    assert_allclose(np.abs(wxyz @ wxyz_from_rotation(pose.rotation)), 1.0, atol=1e-14)


def test_spherical_joint_balls_sit_on_the_upper_gimbals(hexapod):
    """The drawn spherical joints, placed from the platform frame, are at the IK's upper gimbal
    centres for a non-neutral pose."""
    import pinocchio as pin

    from hexkit.model.kinematics import configuration
    from hexkit.viewer.visuals import joint_visuals

    pose = pose_from_offset(hexapod, [0.1, 0.05, -0.04, 0.03, 0.0, -0.08])
    data = hexapod.model.createData()
    pin.framesForwardKinematics(hexapod.model, data, configuration(hexapod, pose)[0])
    balls = [v for v in joint_visuals(hexapod) if v.role == "body"]
    assert len(balls) == 6
    centres = np.array([(data.oMf[v.frame_id] * v.T_link_visual).translation for v in balls])
    assert_allclose(centres, inverse_kinematics(hexapod, pose).upper_world, atol=1e-12)


def test_error_ghost_magnifies_the_pose_error(hexapod, visuals, server):
    """The error ghost sits at the reference moved by N times the error: position
    p_ref + N (p - p_ref), rotation angle N times the error angle about the same axis; N = 1
    is the actual pose. Shown, it costs 2 more handle writes."""
    from hexkit.viewer.scene import magnified_pose

    ref = pose_from_offset(hexapod, [0.1, 0.0, 0.05, 0.0, 0.02, 0.0])
    actual = pose_from_offset(hexapod, [0.1 + 2e-6, -1e-6, 0.05, 3e-6, 0.02, 0.0])
    one = magnified_pose(ref, actual, 1.0)
    assert_allclose(one.position, actual.position, atol=1e-15)
    assert_allclose(one.rotation, actual.rotation, atol=1e-14)
    big = magnified_pose(ref, actual, 1e4)
    assert_allclose(big.position - ref.position, 1e4 * (actual.position - ref.position), rtol=1e-9, atol=1e-15)
    import pinocchio as pin

    w_small = pin.log3(ref.rotation.T @ actual.rotation)
    assert_allclose(pin.log3(ref.rotation.T @ big.rotation), 1e4 * w_small, rtol=1e-7, atol=1e-12)
    scene = HexapodScene(server.scene, hexapod, visuals)
    scene.error_ghost_visible, scene.error_gain = True, 1e4
    assert scene.update(actual, np.zeros(6), ref) == 12
    position, wxyz = scene.error_ghost_pose()
    assert_allclose(position, big.position, atol=1e-12)
    assert_allclose(np.abs(wxyz @ wxyz_from_rotation(big.rotation)), 1.0, atol=1e-12)
    scene.error_ghost_visible = False
    assert scene.update(actual, np.zeros(6), ref) == 10


def test_leg_and_pose_tables(hexapod):
    """The per-leg table gives length, stroke use, error and force of each leg; the pose table
    the offsets from neutral of actual and reference and their difference."""
    from hexkit.viewer.panels import legs_markdown, pose_markdown

    g = hexapod.geometry
    pose = pose_from_offset(hexapod, [0.1, 0.0, 0.05, 0.0, np.radians(2.0), 0.0])
    L = inverse_kinematics(hexapod, pose).lengths
    L_ref = L + np.array([1e-6, 0, 0, 0, 0, -2e-3])
    F = np.array([1e4, -2e4, 0, 0, 0, 3.5e4])
    legs = legs_markdown(L, L_ref, F, g.min_length, g.max_length).splitlines()
    lo, hi = np.broadcast_to(g.min_length, (6,)), np.broadcast_to(g.max_length, (6,))
    use0 = 100 * (L[0] - lo[0]) / (hi[0] - lo[0])
    assert legs[2] == f"| 0 | {L[0]:.4f} | {use0:.1f} | +0.0010 | +10.00 |"
    assert legs[7].endswith("| -2.0000 | +35.00 |")
    neutral = pose_from_offset(hexapod, np.zeros(6))
    rows = pose_markdown(pose, neutral, neutral).splitlines()
    assert rows[2] == "| x [mm] | +100.000 | +0.000 | +1.00e+02 |"
    assert rows[6].startswith("| pitch [deg] | +2.000 |") and rows[6].endswith("| +2.00e+00 |")


def test_camera_presets(hexapod):
    """Base-frame presets ignore the platform; the pilot's eye rides with the platform pose."""
    from hexkit.viewer.display import CAMERA_PRESETS, camera_for

    neutral = pose_from_offset(hexapod, np.zeros(6))
    moved = pose_from_offset(hexapod, [0.2, -0.1, 0.05, 0.0, 0.0, 0.3])
    assert_allclose(camera_for("Top", moved)[0], CAMERA_PRESETS["Top"][0])
    eye0, target0 = camera_for("Pilot's eye", neutral)
    eye1, target1 = camera_for("Pilot's eye", moved)
    assert_allclose(eye1, moved.position + moved.rotation @ neutral.rotation.T @ (eye0 - neutral.position), atol=1e-12)
    assert_allclose(np.linalg.norm(target1 - eye1), np.linalg.norm(target0 - eye0), rtol=1e-12)


class _FakeCamera:
    def __init__(self):
        self.position, self.look_at, self.up_direction = np.array([5.0, -5.0, 3.0]), np.zeros(3), np.zeros(3)


def test_follow_platform_moves_the_cameras(hexapod, visuals, server, monkeypatch):
    """With Follow platform on, each browser's camera translates with the platform origin; in
    the pilot's eye it rides rigidly with the platform pose."""
    from types import SimpleNamespace

    from hexkit.viewer.display import DisplayControls, camera_for

    scene = HexapodScene(server.scene, hexapod, visuals)
    display = DisplayControls(server, scene)
    client = SimpleNamespace(camera=_FakeCamera())
    monkeypatch.setattr(server, "get_clients", lambda: {1: client})
    p0 = pose_from_offset(hexapod, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    p1 = pose_from_offset(hexapod, [0.2, -0.1, 0.05, 0.0, 0.02, 0.1])
    display.drawn(p0)
    display.drawn(p1)
    assert_allclose(client.camera.position, [5.0, -5.0, 3.0])  # follow is off
    display.follow.value = True
    display.drawn(p0)
    display.drawn(p1)
    assert_allclose(client.camera.position, np.array([5.0, -5.0, 3.0]) + p1.position - p0.position, atol=1e-12)
    display.preset = "Pilot's eye"
    display.drawn(p0)
    assert_allclose(client.camera.position, camera_for("Pilot's eye", p0)[0], atol=1e-12)
    assert_allclose(client.camera.look_at, camera_for("Pilot's eye", p0)[1], atol=1e-12)
    display.close()


def test_scene_builds_for_another_urdf(tmp_path, server):
    """A differently sized platform following the closure convention draws and poses too."""
    path = write_urdf(tmp_path / "small.urdf", hk.SRSParams(**SMALL_PLATFORM))
    small = hk.load(path)
    scene = HexapodScene(server.scene, small)
    pose = pose_from_offset(small, [0.05, 0.02, -0.03, 0.0, 0.02, 0.0])
    scene.update(pose)
    assert_allclose(scene.body_pose("platform")[0], pose.position, atol=1e-14)
    scene.remove()


def test_force_colours_blend_and_saturate():
    """Zero force keeps the base colour; +scale is red, -scale blue; beyond saturates."""
    base = np.array([100.0, 100.0, 100.0])
    c = force_colours(base, np.array([0.0, 3e4, -3e4, 9e4, -9e4, 1.5e4]), 3e4)
    assert c.dtype == np.uint8 and c.shape == (6, 3)
    assert_allclose(c[0], base)
    assert c[1, 0] > 200 and c[1, 2] < 50  # red
    assert c[2, 2] > 200 and c[2, 0] < 50  # blue
    assert_allclose(c[3], c[1]) and assert_allclose(c[4], c[2])
    assert_allclose(c[5], np.round(0.5 * base + 0.5 * np.array([230, 40, 30])))


def test_runner_steps_at_fixed_dt_and_publishes(hexapod):
    """advance(n) takes n steps of sim.dt; the snapshot carries the state, cond(G) and a
    decimated plot window; closure residual stays tiny."""
    runner = SimulationRunner(hexapod)
    snap = runner.advance(120)
    assert snap.steps == 120
    assert_allclose(snap.t, 119 * runner.simulation.dt, rtol=1e-12)
    assert snap.running and not snap.diverged
    assert 7.0 < snap.cond_G < 10.0  # SRS neutral cond(G) ~8 (DESIGN.md section 3)
    assert snap.max_residual < 1e-8
    t, err, F = runner.history()
    assert t.size == 120 // 17 and err.shape == (t.size, 6) and F.shape == (t.size, 6)
    assert np.all(np.diff(t) > 0)


def test_runner_switches_mass_noise_and_scenario(hexapod):
    """Requests change the running simulation without resetting it (mass, noise) or restart it
    (scenario: which brings its own controller, mass and sensor)."""
    runner = SimulationRunner(hexapod)
    runner.advance(50)
    runner.request(mass_scale=1.5)
    snap = runner.advance(10)
    assert runner.simulation.controller.mass_scale == 1.5 and snap.steps == 60
    assert "mass x1.5" in snap.controller_name and runner.scenario.mass_scale == 1.5
    runner.request(noise=True)
    snap = runner.advance(10)
    assert runner.simulation.sensor_params.noise_std == NOISE["noise_std"] and snap.steps == 70
    assert snap.max_abs_error < 1e-3 and "noise 1 um rms" in snap.sensor
    runner.request(scenario="ndi-mass50")
    snap = runner.advance(5)
    assert snap.steps == 5 and snap.generation == 1
    assert snap.settings.mass_scale == 1.5 and snap.controller_name == "NDI (mass x1.5)"
    assert not snap.settings.noise and runner.simulation.sensor_params == get_scenario("ndi-mass50").sensor
    runner.request(scenario="realistic-sync")  # a noisy scenario turns noise on
    snap = runner.advance(1)
    assert snap.settings.noise and runner.simulation.sensor_params == get_scenario("realistic-sync").sensor


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_every_scenario_runs_its_own_controller(hexapod, name):
    """Started with a scenario, or switched to it, the runner runs what ``hexkit simulate`` runs:
    the controller text (``Simulation.controller.name``, simulate's meta "controller"), the
    sensor, actuator and mass of ``scenario.simulation(hexapod)``."""
    expected = get_scenario(name).simulation(hexapod)
    first = "pid-nominal" if name != "pid-nominal" else "paper-nominal"
    started = SimulationRunner(hexapod, RunnerSettings(scenario=name))
    switched = SimulationRunner(hexapod, RunnerSettings(scenario=first))
    switched.advance(3)
    switched.request(scenario=name)
    for runner in (started, switched):
        snap = runner.advance(20)
        sim = runner.simulation
        assert snap.controller_name == expected.controller.name
        assert f"controller {expected.controller.name};" in runner.describe()
        assert runner.scenario is get_scenario(name)  # unchanged: the very preset
        assert sim.sensor_params == expected.sensor_params and sim.actuator_params == expected.actuator_params
        assert getattr(sim.controller, "mass_scale", None) == getattr(expected.controller, "mass_scale", None)
        assert sim.meta == expected.meta and (snap.steps == 20 or snap.diverged)


def test_diverging_scenario_diverges_when_simulate_does(hexapod, tmp_path):
    """realistic-unsync stops in the viewer's runner at the simulated time, and with the
    message, of ``hexkit simulate`` (``Simulation.run``); the readouts then quote the state the
    message quotes."""
    import json

    assert cli_main(["simulate", "--scenario", "realistic-unsync", "--duration", "0.3",
                     "--json", str(tmp_path / "run.json")]) == 1  # 1: diverged
    simulated = json.loads((tmp_path / "run.json").read_text())
    result = get_scenario("realistic-unsync").simulation(hexapod).run(1.0)
    assert result.diverged and simulated["message"] == result.message
    runner = SimulationRunner(hexapod, RunnerSettings(scenario="realistic-unsync"))
    snap = runner.advance(2000)
    assert snap.diverged == result.message
    assert snap.t == pytest.approx(float(result.t[-1]), abs=1e-12)
    quoted = float(result.message.split("leg error ")[1].split(" mm")[0])
    assert 1e3 * snap.max_abs_error == pytest.approx(quoted, abs=0.05)


def test_every_preset_trajectory_stays_in_the_stroke(hexapod):
    """The GUI's trajectories keep every leg inside its stroke over 10 s."""
    times = np.linspace(0.0, 10.0, 2001)
    for name, trajectory in TRAJECTORIES.items():
        if trajectory is not None:
            sample_leg_reference(hexapod, trajectory, times)  # raises StrokeError otherwise




@pytest.mark.parametrize("changes", [
    {"mass_scale": float("nan")}, {"mass_scale": 10.0}, {"speed": -1.0}, {"speed": 3.0}, {"controller": "LQR"},
    {"scenario": "nope"}, {"trajectory": "zigzag"}, {"noise": "yes"}, {"colour": 1},
])
def test_runner_rejects_invalid_values(hexapod, changes):
    """Invalid requests raise a HexkitError naming the problem (and, for numbers, the range the
    GUI widget has) and change nothing."""
    runner = SimulationRunner(hexapod)
    before = runner.snapshot().settings
    with pytest.raises(hk.HexkitError) as info:
        runner.request(**changes)
    key = next(iter(changes))
    if key in ("mass_scale", "speed"):
        assert (mass_scale_range() if key == "mass_scale" else speed_range()).text() in str(info.value)
    assert runner.advance(1).settings == before


def test_runner_divergence_pauses_and_keeps_state(hexapod):
    """A diverging step pauses the run, keeps the last good state, tells the listeners; Reset
    starts over."""
    runner = SimulationRunner(hexapod)
    runner.advance(20)
    events = []
    runner.add_listener(lambda kind, msg: events.append((kind, msg)))
    x_before = runner.simulation.x.copy()
    runner.simulation.divergence_limit = 1e-12  # any error now counts as divergence
    snap = runner.advance(10)
    assert not snap.running and "diverged" in snap.diverged and snap.steps == 20
    assert events and events[0][0] == "diverged"
    assert_allclose(runner.simulation.x, x_before, rtol=0, atol=0)
    runner.simulation.divergence_limit = 0.1
    runner.request(reset=True, running=True)
    snap = runner.advance(5)
    assert snap.running and not snap.diverged and snap.steps == 5


def test_runner_keeps_running_when_a_change_cannot_be_applied(hexapod, monkeypatch):
    """A trajectory that starts outside the stroke is refused with an "error" event; the
    current run goes on unchanged."""
    from hexkit.motion.trajectories import Sine
    from hexkit.viewer import presets

    monkeypatch.setitem(presets.TRAJECTORIES, "too high", Sine("z", 2.0, 0.5, phase=np.pi / 2))
    runner = SimulationRunner(hexapod)
    runner.advance(10)
    events = []
    runner.add_listener(lambda kind, msg: events.append((kind, msg)))
    runner.request(trajectory="too high", speed=0.5)
    snap = runner.advance(10)
    assert events and events[0][0] == "error" and "stroke" in events[0][1]
    assert snap.steps == 20 and snap.generation == 0 and snap.running
    assert snap.settings.trajectory != "too high" and snap.settings.speed == 0.5


class _ManualClock:
    """A wall clock the test moves by hand [s]."""

    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_runner_thread_follows_its_clock_and_never_runs_ahead(hexapod):
    """In its thread the simulation catches up with speed x clock time and stops there: with the
    clock held, sim time stays within one step of 0.5 x clock; moving the clock moves it on, and
    the next publishing period shows it. (A manual clock: the property does not depend on how
    fast this machine is.)"""
    clock = _ManualClock()
    runner = SimulationRunner(hexapod, RunnerSettings(speed=0.5), clock=clock)
    dt = runner.simulation.dt
    runner.start()
    try:
        for now in (0.1, 0.25):
            clock.now = now
            _wait(lambda: runner.simulation.t >= 0.5 * now - 0.5 * dt, timeout=60.0)
            time.sleep(0.2)  # the thread had time to run ahead if it would
            assert 0.5 * now - 0.5 * dt <= runner.simulation.t <= 0.5 * now + dt
            clock.now += runner.publish_period  # due to publish (and 8 more steps due)
            # The snapshot's t is that of the last step taken, one dt behind the state.
            _wait(lambda: runner.snapshot().t >= 0.5 * now - 1.5 * dt, timeout=60.0)
    finally:
        runner.stop()
    assert not runner.alive


def _wait(predicate, timeout: float = 5.0):
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.01)


def test_live_viewer_widgets_show_what_runs(hexapod, visuals, server):
    """Typing into a number box sends every prefix ("0" before "0.5"): a value out of range
    that is soon replaced by a valid one changes nothing; valid values (mass, speed) reach the
    runner and stay in the widget; one still out of range after the grace period puts the
    widget back to the value in effect with a message naming the widget's own range."""
    from hexkit.viewer.live import LiveViewer

    viewer = LiveViewer(server, hexapod, visuals=visuals, start_paused=True)
    try:
        for field in (viewer.mass_input, viewer.speed_input, viewer.force_input):
            field.grace = 0.05
        viewer.mass.value = 0.0  # the "0" of "0.5"
        viewer.mass.value = 0.5
        time.sleep(0.2)
        assert viewer.runner.advance(0).settings.mass_scale == 0.5 and viewer.mass.value == 0.5
        assert "mass x0.5" in viewer.runner.snapshot().controller_name and not viewer.mass_input.messages
        viewer.refresh_panels()
        assert "| scenario | paper-nominal (changed) |" in viewer.readouts.content
        viewer.mass.value = 0.3
        assert viewer.runner.advance(0).settings.mass_scale == 0.3 and viewer.mass.value == 0.3
        for bad in (1e9, float("nan"), 0.1):
            viewer.mass.value = bad
            _wait(lambda: viewer.mass.value == 0.3)
            assert viewer.runner.advance(0).settings.mass_scale == 0.3
        assert len(viewer.mass_input.messages) == 3
        assert all("0.25 to 2" in m and "kept 0.3" in m for m in viewer.mass_input.messages)
        viewer.speed.value = 1.5
        assert viewer.runner.advance(0).settings.speed == 1.5 and viewer.speed.value == 1.5
        viewer.speed.value = 4.0
        _wait(lambda: viewer.speed.value == 1.5)
        assert "0.1 to 2" in viewer.speed_input.messages[-1] and viewer.runner.advance(0).settings.speed == 1.5
        for bad in (0.0, -5.0):  # both refused, both with a message
            viewer.force_scale.value = bad
            _wait(lambda: viewer.force_scale.value == 30.0)
        assert len(viewer.force_input.messages) == 2 and viewer.scene.force_scale == 3e4
        viewer.scenario.value = "ndi-mass50"  # brings its own mass into the GUI
        assert viewer.mass.value == 1.5 and viewer.runner.advance(0).settings.scenario == "ndi-mass50"
        assert "NDI (mass x1.5)" in viewer.about.content
        assert viewer.render(force=True)
        viewer.refresh_panels()
        assert "sim time" in viewer.readouts.content and "| sensor | no noise" in viewer.readouts.content
        assert "| scenario | ndi-mass50 |" in viewer.readouts.content
    finally:
        viewer.stop()


def test_live_viewer_prints_and_shows_the_controller(hexapod, visuals, server, capsys):
    """At start and on each change the viewer prints the scenario and the controller text of
    ``scenario.simulation(hexapod).controller.name``, and shows it in the readouts."""
    from hexkit.viewer.live import LiveViewer

    viewer = LiveViewer(server, hexapod, RunnerSettings(scenario="paper-mass50"), visuals=visuals,
                        start_paused=True)
    try:
        viewer.scenario.value = "realistic-unsync"
        viewer.runner.advance(0)
        viewer.refresh_panels()
        out = capsys.readouterr().out
        for name in ("paper-mass50", "realistic-unsync"):
            text = get_scenario(name).simulation(hexapod).controller.name
            assert f"scenario {name}: controller {text};" in out
        assert f"| controller | {text} |" in viewer.readouts.content
    finally:
        viewer.stop()


def test_play_after_divergence_starts_over_and_closes_the_note(hexapod, visuals, server):
    """Play on a diverged run resets it (it would diverge again at once otherwise) and the
    divergence notifications are closed, not stacked."""
    from hexkit.viewer.live import LiveViewer

    viewer = LiveViewer(server, hexapod, RunnerSettings(scenario="realistic-unsync"), visuals=visuals)
    try:
        snap = viewer.runner.advance(2000)
        assert snap.diverged and not snap.running
        viewer._notes.append(_FakeNote())  # as if a browser had shown it
        note = viewer._notes[-1]
        viewer._toggle_running()
        snap = viewer.runner.advance(10)
        assert snap.running and not snap.diverged and snap.steps == 10 and snap.generation == 1
        assert note.removed and not viewer._notes
    finally:
        viewer.stop()


def test_live_errors_surface(hexapod, visuals, server, monkeypatch):
    """A display-loop error is notified once, printed and shown in the readouts; a change the
    runner cannot apply is shown in the readouts until a change applies."""
    from hexkit.motion.trajectories import Sine
    from hexkit.viewer import live as live_module
    from hexkit.viewer import presets, shell

    notes = []
    monkeypatch.setattr(shell, "notify_all", lambda server, title, body, **kw: notes.append((title, body)))
    monkeypatch.setattr(live_module, "notify_all", lambda server, title, body, **kw: notes.append((title, body)))
    monkeypatch.setitem(presets.TRAJECTORIES, "too high", Sine("z", 2.0, 0.5, phase=np.pi / 2))
    viewer = live_module.LiveViewer(server, hexapod, visuals=visuals, start_paused=True)
    try:
        viewer.runner.request(trajectory="too high")
        viewer.runner.advance(0)
        viewer.refresh_panels()
        assert "**ERROR**: change not applied" in viewer.readouts.content and "stroke" in viewer.readouts.content
        viewer.runner.request(mass_scale=1.2)
        viewer.runner.advance(0)
        viewer.refresh_panels()
        assert "**ERROR**" not in viewer.readouts.content
        notes.clear()
        monkeypatch.setattr(viewer.scene, "update", lambda *a, **k: 1 / 0)
        viewer.start()
        _wait(lambda: viewer.last_error is not None)
        time.sleep(0.2)
        assert notes == [("Display error", "ZeroDivisionError: division by zero")]
        assert "**ERROR**: ZeroDivisionError" in viewer.readouts.content
    finally:
        viewer.stop()


class _FakeNote:
    removed = False

    def remove(self):
        self.removed = True


@pytest.fixture(scope="module")
def short_result(hexapod, tmp_path_factory):
    """A 0.08 s run of paper-nominal, saved and loaded back."""
    result = get_scenario("paper-nominal").simulation(hexapod).run(0.08)
    path = result.save(tmp_path_factory.mktemp("replay") / "short.npz")
    return path, SimResult.load(path)


def test_replay_shows_the_final_pose(hexapod, visuals, server, short_result):
    """Seeking the replay to its end puts the platform node at the saved final pose."""
    from hexkit.viewer.replay import ReplayViewer

    _, result = short_result
    viewer = ReplayViewer(server, hexapod, result, visuals, start_paused=True)
    viewer.seek(result.t[-1])
    assert viewer.index == result.steps - 1
    assert viewer.render()
    position, wxyz = viewer.scene.body_pose("platform")
    q = result.platform_quat_xyzw[-1]
    assert_allclose(position, result.platform_position[-1], atol=1e-14)
    assert_allclose(np.abs(wxyz @ np.array([q[3], q[0], q[1], q[2]])), 1.0, atol=1e-12)
    assert viewer.time_slider.value == pytest.approx(result.t[-1])
    viewer.seek(1e9)  # beyond the end: clipped
    assert viewer.index == result.steps - 1


def test_replay_plays_to_the_end_and_stops(hexapod, visuals, server, short_result):
    """Playing advances along the run and pauses on the last sample."""
    from hexkit.viewer.replay import ReplayViewer

    _, result = short_result
    viewer = ReplayViewer(server, hexapod, result, visuals)
    viewer.speed.value = 2.0
    viewer.start()
    try:
        deadline = time.time() + 10.0
        while viewer.index < result.steps - 1 and time.time() < deadline:
            time.sleep(0.02)
    finally:
        viewer.stop()
    assert viewer.index == result.steps - 1 and viewer.pause_button.label == "Play"
    assert viewer.last_error is None


def test_replay_steps_and_loops(hexapod, visuals, server, short_result):
    """The step buttons move one sample and pause; with Loop on, playing wraps to the start
    instead of stopping at the end."""
    from hexkit.viewer.replay import ReplayViewer

    _, result = short_result
    viewer = ReplayViewer(server, hexapod, result, visuals, start_paused=True)
    try:
        viewer.step(1)
        viewer.step(1)
        assert viewer.index == 2 and viewer.time_slider.value == pytest.approx(result.t[2])
        viewer.step(-5)
        assert viewer.index == 0
        viewer.step(10_000)
        assert viewer.index == result.steps - 1 and not viewer._playing
        viewer.loop.value = True
        viewer.speed.value = 2.0
        viewer.set_playing(True)  # at the end: starts from the first sample
        viewer.start()
        seen_wrap, last = False, 0
        deadline = time.time() + 10.0
        while time.time() < deadline and not seen_wrap:
            k = viewer.index
            seen_wrap = k < last
            last = k
            time.sleep(0.005)
        assert seen_wrap and viewer._playing
    finally:
        viewer.stop()


def test_live_run_saves_for_replay(hexapod, visuals, server, tmp_path):
    """"Save run" writes the run since the reset into the viewer's directory, row for row what
    ``Simulation.run`` logs for the same scenario, and the replay viewer loads it."""
    from hexkit.viewer.live import LiveViewer
    from hexkit.viewer.replay import ReplayViewer

    viewer = LiveViewer(server, hexapod, RunnerSettings(scenario="paper-mass50"), visuals=visuals,
                        start_paused=True, save_dir=tmp_path)
    try:
        with pytest.raises(hk.HexkitError, match="nothing to save"):
            viewer.save_run()
        viewer.runner.play()
        viewer.runner.advance(150)
        path = viewer.save_run()
    finally:
        viewer.stop()
    assert path.parent == tmp_path and path.suffix == ".npz"
    saved = SimResult.load(path)
    reference = get_scenario("paper-mass50").simulation(hexapod)
    reference.engine = "python"  # the viewer steps the Python loop; run() would take the compiled one
    expected = reference.run(0.15)
    assert saved.steps == 150 and saved.meta["controller"] == expected.meta["controller"]
    for key in ("t", "L", "L_ref", "F", "platform_position", "platform_quat_xyzw", "closure_residual"):
        assert_allclose(getattr(saved, key), getattr(expected, key), rtol=0, atol=1e-12)
    replay = ReplayViewer(server, hexapod, saved, visuals, start_paused=True)
    replay.seek(saved.t[-1])
    assert replay.render()
    replay.stop()


def test_recording_keeps_the_newest_rows(hexapod):
    """With a 0.05 s recording window, 120 steps keep the last 50 rows, oldest first."""
    runner = SimulationRunner(hexapod, record_seconds=0.05)
    runner.advance(120)
    result = runner.recording()
    assert result.steps == 50
    assert_allclose(result.t, np.arange(70, 120) * runner.simulation.dt, rtol=1e-12)


def test_replay_rejects_an_empty_result(hexapod, server):
    """A result without samples is refused with a HexkitError."""
    from hexkit.viewer.replay import ReplayViewer

    e6, e3 = np.zeros((0, 6)), np.zeros((0, 3))
    empty = SimResult("x", 1e-3, np.zeros(0), e6, e6, e6, e6, e6, e3, np.zeros((0, 4)), e3, e3, np.zeros(0))
    with pytest.raises(hk.HexkitError, match="no samples"):
        ReplayViewer(server, hexapod, empty)


def _with_nan_rows(result: SimResult, rows) -> SimResult:
    import dataclasses

    position = result.platform_position.copy()
    position[rows] = np.nan
    return dataclasses.replace(result, platform_position=position)


def test_replay_refuses_nan_rows_naming_them(hexapod, server, short_result, tmp_path, capsys):
    """A result with NaN rows is refused at load, naming the rows and the arrays; from the
    command line that is exit 2 with one error line, no traceback."""
    from hexkit.viewer.replay import ReplayViewer

    _, result = short_result
    bad = _with_nan_rows(result, [3, 4, 5, 9])
    with pytest.raises(hk.HexkitError, match=r"4 of 80 rows, rows 3-5, 9 \(0-based\), in platform_position"):
        ReplayViewer(server, hexapod, bad)
    path = bad.save(tmp_path / "nan.npz")
    assert cli_main(["view", "--port", "0", "--max-seconds", "0.2", "--replay", str(path)]) == 2
    err = capsys.readouterr().err
    assert "rows 3-5, 9" in err and "Traceback" not in err


def test_replay_errors_surface(hexapod, visuals, server, short_result, monkeypatch):
    """An error while playing is notified to the browsers (once, not at every frame), shown in
    the readouts and kept in last_error; the playback thread goes on."""
    from hexkit.viewer import replay as replay_module
    from hexkit.viewer import shell

    notes = []
    monkeypatch.setattr(shell, "notify_all", lambda server, title, body, **kw: notes.append((title, body)))
    _, result = short_result
    viewer = replay_module.ReplayViewer(server, hexapod, result, visuals)

    def broken(*args, **kwargs):
        raise RuntimeError("scene exploded")

    monkeypatch.setattr(viewer.scene, "update", broken)
    viewer.start()
    try:
        _wait(lambda: viewer.last_error is not None)
        time.sleep(0.3)  # several more frames fail the same way
        assert viewer._thread.is_alive()
    finally:
        viewer.stop()
    assert len(notes) == 1 and notes[0][0] == "Replay error" and "scene exploded" in notes[0][1]
    assert "**ERROR**: RuntimeError: scene exploded" in viewer.readouts.content


def test_replay_time_box_shows_the_clamped_time(hexapod, visuals, server, short_result):
    """A time typed beyond the run is clamped: the box then shows the last sample's time, and
    an invalid speed factor is refused with the slider's range."""
    from hexkit.viewer.replay import ReplayViewer

    _, result = short_result
    viewer = ReplayViewer(server, hexapod, result, visuals, start_paused=True)
    try:
        viewer.time_input.grace = viewer.speed_input.grace = 0.05
        viewer.time_slider.value = 1e9
        _wait(lambda: viewer.time_slider.value == pytest.approx(result.t[-1]))
        assert viewer.index == result.steps - 1 and "clamped" in viewer.time_input.messages[-1]
        viewer.time_slider.value = float(result.t[10])
        assert viewer.index == 10
        viewer.speed.value = 50.0
        _wait(lambda: viewer.speed.value == 1.0)
        assert "0.1 to 2" in viewer.speed_input.messages[-1]
    finally:
        viewer.stop()


def test_max_seconds_exits_live_and_replay(short_result, capsys):
    """--max-seconds makes both modes exit 0 by themselves, after printing the real URL."""
    path, _ = short_result
    assert app_main(["--port", "0", "--max-seconds", "0.3"]) == 0
    assert cli_main(["view", "--port", "0", "--max-seconds", "0.3", "--replay", str(path), "--paused"]) == 0
    out = capsys.readouterr().out
    assert out.count("hexkit viewer (") == 2 and "http://127.0.0.1:" in out


def test_sigterm_stops_with_a_line(tmp_path):
    """SIGTERM to a running ``hexkit view`` prints a line, shuts down cleanly and exits 0."""
    import os
    import signal
    import subprocess
    import sys

    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from hexkit.cli import main; sys.exit(main(sys.argv[1:]))",
                             "view", "--port", "0", "--max-seconds", "60"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    try:
        lines = []
        for line in proc.stdout:
            lines.append(line)
            if line.startswith("hexkit viewer (live"):
                break
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "hexkit viewer: SIGTERM received, stopping" in out and "Traceback" not in err


def test_port_busy_prints_the_port_actually_used(capsys):
    """With the requested port taken, the viewer serves on another one and says so."""
    blocker = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        busy = blocker.get_port()
        assert app_main(["--port", str(busy), "--max-seconds", "0.2"]) == 0
    finally:
        blocker.stop()
    out = capsys.readouterr().out
    line = next(l for l in out.splitlines() if l.startswith("hexkit viewer ("))
    assert f"(port {busy} was busy)" in line and f":{busy} " not in line


@pytest.mark.parametrize("argv", [
    ["--port", "70000"], ["--display-hz", "0"], ["--max-seconds", "-1"], ["--max-seconds", "nan"],
    ["--host", "256.1.1.1"], ["--scenario", "nope"], ["--save-dir", "/proc/hexkit-no"], ["--replay", "/nonexistent/run.npz"], ["--urdf", "/nonexistent.urdf"],
])
def test_bad_options_exit_2_without_serving(argv, capsys):
    """Bad input gives exit code 2 and one error line, quickly (no server left retrying)."""
    result = {}
    t = threading.Thread(target=lambda: result.setdefault("rc", cli_main(["view"] + argv)), daemon=True)
    t.start()
    t.join(20.0)
    assert result.get("rc") == 2
    err = capsys.readouterr().err
    assert "error" in err and "Traceback" not in err
