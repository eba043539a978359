r"""Inverse statics for one pose: solve the QP and certify the answer.

One loop serves every pose and every route: the pose is formulated and
scaled by the kernel (:mod:`tiso.kernel`), the backends
(:mod:`tiso.solvers`) are tried in turn, each answer is judged by the one
certificate (:func:`tiso.kernel.certify`), and a pose without tensions is
explained by the one diagnosis (:mod:`tiso.diagnosis`).

Examples
--------
>>> import tiso
>>> ex = tiso.load_example("spine2d-single")
>>> sol = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **ex.options)
>>> sol.force_densities.round(6)
array([ 4.149565, 12.115363, 48.294783,  0.5     ])
>>> bool(sol.relative_residual < 1e-9)
True
"""

from __future__ import annotations

import functools
import re
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import kernel as K
from ._typing import FloatArray, IntArray
from .diagnosis import Diagnosis, diagnose, motor_limits
from .engine import formulate_pose, use_compiled
from .exceptions import InfeasibleError, ModelError, SolverError, listed
from .model import Robot, as_floats
from .plan import ACTIVE_LABELS, Plan, plan_for, problem_rows
from .problem import (
    SPARSE_MIN_CABLES,
    DeferredProblem,
    StaticsProblem,
    check_external_forces,
    check_formulation,
    check_problem_shapes,
    problem_from_work,
    warn_not_unique,
)
from .solution import StaticsSolution
from .solvers import Result, Scaled, active_guess

__all__ = ["SOLVERS", "solve_inverse_statics", "solve_problem"]

#: "auto" tries the backends in turn: on the compiled route the kernel's
#: own Newton method first, then DAQP, then Clarabel; else DAQP first.
SOLVERS = ("auto", "active-set", "daqp", "clarabel")
VERIFIED = "optimal solution found and verified"
#: Multipliers that fail the certificate are recovered by (dense) bounded
#: least squares up to this many cables; a sparse problem's, by one sparse
#: QP (at any size), its solver given LEAST_SQUARES_TIME seconds.
LEAST_SQUARES_MAX_CABLES = 500
LEAST_SQUARES_TIME = 5.0
#: A sparse problem no sparse backend certified is tried densely up to this size.
DENSE_FALLBACK_CABLES = 1500


# ----------------------------------------------------------------- arguments
#: The tolerances a certificate can be asked for (as the message says): below TOL_MIN, rounding
#: in double precision (the bounds are met to 1e-12 of a cable's size)
#: decides, not the solver; above TOL_MAX an answer is no longer exact.
TOL_MIN, TOL_MAX = 1e-12, 1e-4


def check_tol(tol: Any) -> float:
    """`tol` as a float in [:data:`TOL_MIN`, :data:`TOL_MAX`]; ModelError
    otherwise."""
    if type(tol) is float and TOL_MIN <= tol <= TOL_MAX:
        return tol
    try:
        ok = TOL_MIN <= float(tol) <= TOL_MAX
    except (TypeError, ValueError):
        ok = False
    if not ok or isinstance(tol, bool | str):
        raise ModelError(
            "`tol` must be a number in [1e-12, 1e-4] (the"
            f" tolerances an answer can be certified to in double precision;"
            f" default 1e-9), got {tol!r}"
        )
    return float(tol)


def check_time_limit(time_limit: Any) -> float:
    """`time_limit` as seconds > 0; ModelError otherwise."""
    if type(time_limit) is float and time_limit > 0:
        return time_limit
    try:
        ok = float(time_limit) > 0 and not isinstance(time_limit, bool | str)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ModelError(
            f"`time_limit` must be a number of seconds > 0, got {time_limit!r}"
        )
    return float(time_limit)


def check_solver(solver: Any) -> str:
    """`solver` as one of :data:`SOLVERS`."""
    if solver not in SOLVERS:
        raise ModelError(f"`solver` must be one of {SOLVERS}, got {solver!r}")
    return str(solver)


def warm_codes(warm_start: Any, s: int) -> np.ndarray | None:
    """The active bounds to start from: None, -1/0/+1 per cable, or a
    StaticsSolution (its active bounds)."""
    if warm_start is None:
        return None
    if isinstance(warm_start, StaticsSolution):
        if len(warm_start.active_bounds) != s:
            raise ModelError(
                f"`warm_start` is the solution of a robot with"
                f" {len(warm_start.active_bounds)} cables; this one has {s}"
            )
        return codes_of(warm_start.active_bounds)
    try:
        codes = np.sign(np.asarray(warm_start, dtype=float))
    except (TypeError, ValueError) as err:
        raise ModelError(
            f"`warm_start` must be a StaticsSolution or -1/0/+1 per cable, got {warm_start!r}"
        ) from err
    if codes.shape != (s,) or not np.all(np.isfinite(codes)):
        raise ModelError(f"`warm_start` must have shape ({s},), got {codes.shape}")
    out: np.ndarray = codes.astype(np.int64)
    return out


@functools.lru_cache(maxsize=256)
def codes_of(active_bounds: tuple[str, ...]) -> np.ndarray:
    """-1 / 0 / +1 per cable from active-bound labels (few patterns recur
    along a motion: cached, read-only)."""
    codes = np.array(
        [-1 if a == "min_force_density" else (1 if a else 0) for a in active_bounds],
        dtype=np.int64,
    )
    codes.setflags(write=False)
    return codes


