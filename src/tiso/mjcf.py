r"""Export a robot in one pose to MuJoCo (MJCF) and simulate it until it settles.

The solved rest lengths are a prediction: with them, every body should stay
where it is. A physics engine that knows nothing of the QP checks it.
:func:`to_mjcf` writes the robot as an MJCF model and :func:`simulate_mujoco`
lets MuJoCo run it with damping until it is still, then measures how far
every body drifted from the target pose.

What is modelled
----------------
* Every free body is a MuJoCo body with three slide joints along the world
  axes and a ball joint (3D: the motion of a free joint, but translation and
  rotation get their own damping, which a free joint's one coefficient
  cannot give), or with two slide joints in the plane and a hinge about its
  normal (2D, in MuJoCo's x-y plane; gravity stays in that plane). Its frame
  is tiso's body frame, so a pose reads back in tiso's convention. Anchored
  bodies are fixed bodies (no joint).
* Mass, centre of mass and inertia are those of the body's point masses
  (``mass`` spread over the nodes, or ``masses`` per node). Point masses that
  coincide or lie on a line have zero principal moments; these are raised
  to a floor of ``1e-2 * M * L**2`` (``L``: the body's largest node distance
  from its centre of mass). This regularising inertia changes only how the
  robot moves, not where it comes to rest. A massless body gets a small mass
  (1e-3 of the heaviest body) with ``gravcomp="1"`` so gravity ignores it.
* Every cable is a two-site spatial tendon with stiffness kappa and
  ``springlength="0 u"``: MuJoCo's two-value springlength is a dead band
  ("If the tendon length is between the two values, the force is 0", MJCF
  reference, ``tendon/spatial/springlength``), so the cable pulls with
  kappa (l - u) when stretched beyond its rest length u and is slack below.
* Pinned nodes: with friction, a ``connect`` equality holds the node at its
  start position (a ball joint to the world); frictionless, the node carries
  a small sphere that rests on its own support plane (normal against
  gravity) through a frictionless contact (``condim="1"``), so it can slide
  in that plane. Such a contact only pushes: a foot whose reaction must pull
  lifts off. The equality and contact are made nearly rigid (impedance
  0.9999) so that their softness does not show as drift.
* Settling: every degree of freedom has joint damping, sized from the
  body's mass, inertia and the stiffness of its cables; the integrator is
  ``implicitfast`` (damping is integrated implicitly). A robot on
  frictionless supports may slide along them (and turn about the vertical)
  at no cost; that rigid motion is removed before drift is measured and
  reported on its own. Likewise a one-node body (a particle) has no
  orientation, and a bar in 3D none about its own line: that turn is not
  counted.
* Extra nodal loads (``Robot(loads=...)``) are not part of the file; they
  are applied by :func:`simulate_mujoco` as body forces.

MuJoCo is an optional extra (``pip install "tiso[mujoco]"``): :func:`to_mjcf`
and :func:`write_mjcf` work without it.

Examples
--------
>>> import tiso
>>> from tiso.mjcf import to_mjcf
>>> ex = tiso.load_example("spine2d-bending")
>>> sol = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **ex.options)
>>> xml = to_mjcf(ex.robot, ex.poses[0], sol.rest_lengths)
>>> xml.count("<spatial ")
16
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._atomic import write_atomic
from ._typing import FloatArray
from .exceptions import ModelError
from .forward import check_rest_lengths, check_stiffness
from .model import Robot
from .rotations import pose_from_transform

__all__ = ["MujocoResult", "simulate_mujoco", "to_mjcf", "write_mjcf"]

#: Principal moments of inertia are raised to this fraction of M L^2.
INERTIA_FLOOR = 1e-2
#: Impedance of the pin constraints and contacts (1 would be rigid).
PIN_IMPEDANCE = 0.9999
#: Default damping ratio of each body's own motion: light, since the slow
#: collective modes of a chain get much more.
DAMPING_RATIO = 0.1
#: Custom text element that carries tiso's equal-reaction groups
#: (``"a.n b.n; c.n d.n"``), read back by :func:`tiso.from_mjcf`.
EQUAL_REACTIONS_TEXT = "tiso:equal_reactions"
#: Suffixes :func:`write_mjcf` accepts.
MJCF_SUFFIXES = (".xml", ".mjcf")

_INSTALL_HINT = 'MuJoCo is not installed; install it with: pip install "tiso[mujoco]"'


# --------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class MujocoResult:
    """Where MuJoCo let the robot come to rest, against a target pose.

    Attributes
    ----------
    pose : ndarray, shape (num_bodies, 3|6)
        Final body poses in tiso's convention, m and rad (anchored bodies
        included, where they were).
    translation_error : ndarray, shape (num_bodies,)
        Distance of each body frame's origin from its target, in m.
    rotation_error : ndarray, shape (num_bodies,)
        Angle of the rotation from each body's target orientation to its
        final one, in rad.
    slack_cables : tuple of str
        Cables whose final length is below their rest length (no tension).
    settled : bool
        Whether every velocity fell below the threshold before the time
        limit.
    simulated_time : float
        Simulated seconds.
    message : str
        One line: settled or not, the largest drifts, slack cables.
    support_motion : ndarray, shape (2,)
        For a robot on frictionless pinned nodes: the rigid slide (m) and,
        in 3D, turn about the vertical (rad) that its supports leave free;
        it is removed before the errors are measured (the pose is as
        MuJoCo left it). Zeros otherwise.
    """

    pose: FloatArray
    translation_error: FloatArray
    rotation_error: FloatArray
    slack_cables: tuple[str, ...]
    settled: bool
    simulated_time: float
    message: str
    support_motion: FloatArray = field(default_factory=lambda: np.zeros(2))

    def held(
        self,
        translation_tol: float = 1e-3,
        rotation_tol: float = float(np.deg2rad(0.1)),
    ) -> bool:
        """Whether the robot settled with every body within the tolerances.

        Parameters
        ----------
        translation_tol : float, optional
            In m (default 1 mm).
        rotation_tol : float, optional
            In rad (default 0.1 degree).
        """
        return bool(
            self.settled
            and float(self.translation_error.max(initial=0.0)) <= translation_tol
            and float(self.rotation_error.max(initial=0.0)) <= rotation_tol
        )


# ----------------------------------------------------------------- checking
def _check_positive(value: Any, name: str, unit: str) -> float | None:
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError) as err:
        raise ModelError(f"`{name}` must be a number ({unit}), got {value!r}") from err
    if not math.isfinite(v) or v <= 0:
        raise ModelError(f"`{name}` must be finite and > 0 ({unit}), got {value!r}")
    return v


# ------------------------------------------------------------------ physics
@dataclass(frozen=True)
class _BodyInertia:
    mass: float
    com: FloatArray  # (3,), body frame
    inertia: FloatArray  # (3, 3) about the com, body frame
    gravcomp: bool


def _embed(a: FloatArray) -> FloatArray:
    """Coordinates in 3D: a 2D robot lives in MuJoCo's x-y plane."""
    if a.shape[-1] == 3:
        return a
    return np.concatenate([a, np.zeros(a.shape[:-1] + (1,))], axis=-1)


