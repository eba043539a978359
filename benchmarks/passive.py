"""Benchmark: a motion with passive cables against the same motion all actuated.

Run::

    python benchmarks/passive.py [--poses 1000] [--repeats 5] [--quick] [--out benchmarks/]

On quadruped-bending (its 20 poses resampled to T poses along the same
path; every cable given a stiffness of 1000 N/m, which the original does
not set: assumed), in one run and side by side:

* ``solve_trajectory`` with every cable actuated (each pose its own QP);
* the same motion with the passive set that :func:`tiso.choose_actuated`
  finds on the original 20 poses (one coupled QP, :mod:`tiso.passive`);
* with the 16 saddle cables passive;
* the route a user would write for the coupled problem: cvxpy + CLARABEL
  over the poses' own StaticsProblems with one rest-length variable per
  passive cable (construction counted), where cvxpy is installed.

Each time is the median of `--repeats` whole calls after one warm-up, in
this process. Every tiso answer is certified; the cvxpy objective is
compared with tiso's. Writes ``passive.md`` and ``passive.json`` into
``--out``. Not part of the test suite.
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import tiso

sys.path.insert(0, str(Path(__file__).parent))
from record import out_folder, write_record  # noqa: E402


def resample(poses: np.ndarray, T: int) -> np.ndarray:
    """T poses along the piecewise linear path through `poses`."""
    s = np.linspace(0.0, poses.shape[0] - 1, T)
    i = np.minimum(s.astype(int), poses.shape[0] - 2)
    f = (s - i)[:, None, None]
    out: np.ndarray = poses[i] * (1 - f) + poses[i + 1] * f
    return out


def quadruped(kappa: float = 1000.0) -> tuple[tiso.Robot, np.ndarray, dict[str, Any]]:
    ex = tiso.load_example("quadruped-bending")
    cables = [dataclasses.replace(c, stiffness=kappa) for c in ex.robot.cables]
    return dataclasses.replace(ex.robot, cables=cables), ex.poses, dict(ex.options)


def timed(fn: Any, repeats: int) -> tuple[float, Any]:
    fn()  # warm-up
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def objective(traj: tiso.TrajectorySolution) -> float:
    return sum(
        0.5 * float(np.sum(traj.solutions[t].problem.weights * q**2))
        for t, q in enumerate(traj.force_densities)
    )


def cvxpy_route(
    robot: tiso.Robot, poses: np.ndarray, options: dict[str, Any], passive: list[str]
) -> float:
    """The coupled problem as a user would write it in cvxpy; its objective."""
    import cvxpy as cp

    names = robot.cable_names
    held = [names.index(n) for n in passive]
    u = cp.Variable(len(held))
    cost: Any = 0
    cons = []
    for pose in poses:
        pr = tiso.build_inverse_statics(robot, pose, **options, sparse=False)
        q = cp.Variable(robot.num_cables)
        cons += [
            q[held]
            == cp.multiply(pr.stiffness[held], 1 - cp.multiply(u, 1 / pr.lengths[held]))
        ]
        cons += [pr.A_b @ q == pr.p_b, q >= pr.lower]
        finite = np.isfinite(pr.upper)
        cons += [q[finite] <= pr.upper[finite]]
        cost = cost + 0.5e-6 * cp.sum(cp.multiply(pr.weights, cp.square(q)))
    prob = cp.Problem(cp.Minimize(cost), cons)
    prob.solve(solver="CLARABEL")
    return float(prob.value) / 1e-6


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="50 poses, 1 repeat")
    ap.add_argument("--out", default=str(Path(__file__).parent))
    args = ap.parse_args(argv)
    out = None if args.quick else out_folder(args.out)
    T, repeats = (50, 1) if args.quick else (args.poses, args.repeats)
    robot, poses20, options = quadruped()
    t0 = time.perf_counter()
    choice = tiso.choose_actuated(robot, poses20, **options)
    choose_time = time.perf_counter() - t0
    poses = resample(poses20, T)
    saddles = [n for n in robot.cable_names if n.startswith("S")]
    rows = []
    base_time, base = timed(
        lambda: tiso.solve_trajectory(robot, poses, **options), repeats
    )
    rows.append(("all 32 cables actuated", base_time, base))
    for label, passive in (
        (f"choose_actuated's set: {len(choice.passive)} passive", list(choice.passive)),
        ("the 16 saddle cables passive", saddles),
    ):
        t, traj = timed(
            lambda p=passive: tiso.solve_trajectory(robot, poses, **options, passive=p),
            repeats,
        )
        rows.append((label, t, traj))
    lines = [
        f"# Passive cables: quadruped-bending, {T} poses",
        "",
        f"Machine: {platform.processor() or platform.machine()}, Python"
        f" {platform.python_version()}, tiso {tiso.__version__}; median of"
        f" {repeats} calls after a warm-up, one run. Stiffness 1000 N/m on every"
        " cable (assumed: the original sets none).",
        "",
        f"choose_actuated on the 20-pose motion: {len(choice.actuated)} actuated"
        f" ({', '.join(choice.actuated)}), found in {choose_time:.2f} s"
        f" ({len(choice.tried)} trial solves).",
        "",
        "| motion | time (s) | per pose (ms) | vs all actuated | status | objective |",
        "|---|---|---|---|---|---|",
    ]
    record: dict[str, Any] = {"poses": T, "repeats": repeats, "choose_actuated": {
        "actuated": list(choice.actuated), "passive": list(choice.passive),
        "seconds": choose_time}, "rows": []}  # fmt: skip
    for label, t, traj in rows:
        ok = "all certified" if traj.success else f"{len(traj.failed)} failed"
        obj = objective(traj) if traj.success else float("nan")
        lines.append(
            f"| {label} | {t:.3f} | {t / T * 1e3:.3f} | {t / base_time:.1f}x | {ok} | {obj:.6g} |"
        )
        record["rows"].append(
            {"motion": label, "seconds": t, "success": traj.success, "objective": obj}
        )
    try:
        import cvxpy  # noqa: F401
    except ImportError:
        lines.append("")
        lines.append("(cvxpy not installed: its route left out)")
    else:
        passive = list(choice.passive)
        t0 = time.perf_counter()
        value = cvxpy_route(robot, poses, options, passive)
        t_cvx = time.perf_counter() - t0
        ours = objective(rows[1][2])
        lines.append(
            f"| cvxpy + CLARABEL, choose_actuated's set (built and solved once) | {t_cvx:.3f}"
            f" | {t_cvx / T * 1e3:.3f} | {t_cvx / base_time:.1f}x | objective gap"
            f" {abs(value - ours) / ours:.1e} | {value:.6g} |"
        )
        record["rows"].append({"motion": "cvxpy", "seconds": t_cvx, "objective": value})
    text = "\n".join(lines) + "\n"
    print(text)
    if out is not None:
        write_record(out, "passive", text, record)
    return 0


if __name__ == "__main__":
    sys.exit(main())
