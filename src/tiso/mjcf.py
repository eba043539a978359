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
from .exceptions import ModelError, listed
from .forward import check_rest_lengths, check_stiffness
from .model import Robot, as_floats
from .rotations import poses_from_transforms

__all__ = [
    "MujocoPlayback",
    "MujocoResult",
    "play_mujoco",
    "simulate_mujoco",
    "to_mjcf",
    "write_mjcf",
]

#: Principal moments of inertia are raised to this fraction of M L^2.
INERTIA_FLOOR = 1e-2
#: Impedance of the pin constraints and contacts (1 would be rigid).
PIN_IMPEDANCE = 0.9999
#: Default damping ratio of each body's own motion: light, since the slow
#: collective modes of a chain get much more.
DAMPING_RATIO = 0.1
#: Where the velocities do not settle, the simulated seconds at the end
#: over which the nodes' motion is measured (:attr:`MujocoResult.motion`),
#: and the ones before (:attr:`MujocoResult.motion_before`).
REST_WINDOW = 1.0
#: A robot whose nodes moved by at most this share of the translation
#: tolerance over the last :data:`REST_WINDOW`, and not more than
#: :data:`NOT_GROWING` times as far as over the one before, is at rest,
#: settled or not: a plate held by 8 cables in a cube frame (its export
#: from a results folder), let go 0.5 mm and 0.2 deg off, was still moving
#: after 30 s (its nodes' paths spanned 0.034 mm over its last second and
#: 0.039 mm over the one before), 0.0013 mm from its pose, and settled
#: after 55 s: a slow mode, well within a 1 mm tolerance.
AT_REST = 0.1
#: The most the last window's motion may be of the one before's: a motion
#: that grows (a slow instability) is not at rest.
NOT_GROWING = 1.1
#: Samples at least in each window for the motion to be measured (one per
#: 10 ms of simulated time, or per step where a step is longer).
REST_SAMPLES = 10
#: The pull an actuated cable without a `max_tension` may exert, in N (a
#: position actuator needs a force range to be pull-only).
PULL_LIMIT = 1e9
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
    motion : float
        Where it did not settle: how far any node moved over the last
        :data:`REST_WINDOW` s simulated (the largest extent of a node's
        path, m: a motion dying out slowly, or chattering where a cable is
        just taut); NaN where it settled, diverged, ran for less than two
        windows or took fewer than :data:`REST_SAMPLES` steps in one.
    motion_before : float
        The same over the :data:`REST_WINDOW` s before those (NaN
        likewise).
    """

    pose: FloatArray
    translation_error: FloatArray
    rotation_error: FloatArray
    slack_cables: tuple[str, ...]
    settled: bool
    simulated_time: float
    message: str
    support_motion: FloatArray = field(default_factory=lambda: np.zeros(2))
    motion: float = math.nan
    motion_before: float = math.nan

    def __repr__(self) -> str:
        return (
            f"MujocoResult(held={self.held()}, settled={self.settled},"
            f" max translation error {1e3 * float(self.translation_error.max(initial=0.0)):.3g} mm,"
            f" max rotation error {math.degrees(float(self.rotation_error.max(initial=0.0))):.3g} deg,"
            f" slack {list(self.slack_cables)}, {self.message!r})"
        )

    def at_rest(self, translation_tol: float = 1e-3) -> bool:
        """Whether the robot came to rest, at what the tolerance can tell.

        Parameters
        ----------
        translation_tol : float, optional
            In m (default 1 mm).

        Returns
        -------
        bool
            It settled, or it still moves, well within the tolerance and
            not more and more: its nodes moved by at most :data:`AT_REST`
            of `translation_tol` over the last :data:`REST_WINDOW` s, and
            not more than :data:`NOT_GROWING` times as far as over the
            window before.
        """
        small = self.motion <= AT_REST * translation_tol
        growing = not self.motion <= NOT_GROWING * self.motion_before  # (or NaN)
        return bool(self.settled or (small and not growing))

    def held(
        self,
        translation_tol: float = 1e-3,
        rotation_tol: float = float(np.deg2rad(0.1)),
    ) -> bool:
        """Whether the robot came to rest (:meth:`at_rest`) with every body
        within the tolerances.

        Parameters
        ----------
        translation_tol : float, optional
            In m (default 1 mm).
        rotation_tol : float, optional
            In rad (default 0.1 degree).
        """
        return bool(
            self.at_rest(translation_tol)
            and float(self.translation_error.max(initial=0.0)) <= translation_tol
            and float(self.rotation_error.max(initial=0.0)) <= rotation_tol
        )


@dataclass(frozen=True, eq=False)
class MujocoPlayback:
    """How the actuated robot followed a trajectory played open loop in MuJoCo.

    Attributes
    ----------
    results : tuple of MujocoResult
        One per pose: where the robot came to rest after the set-points
        (and supports) moved to that pose's, against that pose.
    simulated_time : float
        Simulated seconds, in all.
    message : str
        One line: poses held, the largest tracking error and where.
    """

    results: tuple[MujocoResult, ...]
    simulated_time: float
    message: str

    @property
    def translation_error(self) -> FloatArray:
        """Per pose and body, in m, shape (T, num_bodies)."""
        return np.array([r.translation_error for r in self.results])

    @property
    def rotation_error(self) -> FloatArray:
        """Per pose and body, in rad, shape (T, num_bodies)."""
        return np.array([r.rotation_error for r in self.results])

    def __repr__(self) -> str:
        T = len(self.results)
        held = sum(1 for r in self.results if r.held())
        return (
            f"MujocoPlayback({T} pose{'s' if T != 1 else ''}, {held} held,"
            f" {self.simulated_time:.3g} s simulated, {self.message!r})"
        )

    def held(
        self,
        translation_tol: float = 1e-3,
        rotation_tol: float = float(np.deg2rad(0.1)),
    ) -> bool:
        """Whether every pose was held (see :meth:`MujocoResult.held`)."""
        return all(r.held(translation_tol, rotation_tol) for r in self.results)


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
    actuated: bool = False,
    motion: tuple[Any, ArrayLike] | None = None,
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
    actuated : bool
        Drive every cable by its rest length: the tendon has no spring of
        its own, and a position actuator on it (named as the cable) with
        gain kp = kappa pulls with kappa (l - ctrl), its force range
        ``-F 0`` so that it only pulls (F the cable's `max_tension`, else
        :data:`PULL_LIMIT`). The set-point ``ctrl`` is the rest length; the
        keyframe ``pose`` (or ``pose0`` ...) holds `rest_lengths` as ctrl.
    motion : (poses, rest_lengths), optional
        A solved trajectory, poses of shape (T, num_bodies, 3|6) and rest
        lengths of shape (T, s): written as keyframes ``pose0`` ...
        ``pose{T-1}``, each the pose as ``qpos`` and, actuated, its rest
        lengths as ``ctrl`` (the control sequence). The model itself is
        built at `pose`.

    Returns
    -------
    str
        The XML text, for ``mujoco.MjModel.from_xml_string``.

    Raises
    ------
    ModelError
        For a malformed pose or argument.
    """
    return _build_mjcf(
        robot, pose, rest_lengths, stiffness, damping, timestep, actuated, motion
    )[0]