def _body_inertias(robot: Robot) -> list[_BodyInertia]:
    heaviest = max(float(b.node_masses.sum()) for b in robot.bodies)
    filler = 1e-3 * heaviest if heaviest > 0 else 1e-3
    X = _embed(np.concatenate([b.local_coordinates for b in robot.bodies]))
    robot_size = float(np.abs(X - X.mean(axis=0)).max(initial=0.0)) or 1.0
    out = []
    for b in robot.bodies:
        a = _embed(b.local_coordinates)
        m = np.asarray(b.node_masses, dtype=float)
        M = float(m.sum())
        gravcomp = M <= 0
        if gravcomp:
            m = np.full(m.size, filler / m.size)
            M = filler
        com = (m[:, None] * a).sum(axis=0) / M
        r = a - com
        inertia = (m * (r * r).sum(axis=1)).sum() * np.eye(3) - (m[:, None] * r).T @ r
        L = float(np.linalg.norm(r, axis=1).max(initial=0.0))
        if L <= 1e-9 * robot_size:
            L = 0.1 * robot_size
        floor = INERTIA_FLOOR * M * L * L
        w, V = np.linalg.eigh(0.5 * (inertia + inertia.T))
        inertia = (V * np.maximum(w, floor)) @ V.T
        out.append(_BodyInertia(M, com, inertia, gravcomp))
    return out


