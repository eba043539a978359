r"""The pose kernel: the one formulation of a pose's problem, its dense QP
solver and its certificate, in one source that runs three ways.

Everything a pose needs is written here once, as plain scalar code over
flat arrays: the node coordinates, cable lengths, per-cable bounds and
weights, loads and pinned reactions, the balance rows :math:`A_b q = p_b`
(as the nonzeros of each column), their scaling, the QP

.. math::

    \min_y \tfrac12 |y|^2 \quad\text{s.t.}\quad \tilde A y = \tilde b,\quad
    \tilde l \le y \le \tilde u

(y = q / d with d = diag(R)^(-1/2), rows of unit infinity norm) and the
certificate of an answer (every row's residual against that row's own
terms, every cable's bounds and stationarity against that cable's own
terms). The same functions run (:mod:`tiso.engine`)

* on Python floats, one pose (lists as arrays): the formulation and the
  certificate of :func:`tiso.solve_inverse_statics` and
  :func:`tiso.build_inverse_statics`, nothing to compile (the QP there is
  DAQP's);
* on numpy "lanes", every value a vector over a batch of poses (the pose
  axis last): the formulation and certificate of a trajectory's poses at
  once;
* compiled by numba (:mod:`tiso._numba`), everything, the QP included,
  pose after pose: a control loop, a long job.

So that one text serves all three, the code follows a few rules: no branch
on a value that depends on the pose (:func:`where` selects instead, and a
loop ends early only when :func:`every` lane is done); accumulators start
as Python floats and never update an array element in place through a
local name; the few operations that differ between a float and a vector
go through the lane primitives (:data:`PRIMITIVES`), which
:mod:`tiso._numba` gives numba's scalar meaning.

The QP is solved on its dual: with :math:`y(z) = \mathrm{clip}(\tilde
A^\top z, \tilde l, \tilde u)` the dual function
:math:`\theta(z) = \tilde b^\top z + \sum_i \min_{l_i \le y_i \le u_i}
(y_i^2/2 - (\tilde A^\top z)_i y_i)` is concave with gradient
:math:`\tilde b - \tilde A y(z)`, and a semismooth Newton method (steps
:math:`(\tilde A_F \tilde A_F^\top + \mu I)\, \Delta z = \tilde b - \tilde
A y(z)` over the free cables F, refined against the unshifted matrix)
drives the gradient to rounding. The first step starts from a guess of the
active bounds (along a trajectory the previous pose's), so that a right
guess costs one factorisation (the first step of the primal-dual
active-set method of Hintermüller, Ito and Kunisch, 2002); after that an
Armijo line search on :math:`\theta` (the full step first) makes the
method converge from anywhere: taken in full, the steps of that method
can run away where few cables are free. A cable at a bound is exactly
at it (y is z's projection), and the bound
multipliers have the right sign by construction. A dual iterate z with
:math:`\tilde b^\top z` above the bounds' support of :math:`\tilde A^\top
z` proves the QP infeasible (a Farkas certificate), which most infeasible
poses give in the first steps; where the residual stops halving, a Newton
step :math:`dz` can give one too, to rounding (:func:`farkas`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

# ----------------------------------------------------------------- constants
#: Status of a pose (the ``STATUS`` entry of its output).
OK, UNSOLVED, INFEASIBLE, BAD_LENGTH, BOUNDS_CONFLICT, BAD_REACTIONS, NOT_FINITE = (
    range(7)
)
#: Newton steps taken in full (the first, from the guess) before the line
#: search starts.
FULL_STEPS = 1
#: Newton steps without halving the residual after which an answer within
#: the tolerance is taken as converged (the conditioning's floor; the
#: certificate judges it).
STALL = 3
#: Newton steps allowed per pose before it is left to the other backends.
MAX_STEPS = 40
#: Shift of the normal matrix, relative to the mean of its diagonal.
SHIFT = 1e-12
#: A cable within this much of a bound (relative to its own terms) is at
#: the bound, and no certified answer crosses a bound by more: an answer is
#: at its bounds to rounding, not within a tolerance of them.
ROUNDING = 1e-12
#: Refinement steps of every shifted solve against the unshifted matrix.
REFINE = 1
#: A dual iterate proves a pose infeasible (:func:`farkas`) by this share
#: of its terms at least; a Newton step (its A^T dz to ROUNDING), by
#: STEP_PROOF.
ITERATE_PROOF = 1e-9
STEP_PROOF = 1e-6
INF = math.inf


# ----------------------------------------------------------- lane primitives
def where(c: Any, a: Any, b: Any) -> Any:
    """a where c, else b (c a bool, or a bool vector over lanes)."""
    if c.__class__ is bool:
        return a if c else b
    return np.where(c, a, b)


def maximum(a: Any, b: Any) -> Any:
    """The larger of a and b, NaN if either is NaN."""
    if a.__class__ is float and b.__class__ is float:
        if a != a or b != b:
            return math.nan
        return a if a > b else b
    return np.maximum(a, b)


def minimum(a: Any, b: Any) -> Any:
    """The smaller of a and b, NaN if either is NaN."""
    if a.__class__ is float and b.__class__ is float:
        if a != a or b != b:
            return math.nan
        return a if a < b else b
    return np.minimum(a, b)


def sqrt(x: Any) -> Any:
    """Square root (NaN below zero)."""
    if x.__class__ is float:
        return math.sqrt(x) if x >= 0.0 else math.nan
    return np.sqrt(x)


def isfinite(x: Any) -> Any:
    """Whether x is finite."""
    if x.__class__ is float:
        return math.isfinite(x)
    return np.isfinite(x)


def negate(c: Any) -> Any:
    """Logical not."""
    if c.__class__ is bool:
        return not c
    return np.logical_not(c)


def every(c: Any) -> bool:
    """Whether c holds in every lane."""
    if c.__class__ is bool:
        return c
    return bool(np.all(c))


def some(c: Any) -> bool:
    """Whether c holds in some lane."""
    if c.__class__ is bool:
        return c
    return bool(np.any(c))


def cos(x: Any) -> Any:
    """Cosine."""
    return math.cos(x) if x.__class__ is float else np.cos(x)


def sin(x: Any) -> Any:
    """Sine."""
    return math.sin(x) if x.__class__ is float else np.sin(x)


#: The primitives whose compiled meaning :mod:`tiso._numba` supplies.
PRIMITIVES = (where, maximum, minimum, sqrt, isfinite, negate, every, some, cos, sin)


# ------------------------------------------------------------------ layouts
# The robot's integers (rows of SI) and floats (rows of SF); a row is one
# vector, padded where rows differ in length.
(SIZES, CABLE_J, CABLE_K, NODE_ROW, BODY_OF_NODE, PINS, ENTRY_ROWS, QP_ROWS, KEPT,
 QP_ENTRIES, QP_START, QP_PACKED) = range(12)  # fmt: skip
LOCAL, LOADS0, ETA, BASIS, EQUAL, KAPPA, C_MIN, U_MIN, F_MAX, WEIGHTS = range(10)
# positions in the SIZES row (m rows and ne entries per column: the
# balance rows' (d + 1|3) b and 2 (d + 1|3), or a given problem's)
S_, N_, D_, B_, NB_, V_, NK_, NEQ_, MODE_, POINTS_, M_, NE_, MQ_ = range(13)
#: Weight modes: the energy's l^2 / kappa, all ones, or the WEIGHTS row.
ENERGY, TWO_NORM, GIVEN = range(3)

# work rows: per cable (WS), per column entry (WE), per equilibrium row
# (WM), per node coordinate (WN), per normal-matrix entry (WMM), for the
# reactions (WR) and per cable, boolean (WB)
(ELL, LO, UP, SRC, WGT, DCOL, LOS, UPS, Y, G, H, NU, YT, VEC0, VEC1, VEC2) = range(16)
WS_ROWS = 16
VALS, SV, SVQ = range(3)
WE_ROWS = 3
PB, RHO, ZERO, BS, Z, DZ, RES, TMP, OWN, ZT, BQ, ZQ = range(12)
WM_ROWS = 12
XN, PN, PTS = range(3)
WN_ROWS = 3
NMAT, LMAT = range(2)
WMM_ROWS = 2
GR, MR, LR, RHSR, RHOR, AR, BR = range(7)
WR_ROWS = 7
FREE, AT_LO, AT_UP = range(3)
WB_ROWS = 3

# a pose's output row: vectors, then scalars
(OUT_Q, OUT_F, OUT_U, OUT_ELL, OUT_NU, OUT_CODES, OUT_LAM) = range(7)
(EQ_RES, BOUND_VIOL, STATIONARITY, RESIDUAL, RELATIVE, STATUS, STEPS, UNIQUE) = range(8)
OUT_SCALARS = 8


def sizes(SI: Any) -> tuple[int, ...]:
    """(s, n, d, b, m, ne, nb, v, nk, neq) from the SIZES row."""
    row = SI[SIZES]
    return (
        int(row[S_]), int(row[N_]), int(row[D_]), int(row[B_]), int(row[M_]),
        int(row[NE_]), int(row[NB_]), int(row[V_]), int(row[NK_]), int(row[NEQ_]),
    )  # fmt: skip


def output_width(s: int, m: int) -> int:
    """Entries of one pose's output row."""
    return 6 * s + m + OUT_SCALARS


