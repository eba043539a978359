"""Work spread over this machine's cores: how many worker processes a job
gets, its parts, and the one local engine (dask's schedulers) that runs them.

Used by :func:`tiso.solve_trajectory`, :func:`tiso.verify_solution`,
:func:`tiso.monte_carlo` and :func:`tiso.sweep`. Dask is imported when
first used: ``import tiso`` does not need it.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ._notice import progress_bar
from .exceptions import ModelError

__all__ = [
    "check_workers",
    "compute_locally",
    "contiguous_parts",
    "import_dask",
    "in_parts",
    "step_by_parts",
    "usable_cores",
    "workers_for",
]


def usable_cores() -> int:
    """The CPU cores this process may run on (its affinity, where the
    system has one: a container or `taskset` may allow fewer than the
    machine has)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def check_workers(workers: Any) -> int:
    """`workers` as a number of processes: None for one per usable CPU
    core; ModelError for anything but a whole number >= 1."""
    if workers is None:
        return usable_cores()
    if (
        isinstance(workers, bool)
        or not isinstance(workers, int | np.integer)
        or workers < 1
    ):
        raise ModelError(
            f"`workers` must be a whole number >= 1 or None, got {workers!r}"
        )
    return int(workers)


def workers_for(workers: int, parts: int, work: int, least: int) -> int:
    """How many of `workers` processes to use for `parts` independent parts
    with `work` poses in all, each process given `least` of them at least
    (1: this process)."""
    return max(1, min(workers, parts, work // least))


def contiguous_parts(T: int, k: int) -> list[tuple[int, int]]:
    """range(T) in `k` contiguous parts of near-equal size, (start, stop)."""
    edges = np.linspace(0, T, k + 1).round().astype(int).tolist()
    return list(zip(edges[:-1], edges[1:], strict=True))


def import_dask() -> Any:
    """dask (imported when first used: ``import tiso`` does not need it)."""
    import importlib

    return importlib.import_module("dask")


def compute_locally(
    tasks: Sequence[Any],
    workers: int,
    *,
    threads: bool = False,
    progress: bool = False,
    on_done: Callable[[int], None] | None = None,
) -> tuple[Any, ...]:
    """Dask tasks on this machine: `workers` processes (forked where the
    platform can, so that a script needs no ``__main__`` guard) or threads,
    or in this process for one task or one worker. The one local engine of
    ``solve_trajectory(workers=...)``, :func:`tiso.sweep` and
    ``monte_carlo(workers=...)``. `progress`: dask's progress bar;
    `on_done`: called here with a task's index in `tasks` as it ends (a
    progress bar of the caller's; not for a task that raises; tasks are
    told apart by their dask keys, so each must be its own)."""
    import importlib
    import multiprocessing

    dask = import_dask()
    local: dict[str, Any] = {"scheduler": "synchronous"}
    if len(tasks) > 1 and workers > 1:
        kind = "threads" if threads else "processes"
        local = {"scheduler": kind, "num_workers": min(len(tasks), workers)}
        if kind == "processes":
            # one task at a time to a process: dask's default hands ready
            # tasks out six at a time, so that two tasks (a trajectory's two
            # halves) both went to one process and the other stayed idle
            local["chunksize"] = 1
    pool = None
    if local["scheduler"] == "threads":
        # a pool of this call's own, given to this compute only: dask's
        # threaded scheduler keeps one per thread and size for the process,
        # and a child forked from a process that had solved on threads
        # inherited it without its threads (and waited for ever)
        threaded = importlib.import_module("dask.threaded")
        executor: Any = getattr(threaded, "ContextAwareThreadPoolExecutor", None)
        if executor is None:  # (older dask: contextvars stay the caller's)
            from concurrent.futures import ThreadPoolExecutor

            executor = ThreadPoolExecutor
        pool = local["pool"] = executor(local.pop("num_workers"))
    fork = "fork" in multiprocessing.get_all_start_methods()
    try:
        with contextlib.ExitStack() as stack:
            if fork:
                stack.enter_context(
                    dask.config.set({"multiprocessing.context": "fork"})
                )
            if progress:
                bar = importlib.import_module("dask.diagnostics").ProgressBar
                stack.enter_context(bar())
            if on_done is not None:
                index = {task.key: i for i, task in enumerate(tasks)}
                done = on_done

                def posttask(key: Any, *_: Any) -> None:
                    if key in index:
                        done(index[key])

                callbacks = importlib.import_module("dask.callbacks")
                stack.enter_context(callbacks.Callback(posttask=posttask))
            out = tuple(dask.compute(*tasks, **local))
    except BaseException:  # (Ctrl-C: the running chunks are not waited for)
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)
        raise
    if pool is not None:
        pool.shutdown()
    return out


def step_by_parts(bar: Any, sizes: Sequence[int]) -> Callable[[int], None] | None:
    """The `on_done` of :func:`compute_locally` that steps `bar` (a
    progress bar, or None: no callback) by part i's `sizes[i]` poses as the
    part ends, each step drawn then (tqdm would wait a tenth of a second
    between draws, and leave the last one undrawn as the bar closes)."""
    if bar is None:
        return None
    bar.mininterval = 0.0

    def done(i: int) -> None:
        bar.update(sizes[i])

    return done


def in_parts(
    run: Callable[[Any, Any], Any], parts: list[Any], sizes: list[int],
    workers: int, progress: bool | None,
) -> list[Any]:  # fmt: skip
    """run(part, step) of every part (of `sizes` poses): here, `step()`
    after each pose, or on `workers` processes of the one local engine
    (:func:`compute_locally`), the bar stepped by a part's
    poses as it ends."""
    bar = progress_bar(sum(sizes), progress)
    try:
        if workers <= 1:
            step = None if bar is None else (lambda: bar.update(1))
            return [run(part, step) for part in parts]
        delayed = import_dask().delayed
        tasks = [delayed(run, pure=False)(part, None) for part in parts]
        return list(compute_locally(tasks, workers, on_done=step_by_parts(bar, sizes)))
    finally:
        if bar is not None:
            bar.close()