@dataclass(frozen=True)
class _Dynamics:
    """Per-body stiffness estimates that size the time step and the damping."""

    linear: FloatArray  # (b,) N/m on each body
    angular: FloatArray  # (b,) N m/rad on each body


def _stiffness_estimates(
    robot: Robot,
    X: FloatArray,
    kappa: FloatArray,
    u: FloatArray,
    inertias: list[_BodyInertia],
    T: FloatArray,
) -> _Dynamics:
    ell = robot.lengths_from_coordinates(X)
    q = kappa * np.maximum(ell - u, 0.0) / ell  # tension per length
    k_cable = kappa + q  # axial plus geometric stiffness
    nb = robot.num_bodies
    lin = np.zeros(nb)
    ang = np.zeros(nb)
    d = robot.dimension
    Xw = _embed(X)
    for i, (j, k) in enumerate(robot.cable_nodes):
        for node in (j, k):
            body = int(robot.body_of_node[node])
            com_w = _embed(T[body, :d, :d] @ inertias[body].com[:d] + T[body, :d, d])
            arm = float(np.linalg.norm(Xw[node] - com_w))
            lin[body] += k_cable[i]
            ang[body] += k_cable[i] * arm * arm
    return _Dynamics(lin, ang)


def _fmt(x: Any) -> str:
    arr = np.atleast_1d(np.asarray(x, dtype=float))
    return " ".join(repr(float(v)) if v != 0 else "0" for v in arr)


# ------------------------------------------------------------------- export
def to_mjcf(
    robot: Robot,
    pose: Any,
    rest_lengths: ArrayLike,
    *,
    stiffness: float | ArrayLike | None = None,
    damping: float | None = None,
    timestep: float | None = None,
) -> str:
    """MJCF model text of `robot` in `pose`, with the cables at `rest_lengths`.

    Parameters
    ----------
    robot : Robot
    pose : array-like, shape (num_bodies, 3|6), or any pose that
        :meth:`Robot.check_poses` takes
        The start configuration (MuJoCo's ``qpos0``); pinned nodes are pinned
        where this pose puts them.
    rest_lengths : array-like, shape (s,)
        Cable rest lengths u in m, finite and > 0, e.g.
        ``solve_inverse_statics(...).rest_lengths``.
    stiffness : float or array-like, shape (s,), optional
        Cable stiffness kappa in N/m; default the robot's own (every cable
        must have one). Rest lengths must have been computed with the same
        kappa (u = l - F / kappa).
    damping : float, optional
        Damping ratio of each body's own motion on its cables (default
        0.1). The slow collective modes of a chain are much more damped than
        this, so a larger value settles them more slowly.
    timestep : float, optional
        In s; default from the fastest body (mass and inertia against the
        stiffness of its cables), at most 2 ms.

    Returns
    -------
    str
        The XML text, for ``mujoco.MjModel.from_xml_string``.

    Raises
    ------
    ModelError
        For a malformed pose or argument.
    """
    return _build_mjcf(robot, pose, rest_lengths, stiffness, damping, timestep)[0]


