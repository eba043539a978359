r"""The sparse QP adapter: :func:`tiso._qp.solve_qp` for large robots.

It solves the same problem,

.. math::

    \min_x \tfrac12 x^\top P x \quad \text{s.t.} \quad A x = b,\quad
    l \le x \le u,

for a positive diagonal P (a vector) and a ``scipy.sparse`` A, and returns
the same :class:`tiso._qp.QPResult`, with the same certificate and the same
infeasibility diagnosis. Work and memory grow with the nonzeros of A: no
dense (s, s) or (m, s) array is formed anywhere.

Pipeline
--------
1. Scale as :class:`tiso._qp._Scaled` (columns by P^(-1/2), rows to unit
   infinity norm, x to unit size), so the weight is the identity.
2. Factor the normal matrix A A^T, after a reverse Cuthill-McKee ordering
   as a band (LAPACK) when its bandwidth is small, else by sparse LU. Rows
   whose pivot vanishes are linearly dependent: they are dropped, and the
   minimum-norm solution of the kept rows shows whether they were
   consistent.
3. From `warm_start` (a nearby solution's active set): the exact solution
   with those bounds held (:func:`_polish`), if it certifies.
4. A Mehrotra interior point on the normal equations A D A^T. From a
   residual of 1e-6 on, each time the residual or mu has fallen tenfold,
   the iterate itself is certified; unless that certificate is clean, the
   bounds whose multiplier clearly exceeds their gap (the dual criterion)
   are held and :func:`_polish` makes the answer exact: a primal-dual
   active-set method whose solves use the normal matrix of the free
   columns with a tiny relative shift (it is singular at the dual
   degenerate optima of long chains, where fewer cables are free than
   there are rows, but consistent). On a chain of 10,000 bodies the polish
   fails (the dual criterion holds the lightly loaded tip cables, whose
   gaps and multipliers are both tiny, and the shifted solve loses its
   accuracy at pivot ratios of 1e-11), and the certified iterate is the
   answer: inside the box, within the certificate's tolerance of its
   active bounds rather than on them.
   A Farkas certificate in the multipliers proves infeasibility early. If
   it fails, Clarabel (sparse, half the time left), polished the same way.
5. Certify as :func:`tiso._qp._certify`, and confirm an infeasibility claim
   by the LPs of :func:`tiso._qp._diagnose`, written with bounds only for
   HiGHS's interior point. On a banded problem the second LP (which upper
   bounds to relax) is first solved by a Mehrotra interior point on the
   same banded normal matrix, whose iterate HiGHS's crossover turns into
   an optimal vertex, certified here (:func:`_lp_banded`): about 20 ms
   against HiGHS's 150-170 ms on a 3D chain of 100 bodies (800 cables).

Every step checks one deadline, so a call never runs much past
`time_limit`.
"""

from __future__ import annotations

import copy
import time
from typing import Any

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.sparse as sp
import scipy.sparse.linalg
from scipy.sparse.csgraph import reverse_cuthill_mckee

from ._qp import QPResult, _significant, size_of_x
from ._typing import FloatArray

__all__ = ["solve_qp_sparse"]

#: The normal matrix is factored as a band when its bandwidth (after
#: reverse Cuthill-McKee) is at most this, else by sparse LU.
BAND_LIMIT = 64
#: A row whose Cholesky pivot is below this fraction of its diagonal is
#: taken as a linear combination of the rows before it. Independent rows
#: can come close: the tip of a chain of 10,000 bodies has a pivot ratio of
#: 1e-11 (its compliance grows like a cantilever's, N^3).
DEPENDENT_PIVOT = 1e-13
#: The interior point first tries the exact polish at this residual.
START_POLISH = 1e-6
#: A bound is held in the polish when its interior-point multiplier exceeds
#: its gap by this factor.
HOLD_RATIO = 10.0

#: The interior point gives up when neither mu nor its residual has halved
#: in this many steps.
STALL = 8
#: When neither backend gave a verified answer, the diagnosis LPs run
#: only if at least this share of the time is left (Clarabel finished well
#: within its share).
LAST_LP_SHARE = 0.5
#: Clarabel, the fallback, gets this share of the time left, so that the
#: diagnosis LPs that follow a failure still have theirs.
CLARABEL_SHARE = 0.5

BoolArray = np.ndarray[Any, np.dtype[np.bool_]]


class _TimeUp(Exception):
    """The deadline of the call has passed."""


# ----------------------------------------------------------------- linear algebra
class _Factor:
    """A factor of A_F A_F^T + mu I: solves, and pivots for rank detection."""

    def __init__(
        self,
        solve: Any,
        pivots: FloatArray,
        diagonal: FloatArray,
    ):
        self._solve = solve
        #: pivot / diagonal entry for each row (in the rows' own order)
        self.ratios = pivots / np.maximum(diagonal, 1e-300)

    def solve(self, rhs: FloatArray) -> FloatArray:
        out: FloatArray = self._solve(rhs)
        return out


class _Normal:
    """The matrices A diag(w) A^T + mu I for one sparse A (m, s).

    After a reverse Cuthill-McKee ordering of the rows, the rows of every
    column lie within the bandwidth u of each other, so A diag(w) A^T is a
    band of width u for every w. When u is small (a chain of bodies: 5 in
    2D, 11 in 3D) the band is formed from A's columns in compiled code
    (:mod:`tiso._kernel_band`) and factored by LAPACK's banded Cholesky
    (O(m u^2)); otherwise the matrix is formed and factored by sparse LU.
    """

    def __init__(self, A: sp.csc_array, *, banded: bool | None = None):
        self.m, self.s = A.shape
        absA = abs(A)
        graph = sp.csr_array(absA @ absA.T)
        perm = reverse_cuthill_mckee(graph, symmetric_mode=True).astype(np.int64)
        Ap = sp.csc_array(A[perm])
        Ap.sort_indices()
        ptr, ind = Ap.indptr, Ap.indices
        full = np.flatnonzero(np.diff(ptr) > 0)
        span = ind[ptr[full + 1] - 1] - ind[ptr[full]] if full.size else ind[:0]
        self.bandwidth = int(span.max(initial=0))
        self.banded = self.bandwidth <= BAND_LIMIT if banded is None else banded
        self.perm = perm
        self.A = A
        self.Ap = Ap if self.banded else None  # (the rows in band order)

    def factor(self, w: FloatArray, mu: float = 0.0) -> _Factor:
        """Factor A diag(w) A^T + mu I; LinAlgError if not positive definite."""
        perm = self.perm
        if self.Ap is not None:
            from ._kernel_band import band_normal_matrix

            Ap = self.Ap
            abt = np.empty((self.m, self.bandwidth + 1))
            band_normal_matrix(Ap.indptr, Ap.indices, Ap.data, w, mu, abt)
            ab = abt.T  # (Fortran order, as LAPACK takes it)
            cb = scipy.linalg.cholesky_banded(ab, lower=False, check_finite=False)
            pivots = np.empty(self.m)
            diagonal = np.empty(self.m)
            pivots[perm] = cb[-1] ** 2
            diagonal[perm] = ab[-1]

            def solve(rhs: FloatArray) -> FloatArray:
                y = np.empty_like(rhs)
                y[perm] = scipy.linalg.cho_solve_banded(
                    (cb, False), rhs[perm], check_finite=False
                )
                return y

            return _Factor(solve, pivots, diagonal)
        N = sp.csc_array(
            self.A @ sp.diags_array(w) @ self.A.T
            + mu * sp.eye_array(self.m, format="csc")
        )
        try:
            lu = scipy.sparse.linalg.splu(
                N,
                permc_spec="MMD_AT_PLUS_A",
                diag_pivot_thresh=0.0,
                options={"SymmetricMode": True},
            )
        except RuntimeError as err:  # "Factor is exactly singular"
            raise np.linalg.LinAlgError(str(err)) from err
        u = lu.U.diagonal()
        if not np.all(u > 0):
            raise np.linalg.LinAlgError("the normal matrix is not positive definite")
        # L U = Pr N Pc: pivot k belongs to row k' with perm_r[k'] = k
        pivots = u[lu.perm_r]
        return _Factor(lu.solve, pivots, N.diagonal())


