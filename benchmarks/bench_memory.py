"""Memory benchmark: resident set size (RSS) of long runs, to catch per-step leaks.

Run on demand (not part of the tests)::

    python benchmarks/bench_memory.py [--sim-seconds 3600] [--viewer-seconds 60] [--calls 500000]

Printed, all measured in this run:

- RSS growth over ``--calls`` calls of ``pinocchio.Quaternion(R)`` for a C-order and a
  Fortran-order 3x3 rotation (pin 4.1.0 leaks 80 B per call on the C-order one), and of
  :func:`hexkit.model.kinematics.platform_state` (the library's call);
- RSS after the first simulated minute and after ``--sim-seconds`` of a ``paper-nominal``
  :class:`hexkit.sim.simulation.Simulation` stepped in a loop (no log kept, so only a leak grows);
- RSS after 1 s and after ``--viewer-seconds`` of wall time of the viewer's
  :class:`hexkit.viewer.runner.SimulationRunner` in its thread at speed 1, with its
  real-time factor.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

import hexkit as hk
from hexkit.model.kinematics import Pose, platform_state
from hexkit.sim.scenarios import get_scenario


def rss_mb() -> float:
    """Resident set size of this process [MB] (Linux /proc)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 1e6


def per_call(f, n: int) -> float:
    for _ in range(1000):
        f()
    r0 = rss_mb()
    for _ in range(n):
        f()
    return (rss_mb() - r0) * 1e6 / n


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--calls", type=int, default=500_000)
    p.add_argument("--sim-seconds", type=float, default=3600.0, help="simulated time of the long run [s]")
    p.add_argument("--viewer-seconds", type=float, default=60.0, help="wall time of the viewer runner [s]")
    args = p.parse_args(argv)

    R = pin.rpy.rpyToMatrix(0.1, 0.2, 0.3)
    Rc, Rf = np.ascontiguousarray(R), np.asfortranarray(R)
    pose = Pose(np.zeros(3), Rc)
    print(f"pinocchio {pin.__version__}; RSS growth per call over {args.calls} calls [B/call]:")
    print(f"  pin.Quaternion(C-order R)        {per_call(lambda: pin.Quaternion(Rc), args.calls):7.1f}")
    print(f"  pin.Quaternion(Fortran-order R)  {per_call(lambda: pin.Quaternion(Rf), args.calls):7.1f}")
    print(f"  hexkit platform_state(pose)      {per_call(lambda: platform_state(pose), args.calls):7.1f}")

    hexapod = hk.load()
    sim = get_scenario("paper-nominal").simulation(hexapod)
    n_minute, n_total = int(round(60.0 / sim.dt)), int(round(args.sim_seconds / sim.dt))
    t0 = time.perf_counter()
    r_minute = None
    for k in range(n_total):
        sim.step()
        if k + 1 == n_minute:
            r_minute = rss_mb()
    wall = time.perf_counter() - t0
    print(f"Simulation paper-nominal, {args.sim_seconds:g} s simulated in {wall:.0f} s wall:")
    print(f"  RSS after 60 s simulated {r_minute:.1f} MB, after {args.sim_seconds:g} s {rss_mb():.1f} MB "
          f"({(rss_mb() - r_minute) * 1e6 / max(1, n_total - n_minute):.1f} B/step after the first minute)")

    from hexkit.viewer.runner import SimulationRunner

    runner = SimulationRunner(hexapod)
    runner.start()
    try:
        time.sleep(1.0)
        r1, t1 = rss_mb(), runner.snapshot().t
        time.sleep(args.viewer_seconds)
        snap = runner.snapshot()
        r2 = rss_mb()
    finally:
        runner.stop()
    print(f"Viewer runner, {args.viewer_seconds:g} s wall: {snap.t - t1:.1f} s simulated "
          f"(real-time factor {(snap.t - t1) / args.viewer_seconds:.2f}); RSS after 1 s {r1:.1f} MB, "
          f"at the end {r2:.1f} MB ({(r2 - r1) * 1e6 / max(1, round((snap.t - t1) / sim.dt)):.1f} B/step)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
