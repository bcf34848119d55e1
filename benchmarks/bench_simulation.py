"""Closed-loop simulation cost: run on demand, ``python benchmarks/bench_simulation.py``.

Prints, in one run (times per 1 kHz control step, best of 3):
- the closed loop of ``paper-nominal``: the compiled loop (:mod:`hexkit.sim.engine`), the Python
  loop on the kernel plant and the Python loop on the Pinocchio plant, with real-time factors;
- one RK4 plant step alone on each plant, and four bare ``pin.constraintDynamics`` calls at a
  fixed state (what one Pinocchio RK4 step cannot go below), with the ratios;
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
from hexkit.control.protocol import ReferenceSample
from hexkit.devices.sensors import Measurement
from hexkit.sim.scenarios import get_scenario


def bare_calls(hexapod, n: int) -> float:
    pose = hk.model.pose_from_offset(hexapod, [0.3, 0.2, 0.0, 0.0, 0.0, 0.0])
    q, v = hk.model.configuration(hexapod, pose, hk.Twist(np.array([0.1, 0.3, 0.0]), np.zeros(3)))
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


def _best(fn, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def plant_steps(hexapod, plant: str, n: int) -> float:
    from hexkit.model.dynamics import make_plant

    p = make_plant(hexapod, get_scenario("paper-nominal").friction, plant)
    pose = hk.model.pose_from_offset(hexapod, [0.3, 0.2, 0.0, 0.0, 0.0, 0.0])
    x = hk.model.state_from_pose(pose, hk.Twist(np.array([0.1, 0.3, 0.0]), np.zeros(3)))
    F = np.full(6, 6e3)
    p.step(x, F, 1e-3)

    def run():
        for _ in range(n):
            p.step(x, F, 1e-3)
    return _best(run) / n


def main(duration: float = 10.0) -> None:
    hexapod = hk.load()
    sc = get_scenario("paper-nominal")
    loop = {}
    for key, plant, engine in (("kernel", "kernel", "compiled"), ("python", "kernel", "python"),
                               ("pinocchio", "pinocchio", "python")):
        s = sc.replace(plant=plant)

        def run(d):
            sim = s.simulation(hexapod)
            sim.engine = engine
            return sim.run(d).wall_time
        run(0.05)  # compile / warm up
        loop[key] = min(run(duration) for _ in range(3)) / (duration * 1000)
    n = 2000
    step_k, step_p = plant_steps(hexapod, "kernel", n), plant_steps(hexapod, "pinocchio", n)
    bare4 = _best(lambda: bare_calls(hexapod, 4 * n)) / n
    us = lambda x: f"{x * 1e6:8.1f} us"  # noqa: E731
    print(f"paper-nominal, {duration:g} s at 1000 Hz, per control step (best of 3):")
    print(f"  compiled loop, kernel plant  {us(loop['kernel'])}   real-time factor {1e-3 / loop['kernel']:6.2f}x")
    print(f"  Python loop, kernel plant    {us(loop['python'])}   real-time factor {1e-3 / loop['python']:6.2f}x")
    print(f"  Python loop, Pinocchio plant {us(loop['pinocchio'])}   real-time factor {1e-3 / loop['pinocchio']:6.2f}x")
    print(f"  RK4 plant step, kernel       {us(step_k)}   {step_k / bare4:5.2f}x four bare constraintDynamics calls")
    print(f"  RK4 plant step, Pinocchio    {us(step_p)}   {step_p / bare4:5.2f}x four bare constraintDynamics calls")
    print(f"  4 bare constraintDynamics    {us(bare4)}")
    print(f"  compiled loop / plant step   {loop['kernel'] / step_k:8.2f}x   (the rest: sensor, controller with its G_n, "
          "checks, logging)")
    print(f"  Python loop / compiled loop  {loop['python'] / loop['kernel']:8.2f}x")
    print("controller compute per step (median of 3):")
    base = None
    for name, label in (("paper-setpoint", "INDI simplified (set-point G, M_s)"),
                        ("paper-nominal", "INDI full (state G, kernel model)"),
                        ("ndi-nominal", "NDI (FK + nominal model)")):
        c = controller_cost(hexapod, name)
        base = base or c
        print(f"  {label:<38} {c:8.1f} us   {c / base:5.2f}x INDI simplified")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0)
    main(ap.parse_args().duration)
