"""Where a control loop's single pose spends its time, measured in the loop.

Run::

    python benchmarks/single_pose_parts.py [EXAMPLE ...] [--rounds 12] [--calls 4000]

For each example (default: particle-box and spine2d-single, the worst
against DAQP in benchmarks/results.md) it times, in one process and in
alternating rounds (so that the machine's minute moves them alike):

* *full*: ``solve_inverse_statics(robot, pose, **options, compiled=True,
  warm_start=sol)``, the benchmark's control loop (the same pose again);
* *kernel as a copy*: the same call with the compiled kernel's call
  replaced by a copy of the output row it returns: what the Python around
  the kernel costs in the loop;
* *no warning*: the same call with ReactionsNotUniqueWarning's call made a
  no-op (the benchmark filters the warning out; calling warnings.warn still
  costs);
* *daqp*: ``daqp.solve`` on the scaled, row-reduced QP, and its answer
  unscaled, as the benchmark's *daqp (prebuilt, floor)* method does.

It prints the median over rounds of each (µs a call), and the ratios. The
kernel's share in the loop is *full* minus *kernel as a copy*. This
replaces tiso's internals for a moment (tiso.solve and tiso._numba's
functions, restored after each round): a measurement, not a test.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

import tiso
import tiso.solve as solve_module

sys.path.insert(0, str(Path(__file__).parent))
from run import Method  # noqa: E402  (the benchmark's own DAQP method)


def daqp_call(problem: tiso.StaticsProblem):
    """run.py's own *daqp (prebuilt, floor)* method on this problem: DAQP on
    the scaled, row-reduced QP, its answer unscaled."""
    method = Method("daqp (prebuilt, floor)", "bare", options={"time_limit": 30.0})
    prepared = method.prepare(None, None, problem)

    def call() -> None:
        method.solve(prepared)

    return call


def measure(name: str, rounds: int, calls: int) -> None:
    ex = tiso.load_example(name)
    robot, pose, options = ex.robot, np.asarray(ex.poses[0]), dict(ex.options)
    sol = tiso.solve_inverse_statics(robot, pose, **options, compiled=True)

    def public() -> None:
        tiso.solve_inverse_statics(
            robot, pose, **options, compiled=True, warm_start=sol
        )

    kernel = solve_module._compiled()
    real_solve, real_warn = kernel.solve_poses, solve_module.warn_not_unique
    rows = real_solve(
        solve_module.plan_for(robot, **options),
        pose.reshape(1, -1).copy(),
        None,
        solve_module.warm_codes(sol, robot.num_cables),
        1e-9,
        tiso.kernel.MAX_STEPS,
        True,
        True,
    )

    def copied(*args, **kwargs):
        return rows.copy()

    def silent(*args, **kwargs):
        return None

    variants = {
        "full": (public, {}),
        "kernel as a copy": (public, {"solve_poses": copied}),
        "no warning": (public, {"warn": silent}),
        "daqp": (daqp_call(sol.problem), {}),
    }
    times: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(rounds):
        for label, (call, patch) in variants.items():
            kernel.solve_poses = patch.get("solve_poses", real_solve)
            solve_module.warn_not_unique = patch.get("warn", real_warn)
            try:
                t0 = time.perf_counter()
                for _ in range(calls):
                    call()
                times[label].append((time.perf_counter() - t0) / calls * 1e6)
            finally:
                kernel.solve_poses, solve_module.warn_not_unique = real_solve, real_warn
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"{name} ({robot.num_cables} cables), {rounds} rounds of {calls} calls:")
    for label, t in med.items():
        print(f"  {label:17s} {t:7.2f} µs  ({t / med['daqp']:.2f}x daqp)")
    print(
        f"  the kernel's call in the loop: {med['full'] - med['kernel as a copy']:.2f} µs;"
        f" the Python around it: {med['kernel as a copy']:.2f} µs"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "examples", nargs="*", default=["particle-box", "spine2d-single"]
    )
    parser.add_argument("--rounds", type=int, default=12)
    parser.add_argument("--calls", type=int, default=4000)
    args = parser.parse_args()
    warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)  # (as run.py)
    for name in args.examples:
        measure(name, args.rounds, args.calls)


if __name__ == "__main__":
    main()
