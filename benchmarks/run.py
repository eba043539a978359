"""Benchmark harness: tiso against the bare solvers and the user's routes.

Run::

    python benchmarks/run.py [--quick [--compiled]] [--out benchmarks/]
                             [--only SECTION,...] [--cap SECONDS]

It times, on the same problems and in one run:

* tiso's public API: a control loop (``solve_inverse_statics(robot, pose,
  **options, compiled=True, warm_start=sol)``, each call from the solution
  of the call before), the same without the warm start, the same with every
  field of the solution and its problem read, and the default (numpy) route;
  robots of 200 cables or more (sparse) by the call as it is;
  ``solve_trajectory`` on the compiled route (``compiled=True``) and on the
  default route, with ``workers=1`` on one core and with every core;
* the floor: DAQP called directly on matrices built, scaled and row-reduced
  before the clock starts (``daqp.solve`` with H = I after scaling, equality
  rows of sense 5), and Clarabel the same way on sparse matrices;
* the route a user would write: cvxpy + CLARABEL, problem built from A_b and
  p_b at every pose (construction counted), and a variant that compiles a
  problem of Parameters once and only sets their values per pose;
* scipy (SLSQP, trust-constr) where the problem is small;
* a new user's first use, by whole processes: a fresh venv and ``pip
  install`` of this repository, the README's main job cold and warm,
  ``import tiso``, ``tiso --version``, and the first 10,000-pose trajectory
  compiled from an empty numba cache against the numpy route.

The compiled kernel is loaded (or compiled, once per install) in this
process before any timing, so no timed call pays for it; only the section
``firstuse`` times a compile, on purpose.

For every method it reports the median time per pose (median over repeats,
after a warm-up, then median over poses; a repeat of a call faster than
:data:`BATCH` seconds times a batch of calls lasting about that long, so
that one repeat of a few-microsecond call spans milliseconds, not one
timer reading), the ratio to tiso, and accuracy:
the largest relative equilibrium residual, the largest bound violation
(relative to the size of q), the objective gap to the most accurate answer
(tiso's verified one) and whether its status was right.

Sections (``--only``): ``examples`` (the nine built-in examples), ``chains``
(2D and 3D vertebra chains of N = 10, 100, 1000, 10000 bodies), ``trajectories``
(``quadruped-bending`` resampled to T = 1000 and 10000 poses, a 3D chain of 10
with T = 1000 and 10000), ``infeasible`` (poses with no valid tensions),
``firstuse`` (whole processes in a fresh venv; needs pip to reach its
index). A run with ``--only`` keeps the other sections of an earlier
``results.json`` in ``--out`` and rewrites ``results.md``, ``results.json``
and ``scaling.png``.

``--quick`` runs tiny sizes and compiles nothing: the compiled-route
methods are recorded as skipped (``--compiled`` times them too, compiling
the kernel first where this install has not) and ``firstuse`` is left out
unless ``--only`` names it.

Every measurement runs in a forked copy of this process (warm-up and timing
both happen there), so one that overruns its cap is killed and reported as
"over cap" instead of hanging the run; a method whose time at the next size
is estimated to exceed the cap is skipped and says so. Times are one run on
one machine; this is not part of the test suite (tests/test_benchmarks.py
only checks that ``--quick`` runs and that the accuracy columns are computed).
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import inspect
import json
import os
import pickle
import platform
import resource
import select
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
import traceback
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

import tiso
import tiso.problem
import tiso.trajectory
from tiso.robots.chain import chain_example

SECTIONS = ("examples", "chains", "trajectories", "infeasible", "firstuse")
CHAIN_SIZES = (10, 100, 1000, 10000)
TRAJECTORY_SIZES = (1000, 10000)
#: memory limit (address space) of each measuring process, bytes
MEMORY_LIMIT = int(0.75 * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
#: largest dense matrices (bytes) handed to a dense solver
DENSE_LIMIT = 4e9
HAS_WORKERS = "workers" in inspect.signature(tiso.solve_trajectory).parameters
#: whether this tiso's public functions take `compiled` (older commits do not)
HAS_COMPILED = (
    "compiled" in inspect.signature(tiso.solve_inverse_statics).parameters
    and "compiled" in inspect.signature(tiso.solve_trajectory).parameters
)
#: robots of this many cables or more are solved sparse: their public-API
#: call is timed as it is (no compiled single pose, no warm start)
SPARSE_MIN_CABLES = int(getattr(tiso.problem, "SPARSE_MIN_CABLES", 200))
ALL_CORES = len(os.sched_getaffinity(0))
ONE_CORE = {min(os.sched_getaffinity(0))}


# ============================================================================ cases
@dataclass
class Case:
    """One problem set: a robot, the poses to time, and the solve settings."""

    section: str
    name: str
    robot: Any
    poses: np.ndarray  # (K, bodies, 3|6): all poses of the set
    options: dict[str, Any]
    trajectory: bool = False
    expect: str = "optimal"  # or "infeasible"
    feasible_options: dict[str, Any] | None = (
        None  # infeasible cases: without the limit
    )
    cores: str = "1"  # "1" (pinned to one core) or "all"
    note: str = ""

    @property
    def s(self) -> int:
        return int(self.robot.num_cables)

    @property
    def num_poses(self) -> int:
        return int(len(self.poses))


def resample(poses: np.ndarray, T: int) -> np.ndarray:
    """Poses interpolated linearly, coordinate by coordinate, to T poses."""
    u = np.linspace(0.0, 1.0, len(poses))
    un = np.linspace(0.0, 1.0, T)
    flat = poses.reshape(len(poses), -1)
    out = np.stack([np.interp(un, u, flat[:, k]) for k in range(flat.shape[1])], 1)
    return out.reshape((T, *poses.shape[1:]))


def _tight_tension(robot: Any, pose: Any, options: dict[str, Any]) -> float:
    """A tension limit just above what the minimum force density alone needs."""
    problem = tiso.build_inverse_statics(robot, pose, **options)
    return float(1.01 * np.max(problem.lower * problem.lengths))


def build_cases(sections: list[str], quick: bool) -> list[Case]:
    """The problem sets of the requested sections."""
    cases: list[Case] = []
    if "examples" in sections:
        names = ("spine2d-single", "quadruped-bending") if quick else tiso.EXAMPLE_NAMES
        for name in names:
            ex = tiso.load_example(name)
            poses = np.asarray(ex.poses)[:3] if quick else np.asarray(ex.poses)
            cases.append(Case("examples", name, ex.robot, poses, dict(ex.options)))
    if "chains" in sections:
        sizes = (10,) if quick else CHAIN_SIZES
        for d in (2, 3):
            for n in sizes:
                ex = chain_example(n, d)
                cases.append(
                    Case(
                        "chains",
                        f"chain{d}d-{n}",
                        ex.robot,
                        np.asarray(ex.poses),
                        dict(ex.options),
                        cores="all",
                        note=f"N = {n}",
                    )
                )
    if "trajectories" in sections:
        sizes = (50,) if quick else TRAJECTORY_SIZES
        ex = tiso.load_example("quadruped-bending")
        for T in sizes:
            cases.append(
                Case(
                    "trajectories",
                    f"quadruped-bending T={T}",
                    ex.robot,
                    resample(np.asarray(ex.poses), T),
                    dict(ex.options),
                    trajectory=True,
                    note="20 poses interpolated linearly",
                )
            )
        for T in (20,) if quick else TRAJECTORY_SIZES:
            ch = chain_example(10, 3, num_poses=T)
            cases.append(
                Case(
                    "trajectories",
                    f"chain3d-10 T={T}",
                    ch.robot,
                    np.asarray(ch.poses),
                    dict(ch.options),
                    trajectory=True,
                )
            )
    if "infeasible" in sections:
        specs: list[tuple[str, Any, dict[str, Any], str]] = []
        ex = tiso.load_example("spine2d-hardware")
        specs.append(("spine2d-hardware", ex, {"max_tension": 1.0}, "max_tension 1 N"))
        ex = tiso.load_example("particle-fourcable")
        specs.append(
            ("particle-fourcable", ex, {"max_tension": 2.0}, "max_tension 2 N")
        )
        if not quick:
            ex = tiso.load_example("spine2d-bending")
            specs.append(
                ("spine2d-bending", ex, {"min_rest_length": 0.15}, "u_min 0.15 m")
            )
            ex = tiso.load_example("quadruped-bending")
            f = _tight_tension(ex.robot, ex.poses[0], ex.options)
            specs.append(
                ("quadruped-bending", ex, {"max_tension": f}, f"max_tension {f:.3g} N")
            )
            for n in (10, 100):
                ch = chain_example(n, 3)
                f = _tight_tension(ch.robot, ch.poses[0], ch.options)
                specs.append(
                    (f"chain3d-{n}", ch, {"max_tension": f}, f"max_tension {f:.3g} N")
                )
        for name, ex, extra, what in specs:
            poses = np.asarray(ex.poses)[:3]
            cases.append(
                Case(
                    "infeasible",
                    f"{name} ({what})",
                    ex.robot,
                    poses,
                    {**ex.options, **extra},
                    expect="infeasible",
                    feasible_options=dict(ex.options),
                )
            )
    return cases


# ========================================================================= accuracy
def accuracy(problem: Any, q: np.ndarray, q_ref: np.ndarray | None) -> dict[str, float]:
    """Accuracy of force densities `q` for one built problem.

    Returns the relative equilibrium residual max|A_b q - p_b| / max(|p_b|,
    |A_b||q|), the bound violation max(lower - q, q - upper, 0) / max|q|, the
    objective and, given a reference answer, the relative objective gap
    (f(q) - f(q_ref)) / |f(q_ref)| and max|q - q_ref| / max|q_ref|.
    """
    q = np.asarray(q, dtype=float)
    A, p = problem.A_b, problem.p_b
    r = np.abs(A @ q - p)
    absA = abs(A) if sp.issparse(A) else np.abs(A)
    scale = max(
        float(np.abs(p).max(initial=0.0)),
        float((absA @ np.abs(q)).max(initial=0.0)),
        1e-300,
    )
    qs = max(float(np.abs(q).max(initial=0.0)), 1e-300)
    with np.errstate(invalid="ignore"):
        viol = max(
            float(np.max(problem.lower - q, initial=0.0)),
            float(np.max(np.where(np.isfinite(problem.upper), q - problem.upper, 0.0))),
            0.0,
        )
    out = {
        "rel_residual": float(r.max(initial=0.0)) / scale,
        "bound_violation": viol / qs,
        "objective": objective(problem, q),
    }
    if q_ref is not None:
        f_ref = objective(problem, q_ref)
        out["objective_gap"] = (out["objective"] - f_ref) / max(abs(f_ref), 1e-300)
        out["max_dq"] = float(np.abs(q - q_ref).max()) / max(
            float(np.abs(q_ref).max()), 1e-300
        )
    return out


def objective(problem: Any, q: np.ndarray) -> float:
    """1/2 q^T R q."""
    R = problem.weights
    return float(0.5 * (q @ (R * q) if np.ndim(R) == 1 else q @ (R @ q)))


# ========================================================================== methods
def _dense(A: Any) -> np.ndarray:
    return np.asarray(A.toarray() if sp.issparse(A) else A, dtype=float)


class Scaled:
    """A problem scaled for a bare solver, built before the clock starts.

    x = sigma * d * x_hat with d = diag(R)^(-1/2), so the weight is I; equality
    rows have unit infinity norm; dependent rows are dropped (QR with column
    pivoting) for s <= 2000 (above, the chains' full row rank is assumed).
    """

    def __init__(self, problem: Any, dense: bool):
        R = np.asarray(problem.weights)
        if R.ndim != 1:
            raise ValueError("a bare solve here needs a diagonal weight")
        self.d = 1.0 / np.sqrt(R)
        A = problem.A_b
        if sp.issparse(A):
            A = sp.csr_matrix(A) @ sp.diags(self.d)
            norms = np.asarray(abs(A).max(axis=1).todense()).ravel()
        else:
            A = np.asarray(A) * self.d[None, :]
            norms = np.abs(A).max(axis=1, initial=0.0)
        keep = norms > 1e-12 * norms.max(initial=0.0)
        rho = 1.0 / np.where(keep, norms, 1.0)
        A = (sp.diags(rho) @ A).tocsr() if sp.issparse(A) else rho[:, None] * A
        b = rho * np.asarray(problem.p_b)
        rows = np.flatnonzero(keep)
        if problem.num_cables <= 2000:
            import scipy.linalg

            Ad = _dense(A)[rows]
            _, Rq, piv = scipy.linalg.qr(Ad.T, mode="economic", pivoting=True)
            diag = np.abs(np.diag(Rq))
            rank = int(np.count_nonzero(diag > 1e-10 * diag.max(initial=0.0)))
            rows = np.sort(rows[piv[:rank]])
        A = A[rows]
        b = b[rows]
        lb = problem.lower / self.d
        ub = problem.upper / self.d
        finite = np.abs(lb[np.isfinite(lb)])
        self.sigma = max(float(finite.max(initial=0.0)), 1e-300)
        if self.sigma <= 1e-300:
            self.sigma = 1.0
        self.A = _dense(A) if dense else sp.csc_matrix(A)
        self.b, self.lb, self.ub = b / self.sigma, lb / self.sigma, ub / self.sigma
        self.n = problem.num_cables

    def unscale(self, x: np.ndarray) -> np.ndarray:
        return self.sigma * self.d * np.asarray(x, dtype=float)


@dataclass
class Method:
    """A way of solving one pose: prepare (untimed), then solve (timed)."""

    label: str
    kind: str  # "tiso", "tiso-trajectory", "bare", "user", "scipy"
    max_s: int | None = None  # not run above this many cables (with reason)
    max_s_reason: str = ""
    growth: float = 1.0  # time ~ s**growth, to estimate the next chain size
    sample: int | None = None  # poses timed at most (evenly spaced)
    cores: str | None = None  # override the case's cores
    needs_problem: bool = True
    dense_bytes: Any = None  # callable(s, rows) -> bytes of dense matrices
    options: dict[str, Any] = field(default_factory=dict)
    # tiso's public API: keyword arguments of every call, whether each call
    # starts from the solution of the call before (warm_start=), whether
    # every field of the solution and of its problem is read after it
    call: dict[str, Any] = field(default_factory=dict)
    warm: bool = False
    read_all: bool = False
    #: runs on the compiled route (left out of --quick unless --compiled)
    compiled: bool = False
    #: per-process state of the timed calls (the last solution)
    state: dict[str, Any] = field(default_factory=dict)

    def prepare(self, case: Case, pose: Any, problem: Any) -> Any:
        return PREPARE[self.label](self, case, pose, problem)

    def solve(self, prepared: Any) -> tuple[str, np.ndarray | None, Any]:
        return SOLVE[self.label](self, prepared)


# ---- tiso
def _tiso_prepare(m: Method, case: Case, pose: Any, problem: Any) -> Any:
    return case.robot, pose, {**case.options, **m.call}


def _tiso_solve(m: Method, prep: Any) -> tuple[str, np.ndarray | None, Any]:
    """One public-API call; with `m.warm` started from the call before's
    solution (a control loop: the same pose again, or the previous pose)."""
    robot, pose, options = prep
    try:
        if m.warm:
            sol = tiso.solve_inverse_statics(
                robot, pose, **options, warm_start=m.state.get("last")
            )
            m.state["last"] = sol
        else:
            sol = tiso.solve_inverse_statics(robot, pose, **options)
    except tiso.InfeasibleError as err:
        # its kind is read after the clock stops: on the compiled route the
        # explanation is made only when it is first read
        return "infeasible", None, lambda err=err: err.kind
    except tiso.SolverError as err:
        return "error", None, str(err)[:120]
    if m.read_all:  # every field of the solution and of its problem
        for obj in (sol, sol.problem):
            for f in dataclasses.fields(obj):
                getattr(obj, f.name)
    return "optimal", sol.force_densities, sol.solver


def _tiso_problem_prepare(m: Method, case: Case, pose: Any, problem: Any) -> Any:
    return problem


def _tiso_problem_solve(m: Method, problem: Any) -> tuple[str, np.ndarray | None, str]:
    try:
        sol = tiso.solve_problem(problem)
    except tiso.InfeasibleError as err:
        return "infeasible", None, lambda err=err: err.kind
    except tiso.SolverError as err:
        return "error", None, str(err)[:120]
    return "optimal", sol.force_densities, sol.solver


# ---- bare DAQP / Clarabel on prebuilt matrices
def _daqp_prepare(m: Method, case: Case, pose: Any, problem: Any) -> Any:
    S = Scaled(problem, dense=True)
    n, k = S.n, S.A.shape[0]
    sense = np.zeros(n + k, dtype=np.int32)
    sense[n:] = 5
    bu = np.concatenate([np.where(np.isfinite(S.ub), S.ub, 1e30), S.b])
    bl = np.concatenate([np.where(np.isfinite(S.lb), S.lb, -1e30), S.b])
    args = (np.eye(n), np.zeros(n), np.ascontiguousarray(S.A), bu, bl, sense)
    return S, args


def _daqp_solve(m: Method, prep: Any) -> tuple[str, np.ndarray | None, str]:
    import daqp

    S, (H, f, A, bu, bl, sense) = prep
    x, _, flag, _ = daqp.solve(
        H,
        f,
        A,
        bu,
        bl,
        sense,
        primal_tol=1e-10,
        iter_limit=20 * (H.shape[0] + A.shape[0]) + 1000,
        time_limit=m.options["time_limit"],
    )
    if flag in (1, 2):
        return "optimal", S.unscale(x), ""
    if flag == -1:
        return "infeasible", None, "exit flag -1"
    return "error", None, f"exit flag {flag}"


def _clarabel_prepare(m: Method, case: Case, pose: Any, problem: Any) -> Any:
    import clarabel

    S = Scaled(problem, dense=False)
    n, k = S.n, S.A.shape[0]
    lo = np.flatnonzero(np.isfinite(S.lb))
    up = np.flatnonzero(np.isfinite(S.ub))
    eye = sp.eye(n, format="csr")
    A = sp.vstack([S.A, -eye[lo], eye[up]], format="csc")
    b = np.concatenate([S.b, -S.lb[lo], S.ub[up]])
    cones = [clarabel.ZeroConeT(k), clarabel.NonnegativeConeT(lo.size + up.size)]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.time_limit = m.options["time_limit"]
    return S, (sp.eye(n, format="csc"), np.zeros(n), A, b, cones, settings)


def _clarabel_solve(m: Method, prep: Any) -> tuple[str, np.ndarray | None, str]:
    import clarabel

    S, args = prep
    sol = clarabel.DefaultSolver(*args).solve()
    status = str(sol.status)
    if status in ("Solved", "AlmostSolved"):
        return "optimal", S.unscale(sol.x), status
    if "Infeasible" in status:
        return "infeasible", None, status
    return "error", None, status


# ---- cvxpy + CLARABEL (the user's route)
def _cvxpy_prepare(m: Method, case: Case, pose: Any, problem: Any) -> Any:
    return problem


def _cvxpy_solve(m: Method, problem: Any) -> tuple[str, np.ndarray | None, str]:
    import cvxpy as cp

    w = np.asarray(problem.weights)
    x = cp.Variable(problem.num_cables)
    up = np.flatnonzero(np.isfinite(problem.upper))
    cons = [problem.A_b @ x == problem.p_b, x >= problem.lower]
    if up.size:
        cons.append(x[up] <= problem.upper[up])
    prob = cp.Problem(
        cp.Minimize(0.5 * cp.sum_squares(cp.multiply(np.sqrt(w), x))), cons
    )
    return _cvxpy_result(prob, x, m.options["time_limit"])


def _cvxpy_result(
    prob: Any, x: Any, limit: float
) -> tuple[str, np.ndarray | None, str]:
    import cvxpy as cp

    try:
        prob.solve(solver=cp.CLARABEL, time_limit=limit)
    except cp.error.SolverError as err:
        return "error", None, str(err)[:120]
    if prob.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        return "optimal", np.asarray(x.value, dtype=float), prob.status
    if prob.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
        return "infeasible", None, prob.status
    return "error", None, str(prob.status)


class _ParamProblem:
    """A cvxpy problem of Parameters, compiled at its first solve."""

    def __init__(self, problem: Any):
        import cvxpy as cp

        rows, s = problem.A_b.shape
        self.up = np.flatnonzero(np.isfinite(problem.upper))
        self.A = cp.Parameter((rows, s))
        self.p = cp.Parameter(rows)
        self.sw = cp.Parameter(s, nonneg=True)
        self.lo = cp.Parameter(s)
        self.hi = cp.Parameter(self.up.size)
        self.x = cp.Variable(s)
        cons = [self.A @ self.x == self.p, self.x >= self.lo]
        if self.up.size:
            cons.append(self.x[self.up] <= self.hi)
        self.prob = cp.Problem(
            cp.Minimize(0.5 * cp.sum_squares(cp.multiply(self.sw, self.x))), cons
        )


def _cvxpy_param_prepare(m: Method, case: Case, pose: Any, problem: Any) -> Any:
    key = id(case)
    pp = m.state.setdefault("param_problems", {}).get(key)
    up = np.flatnonzero(np.isfinite(problem.upper))
    if pp is None or not np.array_equal(pp.up, up):
        pp = _ParamProblem(problem)
        m.state["param_problems"][key] = pp
    return pp, problem


def _cvxpy_param_solve(m: Method, prep: Any) -> tuple[str, np.ndarray | None, str]:
    pp, problem = prep
    pp.A.value = _dense(problem.A_b)
    pp.p.value = problem.p_b
    pp.sw.value = np.sqrt(problem.weights)
    pp.lo.value = problem.lower
    if pp.up.size:
        pp.hi.value = problem.upper[pp.up]
    return _cvxpy_result(pp.prob, pp.x, m.options["time_limit"])


# ---- scipy
def _scipy_prepare(m: Method, case: Case, pose: Any, problem: Any) -> Any:
    return problem


def _scipy_solve(m: Method, problem: Any) -> tuple[str, np.ndarray | None, str]:
    from scipy.optimize import Bounds, LinearConstraint, minimize

    w = np.asarray(problem.weights)
    A, p = _dense(problem.A_b), problem.p_b
    x0 = np.asarray(problem.lower, dtype=float).copy()
    bounds = Bounds(problem.lower, problem.upper)

    def f(x: np.ndarray) -> float:
        return float(0.5 * x @ (w * x))

    def g(x: np.ndarray) -> np.ndarray:
        return w * x

    if m.label == "scipy SLSQP":
        cons: Any = {"type": "eq", "fun": lambda x: A @ x - p, "jac": lambda x: A}
        opts = {"maxiter": 1000, "ftol": 1e-12}
        res = minimize(
            f, x0, jac=g, bounds=bounds, constraints=cons, method="SLSQP", options=opts
        )
    else:
        cons = LinearConstraint(A, p, p)
        opts = {"maxiter": 2000, "gtol": 1e-10, "xtol": 1e-12}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = minimize(
                f,
                x0,
                jac=g,
                hess=lambda x: np.diag(w),
                bounds=bounds,
                constraints=cons,
                method="trust-constr",
                options=opts,
            )
    if res.success:
        return "optimal", np.asarray(res.x, dtype=float), str(res.message)[:60]
    return "failed", np.asarray(res.x, dtype=float), str(res.message)[:60]


#: the tiso methods: label -> (call keywords, warm start, every field read, compiled)
TISO_METHODS: dict[str, tuple[dict[str, Any], bool, bool, bool]] = {
    # a control loop: compiled, each call from the solution of the call before
    "tiso (public API)": ({"compiled": True}, True, False, True),
    "tiso (public API, cold start)": ({"compiled": True}, False, False, True),
    "tiso (public API, every field read)": ({"compiled": True}, True, True, True),
    # what a user gets without asking for the compiled route
    "tiso (numpy route)": ({}, False, False, False),
    # trajectories, pose by pose: the control loop, and the default route
    "tiso per pose (compiled, warm start)": ({"compiled": True}, True, False, True),
    "tiso per pose (numpy route)": ({}, False, False, False),
}
PREPARE = {
    **{label: _tiso_prepare for label in TISO_METHODS},
    "tiso solve_problem (prebuilt)": _tiso_problem_prepare,
    "daqp (prebuilt, floor)": _daqp_prepare,
    "clarabel (prebuilt, sparse)": _clarabel_prepare,
    "cvxpy+clarabel (per pose)": _cvxpy_prepare,
    "cvxpy+clarabel (Parameters)": _cvxpy_param_prepare,
    "scipy SLSQP": _scipy_prepare,
    "scipy trust-constr": _scipy_prepare,
}
SOLVE = {
    **{label: _tiso_solve for label in TISO_METHODS},
    "tiso solve_problem (prebuilt)": _tiso_problem_solve,
    "daqp (prebuilt, floor)": _daqp_solve,
    "clarabel (prebuilt, sparse)": _clarabel_solve,
    "cvxpy+clarabel (per pose)": _cvxpy_solve,
    "cvxpy+clarabel (Parameters)": _cvxpy_param_solve,
    "scipy SLSQP": _scipy_solve,
    "scipy trust-constr": _scipy_solve,
}


def tiso_method(label: str, plain: bool = False, **kw: Any) -> Method:
    """One of :data:`TISO_METHODS` as a Method; `plain`: the call as it is
    (no `compiled`, no warm start), for robots solved sparse."""
    call, warm, read_all, compiled = TISO_METHODS[label]
    if plain:
        call, warm, compiled = {}, False, False
    return Method(
        label,
        "tiso",
        needs_problem=False,
        call=dict(call),
        warm=warm,
        read_all=read_all,
        compiled=compiled,
        **kw,
    )


def baseline_method(case: Case, with_compiled: bool) -> Method:
    """The tiso method the others are compared with on a single-pose case:
    the control loop, the sparse public API for large robots, or (the
    compiled route left out) the numpy route."""
    if case.s >= SPARSE_MIN_CABLES:
        return tiso_method("tiso (public API)", plain=True)
    if with_compiled:
        return tiso_method("tiso (public API)")
    return tiso_method("tiso (numpy route)")


def methods_for(case: Case, cap: float, quick: bool) -> list[Method]:
    """The methods timed on a case, in order (tiso first: it is the reference)."""
    limit = {"time_limit": cap}
    few = 3 if quick else (5 if case.section != "trajectories" else 20)
    daqp_bytes = lambda s, rows: 8.0 * (s * s + rows * s)  # noqa: E731
    m: list[Method] = []
    if case.trajectory:
        m.append(
            Method("tiso solve_trajectory", "tiso-trajectory", needs_problem=False)
        )
        m.append(tiso_method("tiso per pose (compiled, warm start)"))
        # the default single-pose route on a sample: the independent
        # reference at those poses (it comes after, so its answers are kept)
        m.append(
            tiso_method(
                "tiso per pose (numpy route)", sample=None if quick else 10 * few
            )
        )
    elif case.s >= SPARSE_MIN_CABLES:  # sparse: the public API as it is
        m.append(tiso_method("tiso (public API)", plain=True))
    else:
        m.append(tiso_method("tiso (public API)"))
        m.append(tiso_method("tiso (public API, cold start)"))
        if case.s <= 100:  # what a deferred problem costs when it is read
            m.append(tiso_method("tiso (public API, every field read)"))
        m.append(tiso_method("tiso (numpy route)"))
    if not case.trajectory:
        m.append(Method("tiso solve_problem (prebuilt)", "tiso"))
    m += [
        Method(
            "daqp (prebuilt, floor)",
            "bare",
            dense_bytes=daqp_bytes,
            growth=3.0,
            options=dict(limit),
        ),
        Method(
            "clarabel (prebuilt, sparse)",
            "bare",
            sample=None if case.s <= 1000 else few,
            options=dict(limit),
        ),
        Method("cvxpy+clarabel (per pose)", "user", sample=few, options=dict(limit)),
        Method(
            "cvxpy+clarabel (Parameters)",
            "user",
            sample=4 * few,
            max_s=1000,
            max_s_reason="dense Parameter A_b",
            growth=2.0,
            options=dict(limit),
        ),
        Method(
            "scipy SLSQP",
            "scipy",
            sample=few,
            max_s=2000,
            max_s_reason="dense, small s only",
            growth=3.0,
        ),
    ]
    if not quick and not case.trajectory:
        m.append(
            Method(
                "scipy trust-constr",
                "scipy",
                sample=3,
                max_s=200,
                max_s_reason="small s only",
                growth=3.0,
            )
        )
    return m


# ====================================================================== measuring
def _peak_reset() -> None:
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        pass


def _rss_kb(field_name: str) -> int:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(field_name + ":"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def _cpu_ticks(cpus: set[int] | None) -> tuple[int, int] | None:
    """(steal, all) CPU ticks so far of the CPUs `cpus` (None: every CPU),
    from /proc/stat, or None."""
    names = {"cpu"} if cpus is None else {f"cpu{c}" for c in cpus}
    steal = total = 0
    try:
        with open("/proc/stat") as f:
            for line in f:
                name, *rest = line.split()
                if name in names:
                    fields = [int(x) for x in rest[:8]]
                    steal += fields[7] if len(fields) > 7 else 0
                    total += sum(fields)
    except (OSError, ValueError):
        return None
    return (steal, total) if total else None


def steal_between(a: tuple[int, int] | None, b: tuple[int, int] | None) -> float | None:
    """The share of CPU time that the hypervisor gave to other machines
    between two readings (a virtual machine's "steal")."""
    if a is None or b is None or b[1] <= a[1]:
        return None
    return (b[0] - a[0]) / (b[1] - a[1])


def run_capped(fn: Any, timeout: float, cpus: set[int] | None) -> dict[str, Any]:
    """Run fn() in a forked child, killed after `timeout` s; its result or
    why not, with the CPU steal of its CPUs while it ran."""
    mine = cpus or os.sched_getaffinity(0)  # (the CPUs the child may run on)
    ticks = _cpu_ticks(mine)
    out = _run_capped(fn, timeout, cpus)
    out["steal"] = steal_between(ticks, _cpu_ticks(mine))
    return out


def _run_capped(fn: Any, timeout: float, cpus: set[int] | None) -> dict[str, Any]:
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # child
        os.close(r)
        # the harness's own objects (results so far, other libraries) are not
        # what is measured: keep the garbage collector from scanning them
        gc.freeze()
        out: dict[str, Any]
        try:
            if cpus:
                os.sched_setaffinity(0, cpus)
            resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
            warnings.simplefilter("ignore")
            _peak_reset()
            base = _rss_kb("VmRSS")
            value = fn()
            out = {
                "ok": True,
                "value": value,
                "peak_rss_mb": _rss_kb("VmHWM") / 1024,
                "extra_rss_mb": (_rss_kb("VmHWM") - base) / 1024,
            }
        except MemoryError:
            out = {"ok": False, "error": "MemoryError (over the memory limit)"}
        except BaseException as err:  # noqa: BLE001 - reported, never raised
            tb = traceback.format_exc(limit=3).strip().splitlines()
            out = {
                "ok": False,
                "error": f"{type(err).__name__}: {err}"[:200],
                "tb": tb[-3:],
            }
        try:
            data = pickle.dumps(out)
        except Exception as err:  # noqa: BLE001
            data = pickle.dumps({"ok": False, "error": f"unpicklable result: {err}"})
        with os.fdopen(w, "wb") as f:
            f.write(data)
        os._exit(0)
    os.close(w)
    chunks: list[bytes] = []
    deadline = time.monotonic() + timeout
    timed_out = False
    with os.fdopen(r, "rb", buffering=0) as f:
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                timed_out = True
                break
            ready, _, _ = select.select([f], [], [], left)
            if ready:
                chunk = f.read(1 << 20)
                if not chunk:
                    break
                chunks.append(chunk)
    if timed_out:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        return {"ok": False, "over_cap": True, "error": f"over cap (> {timeout:.0f} s)"}
    _, status = os.waitpid(pid, 0)
    if not chunks:
        sig = os.WTERMSIG(status) if os.WIFSIGNALED(status) else None
        return {"ok": False, "error": f"worker died (signal {sig}; out of memory?)"}
    return pickle.loads(b"".join(chunks))


def _sample(n: int, k: int | None) -> np.ndarray:
    if k is None or k >= n:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, k).round().astype(int))


