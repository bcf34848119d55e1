"""Benchmark: a 10^4-pose random conditioning + INDI-margin map on one core.

Times the batched route of ``hexkit condition`` (stroke check, G with legs and platform-only,
singular values, and the margin of one nominal G_n: eigenvalues of G G_n^-1, inner and loop
radii, mass-scale bounds) and, in the same run, the bare per-pose cost of G from the
constrained Pinocchio model: the whole ``effectiveness_pinocchio`` call (IK, tree
configuration, constraintDynamics, solve) and the bare ``constraint_chol.solve`` on the six unit
columns. Prints the ratios. Target: the 10^4-pose map under 2 s. Run on demand:

    python benchmarks/bench_condition.py [--poses N] [--repeat R]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # one core
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402


def _best(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--poses", type=int, default=10_000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)

    import hexkit as hk
    from hexkit.control.nominal import NominalG
    from hexkit.model.kinematics import pose_from_offset
    from hexkit.studies.margins import margin_map
    from hexkit.studies.workspace import conditioning_map, random_offsets, sample_workspace

    hexapod = hk.load()
    ranges = dict(x=(-0.4, 0.4), y=(-0.4, 0.4), z=(-0.3, 0.3), roll=(-0.2, 0.2), pitch=(-0.2, 0.2), yaw=(-0.3, 0.3))
    offsets = random_offsets(args.poses, ranges, seed=0)

    def batched():
        ws = sample_workspace(hexapod, offsets)
        conditioning_map(hexapod, ws)
        margin_map(hexapod, ws, NominalG("setpoint", "platform"))

    def conditioning_only():
        conditioning_map(hexapod, sample_workspace(hexapod, offsets))

    batched()  # warm-up (imports, the cached stable-lambda intervals)
    t_map = _best(batched, args.repeat)
    t_cond = _best(conditioning_only, args.repeat)

    plant = hk.model.ConstrainedDynamics(hexapod)
    ws = sample_workspace(hexapod, offsets)
    poses = [pose_from_offset(hexapod, o) for o in offsets[ws.reachable][:500]]
    t_pin = _best(lambda: [hk.effectiveness_pinocchio(plant, p) for p in poses], 3) / len(poses)
    plant.accelerations(poses[0], hk.Twist.zero(), np.zeros(6))
    t_chol = _best(lambda: [plant.effectiveness() for _ in range(2000)], 3) / 2000

    n = args.poses
    print(f"{n} random poses ({int(ws.reachable.sum())} reachable), one core")
    print(f"{'route':<58}{'total [s]':>11}{'per pose [us]':>15}")
    print(f"{'batched: stroke check + cond(G), cond(G_s)':<58}{t_cond:>11.3f}{1e6 * t_cond / n:>15.2f}")
    print(f"{'batched: + INDI margin (one G_n, both schemes, k bounds)':<58}{t_map:>11.3f}{1e6 * t_map / n:>15.2f}")
    print(f"{'per pose: effectiveness_pinocchio (IK + KKT + solve)':<58}{t_pin * n:>11.3f}{1e6 * t_pin:>15.2f}")
    print(f"{'per pose: bare constraint_chol.solve (6 columns)':<58}{t_chol * n:>11.3f}{1e6 * t_chol:>15.2f}")
    print(f"ratio batched map / bare chol solve per pose:        {t_map / n / t_chol:6.2f}")
    print(f"ratio batched cond only / bare chol solve per pose:  {t_cond / n / t_chol:6.2f}")
    print(f"speed-up of the batched map over effectiveness_pinocchio alone: {t_pin * n / t_map:6.1f}x")
    print(f"target: {n} poses in < 2 s -> {'met' if t_map < 2.0 or n != 10_000 else 'MISSED'} ({t_map:.3f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
