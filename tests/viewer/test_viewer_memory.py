"""Resident memory stays flat over long runs: the simulation loop and the viewer's runner +
scene loop (pin 4.1.0's ``Quaternion(R)`` leaked 80 B per call on C-order rotation matrices,
once per simulation step and 16 times per scene update; benchmarks/bench_memory.py measures
the hour-long figure)."""

from __future__ import annotations

import ctypes
import gc
import sys

import pytest

from hexkit.sim.scenarios import get_scenario

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/statm")

viser = pytest.importorskip("viser")


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def settled_rss() -> int:
    """RSS [B] after a garbage collection and giving freed heap back to the system (glibc's
    malloc_trim), so that allocator caching does not hide or fake growth."""
    gc.collect()
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc
        pass
    return rss_bytes()


def growth(step, n: int, warmup: int) -> int:
    """RSS growth [B] over ``n`` calls of ``step`` after ``warmup`` calls."""
    for _ in range(warmup):
        step()
    r0 = settled_rss()
    for _ in range(n):
        step()
    return settled_rss() - r0


def test_simulation_memory_stays_flat(hexapod):
    """15 000 steps (15 s simulated) of paper-nominal grow RSS by less than 0.4 MB (with the
    leak +1.2 MB; measured without it: 0-0.01 MB)."""
    sim = get_scenario("paper-nominal").simulation(hexapod)
    grown = growth(sim.step, 15_000, 2_000)
    assert grown < 0.4e6, f"RSS grew by {grown / 1e6:.2f} MB over 15 000 steps"


def test_viewer_loop_memory_stays_flat(hexapod):
    """The viewer's runner stepping 20 ms of simulation per frame, then a scene update and the
    readouts, in blocks of 300 frames (6 s simulated) after 320 frames of warm-up: the second
    and third block each grow RSS by less than 0.25 MB. The first block is not judged: the heap
    shrinks by 1-2 MB once in it. Measured: first block -1 to -2 MB, then -0.02 to +0.004 MB;
    with the leak -1.5, +0.55, +0.53 MB."""
    from hexkit.viewer.live import LiveViewer

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    viewer = LiveViewer(server, hexapod)
    try:
        def frame():
            viewer.runner.advance(20)
            viewer.render(force=True)
            viewer.refresh_panels()

        grown = [growth(frame, 300, 320 if i == 0 else 0) for i in range(3)]
        assert not viewer.runner.snapshot().diverged
    finally:
        viewer.stop()
        server.stop()
    assert max(grown[1:]) < 0.25e6, f"RSS grew by {[round(g / 1e6, 2) for g in grown]} MB over 3 x 300 frames"