#: A repeat of a call faster than this (seconds, judged from the warm-up)
#: times a batch of calls lasting about this long, and takes their mean.
BATCH = 0.002
BATCH_MAX_CALLS = 1000


def _timing_body(
    m: Method,
    case: Case,
    idx: np.ndarray,
    problems: list[Any] | None,
    reps: int,
    cap: float,
) -> dict[str, Any]:
    """Inside the child: prepare (untimed), warm up, time every pose `reps` times."""
    prepared = [
        m.prepare(case, case.poses[i], None if problems is None else problems[i])
        for i in idx
    ]
    t_start = time.perf_counter()
    # warm-up: until 20 ms or 30 calls, so that a forked child's first
    # writes to the pages it shares with the parent (copy on write, about a
    # microsecond a page) are not timed
    m.solve(prepared[0])
    t_warm = time.perf_counter()
    calls = 0
    for _ in range(30):
        m.solve(prepared[0])
        calls += 1
        if time.perf_counter() - t_warm > 0.02:
            break
    per_call = (time.perf_counter() - t_warm) / calls
    batch = max(1, min(BATCH_MAX_CALLS, int(BATCH / max(per_call, 1e-9))))
    times, status, qs, notes = [], [], [], []
    for j, prep in enumerate(prepared):
        ts = []
        for _ in range(reps):
            t0 = time.perf_counter()
            for _ in range(batch):
                st, q, note = m.solve(prep)
            ts.append((time.perf_counter() - t0) / batch)
            if time.perf_counter() - t_start > cap:
                break
        times.append(statistics.median(ts))
        status.append(st)
        qs.append(q)
        notes.append(note)
        if time.perf_counter() - t_start > cap and j + 1 < len(prepared):
            break
    # notes made only when read (an infeasible pose's kind), now the clock is off
    notes = [nt() if callable(nt) else nt for nt in notes]
    return {"times": times, "status": status, "q": qs, "notes": notes}


