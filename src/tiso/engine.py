"""Running the pose kernel: one pose on Python floats, a batch of poses on
numpy lanes, or many poses compiled.

The three routes run the same functions of :mod:`tiso.kernel` and agree
to rounding; they differ in speed only:

=========  ===========================================  =======================
route      what runs                                    good for
=========  ===========================================  =======================
scalar     the kernel on Python floats (QP: DAQP)       a single pose
lanes      the kernel on numpy vectors over poses       a batch of poses
           (QP: DAQP, pose after pose; what it
           leaves, the kernel's Newton method)
compiled   the kernel compiled by numba, its own QP     long jobs, control loops
=========  ===========================================  =======================

The compiled route compiles once per install (:mod:`tiso._numba`, which
says so on stderr) and is used where it is asked for (``compiled=True``)
or where a job is large enough to repay it (:func:`use_compiled`).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from . import kernel as K
from ._typing import FloatArray
from .exceptions import ModelError
from .plan import Plan, row_slice, work_space

__all__ = ["Output", "run_pose", "run_poses", "use_compiled", "work_space"]

#: Poses per call of the lanes route (memory grows with it).
LANES = 4096
#: A job of at least this many poses times cables goes compiled by default
#: (where numba is installed): about where compiling once repays itself
#: against the lanes route.
COMPILED_MIN_WORK = 2_000_000
#: A robot of at least this many cables goes compiled by default: its
#: formulation and certificate on Python floats take a second or more.
COMPILED_MIN_CABLES = 2000


def use_compiled(compiled: Any, poses: int, cables: int) -> bool:
    """Whether a job takes the compiled route: `compiled` True or False as
    asked, None (default) for jobs of :data:`COMPILED_MIN_WORK` or more
    pose-cables or robots of :data:`COMPILED_MIN_CABLES` or more cables;
    TISO_COMPILED=0/1 in the environment overrides None."""
    if compiled is None:
        env = os.environ.get("TISO_COMPILED", "")
        if env in ("0", "1"):
            return env == "1"
        large = poses * cables >= COMPILED_MIN_WORK or cables >= COMPILED_MIN_CABLES
        return large and _numba_available()
    if compiled is True or compiled is False:
        return compiled
    raise ModelError(f"`compiled` must be True, False or None, got {compiled!r}")


def _numba_available() -> bool:
    import importlib.util

    return importlib.util.find_spec("numba") is not None


class Output:
    """Output rows of poses (shape (T, width)), read by name; `newton` (T,)
    marks the poses of the lanes route that DAQP left to the kernel's Newton
    method (none on the compiled route, where that method solves them all)."""

    def __init__(self, plan: Plan, rows: FloatArray, newton: Any = None):
        self.rows = rows
        self.newton = np.zeros(len(rows), dtype=bool) if newton is None else newton
        self.plan = plan

    def vector(self, which: int) -> FloatArray:
        """One of the OUT_* vectors, shape (T, s) (OUT_LAM: (T, m))."""
        return self.rows[:, row_slice(self.plan.num_cables, self.plan.num_rows, which)]

    def scalar(self, which: int) -> FloatArray:
        """One of the scalars (EQ_RES ... UNIQUE), shape (T,)."""
        return self.rows[:, self.plan.scalars_at + which]

    @property
    def status(self) -> np.ndarray:
        """The kernel's status of every pose, shape (T,)."""
        return self.scalar(K.STATUS).astype(np.int64)


def _flat_guess(plan: Plan, guess: Any) -> list[int]:
    s = plan.num_cables
    if guess is None:
        return [0] * s
    return [int(v) for v in np.sign(np.asarray(guess, dtype=float)).tolist()]


def run_pose(
    plan: Plan,
    X: FloatArray,
    ext: FloatArray | None,
    guess: Any,
    tol: float,
    max_steps: int = K.MAX_STEPS,
) -> tuple[list[float], tuple[Any, ...]]:
    """One pose on Python floats: its output row and the work space (which
    holds the pose's problem: see :func:`tiso.problem.problem_from_work`)."""
    W = work_space(plan, None)
    out = [0.0] * K.output_width(plan.num_cables, plan.num_rows)
    extl = [] if ext is None else [float(v) for v in np.ravel(ext)]
    WS, WE, WM, WN, WMM, WR, WB = W
    K.solve_pose(
        plan.SI, plan.SF, [float(v) for v in np.ravel(X)], extl,
        _flat_guess(plan, guess), tol, max_steps, WS, WE, WM, WN, WMM, WR, WB, out,
    )  # fmt: skip
    return out, W


def formulate_pose(
    plan: Plan, X: FloatArray, ext: FloatArray | None, dense: bool = False
) -> tuple[int, float, tuple[Any, ...]]:
    """Only the formulation of one pose: (status, unique, work space), the
    work space with the dense QP's normal matrix (m * m) only where `dense`
    (for a caller that then runs the kernel's dense QP on it)."""
    W = work_space(plan, None, dense)
    extl = [] if ext is None else [float(v) for v in np.ravel(ext)]
    status, unique = K.formulate(
        plan.SI, plan.SF, [float(v) for v in np.ravel(X)], extl, W[0], W[1], W[2], W[3], W[5]
    )  # fmt: skip
    return int(status), float(unique), W


