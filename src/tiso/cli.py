"""The ``tiso`` command line: a thin shell over the library.

    tiso examples                      list the built-in examples
    tiso run NAME|FILE --out DIR       solve one, print a summary, write results
    tiso solve FILE [--pose K] [--out DIR]
    tiso check FILE [--pose K]         validate a robot file, report on it and
                                       check that every pose can be held
    tiso plot DIR                      redraw figures and report.html from saved results
    tiso verify DIR|FILE [--engine statics|mujoco] [--noise NAME=SIZE ...]
                                       check that the rest lengths hold every pose
    tiso export-mujoco DIR|FILE --pose K -o robot.xml [--actuated]
                                       the robot in one pose as a MuJoCo model
                                       (actuated: with the motion's controls)
    tiso import-mujoco robot.xml -o robot.toml [--key NAME]
                                       a MuJoCo model as a tiso robot file
    tiso audit robot.xml [--qpos log.csv|log.npz] [--key NAME] [--out DIR]
                                       the tensions a MuJoCo model's poses need,
                                       and whether its own rest lengths hold it
    tiso schema                        print the JSON Schema of robot files

tiso's own errors become one line on stderr and exit status 1 (``--debug``
shows the traceback); a command line that argparse rejects exits with its
status 2; a trajectory in which some pose failed is written in
full and exits with status 3, as does ``tiso verify`` when a pose does not
hold; a motion whose poses all solved but whose times ask some motor for
more than its ``max_speed`` is written too and exits with status 4.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import shlex
import sys
import time
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._atomic import check_output_folder
from ._notice import said_if_slow
from ._version import __version__
from .exceptions import (
    ModelError,
    ReactionsNotUniqueWarning,
    StiffnessError,
    TensegrityError,
    UnitWarning,
    close_matches,
    did_you_mean,
    listed,
)
from .files import FORMAT_VERSION, example_to_dict, load, robot_schema
from .io import write_results
from .model import Robot, cable_indices
from .robots import EXAMPLE_NAMES, Example, list_examples, load_example
from .trajectory import TrajectorySolution, solve_trajectory

EXIT_ERROR = 1
EXIT_POSES_FAILED = 3
#: Every pose solved, but the motion's times ask some motor for more than its
#: max_speed (the speed check): the commands are written, and cannot be followed.
EXIT_MOTORS_TOO_SLOW = 4


def _cmd_examples(args: argparse.Namespace) -> int:
    width = max(len(n) for n in EXAMPLE_NAMES)
    for ex in list_examples():
        r = ex.robot
        print(
            f"{ex.name:<{width}}  {r.dimension}D  {ex.num_poses:>3} pose{'s' if ex.num_poses > 1 else ' '}"
            f"  {r.num_cables:>3} cables  {ex.summary}"
        )
    return 0


def _binding_summary(ex: Example, traj: TrajectorySolution) -> list[str]:
    """One line per kind of bound: the cables at it, with how many poses."""
    labels = {
        "min_force_density": "at min force density",
        "min_rest_length": "at min rest length",
        "max_tension": "at max tension",
    }
    ok = [t for t in range(traj.num_poses) if traj.status[t] == "optimal"]
    lines = []
    for key, label in labels.items():
        counts: dict[int, int] = {}
        for t in ok:
            for i, a in enumerate(traj.active_bounds[t]):
                if a == key:
                    counts[i] = counts.get(i, 0) + 1
        if not counts:
            continue
        names = ex.robot.cable_names
        if len(ok) == 1:
            shown = ", ".join(names[i] for i in sorted(counts))
        else:
            shown = ", ".join(
                f"{names[i]} {n}/{len(ok)}" for i, n in sorted(counts.items())
            )
        lines.append(f"  {label}: {shown}")
    return lines


def _is_mjcf(path: str | Path) -> bool:
    """Whether `path` names a MuJoCo model (tiso.mjcf is imported only here,
    when a command first needs it)."""
    from .mjcf import MJCF_SUFFIXES

    return Path(path).suffix.lower() in MJCF_SUFFIXES


@contextlib.contextmanager
def _reading_notes(category: type[Warning]) -> Iterator[None]:
    """Warnings of `category` raised while reading a model, each printed
    as a note on stderr once the reading is done."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", category)
        yield
    for w in caught:
        print(f"tiso: note: {w.message}", file=sys.stderr)


def _load_target(
    target: str, *, folders: bool = False, args: argparse.Namespace | None = None
) -> Example:
    """A built-in example by name, or a robot file by path (`folders`: the
    command also takes a results folder, which the caller handles); an MJCF
    file with the command's --key and --skip-unsupported. The command's
    --stiffness goes to every cable that has none (a robot file's before
    its cables are checked: a passive cable without one is an error at its
    field otherwise), its --min-force-density to the solve's options."""
    ex = _loaded(target, folders, args)
    c = None if args is None else _min_force_density_arg(args)
    if c is None:
        return ex
    return dataclasses.replace(ex, options={**ex.options, "min_force_density": c})


def _loaded(target: str, folders: bool, args: argparse.Namespace | None) -> Example:
    """:func:`_load_target`'s robot, before its --min-force-density."""
    path = Path(target)
    key = getattr(args, "key", None)
    skip = bool(getattr(args, "skip_unsupported", False))
    stiffness = None if args is None else _stiffness_arg(args)
    if _is_mjcf(target):
        from .mjcf_import import from_mjcf

        with _reading_notes(Warning):  # (what the reader left out, or caveats)
            ex = from_mjcf(path, key=key, skip_unsupported=skip)
        return ex.with_stiffness(stiffness)
    if key is not None or skip:
        raise ModelError(
            f"--key and --skip-unsupported are for MuJoCo models (.xml), got {target!r}"
        )
    if target.lower() in EXAMPLE_NAMES and path.suffix == "":
        # (a built-in name wins over a stray file of that name)
        return load_example(target).with_stiffness(stiffness)
    if path.is_dir():
        raise ModelError(
            f"{target!r} is a folder: give a robot file (.toml, .json, or MJCF .xml) or an example"
        )
    if path.suffix.lower() in (".toml", ".json", ".xml", ".mjcf") or path.exists():
        with _reading_notes(UnitWarning):  # (e.g. a bare angle in rad)
            return load(path, stiffness=stiffness)
    what = "file, folder or example" if folders else "file or example"
    hint = did_you_mean(target.lower(), EXAMPLE_NAMES, n=1) or (
        f" (the examples: {', '.join(EXAMPLE_NAMES)})"
    )
    raise ModelError(f"no such {what}: {target!r}{hint}")


def _per_pose(seconds: float) -> str:
    """A time per pose in the unit that suits it."""
    if seconds < 1e-3:
        return f"{seconds * 1e6:.1f} us"
    return f"{seconds * 1e3:.2f} ms"


