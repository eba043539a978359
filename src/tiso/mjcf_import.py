r"""Read a MuJoCo (MJCF) model into a tiso robot.

MuJoCo compiles the file (``mujoco.MjModel.from_xml_path``); tiso reads the
compiled model, so every default, ``childclass`` and ``include`` is resolved
as MuJoCo resolves it, and MuJoCo's own errors (a missing site, a tendon with
one site, a moving body with no mass) come back naming the element.

The mapping, element by element (``docs/mujoco.md`` has the full table):

* A body with a free joint (or, as tiso's own exports write it, three slides
  and a ball joint; in a planar model two slides and a hinge about z) is a
  tiso body, together with every body welded to it (no joint between them).
  Its frame is the MuJoCo body's frame; its sites are its nodes, in that
  frame; its mass is the compiled mass of the welded bodies (explicit
  ``<inertial>`` or from the geoms), as one point mass at their centre of
  mass (statically the same load); capsules and cylinders whose ends lie on
  two of its sites are its bars, for drawing.
* Sites of the world body, and of bodies welded to it, are the nodes of one
  anchored body, ``ground``.
* A spatial tendon through exactly two sites is a cable: its ``stiffness``,
  its rest length (the upper end of ``springlength``, MuJoCo's dead band) and
  its limits: the force range of the tendon (``actuatorfrcrange``) or of a
  pull-only actuator on it is the cable's ``max_tension``; a length range is
  kept, and :func:`tiso.audit` reports the poses outside it. A position actuator on a tendon
  without stiffness is that cable's spring (gain kp, set-point the rest
  length), as ``tiso export-mujoco --actuated`` writes it.
* A ``connect`` equality from a body to the world pins that point (with
  friction); a frictionless contact pair (``condim="1"``) between a world
  plane and a geom of a body pins that point frictionless, as tiso's exports
  write them. A custom text ``tiso:equal_reactions`` carries the groups of
  pinned nodes whose reactions are equal.
* Gravity is ``<option gravity>``; the pose is the model's ``qpos0`` or a
  named keyframe.

What tiso cannot represent is refused, every element named in one message:
tendons through more than two sites or around wrapping geoms, fixed
(joint) tendons, joints between bodies other than the free ones, equality
constraints other than the pins above, actuators on anything but a tendon.
With ``skip_unsupported=True`` they are left out, each named in a
:class:`MjcfElementSkipped` warning. A tendon with both ends on one body (or
both on the fixed world) moves nothing and is left out with a warning.

MuJoCo is an optional extra (``pip install "tiso[mujoco]"``).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np
from numpy.typing import ArrayLike

from ._typing import FloatArray, IntArray
from .exceptions import FileError, ModelError, listed
from .mjcf import EQUAL_REACTIONS_TEXT, PULL_LIMIT, body_transforms, import_mujoco
from .model import Body, Cable, Robot
from .robots import Example
from .rotations import poses_from_transforms

__all__ = ["MjcfElementSkipped", "MjcfImport", "from_mjcf", "read_mjcf"]

#: Name of the anchored body that holds the world's sites.
WORLD = "ground"
#: Two points closer than this fraction of the model's size are one point.
SAME_POINT = 1e-9


class MjcfElementSkipped(UserWarning):
    """An MJCF element tiso cannot represent, or that moves nothing, was left out."""


@dataclass(frozen=True, eq=False)
class MjcfImport:
    """A MuJoCo model read as a tiso robot, with what is needed to map MuJoCo
    states onto tiso poses.

    Attributes
    ----------
    example : Example
        The robot, its one pose (``qpos0`` or the keyframe), the solve
        settings (``objective="energy"`` when every cable has a stiffness,
        else ``"2-norm"``) and ``rest_lengths``, the model's own.
    model : mujoco.MjModel
        The compiled model.
    body_ids : ndarray of int, shape (num_bodies,)
        The MuJoCo body whose frame each tiso body is (0 for ``ground``, the world).
    tendon_ids : ndarray of int, shape (s,)
        The MuJoCo tendon of each cable.
    length_ranges : ndarray, shape (s, 2)
        Each cable's tendon length range in m (``-inf, inf`` where the
        tendon is not limited).
    skipped : tuple of str
        The elements left out, one line each.
    source : str or None
        The MJCF file's path or text (None for a compiled model), for
        :meth:`with_actuators`.
    qpos, ctrl : ndarray
        The model's joint positions and controls at the pose read
        (``qpos0`` or the keyframe).
    drives : dict of int to int
        The position actuator (its id) that drives each cable (its index),
        where the model has one.
    key : str or None
        The keyframe read as the pose (None: ``qpos0``).
    """

    example: Example
    model: Any
    body_ids: IntArray
    tendon_ids: IntArray
    length_ranges: FloatArray
    skipped: tuple[str, ...] = field(default=())
    source: Any = None
    qpos: FloatArray = field(default_factory=lambda: np.zeros(0))
    ctrl: FloatArray = field(default_factory=lambda: np.zeros(0))
    drives: dict[int, int] = field(default_factory=dict)
    key: str | None = None

    @property
    def robot(self) -> Robot:
        """The robot."""
        return self.example.robot

    def own_pulls(self) -> FloatArray:
        """What each cable's tendon spring pulls at the model's pose, in N,
        shape (s,): stiffness times the stretch past the dead band's upper
        end (0 for a tendon without a spring, or with only an actuator).
        Actuators only pull, so a drive on top of these springs needs every
        tension at least this: solve with ``min_force_density =
        own_pulls() / lengths`` (as ``tiso export-mujoco MODEL.xml
        --actuated`` does)."""
        return self._own_pulls(self._at_pose())

    def _at_pose(self) -> Any:
        """MjData at the model's pose, its kinematics and tendon lengths done."""
        mujoco = import_mujoco()
        data = mujoco.MjData(self.model)
        data.qpos[:] = self.qpos
        mujoco.mj_fwdPosition(self.model, data)
        return data

    def _own_pulls(self, data: Any) -> FloatArray:
        m = self.model
        out = np.zeros(self.tendon_ids.size)
        for i, t in enumerate(self.tendon_ids):
            k0 = float(m.tendon_stiffness[int(t)])
            stretch = float(data.ten_length[int(t)]) - float(
                m.tendon_lengthspring[int(t), 1]
            )
            out[i] = k0 * max(stretch, 0.0) if k0 > 0 else 0.0
        return out

    def with_actuators(
        self, tensions: ArrayLike, *, include: str | None = None
    ) -> tuple[str, str, list[str]]:
        """An MJCF file that includes the model's own and drives every cable
        to pull `tensions` at the model's pose.

        The model's file is not rewritten: it is included (``<include
        file=...>``), so nothing in it changes, not a digit. A cable whose
        tendon has an actuator whose force a set-point fixes (a position
        actuator, a motor, a ``general`` one without dynamics) keeps it, at
        a new set-point. Every other tendon gets an actuator
        ``tiso_<tendon>``: a pull-only position actuator (kp = the cable's
        stiffness, or the tendon spring's; force range ``-F 0``, F its
        `max_tension`, else :data:`tiso.mjcf.PULL_LIMIT`), or, for a cable
        with no stiffness at all, a pull-only motor. A keyframe (``tiso``,
        or ``tiso_1`` ... where the model has one) holds the model's pose as
        ``qpos`` and, as ``ctrl``, the set-points at which each tendon's
        spring and actuator together pull its tension.

        Parameters
        ----------
        tensions : array-like, shape (s,)
            Cable tensions in N, e.g. ``solve_inverse_statics(...).tensions``;
            each at least what the tendon's own spring pulls there
            (:meth:`own_pulls`: an actuator only adds to it).
        include : str, optional
            The path to write in ``<include file=...>``, relative to the new
            file's folder (MuJoCo resolves it, and the model's asset paths,
            from there); default the model file's absolute path.

        Returns
        -------
        (str, str, list of str)
            The MJCF text, the keyframe's name, and a line for each cable
            that the drive cannot make pull its tension (its spring already
            pulls more; a set-point outside the actuator's ``ctrlrange``).
        """
        mujoco = import_mujoco()
        r = self.robot
        try:
            F = np.asarray(tensions, dtype=float)
        except (TypeError, ValueError) as err:
            raise ModelError(f"`tensions` must be numbers: {err}") from None
        if F.shape != (r.num_cables,) or not (np.isfinite(F) & (F >= 0)).all():
            raise ModelError(
                f"`tensions` must be {r.num_cables} finite numbers >= 0, got shape {F.shape}"
            )
        if not isinstance(self.source, str) or self.source.lstrip().startswith("<"):
            raise ModelError(
                "with_actuators needs the MJCF file the model was read from (it includes"
                " it), not MJCF text or a compiled model"
            )
        m = self.model
        data = self._at_pose()
        O = mujoco.mjtObj
        own = self._own_pulls(data)
        taken = {mujoco.mj_id2name(m, O.mjOBJ_ACTUATOR, a) for a in range(m.nu)}
        ctrl = [float(v) for v in self.ctrl]
        added: list[str] = []
        extra: list[float] = []
        problems: list[str] = []
        for i, cable in enumerate(r.cables):
            t = int(self.tendon_ids[i])
            tname = mujoco.mj_id2name(m, O.mjOBJ_TENDON, t)
            if tname is None:
                raise ModelError(f"the tendon of cable {cable.name!r} needs a name")
            length = float(data.ten_length[t])
            need = float(F[i] - own[i])  # what the actuator must add
            if need < -1e-9 * max(own[i], 1e-300):
                problems.append(
                    f"tendon {tname!r}: its own spring pulls {own[i]:.4g} N at this pose, more"
                    f" than the {F[i]:.4g} N asked for; a pull-only actuator cannot take that"
                    " back (lower its stiffness or lengthen its springlength)"
                )
            need = max(need, 0.0)
            a = self.drives.get(i)
            if (
                a is not None
            ):  # its own actuator: pull = -gear (g ctrl + b0 + b1 gear l)
                gear = float(m.actuator_gear[a, 0])
                g = float(m.actuator_gainprm[a, 0])
                b0, b1 = (float(v) for v in m.actuator_biasprm[a, :2])
                if int(m.actuator_biastype[a]) == mujoco.mjtBias.mjBIAS_NONE:
                    b0 = b1 = 0.0
                value = (-need / gear - b0 - b1 * gear * length) / g
                if m.actuator_ctrllimited[a]:
                    lo, hi = (float(v) for v in m.actuator_ctrlrange[a])
                    if not lo - 1e-12 <= value <= hi + 1e-12:
                        aname = mujoco.mj_id2name(m, O.mjOBJ_ACTUATOR, a) or f"#{a}"
                        problems.append(
                            f"actuator {aname!r} on tendon {tname!r}: its set-point"
                            f" {value:.6g} is outside its ctrlrange [{lo:g}, {hi:g}]"
                        )
                ctrl[a] = value
                continue
            name = _unique(f"tiso_{_clean(tname)}", taken)
            taken.add(name)
            cap = cable.max_tension
            pull_cap = _fmt_num(-(cap if cap is not None else PULL_LIMIT))
            k0 = float(m.tendon_stiffness[t])
            kp = k0 if k0 > 0 else float(r.stiffness[i])
            if np.isfinite(kp) and kp > 0:
                added.append(
                    f"    <position name={quoteattr(name)} tendon={quoteattr(tname)}"
                    f' kp="{_fmt_num(kp)}" forcerange="{pull_cap} 0"/>'
                )
                extra.append(length - need / kp)
            else:  # no stiffness at all: a motor that pulls the tension
                added.append(
                    f"    <motor name={quoteattr(name)} tendon={quoteattr(tname)}"
                    f' ctrlrange="{pull_cap} 0"/>'
                )
                extra.append(-need)
        path = include if include is not None else str(Path(self.source).resolve())
        label = model_name(mujoco, m) or self.example.name or "model"
        lines = [
            f"<mujoco model={quoteattr(label + ' (driven by tiso)')}>",
            f"  <include file={quoteattr(path)}/>",
        ]
        if added:
            lines += ["  <actuator>", *added, "  </actuator>"]
        values = " ".join(_fmt_num(v) for v in [*ctrl, *extra])
        qpos = " ".join(_fmt_num(float(v)) for v in self.qpos)
        keys = {mujoco.mj_id2name(m, O.mjOBJ_KEY, k) for k in range(m.nkey)}
        key = _unique("tiso", keys)
        lines += [
            "  <keyframe>",
            f'    <key name={quoteattr(key)} qpos="{qpos}" ctrl="{values}"/>',
            "  </keyframe>",
            "</mujoco>",
            "",
        ]
        return "\n".join(lines), key, problems

    def poses_from_qpos(self, qpos: ArrayLike, *, name: str = "qpos") -> FloatArray:
        """tiso poses of MuJoCo joint positions.

        Parameters
        ----------
        qpos : array-like, shape (T, nq) or (nq,)
            Rows in MuJoCo's qpos layout (a free joint: position in m, then a
            unit quaternion w, x, y, z).
        name : str
            What to call `qpos` in an error.

        Returns
        -------
        ndarray, shape (T, num_bodies, 3|6)
            In m and rad.
        """
        mujoco = import_mujoco()
        m = self.model
        try:
            arr = np.asarray(qpos, dtype=float)
        except (TypeError, ValueError) as err:
            raise ModelError(f"`{name}` must be numbers, got {qpos!r:.60}") from err
        if arr.ndim == 1:
            arr = arr[None]
        if arr.ndim != 2 or arr.shape[1] != m.nq:
            raise ModelError(
                f"`{name}` must have {m.nq} columns (the model's nq: its qpos layout),"
                f" got shape {arr.shape}"
            )
        if not np.isfinite(arr).all():
            bad = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
            raise ModelError(f"`{name}` row {bad} is not finite: {arr[bad].tolist()}")
        J = mujoco.mjtJoint
        for j in range(m.njnt):  # a quaternion must be one (MuJoCo would use any)
            kind = int(m.jnt_type[j])
            if kind not in (J.mjJNT_FREE, J.mjJNT_BALL):
                continue
            adr = int(m.jnt_qposadr[j]) + (3 if kind == J.mjJNT_FREE else 0)
            norms = np.linalg.norm(arr[:, adr : adr + 4], axis=1)
            off = np.flatnonzero(np.abs(norms - 1.0) > 1e-3)
            if off.size:
                jname = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
                body = mujoco.mj_id2name(
                    m, mujoco.mjtObj.mjOBJ_BODY, int(m.jnt_bodyid[j])
                )
                what = f"joint {jname!r}" if jname else f"the joint of body {body!r}"
                raise ModelError(
                    f"`{name}` row {int(off[0])}: the quaternion of {what}"
                    f" (columns {adr}..{adr + 3}) has norm {norms[off[0]]:.6g}, not 1"
                )
        data = mujoco.MjData(m)
        out = np.empty((arr.shape[0], self.robot.num_bodies, self.robot.pose_size))
        for t, row in enumerate(arr):
            data.qpos[:] = row
            mujoco.mj_kinematics(m, data)
            out[t] = _poses(self.robot, self.body_ids, data)
        return out