def independent_rows(
    A: Any, b: FloatArray, kept: IntArray, bars: Any
) -> np.ndarray | None:
    """Which of the scaled rows A y = b to keep (a mask), leaving out one
    moment row of each bar (a 3D body with its nodes on a line, see
    :attr:`Plan.axial_rows`) where its rows are dependent, as the moment
    about the bar's own line makes them: the row left out follows from
    the others, exactly, and the certificate still checks it. Dependent
    rows make DAQP report infeasible and HiGHS's presolve fail on poses
    that have an answer. None where every row stays."""
    top = max(float(np.abs(b).max(initial=0.0)), 1e-300)
    position = {int(r): i for i, r in enumerate(kept)}
    drop = []
    for forces, moments in bars:
        present = [r for r in forces + moments if r in position]
        rows = [position[r] for r in present]
        if len(rows) < 2:
            continue
        block = A[rows].toarray() if hasattr(A, "toarray") else A[rows]
        block = block[:, np.any(block != 0, axis=0)]
        U, sv, _ = np.linalg.svd(block, full_matrices=True)
        sizes = np.zeros(len(rows))
        sizes[: sv.size] = sv
        if sizes[-1] > 1e-10 * max(sizes[0], 1e-300):
            continue  # (not dependent in this pose)
        v = U[:, -1]  # v^T block = 0
        if abs(float(v @ b[rows])) > 1e-9 * top:
            continue  # inconsistent: for the diagnosis to see
        candidates = [i for i, r in enumerate(present) if r in moments]
        if candidates:  # the moment row that the others determine best
            j = max(candidates, key=lambda i: abs(v[i]))
            if abs(v[j]) >= 1e-3 * float(
                np.abs(v).max()
            ):  # (else not this row's doing)
                drop.append(rows[j])
    if not drop:
        return None
    keep = np.ones(kept.size, dtype=bool)
    keep[drop] = False
    return keep


# ------------------------------------------------------------- one pose, whole
class Pose:
    """One pose in the kernel's rows: its plan, work space and output row,
    and the StaticsProblem it stands for (built when first needed)."""

    def __init__(
        self,
        plan: Plan,
        W: tuple[Any, ...],
        status: int,
        problem: StaticsProblem | Callable[[], StaticsProblem],
        sparse: bool = False,
        compiled: Any = None,
    ):
        self.plan = plan
        self.sparse = sparse
        self.SI, self.SF = plan.SI, plan.SF
        self.W = W
        self.status = status
        self.compiled = compiled  # (the flat work and output row of the compiled route)
        self.out: Any = (
            [0.0] * K.output_width(plan.num_cables, plan.num_rows)
            if compiled is None
            else compiled[1]
        )
        self._problem = problem
        # the least tol an answer inside the bounds has met (for a message
        # when none meets the tol asked for)
        self.reached = float("inf")

    def _reached(self, eq: float, viol: float, stat: float) -> None:
        if viol <= K.ROUNDING and np.isfinite(eq) and np.isfinite(stat):
            self.reached = min(self.reached, max(float(eq), float(stat)))

    @property
    def problem(self) -> StaticsProblem:
        """The pose's StaticsProblem."""
        if callable(self._problem):
            self._problem = self._problem()
        return self._problem

    def scaled(self, noise: bool = False) -> Scaled:
        """The scaled QP of the kept rows, its size divided out (so that a
        backend's absolute tolerances mean the same in mN and in kN); rows
        of rounding noise left out unless `noise` (for the diagnosis, which
        must see a load no cable can take)."""
        WS, WE, WM = self.W[0], self.W[1], self.W[2]
        SI = self.SI
        s, ne = self.plan.num_cables, int(SI[K.SIZES][K.NE_])
        kept_all = np.asarray(SI[K.KEPT][: int(SI[K.SIZES][K.MQ_])], dtype=np.int64)
        zero = np.asarray(WM[K.ZERO][: self.plan.num_rows])
        kept = kept_all if noise else kept_all[zero[kept_all] < 0.5]
        position = np.full(self.plan.num_rows + 1, -1, dtype=np.int64)
        position[kept] = np.arange(kept.size)
        entry = np.asarray(SI[K.ENTRY_ROWS][: s * ne], dtype=np.int64)
        rows = position[np.where(entry >= 0, entry, self.plan.num_rows)]
        vals = np.asarray(WE[K.SV][: s * ne], dtype=float)
        cols = np.repeat(np.arange(s), ne)
        on = rows >= 0
        if self.sparse:
            import scipy.sparse as sp

            A: Any = sp.csc_array(
                sp.coo_array((vals[on], (rows[on], cols[on])), shape=(kept.size, s))
            )
        else:
            A = np.zeros((kept.size, s))
            np.add.at(A, (rows[on], cols[on]), vals[on])
        P = None
        if not self.plan.diagonal:
            d = np.asarray(WS[K.DCOL][:s])
            P = d[:, None] * self.plan.weights * d[None, :]
        b = np.asarray(WM[K.BS], dtype=float)[kept]
        lo = np.asarray(WS[K.LOS][:s], dtype=float)
        up = np.asarray(WS[K.UPS][:s], dtype=float)
        if self.plan.axial_rows:
            keep = independent_rows(A, b, kept, self.plan.axial_rows)
            if keep is not None:
                A, b, kept = A[keep], b[keep], kept[keep]
        sigma = max(
            float(np.abs(b).max(initial=0.0)),
            float(np.abs(lo[np.isfinite(lo)]).max(initial=0.0)),
        )
        sigma = sigma if sigma > 0 and np.isfinite(sigma) else 1.0
        return Scaled(
            A=A, b=b / sigma, lo=lo / sigma, up=up / sigma, P=P,
            kept=kept, sigma=sigma,
        )  # fmt: skip

    def certify(self, res: Result, tol: float, S: Scaled) -> bool:
        """Judge a backend's answer by the kernel's certificate (writing
        the answer into the output row); whether it passed. Where the rows
        and bounds pass and the multipliers do not, these are recovered
        once by bounded least squares and judged again."""
        assert res.y is not None and res.lam is not None
        y_ = S.sigma * res.y
        passed, balanced = self._judge(y_, res.lam, S, tol, res.iterations)
        large = not self.sparse and S.num_cables > LEAST_SQUARES_MAX_CABLES
        if passed or not balanced or large:
            return passed
        Py = y_ if S.P is None else S.P @ y_
        recovered = multipliers_by_least_squares(
            S, res.y, Py / S.sigma, tol, start=res.lam
        )
        if recovered is None:
            return False
        return self._judge(y_, recovered, S, tol, res.iterations)[0]

    def _judge(
        self, y: FloatArray, lam: FloatArray, S: Scaled, tol: float, steps: int
    ) -> tuple[bool, bool]:
        """The certificate of (y, lam) (y in the kernel's units, lam the
        scaled multipliers of S's rows), compiled or on Python floats;
        written into the output row where it passes. Returns (passed,
        whether the rows and bounds pass)."""
        WS, WE, WM = self.W[0], self.W[1], self.W[2]
        s, m = self.plan.num_cables, self.plan.num_rows
        o = self.plan.scalars_at
        lam_full = np.zeros(m)
        lam_full[S.kept] = S.sigma * lam
        if self.compiled is not None:
            from . import _numba

            WS[K.Y][:s] = y
            WM[K.ZT][:m] = lam_full
            if S.P is not None:
                WS[K.YT][:s] = S.P @ y
            _numba.certify(self.plan, self.compiled[2], self.out, tol, S.P is None)
            eq, viol = self.out[o + K.EQ_RES], self.out[o + K.BOUND_VIOL]
            self._reached(eq, viol, self.out[o + K.STATIONARITY])
            passed = bool(self.out[o + K.STATUS] == K.OK)
            return passed, bool(eq <= tol and viol <= K.ROUNDING)
        WS[K.Y][:s] = [float(v) for v in y]
        Py = WS[K.Y] if S.P is None else [float(v) for v in S.P @ y]
        lam_ = lam_full.tolist()
        eq, viol, stat, passed = K.certify(
            self.SI, WE[K.SV], WM[K.BS], WM[K.ZERO], WS[K.LOS], WS[K.UPS],
            WS[K.Y], Py, lam_, tol, WS, WM,
        )  # fmt: skip
        self._reached(eq, viol, stat)
        if passed:
            K.write_answer(self.SI, WS, WE, WM, lam_, tol, self.out)
            K.rest_lengths(self.SI, self.SF, self.out)
            self.out[o + K.STATUS] = float(K.OK)
            self.out[o + K.EQ_RES], self.out[o + K.BOUND_VIOL] = eq, viol
            self.out[o + K.STATIONARITY] = stat
            self.out[o + K.STEPS] = float(steps)
        return bool(passed), bool(eq <= tol and viol <= K.ROUNDING)

    def newton(self, guess: Any, tol: float, S: Scaled) -> Result:
        """The kernel's Newton method on this pose (on Python floats), from
        the active bounds `guess`; the multipliers of S's rows."""
        WS, WE, WM, WN, WMM, WR, WB = self.W
        g = [0] * self.plan.num_cables if guess is None else [int(v) for v in guess]
        status, steps = K.solve_qp(
            self.SI, WS, WE, WM, WMM, WB, g, tol, K.MAX_STEPS, True, False
        )  # fmt: skip
        if status == K.INFEASIBLE:
            return Result(
                "infeasible",
                "active-set",
                iterations=int(steps),
                extra={"proven": True},
            )
        if status != K.OK:
            return Result("error", "active-set", message="no convergence")
        kept = self.SI[K.KEPT]
        mq = int(self.SI[K.SIZES][K.MQ_])
        lam = np.zeros(self.plan.num_rows)
        lam[kept[:mq]] = -np.asarray(WM[K.Z][:mq])
        y = np.asarray(WS[K.Y][: self.plan.num_cables], dtype=float)
        return Result(
            "optimal", "active-set", y / S.sigma, lam[S.kept] / S.sigma, int(steps)
        )