def _solve_and_report(ex: Example, args: argparse.Namespace, out: Path | None) -> int:
    poses = ex.poses
    # motor commands (motors.csv): cables with an actuator, and a calibration pose
    has_motors = ex.calibration_pose is not None and any(
        c.actuator is not None for c in ex.robot.cables
    )
    pose_index = getattr(args, "pose", None)
    if pose_index is not None and ex.robot.passive.any() and ex.num_poses > 1:
        raise ModelError(
            "--pose K solves one pose, but with passive cables the motion is one"
            " problem (their rest lengths serve every pose): solve without --pose"
        )
    if pose_index is not None:
        pose_index = _pose_arg(pose_index, ex.num_poses)
        poses = ex.poses[pose_index : pose_index + 1]
    if out is not None:  # refuse, before solving, to write over a file of the user's
        from ._atomic import check_free
        from .io import result_file_names

        cal = ex.calibration_pose is not None
        names = result_file_names(ex.robot, retractions=cal, motors=has_motors)
        if getattr(args, "plot", False):
            from .plot import figure_file_names

            names += figure_file_names(ex.robot, len(poses), retractions=cal)
        check_free(out, names)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ReactionsNotUniqueWarning)
        times = ex.times
        if times is not None and pose_index is not None:
            times = times[pose_index : pose_index + 1]
        traj = solve_trajectory(
            ex.robot, poses, **{**ex.options, "solver": args.solver}, progress=None,
            times=times,
        )  # fmt: skip
        elapsed = traj.solve_time
    notes = sorted(
        {
            str(w.message)
            for w in caught
            if issubclass(w.category, ReactionsNotUniqueWarning)
        }
    )
    retractions = None
    if ex.calibration_lengths is not None:
        retractions = traj.retractions(ex.calibration_lengths)
    motors = None
    if has_motors and ex.calibration_lengths is not None:
        from .motors import motor_commands

        motors = motor_commands(ex.robot, traj, ex.calibration_lengths)
    files = []
    if out is not None:
        inputs = example_to_dict(ex)
        files = write_results(
            out,
            ex.robot,
            traj,
            poses=poses,
            retractions=retractions,
            meta={
                "example": ex.name,
                "source": ex.source,
                "options": _jsonable(ex.options),
                "pose_index": pose_index,
            },
            inputs=inputs,
            first_pose=pose_index or 0,
            motors=motors,
        )
    r = ex.robot
    solved = traj.num_poses - len(traj.failed)
    T = traj.num_poses
    # (the speed check: a motion with motors, calibration and times)
    timed = motors is not None and motors.times is not None and T > 1
    first = pose_index if pose_index is not None else 0  # index of traj's pose 0
    print(f"{ex.name}: {ex.summary}" if ex.summary else ex.name)
    print(
        f"  {T} pose{'s' if T != 1 else ''}, {r.num_cables} cables, {r.num_bodies} bodies"
        f" ({r.free_bodies.size} balanced), {r.dimension}D"
    )
    setup = (
        f"; setup {traj.setup_time * 1e3:.1f} ms"
        if traj.setup_time < 1.0
        else f"; setup {traj.setup_time:.1f} s"
    )
    print(
        f"  solved {solved}/{T} poses in {elapsed * 1e3:.1f} ms"
        f" ({_per_pose(elapsed / T)} per pose{setup})"
    )
    if solved:
        tmax, imax = (
            int(v)
            for v in np.unravel_index(np.nanargmax(traj.tensions), traj.tensions.shape)
        )
        print(
            f"  largest tension {traj.tensions[tmax, imax]:.4g} N (cable {r.cable_names[imax]}, pose {tmax + first})"
        )
        print(
            f"  largest equilibrium residual {np.nanmax(traj.equilibrium_residuals):.2g}"
            " (N or N m)"
        )
        if retractions is not None:
            print(
                f"  motor retractions {np.nanmin(retractions) * 1e3:.1f} to"
                f" {np.nanmax(retractions) * 1e3:.1f} mm from the calibration pose"
            )
        if timed and motors is not None:
            print(f"  motors: {motors.timing_line()}")
        binding = _binding_summary(ex, traj)
        if not binding:
            print("  binding bounds: none")
        else:
            print(
                "  binding bounds (cable poses/total):"
                if T > 1
                else "  binding bounds:"
            )
            for line in binding:
                print(line)
    if ex.calibration_pose is None and any(c.actuator for c in ex.robot.cables):
        notes.append(
            "the cables have actuators but the motion has no calibration pose"
            " ([motion] calibration = ...): no motor commands (motors.csv) and no"
            " speed check"
        )
    short = _short_rest_lengths(r, traj.rest_lengths)
    if short:
        notes.append(short)
    for note in notes:
        print(f"  note: {note}")
    if traj.passive and solved:
        held = [r.cable_names.index(n) for n in traj.passive]
        print(
            "  passive cables (one rest length each for every pose): "
            + ", ".join(
                f"{n} {traj.rest_lengths[0, i]:.6g} m"
                for n, i in zip(traj.passive, held, strict=True)
            )
        )
    if traj.passive and traj.failed:  # (the motion is one problem: one message)
        print(f"  {traj.status[traj.failed[0]]}: {traj.messages[traj.failed[0]]}")
    else:
        for t in traj.failed:
            print(f"  pose {t + first}: {traj.status[t]}: {traj.messages[t]}")
    if T == 1 and solved and out is None:
        print(f"  {'cable':<12} {'tension N':>12} {'q N/m':>12} {'rest m':>10}  bound")
        for i, name in enumerate(r.cable_names):
            u = traj.rest_lengths[0, i]
            print(
                f"  {name:<12} {traj.tensions[0, i]:>12.6g} {traj.force_densities[0, i]:>12.6g}"
                f" {'' if np.isnan(u) else f'{u:.6g}':>10}  {traj.active_bounds[0][i]}"
            )
    drawn = None
    if out is not None and getattr(args, "plot", False):
        from .plot import write_figures

        t1 = _start_drawing(T)
        files += write_figures(
            out,
            r,
            traj,
            retractions=retractions,
            calibration_lengths=ex.calibration_lengths,
            title=ex.name,
            summary=ex.summary,
        )
        drawn = time.perf_counter() - t1
    if out is None and T > 1:
        print(
            "  nothing written: --out DIR saves the results (CSV, JSON, NPZ);"
            " --pose K shows one pose's tensions"
        )
    if files:
        took = "" if drawn is None else f" (figures drawn in {drawn:.1f} s)"
        print(f"  wrote {', '.join(str(f) for f in files)}{took}")
        if np.isnan(r.stiffness).all():  # (what a controller would look for)
            print(
                "  no rest lengths or motor commands: no cable has a stiffness"
                ' (give the cables one in the robot file, e.g. `stiffness = "1000 N/m"`,'
                " or here with --stiffness 1000)"
            )
    if traj.failed:
        return EXIT_POSES_FAILED
    if timed and motors is not None and not motors.keeps_up:
        return EXIT_MOTORS_TOO_SLOW
    return 0


def _short_rest_lengths(robot: Robot, rest_lengths: Any) -> str | None:
    """A note where solved poses need a rest length <= 0 (a cable's tension
    over its stiffness times its length: too soft for its pull), which no
    cable can have and a controller cannot use; None where none does."""
    with np.errstate(invalid="ignore"):  # (NaN: no stiffness, or not solved)
        short = np.asarray(rest_lengths, dtype=float) <= 0.0
    if not short.any():
        return None
    from .forward import TOO_SOFT

    cables = [repr(robot.cable_names[i]) for i in np.flatnonzero(short.any(axis=0))]
    poses, T = int(short.any(axis=1).sum()), short.shape[0]
    return (
        f"cable(s) {listed(cables)} need a rest length <= 0 at {poses} of {T}"
        f" pose(s): {TOO_SOFT}"
    )