def _build_mjcf(
    robot: Robot,
    pose: Any,
    rest_lengths: Any,
    stiffness: Any,
    damping: Any,
    timestep: Any,
    actuated: bool = False,
    motion: Any = None,
) -> tuple[str, float]:
    if not isinstance(robot, Robot):
        raise ModelError(f"`robot` must be a tiso.Robot, got {type(robot).__name__}")
    T = robot.check_poses(pose)
    X = robot._coordinates_from_transforms(T)
    robot.check_cable_lengths(X)
    u = check_rest_lengths(robot, rest_lengths, positive=True)
    kappa = check_stiffness(robot, stiffness, needs="the MuJoCo model")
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
            own = body.local_coordinates[p - int(robot.node_starts[k])]
            local = _embed(own[None])[0]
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
        spring = (
            {}
            if actuated
            else {"stiffness": _fmt(kappa[i]), "springlength": f"0 {_fmt(u[i])}"}
        )
        sp = ET.SubElement(tendon, "spatial", {"name": cable.name, **spring})
        ET.SubElement(sp, "site", site=robot.node_names[j])
        ET.SubElement(sp, "site", site=robot.node_names[k])
    if actuated:
        actuator = ET.SubElement(root, "actuator")
        for i, cable in enumerate(robot.cables):
            pull = cable.max_tension if cable.max_tension is not None else PULL_LIMIT
            ET.SubElement(
                actuator,
                "position",
                name=cable.name,
                tendon=cable.name,
                kp=_fmt(kappa[i]),
                forcerange=f"{_fmt(-pull)} 0",
            )
    if actuated or motion is not None:
        keyframe = ET.SubElement(root, "keyframe")
        if motion is None:
            ET.SubElement(
                keyframe,
                "key",
                name="pose",
                qpos=_fmt(_qpos(robot, T, T)),
                ctrl=_fmt(u),
            )
        else:
            poses, rests = _check_motion(robot, motion)
            for index, (Tt, ut) in enumerate(zip(poses, rests, strict=True)):
                try:
                    qpos = _qpos(robot, T, Tt)
                except ModelError as err:
                    raise ModelError(f"`motion` pose {index}: {err}") from None
                key = ET.SubElement(
                    keyframe, "key", name=f"pose{index}", qpos=_fmt(qpos)
                )
                if actuated:
                    key.set("ctrl", _fmt(ut))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n", dt