def multipliers_by_least_squares(
    S: Scaled,
    y: FloatArray,
    Py: FloatArray,
    tol: float,
    time_limit: float = LEAST_SQUARES_TIME,
    start: FloatArray | None = None,
) -> FloatArray | None:
    """Multipliers recovered independently of the solver (bounded least
    squares): lambda free and nu on the bounds y is at, with P y + A^T
    lambda + nu = 0, nu <= 0 at a lower and >= 0 at an upper bound.

    A dense problem's by BVLS on [A^T, I_active]; a sparse problem's by
    one sparse QP (:func:`tiso.solvers.sparse.signed_multipliers`, from
    `start`, the backend's, where they are not unique; the certificate
    judges what it gives), its solver given `time_limit` seconds."""
    k, n = S.A.shape
    size = max(float(np.abs(y).max(initial=0.0)), 1e-300)
    at_lo = y - S.lo <= 1e3 * tol * np.maximum(np.abs(S.lo), size)
    at_up = np.isfinite(S.up) & (S.up - y <= 1e3 * tol * np.maximum(np.abs(S.up), size))
    if hasattr(S.A, "tocsc"):
        from .solvers import sparse

        z0 = np.zeros(k) if start is None else -np.asarray(start, dtype=float)
        z = sparse.signed_multipliers(
            sparse.Normal(S.A), Py, z0, ~(at_lo | at_up), at_lo, at_up, tol,
            time.perf_counter() + time_limit, strict=False,
        )  # fmt: skip
        return None if z is None else -z
    import scipy.optimize

    act = np.flatnonzero(at_lo | at_up)
    A = S.A
    M = np.hstack([A.T, np.eye(n)[:, act]])
    if M.shape[1] == 0:
        return np.zeros(k)
    lo_nu = np.where(at_up[act], 0.0, -np.inf)
    hi_nu = np.where(at_lo[act], 0.0, np.inf)
    both = at_lo[act] & at_up[act]
    lo_nu[both], hi_nu[both] = -np.inf, np.inf
    lo = np.concatenate([np.full(k, -np.inf), lo_nu])
    hi = np.concatenate([np.full(k, np.inf), hi_nu])
    try:
        res = scipy.optimize.lsq_linear(
            M, -Py, bounds=(lo, hi), method="bvls", lsq_solver="exact"
        )
    except (ValueError, np.linalg.LinAlgError):
        return None
    out: FloatArray = res.x[:k]
    return out