def from_mjcf(
    source: str | Path | Any,
    *,
    key: str | None = None,
    skip_unsupported: bool = False,
) -> Example:
    """A tiso robot, its pose and its rest lengths from a MuJoCo model.

    Parameters
    ----------
    source : str, Path or mujoco.MjModel
        An MJCF file (``.xml``), MJCF text (a string that starts with
        ``<``, as :func:`tiso.mjcf.to_mjcf` returns), or a compiled model.
    key : str, optional
        A keyframe's name: the pose (and, for actuated tendons, the
        set-points) are that keyframe's; default the model's ``qpos0``.
    skip_unsupported : bool
        Leave out what tiso cannot represent, with a
        :class:`MjcfElementSkipped` warning naming each element, instead of
        refusing the model.

    Returns
    -------
    Example
        With ``poses`` of shape (1, num_bodies, 3|6) and ``rest_lengths``,
        shape (s,), in m (NaN where the model sets none).

    Raises
    ------
    ModelError
        A file MuJoCo cannot compile (its message, naming the element), a key
        that does not exist, or elements tiso cannot represent (each named).
    MujocoNotInstalled
        When the ``mujoco`` package is missing.

    Examples
    --------
    >>> import tiso
    >>> from tiso.mjcf import to_mjcf
    >>> ex = tiso.load_example("spine2d-bending")
    >>> sol = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    >>> back = tiso.from_mjcf(to_mjcf(ex.robot, ex.poses[0], sol.rest_lengths))
    >>> back.robot.dimension, back.robot.num_cables
    (2, 16)
    """
    return read_mjcf(source, key=key, skip_unsupported=skip_unsupported).example