def _quat(R: FloatArray) -> FloatArray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    t = float(np.trace(R))
    q = np.empty(4)
    if t > 0:
        r = math.sqrt(1 + t)
        q[0] = r / 2
        q[1:] = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (
            2 * r
        )
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        r = math.sqrt(max(1 + R[i, i] - R[j, j] - R[k, k], 0.0))
        q[1 + i] = r / 2
        q[0] = (R[k, j] - R[j, k]) / (2 * r)
        q[1 + j] = (R[j, i] + R[i, j]) / (2 * r)
        q[1 + k] = (R[k, i] + R[i, k]) / (2 * r)
    out: FloatArray = q / np.linalg.norm(q)
    return out


def _qpos(robot: Robot, ref: FloatArray, target: FloatArray) -> FloatArray:
    """The exported model's joint positions (built at transforms `ref`) that
    put every free body at transforms `target`: per body, its slides along
    the world axes, then its ball joint's quaternion (3D) or hinge angle
    (2D), turning in the body frame (R_target = R_ref R_turn)."""
    d = robot.dimension
    out: list[float] = []
    for k, body in enumerate(robot.bodies):
        if body.anchored:
            if not np.allclose(target[k], ref[k], atol=1e-12):
                raise ModelError(
                    f"it moves anchored body {body.name!r} (from the model's pose); it"
                    " must stay put"
                )
            continue
        out += [float(v) for v in target[k, :d, d] - ref[k, :d, d]]
        turn = ref[k, :d, :d].T @ target[k, :d, :d]
        if d == 3:
            out += [float(v) for v in _quat(turn)]
        else:
            out.append(math.atan2(turn[1, 0], turn[0, 0]))
    return np.array(out)


def _check_motion(robot: Robot, motion: Any) -> tuple[FloatArray, FloatArray]:
    """A motion (poses, rest lengths) as transforms (T, nb, d+1, d+1) and
    finite, positive rest lengths (T, s)."""
    if not isinstance(motion, tuple | list) or len(motion) != 2:
        raise ModelError("`motion` must be a pair (poses, rest_lengths)")
    poses, rests = motion
    try:
        u = as_floats(rests, "`motion` rest lengths")
    except (TypeError, ValueError) as err:
        raise ModelError(f"`motion` rest lengths must be numbers: {err}") from None
    s = robot.num_cables
    if u.ndim != 2 or u.shape[1] != s:
        raise ModelError(
            f"`motion` rest lengths must have shape (T, {s}) (one row per pose), got {u.shape}"
        )
    bad = np.flatnonzero(~(np.isfinite(u) & (u > 0)).all(axis=1))
    if bad.size:
        raise ModelError(
            f"`motion` rest lengths of pose {int(bad[0])} are not all finite and > 0"
            " (a pose that was not solved?)"
        )
    if len(poses) != u.shape[0]:
        raise ModelError(
            f"`motion` has {len(poses)} poses and {u.shape[0]} rows of rest lengths"
        )
    T = np.array(
        [robot.check_poses(p, f"motion pose {t}") for t, p in enumerate(poses)]
    )
    return T, u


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
    _check_mjcf_path(path)
    return write_mjcf_text(to_mjcf(robot, pose, rest_lengths, **kw), path)