def _start_drawing(num_poses: int | None = None) -> float:
    """Say on stderr, before it starts (seconds of matplotlib), that drawing
    begins: a trajectory's figures (its animation from two poses on), or
    without `num_poses` a sweep's maps; the time it starts."""
    what = "the maps" if num_poses is None else "the figures"
    if num_poses is not None and num_poses > 1:
        what += ", the animation"
    print(f"  drawing {what} and report.html ...", file=sys.stderr, flush=True)
    return time.perf_counter()


def _jsonable(options: dict[str, object]) -> dict[str, object]:
    return {
        k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in options.items()
    }


def _cmd_run(args: argparse.Namespace) -> int:
    ex = _load_target(args.name, args=args)
    out = check_output_folder(args.out)  # fail before solving, not after
    return _solve_and_report(ex, args, out)


def _cmd_solve(args: argparse.Namespace) -> int:
    if args.plot and not args.out:
        raise ModelError("--plot needs --out DIR (the folder for the figures)")
    ex = _load_target(args.file, args=args)
    out = check_output_folder(args.out) if args.out else None
    return _solve_and_report(ex, args, out)


def _cmd_check(args: argparse.Namespace) -> int:
    from .check import check_robot

    ex = _load_target(args.file, args=args)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ReactionsNotUniqueWarning)
        passive = _expanded(ex, _passive_arg(args), "--passive")
        if passive and args.pose is not None:
            raise ModelError(
                "--passive checks the whole motion as one problem: give it without --pose"
            )
        report = check_robot(
            ex,
            pose_index=None
            if args.pose is None
            else _pose_arg(args.pose, ex.num_poses),
            **({} if passive is None else {"passive": passive}),
        )
    if _is_mjcf(args.file):
        print(f"{args.file}: MuJoCo model, read as a tiso robot ({ex.summary})")
    elif Path(args.file).exists():
        print(f"{args.file}: valid robot file (format {FORMAT_VERSION})")
    else:
        print(args.file)
    print(report.format())
    for note in sorted({str(w.message) for w in caught}):
        print(f"  note: {note}")
    return (
        0
        if report.holds and all(b.balanced for b in report.bodies)
        else EXIT_POSES_FAILED
    )


def _passive_arg(args: argparse.Namespace) -> list[str] | None:
    """--passive NAMES (comma-separated, repeatable; '' for none), or None."""
    given = getattr(args, "passive", None)
    if given is None:
        return None
    return [n.strip() for item in given for n in item.split(",") if n.strip()]


def _expanded(ex: Example, names: list[str] | None, flag: str) -> list[str] | None:
    """Cable names with shell-style patterns ('S*') expanded, in the order
    given, each once; a name or pattern that matches no cable is an error
    naming `flag` (:func:`tiso.model.cable_indices`)."""
    if names is None:
        return None
    cables = ex.robot.cable_names
    return [cables[i] for i in cable_indices(cables, names, flag)]


def _cmd_choose_actuated(args: argparse.Namespace) -> int:
    from .actuation import choose_actuated

    ex = _load_target(args.file, args=args)
    candidates = _passive_arg(argparse.Namespace(passive=args.candidates))
    if candidates == []:
        raise ModelError(
            "--candidates is empty: give one or more cable names (or leave it out:"
            " every cable with a stiffness)"
        )
    _expanded(ex, candidates, "--candidates")  # (each matches a cable)
    t0 = time.perf_counter()
    with said_if_slow(
        "making each candidate cable passive in turn (a solve of the motion each)",
        "candidates tried",
    ):
        choice = choose_actuated(
            ex.robot, ex.poses, candidates=candidates, **ex.options
        )
    took = time.perf_counter() - t0
    r = ex.robot
    print(
        f"{ex.name}: {len(choice.actuated)} of {r.num_cables} cables actuated,"
        f" {len(choice.passive)} passive, for all {ex.num_poses} poses"
        f" ({len(choice.tried)} trial solves, {took:.1f} s; a greedy heuristic:"
        " no single cable more can be passive, not proven the fewest motors)"
    )
    print(
        f"  actuated: {', '.join(choice.actuated)}"
        if choice.actuated
        else "  actuated: none (every cable can keep one rest length: one pose,"
        " or a motion that needs no motor)"
    )
    print("  passive (set once to this rest length):")
    for name, u in choice.rest_lengths.items():
        print(f"    {name:<12} {u:.6g} m")
    stiffness = (
        "" if args.stiffness is None else f" --stiffness {shlex.quote(args.stiffness)}"
    )
    print(
        "  checked by solving: every pose certified; try it with"
        f" `tiso check {args.file} --passive {','.join(choice.passive)}{stiffness}`"
    )
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .sweeps import check_axes, parse_axis, summary, sweep

    if not args.grid and not args.design:
        raise ModelError("tiso sweep needs at least one --grid or --design axis")
    ex = _load_target(args.file, args=args)
    with _reading_notes(UnitWarning):  # (a bare angle of more than a turn)
        grid = [parse_axis(ex.robot, g, "--grid") for g in args.grid or []]
        design = [parse_axis(ex.robot, g, "--design") for g in args.design or []]
    # (before the mappings by name, where the last would win without a word)
    check_axes(ex.robot, grid + design, "give each --grid or --design axis once")
    out = check_output_folder(args.out) if args.out else None
    t0 = time.perf_counter()
    ds = sweep(
        ex,
        grid={a.name: a.values for a in grid},
        designs={a.name: a.values for a in design},
        out=out,
        scheduler=args.scheduler,
        block_points=args.block_points,
        progress=sys.stderr.isatty(),
        explain=args.explain,
        samples=args.samples,
        seed=args.seed,
    )
    took = time.perf_counter() - t0
    n = int(ds["status"].size)
    resumed = int(ds.attrs.get("points_resumed", 0))
    if resumed:  # (an earlier run's: not solved again)
        print(
            f"{ex.name}: {n} points, {resumed} of them already solved in {out}"
            f" (resumed); {n - resumed} solved in {took:.2f} s"
        )
    else:
        print(
            f"{ex.name}: {n} points in {took:.2f} s ({n / max(took, 1e-9):,.0f} points/s)"
        )
    if args.summary or out is None:
        for line in summary(ds):
            print(f"  {line}")
    if out is not None:
        files, took = _sweep_pictures(out, ds, ex.name)
        print(
            f"  wrote {out / 'sweep.zarr'}"
            + "".join(f", {f}" for f in files)
            + (f" (maps drawn in {took:.1f} s)" if files else "")
        )
    return 0


def _sweep_pictures(out: Path, ds: Any, name: str) -> tuple[list[Path], float]:
    """A sweep's maps (PNG, SVG) and its report.html, said on stderr as
    they start; and the seconds they took."""
    from .plot import sweep_file_names, write_sweep_figures
    from .report import write_sweep_report
    from .sweeps import summary

    why = _no_maps(ds)
    t1 = time.perf_counter() if why else _start_drawing()
    if why is None:
        files = write_sweep_figures(out, ds)
        files.append(
            write_sweep_report(out / "report.html", ds, title=name, summary=summary(ds))
        )
    else:  # (the maps need two axes: said, with an earlier sweep's left here)
        files = []
        old = [n for n in [*sweep_file_names(), "report.html"] if (out / n).is_file()]
        print(
            f"  no maps: {why} (the values are in sweep.zarr; `tiso.open_sweep`"
            " reads them)"
            + (
                f"; in {out}, {listed(old)} {'is' if len(old) == 1 else 'are'} not"
                " this sweep's (an earlier run's?)"
                if old
                else ""
            )
        )
    return files, time.perf_counter() - t1


