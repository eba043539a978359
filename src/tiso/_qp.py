r"""The QP adapter: the one place where the statics problem meets a QP solver.

It solves

.. math::

    \min_x \tfrac12 x^\top P x \quad \text{s.t.} \quad A x = b,\quad
    l \le x \le u,

with P positive definite (the force densities' weight R), and certifies the
answer before anyone sees it.

Pipeline
--------
1. Scale: x = D x~ with D = diag(P)^(-1/2), so the weight has unit diagonal,
   and every equality row to unit infinity norm.
2. Drop linearly dependent equality rows (QR with column pivoting) and check
   that they are consistent; if not, no force densities of any sign balance
   the loads.
3. Solve with DAQP (exact dual active set, microseconds on small problems);
   if it fails or its answer does not certify, with Clarabel (interior
   point) followed by an exact active-set polish.
4. Certify: equality residual, bounds, and the KKT conditions with
   multipliers of the right sign. An infeasibility claim is confirmed by an
   independent LP that also says which bounds must be relaxed: DAQP for
   small problems, its answer used only if certified optimal (primal and
   dual feasibility, complementary slackness) and unique in what it
   reports, else HiGHS.

Every solver call has an iteration and time limit, so nothing hangs.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.linalg.lapack
import scipy.optimize
import scipy.sparse as sp

from ._typing import FloatArray, IntArray

SOLVERS = ("auto", "daqp", "clarabel")


@dataclass
class QPResult:
    """Outcome of :func:`solve_qp` in the caller's (unscaled) units."""

    status: str  # "optimal", "infeasible" or "error" (no verified answer)
    x: FloatArray | None = None
    eq_multipliers: FloatArray | None = None  # lambda, shape (m_eq,)
    bound_multipliers: FloatArray | None = None  # nu: < 0 at lower, > 0 at upper
    solver: str = ""
    iterations: int = 0
    solve_time: float = 0.0
    checks: dict[str, float] = field(default_factory=dict)
    rank: int = 0
    # infeasibility diagnosis
    kind: str = ""
    indices: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    amounts: FloatArray = field(default_factory=lambda: np.zeros(0))
    message: str = ""


class _Scaled:
    """The problem after scaling and row reduction."""

    def __init__(
        self,
        P: FloatArray,
        A: FloatArray,
        b: FloatArray,
        lb: FloatArray,
        ub: FloatArray,
    ):
        diag = np.diag(P) if P.ndim == 2 else P
        self.diagonal = P.ndim == 1
        self.d = 1.0 / np.sqrt(diag)
        self.P = (
            (self.d[:, None] * P * self.d[None, :])
            if P.ndim == 2
            else np.ones_like(diag)
        )
        Ad = A * self.d[None, :]
        rownorm = np.abs(Ad).max(axis=1, initial=0.0)
        # rows that are rounding noise (e.g. a point body's moments about itself)
        top = float(rownorm.max(initial=0.0))
        self.zero_rows = rownorm <= 1e-12 * top
        safe = np.where(self.zero_rows, 1.0, rownorm)
        self.rho = np.where(self.zero_rows, 1.0 / max(top, 1e-300), 1.0 / safe)
        self.A = self.rho[:, None] * Ad
        self.A[self.zero_rows] = 0.0
        self.b = self.rho * b
        self.lb = lb / self.d
        self.ub = ub / self.d
        self.n = P.shape[0]
        self.rank, self.keep, self.Q, self.R = _independent_rows(self.A)
        self.Ak = self.A[self.keep]
        self.bk = self.b[self.keep]
        # the minimum-norm solution of the kept rows: Q_r R_r^-T b
        if self.rank:
            z, info = scipy.linalg.lapack.dtrtrs(self.R, self.bk, lower=0, trans=1)
            if info != 0:  # pragma: no cover - R has a nonzero diagonal
                raise np.linalg.LinAlgError(f"dtrtrs failed ({info})")
            x0 = self.Q @ z
        else:
            x0 = np.zeros(self.n)
        self.sigma = size_of_x(x0, self.lb)
        self.x0 = x0 / self.sigma
        self.b = self.b / self.sigma
        self.bk = self.bk / self.sigma
        self.lb = self.lb / self.sigma
        self.ub = self.ub / self.sigma
        self.relax = np.ones(self.n)  # cost of relaxing each bound (diagnosis)

    def Px(self, x: FloatArray) -> FloatArray:
        return x if self.diagonal else self.P @ x

    def full_multipliers(self, lam_keep: FloatArray) -> FloatArray:
        lam = np.zeros(self.A.shape[0])
        lam[self.keep] = lam_keep
        return lam