def reaction_sizes(d: int, v: int, nk: int, neq: int) -> tuple[int, int, int]:
    """(rows, unknowns, normal-matrix size) of the reaction system."""
    rows = d + (1 if d == 2 else 3) + neq
    return rows, v * nk, rows


def work_sizes(SI: Any, dense: bool = True) -> tuple[int, ...]:
    """Row lengths of WS, WE, WM, WN, WMM, WR, WB for this robot (WMM, the
    normal matrix of the dense QP, only where `dense`)."""
    s, n, d, b, m, ne, _, v, nk, neq = sizes(SI)
    kr, u, ku = reaction_sizes(d, v, nk, neq)
    mr = max(kr * u, ku * ku, kr, u, 1) if v else 1
    return (s, s * ne, max(m, 1), n * d, max(m * m, 1) if dense else 1, mr, s)


# ----------------------------------------------------------- small algebra
def cholesky(M: Any, L: Any, k: int, shift: Any) -> Any:
    """Lower factor of M[:k, :k] + shift I (flat, row-major) into L; whether
    every pivot was positive (L is finite either way). (Below a pivot two
    rows at a time: their sums are independent, each in its own order, so
    the processor overlaps them; the bits are those of one row at a time.)"""
    ok = True
    for j in range(k):
        jk = j * k
        acc = M[jk + j] + shift
        for c in range(j):
            acc = acc - L[jk + c] * L[jk + c]
        ok = ok & (acc > 0.0)
        piv = sqrt(where(acc > 0.0, acc, 1.0))
        L[jk + j] = piv
        for i in range(j + 1, k - 1, 2):
            ik, ik1 = i * k, (i + 1) * k
            a0, a1 = M[ik + j], M[ik1 + j]
            for c in range(j):
                lc = L[jk + c]
                a0 = a0 - L[ik + c] * lc
                a1 = a1 - L[ik1 + c] * lc
            L[ik + j] = a0 / piv
            L[ik1 + j] = a1 / piv
        if (k - j) % 2 == 0:  # (the last row, left over)
            ik = (k - 1) * k
            acc = M[ik + j]
            for c in range(j):
                acc = acc - L[ik + c] * L[jk + c]
            L[ik + j] = acc / piv
    return ok


def cholesky_solve(L: Any, k: int, r: Any, x: Any) -> None:
    """x = (L L^T)^-1 r (x may be r); forward two rows at a time (as in
    :func:`cholesky`: the bits of one at a time)."""
    for i in range(0, k - 1, 2):
        ik, ik1 = i * k, (i + 1) * k
        a0, a1 = r[i], r[i + 1]
        for c in range(i):
            xc = x[c]
            a0 = a0 - L[ik + c] * xc
            a1 = a1 - L[ik1 + c] * xc
        x[i] = a0 / L[ik + i]
        x[i + 1] = (a1 - L[ik1 + i] * x[i]) / L[ik1 + i + 1]
    if k % 2 == 1:
        ik = (k - 1) * k
        acc = r[k - 1]
        for c in range(k - 1):
            acc = acc - L[ik + c] * x[c]
        x[k - 1] = acc / L[ik + k - 1]
    for i in range(k - 1, -1, -1):
        acc = x[i]
        for c in range(i + 1, k):
            acc = acc - L[c * k + i] * x[c]
        x[i] = acc / L[i * k + i]


def refined_solve(M: Any, L: Any, k: int, r: Any, x: Any, t: Any, steps: int) -> None:
    """x = M^-1 r with L the factor of M + shift I, refined against M (its
    lower triangle): each step shrinks the error on M's range by shift /
    eigenvalue, while a part along M's null space stays rounding / shift."""
    cholesky_solve(L, k, r, x)
    for _ in range(steps):
        for i in range(k):
            ik = i * k
            acc = r[i]
            for c in range(i + 1):
                acc = acc - M[ik + c] * x[c]
            for c in range(i + 1, k):
                acc = acc - M[c * k + i] * x[c]
            t[i] = acc
        cholesky_solve(L, k, t, t)
        for i in range(k):
            x[i] = x[i] + t[i]


# -------------------------------------------------------------- coordinates
def node_coordinates(SI: Any, SF: Any, pose: Any, X: Any) -> None:
    """Node coordinates X (n d, flat) of pose vectors (nb p, flat): 2D poses
    (x, y, gamma), 3D (x, y, z, phi_x, phi_y, phi_z) with R = Rz Ry Rx, and
    x = R a + t for a node's local coordinates a."""
    s, n, d = sizes(SI)[:3]
    p = 3 if d == 2 else 6
    body, local = SI[BODY_OF_NODE], SF[LOCAL]
    # (a body's nodes are contiguous: its rotation is made once)
    last = -1
    r = rotation_zyx(pose[0] * 0.0, pose[0] * 0.0, pose[0] * 0.0)
    cg, sg = r[0], r[3]
    for i in range(n):
        k = int(body[i])
        o = k * p
        if d == 2:
            if k != last:
                cg, sg = cos(pose[o + 2]), sin(pose[o + 2])
                last = k
            ax, ay = local[2 * i], local[2 * i + 1]
            X[2 * i] = cg * ax - sg * ay + pose[o]
            X[2 * i + 1] = sg * ax + cg * ay + pose[o + 1]
        else:
            if k != last:
                r = rotation_zyx(pose[o + 3], pose[o + 4], pose[o + 5])
                last = k
            a0, a1, a2 = local[3 * i], local[3 * i + 1], local[3 * i + 2]
            X[3 * i] = r[0] * a0 + r[1] * a1 + r[2] * a2 + pose[o]
            X[3 * i + 1] = r[3] * a0 + r[4] * a1 + r[5] * a2 + pose[o + 1]
            X[3 * i + 2] = r[6] * a0 + r[7] * a1 + r[8] * a2 + pose[o + 2]