def _trajectory_body(
    case: Case, workers: int | None, compiled: bool | None, cap: float
) -> dict[str, Any]:
    """Inside the child: solve_trajectory over every pose, repeated within the
    cap, after an untimed warm-up on 10 poses (which loads the compiled
    kernel on the compiled route: its compile is not timed)."""
    kw = dict(case.options)
    if workers is not None:
        kw["workers"] = workers
    if compiled is not None:
        kw["compiled"] = compiled
    tiso.solve_trajectory(case.robot, case.poses[: min(10, case.num_poses)], **kw)
    runs: list[float] = []
    setup: list[float] = []
    solve: list[float] = []
    t_start = time.perf_counter()
    traj = None
    while True:
        t0 = time.perf_counter()
        traj = tiso.solve_trajectory(case.robot, case.poses, **kw)
        runs.append(time.perf_counter() - t0)
        setup.append(float(getattr(traj, "setup_time", float("nan"))))
        solve.append(float(traj.solve_time))
        spent = time.perf_counter() - t_start
        if len(runs) >= 3 or spent + runs[-1] > cap:
            break
    return {
        "runs": runs,
        "setup_time": setup,
        "solve_time": solve,
        "status": list(traj.status),
        "q": np.asarray(traj.force_densities),
    }


def _reps(est: float | None, quick: bool) -> int:
    if quick:
        return 2
    if est is None or est < 0.01:
        return 15
    return 3 if est < 1.0 else 1


