"""The robot model: rigid bodies, their nodes and bars, and the cables between them.

A robot is built once from named parts and validated at construction; code
after that trusts it. Nodes are addressed as ``"body.node"``. Global node
numbers follow the order of the bodies and, within a body, the order of its
nodes, so the nodes of one body are contiguous as the original tiso requires.

Examples
--------
A planar body hanging from two cables to a fixed frame:

>>> import tiso
>>> frame = tiso.Body("frame", {"a": (-1.0, 0.0), "b": (1.0, 0.0)}, anchored=True)
>>> box = tiso.Body("box", {"l": (-0.5, 0.0), "r": (0.5, 0.0)},
...                 bars=[("l", "r")], mass=2.0)
>>> robot = tiso.Robot(
...     [frame, box],
...     [tiso.Cable("left", "frame.a", "box.l", stiffness=1000.0),
...      tiso.Cable("right", "frame.b", "box.r", stiffness=1000.0)])
>>> robot.dimension, robot.num_nodes, robot.num_cables, robot.num_bars
(2, 4, 2, 1)
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._typing import BoolArray, FloatArray, IntArray
from .exceptions import (
    LoadIgnoredWarning,
    ModelError,
    PoseError,
    StiffnessError,
    did_you_mean,
    listed,
)
from .rotations import (
    check_rotation_matrix,
    poses_from_transforms,
    transform_from_pose,
    transforms_from_poses,
)

__all__ = ["Actuator", "Body", "Cable", "Robot", "NodeRef"]

NodeRef = str | tuple[str, str]


def _check_name(value: Any, what: str) -> str:
    if not isinstance(value, str) or not value:
        raise ModelError(f"{what} must be a non-empty string, got {value!r}")
    if "." in value:
        raise ModelError(f"{what} {value!r} must not contain '.' (used in 'body.node')")
    return value


def as_floats(value: Any, what: str) -> FloatArray:
    """`value` as an array of floats. Complex numbers, strings and booleans
    raise ModelError naming `what` (numpy would drop an imaginary part or
    read "2" as 2.0); values numpy cannot read as numbers at all (ragged
    nesting, None) raise its TypeError or ValueError."""
    arr = value if type(value) is np.ndarray else np.asarray(value)
    kind = arr.dtype.kind
    if kind in "cbUS":
        got = (
            repr(value)
            if arr.size <= 6
            else f"{type(value).__name__} of shape {arr.shape}, dtype {arr.dtype}"
        )
        real = "real numbers" if kind == "c" else "numbers"
        raise ModelError(f"{what} must be {real}, got {got}")
    floats: FloatArray = arr.astype(float, copy=False)
    return floats


def _check_finite_vector(
    value: Any, what: str, length: int | None = None
) -> FloatArray:
    try:
        arr = as_floats(value, what)
    except ModelError:
        raise
    except (TypeError, ValueError) as err:
        raise ModelError(f"{what} must be numbers, got {value!r}") from err
    if arr.ndim != 1 or (length is not None and arr.shape != (length,)):
        want = f"shape ({length},)" if length is not None else "a 1-D vector"
        raise ModelError(f"{what} must have {want}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelError(f"{what} must be finite, got {arr.tolist()}")
    return arr


def _check_optional_positive(
    value: Any, what: str, *, allow_zero: bool
) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool | str | bytes | complex | np.bool_ | np.complexfloating):
        # (float() would read True as 1 and "2" as 2: a mistake, not a mass)
        raise ModelError(f"{what} must be a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError) as err:
        raise ModelError(f"{what} must be a number, got {value!r}") from err
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = "≥ 0" if allow_zero else "> 0"
        raise ModelError(f"{what} must be finite and {bound}, got {value!r}")
    return v


def cable_indices(cables: Sequence[str], names: Iterable[Any], what: str) -> list[int]:
    """The indices of the cables that `names` names, in the order named,
    each once: a cable's name, or else a shell-style pattern ('S*', 'HB?')
    for every cable it matches (case-sensitive; a name is taken as itself
    first, so 'c[1]' names a cable of that name). ModelError, naming
    `what`, for one that matches no cable, with the cables it is close to
    (else the first few)."""
    import fnmatch

    out: list[int] = []
    for item in names:
        name = str(item)
        hits = [i for i, c in enumerate(cables) if c == name]
        if not hits and any(c in name for c in "*?["):
            hits = [i for i, c in enumerate(cables) if fnmatch.fnmatchcase(c, name)]
        if not hits:
            hint = did_you_mean(name, cables, cutoff=0.5) or (
                f" (the cables: {listed(map(repr, cables), 8)})"
            )
            raise ModelError(f"{what} names no cable {name!r}{hint}")
        out += [i for i in hits if i not in out]
    return out


@dataclass(frozen=True, eq=False)
class Body:
    """A rigid body: named nodes in a local frame, the bars between them, masses.

    Parameters
    ----------
    name : str
        Unique body name (no '.').
    nodes : mapping of str to array-like, shape (d,)
        Node name to local coordinates in m; d is 2 or 3. Order is kept.
    bars : sequence of (str, str), optional
        Bars between two nodes of this body (they only matter for drawing and
        for the connectivity matrix: a body is rigid whether or not it has bars).
    masses : mapping of str to float, optional
        Mass of named nodes in kg; other nodes are massless.
    mass : float, optional
        Total mass in kg spread equally over all nodes. Give `mass` or
        `masses`, not both.
    anchored : bool, optional
        Whether the body is fixed to the world. An anchored body's nodes are
        removed from the balance (the paper's anchor removal). A single fixed
        node is an anchored body with one node.

    Attributes
    ----------
    node_names : tuple of str
    local_coordinates : ndarray, shape (eta, d)
        In m.
    node_masses : ndarray, shape (eta,)
        In kg.
    """

    name: str
    nodes: Mapping[str, ArrayLike]
    bars: Sequence[tuple[str, str]] = ()
    masses: Mapping[str, float] | None = None
    mass: float | None = None
    anchored: bool = False
    node_names: tuple[str, ...] = field(init=False)
    local_coordinates: FloatArray = field(init=False, repr=False)
    node_masses: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        name = _check_name(self.name, "body name")
        if not isinstance(self.nodes, Mapping) or len(self.nodes) == 0:
            raise ModelError(
                f"body {name!r}: `nodes` must be a non-empty mapping of node name to"
                f" coordinates, got {self.nodes!r}"
            )
        names = tuple(_check_name(k, f"body {name!r}: node name") for k in self.nodes)
        coords = [
            _check_finite_vector(v, f"body {name!r}: node {k!r} coordinates")
            for k, v in self.nodes.items()
        ]
        dims = {c.shape[0] for c in coords}
        if len(dims) != 1 or not dims <= {2, 3}:
            raise ModelError(
                f"body {name!r}: every node needs 2 (2D) or 3 (3D) coordinates,"
                f" got lengths {sorted(dims)}"
            )
        local = np.array(coords, dtype=float)
        local.setflags(write=False)
        bars = []
        if isinstance(self.bars, str | bytes) or not isinstance(self.bars, Iterable):
            raise ModelError(
                f"body {name!r}: `bars` must be a sequence of node-name pairs,"
                f" got {type(self.bars).__name__}"
            )
        for i, bar in enumerate(self.bars):
            if not isinstance(bar, Sequence) or isinstance(bar, str) or len(bar) != 2:
                raise ModelError(
                    f"body {name!r}: bars[{i}] must be a pair of node names, got {bar!r}"
                )
            a, b = bar
            for end in (a, b):
                if end not in names:
                    raise ModelError(
                        f"body {name!r}: bars[{i}] names unknown node {end!r}"
                        f"{did_you_mean(str(end), names, cutoff=0.5)}"
                    )
            if a == b:
                raise ModelError(f"body {name!r}: bars[{i}] joins node {a!r} to itself")
            bars.append((str(a), str(b)))
        if self.masses is not None and self.mass is not None:
            raise ModelError(f"body {name!r}: give `mass` or `masses`, not both")
        node_masses = np.zeros(len(names))
        if self.mass is not None:
            total = _check_optional_positive(
                self.mass, f"body {name!r}: mass", allow_zero=True
            )
            node_masses[:] = float(total or 0.0) / len(names)
        if self.masses is not None:
            if not isinstance(self.masses, Mapping):
                raise ModelError(
                    f"body {name!r}: `masses` must map node names to kg, got {self.masses!r}"
                )
            for k, v in self.masses.items():
                if k not in names:
                    raise ModelError(
                        f"body {name!r}: masses names unknown node {k!r}{did_you_mean(str(k), names, cutoff=0.5)}"
                    )
                node_masses[names.index(k)] = (
                    _check_optional_positive(
                        v, f"body {name!r}: mass of node {k!r}", allow_zero=True
                    )
                    or 0.0
                )
        node_masses.setflags(write=False)
        object.__setattr__(self, "bars", tuple(bars))
        object.__setattr__(self, "anchored", bool(self.anchored))
        object.__setattr__(self, "node_names", names)
        object.__setattr__(self, "local_coordinates", local)
        object.__setattr__(self, "node_masses", node_masses)

    @property
    def dimension(self) -> int:
        """Number of coordinates per node, 2 or 3."""
        return int(self.local_coordinates.shape[1])

    @classmethod
    def point(
        cls,
        name: str,
        position: ArrayLike,
        *,
        mass: float = 0.0,
        anchored: bool = False,
    ) -> Body:
        """A body with a single node named ``"p"`` at `position` (a particle or anchor)."""
        return cls(name, {"p": position}, mass=mass, anchored=anchored)


@dataclass(frozen=True, eq=False)
class Actuator:
    """The motor that winds a cable onto a spool.

    A motor angle theta (rad, at the motor, before the gear) winds in
    r theta / gear of cable: the rest length shortens by that much from
    its value at the calibration pose (where theta = 0 and the cable is
    just taut, rest length = length).

    Parameters
    ----------
    spool_radius : float
        Drum radius r in m (> 0).
    gear_ratio : float, optional
        Motor turns per spool turn (>= 1 for a reduction; > 0), default 1.
    counts_per_turn : int, optional
        Encoder counts per motor turn (a positive integer); None: no encoder.
    max_torque : float, optional
        Motor torque limit in N m (> 0): a tension limit tau gear / r,
        combined with the cable's own `max_tension`.
    max_speed : float, optional
        Motor speed limit in rad/s (> 0), checked on timed trajectories.
    """

    spool_radius: float
    gear_ratio: float = 1.0
    counts_per_turn: int | None = None
    max_torque: float | None = None
    max_speed: float | None = None

    def __post_init__(self) -> None:
        for key in ("spool_radius", "gear_ratio"):
            v = _check_optional_positive(
                getattr(self, key), f"actuator: {key}", allow_zero=False
            )
            if v is None:
                raise ModelError(f"actuator: {key} must be a number > 0, got None")
            object.__setattr__(self, key, v)
        for key in ("max_torque", "max_speed"):
            object.__setattr__(
                self,
                key,
                _check_optional_positive(
                    getattr(self, key), f"actuator: {key}", allow_zero=False
                ),
            )
        counts = self.counts_per_turn
        if counts is not None:
            whole = isinstance(counts, int | np.integer) and not isinstance(
                counts, bool
            )
            if not whole or counts <= 0:
                raise ModelError(
                    "actuator: counts_per_turn must be a positive integer, got"
                    f" {counts!r}"
                )
            object.__setattr__(self, "counts_per_turn", int(counts))

    @property
    def tension_limit(self) -> float:
        """The largest tension the motor can hold, tau gear / r in N (inf
        without a torque limit)."""
        if self.max_torque is None:
            return math.inf
        return self.max_torque * self.gear_ratio / self.spool_radius


@dataclass(frozen=True, eq=False)
class Cable:
    """An elastic cable between nodes of two different bodies.

    Parameters
    ----------
    name : str
        Unique cable name.
    start, end : str or (str, str)
        The nodes it joins, as ``"body.node"`` or ``(body, node)``.
    stiffness : float, optional
        Spring constant kappa in N/m (> 0). Needed for rest lengths, the
        minimum rest length bound and the energy objective.
    min_force_density : float, optional
        This cable's own minimum force density c in N/m (>= 0); overrides the
        solve's default.
    min_rest_length : float, optional
        This cable's own minimum rest length u_min in m (>= 0); needs
        `stiffness`.
    max_tension : float, optional
        Limit on the tension in N (> 0).
    passive : bool, optional
        The cable has one rest length for a whole motion (a turnbuckle set
        once; needs `stiffness`): a trajectory is then solved as one
        problem (:func:`tiso.solve_trajectory`). Default False: actuated.
    actuator : Actuator, optional
        The motor of an actuated cable: motor commands
        (:func:`tiso.motor_commands`) and a tension limit from its torque.
    """

    name: str
    start: NodeRef
    end: NodeRef
    stiffness: float | None = None
    min_force_density: float | None = None
    min_rest_length: float | None = None
    max_tension: float | None = None
    passive: bool = False
    actuator: Actuator | None = None

    def __post_init__(self) -> None:
        name = _check_name(self.name, "cable name")
        what = f"cable {name!r}"
        for end in ("start", "end"):
            ref = getattr(self, end)
            pair = (
                isinstance(ref, tuple | list)
                and len(ref) == 2
                and all(isinstance(p, str) for p in ref)
            )
            if not (isinstance(ref, str) or pair):
                raise ModelError(
                    f"{what}: `{end}` must be 'body.node' or (body, node), got {ref!r}"
                )
        object.__setattr__(
            self,
            "stiffness",
            _check_optional_positive(
                self.stiffness, f"{what}: stiffness", allow_zero=False
            ),
        )
        object.__setattr__(
            self,
            "min_force_density",
            _check_optional_positive(
                self.min_force_density, f"{what}: min_force_density", allow_zero=True
            ),
        )
        object.__setattr__(
            self,
            "min_rest_length",
            _check_optional_positive(
                self.min_rest_length, f"{what}: min_rest_length", allow_zero=True
            ),
        )
        object.__setattr__(
            self,
            "max_tension",
            _check_optional_positive(
                self.max_tension, f"{what}: max_tension", allow_zero=False
            ),
        )
        if self.min_rest_length is not None and self.stiffness is None:
            raise StiffnessError("min_rest_length", [self.name], 0)
        if not isinstance(self.passive, bool | np.bool_):
            raise ModelError(
                f"{what}: passive must be true or false, got {self.passive!r}"
            )
        object.__setattr__(self, "passive", bool(self.passive))
        if self.passive and self.stiffness is None:
            # (its force density follows from its one rest length and its
            # length at each pose)
            raise StiffnessError("a passive cable", [self.name], 0)
        if self.actuator is not None and not isinstance(self.actuator, Actuator):
            raise ModelError(
                f"{what}: actuator must be a tiso.Actuator, got {self.actuator!r}"
            )
        if self.passive and self.actuator is not None:
            raise ModelError(f"{what}: a passive cable has no actuator")


@dataclass(frozen=True, eq=False)
class Robot:
    """A compound tensegrity robot.

    Parameters
    ----------
    bodies : sequence of Body
        All rigid bodies, anchored ones included, in order. Every body has
        the same dimension d (2 or 3).
    cables : sequence of Cable
        The cables, in order (this is the cable order of every result).
    gravity : float, optional
        Gravitational acceleration g in m/s² (default 9.81).
    gravity_direction : array-like, shape (d,), optional
        Direction of gravity (normalised here); default -y in 2D, -z in 3D.
    loads : mapping of node reference to array-like (d,), optional
        Extra external forces on nodes, in N, in world axes.
    pinned : sequence of node references, optional
        Nodes on the ground (feet). Their reactions are solved first from the
        whole robot's force and moment balance (paper IV-A.2) and added to
        the loads. Needs a robot with no anchored body.
    frictionless : bool, optional
        Pinned reactions act only against gravity (no friction), as in the
        original's rx = ry = 0.
    equal_reactions : sequence of sequences of node references, optional
        Groups of pinned nodes whose reaction forces are equal (the
        original's symmetric feet).
    name : str, optional
        A label for the robot.

    Attributes
    ----------
    dimension : int
    num_nodes, num_cables, num_bars, num_bodies : int
    node_names : tuple of str
        ``"body.node"`` for every node, in global order.
    cable_names : tuple of str
    cable_nodes : ndarray of int, shape (s, 2)
        Global (start, end) node indices of the cables, 0-based.
    bar_nodes : ndarray of int, shape (r, 2)
    body_of_node : ndarray of int, shape (n,)
    node_starts : ndarray of int, shape (num_bodies + 1,)
        Where each body's nodes start in node order, then n.
    node_masses : ndarray, shape (n,), in kg
    free_nodes : ndarray of bool, shape (n,)
        The paper's w: False for nodes of anchored bodies.
    stiffness : ndarray, shape (s,)
        kappa in N/m, NaN where a cable has none.
    """

    bodies: Sequence[Body]
    cables: Sequence[Cable]
    gravity: float = 9.81
    gravity_direction: ArrayLike | None = None
    loads: Mapping[NodeRef, ArrayLike] | None = None
    pinned: Sequence[NodeRef] = ()
    frictionless: bool = False
    equal_reactions: Sequence[Sequence[NodeRef]] = ()
    name: str = ""

    dimension: int = field(init=False)
    node_names: tuple[str, ...] = field(init=False)
    cable_names: tuple[str, ...] = field(init=False)
    cable_nodes: IntArray = field(init=False, repr=False)
    bar_nodes: IntArray = field(init=False, repr=False)
    body_of_node: IntArray = field(init=False, repr=False)
    node_masses: FloatArray = field(init=False, repr=False)
    free_nodes: BoolArray = field(init=False, repr=False)
    stiffness: FloatArray = field(init=False, repr=False)
    load_vectors: FloatArray = field(init=False, repr=False)
    pinned_nodes: IntArray = field(init=False, repr=False)
    reaction_groups: tuple[tuple[int, ...], ...] = field(init=False, repr=False)
    gravity_vector: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        def set_(key: str, value: Any) -> None:
            object.__setattr__(self, key, value)

        for field_name in ("bodies", "cables"):
            value = getattr(self, field_name)
            if isinstance(value, str | bytes) or not isinstance(value, Iterable):
                raise ModelError(
                    f"`{field_name}` must be a sequence, got {type(value).__name__}"
                )
        bodies = tuple(self.bodies)
        cables = tuple(self.cables)
        if not bodies:
            raise ModelError("a robot needs at least one body, got none")
        for i, b in enumerate(bodies):
            if not isinstance(b, Body):
                raise ModelError(
                    f"bodies[{i}] must be a tiso.Body, got {type(b).__name__}"
                )
        for i, c in enumerate(cables):
            if not isinstance(c, Cable):
                raise ModelError(
                    f"cables[{i}] must be a tiso.Cable, got {type(c).__name__}"
                )
        if not cables:
            raise ModelError("a robot needs at least one cable, got none")
        dims = {b.dimension for b in bodies}
        if len(dims) != 1:
            raise ModelError(
                "every body must have the same dimension, got "
                + ", ".join(f"{b.name!r}: {b.dimension}D" for b in bodies)
            )
        d = dims.pop()
        body_names = [b.name for b in bodies]
        _check_unique(body_names, "body")
        _check_unique([c.name for c in cables], "cable")
        if all(b.anchored for b in bodies):
            raise ModelError("every body is anchored: there is nothing to balance")

        offsets = np.cumsum([0] + [len(b.node_names) for b in bodies])
        index: dict[tuple[str, str], int] = {}
        for k, b in enumerate(bodies):
            for j, nn in enumerate(b.node_names):
                index[(b.name, nn)] = int(offsets[k] + j)
        set_("bodies", bodies)
        set_("cables", cables)
        set_("_index", index)
        set_("_body_index", {n: k for k, n in enumerate(body_names)})
        set_("dimension", d)
        set_("node_names", tuple(f"{b}.{n}" for (b, n) in index))
        set_("cable_names", tuple(c.name for c in cables))
        starts = np.asarray(offsets, dtype=np.int64)
        starts.setflags(write=False)
        set_("_node_starts", starts)
        # (a body's nodes are contiguous: body k owns starts[k] .. starts[k + 1])
        body_of_node = np.repeat(
            np.arange(len(bodies), dtype=np.int64), np.diff(starts)
        )
        set_("body_of_node", body_of_node)
        local = np.concatenate([b.local_coordinates for b in bodies])
        local.setflags(write=False)
        set_("_local_coordinates", local)
        free = np.array(
            [k for k, b in enumerate(bodies) if not b.anchored], dtype=np.int64
        )
        free.setflags(write=False)
        set_("_free_bodies", free)
        eta = np.array([len(bodies[k].node_names) for k in free], dtype=np.int64)
        eta.setflags(write=False)
        set_("_eta", eta)

        cable_nodes = np.empty((len(cables), 2), dtype=np.int64)
        for i, c in enumerate(cables):
            j = self.node_index(c.start, f"cables[{i}] ({c.name!r}).start")
            k = self.node_index(c.end, f"cables[{i}] ({c.name!r}).end")
            if j == k:
                raise ModelError(
                    f"cables[{i}] ({c.name!r}) starts and ends at the same node"
                    f" {self.node_names[j]!r}"
                )
            if body_of_node[j] == body_of_node[k]:
                raise ModelError(
                    f"cables[{i}] ({c.name!r}) joins two nodes of body"
                    f" {bodies[body_of_node[j]].name!r}: a cable must join different bodies"
                )
            cable_nodes[i] = (j, k)
        set_("cable_nodes", cable_nodes)
        bar_nodes = [
            (index[(b.name, a)], index[(b.name, e)])
            for b in bodies
            for (a, e) in b.bars
        ]
        set_("bar_nodes", np.array(bar_nodes, dtype=np.int64).reshape(-1, 2))
        set_("node_masses", np.concatenate([b.node_masses for b in bodies]))
        set_(
            "free_nodes",
            np.concatenate(
                [np.full(len(b.node_names), not b.anchored) for b in bodies]
            ),
        )
        set_(
            "stiffness",
            np.array([np.nan if c.stiffness is None else c.stiffness for c in cables]),
        )

        g = _check_optional_positive(self.gravity, "gravity", allow_zero=True)
        set_("gravity", float(g or 0.0))
        if self.gravity_direction is None:
            direction = np.zeros(d)
            direction[d - 1] = -1.0
        else:
            direction = _check_finite_vector(
                self.gravity_direction, "gravity_direction", d
            )
            norm = np.linalg.norm(direction)
            if norm == 0:
                raise ModelError("gravity_direction must not be the zero vector")
            direction = direction / norm
        set_("gravity_vector", self.gravity * direction)

        loads = np.zeros((len(index), d))
        if self.loads is not None:
            if not isinstance(self.loads, Mapping):
                raise ModelError(
                    f"`loads` must map node references to forces, got {self.loads!r}"
                )
            for ref, f in self.loads.items():
                j = self.node_index(ref, f"loads[{ref!r}]")
                loads[j] += _check_finite_vector(f, f"loads[{ref!r}]", d)
        set_("load_vectors", loads)
        self.warn_anchored_loads(loads, "`loads`", stacklevel=4)

        if isinstance(self.pinned, str):
            raise ModelError(
                f"`pinned` must be a sequence of node references, got {self.pinned!r}"
            )
        pinned = [
            self.node_index(ref, f"pinned[{i}]") for i, ref in enumerate(self.pinned)
        ]
        if len(set(pinned)) != len(pinned):
            raise ModelError(f"`pinned` lists a node twice: {list(self.pinned)!r}")
        if pinned and not self.free_nodes.all():
            raise ModelError(
                "pinned nodes are pre-solved from the whole robot's balance, which needs a"
                " robot without anchored bodies; anchor a body or pin nodes, not both"
            )
        set_("pinned_nodes", np.array(pinned, dtype=np.int64))
        set_("frictionless", bool(self.frictionless))
        groups = []
        for gi, group in enumerate(self.equal_reactions):
            if isinstance(group, str) or len(group) < 2:
                raise ModelError(
                    f"equal_reactions[{gi}] must list at least two pinned nodes, got {group!r}"
                )
            idx = []
            for ref in group:
                j = self.node_index(ref, f"equal_reactions[{gi}]")
                if j not in pinned:
                    raise ModelError(
                        f"equal_reactions[{gi}] names {ref!r}, which is not a pinned node"
                    )
                if j in idx:
                    raise ModelError(f"equal_reactions[{gi}] names {ref!r} twice")
                idx.append(j)
            groups.append(tuple(idx))
        set_("reaction_groups", tuple(groups))
        for arr in (
            self.cable_nodes,
            self.bar_nodes,
            self.body_of_node,
            self.node_masses,
            self.free_nodes,
            self.stiffness,
            self.load_vectors,
            self.pinned_nodes,
            self.gravity_vector,
        ):
            arr.setflags(write=False)

    # ------------------------------------------------------------------ sizes
    @property
    def passive(self) -> BoolArray:
        """Which cables are passive (one rest length for a motion), shape (s,)."""
        out: BoolArray = np.array([cb.passive for cb in self.cables], dtype=bool)
        return out

    def __repr__(self) -> str:
        anchored = sum(1 for b in self.bodies if b.anchored)
        parts = [
            f"{self.dimension}D",
            f"{self.num_bodies} bod{'y' if self.num_bodies == 1 else 'ies'}"
            + (f" ({anchored} anchored)" if anchored else ""),
            f"{self.num_nodes} nodes",
            f"{self.num_cables} cable{'s' if self.num_cables != 1 else ''}",
        ]
        passive = int(self.passive.sum())
        if passive:
            parts.append(f"{passive} passive")
        if len(self.pinned):
            parts.append(f"{len(self.pinned)} pinned nodes")
        name = f"{self.name!r}, " if self.name else ""
        return f"Robot({name}{', '.join(parts)})"

    @property
    def num_nodes(self) -> int:
        """n, the number of nodes."""
        return len(self.node_names)

    @property
    def num_cables(self) -> int:
        """s, the number of cables."""
        return len(self.cables)

    @property
    def num_bars(self) -> int:
        """r, the number of bars."""
        return int(self.bar_nodes.shape[0])

    @property
    def num_bodies(self) -> int:
        """Number of bodies, anchored ones included."""
        return len(self.bodies)

    @property
    def free_bodies(self) -> IntArray:
        """Indices of the bodies that are balanced (not anchored), shape (b,)."""
        out: IntArray = self._free_bodies  # type: ignore[attr-defined]
        return out

    @property
    def node_starts(self) -> IntArray:
        """Where each body's nodes start in node order, then n: shape
        (num_bodies + 1,); body k's nodes are node_starts[k] to
        node_starts[k + 1] - 1 (nodes are numbered body by body)."""
        out: IntArray = self._node_starts  # type: ignore[attr-defined]
        return out

    @property
    def eta(self) -> IntArray:
        """Nodes per balanced body, shape (b,) (the paper's eta after anchor removal)."""
        out: IntArray = self._eta  # type: ignore[attr-defined]
        return out

    @property
    def pose_size(self) -> int:
        """Entries of one body pose: 3 in 2D, 6 in 3D."""
        return 3 if self.dimension == 2 else 6

    # -------------------------------------------------------------- look-ups
    def warn_anchored_loads(
        self, forces: FloatArray, what: str, stacklevel: int = 3
    ) -> None:
        """Warn (:class:`LoadIgnoredWarning`, naming the nodes) where
        `forces`, shape (..., n, d), puts a force on a node of an anchored
        body: an anchored body holds itself, so the force changes nothing.
        """
        anchored = np.repeat(
            [b.anchored for b in self.bodies], [len(b.node_names) for b in self.bodies]
        )
        if not anchored.any():
            return
        loaded = np.any(
            forces != 0,
            axis=tuple(i for i in range(forces.ndim) if i != forces.ndim - 2),
        )
        hit = np.flatnonzero(anchored & loaded)
        if hit.size:
            names = [f"{b.name}.{node}" for b in self.bodies for node in b.node_names]
            warnings.warn(
                f"{what} puts forces on nodes of anchored bodies"
                f" {[names[int(j)] for j in hit]}: an anchored body holds itself,"
                " so they change no tension and are left out",
                LoadIgnoredWarning,
                stacklevel=stacklevel,
            )

    def node_index(self, ref: Any, where: str = "node") -> int:
        """Global 0-based index of a node given as ``"body.node"`` or ``(body, node)``.

        Raises
        ------
        ModelError
            If the reference is malformed or names no node; the message
            suggests the closest names.
        """
        index: dict[tuple[str, str], int] = self._index  # type: ignore[attr-defined]
        if isinstance(ref, str):
            parts = ref.split(".")
            if len(parts) != 2:
                raise ModelError(f"{where}: expected 'body.node', got {ref!r}")
            key = (parts[0], parts[1])
        elif (
            isinstance(ref, Sequence)
            and len(ref) == 2
            and all(isinstance(p, str) for p in ref)
        ):
            key = (ref[0], ref[1])
        else:
            raise ModelError(
                f"{where}: expected 'body.node' or (body, node), got {ref!r}"
            )
        if key not in index:
            if key[0] not in self._body_index:  # type: ignore[attr-defined]
                bodies = list(self._body_index)  # type: ignore[attr-defined]
                raise ModelError(
                    f"{where}: unknown body {key[0]!r}{did_you_mean(key[0], bodies, cutoff=0.5)}"
                )
            nodes = [f"{b}.{n}" for (b, n) in index if b == key[0]]
            raise ModelError(
                f"{where}: body {key[0]!r} has no node {key[1]!r}"
                f"{did_you_mean('.'.join(key), nodes, cutoff=0.5)}"
            )
        return index[key]

    def body_index(self, name: str) -> int:
        """Index of the body called `name`."""
        try:
            return int(self._body_index[name])  # type: ignore[attr-defined]
        except KeyError:
            raise ModelError(
                f"unknown body {name!r}{did_you_mean(name, self._body_index, cutoff=0.5)}"  # type: ignore[attr-defined]
            ) from None

    def with_stiffness(self, stiffness: float | None) -> Robot:
        """This robot with `stiffness` given to every cable that has none.

        Parameters
        ----------
        stiffness : float or None
            In N/m; None gives the robot as it is.

        Returns
        -------
        Robot
            A new robot where a cable lacked a stiffness, else this one.

        Raises
        ------
        ModelError
            Where `stiffness` is not a number > 0.
        """
        k = _check_optional_positive(stiffness, "stiffness", allow_zero=False)
        if k is None or all(c.stiffness is not None for c in self.cables):
            return self
        cables = [
            c if c.stiffness is not None else dataclasses.replace(c, stiffness=k)
            for c in self.cables
        ]
        return dataclasses.replace(self, cables=cables)

    # ----------------------------------------------------------------- poses
    def pose_vectors(self, pose: Any, name: str = "pose") -> FloatArray:
        """One pose, in any form :meth:`check_poses` takes, as pose vectors.

        Returns
        -------
        ndarray, shape (num_bodies, 3|6)
            (x, y, gamma) or (x, y, z, phi_x, phi_y, phi_z) per body, m and rad.
        """
        return poses_from_transforms(self.check_poses(pose, name))

    def check_poses(self, poses: Any, name: str = "pose") -> FloatArray:
        """Validate one pose of every body and return homogeneous transforms.

        Parameters
        ----------
        poses : array-like or mapping
            One of: an array of shape (num_bodies, 3|6) of body poses
            (x, y, gamma) or (x, y, z, phi_x, phi_y, phi_z), in m and rad;
            the same flattened, shape (num_bodies * (3|6),) like the original's
            xi; a sequence with one entry per body, each a pose vector, a
            homogeneous transform of shape (d+1, d+1), or a pair
            (translation (d,), rotation matrix (d, d)); or a mapping of body
            name to such an entry (anchored bodies left out of a mapping get
            the identity pose, so their nodes stay where they were given).

        Returns
        -------
        ndarray, shape (num_bodies, d + 1, d + 1)
        """
        d, p, nb = self.dimension, self.pose_size, self.num_bodies
        if isinstance(poses, Mapping):
            missing = [
                b.name for b in self.bodies if b.name not in poses and not b.anchored
            ]
            extra = [k for k in poses if k not in self._body_index]  # type: ignore[attr-defined]
            if extra:
                raise ModelError(
                    f"`{name}` names unknown body {extra[0]!r}"
                    f"{did_you_mean(str(extra[0]), self._body_index, cutoff=0.5)}"  # type: ignore[attr-defined]
                )
            if missing:
                raise ModelError(
                    f"`{name}` has no pose for bodies {missing} (only anchored bodies may be"
                    " left out of a mapping)"
                )
            # an anchored body left out of a mapping stays where its nodes are given
            entries = [poses.get(b.name, np.zeros(p)) for b in self.bodies]
        else:
            try:
                arr = as_floats(poses, f"`{name}`")
            except ModelError:
                raise
            except (TypeError, ValueError):
                arr = None
            if arr is not None and arr.shape == (nb * p,):
                arr = arr.reshape(nb, p)
            if arr is not None and arr.shape == (nb, p) and np.isfinite(arr).all():
                return transforms_from_poses(arr)  # the common case, vectorised
            if arr is not None and arr.shape == (nb, p):
                entries = list(arr)
            elif arr is not None and arr.shape == (nb, d + 1, d + 1):
                entries = list(arr)
            elif (
                isinstance(poses, Sequence)
                and not isinstance(poses, str)
                and len(poses) == nb
            ):
                entries = list(poses)
            else:
                shape = arr.shape if arr is not None else type(poses).__name__
                raise ModelError(
                    f"`{name}` must have shape ({nb}, {p}) (one {d}D pose per body) or"
                    f" ({nb * p},), got {shape}"
                )
        out = np.empty((nb, d + 1, d + 1))
        for k, entry in enumerate(entries):
            where = f"`{name}` of body {self.bodies[k].name!r}"
            if (
                isinstance(entry, tuple | list)
                and len(entry) == 2
                and np.ndim(entry[1]) == 2
            ):
                entry = _transform_from_pair(entry, d, where)
            try:
                e = as_floats(entry, where)
            except ModelError:
                raise
            except (TypeError, ValueError) as err:
                raise ModelError(f"{where} must be numbers, got {entry!r}") from err
            if not np.all(np.isfinite(e)):
                raise ModelError(f"{where} must be finite, got {e.tolist()}")
            if e.shape == (p,):
                out[k] = transform_from_pose(e)
            elif e.shape == (d + 1, d + 1):
                try:
                    check_rotation_matrix(e[:d, :d], name=where)
                except ValueError as err:
                    raise ModelError(str(err)) from None
                if not np.allclose(e[d], np.eye(d + 1)[d]):
                    raise ModelError(
                        f"{where}: last row of a homogeneous transform must be {np.eye(d + 1)[d].tolist()}"
                    )
                out[k] = e
            else:
                raise ModelError(
                    f"{where} must be a pose of {p} numbers or a ({d + 1}, {d + 1}) transform,"
                    f" got shape {e.shape}"
                )
        return out

    def node_coordinates(self, pose: Any) -> FloatArray:
        """World coordinates of every node in m, shape (n, d), for one pose.

        Examples
        --------
        >>> import tiso
        >>> robot = tiso.load_example("spine2d-single").robot
        >>> robot.node_coordinates([[0, 0, 0], [0.1524, 0, 0]]).shape
        (8, 2)
        """
        return self._coordinates_from_transforms(self.check_poses(pose))

    def _coordinates_from_transforms(self, T: FloatArray) -> FloatArray:
        d = self.dimension
        b = self.body_of_node
        local = self._local_coordinates  # type: ignore[attr-defined]
        # x = R local + t for every node at once, R and t of the node's body
        out: FloatArray = np.einsum("nij,nj->ni", T[b, :d, :d], local) + T[b, :d, d]
        return out

    def cable_lengths(self, pose: Any) -> FloatArray:
        """Length of every cable in m, shape (s,), for one pose."""
        return self.lengths_from_coordinates(self.node_coordinates(pose))

    def lengths_from_coordinates(self, X: FloatArray) -> FloatArray:
        """Cable lengths in m, shape (s,), for node coordinates X, shape (n, d)."""
        ell: FloatArray = np.linalg.norm(
            X[self.cable_nodes[:, 0]] - X[self.cable_nodes[:, 1]], axis=1
        )
        return ell

    def check_cable_lengths(self, X: FloatArray) -> FloatArray:
        """Cable lengths for node coordinates X; raise PoseError on a zero length.

        A length is zero when it is below rounding of its own ends'
        coordinates (1e-12 of their size), so that a node far away does not
        make the other cables' lengths "zero".
        """
        ell = self.lengths_from_coordinates(X)
        ends = np.abs(X[self.cable_nodes]).max(axis=(1, 2), initial=0.0)
        bad = np.flatnonzero(ell <= 1e-12 * np.maximum(ends, 1e-300))
        if bad.size:
            names = listed((repr(self.cable_names[i]) for i in bad), 5)
            raise PoseError(
                f"cable(s) {names} have zero length in this pose: their end nodes coincide"
            )
        return ell


def _check_unique(names: list[str], what: str) -> None:
    seen: set[str] = set()
    for i, n in enumerate(names):
        if n in seen:
            raise ModelError(f"duplicate {what} name {n!r} (at {_plural(what)}[{i}])")
        seen.add(n)


def _plural(what: str) -> str:
    return {"body": "bodies"}.get(what, what + "s")


def _transform_from_pair(entry: Sequence[Any], d: int, where: str) -> FloatArray:
    """Homogeneous transform from (translation (d,), rotation matrix (d, d))."""
    try:
        t = np.asarray(entry[0], dtype=float)
        R = np.asarray(entry[1], dtype=float)
    except (TypeError, ValueError) as err:
        raise ModelError(f"{where}: (translation, rotation) must be numbers") from err
    if t.shape != (d,) or R.shape != (d, d):
        raise ModelError(
            f"{where}: a (translation, rotation) pair needs shapes ({d},) and ({d}, {d}),"
            f" got {t.shape} and {R.shape}"
        )
    T = np.eye(d + 1)
    T[:d, :d] = R
    T[:d, d] = t
    return T
