"""tiso: inverse statics optimization for compound tensegrity robots.

Given a pose of every rigid body, find the cable force densities that hold
every body in force and moment equilibrium, keep every cable taut and every
rest length above its minimum, with the least elastic energy.

>>> import tiso
>>> ex = tiso.load_example("quadruped-bending")
>>> traj = ex.solve()
>>> traj.success, traj.tensions.shape
(True, (20, 32))
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from . import compat, generators
from ._version import __version__
from .exceptions import (
    FileError,
    InfeasibleError,
    LoadIgnoredWarning,
    ModelError,
    PoseError,
    ReactionsNotUniqueWarning,
    SolverError,
    StiffnessError,
    TensegrityError,
    TrajectoryError,
    UnitWarning,
)
from .model import Actuator, Body, Cable, Robot
from .motors import MotorCommands, motor_commands
from .problem import StaticsProblem, build_inverse_statics
from .robots import EXAMPLE_NAMES, Example, list_examples, load_example
from .rotations import (
    euler_zyx_from_matrix,
    matrix_from_euler_zyx,
    pose_from_transform,
    transform_from_pose,
)
from .solution import StaticsSolution
from .solve import solve_inverse_statics, solve_problem
from .statics import StaticsMatrices, pinned_reactions, statics_matrices
from .trajectory import TrajectorySolution, solve_trajectory

__all__ = [
    "EXAMPLE_NAMES",
    "ActuationChoice",
    "Actuator",
    "AuditReport",
    "Body",
    "Cable",
    "Example",
    "FileError",
    "ForwardSolution",
    "InfeasibleError",
    "ModelError",
    "ModelReport",
    "MonteCarloResult",
    "MotorCommands",
    "PoseCheck",
    "PoseError",
    "LoadIgnoredWarning",
    "ReactionsNotUniqueWarning",
    "UnitWarning",
    "Robot",
    "SolverError",
    "StiffnessError",
    "StaticsMatrices",
    "StaticsProblem",
    "StaticsSolution",
    "TensegrityError",
    "TrajectoryError",
    "TrajectorySolution",
    "VerifyReport",
    "__version__",
    "animate",
    "audit",
    "build_inverse_statics",
    "check_robot",
    "choose_actuated",
    "compat",
    "euler_zyx_from_matrix",
    "from_mjcf",
    "generators",
    "list_examples",
    "load",
    "load_example",
    "matrix_from_euler_zyx",
    "monte_carlo",
    "motor_commands",
    "open_sweep",
    "paper_figures",
    "pinned_reactions",
    "play_mujoco",
    "plot_active_bounds",
    "plot_mean_path",
    "plot_pose_errors",
    "plot_robot",
    "plot_sweep",
    "plot_tensions",
    "pose_from_transform",
    "robot_schema",
    "save",
    "simulate_mujoco",
    "solve_forward_statics",
    "solve_inverse_statics",
    "solve_problem",
    "solve_trajectory",
    "statics_matrices",
    "sweep",
    "transform_from_pose",
    "verify_solution",
    "write_figures",
    "write_report",
]

# What solving a pose or a motion does not need is imported when first
# used: the robot files (json, tomllib), the MuJoCo side
# (xml.etree), the checks, forward statics, verification, sweeps, the
# figures and the report. `import tiso` loads the solver and the examples
# only (each of these would add 2-15 ms to it).
_LAZY = {
    "load": "files",
    "robot_schema": "files",
    "save": "files",
    "ActuationChoice": "actuation",
    "choose_actuated": "actuation",
    "AuditReport": "audit",
    "audit": "audit",
    "ModelReport": "check",
    "check_robot": "check",
    "ForwardSolution": "forward",
    "solve_forward_statics": "forward",
    "from_mjcf": "mjcf_import",
    "play_mujoco": "mjcf",
    "simulate_mujoco": "mjcf",
    "animate": "plot",
    "paper_figures": "plot",
    "plot_active_bounds": "plot",
    "plot_robot": "plot",
    "plot_sweep": "plot",
    "plot_tensions": "plot",
    "write_figures": "plot",
    "write_report": "report",
    "open_sweep": "sweeps",
    "sweep": "sweeps",
    "MonteCarloResult": "verify",
    "PoseCheck": "verify",
    "VerifyReport": "verify",
    "monte_carlo": "verify",
    "plot_mean_path": "verify",
    "plot_pose_errors": "verify",
    "verify_solution": "verify",
}
#: The modules of those names, and the results' reader and writer
#: (``tiso.io.write_results``), also reachable as attributes (``tiso.verify``).
_LAZY_MODULES = frozenset(_LAZY.values()) | {"io"}

if TYPE_CHECKING:
    from .actuation import ActuationChoice, choose_actuated
    from .audit import AuditReport, audit
    from .check import ModelReport, check_robot
    from .files import load, robot_schema, save
    from .forward import ForwardSolution, solve_forward_statics
    from .mjcf import play_mujoco, simulate_mujoco
    from .mjcf_import import from_mjcf
    from .plot import (
        animate,
        paper_figures,
        plot_active_bounds,
        plot_robot,
        plot_sweep,
        plot_tensions,
        write_figures,
    )
    from .report import write_report
    from .sweeps import open_sweep, sweep
    from .verify import (
        MonteCarloResult,
        PoseCheck,
        VerifyReport,
        monte_carlo,
        plot_mean_path,
        plot_pose_errors,
        verify_solution,
    )


def __getattr__(name: str) -> Any:
    import importlib

    module = _LAZY.get(name)  # (a name first: tiso.audit is the function)
    if module is None:
        if name in _LAZY_MODULES:  # (importing a submodule sets it here too)
            return importlib.import_module(f".{name}", __name__)
        raise AttributeError(f"module 'tiso' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY) | _LAZY_MODULES)