def rotation_zyx(fx: Any, fy: Any, fz: Any) -> tuple[Any, ...]:
    """The nine entries (row by row) of R = Rz(fz) Ry(fy) Rx(fx)."""
    cx, sx = cos(fx), sin(fx)
    cy, sy = cos(fy), sin(fy)
    cz, sz = cos(fz), sin(fz)
    return (
        cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx,
        sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx,
        -sy, cy * sx, cy * cx,
    )  # fmt: skip


def cross(ax: Any, ay: Any, az: Any, bx: Any, by: Any, bz: Any, c: int) -> Any:
    """Component c of a x b."""
    if c == 0:
        return ay * bz - az * by
    if c == 1:
        return az * bx - ax * bz
    return ax * by - ay * bx


def moment(d: int, ax: Any, ay: Any, az: Any, fx: Any, fy: Any, fz: Any, c: int) -> Any:
    """Component c of the moment a x f (2D: the one z component; az, fz unused)."""
    if d == 2:
        return ax * fy - ay * fx
    return cross(ax, ay, az, fx, fy, fz, c)


# -------------------------------------------------------------- formulation
def formulate(
    SI: Any, SF: Any, X: Any, ext: Any, WS: Any, WE: Any, WM: Any, WN: Any, WR: Any
) -> tuple[Any, Any]:
    """A pose's problem from its node coordinates X (n d, flat) and extra
    nodal forces `ext` (n d, flat; empty for none): lengths, bounds and
    weights (WS), loads and moment points (WN), the balance rows' column
    entries (WE[VALS], in the rows SI[ENTRY_ROWS]) and p_b (WM[PB]).

    Returns (status, unique): OK, BAD_LENGTH (a cable of zero length),
    BOUNDS_CONFLICT (an upper bound below the lower one), BAD_REACTIONS (the
    pinned nodes cannot balance the loads) or NOT_FINITE; and whether the
    pinned reactions are unique (1.0), not (0.0), or there are none (-1.0).
    """
    s, n, d, b, m, ne, nb, v, nk, neq = sizes(SI)
    nm = 1 if d == 2 else 3
    half = d + nm
    cj, ck = SI[CABLE_J], SI[CABLE_K]
    ell, lo, up, src, wgt = WS[ELL], WS[LO], WS[UP], WS[SRC], WS[WGT]
    kappa, cmin, umin, fmax = SF[KAPPA], SF[C_MIN], SF[U_MIN], SF[F_MAX]
    given = SF[WEIGHTS]
    mode = int(SI[SIZES][MODE_])
    # -- lengths; a zero length (relative to its own ends' coordinates, to
    # which the subtraction rounds) is unusable
    bad_length = False
    vec0, vec1, vec2 = WS[VEC0], WS[VEC1], WS[VEC2]
    for i in range(s):
        j, k = int(cj[i]), int(ck[i])
        dx = X[j * d] - X[k * d]
        dy = X[j * d + 1] - X[k * d + 1]
        dz = X[j * d + 2] - X[k * d + 2] if d == 3 else 0.0 * dx
        vec0[i], vec1[i] = dx, dy
        if d == 3:
            vec2[i] = dz
        ell[i] = sqrt(dx * dx + dy * dy + dz * dz)
        ends = maximum(
            maximum(abs(X[j * d]), abs(X[k * d])),
            maximum(abs(X[j * d + 1]), abs(X[k * d + 1])),
        )
        if d == 3:
            ends = maximum(ends, maximum(abs(X[j * d + 2]), abs(X[k * d + 2])))
        bad_length = bad_length | (ell[i] <= 1e-12 * maximum(ends, 1e-300))
    # -- bounds and weights
    conflict = False
    for i in range(s):
        li = where(ell[i] > 0.0, ell[i], 1.0)  # (a zero length: BAD_LENGTH)
        lo[i], up[i], src[i] = cable_bounds(li, kappa[i], cmin[i], umin[i], fmax[i])
        wgt[i] = cable_weight(li, kappa[i], mode, given[i])
        conflict = conflict | (up[i] < lo[i])
    # -- loads: gravity and the robot's loads, extra forces, pinned reactions
    P = WN[PN]
    P0 = SF[LOADS0]
    for e in range(n * d):
        P[e] = P0[e]
    if len(ext):
        for e in range(n * d):
            P[e] = P[e] + ext[e]
    reactions_ok, unique = True, -1.0
    if v:
        reactions_ok, unique = pinned_reactions(SI, SF, X, P, WR)
    # -- moment points: each balanced body's mean node, or the origin
    pts = WN[PTS]
    nrow = SI[NODE_ROW]
    for e in range(b * d):
        pts[e] = 0.0
    if int(SI[SIZES][POINTS_]):
        eta = SF[ETA]
        for i in range(n):
            k = int(nrow[i])
            if k >= 0:
                for a in range(d):
                    pts[k * d + a] = pts[k * d + a] + X[i * d + a] / eta[k]
    # -- p_b: forces along each axis, then moments, body by body
    pb = WM[PB]
    for r in range(m):
        pb[r] = 0.0
    for i in range(n):
        k = int(nrow[i])
        if k < 0:
            continue
        ax = X[i * d] - pts[k * d]
        ay = X[i * d + 1] - pts[k * d + 1]
        az = X[i * d + 2] - pts[k * d + 2] if d == 3 else 0.0
        fx, fy = P[i * d], P[i * d + 1]
        fz = P[i * d + 2] if d == 3 else 0.0
        for a in range(d):
            pb[a * b + k] = pb[a * b + k] + P[i * d + a]
        for c in range(nm):
            r = d * b + c * b + k
            pb[r] = pb[r] + moment(d, ax, ay, az, fx, fy, fz, c)
    # -- the balance rows' column entries: +delta on node j, -delta on node k
    vals = WE[VALS]
    for i in range(s):
        for end in range(2):
            node = int(cj[i]) if end == 0 else int(ck[i])
            k = int(nrow[node])
            o = (i * 2 + end) * half
            if k < 0:
                for e in range(half):
                    vals[o + e] = 0.0
                continue
            sign = 1.0 if end == 0 else -1.0
            fx = sign * vec0[i]
            fy = sign * vec1[i]
            fz = sign * vec2[i] if d == 3 else 0.0
            ax = X[node * d] - pts[k * d]
            ay = X[node * d + 1] - pts[k * d + 1]
            az = X[node * d + 2] - pts[k * d + 2] if d == 3 else 0.0
            vals[o] = fx
            vals[o + 1] = fy
            if d == 3:
                vals[o + 2] = fz
            for c in range(nm):
                vals[o + d + c] = moment(d, ax, ay, az, fx, fy, fz, c)
    # -- overflow (huge coordinates, loads or stiffnesses) is never an answer
    finite = True
    for r in range(m):
        finite = finite & isfinite(pb[r])
    for i in range(s):
        finite = finite & isfinite(wgt[i]) & (wgt[i] > 0.0) & isfinite(lo[i])
    for e in range(s * ne):
        finite = finite & isfinite(vals[e])
    status = where(
        bad_length,
        BAD_LENGTH,
        where(
            negate(reactions_ok),
            BAD_REACTIONS,
            where(negate(finite), NOT_FINITE, where(conflict, BOUNDS_CONFLICT, OK)),
        ),
    )
    return status, unique


def cable_bounds(
    ell: Any, kappa: Any, c: Any, u_min: Any, f_max: Any
) -> tuple[Any, Any, Any]:
    r"""A cable's bounds on its force density q (N/m): (lower, upper, source
    of the upper: 0 none, 1 the minimum rest length, 2 the tension limit),

    .. math:: c \le q \le \min(\kappa (\ell - u_{min}) / \ell,\ F_{max} / \ell),

    u_min NaN for none, F_max inf for none. (Every per-cable bound is
    written here: a new one is one more term of the minimum.)"""
    up_u = where(u_min == u_min, kappa * (ell - u_min) / ell, INF)
    up_f = f_max / ell
    up = minimum(up_u, up_f)
    return c, up, where(up < INF, where(up_u <= up_f, 1.0, 2.0), 0.0)