def _build_mjcf(
    robot: Robot,
    pose: Any,
    rest_lengths: Any,
    stiffness: Any,
    damping: Any,
    timestep: Any,
) -> tuple[str, float]:
    if not isinstance(robot, Robot):
        raise ModelError(f"`robot` must be a tiso.Robot, got {type(robot).__name__}")
    T = robot.check_poses(pose)
    X = robot._coordinates_from_transforms(T)
    robot.check_cable_lengths(X)
    u = check_rest_lengths(robot, rest_lengths, positive=True)
    kappa = check_stiffness(robot, stiffness)
    zeta = _check_positive(damping, "damping", "damping ratio")
    zeta = DAMPING_RATIO if zeta is None else zeta
    dt = _check_positive(timestep, "timestep", "s")
    d = robot.dimension
    inertias = _body_inertias(robot)
    dyn = _stiffness_estimates(robot, X, kappa, u, inertias, T)
    omega = 0.0
    for k, body in enumerate(robot.bodies):
        if body.anchored:
            continue
        lam = float(np.linalg.eigvalsh(inertias[k].inertia).min())
        omega = max(
            omega,
            math.sqrt(dyn.linear[k] / inertias[k].mass),
            math.sqrt(dyn.angular[k] / lam),
        )
    if dt is None:
        dt = min(2e-3, 0.5 / omega) if omega > 0 else 2e-3

    scale = float(np.abs(X - X.mean(axis=0)).max(initial=0.0)) or 1.0
    g = _embed(np.asarray(robot.gravity_vector, dtype=float))
    root = ET.Element("mujoco", model=robot.name or "tiso")
    ET.SubElement(
        root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true"
    )
    option = ET.SubElement(
        root, "option", timestep=_fmt(dt), gravity=_fmt(g), integrator="implicitfast"
    )
    if robot.pinned_nodes.size == 0:
        ET.SubElement(option, "flag", contact="disable")
    if robot.reaction_groups:  # MJCF has no such constraint; tiso reads it back
        custom = ET.SubElement(root, "custom")
        ET.SubElement(
            custom,
            "text",
            name=EQUAL_REACTIONS_TEXT,
            data="; ".join(
                " ".join(robot.node_names[i] for i in grp)
                for grp in robot.reaction_groups
            ),
        )
    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "global", offwidth="1280", offheight="960")
    ET.SubElement(visual, "map", znear="0.001", zfar="100")  # see small robots close
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "geom", contype="0", conaffinity="0", rgba="0.3 0.3 0.35 1")
    ET.SubElement(default, "site", size=_fmt(0.012 * scale), rgba="0.9 0.5 0.1 1")
    ET.SubElement(default, "tendon", width=_fmt(0.004 * scale), rgba="0.8 0.1 0.1 1")
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(
        world,
        "light",
        pos=_fmt(_embed(X.mean(axis=0)) - 4 * scale * g / (np.linalg.norm(g) or 1)),
        dir=_fmt(g / (np.linalg.norm(g) or 1) if np.any(g) else [0, 0, -1]),
        directional="true",
    )

    # impedance near 1 and a time constant of a few steps: nearly rigid pins
    solimp = f"{PIN_IMPEDANCE} {PIN_IMPEDANCE} 0.001 0.5 2"
    solref = f"{_fmt(4 * dt)} 1"
    elements: list[ET.Element] = []
    for k, body in enumerate(robot.bodies):
        Tk = T[k]
        R = np.eye(3)
        R[:d, :d] = Tk[:d, :d]
        t = _embed(Tk[:d, d])
        el = ET.SubElement(
            world,
            "body",
            name=body.name,
            pos=_fmt(t),
            xyaxes=_fmt(np.concatenate([R[:, 0], R[:, 1]])),
        )
        elements.append(el)
        inert = inertias[k]
        if not body.anchored:
            if inert.gravcomp:
                el.set("gravcomp", "1")
            I = inert.inertia
            ET.SubElement(
                el,
                "inertial",
                pos=_fmt(inert.com),
                mass=_fmt(inert.mass),
                fullinertia=_fmt(
                    [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
                ),
            )
            lam = float(np.linalg.eigvalsh(inert.inertia).min())
            c_lin = 2 * zeta * math.sqrt(dyn.linear[k] * inert.mass)
            c_ang = 2 * zeta * math.sqrt(dyn.angular[k] * lam)
            # joint axes are in the body frame: slide along the world axes, then
            # turn about the body's own point (a free joint, but with its own
            # damping for translation and rotation)
            for axis, name in zip(R[:d], "xyz", strict=False):
                ET.SubElement(
                    el,
                    "joint",
                    name=f"{body.name}.slide_{name}",
                    type="slide",
                    axis=_fmt(axis),
                    damping=_fmt(c_lin),
                )
            if d == 3:
                ET.SubElement(
                    el,
                    "joint",
                    name=f"{body.name}.ball",
                    type="ball",
                    damping=_fmt(c_ang),
                )
            else:
                ET.SubElement(
                    el,
                    "joint",
                    name=f"{body.name}.hinge",
                    type="hinge",
                    axis="0 0 1",
                    damping=_fmt(c_ang),
                )
        a = _embed(body.local_coordinates)
        radius = 0.006 * scale
        for na, nb in body.bars:
            i, j = body.node_names.index(na), body.node_names.index(nb)
            if np.linalg.norm(a[i] - a[j]) <= 1e-9 * scale:
                continue
            ET.SubElement(
                el,
                "geom",
                name=f"{body.name}.bar.{na}.{nb}",
                type="capsule",
                size=_fmt(radius),
                fromto=_fmt(np.concatenate([a[i], a[j]])),
            )
        for i, node in enumerate(body.node_names):
            ET.SubElement(el, "site", name=f"{body.name}.{node}", pos=_fmt(a[i]))
        if not body.bars:
            for i, node in enumerate(body.node_names):
                ET.SubElement(
                    el,
                    "geom",
                    name=f"{body.name}.{node}.ball",
                    type="sphere",
                    size=_fmt(2 * radius),
                    pos=_fmt(a[i]),
                )

    # pinned nodes
    equality = ET.Element("equality")
    contact = ET.Element("contact")
    if robot.pinned_nodes.size:
        if robot.frictionless and not np.any(g):
            raise ModelError("frictionless pinned nodes need gravity to define 'up'")
        up = -g / (np.linalg.norm(g) or 1.0)
        foot = 0.01 * scale
        for p in robot.pinned_nodes:
            p = int(p)
            k = int(robot.body_of_node[p])
            body = robot.bodies[k]
            local = _embed(body.local_coordinates[p - _first_node(robot, k)][None])[0]
            name = robot.node_names[p]
            if robot.frictionless:
                ET.SubElement(
                    elements[k],
                    "geom",
                    name=f"{name}.foot",
                    type="sphere",
                    size=_fmt(foot),
                    pos=_fmt(local),
                    rgba="0.2 0.6 0.2 1",
                )
                ET.SubElement(
                    world,
                    "geom",
                    name=f"{name}.ground",
                    type="plane",
                    size=_fmt([0.1 * scale, 0.1 * scale, 0.1 * scale]),
                    pos=_fmt(_embed(X[p]) - 2 * foot * up),
                    zaxis=_fmt(up),
                    rgba="0.6 0.7 0.6 0.5",
                )
                ET.SubElement(
                    contact,
                    "pair",
                    name=f"{name}.support",
                    geom1=f"{name}.ground",
                    geom2=f"{name}.foot",
                    condim="1",
                    margin=_fmt(foot),
                    solref=solref,
                    solimp=solimp,
                )
            else:
                ET.SubElement(
                    equality,
                    "connect",
                    name=f"{name}.pin",
                    body1=body.name,
                    anchor=_fmt(local),
                    solref=solref,
                    solimp=solimp,
                )
    if len(contact):
        root.append(contact)
    if len(equality):
        root.append(equality)

    tendon = ET.SubElement(root, "tendon")
    for i, cable in enumerate(robot.cables):
        j, k = robot.cable_nodes[i]
        sp = ET.SubElement(
            tendon,
            "spatial",
            name=cable.name,
            stiffness=_fmt(kappa[i]),
            springlength=f"0 {_fmt(u[i])}",
        )
        ET.SubElement(sp, "site", site=robot.node_names[j])
        ET.SubElement(sp, "site", site=robot.node_names[k])
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n", dt


def _first_node(robot: Robot, body: int) -> int:
    return int(np.flatnonzero(robot.body_of_node == body)[0])


def write_mjcf(
    robot: Robot,
    pose: Any,
    rest_lengths: ArrayLike,
    path: str | os.PathLike[str],
    **kw: Any,
) -> Path:
    """Write :func:`to_mjcf` to `path` (``.xml`` or ``.mjcf``), atomically.

    Keyword arguments go to :func:`to_mjcf`. Returns the path.

    Raises
    ------
    ModelError
        For a bad suffix, a missing folder or a path that is a folder, or any
        error of :func:`to_mjcf`; nothing is written then.
    """
    out = Path(path)
    if out.suffix.lower() not in MJCF_SUFFIXES:
        raise ModelError(
            f"MJCF file {str(out)!r} must end in {' or '.join(MJCF_SUFFIXES)},"
            f" got {out.suffix or 'no suffix'!r}"
        )
    if out.is_dir():
        raise ModelError(f"MJCF file {str(out)!r} is a folder")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise ModelError(
            f"folder {str(parent)!r} of MJCF file {str(out)!r} does not exist"
        )
    text = to_mjcf(robot, pose, rest_lengths, **kw)
    try:
        return write_atomic(out, text)
    except OSError as err:
        raise ModelError(
            f"cannot write MJCF file {str(out)!r}: {err.strerror or err}"
        ) from err


# ----------------------------------------------------------------- simulate
def import_mujoco() -> Any:
    """The ``mujoco`` module, or :class:`MujocoNotInstalled` saying how to get it."""
    try:
        import mujoco
    except ImportError as err:
        raise MujocoNotInstalled(_INSTALL_HINT) from err
    return mujoco


class MujocoNotInstalled(ModelError, ImportError):
    """MuJoCo, an optional extra, is needed here and is not installed."""


def _set_start(
    mujoco: Any, model: Any, data: Any, robot: Robot, ref: FloatArray, start: Any
) -> None:
    """Joint positions that put every free body at its start pose."""
    S = robot.check_poses(start, "start_pose")
    d = robot.dimension
    for k, body in enumerate(robot.bodies):
        if body.anchored:
            if not np.allclose(S[k], ref[k], atol=1e-12):
                raise ModelError(
                    f"`start_pose` moves anchored body {body.name!r}; it must stay put"
                )
            continue
        shift = S[k, :d, d] - ref[k, :d, d]
        for name, value in zip("xyz", shift, strict=False):
            jid = mujoco.mj_name2id(
                model, mujoco.mjtObj.mjOBJ_JOINT, f"{body.name}.slide_{name}"
            )
            data.qpos[model.jnt_qposadr[jid]] = value
        # the turn is applied in the body frame: R_start = R_ref R_turn
        turn = ref[k, :d, :d].T @ S[k, :d, :d]
        if d == 3:
            jid = mujoco.mj_name2id(
                model, mujoco.mjtObj.mjOBJ_JOINT, f"{body.name}.ball"
            )
            quat = np.zeros(4)
            mujoco.mju_mat2Quat(quat, np.ascontiguousarray(turn).ravel())
            adr = model.jnt_qposadr[jid]
            data.qpos[adr : adr + 4] = quat
        else:
            jid = mujoco.mj_name2id(
                model, mujoco.mjtObj.mjOBJ_JOINT, f"{body.name}.hinge"
            )
            data.qpos[model.jnt_qposadr[jid]] = math.atan2(turn[1, 0], turn[0, 0])


def simulate_mujoco(
    robot: Robot,
    pose: Any,
    rest_lengths: ArrayLike,
    *,
    target_pose: Any = None,
    start_pose: Any = None,
    duration: float | None = None,
    stiffness: float | ArrayLike | None = None,
    damping: float | None = None,
    timestep: float | None = None,
    velocity_tol: float = 1e-5,
) -> MujocoResult:
    """Simulate the exported robot from `pose` with damping until it settles.

    Parameters
    ----------
    robot, pose, rest_lengths, stiffness, damping, timestep
        As for :func:`to_mjcf`; `pose` is where the simulation starts.
    target_pose : array-like, optional
        The pose to measure drift against (default `pose`).
    start_pose : array-like, optional
        Start here instead of at `pose` (at rest); the model, its pins and
        supports stay those of `pose`. A start off the target shows whether
        the robot returns to it.
    duration : float, optional
        Longest simulated time in s (default 30). The simulation stops
        earlier once it has settled, so this never hangs.
    velocity_tol : float, optional
        Settled when every joint velocity (m/s, rad/s) stays below this
        over 0.1 s of simulated time.

    Returns
    -------
    MujocoResult

    Raises
    ------
    MujocoNotInstalled
        A :class:`ModelError` and :class:`ImportError`, when MuJoCo is
        missing (the message says ``pip install "tiso[mujoco]"``).
    ModelError
        For a malformed argument.
    """
    target = robot.check_poses(
        pose if target_pose is None else target_pose, "target_pose"
    )
    limit = _check_positive(duration, "duration", "s")
    limit = 30.0 if limit is None else limit
    vtol = _check_positive(velocity_tol, "velocity_tol", "m/s and rad/s")
    assert vtol is not None
    xml, dt = _build_mjcf(robot, pose, rest_lengths, stiffness, damping, timestep)
    mujoco = import_mujoco()
    try:
        model = mujoco.MjModel.from_xml_string(xml)
    except ValueError as err:  # a model MuJoCo refuses is a bug here, or a bad input
        raise ModelError(f"MuJoCo refused the exported model: {err}") from err
    data = mujoco.MjData(model)
    if start_pose is not None:
        _set_start(mujoco, model, data, robot, robot.check_poses(pose), start_pose)
    mujoco.mj_forward(model, data)
    body_ids = [
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, b.name) for b in robot.bodies
    ]
    loads = np.asarray(robot.load_vectors, dtype=float)
    has_loads = bool(np.any(loads))
    d = robot.dimension
    node_body = robot.body_of_node
    local = [_embed(b.local_coordinates) for b in robot.bodies]
    first = [_first_node(robot, k) for k in range(robot.num_bodies)]

    def apply_loads() -> None:
        data.xfrc_applied[:] = 0.0
        for node in np.flatnonzero(np.any(loads != 0, axis=1)):
            k = int(node_body[node])
            bid = body_ids[k]
            R = data.xmat[bid].reshape(3, 3)
            p = data.xpos[bid] + R @ local[k][node - first[k]]
            F = _embed(loads[node][None])[0]
            data.xfrc_applied[bid, :3] += F
            data.xfrc_applied[bid, 3:] += np.cross(p - data.xipos[bid], F)

    chunk = max(1, int(round(0.01 / dt)))
    window = max(1, int(round(0.1 / (chunk * dt))))
    quiet = 0
    settled = False
    finite = True
    while data.time < limit:
        if has_loads:
            apply_loads()
            mujoco.mj_step(model, data, nstep=min(chunk, 10))
        else:
            mujoco.mj_step(model, data, nstep=chunk)
        if not np.all(np.isfinite(data.qpos)):
            finite = False
            break
        if model.nv == 0 or float(np.abs(data.qvel).max()) < vtol:
            quiet += 1
            if quiet >= window:
                settled = True
                break
        else:
            quiet = 0

    nb = robot.num_bodies
    final = np.empty((nb, d + 1, d + 1))
    for k in range(nb):
        bid = body_ids[k]
        final[k] = np.eye(d + 1)
        final[k, :d, :d] = data.xmat[bid].reshape(3, 3)[:d, :d]
        final[k, :d, d] = data.xpos[bid][:d]
    poses = np.array([pose_from_transform(Tk) for Tk in final])
    slide = np.zeros(2)
    measured = final
    if robot.frictionless and robot.pinned_nodes.size:
        measured, slide = _remove_support_motion(robot, final, target)
    measured = _remove_spin(robot, measured, target)
    t_err = np.linalg.norm(measured[:, :d, d] - target[:, :d, d], axis=1)
    # angle between the rotations, well conditioned near zero
    chord = np.linalg.norm(measured[:, :d, :d] - target[:, :d, :d], axis=(1, 2))
    r_err = 2 * np.arcsin(np.minimum(chord / (2 * math.sqrt(2)), 1.0))
    u = np.asarray(model.tendon_lengthspring[:, 1], dtype=float)
    slack = tuple(
        robot.cable_names[i]
        for i in range(robot.num_cables)
        if float(data.ten_length[i]) < u[i]
    )
    if not finite:
        state = f"diverged (not finite) after {data.time:.3g} s"
    elif settled:
        state = f"settled after {data.time:.3g} s"
    else:
        state = f"not settled within {limit:.3g} s"
    worst = int(np.argmax(t_err)) if nb else 0
    worst_r = int(np.argmax(r_err)) if nb else 0
    message = (
        f"{state}: largest drift {t_err.max(initial=0.0) * 1e3:.3g} mm"
        f" ({robot.bodies[worst].name!r}), {np.rad2deg(r_err.max(initial=0.0)):.3g} deg"
        f" ({robot.bodies[worst_r].name!r})"
        + (
            f"; slack cables: {', '.join(slack[:8])}{' ...' if len(slack) > 8 else ''}"
            if slack
            else "; every cable taut"
        )
    )
    if robot.frictionless and robot.pinned_nodes.size:
        message += (
            f"; measured after removing a rigid slide of {slide[0] * 1e3:.3g} mm"
            + (f" and a turn of {np.rad2deg(slide[1]):.3g} deg" if d == 3 else "")
            + " on the frictionless supports"
        )
    return MujocoResult(
        pose=poses,
        translation_error=t_err,
        rotation_error=r_err,
        slack_cables=slack,
        settled=settled,
        simulated_time=float(data.time),
        message=message,
        support_motion=slide,
    )


