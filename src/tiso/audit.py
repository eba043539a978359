r"""Audit a MuJoCo tensegrity: the tensions its poses need, and whether its own
rest lengths hold it.

:func:`audit` reads an MJCF model (:func:`tiso.from_mjcf`) and answers, for
the model's pose (``qpos0`` or a keyframe) or for every row of a logged
``qpos`` trajectory:

* the certified least-energy tensions and rest lengths of every pose, or,
  where there are none, why (tiso's diagnosis, naming the cables to relax);
* per cable, the tension range over the log (the rating the motion asks
  for) and the poses where it is at its tension limit (saturates) or at
  its minimum (it would have to push to do better: the solve is held up
  by it);
* whether the model's own rest lengths hold its pose: forward statics
  (where the bodies come to rest, whether that is stable, slack cables)
  and a MuJoCo settle from a start slightly off the pose
  (:data:`tiso.verify.MUJOCO_START_OFFSET`: drift and slack cables);
* the number of independent self-stress states (s - rank) and of
  mechanisms (the free bodies' freedoms the cables cannot resist) of the
  structure at the model's pose.

``tiso audit robot.xml [--qpos log.csv|log.npz] [--key NAME] [--out DIR]``
prints it and writes it as tables (:meth:`AuditReport.write`).
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._typing import FloatArray
from .exceptions import InfeasibleError, ModelError, TensegrityError, listed
from .mjcf_import import MjcfImport, read_mjcf
from .trajectory import TrajectorySolution, solve_trajectory

__all__ = ["AuditReport", "audit", "read_qpos_log"]

#: Files :meth:`AuditReport.write` writes.
AUDIT_FILES = (
    "audit.json",
    "audit_cables.csv",
    "audit_poses.csv",
    "audit_tensions.csv",
    "audit_rest_lengths.csv",
    "report.html",
)


@dataclass(frozen=True, eq=False)
class AuditReport:
    """What :func:`audit` found.

    Attributes
    ----------
    model : MjcfImport
        The model as read (robot, MuJoCo model, element map).
    poses : ndarray, shape (T, num_bodies, 3|6)
        The poses audited, m and rad.
    solution : TrajectorySolution
        The certified least-energy tensions (or per-pose failures).
    tension_range : ndarray, shape (s, 2)
        Per cable, the least and largest tension in N over the solved poses
        (NaN where none solved).
    saturated, at_minimum : dict of str to list of int
        Per cable, the solved poses where it is at its tension limit (the
        limit is the rating the motion needs), and where at its minimum
        force density (it would have to go slacker to do better).
    must_push, over_limit : dict of str to list of int
        Per cable, the poses with no tensions at all where the diagnosis
        names it: it would have to push (or pull less than its minimum),
        or to exceed its tension limit or go below its minimum rest length.
    out_of_range : dict of str to list of int
        Per cable, the poses where its length is outside its tendon's
        length ``range`` (a limited tendon in the model).
    self_stress_states, mechanisms : int
        At the model's pose: s - rank of the equilibrium rows, and the free
        bodies' freedoms minus that rank (a bar in 3D counts 5).
    held_statics : bool or None
        Whether forward statics with the model's own rest lengths stays at
        the model's pose (within 1 mm and 0.1 degree); None where some cable
        has no rest length.
    statics_message : str
    held_mujoco : bool or None
        The same, by a MuJoCo settle (None without MuJoCo's settle, e.g.
        ``settle=False``).
    mujoco_message : str
    """

    model: MjcfImport
    poses: FloatArray
    solution: TrajectorySolution
    tension_range: FloatArray
    saturated: dict[str, list[int]]
    at_minimum: dict[str, list[int]]
    must_push: dict[str, list[int]]
    over_limit: dict[str, list[int]]
    out_of_range: dict[str, list[int]]
    self_stress_states: int
    mechanisms: int
    held_statics: bool | None
    statics_message: str
    held_mujoco: bool | None
    mujoco_message: str
    objective: str = "energy"

    @property
    def failed(self) -> list[int]:
        """The poses with no tensions within the bounds."""
        return self.solution.failed

    @property
    def ok(self) -> bool:
        """Every pose has tensions, and the model's own rest lengths hold its pose
        (where that was checked)."""
        return (
            not self.failed
            and self.held_statics is not False
            and self.held_mujoco is not False
        )

    def __repr__(self) -> str:
        T, s = self.solution.num_poses, self.model.robot.num_cables
        return (
            f"AuditReport({self.model.example.name!r}, {T} pose{'s' if T != 1 else ''},"
            f" {s} cables, failed={self.failed[:5]}{'...' if len(self.failed) > 5 else ''},"
            f" held_statics={self.held_statics}, held_mujoco={self.held_mujoco})"
        )

    def cable_rows(self) -> list[dict[str, Any]]:
        """One row per cable (the columns of ``audit_cables.csv``): its
        rest length in the model and tiso's over the poses (m), its tension
        range and limit (N), and how many poses saturate it, hold it at its
        minimum, need it to push, need it over its limit, or put it outside
        its tendon's length range."""
        r, sol = self.model.robot, self.solution
        own = self.model.example.rest_lengths
        ok = [t for t in range(sol.num_poses) if sol.status[t] == "optimal"]
        rows = []
        for i, name in enumerate(r.cable_names):
            u = sol.rest_lengths[ok, i] if ok else np.full(1, np.nan)
            u = u[np.isfinite(u)]
            rows.append(
                {
                    "cable": name,
                    "model_rest_length_m": _num(own[i]) if own is not None else None,
                    "tiso_rest_length_min_m": _num(u.min()) if u.size else None,
                    "tiso_rest_length_max_m": _num(u.max()) if u.size else None,
                    "min_tension_N": _num(self.tension_range[i, 0]),
                    "max_tension_N": _num(self.tension_range[i, 1]),
                    "limit_N": r.cables[i].max_tension,
                    "saturated_poses": len(self.saturated[name]),
                    "at_minimum_poses": len(self.at_minimum[name]),
                    "must_push_poses": len(self.must_push[name]),
                    "over_limit_poses": len(self.over_limit[name]),
                    "out_of_range_poses": len(self.out_of_range[name]),
                }
            )
        return rows

    def format(self) -> str:
        """The report as text."""
        r = self.model.robot
        sol = self.solution
        T = sol.num_poses
        ex = self.model.example
        lines = [
            f"{ex.name}: {r.dimension}D, {r.num_bodies} bodies ({r.free_bodies.size} free),"
            f" {r.num_cables} cables; {self.self_stress_states} self-stress state"
            f"{'' if self.self_stress_states == 1 else 's'}, {self.mechanisms} mechanism"
            f"{'' if self.mechanisms == 1 else 's'}",
            f"  tensions: {T - len(self.failed)}/{T} poses solved (certified least"
            f" {'energy' if self.objective == 'energy' else self.objective})",
        ]
        for t in self.failed[:10]:
            lines.append(f"  pose {t}: {sol.status[t]}: {sol.messages[t]}")
        if len(self.failed) > 10:
            lines.append(f"  ... and {len(self.failed) - 10} more poses failed")
        ranges = self.model.length_ranges
        for i, name in enumerate(r.cable_names):
            poses = self.out_of_range[name]
            if poses:
                lines.append(
                    f"  cable {name}: length outside its tendon range"
                    f" [{ranges[i, 0]:.4g}, {ranges[i, 1]:.4g}] m at {len(poses)} pose"
                    f"{'' if len(poses) == 1 else 's'} (first: pose {poses[0]})"
                )
        key = self.model.key
        pose = f"keyframe {key!r}" if key else "qpos0; --key NAME for a keyframe"
        for label, held, text in (
            ("forward statics", self.held_statics, self.statics_message),
            ("MuJoCo settle", self.held_mujoco, self.mujoco_message),
        ):
            verdict = (
                "not checked"
                if held is None
                else (
                    f"hold the model's pose ({pose})"
                    if held
                    else f"DO NOT hold the model's pose ({pose})"
                )
            )
            lines.append(f"  own rest lengths, {label}: {verdict}: {text}")
        rows = self.cable_rows()
        top = max((abs(v["max_tension_N"] or 0.0) for v in rows), default=0.0)
        lines.append(
            f"  {'cable':<12}  {'own u m':>9}  {'tiso u m':>17}  {'min N':>9}  {'max N':>9}"
            f"  {'limit N':>8}  {'saturates':>9}  {'at min':>6}  {'must push':>9}"
            f"  {'over limit':>10}  {'off range':>9}"
        )
        for row in rows:
            lo, hi = row["tiso_rest_length_min_m"], row["tiso_rest_length_max_m"]
            tiso_u = (
                ""
                if lo is None
                else (f"{lo:.5g}" if lo == hi else f"{lo:.5g}..{hi:.5g}")
            )
            lines.append(
                f"  {row['cable']:<12}  {_short(row['model_rest_length_m'], 1.0, 5):>9}"
                f"  {tiso_u:>17}  {_short(row['min_tension_N'], top):>9}"
                f"  {_short(row['max_tension_N'], top):>9}  {_short(row['limit_N'], top):>8}"
                f"  {row['saturated_poses']:>9}  {row['at_minimum_poses']:>6}"
                f"  {row['must_push_poses']:>9}  {row['over_limit_poses']:>10}"
                f"  {row['out_of_range_poses']:>9}"
            )
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """The report as JSON-ready data (NaN as None)."""
        r = self.model.robot
        sol = self.solution
        cables = []
        for i, row in enumerate(self.cable_rows()):
            name = row["cable"]
            cables.append(
                {
                    **row,
                    "saturated_poses": self.saturated[name],
                    "at_minimum_poses": self.at_minimum[name],
                    "must_push_poses": self.must_push[name],
                    "over_limit_poses": self.over_limit[name],
                    "length_range_m": [_num(v) for v in self.model.length_ranges[i]],
                    "out_of_range_poses": self.out_of_range[name],
                }
            )
        return {
            "model": self.model.example.source,
            "num_poses": sol.num_poses,
            "failed_poses": self.failed,
            "self_stress_states": self.self_stress_states,
            "mechanisms": self.mechanisms,
            "own_rest_lengths": {
                "held_statics": self.held_statics,
                "statics": self.statics_message,
                "held_mujoco": self.held_mujoco,
                "mujoco": self.mujoco_message,
            },
            "cables": cables,
            "poses": [
                {"pose": t, "status": sol.status[t], "message": sol.messages[t]}
                for t in range(sol.num_poses)
            ],
            "num_cables": r.num_cables,
        }

    def write(self, out_dir: str | Path) -> list[Path]:
        """Write ``audit.json``, ``audit_cables.csv`` (:meth:`cable_rows`),
        ``audit_poses.csv`` (one row per pose: status, largest tension and
        its cable, message), ``audit_tensions.csv`` (pose by cable, N),
        ``audit_rest_lengths.csv`` (pose by cable, m) and ``report.html``
        (the HTML report, with the audit as a section), published together
        (see :class:`tiso._atomic.Publication`)."""
        from ._atomic import Publication
        from .report import write_report

        r, sol = self.model.robot, self.solution
        rows = self.cable_rows()
        cables = io.StringIO()
        w = csv.writer(cables, lineterminator="\n")
        w.writerow(list(rows[0]))
        for row in rows:
            w.writerow(
                [_cell(v) if not isinstance(v, str) else v for v in row.values()]
            )
        poses = io.StringIO()
        w = csv.writer(poses, lineterminator="\n")
        w.writerow(["pose", "status", "largest_tension_N", "cable", "message"])
        tensions = io.StringIO()
        wt = csv.writer(tensions, lineterminator="\n")
        wt.writerow(["pose", "status", *r.cable_names])
        rests = io.StringIO()
        wu = csv.writer(rests, lineterminator="\n")
        wu.writerow(["pose", "status", *r.cable_names])
        for t in range(sol.num_poses):
            F = sol.tensions[t]
            if np.isfinite(F).any():
                i = int(np.nanargmax(F))
                w.writerow(
                    [
                        t,
                        sol.status[t],
                        repr(float(F[i])),
                        r.cable_names[i],
                        sol.messages[t],
                    ]
                )
            else:
                w.writerow([t, sol.status[t], "", "", sol.messages[t]])
            wt.writerow([t, sol.status[t], *(_cell(v) for v in F)])
            wu.writerow([t, sol.status[t], *(_cell(v) for v in sol.rest_lengths[t])])
        data = self.to_dict()
        with Publication(out_dir, replaces=AUDIT_FILES) as pub:
            pub.write_text("audit.json", json.dumps(data, indent=1) + "\n")
            pub.write_text("audit_cables.csv", cables.getvalue())
            pub.write_text("audit_poses.csv", poses.getvalue())
            pub.write_text("audit_tensions.csv", tensions.getvalue())
            pub.write_text("audit_rest_lengths.csv", rests.getvalue())
            ex = self.model.example
            write_report(
                pub.path("report.html"),
                r,
                sol,
                title=f"{ex.name}: audit",
                summary=ex.summary,
                audit=data,
            )
        return pub.files