def _no_maps(ds: Any) -> str | None:
    """Why a sweep has no maps (fewer than two axes to map:
    :func:`tiso.style.sweep_plane`), or None where it has."""
    from .style import sweep_plane

    try:
        sweep_plane(ds)
    except ValueError as err:
        return str(err)
    return None


def _cmd_plot(args: argparse.Namespace) -> int:
    from ._atomic import check_free
    from .io import read_results, read_verification
    from .plot import figure_file_names, write_figures

    if (Path(args.dir) / "sweep.zarr").exists():  # a sweep's folder: its maps
        from .sweeps import open_sweep

        ds = open_sweep(args.dir)
        files, took = _sweep_pictures(
            Path(args.dir), ds, str(ds.attrs.get("robot", ""))
        )
        if files:
            print(
                f"{args.dir}: wrote {', '.join(str(f) for f in files)}"
                f" (drawn in {took:.1f} s)"
            )
        return 0
    ex, traj, retractions = read_results(args.dir)
    check_free(
        args.dir,
        figure_file_names(
            ex.robot, traj.num_poses, retractions=retractions is not None
        ),
    )
    t1 = _start_drawing(traj.num_poses)
    files = write_figures(
        args.dir,
        ex.robot,
        traj,
        retractions=retractions,
        calibration_lengths=ex.calibration_lengths if retractions is not None else None,
        title=ex.name,
        summary=ex.summary,
        verification=read_verification(args.dir),
    )
    took = time.perf_counter() - t1
    print(
        f"{ex.name}: wrote {', '.join(str(f) for f in files)} (drawn in {took:.1f} s)"
    )
    return 0


def _stiffness_arg(args: argparse.Namespace) -> float | None:
    """--stiffness in N/m (a unit or none), > 0; None if not given."""
    return _quantity_arg(args, "stiffness", "stiffness", zero=False)


def _min_force_density_arg(args: argparse.Namespace) -> float | None:
    """--min-force-density in N/m (a unit or none), >= 0; None if not given."""
    return _quantity_arg(args, "min_force_density", "force_density", zero=True)


def _quantity_arg(
    args: argparse.Namespace, name: str, kind: str, *, zero: bool
) -> float | None:
    """The option --NAME (args.name) in SI, a unit kind's, > 0 (>= 0 with
    `zero`); None where the command has it not or it was not given."""
    text = getattr(args, name, None)
    if text is None:
        return None
    from .units import to_si

    flag = "--" + name.replace("_", "-")
    v = to_si(text, kind, flag)
    if not (v >= 0 if zero else v > 0):
        raise ModelError(f"{flag} must be {'>=' if zero else '>'} 0, got {text!r}")
    return v


def _offset_arg(text: str | None) -> tuple[float, float] | None:
    """--start-offset LENGTH[,ANGLE] as (m, rad); None: the engine's."""
    if text is None:
        return None
    from .units import to_si

    parts = [t.strip() for t in text.split(",")]
    if len(parts) > 2 or not parts[0]:
        raise ModelError(
            f"--start-offset must be LENGTH or LENGTH,ANGLE (e.g. '1 cm,0.5 deg'), got {text!r}"
        )
    length = to_si(parts[0], "length", "--start-offset")
    angle = to_si(parts[1], "angle", "--start-offset") if len(parts) == 2 else 0.0
    return (length, angle)


def _said_off_terminal(doing: str, done: str) -> Any:
    """:func:`said_if_slow` where stderr is no terminal (on one, a progress
    bar says it instead)."""
    return (
        contextlib.nullcontext() if sys.stderr.isatty() else said_if_slow(doing, done)
    )


def _pose_arg(pose: int, num_poses: int) -> int:
    """--pose K as an index into the motion: 0..T-1, or from the end as
    Python counts (-1 the last pose)."""
    if not -num_poses <= pose < num_poses:
        raise ModelError(
            f"--pose must be in 0..{num_poses - 1} (or -{num_poses}..-1 from the"
            f" end), got {pose}"
        )
    return pose % num_poses


def _saved_pose(pose: int, indices: list[int]) -> int:
    """--pose K of saved results whose poses are `indices` (the motion's
    numbers): K itself, or from the end of those (-1: the last saved)."""
    if pose < 0 and -len(indices) <= pose:
        return indices[pose]
    return pose


def _results_folder(
    target: Path, pose_index: int | None
) -> tuple[Example, np.ndarray, Any, list[int]]:
    """The robot, poses, saved solution and pose indices of a results folder
    (only pose `pose_index` when given)."""
    from types import SimpleNamespace

    from .io import read_results, read_results_data

    ex, saved, _ = read_results(target)
    traj: Any = saved
    data = read_results_data(target)
    poses = np.asarray(data.get("poses", ex.poses), dtype=float)
    indices = list(data.get("pose_indices", range(traj.num_poses)))
    if poses.shape[0] != traj.num_poses or len(indices) != traj.num_poses:
        raise ModelError(f"{str(target)!r}: its poses and results do not match")
    if pose_index is not None:
        pose_index = _saved_pose(pose_index, indices)
        if pose_index not in indices:
            raise ModelError(
                f"--pose {pose_index} is not in {str(target)!r} (it has poses"
                f" {indices[0]}..{indices[-1]})"
            )
        t = indices.index(pose_index)
        traj = SimpleNamespace(
            tensions=traj.tensions[t : t + 1],
            cable_lengths=traj.cable_lengths[t : t + 1],
            status=traj.status[t : t + 1],
            messages=traj.messages[t : t + 1],
        )
        poses, indices = poses[t : t + 1], [pose_index]
    return ex, poses, traj, indices


def _folder_takes_no_model_options(args: argparse.Namespace) -> None:
    """Refuse --key and --skip-unsupported for a results folder, whose
    saved solution they cannot change (they would be ignored)."""
    if getattr(args, "key", None) is not None or getattr(
        args, "skip_unsupported", False
    ):
        raise ModelError(
            "--key and --skip-unsupported are for MuJoCo models (.xml); a results"
            " folder has its solved poses already (solve the model with them)"
        )


def _verify_inputs(
    args: argparse.Namespace,
) -> tuple[Example, np.ndarray, Any, list[int], Path | None]:
    """The robot, poses, solution, pose indices and results folder to verify."""
    target = Path(args.target)
    pose_index = args.pose
    if target.is_dir():
        _folder_takes_no_model_options(args)
        ex, poses, traj, indices = _results_folder(target, pose_index)
        return ex, poses, traj, indices, target
    # (solved with --stiffness on the cables without one, as it is verified:
    # _load_target gives it)
    ex = _load_target(args.target, folders=True, args=args)
    poses = np.asarray(ex.poses, dtype=float)
    indices = list(range(ex.num_poses))
    if pose_index is not None:
        pose_index = _pose_arg(pose_index, ex.num_poses)
        poses, indices = poses[pose_index : pose_index + 1], [pose_index]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ReactionsNotUniqueWarning)
        times = ex.times
        if times is not None and pose_index is not None:
            times = times[pose_index : pose_index + 1]
        traj = solve_trajectory(
            ex.robot, poses, **{**ex.options, "solver": args.solver}, progress=None,
            times=times,
        )  # fmt: skip
    return ex, poses, traj, indices, None


