"""The live viewer in headless Chromium (Playwright driving Debian's /usr/bin/chromium).

Every test has its own viewer (a fresh viser server on a free loopback port, in this process, so
the test can read the server-side state the browser changes) and its own page, opened by
:func:`hexkit.viewer.headless.open_viewer_page`: ready when the viewer's readiness marker (the
last GUI element it builds) is in the DOM, not after a fixed sleep. A slow or failed load
therefore fails one test, not the module. Tests that look at pixels wait for the first
software-WebGL frame themselves (10-20 s on a loaded machine). Only the Chromium process is
shared (one per module).

Outside CI a machine without Chromium or Playwright skips these tests, saying how to install
them; under CI (``CI=true``) that is a failure.
"""

from __future__ import annotations

import io
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from hexkit.viewer.headless import browser_problems, launch, open_viewer_page

pytestmark = pytest.mark.browser

VIEWPORT = {"width": 1280, "height": 1000}
CANVAS_CLIP = {"x": 320, "y": 100, "width": 620, "height": 800}  # left of the GUI panel
MIN_PLATFORM_PIXELS = 500  # the SRS platform covers ~3700 px of that clip at the start view
LOAD_TIMEOUT = 90.0  # [s] per page load; an upper bound, never waited out on a working page
FRAME_TIMEOUT = 90.0  # [s] for the first software-WebGL frame
REACT = 30.0  # [s] for the server or the page to react to a click or a key


def _require_browser() -> None:
    problems = browser_problems()
    if problems:
        message = "browser test needs headless Chromium: " + "; ".join(problems)
        if os.environ.get("CI") == "true":
            pytest.fail(message + " (CI=true: a missing browser is a failure)")
        pytest.skip(message)


def wait_for(predicate, timeout: float, what: str, interval: float = 0.05):
    """Poll ``predicate`` until it returns a truthy value; fail after ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(interval)


def platform_pixels(page) -> int:
    """Orange-ish pixels (the platform disc, rgba 0.85 0.55 0.2 under lighting) in the canvas."""
    from PIL import Image

    png = page.screenshot(clip=CANVAS_CLIP)
    a = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    r, g, b = a[..., 0], a[..., 1], a[..., 2]
    return int(np.count_nonzero((r - b > 70) & (r > 150) & (g > 80)))


def wait_for_first_frame(page) -> float:
    """Wait for the platform in the canvas; returns the seconds it took."""
    start = time.monotonic()
    wait_for(lambda: platform_pixels(page) > MIN_PLATFORM_PIXELS, FRAME_TIMEOUT,
             "the first 3D frame with the platform", interval=0.5)
    return time.monotonic() - start


def readout(page, name: str) -> str:
    return page.locator("tr", has_text=name).first.inner_text()


def wait_for_panel_refresh(page) -> None:
    """Until the page shows new readouts (they and the plots refresh together, about 10 Hz)."""
    before = readout(page, "sim time")
    wait_for(lambda: readout(page, "sim time") != before, 30, "the readouts to refresh")


@pytest.fixture(scope="module")
def browser():
    _require_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = launch(p)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture
def viewer(hexapod, visuals, browser, server):
    """A paused live viewer of its own on a fresh server (software WebGL draws its first frame
    sooner without a stream of updates; tests press Play on the page)."""
    from hexkit.viewer.live import LiveViewer

    live = LiveViewer(server, hexapod, visuals=visuals, start_paused=True)
    live.start()
    try:
        yield live
    finally:
        live.stop()


@pytest.fixture
def page(viewer, browser, tmp_path):
    """The viewer in a page of its own, ready (GUI and scene arrived; see the module docstring)."""
    url = f"http://127.0.0.1:{viewer.server.get_port()}"
    try:
        page = open_viewer_page(browser, url, VIEWPORT, timeout=LOAD_TIMEOUT)
    except TimeoutError as exc:
        pytest.fail(f"{exc} (runner running={viewer.runner.snapshot().running})")
    wait_for(lambda: len(viewer.server.get_clients()) >= 1, 30, "the page's client on the server")
    page.shots = tmp_path
    try:
        yield page
    finally:
        page.context.close()


def play(page, viewer) -> None:
    """Press Play on the page and wait for the server's simulation to run."""
    page.get_by_role("button", name="Play").click()
    wait_for(lambda: viewer.runner.snapshot().running, 30, "Play to start the simulation")