def _check_mjcf_path(path: str | os.PathLike[str]) -> Path:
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
    return out


def write_mjcf_text(text: str, path: str | os.PathLike[str]) -> Path:
    """Write MJCF text (from :func:`to_mjcf`) to `path`, atomically."""
    out = _check_mjcf_path(path)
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


def _set_start(data: Any, robot: Robot, ref: FloatArray, start: Any) -> None:
    """Joint positions that put every free body at its start pose."""
    S = robot.check_poses(start, "start_pose")
    try:
        data.qpos[:] = _qpos(robot, ref, S)
    except ModelError as err:
        raise ModelError(f"`start_pose`: {err}") from None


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
    actuated: bool = False,
    trajectory: bool = False,
) -> MujocoResult | MujocoPlayback:
    """Simulate the exported robot from `pose` with damping until it settles.

    With ``trajectory=True``, `pose` is a trajectory (T, num_bodies, 3|6)
    and `rest_lengths` its rest lengths (T, s): the motion is played open
    loop on the actuated model, as :func:`play_mujoco` plays it (which
    this then is), and a :class:`MujocoPlayback` comes back.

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
    actuated : bool, optional
        Simulate the actuated model (``to_mjcf(..., actuated=True)``), in
        which a cable's pull is capped at its `max_tension` (a force
        range), instead of cables that pull without limit.
    trajectory : bool, optional
        Play a trajectory (see above); `target_pose`, `start_pose` and
        `duration` are for one pose and are refused then.

    Returns
    -------
    MujocoResult, or MujocoPlayback with ``trajectory=True``

    Raises
    ------
    MujocoNotInstalled
        A :class:`ModelError` and :class:`ImportError`, when MuJoCo is
        missing (the message says ``pip install "tiso[mujoco]"``).
    ModelError
        For a malformed argument.
    """
    if trajectory:
        given = [
            n
            for n, v in (
                ("target_pose", target_pose),
                ("start_pose", start_pose),
                ("duration", duration),
            )
            if v is not None
        ]
        if given:
            raise ModelError(
                f"{', '.join(given)}: for one pose, not with trajectory=True"
            )
        return play_mujoco(
            robot,
            pose,
            rest_lengths,
            stiffness=stiffness,
            damping=damping,
            timestep=timestep,
            velocity_tol=velocity_tol,
        )
    target = robot.check_poses(
        pose if target_pose is None else target_pose, "target_pose"
    )
    limit = _check_positive(duration, "duration", "s")
    limit = 30.0 if limit is None else limit
    vtol = _check_positive(velocity_tol, "velocity_tol", "m/s and rad/s")
    assert vtol is not None
    sim = _Sim(robot, pose, rest_lengths, stiffness, damping, timestep, bool(actuated))
    if start_pose is not None:
        _set_start(sim.data, robot, robot.check_poses(pose), start_pose)
    sim.forward()
    settled, finite, motions = sim.settle(limit, vtol)
    return sim.measure(target, settled, finite, limit, sim.rest_lengths, motions)