def _cmd_verify(args: argparse.Namespace) -> int:
    from .verify import monte_carlo, parse_noise, verify_solution

    with _reading_notes(UnitWarning):  # (a bare length, perhaps meant in mm)
        noise = parse_noise(args.noise)
    if args.samples < 1:
        raise ModelError(f"--samples must be at least 1, got {args.samples}")
    if args.workers is not None and args.workers < 1:
        raise ModelError(f"--workers must be at least 1, got {args.workers}")
    stiffness = _stiffness_arg(args)
    offset = _offset_arg(args.start_offset)
    ex, poses, traj, indices, folder = _verify_inputs(args)
    out = args.out if args.out else folder
    if args.plot and out is None:
        raise ModelError("--plot needs --out DIR (the folder for the figures)")
    out_dir = check_output_folder(out) if args.plot and out is not None else None
    if out_dir is not None:
        from ._atomic import check_free

        mc_files = [
            "pose_errors.png",
            "pose_errors.svg",
            "mean_path.png",
            "mean_path.svg",
        ]
        check_free(
            out_dir, ["verification.json", "report.html"] + (mc_files if noise else [])
        )
    with _said_off_terminal(
        f"checking {len(poses)} pose(s) ({args.engine})", "poses checked"
    ):
        report = verify_solution(
            ex.robot,
            poses,
            traj,
            stiffness=stiffness,
            engine=args.engine,
            pose_indices=indices,
            progress=None,  # (a bar on a terminal, for a check over a second)
            workers=args.workers,
            start_offset=offset,
        )
    print(f"{ex.name}: {ex.summary}" if ex.summary else ex.name)
    print(report.table())
    print(report.summary())
    mc = None
    if noise:
        with _said_off_terminal(
            f"running the Monte Carlo ({args.samples} runs of {len(poses)} pose(s))",
            "Monte Carlo done",
        ):
            mc = monte_carlo(
                ex.robot,
                poses,
                traj,
                resolution=noise.get("resolution", 0.0),
                offset=noise.get("offset", 0.0),
                stiffness_error=noise.get("stiffness_error", 0.0),
                samples=args.samples,
                seed=args.seed,
                stiffness=stiffness,
                engine=args.engine,
                pose_indices=indices,
                progress=None,  # (a bar on a terminal)
                workers=args.workers,
            )
        print(mc.summary())
    if out_dir is not None:
        files = _write_verification(out_dir, ex, traj, folder, report, mc)
        print(f"  wrote {', '.join(str(f) for f in files)}")
    return 0 if report.held else EXIT_POSES_FAILED


def _write_verification(
    out: Path, ex: Example, traj: Any, folder: Path | None, report: Any, mc: Any
) -> list[Path]:
    """verification.json, the Monte Carlo's figures and the report with its
    verification section (of the results folder's whole run, when verifying one)."""
    from ._atomic import Publication
    from .io import VERIFY_FILES, verification_text
    from .report import write_report
    from .verify import stage_pose_error_figures, verification_data

    data = verification_data(report, mc)
    if folder is not None:
        from .io import read_results

        ex, traj, retractions = read_results(folder)
    else:
        cal = ex.calibration_lengths
        retractions = None if cal is None else traj.retractions(cal)
    # one set: an earlier Monte Carlo's figures go when this one has none
    with Publication(out, replaces=VERIFY_FILES) as pub:
        pub.write_text("verification.json", verification_text(data))
        if mc is not None:
            stage_pose_error_figures(pub, mc)
        write_report(
            pub.path("report.html"),
            ex.robot,
            traj,
            title=ex.name,
            retractions=retractions,
            summary=ex.summary,
            verification=data,
        )
    return pub.files


def _cmd_export_mujoco(args: argparse.Namespace) -> int:
    from .forward import check_stiffness

    try:
        from . import mjcf
    except ImportError as err:  # pragma: no cover - tiso.mjcf ships with tiso
        raise ModelError(
            f"MuJoCo export is not available ({err}); install tiso[mujoco]"
        ) from None
    out = Path(args.out)
    if Path(args.file).is_file() and out.resolve() == Path(args.file).resolve():
        raise ModelError(
            f"--out {args.out!r} is the input file itself; the MuJoCo model needs a"
            " file of its own (an export never writes over what it reads)"
        )
    controls = out.with_name(out.stem + ".controls.csv")
    if args.actuated and _is_mjcf(args.file):
        return _drive_mjcf(args, out)
    # (the whole motion when actuated: its keyframes are the control sequence)
    one = None if args.actuated else args.pose
    if Path(args.file).is_dir():  # a results folder: its saved solution
        _folder_takes_no_model_options(args)
        ex, poses, saved, indices = _results_folder(Path(args.file), one)
        status, messages = list(saved.status), list(saved.messages)
        tensions, lengths = saved.tensions, saved.cable_lengths
        # (K resolved once: where one pose was cut out, it is that pose)
        k = (
            indices[0]
            if args.pose is None or one is not None
            else _saved_pose(args.pose, indices)
        )
    else:  # (solved with --stiffness on the cables without one, as exported)
        ex = _load_target(args.file, folders=True, args=args)
        poses = ex.poses
        indices = list(range(ex.num_poses))
        if args.pose is not None:
            k = args.pose = _pose_arg(args.pose, ex.num_poses)
            if one is not None:
                poses, indices = poses[k : k + 1], [k]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ReactionsNotUniqueWarning)
            traj = solve_trajectory(
                ex.robot, poses, **{**ex.options, "solver": args.solver}, progress=None
            )
        status, messages = list(traj.status), list(traj.messages)
        tensions, lengths = traj.tensions, traj.cable_lengths
        k = indices[0] if args.pose is None else args.pose
    if k not in indices:
        raise ModelError(f"--pose must be one of {indices[0]}..{indices[-1]}, got {k}")
    t = indices.index(k)
    if status[t] != "optimal":
        raise ModelError(
            f"pose {k} of {args.file!r} was not solved ({status[t]}: {messages[t]})"
        )
    kappa = check_stiffness(ex.robot, _stiffness_arg(args), needs="the MuJoCo model")
    u = lengths - tensions / kappa
    if not args.actuated:
        path = mjcf.write_mjcf(ex.robot, poses[t], u[t], out, stiffness=kappa)
        print(f"{ex.name}: pose {k} with its rest lengths; wrote {path}")
        return 0
    solved = [i for i, st in enumerate(status) if st == "optimal"]
    for i in range(len(status)):
        if i not in solved:
            print(
                f"  pose {indices[i]}: {status[i]}: {messages[i]} (left out of the keyframes)"
            )
    motion = (poses[solved], u[solved])
    from ._atomic import write_atomic

    text = mjcf.to_mjcf(
        ex.robot, poses[t], u[t], stiffness=kappa, actuated=True, motion=motion
    )
    header = "pose," + ",".join(ex.robot.cable_names)
    rows = [f"{indices[i]}," + ",".join(repr(float(v)) for v in u[i]) for i in solved]
    path = mjcf.write_mjcf_text(text, out)
    write_atomic(controls, header + "\n" + "\n".join(rows) + "\n")
    keys = (
        "keyframe pose0"
        if len(solved) == 1
        else f"keyframes pose0..pose{len(solved) - 1}"
    )
    print(
        f"{ex.name}: actuated model at pose {k}, {len(solved)} pose"
        f"{'' if len(solved) == 1 else 's'} as {keys} (qpos, and ctrl = the rest"
        f" lengths in m); wrote {path}, {controls}"
    )
    return 0 if len(solved) == len(status) else EXIT_POSES_FAILED


