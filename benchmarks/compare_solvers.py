"""Which QP solver tiso uses, measured: DAQP vs Clarabel on the nine examples.

Run:  python benchmarks/compare_solvers.py

For each example it solves every pose with each backend through tiso (same
scaling, row reduction and certificate) and reports the median time per pose
(best of 5 repeats), the largest relative equilibrium residual and the largest relative difference
of q to the other backend; then it checks that each backend reports a set of
infeasible poses as infeasible. Times are from one run on this machine, side
by side; they are not a test.
"""

from __future__ import annotations

import statistics
import time
import warnings

import numpy as np

import tiso

SOLVERS = ("daqp", "clarabel")
REPEATS = 5


def time_poses(ex: tiso.Example, solver: str) -> tuple[float, float, np.ndarray]:
    times, worst, qs = [], 0.0, []
    for pose in ex.poses:
        problem = tiso.build_inverse_statics(ex.robot, pose, **ex.options)
        best = np.inf
        for _ in range(REPEATS):  # best of a few, so one-pose examples are not noise
            t0 = time.perf_counter()
            sol = tiso.solve_problem(problem, solver=solver)
            best = min(best, time.perf_counter() - t0)
        times.append(best)
        worst = max(worst, sol.relative_residual)
        qs.append(sol.force_densities)
    return statistics.median(times), worst, np.array(qs)


def main() -> None:
    warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
    for s in SOLVERS:  # warm up imports and caches so the first row is fair
        time_poses(tiso.load_example("spine2d-single"), s)
    print(
        "| example | s | median µs/pose daqp | clarabel | ratio | max rel residual daqp | clarabel | max rel Δq |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for ex in tiso.list_examples():
        res = {s: time_poses(ex, s) for s in SOLVERS}
        (ta, ra, qa), (tb, rb, qb) = res["daqp"], res["clarabel"]
        dq = np.max(np.abs(qa - qb) / np.maximum(np.abs(qa), 1e-12))
        print(
            f"| {ex.name} | {ex.robot.num_cables} | {ta * 1e6:.0f} | {tb * 1e6:.0f} | {tb / ta:.1f} |"
            f" {ra:.1e} | {rb:.1e} | {dq:.1e} |"
        )
    print()
    cases = [
        ("spine2d-hardware", {"max_tension": 1.0}),
        ("spine2d-bending", {"min_rest_length": 0.15}),
        ("quadruped-bending", {"max_tension": 5.0}),
        ("particle-fourcable", {"max_tension": 2.0}),
    ]
    print("| infeasible case | poses | reported infeasible: daqp | clarabel |")
    print("|---|---|---|---|")
    for name, extra in cases:
        ex = tiso.load_example(name)
        counts = {}
        for s in SOLVERS:
            traj = ex.solve(solver=s, **extra)
            counts[s] = sum(st == "infeasible" for st in traj.status)
        print(
            f"| {name} {extra} | {ex.num_poses} | {counts['daqp']} | {counts['clarabel']} |"
        )


if __name__ == "__main__":
    main()