def cable_weight(ell: Any, kappa: Any, mode: int, given: Any) -> Any:
    """A cable's weight in the objective 1/2 sum_i w_i q_i^2: the energy's
    l^2 / kappa, 1 (the 2-norm), or the given weight."""
    if mode == ENERGY:
        return ell * ell / kappa
    if mode == TWO_NORM:
        return 1.0 + 0.0 * ell
    return given + 0.0 * ell


def pinned_reactions(SI: Any, SF: Any, X: Any, P: Any, WR: Any) -> tuple[Any, Any]:
    r"""Add the minimum-norm reactions at the pinned nodes to the loads P.

    The reaction at pin p is :math:`\sum_c \rho_{p c}` basis_c (the basis
    the vertical only for frictionless pins, else the axes); the rows say
    that reactions and loads have zero total force and moment (about the
    pins' centre) and that the equal_reactions groups are equal. With G
    the system's matrix, the minimum-norm least-squares solution is the
    limit of :math:`(G^\top G + \mu I)^{-1} G^\top r = G^\top (G G^\top +
    \mu I)^{-1} r`, solved on the smaller side and refined.

    Returns (whether they balance the loads, 1.0 if unique else 0.0).
    """
    s, n, d, b, m, ne, nb, v, nk, neq = sizes(SI)
    nm = 1 if d == 2 else 3
    kr, u, ku = reaction_sizes(d, v, nk, neq)
    pins, basis, E = SI[PINS], SF[BASIS], SF[EQUAL]
    G, M, L, rhs, rho, wa, wb = (
        WR[GR],
        WR[MR],
        WR[LR],
        WR[RHSR],
        WR[RHOR],
        WR[AR],
        WR[BR],
    )
    # the pins' centre
    cx, cy, cz = 0.0, 0.0, 0.0
    for q in range(v):
        i = int(pins[q])
        cx = cx + X[i * d] / v
        cy = cy + X[i * d + 1] / v
        if d == 3:
            cz = cz + X[i * d + 2] / v
    # G (kr x u, row-major): forces, moments, equal_reactions rows
    for q in range(v):
        i = int(pins[q])
        ax, ay = X[i * d] - cx, X[i * d + 1] - cy
        az = X[i * d + 2] - cz if d == 3 else 0.0
        for c in range(nk):
            col = q * nk + c
            bx, by = basis[c * d], basis[c * d + 1]
            bz = basis[c * d + 2] if d == 3 else 0.0
            for a in range(d):
                G[a * u + col] = basis[c * d + a]
            for a in range(nm):
                G[(d + a) * u + col] = moment(d, ax, ay, az, bx, by, bz, a)
            for e in range(neq):
                G[(d + nm + e) * u + col] = E[e * u + col]
    # rhs: minus the loads' total force and moment about the centre
    for r in range(kr):
        rhs[r] = 0.0
    for i in range(n):
        ax, ay = X[i * d] - cx, X[i * d + 1] - cy
        az = X[i * d + 2] - cz if d == 3 else 0.0
        fx, fy = P[i * d], P[i * d + 1]
        fz = P[i * d + 2] if d == 3 else 0.0
        for a in range(d):
            rhs[a] = rhs[a] - P[i * d + a]
        for a in range(nm):
            rhs[d + a] = rhs[d + a] - moment(d, ax, ay, az, fx, fy, fz, a)
    # the minimum-norm least-squares solution is rho = G^T w with (G G^T +
    # mu I) w = rhs in the limit: errors of w along the null space of G^T
    # (dependent rows, inconsistent loads) do not reach rho
    for p in range(kr):
        for q in range(p + 1):
            acc = 0.0
            for c in range(u):
                acc = acc + G[p * u + c] * G[q * u + c]
            M[p * kr + q] = acc
            M[q * kr + p] = acc
        wa[p] = rhs[p]
    top = 0.0
    for p in range(kr):
        top = maximum(top, M[p * kr + p])
    top = maximum(top, 1e-300)
    cholesky(M, L, kr, 1e-13 * top)
    # rank: the pivots (of the Schur complements) above 1e-10 of the largest
    # diagonal entry; unique where it is the number of unknowns
    rank = 0.0
    for p in range(kr):
        rank = rank + where(L[p * kr + p] * L[p * kr + p] > 1e-10 * top, 1.0, 0.0)
    refined_solve(M, L, kr, wa, wb, rho, 3)
    for c in range(u):
        acc = 0.0
        for r in range(kr):
            acc = acc + G[r * u + c] * wb[r]
        rho[c] = acc
    # do they balance the loads?
    worst, size = 0.0, 0.0
    for r in range(kr):
        acc = 0.0 - rhs[r]
        mag = abs(rhs[r])
        for c in range(u):
            acc = acc + G[r * u + c] * rho[c]
            mag = maximum(mag, abs(G[r * u + c]) * abs(rho[c]))
        worst = maximum(worst, abs(acc))
        size = maximum(size, mag)
    balanced = worst <= 1e-9 * maximum(size, 1e-300)
    for q in range(v):
        i = int(pins[q])
        for c in range(nk):
            for a in range(d):
                P[i * d + a] = P[i * d + a] + rho[q * nk + c] * basis[c * d + a]
    unique = where(rank >= u - 0.5, 1.0, 0.0)
    return balanced, unique


def scale(SI: Any, WS: Any, WE: Any, WM: Any) -> Any:
    """The scaled problem: columns by d = w^(-1/2) (unit weights), rows to
    unit infinity norm (WM[RHO]); rows whose entries are all rounding noise
    next to the largest (WM[ZERO] = 1, e.g. a point body's moments) are
    zeroed and measured against the largest row. Fills WE[SV], WM[BS],
    WS[DCOL], WS[LOS], WS[UPS]; returns whether all of it is finite."""
    s, n, d, b, m, ne = sizes(SI)[:6]
    rows = SI[ENTRY_ROWS]
    vals, sv = WE[VALS], WE[SV]
    dcol, rho, zero, bs, pb = WS[DCOL], WM[RHO], WM[ZERO], WM[BS], WM[PB]
    wgt, lo, up, los, ups = WS[WGT], WS[LO], WS[UP], WS[LOS], WS[UPS]
    for r in range(m):
        rho[r] = 0.0  # (the row norms first)
    for i in range(s):
        dcol[i] = 1.0 / sqrt(maximum(wgt[i], 1e-300))
        for e in range(i * ne, i * ne + ne):
            r = int(rows[e])
            if r >= 0:
                rho[r] = maximum(rho[r], abs(vals[e] * dcol[i]))
    top = 0.0
    for r in range(m):
        top = maximum(top, rho[r])
    finite = isfinite(top)
    top = maximum(top, 1e-300)
    for r in range(m):
        zero[r] = where(rho[r] <= 1e-12 * top, 1.0, 0.0)
        rho[r] = where(zero[r] > 0.5, 1.0 / top, 1.0 / maximum(rho[r], 1e-300))
        bs[r] = rho[r] * pb[r]
        finite = finite & isfinite(bs[r])
    for i in range(s):
        for e in range(i * ne, i * ne + ne):
            r = int(rows[e])
            if r >= 0:
                sv[e] = where(zero[r] > 0.5, 0.0, vals[e] * dcol[i] * rho[r])
            else:
                sv[e] = 0.0
            finite = finite & isfinite(sv[e])
        los[i] = lo[i] / dcol[i]
        ups[i] = up[i] / dcol[i]
        finite = finite & isfinite(los[i]) & (ups[i] == ups[i])
    return finite


