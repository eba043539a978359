"""Synthetic vertebra chains of any length, for scaling studies and benchmarks.

A chain is an anchored base vertebra ``v0`` followed by `num_bodies` free
vertebrae ``v1 .. vN``, the spines' vertebrae of the original examples
(the 2D "Y" with four cables per pair, the 3D tetrahedral cross with eight),
so a chain has s = 4N (2D) or 8N (3D) cables and 3N or 6N equilibrium rows.

The chain lies along +x and bends in the vertical plane: vertebra k sits on
a circular arc through the base, turned by k/N of the bend angle, so every
pair of neighbours is bent by the same amount (a bend, not a rotation of the
whole chain about the origin). By default the vertebrae weigh 1/N² kg each,
so that the moment of the weight about the base, and with it the largest
tension, stays the same however long the chain: the stretch of every cable
stays small against its length and a rest length >= 0 is always possible.

Examples
--------
>>> from tiso.robots.chain import chain_example
>>> ex = chain_example(10, dimension=3, num_poses=5)
>>> ex.robot.num_cables, ex.poses.shape
(80, (5, 11, 6))
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._typing import FloatArray
from ..exceptions import ModelError
from ..model import Cable, Robot
from . import spine_2d, spine_3d
from ._example import Example

__all__ = ["chain_example", "chain_poses", "vertebra_chain"]

#: Distance between neighbouring vertebrae along the chain, m.
SPACING = {2: 1.5 * spine_2d.BAR_END, 3: 0.375}
#: Cable stiffness, N/m.
STIFFNESS = {2: spine_2d.KAPPA, 3: 1000.0}


def _check_size(num_bodies: object, dimension: object) -> tuple[int, int]:
    if dimension not in (2, 3) or isinstance(dimension, bool):
        raise ModelError(f"`dimension` must be 2 or 3, got {dimension!r}")
    if (
        isinstance(num_bodies, bool)
        or not isinstance(num_bodies, int | np.integer)
        or num_bodies < 1
    ):
        raise ModelError(
            f"`num_bodies` must be a whole number >= 1 (free vertebrae), got {num_bodies!r}"
        )
    return int(num_bodies), int(dimension)


def vertebra_chain(
    num_bodies: int,
    dimension: int = 3,
    *,
    total_mass: float | None = None,
    stiffness: float | None = None,
) -> Robot:
    """An anchored base and `num_bodies` free vertebrae, cabled like the spines.

    Parameters
    ----------
    num_bodies : int
        N, the number of free vertebrae (the chain has N + 1 bodies).
    dimension : {2, 3}
    total_mass : float, optional
        Mass of all free vertebrae together, kg (each gets total_mass / N);
        default 1 / N.
    stiffness : float, optional
        Cable stiffness in N/m (default 838.9 in 2D, the spine's, and 1000 in 3D).

    Returns
    -------
    Robot
        s = 4N (2D) or 8N (3D) cables.
    """
    n, d = _check_size(num_bodies, dimension)
    kappa = STIFFNESS[d] if stiffness is None else float(stiffness)
    mass = (1.0 / n if total_mass is None else float(total_mass)) / n
    if d == 2:
        bodies = [
            spine_2d.vertebra(f"v{k}", anchored=k == 0, mass=mass) for k in range(n + 1)
        ]
        cables = [
            Cable(f"{label}{k}", f"v{k - 1}.{a}", f"v{k}.{b}", stiffness=kappa)
            for k in range(1, n + 1)
            for (label, a, b) in spine_2d.CABLE_SET
        ]
    else:
        frame = spine_3d.horizontal_frame(spine_3d.BAR_END)
        bodies = [
            spine_3d.vertebra(f"v{k}", frame, mass=mass, anchored=k == 0)
            for k in range(n + 1)
        ]
        cables = [
            c
            for k in range(1, n + 1)
            for c in spine_3d.cable_set(k, f"v{k - 1}", f"v{k}", stiffness=kappa)
        ]
    return Robot(bodies, cables, name=f"chain{d}d-{n}")


def chain_poses(num_bodies: int, dimension: int, bends: ArrayLike) -> FloatArray:
    """Poses of a chain bent upward by each total angle in `bends` (rad).

    Vertebra k lies on the arc of length k * spacing that leaves the base
    along +x, turned by k / N of the bend.

    Returns
    -------
    ndarray, shape (T, N + 1, 3) in 2D or (T, N + 1, 6) in 3D
    """
    n, d = _check_size(num_bodies, dimension)
    theta = np.atleast_1d(np.asarray(bends, dtype=float))
    if theta.ndim != 1 or not np.all(np.isfinite(theta)):
        raise ModelError(f"`bends` must be finite angles, shape (T,), got {bends!r}")
    k = np.arange(n + 1) / n  # fraction along the chain
    length = n * SPACING[d]
    a = theta[:, None] * k[None, :]  # (T, N+1) turn of each vertebra
    small = np.abs(theta) < 1e-9
    safe = np.where(small, 1.0, theta)[:, None]
    # arc through the origin leaving along +x: (sin a, 1 - cos a) * L / theta
    x = np.where(small[:, None], k * length, np.sin(a) * length / safe)
    h = np.where(small[:, None], 0.0, (1.0 - np.cos(a)) * length / safe)
    out = np.zeros((theta.size, n + 1, 3 if d == 2 else 6))
    out[..., 0] = x
    if d == 2:
        out[..., 1] = h
        out[..., 2] = a - np.pi / 2  # the spine's vertebra frame, turned by -pi/2
    else:
        out[..., 2] = h
        out[..., 4] = -a  # upward bend in the x-z plane: a turn about -y
    return out


def chain_example(
    num_bodies: int,
    dimension: int = 3,
    *,
    num_poses: int = 1,
    bend: float = np.pi / 6,
    total_mass: float | None = None,
) -> Example:
    """A chain and a motion bending it from straight to `bend` (rad) in `num_poses` poses.

    With one pose, the chain is bent by `bend`. Options: energy objective,
    c = 0.5 N/m (every cable taut), rest lengths >= 0.
    """
    n, d = _check_size(num_bodies, dimension)
    robot = vertebra_chain(n, d, total_mass=total_mass)
    bends = [bend] if num_poses == 1 else np.linspace(0.0, bend, num_poses)
    return Example(
        robot.name,
        f"{d}D chain of {n} free vertebrae, {num_poses} pose(s)",
        robot,
        chain_poses(n, d, bends),
        {"objective": "energy", "min_force_density": 0.5, "min_rest_length": 0.0},
        source="synthetic (tiso.robots.chain)",
    )