# ------------------------------------------------------------------------ scaling
class _SparseScaled:
    """The problem after scaling and row reduction, as :class:`_qp._Scaled`."""

    def __init__(
        self,
        P: FloatArray,
        A: sp.csr_array,
        b: FloatArray,
        lb: FloatArray,
        ub: FloatArray,
        *,
        banded: bool | None = None,
    ):
        self.diagonal = True
        self.d = 1.0 / np.sqrt(P)
        Ad = sp.csr_array(A @ sp.diags_array(self.d))
        m, n = Ad.shape
        rownorm = np.asarray(abs(Ad).max(axis=1).toarray()).ravel() if m else P[:0]
        top = float(rownorm.max(initial=0.0))
        # rows that are rounding noise (e.g. a point body's moments about itself)
        self.zero_rows = rownorm <= 1e-12 * top
        safe = np.where(self.zero_rows, 1.0, rownorm)
        self.rho = np.where(self.zero_rows, 1.0 / max(top, 1e-300), 1.0 / safe)
        rho = np.where(self.zero_rows, 0.0, self.rho)
        self.A = sp.csr_array(sp.diags_array(rho) @ Ad)
        self.A.eliminate_zeros()
        self.absA = abs(self.A)
        self.b = self.rho * b
        self.lb = lb / self.d
        self.ub = ub / self.d
        self.n = n
        self.relax = np.ones(n)  # cost of relaxing each bound (diagnosis)
        # independent rows, and the minimum-norm solution of them
        keep = np.flatnonzero(~self.zero_rows)
        self.normal: _Normal | None = None
        self.y0 = np.zeros(0)
        x0 = np.zeros(n)
        for _ in range(3):
            if keep.size == 0:
                self.normal = None
                break
            normal = _Normal(sp.csc_array(self.A[keep]), banded=banded)
            try:
                fac = normal.factor(np.ones(n))
                dependent = fac.ratios <= DEPENDENT_PIVOT
            except np.linalg.LinAlgError:
                fac = None
                dependent = np.ones(keep.size, dtype=bool)
            if fac is not None and not dependent.any():
                self.normal = normal
                y = fac.solve(self.b[keep])
                Ak = normal.A
                last = np.inf
                for _ in range(10):  # iterative refinement, while it helps
                    res = self.b[keep] - Ak @ (Ak.T @ y)
                    size = float(np.abs(res).max(initial=0.0))
                    if size > 0.5 * last:
                        break
                    last = size
                    y = y + fac.solve(res)
                self.y0 = y
                x0 = Ak.T @ y
                break
            # a small shift keeps the factor defined; dependent rows then
            # show a pivot of the order of the shift
            reg = normal.factor(np.ones(n), 1e-15)
            drop = reg.ratios <= 1e2 * DEPENDENT_PIVOT
            if not drop.any():  # cannot tell which: drop the smallest pivot
                drop = reg.ratios <= reg.ratios.min()
            keep = keep[~drop]
        else:  # pragma: no cover - three rounds of dropping rows did not settle
            raise np.linalg.LinAlgError("could not find independent rows")
        self.keep = keep.astype(np.int64)
        self.rank = int(keep.size)
        self.Ak = self.normal.A if self.normal is not None else sp.csc_array((0, n))
        self.Akt = sp.csr_array(self.Ak.T)
        self.absAk = abs(self.Ak)
        self.Ak2 = sp.csc_array(self.Ak.multiply(self.Ak))  # diag(A w A^T) = Ak2 w
        self.mean_diag = float(self.Ak2.sum()) / max(self.rank, 1)
        self.bk = self.b[keep]
        self.sigma = size_of_x(x0, self.lb)  # as _Scaled: x = sigma * d * x_hat
        self.x0 = x0 / self.sigma
        self.y0 = self.y0 / self.sigma
        self.b = self.b / self.sigma
        self.bk = self.bk / self.sigma
        self.lb = self.lb / self.sigma
        self.ub = self.ub / self.sigma

    def full_multipliers(self, lam_keep: FloatArray) -> FloatArray:
        lam = np.zeros(self.A.shape[0])
        lam[self.keep] = lam_keep
        return lam


