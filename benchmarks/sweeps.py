"""Benchmark: a pose map of quadruped-bending through tiso.sweep (Dask) against
one process solving the same poses.

Run::

    python benchmarks/sweeps.py [--side 1000] [--out benchmarks/]

The map is ``spine2.z`` (offset -5 mm to 5 mm) against ``spine2.phi_y`` (-2 to 2
degrees), side x side points, every one feasible (checked). Side by side, in
one run:

* one process: ``solve_trajectory`` on all the map's poses at once (the
  batch route; the floor a sweep's per-core rate is compared with);
(the one-process rate is measured on `--direct-points` poses of the map:
a million at once would hold gigabytes of results), each sweep streamed to
a scratch Zarr store;

* ``tiso.sweep`` on this machine's cores (Dask's forked processes, the
  default);
* ``tiso.sweep`` on a ``distributed.LocalCluster`` of 1, 2 and 4 worker
  processes (one thread each; the cluster's start is timed apart);

and the cost of one task (a block of 20,000 points), from which the note
estimates a 100-node cluster. Each row has its wall time and its CPU time
(this process, the local engine's forked workers, a cluster's workers as
they report it): on a machine that other work shares, the wall-clock
ratio moves with that work, the CPU ratio says what Dask itself costs. Writes ``sweeps.md`` and ``sweeps.json`` into
``--out``. Not part of the test suite.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import tiso
from tiso.sweeps import parse_axis

sys.path.insert(0, str(Path(__file__).parent))
from record import out_folder, write_record  # noqa: E402


def quadruped_grid(side: int) -> dict[str, str]:
    """The map of quadruped-bending both sweep benchmarks solve: side x side."""
    return {"spine2.z": f"-5mm:5mm:{side}", "spine2.phi_y": f"-2deg:2deg:{side}"}


def machine_cores() -> int:
    """The cores this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def own_cpu_seconds() -> float:
    """This process's CPU time (s): its threads (a LocalCluster's scheduler)."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    return me.ru_utime + me.ru_stime


def cpu_seconds() -> float:
    """CPU time (s) of this process and of its children that have ended
    (the local engine's forked workers end with each compute)."""
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own_cpu_seconds() + kids.ru_utime + kids.ru_stime


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--side", type=int, default=1000, help="points per axis (side^2 in all)"
    )
    ap.add_argument("--out", default=str(Path(__file__).parent))
    ap.add_argument("--workers", default="1,2,4")
    ap.add_argument(
        "--direct-points",
        type=int,
        default=100_000,
        help="poses the one-process rate is measured on (a sample of the map)",
    )
    ap.add_argument(
        "--compiled",
        action="store_true",
        help="the compiled route (default: numpy lanes, no compile)",
    )
    args = ap.parse_args(argv)
    out = out_folder(args.out)
    ex = tiso.load_example("quadruped-bending")
    grid = quadruped_grid(args.side)
    n = args.side**2
    cores = machine_cores()
    # one process: the same poses in one batch
    axes = [parse_axis(ex.robot, f"{k}={v}") for k, v in grid.items()]
    base = ex.poses[0]
    zz, pp = np.meshgrid(axes[0].values, axes[1].values, indexing="ij")
    pick = np.linspace(0, n - 1, min(n, args.direct_points)).astype(int)
    poses = np.repeat(base[None], pick.size, axis=0)
    poses[:, 2, 2] += zz.ravel()[pick]
    poses[:, 2, 4] += pp.ravel()[pick]
    route = {"compiled": bool(args.compiled)}

    def one_process() -> tuple[float, float]:
        """The whole map's wall and CPU time at the sample's one-process rate (s)."""
        t0, c0 = time.perf_counter(), cpu_seconds()
        direct = tiso.solve_trajectory(
            ex.robot, poses, **ex.options, **route, progress=False
        )
        took, cpu = time.perf_counter() - t0, cpu_seconds() - c0
        assert direct.success, "the map must be feasible everywhere"
        return took * n / pick.size, cpu * n / pick.size

    load_start = os.getloadavg() if hasattr(os, "getloadavg") else None
    t_before, c_before = one_process()
    rows: list[tuple[str, float, float, int, float]] = []
    import tempfile

    scratch = Path(tempfile.mkdtemp(prefix="tiso-sweep-bench-"))
    t0, c0 = time.perf_counter(), cpu_seconds()  # (forked workers: reaped within)
    local = tiso.sweep(ex, grid=grid, out=scratch / "local", **route)
    t_local, c_local = time.perf_counter() - t0, cpu_seconds() - c0
    assert int((local["status"] == 0).sum()) == n
    rows.append(
        (f"tiso.sweep, this machine ({cores} cores)", t_local, c_local, cores, 0.0)
    )
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        Client = LocalCluster = None  # type: ignore[assignment,misc]
    if LocalCluster is not None:
        for w in (int(v) for v in args.workers.split(",")):
            t0 = time.perf_counter()
            with (
                LocalCluster(
                    n_workers=w,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                ) as cluster,
                Client(cluster) as client,
            ):
                start = time.perf_counter() - t0
                before = client.run(time.process_time)  # (each worker's CPU)
                t0, c0 = time.perf_counter(), own_cpu_seconds()
                ds = tiso.sweep(
                    ex, grid=grid, client=client, out=scratch / f"cluster{w}", **route
                )
                took = time.perf_counter() - t0
                after = client.run(time.process_time)
                cpu = own_cpu_seconds() - c0 + sum(after[k] - before[k] for k in after)
            assert int((ds["status"] == 0).sum()) == n
            rows.append(
                (f"tiso.sweep, LocalCluster of {w} worker(s)", took, cpu, w, start)
            )
    # (measured before and after the sweeps: other work on the machine
    # changes the rate over minutes, and each sweep is compared with both)
    t_after, c_after = one_process()
    load_end = os.getloadavg() if hasattr(os, "getloadavg") else None
    t_direct = 0.5 * (t_before + t_after)
    c_direct = 0.5 * (c_before + c_after)
    rows.insert(
        0,
        (
            f"one process, solve_trajectory ({pick.size:,} of the poses, scaled;"
            f" {t_before:.1f} s before the sweeps, {t_after:.1f} s after: the mean)",
            t_direct,
            c_direct,
            1,
            0.0,
        ),
    )
    per_core = n / t_direct
    per_cpu = n / c_direct
    block = min(20_000, n)
    task = block / per_core
    lines = [
        f"# Sweep: quadruped-bending pose map, {args.side} x {args.side} = {n:,} points",
        "",
        f"Machine: {platform.machine()}, {cores} cores, Python {platform.python_version()},"
        f" tiso {tiso.__version__}; one run, {time.strftime('%Y-%m-%d')};"
        f" {'compiled' if args.compiled else 'numpy lanes'} route; load average"
        f" (1, 5, 15 min) {load_start} at the start, {load_end} at the end (other"
        " work on the machine shows here).",
        "",
        "| route | seconds | points/s | workers | points/s per worker vs one process"
        " | CPU s | points per CPU s vs one process | cluster start (s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    record: dict[str, Any] = {
        "points": n,
        "cores": cores,
        "one_process_seconds": [t_before, t_after],
        "load_average": [load_start, load_end],
        "rows": [],
    }
    for label, t, cpu, w, start in rows:
        rate = n / t
        lines.append(
            f"| {label} | {t:.2f} | {rate:,.0f} | {w} | {rate / w / per_core:.2f}"
            f" | {cpu:.1f} | {n / cpu / per_cpu:.2f} | {start:.1f} |"
        )
        record["rows"].append(
            {
                "route": label,
                "seconds": t,
                "cpu_seconds": cpu,
                "points_per_s": rate,
                "workers": w,
                "start": start,
            }
        )
    lines += [
        "",
        f"One task of {block:,} points takes about {task:.2f} s on one core here, so a"
        f" 100-node cluster of {cores} cores each would take the same map in about"
        f" {n / (per_core * 100 * cores):.2f} s of solving, if the scheduler keeps up"
        " (Dask schedules a task in about a millisecond) and the store's file system"
        " takes the writes.",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    import shutil

    shutil.rmtree(scratch, ignore_errors=True)
    write_record(out, "sweeps", text, record)
    return 0


if __name__ == "__main__":
    sys.exit(main())