# ------------------------------------------------------------------- the QP
# The QP works on the rows SI[KEPT] (numbered 0 .. mq - 1 in SI[QP_ROWS]):
# every row but those known to be dependent before any pose is seen (a
# point body's moments; one body's rows where the pinned reactions balance
# the whole robot). The certificate checks every row.
def transpose_times(SI: Any, svq: Any, z: Any, g: Any) -> None:
    """g = A^T z on the kept rows (A's packed entries: see normal_matrix)."""
    s = sizes(SI)[0]
    qrow, start = SI[QP_PACKED], SI[QP_START]
    for i in range(s):
        acc = 0.0
        for x in range(int(start[i]), int(start[i + 1])):
            acc = acc + svq[x] * z[int(qrow[x])]
        g[i] = acc


def normal_matrix(SI: Any, k: int, svq: Any, free: Any, N: Any) -> None:
    """The lower triangle of N = A_F A_F^T (flat, k x k) on the kept rows;
    a column bound in every lane is skipped. Column i's entries in kept
    rows are svq[x], in rows SI[QP_PACKED][x], for x from SI[QP_START][i]
    to SI[QP_START][i + 1] (by row)."""
    s = sizes(SI)[0]
    qrow, start = SI[QP_PACKED], SI[QP_START]
    for p in range(k):
        for q in range(p + 1):
            N[p * k + q] = 0.0
    for i in range(s):
        fi = free[i]
        if not some(fi):
            continue
        f = where(fi, 1.0, 0.0)
        a, z = int(start[i]), int(start[i + 1])
        for x in range(a, z):
            pk = int(qrow[x]) * k
            vp = svq[x] * f
            for x2 in range(a, x + 1):
                c = pk + int(qrow[x2])
                N[c] = N[c] + vp * svq[x2]


def dual_value(
    k: int, s: int, b: Any, z: Any, dz: Any, step: Any, g: Any, h: Any, lo: Any,
    up: Any,
) -> Any:  # fmt: skip
    """theta(z + step dz) (g = A^T z, h = A^T dz, k rows)."""
    val = 0.0
    for r in range(k):
        val = val + b[r] * (z[r] + step * dz[r])
    for i in range(s):
        gi = g[i] + step * h[i]
        yi = minimum(maximum(gi, lo[i]), up[i])
        val = val + (0.5 * yi - gi) * yi
    return val


def solve_qp(
    SI: Any, WS: Any, WE: Any, WM: Any, WMM: Any, WB: Any, guess: Any, tol: float,
    max_steps: int, live: Any, resume: bool,
) -> tuple[Any, Any]:  # fmt: skip
    """The scaled QP of WE[SV], WM[BS], WS[LOS], WS[UPS] by the semismooth
    Newton method of the module docstring, from the active bounds `guess`
    (-1 lower, +1 upper, 0 free per cable), or with `resume` from the dual
    iterate already in WM[Z]. Leaves y in WS[Y] and the dual z of the kept
    rows in WM[Z]. `live` says which lanes to solve.

    Returns (status, steps): OK (converged to rounding), INFEASIBLE (a
    Farkas certificate proves the QP empty: a dual iterate, or a step to
    the rounding of its terms) or UNSOLVED (not within `max_steps`).
    """
    s = sizes(SI)[0]
    k = int(SI[SIZES][MQ_])
    kept, ent, qrow, start = SI[KEPT], SI[QP_ENTRIES], SI[QP_PACKED], SI[QP_START]
    sv, svq, lo, up = WE[SV], WE[SVQ], WS[LOS], WS[UPS]
    y, g, bq, z, dz, res = WS[Y], WS[G], WM[BQ], WM[Z], WM[DZ], WM[RES]
    own, zero, tmp, zq = WM[OWN], WM[ZERO], WM[TMP], WM[ZQ]
    N, L, free = WMM[NMAT], WMM[LMAT], WB[FREE]
    bs = WM[BS]
    for q in range(k):
        bq[q] = bs[int(kept[q])]
        zq[q] = zero[int(kept[q])]
    # the columns' entries in kept rows, packed (see normal_matrix), and
    # the shift's scale: the mean diagonal of A A^T
    base = 0.0
    for x in range(int(start[s])):
        svq[x] = sv[int(ent[x])]
        base = base + svq[x] * svq[x]
    shift = SHIFT * maximum(base / max(k, 1), 1e-300)
    if not resume:
        for q in range(k):
            z[q] = 0.0
    done = negate(live)
    status = where(live, UNSOLVED, OK)
    steps = where(live, 0.0, 0.0)
    best = where(live, INF, INF)  # (the lowest residual so far, and the steps
    since = where(live, 0.0, 0.0)  # since it last halved)
    first = 1 if resume else 0
    for it in range(first, max_steps + 1):
        if it == 0:  # the guess's bounds fixed, the rest free (z = 0)
            for i in range(s):
                at_lo = (guess[i] < 0) & isfinite(lo[i])
                at_up = (guess[i] > 0) & isfinite(up[i]) & negate(at_lo)
                y[i] = where(at_lo, lo[i], where(at_up, up[i], 0.0))
                free[i] = negate(at_lo | at_up)
                g[i] = 0.0
        else:
            transpose_times(SI, svq, z, g)
            for i in range(s):
                y[i] = minimum(maximum(g[i], lo[i]), up[i])
                free[i] = (lo[i] < g[i]) & (g[i] < up[i])
        # the gradient b - A y, each row against its own terms
        for q in range(k):
            res[q] = bq[q]
            own[q] = abs(bq[q])
        for i in range(s):
            yi = y[i]
            for x in range(int(start[i]), int(start[i + 1])):
                q = int(qrow[x])
                res[q] = res[q] - svq[x] * yi
                own[q] = own[q] + abs(svq[x] * yi)
        rel = relative_rows(k, res, own, zq)
        if it > 0:
            proof = farkas(SI, k, s, svq, bq, z, g, lo, up, tol, 0.0, ITERATE_PROOF)
            stuck = negate(done | proof) & (since >= 1.0)
            if some(stuck):
                # the dual grows without its residual falling: the last step
                # dz can prove it where z cannot (the cables that stay free
                # keep A^T z > 0 where their upper bound is infinite, while
                # z grows along a direction with a^T dz zero to rounding);
                # only for those lanes
                transpose_times(SI, svq, dz, WS[NU])
                proof = proof | (
                    stuck
                    & farkas(
                        SI, k, s, svq, bq, dz, WS[NU], lo, up, tol, ROUNDING,
                        STEP_PROOF,
                    )
                )  # fmt: skip
            since = where(rel <= 0.5 * best, 0.0, since + 1.0)
            best = minimum(best, rel)
            # to rounding; or, where the conditioning stops it short of that
            # (no halving in STALL steps), within tol: the certificate judges
            # the answer (stiff and soft cables mixed stall near 1e-10)
            converged = (rel <= 1e-13) | ((rel <= tol) & (since >= STALL))
            finished = negate(done) & (converged | proof)
            status = where(finished, where(converged, OK, INFEASIBLE), status)
            steps = where(finished, 1.0 * it, steps)
            done = done | finished | negate(isfinite(rel))
            if every(done) or it == max_steps:
                break
        # the Newton step (A_F A_F^T + mu I) dz = b - A y
        normal_matrix(SI, k, svq, free, N)
        ok = cholesky(N, L, k, shift)
        for _ in range(3):
            if every(ok):
                break
            ok = cholesky(N, L, k, where(ok, shift, 1e6 * shift))
        refined_solve(N, L, k, res, dz, tmp, REFINE)
        if it < FULL_STEPS:
            step = 1.0
        else:
            step = line_search(SI, k, svq, WS, WM, done)
        for q in range(k):
            z[q] = where(done, z[q], z[q] + step * dz[q])
    status = where(done, status, UNSOLVED)
    return status, where(done, steps, 1.0 * max_steps)


