r"""The compiled infeasibility diagnosis: why a small pose has no tensions.

When the kernel (:mod:`tiso._kernel`) gives up on a pose, the Python path
(:func:`tiso._qp._diagnose`) proves it infeasible and names the cables with
a DAQP QP, up to two LPs, a certificate and the optimal face: several
hundred microseconds of numpy calls even at four cables. This module does
the same in compiled code for the common kinds (broken upper bounds:
"bounds", and "bounds_conflict"), on a dense problem with diagonal weights
(the one the kernel built: A_b, p_b, bounds, weights), and answers only
where its checks show the answer to be the one the Python path gives (to
rounding in the amounts); everywhere else, at a ``tol`` below
:data:`MIN_TOL` and for the other kinds it says "don't know" and the
Python path runs as before.

Scaled as :class:`tiso._qp._Scaled` (x = q / d, d = w^(-1/2), rows of unit
infinity norm, the kernel's independent rows), it checks, in the Python
path's order:

1. that the equalities are consistent on every row (else: don't know; the
   Python path reports "equilibrium");
2. conflicting bounds, lower above upper (reported as "bounds_conflict");
3. the relaxation LP of the upper bounds (:func:`tiso._qp._diagnose`'s LP2)

   .. math:: \min c^\top t \quad\text{s.t.}\quad A x = b,\; x \ge l,\;
             x - t \le u,\; t \ge 0

   in the equivalent bounded form x = l + v + t with 0 <= v <= u - l,
   t >= 0 (the same optimal set: at an optimum t_i > 0 only where v_i is at
   its upper bound), solved by a two-phase bounded-variable simplex method
   on a dense tableau (its phase 1 finds whether the lower bounds
   alone can be met: if not, don't know, the Python path reports
   "min_force_density"); the final basis is refactorised and the answer
   certified afresh: primal feasibility on every row, dual feasibility of
   the reduced costs, the dual bound positive and equal to the optimum.

The report (cables, largest relaxation first, and amounts) is returned
only if, as :func:`tiso._qp._lp_settled` requires of DAQP's, every optimum
of the LP reports the same (the relaxations do not move along the optimal
face, none is near its significance threshold, no near tie), and if the
relaxation needed is far above what a certified QP answer may violate
(:data:`QP_MARGIN`: the Python path first tries the QP, and must not find
one). Where the Python path takes HiGHS's LP answer (above 64 cables, or
where DAQP's does not qualify), the two agree to HiGHS's rounding (about
1e-11 of the largest relaxation).

Its jitted helpers are all in this module (numba's cache does not see
edits to functions it calls from another file).
"""

from __future__ import annotations

import math

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")

#: Results of :func:`diagnose`.
UNKNOWN, BOUNDS, CONFLICT = -1, 0, 1

#: Relative tolerance of the LP certificate (as tiso._qp._LP_TOL).
LP_TOL = 1e-11
#: Reduced costs above this (relative) hold their bound on the optimal face
#: (as tiso._qp._LP_STRONG).
LP_STRONG = 1e-9
#: Rounding margin of the relaxations' ties (as tiso._qp._LP_ROUND).
LP_ROUND = 1e-11
#: How far the relaxation needed must exceed what a certified QP answer of
#: the LP answer's size may violate (a margin for answers of other sizes:
#: the Python path tries the QP first, and must find it infeasible too).
QP_MARGIN = 100.0
#: Below this ``tol`` the Python path's thresholds (1e3 tol, relative) come
#: near rounding, where its decisions depend on its own rounding: left to it.
MIN_TOL = 1e-12


@_jit
def _lu(B, piv, k):
    """In-place LU of B[:k, :k] with partial pivoting; False if singular
    (a pivot below 1e-12 of the largest entry)."""
    big = 0.0
    for i in range(k):
        for j in range(k):
            big = max(big, abs(B[i, j]))
    if not big > 0.0:
        return False
    for c in range(k):
        p, best = c, abs(B[c, c])
        for i in range(c + 1, k):
            if abs(B[i, c]) > best:
                p, best = i, abs(B[i, c])
        if not best > 1e-12 * big:
            return False
        piv[c] = p
        if p != c:
            for j in range(k):
                B[c, j], B[p, j] = B[p, j], B[c, j]
        for i in range(c + 1, k):
            B[i, c] /= B[c, c]
            f = B[i, c]
            if f != 0.0:
                for j in range(c + 1, k):
                    B[i, j] -= f * B[c, j]
    return True


