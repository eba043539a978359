"""The semismooth Newton method of :mod:`tiso.kernel` on sparse matrices,
for robots of many cables.

The same method as the pose kernel's (the dual of the scaled QP, Newton
steps on the free cables, an Armijo line search after the first step, a
Farkas certificate for infeasible poses), with the vectors of every cable
at once in numpy and the normal matrix :math:`A_F A_F^\\top + \\mu I`
factored sparse: after a reverse Cuthill-McKee ordering of the rows it is
a band (a chain of bodies: 5 wide in 2D, 11 in 3D), factored by LAPACK's
banded Cholesky (:func:`scipy.linalg.cholesky_banded`), else by sparse LU.
Its cost grows with the number of cables, not its square. Like every
backend it only proposes an answer; the kernel's certificate judges it.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg
from scipy.sparse.csgraph import reverse_cuthill_mckee

from .._typing import FloatArray
from . import Result, Scaled

__all__ = ["Normal", "solve"]

#: The normal matrix is factored as a band up to this bandwidth (after
#: reverse Cuthill-McKee), else by sparse LU.
BAND_LIMIT = 64
#: Newton steps allowed.
MAX_STEPS = 200
#: Shift of the normal matrix, relative to the mean of its diagonal.
SHIFT = 1e-12


class Normal:
    """The matrices A diag(w) A^T + mu I of one sparse A (k, s), factored.

    The band of every such matrix has the same pattern, so the position of
    each column's products in LAPACK's band storage is found once.
    """

    def __init__(self, A: Any):
        A = sp.csc_array(A)
        self.k, self.s = A.shape
        absA = abs(A)
        graph = sp.csr_array(absA @ absA.T)
        perm = reverse_cuthill_mckee(graph, symmetric_mode=True).astype(np.int64)
        inverse = np.empty_like(perm)
        inverse[perm] = np.arange(perm.size)
        Ap = sp.csc_array(A[perm])
        Ap.sort_indices()
        ptr, ind = Ap.indptr, Ap.indices
        counts = np.diff(ptr)
        full = np.flatnonzero(counts > 0)
        span = ind[ptr[full + 1] - 1] - ind[ptr[full]] if full.size else ind[:0]
        self.bandwidth = int(span.max(initial=0))
        self.perm = perm
        self.A = A
        self.banded = self.bandwidth <= BAND_LIMIT
        if self.banded:  # every pair (i, j) of a column's rows, i <= j
            u = self.bandwidth
            col = np.repeat(np.arange(self.s), counts)
            e = np.arange(ind.size)
            last = ptr[col + 1]
            # pairs e <= e2 within each column
            reps = last - e
            a = np.repeat(e, reps)
            b = a + (np.arange(a.size) - np.repeat(np.cumsum(reps) - reps, reps))
            i, j = ind[a], ind[b]
            self._pairs = (a, b, col[a])
            self._index = (u + i - j) * self.k + j  # upper band storage
            self._data = Ap.data
            self._size = (u + 1) * self.k

    def factor(self, w: FloatArray, mu: float) -> Any:
        """A solver of (A diag(w) A^T + mu I) x = r, or None where the
        factorisation fails (not positive definite)."""
        perm = self.perm
        if self.banded:
            a, b, c = self._pairs
            vals = self._data[a] * self._data[b] * w[c]
            ab = np.bincount(self._index, weights=vals, minlength=self._size)
            ab = ab.reshape(self.bandwidth + 1, self.k)
            ab[-1] += mu
            try:
                cb = scipy.linalg.cholesky_banded(ab, lower=False, check_finite=False)
            except np.linalg.LinAlgError:
                return None

            def solve_band(rhs: FloatArray) -> FloatArray:
                x = np.empty_like(rhs)
                x[perm] = scipy.linalg.cho_solve_banded(
                    (cb, False), rhs[perm], check_finite=False
                )
                return x

            return solve_band
        N = sp.csc_array(
            self.A @ sp.diags_array(w) @ self.A.T
            + mu * sp.eye_array(self.k, format="csc")
        )
        try:
            lu = scipy.sparse.linalg.splu(
                N,
                permc_spec="MMD_AT_PLUS_A",
                diag_pivot_thresh=0.0,
                options={"SymmetricMode": True},
            )
        except RuntimeError:  # "Factor is exactly singular"
            return None
        if not np.all(lu.U.diagonal() > 0):
            return None
        return lu.solve


def solve(
    S: Scaled,
    warm_start: Any = None,
    tol: float = 1e-9,
    time_limit: float = 30.0,
) -> Result:
    """The scaled QP S (sparse A, unit weights): the semismooth Newton
    method from the active bounds `warm_start` (-1/0/+1 per cable), or,
    without one, from where an interior point leaves off (its multipliers
    are the Newton method's dual start: a long chain's free set is far
    from any guess, and the Newton method from none would cross it a few
    bounds at a time)."""
    deadline = time.perf_counter() + time_limit
    normal = Normal(S.A)
    z0 = None
    if warm_start is None:
        z0 = interior_point(S, normal, deadline)
    res = newton(S, normal, warm_start, z0, tol, deadline)
    if res.status == "error" and z0 is not None:  # from the interior point's bounds
        guess = None
        if res.y is not None:
            guess = np.where(res.y <= S.lo, -1, np.where(res.y >= S.up, 1, 0))
        res = newton(S, normal, guess, None, tol, deadline)
    return res


def newton(
    S: Scaled, normal: Normal, guess: Any, z0: Any, tol: float, deadline: float
) -> Result:
    """The semismooth Newton method of :mod:`tiso.kernel`, from the active
    bounds `guess` or from the dual iterate z0."""
    A = sp.csc_array(S.A)
    At = sp.csr_array(A.T)
    absA = abs(A)
    k, s = A.shape
    b, lo, up = S.b, S.lo, S.up
    base = float((A.multiply(A)).sum()) / max(k, 1)
    mu = SHIFT * max(base, 1e-300)
    if z0 is None:
        g0 = np.zeros(s) if guess is None else np.sign(np.asarray(guess, float))
        at_lo = (g0 < 0) & np.isfinite(lo)
        at_up = (g0 > 0) & np.isfinite(up) & ~at_lo
        y = np.where(at_lo, lo, np.where(at_up, up, 0.0))
        free = ~(at_lo | at_up)
        z = np.zeros(k)
        first = 0
    else:
        z = np.asarray(z0, dtype=float).copy()
        first = 1
    g = np.zeros(s)
    previous, last_full = np.inf, False
    for it in range(first, MAX_STEPS + 1):
        if it > 0:
            g = At @ z
            y = np.clip(g, lo, up)
            free = (lo < g) & (g < up)
        r = b - A @ y
        own = np.abs(b) + absA @ np.abs(y)
        rel = float(np.max(np.abs(r) / np.maximum(own, 1e-300), initial=0.0))
        if not np.isfinite(rel):
            return Result("error", "sparse", message="not finite", iterations=it)
        if it > 0:
            if _farkas(b, z, g, lo, up, tol):
                return Result(
                    "infeasible", "sparse", iterations=it, extra={"proven": True}
                )
            stalled = last_full and rel >= 0.1 * previous
            if rel <= 1e-13 or (rel <= 0.1 * tol and stalled):
                return Result("optimal", "sparse", y, -z, it)
            if it == MAX_STEPS or time.perf_counter() > deadline:
                break
        previous = rel
        w = free.astype(float)
        solve_ = normal.factor(w, mu) or normal.factor(w, 1e6 * mu)
        if solve_ is None:
            return Result(
                "error", "sparse", message="the normal matrix could not be factored"
            )
        dz = solve_(r)
        dz = dz + solve_(r - A @ ((At @ dz) * w))  # refined against A_F A_F^T
        step = 1.0
        if it > 0:
            h = At @ dz
            slope = float(r @ dz)
            theta0 = _dual_value(b, z, dz, 0.0, g, h, lo, up)
            for _ in range(40):
                if (
                    _dual_value(b, z, dz, step, g, h, lo, up)
                    >= theta0 + 1e-4 * step * slope
                ):
                    break
                step *= 0.5
        last_full = step == 1.0
        z = z + step * dz
    return Result("error", "sparse", y, -z, MAX_STEPS, message="no convergence")


#: The interior point stops at this residual (the Newton method finishes).
IPM_TOL = 1e-8
IPM_MAX_STEPS = 80


def interior_point(S: Scaled, normal: Normal, deadline: float) -> FloatArray | None:
    """A dual start for the Newton method: Mehrotra's predictor-corrector
    interior point on the normal equations A D A^T, stopped at a residual
    of IPM_TOL; z = -lambda of its last iterate (None if it stalls first:
    the Newton method then starts from no guess)."""
    A = sp.csc_array(S.A)
    At = sp.csr_array(A.T)
    k, s = A.shape
    b, lb, ub = S.b, S.lo, S.up
    hl, hu = np.isfinite(lb), np.isfinite(ub)
    if np.any(hl & hu & (ub <= lb)):
        return None
    nc = max(int(hl.sum() + hu.sum()), 1)
    lbf, ubf = np.where(hl, lb, 0.0), np.where(hu, ub, 0.0)
    # start: inside the box, unit multipliers
    x0 = np.clip(np.zeros(s), np.where(hl, lb, -np.inf), np.where(hu, ub, np.inf))
    theta = np.minimum(1.0, 0.25 * np.where(hl & hu, ub - lb, np.inf))
    x = np.where(hl, np.maximum(x0, lb + theta), x0)
    x = np.where(hu, np.minimum(x, ub - theta), x)
    gl = np.where(hl, x - lbf, 1.0)
    gu = np.where(hu, ubf - x, 1.0)
    zl, zu = hl.astype(float), hu.astype(float)
    lam = np.zeros(k)
    scale_b = 1.0 + float(np.abs(b).max(initial=0.0))
    base = float((A.multiply(A)).sum()) / max(k, 1)
    for _ in range(IPM_MAX_STEPS):
        if time.perf_counter() > deadline:
            return None
        rd = x + At @ lam - zl + zu
        rp = A @ x - b
        rl = np.where(hl, x - lbf - gl, 0.0)
        ru = np.where(hu, ubf - x - gu, 0.0)
        mu = float((gl * zl * hl).sum() + (gu * zu * hu).sum()) / nc
        xs = 1.0 + float(np.abs(x).max(initial=0.0))
        err = max(
            float(np.abs(rp).max(initial=0.0)) / scale_b,
            float(np.abs(rd).max(initial=0.0)) / xs,
            mu / xs,
        )
        if err <= IPM_TOL:
            break
        D = 1.0 / (1.0 + zl / gl + zu / gu)
        solve_ = normal.factor(D, SHIFT * max(base, 1e-300))
        if solve_ is None:
            return None

        state = (A, At, solve_, D, rd, rp, rl, ru, gl, gu, zl, zu, hl, hu)
        dx, _, dgl, dgu, dzl, dzu = _direction(state, gl * zl * hl, gu * zu * hu)
        a = _longest((gl, dgl, hl), (gu, dgu, hu), (zl, dzl, hl), (zu, dzu, hu))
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
        dx, dlam, dgl, dgu, dzl, dzu = _direction(state, rcl, rcu)
        a = _longest((gl, dgl, hl), (gu, dgu, hu), (zl, dzl, hl), (zu, dzu, hu))
        a = min(1.0, 0.995 * a)
        x, lam = x + a * dx, lam + a * dlam
        gl, gu = np.where(hl, gl + a * dgl, 1.0), np.where(hu, gu + a * dgu, 1.0)
        zl, zu = zl + a * dzl, zu + a * dzu
    out: FloatArray = -lam
    return out


def _direction(
    state: tuple[Any, ...], rcl: FloatArray, rcu: FloatArray
) -> tuple[FloatArray, ...]:
    """The interior point's Newton step (dx, dlam, dgl, dgu, dzl, dzu) for
    the complementarity residuals rcl, rcu: with dgl = dx + rl, dgu = -dx +
    ru and zl dgl + gl dzl = -rcl, zu dgu + gu dzu = -rcu, dx (1 + zl/gl +
    zu/gu) + A^T dlam = h and A dx = -rp, so (A D A^T) dlam = A D h + rp."""
    A, At, solve_, D, rd, rp, rl, ru, gl, gu, zl, zu, hl, hu = state
    cl = rcl + zl * rl
    cu = rcu + zu * ru
    h = -rd - cl / gl + cu / gu
    dlam = solve_(A @ (D * h) + rp)
    dx = D * (h - At @ dlam)
    dzl = np.where(hl, (-cl - zl * dx) / gl, 0.0)
    dzu = np.where(hu, (-cu + zu * dx) / gu, 0.0)
    dgl = np.where(hl, dx + rl, 0.0)
    dgu = np.where(hu, -dx + ru, 0.0)
    return dx, dlam, dgl, dgu, dzl, dzu


def _longest(*pairs: tuple[FloatArray, FloatArray, Any]) -> float:
    """The largest step in (0, 1] that keeps every v + a dv >= 0 (where has)."""
    a = 1.0
    for v, dv, has in pairs:
        neg = has & (dv < 0)
        if neg.any():
            a = min(a, float((-v[neg] / dv[neg]).min()))
    return a


def _dual_value(
    b: FloatArray, z: FloatArray, dz: FloatArray, step: float, g: FloatArray,
    h: FloatArray, lo: FloatArray, up: FloatArray,
) -> float:  # fmt: skip
    gi = g + step * h
    yi = np.clip(gi, lo, up)
    return float(b @ (z + step * dz) + np.sum((0.5 * yi - gi) * yi))


def _farkas(
    b: FloatArray,
    z: FloatArray,
    g: FloatArray,
    lo: FloatArray,
    up: FloatArray,
    tol: float,
) -> bool:
    with np.errstate(invalid="ignore"):
        support = np.where(g > 0, g * up, np.where(g < 0, g * lo, 0.0))
    lhs = float(b @ z - support.sum())
    size = float(np.abs(b * z).sum() + np.abs(support).sum())
    return bool(np.isfinite(lhs) and lhs > max(tol, 1e-9) * size)
