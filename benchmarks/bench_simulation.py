"""Closed-loop simulation cost (issue 3): run on demand, ``python benchmarks/bench_simulation.py``.

Prints, in one run:
- wall time and real-time factor of the 10 s ``paper-nominal`` run (1000 Hz, RK4 plant);
- the same number of bare ``pin.constraintDynamics`` calls at a fixed state (the floor of this
  design: four per RK4 step plus the controller's own), and the ratio;
- controller compute time per step for INDI-simplified (set-point G, platform-only M_s),
  INDI-full (state G, Pinocchio nominal model) and NDI (forward kinematics + nominal model).
Ratios are against baselines measured in the same run; absolute times depend on the machine.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

import hexkit as hk
from hexkit.controllers.base import ReferenceSample
from hexkit.scenarios import get_scenario
from hexkit.sensors import Measurement


def count_constraint_calls(hexapod, scenario, steps=200) -> float:
    """constraintDynamics calls per control step, counted on a short run."""
    real = pin.constraintDynamics
    count = [0]

    def counting(*args):
        count[0] += 1
        return real(*args)

    pin.constraintDynamics = counting
    try:
        sim = scenario.simulation(hexapod)
        sim.run(steps * sim.dt)
    finally:
        pin.constraintDynamics = real
    return count[0] / steps


def bare_calls(hexapod, n: int) -> float:
    pose = hk.pose_from_offset(hexapod, [0.3, 0.2, 0.0, 0.0, 0.0, 0.0])
    q, v = hk.configuration(hexapod, pose, hk.Twist(np.array([0.1, 0.3, 0.0]), np.zeros(3)))
    tau = np.zeros(hexapod.nv)
    ws = hexapod.create_data()
    t0 = time.perf_counter()
    for _ in range(n):
        pin.constraintDynamics(hexapod.model, ws.data, q, v, tau, hexapod.constraint_models, ws.constraint_datas, ws.prox)
    return time.perf_counter() - t0


def controller_cost(hexapod, scenario_name: str, n: int = 2000) -> float:
    """Median-of-3 microseconds per controller.step on a moving reference."""
    sc = get_scenario(scenario_name)
    sim = sc.simulation(hexapod)
    samples = []
    for _ in range(50):
        s = sim.step()
        samples.append((Measurement(s.t, s.L, s.Ld, np.zeros(6), s.pose), ReferenceSample(s.t, s.L_ref, s.Ld_ref, np.zeros(6), s.ref_pose)))
    ctrl = sim.controller
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        for k in range(n):
            m, r = samples[k % len(samples)]
            ctrl.step(m, r)
        times.append((time.perf_counter() - t0) / n * 1e6)
    return float(np.median(times))


def main(duration: float = 10.0) -> None:
    hexapod = hk.load()
    sc = get_scenario("paper-nominal")
    per_step = count_constraint_calls(hexapod, sc)
    result = sc.simulation(hexapod).run(duration)
    steps = result.steps
    bare = bare_calls(hexapod, int(round(per_step * steps)))
    print(f"paper-nominal, {duration:g} s at 1000 Hz ({steps} steps, {per_step:.0f} constraintDynamics calls per step)")
    print(f"  wall time               {result.wall_time:8.2f} s   real-time factor {duration / result.wall_time:6.2f}x")
    print(f"  bare constraintDynamics {bare:8.2f} s   ({bare / (per_step * steps) * 1e6:.1f} us per call)")
    print(f"  ratio run / bare calls  {result.wall_time / bare:8.2f}x   (issue target: 1.5x)")
    print(f"  per step                {result.wall_time / steps * 1e6:8.1f} us")
    print("controller compute per step (median of 3):")
    base = None
    for name, label in (("paper-setpoint", "INDI simplified (set-point G, M_s)"),
                        ("paper-nominal", "INDI full (state G, Pinocchio model)"),
                        ("ndi-nominal", "NDI (FK + nominal model)")):
        us = controller_cost(hexapod, name)
        base = base or us
        print(f"  {label:<38} {us:8.1f} us   {us / base:5.2f}x INDI simplified")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0)
    main(ap.parse_args().duration)
