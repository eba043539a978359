r"""Many poses at once: vectorised assembly and a batched active-set solve.

Along a trajectory the sparsity pattern of every matrix is fixed and the
active bounds change rarely, so all poses are assembled in one vectorised
pass and solved together by a primal-dual active-set method (Hintermüller,
Ito and Kunisch 2002), which for each pose solves the equality-constrained
QP of its current guess of the active bounds and updates the guess from the
primal and dual residuals until it repeats itself:

.. math::

    \min_y \tfrac12 |y|^2 \quad\text{s.t.}\quad \tilde A y = \tilde b,\quad
    y_i = \tilde l_i \ (i \in \mathcal L),\quad y_i = \tilde u_i \
    (i \in \mathcal U),

in the scaled variables y = x / d (d = diag(R)^(-1/2), so the objective is
the identity) with unit-norm rows. Its solution is
:math:`y_F = \tilde A_F^\top \mu` with
:math:`\tilde A_F \tilde A_F^\top \mu = \tilde b - \tilde A y_{\mathcal A}`:
one small dense solve per pose, all poses at once in LAPACK.

Every pose that converges is certified with exactly the conditions of
:func:`tiso._qp.solve_qp` (equality residual on all rows, bounds, KKT signs,
each to the relative tolerance); the caller solves every other pose (not
converged, singular, infeasible, a pose that is itself invalid) with the
single-pose path, which explains failures. Nothing here can return an
unverified answer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._qp import _independent_rows
from ._typing import FloatArray, IntArray
from .model import Robot
from .statics import balance_matrix, body_points, gravity_loads, reactions

#: Matrix entries per block of poses: small enough to stay in cache.
BLOCK_ELEMENTS = 1 << 18


@dataclass
class BatchResult:
    """Outcome per pose of :func:`solve_batch`, in the caller's units.

    Rows of poses that were not solved (``solved`` False) hold NaN.
    """

    x: FloatArray  # (T, s)
    eq_multipliers: FloatArray  # (T, m)
    bound_multipliers: FloatArray  # (T, s): < 0 at a lower, > 0 at an upper bound
    checks: FloatArray  # (T, 3): equality residual, bound violation, stationarity
    solved: np.ndarray  # (T,) bool
    iterations: IntArray  # (T,)
    residuals: FloatArray  # (T,): max |A x - b| in the caller's units
    keep: IntArray | None = None  # the independent rows used


def _solve_stack(N: FloatArray, r: FloatArray) -> FloatArray:
    """Solve every N[t] z = r[t] (N symmetric positive semidefinite).

    A relative shift of 1e-14 keeps LAPACK from failing on a singular N[t]
    (dependent active constraints); it leaves y = A_F^T z unchanged along
    N's null space, and the certificate judges whatever comes out.
    """
    m = N.shape[-1]
    shift = 1e-14 * np.maximum(np.trace(N, axis1=1, axis2=2) / max(m, 1), 1e-300)
    M = N + shift[:, None, None] * np.eye(m)
    z: FloatArray = np.linalg.solve(M, r[..., None])[..., 0]
    return z


def solve_batch(
    A: FloatArray,
    b: FloatArray,
    weights: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    *,
    guess: IntArray | None = None,
    tol: float = 1e-9,
    max_iterations: int = 25,
    keep: IntArray | None = None,
) -> BatchResult:
    """Solve and certify T bound-constrained QPs with a diagonal objective.

    Parameters
    ----------
    A : ndarray, shape (T, m, s)
    b : ndarray, shape (T, m)
    weights : ndarray, shape (T, s)
        The objective's positive diagonal R per pose.
    lower, upper : ndarray, shape (T, s)
        Bounds (upper may be +inf, lower -inf).
    guess : ndarray of int, shape (s,) or (T, s), optional
        -1 / 0 / +1 per variable: the bounds expected to be active.
    tol : float
        Relative tolerance of the certificate (as :func:`tiso._qp.solve_qp`).
    max_iterations : int
        Active-set updates allowed per pose before it is left to the caller.
    keep : ndarray of int, optional
        Independent rows to solve with (default: found on the first pose);
        the certificate checks every row regardless.
    """
    T, m, s = A.shape
    out = BatchResult(
        x=np.full((T, s), np.nan),
        eq_multipliers=np.full((T, m), np.nan),
        bound_multipliers=np.full((T, s), np.nan),
        checks=np.full((T, 3), np.nan),
        solved=np.zeros(T, dtype=bool),
        iterations=np.zeros(T, dtype=np.int64),
        residuals=np.full(T, np.nan),
    )
    if T == 0:
        return out
    g = np.zeros((T, s), dtype=np.int8)
    if guess is not None:
        g[:] = np.asarray(guess, dtype=np.int8)
    block = max(1, BLOCK_ELEMENTS // max(m * s, 1))
    for start in range(0, T, block):
        sl = slice(start, min(start + block, T))
        keep = _solve_block(
            A[sl], b[sl], weights[sl], lower[sl], upper[sl], g[sl], tol,
            max_iterations, keep, out, sl,
        )  # fmt: skip
    out.keep = keep
    return out


def _solve_block(
    A: FloatArray,
    b: FloatArray,
    w: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    guess: np.ndarray,
    tol: float,
    max_iterations: int,
    keep: IntArray | None,
    out: BatchResult,
    sl: slice,
) -> IntArray | None:
    with np.errstate(all="ignore"):
        d = 1.0 / np.sqrt(w)
        Ad = A * d[:, None, :]
        absAd = np.abs(Ad)
        rownorm = absAd.max(axis=2)
        top = rownorm.max(axis=1, keepdims=True)
        zero = rownorm <= 1e-12 * top
        rho = np.where(zero, 1.0 / np.maximum(top, 1e-300), 1.0 / rownorm)
        As = rho[:, :, None] * Ad
        As[zero] = 0.0
        absAs = np.multiply(absAd, rho[:, :, None], out=absAd)
        absAs[zero] = 0.0
        bs = rho * b
        lo_b = lower / d
        up_b = upper / d
    usable = (
        np.isfinite(As).all(axis=(1, 2))
        & np.isfinite(bs).all(axis=1)
        & ~np.isnan(up_b).any(axis=1)
        & ~np.isnan(lo_b).any(axis=1)
        & ~(lo_b > up_b).any(axis=1)
    )
    if not usable.any():
        return keep
    if keep is None:  # independent rows, from the first usable pose
        first = int(np.flatnonzero(usable)[0])
        rank, keep, _, _ = _independent_rows(As[first])
        if rank == 0:
            return None
    Ak = As[:, keep]
    bk = bs[:, keep]
    has_lo = np.isfinite(lo_b)
    has_up = np.isfinite(up_b)
    at_lo = (guess < 0) & has_lo
    at_up = (guess > 0) & has_up & ~at_lo
    n_block = A.shape[0]
    y = np.zeros_like(lo_b)
    mu = np.zeros((n_block, keep.size))
    pending = np.flatnonzero(usable)
    done = np.zeros(n_block, dtype=bool)
    iters = np.zeros(n_block, dtype=np.int64)
    for _ in range(max_iterations):
        if not pending.size:
            break
        iters[pending] += 1
        everyone = pending.size == n_block
        Ap = Ak if everyone else Ak[pending]
        lo_p, up_p = at_lo[pending], at_up[pending]
        free = ~(lo_p | up_p)
        y_fix = np.where(lo_p, lo_b[pending], np.where(up_p, up_b[pending], 0.0))
        r = bk[pending] - np.einsum("tms,ts->tm", Ap, y_fix)
        AF = Ap * free[:, None, :]
        N = AF @ Ap.transpose(0, 2, 1)
        z = _solve_stack(N, r)
        g = np.einsum("tms,tm->ts", Ap, z)  # A^T z
        yp = np.where(free, g, y_fix)
        # nu = -(y + A^T lambda) with lambda = -z: zero on the free set
        nu = np.where(free, 0.0, g - yp)
        ok = np.isfinite(yp).all(axis=1) & np.isfinite(nu).all(axis=1)
        # a band of rounding size around each bound and around nu = 0, so
        # that weakly active bounds (at the bound with nu = 0: dependent
        # constraints) do not flip back and forth
        xs = np.maximum(np.abs(yp).max(axis=1), np.abs(y_fix).max(axis=1))
        band = (1e-3 * tol * np.maximum(xs, 1e-300))[:, None]
        new_lo = has_lo[pending] & np.where(lo_p, nu < band, lo_b[pending] - yp > band)
        new_up = (
            has_up[pending]
            & np.where(up_p, nu > -band, yp - up_b[pending] > band)
            & ~new_lo
        )
        same = ok & (new_lo == lo_p).all(axis=1) & (new_up == up_p).all(axis=1)
        y[pending] = yp
        mu[pending] = z
        done[pending[same]] = True
        moving = ok & ~same
        at_lo[pending[moving]] = new_lo[moving]
        at_up[pending[moving]] = new_up[moving]
        pending = pending[moving]
    idx = np.flatnonzero(done)
    if not idx.size:
        return keep
    lam = np.zeros((idx.size, As.shape[1]))
    lam[:, keep] = -mu[idx]
    everyone = idx.size == n_block
    A_idx = As if everyone else As[idx]
    absA_idx = absAs if everyone else absAs[idx]
    checks, resid = _certify(
        A_idx, absA_idx, bs[idx], y[idx], lam, lo_b[idx], up_b[idx], rho[idx], tol
    )
    good = np.isfinite(checks).all(axis=1)
    idx, lam, checks, resid = idx[good], lam[good], checks[good], resid[good]
    if not good.all():
        A_idx = A_idx[good]
    rows = np.arange(sl.start, sl.stop)[idx]
    out.x[rows] = d[idx] * y[idx]
    out.residuals[rows] = resid
    nu_s = -(y[idx] + np.einsum("tms,tm->ts", A_idx, lam))
    out.bound_multipliers[rows] = nu_s / d[idx]
    out.eq_multipliers[rows] = rho[idx] * lam
    out.checks[rows] = checks
    out.solved[rows] = True
    out.iterations[rows] = iters[idx]
    return keep


def _certify(
    A: FloatArray,
    absA: FloatArray,
    b: FloatArray,
    y: FloatArray,
    lam: FloatArray,
    lo: FloatArray,
    up: FloatArray,
    rho: FloatArray,
    tol: float,
) -> tuple[FloatArray, FloatArray]:
    """The KKT certificate of :func:`tiso._qp._certify` for a stack of poses.

    Returns (T, 3): relative equality residual, bound violation and
    stationarity, NaN rows for poses that fail it; and (T,) the largest
    equality residual in the unscaled rows (rows were multiplied by rho).
    """
    tiny = 1e-300
    r = np.einsum("tms,ts->tm", A, y) - b
    eq_scale = np.maximum(
        np.maximum(
            np.abs(b).max(axis=1), np.einsum("tms,ts->tm", absA, np.abs(y)).max(axis=1)
        ),
        tiny,
    )
    eq_res = np.abs(r).max(axis=1) / eq_scale
    finite_lo = np.where(np.isfinite(lo), np.abs(lo), 0.0)
    xs = np.maximum(np.maximum(np.abs(y).max(axis=1), finite_lo.max(axis=1)), tiny)
    gap_lo = y - lo
    gap_up = up - y
    viol = (
        np.maximum(np.maximum(-gap_lo, -gap_up).max(axis=1), 0.0) / xs
    )  # inf bounds give -inf gaps
    band = (1e3 * tol * xs)[:, None]
    at_lo = gap_lo <= band
    at_up = gap_up <= band
    ATl = np.einsum("tms,tm->ts", A, lam)
    nu = -(y + ATl)
    ns = np.maximum(
        np.maximum(
            np.abs(y).max(axis=1),
            np.einsum("tms,tm->ts", absA, np.abs(lam)).max(axis=1),
        ),
        tiny,
    )
    wrong = np.where(
        at_lo & at_up,
        0.0,
        np.where(
            at_lo,
            np.maximum(nu, 0.0),
            np.where(at_up, np.maximum(-nu, 0.0), np.abs(nu)),
        ),
    )
    stat = wrong.max(axis=1) / ns
    ok = (eq_res <= tol) & (viol <= tol) & (stat <= 1e3 * tol)
    checks = np.stack([eq_res, viol, stat], axis=1)
    checks[~ok] = np.nan
    return checks, (np.abs(r) / rho).max(axis=1)


@dataclass
class BatchProblems:
    """The QPs of T poses, stacked; ``usable`` False where a pose needs the
    single-pose path (zero-length cable, reactions that fail, bound conflict).
    """

    A: FloatArray  # (T, m, s)
    b: FloatArray  # (T, m)
    weights: FloatArray  # (T, s)
    lower: FloatArray  # (T, s)
    upper: FloatArray  # (T, s)
    upper_is_rest_length: np.ndarray  # (T, s) bool: u_min sets the upper bound
    lengths: FloatArray  # (T, s)
    usable: np.ndarray  # (T,)
    reactions_unique: np.ndarray | None  # (T,) bool, None without pinned nodes


def assemble(
    robot: Robot,
    X: FloatArray,
    *,
    weights: FloatArray | str,
    limits: tuple[FloatArray, FloatArray, FloatArray],
    external_forces: FloatArray | None,
    moment_reference: str,
) -> BatchProblems:
    """Build every pose's QP in one vectorised pass (see solve.build_inverse_statics).

    Parameters
    ----------
    X : ndarray, shape (T, n, d)
        Node coordinates of every pose in m.
    weights : "energy", "2-norm" or ndarray, shape (s,)
        The objective (already validated on one pose).
    limits : (c, u_min, f_max), each shape (s,)
        As resolved by ``solve._cable_limits``.
    external_forces : ndarray, shape (n, d) or (T, n, d), optional
    """
    kappa = np.asarray(robot.stiffness, dtype=float)
    j, k = robot.cable_nodes[:, 0], robot.cable_nodes[:, 1]
    delta = X[:, j] - X[:, k]
    lengths = np.sqrt(np.einsum("tsd,tsd->ts", delta, delta))
    centred = X - X.mean(axis=1, keepdims=True)
    scale = np.maximum(np.abs(centred).max(axis=(1, 2), initial=0.0), 1e-300)
    usable = ~(lengths <= 1e-12 * scale[:, None]).any(axis=1)
    safe = np.where(lengths > 0, lengths, 1.0)
    c, u_min, f_max = limits
    with np.errstate(invalid="ignore", divide="ignore"):
        ub_u = np.where(np.isnan(u_min), np.inf, kappa * (safe - u_min) / safe)
        ub_f = f_max / safe
    upper = np.minimum(ub_u, ub_f)
    lower = np.broadcast_to(c, lengths.shape).copy()
    usable &= ~(upper < lower).any(axis=1)
    if isinstance(weights, str):
        w = safe**2 / kappa if weights == "energy" else np.ones_like(lengths)
    else:
        w = np.broadcast_to(weights, lengths.shape).copy()
    P = np.broadcast_to(gravity_loads(robot) + robot.load_vectors, X.shape).copy()
    if external_forces is not None:
        P += external_forces
    unique = None
    if robot.pinned_nodes.size:
        R, ok, unique, _ = reactions(robot, X, P)
        P += R
        usable &= ok
    points = body_points(robot, X) if moment_reference == "body" else None
    A, b = balance_matrix(robot, X, P, moment_points=points)
    return BatchProblems(A, b, w, lower, upper, ub_u <= ub_f, lengths, usable, unique)