def load_mjcf_model(source: str | Path | Any) -> tuple[Any, str]:
    """The compiled model of a file, string or model, and what to call it."""
    mujoco = import_mujoco()
    if isinstance(source, mujoco.MjModel):
        return source, "the model"
    if isinstance(source, str) and source.lstrip().startswith("<"):
        try:
            return mujoco.MjModel.from_xml_string(source), "the MJCF text"
        except ValueError as err:
            raise ModelError(f"MuJoCo cannot compile the MJCF text: {err}") from None
    if not isinstance(source, str | Path):
        raise ModelError(
            "`source` must be an MJCF file path or a mujoco.MjModel,"
            f" got {type(source).__name__}"
        )
    path = Path(source)
    if not path.is_file():
        raise FileError(
            "no such file" if not path.exists() else "not a file", path=str(path)
        )
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as err:
        raise FileError(
            f"MuJoCo cannot compile it as MJCF: {err}", path=str(path)
        ) from None
    return model, str(path)


def read_mjcf(
    source: str | Path | Any,
    *,
    key: str | None = None,
    skip_unsupported: bool = False,
) -> MjcfImport:
    """:func:`from_mjcf`, with the compiled model and the element map kept
    (for mapping logged MuJoCo states onto poses, see
    :meth:`MjcfImport.poses_from_qpos`)."""
    mujoco = import_mujoco()
    model, where = load_mjcf_model(source)
    reader = _Reader(mujoco, model, where, key, bool(skip_unsupported))
    if not isinstance(source, mujoco.MjModel):
        reader.source = str(source)
    return reader.read()


