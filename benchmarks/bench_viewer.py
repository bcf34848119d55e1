"""Viewer benchmark: display update cost per frame and the live simulation's real-time factor,
without and with a headless Chromium connected.

Run on demand (not part of the tests)::

    python benchmarks/bench_viewer.py [--seconds 10] [--no-browser]

Printed, all measured in this run:

- one ``Simulation.step`` [ms] and the real-time factor it allows at 1 kHz (the baseline);
- one scene update (13 bodies and the joints, 10 handle writes) [ms], wall and CPU, with no client;
- one refresh of the readouts, leg and pose tables and plots (10 Hz) [ms], with no client;
- the runner alone in its thread: real-time factor, and as a ratio of the baseline;
- the viewer with a browser connected (Debian /usr/bin/chromium through Playwright, software
  WebGL), for paper-nominal and srs-nominal (``--scenario`` to choose): real-time factor,
  achieved sim time / wall time over the window, the fraction of one core the viewer's process
  uses (psutil: user + system CPU time of this process over wall time; simulation, display and
  viser threads; Chromium is other processes and not counted), display update wall and CPU
  time per frame, frames drawn.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

import hexkit as hk
from hexkit.model.kinematics import pose_from_offset
from hexkit.sim.scenarios import get_scenario
from hexkit.viewer.headless import browser_problems, launch, open_viewer_page


def bench_step(hexapod, n: int = 2000) -> float:
    sim = get_scenario("paper-nominal").simulation(hexapod)
    sim.step()
    t0 = time.perf_counter()
    for _ in range(n):
        sim.step()
    return (time.perf_counter() - t0) / n


def bench_scene(hexapod, n: int = 500) -> tuple[float, float]:
    import viser

    from hexkit.viewer.scene import HexapodScene

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        scene = HexapodScene(server.scene, hexapod)
        poses = [pose_from_offset(hexapod, [0.2 * np.sin(0.05 * i), 0.1 * np.cos(0.05 * i), 0, 0, 0, 0])
                 for i in range(n)]
        F = np.full(6, 1e4)
        w0, c0 = time.perf_counter(), time.process_time()
        for p in poses:
            with server.atomic():
                scene.update(p, F, p)
        return (time.perf_counter() - w0) / n, (time.process_time() - c0) / n
    finally:
        server.stop()


def bench_panels(hexapod, n: int = 200) -> float:
    import viser

    from hexkit.viewer.live import LiveViewer

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    viewer = LiveViewer(server, hexapod)
    try:
        total = 0.0
        for _ in range(n):
            viewer.runner.advance(5)  # new numbers each time, so every table is rewritten
            t0 = time.perf_counter()
            viewer.refresh_panels()
            total += time.perf_counter() - t0
        return total / n
    finally:
        viewer.stop()
        server.stop()


def bench_runner(hexapod, seconds: float) -> float:
    from hexkit.viewer.runner import SimulationRunner

    runner = SimulationRunner(hexapod)
    runner.start()
    try:
        time.sleep(seconds)
        return runner.snapshot().real_time_factor
    finally:
        runner.stop()


def _cpu(processes) -> float:
    """User + system CPU time [s] of the processes still alive."""
    import psutil

    total = 0.0
    for p in processes:
        try:
            total += sum(p.cpu_times()[:2])
        except psutil.Error:  # ended meanwhile
            pass
    return total


def bench_browser(hexapod, seconds: float, scenario: str) -> dict:
    import psutil
    import viser
    from playwright.sync_api import sync_playwright

    from hexkit.viewer.live import LiveViewer
    from hexkit.viewer.state import RunnerSettings

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    viewer = LiveViewer(server, hexapod, RunnerSettings(scenario=scenario))
    viewer.start()
    proc = psutil.Process()
    out = {}
    try:
        with sync_playwright() as p:
            browser = launch(p)
            try:
                t0 = time.perf_counter()
                open_viewer_page(browser, f"http://127.0.0.1:{server.get_port()}", {"width": 1280, "height": 800})
                out["ready_s"] = time.perf_counter() - t0
                time.sleep(3.0)  # past the first software-WebGL frames
                frames0 = viewer.frames_drawn
                rtfs, walls, cpus = [], [], []
                kids = proc.children(recursive=True)  # Playwright's driver and Chromium's processes
                cpu0, sim0, t_start = sum(proc.cpu_times()[:2]), viewer.runner.snapshot().t, time.perf_counter()
                kids0 = _cpu(kids)
                end = t_start + seconds
                while time.perf_counter() < end:
                    time.sleep(1.0)
                    rtfs.append(viewer.runner.snapshot().real_time_factor)
                    walls.append(viewer.display_cost_ms)
                    cpus.append(viewer.display_cpu_ms)
                elapsed = time.perf_counter() - t_start
                out["cpu_fraction"] = (sum(proc.cpu_times()[:2]) - cpu0) / elapsed
                out["browser_cpu"] = (_cpu(kids) - kids0) / elapsed
                out["sim_over_wall"] = (viewer.runner.snapshot().t - sim0) / elapsed
                out["rtf_median"] = statistics.median(r for r in rtfs if r == r)
                out["rtf_min"] = min(r for r in rtfs if r == r)
                out["display_wall_ms"] = statistics.median(walls)
                out["display_cpu_ms"] = statistics.median(cpus)
                out["frames"] = viewer.frames_drawn - frames0
                out["elapsed_s"] = elapsed
                out["diverged"] = viewer.runner.snapshot().diverged
            finally:
                browser.close()
    finally:
        viewer.stop()
        server.stop()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="measurement window per live run [s]")
    parser.add_argument("--no-browser", action="store_true", help="skip the Chromium runs")
    parser.add_argument("--scenario", action="append", help="scenario of a Chromium run (repeatable; default "
                        "paper-nominal and srs-nominal)")
    args = parser.parse_args()
    hexapod = hk.load()

    step = bench_step(hexapod)
    bound = min(1.0, 1e-3 / step)  # the runner targets 1 x real time (speed factor 1)
    print(f"Simulation.step                 {1e3 * step:8.3f} ms  -> the step cost allows {1e-3 / step:.2f} x real time "
          f"at 1 kHz; target 1.00, so the bound is {bound:.2f}")
    wall, cpu = bench_scene(hexapod)
    print(f"scene update, no client         {1e3 * wall:8.3f} ms wall, {1e3 * cpu:.3f} ms CPU "
          f"({wall / step:.2f} x one step)")
    panels = bench_panels(hexapod)
    print(f"readouts, tables, plots refresh {1e3 * panels:8.3f} ms wall (at 10 Hz, no client)")
    rtf = bench_runner(hexapod, min(args.seconds, 5.0))
    print(f"runner alone                    RTF {rtf:6.2f}  ({rtf / bound:.2f} of the bound)")
    problems = browser_problems()
    if args.no_browser or problems:
        print("browser runs skipped" + ("" if args.no_browser else f" ({'; '.join(problems)})"))
        return
    for scenario in args.scenario or ["paper-nominal", "srs-nominal"]:
        b = bench_browser(hexapod, args.seconds, scenario)
        print(f"{scenario}, Chromium connected (page ready after {b['ready_s']:.1f} s)"
              + (f"  DIVERGED: {b['diverged']}" if b["diverged"] else ""))
        print(f"  sim time / wall time          {b['sim_over_wall']:8.3f}  over {b['elapsed_s']:.1f} s "
              f"(RTF median {b['rtf_median']:.2f}, min {b['rtf_min']:.2f})")
        print(f"  viewer process CPU            {b['cpu_fraction']:8.3f} of one core "
              f"({1 - b['cpu_fraction']:.2f} of a core to spare); Chromium and its driver "
              f"{b['browser_cpu']:.2f} cores of the machine's {os.cpu_count()}")
        print(f"  display update per frame      {b['display_wall_ms']:8.3f} ms wall, {b['display_cpu_ms']:.3f} ms CPU "
              f"over {b['frames']} frames ({b['frames'] / b['elapsed_s']:.0f} Hz)")


if __name__ == "__main__":
    main()