def _remove_spin(robot: Robot, final: FloatArray, target: FloatArray) -> FloatArray:
    """Undo the turn of a one-node body about its node and of a bar about its line.

    Such a turn moves none of the body's nodes, so no cable resists it and
    the body has no orientation to hold there; it is removed before the
    errors are measured (a 3D body with collinear nodes keeps the rest of its
    rotation).
    """
    d = robot.dimension
    out = final.copy()
    for k, body in enumerate(robot.bodies):
        a = body.local_coordinates
        c = a.mean(axis=0)
        _, sv, Vt = np.linalg.svd(a - c)
        size = float(np.abs(a - c).max(initial=0.0))
        point = a.shape[0] == 1 or sv[0] <= 1e-9 * max(size, 1e-300)
        line = d == 3 and not point and (sv.size < 2 or sv[1] <= 1e-9 * sv[0])
        if not (point or line):
            continue
        Rf, Rt = final[k, :d, :d], target[k, :d, :d]
        if point:
            R = Rt
        else:
            # swing-twist: keep the swing of Rt^T Rf, drop its twist about the line
            axis = Vt[0]
            Q = Rt.T @ Rf
            w = math.sqrt(max(0.0, 1.0 + float(np.trace(Q)))) / 2
            v = (
                np.array([Q[2, 1] - Q[1, 2], Q[0, 2] - Q[2, 0], Q[1, 0] - Q[0, 1]])
                / (4 * w)
                if w > 1e-9
                else np.zeros(3)
            )
            p = float(v @ axis)
            n = math.hypot(w, p)
            twist = 2 * math.atan2(p, w) if n > 1e-12 else 0.0
            W = np.array(
                [[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]]
            )
            Tw = np.eye(3) + math.sin(twist) * W + (1 - math.cos(twist)) * W @ W
            R = Rf @ Tw.T
        out[k, :d, :d] = R
        out[k, :d, d] = final[k, :d, d] + Rf @ c - R @ c
    return out


