"""A point mass held by cables to fixed anchors (EXAMPLES.md 6.4).

The original solves these with its nodal method (invkin_core_3d_anchorless);
here the particle is a one-node body, which gives the same equations (its
moment rows vanish).
"""

from __future__ import annotations

import numpy as np

from ..model import Body, Cable, Robot
from ._example import Example


def build(
    anchors: list[tuple[float, float, float]],
    stiffness: list[float],
    mass: float,
    **kw: object,
) -> Robot:
    """A particle ``particle.p`` and anchors ``frame.a1..aN``, cable ``ci`` to anchor i."""
    frame = Body(
        "frame", {f"a{i + 1}": p for i, p in enumerate(anchors)}, anchored=True
    )
    particle = Body.point("particle", (0.0, 0.0, 0.0), mass=mass)
    cables = [
        Cable(f"c{i + 1}", "particle.p", f"frame.a{i + 1}", stiffness=k)
        for i, k in enumerate(stiffness)
    ]
    return Robot([particle, frame], cables, **kw)  # type: ignore[arg-type]


def _pose(position: tuple[float, float, float]) -> np.ndarray:
    return np.array([[[*position, 0.0, 0.0, 0.0], [0.0] * 6]])


def box() -> Example:
    """A 4 kg particle in a unit cube held by its 8 corners, c = 12 N/m (particle_3d_box)."""
    corners = [
        (0, 0, 0),
        (0, 0, 1),
        (0, 1, 1),
        (0, 1, 0),
        (1, 0, 0),
        (1, 0, 1),
        (1, 1, 1),
        (1, 1, 0),
    ]
    robot = build(
        [(float(a), float(b), float(c)) for (a, b, c) in corners],
        [300, 1500, 150, 80, 180, 900, 1000, 470],
        4.0,
        name="particle-box",
    )
    return Example(
        "particle-box",
        "point mass held by 8 cables to the corners of a cube",
        robot,
        _pose((0.15, 0.2, 0.7)),
        {"objective": "2-norm", "min_force_density": 12.0},
        source="particle_3d_box.m",
    )


def fourcable() -> Example:
    """A 0.495 kg particle held by four cables, c = 1 N/m (particle_3d_fourcable)."""
    anchors = [(0.0, 0.2, 0.2), (0.0, 0.2, -0.2), (-0.2, -0.2, 0.0), (0.2, -0.2, 0.0)]
    robot = build(anchors, [300, 100, 150, 350], 0.495, name="particle-fourcable")
    return Example(
        "particle-fourcable",
        "point mass held by four cables",
        robot,
        _pose((0.05, 0.05, 0.05)),
        {"objective": "2-norm", "min_force_density": 1.0},
        source="particle_3d_fourcable.m",
    )