def size_of_x(x0: FloatArray, lb: FloatArray) -> float:
    """sigma, the size x is divided by (x = sigma * d * x_hat), so that the
    solvers' absolute tolerances mean the same for mN and kN problems: the
    largest of the minimum-norm solution and the finite lower bounds."""
    finite_lb = np.abs(lb[np.isfinite(lb)])
    sigma = max(float(np.abs(x0).max(initial=0.0)), float(finite_lb.max(initial=0.0)))
    return sigma if sigma > 0 and np.isfinite(sigma) else 1.0


def _independent_rows(A: FloatArray) -> tuple[int, IntArray, FloatArray, FloatArray]:
    """Rank, a maximal set of independent rows of A and their factor.

    QR with column pivoting of A^T: A[keep]^T = Q_r R_r, so the minimum-norm
    solution of A[keep] x = b is Q_r R_r^-T b.
    """
    n = A.shape[1]
    empty = (0, np.zeros(0, dtype=np.int64), np.zeros((n, 0)), np.zeros((0, 0)))
    if A.shape[0] == 0:
        return empty
    # LAPACK directly (geqp3 / orgqr): scipy.linalg.qr's checks cost more
    # than the factorisation on these small matrices
    qr, jpvt, tau, _, info = scipy.linalg.lapack.dgeqp3(np.array(A.T, order="F"))
    if info != 0:  # pragma: no cover - LAPACK argument error
        raise np.linalg.LinAlgError(f"dgeqp3 failed ({info})")
    k = min(A.shape)
    diag = np.abs(np.diagonal(qr)[:k])
    if diag.size == 0 or diag[0] == 0.0:
        return empty
    rank = int(np.count_nonzero(diag > 1e-10 * diag[0]))
    Q, _, info = scipy.linalg.lapack.dorgqr(qr[:, :k], tau[:k])
    if info != 0:  # pragma: no cover
        raise np.linalg.LinAlgError(f"dorgqr failed ({info})")
    R = np.triu(qr[:rank, :rank])
    return rank, (jpvt[:rank] - 1).astype(np.int64), Q[:, :rank], R


def solve_qp(
    P: FloatArray,
    A: FloatArray,
    b: FloatArray,
    lb: FloatArray,
    ub: FloatArray,
    *,
    solver: str = "auto",
    warm_start: FloatArray | None = None,
    tol: float = 1e-9,
    time_limit: float = 30.0,
    relax_weights: FloatArray | None = None,
) -> QPResult:
    """Solve and certify the QP; see the module docstring.

    Parameters
    ----------
    P : ndarray, shape (s,) or (s, s)
        Weight: a positive diagonal, or a symmetric positive definite matrix.
    A : ndarray, shape (m, s)
    b : ndarray, shape (m,)
    lb, ub : ndarray, shape (s,)
        Bounds (ub may hold +inf).
    solver : {"auto", "daqp", "clarabel"}
    warm_start : ndarray, shape (s,), optional
        -1 / 0 / +1 per variable: which bound was active at a nearby solution.
    tol : float
        Relative tolerance of the certificate.
    time_limit : float
        Seconds allowed to each solver call.
    relax_weights : ndarray, shape (s,), optional
        Cost per unit of x of relaxing a bound, for the infeasibility
        diagnosis (e.g. cable lengths, so that relaxations count in N).
    """
    t0 = time.perf_counter()
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            S = _Scaled(P, A, b, lb, ub)
    except (ValueError, np.linalg.LinAlgError) as err:  # inf/NaN from overflow
        return QPResult(status="error", message=f"the problem cannot be scaled: {err}")
    if relax_weights is not None:
        relax = relax_weights * S.d
        if np.all(np.isfinite(relax)) and relax.max(initial=0.0) > 0:
            S.relax = relax
    finite = [np.isfinite(a).all() for a in (S.A, S.b, S.lb, S.x0, S.d)]
    if not all(finite) or np.isnan(S.ub).any():
        return QPResult(
            status="error",
            message="the scaled problem is not finite: coordinates, masses, loads or"
            " stiffnesses are too large or too small to represent",
        )
    result = _solve_scaled(
        S, solver=solver, warm_start=warm_start, tol=tol, time_limit=time_limit
    )
    result.rank = S.rank
    result.solve_time = time.perf_counter() - t0
    if result.status == "optimal":
        assert result.x is not None and result.eq_multipliers is not None
        nu = -(S.Px(result.x) + S.A.T @ result.eq_multipliers)
        result.x = S.sigma * S.d * result.x
        result.bound_multipliers = S.sigma * nu / S.d
        result.eq_multipliers = S.sigma * S.rho * result.eq_multipliers
    elif result.kind in ("min_force_density", "bounds") and result.amounts.size:
        result.amounts = result.amounts * S.sigma * S.d[result.indices]
    return result


