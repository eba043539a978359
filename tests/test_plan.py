"""Plans (tiso.plan): a robot and its options, packed once for the kernel.

Plans are cached by the options' values, so a control loop pays for the
checks once; the cache must never serve a plan for other values (an
option array changed in place), nor grow without bound.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import tiso
from tiso import plan as plans
from tiso.plan import plan_for


def test_plans_are_cached_by_value_and_read_only() -> None:
    ex = tiso.load_example("quadruped-bending")
    o = ex.options
    a = plan_for(ex.robot, **o)
    b = plan_for(ex.robot, **dict(o, min_force_density=float(o["min_force_density"])))
    c = plan_for(ex.robot, **dict(o, min_force_density=np.full(32, 25.0)))
    d = plan_for(ex.robot, **dict(o, min_force_density=np.full(32, 25.0)))
    assert a is b and c is d and a is not c
    for arr in (a.stiffness, a.min_force_density, a.max_tension, a.weights):
        assert arr.flags.writeable is False
    assert a.arrays[0].flags.writeable is False
    np.testing.assert_array_equal(a.min_force_density, c.min_force_density)
    other = tiso.load_example("quadruped-bending").robot  # an equal robot, new
    assert plan_for(other, **o) is not a


def test_a_full_weight_matrix_is_not_diagonal() -> None:
    ex = tiso.load_example("quadruped-bending")
    R = np.ones((32, 32)) + np.eye(32)
    plan = plan_for(ex.robot, objective=R, min_force_density=25.0)
    assert not plan.diagonal and plan.objective == "weights"
    diag = plan_for(ex.robot, objective=np.diag(np.arange(1.0, 33.0)))
    assert diag.diagonal and diag.weights.shape == (32,)
    sol = tiso.solve_inverse_statics(
        ex.robot, ex.poses[0], objective=R, min_force_density=25.0
    )
    assert sol.solver == "daqp" and max(sol.checks.values()) <= 1e-9
    with pytest.raises(tiso.ModelError, match="needs a diagonal objective"):
        tiso.solve_inverse_statics(
            ex.robot,
            ex.poses[0],
            objective=R,
            min_force_density=25.0,
            solver="active-set",
        )


def test_an_option_object_changed_in_place_is_read_again() -> None:
    class Limit:
        def __init__(self, v: np.ndarray) -> None:
            self.v = v

        def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
            return np.asarray(self.v, dtype=dtype)

    ex = tiso.load_example("spine2d-bending")
    lim = Limit(np.full(16, 0.5))
    tiso.solve_inverse_statics(ex.robot, ex.poses[5], min_force_density=lim)
    lim.v[:] = 5.0
    sol = tiso.solve_inverse_statics(ex.robot, ex.poses[5], min_force_density=lim)
    assert sol.force_densities.min() >= 5.0 * (1 - 1e-12)
    np.testing.assert_array_equal(sol.problem.min_force_density, 5.0)
    arr = np.full(16, 0.5)  # a plain array, too
    tiso.solve_inverse_statics(ex.robot, ex.poses[5], min_force_density=arr)
    arr[:] = 4.0
    sol = tiso.solve_inverse_statics(ex.robot, ex.poses[5], min_force_density=arr)
    np.testing.assert_array_equal(sol.problem.min_force_density, 4.0)


def test_many_option_sets_keep_the_cache_bounded() -> None:
    ex = tiso.load_example("spine2d-hardware")
    for k in range(45):
        c = np.full(4, 0.5 + 0.01 * k)
        sol = tiso.solve_inverse_statics(
            ex.robot, ex.poses[0], **dict(ex.options, min_force_density=c)
        )
        assert sol.force_densities.min() >= c[0] * (1 - 1e-12)
        np.testing.assert_array_equal(sol.problem.min_force_density, c)
    assert len(plans._plans(ex.robot)) <= 32


def test_malformed_options_are_model_errors() -> None:
    ex = tiso.load_example("spine2d-bending")
    for kwargs, match in (
        ({"min_force_density": -1.0}, "min_force_density must be >= 0"),
        ({"min_force_density": [1.0, 2.0]}, "must be a scalar or have shape"),
        ({"max_tension": 0.0}, "max_tension must be > 0"),
        ({"min_rest_length": np.nan * np.ones(3)}, "must be a scalar or have shape"),
        ({"objective": "1-norm"}, "`objective` must be one of"),
        ({"objective": {"a": 1}}, "weights must be numbers"),
        ({"moment_reference": "hip"}, "`moment_reference` must be one of"),
        ({"min_force_density": [[1.0]]}, "must be a scalar or have shape"),
    ):
        with pytest.raises(tiso.ModelError, match=match):
            plan_for(ex.robot, **kwargs)


@pytest.mark.parametrize("name", tiso.EXAMPLE_NAMES)
def test_node_starts_are_where_each_bodys_nodes_begin(name: str) -> None:
    """Robot.node_starts (what the plan and the MuJoCo side read a body's
    nodes by) against body_of_node and each body's own node count."""
    robot = tiso.load_example(name).robot
    starts = robot.node_starts
    assert starts.shape == (robot.num_bodies + 1,)
    assert starts[0] == 0 and starts[-1] == robot.num_nodes
    np.testing.assert_array_equal(
        np.diff(starts), [len(b.node_names) for b in robot.bodies]
    )
    np.testing.assert_array_equal(
        np.repeat(np.arange(robot.num_bodies), np.diff(starts)), robot.body_of_node
    )
    assert starts.flags.writeable is False