def _drive_mjcf(args: argparse.Namespace, out: Path) -> int:
    """export-mujoco MODEL.xml --actuated: the user's own model, included
    unchanged, with drives that hold its pose (MjcfImport.with_actuators)."""
    from ._atomic import write_atomic
    from .exceptions import InfeasibleError
    from .mjcf import _check_mjcf_path, import_mujoco
    from .mjcf_import import read_mjcf
    from .solve import solve_inverse_statics

    _check_mjcf_path(out)
    if args.pose not in (None, 0, -1):
        raise ModelError("--pose: an MJCF model has one pose (pick it with --key)")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mj = read_mjcf(args.file, key=args.key, skip_unsupported=args.skip_unsupported)
    for w in caught:
        print(f"  note: {w.message}")
    ex = mj.example
    # a drive only adds to a tendon's own spring: every tension at least its pull
    own = mj.own_pulls()
    lengths = ex.robot.cable_lengths(ex.poses[0])
    try:
        sol = solve_inverse_statics(
            ex.robot,
            ex.poses[0],
            **{**ex.options, "solver": args.solver, "min_force_density": own / lengths},
        )
    except InfeasibleError as err:
        over = [ex.robot.cable_names[i] for i in np.flatnonzero(own > 0)]
        if err.kind != "min_force_density" or not over:
            raise  # (not the springs' doing)
        raise InfeasibleError(
            f"{args.file}: the tendons' own springs ({listed(over)}) pull more than"
            " any equilibrium of this"
            " pose allows, and a drive can only add pull: lower their stiffness or"
            f" lengthen their springlength. (With every tension at least its spring's: {err})"
        ) from None
    include = os.path.relpath(Path(args.file).resolve(), out.resolve().parent)
    text, key, problems = mj.with_actuators(sol.tensions, include=include)
    path = write_atomic(out, text)
    mujoco = import_mujoco()
    try:  # the file must load where it is (its include and asset paths)
        model = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as err:
        path.unlink()
        raise ModelError(
            f"the driven file does not load from {str(out.parent)!r} ({err}); write it next"
            " to the model: the model's include and asset paths are relative to it"
        ) from None
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(
        model, data, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, key)
    )
    mujoco.mj_forward(model, data)
    if data.ncon:
        pairs = sorted(
            {
                f"{mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(c.geom1)) or c.geom1}"
                f"/{mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(c.geom2)) or c.geom2}"
                for c in data.contact[: data.ncon]
            }
        )
        print(
            f"  note: {data.ncon} contacts at the keyframe ({listed(pairs, 4)}):"
            " the statics has none, and they push"
        )
    for line in problems:
        print(f"  not held: {line}")
    print(
        f"{ex.name}: {args.file} included unchanged, with a drive on every cable and the"
        f" keyframe {key!r} (its pose, and the set-points that hold it); wrote {path}"
    )
    return EXIT_POSES_FAILED if problems else 0


def _cmd_import_mujoco(args: argparse.Namespace) -> int:
    from .files import save
    from .mjcf_import import from_mjcf

    out = Path(args.out)
    if out.suffix.lower() not in (".toml", ".json"):
        raise ModelError(f"--out must be a .toml or .json robot file, got {args.out!r}")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ex = from_mjcf(args.file, key=args.key, skip_unsupported=args.skip_unsupported)
    r = ex.robot
    print(
        f"{args.file}: {r.dimension}D, {r.num_bodies} bodies ({r.free_bodies.size} free),"
        f" {r.num_cables} cables, {len(r.pinned_nodes)} pinned nodes,"
        f" {r.node_masses.sum():.4g} kg"
    )
    for w in caught:
        print(f"  note: {w.message}")
    path = save(ex, out)
    print(f"  wrote {path}")
    return 0


def _cmd_audit(args: argparse.Namespace) -> int:
    from .audit import AUDIT_FILES, audit

    out = None
    if args.out:
        from ._atomic import check_free

        out = check_output_folder(args.out)
        check_free(out, AUDIT_FILES)
    options: dict[str, Any] = {}
    c = _min_force_density_arg(args)
    if c is not None:
        options["min_force_density"] = c
    with (
        warnings.catch_warnings(record=True) as caught,
        said_if_slow(
            "auditing the model (its poses solved, its own rest lengths checked"
            " by forward statics and a MuJoCo settle)",
            "audit done",
        ),
    ):
        warnings.simplefilter("always")
        report = audit(
            args.file,
            qpos=args.qpos,
            key=args.key,
            skip_unsupported=args.skip_unsupported,
            settle=not args.no_settle,
            **options,
        )
    print(report.format())
    for note in sorted({str(w.message) for w in caught}):
        print(f"  note: {note}")
    if out is not None:
        files = report.write(out)
        print(f"  wrote {', '.join(str(f) for f in files)}")
    return 0 if report.ok else EXIT_POSES_FAILED


def _cmd_schema(args: argparse.Namespace) -> int:
    print(json.dumps(robot_schema(), indent=2))
    return 0


def robot_args(p: argparse.ArgumentParser) -> None:
    """The robot argument of a command (a file, a MuJoCo model or an example
    name) and the options of reading a MuJoCo model."""
    p.add_argument(
        "file",
        help="robot file (.toml or .json), MuJoCo model (.xml), or an example name",
    )
    mjcf_args(p)


def stiffness_args(p: argparse.ArgumentParser) -> None:
    """--stiffness: the stiffness of the cables that have none."""
    p.add_argument(
        "--stiffness",
        metavar="N/m",
        help="stiffness of cables that have none (e.g. 840 or '4.79 lbf/in')",
    )


def min_force_density_args(
    p: argparse.ArgumentParser,
    otherwise: str = "the robot's [solve] value otherwise; a cable's own still wins",
) -> None:
    """--min-force-density: the solve's minimum force density c."""
    p.add_argument(
        "--min-force-density",
        metavar="N/m",
        help=f"the cables' minimum force density c, with a unit or in N/m ({otherwise})",
    )