def _problems_for(
    case: Case, idx: np.ndarray, cap: float
) -> tuple[list[Any] | None, str]:
    """Built problems for the poses in idx (or why they could not be built)."""
    problems: list[Any] = [None] * case.num_poses

    def alarm(*_: Any) -> None:
        raise TimeoutError

    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(int(max(cap, 1)) * 2)
    try:
        for i in idx:
            problems[i] = tiso.build_inverse_statics(
                case.robot, case.poses[i], **case.options
            )
    except TimeoutError:
        return None, f"matrices not built within {2 * cap:.0f} s"
    except MemoryError:
        return None, "matrices do not fit in memory (dense A_b)"
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    return problems, ""


# ==================================================================== the run
def _record(case: Case, method: str, **kw: Any) -> dict[str, Any]:
    rec = {
        "section": case.section,
        "problem": case.name,
        "s": case.s,
        "poses": case.num_poses,
        "method": method,
        "cores": case.cores,
        "state": "ok",
        "note": "",
    }
    rec.update(kw)
    return rec


def _summarise(
    case: Case,
    m: Method,
    out: dict[str, Any],
    idx: np.ndarray,
    problems: list[Any] | None,
    ref: dict[int, np.ndarray],
    cores: str,
) -> dict[str, Any]:
    """Times and accuracy of one method on one case, as a record."""
    value = out["value"]
    n = len(value["times"])
    idx = idx[:n]
    expect = case.expect
    right = sum(st == expect for st in value["status"])
    acc: dict[str, list[float]] = {}
    for i, st, q in zip(idx, value["status"], value["q"], strict=True):
        if q is None or problems is None or problems[i] is None:
            continue
        if expect == "optimal" and st not in ("optimal", "failed"):
            continue
        a = accuracy(problems[i], q, ref.get(int(i)))
        for k, v in a.items():
            acc.setdefault(k, []).append(v)
    med = statistics.median(value["times"])
    rec = _record(
        case,
        m.label,
        cores=cores,
        timed_poses=n,
        median_s=med,
        poses_per_s=1.0 / med if med > 0 else None,
        status_right=f"{right}/{n}",
        statuses=sorted(set(value["status"])),
        peak_rss_mb=out.get("peak_rss_mb"),
        extra_rss_mb=out.get("extra_rss_mb"),
        steal=out.get("steal"),
    )
    for k in ("rel_residual", "bound_violation", "max_dq"):
        if k in acc:
            rec[k] = float(np.max(acc[k]))
    if "objective_gap" in acc:
        gaps = np.asarray(acc["objective_gap"])
        rec["objective_gap"] = float(gaps[np.argmax(np.abs(gaps))])
    if n < len(_sample(case.num_poses, m.sample)):
        rec["note"] = f"stopped at the cap after {n} poses"
    elif n < case.num_poses:
        rec["note"] = f"sample of {n} of {case.num_poses} poses"
    bad = [
        nt
        for st, nt in zip(value["status"], value["notes"], strict=True)
        if st != expect
    ]
    if bad:
        rec["note"] = (rec["note"] + "; " if rec["note"] else "") + f"status: {bad[0]}"
    return rec


#: why a compiled method was not run
COMPILED_LEFT_OUT = (
    "compiled route left out of --quick (its first use after an install"
    " compiles the kernel, up to a minute); --compiled includes it"
)
NO_COMPILED_ARGUMENT = "this tiso has no `compiled` argument"


def run_case(
    case: Case,
    cap: float,
    quick: bool,
    history: dict[Any, Any],
    log: Any,
    with_compiled: bool = True,
) -> list[dict[str, Any]]:
    """Time every method on one case; records in the order timed.

    `with_compiled` False: the methods on the compiled route are recorded as
    skipped (a --quick run compiles nothing)."""
    records: list[dict[str, Any]] = []
    ref: dict[int, np.ndarray] = {}
    problems: list[Any] | None = None
    built_reason = ""
    hard = cap + max(30.0, 0.5 * cap)
    rows = None
    left_out = NO_COMPILED_ARGUMENT if not HAS_COMPILED else COMPILED_LEFT_OUT
    for m in methods_for(case, cap, quick):
        cores = m.cores or case.cores
        cpus = ONE_CORE if cores == "1" else None
        key = (case.section, m.label, case.name.split("-")[0], case.trajectory)
        # ---- skips, never silent
        if m.compiled and not (with_compiled and HAS_COMPILED):
            records.append(_record(case, m.label, state="skipped", note=left_out))
            continue
        if m.max_s is not None and case.s > m.max_s:
            records.append(
                _record(
                    case,
                    m.label,
                    state="skipped",
                    note=f"not run above s = {m.max_s} ({m.max_s_reason})",
                )
            )
            continue
        prev = history.get(key)
        # tiso itself is always tried (with the cap): it is what is measured
        if prev is not None and case.section == "chains" and m.kind != "tiso":
            s0, t0 = prev
            if t0 is None:
                records.append(
                    _record(
                        case, m.label, state="skipped", note=f"over cap at s = {s0}"
                    )
                )
                continue
            est = t0 * (case.s / s0) ** m.growth
            if est > cap:
                records.append(
                    _record(
                        case,
                        m.label,
                        state="skipped",
                        note=f"skipped (est. {est:.0f} s > cap {cap:.0f} s)",
                    )
                )
                history[key] = (case.s, None)
                continue
        if m.needs_problem and problems is None:
            if built_reason:
                records.append(
                    _record(case, m.label, state="skipped", note=built_reason)
                )
                continue
            log(f"  building matrices for {case.name} ...")
            allidx = np.arange(case.num_poses)
            problems, built_reason = _problems_for(case, allidx, cap)
            if problems is None:
                records.append(
                    _record(case, m.label, state="skipped", note=built_reason)
                )
                continue
            rows = problems[0].A_b.shape[0]
        if m.dense_bytes is not None and rows is not None:
            need = m.dense_bytes(case.s, rows)
            if need > DENSE_LIMIT:
                records.append(
                    _record(
                        case,
                        m.label,
                        state="skipped",
                        note=f"dense H and A_b need {need / 1e9:.0f} GB",
                    )
                )
                continue
        t_run = time.perf_counter()
        if m.kind == "tiso-trajectory":
            workers_ = [(1, "1")]
            if HAS_WORKERS and ALL_CORES > 1:
                workers_.append((ALL_CORES, "all"))
            for route, compiled in (("compiled=True", True), ("default route", None)):
                for workers, vcores in workers_:
                    label = trajectory_label(route, workers)
                    if compiled and not (with_compiled and HAS_COMPILED):
                        records.append(
                            _record(
                                case,
                                label,
                                cores=vcores,
                                state="skipped",
                                note=left_out,
                            )
                        )
                        continue
                    out = run_capped(
                        lambda w=workers, c=compiled: _trajectory_body(
                            case, w if HAS_WORKERS else None, c, cap
                        ),
                        hard,
                        ONE_CORE if vcores == "1" else None,
                    )
                    records.append(
                        _trajectory_record(case, label, out, vcores, problems)
                    )
                    log(f"  {label}: {_brief(records[-1])}")
            continue
        idx = _sample(case.num_poses, m.sample)
        est = history.get(("est", case.name))
        reps = _reps(est, quick) if m.kind != "scipy" else 1
        if case.trajectory:
            reps = 1
        out = run_capped(
            lambda m=m, idx=idx, reps=reps, problems=problems: _timing_body(
                m, case, idx, problems, reps, cap
            ),
            hard,
            cpus,
        )
        if not out["ok"]:
            state = "over cap" if out.get("over_cap") else "error"
            records.append(
                _record(case, m.label, cores=cores, state=state, note=out["error"])
            )
            if case.section == "chains":
                history[key] = (case.s, None)
            log(f"  {m.label}: {state}: {out['error']}")
            continue
        if m.kind == "tiso":
            for i, st, q in zip(
                idx, out["value"]["status"], out["value"]["q"], strict=False
            ):
                if st == "optimal" and q is not None:
                    ref[int(i)] = q
            history[("est", case.name)] = statistics.median(out["value"]["times"])
        if problems is None and m.kind == "tiso" and not built_reason:
            # accuracy of tiso itself needs the matrices: build them now
            problems, built_reason = _problems_for(case, np.arange(case.num_poses), cap)
            if problems is not None:
                rows = problems[0].A_b.shape[0]
        rec = _summarise(case, m, out, idx, problems, ref, cores)
        rec["rows"] = rows
        records.append(rec)
        if case.section == "chains":
            history[key] = (case.s, rec["median_s"])
        log(f"  {m.label}: {_brief(rec)} ({time.perf_counter() - t_run:.1f} s)")
    # ratios to tiso: the control loop (or trajectory) compiled, else the
    # default route
    base = None
    for label in BASELINES:
        base = next(
            (r for r in records if r["method"] == label and r.get("median_s")), None
        )
        if base is not None:
            break
    for r in records:
        r["rows"] = rows
        if base is not None and r.get("median_s"):
            r["ratio_to_tiso"] = r["median_s"] / base["median_s"]
    if case.trajectory:
        _trajectory_accuracy(case, records, ref, problems)
    if case.expect == "infeasible" and case.feasible_options is not None:
        m = baseline_method(case, with_compiled and HAS_COMPILED)
        records.append(_feasible_twin(case, m, cap, hard, log))
    return records


def trajectory_label(route: str, workers: int) -> str:
    """The method label of solve_trajectory on a route ("compiled=True" or
    "default route") with a number of workers."""
    if not HAS_WORKERS:
        return f"tiso solve_trajectory ({route}, no workers argument)"
    return f"tiso solve_trajectory ({route}, workers={workers})"