def line_search(SI: Any, k: int, svq: Any, WS: Any, WM: Any, done: Any) -> Any:
    """An Armijo step along WM[DZ] on the dual function (1 where done)."""
    s = sizes(SI)[0]
    z, dz, bq, res = WM[Z], WM[DZ], WM[BQ], WM[RES]
    g, h, lo, up = WS[G], WS[H], WS[LOS], WS[UPS]
    transpose_times(SI, svq, dz, h)
    slope = 0.0
    for q in range(k):
        slope = slope + res[q] * dz[q]
    theta0 = dual_value(k, s, bq, z, dz, 0.0, g, h, lo, up)
    step = 1.0
    accepted = done
    for _ in range(40):
        theta = dual_value(k, s, bq, z, dz, step, g, h, lo, up)
        accepted = accepted | (theta >= theta0 + 1e-4 * step * slope)
        if every(accepted):
            break
        step = where(accepted, step, 0.5 * step)
    return step


def relative_rows(k: int, res: Any, own: Any, zero: Any) -> Any:
    """The largest |res_r| over row r's own terms (`own`), rows of rounding
    noise (zero) measured against the largest row's terms."""
    top = 0.0
    for r in range(k):
        top = maximum(top, own[r])
    worst = 0.0
    for r in range(k):
        size = where(zero[r] > 0.5, top, own[r])
        worst = maximum(worst, abs(res[r]) / maximum(size, 1e-300))
    return worst


def farkas(
    SI: Any, k: int, s: int, svq: Any, b: Any, z: Any, g: Any, lo: Any, up: Any,
    tol: float, band: float, margin: float,
) -> Any:  # fmt: skip
    """Whether z proves {y : A y = b, lo <= y <= up} empty (g = A^T z, k
    rows): every such y has b^T z = g^T y <= sum_i max over lo_i <= y_i <=
    up_i of g_i y_i, so b^T z above that bound by `margin` (or `tol`) of
    its terms (beyond rounding: a pose infeasible by less is the
    certificate's to judge) is a proof.

    With `band` > 0 (a Newton step as z: :data:`STEP_PROOF`), a g_i within
    `band` of its own terms (|a_i|^T |z|) counts as zero, as the
    certificate counts a row's residual: a cable of infinite bound would
    otherwise be proven or not by the sign of rounding. A proof to that
    band: the cables so counted could still hold the pose only at (scaled)
    forces whose sum, each weighted by its own terms' share, is over margin
    / band times the proof's size. (A prism of 15 cables whose motors'
    cables were limited and the others not: its iterates z never proved it
    in 40 steps, the steps did in 3-4.)"""
    qrow, start = SI[QP_PACKED], SI[QP_START]
    lhs, size = 0.0, 0.0
    for r in range(k):
        lhs = lhs + b[r] * z[r]
        size = size + abs(b[r] * z[r])
    for i in range(s):
        gi = g[i]
        if band > 0.0:  # (its own terms |a_i|^T |z|, from its own rows)
            own = 0.0
            for x in range(int(start[i]), int(start[i + 1])):
                own = own + abs(svq[x] * z[int(qrow[x])])
            gi = where(abs(gi) <= band * own, 0.0, gi)
        support = where(gi > 0.0, gi * up[i], where(gi < 0.0, gi * lo[i], 0.0))
        lhs = lhs - support
        size = size + abs(support)
    return isfinite(lhs) & (lhs > maximum(tol, margin) * size)


# -------------------------------------------------------------- certificate
def certify(
    SI: Any, sv: Any, bs: Any, zero: Any, lo: Any, up: Any, y: Any, Py: Any,
    lam: Any, tol: float, WS: Any, WM: Any,
) -> tuple[Any, Any, Any, Any]:  # fmt: skip
    """The KKT certificate of (y, lam) for the scaled QP
    min 1/2 y^T P y, A y = b (multipliers lam), lo <= y <= up, with
    P y given (`Py`; y itself for unit weights).

    Every row's residual is measured against that row's own terms, every
    cable's bound violation and stationarity against that cable's own
    terms (its weight term and the rows' forces on it), so that an answer
    is exact for the small cables as well as for the large ones: the
    residual and stationarity to `tol`, the bounds
    to rounding (:data:`ROUNDING`; a cable within it of a bound is at the
    bound, its multiplier must have the bound's sign; any other cable's
    multiplier must vanish). The bound
    multipliers nu = -(P y + A^T lam) (< 0 at a lower, > 0 at an upper
    bound) go to WS[NU].

    Returns (equality residual, bound violation, stationarity, passed).
    """
    s, n, d, b, m, ne = sizes(SI)[:6]
    rows = SI[ENTRY_ROWS]
    res, own, nu = WM[RES], WM[OWN], WS[NU]
    for r in range(m):
        res[r] = bs[r]
        own[r] = abs(bs[r])
    for i in range(s):  # the rows' own terms first: a snap below is held to them
        for e in range(i * ne, i * ne + ne):
            r = int(rows[e])
            if r >= 0:
                own[r] = own[r] + abs(sv[e] * y[i])
    finite = True
    viol, stat = 0.0, 0.0
    for i in range(s):
        acc, mag = 0.0, 0.0
        for e in range(i * ne, i * ne + ne):
            r = int(rows[e])
            if r >= 0:
                acc = acc + sv[e] * lam[r]
                mag = mag + abs(sv[e] * lam[r])
        size_i = maximum(maximum(abs(y[i]), mag), abs(lo[i]))
        size_i = maximum(size_i, where(isfinite(up[i]), abs(up[i]), 0.0))
        gap_lo = y[i] - lo[i]
        gap_up = up[i] - y[i]
        viol = maximum(viol, maximum(-gap_lo, -gap_up) / maximum(size_i, 1e-300))
        near_lo = gap_lo <= ROUNDING * size_i  # at a bound means at it
        near_up = gap_up <= ROUNDING * size_i
        # ... and is put on it where that moves no row by more than tol/10
        # of its terms: an answer at a bound is exactly at it (a backend's
        # answer may be a rounding error off, either side). (size_i holds
        # the multipliers' terms, which on a long chain exceed the cable's
        # own value a millionfold: a snap by it alone unbalanced rows.)
        # (each bound by its own size: a far upper bound must not widen
        # the snap to the lower one)
        # (or where the move is within tol/10 of each of its rows' own
        # terms: a cable near a zero bound, whose own size says nothing)
        rows_lo, rows_up = near_lo, near_up
        for e in range(i * ne, i * ne + ne):
            r = int(rows[e])
            if r >= 0:
                rows_lo = rows_lo & (abs(sv[e] * gap_lo) <= 0.1 * tol * own[r])
                rows_up = rows_up & (abs(sv[e] * gap_up) <= 0.1 * tol * own[r])
        put_lo = near_lo & (
            rows_lo | (abs(gap_lo) <= 0.1 * tol * maximum(abs(y[i]), abs(lo[i])))
        )
        put_up = near_up & (
            rows_up
            | (
                abs(gap_up)
                <= 0.1
                * tol
                * maximum(abs(y[i]), where(isfinite(up[i]), abs(up[i]), 0.0))
            )
        )
        y[i] = where(
            near_lo & near_up, y[i], where(put_lo, lo[i], where(put_up, up[i], y[i]))
        )
        for e in range(i * ne, i * ne + ne):
            r = int(rows[e])
            if r >= 0:
                res[r] = res[r] - sv[e] * y[i]
        nu[i] = -(Py[i] + acc)
        scale_i = maximum(maximum(abs(Py[i]), mag), 1e-300)
        wrong = where(
            near_lo & near_up,
            0.0,
            where(
                near_lo,
                maximum(nu[i], 0.0),
                where(near_up, maximum(-nu[i], 0.0), abs(nu[i])),
            ),
        )
        stat = maximum(stat, wrong / scale_i)
        finite = finite & isfinite(y[i]) & isfinite(nu[i])
    eq = relative_rows(m, res, own, zero)
    viol = maximum(viol, 0.0)
    passed = finite & (eq <= tol) & (viol <= ROUNDING) & (stat <= tol)
    return eq, viol, stat, passed