@_jit
def _lu_solve(B, piv, k, r, transpose):
    """Solve B z = r (or B^T z = r) in place with _lu's factors."""
    if not transpose:
        for c in range(k):
            p = piv[c]
            r[c], r[p] = r[p], r[c]
        for i in range(k):
            for j in range(i):
                r[i] -= B[i, j] * r[j]
        for i in range(k - 1, -1, -1):
            for j in range(i + 1, k):
                r[i] -= B[i, j] * r[j]
            r[i] /= B[i, i]
    else:
        for i in range(k):
            for j in range(i):
                r[i] -= B[j, i] * r[j]
            r[i] /= B[i, i]
        for i in range(k - 1, -1, -1):
            for j in range(i + 1, k):
                r[i] -= B[j, i] * r[j]
        for c in range(k - 1, -1, -1):
            p = piv[c]
            r[c], r[p] = r[p], r[c]


@_jit
def _simplex(T, xB, basis, basic, at_up, U, dj, limit, artificial, row):
    """Bounded-variable primal simplex on the tableau T (k rows, a column
    per variable that may enter) in place.

    Nonbasic variables sit at 0 or (``at_up``) at their upper bound U (U and
    ``at_up``, ``basic`` also cover the artificials, which are basic only);
    ``basis`` holds the basic variable of each row, xB its value; dj the
    reduced costs, updated with the tableau. Dantzig's rule; Bland's (first
    column, lowest basic variable) while steps stay degenerate, against
    cycling; ``limit`` steps at most. In phase 1 (variables from
    ``artificial`` on are the artificials; -1: phase 2) it stops once they
    are all zero. A column that would move without bound at a reduced cost
    of rounding size ends it as optimal (the caller certifies the answer
    afresh). ``row`` (N) is work space for :func:`_pivot`. Returns 0
    optimal, 1 unbounded, 2 out of iterations.
    """
    k, N = T.shape
    degenerate = 0
    for _ in range(limit):
        if artificial >= 0:
            left, size = 0.0, 1.0
            for i in range(k):
                size = max(size, abs(xB[i]))
                if basis[i] >= artificial:
                    left += abs(xB[i])
            if left <= 1e-13 * size:
                return 0
        # -- entering column
        bland = degenerate > 50
        cmax = 1.0
        for c in range(N):
            cmax = max(cmax, abs(dj[c]))
        eps = 1e-13 * cmax
        j, best = -1, 0.0
        for c in range(N):
            if basic[c]:
                continue
            gain = dj[c] if at_up[c] else -dj[c]
            if gain > eps and gain > best:
                j, best = c, gain
                if bland:
                    break
        if j < 0:
            return 0
        sgn = -1.0 if at_up[j] else 1.0
        # -- ratio test (ties: the largest pivot; Bland's: the first row)
        col = 0.0
        for i in range(k):
            col = max(col, abs(T[i, j]))
        ptol = 1e-9 * col
        theta, r, piv = U[j], -1, 0.0
        for i in range(k):
            a = sgn * T[i, j]
            if a > ptol:
                lim = max(xB[i], 0.0) / a
            elif a < -ptol and U[basis[i]] < np.inf:
                lim = max(U[basis[i]] - xB[i], 0.0) / -a
            else:
                continue
            if lim < theta or (
                lim == theta
                and r >= 0
                and (basis[i] < basis[r] if bland else abs(a) > piv)
            ):
                theta, r, piv = lim, i, abs(a)
        if theta == np.inf:
            return 0 if best <= 1e-9 * cmax else 1
        degenerate = degenerate + 1 if theta <= 1e-14 else 0
        for i in range(k):
            xB[i] -= sgn * theta * T[i, j]
        if r < 0:  # the entering variable reaches its other bound
            at_up[j] = not at_up[j]
            continue
        leaving = basis[r]
        at_up[leaving] = sgn * T[r, j] < 0  # left at the bound it reached
        _pivot(T, dj, r, j, row)
        xB[r] = U[j] - theta if at_up[j] else theta
        at_up[j] = False
        basic[leaving], basic[j] = False, True
        basis[r] = j
    return 2