#: the methods that others are compared with (× tiso), first found
BASELINES = (
    "tiso (public API)",
    trajectory_label("compiled=True", 1),
    "tiso (numpy route)",
    trajectory_label("default route", 1),
)


def _feasible_twin(
    case: Case, m: Method, cap: float, hard: float, log: Any
) -> dict[str, Any]:
    """tiso (method `m`) on the same poses with the limit removed: the
    infeasible case's yardstick."""
    twin = Case(
        case.section, case.name, case.robot, case.poses, case.feasible_options or {}
    )
    idx = np.arange(case.num_poses)
    out = run_capped(
        lambda: _timing_body(m, twin, idx, None, _reps(None, False), cap),
        hard,
        ONE_CORE,
    )
    label = "tiso, same poses feasible (limit removed)"
    if not out["ok"]:
        return _record(case, label, state="error", note=out["error"])
    times = out["value"]["times"]
    rec = _record(
        case,
        label,
        timed_poses=len(times),
        median_s=statistics.median(times),
        status_right=f"{sum(s == 'optimal' for s in out['value']['status'])}/{len(times)}",
        note=f"yardstick, timed as {m.label}: status right = optimal",
    )
    log(f"  {label}: {_brief(rec)}")
    return rec


def _trajectory_record(
    case: Case, label: str, out: dict[str, Any], cores: str, problems: list[Any] | None
) -> dict[str, Any]:
    if not out["ok"]:
        state = "over cap" if out.get("over_cap") else "error"
        return _record(case, label, cores=cores, state=state, note=out["error"])
    v = out["value"]
    total = statistics.median(v["runs"])
    right = sum(st == "optimal" for st in v["status"])
    return _record(
        case,
        label,
        cores=cores,
        timed_poses=case.num_poses,
        total_s=total,
        runs=len(v["runs"]),
        median_s=total / case.num_poses,
        poses_per_s=case.num_poses / total,
        status_right=f"{right}/{case.num_poses}",
        peak_rss_mb=out.get("peak_rss_mb"),
        extra_rss_mb=out.get("extra_rss_mb"),
        steal=out.get("steal"),
        setup_s=_median_or_none(v.get("setup_time")),
        solve_s=_median_or_none(v.get("solve_time")),
        _q=v["q"],
        note=f"median of {len(v['runs'])} runs of the whole trajectory"
        + _setup_note(v),
    )


def _median_or_none(xs: list[float] | None) -> float | None:
    xs = [x for x in xs or () if np.isfinite(x)]
    return statistics.median(xs) if xs else None


def _setup_note(v: dict[str, Any]) -> str:
    """TrajectorySolution.setup_time apart from solve_time, where recorded."""
    setup, solve = (
        _median_or_none(v.get("setup_time")),
        _median_or_none(v.get("solve_time")),
    )
    if setup is None or solve is None:
        return ""
    return f" (setup_time {_fmt_time(setup)}, solve_time {_fmt_time(solve)})"


def _trajectory_accuracy(
    case: Case,
    records: list[dict[str, Any]],
    ref: dict[int, np.ndarray],
    problems: list[Any] | None,
) -> None:
    """Accuracy of the solve_trajectory rows against the single-pose solves."""
    for r in records:
        q = r.pop("_q", None)
        if q is None or problems is None or not ref:
            continue
        res, viol, dq, gap = [], [], [], []
        for t in range(case.num_poses):
            if t not in ref or problems[t] is None or not np.all(np.isfinite(q[t])):
                continue
            a = accuracy(problems[t], q[t], ref[t])
            res.append(a["rel_residual"])
            viol.append(a["bound_violation"])
            dq.append(a["max_dq"])
            gap.append(a["objective_gap"])
        if dq:
            r["rel_residual"] = max(res)
            r["bound_violation"] = max(viol)
            r["max_dq"] = max(dq)
            r["objective_gap"] = gap[int(np.argmax(np.abs(gap)))]
            r["note"] += f"; compared with the single-pose solve at {len(dq)} poses"


def _brief(rec: dict[str, Any]) -> str:
    if rec.get("median_s") is None:
        return f"{rec['state']} {rec['note']}"
    steal = rec.get("steal")
    return (
        f"{_fmt_time(rec['median_s'])}/pose, residual {rec.get('rel_residual', float('nan')):.1e},"
        f" status {rec.get('status_right')}"
        + (f", CPU steal {steal:.0%}" if steal is not None else "")
    )


# ====================================================================== first use
#: runs of each repeated first-use measurement (the median is reported)
FIRSTUSE_RUNS = 5
#: poses of the first trajectory after an install
FIRSTUSE_POSES = 10000
#: seconds each first-use step may take (pip downloads and builds)
FIRSTUSE_TIMEOUT = {"venv": 300.0, "pip": 1200.0, "run": 300.0, "trajectory": 900.0}
#: the README's main job
MAIN_JOB = ("run", "quadruped-bending", "--out")

#: a fresh process's first trajectory: argv T, compiled (True/False/None),
#: where to save the force densities; prints one JSON line
FIRST_TRAJECTORY = r"""
import json, sys, time
t0 = time.perf_counter()
import numpy as np
import tiso
ex = tiso.load_example("quadruped-bending")
T = int(sys.argv[1])
compiled = {"True": True, "False": False, "None": None}[sys.argv[2]]
P = np.asarray(ex.poses)
u, un = np.linspace(0.0, 1.0, len(P)), np.linspace(0.0, 1.0, T)
flat = P.reshape(len(P), -1)
poses = np.stack([np.interp(un, u, flat[:, k]) for k in range(flat.shape[1])], 1)
poses = poses.reshape((T, *P.shape[1:]))
t1 = time.perf_counter()
traj = tiso.solve_trajectory(ex.robot, poses, **ex.options, compiled=compiled)
t2 = time.perf_counter()
np.save(sys.argv[3], traj.force_densities)
print(json.dumps({
    "import_s": t1 - t0, "call_s": t2 - t1,
    "setup_time": getattr(traj, "setup_time", None), "solve_time": traj.solve_time,
    "optimal": sum(st == "optimal" for st in traj.status), "poses": T,
}))
"""

#: the main job once more, untimed, to say which heavy modules it imports
MAIN_JOB_MODULES = r"""
import sys
from tiso.cli import main
out = sys.argv[1]
try:
    main(["run", "quadruped-bending", "--out", out])
finally:
    heavy = {"numba", "llvmlite", "matplotlib", "plotly", "tqdm", "cvxpy", "PIL"}
    found = sorted(heavy & {m.split(".")[0] for m in sys.modules})
    print("heavy modules:", " ".join(found) or "none")
"""


def child_env(**extra: str) -> dict[str, str]:
    """The environment of a user's shell for a child process: this one's,
    without what the harness or this machine sets that a user would not
    have (PYTHONPATH, PYTHONDONTWRITEBYTECODE: a user's pip install writes
    .pyc files and imports are timed with them; TISO_COMPILED,
    NUMBA_CACHE_DIR, VIRTUAL_ENV), plus `extra`."""
    drop = {
        "PYTHONPATH",
        "PYTHONDONTWRITEBYTECODE",
        "PYTHONHOME",
        "TISO_COMPILED",
        "NUMBA_CACHE_DIR",
        "VIRTUAL_ENV",
    }
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env.update(extra)
    return env