def solve_pose(
    pose: Pose,
    *,
    solver: str,
    tol: float,
    warm_start: Any,
    time_limit: float,
    proven: bool = False,
) -> StaticsSolution:
    """The certify-and-diagnose loop of one formulated pose: every backend
    in turn until one answer certifies; else the diagnosis explains, or
    SolverError. `proven`: the kernel already showed it infeasible."""
    t0 = time.perf_counter()
    o = pose.plan.scalars_at
    if pose.status == K.BOUNDS_CONFLICT:
        lo = np.asarray(pose.W[0][K.LO][: pose.plan.num_cables])
        up = np.asarray(pose.W[0][K.UP][: pose.plan.num_cables])
        raise infeasible_error(
            pose.problem,
            Diagnosis("bounds_conflict", np.flatnonzero(up < lo)),
            pose.plan.robot,
        )
    if pose.compiled is None:
        live = K.prepare(
            pose.SI, pose.status, pose.W[0], pose.W[1], pose.W[2], pose.out
        )
    else:  # (scaled by the compiled formulation)
        live = int(pose.out[o + K.STATUS]) == K.OK
    if not live:
        raise ModelError(
            "the problem holds values that are not finite numbers: a coordinate,"
            " mass, load or stiffness is too large (or NaN)"
        )
    S = pose.scaled()
    S_all = _Rows(pose)  # (the diagnosis sees every row)
    d = np.asarray(pose.W[0][K.DCOL][: pose.plan.num_cables])
    lengths = np.asarray(pose.W[0][K.ELL][: pose.plan.num_cables])
    if proven:
        raise lazy_infeasible(pose, S_all(), d, lengths, tol, time_limit)
    first = "sparse" if pose.sparse else "daqp"
    names = [first, "clarabel"] if solver == "auto" else [solver]
    if solver == "active-set" and not pose.plan.diagonal:
        raise ModelError(
            "solver 'active-set' needs a diagonal objective (weights (s,))"
        )
    if (
        solver == "auto"
        and pose.sparse
        and pose.plan.num_cables <= DENSE_FALLBACK_CABLES
    ):
        names.append(
            "daqp"
        )  # (dense: where the sparse normal equations cannot reach tol)
    notes = []
    diagnosed = False  # (the LPs run once, at the first claim of infeasibility)
    for name in names:
        res = _backend(name, pose, S, warm_start, tol, time_limit)
        if res.status == "optimal" and name == "clarabel" and pose.plan.diagonal:
            # an interior point's answer is inside the bounds: made exact by
            # an active-set finish from the bounds it is at
            guess = active_guess(res.y, S.lo, S.up)  # type: ignore[arg-type]
            for finish in ("sparse",) if pose.sparse else ("daqp", "active-set"):
                # (dense: DAQP first, exact to rounding, where the kernel's
                # Newton method stops at `tol`, which on stiffnesses over
                # many orders left q 1.4e-9 off; both from the same bounds)
                exact = _backend(finish, pose, S, guess, tol, time_limit)
                if exact.status == "optimal" and pose.certify(exact, tol, S):
                    return solution_of(pose, "clarabel", time.perf_counter() - t0)
        if res.status == "optimal" and pose.certify(res, tol, S):
            return solution_of(pose, res.solver, time.perf_counter() - t0)
        if res.status == "infeasible" and res.extra.get("proven"):
            # a Farkas certificate: detected; explained when first read
            raise lazy_infeasible(pose, S_all(), d, lengths, tol, time_limit)
        if res.status == "infeasible" and not diagnosed:
            found, diagnosed = diagnose(S_all(), d, lengths, time_limit), True
            sol = decided(pose, S, found, d, tol, time_limit, t0)
            if sol is not None:
                return sol
        if res.status == "infeasible":
            notes.append(
                f"{name}: reported infeasible, but an LP found a feasible point"
            )
        elif res.status == "optimal":
            notes.append(f"{name}: answer failed verification")
        else:
            notes.append(f"{name}: {res.message}")
    # no backend gave a verified answer: an infeasible problem can look like
    # this (e.g. DAQP cycling), so the diagnosis decides before giving up
    if not diagnosed:
        found = diagnose(S_all(), d, lengths, time_limit)
        sol = decided(pose, S, found, d, tol, time_limit, t0)
        if sol is not None:
            return sol
    pose.out[o + K.STATUS] = float(K.UNSOLVED)
    raise SolverError(unsolved_message(notes, pose.reached, tol))


class _Rows:
    """A pose's scaled QP with the rows of rounding noise, made when the
    diagnosis first needs it."""

    def __init__(self, pose: Pose):
        self.pose = pose
        self._S: Scaled | None = None

    def __call__(self) -> Scaled:
        if self._S is None:
            self._S = self.pose.scaled(noise=True)
        return self._S


def decided(
    pose: Pose,
    S: Scaled,
    found: Diagnosis | None,
    d: FloatArray,
    tol: float,
    time_limit: float,
    t0: float,
) -> StaticsSolution | None:
    """The outcome of a pose the diagnosis has seen: its certified answer at
    the relaxation found, InfeasibleError, or None (no relaxation beyond
    the bounds' rounding, and no answer certified: the backends failed).

    The one rule for a pose infeasible by little, whatever a route's
    backend made of it: the QP with the named bounds relaxed by the
    amounts found (by DAQP, or the sparse backend), its answer put back
    inside the bounds, is judged by the kernel's certificate (the bounds
    to rounding, every row to `tol` against its own terms): solved where
    it passes, infeasible where it does not.
    """
    if found is None:
        return None
    if found.kind in ("bounds", "min_force_density"):
        idx = found.indices
        t = np.zeros(S.num_cables)
        t[idx] = found.amounts / (d[idx] * S.sigma) * (1.0 + 1e-6)
        lower = found.kind == "min_force_density"
        relaxed = Scaled(
            S.A, S.b, S.lo - t if lower else S.lo, S.up if lower else S.up + t,
            S.P, S.kept, S.sigma,
        )  # fmt: skip
        guess = np.zeros(S.num_cables, dtype=np.int64)
        guess[idx] = -1 if lower else 1
        name = "sparse" if pose.sparse else "daqp"
        res = _backend(name, pose, relaxed, guess, tol, time_limit)
        if res.status == "optimal" and res.y is not None and res.y.size == t.size:
            y = np.clip(res.y, S.lo, S.up)
            inside = Result("optimal", res.solver, y, res.lam, res.iterations)
            if pose.certify(inside, tol, S):
                return solution_of(pose, res.solver, time.perf_counter() - t0)
    if not found.significant:
        return None
    raise infeasible_error(pose.problem, found, pose.plan.robot)


