"""Core model benchmark: cost of the plant, G and kinematics calls against bare Pinocchio.

Run on demand: ``python benchmarks/bench_core.py [--repeat N] [--budget S]``. Each entry is timed
with ``timeit`` (the call count per repeat is chosen so one repeat takes about ``budget``
seconds), the median over repeats is reported in microseconds per call, with its ratio to the
baseline measured in the same run: one bare ``pin.constraintDynamics`` call at a fixed
(q, v, tau). Timings are for this machine only; tests never assert them (STYLE.md 18).
"""

from __future__ import annotations

import argparse
import statistics
import timeit
from typing import Callable

import numpy as np
import pinocchio as pin

import hexkit as hk
from hexkit.model.kinematics import configuration, forward_kinematics, inverse_kinematics, pose_from_offset


def median_us(fn: Callable[[], object], repeat: int, budget: float) -> float:
    """Median wall time of one ``fn()`` call in [us] over ``repeat`` repeats."""
    timer = timeit.Timer(fn)
    number, elapsed = 1, 0.0
    while True:  # calibrate like timeit.autorange, but to ``budget`` seconds per repeat
        elapsed = timer.timeit(number)
        if elapsed >= budget or number >= 1_000_000:
            break
        number = max(number * 2, int(number * budget / max(elapsed, 1e-9)))
    return statistics.median(t / number for t in timer.repeat(repeat, number)) * 1e6


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="timing repeats (median reported)")
    parser.add_argument("--budget", type=float, default=0.1, help="seconds per repeat [s]")
    args = parser.parse_args(argv)

    h = hk.load()
    plant = hk.model.ConstrainedDynamics(h)
    mp = hk.model.MassProperties.from_params(hk.SRSParams())
    pose = pose_from_offset(h, [0.1, -0.05, 0.08, 0.04, -0.03, 0.06])
    near = pose_from_offset(h, [0.101, -0.051, 0.081, 0.041, -0.031, 0.061])  # 1 ms at ~1 m/s
    twist = hk.Twist(np.array([0.3, -0.2, 0.1]), np.array([0.2, 0.1, -0.3]))
    forces = np.full(6, 8000.0)
    lengths = inverse_kinematics(h, pose).lengths
    x = hk.model.state_from_pose(pose, twist)

    q, v = configuration(h, pose, twist)
    tau = np.zeros(h.nv)
    tau[h.act_idx_v] = forces
    ws = h.create_data()
    model, data, cms, cds, prox = h.model, ws.data, h.constraint_models, ws.constraint_datas, ws.prox
    plant.accelerations(pose, twist, forces)  # factorisation for plant.effectiveness()

    fk_iters = (forward_kinematics(h, lengths).iterations, forward_kinematics(h, lengths, initial=near).iterations)
    cases: list[tuple[str, Callable[[], object]]] = [
        ("pin.constraintDynamics (baseline)", lambda: pin.constraintDynamics(model, data, q, v, tau, cms, cds, prox)),
        ("ConstrainedDynamics.accelerations", lambda: plant.accelerations(pose, twist, forces)),
        ("ConstrainedDynamics.step (RK4)", lambda: plant.step(x, forces, 1e-3)),
        ("G: effectiveness_pinocchio", lambda: hk.effectiveness_pinocchio(plant, pose)),
        ("G: plant.effectiveness() alone", plant.effectiveness),
        ("G: effectiveness_closed_form", lambda: hk.model.effectiveness_closed_form(h, mp, pose)),
        ("G: effectiveness_platform_only", lambda: hk.model.effectiveness_platform_only(h, mp, pose)),
        ("inverse_kinematics", lambda: inverse_kinematics(h, pose)),
        ("configuration (pose + twist)", lambda: configuration(h, pose, twist)),
        (f"forward_kinematics from neutral ({fk_iters[0]} it)", lambda: forward_kinematics(h, lengths)),
        (f"forward_kinematics from near pose ({fk_iters[1]} it)",
         lambda: forward_kinematics(h, lengths, initial=near)),
    ]
    print(f"hexkit {hk.__version__}, pinocchio {pin.__version__}; median of {args.repeat} repeats "
          f"of ~{args.budget:g} s each")
    print(f"{'call':<46} {'time [us]':>10} {'x baseline':>11}")
    base = None
    for name, fn in cases:
        fn()  # warm-up
        us = median_us(fn, args.repeat, args.budget)
        base = base or us
        print(f"{name:<46} {us:>10.1f} {us / base:>11.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