# --------------------------------------------------------------------------- API
def solve_qp_sparse(
    P: FloatArray,
    A: Any,
    b: FloatArray,
    lb: FloatArray,
    ub: FloatArray,
    *,
    warm_start: FloatArray | None = None,
    tol: float = 1e-9,
    time_limit: float = 30.0,
    relax_weights: FloatArray | None = None,
    banded: bool | None = None,
) -> QPResult:
    """Solve and certify the QP for a sparse A; see the module docstring.

    The answer means what :func:`tiso._qp.solve_qp`'s means: the same
    statuses, multipliers (eq_multipliers shape (m,), zero on dropped rows;
    bound_multipliers shape (s,), < 0 at a lower and > 0 at an upper
    bound), checks, and infeasibility kinds, indices and amounts.

    Parameters
    ----------
    P : ndarray, shape (s,)
        Weight: a positive diagonal.
    A : scipy.sparse array or matrix, shape (m, s)
    b : ndarray, shape (m,)
    lb, ub : ndarray, shape (s,)
        Bounds (ub may hold +inf).
    warm_start : ndarray, shape (s,), optional
        -1 / 0 / +1 per variable: which bound was active at a nearby solution.
    tol : float
        Relative tolerance of the certificate.
    time_limit : float
        Seconds allowed to the whole call.
    relax_weights : ndarray, shape (s,), optional
        Cost per unit of x of relaxing a bound, for the infeasibility
        diagnosis (e.g. cable lengths, so that relaxations count in N).
    banded : bool, optional
        Force (True) or forbid (False) the banded factorisation; by default
        it is used when the bandwidth is at most :data:`BAND_LIMIT`.

    Returns
    -------
    QPResult

    Raises
    ------
    ValueError
        If the shapes disagree or P is not a positive vector.
    """
    t0 = time.perf_counter()
    deadline = t0 + float(time_limit)
    P, A, b, lb, ub = _check_inputs(P, A, b, lb, ub)
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            S = _SparseScaled(P, A, b, lb, ub, banded=banded)
    except (ValueError, np.linalg.LinAlgError) as err:  # inf/NaN from overflow
        return QPResult(status="error", message=f"the problem cannot be scaled: {err}")
    if relax_weights is not None:
        relax = np.asarray(relax_weights, dtype=float) * S.d
        if np.all(np.isfinite(relax)) and relax.max(initial=0.0) > 0:
            S.relax = relax
    finite = [np.isfinite(a).all() for a in (S.A.data, S.b, S.lb, S.x0, S.d)]
    if not all(finite) or np.isnan(S.ub).any():
        return QPResult(
            status="error",
            message="the scaled problem is not finite: coordinates, masses, loads or"
            " stiffnesses are too large or too small to represent",
        )
    try:
        result = _solve_scaled(S, warm_start, tol, deadline)
    except _TimeUp:
        result = QPResult(
            status="error", message=f"time limit of {time_limit} s reached"
        )
    result.rank = S.rank
    result.solve_time = time.perf_counter() - t0
    if result.status == "optimal":
        assert result.x is not None and result.eq_multipliers is not None
        nu = -(result.x + S.A.T @ result.eq_multipliers)
        result.x = S.sigma * S.d * result.x
        result.bound_multipliers = S.sigma * nu / S.d
        result.eq_multipliers = S.sigma * S.rho * result.eq_multipliers
    elif result.kind in ("min_force_density", "bounds") and result.amounts.size:
        result.amounts = result.amounts * S.sigma * S.d[result.indices]
    return result


def _check_inputs(
    P: Any, A: Any, b: Any, lb: Any, ub: Any
) -> tuple[FloatArray, sp.csr_array, FloatArray, FloatArray, FloatArray]:
    P = np.asarray(P, dtype=float)
    if P.ndim != 1:
        raise ValueError(f"`P` must be a vector of shape (s,), got shape {P.shape}")
    s = P.size
    A = sp.csr_array(A, dtype=float)
    m = A.shape[0]
    if A.shape[1] != s:
        raise ValueError(f"`A` must have shape (m, {s}), got {A.shape}")
    b = np.asarray(b, dtype=float)
    if b.shape != (m,):
        raise ValueError(f"`b` must have shape ({m},), got {b.shape}")
    lb = np.asarray(lb, dtype=float)
    ub = np.asarray(ub, dtype=float)
    for name, v in (("lb", lb), ("ub", ub)):
        if v.shape != (s,):
            raise ValueError(f"`{name}` must have shape ({s},), got {v.shape}")
    if not np.all(P > 0) or not np.all(np.isfinite(P)):
        raise ValueError("`P` must be positive and finite")
    return P, A, b, lb, ub


def _check_time(deadline: float) -> None:
    if time.perf_counter() > deadline:
        raise _TimeUp


def _solve_scaled(
    S: _SparseScaled,
    warm_start: FloatArray | None,
    tol: float,
    deadline: float,
) -> QPResult:
    start = time.perf_counter()
    # 1. the equalities alone
    eq = _check_equalities(S, tol)
    if eq is not None:
        return eq
    conflict = np.flatnonzero(S.lb > S.ub)
    if conflict.size:
        return QPResult(status="infeasible", kind="bounds_conflict", indices=conflict)
    notes: list[str] = []
    # 2. the active set of a nearby solution, made exact
    if warm_start is not None:
        ws = np.asarray(warm_start)
        at_lo = (ws < 0) & np.isfinite(S.lb)
        at_up = (ws > 0) & np.isfinite(S.ub)
        done = _polish(S, at_lo, at_up, None, tol)
        if done is not None:
            done.solver = "active-set"
            return done
    # 3. interior point, made exact on the active set it finds
    res = _solve_ipm(S, tol, deadline)
    if res.status == "optimal":
        return res
    if res.status == "infeasible":
        diag = _diagnose(S, tol, deadline)
        if diag is not None:
            diag.solver = "ipm"
            return diag
        notes.append("ipm: reported infeasible, but an LP found a feasible point")
    else:
        notes.append(f"ipm: {res.message}")
    # 4. Clarabel, made exact on its active set
    res, active = _solve_clarabel(S, deadline)
    if res.status == "optimal":
        assert active is not None
        done = _polish(S, active < 0, active > 0, res.eq_multipliers, tol)
        if done is not None:
            done.solver = "clarabel"
            done.iterations = res.iterations
            return done
        done = _verified(S, res, tol)
        if done is not None:
            return done
        notes.append("clarabel: answer failed verification")
    elif res.status == "infeasible":
        diag = _diagnose(S, tol, deadline)
        if diag is not None:
            diag.solver = "clarabel"
            return diag
        notes.append("clarabel: reported infeasible, but an LP found a feasible point")
    else:
        notes.append(f"clarabel: {res.message}")
    # no backend gave a verified answer: let the LP decide before giving up,
    # if a good share of the time is left (HiGHS can run far past its time
    # limit: 68 s for a limit of 12 s on a chain of 20,000 bodies)
    if deadline - time.perf_counter() >= LAST_LP_SHARE * (deadline - start):
        diag = _diagnose(S, tol, deadline)
        if diag is not None:
            diag.solver = "highs"
            return diag
    else:
        notes.append("the diagnosis LPs were skipped: too little time left")
    return QPResult(status="error", message="; ".join(notes))


def _verified(
    S: _SparseScaled, res: QPResult, tol: float, *, recover: bool = True
) -> QPResult | None:
    """`res` with its checks if it is optimal and certified, else None."""
    if res.status != "optimal":
        return None
    assert res.x is not None and res.eq_multipliers is not None
    cert = _certify(S, res.x, res.eq_multipliers, tol, recover=recover)
    if cert is None:
        return None
    res.checks, res.eq_multipliers = cert
    return res