def _backend(
    name: str, pose: Pose, S: Scaled, warm_start: Any, tol: float, time_limit: float
) -> Result:
    if name == "daqp":
        from .solvers import daqp_

        if pose.sparse:  # (dense: where the sparse backends did not certify)
            S = Scaled(S.A.toarray(), S.b, S.lo, S.up, S.P, S.kept, S.sigma)
        return daqp_.solve(S, warm_start, time_limit)
    if name == "clarabel":
        from .solvers import clarabel_

        return clarabel_.solve(S, time_limit)
    if name == "sparse" or (name == "active-set" and pose.sparse):
        from .solvers import sparse

        return sparse.solve(
            S, warm_start, tol, time_limit, getattr(pose.plan, "notes", None)
        )
    return pose.newton(warm_start, tol, S)


def lazy_infeasible(
    pose: Pose,
    S: Scaled,
    d: FloatArray,
    lengths: FloatArray,
    tol: float,
    time_limit: float,
) -> InfeasibleError:
    """The error for a pose proven infeasible, explained when first read."""

    def explain() -> tuple[str, str, list[str]]:
        found = diagnose(S, d, lengths, time_limit)
        err = infeasible_error(
            pose.problem,
            found or Diagnosis("bounds"),
            pose.plan.robot,
        )
        return str(err), err.kind, err.cables

    return InfeasibleError(explain=explain, problem=lambda: pose.problem)


def solution_of(pose: Pose, solver: str, solve_time: float) -> StaticsSolution:
    """The StaticsSolution of a pose whose output row holds a certified answer."""
    return solution_from_row(
        pose.plan, np.asarray(pose.out), pose.problem, solver, solve_time
    )


def solution_from_row(
    plan: Any,
    row: FloatArray,
    problem: StaticsProblem,
    solver: str,
    solve_time: float,
    build_time: float | None = None,
    owned: bool = False,
) -> StaticsSolution:
    """A StaticsSolution from a pose's output row (see :mod:`tiso.kernel`);
    its arrays view a copy of the row (the row itself if `owned`)."""
    q, f, ell, u, lam, nu, codes, scalars = plan.row_fields
    r = row if owned else row.copy()
    eq, viol, stat, res, rel, _, steps, _ = r[scalars].tolist()
    sol: StaticsSolution = object.__new__(StaticsSolution)
    sol.__dict__.update(
        {  # (the frozen dataclass's fields, without its __init__'s cost)
            "problem": problem,
            "force_densities": r[q],
            "tensions": r[f],
            "cable_lengths": r[ell],
            "rest_lengths": r[u],
            "active_bounds": active_labels(plan, r[codes]),
            "equilibrium_residual": res,
            "relative_residual": rel,
            "eq_multipliers": r[lam],
            "bound_multipliers": r[nu],
            "checks": {
                "equality_residual": eq,
                "bound_violation": viol,
                "stationarity": stat,
            },
            "status": "optimal",
            "message": VERIFIED,
            "solver": solver,
            "iterations": int(steps),
            "solve_time": solve_time,
            "build_time": problem.build_time if build_time is None else build_time,
        }
    )
    return sol


def active_labels(plan: Any, codes: FloatArray) -> tuple[str, ...]:
    """The active-bound labels of the kernel's codes (few patterns recur:
    cached per plan)."""
    key = codes.tobytes()
    cache: dict[bytes, tuple[str, ...]] = plan.labels
    got = cache.get(key)
    if got is None:
        if len(cache) > 4096:
            cache.clear()
        got = cache[key] = tuple(ACTIVE_LABELS[int(c)] for c in codes.tolist())
    return got


# ------------------------------------------------------------------ the API
def unsolved_message(notes: list[str], reached: float, tol: float) -> str:
    """Why no answer was returned, and what to try: where an answer met
    the certificate to a looser tolerance than `tol`, that tolerance."""
    text = f"no solver returned a verified solution ({'; '.join(notes)})"
    if tol < reached <= 1e-4:
        text += (
            f"; the best answer inside the bounds meets equilibrium and"
            f" optimality to {reached:.1e} but not to tol={tol:g}: rounding in"
            f" double precision limits how exactly this pose can be solved;"
            f" pass tol >= {_round_up(reached):g}"
        )
    elif tol < 1e-9 and reached == float("inf"):
        text += f"; tol={tol:g} is tighter than the default 1e-9, which may be reached"
    return text


def _round_up(x: float) -> float:
    """The power of ten at or above `x`."""
    return float(10.0 ** np.ceil(np.log10(x)))