def play_mujoco(
    robot: Robot,
    poses: Any,
    rest_lengths: ArrayLike,
    *,
    stiffness: float | ArrayLike | None = None,
    damping: float | None = None,
    timestep: float | None = None,
    ramp: float = 0.5,
    hold: float = 10.0,
    velocity_tol: float = 1e-5,
) -> MujocoPlayback:
    """Play a solved trajectory open loop on the actuated model, quasi-statically.

    The robot is exported at the first pose with every cable driven by a
    pull-only position actuator (``to_mjcf(..., actuated=True)``) and
    settled there. Then, pose by pose, the set-points (the rest lengths)
    and the supports (pinned nodes: the connect anchors, the frictionless
    support planes) move linearly to the next pose's over `ramp` seconds,
    and the robot is left to settle (at most `hold` s) before its tracking
    error against that pose is measured, as :func:`simulate_mujoco`
    measures drift. No feedback: what it shows is whether tiso's inputs
    alone carry the robot through the motion.

    Parameters
    ----------
    robot : Robot
    poses : array-like, shape (T, num_bodies, 3|6)
        The trajectory, m and rad.
    rest_lengths : array-like, shape (T, s)
        Its rest lengths in m (finite and > 0: every pose solved), e.g.
        ``solve_trajectory(...).rest_lengths``.
    stiffness, damping, timestep
        As for :func:`to_mjcf`.
    ramp : float
        Seconds over which the inputs move from one pose's to the next's.
    hold : float
        Longest seconds to settle at each pose.
    velocity_tol : float
        As for :func:`simulate_mujoco`.

    Returns
    -------
    MujocoPlayback
    """
    T, u = _check_motion(robot, (poses, rest_lengths))
    for t in range(1, len(T)):
        try:
            _qpos(robot, T[0], T[t])
        except ModelError as err:
            raise ModelError(f"`poses` [{t}]: {err}") from None
    ramp_s = _check_positive(ramp, "ramp", "s")
    hold_s = _check_positive(hold, "hold", "s")
    vtol = _check_positive(velocity_tol, "velocity_tol", "m/s and rad/s")
    assert ramp_s is not None and hold_s is not None and vtol is not None
    sim = _Sim(robot, T[0], u[0], stiffness, damping, timestep, True)
    model, data = sim.model, sim.data
    mujoco = sim.mj
    pins = [int(p) for p in robot.pinned_nodes]
    if robot.frictionless:
        handles = [
            mujoco.mj_name2id(
                model, mujoco.mjtObj.mjOBJ_GEOM, f"{robot.node_names[p]}.ground"
            )
            for p in pins
        ]
        offset = np.array([model.geom_pos[h] for h in handles]) - np.array(
            [_embed(robot._coordinates_from_transforms(T[0])[p][None])[0] for p in pins]
        )
    else:
        handles = [
            mujoco.mj_name2id(
                model, mujoco.mjtObj.mjOBJ_EQUALITY, f"{robot.node_names[p]}.pin"
            )
            for p in pins
        ]

    def supports(Tt: FloatArray) -> None:
        if not pins:
            return
        X = _embed(robot._coordinates_from_transforms(Tt)[pins])
        for q, h in enumerate(handles):
            if robot.frictionless:
                model.geom_pos[h] = X[q] + offset[q]
            else:
                model.eq_data[h, 3:6] = X[q]

    sim.forward()
    settled, finite, motions = sim.settle(hold_s, vtol)
    results = [sim.measure(T[0], settled, finite, hold_s, u[0], motions)]
    chunk = max(1, int(round(0.01 / sim.dt)))
    steps = max(1, int(round(ramp_s / (chunk * sim.dt))))
    for t in range(1, len(T)):
        if not finite:
            break
        for k in range(1, steps + 1):
            a = k / steps
            data.ctrl[:] = (1 - a) * u[t - 1] + a * u[t]
            if pins:  # the supports move with the feet (interpolated transforms)
                supports(T[t - 1] + a * (T[t] - T[t - 1]))
            finite = sim.step(chunk)
            if not finite:
                break
        settled, finite, motions = (
            sim.settle(hold_s, vtol) if finite else (False, False, (math.nan, math.nan))
        )
        results.append(sim.measure(T[t], settled, finite, hold_s, u[t], motions))
    held = sum(r.held() for r in results)
    errors = np.array([r.translation_error.max(initial=0.0) for r in results])
    worst = int(np.argmax(errors))
    message = (
        f"{held} of {len(T)} poses held; largest tracking error"
        f" {errors[worst] * 1e3:.3g} mm (pose {worst}: {results[worst].message})"
    )
    if len(results) < len(T):
        message += f"; diverged at pose {len(results) - 1}, not played further"
    return MujocoPlayback(tuple(results), float(data.time), message)