def _solve_scaled(
    S: _Scaled,
    *,
    solver: str,
    warm_start: FloatArray | None,
    tol: float,
    time_limit: float,
) -> QPResult:
    # 1. the equalities alone
    eq = _check_equalities(S, tol)
    if eq is not None:
        return eq
    conflict = np.flatnonzero(S.lb > S.ub)
    if conflict.size:
        return QPResult(status="infeasible", kind="bounds_conflict", indices=conflict)

    attempts = ["daqp", "clarabel"] if solver == "auto" else [solver]
    notes = []
    for name in attempts:
        if name == "daqp":
            res = _solve_daqp(S, warm_start, time_limit)
        else:
            res = _solve_clarabel(S, time_limit, tol)
        if res.status == "optimal":
            assert res.x is not None and res.eq_multipliers is not None
            cert = _certify(S, res.x, res.eq_multipliers, tol)
            if cert is not None:
                res.checks, res.eq_multipliers = cert
                return res
            notes.append(f"{name}: answer failed verification")
        elif res.status == "infeasible":
            diag = _diagnose(S, tol, time_limit)
            if diag is not None:
                diag.solver = name
                return diag
            notes.append(
                f"{name}: reported infeasible, but an LP found a feasible point"
            )
        else:
            notes.append(f"{name}: {res.message}")
    # no backend gave a verified answer: an infeasible problem can look like
    # this (e.g. DAQP cycling), so let the LP decide before giving up
    diag = _diagnose(S, tol, time_limit)
    if diag is not None:
        diag.solver = "highs"
        return diag
    return QPResult(status="error", message="; ".join(notes))


def _check_equalities(S: _Scaled, tol: float) -> QPResult | None:
    """Consistency of A x = b (all rows), with the minimum-norm solution."""
    A, b, x0 = S.A, S.b, S.x0
    r = A @ x0 - b
    scale = max(
        float(np.abs(b).max(initial=0.0)),
        float((np.abs(A) @ np.abs(x0)).max(initial=0.0)),
        1e-300,
    )
    bad = np.flatnonzero(np.abs(r) > 1e3 * tol * scale)
    if bad.size == 0:
        return None
    order = bad[np.argsort(-np.abs(r[bad]))]
    return QPResult(
        status="infeasible",
        kind="equilibrium",
        indices=order,
        amounts=r[order] * S.sigma / S.rho[order],
    )


def _solve_daqp(
    S: _Scaled, warm_start: FloatArray | None, time_limit: float
) -> QPResult:
    import daqp

    n, m = S.n, S.rank
    sense = np.zeros(n + m, dtype=np.int32)
    sense[n:] = 5
    if warm_start is not None:
        sense[:n][(warm_start < 0) & np.isfinite(S.lb)] = 3
        sense[:n][(warm_start > 0) & np.isfinite(S.ub)] = 1
    bu = np.concatenate([np.where(np.isfinite(S.ub), S.ub, 1e30), S.bk])
    bl = np.concatenate([np.where(np.isfinite(S.lb), S.lb, -1e30), S.bk])
    H = np.eye(n) if S.diagonal else np.ascontiguousarray(S.P)
    A = np.ascontiguousarray(S.Ak) if m else np.zeros((0, n))
    try:
        x, _, flag, info = daqp.solve(
            H,
            np.zeros(n),
            A,
            bu,
            bl,
            sense,
            iter_limit=20 * (n + m) + 1000,
            primal_tol=1e-10,  # x is normalised to O(1), see _Scaled
            time_limit=time_limit,
        )
    except Exception as err:  # pragma: no cover - defensive: backend crash
        return QPResult(status="error", solver="daqp", message=f"daqp raised {err!r}")
    names = {
        -1: "infeasible",
        -2: "cycling",
        -3: "unbounded",
        -4: "iteration limit",
        -5: "non-convex",
        -6: "overdetermined initial active set",
    }
    it = int(info.get("iterations", 0))
    if flag in (1, 2):
        x = np.asarray(x, dtype=float)
        lam = np.asarray(info["lam"], dtype=float)
        if x.shape != (n,) or lam.shape != (n + m,):
            return QPResult(
                status="error", solver="daqp", message="daqp's answer has a wrong size"
            )
        return QPResult(
            status="optimal",
            x=x,
            eq_multipliers=S.full_multipliers(lam[n:]),
            solver="daqp",
            iterations=it,
        )
    if flag == -1:
        return QPResult(status="infeasible", solver="daqp", iterations=it)
    return QPResult(
        status="error", solver="daqp", message=names.get(flag, f"exit flag {flag}")
    )


