"""Benchmark: an infeasible pose map against the same map feasible.

Run::

    python benchmarks/sweep_infeasible.py [--side 300] [--out benchmarks/]

The map is quadruped-bending's ``spine2.z`` (-5 mm to 5 mm) against
``spine2.phi_y`` (-2 to 2 degrees), side x side points, solved by
``tiso.sweep`` on this machine's cores, in one run and side by side:

* with the example's options: every point feasible (checked);
* with a tension limit (``max_tension``) halfway between the largest lower
  bound of any cable (c times its length: the bounds do not cross) and the
  smallest largest tension over the feasible map: every point infeasible
  (checked), each one to be proven so (detection only, the default).

Writes ``sweep_infeasible.md`` and ``sweep_infeasible.json`` into
``--out``. Not part of the test suite.
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

import tiso

sys.path.insert(0, str(Path(__file__).parent))
from record import out_folder, write_record  # noqa: E402
from sweeps import machine_cores, quadruped_grid  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--side", type=int, default=300, help="points per axis")
    ap.add_argument("--out", default=str(Path(__file__).parent))
    args = ap.parse_args(argv)
    out = out_folder(args.out)
    ex = tiso.load_example("quadruped-bending")
    grid = quadruped_grid(args.side)
    n = args.side**2
    cores = machine_cores()
    scratch = Path(tempfile.mkdtemp(prefix="tiso-sweep-infeasible-"))
    t0 = time.perf_counter()
    feasible = tiso.sweep(ex, grid=grid, out=scratch / "feasible")
    t_feasible = time.perf_counter() - t0
    assert int((feasible["status"] == 0).sum()) == n, "every point must be feasible"
    # a limit the bounds allow (above c l of every cable) that no point meets
    first = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    c = float(ex.options["min_force_density"])
    floor = float(np.max(c * first.cable_lengths))
    least = float(np.nanmin(feasible["max_tension"].values))
    limit = 0.5 * (floor + least)
    t0 = time.perf_counter()
    infeasible = tiso.sweep(
        ex,
        grid=grid,
        out=scratch / "infeasible",
        **{**ex.options, "max_tension": limit},
    )
    t_infeasible = time.perf_counter() - t0
    assert int((infeasible["status"] == 1).sum()) == n, "every point must be infeasible"
    import shutil

    shutil.rmtree(scratch, ignore_errors=True)
    ratio = t_infeasible / t_feasible
    lines = [
        f"# Sweep: infeasible points, quadruped-bending, {args.side} x {args.side}"
        f" = {n:,} points",
        "",
        f"Machine: {platform.machine()}, {cores} cores, Python"
        f" {platform.python_version()}, tiso {tiso.__version__}; one run,"
        f" {time.strftime('%Y-%m-%d')}; tiso.sweep on this machine's cores"
        " (numpy lanes route), detection only.",
        "",
        "| map | seconds | points/s | status |",
        "|---|---|---|---|",
        f"| the example's options | {t_feasible:.2f} | {n / t_feasible:,.0f} |"
        f" {n:,} solved |",
        f"| max_tension = {limit:.3f} N (bounds {floor:.3f} N; least largest tension"
        f" {least:.3f} N) | {t_infeasible:.2f} | {n / t_infeasible:,.0f} |"
        f" {n:,} infeasible |",
        "",
        f"An infeasible point costs {ratio:.2f}x a feasible one.",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    record: dict[str, Any] = {
        "points": n,
        "cores": cores,
        "max_tension": limit,
        "feasible_seconds": t_feasible,
        "infeasible_seconds": t_infeasible,
        "ratio": ratio,
    }
    write_record(out, "sweep_infeasible", text, record)
    return 0


if __name__ == "__main__":
    sys.exit(main())