def body_transforms(data: Any, body_ids: Any, d: int) -> FloatArray:
    """The world transforms of MuJoCo bodies (an MjData after kinematics),
    shape (len(body_ids), d + 1, d + 1); in 2D, those in the x-y plane."""
    out = np.empty((len(body_ids), d + 1, d + 1))
    for k, bid in enumerate(body_ids):
        out[k] = np.eye(d + 1)
        out[k, :d, :d] = np.asarray(data.xmat[bid]).reshape(3, 3)[:d, :d]
        out[k, :d, d] = np.asarray(data.xpos[bid])[:d]
    return out


class _Sim:
    """An exported model in MuJoCo, with what settling and measuring need."""

    def __init__(
        self,
        robot: Robot,
        pose: Any,
        rest_lengths: Any,
        stiffness: Any,
        damping: Any,
        timestep: Any,
        actuated: bool,
    ) -> None:
        xml, self.dt = _build_mjcf(
            robot, pose, rest_lengths, stiffness, damping, timestep, actuated
        )
        mujoco = self.mj = import_mujoco()
        try:
            self.model = mujoco.MjModel.from_xml_string(xml)
        except (
            ValueError
        ) as err:  # a model MuJoCo refuses is a bug here, or a bad input
            raise ModelError(f"MuJoCo refused the exported model: {err}") from err
        self.data = mujoco.MjData(self.model)
        self.robot = robot
        self.rest_lengths = np.asarray(
            self.model.tendon_lengthspring[:, 1], dtype=float
        )
        if actuated:
            self.rest_lengths = check_rest_lengths(robot, rest_lengths, positive=True)
            self.data.ctrl[:] = self.rest_lengths
        self.body_ids = [
            mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, b.name)
            for b in robot.bodies
        ]
        self.loads = np.asarray(robot.load_vectors, dtype=float)
        self.local = [_embed(b.local_coordinates) for b in robot.bodies]
        self.first = robot.node_starts[:-1].tolist()

    def forward(self) -> None:
        self.mj.mj_forward(self.model, self.data)

    def apply_loads(self) -> None:
        data, robot = self.data, self.robot
        data.xfrc_applied[:] = 0.0
        for node in np.flatnonzero(np.any(self.loads != 0, axis=1)):
            k = int(robot.body_of_node[node])
            bid = self.body_ids[k]
            R = data.xmat[bid].reshape(3, 3)
            p = data.xpos[bid] + R @ self.local[k][node - self.first[k]]
            F = _embed(self.loads[node][None])[0]
            data.xfrc_applied[bid, :3] += F
            data.xfrc_applied[bid, 3:] += np.cross(p - data.xipos[bid], F)

    def step(self, n: int) -> bool:
        """n steps (the loads applied every 10 steps); whether all is finite."""
        mujoco, model, data = self.mj, self.model, self.data
        if np.any(self.loads):
            while n > 0:
                self.apply_loads()
                mujoco.mj_step(model, data, nstep=min(n, 10))
                n -= 10
        else:
            mujoco.mj_step(model, data, nstep=n)
        return bool(np.all(np.isfinite(data.qpos)))

    def settle(
        self, limit: float, vtol: float
    ) -> tuple[bool, bool, tuple[float, float]]:
        """Step until every joint velocity stays below `vtol` for 0.1 s, or
        for `limit` s more; (settled, finite, motions): where it did not
        settle in a run of two :data:`REST_WINDOW` s or more, how far any
        node moved over the last window and over the one before
        (:func:`_moved`, m; NaN else, and where a window has fewer than
        :data:`REST_SAMPLES` samples)."""
        data, dt = self.data, self.dt
        chunk = max(1, int(round(0.01 / dt)))
        window = max(1, int(round(0.1 / (chunk * dt))))
        quiet = 0
        end = data.time + limit
        measured = limit >= 2 * REST_WINDOW  # (a shorter run is not: no samples)
        none = (math.nan, math.nan)
        seen: tuple[list[FloatArray], list[FloatArray]] = ([], [])  # (the windows)
        while data.time < end:
            if not self.step(chunk):
                return False, False, none
            if self.model.nv == 0 or float(np.abs(data.qvel).max()) < vtol:
                quiet += 1
                if quiet >= window:
                    return True, True, none
            else:
                quiet = 0
            if measured and data.time >= end - 2 * REST_WINDOW:
                last = data.time >= end - REST_WINDOW
                X = self.robot._coordinates_from_transforms(self.transforms())
                seen[last].append(X)
        if not measured:  # (the loop ran the whole `limit`: both windows)
            return False, True, none
        if min(len(w) for w in seen) < REST_SAMPLES:  # (a time step too long)
            return False, True, none
        before, last = (np.array(w) for w in seen)
        return False, True, (_moved(last), _moved(before))

    def transforms(self) -> FloatArray:
        return body_transforms(self.data, self.body_ids, self.robot.dimension)

    def measure(
        self,
        target: FloatArray,
        settled: bool,
        finite: bool,
        limit: float,
        rest_lengths: FloatArray,
        motions: tuple[float, float] = (math.nan, math.nan),
    ) -> MujocoResult:
        """Where the bodies are, against `target` (transforms)."""
        robot, data = self.robot, self.data
        d, nb = robot.dimension, robot.num_bodies
        final = self.transforms()
        poses = poses_from_transforms(final)
        slide = np.zeros(2)
        measured = final
        if robot.frictionless and robot.pinned_nodes.size:
            measured, slide = _remove_support_motion(robot, final, target)
        measured = _remove_spin(robot, measured, target)
        t_err = np.linalg.norm(measured[:, :d, d] - target[:, :d, d], axis=1)
        # angle between the rotations, well conditioned near zero
        chord = np.linalg.norm(measured[:, :d, :d] - target[:, :d, :d], axis=(1, 2))
        r_err = 2 * np.arcsin(np.minimum(chord / (2 * math.sqrt(2)), 1.0))
        slack = tuple(
            robot.cable_names[i]
            for i in range(robot.num_cables)
            if float(data.ten_length[i]) < rest_lengths[i]
        )
        if not finite:
            state = f"diverged (not finite) after {data.time:.3g} s"
        elif settled:
            state = f"settled after {data.time:.3g} s"
        else:
            moved = (
                f" (the nodes still moving, by up to {motions[0] * 1e3:.2g} mm over the"
                f" last {REST_WINDOW:g} s and {motions[1] * 1e3:.2g} mm over the"
                f" {REST_WINDOW:g} s before)"
                if np.isfinite(motions[0])
                else ""
            )
            state = f"not settled within {limit:.3g} s{moved}"
        # (among the moving bodies: where nothing moved, not an anchored one)
        moving = np.asarray(robot.free_bodies, dtype=np.int64)
        if not moving.size:
            moving = np.arange(nb)
        worst = int(moving[np.argmax(t_err[moving])]) if nb else 0
        worst_r = int(moving[np.argmax(r_err[moving])]) if nb else 0
        t_worst = float(t_err[worst]) if nb else 0.0
        r_worst = float(r_err[worst_r]) if nb else 0.0
        message = (
            f"{state}: largest drift {t_worst * 1e3:.3g} mm"
            f" ({robot.bodies[worst].name!r}), {np.rad2deg(r_worst):.3g} deg"
            f" ({robot.bodies[worst_r].name!r})"
            + (f"; slack cables: {listed(slack, 8)}" if slack else "; every cable taut")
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
            motion=motions[0],
            motion_before=motions[1],
        )


def _moved(X: FloatArray) -> float:
    """How far any node moved over a window of samples (samples, n, d): the
    largest extent of a node's path (the diagonal of the box it stayed
    in), in m. Unlike the distance from where the window ends, it does not
    depend on an oscillation's phase there (that swung between one and
    two amplitudes from one window to the next)."""
    return float(
        np.linalg.norm(X.max(axis=0) - X.min(axis=0), axis=-1).max(initial=0.0)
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