def _solve_clarabel(S: _Scaled, time_limit: float, tol: float) -> QPResult:
    import clarabel

    n, m = S.n, S.rank
    lo = np.flatnonzero(np.isfinite(S.lb))
    up = np.flatnonzero(np.isfinite(S.ub))
    eye = sp.eye(n, format="csr")
    A = sp.vstack([sp.csr_matrix(S.Ak), -eye[lo], eye[up]], format="csc")
    bvec = np.concatenate([S.bk, -S.lb[lo], S.ub[up]])
    P = sp.triu(sp.eye(n) if S.diagonal else sp.csc_matrix(S.P), format="csc")
    cones = []
    if m:
        cones.append(clarabel.ZeroConeT(m))
    if lo.size + up.size:
        cones.append(clarabel.NonnegativeConeT(lo.size + up.size))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.time_limit = time_limit
    settings.max_iter = 200
    settings.tol_gap_abs = settings.tol_gap_rel = 1e-11
    settings.tol_feas = 1e-11
    settings.tol_ktratio = 1e-9
    try:
        sol = clarabel.DefaultSolver(P, np.zeros(n), A, bvec, cones, settings).solve()
    except Exception as err:  # pragma: no cover - defensive: backend crash
        return QPResult(
            status="error", solver="clarabel", message=f"clarabel raised {err!r}"
        )
    status = str(sol.status)
    if status in ("Solved", "AlmostSolved"):
        x = np.asarray(sol.x, dtype=float)
        z = np.asarray(sol.z, dtype=float)
        lam = S.full_multipliers(z[:m])
        # exact polish on the active set that clarabel found
        xs = max(float(np.abs(x).max(initial=0.0)), 1e-300)
        at_lo = np.zeros(n, dtype=bool)
        at_up = np.zeros(n, dtype=bool)
        at_lo[lo] = (x[lo] - S.lb[lo] <= 1e-6 * max(xs, 1.0)) & (z[m : m + lo.size] > 0)
        at_up[up] = (S.ub[up] - x[up] <= 1e-6 * max(xs, 1.0)) & (z[m + lo.size :] > 0)
        polished = _polish(S, at_lo, at_up)
        if (
            polished is not None
            and _certify(S, polished[0], polished[1], tol) is not None
        ):
            x, lam = polished
        return QPResult(
            status="optimal",
            x=x,
            eq_multipliers=lam,
            solver="clarabel",
            iterations=int(sol.iterations),
        )
    if "PrimalInfeasible" in status:
        return QPResult(
            status="infeasible", solver="clarabel", iterations=int(sol.iterations)
        )
    return QPResult(status="error", solver="clarabel", message=f"status {status}")


def _polish(
    S: _Scaled, at_lo: np.ndarray, at_up: np.ndarray
) -> tuple[FloatArray, FloatArray] | None:
    """Exact solution of the equality QP with the given bounds held active."""
    n = S.n
    x = np.zeros(n)
    x[at_lo] = S.lb[at_lo]
    x[at_up] = S.ub[at_up]
    F = ~(at_lo | at_up)
    A_F = S.Ak[:, F]
    P = np.eye(n) if S.diagonal else S.P
    rhs_eq = S.bk - S.Ak[:, ~F] @ x[~F]
    rhs_st = -P[np.ix_(F, ~F)] @ x[~F]
    nf, m = int(F.sum()), S.rank
    KKT = np.block([[P[np.ix_(F, F)], A_F.T], [A_F, np.zeros((m, m))]])
    rhs = np.concatenate([rhs_st, rhs_eq])
    try:
        sol = np.linalg.solve(KKT, rhs)
    except np.linalg.LinAlgError:  # dependent active constraints: least squares
        sol = np.linalg.lstsq(KKT, rhs, rcond=None)[0]
    x[F] = sol[:nf]
    return x, S.full_multipliers(sol[nf:])


def _certify(
    S: _Scaled, x: FloatArray, lam: FloatArray, tol: float
) -> tuple[dict[str, float], FloatArray] | None:
    """KKT certificate in the scaled space: (checks, multipliers), or None.

    The multipliers returned are the ones that passed: the solver's, or if
    those fail, multipliers recovered independently by least squares.
    """
    tiny = 1e-300
    r = S.A @ x - S.b
    eq_scale = max(
        float(np.abs(S.b).max(initial=0.0)),
        float((np.abs(S.A) @ np.abs(x)).max(initial=0.0)),
        tiny,
    )
    eq_res = float(np.abs(r).max(initial=0.0)) / eq_scale
    xs = max(
        float(np.abs(x).max(initial=0.0)),
        float(np.abs(S.lb[np.isfinite(S.lb)]).max(initial=0.0)),
        tiny,
    )
    gap_lo = x - S.lb
    gap_up = S.ub - x
    viol = (
        max(float((-gap_lo).max(initial=0.0)), float((-gap_up).max(initial=0.0))) / xs
    )
    if eq_res > tol or viol > tol:
        return None
    at_lo = gap_lo <= 1e3 * tol * xs
    at_up = gap_up <= 1e3 * tol * xs
    checks = _dual_check(S, x, lam, at_lo, at_up, tol)
    if checks is None:
        lam2 = _multipliers_by_least_squares(S, x, at_lo, at_up)
        if lam2 is None:
            return None
        checks = _dual_check(S, x, lam2, at_lo, at_up, tol)
        if checks is None:
            return None
        lam = lam2
    checks.update(equality_residual=eq_res, bound_violation=viol)
    return checks, lam