def solve_problem(
    problem: StaticsProblem,
    *,
    solver: str = "auto",
    tol: float = 1e-9,
    warm_start: Any = None,
    time_limit: float = 30.0,
) -> StaticsSolution:
    """Solve a built problem and verify the answer.

    Parameters
    ----------
    problem : StaticsProblem
    solver : {"auto", "active-set", "daqp", "clarabel"}, optional
        "auto" (default) tries DAQP, then Clarabel; "active-set" is the
        pose kernel's Newton method.
    tol : float, optional
        Relative tolerance of the verification (residual, bounds, KKT), at
        most 1e-4 (default 1e-9).
    warm_start : ndarray, shape (s,), or StaticsSolution, optional
        -1/0/+1 per cable: the active bounds of a nearby pose.
    time_limit : float, optional
        Seconds allowed to each solver call.

    Notes
    -----
    A sparse problem of :data:`tiso.engine.COMPILED_MIN_CABLES` cables or
    more is scaled and certified by the compiled pose kernel where numba
    is installed (compiled once per install, said on stderr; the same code
    as on Python floats, to the same bits), unless TISO_COMPILED=0.

    Raises
    ------
    InfeasibleError
        No force densities satisfy the constraints; the message says which.
    SolverError
        No solver returned a verified answer.
    """
    solver = check_solver(solver)
    tol = check_tol(tol)
    time_limit = check_time_limit(time_limit)
    import scipy.sparse as sp

    check_problem_shapes(problem)
    A_values = problem.A_b.data if sp.issparse(problem.A_b) else problem.A_b
    for what, arr in (
        ("A_b", A_values),
        ("p_b", problem.p_b),
        ("weights", problem.weights),
        ("lower", problem.lower),
        ("upper", np.nan_to_num(problem.upper, posinf=0.0)),
    ):
        if not np.all(np.isfinite(arr)):
            raise ModelError(
                f"the problem's {what} holds values that are not finite numbers: a"
                " coordinate, mass, load or stiffness is too large (or NaN)"
            )
    codes = warm_codes(warm_start, problem.num_cables)
    sparse = bool(sp.issparse(problem.A_b))
    # a large sparse problem is scaled and certified by the compiled kernel,
    # as a large robot's pose is (the same code on Python floats: minutes)
    compiled = sparse and use_compiled(None, 1, problem.num_cables)
    plan, W, flat = problem_rows(problem, compiled=compiled)
    status = K.BOUNDS_CONFLICT if np.any(problem.upper < problem.lower) else K.OK
    if sparse and not plan.diagonal:
        raise ModelError("a sparse problem needs a diagonal objective (weights (s,))")
    given = None
    if flat is not None and status == K.OK:
        row = np.zeros(K.output_width(plan.num_cables, plan.num_rows))
        _compiled().prepare(plan, flat, row)
        given = (W, row, flat)
    return solve_pose(
        Pose(plan, W, status, problem, sparse=sparse, compiled=given),  # type: ignore[arg-type]
        solver=solver,
        tol=tol,
        warm_start=codes,
        time_limit=time_limit,
    )


def solve_inverse_statics(
    robot: Robot,
    pose: Any,
    *,
    objective: str | ArrayLike = "energy",
    min_force_density: float | ArrayLike | None = None,
    min_rest_length: float | ArrayLike | None = None,
    max_tension: float | ArrayLike | None = None,
    external_forces: ArrayLike | None = None,
    solver: str = "auto",
    tol: float = 1e-9,
    moment_reference: str = "body",
    time_limit: float = 30.0,
    sparse: bool | None = None,
    warm_start: Any = None,
    compiled: bool | None = None,
) -> StaticsSolution:
    """Find the optimal cable force densities that hold one pose still.

    Takes the arguments of :func:`build_inverse_statics` and
    :func:`solve_problem` (`solver`, `tol`, `time_limit`, `warm_start`).
    The solution returned has been verified: equilibrium residual on every
    row, bounds and KKT optimality on every cable, each to `tol` against
    that row's or cable's own terms.

    Parameters
    ----------
    warm_start : StaticsSolution or ndarray, shape (s,), optional
        The solution of a nearby pose (or its active bounds, -1/0/+1 per
        cable), to start from: in a control loop, the last call's answer.
    compiled : bool, optional
        Solve on the compiled route (the pose kernel compiled by numba;
        compiled once per install, then microseconds a pose): True, False,
        or None (default: only where the environment says TISO_COMPILED=1).

    Raises
    ------
    InfeasibleError
        If no tensions exist; the message names the kind of constraint that
        cannot be met and, where it can, the cables.
    ModelError
        For malformed arguments.
    SolverError
        If no solver returned a verified answer.
    """
    t0 = time.perf_counter()
    solver = check_solver(solver)
    tol = check_tol(tol)
    time_limit = check_time_limit(time_limit)
    if sparse not in (None, True, False):
        raise ModelError(f"`sparse` must be True, False or None, got {sparse!r}")
    plan = plan_for(
        robot,
        objective=objective,
        min_force_density=min_force_density,
        min_rest_length=min_rest_length,
        max_tension=max_tension,
        moment_reference=moment_reference,
    )
    large = plan.diagonal and (
        (plan.num_cables >= SPARSE_MIN_CABLES) if sparse is None else sparse
    )
    fast = solver in ("auto", "active-set") and plan.diagonal and not large
    if fast and use_compiled(compiled, 1, 0):
        sol = _compiled_pose(plan, pose, external_forces, warm_start, tol, t0)
        if sol is not None:
            return sol
    X = robot.node_coordinates(pose)
    extra = check_external_forces(
        external_forces, [(robot.num_nodes, robot.dimension)], robot
    )
    codes = warm_codes(warm_start, robot.num_cables)
    one = formulated_pose(plan, X, extra, large=large, compiled=compiled, t0=t0)
    return solve_pose(
        one, solver=solver, tol=tol, warm_start=codes, time_limit=time_limit
    )