def test_canvas_shows_the_platform(page, viewer):
    """The 3D canvas shows the orange platform (pixel check) and, once Play is pressed, 3 s of
    simulation in the plots; a screenshot is saved."""
    first_frame_s = wait_for_first_frame(page)
    play(page, viewer)
    wait_for(lambda: viewer.runner.snapshot().t > 3.0, 120, "3 s of simulation in the plots")
    wait_for_panel_refresh(page)
    assert platform_pixels(page) > MIN_PLATFORM_PIXELS
    path = page.shots / "viewer.png"
    page.screenshot(path=str(path))
    assert path.stat().st_size > 10_000
    target = os.environ.get("HEXKIT_VIEWER_SCREENSHOT")
    if target:  # e.g. docs/viewer.png when refreshing the README image
        shutil.copy(path, target)
    print(f"first frame {first_frame_s:.1f} s after the page was ready; screenshot {path}")


LABELS = ("Play", "Reset", "Scenario", "Trajectory", "controller", "Platform mass", "Speed factor", "Sensor noise",
          "sensor", "sim time", "max |leg error|", "cond(G) now", "closure residual", "real-time factor",
          "leg-length error", "actuator force")


def test_gui_labels_exist(page):
    """Every control, readout and plot title is on the page once it is ready."""
    text = page.locator("body").inner_text()
    missing = [label for label in LABELS if label not in text]
    assert not missing


def test_pause_changes_server_state(page, viewer):
    """Play starts the server's simulation and the button then reads Pause; Pause stops it (time
    frozen); Play resumes it."""
    play(page, viewer)
    pause = page.get_by_role("button", name="Pause")
    wait_for(lambda: pause.count() == 1, REACT, "the button to read Pause")
    pause.click()
    wait_for(lambda: not viewer.runner.snapshot().running, REACT, "the simulation to pause")
    t0 = viewer.runner.snapshot().t
    wait_for(lambda: page.get_by_role("button", name="Play").count() == 1, REACT, "the button to read Play")
    time.sleep(0.3)  # a window in which a running simulation would move on
    assert viewer.runner.snapshot().t == t0
    page.get_by_role("button", name="Play").click()
    wait_for(lambda: viewer.runner.snapshot().t > t0, REACT, "the simulation to resume")


def _choose(page, label: str, option: str) -> None:
    page.get_by_label(label, exact=True).click()
    page.get_by_role("option", name=option, exact=True).click()


def test_choosing_a_scenario_runs_and_shows_its_controller(page, viewer, hexapod):
    """Choosing ndi-mass50 in the Scenario dropdown runs that scenario's controller, and the
    page shows the controller text ``hexkit simulate`` puts in its meta; the run goes on."""
    from hexkit.sim.scenarios import get_scenario

    play(page, viewer)
    generation = viewer.runner.snapshot().generation
    for name in ("ndi-mass50", "paper-nominal"):
        text = get_scenario(name).simulation(hexapod).controller.name
        _choose(page, "Scenario", name)
        wait_for(lambda: (s := viewer.runner.snapshot()).controller_name == text and s.generation > generation,
                 REACT, f"the runner on {name}")
        generation = viewer.runner.snapshot().generation
        wait_for(lambda: text in readout(page, "controller"), REACT, f"the readout to show {text!r}")
        assert viewer.mass.value == get_scenario(name).mass_scale
    wait_for(lambda: viewer.runner.snapshot().running, REACT, "the run to go on")


def _slider_box(page, handle):
    return page.locator(f"[id='{handle._impl.uuid}']").locator("xpath=..").locator("input").last