def _dual_check(
    S: _Scaled,
    x: FloatArray,
    lam: FloatArray,
    at_lo: np.ndarray,
    at_up: np.ndarray,
    tol: float,
) -> dict[str, float] | None:
    Px = S.Px(x)
    ATl = S.A.T @ lam
    nu = -(Px + ATl)
    ns = max(
        float(np.abs(Px).max(initial=0.0)),
        float((np.abs(S.A.T) @ np.abs(lam)).max(initial=0.0)),
        1e-300,
    )
    # nu must vanish off the bounds, be <= 0 at a lower and >= 0 at an upper bound
    wrong = np.where(
        at_lo & at_up,
        0.0,
        np.where(
            at_lo,
            np.maximum(nu, 0.0),
            np.where(at_up, np.maximum(-nu, 0.0), np.abs(nu)),
        ),
    )
    stat = float(wrong.max(initial=0.0)) / ns
    if stat > 1e3 * tol:
        return None
    return {"stationarity": stat}


def _multipliers_by_least_squares(
    S: _Scaled, x: FloatArray, at_lo: np.ndarray, at_up: np.ndarray
) -> FloatArray | None:
    """Multipliers recovered independently of the solver (bounded least squares).

    Unknowns are lambda (free) and nu on the active bounds, with
    P x + A^T lambda + nu = 0, nu <= 0 at a lower and nu >= 0 at an upper bound.
    """
    m = S.rank
    act = np.flatnonzero(at_lo | at_up)
    M = np.hstack([S.Ak.T, np.eye(S.n)[:, act]])
    if M.shape[1] == 0:
        return S.full_multipliers(np.zeros(0))
    lo_nu = np.where(at_up[act], 0.0, -np.inf)
    hi_nu = np.where(at_lo[act], 0.0, np.inf)
    both = at_lo[act] & at_up[act]
    lo_nu[both], hi_nu[both] = -np.inf, np.inf
    lo = np.concatenate([np.full(m, -np.inf), lo_nu])
    hi = np.concatenate([np.full(m, np.inf), hi_nu])
    try:
        res = scipy.optimize.lsq_linear(
            M, -S.Px(x), bounds=(lo, hi), method="bvls", lsq_solver="exact"
        )
    except (ValueError, np.linalg.LinAlgError):
        return None
    return S.full_multipliers(res.x[:m])


def _significant(z: FloatArray, n: int, tol: float) -> IntArray:
    """Relaxations t (z[n:]) that are not rounding noise, largest first.

    Each is judged against its own variable x (z[:n]), with a floor at 1e-6
    of the largest |x|, so that one loose bound elsewhere cannot hide it.
    """
    x, t = z[:n], z[n:]
    floor = 1e-6 * max(float(np.abs(x).max(initial=0.0)), 1e-300)
    idx = np.flatnonzero(t > 1e3 * tol * np.maximum(np.abs(x), floor))
    if idx.size == 0:
        return idx.astype(np.int64)
    # largest first; ties (to 9 digits) in cable order
    key = np.round(t[idx] / t[idx].max(), 9)
    return idx[np.lexsort((idx, -key))].astype(np.int64)


def _diagnose(S: _Scaled, tol: float, time_limit: float) -> QPResult | None:
    """Confirm infeasibility with an LP and find which bounds must be relaxed.

    Two LPs in z = (x, t), each minimising the weighted relaxation c^T t
    (c > 0, the relaxation weights over their largest) with A x = b and t >= 0:
    LP1 ``x + t >= lb`` (upper bounds ignored), LP2 ``lb <= x <= ub + t``. A
    positive optimum (a significant t, see :func:`_significant`) proves the
    problem infeasible and says which bounds to relax. Small problems (at
    most :data:`DAQP_LP_MAX` cables) solve them with DAQP, whose answer is
    used only if it is certified and settles the report (see
    :func:`_relaxation_lp_daqp`); everything else goes to HiGHS.

    Returns None if the LP finds the problem feasible after all.
    """
    n = S.n
    c = S.relax / S.relax.max()
    # LP1: x + t >= lb (upper bounds ignored): can the lower bounds be met at all?
    # (if the QP without upper bounds has a certified answer, they can: LP1's
    # optimum is 0, and the QP is far cheaper than the LP)
    status, z = 0, None
    if not (np.isfinite(S.ub).any() and _lower_bounds_met(S, tol, time_limit)):
        status, z = _relaxation_lp(S, False, c, tol, time_limit)
    if status == 0 and z is not None:
        assert z is not None
        idx = _significant(z, n, tol)
        if idx.size:
            return QPResult(
                status="infeasible",
                kind="min_force_density",
                indices=idx,
                amounts=z[n:][idx],
            )
    # LP2: lb <= x <= ub + t: which upper bounds must be relaxed?
    status2, z2 = _relaxation_lp(S, True, c, tol, time_limit)
    if status2 == 0:
        assert z2 is not None
        idx = _significant(z2, n, tol)
        if idx.size:
            return QPResult(
                status="infeasible", kind="bounds", indices=idx, amounts=z2[n:][idx]
            )
    if status == 2 or status2 == 2:  # the equalities themselves are inconsistent
        return QPResult(status="infeasible", kind="equilibrium")
    return None