def formulated_pose(
    plan: Plan,
    X: FloatArray,
    extra: FloatArray | None,
    *,
    large: bool,
    compiled: bool | None = None,
    t0: float | None = None,
    warn: bool = True,
) -> Pose:
    """A pose formulated by the kernel, ready for :func:`solve_pose`: on
    Python floats, or (a large robot on the compiled route) compiled; raises
    for a pose that cannot be formulated. `large`: the sparse backends."""
    flat = None
    if large and use_compiled(compiled, 1, plan.num_cables):
        from . import _numba

        W, row, buffers = _numba.formulate(plan, X, extra)
        o = plan.scalars_at
        status, unique = int(row[o + K.STATUS]), float(row[o + K.UNIQUE])
        flat = (W, row, buffers)
    else:
        status, unique, W = formulate_pose(plan, X, extra, dense=not large)
    check_formulation(plan, X, status, W)
    if unique == 0.0 and warn:
        warn_not_unique(plan, W)
    pose = Pose(
        plan,
        W,
        status,
        lambda: problem_from_work(plan, X, W, unique, sparse=large, t0=t0),
        sparse=large,
        compiled=flat,
    )
    pose.out[plan.scalars_at + K.UNIQUE] = unique
    return pose


def _compiled_pose(
    plan: Plan, pose: Any, external_forces: Any, warm_start: Any, tol: float, t0: float
) -> StaticsSolution | None:
    """One pose on the compiled route, given as pose vectors: its certified
    solution (the problem formulated when first read), or None where the
    pose is given otherwise or the kernel left it (the numpy route says why
    or solves it)."""
    robot = plan.robot
    shape = plan.pose_shape
    vector = _pose_vector(pose, shape)
    from_poses = vector is not None
    if vector is None:  # (a mapping, transforms, ...: node coordinates)
        vector = robot.node_coordinates(pose).reshape(1, -1)
    # (kept, read-only, to formulate the problem when first read: the
    # caller may change its array after the call; the kernel reads it too)
    given = vector.copy()
    given.setflags(write=False)
    extra = (
        None
        if external_forces is None
        else check_external_forces(
            external_forces, [(robot.num_nodes, robot.dimension)], robot
        )
    )
    codes = warm_codes(warm_start, plan.num_cables)
    rows = _compiled().solve_poses(
        plan, given, extra, codes, tol, K.MAX_STEPS, True, from_poses
    )
    row = rows[0]
    o = plan.scalars_at
    status = row[o + K.STATUS]

    def coordinates() -> FloatArray:
        if from_poses:
            return robot.node_coordinates(given.reshape(shape))
        X: FloatArray = given.reshape(robot.num_nodes, robot.dimension)
        return X

    if status != K.OK:
        if status in (K.INFEASIBLE, K.BOUNDS_CONFLICT):
            # proven (a Farkas certificate, or a cable's bounds that cross):
            # explained when first read
            raise _proven_infeasible(plan, coordinates, extra, tol)
        return None
    if row[o + K.UNIQUE] == 0.0:
        warn_not_unique(plan, None, coordinates=coordinates)

    def problem() -> StaticsProblem:  # (formulated compiled, as it was solved)
        W, formulated, _ = _compiled().formulate(plan, given, extra, from_poses)
        n, d = robot.num_nodes, robot.dimension
        X = np.array(W[3][K.XN][: n * d]).reshape(n, d)
        unique = float(formulated[o + K.UNIQUE])
        return problem_from_work(plan, X, W, unique, sparse=False, t0=t0)

    t1 = time.perf_counter()
    return solution_from_row(
        plan, row, DeferredProblem(problem), "active-set", t1 - t0, 0.0, owned=True
    )


def _pose_vector(pose: Any, shape: tuple[int, int]) -> FloatArray | None:
    """`pose` as one row of pose vectors, shape (1, nb p), where it is
    given as pose vectors; None where it is given otherwise."""
    if type(pose) is np.ndarray and pose.dtype == np.float64 and pose.shape == shape:
        return pose.reshape(1, -1)
    if isinstance(pose, Mapping):
        return None
    try:
        vector = as_floats(pose, "`pose`")
    except ModelError:
        raise
    except (TypeError, ValueError):
        return None
    if vector.size != shape[0] * shape[1] or vector.ndim not in (1, 2):
        return None
    if vector.ndim == 2 and vector.shape != shape:
        return None
    return vector.reshape(1, -1)


def _proven_infeasible(
    plan: Plan,
    coordinates: Callable[[], FloatArray],
    extra: FloatArray | None,
    tol: float,
) -> InfeasibleError:
    """The error for a pose the compiled kernel proved infeasible: its
    problem and explanation made on the numpy route when first read."""
    cache: dict[str, InfeasibleError] = {}

    def found() -> InfeasibleError:
        if "err" not in cache:
            X = coordinates()
            status, unique, W = formulate_pose(plan, X, extra)
            one = Pose(plan, W, status, lambda: problem_from_work(plan, X, W, unique))
            try:
                solve_pose(one, solver="auto", tol=tol, warm_start=None,
                           time_limit=30.0, proven=True)  # fmt: skip
            except InfeasibleError as err:
                cache["err"] = err
        return cache["err"]

    def explain() -> tuple[str, str, list[str]]:
        err = found()
        return str(err), err.kind, err.cables

    return InfeasibleError(explain=explain, problem=lambda: found().problem)


def _compiled() -> Any:
    """tiso._numba, imported at the first compiled solve (numba is slow to import)."""
    global _NUMBA
    if _NUMBA is None:
        from . import _numba

        _NUMBA = _numba
    return _NUMBA


_NUMBA: Any = None


# ---------------------------------------------------------------- the errors
def _names(problem: StaticsProblem, idx: Any) -> str:
    """The cables of `idx`, named (the first six)."""
    return listed(idx, fmt=lambda i: repr(problem.cable_names[i]))


def infeasible_error(
    problem: StaticsProblem, found: Diagnosis, robot: Any = None
) -> InfeasibleError:
    """The error that reports a diagnosis (of a pose of `robot`, where
    known: its motors are named where their torque limits bind)."""
    return InfeasibleError(
        infeasible_message(problem, found, robot),
        kind=found.kind,
        cables=[problem.cable_names[i] for i in found.indices]
        if found.kind != "equilibrium"
        else [],
        problem=problem,
    )