# ----------------------------------------------------------------- the reader
def _name(mujoco: Any, model: Any, obj: Any, i: int, prefix: str) -> str:
    n = mujoco.mj_id2name(model, obj, i)
    return n if n else f"{prefix}{i}"


def model_name(mujoco: Any, model: Any) -> str:
    """A compiled model's name (``<mujoco model=...>``), "" for an unnamed
    one: MuJoCo's id2name of the model where it answers (3.x), else the
    first of the model's names, which is the model's (4.x answers None)."""
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_MODEL, 0)
    if name is None:
        name = bytes(model.names).split(b"\0", 1)[0].decode()
    return "" if name == "MuJoCo Model" else str(name)  # (MuJoCo's default)


def _clean(name: str) -> str:
    """A MuJoCo name as a tiso name ('.' joins body and node in tiso)."""
    return name.replace(".", "_")


@dataclass
class _Group:
    """Bodies welded together: one tiso body."""

    root: int
    name: str
    members: list[int]
    frame: int = 0
    nodes: dict[str, FloatArray] = field(default_factory=dict)
    site_node: dict[int, str] = field(default_factory=dict)
    bars: list[tuple[str, str]] = field(default_factory=list)
    masses: dict[str, float] = field(default_factory=dict)


class _Reader:
    def __init__(self, mujoco: Any, model: Any, where: str, key: Any, skip: bool):
        self.mj = mujoco
        self.m = model
        self.where = where
        self.skip = skip
        self.unsupported: list[str] = []
        self.notes: list[str] = []
        self.pin_elements: list[str] = []
        self.world_tendons: list[str] = []
        self.drives: dict[int, int] = {}
        self.source: Any = None
        self.data = mujoco.MjData(model)
        if key is None:
            mujoco.mj_resetData(model, self.data)
        else:
            if not isinstance(key, str):
                raise ModelError(f"`key` must be a keyframe's name, got {key!r}")
            kid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, key)
            if kid < 0:
                keys = [
                    _name(mujoco, model, mujoco.mjtObj.mjOBJ_KEY, i, "#")
                    for i in range(model.nkey)
                ]
                have = f"its keyframes: {', '.join(keys)}" if keys else "it has none"
                raise ModelError(f"{where} has no keyframe {key!r} ({have})")
            mujoco.mj_resetDataKeyframe(model, self.data, kid)
        mujoco.mj_forward(model, self.data)
        self.key = key

    def nm(self, obj: Any, i: int, prefix: str) -> str:
        return _name(self.mj, self.m, obj, i, prefix)

    def refuse(self, line: str) -> None:
        self.unsupported.append(line)

    # ------------------------------------------------------------ steps
    def read(self) -> MjcfImport:
        mj, m = self.mj, self.m
        scale = self._scale()
        self.tol = SAME_POINT * scale
        groups, planar = self._groups()
        self.dim = 2 if planar else 3
        self._nodes(groups)
        cables, tendon_ids, rest, ranges, used = self._cables(groups)
        pinned, frictionless = self._pins(groups)
        world_name = next(g.name for g in groups if g.root == 0)
        if pinned and world_name in used:
            tied = listed(map(repr, self.world_tendons))
            self.refuse(
                f"pins ({listed(self.pin_elements)}) together with tendons to fixed"
                f" sites ({tied}): tiso solves the pins' reactions from the whole robot's"
                " balance, which needs every body free. Hold the robot by one or the"
                " other (skipped: the pins are left out)"
            )
            if self.skip:
                pinned, frictionless = [], False
        self._actuators(cables, tendon_ids, rest)
        if self.unsupported:
            if not self.skip:
                raise ModelError(
                    f"{self.where} has elements tiso cannot represent"
                    " (from_mjcf(..., skip_unsupported=True), or --skip-unsupported"
                    " on any tiso command that reads the model, leaves them out):\n  "
                    + "\n  ".join(self.unsupported)
                )
            for line in self.unsupported:
                warnings.warn(f"left out: {line}", MjcfElementSkipped, stacklevel=3)
        for line in self.notes:
            warnings.warn(line, MjcfElementSkipped, stacklevel=3)
        for g in groups:
            if (
                g.root != 0
                and not g.site_node
                and any(m.body_mass[b] > 0 for b in g.members)
            ):
                raise ModelError(
                    f"{self.where}: body {g.name!r} has mass but no site, so no cable"
                    " can hold it; give it sites and tendons, or weld it to another body"
                )
        self._masses(groups)
        self._bars(groups)

        world = [g for g in groups if g.root == 0]
        moving = [g for g in groups if g.root != 0 and (g.nodes or g.masses)]
        d = self.dim
        bodies = []
        if world and world[0].name in used:
            w = world[0]
            bodies.append(
                Body(
                    w.name,
                    {k: v[:d] for k, v in w.nodes.items()},
                    bars=w.bars,
                    anchored=True,
                )
            )
        for g in moving:
            bodies.append(
                Body(
                    g.name,
                    {k: v[:d] for k, v in g.nodes.items()},
                    bars=g.bars,
                    masses=g.masses or None,
                )
            )
        frames = {g.name: g.frame for g in groups}
        bodies.sort(key=lambda b: frames[b.name])  # MuJoCo's body order
        body_ids = np.array([frames[b.name] for b in bodies], dtype=int)
        gvec = np.array(m.opt.gravity, dtype=float)[:d]
        if m.opt.disableflags & mj.mjtDisableBit.mjDSBL_GRAVITY:
            gvec[:] = 0.0  # (<flag gravity="disable"/>)
        gnorm = float(np.linalg.norm(gvec))
        reactions = self._equal_reactions(pinned)
        name = _clean(model_name(mj, m))
        try:
            robot = Robot(
                bodies,
                cables,
                gravity=gnorm,
                gravity_direction=gvec / gnorm if gnorm > 0 else None,
                pinned=pinned,
                frictionless=frictionless,
                equal_reactions=reactions,
                name=name,
            )
        except ModelError as err:
            raise ModelError(f"{self.where}: {err}") from None
        poses = _poses(robot, body_ids, self.data)[None]
        stiff = all(c.stiffness is not None for c in cables)
        options: dict[str, Any] = {"objective": "energy" if stiff else "2-norm"}
        label = name or (
            Path(self.where).stem if self.where.endswith((".xml", ".mjcf")) else "mjcf"
        )
        summary = f"imported from {self.where}" + (
            f", keyframe {self.key!r}" if self.key else ""
        )
        example = Example(
            name=label,
            summary=summary,
            robot=robot,
            poses=poses,
            options=options,
            source=self.where,
            rest_lengths=np.array(rest, dtype=float),
        )
        return MjcfImport(
            example=example,
            model=m,
            body_ids=body_ids,
            tendon_ids=np.array(tendon_ids, dtype=int),
            length_ranges=np.array(ranges, dtype=float).reshape(-1, 2),
            skipped=tuple(self.unsupported + self.notes),
            source=self.source,
            qpos=np.array(self.data.qpos, dtype=float),
            ctrl=np.array(self.data.ctrl, dtype=float),
            drives=dict(self.drives),
            key=None if self.key is None else str(self.key),
        )

    def _scale(self) -> float:
        x = np.asarray(self.data.site_xpos, dtype=float)
        if x.size == 0:
            return 1.0
        return float(np.abs(x - x.mean(axis=0)).max()) or 1.0

    def _groups(self) -> tuple[list[_Group], bool]:
        mj, m = self.mj, self.m
        O, J = mj.mjtObj, mj.mjtJoint
        roots: dict[int, list[int]] = {}
        for b in range(m.nbody):
            roots.setdefault(int(m.body_weldid[b]), []).append(b)
        groups = []
        kinds = []
        for r, members in roots.items():
            name = WORLD if r == 0 else _clean(self.nm(O.mjOBJ_BODY, r, "body"))
            frame = r
            if r == 0:  # the world's sites all on one fixed body: that body
                carriers = {int(m.site_bodyid[s]) for s in range(m.nsite)} & set(
                    members
                )
                if len(carriers) == 1 and carriers != {0}:
                    frame = carriers.pop()
                    name = _clean(self.nm(O.mjOBJ_BODY, frame, "body"))
            groups.append(_Group(r, name, members, frame))
            if r == 0:
                continue
            joints = [j for j in range(m.njnt) if m.jnt_bodyid[j] == r]
            types = [int(m.jnt_type[j]) for j in joints]
            R = self.data.xmat[r].reshape(3, 3)
            axes = [R @ m.jnt_axis[j] for j in joints]
            slides = [a for a, t in zip(axes, types, strict=True) if t == J.mjJNT_SLIDE]
            parent_fixed = int(m.body_weldid[m.body_parentid[r]]) == 0
            kind = None
            if parent_fixed and types == [J.mjJNT_FREE]:
                kind = "free"
            elif (
                parent_fixed
                and sorted(types)
                == sorted([int(J.mjJNT_SLIDE)] * 3 + [int(J.mjJNT_BALL)])
                and abs(np.linalg.det(np.array(slides))) > 1e-9
            ):
                kind = "free"
            elif parent_fixed and sorted(types) == sorted(
                [int(J.mjJNT_SLIDE)] * 2 + [int(J.mjJNT_HINGE)]
            ):
                hinge = next(
                    a for a, t in zip(axes, types, strict=True) if t == J.mjJNT_HINGE
                )
                inplane = all(abs(a[2]) < 1e-9 for a in slides)
                span = abs(np.cross(slides[0], slides[1])[2]) > 1e-9
                if inplane and span and abs(abs(hinge[2]) - 1) < 1e-9:
                    kind = "planar"
            if kind is None:
                jn = ", ".join(
                    f"{self.nm(O.mjOBJ_JOINT, j, 'joint')!r} ({_JOINT_WORDS[int(m.jnt_type[j])]})"
                    for j in joints
                )
                self.refuse(
                    f"body {name!r}: joints {jn} (tiso's bodies move freely: one free"
                    " joint, child of the world)"
                )
                kind = "free"
            kinds.append(kind)
        planar = bool(kinds) and all(k == "planar" for k in kinds)
        if any(k == "planar" for k in kinds) and not planar:
            self.refuse(
                "planar bodies (two slides and a hinge) beside free ones: a tiso robot is"
                " all 2D or all 3D"
            )
        if planar:
            g = np.asarray(self.m.opt.gravity, dtype=float)
            z = (
                np.asarray(self.data.site_xpos, dtype=float)[:, 2]
                if self.m.nsite
                else np.zeros(0)
            )
            if abs(g[2]) > 1e-12 or np.abs(z).max(initial=0.0) > self.tol:
                self.refuse(
                    "planar bodies, but gravity or the sites leave the x-y plane"
                )
                planar = False
            for grp in groups:  # a 2D body's frame turns about z only
                R = np.asarray(self.data.xmat[grp.frame], dtype=float).reshape(3, 3)
                if planar and abs(R[2, 2] - 1.0) > 1e-9:
                    self.refuse(
                        f"body {grp.name!r}: a planar model's body frames must keep z up"
                        " (turned about z only); this one is turned out of the x-y plane"
                    )
                    planar = False
        return groups, planar

    def _local(self, g: _Group, world_point: FloatArray) -> FloatArray:
        R = self.data.xmat[g.frame].reshape(3, 3)
        return np.asarray(R.T @ (world_point - self.data.xpos[g.frame]), dtype=float)

    def _nodes(self, groups: list[_Group]) -> None:
        O = self.mj.mjtObj
        m = self.m
        by_body = {b: g for g in groups for b in g.members}
        for s in range(m.nsite):
            g = by_body[int(m.site_bodyid[s])]
            raw = self.nm(O.mjOBJ_SITE, s, "site")
            name = raw[len(g.name) + 1 :] if raw.startswith(g.name + ".") else raw
            name = _unique(_clean(name), g.nodes)
            g.nodes[name] = self._local(
                g, np.asarray(self.data.site_xpos[s], dtype=float)
            )
            g.site_node[s] = name

    def _cables(
        self, groups: list[_Group]
    ) -> tuple[
        list[Cable], list[int], list[float], list[tuple[float, float]], set[str]
    ]:
        mj, m = self.mj, self.m
        O, W = mj.mjtObj, mj.mjtWrap
        by_body = {b: g for g in groups for b in g.members}
        cables, ids, rest, ranges = [], [], [], []
        used: set[str] = set()
        for t in range(m.ntendon):
            tname = self.nm(O.mjOBJ_TENDON, t, "tendon")
            adr, num = int(m.tendon_adr[t]), int(m.tendon_num[t])
            types = [int(m.wrap_type[adr + i]) for i in range(num)]
            if any(w == W.mjWRAP_JOINT for w in types):
                self.refuse(
                    f"tendon {tname!r}: a fixed tendon (of joints), not a cable"
                )
                continue
            if any(w not in (W.mjWRAP_SITE,) for w in types):
                self.refuse(
                    f"tendon {tname!r}: wraps a geom or passes a pulley (tiso's cables are"
                    " straight, between two sites)"
                )
                continue
            if num != 2:
                self.refuse(
                    f"tendon {tname!r}: passes {num} sites (tiso's cables join two)"
                )
                continue
            sites = [int(m.wrap_objid[adr]), int(m.wrap_objid[adr + 1])]
            ga, gb = (
                by_body[int(m.site_bodyid[sites[0]])],
                by_body[int(m.site_bodyid[sites[1]])],
            )
            if ga is gb:
                what = "the fixed world" if ga.root == 0 else f"body {ga.name!r}"
                self.notes.append(
                    f"tendon {tname!r} joins two sites of {what}: it moves nothing and is"
                    " left out"
                )
                continue
            if np.any(m.tendon_stiffnesspoly[t] != 0):
                self.refuse(
                    f"tendon {tname!r}: a nonlinear stiffness (stiffnesspoly); tiso's"
                    " cables are linear springs"
                )
                continue
            k = float(m.tendon_stiffness[t])
            maxt = None
            if m.tendon_actfrclimited[t]:
                lo, hi = (float(v) for v in m.tendon_actfrcrange[t])
                if lo < 0:
                    maxt = -lo
            cables.append(
                Cable(
                    _clean(tname),
                    (ga.name, ga.site_node[sites[0]]),
                    (gb.name, gb.site_node[sites[1]]),
                    stiffness=k if k > 0 else None,
                    max_tension=maxt,
                )
            )
            used.update((ga.name, gb.name))
            if 0 in (ga.root, gb.root):
                self.world_tendons.append(tname)
            ids.append(t)
            lo_s, hi_s = (float(v) for v in m.tendon_lengthspring[t])
            if k > 0 and lo_s > 0:
                self.notes.append(
                    f"tendon {tname!r}: a spring that also pushes (springlength"
                    f" {lo_s:g} {hi_s:g}: MuJoCo pushes below {lo_s:g} m); tiso reads it as a"
                    f" cable that only pulls, with rest length {hi_s:g} m. Write"
                    f' springlength="0 {hi_s:g}" for a cable'
                )
            rest.append(hi_s if k > 0 and hi_s > 0 else math.nan)
            lim = (
                (float(m.tendon_range[t, 0]), float(m.tendon_range[t, 1]))
                if m.tendon_limited[t]
                else (-math.inf, math.inf)
            )
            ranges.append(lim)
        return cables, ids, rest, ranges, used

    def _actuators(
        self, cables: list[Cable], tendon_ids: list[int], rest: list[float]
    ) -> None:
        mj, m = self.mj, self.m
        O, T = mj.mjtObj, mj.mjtTrn
        cable_of = {t: i for i, t in enumerate(tendon_ids)}
        driven: dict[int, str] = {}
        for a in range(m.nu):
            aname = self.nm(O.mjOBJ_ACTUATOR, a, "actuator")
            if int(m.actuator_trntype[a]) != T.mjTRN_TENDON:
                self.refuse(
                    f"actuator {aname!r}: drives a {_TRN_WORDS.get(int(m.actuator_trntype[a]), 'joint')}"
                    " (tiso's actuators set a cable's rest length: an actuator on a tendon)"
                )
                continue
            t = int(m.actuator_trnid[a, 0])
            if t not in cable_of:
                continue  # its tendon was refused or left out, with its own line
            i = cable_of[t]
            c = cables[i]
            if i in driven:
                self.notes.append(
                    f"actuator {aname!r}: a second actuator on tendon {c.name!r}; tiso"
                    f" reads the first, {driven[i]!r}, and leaves this one out"
                )
                continue
            driven[i] = aname
            gear = float(m.actuator_gear[a, 0])
            changes: dict[str, Any] = {}
            if m.actuator_forcelimited[a] and gear:
                # the force on the tendon is gear times the actuator's: its
                # pull (a negative tendon force) is capped at -min(gear * range)
                lo, hi = (gear * float(v) for v in m.actuator_forcerange[a])
                cap = -min(lo, hi)
                if 0 < cap < PULL_LIMIT:  # (PULL_LIMIT: tiso's "no limit")
                    changes["max_tension"] = min(cap, c.max_tension or math.inf)
            kp = float(m.actuator_gainprm[a, 0])
            position = (
                int(m.actuator_gaintype[a]) == mj.mjtGain.mjGAIN_FIXED
                and int(m.actuator_biastype[a]) == mj.mjtBias.mjBIAS_AFFINE
                and kp > 0
                and math.isclose(float(m.actuator_biasprm[a, 1]), -kp)
                and float(m.actuator_biasprm[a, 0]) == 0
                and gear != 0
            )
            if _affine(mj, m, a):  # (a set-point gives a force: it can drive)
                self.drives[i] = a
            if not position:
                spring = " and the tendon's spring" if c.stiffness is not None else ""
                self.notes.append(
                    f"actuator {aname!r} on tendon {c.name!r} is not a position actuator"
                    " (kp, set-point): tiso reads the cable's tension as the unknown it"
                    f" solves for, which this actuator{spring} must give together"
                )
            else:
                ctrl = float(self.data.ctrl[a])
                if m.actuator_ctrllimited[a]:
                    ctrl = min(
                        max(ctrl, float(m.actuator_ctrlrange[a, 0])),
                        float(m.actuator_ctrlrange[a, 1]),
                    )
                # its pull is kp gear^2 (l - ctrl / gear): a spring of its own
                k_act, u_act = kp * gear * gear, ctrl / gear
                if c.stiffness is None:
                    changes["stiffness"] = k_act
                    rest[i] = u_act if u_act > 0 else math.nan
                else:  # two springs on one tendon: one, while both pull
                    k = float(c.stiffness)
                    changes["stiffness"] = k + k_act
                    rest[i] = (k * rest[i] + k_act * u_act) / (k + k_act)
                    self.notes.append(
                        f"tendon {c.name!r} has a spring ({k:g} N/m) and a position"
                        f" actuator {aname!r} (kp {k_act:g} N/m): read as one cable of"
                        f" stiffness {k + k_act:g} N/m and rest length {rest[i]:.6g} m,"
                        " which is exact while both pull"
                    )
            if changes:
                cables[i] = Cable(
                    c.name,
                    c.start,
                    c.end,
                    stiffness=changes.get("stiffness", c.stiffness),
                    max_tension=changes.get("max_tension", c.max_tension),
                )

    def _pins(self, groups: list[_Group]) -> tuple[list[tuple[str, str]], bool]:
        mj, m = self.mj, self.m
        O, E = mj.mjtObj, mj.mjtEq
        by_body = {b: g for g in groups for b in g.members}
        with_friction: list[tuple[str, str]] = []
        without: list[tuple[str, str]] = []
        for e in range(m.neq):
            ename = mj.mj_id2name(m, O.mjOBJ_EQUALITY, e) or (
                f"#{e}, of body "
                + repr(self.nm(O.mjOBJ_BODY, int(m.eq_obj1id[e]), "body"))
                if int(m.eq_objtype[e]) == O.mjOBJ_BODY
                else f"#{e}"
            )
            if not m.eq_active0[e]:
                continue
            kind = int(m.eq_type[e])
            if kind == E.mjEQ_CONNECT and int(m.eq_objtype[e]) == O.mjOBJ_BODY:
                b1, b2 = int(m.eq_obj1id[e]), int(m.eq_obj2id[e])
                if by_body[b2].root == 0 and by_body[b1].root != 0:
                    g = by_body[b1]
                    R1 = self.data.xmat[b1].reshape(3, 3)
                    p = self.data.xpos[b1] + R1 @ m.eq_data[e, 0:3]
                    with_friction.append(
                        (g.name, self._node_at(g, p, f"pin_{_clean(ename)}"))
                    )
                    self.pin_elements.append(f"equality {ename!r}")
                    continue
            self.refuse(
                f"equality {ename!r}: a {_EQ_WORDS.get(kind, 'constraint')} (tiso pins a point"
                " of a body to the world with `connect`; nothing else)"
            )
        for p in range(m.npair):
            g1, g2 = int(m.pair_geom1[p]), int(m.pair_geom2[p])
            plane = mj.mjtGeom.mjGEOM_PLANE
            if int(m.geom_type[g1]) != plane:
                g1, g2 = g2, g1
            pname = self.nm(O.mjOBJ_PAIR, p, "pair")
            grp = by_body[int(m.geom_bodyid[g2])]
            normal = np.asarray(self.data.geom_xmat[g1], dtype=float).reshape(3, 3)[
                :, 2
            ]
            grav = np.asarray(m.opt.gravity, dtype=float)
            up = -grav / (np.linalg.norm(grav) or 1.0)
            centre = np.asarray(self.data.geom_xpos[g2], dtype=float)
            height = float((centre - self.data.geom_xpos[g1]) @ normal)
            reach = float(m.geom_size[g2, 0]) + float(m.pair_margin[p]) + self.tol
            why = [
                text
                for bad, text in (
                    (int(m.geom_type[g1]) != plane, "neither geom is a plane"),
                    (by_body[int(m.geom_bodyid[g1])].root != 0, "its plane moves"),
                    (int(m.pair_dim[p]) != 1, f"condim {int(m.pair_dim[p])}, not 1"),
                    (grp.root == 0, "both geoms are fixed"),
                    (
                        int(m.geom_type[g2]) != mj.mjtGeom.mjGEOM_SPHERE,
                        "the foot is no sphere",
                    ),
                    (
                        abs(float(normal @ up) - 1.0) > 1e-9,
                        "the plane's normal is not against gravity",
                    ),
                    (
                        not 0.0 <= height <= reach,
                        f"the sphere's centre is {height:.4g} m from the plane, not within"
                        f" its radius and the margin ({reach:.4g} m)",
                    ),
                )
                if bad
            ]
            if why:
                self.refuse(
                    f"contact pair {pname!r}: tiso reads a frictionless pair (condim 1)"
                    " between a world plane, its normal against gravity, and a sphere"
                    " of a body resting on it as a pinned point at the sphere's centre;"
                    f" here {'; '.join(why)}"
                )
                continue
            self.pin_elements.append(f"contact pair {pname!r}")
            without.append(
                (
                    grp.name,
                    self._node_at(grp, centre, f"foot_{_clean(pname)}"),
                )
            )
        if with_friction and without:
            self.refuse(
                "pins both with friction (connect) and frictionless (contact pairs): a tiso"
                " robot's pins are all one or all the other"
            )
        return (with_friction or without), bool(without) and not with_friction

    def _node_at(self, g: _Group, world_point: FloatArray, new: str) -> str:
        local = self._local(g, world_point)
        for n, x in g.nodes.items():
            if np.linalg.norm(x - local) <= self.tol:
                return n
        g.nodes[new] = local
        return new

    def _equal_reactions(self, pinned: Sequence[tuple[str, str]]) -> list[list[str]]:
        mj, m = self.mj, self.m
        tid = mj.mj_name2id(m, mj.mjtObj.mjOBJ_TEXT, EQUAL_REACTIONS_TEXT)
        if tid < 0 or not pinned:
            return []
        adr, size = int(m.text_adr[tid]), int(m.text_size[tid])
        text = bytes(m.text_data[adr : adr + size]).split(b"\0")[0].decode()
        return [grp.split() for grp in text.split(";") if grp.strip()]

    def _masses(self, groups: list[_Group]) -> None:
        m, data = self.m, self.data
        for g in groups:
            if g.root == 0:
                continue
            over = [b for b in g.members if m.body_gravcomp[b] > 1.0]
            if over:
                raise ModelError(
                    f"{self.where}: body {self.nm(self.mj.mjtObj.mjOBJ_BODY, over[0], 'body')!r}"
                    f" has gravcomp {m.body_gravcomp[over[0]]:g} > 1, a net lift, which"
                    " tiso's point masses cannot carry"
                )
            w = np.array(
                [m.body_mass[b] * (1.0 - m.body_gravcomp[b]) for b in g.members]
            )
            total = float(w.sum())
            if total <= 0:
                continue
            com = (w[:, None] * np.asarray(data.xipos[g.members])).sum(axis=0) / total
            name = self._node_at(g, com, _unique("com", g.nodes))
            g.masses[name] = total

    def _bars(self, groups: list[_Group]) -> None:
        mj, m, data = self.mj, self.m, self.data
        G = mj.mjtGeom
        for g in groups:
            for geo in range(m.ngeom):
                if int(m.geom_bodyid[geo]) not in g.members or m.geom_bodyid[geo] == 0:
                    continue
                if int(m.geom_type[geo]) not in (G.mjGEOM_CAPSULE, G.mjGEOM_CYLINDER):
                    continue
                R = data.geom_xmat[geo].reshape(3, 3)
                half = float(m.geom_size[geo, 1])
                c = np.asarray(data.geom_xpos[geo])
                ends = [self._local(g, c + s * half * R[:, 2]) for s in (1.0, -1.0)]
                radius = max(float(m.geom_size[geo, 0]), self.tol)
                names = []
                for e in ends:
                    near = [
                        (float(np.linalg.norm(x - e)), n) for n, x in g.nodes.items()
                    ]
                    best = min(near, default=(math.inf, ""))
                    names.append(best[1] if best[0] <= radius else None)
                a, b = names
                if a and b and a != b and (a, b) not in g.bars and (b, a) not in g.bars:
                    g.bars.append((a, b))