def test_typed_numbers_run_as_shown(page, viewer):
    """Typing 0.5 into the mass box runs mass x0.5 and the box keeps 0.5 (the "0" typed first
    does not snap it back); typing 1.5 into the speed box sets the target speed; 1e9 is refused
    with a notification giving the widget's range, and the box shows the value in effect."""
    grace = viewer.mass_input.grace
    box = _slider_box(page, viewer.mass)
    box.fill("")
    box.press_sequentially("0.5", delay=60)
    wait_for(lambda: viewer.runner.snapshot().settings.mass_scale == 0.5, REACT, "mass scale 0.5")
    time.sleep(grace)  # the refusal of the "0" would have come by now
    assert box.input_value() == "0.5" and viewer.mass.value == 0.5, (box.input_value(), viewer.mass.value, viewer.mass_input.messages)
    assert "mass x0.5" in viewer.runner.snapshot().controller_name
    for typed in ("0.25", "0.5"):  # 0.5 after 0.25 once ran 0.52
        box.fill("")
        box.press_sequentially(typed, delay=60)
        wait_for(lambda: viewer.runner.snapshot().settings.mass_scale == float(typed), REACT, f"mass scale {typed}")
    time.sleep(grace)
    assert box.input_value() == "0.5" and viewer.runner.snapshot().settings.mass_scale == 0.5
    speed = _slider_box(page, viewer.speed)
    speed.fill("")
    speed.press_sequentially("1.5", delay=60)
    wait_for(lambda: viewer.runner.snapshot().settings.speed == 1.5, REACT, "speed 1.5")
    box.fill("")
    box.press_sequentially("1e9", delay=60)
    note = page.locator(".mantine-Notification-root", has_text="Platform mass")
    wait_for(lambda: note.count() >= 1, REACT, "the refusal notification")
    assert "0.25 to 2" in note.first.inner_text()
    wait_for(lambda: box.input_value() == "1", REACT, "the box to show the mass in effect")
    assert viewer.runner.snapshot().settings.mass_scale == 1.0 == viewer.mass.value


def test_mass_slider_changes_the_simulation(page, viewer):
    """Two arrow-key steps on the mass slider give the controller a 10 % heavier platform."""
    thumb = page.locator(f"[id='{viewer.mass._impl.uuid}'] [role=slider]")
    thumb.focus()
    for _ in range(2):
        thumb.press("ArrowRight")
    wait_for(lambda: abs(viewer.runner.snapshot().settings.mass_scale - 1.1) < 1e-9, REACT, "mass scale 1.1")
    wait_for(lambda: "mass x1.1" in viewer.runner.snapshot().controller_name, REACT, "a controller with mass x1.1")
    assert viewer.runner.simulation.controller.mass_scale == pytest.approx(1.1)


def _checkbox(page, label: str):
    return page.get_by_label(label, exact=True)


def _canvas(page) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot(clip=CANVAS_CLIP))).convert("L")).astype(int)