def _remove_support_motion(
    robot: Robot, final: FloatArray, target: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Undo the rigid motion that frictionless supports leave free.

    Nothing holds a robot on frictionless supports in place along its
    support planes: it may slide there, and in 3D turn about the vertical,
    without any force. This is the least-squares rigid motion of that kind
    taking the final nodes to the target nodes (all nodes, equal weights).

    Returns the final transforms with it applied, and (distance in m, turn
    in rad) of the motion removed.
    """
    d = robot.dimension
    g = np.asarray(robot.gravity_vector, dtype=float)
    up = -g / np.linalg.norm(g)
    X1 = robot._coordinates_from_transforms(final)
    X0 = robot._coordinates_from_transforms(target)
    c0, c1 = X0.mean(axis=0), X1.mean(axis=0)
    A = (X1 - c1) - np.outer((X1 - c1) @ up, up)
    B = (X0 - c0) - np.outer((X0 - c0) @ up, up)
    G = np.eye(d + 1)
    angle = 0.0
    if d == 3:
        # turn about `up` taking A onto B: R = I + sin W + (1 - cos) W^2
        W = np.array([[0, -up[2], up[1]], [up[2], 0, -up[0]], [-up[1], up[0], 0]])
        sin = float(np.sum(B * (A @ W.T)))
        cos = float(np.sum(B * A))
        angle = math.atan2(sin, cos)
        G[:3, :3] = np.eye(3) + math.sin(angle) * W + (1 - math.cos(angle)) * W @ W
    shift = (c0 - c1) - ((c0 - c1) @ up) * up
    G[:d, d] = shift + c1 - G[:d, :d] @ c1
    moved = np.einsum("ij,kjl->kil", G, final)
    # the distance the robot slid, at its centre
    return moved, np.array([float(np.linalg.norm(shift)), abs(angle)])