def _lower_bounds_met(S: _Scaled, tol: float, time_limit: float) -> bool:
    """Whether some x has A x = b and x >= lb: the QP without its upper
    bounds, solved by DAQP and certified."""
    T = copy.copy(S)
    T.ub = np.full(S.n, np.inf)
    res = _solve_daqp(T, None, time_limit)
    if res.status != "optimal":
        return False
    assert res.x is not None and res.eq_multipliers is not None
    return _certify(T, res.x, res.eq_multipliers, tol) is not None


#: Problems with at most this many cables solve the diagnosis LPs with DAQP
#: first: HiGHS's setup alone costs milliseconds, DAQP's dense work grows as
#: the cube of the size (measured on 3D chains, both LPs: 0.7 ms against
#: 3.8 ms at 32 cables, 2.6 against 5.2 at 64, 7.5 against 6.2 at 96).
DAQP_LP_MAX = 64

_BIG = 1e30  # DAQP's infinity
#: Relative tolerance of the LP certificate (primal feasibility, stationarity,
#: dual feasibility, complementary slackness); DAQP's answers on some 700
#: random and example LPs meet it with a margin of 40 (stationarity) or more.
_LP_TOL = 1e-11
#: Multipliers above this (relative) hold their constraint on the optimal face.
_LP_STRONG = 1e-9
#: How far HiGHS's relaxations, over their largest, may be from the exact ones
#: (measured: 6e-12 at most over some 500 relaxations of random and example
#: cases, where DAQP's, moved onto the face, are exact to rounding).
_LP_ROUND = 1e-11


def _relaxation_lp(
    S: _Scaled, upper: bool, c: FloatArray, tol: float, time_limit: float
) -> tuple[int, FloatArray | None]:
    """(status, z) of LP1 (``upper`` False) or LP2 of :func:`_diagnose`.

    status as scipy's linprog: 0 optimal (z = (x, t)), 2 infeasible, other
    codes for the rest (z then None). DAQP first for small problems; HiGHS
    if DAQP is not used or its answer does not qualify.
    """
    if S.n <= DAQP_LP_MAX and np.all(c > 0) and np.all(np.isfinite(c)):
        z = _relaxation_lp_daqp(S, upper, c, tol, time_limit)
        if z is not None:
            return 0, z
    return _relaxation_lp_highs(S, upper, c, time_limit)


def _relaxation_lp_highs(
    S: _Scaled, upper: bool, c: FloatArray, time_limit: float
) -> tuple[int, FloatArray | None]:
    """The diagnosis LP by HiGHS (scipy's linprog)."""
    n, m = S.n, S.rank
    A_eq = np.hstack([S.Ak, np.zeros((m, n))])
    opts = {"time_limit": time_limit}  # each option costs scipy a check
    cost = np.concatenate([np.zeros(n), c])
    if not upper:
        A_ub = np.hstack([-np.eye(n), -np.eye(n)])
        b_ub = -np.where(np.isfinite(S.lb), S.lb, -1e30)
        bounds = [(None, None)] * n + [(0, None)] * n
    else:
        A_ub = np.hstack([np.eye(n), -np.eye(n)])
        b_ub = np.where(np.isfinite(S.ub), S.ub, 1e30)
        bounds = [(lo if np.isfinite(lo) else None, None) for lo in S.lb] + [
            (0, None)
        ] * n
    res = scipy.optimize.linprog(
        cost,
        A_ub=A_ub,
        b_ub=b_ub,
        A_eq=A_eq,
        b_eq=S.bk,
        bounds=bounds,
        method="highs",
        options=opts,
    )
    return int(res.status), (
        np.asarray(res.x, dtype=float) if res.status == 0 else None
    )