def _affine(mj: Any, m: Any, a: int) -> bool:
    """Whether actuator `a`'s force is gain * ctrl + b0 + b1 * length (a
    motor, a position actuator, a general one without dynamics): then a
    set-point gives any pull."""
    return (
        int(m.actuator_dyntype[a]) == mj.mjtDyn.mjDYN_NONE
        and int(m.actuator_gaintype[a]) == mj.mjtGain.mjGAIN_FIXED
        and int(m.actuator_biastype[a])
        in (mj.mjtBias.mjBIAS_NONE, mj.mjtBias.mjBIAS_AFFINE)
        and float(m.actuator_gainprm[a, 0]) != 0.0
        and float(m.actuator_gear[a, 0]) != 0.0
    )


def _fmt_num(v: float) -> str:
    """A number exactly (repr: 17 significant digits where needed)."""
    return repr(float(v))


def _unique(base: str, taken: Any) -> str:
    name, k = base, 1
    while name in taken:
        name, k = f"{base}_{k}", k + 1
    return name


def _poses(robot: Robot, body_ids: IntArray, data: Any) -> FloatArray:
    T = body_transforms(data, body_ids, robot.dimension)
    return poses_from_transforms(T)


_JOINT_WORDS = {0: "free", 1: "ball", 2: "slide", 3: "hinge"}
_TRN_WORDS = {0: "joint", 1: "joint", 2: "slider-crank", 4: "site", 5: "body"}
_EQ_WORDS = {
    0: "connect",
    1: "weld",
    2: "joint coupling",
    3: "tendon coupling",
    4: "flex constraint",
}