def _check_equalities(S: _SparseScaled, tol: float) -> QPResult | None:
    """Consistency of A x = b (all rows), with the minimum-norm solution."""
    r = S.A @ S.x0 - S.b
    scale = max(
        float(np.abs(S.b).max(initial=0.0)),
        float((S.absA @ np.abs(S.x0)).max(initial=0.0)),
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


#: Relative shift of the normal matrix in the exact solves: it keeps the
#: Cholesky factor defined where A_F has more rows than columns (dual
#: degenerate optima) and leaves x_F = A_F^T z unchanged along its null space.
SHIFT = 1e-14


def _active_solve(
    S: _SparseScaled, at_lo: BoolArray, at_up: BoolArray
) -> tuple[FloatArray, _Factor, FloatArray, FloatArray] | None:
    """x with the given bounds held; the factor, free weights and z.

    The free part is x_F = A_F^T z with (A_F A_F^T + eps I) z = rhs, eps a
    tiny multiple of the mean diagonal, refined while the residual falls.
    """
    A, At = S.Ak, S.Akt
    assert S.normal is not None
    xa = np.where(at_lo, S.lb, np.where(at_up, S.ub, 0.0))
    w = (~(at_lo | at_up)).astype(float)
    rhs = S.bk - A @ xa
    # (a floor for an A_F without columns: z is then arbitrary)
    mean_diag = max(float((S.Ak2 @ w).mean()), 1e-8 * S.mean_diag)
    fac = None
    for shift in (SHIFT, 1e-12, 1e-10):
        try:
            fac = S.normal.factor(w, shift * max(mean_diag, 1e-300))
            break
        except np.linalg.LinAlgError:
            continue
    if fac is None:
        return None
    z = fac.solve(rhs)
    scale = max(float(np.abs(S.bk).max(initial=0.0)), 1e-300)
    last = np.inf
    for _ in range(4):  # iterative refinement
        res = rhs - A @ (w * (At @ z))
        size = float(np.abs(res).max(initial=0.0))
        if size <= 1e-15 * scale or size > 0.5 * last:
            break
        last = size
        z = z + fac.solve(res)
    return xa + w * (At @ z), fac, w, z


def _polish(
    S: _SparseScaled,
    at_lo: BoolArray,
    at_up: BoolArray,
    lam_hint: FloatArray | None,
    tol: float,
    *,
    rounds: int = 6,
) -> QPResult | None:
    """The exact solution from a guess of the held bounds, if it certifies.

    A primal-dual active-set method (Hintermueller, Ito and Kunisch 2002):
    each round solves the equality
    QP with the held bounds (:func:`_active_solve`), and then a free
    variable below its bound is held, and a held bound is freed only if its
    multiplier has clearly the wrong sign. Weakly active bounds left free
    come out at the bound, within the certificate's tolerance.

    Where A_F has more rows than columns the multipliers are not unique and
    z (of the shifted solve) is arbitrary along A_F^T's null space. They
    are therefore the ones closest to `lam_hint` (full shape (m,), from the
    method that found the set; default -z) that satisfy stationarity on the
    free set, A_F^T lam = -x_F: lam = lam_hint + (A_F A_F^T)^+ A_F g with
    g = -x_F - A_F^T lam_hint, by the same factor. The rounding it amplifies
    along the null space is a multiple of g, not of lam.
    """
    if S.normal is None:
        x = np.clip(np.zeros(S.n), S.lb, S.ub)
        cert = _certify(S, x, S.full_multipliers(np.zeros(0)), tol)
        if cert is None:
            return None
        return QPResult(status="optimal", x=x, eq_multipliers=cert[1], checks=cert[0])
    at_lo = at_lo & np.isfinite(S.lb)
    at_up = at_up & np.isfinite(S.ub) & ~at_lo
    A, At = S.Ak, S.Akt
    hint = None if lam_hint is None else lam_hint[S.keep]
    seen: set[bytes] = set()
    best: QPResult | None = None
    for r in range(rounds):
        solved = _active_solve(S, at_lo, at_up)
        if solved is None:
            return best
        x, fac, w, z = solved
        lam = -z if hint is None else hint.copy()
        for _ in range(2):
            g = w * (-x - At @ lam)
            lam = lam + fac.solve(A @ g)
        last = r == rounds - 1
        cert = _certify(S, x, S.full_multipliers(lam), tol, recover=last)
        if cert is None and hint is not None and not last:
            cert = _certify(S, x, S.full_multipliers(-z), tol, recover=False)
        if cert is not None:
            checks, lam_ok = cert
            found = QPResult(
                status="optimal", x=x, eq_multipliers=lam_ok, checks=checks
            )
            if best is None or checks["stationarity"] < best.checks["stationarity"]:
                best = found
            # certified; one more round if held bounds have multipliers of
            # the wrong sign beyond rounding (the certificate allows 1e3 tol)
            if checks["stationarity"] <= tol:
                return best
        # the active-set update, with a band of rounding size
        nu = -(x + At @ lam)
        xs = max(float(np.abs(x).max(initial=0.0)), 1e-300)
        ns = max(xs, float((S.absAk.T @ np.abs(lam)).max(initial=0.0)))
        band, nu_band = 1e-3 * tol * xs, tol * ns
        free = w > 0
        new_lo = np.where(at_lo, nu < nu_band, free & (S.lb - x > band))
        new_up = np.where(at_up, nu > -nu_band, free & (x - S.ub > band)) & ~new_lo
        if (new_lo == at_lo).all() and (new_up == at_up).all():
            return best
        key = np.packbits(new_lo).tobytes() + np.packbits(new_up).tobytes()
        if key in seen:  # cycling
            return best
        seen.add(key)
        at_lo, at_up = new_lo, new_up
        hint = lam
    return best


# ------------------------------------------------------------------ interior point
def _solve_ipm(
    S: _SparseScaled, tol: float, deadline: float, *, max_iter: int = 80
) -> QPResult:
    """Mehrotra predictor-corrector interior point on the normal equations.

    From a residual of 1e-6 on, each time it or mu has fallen tenfold, the
    iterate is certified as it is, and unless that is clean, the bounds
    whose multiplier clearly exceeds their gap are taken as the active set
    and :func:`_polish` tries to make the answer exact (not retried after a
    failure while the iterate certifies). Returns a certified "optimal"
    result, "infeasible" (a Farkas certificate in the multipliers), or
    "error".
    """
    if S.normal is None:
        done = _polish(S, np.zeros(S.n, bool), np.zeros(S.n, bool), None, tol)
        return done or QPResult(status="error", message="no answer")
    A, At, b, lb, ub = S.Ak, S.Akt, S.bk, S.lb, S.ub
    m = S.rank
    normal = S.normal
    hl, hu = np.isfinite(lb), np.isfinite(ub)
    if np.any(hl & hu & (ub <= lb)):  # (its gaps would start at zero: NaN)
        return QPResult(status="error", solver="ipm", message="a fixed cable")
    nc = max(int(hl.sum() + hu.sum()), 1)
    lbf = np.where(hl, lb, 0.0)
    ubf = np.where(hu, ub, 0.0)
    # start: the minimum-norm point pushed inside the box
    x, gl, gu, zl, zu = _interior_start(S.x0, lb, ub, hl, hu)
    lam = np.zeros(m)
    scale_b = 1.0 + float(np.abs(b).max(initial=0.0))
    next_err, next_mu = START_POLISH, np.inf
    kept: QPResult | None = None
    polish_failed = False
    history: list[tuple[float, float]] = []
    it = 0
    for it in range(max_iter):  # noqa: B007 - the count is reported
        _check_time(deadline)
        Atl = At @ lam
        rd = x + Atl - zl + zu
        rp = A @ x - b
        rl = np.where(hl, x - lbf - gl, 0.0)
        ru = np.where(hu, ubf - x - gu, 0.0)
        mu = float((gl * zl * hl).sum() + (gu * zu * hu).sum()) / nc
        xs = 1.0 + float(np.abs(x).max(initial=0.0))
        err = max(
            float(np.abs(rp).max(initial=0.0)) / scale_b,
            float(np.abs(rd).max(initial=0.0)) / xs,
            float(max(np.abs(rl).max(initial=0.0), np.abs(ru).max(initial=0.0))) / xs,
            mu / xs,
        )
        # the residual stalls where the normal matrix loses rank, while mu
        # goes on falling and separates the active bounds: try again after
        # a tenfold fall of either
        if err <= START_POLISH and (err <= next_err or mu <= next_mu):
            # the iterate itself, where the polish's solve is too ill
            # conditioned (a long chain's tip) and the iterate is exact enough
            done = _verified(
                S,
                QPResult(status="optimal", x=x, eq_multipliers=S.full_multipliers(lam)),
                tol,
                recover=False,
            )
            if done is None or done.checks["stationarity"] > tol:
                # held: the bounds whose multiplier clearly exceeds their gap
                # (the dual criterion); weakly active ones (both small) stay free
                # a failed polish is not retried while the iterate certifies
                # (a long chain's: the dual criterion holds its lightly loaded
                # tip cables, whose gaps and multipliers are both tiny)
                polished = None
                if done is None or not polish_failed:
                    polished = _polish(
                        S,
                        hl & (zl > HOLD_RATIO * gl),
                        hu & (zu > HOLD_RATIO * gu),
                        S.full_multipliers(lam),
                        tol,
                        rounds=4 if done is None else 2,
                    )
                    polish_failed = polished is None
                if polished is not None and (
                    done is None
                    or polished.checks["stationarity"] < done.checks["stationarity"]
                ):
                    done = polished
            if done is not None:
                done.solver, done.iterations = "ipm", it
                # a clean certificate ends it; one that passes only by the
                # certificate's margin is kept while the iterate improves
                if done.checks["stationarity"] <= tol:
                    return done
                if kept is None or (
                    done.checks["stationarity"] < kept.checks["stationarity"]
                ):
                    kept = done
            if err <= 1e-14 or mu <= 1e-30 * xs:
                break
            next_err, next_mu = err * 0.1, mu * 0.1
        elif kept is not None and err > START_POLISH:
            break  # the iterate diverges
        if it > 3 and _farkas(lam, -Atl, lb, ub, b):
            return QPResult(status="infeasible", solver="ipm", iterations=it)
        # stalled: neither mu nor the residual has halved in STALL steps (a
        # chain of 20,000 bodies, whose normal matrix is beyond double's
        # precision at the tip, would otherwise spend every step it has)
        history.append((err, mu))
        if len(history) > STALL:
            old_err, old_mu = history.pop(0)
            if err > 0.5 * old_err and mu > 0.5 * old_mu:
                break
        if xs > 1e12 or float(np.abs(lam).max(initial=0.0)) > 1e14:
            break
        D = 1.0 / (1.0 + zl / gl + zu / gu)
        try:
            fac = normal.factor(D)
        except np.linalg.LinAlgError:
            try:
                fac = normal.factor(D, 1e-10)
            except np.linalg.LinAlgError:
                break
        state = _IPMState(A, At, fac, D, rd, rp, rl, ru, gl, gu, zl, zu, hl, hu)
        x, lam, gl, gu, zl, zu = state.mehrotra_step(x, lam, mu, nc)
    if kept is not None:
        return kept
    return QPResult(
        status="error",
        solver="ipm",
        message=f"no verified answer after {it} interior-point steps",
        iterations=it,
    )


def _interior_start(
    x0: FloatArray, lb: FloatArray, ub: FloatArray, hl: BoolArray, hu: BoolArray
) -> tuple[FloatArray, ...]:
    """An interior point's start (x, gl, gu, zl, zu): x0 pushed inside the
    box lb <= x <= ub (by up to 1, or a quarter of a bound's width), its
    gaps to the finite bounds (hl, hu; 1 for the others) and unit
    multipliers. The gaps are variables of their own, so that they stay
    positive when tiny."""
    theta = np.minimum(1.0, 0.25 * np.where(hl & hu, ub - lb, np.inf))
    x = np.where(hl, np.maximum(x0, lb + theta), x0)
    x = np.where(hu, np.minimum(x, ub - theta), x)
    gl = np.where(hl, x - np.where(hl, lb, 0.0), 1.0)
    gu = np.where(hu, np.where(hu, ub, 0.0) - x, 1.0)
    return x, gl, gu, hl.astype(float), hu.astype(float)


class _IPMState:
    """One interior-point iterate and the factor of its normal matrix."""

    def __init__(
        self,
        A: sp.csc_array,
        At: sp.csr_array,
        fac: _Factor,
        D: FloatArray,
        rd: FloatArray,
        rp: FloatArray,
        rl: FloatArray,
        ru: FloatArray,
        gl: FloatArray,
        gu: FloatArray,
        zl: FloatArray,
        zu: FloatArray,
        hl: BoolArray,
        hu: BoolArray,
    ):
        self.A, self.At, self.fac, self.D = A, At, fac, D
        self.rd, self.rp, self.rl, self.ru = rd, rp, rl, ru
        self.gl, self.gu, self.zl, self.zu = gl, gu, zl, zu
        self.hl, self.hu = hl, hu

    def direction(self, rcl: FloatArray, rcu: FloatArray) -> tuple[FloatArray, ...]:
        """Newton step (dx, dlam, dgl, dgu, dzl, dzu) for the residuals.

        With dgl = dx + rl, dgu = -dx + ru and zl dgl + gl dzl = -rcl,
        zu dgu + gu dzu = -rcu: dx (1 + zl/gl + zu/gu) + A^T dlam = h and
        A dx = -rp, so (A D A^T) dlam = A D h + rp.
        """
        gl, gu, zl, zu = self.gl, self.gu, self.zl, self.zu
        cl = rcl + zl * self.rl
        cu = rcu + zu * self.ru
        h = -self.rd - cl / gl + cu / gu
        dlam = self.fac.solve(self.A @ (self.D * h) + self.rp)
        dx = self.D * (h - self.At @ dlam)
        dzl = np.where(self.hl, (-cl - zl * dx) / gl, 0.0)
        dzu = np.where(self.hu, (-cu + zu * dx) / gu, 0.0)
        dgl = np.where(self.hl, dx + self.rl, 0.0)
        dgu = np.where(self.hu, -dx + self.ru, 0.0)
        return dx, dlam, dgl, dgu, dzl, dzu

    def mehrotra_step(
        self, x: FloatArray, lam: FloatArray, mu: float, nc: int
    ) -> tuple[FloatArray, ...]:
        """The next iterate (x, lam, gl, gu, zl, zu): Mehrotra's predictor
        (the affine step), centring sigma = (mu_aff / mu)^3 and corrector
        (with the affine step's second-order terms), 0.995 of the longest
        step. `nc` counts the finite bounds."""
        gl, gu, zl, zu, hl, hu = self.gl, self.gu, self.zl, self.zu, self.hl, self.hu
        dx, _, dgl, dgu, dzl, dzu = self.direction(gl * zl * hl, gu * zu * hu)
        a = self.longest(dgl, dgu, dzl, dzu)
        mu_aff = (
            float(
                ((gl + a * dgl) * (zl + a * dzl) * hl).sum()
                + ((gu + a * dgu) * (zu + a * dzu) * hu).sum()
            )
            / nc
        )
        sigma = (mu_aff / mu) ** 3 if mu > 0 else 0.0
        rcl = np.where(hl, gl * zl + dgl * dzl - sigma * mu, 0.0)
        rcu = np.where(hu, gu * zu + dgu * dzu - sigma * mu, 0.0)
        dx, dlam, dgl, dgu, dzl, dzu = self.direction(rcl, rcu)
        a = min(1.0, 0.995 * self.longest(dgl, dgu, dzl, dzu))
        return (
            x + a * dx,
            lam + a * dlam,
            np.where(hl, gl + a * dgl, 1.0),
            np.where(hu, gu + a * dgu, 1.0),
            zl + a * dzl,
            zu + a * dzu,
        )

    def longest(
        self, dgl: FloatArray, dgu: FloatArray, dzl: FloatArray, dzu: FloatArray
    ) -> float:
        """Largest step in (0, 1] that keeps gaps and multipliers >= 0."""
        a = 1.0
        for g, dg, has in (
            (self.gl, dgl, self.hl),
            (self.gu, dgu, self.hu),
            (self.zl, dzl, self.hl),
            (self.zu, dzu, self.hu),
        ):
            neg = has & (dg < 0)
            if neg.any():
                a = min(a, float((-g[neg] / dg[neg]).min()))
        return a


def _farkas(
    y: FloatArray, w_neg: FloatArray, lb: FloatArray, ub: FloatArray, b: FloatArray
) -> bool:
    """Whether y proves A x = b infeasible in the box: min_box (A^T y)^T x > b^T y.

    `w_neg` is -A^T y.
    """
    w = -w_neg
    with np.errstate(invalid="ignore"):
        lo = np.where(w > 0, w * lb, np.where(w < 0, w * ub, 0.0))
    if not np.all(np.isfinite(lo)):
        return False
    lhs = float(lo.sum())
    rhs = float(b @ y)
    size = float(np.abs(lo).sum()) + abs(rhs)
    return lhs - rhs > 1e-9 * size and size > 0


# ------------------------------------------------------------------ interior point
def _solve_clarabel(
    S: _SparseScaled, deadline: float
) -> tuple[QPResult, FloatArray | None]:
    """Clarabel on the sparse problem, and the active set it found (-1/0/+1)."""
    import clarabel

    n, m = S.n, S.rank
    remaining = deadline - time.perf_counter()
    if remaining <= 0:
        raise _TimeUp
    lo = np.flatnonzero(np.isfinite(S.lb))
    up = np.flatnonzero(np.isfinite(S.ub))
    eye = sp.eye_array(n, format="csr")
    A = sp.csc_matrix(sp.vstack([S.Ak, -eye[lo], eye[up]], format="csc"))
    bvec = np.concatenate([S.bk, -S.lb[lo], S.ub[up]])
    P = sp.csc_matrix(sp.eye_array(n, format="csc"))
    cones = []
    if m:
        cones.append(clarabel.ZeroConeT(m))
    if lo.size + up.size:
        cones.append(clarabel.NonnegativeConeT(lo.size + up.size))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.time_limit = CLARABEL_SHARE * remaining
    settings.max_iter = 200
    settings.tol_gap_abs = settings.tol_gap_rel = 1e-11
    settings.tol_feas = 1e-11
    settings.tol_ktratio = 1e-9
    try:
        sol = clarabel.DefaultSolver(P, np.zeros(n), A, bvec, cones, settings).solve()
    except Exception as err:  # pragma: no cover - defensive: backend crash
        return (
            QPResult(
                status="error", solver="clarabel", message=f"clarabel raised {err!r}"
            ),
            None,
        )
    status = str(sol.status)
    if status in ("Solved", "AlmostSolved"):
        x = np.asarray(sol.x, dtype=float)
        zc = np.asarray(sol.z, dtype=float)
        xs = max(float(np.abs(x).max(initial=0.0)), 1.0)
        active = np.zeros(n)
        near_lo = (x[lo] - S.lb[lo] <= 1e-6 * xs) & (zc[m : m + lo.size] > 0)
        near_up = (S.ub[up] - x[up] <= 1e-6 * xs) & (zc[m + lo.size :] > 0)
        active[lo[near_lo]] = -1.0
        active[up[near_up]] = 1.0
        res = QPResult(
            status="optimal",
            x=x,
            eq_multipliers=S.full_multipliers(zc[:m]),
            solver="clarabel",
            iterations=int(sol.iterations),
        )
        return res, active
    if "PrimalInfeasible" in status:
        res = QPResult(
            status="infeasible", solver="clarabel", iterations=int(sol.iterations)
        )
        return res, None
    res = QPResult(status="error", solver="clarabel", message=f"status {status}")
    return res, None


# -------------------------------------------------------------------- certificate
def _certify(
    S: _SparseScaled,
    x: FloatArray,
    lam: FloatArray,
    tol: float,
    *,
    recover: bool = True,
) -> tuple[dict[str, float], FloatArray] | None:
    """KKT certificate in the scaled space, as :func:`tiso._qp._certify`.

    If `lam` fails and `recover` is set, the least-squares multipliers of
    the free variables are tried (the dense adapter's bounded least squares
    would cost O(s^2) here).
    """
    tiny = 1e-300
    if not (np.isfinite(x).all() and np.isfinite(lam).all()):
        return None
    r = S.A @ x - S.b
    eq_scale = max(
        float(np.abs(S.b).max(initial=0.0)),
        float((S.absA @ np.abs(x)).max(initial=0.0)),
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
    if not (eq_res <= tol and viol <= tol):  # NaN fails too
        return None
    at_lo = gap_lo <= 1e3 * tol * xs
    at_up = gap_up <= 1e3 * tol * xs
    checks = _dual_check(S, x, lam, at_lo, at_up, tol)
    if checks is None:
        lam2 = _multipliers_on_free(S, x, at_lo, at_up) if recover else None
        if lam2 is None:
            return None
        checks = _dual_check(S, x, lam2, at_lo, at_up, tol)
        if checks is None:
            return None
        lam = lam2
    checks.update(equality_residual=eq_res, bound_violation=viol)
    return checks, lam


def _dual_check(
    S: _SparseScaled,
    x: FloatArray,
    lam: FloatArray,
    at_lo: BoolArray,
    at_up: BoolArray,
    tol: float,
) -> dict[str, float] | None:
    nu = -(x + S.A.T @ lam)
    ns = max(
        float(np.abs(x).max(initial=0.0)),
        float((S.absA.T @ np.abs(lam)).max(initial=0.0)),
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
    if not stat <= 1e3 * tol:
        return None
    return {"stationarity": stat}


def _multipliers_on_free(
    S: _SparseScaled, x: FloatArray, at_lo: BoolArray, at_up: BoolArray
) -> FloatArray | None:
    """Least-squares multipliers from the free variables: A_F^T lambda = -x_F."""
    if S.normal is None:
        return S.full_multipliers(np.zeros(0))
    free = ~(at_lo | at_up)
    try:
        fac = S.normal.factor(free.astype(float), 1e-12)
    except np.linalg.LinAlgError:
        return None
    rhs = -(S.Ak @ np.where(free, x, 0.0))
    lam = fac.solve(rhs)
    for _ in range(3):  # iterated Tikhonov: towards the least-squares solution
        AF_lam = S.Akt @ lam
        lam = lam + fac.solve(rhs - S.Ak @ np.where(free, AF_lam, 0.0))
    return S.full_multipliers(lam)


# ---------------------------------------------------------------------- diagnosis
def _diagnose(S: _SparseScaled, tol: float, deadline: float) -> QPResult | None:
    """Confirm infeasibility by LPs, as :func:`tiso._qp._diagnose`, built sparse.

    The LPs are the dense adapter's, written with bounds only (no
    inequality rows) and solved by HiGHS's interior point with crossover:
    LP1 (x + t >= lb) as y = x + t >= lb, t >= 0, A (y - t) = b; LP2
    (lb <= x <= ub + t) as lb <= y <= ub, t >= 0, A (y + t) = b (at its
    optimum y = min(x, ub) >= lb, so nothing is lost). Returns None if the
    LP finds the problem feasible after all.
    """
    n = S.n
    c = np.concatenate([np.zeros(n), S.relax / S.relax.max()])
    bounds = np.zeros((2 * n, 2))
    bounds[n:] = [0.0, np.inf]
    # LP1 (upper bounds ignored): can the lower bounds be met at all? If
    # the QP without upper bounds certifies, LP1's relaxations are all zero
    bounds[:n, 0] = np.where(np.isfinite(S.lb), S.lb, -np.inf)
    bounds[:n, 1] = np.inf
    res = scipy.optimize.OptimizeResult(status=0, x=np.zeros(2 * n))
    if not (np.isfinite(S.ub).any() and _lower_bounds_feasible(S, tol, deadline)):
        res = _lp(c, sp.csr_array(sp.hstack([S.Ak, -S.Ak])), S.bk, bounds, deadline)
    if res.status == 0:
        y, t = res.x[:n], res.x[n:]
        idx = _significant(np.concatenate([y - t, t]), n, tol)
        if idx.size:
            return QPResult(
                status="infeasible",
                kind="min_force_density",
                indices=idx,
                amounts=t[idx],
            )
    # LP2: lb <= x <= ub + t: which upper bounds must be relaxed?
    bounds[:n, 1] = np.where(np.isfinite(S.ub), S.ub, np.inf)
    A2 = sp.csc_array(sp.hstack([S.Ak, S.Ak]))
    res2 = None
    if S.normal is not None and S.normal.Ap is not None:
        res2 = _lp_banded(S, A2, c, bounds, deadline)
    if res2 is None:
        res2 = _lp(c, sp.csr_array(A2), S.bk, bounds, deadline)
    if res2.status == 0:
        y, t = res2.x[:n], res2.x[n:]
        idx = _significant(np.concatenate([y + t, t]), n, tol)
        if idx.size:
            return QPResult(
                status="infeasible", kind="bounds", indices=idx, amounts=t[idx]
            )
    if res.status == 2 or res2.status == 2:
        # the equalities themselves are inconsistent
        return QPResult(status="infeasible", kind="equilibrium")
    if res.status == 1 or res2.status == 1:  # HiGHS ran out of time
        raise _TimeUp
    return None


def _lower_bounds_feasible(S: _SparseScaled, tol: float, deadline: float) -> bool:
    """Whether the QP with the upper bounds dropped is solved and certified."""
    S_lo = copy.copy(S)
    S_lo.ub = np.full(S.n, np.inf)
    return _solve_ipm(S_lo, tol, deadline).status == "optimal"


#: The banded interior point of the relaxation LP hands its iterate to
#: HiGHS's crossover once mu and the residuals are below this.
LP_HANDOVER = 1e-7
#: ... or, once the residual has stopped halving (in STALL steps), below
#: this (crossover starts from there; its vertex is certified all the same).
LP_STALLED_HANDOVER = 1e-4
#: It gives up after this many steps.
LP_MAX_ITER = 60


def _lp_banded(
    S: _SparseScaled,
    A2: sp.csc_array,
    c: FloatArray,
    bounds: FloatArray,
    deadline: float,
) -> scipy.optimize.OptimizeResult | None:
    """LP2 of :func:`_diagnose` (v = (y, t), A2 = [A A]) by a Mehrotra
    interior point on the banded normal matrix, made a vertex by HiGHS.

    The normal matrix A2 D A2^T = A (D_y + D_t) A^T has the QP's band, so
    each step costs what a QP step does (13-24 ms in all, and 5 ms of
    crossover, on a 3D chain of 100 bodies, where HiGHS's interior point
    with crossover took 174 ms and its simplex 151 ms). From a near-optimal iterate (mu and the residuals below
    :data:`LP_HANDOVER`) HiGHS's crossover finds an optimal basis, whose
    vertex is the answer, as HiGHS's interior point with crossover gives
    it (:func:`_lp`). None where this does not get there (highspy missing,
    a factor that fails, no convergence, crossover not optimal): the caller
    then asks :func:`_lp`.
    """
    try:
        import highspy
        from highspy._core import _Highs  # (highspy.Highs prints a banner)
    except ImportError:  # pragma: no cover - a dependency; a private class
        return None
    normal = S.normal
    assert normal is not None
    n, m = S.n, S.rank
    lb, ub = bounds[:, 0], bounds[:, 1]
    hl, hu = np.isfinite(lb), np.isfinite(ub)
    if not np.all(hl | hu) or np.any(hl & hu & (ub - lb <= 1e-12 * np.abs(ub))):
        return None  # (a free or fixed variable: no interior to start from)
    A2t = sp.csr_array(A2.T)
    b = S.bk
    nc = int(hl.sum() + hu.sum())
    lbf, ubf = np.where(hl, lb, 0.0), np.where(hu, ub, 0.0)
    # start: the minimum-norm point inside the box, every relaxation at 1
    start = np.concatenate([S.x0, np.ones(n)])
    v, gl, gu, zl, zu = _interior_start(start, lb, ub, hl, hu)
    lam = np.zeros(m)
    scale_b = 1.0 + float(np.abs(b).max(initial=0.0))
    scale_c = 1.0 + float(np.abs(c).max(initial=0.0))
    history: list[float] = []
    for _ in range(LP_MAX_ITER):
        _check_time(deadline)
        rd = c + A2t @ lam - zl + zu
        rp = A2 @ v - b
        rl = np.where(hl, v - lbf - gl, 0.0)
        ru = np.where(hu, ubf - v - gu, 0.0)
        mu = float((gl * zl * hl).sum() + (gu * zu * hu).sum()) / nc
        err = max(
            float(np.abs(rp).max(initial=0.0)) / scale_b,
            float(np.abs(rd).max(initial=0.0)) / scale_c,
            float(np.abs(rl).max(initial=0.0)) / scale_b,
            float(np.abs(ru).max(initial=0.0)) / scale_b,
            mu / scale_c,
        )
        if not np.isfinite(err):
            return None
        if err <= LP_HANDOVER:
            break
        # stalled (degenerate optima keep the residual from falling): hand
        # over what it has if it is near enough, else leave the LP to HiGHS
        history.append(err)
        if len(history) > STALL and err > 0.5 * history.pop(0):
            if err <= LP_STALLED_HANDOVER:
                break
            if err <= 1e-2:  # (early steps may go slowly: not a stall)
                return None
        D = 1.0 / (zl / gl + zu / gu)
        w = D[:n] + D[n:]
        fac = None
        for shift in (0.0, 1e-12, 1e-9):  # (singular at a degenerate vertex)
            try:
                fac = normal.factor(w, shift * float((S.Ak2 @ w).mean()))
                break
            except np.linalg.LinAlgError:
                continue
        if fac is None:
            return None
        state = _IPMState(A2, A2t, fac, D, rd, rp, rl, ru, gl, gu, zl, zu, hl, hu)
        v, lam, gl, gu, zl, zu = state.mehrotra_step(v, lam, mu, nc)
    else:
        return None
    remaining = deadline - time.perf_counter()
    if remaining <= 0:
        raise _TimeUp
    try:
        inf = highspy.kHighsInf
        h = _Highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("time_limit", remaining)
        lp = highspy.HighsLp()
        lp.num_col_, lp.num_row_ = 2 * n, m
        lp.col_cost_ = c
        lp.col_lower_ = np.where(hl, lb, -inf)
        lp.col_upper_ = np.where(hu, ub, inf)
        lp.row_lower_ = lp.row_upper_ = b
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = A2.indptr
        lp.a_matrix_.index_ = A2.indices
        lp.a_matrix_.value_ = A2.data
        h.passModel(lp)
        # (a run, stopped at once, first: HiGHS 1.16's crossover alone uses its
        # task scheduler before anything has started it, and crashes)
        h.setOptionValue("presolve", "off")
        h.setOptionValue("solver", "simplex")
        h.setOptionValue("simplex_iteration_limit", 0)
        h.run()
        h.setOptionValue("simplex_iteration_limit", 2**31 - 1)
        sol = highspy.HighsSolution()
        sol.value_valid = sol.dual_valid = True
        sol.col_value = v
        sol.row_value = A2 @ v
        sol.col_dual = zl - zu  # (HiGHS: c - A^T y, with y = -lam)
        sol.row_dual = -lam
        if h.crossover(sol) != highspy.HighsStatus.kOk:
            return None
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            return None
        out = h.getSolution()
        x = np.asarray(out.col_value, dtype=float)
        y = np.asarray(out.row_dual, dtype=float)
    except Exception:  # noqa: BLE001 - any trouble in HiGHS: its own LP instead
        return None
    if (
        x.shape != (2 * n,)
        or y.shape != (m,)
        or not _lp_certified(A2, b, c, lb, ub, x, y)
    ):
        return None  # (crossover trusts its start: its answer is checked)
    return scipy.optimize.OptimizeResult(status=0, x=x)


#: Relative tolerance of the certificate of :func:`_lp_banded`'s answer.
LP_CERT_TOL = 1e-9


def _lp_certified(
    A: sp.csc_array,
    b: FloatArray,
    c: FloatArray,
    lb: FloatArray,
    ub: FloatArray,
    x: FloatArray,
    y: FloatArray,
) -> bool:
    """Whether x and the row duals y are optimal for min c^T x s.t. A x = b,
    lb <= x <= ub: primal feasibility, and reduced costs d = c - A^T y of
    the right sign at each bound (zero between them; any at a fixed
    variable), each to :data:`LP_CERT_TOL` of the size of its own terms
    (a row's |A| |x|, a variable's |x_i| with a floor of 1e-6 of the
    largest, a column's |c_i| + |A_i|^T |y|)."""
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        return False
    absA = abs(A)
    row_size = np.maximum(absA @ np.abs(x), np.abs(b))
    if np.any(np.abs(A @ x - b) > LP_CERT_TOL * row_size):
        return False
    big = float(np.abs(x).max(initial=0.0))
    eps = LP_CERT_TOL * np.maximum(np.abs(x), max(1e-6 * big, 1e-300))
    if np.any(x < lb - eps) or np.any(x > ub + eps):
        return False
    d = c - A.T @ y
    deps = LP_CERT_TOL * np.maximum(np.abs(c) + absA.T @ np.abs(y), 1e-300)
    at_lo = x - lb <= eps
    at_up = ub - x <= eps
    bad = np.where(
        at_lo & at_up,
        False,
        np.where(at_lo, d < -deps, np.where(at_up, d > deps, np.abs(d) > deps)),
    )
    return not bool(bad.any())


def _lp(
    c: FloatArray,
    A_eq: sp.csr_array,
    b_eq: FloatArray,
    bounds: FloatArray,
    deadline: float,
) -> scipy.optimize.OptimizeResult:
    """min c^T v s.t. A_eq v = b_eq and the bounds, by HiGHS's interior point."""
    remaining = deadline - time.perf_counter()
    if remaining <= 0:
        raise _TimeUp
    return scipy.optimize.linprog(
        c,
        A_eq=A_eq,
        b_eq=b_eq,
        bounds=bounds,
        method="highs-ipm",
        options={"time_limit": remaining, "presolve": True},
    )