# ---------------------------------------------------------------- the answer
def write_answer(
    SI: Any, WS: Any, WE: Any, WM: Any, lam: Any, tol: float, out: Any
) -> None:
    """The answer in the caller's units into a pose's output row: q, F, u,
    l, the bound multipliers, the active-bound codes, the equality
    multipliers, and the residual |A_b q - p_b| (absolute and relative to
    the size of the terms)."""
    s, n, d, b, m, ne = sizes(SI)[:6]
    rows = SI[ENTRY_ROWS]
    vals, pb = WE[VALS], WM[PB]
    ell, dcol, y, nu, rho = WS[ELL], WS[DCOL], WS[Y], WS[NU], WM[RHO]
    qmax = 0.0
    for i in range(s):
        q = dcol[i] * y[i]
        out[OUT_Q * s + i] = q
        out[OUT_F * s + i] = q * ell[i]
        out[OUT_ELL * s + i] = ell[i]
        out[OUT_NU * s + i] = nu[i] / dcol[i]
        qmax = maximum(qmax, abs(q))
    for r in range(m):
        out[6 * s + r] = rho[r] * lam[r]
    # the residual in N and N m, against the terms' size
    res, own = WM[RES], WM[OWN]
    for r in range(m):
        res[r] = 0.0 - pb[r]
        own[r] = abs(pb[r])
    size = 0.0
    for r in range(m):
        size = maximum(size, own[r])
    for r in range(m):
        own[r] = 0.0
    for i in range(s):
        q = out[OUT_Q * s + i]
        for e in range(i * ne, i * ne + ne):
            r = int(rows[e])
            if r >= 0:
                res[r] = res[r] + vals[e] * q
                own[r] = own[r] + abs(vals[e] * q)
    worst = 0.0
    for r in range(m):
        worst = maximum(worst, abs(res[r]))
        size = maximum(size, own[r])
    o = 6 * s + m
    out[o + RESIDUAL] = worst
    out[o + RELATIVE] = worst / maximum(size, 1e-300)
    # active bounds, as StaticsSolution.active_bounds labels them: within
    # ten times the tolerance of the bound, relative to the bound itself
    # (a floor at 1e-3 of the largest force density for bounds at zero)
    floor = 1e-3 * maximum(qmax, 1e-300)
    lo, up, src = WS[LO], WS[UP], WS[SRC]
    for i in range(s):
        q = out[OUT_Q * s + i]
        lo_i, up_i = lo[i], up[i]
        at_lo = q - lo_i <= 10.0 * tol * maximum(abs(lo_i), floor)
        at_up = (up_i < INF) & (up_i - q <= 10.0 * tol * maximum(abs(up_i), floor))
        out[OUT_CODES * s + i] = where(at_up, src[i], where(at_lo, -1.0, 0.0))


def rest_lengths(SI: Any, SF: Any, out: Any) -> None:
    """u = l - F / kappa into the output row (NaN without a stiffness)."""
    s = sizes(SI)[0]
    kappa = SF[KAPPA]
    for i in range(s):
        out[OUT_U * s + i] = out[OUT_ELL * s + i] - out[OUT_F * s + i] / kappa[i]


# --------------------------------------------------------------- a pose, whole
def solve_pose(
    SI: Any, SF: Any, X: Any, ext: Any, guess: Any, tol: float, max_steps: int,
    WS: Any, WE: Any, WM: Any, WN: Any, WMM: Any, WR: Any, WB: Any, out: Any,
) -> None:  # fmt: skip
    """Formulate, scale, solve and certify one pose (or a batch of lanes),
    writing its output row `out` (the OUT_* vectors, then the scalars).

    The status is OK only for a certified answer; INFEASIBLE for a Farkas
    proof; UNSOLVED where the Newton method did not converge or its answer
    did not certify (the caller tries the other backends); otherwise the
    formulation's status. Lengths are written for every pose.
    """
    s, m = sizes(SI)[0], sizes(SI)[4]
    o = 6 * s + m
    status, unique = formulate(SI, SF, X, ext, WS, WE, WM, WN, WR)
    ell = WS[ELL]
    for i in range(s):
        out[OUT_ELL * s + i] = ell[i]
    out[o + UNIQUE] = unique
    solve_formulated(SI, SF, status, guess, tol, max_steps, WS, WE, WM, WMM, WB, out)


def solve_formulated(
    SI: Any, SF: Any, status: Any, guess: Any, tol: float, max_steps: int,
    WS: Any, WE: Any, WM: Any, WMM: Any, WB: Any, out: Any,
) -> None:  # fmt: skip
    """:func:`solve_pose` after the formulation: a problem given by its
    column entries WE[VALS], p_b WM[PB], bounds WS[LO], WS[UP], WS[SRC] and
    weights WS[WGT], in the lanes whose `status` is OK."""
    live = prepare(SI, status, WS, WE, WM, out)
    if every(negate(live)):
        return
    qp_status, steps = solve_qp(
        SI, WS, WE, WM, WMM, WB, guess, tol, max_steps, live, False
    )  # fmt: skip
    finish(SI, SF, live, qp_status, steps, tol, WS, WE, WM, out)


def prepare(SI: Any, status: Any, WS: Any, WE: Any, WM: Any, out: Any) -> Any:
    """Scale the formulated problem; the lanes to solve (those whose status
    is OK and whose scaled problem is finite). Writes the status so far."""
    s, m = sizes(SI)[0], sizes(SI)[4]
    o = 6 * s + m
    finite = scale(SI, WS, WE, WM)
    live = (status == OK) & finite
    out[o + STATUS] = where((status == OK) & negate(finite), NOT_FINITE, status)
    out[o + STEPS] = 0.0
    return live


def finish(
    SI: Any, SF: Any, live: Any, qp_status: Any, steps: Any, tol: float,
    WS: Any, WE: Any, WM: Any, out: Any,
) -> None:  # fmt: skip
    """Certify the Newton method's answer (WS[Y], and WM[Z] on the kept
    rows) and write it: see :func:`certify_answer`."""
    m = sizes(SI)[4]
    lam = WM[ZT]  # the multipliers of A y = b: -z on the kept rows, else 0
    z, kept = WM[Z], SI[KEPT]
    for r in range(m):
        lam[r] = 0.0
    for q in range(int(SI[SIZES][MQ_])):
        lam[int(kept[q])] = -z[q]
    certify_answer(SI, SF, live, qp_status, steps, tol, WS[Y], WS, WE, WM, out)


