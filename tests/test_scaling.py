"""Units do not matter: scaling lengths and masses scales the answer as physics says.

With lengths times L and masses times M, forces scale by M, force densities
by M/L, rest lengths by L (with stiffness times M/L); the active bounds stay.
This holds only if every tolerance in the solver is relative.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import tiso


def scaled_example(ex: tiso.Example, L: float, M: float):
    r = ex.robot
    bodies = [
        tiso.Body(
            b.name,
            {
                n: tuple(L * c)
                for n, c in zip(b.node_names, b.local_coordinates, strict=True)
            },
            bars=b.bars,
            masses={n: M * m for n, m in zip(b.node_names, b.node_masses, strict=True)},
            anchored=b.anchored,
        )
        for b in r.bodies
    ]
    cables = [
        tiso.Cable(
            c.name,
            c.start,
            c.end,
            stiffness=None if c.stiffness is None else c.stiffness * M / L,
        )
        for c in r.cables
    ]
    robot = tiso.Robot(
        bodies,
        cables,
        pinned=list(r.pinned),
        frictionless=r.frictionless,
        equal_reactions=[list(g) for g in r.equal_reactions],
    )
    poses = np.array(ex.poses, dtype=float)
    poses[..., : r.dimension] *= L
    opts = dict(ex.options)
    opts["min_force_density"] = opts.get("min_force_density", 0.0) * M / L
    if "min_rest_length" in opts:
        opts["min_rest_length"] *= L
    return robot, poses, opts


@pytest.mark.parametrize("name", tiso.EXAMPLE_NAMES)
@pytest.mark.parametrize("L, M", [(1e-3, 1.0), (1e3, 1e-4), (1.0, 1e-7), (1e2, 1e4)])
def test_solutions_scale_with_units(name, L, M):
    ex = tiso.load_example(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
        ref = ex.solve()
        robot, poses, opts = scaled_example(ex, L, M)
        got = tiso.solve_trajectory(robot, poses, **opts)
    assert got.success, got.messages
    np.testing.assert_allclose(
        got.tensions,
        M * ref.tensions,
        rtol=1e-8,
        atol=1e-10 * M * np.abs(ref.tensions).max(),
    )
    np.testing.assert_allclose(
        got.force_densities,
        M / L * ref.force_densities,
        rtol=1e-8,
        atol=1e-10 * M / L * np.abs(ref.force_densities).max(),
    )
    if not np.isnan(ref.rest_lengths).all():
        np.testing.assert_allclose(got.rest_lengths, L * ref.rest_lengths, rtol=1e-8)
    assert got.active_bounds == ref.active_bounds


@pytest.mark.parametrize("scale", [1e-10, 1e-4, 1.0, 1e6])
def test_infeasibility_is_found_at_any_scale(scale):
    """The hardware rig with a 1 N tension limit has no solution, in any units."""
    ex = tiso.load_example("spine2d-hardware")
    robot, poses, opts = scaled_example(ex, 1.0, scale)
    with pytest.raises(tiso.InfeasibleError, match="maximum tension") as err:
        tiso.solve_inverse_statics(robot, poses[0], **opts, max_tension=1.0 * scale)
    assert err.value.kind == "bounds"