def _accepted(func: Any, options: dict[str, Any]) -> dict[str, Any]:
    """The options that `func` takes (each callee of the audit takes some)."""
    import inspect

    names = inspect.signature(func).parameters
    return {k: v for k, v in options.items() if k in names}


def _num(v: Any) -> float | None:
    return None if v is None or not math.isfinite(float(v)) else float(v)


def _short(v: float | None, scale: float, digits: int = 4) -> str:
    """A number for the text table: blank for none, 0 for rounding noise
    (below 1e-12 of `scale`)."""
    if v is None:
        return ""
    return "0" if abs(v) <= 1e-12 * scale else f"{v:.{digits}g}"


def _cell(v: Any) -> str:
    if isinstance(v, int | np.integer) and not isinstance(v, bool):
        return str(int(v))
    return "" if v is None or not math.isfinite(float(v)) else repr(float(v))


def read_qpos_log(path: str | Path, nq: int) -> FloatArray:
    """Rows of MuJoCo qpos from a CSV (one row per pose; a header row of
    names is skipped; a first column named ``time`` or ``t`` is dropped) or
    an NPZ/NPY file (array ``qpos``, or its only array), shape (T, nq)."""
    p = Path(path)
    if not p.is_file():
        raise ModelError(f"qpos log {str(p)!r}: no such file")
    try:
        if p.suffix.lower() in (".npz", ".npy"):
            loaded = np.load(p, allow_pickle=False)
            if isinstance(loaded, np.ndarray):
                arr = loaded
            else:
                keys = list(loaded.keys())
                key = (
                    "qpos" if "qpos" in keys else (keys[0] if len(keys) == 1 else None)
                )
                if key is None:
                    raise ModelError(
                        f"qpos log {str(p)!r}: an NPZ needs an array named 'qpos' (it has {keys})"
                    )
                arr = loaded[key]
        else:
            rows = list(csv.reader(p.read_text(encoding="utf-8-sig").splitlines()))
            rows = [row for row in rows if row and any(c.strip() for c in row)]
            if not rows:
                raise ModelError(f"qpos log {str(p)!r}: it has no rows")
            header = None
            try:
                float(rows[0][0])
            except (ValueError, IndexError):
                header, rows = rows[0], rows[1:]
            if header and header[0].strip().lower() in ("time", "t"):
                rows = [row[1:] for row in rows]
            arr = np.array([[float(c) for c in row] for row in rows], dtype=float)
    except ModelError:
        raise
    except (OSError, ValueError) as err:
        raise ModelError(
            f"--qpos {str(p)!r}: cannot read it as numbers: {err}"
        ) from None
    arr = np.asarray(arr, dtype=float)
    if arr.ndim == 1:
        arr = arr[None]
    if arr.ndim != 2 or arr.shape[1] != nq or arr.shape[0] == 0:
        hint = (
            "; a first column of times needs a header row that names it 'time'"
            if arr.ndim == 2 and arr.shape[1] == nq + 1
            else ""
        )
        raise ModelError(
            f"qpos log {str(p)!r}: needs rows of {nq} numbers (the model's nq),"
            f" got shape {arr.shape}{hint}"
        )
    return arr