def run_poses(
    plan: Plan,
    X: FloatArray,
    ext: FloatArray | None,
    guess: Any,
    tol: float,
    *,
    compiled: bool,
    chain: bool = True,
    max_steps: int = K.MAX_STEPS,
) -> Output:
    """Poses X (T, n, d) with extra forces `ext` ((n, d), (T, n, d) or
    None), by the lanes or the compiled route, from the active bounds
    `guess` ((s,) codes or None); compiled with `chain`, each pose starts
    from the last certified pose's bounds."""
    T = X.shape[0]
    nd = plan.robot.num_nodes * plan.robot.dimension
    width = K.output_width(plan.num_cables, plan.num_rows)
    if compiled:
        from . import _numba

        rows = _numba.solve_poses(
            plan, X.reshape(T, nd), ext, _flat_guess(plan, guess), tol, max_steps, chain
        )
        return Output(plan, rows)
    rows = np.empty((T, width))
    newton = np.zeros(T, dtype=bool)
    g: Any = None if guess is None else np.sign(np.asarray(guess, dtype=float))
    for a in range(0, T, LANES):
        b = min(T, a + LANES)
        Xl = X[a:b].reshape(b - a, nd).T
        if ext is None:
            el: Any = []
        elif ext.ndim == 2:
            el = ext.reshape(nd).tolist()
        else:
            el = ext[a:b].reshape(b - a, nd).T
        with np.errstate(all="ignore"):
            out, newton[a:b] = _solve_lanes(plan, Xl, el, g, tol, chain, max_steps)
            rows[a:b] = out.T
        done = Output(plan, rows[a:b])
        ok = np.flatnonzero(done.status == K.OK)
        if chain and ok.size:  # the next batch from this one's last answer
            g = np.sign(done.vector(K.OUT_CODES)[ok[-1]])
    return Output(plan, rows, newton)


def _solve_lanes(
    plan: Plan, Xl: FloatArray, el: Any, guess: Any, tol: float, chain: bool,
    max_steps: int,
) -> tuple[FloatArray, np.ndarray]:  # fmt: skip
    """The kernel's formulation and certificate on lanes (the columns of
    Xl), the QP of each lane by DAQP, each from the last lane's active
    bounds where `chain`. Returns the output rows as columns (width,
    lanes) and which lanes went to the Newton method (below) (lanes,).

    DAQP says "infeasible" without a certificate, so the lanes it leaves
    unsolved go to the kernel's own Newton method, on lanes too: its Farkas
    certificate proves most infeasible poses in a few steps (INFEASIBLE,
    explained when first read), where the single-pose loop would confirm
    each one by the diagnosis LP; a lane it does not settle is UNSOLVED."""
    from .solvers import daqp_

    SI, SF = plan.SI, plan.SF
    s, m = plan.num_cables, plan.num_rows
    T = Xl.shape[1]
    WS, WE, WM, WN, WMM, WR, WB = work_space(plan, T)
    out = np.zeros((K.output_width(s, m), T))
    status, unique = K.formulate(SI, SF, Xl, el, WS, WE, WM, WN, WR)
    out[row_slice(s, m, K.OUT_ELL)] = WS[K.ELL]
    out[plan.scalars_at + K.UNIQUE] = unique
    live = K.prepare(SI, status, WS, WE, WM, out)
    lanes = np.flatnonzero(live)
    kept = np.asarray(SI[K.KEPT], dtype=np.int64)
    y, lam, ok, steps = daqp_.solve_lanes(
        entry_rows(SI, kept), WE[K.SV][:, lanes], WM[K.BS][kept][:, lanes],
        WM[K.ZERO][kept][:, lanes], WS[K.LOS][:, lanes], WS[K.UPS][:, lanes],
        guess, chain,
    )  # fmt: skip
    qp_status = np.full(T, K.UNSOLVED)
    qp_status[lanes[ok]] = K.OK
    WS[K.Y][:, lanes] = y
    WM[K.ZT][:] = 0.0
    WM[K.ZT][kept[:, None], lanes[None, :]] = lam
    iterations = np.zeros(T)
    iterations[lanes] = steps
    K.certify_answer(SI, SF, live, qp_status, iterations, tol, WS[K.Y], WS, WE, WM, out)
    left = lanes[~ok]
    if left.size:
        if isinstance(el, np.ndarray):
            el = el[:, left]
        again = np.zeros((out.shape[0], left.size))
        WS, WE, WM, WN, WMM, WR, WB = work_space(plan, left.size)
        K.solve_pose(
            SI, SF, Xl[:, left], el, _flat_guess(plan, guess), tol, max_steps,
            WS, WE, WM, WN, WMM, WR, WB, again,
        )  # fmt: skip
        out[:, left] = again
    newton = np.zeros(T, dtype=bool)
    newton[left] = True
    return out, newton


def entry_rows(SI: Any, kept: Any) -> np.ndarray:
    """Each column entry's position among the rows `kept` (-1 elsewhere),
    shape (s, ne)."""
    s, ne, m = int(SI[K.SIZES][K.S_]), int(SI[K.SIZES][K.NE_]), int(SI[K.SIZES][K.M_])
    position = np.full(m + 1, -1, dtype=np.int64)
    position[kept] = np.arange(kept.size)
    rows = np.asarray(SI[K.ENTRY_ROWS][: s * ne], dtype=np.int64)
    out: np.ndarray = position[np.where(rows >= 0, rows, m)].reshape(s, ne)
    return out