def test_display_views(page, viewer):
    """The Display folder's error ghost and camera presets act on the server's scene and on
    this browser's camera; the Legs and pose folder shows a row per leg. Screenshots of the
    views are saved (copied to $HEXKIT_VIEWER_SCREENSHOT_DIR when set, e.g. docs/)."""
    from hexkit.viewer.display import CAMERA_PRESETS

    wait_for_first_frame(page)
    play(page, viewer)
    client = next(iter(viewer.server.get_clients().values()))
    page.get_by_text("Display", exact=True).click()
    _checkbox(page, "Error ghost (magnified)").check()
    wait_for(lambda: viewer.scene.error_ghost_visible, REACT, "the error ghost to show")
    gain = page.get_by_label("Error magnification N [x]", exact=True)
    gain.fill("")
    gain.press_sequentially("20000", delay=40)
    wait_for(lambda: viewer.scene.error_gain == 20000.0, REACT, "error gain 20000")
    page.get_by_text("Legs and pose", exact=True).click()
    table = page.locator("table", has_text="stroke [%]")
    wait_for(lambda: table.count() == 1 and table.locator("tr").count() == 7, REACT, "the per-leg table")
    wait_for(lambda: page.locator("table", has_text="actual - ref").count() == 1, REACT, "the pose table")
    shots = {}
    for preset, name in (("Side", "viewer_side.png"), ("Pilot's eye", "viewer_pilot.png"), ("Top", "viewer_top.png")):
        before = _canvas(page)
        page.get_by_role("button", name=preset, exact=True).click()
        eye = np.array(CAMERA_PRESETS[preset][0])
        if not CAMERA_PRESETS[preset][2]:
            wait_for(lambda: np.allclose(client.camera.position, eye, atol=1e-3), REACT, f"the {preset} camera")
        else:
            wait_for(lambda: client.camera.position[2] > 2.5, REACT, "the pilot's eye above the platform")
        # Drawn: most of the canvas differs from the previous view (the platform's own motion
        # changes a few per cent of it).
        wait_for(lambda: np.mean(np.abs(_canvas(page) - before) > 8) > 0.2, FRAME_TIMEOUT,
                 f"the {preset} view in the canvas", interval=0.3)
        shots[name] = page.shots / name
        page.screenshot(path=str(shots[name]))
    target = os.environ.get("HEXKIT_VIEWER_SCREENSHOT_DIR")
    if target:
        for name, path in shots.items():
            shutil.copy(path, Path(target) / name)
    _checkbox(page, "Error ghost (magnified)").uncheck()
    wait_for(lambda: not viewer.scene.error_ghost_visible, REACT, "the error ghost to hide")


def test_second_page_joins_and_leaves_without_disturbing_the_first(page, viewer, browser):
    """A second browser connects (ready: the whole GUI arrived) and disconnects; the first keeps
    running and updating."""
    play(page, viewer)
    n0 = len(viewer.server.get_clients())
    p2 = open_viewer_page(browser, f"http://127.0.0.1:{viewer.server.get_port()}",
                          {"width": 640, "height": 400}, timeout=LOAD_TIMEOUT)
    try:
        wait_for(lambda: len(viewer.server.get_clients()) == n0 + 1, REACT, "the second page's client")
        assert p2.get_by_text("Scenario", exact=True).count() >= 1
    finally:
        p2.context.close()
    wait_for(lambda: len(viewer.server.get_clients()) == n0, REACT, "the second page to disconnect")
    snap = viewer.runner.snapshot()
    assert snap.running and not snap.diverged
    wait_for_panel_refresh(page)
    print(f"display update {viewer.display_cost_ms:.2f} ms/frame wall, {viewer.display_cpu_ms:.2f} ms CPU; "
          f"real-time factor {viewer.runner.snapshot().real_time_factor:.2f} with a browser connected")


def test_divergence_is_notified_paused_and_kept(page, viewer):
    """A diverging run shows a notification in the browser and pauses with its state kept;
    Reset then Play from the page start it over."""
    play(page, viewer)
    sim = viewer.runner.simulation
    limit = sim.divergence_limit
    sim.divergence_limit = 1e-12  # any leg error now counts as divergence (read by the next step)
    snap = wait_for(lambda: (s := viewer.runner.snapshot()).diverged and s, REACT, "the run to diverge")
    assert not snap.running
    note = page.locator(".mantine-Notification-root", has_text="Simulation diverged")
    wait_for(lambda: note.count() >= 1, REACT, "the divergence notification")
    time.sleep(0.3)  # a window in which a running simulation would move on
    assert viewer.runner.snapshot().t == snap.t
    sim.divergence_limit = limit
    note.locator(".mantine-Notification-closeButton").first.click()
    page.get_by_role("button", name="Reset").click()
    wait_for(lambda: not viewer.runner.snapshot().diverged, REACT, "the reset")
    page.get_by_role("button", name="Play").click()
    wait_for(lambda: viewer.runner.snapshot().running and viewer.runner.snapshot().steps > 10, REACT, "a fresh run")