#: Each kind of upper limit, in words, and what relaxes it (a tension
#: limit is not moved by the stiffness or u_min, a rest-length one is).
_UPPER_LIMITS = {
    "min_rest_length": (
        "minimum rest length",
        "stiffer cables or a smaller min_rest_length",
    ),
    "max_tension": (
        "maximum tension",
        "a higher max_tension, with stronger cables or actuators",
    ),
}


def _motors(problem: StaticsProblem, indices: Any, robot: Any) -> str:
    """:func:`tiso.diagnosis.motor_limits` of the cables whose upper bound
    is their tension limit (not a minimum rest length)."""
    if robot is None:
        return ""
    at_tension = [i for i in indices if problem.upper_source[i] == "max_tension"]
    return motor_limits(robot, at_tension, problem.max_tension)


def _motion(row: str) -> str:
    """The motion of an equilibrium row, by its label (:attr:`Plan.row_labels`:
    "force Fx on body 'v2'" is "'v2' along x", "moment My on body 'v2'" is
    "'v2' turning about y"); another label as it is."""
    force = re.fullmatch(r"force F([xyz]) on body (.+)", row)
    if force:
        return f"{force[2]} along {force[1]}"
    moment = re.fullmatch(r"moment M([xyz]?) on body (.+)", row)
    if moment:
        return f"{moment[2]} turning" + (f" about {moment[1]}" if moment[1] else "")
    return row


def infeasible_message(
    problem: StaticsProblem, found: Diagnosis, robot: Any = None
) -> str:
    """What cannot be met, in words, and what to change."""
    kind, indices, amounts = found.kind, found.indices, found.amounts
    if kind == "equilibrium":
        # (the rows where the least-squares forces leave the loads unbalanced:
        # that residual is a motion of the bodies no cable resists, along
        # which the loads do work; a row's load itself may be zero)
        rows = [_motion(problem.row_labels[i]) for i in indices[:4]]
        where = f" (most: {'; '.join(rows)})" if rows else ""
        return (
            "equilibrium cannot be met: no cable forces, of any sign, balance the loads."
            f" The cables leave a motion of the bodies free, and the loads do work along it{where}:"
            " check that every free body is held by enough cables in different directions"
            " (in general at least 3 per body in 2D, 6 in 3D), and the loads and anchors."
        )
    if kind == "bounds_conflict":

        def cause(i: int) -> tuple[str, float]:
            """What sets cable i's upper bound below c (said once where every
            cable has the same cause)."""
            if problem.upper_source[i] == "min_rest_length":
                limit = f"u_min {problem.min_rest_length[i]:.4g} m"
            else:
                limit = f"max tension {problem.max_tension[i]:.4g} N"
            return limit, float(problem.lower[i])

        # (the causes of the cables whose raw causes differ: each formatted once)
        raw = {
            (
                problem.upper_source[i],
                float(
                    problem.min_rest_length[i]
                    if problem.upper_source[i] == "min_rest_length"
                    else problem.max_tension[i]
                ),
                float(problem.lower[i]),
            ): i
            for i in indices
        }
        one = len(indices) > 1 and len({cause(i) for i in raw.values()}) == 1

        def part(i: int) -> str:
            name, length = problem.cable_names[i], f"length {problem.lengths[i]:.4g} m"
            limit, c = cause(i)
            upper = f"q <= {problem.upper[i]:.4g} N/m"
            if one:
                return f"{name!r} ({length}, {upper})"
            if problem.upper_source[i] == "min_rest_length":
                return f"{name!r} ({length}, {limit} allows {upper} < c = {c:.4g} N/m)"
            return f"{name!r} ({limit} allows {upper} < c = {c:.4g} N/m)"

        if one:
            limit, c = cause(indices[0])
            cables = listed(indices, fmt=part)
            shown = listed(
                [f"{cables}: their {limit} allows less than c = {c:.4g} N/m"]
            )
        else:
            shown = listed(indices, sep="; ", fmt=part)
        return (
            "bounds conflict: the upper limit on the force density is below the minimum"
            " force density for cable(s) "
            + shown
            + "."
            + _motors(problem, indices, robot)
            + " Lower the minimum"
            " rest length or the minimum force density, or raise the tension limit."
        )
    if kind == "min_force_density":
        shortfalls = listed(
            f"{problem.cable_names[i]!r} by {a * problem.lengths[i]:.3g} N ({a:.3g} N/m)"
            for i, a in zip(indices, amounts, strict=False)
        )
        if not np.any(np.asarray(problem.lower)[indices] > 0):
            # (no minimum was asked for: these cables would have to push)
            return (
                "no tension-only equilibrium: holding this pose needs cable(s)"
                f" {_names(problem, indices)} to push, and cables only pull (one smallest"
                f" shortfall, counted in tension: {shortfalls}). Add cables, or change the pose."
            )
        return (
            "minimum force density cannot be met: holding this pose needs cable(s)"
            f" {_names(problem, indices)} below their minimum force density c or in"
            f" compression (one smallest shortfall, counted in tension: {shortfalls})."
            " Lower min_force_density for them, add cables, or change the pose."
        )
    kinds = [k for k in sorted({problem.upper_source[i] for i in indices}) if k]
    label = " and ".join(_UPPER_LIMITS[k][0] for k in kinds)
    relaxation = listed(
        f"{problem.cable_names[i]!r} needs {a * problem.lengths[i]:.3g} N more"
        for i, a in zip(indices, amounts, strict=False)
    )
    ways = "; ".join(_UPPER_LIMITS[k][1] for k in kinds)
    return (
        f"{label or 'upper bound'} cannot be met: with every cable at or above its minimum"
        f" force density, cable(s) {_names(problem, indices)} must exceed their limit"
        f" (one smallest relaxation, counted in tension: {relaxation})."
        + _motors(problem, indices, robot)
        + " Relax those limits"
        + (f" ({ways})" if ways else "")
        + ", lower min_force_density, or change the pose."
    )
