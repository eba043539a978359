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
   independent LP (HiGHS) that also says which bounds must be relaxed.

Every solver call has an iteration and time limit, so nothing hangs.
"""

from __future__ import annotations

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
        lam = np.asarray(info["lam"], dtype=float)
        return QPResult(
            status="optimal",
            x=np.asarray(x, dtype=float),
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

    Returns None if the LP finds the problem feasible after all.
    """
    n, m = S.n, S.rank
    A_eq = np.hstack([S.Ak, np.zeros((m, n))])
    opts = {"time_limit": time_limit}  # each option costs scipy a check
    c = np.concatenate([np.zeros(n), S.relax / S.relax.max()])
    # LP1: x + t >= lb (upper bounds ignored): can the lower bounds be met at all?
    A_ub = np.hstack([-np.eye(n), -np.eye(n)])
    lb_fin = np.where(np.isfinite(S.lb), S.lb, -1e30)
    res = scipy.optimize.linprog(
        c,
        A_ub=A_ub,
        b_ub=-lb_fin,
        A_eq=A_eq,
        b_eq=S.bk,
        bounds=[(None, None)] * n + [(0, None)] * n,
        method="highs",
        options=opts,
    )
    if res.status == 0:
        idx = _significant(res.x, n, tol)
        if idx.size:
            t = res.x[n:]
            return QPResult(
                status="infeasible",
                kind="min_force_density",
                indices=idx,
                amounts=t[idx],
            )
    # LP2: lb <= x <= ub + t: which upper bounds must be relaxed?
    A_ub = np.hstack([np.eye(n), -np.eye(n)])
    ub_fin = np.where(np.isfinite(S.ub), S.ub, 1e30)
    res2 = scipy.optimize.linprog(
        c,
        A_ub=A_ub,
        b_ub=ub_fin,
        A_eq=A_eq,
        b_eq=S.bk,
        bounds=[(lo if np.isfinite(lo) else None, None) for lo in S.lb]
        + [(0, None)] * n,
        method="highs",
        options=opts,
    )
    if res2.status == 0:
        idx = _significant(res2.x, n, tol)
        if idx.size:
            t = res2.x[n:]
            return QPResult(
                status="infeasible", kind="bounds", indices=idx, amounts=t[idx]
            )
    if (
        res.status == 2 or res2.status == 2
    ):  # the equalities themselves are inconsistent
        return QPResult(status="infeasible", kind="equilibrium")
    return None