def _relaxation_lp_daqp(
    S: _Scaled, upper: bool, c: FloatArray, tol: float, time_limit: float
) -> FloatArray | None:
    """The diagnosis LP by DAQP, as z = (x, t); None unless it qualifies.

    DAQP solves the LP as a QP with H = 0 by proximal-point iterations, in
    w with the simple bounds first:

    * LP1 in w = (s, t), s = x + t: bounds s >= lb, t >= 0 and the rows
      A (s - t) = b, so that every inequality is a bound;
    * LP2 in w = (x, t): bounds x >= lb, t >= 0, the rows A x = b and
      x_i - t_i <= ub_i for each finite ub_i.

    The answer qualifies if, moved exactly onto its optimal face by
    :func:`_lp_face`, :func:`_lp_certificate` proves it optimal, the dual
    bound proves a positive relaxation (if one is reported), and
    :func:`_lp_settled` shows that every other optimum (HiGHS's, say)
    reports the same cables in the same order with the same amounts.
    """
    import daqp

    n, m = S.n, S.rank
    N = 2 * n
    lb = np.where(np.isfinite(S.lb), S.lb, -_BIG)
    f = np.concatenate([np.zeros(n), c])
    if not upper:
        C = np.hstack([S.Ak, -S.Ak])
        lo = np.concatenate([lb, np.zeros(n), S.bk])
        up = np.concatenate([np.full(N, _BIG), S.bk])
    else:
        fin = np.flatnonzero(np.isfinite(S.ub))
        rows = m + np.arange(fin.size)
        C = np.zeros((m + fin.size, N))
        C[:m, :n] = S.Ak
        C[rows, fin] = 1.0
        C[rows, n + fin] = -1.0
        lo = np.concatenate([lb, np.zeros(n), S.bk, np.full(fin.size, -_BIG)])
        up = np.concatenate([np.full(N, _BIG), S.bk, S.ub[fin]])
    sense = np.zeros(lo.size, dtype=np.int32)
    sense[N : N + m] = 5
    try:
        w, _, flag, info = daqp.solve(
            np.zeros((N, N)),
            f,
            C,
            up,
            lo,
            sense,
            eps_prox=1e-2,
            iter_limit=20 * (N + C.shape[0]) + 1000,
            primal_tol=1e-12,  # x is normalised to O(1), see _Scaled
            time_limit=time_limit,
        )
    except Exception:  # pragma: no cover - defensive: backend crash
        return None
    if flag != 1:
        return None
    w = np.asarray(w, dtype=float)
    lam = np.asarray(info["lam"], dtype=float)
    if w.shape != (N,) or lam.shape != lo.shape:
        return None
    w, null = _lp_face(C, lo, up, w, lam)
    bound = _lp_certificate(C, lo, up, f, w, lam)
    if bound is None:
        return None
    z = w if upper else np.concatenate([w[:n] - w[n:], w[n:]])
    idx = _significant(z, n, tol)
    if idx.size and not bound > 0:
        return None  # a positive relaxation must be proven by the dual bound
    if not _lp_settled(z, idx, null, tol):
        return None
    return z


def _lp_certificate(
    C: FloatArray,
    lo: FloatArray,
    up: FloatArray,
    f: FloatArray,
    w: FloatArray,
    lam: FloatArray,
) -> float | None:
    """Certificate of an LP optimum: the dual bound on the optimum, or None.

    The LP is min f^T w s.t. lo <= (w, C w) <= up, entries beyond +-1e30
    meaning none; lam holds the multipliers of (w, C w) with DAQP's signs
    (f + lam_w + C^T lam_C = 0, lam > 0 at an upper, < 0 at a lower bound).
    Checked one by one, each relative to the size of its terms (to
    :data:`_LP_TOL`): primal feasibility, stationarity, dual feasibility (no
    multiplier pushes on a missing bound) and complementary slackness (each
    multiplier times the gap to its bound). Together they prove w optimal;
    the dual bound -sum(max(lam, 0) up + min(lam, 0) lo), a lower bound on
    f^T w' for every feasible w', is then the optimum too.
    """
    N = w.size
    if not (np.isfinite(w).all() and np.isfinite(lam).all()):
        return None
    v = np.concatenate([w, C @ w])
    has_lo = lo > -_BIG
    has_up = up < _BIG
    gap_lo = np.where(has_lo, v - lo, 0.0)
    gap_up = np.where(has_up, up - v, 0.0)
    ps = max(
        1.0, float(np.abs(w).max()), float((np.abs(C) @ np.abs(w)).max(initial=0.0))
    )
    if min(float(gap_lo.min()), float(gap_up.min())) < -_LP_TOL * ps:
        return None  # primal infeasible
    lam_C = lam[N:]
    ds = max(
        float(np.abs(f).max()),
        float(np.abs(lam[:N]).max()),
        float((np.abs(C.T) @ np.abs(lam_C)).max(initial=0.0)),
        1e-300,
    )
    if float(np.abs(f + lam[:N] + C.T @ lam_C).max()) > _LP_TOL * ds:
        return None  # not stationary
    pos = np.maximum(lam, 0.0)
    neg = np.maximum(-lam, 0.0)
    if (
        max(float(pos[~has_up].max(initial=0.0)), float(neg[~has_lo].max(initial=0.0)))
        > _LP_TOL * ds
    ):
        return None  # dual infeasible
    if (
        max(float((pos * gap_up).max()), float((neg * gap_lo).max()))
        > _LP_TOL * ds * ps
    ):
        return None  # not complementary
    return float(neg[has_lo] @ lo[has_lo] - pos[has_up] @ up[has_up])


