"""Pose generators of the original tiso's examples (EXAMPLES.md section 5).

Each returns body poses as an array: one pose ``(num_bodies, 3|6)`` or a
trajectory ``(T, num_bodies, 3|6)``, in m and rad, ready for
:func:`tiso.solve_trajectory`. They reproduce the original functions
exactly, including the quirks that shaped its examples (noted per function).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ._typing import FloatArray
from .rotations import matrix_from_angle

__all__ = [
    "arc_x_3d",
    "arc_x_steps_3d",
    "bend_chain_2d",
    "bend_two_bodies_2d",
    "straight_chain_3d",
]


def bend_two_bodies_2d(
    start: ArrayLike,
    angle0: float,
    sweep_min: float,
    sweep_max: float,
    center: ArrayLike,
    num_poses: int,
) -> FloatArray:
    """Body 1 fixed at (0, 0, angle0); body 2 rotated about `center` (trajBend2b_2d).

    Body 2's position is Rot(beta) (start - center) + center and its angle
    angle0 + beta, with beta = linspace(sweep_min, sweep_max, num_poses).

    Returns
    -------
    ndarray, shape (num_poses, 2, 3)
    """
    t0 = np.asarray(start, dtype=float)
    c = np.asarray(center, dtype=float)
    out = np.zeros((num_poses, 2, 3))
    out[:, 0, 2] = angle0
    for t, beta in enumerate(np.linspace(sweep_min, sweep_max, num_poses)):
        out[t, 1, :2] = matrix_from_angle(beta) @ (t0 - c) + c
        out[t, 1, 2] = angle0 + beta
    return out


def bend_chain_2d(
    step: ArrayLike,
    angle0: float,
    sweep_min: float,
    sweep_max: float,
    center: ArrayLike,
    num_poses: int,
    num_bodies: int,
    ratio: float = 0.8,
) -> FloatArray:
    """A chain bending about `center` (trajBendMultiBody_2d).

    Body 1 stays at (0, 0, angle0). Body k (k = 2..num_bodies) sweeps its
    own angle beta_k over (sweep_min, sweep_max) * ratio**(num_bodies - k)
    and sits at Rot(beta_k) ((k - 1) step - center) + center with angle
    angle0 + beta_k. As in the original, each body uses its own beta_k, so
    the bodies do not lie on one arc.

    Returns
    -------
    ndarray, shape (num_poses, num_bodies, 3)
    """
    t0 = np.asarray(step, dtype=float)
    c = np.asarray(center, dtype=float)
    out = np.zeros((num_poses, num_bodies, 3))
    out[:, 0, 2] = angle0
    for k in range(2, num_bodies + 1):
        f = ratio ** (num_bodies - k)
        for t, beta in enumerate(np.linspace(sweep_min * f, sweep_max * f, num_poses)):
            out[t, k - 1, :2] = matrix_from_angle(beta) @ ((k - 1) * t0 - c) + c
            out[t, k - 1, 2] = angle0 + beta
    return out


def straight_chain_3d(
    step: ArrayLike, rotation: ArrayLike, num_moving: int
) -> FloatArray:
    """A straight chain (trajStraightMultiBody_3d): body k at k * step, k = 0..num_moving.

    Returns
    -------
    ndarray, shape (num_moving + 1, 6)
    """
    t = np.asarray(step, dtype=float)
    rot = np.asarray(rotation, dtype=float)
    return np.array([np.concatenate([k * t, rot]) for k in range(num_moving + 1)])


def arc_x_3d(x0: float, xf: float, height: float, num_bodies: int) -> FloatArray:
    """Bodies on a parabola in the x-z plane (trajArcX_3d), as the original ran it.

    Bodies are spaced evenly in x from x0 to xf; z follows a parabola with apex
    `height` at x = v and each body is turned about y by phi_y = -(x - v)/(2 f).
    Two quirks of the original are kept because its quadruped examples were
    computed with them: the vertex is v = (xf - x0)/2 (right only for x0 = 0,
    as in every example), and phi_y is minus the slope, not minus its arctangent.

    Returns
    -------
    ndarray, shape (num_bodies, 6)
    """
    x = np.linspace(x0, xf, num_bodies)
    v = (xf - x0) / 2.0
    if height == 0:  # the original's IEEE arithmetic gives f = -inf, so z = phi_y = 0
        z = np.zeros_like(x)
        phi_y = np.zeros_like(x)
    else:
        f = -((x0 - v) ** 2) / (4.0 * height)
        z = (x - v) ** 2 / (4.0 * f) + height
        phi_y = -(x - v) / (2.0 * f)
    out = np.zeros((num_bodies, 6))
    out[:, 0] = x
    out[:, 2] = z
    out[:, 4] = phi_y
    return out


def arc_x_steps_3d(
    x0: float,
    xf: float,
    height0: float,
    height_final: float,
    num_bodies: int,
    num_poses: int,
) -> FloatArray:
    """A sequence of :func:`arc_x_3d` with heights linspace(height0, height_final).

    Returns
    -------
    ndarray, shape (num_poses, num_bodies, 6)
    """
    return np.array(
        [
            arc_x_3d(x0, xf, h, num_bodies)
            for h in np.linspace(height0, height_final, num_poses)
        ]
    )