def certify_answer(
    SI: Any, SF: Any, live: Any, qp_status: Any, steps: Any, tol: float, Py: Any,
    WS: Any, WE: Any, WM: Any, out: Any,
) -> None:  # fmt: skip
    """Certify a backend's answer (y in WS[Y], the rows' multipliers in
    WM[ZT], P y in `Py`) and write it: status OK only where certified,
    INFEASIBLE where `qp_status` says proven, UNSOLVED elsewhere."""
    s, m = sizes(SI)[0], sizes(SI)[4]
    o = 6 * s + m
    lam = WM[ZT]
    eq, viol, stat, passed = certify(
        SI, WE[SV], WM[BS], WM[ZERO], WS[LOS], WS[UPS], WS[Y], Py, lam, tol, WS, WM
    )  # fmt: skip
    write_answer(SI, WS, WE, WM, lam, tol, out)
    rest_lengths(SI, SF, out)
    solved = live & (qp_status == OK) & passed
    proven = live & (qp_status == INFEASIBLE)
    before = out[o + STATUS]
    out[o + STATUS] = where(
        solved, OK, where(proven, INFEASIBLE, where(live, UNSOLVED, before))
    )
    out[o + STEPS] = steps
    out[o + EQ_RES] = eq
    out[o + BOUND_VIOL] = viol
    out[o + STATIONARITY] = stat


#: What :func:`solve_poses` does: solve poses; only formulate (and scale)
#: pose 0; only certify and write the answer left in the work space; only
#: the node coordinates of every pose; or only scale a problem put into the
#: work space as formulated (a given StaticsProblem).
SOLVE, FORMULATE, CERTIFY, COORDINATES, PREPARE = range(5)


def solve_poses(
    mode: int, SI: Any, SF: Any, Xs: Any, exts: Any, guess: Any, tol: float,
    max_steps: int, chain: bool, from_poses: bool, dense: bool, F: Any, B: Any,
    outs: Any,
) -> None:  # fmt: skip
    """The compiled route's one entry point: :func:`solve_pose` for poses
    one after another (`mode` SOLVE), or for pose 0 only the formulation
    (FORMULATE) or only the certificate of an answer put into the work
    space by another backend (CERTIFY: y in WS[Y], the rows' multipliers
    in WM[ZT], P y in WS[YT], or y itself where `from_poses`, which then
    means unit weights), or only :func:`prepare` a problem put into the work
    space as :func:`formulate` leaves one (PREPARE: the status so far in
    outs[0]).

    Xs (T, n d) holds node coordinates, or with `from_poses` pose vectors
    (T, nb p); extra forces exts (T, n d) per pose, (1, n d) for all or (1,
    0) for none; output rows outs (T, width). With `chain`, each pose
    starts from the active bounds of the last certified one (`guess` is
    updated in place), else every pose from `guess`. F and B are the work
    space, flat (floats and booleans: :func:`flat_sizes`; `dense` where it
    holds the dense QP's normal matrix). COORDINATES: the node coordinates
    of every pose (pose vectors Xs) into outs (T, n d), no work space."""
    if mode == COORDINATES:
        for t in range(Xs.shape[0]):
            node_coordinates(SI, SF, Xs[t], outs[t])
        return
    WS, WE, WM, WN, WMM, WR, WB = flat_work(SI, F, B, dense)
    s, m = sizes(SI)[0], sizes(SI)[4]
    o = 6 * s + m
    if mode == CERTIFY:
        Py = WS[Y] if from_poses else WS[YT]
        row = outs[0]
        certify_answer(SI, SF, True, OK, row[o + STEPS], tol, Py, WS, WE, WM, row)
        return
    if mode == PREPARE:
        row = outs[0]
        prepare(SI, row[o + STATUS], WS, WE, WM, row)
        return
    first = guess.copy()
    X = WN[XN]
    nd = sizes(SI)[1] * sizes(SI)[2]
    for t in range(Xs.shape[0] if mode == SOLVE else min(Xs.shape[0], 1)):
        if not chain:
            for i in range(s):
                guess[i] = first[i]
        ext = exts[t] if exts.shape[0] > 1 else exts[0]
        row = outs[t]
        if from_poses:
            node_coordinates(SI, SF, Xs[t], X)
        else:
            for e in range(nd):
                X[e] = Xs[t, e]
        if mode == FORMULATE:
            status, unique = formulate(SI, SF, X, ext, WS, WE, WM, WN, WR)
            ell = WS[ELL]
            for i in range(s):
                row[OUT_ELL * s + i] = ell[i]
            row[o + UNIQUE] = unique
            prepare(SI, status, WS, WE, WM, row)
            return
        solve_pose(
            SI, SF, X, ext, guess, tol, max_steps, WS, WE, WM, WN, WMM, WR, WB, row
        )  # fmt: skip
        if row[o + STATUS] == OK:
            for i in range(s):
                c = row[OUT_CODES * s + i]
                guess[i] = -1 if c < 0 else (1 if c > 0 else 0)


def flat_sizes(SI: Any, dense: bool = True) -> tuple[int, int]:
    """Entries of the flat work space (floats, booleans) of :func:`flat_work`."""
    ls, le, lm, ln, lmm, lr, lb = work_sizes(SI, dense)
    floats = WS_ROWS * ls + WE_ROWS * le + WM_ROWS * lm + WN_ROWS * ln
    return floats + WMM_ROWS * lmm + WR_ROWS * lr, WB_ROWS * lb


def flat_buffers(SI: Any, dense: bool = True) -> tuple[Any, Any]:
    """New flat buffers (floats, booleans) of :func:`flat_sizes`, zeroed
    (at least one entry each); called from Python only."""
    nf, nb = flat_sizes(SI, dense)
    return np.zeros(max(nf, 1)), np.zeros(max(nb, 1), dtype=np.bool_)


def flat_work(SI: Any, F: Any, B: Any, dense: bool = True) -> tuple[Any, ...]:
    """The work rows WS, WE, WM, WN, WMM, WR, WB as views of flat buffers."""
    ls, le, lm, ln, lmm, lr, lb = work_sizes(SI, dense)
    o = 0
    WS = F[o : o + WS_ROWS * ls].reshape((WS_ROWS, ls))
    o += WS_ROWS * ls
    WE = F[o : o + WE_ROWS * le].reshape((WE_ROWS, le))
    o += WE_ROWS * le
    WM = F[o : o + WM_ROWS * lm].reshape((WM_ROWS, lm))
    o += WM_ROWS * lm
    WN = F[o : o + WN_ROWS * ln].reshape((WN_ROWS, ln))
    o += WN_ROWS * ln
    WMM = F[o : o + WMM_ROWS * lmm].reshape((WMM_ROWS, lmm))
    o += WMM_ROWS * lmm
    WR = F[o : o + WR_ROWS * lr].reshape((WR_ROWS, lr))
    WB = B[: WB_ROWS * lb].reshape((WB_ROWS, lb))
    return WS, WE, WM, WN, WMM, WR, WB


#: Every function the compiled route compiles (all of this module's but
#: the primitives, which get their scalar meaning there, and the entry
#: point): numba compiles a function it calls only if registered.
FUNCTIONS = tuple(
    f
    for f in list(globals().values())
    if callable(f)
    and getattr(f, "__module__", None) == __name__
    and f.__class__.__name__ == "function"
    and f not in PRIMITIVES
    and f is not solve_poses
)
#: numba's options for :func:`solve_poses` on the compiled route
#: (:mod:`tiso._numba`). They are written here, not there, because numba
#: keys its on-disk cache by this file's contents alone: an option changed
#: in another file would go on loading code compiled without it.
COMPILE_OPTIONS: dict[str, Any] = {"cache": True, "nogil": True, "error_model": "numpy"}
