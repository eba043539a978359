"""Synthetic vertebra chains and the sparse build of A_b."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import tiso
from tiso.robots.chain import chain_example, chain_poses, vertebra_chain


@pytest.mark.parametrize(("dim", "per"), [(2, 4), (3, 8)])
def test_chain_sizes(dim: int, per: int) -> None:
    robot = vertebra_chain(7, dim, total_mass=2.0)
    assert robot.num_cables == per * 7
    assert robot.num_bodies == 8 and robot.free_bodies.size == 7
    assert robot.bodies[0].anchored
    free = np.isin(robot.body_of_node, robot.free_bodies)
    assert robot.node_masses[free].sum() == pytest.approx(2.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_chain_bend_is_uniform(dim: int) -> None:
    """Every neighbouring pair is bent by the same angle at the same distance."""
    poses = chain_poses(6, dim, [0.0, np.pi / 5])
    straight, bent = poses
    assert np.allclose(np.diff(straight[:, 0]), straight[1, 0])
    angle = bent[:, 2] if dim == 2 else -bent[:, 4]
    assert np.allclose(np.diff(angle), np.pi / 5 / 6)
    pos = bent[:, :2] if dim == 2 else bent[:, [0, 2]]
    gaps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    assert np.allclose(gaps, gaps[0]) and gaps[0] < straight[1, 0]  # chords


@pytest.mark.parametrize("dim", [2, 3])
def test_chain_is_feasible_and_bounds_bind(dim: int) -> None:
    ex = chain_example(12, dim, num_poses=3)
    traj = ex.solve()
    assert traj.success
    bound = sum(a != "" for a in traj.active_bounds[-1])
    assert 0 < bound < ex.robot.num_cables


def test_chain_rejects_bad_sizes() -> None:
    with pytest.raises(tiso.ModelError, match="`num_bodies`"):
        vertebra_chain(0)
    with pytest.raises(tiso.ModelError, match="`dimension`"):
        vertebra_chain(3, dimension=4)
    with pytest.raises(tiso.ModelError, match="`bends`"):
        chain_poses(3, 2, [np.nan])


@pytest.mark.parametrize("dim", [2, 3])
def test_sparse_balance_matrix_equals_dense(dim: int) -> None:
    ex = chain_example(9, dim)
    dense = tiso.build_inverse_statics(ex.robot, ex.poses[0], sparse=False)
    sparse = tiso.build_inverse_statics(ex.robot, ex.poses[0], sparse=True)
    A, b = dense.A_b, dense.p_b
    S, b2 = sparse.A_b, sparse.p_b
    assert sp.issparse(S)
    np.testing.assert_array_equal(S.toarray(), A)
    np.testing.assert_array_equal(b2, b)
    # nonzeros grow with the cables: 2 ends x (d + moment components) each
    assert S.nnz <= 2 * ex.robot.num_cables * (3 if dim == 2 else 6)


def test_sparse_build_and_solve_equal_dense() -> None:
    ex = chain_example(30, 3)
    dense = tiso.build_inverse_statics(
        ex.robot, ex.poses[0], sparse=False, **ex.options
    )
    sparse = tiso.build_inverse_statics(
        ex.robot, ex.poses[0], sparse=True, **ex.options
    )
    assert isinstance(dense.A_b, np.ndarray) and sp.issparse(sparse.A_b)
    a, b = tiso.solve_problem(dense), tiso.solve_problem(sparse)
    scale = np.abs(a.force_densities).max()
    assert np.abs(a.force_densities - b.force_densities).max() <= 1e-9 * scale
    assert a.active_bounds == b.active_bounds
    assert b.relative_residual < 1e-9
    with pytest.raises(tiso.ModelError, match="`sparse`"):
        tiso.build_inverse_statics(ex.robot, ex.poses[0], sparse="yes")


def test_sparse_is_the_default_for_large_robots() -> None:
    ex = chain_example(tiso.problem.SPARSE_MIN_CABLES // 8 + 1, 3)
    problem = tiso.build_inverse_statics(ex.robot, ex.poses[0], **ex.options)
    assert sp.issparse(problem.A_b)
    small = chain_example(10, 3)
    problem = tiso.build_inverse_statics(small.robot, small.poses[0], **small.options)
    assert isinstance(problem.A_b, np.ndarray)