def mjcf_args(p: argparse.ArgumentParser) -> None:
    """The options of the commands that read a MuJoCo model."""
    p.add_argument(
        "--key",
        metavar="NAME",
        help="the keyframe that is the model's pose (default: qpos0)",
    )
    p.add_argument(
        "--skip-unsupported",
        action="store_true",
        help="leave out what tiso cannot represent (each named) instead of refusing",
    )


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors name the option meant where an
    unknown one is close to a known one (``--outdir``: did you mean
    ``--out``?): before the command, tiso's own options; after it, the
    command's."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.options: list[str] = []  # (every option string added, -h too)
        self.commands: dict[str, _Parser] = {}  # (the subcommands' parsers)
        self.given: list[str] = []  # (the command line being read)
        self.top: _Parser = self  # (the parser of the whole command line)
        super().__init__(*args, **kwargs)

    def add_argument(self, *args: Any, **kwargs: Any) -> Any:
        self.options += [a for a in args if isinstance(a, str) and a.startswith("-")]
        return super().add_argument(*args, **kwargs)

    def hint(self, given: Sequence[str]) -> str:
        """' (--x: did you mean --y?)' for each unknown option of `given`
        close to one allowed where it stands (this parser's before the
        command, the command's after it), or where it belongs elsewhere."""
        at = next((i for i, t in enumerate(given) if t in self.commands), len(given))
        command = self.commands[given[at]].options if at < len(given) else []
        out = []
        word = next((t for t in given if not t.startswith("-")), None)
        if at == len(given) and word is not None and self.commands:  # (no command)
            close = close_matches(word, self.commands, n=1, cutoff=0.6)
            if word in COMMAND_HINTS:
                out.append(f"{word}: {COMMAND_HINTS[word]}")
            elif close:
                out.append(f"{word}: did you mean {close[0]}?")
        for i, token in enumerate(given):
            if token == "--":  # (what follows is not options)
                break
            name = token.split("=", 1)[0]
            here, there = (command, self.options) if i > at else (self.options, command)
            if not name.startswith("--") or any(k.startswith(name) for k in here):
                continue  # (argparse takes an unambiguous prefix)
            where = "before" if i > at else "after"
            whole = [k for k in there if k.startswith(name)]  # (or its prefix)
            if len(whole) == 1:
                also = "" if whole[0] == name else f" ({whole[0]})"
                out.append(f"{name}{also} goes {where} the command")
                continue
            close = close_matches(name, here, n=1, cutoff=0.7)
            elsewhere = close_matches(name, there, n=1, cutoff=0.7)
            if close:
                out.append(f"{name}: did you mean {close[0]}?")
            elif elsewhere:
                out.append(
                    f"{name}: did you mean {elsewhere[0]} ({where} the command)?"
                )
        return f" ({'; '.join(out)})" if out else ""

    def error(self, message: str) -> Any:
        super().error(message + self.top.hint(self.given))


#: Commands a newcomer may try, and where their job is.
COMMAND_HINTS = {
    "report": "`tiso plot DIR` draws the figures and report.html of a results"
    " folder; `--plot` on run and solve draws them with the results",
    "simulate": "`tiso verify` checks the solved poses by forward statics or MuJoCo",
    "validate": "`tiso check` validates a robot file and its poses",
    "info": "`tiso check` describes a robot (sizes, rank, balance)",
}


