r"""The compiled per-pose pipeline: build, solve and certify in one pass.

For each pose this does, in machine code (numba), what the Python path does
with dozens of numpy calls: node coordinates, cable lengths, bounds and
weights, pinned reactions, the balance rows :math:`A_b q = p_b`, scaling,
the QP and its certificate. The QP

.. math::

    \min_y \tfrac12 |y|^2 \quad\text{s.t.}\quad \tilde A y = \tilde b,\quad
    \tilde l \le y \le \tilde u

(scaled variables y = q / d, d = diag(R)^(-1/2), rows of unit norm) is
solved on its dual: with :math:`y(z) = \mathrm{clip}(\tilde A^\top z,
\tilde l, \tilde u)` the dual function
:math:`\theta(z) = \tilde b^\top z + \sum_i \min_{l_i \le y_i \le u_i}
(y_i^2/2 - (\tilde A^\top z)_i y_i)` is concave with gradient
:math:`\tilde b - \tilde A y(z)`, and a semismooth Newton method (steps
:math:`\tilde A_F \tilde A_F^\top \Delta z = \tilde b - \tilde A y(z)`
over the free cables F, on the independent rows, by a Cholesky
factorisation with a small shift; Armijo backtracking) drives the gradient
to rounding size (1e-13 relative; a loose ``tol`` accepts an iterate below
0.1 tol at which a full Newton step stopped helping), in at most
``max_iterations`` steps. Bound multipliers come out with the right sign by
construction (y is z's projection).

It starts from a guess of the active bounds (along a trajectory the
previous pose's) with the primal-dual active-set method of Hintermüller,
Ito and Kunisch (2002): solve the equality QP of the guess, update every
bound at once from the primal and dual residuals, until the guess repeats
(at most :data:`HIK_ROUNDS` rounds). With a right guess that is one
factorisation; from no guess it settles in a few rounds where the Newton
method alone would change a bound or two per step. If it does not settle
(or comes back to the guess of two rounds before: a cycle, as on an
infeasible problem), the Newton method starts from its first round, and
gives up after :data:`NEWTON_STALL` steps that neither halve the residual
nor reach a new free set (an infeasible problem's goes round in circles).
Both stop at once where a dual iterate z proves the QP infeasible (a
Farkas certificate: :math:`\tilde b^\top z` above the largest value of
:math:`(\tilde A^\top z)^\top y` over the bounds), which most infeasible
poses give in the first rounds; the pose is then left unsolved, and
:mod:`tiso._kernel_diagnose` (or the Python path) explains it.

Each column of A_b has nonzeros only in the rows of the (at most) two
bodies its cable joins, so the matrix is held as its nonzeros per column
(``entry_rows``) and never formed densely unless asked for.

Every pose that converges is certified with the conditions of
:func:`tiso._qp._certify` (equality residual on all rows, bounds, KKT
signs, each to the relative tolerance; NaN fails), after a check that
everything assembled is finite (overflow is the Python path's error). A
pose that does not pass (not converged, singular, infeasible, invalid,
not finite) gets a nonzero status and is solved by the Python path, which
explains failures (and there the multipliers are also recovered by least
squares). Nothing unverified is returned.
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: Rounds of the primal-dual active-set start before the Newton method.
HIK_ROUNDS = 25

#: Newton steps on a free set already seen one or two steps before, without
#: halving the residual, after which a pose is left to the Python path (an
#: infeasible pose goes round in circles from its first steps).
NEWTON_STALL = 14

#: Newton steps allowed per pose (of :func:`solve_pose`; the callers of
#: :func:`solve_poses` pass theirs) before it is left to the Python path.
MAX_ITERATIONS = 30

#: Status codes of :func:`solve_poses`.
OK, UNSOLVED, BAD_LENGTH, BOUNDS_CONFLICT, BAD_REACTIONS, NOT_FINITE = range(6)

#: Every function here runs without numba's reference counting (``_nrt``
#: False): nothing is allocated inside, every work array is a view into the
#: caller's ``work`` buffer (:func:`work_bytes`). With it, each array passed
#: to a helper or carved from a buffer cost an atomic increment and
#: decrement, which measured more than half of a 4-cable pose's time.
_jit = numba.njit(cache=True, nogil=True, error_model="numpy", _nrt=False)


@_jit
def pose_coordinates(poses, local, body_of_node, X, R):
    """Node coordinates X (T, n, d) of pose vectors (T, bodies, 3|6).

    2D poses are (x, y, gamma); 3D (x, y, z, phi_x, phi_y, phi_z) with
    R = Rz Ry Rx, as :func:`tiso.rotations.transforms_from_poses`. R
    (bodies, 3, 3) is work space.
    """
    T, nb = poses.shape[0], poses.shape[1]
    d = X.shape[2]
    for t in range(T):
        for k in range(nb):
            p = poses[t, k]
            if d == 2:
                c, s = math.cos(p[2]), math.sin(p[2])
                R[k, 0, 0], R[k, 0, 1], R[k, 1, 0], R[k, 1, 1] = c, -s, s, c
            else:
                cx, sx = math.cos(p[3]), math.sin(p[3])
                cy, sy = math.cos(p[4]), math.sin(p[4])
                cz, sz = math.cos(p[5]), math.sin(p[5])
                R[k, 0, 0] = cz * cy
                R[k, 0, 1] = cz * sy * sx - sz * cx
                R[k, 0, 2] = cz * sy * cx + sz * sx
                R[k, 1, 0] = sz * cy
                R[k, 1, 1] = sz * sy * sx + cz * cx
                R[k, 1, 2] = sz * sy * cx - cz * sx
                R[k, 2, 0] = -sy
                R[k, 2, 1] = cy * sx
                R[k, 2, 2] = cy * cx
        for i in range(X.shape[1]):
            k = body_of_node[i]
            for a in range(d):
                acc = 0.0
                for e in range(d):
                    acc += R[k, a, e] * local[i, e]
                X[t, i, a] = acc + poses[t, k, a]


@_jit
def _cross_into(a, b, out, d):
    """a x b (3D) or its z component (2D) into out[0:1|3]."""
    if d == 2:
        out[0] = a[0] * b[1] - a[1] * b[0]
    else:
        out[0] = a[1] * b[2] - a[2] * b[1]
        out[1] = a[2] * b[0] - a[0] * b[2]
        out[2] = a[0] * b[1] - a[1] * b[0]


@_jit
def _cholesky(N, L, m):
    """Lower factor of N[:m, :m] into L; False if N is not positive definite."""
    for i in range(m):
        for j in range(i + 1):
            acc = N[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            if i == j:
                if not acc > 0.0:
                    return False
                L[i, i] = math.sqrt(acc)
            else:
                L[i, j] = acc / L[j, j]
    return True


@_jit
def _cholesky_solve(L, r, z, m):
    """z = (L L^T)^-1 r."""
    for i in range(m):
        acc = r[i]
        for k in range(i):
            acc -= L[i, k] * z[k]
        z[i] = acc / L[i, i]
    for i in range(m - 1, -1, -1):
        acc = z[i]
        for k in range(i + 1, m):
            acc -= L[k, i] * z[k]
        z[i] = acc / L[i, i]


@_jit
def _reactions(Xt, P, pins, basis, E, G, rhs, N, L, w1, w2, rho, small, d):
    """Minimum-norm pinned reactions added to P (see tiso.statics.reactions).

    Returns 0 (unique), 1 (not unique) or -1: the well-conditioned normal
    equations do not apply, or the reactions do not balance the loads.
    """
    v, nk, ne = pins.size, basis.shape[0], E.shape[0]
    nm = 1 if d == 2 else 3
    k = d + nm + ne
    u = v * nk
    centre, arm, mom = small[0], small[1], small[2]
    for a in range(3):
        centre[a] = 0.0
    for p in range(v):
        for a in range(d):
            centre[a] += Xt[pins[p], a]
    for a in range(d):
        centre[a] /= v
    for p in range(v):
        for a in range(d):
            arm[a] = Xt[pins[p], a] - centre[a]
        for c in range(nk):
            col = p * nk + c
            for a in range(d):
                G[a, col] = basis[c, a]
            _cross_into(arm, basis[c], mom, d)
            for a in range(nm):
                G[d + a, col] = mom[a]
            for e in range(ne):
                G[d + nm + e, col] = E[e, col]
    for r in range(k):
        rhs[r] = 0.0
    for i in range(Xt.shape[0]):
        for a in range(d):
            arm[a] = Xt[i, a] - centre[a]
            rhs[a] -= P[i, a]
        _cross_into(arm, P[i], mom, d)
        for a in range(nm):
            rhs[d + a] -= mom[a]
    wide = k < u
    size = k if wide else u
    for i in range(size):
        for j in range(size):
            acc = 0.0
            if wide:
                for c in range(u):
                    acc += G[i, c] * G[j, c]
            else:
                for r in range(k):
                    acc += G[r, i] * G[r, j]
            N[i, j] = acc
    if not _cholesky(N, L, size):
        return -1
    lo, hi = np.inf, 0.0
    for i in range(size):
        lo = min(lo, abs(L[i, i]))
        hi = max(hi, abs(L[i, i]))
    if not lo > 1e-3 * hi:
        return -1
    if wide:  # rho = G^T (G G^T)^-1 rhs
        _cholesky_solve(L, rhs, w1, size)
        for c in range(u):
            acc = 0.0
            for r in range(k):
                acc += G[r, c] * w1[r]
            rho[c] = acc
    else:  # the unique least-squares solution
        for c in range(u):
            acc = 0.0
            for r in range(k):
                acc += G[r, c] * rhs[r]
            w2[c] = acc
        _cholesky_solve(L, w2, rho, size)
    worst, big_g, big_rho, big_rhs = 0.0, 0.0, 0.0, 0.0
    for c in range(u):
        big_rho = max(big_rho, abs(rho[c]))
    for r in range(k):
        acc = -rhs[r]
        for c in range(u):
            acc += G[r, c] * rho[c]
            big_g = max(big_g, abs(G[r, c]))
        worst = max(worst, abs(acc))
        big_rhs = max(big_rhs, abs(rhs[r]))
    if not worst <= 1e-9 * max(big_rhs, big_g * big_rho, 1e-300):
        return -1
    for p in range(v):
        for c in range(nk):
            for a in range(d):
                P[pins[p], a] += rho[p * nk + c] * basis[c, a]
    return 1 if wide else 0


@_jit
def _normal_matrix(cp, cv, cn, free, N, mk):
    """The lower triangle of N = A_F A_F^T on the independent rows; column i
    of A has the cn[i] nonzeros cv[i, :] in rows cp[i, :]."""
    for p in range(mk):
        for p2 in range(p + 1):
            N[p, p2] = 0.0
    for i in range(cn.size):
        if not free[i]:
            continue
        for e in range(cn[i]):
            p, v = cp[i, e], cv[i, e]
            for e2 in range(cn[i]):
                p2 = cp[i, e2]
                if p2 <= p:
                    N[p, p2] += v * cv[i, e2]


@_jit
def _factor(N, L, mk, shift):
    """Cholesky of N + shift I, the shift raised until the factorisation
    succeeds (dependent active constraints)."""
    for _ in range(4):
        for p in range(mk):
            N[p, p] += shift
        ok = _cholesky(N, L, mk)
        for p in range(mk):
            N[p, p] -= shift
        if ok:
            return True
        shift *= 1e3
    return False


@_jit
def _solve_refined(N, L, r, z, work, mk, steps):
    """z = N^-1 r with L the factor of N + shift I, refined against N itself:
    each step shrinks the error by shift / eigenvalue on N's range, while the
    part along a null space (dependent rows) stays of rounding size / shift."""
    _cholesky_solve(L, r, z, mk)
    for _ in range(steps):
        for p in range(mk):  # r - N z, N given by its lower triangle
            acc = r[p]
            for p2 in range(p + 1):
                acc -= N[p, p2] * z[p2]
            for p2 in range(p + 1, mk):
                acc -= N[p2, p] * z[p2]
            work[p] = acc
        _cholesky_solve(L, work, work, mk)
        for p in range(mk):
            z[p] += work[p]


@_jit
def _transpose_times(cp, cv, cn, z, g):
    """g = A_k^T z over the independent rows."""
    for i in range(cn.size):
        acc = 0.0
        for e in range(cn[i]):
            acc += cv[i, e] * z[cp[i, e]]
        g[i] = acc


@_jit
def _dual_value(bk, z, dz, step, g, h, lo, up, mk):
    """theta(z + step dz) = b^T z' + sum_i min over lo <= y <= up of (y^2/2 - g'_i y)."""
    val = 0.0
    for p in range(mk):
        val += bk[p] * (z[p] + step * dz[p])
    for i in range(g.size):
        gi = g[i] + step * h[i]
        yi = min(max(gi, lo[i]), up[i])
        val += 0.5 * yi * yi - gi * yi
    return val


@_jit
def _farkas(bk, z, g, lo, up, mk, tol):
    """Whether z proves {y : A_k y = b_k, lo <= y <= up} empty (g = A_k^T z):
    every such y has b_k^T z = g^T y <= sum_i max over lo_i <= y_i <= up_i of
    g_i y_i, so a b_k^T z above that bound (beyond rounding, and beyond
    `tol` relative: a pose infeasible by less is the certificate's to
    judge) is a proof. The dual iterates of an infeasible problem grow
    along such a z."""
    lhs, size = 0.0, 0.0
    for p in range(mk):
        lhs += bk[p] * z[p]
        size += abs(bk[p] * z[p])
    for i in range(g.size):
        bound = up[i] if g[i] > 0.0 else lo[i]
        if g[i] != 0.0:
            if not math.isfinite(bound):
                return False
            lhs -= g[i] * bound
            size += abs(g[i] * bound)
    return lhs > max(tol, 1e-9) * size


@_jit
def _vec(buf, o, size):
    """buf[o:o + size] and the offset after it."""
    return buf[o : o + size], o + size


@_jit
def _mat(buf, o, rows, cols):
    """buf[o:o + rows cols] as a (rows, cols) array, and the offset after it."""
    return buf[o : o + rows * cols].reshape((rows, cols)), o + rows * cols


@_jit
def _work_sizes(s, n, d, b, v, nk, e, mk):
    """Sizes of :func:`_solve_poses`'s work arrays: (floats, int64s, bools,
    int8s) for s cables, n nodes, dimension d, b balanced bodies, v pinned
    nodes of nk reaction directions, e equal_reactions rows and mk
    independent rows; then the shapes they are carved by (the reaction
    system's rows gr and columns gc, its square size ku, mk at least 1)."""
    nm = 1 if d == 2 else 3
    m = (d + nm) * b
    ne = 2 * (d + nm)
    krows = d + nm + e
    ku = max(krows, v * nk, 1)
    mk1 = max(mk, 1)
    gr, gc = max(krows, 1), max(v * nk, 1)
    nf = gr * gc + 2 * ku * ku + 4 * ku + 18 + n * d + max(b, 1) * d
    nf += 3 * s * ne + 7 * m + 12 * s + 2 * mk1 * mk1 + 5 * mk1
    return nf, s * ne + s, m + 5 * s, 3 * s, gr, gc, ku, mk1


@_jit
def work_bytes(ints, kept):
    """Bytes of the ``work`` buffer that :func:`solve_poses` needs, for its
    ``ints`` and ``kept`` (any contents: it is zeroed)."""
    mk = 0
    for row in range(kept.size):
        if kept[row] >= 0:
            mk += 1
    nf, ni, nb, n8 = _work_sizes(
        ints[0], ints[1], ints[2], ints[3], ints[5], ints[6], ints[7], mk
    )[:4]
    return 72 * ints[4] + 8 * (nf + ni) + (nb + 7) // 8 * 8 + n8


@_jit
def _solve_poses(
    X,
    P0,
    ext,
    cable_j,
    cable_k,
    node_row,
    eta,
    use_points,
    entry_rows,
    kept,
    kappa,
    c_min,
    u_min,
    f_max,
    weight_mode,
    weights,
    pins,
    basis,
    E,
    guess,
    tol,
    max_iterations,
    stop_at_failure,
    chain,
    q,
    tensions,
    rest,
    eq_mult,
    bound_mult,
    checks,
    residual,
    relative,
    status,
    iterations,
    codes,
    lengths,
    unique,
    full,
    work,
):
    """The kernel of :func:`solve_poses` on unpacked arguments."""
    T, n, d = X.shape[0], X.shape[1], X.shape[2]
    s = cable_j.size
    b = eta.size
    nm = 1 if d == 2 else 3
    m = (d + nm) * b
    ne = entry_rows.shape[1]
    half = d + nm
    mk = 0
    for row in range(m):
        if kept[row] >= 0:
            mk += 1
    v = pins.size
    nk = basis.shape[0]
    # every work array is a view into the caller's buffer, one section per
    # type (see work_bytes), zeroed
    nf, ni, nb, n8, gr, gc, ku, mk1 = _work_sizes(s, n, d, b, v, nk, E.shape[0], mk)
    at_i = 8 * nf
    at_b = at_i + 8 * ni
    at_8 = at_b + (nb + 7) // 8 * 8
    if work.size < at_8 + n8:
        raise ValueError("work buffer too small")
    for i in range(at_8 + n8):
        work[i] = 0
    wf = work[:at_i].view(np.float64)
    G, o = _mat(wf, 0, gr, gc)
    Nr, o = _mat(wf, o, ku, ku)
    Lr, o = _mat(wf, o, ku, ku)
    rhs, o = _vec(wf, o, ku)
    w1, o = _vec(wf, o, ku)
    w2, o = _vec(wf, o, ku)
    rho_r, o = _vec(wf, o, ku)
    small, o = _mat(wf, o, 3, 3)
    P, o = _mat(wf, o, n, d)
    pts, o = _mat(wf, o, max(b, 1), d)
    vals, o = _mat(wf, o, s, ne)
    sv, o = _mat(wf, o, s, ne)
    cv, o = _mat(wf, o, s, ne)
    bvec, o = _vec(wf, o, m)
    bs, o = _vec(wf, o, m)
    rown, o = _vec(wf, o, m)
    rho, o = _vec(wf, o, m)
    lam, o = _vec(wf, o, m)
    res_all, o = _vec(wf, o, m)
    scale_all, o = _vec(wf, o, m)
    ell, o = _vec(wf, o, s)
    lo, o = _vec(wf, o, s)
    up, o = _vec(wf, o, s)
    w, o = _vec(wf, o, s)
    dcol, o = _vec(wf, o, s)
    lo_s, o = _vec(wf, o, s)
    up_s, o = _vec(wf, o, s)
    y, o = _vec(wf, o, s)
    yfix, o = _vec(wf, o, s)
    g, o = _vec(wf, o, s)
    nu, o = _vec(wf, o, s)
    h, o = _vec(wf, o, s)
    N, o = _mat(wf, o, mk1, mk1)
    L, o = _mat(wf, o, mk1, mk1)
    r, o = _vec(wf, o, mk1)
    z, o = _vec(wf, o, mk1)
    dz, o = _vec(wf, o, mk1)
    w3, o = _vec(wf, o, mk1)
    bk, o = _vec(wf, o, mk1)
    arm, o = _vec(wf, o, 3)
    f, o = _vec(wf, o, 3)
    mom, o = _vec(wf, o, 3)
    wi = work[at_i:at_b].view(np.int64)
    cp, o2 = _mat(wi, 0, s, ne)
    cn, o2 = _vec(wi, o2, s)
    wb = work[at_b : at_b + nb].view(np.bool_)
    zero_row, o3 = _vec(wb, 0, m)
    at_lo, o3 = _vec(wb, o3, s)
    at_up, o3 = _vec(wb, o3, s)
    free, o3 = _vec(wb, o3, s)
    was_lo, o3 = _vec(wb, o3, s)  # the active-set start's guess two rounds before
    was_up, o3 = _vec(wb, o3, s)
    w8 = work[at_8 : at_8 + n8].view(np.int8)
    src, o4 = _vec(w8, 0, s)
    cur, o4 = _vec(w8, o4, s)
    first, o4 = _vec(w8, o4, s)
    if o != nf or o2 != wi.size or o3 != wb.size or o4 != w8.size:
        raise AssertionError("work buffers miscounted")
    for i in range(s):
        cur[i] = guess[i]
        first[i] = guess[i]

    for t in range(T):
        Xt = X[t]
        iterations[t] = 0
        unique[t] = -1
        # -- lengths (a zero length is the Python path's PoseError)
        spread = 0.0
        for a in range(d):
            mean = 0.0
            for i in range(n):
                mean += Xt[i, a]
            mean /= n
            for i in range(n):
                spread = max(spread, abs(Xt[i, a] - mean))
        spread = max(spread, 1e-300)
        bad = False
        for i in range(s):
            acc = 0.0
            for a in range(d):
                delta = Xt[cable_j[i], a] - Xt[cable_k[i], a]
                acc += delta * delta
            ell[i] = math.sqrt(acc)
            lengths[t, i] = ell[i]
            if ell[i] <= 1e-12 * spread:
                bad = True
        if bad:
            status[t] = BAD_LENGTH
            continue
        # -- bounds and weights
        for i in range(s):
            lo[i] = c_min[i]
            ub_u = np.inf
            if not math.isnan(u_min[i]):
                ub_u = kappa[i] * (ell[i] - u_min[i]) / ell[i]
            ub_f = f_max[i] / ell[i]
            up[i] = min(ub_u, ub_f)
            src[i] = 0
            if up[i] < np.inf:
                src[i] = 1 if ub_u <= ub_f else 2
            if weight_mode == 0:
                w[i] = ell[i] * ell[i] / kappa[i]
            elif weight_mode == 1:
                w[i] = 1.0
            else:
                w[i] = weights[i]
            if up[i] < lo[i]:
                bad = True
        conflict = bad  # reported once the problem is built (for its message)
        # -- loads, pinned reactions
        te = t if ext.shape[0] == T else 0
        for i in range(n):
            for a in range(d):
                P[i, a] = P0[i, a] + (ext[te, i, a] if ext.shape[0] > 0 else 0.0)
        if v:
            got = _reactions(
                Xt, P, pins, basis, E, G, rhs, Nr, Lr, w1, w2, rho_r, small, d
            )
            if got < 0:
                status[t] = BAD_REACTIONS
                continue
            unique[t] = got
        # -- moment points, balance rows
        for k in range(b):
            for a in range(d):
                pts[k, a] = 0.0
        if use_points:
            for i in range(n):
                k = node_row[i]
                if k >= 0:
                    for a in range(d):
                        pts[k, a] += Xt[i, a]
            for k in range(b):
                for a in range(d):
                    pts[k, a] /= eta[k]
        for row in range(m):
            bvec[row] = 0.0
        for i in range(n):
            k = node_row[i]
            if k < 0:
                continue
            for a in range(d):
                bvec[a * b + k] += P[i, a]
                arm[a] = Xt[i, a] - pts[k, a]
            _cross_into(arm, P[i], mom, d)
            for a in range(nm):
                bvec[d * b + a * b + k] += mom[a]
        for i in range(s):
            for end in range(2):
                node = cable_j[i] if end == 0 else cable_k[i]
                if entry_rows[i, end * half] < 0:
                    for e in range(half):
                        vals[i, end * half + e] = 0.0
                    continue
                k = node_row[node]
                sign = 1.0 if end == 0 else -1.0
                for a in range(d):
                    f[a] = sign * (Xt[cable_j[i], a] - Xt[cable_k[i], a])
                    arm[a] = Xt[node, a] - pts[k, a]
                _cross_into(arm, f, mom, d)
                for a in range(d):
                    vals[i, end * half + a] = f[a]
                for a in range(nm):
                    vals[i, end * half + d + a] = mom[a]
        # -- overflow (huge coordinates, loads or stiffnesses) is the Python
        # path's ModelError, never a wrong answer
        finite = True
        for row in range(m):
            finite = finite and math.isfinite(bvec[row])
        for i in range(s):
            finite = finite and math.isfinite(w[i]) and w[i] > 0.0
            for e in range(ne):
                finite = finite and math.isfinite(vals[i, e])
        if not finite:
            status[t] = NOT_FINITE
            continue
        # -- scaling: unit weights, rows of unit infinity norm
        for row in range(m):
            rown[row] = 0.0
        for i in range(s):
            dcol[i] = 1.0 / math.sqrt(w[i])
            for e in range(ne):
                row = entry_rows[i, e]
                if row >= 0:
                    rown[row] = max(rown[row], abs(vals[i, e] * dcol[i]))
        top = 0.0
        for row in range(m):
            top = max(top, rown[row])
        if not math.isfinite(top):
            status[t] = NOT_FINITE
            continue
        for row in range(m):
            zero_row[row] = rown[row] <= 1e-12 * top
            rho[row] = 1.0 / max(top, 1e-300) if zero_row[row] else 1.0 / rown[row]
            bs[row] = rho[row] * bvec[row]
        finite = True
        for row in range(m):
            finite = finite and math.isfinite(bs[row])
        for i in range(s):
            for e in range(ne):
                row = entry_rows[i, e]
                if row >= 0 and not zero_row[row]:
                    sv[i, e] = vals[i, e] * dcol[i] * rho[row]
                    finite = finite and math.isfinite(sv[i, e])
                else:
                    sv[i, e] = 0.0
            lo_s[i] = lo[i] / dcol[i]
            up_s[i] = up[i] / dcol[i]
            finite = finite and math.isfinite(lo_s[i]) and not math.isnan(up_s[i])
        if not finite:
            status[t] = NOT_FINITE
            continue
        if full.size and t == 0:  # A_b, p_b, bounds, weights, source, loads, points
            for row in range(m * s):
                full[row] = 0.0
            for i in range(s):
                for e in range(ne):
                    row = entry_rows[i, e]
                    if row >= 0:
                        full[row * s + i] = vals[i, e]
            o = m * s
            for row in range(m):
                full[o + row] = bvec[row]
            o += m
            for i in range(s):
                full[o + i] = lo[i]
                full[o + s + i] = up[i]
                full[o + 2 * s + i] = w[i]
                full[o + 3 * s + i] = src[i]
            o += 4 * s
            for i in range(n):
                for a in range(d):
                    full[o + i * d + a] = P[i, a]
            o += n * d
            for k in range(b):
                for a in range(d):
                    full[o + k * d + a] = pts[k, a]
        if conflict:
            status[t] = BOUNDS_CONFLICT
            continue
        # -- the nonzeros of each column in the independent rows
        base = 0.0  # mean diagonal of A_k A_k^T: the scale of every shift
        for i in range(s):
            cnt = 0
            for e in range(ne):
                row = entry_rows[i, e]
                if row >= 0 and kept[row] >= 0 and sv[i, e] != 0.0:
                    cp[i, cnt] = kept[row]
                    cv[i, cnt] = sv[i, e]
                    base += sv[i, e] * sv[i, e]
                    cnt += 1
            cn[i] = cnt
        base = max(base / mk1, 1e-300)
        for row in range(m):
            if kept[row] >= 0:
                bk[kept[row]] = bs[row]
        # -- start: the equality QP of the guessed active bounds (cold: none)
        if not chain:
            for i in range(s):
                cur[i] = first[i]
        for i in range(s):
            at_lo[i] = cur[i] < 0 and math.isfinite(lo_s[i])
            at_up[i] = cur[i] > 0 and math.isfinite(up_s[i]) and not at_lo[i]
        # -- primal-dual active set (Hintermueller, Ito and Kunisch 2002):
        # solve the equality QP of the guess, update every bound at once from
        # the primal and dual residuals, until the guess repeats (one round
        # with a right guess). If it does not settle, the Newton method
        # below starts again from the first round's z.
        rounds, settled, proven = 0, False, False
        for p in range(mk):
            w3[p] = 0.0
        for _ in range(min(max_iterations, HIK_ROUNDS)):
            rounds += 1
            for i in range(s):
                yfix[i] = lo_s[i] if at_lo[i] else (up_s[i] if at_up[i] else 0.0)
                free[i] = not (at_lo[i] or at_up[i])
            for p in range(mk):
                r[p] = bk[p]
            for i in range(s):
                if not free[i]:
                    for e in range(cn[i]):
                        r[cp[i, e]] -= cv[i, e] * yfix[i]
            _normal_matrix(cp, cv, cn, free, N, mk)
            if not _factor(N, L, mk, 1e-11 * base):
                break
            _solve_refined(N, L, r, z, dz, mk, 1)
            if rounds == 1:
                for p in range(mk):
                    w3[p] = z[p]
            _transpose_times(cp, cv, cn, z, g)
            if _farkas(bk, z, g, lo_s, up_s, mk, tol):
                proven = True
                break
            xs = 0.0
            for i in range(s):
                y[i] = g[i] if free[i] else yfix[i]
                xs = max(xs, abs(y[i]))
            band = 1e-3 * tol * max(xs, 1e-300)  # weakly active bounds stay put
            settled = True
            cycle = rounds > 1  # back to the guess of two rounds before
            for i in range(s):
                nu_i = g[i] - y[i]  # 0 on the free set
                lo_next = math.isfinite(lo_s[i]) and (
                    nu_i < band if at_lo[i] else lo_s[i] - y[i] > band
                )
                up_next = (
                    math.isfinite(up_s[i])
                    and (nu_i > -band if at_up[i] else y[i] - up_s[i] > band)
                    and not lo_next
                )
                if lo_next != at_lo[i] or up_next != at_up[i]:
                    settled = False
                if lo_next != was_lo[i] or up_next != was_up[i]:
                    cycle = False
                was_lo[i], was_up[i] = at_lo[i], at_up[i]
                at_lo[i], at_up[i] = lo_next, up_next
            if settled or cycle:  # (a cycle: an infeasible problem, mostly)
                break
        if not settled:
            for p in range(mk):
                z[p] = w3[p]
        # -- semismooth Newton on the dual: y = clip(A^T z), ascent on theta(z)
        converged = False
        previous = np.inf
        last_step = 0.0
        best, since = np.inf, 0
        h1, h2 = -1, -1  # the free sets of the last two steps, hashed
        iterations[t] = rounds
        for it in range(0 if proven else max_iterations):
            iterations[t] = rounds + it
            _transpose_times(cp, cv, cn, z, g)
            key = 17
            for i in range(s):
                y[i] = min(max(g[i], lo_s[i]), up_s[i])
                free[i] = lo_s[i] < g[i] < up_s[i]
                if free[i]:
                    key = (key * 1000003) ^ (i + 1)  # (wraps: int64)
            for p in range(mk):
                r[p] = bk[p]
                dz[p] = abs(bk[p])
            for i in range(s):
                for e in range(cn[i]):
                    r[cp[i, e]] -= cv[i, e] * y[i]
                    dz[cp[i, e]] += abs(cv[i, e] * y[i])
            worst, size = 0.0, 0.0
            for p in range(mk):
                worst = max(worst, abs(r[p]))
                size = max(size, dz[p])
                if not math.isfinite(r[p]):
                    worst = np.nan
            rel = worst / max(size, 1e-300)
            if not math.isfinite(rel):
                break
            if it and _farkas(bk, z, g, lo_s, up_s, mk, tol):
                break  # proven infeasible: left to the diagnosis (the first
                # z, the active-set start's, was checked there)
            # to rounding, whatever tol is (so that answers do not depend on
            # the starting guess); a loose tol accepts an iterate at which a
            # full Newton step (the active set found) no longer helps: the
            # conditioning's floor
            stalled = last_step == 1.0 and rel >= 0.1 * previous
            if rel <= 1e-13 or (rel <= 0.1 * tol and stalled):
                converged = True
                break
            # NEWTON_STALL steps on free sets seen one or two steps before,
            # without halving the residual: going round in circles, as on an
            # infeasible problem (the Python path takes it). Steps to new
            # free sets are progress, however slow.
            if rel < 0.5 * best:
                best, since = rel, 0
            elif key == h1 or key == h2:
                since += 1
                if since >= NEWTON_STALL:
                    break
            h1, h2 = key, h1
            previous = rel
            _normal_matrix(cp, cv, cn, free, N, mk)
            if not _factor(N, L, mk, 1e-12 * base):
                break
            _solve_refined(N, L, r, dz, w3, mk, 1)
            _transpose_times(cp, cv, cn, dz, h)
            slope = 0.0
            for p in range(mk):
                slope += r[p] * dz[p]
            theta0 = _dual_value(bk, z, dz, 0.0, g, h, lo_s, up_s, mk)
            step = 1.0
            for _ in range(40):
                theta = _dual_value(bk, z, dz, step, g, h, lo_s, up_s, mk)
                if theta >= theta0 + 1e-4 * step * slope:
                    break
                step *= 0.5
            last_step = step
            for p in range(mk):
                z[p] += step * dz[p]
        if not converged:
            status[t] = UNSOLVED
            if stop_at_failure:
                return t + 1
            continue
        for i in range(s):
            at_lo[i] = g[i] <= lo_s[i]
            at_up[i] = g[i] >= up_s[i] and not at_lo[i]
        # -- the certificate, on every row (as tiso._qp._certify)
        for row in range(m):
            lam[row] = -z[kept[row]] if kept[row] >= 0 else 0.0
            res_all[row] = -bs[row]
            scale_all[row] = 0.0
        ns = 0.0
        for i in range(s):
            acc = 0.0
            acc_abs = 0.0
            for e in range(ne):
                row = entry_rows[i, e]
                if row >= 0:
                    res_all[row] += sv[i, e] * y[i]
                    scale_all[row] += abs(sv[i, e]) * abs(y[i])
                    acc += sv[i, e] * lam[row]
                    acc_abs += abs(sv[i, e]) * abs(lam[row])
            nu[i] = -(y[i] + acc)
            ns = max(ns, abs(y[i]), acc_abs)
        ns = max(ns, 1e-300)
        finite = True
        for i in range(s):
            finite = finite and math.isfinite(y[i]) and math.isfinite(nu[i])
        if not finite:
            status[t] = UNSOLVED
            if stop_at_failure:
                return t + 1
            continue
        eq_scale, worst = 0.0, 0.0
        for row in range(m):
            eq_scale = max(eq_scale, abs(bs[row]), scale_all[row])
            worst = max(worst, abs(res_all[row]))
        eq_res = worst / max(eq_scale, 1e-300)
        xs = 0.0
        for i in range(s):
            xs = max(xs, abs(y[i]))
            if math.isfinite(lo_s[i]):
                xs = max(xs, abs(lo_s[i]))
        xs = max(xs, 1e-300)
        viol, stat = 0.0, 0.0
        for i in range(s):
            gap_lo = y[i] - lo_s[i]
            gap_up = up_s[i] - y[i]
            viol = max(viol, -gap_lo, -gap_up)
            near_lo = gap_lo <= 1e3 * tol * xs
            near_up = gap_up <= 1e3 * tol * xs
            if near_lo and near_up:
                wrong = 0.0
            elif near_lo:
                wrong = max(nu[i], 0.0)
            elif near_up:
                wrong = max(-nu[i], 0.0)
            else:
                wrong = abs(nu[i])
            stat = max(stat, wrong)
        viol = max(viol, 0.0) / xs
        stat /= ns
        if not (eq_res <= tol and viol <= tol and stat <= 1e3 * tol):
            status[t] = UNSOLVED
            if stop_at_failure:
                return t + 1
            continue
        # -- certified: the answer in the caller's units
        status[t] = OK
        checks[t, 0], checks[t, 1], checks[t, 2] = eq_res, viol, stat
        qmax = 0.0
        for i in range(s):
            q[t, i] = dcol[i] * y[i]
            tensions[t, i] = q[t, i] * ell[i]
            rest[t, i] = ell[i] - tensions[t, i] / kappa[i]
            bound_mult[t, i] = nu[i] / dcol[i]
            qmax = max(qmax, abs(q[t, i]))
            cur[i] = -1 if at_lo[i] else (1 if at_up[i] else 0)
        worst, size = 0.0, 0.0
        for row in range(m):
            eq_mult[t, row] = rho[row] * lam[row]
            worst = max(worst, abs(res_all[row]) / rho[row])
            size = max(size, abs(bvec[row]))
        for row in range(m):
            res_all[row] = 0.0
        for i in range(s):
            for e in range(ne):
                row = entry_rows[i, e]
                if row >= 0:
                    res_all[row] += abs(vals[i, e]) * abs(q[t, i])
        for row in range(m):
            size = max(size, res_all[row])
        residual[t] = worst
        relative[t] = worst / max(size, 1e-300)
        # active bounds as tiso.solve.active_bound_codes labels them
        floor = 1e-3 * max(qmax, 1e-300)
        for i in range(s):
            code = 0
            if q[t, i] - lo[i] <= 10 * tol * max(abs(lo[i]), floor):
                code = -1
            if up[i] < np.inf and up[i] - q[t, i] <= 10 * tol * max(abs(up[i]), floor):
                code = src[i]
            codes[t, i] = code
        for i in range(s):
            guess[i] = cur[i]
    return T


#: Columns of the float output per pose after the 5 s + m of the vectors.
EXTRA_COLUMNS = 7
HEADER = 11  # integers ahead of the index arrays in ``ints``


@_jit
def solve_poses(
    poses, X, ext, ints, floats, entry_rows, kept, guess, tol, max_iterations,
    stop_at_failure, chain, out, codes, full, work,
):  # fmt: skip
    """Solve and certify the inverse statics QP of T poses; see the module docstring.

    Parameters
    ----------
    poses : ndarray, shape (T, bodies, 3|6) or (0, ...)
        Pose vectors; if given, X is computed from them (else X is input).
    X : ndarray, shape (T, n, d)
        Node coordinates in m.
    ext : ndarray, shape (T, n, d), (1, n, d) or (0, n, d)
        Extra nodal loads in N, per pose, constant or none.
    ints : ndarray of int64
        s, n, d, b, bodies, v, k, e, weight mode (0 energy, 1 unit, 2 given),
        moments about body points (0/1), 0; then cable end nodes j and k (s
        each), each node's balanced-body row (n, -1: anchored), the pinned
        nodes (v) and each node's body (n).
    floats : ndarray of float64
        stiffness, c, u_min (NaN: none), tension limit (inf: none) and
        weights (s each); nodes per balanced body (b); constant loads
        (n d); reaction basis (k d); equal_reactions rows (e v k); node
        coordinates in their bodies' frames (n d).
    entry_rows : ndarray of int64, shape (s, 2 (d + nm))
        The row of each nonzero of a column of A_b (end j's forces and
        moments, then end k's; -1: none).
    kept : ndarray of int64, shape (m,)
        Position of each row among the independent rows (-1: dropped).
    guess : ndarray of int8, shape (s,)
        Active bounds to start from (-1 lower, +1 upper); overwritten with
        each certified pose's.
    chain : bool
        Start each pose from the previous certified pose's active bounds
        (else every pose from ``guess`` as given).
    out : ndarray, shape (T, 5 s + m + 7)
        Per pose: q, tensions, rest lengths, lengths, bound multipliers (< 0
        at a lower bound), equality multipliers, then the checks (3: equality
        residual, bound violation, stationarity), max |A_b q - p_b|, the
        relative residual, iterations and reactions (0 unique, 1 not, -1
        none).
    codes : ndarray of int8, shape (T, s + 1)
        Per pose: each cable's active bound (0 none, -1 lower, 1 u_min, 2
        tension limit), then the status (:data:`OK`, ...).
    full : ndarray, shape (m s + m + 4 s + n d + b d,) or (0,)
        For pose 0: A_b, p_b, lower and upper bounds, weights, the source of
        each upper bound (0, 1 u_min, 2 tension limit), loads and moment
        points.
    work : ndarray of uint8, shape (:func:`work_bytes` (ints, kept),)
        Work space (nothing is allocated inside).

    Returns
    -------
    int
        Poses done: T, or with ``stop_at_failure`` one past the first pose
        left unsolved (the caller solves it and goes on from its bounds).
    """
    s, n, d, b = ints[0], ints[1], ints[2], ints[3]
    v, k, e = ints[5], ints[6], ints[7]
    o = HEADER
    cable_j = ints[o : o + s]
    cable_k = ints[o + s : o + 2 * s]
    node_row = ints[o + 2 * s : o + 2 * s + n]
    pins = ints[o + 2 * s + n : o + 2 * s + n + v]
    body_of_node = ints[o + 2 * s + n + v : o + 2 * s + 2 * n + v]
    kappa = floats[0:s]
    c_min = floats[s : 2 * s]
    u_min = floats[2 * s : 3 * s]
    f_max = floats[3 * s : 4 * s]
    weights = floats[4 * s : 5 * s]
    o = 5 * s
    eta = floats[o : o + b]
    o += b
    P0 = floats[o : o + n * d].reshape(n, d)
    o += n * d
    basis = floats[o : o + k * d].reshape(k, d)
    o += k * d
    E = floats[o : o + e * v * k].reshape(e, v * k)
    o += e * v * k
    local = floats[o : o + n * d].reshape(n, d)
    nr = 72 * ints[4]  # (bytes of the rotations, ahead of the rest)
    if poses.shape[0]:
        if poses.shape[1] != ints[4] or work.size < nr:  # (no bounds checks)
            raise ValueError("poses or work buffer of the wrong size")
        R = work[:nr].view(np.float64).reshape((ints[4], 3, 3))
        pose_coordinates(poses, local, body_of_node, X, R)
    m = out.shape[1] - 5 * s - EXTRA_COLUMNS
    c = 5 * s + m
    return _solve_poses(
        X, P0, ext, cable_j, cable_k, node_row, eta, ints[9] == 1, entry_rows,
        kept, kappa, c_min, u_min, f_max, ints[8], weights, pins, basis, E,
        guess, tol, max_iterations, stop_at_failure, chain,
        out[:, 0:s], out[:, s : 2 * s], out[:, 2 * s : 3 * s],
        out[:, 5 * s : 5 * s + m], out[:, 4 * s : 5 * s],
        out[:, c : c + 3], out[:, c + 3], out[:, c + 4], codes[:, s], out[:, c + 5],
        codes[:, 0:s], out[:, 3 * s : 4 * s], out[:, c + 6], full, work[nr:],
    )  # fmt: skip


@_jit
def solve_pose(pose, ext, packed, floats, guess, tol, buf, codes, work):
    """:func:`solve_poses` for one pose, with fewer arguments (a call's cost
    at a few cables is mostly its arguments': ~0.1 us each) and one output
    buffer.

    Parameters
    ----------
    pose : ndarray, shape (bodies, 3|6)
    ext : ndarray, shape (n, d) or (0, 0)
        Extra nodal loads in N, or none.
    packed : ndarray of int64
        ``ints`` of :func:`solve_poses`, then ``entry_rows`` (row by row)
        and ``kept``.
    floats, guess, tol
        As :func:`solve_poses` (``max_iterations`` is :data:`MAX_ITERATIONS`).
    buf : ndarray, shape (5 s + m + 7 + m s + m + 4 s + n d + b d + n d,)
        Out: the pose's row of ``out``, then ``full``, then the node
        coordinates (n, d).
    codes : ndarray of int8, shape (1, s + 1)
    work : ndarray of uint8
        Work space, :func:`work_bytes` (``ints``, ``kept``) bytes.
    """
    s, n, d, b, v = packed[0], packed[1], packed[2], packed[3], packed[5]
    half = d + (1 if d == 2 else 3)
    m = half * b
    o = HEADER + 2 * s + 2 * n + v
    entry_rows = packed[o : o + s * 2 * half].reshape((s, 2 * half))
    kept = packed[o + s * 2 * half : o + s * 2 * half + m]
    width = 5 * s + m + EXTRA_COLUMNS
    size = m * s + m + 4 * s + (n + b) * d
    out = buf[:width].reshape((1, width))
    full = buf[width : width + size]
    X = buf[width + size : width + size + n * d].reshape((1, n, d))
    if ext.size:
        E = ext.reshape((1, n, d))
    else:
        E = ext.reshape((0, n, d))  # (no allocation)
    return solve_poses(
        pose.reshape((1, pose.shape[0], pose.shape[1])), X, E, packed, floats,
        entry_rows, kept, guess, tol, MAX_ITERATIONS, False, True, out, codes,
        full, work,
    )  # fmt: skip