def _lp_face(
    C: FloatArray, lo: FloatArray, up: FloatArray, w: FloatArray, lam: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """w moved onto the affine hull of its optimal face, and the hull's directions.

    The hull is where the equalities and the constraints with clearly nonzero
    multipliers (complementary slackness holds them tight at every optimum)
    hold with equality: bounds fix their variables, the rows E w_free = e
    leave the null space of E. w moves there by the least change (pivoted QR),
    which makes the parts of w that the face determines exact to rounding.
    Returns (w, Z), the rows of Z an orthonormal basis of the hull's
    directions (none: the optimum is unique).
    """
    N = w.size
    strong = np.abs(lam) > _LP_STRONG * max(float(np.abs(lam).max()), 1e-300)
    # (a multiplier that pushes on a missing bound fails the certificate)
    target = np.where(lam < 0, lo, up)
    hold = (lo == up) | (strong & (np.abs(target) < _BIG))
    w = w.copy()
    fixed = hold[:N]
    w[fixed] = target[:N][fixed]
    free = np.flatnonzero(~fixed)
    rows = hold[N:]
    null = np.zeros((free.size, N))
    null[:, free] = np.eye(free.size)
    if free.size and rows.any():
        # pivoted QR of E^T (as _independent_rows): E[keep] = R_r^T Q_r^T, and
        # the rest of Q spans the null space of E
        ET = np.zeros((free.size, max(free.size, int(rows.sum()))), order="F")
        ET[:, : rows.sum()] = C[rows][:, free].T
        qr, jpvt, tau, _, info = scipy.linalg.lapack.dgeqp3(ET)
        if info != 0:  # pragma: no cover - LAPACK argument error
            raise np.linalg.LinAlgError(f"dgeqp3 failed ({info})")
        k = min(free.size, int(rows.sum()))
        diag = np.abs(np.diagonal(qr)[:k])
        rank = int(np.count_nonzero(diag > 1e-9 * diag[0])) if k else 0
        Q, _, info = scipy.linalg.lapack.dorgqr(qr[:, : free.size], tau[:k])
        if info != 0:  # pragma: no cover
            raise np.linalg.LinAlgError(f"dorgqr failed ({info})")
        residual = (target[N:][rows] - C[rows] @ w)[jpvt[:rank] - 1]
        y, info = scipy.linalg.lapack.dtrtrs(
            qr[:rank, :rank], residual, lower=0, trans=1
        )
        if info != 0:  # pragma: no cover - R_r has a nonzero diagonal
            raise np.linalg.LinAlgError(f"dtrtrs failed ({info})")
        w[free] += Q[:, :rank] @ y
        null = null[: free.size - rank]
        null[:, free] = Q[:, rank:].T
    return w, null


def _lp_settled(z: FloatArray, idx: IntArray, null: FloatArray, tol: float) -> bool:
    """Whether every optimum of a certified diagnosis LP reports as z does.

    idx are the significant relaxations of z (:func:`_significant`), null
    the directions of the optimal face's affine hull (:func:`_lp_face`). If
    none of them moves t, t is the same at every optimum, and so is x_i
    wherever t_i > 0 (its coupling row is tight there, since c_i > 0). Then
    every optimum has the same significant relaxations in the same order,
    unless

    * a relaxation lies within rounding of its threshold, counting the
      threshold's floor (1e-6 of the largest |x|) as anywhere within a
      factor 1e3 of z's where x itself is not unique;
    * two near-equal relaxations may or may not round to a tie (to
      :data:`_LP_ROUND`).

    Returns False in these cases and where t is not unique.
    """
    n = z.size // 2
    if null.shape[0] and float(np.abs(null[:, n:]).max()) > 1e-9:
        return False  # the relaxations are not unique
    ax = np.abs(z[:n])
    t = z[n:]
    big = max(float(ax.max()), 1e-300)
    spread = 1e3 if null.shape[0] else 1.0
    low = 1e3 * tol * np.maximum(ax, 1e-6 * big / spread) * (1.0 - 1e-6)
    high = 1e3 * tol * np.maximum(ax, 1e-6 * big * spread) * (1.0 + 1e-6)
    if np.any((t > low) & (t <= high)):
        return False  # too close to the threshold
    if idx.size > 1:
        r = t[idx] / t[idx].max()
        fragile = np.round(r - _LP_ROUND, 9) != np.round(r + _LP_ROUND, 9)
        if fragile.any():
            near = np.abs(r[:, None] - r[None, fragile]) < 2e-9
            if np.count_nonzero(near) > np.count_nonzero(fragile):
                return False  # a near tie that rounding may make or break
    return True