@_jit
def _pivot(T, dj, r, j, row):
    """Pivot the tableau (and the reduced costs, if given) on T[r, j].

    The pivot row is copied into ``row`` (N) first: updating the other rows
    from a separate array lets the compiler vectorise the loop (it cannot
    tell that row r is not row i), which halves a pivot's time at 60 x 160.
    """
    k, N = T.shape
    p = T[r, j]
    for c in range(N):
        T[r, c] /= p
        row[c] = T[r, c]
    for i in range(k):
        if i != r:
            f = T[i, j]
            if f != 0.0:
                Ti = T[i]
                for c in range(N):
                    Ti[c] -= f * row[c]
    if dj.size:
        f = dj[j]
        for c in range(N):
            dj[c] -= f * row[c]


@_jit
def diagnose(A, b, lo, up, w, lengths, kept, tol, idx, amounts):
    """Diagnose a problem the kernel built but could not solve; see the module docstring.

    Parameters
    ----------
    A : ndarray, shape (m, s)
        A_b as built (force rows in m, moment rows in m^2: times q in N/m).
    b : ndarray, shape (m,)
        p_b, in N and N m.
    lo, up : ndarray, shape (s,)
        Bounds on the force densities in N/m (up may be inf).
    w : ndarray, shape (s,)
        Objective weights (positive).
    lengths : ndarray, shape (s,)
        Cable lengths in m (the relaxations count in tension).
    kept : ndarray of int64, shape (m,)
        Position of each row among the independent rows (-1: dependent).
    tol : float
        The solve's relative tolerance.
    idx : ndarray of int64, shape (s,)
        Out: the cables of the report, in its order.
    amounts : ndarray, shape (s,)
        Out: each reported cable's relaxation of its upper bound in N/m
        (for "bounds"; zero for "bounds_conflict").

    Returns
    -------
    (int, int)
        :data:`BOUNDS` or :data:`CONFLICT` and the number of cables
        reported, or (:data:`UNKNOWN`, 0): left to the Python path.
    """
    m, s = A.shape
    if not tol >= MIN_TOL:
        return UNKNOWN, 0
    # -- scaling (as tiso._qp._Scaled)
    d = np.empty(s)
    for i in range(s):
        if not (w[i] > 0.0 and math.isfinite(w[i]) and math.isfinite(lo[i])):
            return UNKNOWN, 0
        if math.isnan(up[i]) or not lengths[i] > 0.0:
            return UNKNOWN, 0
        d[i] = 1.0 / math.sqrt(w[i])
    rown = np.zeros(m)
    for r in range(m):
        for i in range(s):
            rown[r] = max(rown[r], abs(A[r, i] * d[i]))
    top = 0.0
    for r in range(m):
        top = max(top, rown[r])
    As = np.zeros((m, s))
    bs = np.empty(m)
    for r in range(m):
        zero = rown[r] <= 1e-12 * top
        rho = 1.0 / max(top, 1e-300) if zero else 1.0 / rown[r]
        bs[r] = rho * b[r]
        if not zero:
            for i in range(s):
                As[r, i] = rho * A[r, i] * d[i]
    rows = np.flatnonzero(kept >= 0)
    k = rows.size
    if k == 0:
        return UNKNOWN, 0
    Ak = np.empty((k, s))
    bk = np.empty(k)
    for p in range(k):
        Ak[p] = As[rows[p]]
        bk[p] = bs[rows[p]]
    # -- 1. the equalities on every row, by the minimum-norm solution of the
    # kept rows (a clear pass only: anything else is the Python path's)
    G = np.zeros((k, k))  # A_k A_k^T, from each column's few nonzeros
    nz = np.empty(k, dtype=np.int64)
    for i in range(s):
        cnt = 0
        for p in range(k):
            if Ak[p, i] != 0.0:
                nz[cnt] = p
                cnt += 1
        for a in range(cnt):
            p = nz[a]
            for e in range(a + 1):
                q = nz[e]
                G[p, q] += Ak[p, i] * Ak[q, i]
    for p in range(k):
        for q in range(p):
            G[q, p] = G[p, q]
    piv = np.zeros(k, dtype=np.int64)
    if not _lu(G, piv, k):
        return UNKNOWN, 0  # (the kept rows are dependent at this pose)
    z = bk.copy()
    _lu_solve(G, piv, k, z, False)
    x0 = np.zeros(s)
    for p in range(k):
        for i in range(s):
            x0[i] += Ak[p, i] * z[p]
    scale, worst = 0.0, 0.0
    for r in range(m):
        acc, size = -bs[r], 0.0
        for i in range(s):
            acc += As[r, i] * x0[i]
            size += abs(As[r, i] * x0[i])
        scale = max(scale, abs(bs[r]), size)
        worst = max(worst, abs(acc))
    if not worst <= tol * max(scale, 1e-300):
        return UNKNOWN, 0
    # -- 2. conflicting bounds (lo > up; a near tie is rounding's to decide)
    count = 0
    for i in range(s):
        if lo[i] > up[i]:
            if not lo[i] - up[i] > 1e-14 * abs(lo[i]):
                return UNKNOWN, 0
            idx[count] = i
            amounts[count] = 0.0
            count += 1
    if count:
        return CONFLICT, count
    # -- 3. the relaxation LP, scaled to O(1) as _Scaled (sigma)
    sigma = 0.0
    for i in range(s):
        sigma = max(sigma, abs(x0[i]), abs(lo[i] / d[i]))
    if not (sigma > 0.0 and math.isfinite(sigma)):
        sigma = 1.0
    ls = np.empty(s)
    us = np.empty(s)
    cost = np.empty(s)
    cmax = 0.0
    for i in range(s):
        ls[i] = lo[i] / d[i] / sigma
        us[i] = up[i] / d[i] / sigma
        cost[i] = lengths[i] * d[i]
        cmax = max(cmax, cost[i])
    if not (cmax > 0.0 and math.isfinite(cmax)):
        return UNKNOWN, 0
    for i in range(s):
        cost[i] /= cmax
        if not cost[i] > 0.0:
            return UNKNOWN, 0
    for p in range(k):
        bk[p] /= sigma
    for r in range(m):
        bs[r] /= sigma
    # columns: v_i (0 <= v_i <= u_i - l_i) for every cable, t_i >= 0 for
    # each cable with a finite upper bound, then one artificial per row
    fin = np.flatnonzero(us < np.inf)
    nt = fin.size
    if nt == 0:
        return UNKNOWN, 0
    N = s + nt
    W = N + k
    U = np.empty(W)
    f = np.zeros(N)
    cable = np.empty(N, dtype=np.int64)
    for i in range(s):
        U[i] = us[i] - ls[i]
        cable[i] = i
    for q in range(nt):
        U[s + q] = np.inf
        f[s + q] = cost[fin[q]]
        cable[s + q] = fin[q]
    for p in range(k):
        U[N + p] = np.inf  # (the artificials: they leave, and never return)
    r0 = np.empty(k)  # the rows' right-hand side in (v, t): b - A l
    for p in range(k):
        r0[p] = bk[p]
        for i in range(s):
            r0[p] -= Ak[p, i] * ls[i]
    T = np.zeros((k, N))  # (the artificials' columns are never needed)
    xB = np.empty(k)
    basis = np.empty(k, dtype=np.int64)
    for p in range(k):
        sgn = 1.0 if r0[p] >= 0.0 else -1.0
        for c in range(N):
            T[p, c] = sgn * Ak[p, cable[c]]
        xB[p] = abs(r0[p])
        basis[p] = N + p
    at_up = np.zeros(W, dtype=np.bool_)
    basic = np.zeros(W, dtype=np.bool_)
    for p in range(k):
        basic[N + p] = True
    # phase 1: can A x = b, x >= l be met at all (t unbounded)?
    dj = np.zeros(N)
    row = np.empty(N)  # (the pivots' work space)
    for c in range(N):
        for p in range(k):
            dj[c] -= T[p, c]
    limit = 50 * W + 100
    if _simplex(T, xB, basis, basic, at_up, U, dj, limit, N, row) != 0:
        return UNKNOWN, 0
    infeas, size = 0.0, 1.0
    for p in range(k):
        size = max(size, abs(xB[p]))
        if basis[p] >= N:
            infeas += abs(xB[p])
    if not infeas <= 1e-12 * size:
        return UNKNOWN, 0  # (the lower bounds cannot be met: Python's LP1)
    for p in range(k):
        if basis[p] < N:
            continue
        # drive the artificial out of the basis: a degenerate pivot (x_B
        # does not change, up to the artificial's rounding-size value,
        # which the refactorisation below removes)
        j, best = -1, 0.0
        for c in range(N):
            if not basic[c] and abs(T[p, c]) > best:
                j, best = c, abs(T[p, c])
        if j < 0 or best < 1e-7:
            return UNKNOWN, 0  # (dependent rows at this pose)
        _pivot(T, np.zeros(0), p, j, row)
        basic[basis[p]], basic[j] = False, True
        at_up[basis[p]] = False
        basis[p] = j
        xB[p] = U[j] if at_up[j] else 0.0
        at_up[j] = False
    # phase 2: the weighted relaxation
    for c in range(N):
        dj[c] = f[c]
    for p in range(k):
        fb = f[basis[p]]
        if fb != 0.0:
            for c in range(N):
                dj[c] -= fb * T[p, c]
    if _simplex(T, xB, basis, basic, at_up, U, dj, limit, -1, row) != 0:
        return UNKNOWN, 0
    # -- the answer afresh from its basis: values, duals, reduced costs
    M = np.empty((k, N))
    for p in range(k):
        for c in range(N):
            M[p, c] = Ak[p, cable[c]]
    B = np.empty((k, k))
    for p in range(k):
        for q in range(k):
            B[p, q] = M[p, basis[q]]
    if not _lu(B, piv, k):
        return UNKNOWN, 0
    val = np.zeros(N)
    rhs = r0.copy()
    for c in range(N):
        if at_up[c] and not basic[c]:
            val[c] = U[c]
            for p in range(k):
                rhs[p] -= M[p, c] * U[c]
    _lu_solve(B, piv, k, rhs, False)
    for p in range(k):
        val[basis[p]] = rhs[p]
    y = np.empty(k)
    for p in range(k):
        y[p] = f[basis[p]]
    _lu_solve(B, piv, k, y, True)
    red = np.empty(N)
    ds = 1.0  # (the scale of the costs, which are at most 1)
    for c in range(N):
        acc, size = f[c], 0.0
        for p in range(k):
            acc -= M[p, c] * y[p]
            size += abs(M[p, c] * y[p])
        red[c] = acc
        ds = max(ds, size)
    x = np.empty(s)
    t = np.zeros(s)
    for i in range(s):
        x[i] = ls[i] + val[i]
    for q in range(nt):
        x[fin[q]] += val[s + q]
        t[fin[q]] = val[s + q]
    # -- certificate: primal feasibility (every row), dual feasibility,
    # complementarity (nonbasic at their bounds; basic with zero reduced
    # cost), the dual bound equal to the optimum
    xs = 1.0
    for i in range(s):
        xs = max(xs, abs(x[i]), abs(ls[i]))
    for c in range(N):
        if val[c] < -LP_TOL * xs or val[c] > U[c] + LP_TOL * xs:
            return UNKNOWN, 0
    eq_scale, worst = 0.0, 0.0
    for r in range(m):
        acc, size = -bs[r], abs(bs[r])
        for i in range(s):
            acc += As[r, i] * x[i]
            size += abs(As[r, i] * x[i])
        eq_scale = max(eq_scale, size)
        worst = max(worst, abs(acc))
    if not worst <= LP_TOL * max(eq_scale, 1e-300):
        return UNKNOWN, 0
    primal, bound = 0.0, 0.0
    for p in range(k):
        bound += r0[p] * y[p]
    dmax = 0.0
    for c in range(N):
        primal += f[c] * val[c]
        if basic[c]:
            if abs(red[c]) > LP_TOL * ds:
                return UNKNOWN, 0
        elif at_up[c]:
            if red[c] > LP_TOL * ds:
                return UNKNOWN, 0
        elif red[c] < -LP_TOL * ds:
            return UNKNOWN, 0
        if red[c] < 0.0 and U[c] < np.inf:
            bound += U[c] * red[c]
        dmax = max(dmax, abs(red[c]))
    for p in range(k):
        dmax = max(dmax, abs(y[p]))
    if not (bound > 0.0 and abs(bound - primal) <= 1e-9 * max(primal, 1e-300)):
        return UNKNOWN, 0
    # -- far beyond what a certified QP answer may violate (the Python path
    # tries the QP first): tol times the sizes the LP's duals weigh
    ysum, dsum, csum = 0.0, 0.0, 0.0
    for p in range(k):
        ysum += abs(y[p])
    for i in range(s):
        dsum += abs(red[i])
    for q in range(nt):
        csum += f[s + q]
    if not bound > QP_MARGIN * tol * (csum * xs + dsum * xs + ysum * eq_scale):
        return UNKNOWN, 0
    # -- every optimum reports the same (as tiso._qp._lp_settled): the
    # directions of the optimal face's hull (each nonbasic column with a
    # weak reduced cost, and the basis's response) must not move t
    directions = 0
    col = np.empty(k)
    for c in range(N):
        if basic[c] or U[c] == 0.0 or abs(red[c]) > LP_STRONG * dmax:
            continue  # (held at its bound on every optimum)
        directions += 1
        for p in range(k):
            col[p] = M[p, c]
        _lu_solve(B, piv, k, col, False)
        dx = np.zeros(s)
        dt = np.zeros(s)
        for p in range(k):
            j = basis[p]
            dx[cable[j]] -= col[p]
            if j >= s:
                dt[cable[j]] -= col[p]
        dx[cable[c]] += 1.0
        if c >= s:
            dt[cable[c]] += 1.0
        # (each direction has its own unit entry, c: a combination's t moves
        # by at most the sum of its weights times the largest tmax)
        tmax = 0.0
        for i in range(s):
            tmax = max(tmax, abs(dt[i]))
        if tmax > 1e-9:
            return UNKNOWN, 0  # the relaxations are not unique
    big = 1e-300
    for i in range(s):
        big = max(big, abs(x[i]))
    spread = 1e3 if directions else 1.0
    floor = 1e-6 * big
    count = 0
    tbig = 0.0
    for i in range(s):
        lo_band = 1e3 * tol * max(abs(x[i]), floor / spread) * (1.0 - 1e-6)
        hi_band = 1e3 * tol * max(abs(x[i]), floor * spread) * (1.0 + 1e-6)
        if t[i] > lo_band and t[i] <= hi_band:
            return UNKNOWN, 0  # too close to the significance threshold
        if t[i] > 1e3 * tol * max(abs(x[i]), floor):
            idx[count] = i
            count += 1
            tbig = max(tbig, t[i])
    if count == 0:
        return UNKNOWN, 0
    # largest first, ties (to 9 digits) in cable order; a near tie that
    # rounding may make or break is left to the Python path
    key = np.empty(count)
    for p in range(count):
        r = t[idx[p]] / tbig
        key[p] = np.rint(r * 1e9) / 1e9
        if np.rint((r - LP_ROUND) * 1e9) != np.rint((r + LP_ROUND) * 1e9):
            for q in range(count):
                if q != p and abs(t[idx[q]] / tbig - r) < 2e-9:
                    return UNKNOWN, 0
    for p in range(1, count):  # insertion sort by (-key, cable)
        kp, ip = key[p], idx[p]
        q = p - 1
        while q >= 0 and (key[q] < kp or (key[q] == kp and idx[q] > ip)):
            key[q + 1], idx[q + 1] = key[q], idx[q]
            q -= 1
        key[q + 1], idx[q + 1] = kp, ip
    for p in range(count):
        i = idx[p]
        amounts[p] = t[i] * sigma * d[i]
    return BOUNDS, count