def build_parser() -> _Parser:
    """The argument parser (exposed for documentation and tests)."""
    parser = _Parser(
        prog="tiso",
        description="Inverse statics for compound tensegrity robots: the cable tensions that hold every body still.",
        epilog="exit status: 0 done; 1 an error (one line on stderr); 2 the"
        " command line itself is wrong (an unknown option or choice: the usage"
        " line and the message); 3 some pose"
        " has no tensions (or does not hold, for verify and audit), its results"
        " written; 4 every pose solved, but the motion's times are too fast for"
        " some motor's max_speed (see motors.csv and results.json's timing).",
    )
    parser.add_argument("--version", action="version", version=f"tiso {__version__}")
    parser.add_argument(
        "--debug", action="store_true", help="show the traceback of an error"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    parser.commands = sub.choices

    def output_args(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--plot",
            action="store_true",
            help="also write figures (PNG, SVG), an animation and report.html into DIR",
        )
        solver_arg(p)

    def solver_arg(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--solver",
            default="auto",
            choices=["auto", "daqp", "clarabel"],
            help="QP solver (default: auto)",
        )

    p = sub.add_parser("examples", help="list the built-in examples, one line each")
    p.set_defaults(func=_cmd_examples)
    p = sub.add_parser(
        "run", help="solve a built-in example or a robot file and write its results"
    )
    p.add_argument(
        "name", help="example name (see `tiso examples`) or path of a robot file"
    )
    p.add_argument(
        "--out", "-o", required=True, metavar="DIR", help="folder for the results files"
    )
    stiffness_args(p)
    min_force_density_args(p)
    mjcf_args(p)
    output_args(p)
    p.set_defaults(func=_cmd_run)
    p = sub.add_parser("solve", help="solve the pose(s) of a robot file")
    p.add_argument("file", help="robot file (.toml or .json), or a MuJoCo model (.xml)")
    mjcf_args(p)
    p.add_argument(
        "--pose",
        type=int,
        metavar="K",
        help="solve only pose K (0-based; -1: the last)",
    )
    p.add_argument(
        "--out",
        "-o",
        metavar="DIR",
        help="folder for the results files (default: print only)",
    )
    stiffness_args(p)
    min_force_density_args(p)
    output_args(p)
    p.set_defaults(func=_cmd_solve)
    p = sub.add_parser(
        "check",
        help="validate a robot file, report on the model and check that every pose can be held",
    )
    robot_args(p)
    p.add_argument(
        "--pose",
        type=int,
        metavar="K",
        help="check only pose K (0-based; -1: the last; default: every pose; the rows are"
        " analysed at pose 0)",
    )
    p.add_argument(
        "--passive",
        action="append",
        metavar="CABLES",
        help="check the motion with these cables passive, each at one rest length for"
        " all poses (comma-separated; '' for none; default: those the file marks"
        " passive)",
    )
    stiffness_args(p)
    p.set_defaults(func=_cmd_check)
    p = sub.add_parser(
        "choose-actuated",
        help="suggest a small set of cables to actuate for the motion (the rest passive)",
    )
    robot_args(p)
    p.add_argument(
        "--candidates",
        action="append",
        metavar="CABLES",
        help="only these cables may be made passive (comma-separated; default: every"
        " cable with a stiffness)",
    )
    stiffness_args(p)
    p.set_defaults(func=_cmd_choose_actuated)
    p = sub.add_parser(
        "sweep",
        help="a feasibility map over pose coordinates and design parameters (Dask)",
    )
    robot_args(p)
    p.add_argument(
        "--grid",
        action="append",
        metavar="BODY.COORD=START:STOP:NUM",
        help="a pose axis, an offset from the file's first pose, e.g. 'v2.y=-5cm:5cm:41'"
        " or 'v2.angle=-20deg:20deg:41' (repeatable)",
    )
    p.add_argument(
        "--design",
        action="append",
        metavar="CABLES.FIELD=START:STOP:NUM",
        help="a design axis: a cable name or pattern and stiffness, min_force_density,"
        " min_rest_length or max_tension (e.g. 'S*.stiffness=400:1200:5'),"
        " BODY.mass, or BODY.NODE.load_x|load_y|load_z, an extra force in N"
        " (repeatable; also V1,V2,... lists)",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        help="stream the map into DIR/sweep.zarr (resumes an interrupted sweep) and draw its maps",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on this Dask cluster (tcp://host:8786); default: this machine's cores",
    )
    p.add_argument(
        "--block-points",
        type=int,
        default=None,
        metavar="N",
        help="points per Dask task (default: about 4 tasks per core, at most 20000)",
    )
    p.add_argument(
        "--summary",
        action="store_true",
        help="with --out, print the feasible fraction, the largest tension and the"
        " best design too (without --out they are always printed)",
    )
    p.add_argument(
        "--samples",
        type=int,
        metavar="N",
        help="N random points within the --grid ranges instead of the grid",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of --samples (default 0)")
    p.add_argument(
        "--explain",
        action="store_true",
        help="also record why each infeasible point is (its kind and first cable;"
        " one more solve each)",
    )
    p.set_defaults(func=_cmd_sweep)
    p = sub.add_parser(
        "plot", help="redraw the figures and report.html of a results folder"
    )
    p.add_argument("dir", help="a folder written by `tiso run` or `tiso solve --out`")
    p.set_defaults(func=_cmd_plot)
    p = sub.add_parser(
        "verify",
        help="check that the solved rest lengths hold every pose (forward statics or MuJoCo)",
    )
    p.add_argument(
        "target",
        metavar="DIR|FILE",
        help="a results folder of `tiso run`/`tiso solve --out`, or a robot file or"
        " example name (solved first)",
    )
    p.add_argument(
        "--engine",
        default="statics",
        choices=["statics", "mujoco"],
        help="forward statics (default; tolerance 1e-6 m and rad) or a damped MuJoCo"
        " simulation (1 mm, 0.1 deg)",
    )
    p.add_argument(
        "--pose",
        type=int,
        metavar="K",
        help="verify only pose K (0-based; -1: the last)",
    )
    stiffness_args(p)
    mjcf_args(p)
    p.add_argument(
        "--noise",
        action="append",
        default=[],
        metavar="NAME=SIZE",
        help="also run a Monte Carlo with rest-length errors: resolution=0.1mm (motor"
        " grid), offset=1mm (calibration, std), stiffness=5%% (std); repeatable",
    )
    p.add_argument(
        "--start-offset",
        metavar="LENGTH[,ANGLE]",
        help="start each pose this far off it (every moving body moved by LENGTH"
        " along each axis and each of its pose angles changed by ANGLE, e.g."
        " '1 cm,0.5 deg'), so that the check shows the pose is found again"
        " (default: '0.5 mm,0.2 deg' for --engine mujoco, where a run started"
        " exactly at an unstable balance stays there; 0, at the pose, for"
        " statics, which judges stability by the stiffness matrix)",
    )
    p.add_argument(
        "--samples", type=int, default=100, help="Monte Carlo runs (default 100)"
    )
    p.add_argument("--seed", type=int, default=0, help="Monte Carlo seed (default 0)")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="processes for the poses' checks and the Monte Carlo's runs"
        " (default: one per core this process may use; the same results for"
        " any N)",
    )
    p.add_argument(
        "--plot",
        action="store_true",
        help="write verification.json and report.html with a verification section,"
        " and with --noise the Monte Carlo's pose_errors and mean_path (PNG, SVG)",
    )
    p.add_argument(
        "--out",
        "-o",
        metavar="DIR",
        help="folder for the figures (default: the results folder verified)",
    )
    solver_arg(p)
    p.set_defaults(func=_cmd_verify)
    p = sub.add_parser(
        "export-mujoco",
        help="write the robot in one pose, with its solved rest lengths, as MuJoCo MJCF",
    )
    p.add_argument(
        "file",
        metavar="DIR|FILE",
        help="a results folder of `tiso run`/`tiso solve --out` (its saved solution),"
        " or a robot file, MuJoCo model or example name (solved first)",
    )
    mjcf_args(p)
    p.add_argument(
        "--pose",
        type=int,
        metavar="K",
        help="pose to export (-1: the last; default: the first, 0 for a file)",
    )
    p.add_argument(
        "--out", "-o", required=True, metavar="FILE", help="the MJCF file (.xml)"
    )
    stiffness_args(p)
    p.add_argument(
        "--actuated",
        action="store_true",
        help="drive every cable by a pull-only position actuator whose set-point is its"
        " rest length; the whole motion as keyframes, and FILE.controls.csv",
    )
    solver_arg(p)
    p.set_defaults(func=_cmd_export_mujoco)
    p = sub.add_parser(
        "import-mujoco",
        help="read a MuJoCo (MJCF) model as a tiso robot and write it as a robot file",
    )
    p.add_argument("file", metavar="FILE", help="the MJCF model (.xml)")
    p.add_argument(
        "--out",
        "-o",
        required=True,
        metavar="FILE",
        help="the robot file (.toml or .json)",
    )
    mjcf_args(p)
    p.set_defaults(func=_cmd_import_mujoco)
    p = sub.add_parser(
        "audit",
        help="the tensions a MuJoCo model's poses need, and whether its own rest lengths hold it",
    )
    p.add_argument("file", metavar="FILE", help="the MJCF model (.xml)")
    p.add_argument(
        "--qpos",
        metavar="LOG",
        help="a logged trajectory: CSV (one qpos row per pose) or NPZ (array 'qpos')",
    )
    p.add_argument("--out", "-o", metavar="DIR", help="folder for the audit tables")
    min_force_density_args(p, "default 0")
    p.add_argument(
        "--no-settle",
        action="store_true",
        help="skip the MuJoCo settle of the model's pose",
    )
    mjcf_args(p)
    p.set_defaults(func=_cmd_audit)
    p = sub.add_parser("schema", help="print the JSON Schema of robot files")
    p.set_defaults(func=_cmd_schema)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    given = list(sys.argv[1:] if argv is None else argv)
    for p in (parser, *parser.commands.values()):  # (for the errors' hints)
        p.given, p.top = given, parser
    args, extra = parser.parse_known_args(given)
    if extra:  # (after the command, said by its parser: its usage line)
        at = given.index(args.command) if args.command in given else len(given)
        after = all(t in given[at + 1 :] for t in extra)
        said_by = parser.commands[args.command] if after else parser
        said_by.error(f"unrecognized arguments: {' '.join(extra)}")
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return int(args.func(args))
    except BrokenPipeError:
        # the reader (e.g. `| head`) went away; results are already written
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except RecursionError:  # a guard: inputs nested too deeply for Python
        if args.debug:
            raise
        print("tiso: error: the input is nested too deeply to read", file=sys.stderr)
        return EXIT_ERROR
    except (TensegrityError, OSError) as err:
        if args.debug:
            raise
        msg = (
            f"{err.strerror}: {err.filename!r}"
            if isinstance(err, OSError) and err.strerror
            else str(err)
        )
        if vars(args).get("stiffness", "") is None:
            # (the command takes --stiffness, not given: the way to give one
            # here; a robot file's error has the StiffnessError as its cause)
            if isinstance(err, StiffnessError):
                msg = err.saying(err.give("one with --stiffness N/m, e.g. 1000"))
            elif isinstance(err.__cause__, StiffnessError):
                msg += (
                    "; or give the cables without one a stiffness with --stiffness N/m"
                )
        print(f"tiso: error: {msg}", file=sys.stderr)
        return EXIT_ERROR


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