def timed_process(
    cmd: list[str], env: dict[str, str], cwd: Path, timeout: float
) -> dict[str, Any]:
    """Run `cmd` to its end; its wall time (start to exit), status and output."""
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(
            cmd,
            env=env,
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=timeout,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return {
            "ok": False,
            "over_cap": True,
            "wall_s": time.perf_counter() - t0,
            "error": f"over cap (> {timeout:.0f} s)",
            "stdout": "",
            "stderr": "",
        }
    except OSError as err:
        return {"ok": False, "error": f"{type(err).__name__}: {err}"[:200]}
    wall = time.perf_counter() - t0
    ok = proc.returncode == 0
    tail = (proc.stderr.strip() or proc.stdout.strip()).splitlines()[-3:]
    return {
        "ok": ok,
        "wall_s": wall,
        "rc": proc.returncode,
        "stdout": proc.stdout,
        "stderr": proc.stderr,
        "error": "" if ok else f"exit status {proc.returncode}: " + " / ".join(tail),
    }


def _firstuse_record(problem: str, method: str, **kw: Any) -> dict[str, Any]:
    rec = {
        "section": "firstuse",
        "problem": problem,
        "s": None,
        "poses": None,
        "method": method,
        "cores": "all",
        "state": "ok",
        "note": "",
    }
    rec.update(kw)
    return rec


def _runs_record(
    problem: str, method: str, runs: list[dict[str, Any]], note: str = ""
) -> dict[str, Any]:
    """A record of repeated processes: the median wall time, or why not."""
    bad = next((r for r in runs if not r["ok"]), None)
    if bad is not None:
        state = "over cap" if bad.get("over_cap") else "error"
        return _firstuse_record(problem, method, state=state, note=bad["error"][:300])
    walls = [r["wall_s"] for r in runs]
    if len(walls) > 1:
        note = (note + "; " if note else "") + (
            f"median of {len(walls)} (range {_fmt_time(min(walls))} to"
            f" {_fmt_time(max(walls))})"
        )
    return _firstuse_record(
        problem,
        method,
        wall_s=statistics.median(walls),
        runs_s=walls,
        note=note,
    )


def _numba_files(folder: Path) -> int:
    return sum(1 for f in folder.rglob("*.nb[ic]")) if folder.exists() else 0


def run_firstuse(log: Any) -> list[dict[str, Any]]:
    """A new user's first use, by whole processes (wall time, start to exit):
    a fresh venv, `pip install` of this repository (timed apart), the
    README's main job cold and warm, `import tiso` and `tiso --version`, and
    the first 10,000-pose trajectory compiled (numba cache empty, compile
    included) against the same trajectory on the numpy route."""
    root = Path(__file__).resolve().parents[1]
    work = Path(tempfile.mkdtemp(prefix="tiso-firstuse-"))
    recs: list[dict[str, Any]] = []
    venv_label = "fresh venv"

    def add(rec: dict[str, Any]) -> None:
        recs.append(rec)
        if rec.get("wall_s") is not None:
            shown = _fmt_time(rec["wall_s"])
        else:
            shown = "" if rec["state"] == "ok" else rec["state"]
        log("  " + " ".join(x for x in (f"{rec['method']}:", shown, rec["note"]) if x))

    try:
        # a user's fresh matplotlib configuration too (a first import builds
        # its font cache there, if the job imports matplotlib)
        env = child_env(MPLCONFIGDIR=str(work / "mplconfig"))
        venv = work / "venv"
        py, tiso_bin = venv / "bin" / "python", venv / "bin" / "tiso"
        r = timed_process(
            [sys.executable, "-m", "venv", str(venv)],
            env,
            work,
            FIRSTUSE_TIMEOUT["venv"],
        )
        add(
            _runs_record(
                venv_label, "python -m venv", [r], f"Python {platform.python_version()}"
            )
        )
        installed = False
        why = "python -m venv failed"
        if r["ok"]:
            r = timed_process(
                [str(py), "-m", "pip", "install", "--quiet", str(root)],
                env,
                work,
                FIRSTUSE_TIMEOUT["pip"],
            )
            add(
                _runs_record(
                    venv_label,
                    "pip install <repo>",
                    [r],
                    "pip's configured index, find-links and cache; not part of the main job's time",
                )
            )
            installed = r["ok"]
            why = "pip install failed"
        site = next(iter(sorted(venv.glob("lib/python*/site-packages/tiso"))), None)
        if installed and site is not None:
            out_dir = str(work / "results")
            job = [str(tiso_bin), *MAIN_JOB, out_dir]
            shipped = _numba_files(site)
            cold = timed_process(job, env, work, FIRSTUSE_TIMEOUT["run"])
            made = _numba_files(site) - shipped
            compiling = "preparing the pose kernel" in cold.get("stderr", "")
            check = timed_process(
                [str(py), "-c", MAIN_JOB_MODULES, str(work / "results-modules")],
                env,
                work,
                FIRSTUSE_TIMEOUT["run"],
            )
            modules = [
                line.split(":", 1)[1].strip()
                for line in check.get("stdout", "").splitlines()
                if line.startswith("heavy modules:")
            ]
            note = (
                (
                    "compiled nothing"
                    if not (made or compiling)
                    else f"COMPILED: {made} numba cache files written"
                )
                + (f"; heavy modules imported: {modules[-1]}" if modules else "")
                + (
                    f"; {shipped} numba cache files shipped in the install"
                    if shipped
                    else ""
                )
            )
            rec = _runs_record(
                venv_label, "main job, cold (first run after install)", [cold], note
            )
            rec["compiled_anything"] = bool(made or compiling)
            add(rec)
            warm = [
                timed_process(job, env, work, FIRSTUSE_TIMEOUT["run"])
                for _ in range(FIRSTUSE_RUNS)
            ]
            add(
                _runs_record(venv_label, "main job, warm (second and later runs)", warm)
            )
            imp = [
                timed_process([str(py), "-c", "import tiso"], env, work, 60.0)
                for _ in range(FIRSTUSE_RUNS)
            ]
            add(_runs_record(venv_label, "python -c 'import tiso'", imp))
            ver = [
                timed_process([str(tiso_bin), "--version"], env, work, 60.0)
                for _ in range(FIRSTUSE_RUNS)
            ]
            add(_runs_record(venv_label, "tiso --version", ver))
            tpy, tenv, where = str(py), env, "fresh process in the fresh venv"
        else:
            why = why if not installed else "no tiso in the venv's site-packages"
            for method in (
                "main job, cold (first run after install)",
                "main job, warm (second and later runs)",
                "python -c 'import tiso'",
                "tiso --version",
            ):
                add(_firstuse_record(venv_label, method, state="error", note=why))
            tpy = sys.executable
            tenv = child_env(
                PYTHONPATH=str(root / "src"), MPLCONFIGDIR=str(work / "mplconfig")
            )
            where = f"fresh process of the harness's Python on {root / 'src'} ({why})"
        _first_trajectory(work, tpy, tenv, where, add)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return recs


def _first_trajectory(
    work: Path, py: str, env: dict[str, str], where: str, add: Any
) -> None:
    """The first FIRSTUSE_POSES-pose trajectory: compiled with an empty numba
    cache, compiled again from that cache, and on the numpy route."""
    problem = f"quadruped-bending T={FIRSTUSE_POSES}"
    cache = work / "numba-cache"
    cache.mkdir()
    runs = (
        ("compiled=True, empty numba cache (compile included)", "True", cache),
        ("compiled=True, the same cache again (loaded)", "True", cache),
        ("compiled=False (numpy route)", "False", work / "numba-cache-numpy"),
    )
    out: list[dict[str, Any]] = []
    qs: dict[str, np.ndarray] = {}
    for label, flag, folder in runs:
        folder.mkdir(exist_ok=True)
        before = _numba_files(folder)
        save = work / f"q-{len(out)}.npy"
        r = timed_process(
            [py, "-c", FIRST_TRAJECTORY, str(FIRSTUSE_POSES), flag, str(save)],
            {**env, "NUMBA_CACHE_DIR": str(folder)},
            work,
            FIRSTUSE_TIMEOUT["trajectory"],
        )
        rec = _runs_record(problem, label, [r], where)
        rec["s"], rec["poses"] = 32, FIRSTUSE_POSES
        if r["ok"]:
            try:
                inside = json.loads(r["stdout"].strip().splitlines()[-1])
            except (ValueError, IndexError):
                inside = {}
            rec.update({f"child_{k}": v for k, v in inside.items()})
            written = _numba_files(folder) - before
            rec["numba_files_written"] = written
            rec["status_right"] = f"{inside.get('optimal')}/{FIRSTUSE_POSES}"
            parts = [
                f"import and poses {_fmt_time(inside.get('import_s'))}",
                f"solve_trajectory {_fmt_time(inside.get('call_s'))}"
                f" (setup_time {_fmt_time(inside.get('setup_time'))},"
                f" solve_time {_fmt_time(inside.get('solve_time'))})",
                f"{written} numba cache files written",
                f"status {rec['status_right']}",
            ]
            rec["note"] = "; ".join([where, *parts])
            qs[label] = np.load(save)
        add(rec)
        out.append(rec)
    first, numpy_route = out[0], out[2]
    if first.get("wall_s") and numpy_route.get("wall_s"):
        ratio = first["wall_s"] / numpy_route["wall_s"]
        first["ratio_to_numpy_route"] = ratio
        q0, q2 = qs.get(runs[0][0]), qs.get(runs[2][0])
        if q0 is not None and q2 is not None:
            scale = max(float(np.nanmax(np.abs(q2))), 1e-300)
            first["max_dq_to_numpy_route"] = float(np.nanmax(np.abs(q0 - q2))) / scale
        add(
            _firstuse_record(
                problem,
                "ratio: first compiled trajectory / numpy route",
                ratio=ratio,
                note=f"{ratio:.2f}× (whole processes)"
                + (
                    f"; force densities equal to {first['max_dq_to_numpy_route']:.1e} relative"
                    if "max_dq_to_numpy_route" in first
                    else ""
                ),
            )
        )


# ===================================================================== reporting
def _fmt_time(t: float | None) -> str:
    if t is None:
        return "—"
    if t < 1e-3:
        return f"{t * 1e6:.1f} µs"
    if t < 1.0:
        return f"{t * 1e3:.2f} ms"
    return f"{t:.2f} s"


def _fmt(x: Any, spec: str = ".1e") -> str:
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "—"
    return format(x, spec)


def machine_info() -> dict[str, Any]:
    """CPU, cores, memory, library versions and the tiso commit measured."""
    model = platform.processor() or ""
    try:
        for line in subprocess.run(
            ["lscpu"], capture_output=True, text=True, check=False
        ).stdout.splitlines():
            if line.startswith("Model name:"):
                model = line.split(":", 1)[1].strip()
    except OSError:
        pass
    versions = {"python": platform.python_version()}
    from importlib import metadata

    for mod in ("tiso", "numpy", "scipy", "daqp", "clarabel", "cvxpy"):
        try:
            versions[mod] = metadata.version(mod)
        except metadata.PackageNotFoundError:
            versions[mod] = "not installed"
    root = Path(__file__).resolve().parents[1]

    def git(*args: str) -> str:
        try:
            return subprocess.run(
                ["git", *args], cwd=root, capture_output=True, text=True, check=False
            ).stdout.strip()
        except OSError:
            return ""

    where = Path(tiso.__file__).resolve()
    if root in where.parents:
        dirty = git("status", "--porcelain", "--", "src")
        commit = git("rev-parse", "--short", "HEAD") + (
            f" + uncommitted src/ changes (tree digest {_src_digest(where.parent)})"
            if dirty
            else ""
        )
    else:  # e.g. an exported commit on PYTHONPATH
        commit = os.environ.get("TISO_BENCH_COMMIT", "unknown")
        commit += f" (imported from {where.parent})"
    return {
        "cpu": model,
        "cores": os.cpu_count(),
        "memory_gb": round(
            os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30, 1
        ),
        "versions": versions,
        "tiso_commit": commit,
        "workers_argument": HAS_WORKERS,
        "load_average_at_start": [round(x, 2) for x in os.getloadavg()],
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
    }


def _src_digest(package: Path) -> str:
    """Short hash of the package's source files as imported."""
    import hashlib

    h = hashlib.sha256()
    for f in sorted(package.rglob("*.py")):
        h.update(str(f.relative_to(package)).encode() + b"\0" + f.read_bytes())
    return h.hexdigest()[:10]


def ready_compiled() -> None:
    """Load (or compile, once per install) the compiled kernel in this
    process before anything is timed, so that no timing includes it: the
    kernel has one signature, whichever way it is called (read-only or
    writable poses, single poses or trajectories, worker threads), and
    each of those ways runs once here."""
    ex = tiso.load_example("quadruped-bending")
    pose = np.asarray(ex.poses[0])
    for p in (pose, np.array(pose)):
        tiso.solve_inverse_statics(ex.robot, p, **ex.options, compiled=True)
    tiso.solve_trajectory(ex.robot, ex.poses[:2], **ex.options, compiled=True)
    if HAS_WORKERS and ALL_CORES > 1:
        per = int(getattr(tiso.trajectory, "MIN_POSES_PER_WORKER", 2000))
        poses = resample(np.asarray(ex.poses), 2 * per)
        tiso.solve_trajectory(
            ex.robot, poses, **ex.options, compiled=True, workers=ALL_CORES
        )


def preload_tiso() -> None:
    """Import every tiso module now, so that all workers run the same code."""
    import importlib
    import pkgutil

    for mod in pkgutil.walk_packages(tiso.__path__, "tiso."):
        if mod.name.endswith("__main__"):
            continue
        try:
            importlib.import_module(mod.name)
        except ImportError:  # an optional dependency that is not installed
            pass


def _find(
    records: list[dict[str, Any]], problem: str, method_prefix: str
) -> dict[str, Any] | None:
    for r in records:
        if r["problem"] == problem and r["method"].startswith(method_prefix):
            return r
    return None


def targets(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The targets of issue 14, item 6: measured value and met / missed
    (or "reported": measured, with no target)."""
    out: list[dict[str, Any]] = []

    def add(target: str, measured: str, met: bool | str | None) -> None:
        out.append(
            {
                "target": target,
                "measured": measured,
                "met": met
                if isinstance(met, str)
                else ("not measured" if met is None else ("met" if met else "missed")),
            }
        )

    def unmeasured(r: dict[str, Any] | None) -> tuple[str, bool | None]:
        """A row without a time: a skip is not a measurement; over cap or an
        error is a miss."""
        if r is None:
            return "—", None
        return f"{r['state']}: {r['note']}", None if r["state"] == "skipped" else False

    def all_right(r: dict[str, Any]) -> bool:
        num, _, den = str(r.get("status_right", "")).partition("/")
        return bool(num) and num == den

    # 1. quadruped-bending T=10000, compiled (the target) and the default route
    big = "quadruped-bending T=10000"
    label = "quadruped-bending T = 10,000 (solve_trajectory, compiled=True): ≥ 50,000 poses/s on one core"
    q = _find(records, big, trajectory_label("compiled=True", 1))
    if q is None or q.get("poses_per_s") is None:
        add(label, *unmeasured(q))
    else:
        add(
            label,
            f"{q['poses_per_s']:,.0f} poses/s ({_fmt_time(q['total_s'])} for 10,000 poses"
            + (f"; setup_time {_fmt_time(q['setup_s'])}" if q.get("setup_s") else "")
            + (
                f"; CPU steal {q['steal']:.0%} while it ran"
                if q.get("steal") is not None
                else ""
            )
            + ")",
            q["poses_per_s"] >= 50000,
        )
        dq = q.get("max_dq")
        add(
            "… every pose equal to the single-pose exact solve to 1e-9 relative",
            f"max relative difference {_fmt(dq)}; status {q['status_right']}",
            None if dq is None else bool(dq <= 1e-9 and all_right(q)),
        )
    d = _find(records, big, trajectory_label("default route", 1))
    label = "… the same on the default route (compiled=None), one core"
    if d is None or d.get("poses_per_s") is None:
        text, _ = unmeasured(d)
        add(label, text, "reported" if d is not None else None)
    else:
        add(
            label,
            f"{d['poses_per_s']:,.0f} poses/s ({_fmt_time(d['total_s'])});"
            f" max relative difference to the single-pose solve {_fmt(d.get('max_dq'))};"
            f" status {d['status_right']}",
            "reported",
        )
    # 2. small single poses: the control loop (compiled, each call from the
    # solution of the call before), cold (compiled, no warm start), every
    # field read; the numpy route (the default) reported beside them
    for method, how in (
        ("tiso (public API)", "control loop: compiled, warm start"),
        ("tiso (public API, cold start)", "compiled, cold start"),
        ("tiso (public API, every field read)", "control loop, every field read"),
        ("tiso (numpy route)", "numpy route, the default"),
    ):
        report = method == "tiso (numpy route)"
        small = [
            r["problem"]
            for r in records
            if r["section"] in ("examples", "chains")
            and r["method"] == method
            and r["s"] <= 100
            and r.get("median_s")
        ]
        worst_daqp, worst_cvx = None, None
        for p in small:
            t = _find(records, p, method)
            d = _find(records, p, "daqp (prebuilt")
            c = _find(records, p, "cvxpy+clarabel (per pose)")
            if d and d.get("median_s"):
                ratio = t["median_s"] / d["median_s"]
                if worst_daqp is None or ratio > worst_daqp[0]:
                    worst_daqp = (ratio, p)
            if c and c.get("median_s"):
                speed = c["median_s"] / t["median_s"]
                if worst_cvx is None or speed < worst_cvx[0]:
                    worst_cvx = (speed, p)
        label = f"single pose ({how}), public API, s ≤ 100:"
        if report:  # no target: what a user gets without compiling
            add(
                f"{label} against bare daqp and cvxpy+clarabel",
                f"worst {worst_daqp[0]:.1f}× daqp ({worst_daqp[1]}); worst"
                f" {worst_cvx[0]:.1f}× faster than cvxpy ({worst_cvx[1]});"
                f" over {len(small)} problems"
                if worst_daqp and worst_cvx
                else "—",
                "reported" if worst_daqp and worst_cvx else None,
            )
            continue
        add(
            f"{label} ≤ 2× bare daqp on prebuilt matrices",
            f"worst {worst_daqp[0]:.1f}× ({worst_daqp[1]}), over {len(small)} problems"
            if worst_daqp
            else "—",
            worst_daqp[0] <= 2.0 if worst_daqp else None,
        )
        add(
            f"{label} ≥ 20× faster than cvxpy+clarabel",
            f"worst {worst_cvx[0]:.1f}× faster ({worst_cvx[1]})" if worst_cvx else "—",
            worst_cvx[0] >= 20.0 if worst_cvx else None,
        )
    # 3. chains
    for n, limit, mem in ((1000, 0.1, None), (10000, 2.0, 2048.0)):
        r = _find(records, f"chain3d-{n}", "tiso (public API)")
        label = (
            f"3D chain of {n:,} bodies (s = {8 * n:,}): ≤ {limit:g} s per pose, exact"
            + (", memory ≤ 2 GB" if mem else "")
        )
        if r is None or r.get("median_s") is None:
            add(label, *unmeasured(r))
            continue
        exact = (
            r.get("rel_residual") is not None
            and r["rel_residual"] <= 1e-9
            and r["status_right"].startswith("1/")
        )
        text = f"{_fmt_time(r['median_s'])}, residual {_fmt(r.get('rel_residual'))}"
        ok = r["median_s"] <= limit and exact
        if mem:
            extra = r.get("extra_rss_mb")
            text += f", memory {_fmt(extra, '.0f')} MB above the process's start (peak RSS {_fmt(r.get('peak_rss_mb'), '.0f')} MB)"
            ok = ok and extra is not None and extra <= mem
        add(label, text, ok)
    # 4. infeasible
    worst = None
    for r in records:
        if (
            r["section"] != "infeasible"
            or r["method"] != "tiso (public API)"
            or not r.get("median_s")
        ):
            continue
        twin = _find(records, r["problem"], "tiso, same poses feasible")
        if twin and twin.get("median_s"):
            ratio = r["median_s"] / twin["median_s"]
            if worst is None or ratio > worst[0]:
                worst = (ratio, r["problem"], r["status_right"])
    if worst:
        add(
            "infeasible pose reported in ≤ 10× the time of a feasible one of the same size",
            f"worst {worst[0]:.1f}× ({worst[1]}; reported infeasible {worst[2]})",
            worst[0] <= 10.0,
        )
    else:
        add(
            "infeasible pose reported in ≤ 10× the time of a feasible one of the same size",
            "—",
            None,
        )
    # 5. first use, whole processes
    out += firstuse_targets(records)
    tiso_rows = [
        r
        for r in records
        if r["method"].startswith("tiso") and r["section"] != "firstuse"
    ]
    hung = [r for r in tiso_rows if r["state"] == "over cap"]
    add(
        "nothing ever hangs (every solver call has a limit)",
        f"{len(hung)} of {len(tiso_rows)} tiso measurements over the harness cap"
        + (
            ": " + ", ".join(f"{r['problem']} {r['method']}" for r in hung[:4])
            if hung
            else ""
        )
        + "; competitors run with a time limit and in a killable worker",
        not hung if tiso_rows else None,
    )
    return out


def firstuse_targets(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The first-use rows of the targets table (section firstuse)."""
    out: list[dict[str, Any]] = []
    fu = {r["method"]: r for r in records if r["section"] == "firstuse"}

    def row(target: str, method: str, limit: float | None, extra: str = "") -> None:
        r = fu.get(method)
        if r is None:
            measured, met = "—", "not measured"
        elif r.get("wall_s") is None:
            measured = f"{r['state']}: {r['note']}"
            met = "not measured" if r["state"] == "skipped" else "missed"
        else:
            measured = _fmt_time(r["wall_s"]) + extra
            if limit is None:
                met = "reported"
            else:
                ok = r["wall_s"] <= limit and not r.get("compiled_anything")
                met = "met" if ok else "missed"
        out.append({"target": target, "measured": measured, "met": met})

    pip = fu.get("pip install <repo>")
    cold = fu.get("main job, cold (first run after install)")
    row(
        "README's main job (`tiso run quadruped-bending --out DIR`), first run"
        " in a fresh venv: ≤ 10 s, compiling nothing",
        "main job, cold (first run after install)",
        10.0,
        (f" ({cold['note']})" if cold and cold.get("note") else "")
        + (
            f"; `pip install` before it {_fmt_time(pip['wall_s'])}, not counted"
            if pip and pip.get("wall_s")
            else ""
        ),
    )
    row(
        "… the main job warm (second and later runs, median of 5): ≤ 0.5 s",
        "main job, warm (second and later runs)",
        0.5,
    )
    row("`import tiso` (median of 5): ≤ 0.25 s", "python -c 'import tiso'", 0.25)
    row("`tiso --version` (median of 5): ≤ 0.3 s", "tiso --version", 0.3)
    first = fu.get("compiled=True, empty numba cache (compile included)")
    numpy_route = fu.get("compiled=False (numpy route)")
    label = (
        f"first {FIRSTUSE_POSES:,}-pose quadruped-bending trajectory after install:"
        " compiled=True (empty numba cache, compile included) vs the numpy route"
    )
    if first and numpy_route and first.get("wall_s") and numpy_route.get("wall_s"):
        out.append(
            {
                "target": label,
                "measured": f"{_fmt_time(first['wall_s'])} vs"
                f" {_fmt_time(numpy_route['wall_s'])}"
                f" ({first['wall_s'] / numpy_route['wall_s']:.1f}×; whole processes)",
                "met": "reported",
            }
        )
    else:
        bad = next((r for r in (first, numpy_route) if r is not None), None)
        out.append(
            {
                "target": label,
                "measured": f"{bad['state']}: {bad['note']}" if bad else "—",
                "met": "not measured",
            }
        )
    return out


SECTION_TITLES = {
    "examples": "The nine examples (single poses)",
    "chains": "Vertebra chains (single pose, bent by 30°)",
    "trajectories": "Trajectories",
    "infeasible": "Infeasible poses",
    "firstuse": "First use (whole processes, a fresh venv)",
}


def write_markdown(
    path: Path,
    info: dict[str, Any],
    records: list[dict[str, Any]],
    cap: float,
    quick: bool,
) -> None:
    v = info["versions"]
    lines = [
        "# Benchmark results",
        "",
        "Written by `python benchmarks/run.py"
        + (" --quick" if quick else "")
        + "`; do not edit by hand. Times are medians from one run on one machine.",
        "",
        f"* Machine: {info['cpu']}, {info['cores']} cores, {info['memory_gb']} GiB",
        f"* tiso {v['tiso']} at commit {info['tiso_commit']} (`workers` argument:"
        f" {'yes' if info['workers_argument'] else 'no'}); Python {v['python']},"
        f" numpy {v['numpy']}, scipy {v['scipy']}, daqp {v['daqp']},"
        f" clarabel {v['clarabel']}, cvxpy {v['cvxpy']}",
        f"* Run {info['date']}; cap {cap:.0f} s per problem and method"
        + (
            f"; load average (1, 5, 15 min) {info['load_average_at_start']} at the"
            f" start, {info.get('load_average_at_end')} at the end (other work on"
            " the machine shows here)."
            if "load_average_at_start" in info
            else "."
        ),
        "* *steal*: the share of its CPUs' time that the hypervisor gave to"
        " other virtual machines while a method ran (/proc/stat). Timings on a"
        " shared virtual machine swing from one minute to the next; a high"
        " steal marks a slow stretch, a low one does not rule it out (a"
        " neighbour on the same physical core slows a CPU without steal).",
    ]
    if info.get("sections"):
        lines.append(
            "* Sections measured: "
            + "; ".join(f"{s} at {c}" for s, c in info["sections"].items())
        )
    lines += [
        "",
        "How to read: *per pose* is the median over poses of the median over"
        " repeats (after a warm-up of up to 30 calls or 20 ms; a repeat of a call under 2 ms is the mean"
        " of a batch of calls lasting about 2 ms), for the public API including building the"
        " matrices from the pose; *prebuilt* methods get matrices built, scaled and"
        " row-reduced before the clock starts. *× tiso* is the time over tiso's."
        " *residual* is the largest max|A_b q − p_b| / max(|p_b|, |A_b||q|) over"
        " the timed poses; *bound viol.* the largest bound violation over max|q|;"
        " *obj. gap* the signed relative objective gap to tiso's verified answer"
        " (largest in size; negative only with a violated constraint); *Δq* the"
        " largest max|q − q_tiso| / max|q_tiso|; *status* how many poses got the"
        " right status (optimal, or infeasible for the infeasible cases)."
        " *cores* 1: the worker was pinned to one core.",
        "",
        "Methods: *tiso (public API)* is a control loop:"
        " `solve_inverse_statics(robot, pose, **options, compiled=True,"
        " warm_start=sol)` (build, scale, solve, verify; the numba-compiled pose"
        " kernel), each timed call started from the solution of the call before"
        " on the same pose set (the same pose repeated, or the previous pose),"
        " the kernel loaded before the clock starts (its compile is never"
        " timed); from 200 cables on (sparse) it is the call as it is, without"
        " `compiled` or a warm start. *(cold start)* is `compiled=True` without"
        " a warm start; *(every field read)* the control loop, then every field"
        " of the solution and of its problem read (the compiled route formulates"
        " the problem only when a field is first read); *tiso (numpy route)* the"
        " call with the default `compiled` and no warm start: what a user gets"
        " without compiling (kernel on Python floats, DAQP). Trajectories:"
        " `solve_trajectory(..., compiled=True)` (after an untimed warm-up that"
        " loads the kernel) and the default route (`compiled=None`: numpy lanes"
        " and DAQP at these sizes), each with 1 worker and with every core;"
        " *tiso per pose* is the control loop over the trajectory's poses and the"
        " numpy route on a sample (the independent single-pose reference at those"
        " poses). *tiso solve_problem (prebuilt)* is the"
        " Python path (DAQP, Clarabel) on a"
        " built `StaticsProblem`; *daqp (prebuilt, floor)* is `daqp.solve` alone on"
        " the scaled, row-reduced QP (H = I, equality rows of sense 5), i.e. the"
        " floor for that solver; *clarabel (prebuilt, sparse)* is Clarabel alone on"
        " the same scaled problem as sparse matrices (default settings, time limit);"
        " *cvxpy+clarabel (per pose)* builds a cvxpy problem from A_b and p_b and"
        " solves it with CLARABEL at every pose, construction counted; *(Parameters)*"
        " compiles a problem of Parameters once (not timed) and times setting them and"
        " solving; *scipy* gets A_b and p_b as built (dependent rows included, as a"
        " user would pass them), x0 = the lower bounds, analytic derivatives. Slow"
        " methods are timed on an evenly spaced sample of poses (noted). Every"
        " measurement runs in a forked copy of the harness (its own objects frozen out of the garbage collector; warm-up and timing both"
        " there), killed at the cap plus a margin and then reported as *over cap*; a"
        " method estimated to exceed the cap at the next chain size (time ∝ s^k, k = 1"
        " for sparse and per-pose routes, 2 for cvxpy Parameters, 3 for dense solvers)"
        " is *skipped* with the estimate. Memory is the worker's peak RSS above its"
        " RSS at the start. *First use* times whole processes (start to exit) in a"
        " fresh venv with this repository `pip install`ed into it, in an"
        " environment without the harness's PYTHONPATH and PYTHONDONTWRITEBYTECODE"
        " (a user's install writes .pyc files) and with an empty matplotlib"
        " configuration; its first trajectory runs with NUMBA_CACHE_DIR pointed"
        " at an empty folder, so the compiled route compiles there.",
        "",
        "## Targets (issue 14, item 6)",
        "",
        "| target | measured | |",
        "|---|---|---|",
    ]
    for t in targets(records):
        lines.append(f"| {t['target']} | {t['measured']} | **{t['met']}** |")
    for section in SECTIONS:
        recs = [r for r in records if r["section"] == section]
        if not recs:
            continue
        lines += ["", f"## {SECTION_TITLES[section]}", ""]
        if section == "firstuse":
            lines += _firstuse_table(recs)
            continue
        if section == "trajectories":
            lines.append(
                "| problem | s | method | cores | steal | poses/s | per pose | × tiso | residual | bound viol. | obj. gap | Δq | status | note |"
            )
            lines.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        else:
            lines.append(
                "| problem | s | method | cores | steal | per pose | × tiso | residual | bound viol. | obj. gap | Δq | status | note |"
            )
            lines.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        for r in recs:
            if r["state"] != "ok":
                time_cell = f"**{r['state']}**"
            else:
                time_cell = _fmt_time(r.get("median_s"))
            cells = [r["problem"], str(r["s"]), r["method"], r.get("cores", "")]
            cells.append(_fmt(r.get("steal"), ".0%"))
            if section == "trajectories":
                cells.append(_fmt(r.get("poses_per_s"), ",.0f"))
            cells += [
                time_cell,
                _fmt(r.get("ratio_to_tiso"), ".2f"),
                _fmt(r.get("rel_residual")),
                _fmt(r.get("bound_violation")),
                _fmt(r.get("objective_gap"), ".1e"),
                _fmt(r.get("max_dq")),
                r.get("status_right", "—"),
                r.get("note", "").replace("|", "/"),
            ]
            lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        "![time per pose against the number of cables](scaling.png)",
        "",
    ]
    path.write_text("\n".join(lines))


def _firstuse_table(recs: list[dict[str, Any]]) -> list[str]:
    lines = ["| what | step | time | note |", "|---|---|---|---|"]
    for r in recs:
        if r["state"] != "ok":
            cell = f"**{r['state']}**"
        elif r.get("ratio") is not None:
            cell = f"{r['ratio']:.2f}×"
        else:
            cell = _fmt_time(r.get("wall_s"))
        note = r.get("note", "").replace("|", "/")
        lines.append(f"| {r['problem']} | {r['method']} | {cell} | {note} |")
    return lines


def plot_scaling(path: Path, records: list[dict[str, Any]]) -> None:
    """Log-log median time per pose against s, one line per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5.5))
    single = [
        r
        for r in records
        if r["section"] in ("examples", "chains") and r.get("median_s")
    ]
    methods = list(dict.fromkeys(r["method"] for r in single))
    for k, method in enumerate(methods):
        color = f"C{k % 10}"
        pts = sorted(
            (r["s"], r["median_s"])
            for r in single
            if r["method"] == method and r["section"] == "examples"
        )
        if pts:
            ax.plot(*zip(*pts, strict=True), "o", color=color, alpha=0.5, ms=4)
        for d, style in (("2d", "--"), ("3d", "-")):
            pts = sorted(
                (r["s"], r["median_s"])
                for r in single
                if r["method"] == method and r["problem"].startswith(f"chain{d}")
            )
            if pts:
                ax.plot(
                    *zip(*pts, strict=True),
                    style,
                    marker=".",
                    color=color,
                    label=method if d == "3d" else None,
                )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("number of cables s")
    ax.set_ylabel("median time per pose (s)")
    ax.set_title("Single-pose solve time (chains: 3D solid, 2D dashed; examples: dots)")
    ax.grid(True, which="both", alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# ============================================================================= main
def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick", action="store_true", help="tiny sizes only (seconds)"
    )
    parser.add_argument(
        "--out", default=str(Path(__file__).parent), help="output folder"
    )
    parser.add_argument(
        "--only", default="", help=f"comma-separated sections of {SECTIONS}"
    )
    parser.add_argument(
        "--cap",
        type=float,
        default=None,
        help="seconds per problem and method (default 60; 10 with --quick)",
    )
    parser.add_argument(
        "--compiled",
        action="store_true",
        help="with --quick: time the compiled route too (compiles the kernel"
        " first if this install has not: up to a minute)",
    )
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="rewrite results.md and scaling.png from --out's results.json, timing nothing",
    )
    args = parser.parse_args(argv)
    if args.report_only:
        out = Path(args.out)
        doc = json.loads((out / "results.json").read_text())
        write_markdown(
            out / "results.md",
            doc["machine"],
            doc["records"],
            doc["cap_s"],
            doc["quick"],
        )
        plot_scaling(out / "scaling.png", doc["records"])
        return 0
    named = [s.strip() for s in args.only.split(",") if s.strip()]
    unknown = [s for s in named if s not in SECTIONS]
    if unknown:
        parser.error(f"unknown section(s) {unknown}; choose from {', '.join(SECTIONS)}")
    sections = named or list(SECTIONS)
    notes = []
    if args.quick and "firstuse" in sections and "firstuse" not in named:
        # it builds a venv and compiles the kernel from scratch (minutes)
        sections.remove("firstuse")
        notes.append("firstuse left out of --quick (name it: --only firstuse)")
    with_compiled = HAS_COMPILED and (args.compiled or not args.quick)
    if args.quick and not with_compiled and HAS_COMPILED:
        notes.append("compiled route left out of --quick (--compiled includes it)")
    if os.environ.pop("TISO_COMPILED", None) is not None:
        notes.append(
            "TISO_COMPILED unset: the default route is measured as a user gets it"
        )
    cap = args.cap if args.cap is not None else (10.0 if args.quick else 60.0)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    warnings.simplefilter("ignore", tiso.ReactionsNotUniqueWarning)
    # a matrix too large for this machine raises MemoryError instead of swapping
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))

    def log(msg: str) -> None:
        print(msg, flush=True)

    preload_tiso()
    info = machine_info()
    log(
        f"tiso {info['tiso_commit']} on {info['cpu']} ({info['cores']} cores); cap {cap:.0f} s"
    )
    for note in notes:
        log(f"note: {note}")
    if with_compiled and set(sections) - {"firstuse"}:
        # load (or compile) the kernel here, once, so that no child pays for it
        t0 = time.perf_counter()
        ready_compiled()
        log(f"compiled kernel ready in {time.perf_counter() - t0:.1f} s (not timed)")
    import cvxpy  # noqa: F401 - import once here, not in the first timed worker

    records: list[dict[str, Any]] = []
    history: dict[Any, Any] = {}
    for case in build_cases(sections, args.quick):
        log(f"{case.section}: {case.name} (s = {case.s}, {case.num_poses} poses)")
        records += run_case(case, cap, args.quick, history, log, with_compiled)
    if "firstuse" in sections:
        log("firstuse: whole processes in a fresh venv")
        records += run_firstuse(log)
    # keep other sections of an earlier run
    json_path = out / "results.json"
    sections_meta = {s: info["tiso_commit"] + " " + info["date"] for s in sections}
    if args.only and json_path.exists():
        try:
            old = json.loads(json_path.read_text())
            kept = [r for r in old.get("records", []) if r["section"] not in sections]
            records = kept + records
            for s, v in old.get("machine", {}).get("sections", {}).items():
                if s not in sections:
                    sections_meta[s] = v
        except (ValueError, KeyError):
            pass
    order = {s: k for k, s in enumerate(SECTIONS)}
    records.sort(key=lambda r: order[r["section"]])
    info["sections"] = {s: sections_meta[s] for s in SECTIONS if s in sections_meta}
    info["load_average_at_end"] = [round(x, 2) for x in os.getloadavg()]
    clean = [{k: v for k, v in r.items() if not k.startswith("_")} for r in records]
    doc = {
        "machine": info,
        "cap_s": cap,
        "quick": args.quick,
        "targets": targets(clean),
        "records": clean,
    }
    json_path.write_text(json.dumps(doc, indent=1, default=_json_default))
    write_markdown(out / "results.md", info, clean, cap, args.quick)
    plot_scaling(out / "scaling.png", clean)
    log(f"wrote {out / 'results.md'}, {json_path}, {out / 'scaling.png'}")
    return 0


def _json_default(x: Any) -> Any:
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    return str(x)


if __name__ == "__main__":
    sys.exit(main())