def audit(
    source: Any,
    *,
    qpos: ArrayLike | str | Path | None = None,
    key: str | None = None,
    skip_unsupported: bool = False,
    settle: bool = True,
    **options: Any,
) -> AuditReport:
    """Audit an MJCF model (see the module docstring).

    Parameters
    ----------
    source : str, Path or mujoco.MjModel
        The model (:func:`tiso.from_mjcf`).
    qpos : array-like, shape (T, nq), or a path, optional
        A logged trajectory in MuJoCo's qpos layout (or a CSV / NPZ file of
        one, see :func:`read_qpos_log`); default the model's one pose.
    key : str, optional
        The keyframe that is the model's pose (default ``qpos0``).
    settle : bool
        Also let MuJoCo settle the model with its own rest lengths.
    **options
        For :func:`tiso.solve_trajectory` (e.g. ``min_force_density``);
        the objective defaults to the energy.

    Returns
    -------
    AuditReport
    """
    import inspect

    from .check import analyse_rows
    from .forward import solve_forward_statics
    from .problem import build_inverse_statics
    from .solve import solve_inverse_statics

    known = set(inspect.signature(solve_trajectory).parameters) - {
        "robot",
        "poses",
        "progress",
    }
    unknown = sorted(set(options) - known)
    if unknown:
        raise ModelError(
            f"audit() got unknown option(s) {unknown}; the solve options are"
            f" {', '.join(sorted(known))}"
        )
    mj = read_mjcf(source, key=key, skip_unsupported=skip_unsupported)
    ex, robot = mj.example, mj.robot
    if qpos is None:
        poses = ex.poses
    else:
        rows = (
            read_qpos_log(qpos, mj.model.nq) if isinstance(qpos, str | Path) else qpos
        )
        poses = mj.poses_from_qpos(rows)
    opts = {**ex.options, **options}
    sol = solve_trajectory(robot, poses, progress=None, **opts)
    s = robot.num_cables
    ok = [t for t in range(sol.num_poses) if sol.status[t] == "optimal"]
    rng = np.full((s, 2), np.nan)
    if ok:
        rng[:, 0] = np.min(sol.tensions[ok], axis=0)
        rng[:, 1] = np.max(sol.tensions[ok], axis=0)
    saturated = {n: [] for n in robot.cable_names}  # type: dict[str, list[int]]
    at_min = {n: [] for n in robot.cable_names}  # type: dict[str, list[int]]
    for t in ok:
        for i, a in enumerate(sol.active_bounds[t]):
            if a == "max_tension":
                saturated[robot.cable_names[i]].append(t)
            elif a == "min_force_density":
                at_min[robot.cable_names[i]].append(t)
    must_push = {n: [] for n in robot.cable_names}  # type: dict[str, list[int]]
    over_limit = {n: [] for n in robot.cable_names}  # type: dict[str, list[int]]
    for t in sol.failed:  # the diagnosis of each pose with no tensions
        try:
            solve_inverse_statics(
                robot, poses[t], **_accepted(solve_inverse_statics, opts)
            )
        except InfeasibleError as err:
            named = {"min_force_density": must_push, "bounds": over_limit}
            if err.kind in named:
                for name in err.cables:
                    named[err.kind][name].append(t)
        except TensegrityError:
            pass  # (not explained: its status and message say why)
    ranges = mj.length_ranges
    out_of_range = {
        name: [
            int(t)
            for t in np.flatnonzero(
                (sol.cable_lengths[:, i] < ranges[i, 0])
                | (sol.cable_lengths[:, i] > ranges[i, 1])
            )
        ]
        for i, name in enumerate(robot.cable_names)
    }
    check_opts = _accepted(build_inverse_statics, opts)
    # (the rows' analysis alone: the poses are solved above, once)
    _, rank, bodies = analyse_rows(robot, ex.poses[0], **check_opts)
    freedoms = sum(b.full_rank for b in bodies)
    mechanisms = max(freedoms - rank, 0)
    u = ex.rest_lengths
    held_statics: bool | None = None
    held_mj: bool | None = None
    none = [
        robot.cable_names[i]
        for i in range(robot.num_cables)
        if u is None or not np.isfinite(u[i]) or not np.isfinite(robot.stiffness[i])
    ]
    if none:
        statics_msg = mj_msg = (
            f"cable(s) {listed(none)} have no"
            " rest length in the model (a tendon with no stiffness, or a position"
            " actuator whose set-point ctrl is 0: pick a keyframe that sets it, --key)"
        )
    else:
        assert u is not None
        try:
            fw = solve_forward_statics(robot, u, ex.poses[0], target_pose=ex.poses[0])
            held_statics = bool(
                fw.held(translation_tol=1e-3, rotation_tol=math.radians(0.1))
            )
            statics_msg = fw.message
            # a cable whose actuator's force range caps it below its own pull
            pull = robot.stiffness * np.maximum(
                robot.lengths_from_coordinates(fw.node_coordinates) - u, 0.0
            )
            cap = np.array([c.max_tension or np.inf for c in robot.cables])
            over = np.flatnonzero(pull > cap * (1 + 1e-9))
            if over.size:
                held_statics = False
                statics_msg = (
                    "cable(s) "
                    + listed(
                        f"{robot.cable_names[i]} ({pull[i]:.4g} N against its limit {cap[i]:.4g} N)"
                        for i in over
                    )
                    + " would pull past their limit there, and give way; "
                    + fw.message
                )
        except TensegrityError as err:
            held_statics, statics_msg = False, str(err)
        if settle:
            from .mjcf import simulate_mujoco
            from .verify import MUJOCO_START_OFFSET, offset_pose

            # from a start a little off the pose, so that a mechanism shows;
            # the actuated model, so that a force limit caps a cable's pull
            length, turn = MUJOCO_START_OFFSET
            start = offset_pose(robot, ex.poses[0], length, turn)
            res = simulate_mujoco(
                robot, ex.poses[0], u, start_pose=start, actuated=True
            )
            held_mj = bool(res.held())
            mj_msg = (
                f"from a start {length * 1e3:g} mm and {math.degrees(turn):g} deg off"
                f" (each axis): {res.message}"
            )
        else:
            mj_msg = "skipped (settle=False, --no-settle)"
    return AuditReport(
        model=mj,
        poses=np.asarray(poses, dtype=float),
        solution=sol,
        tension_range=rng,
        saturated=saturated,
        at_minimum=at_min,
        must_push=must_push,
        over_limit=over_limit,
        out_of_range=out_of_range,
        self_stress_states=int(robot.num_cables - rank),
        mechanisms=int(mechanisms),
        held_statics=held_statics,
        statics_message=statics_msg,
        held_mujoco=held_mj,
        mujoco_message=mj_msg,
        objective=str(opts.get("objective", "energy"))
        if isinstance(opts.get("objective", "energy"), str)
        else "weighted",
    )
