"""The semismooth Newton method of :mod:`tiso.kernel` on sparse matrices,
for robots of many cables.

The same method as the pose kernel's (the dual of the scaled QP, Newton
steps on the free cables, an Armijo line search after the first step, a
Farkas certificate for infeasible poses), with the vectors of every cable
at once in numpy and the normal matrix :math:`A_F A_F^\\top + \\mu I`
factored sparse: after a reverse Cuthill-McKee ordering of the rows it is
a band (a chain of bodies: 5 wide in 2D, 11 in 3D), factored by LAPACK's
banded Cholesky (:func:`scipy.linalg.cholesky_banded`), else by sparse LU.
Its cost grows with the number of cables, not its square. Without a warm
start, Mehrotra's interior point on the same normal matrix finds the
active bounds, and a primal-dual active-set finish (:func:`polish`) makes
the answer exact, by the augmented system (:func:`augmented`, sparse LU)
where the normal equations are too ill conditioned. Like every backend it
only proposes an answer; the kernel's certificate judges it.
"""

from __future__ import annotations

import functools
import threading
import time
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg
from scipy.sparse.csgraph import reverse_cuthill_mckee, structural_rank

from .._notice import said_if_slow
from .._typing import FloatArray
from . import Result, Scaled

__all__ = ["Normal", "solve"]

#: The normal matrix is factored as a band up to this bandwidth (after
#: reverse Cuthill-McKee), else by sparse LU.
BAND_LIMIT = 64
#: Newton steps allowed.
MAX_STEPS = 200
#: Steps without halving the residual after which an answer within a tenth
#: of the tolerance is taken (as :data:`tiso.kernel.STALL`).
STALL = 3
#: Refinement steps at most of every solve with the normal matrix.
REFINE = 6
#: Shift of the normal matrix, relative to the mean of its diagonal.
SHIFT = 1e-15


class Pattern:
    """What the normal matrices of one sparsity pattern of A (k, s, CSC,
    indices sorted) share: a reverse Cuthill-McKee ordering of the rows,
    after which A diag(w) A^T is a band for every w, and where each
    column's products go in LAPACK's band storage. (The pattern is the
    robot's: a plan keeps it from pose to pose.)"""

    def __init__(self, A: Any):
        self.k, self.s = A.shape
        pattern = sp.csc_array((np.ones(A.nnz), A.indices, A.indptr), shape=A.shape)
        graph = sp.csr_array(pattern @ pattern.T)
        perm = reverse_cuthill_mckee(graph, symmetric_mode=True).astype(np.int64)
        ptr = A.indptr
        col = np.repeat(np.arange(self.s), np.diff(ptr))
        full = np.flatnonzero(np.diff(ptr) > 0)

        def band(perm: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
            inverse = np.empty_like(perm)
            inverse[perm] = np.arange(perm.size)
            rows = inverse[A.indices]
            order = np.lexsort((rows, col))  # each column's entries in row order
            ind = rows[order]
            span = ind[ptr[full + 1] - 1] - ind[ptr[full]] if full.size else ind[:0]
            return int(span.max(initial=0)), order, ind

        width, order, ind = band(perm)
        given = np.arange(self.k, dtype=np.int64)
        width_given, order_given, ind_given = band(given)
        if width_given < width:  # (the caller's order is the narrower band:
            # a motion's poses one after another with their coupling rows)
            perm, width, order, ind = given, width_given, order_given, ind_given
        self.perm = perm
        self.bandwidth = width
        self.banded = self.bandwidth <= BAND_LIMIT
        if self.banded:  # every pair (i, j) of a column's rows, i <= j
            u = self.bandwidth
            e = np.arange(ind.size)
            reps = ptr[col + 1] - e
            a = np.repeat(e, reps)
            b = a + (np.arange(a.size) - np.repeat(np.cumsum(reps) - reps, reps))
            i, j = ind[a], ind[b]
            index = (u + i - j) * self.k + j  # upper band storage
            self.size = (u + 1) * self.k
            # B (size, s), the products' place in the band per column, laid
            # out once as CSR by scipy from the same entries as COO (each
            # entry's position for its value, exact in a float: every place
            # is one pair of one column, so none are summed): a pose fills
            # in its data, the products A[ia] A[ib] of A's entries
            laid = sp.csr_array(
                (np.arange(a.size, dtype=float), (index, col[a])),
                shape=(self.size, self.s),
            )
            where = laid.data.astype(np.int64)
            self.products = (order[a[where]], order[b[where]])
            small = np.int32 if a.size < 2**31 else np.int64  # (as scipy keeps B)
            self.indices = laid.indices.astype(small)
            self.indptr = laid.indptr.astype(small)


def pattern_of(A: Any, cache: dict[Any, Any] | None) -> Pattern:
    """The Pattern of A (CSC, sorted), from `cache` where it was seen."""
    if cache is None:
        return Pattern(A)
    key = ("pattern", A.shape, A.indptr.tobytes(), A.indices.tobytes())
    got: Pattern | None = cache.get(key)
    if got is None:
        if len(cache) > 16:
            cache.clear()
        with said_if_slow(
            "ordering the robot's sparse equilibrium rows (once per robot and"
            " options in a session)",
            "rows ordered",
        ):
            got = cache[key] = Pattern(A)
    return got


class Normal:
    """The matrices A diag(w) A^T + mu I of one sparse A (k, s), factored:
    after the Pattern's ordering as a band by LAPACK's banded Cholesky,
    else by sparse LU."""

    def __init__(self, A: Any, cache: dict[Any, Any] | None = None):
        A = sp.csc_array(A)
        if not A.has_canonical_format:  # (one entry per place, rows sorted;
            A = A.copy()  # the caller's matrix left as it was)
            A.sum_duplicates()
        self.A = A
        self.k, self.s = A.shape
        pat = self.pattern = pattern_of(A, cache)
        self.perm = pat.perm
        self.banded = pat.banded
        self.bandwidth = pat.bandwidth
        if pat.banded:  # band = B w: B sums each column's products into place
            ia, ib = pat.products
            self._band = sp.csr_array(
                (A.data[ia] * A.data[ib], pat.indices, pat.indptr),
                shape=(pat.size, self.s),
            )

    @functools.cached_property
    def At(self) -> Any:
        """A^T (s, k), CSR: the routines' A^T z."""
        return sp.csr_array(self.A.T)

    @functools.cached_property
    def absA(self) -> Any:
        """|A|, entry by entry: each row's own terms |A| |y|."""
        return abs(self.A)

    @functools.cached_property
    def absAt(self) -> Any:
        """|A|^T: each cable's own terms |A|^T |z|."""
        return abs(self.At)

    @functools.cached_property
    def base(self) -> float:
        """The mean of A A^T's diagonal, the scale of the shifts (at least
        1e-300)."""
        return max(float(np.sum(self.A.data * self.A.data)) / max(self.k, 1), 1e-300)

    def factor(self, w: FloatArray, mu: float) -> Any:
        """A solver of (A diag(w) A^T + mu I) x = r, or None where the
        factorisation fails (not positive definite)."""
        perm = self.perm
        if self.banded:
            ab = (self._band @ w).reshape(self.bandwidth + 1, self.k)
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

    def factor_shifted(self, w: FloatArray, mu: float) -> Any:
        """:meth:`factor` with shift mu, or 1e6 mu where that fails."""
        return self.factor(w, mu) or self.factor(w, 1e6 * mu)


_F = TypeVar("_F", bound=Callable[..., Any])


class _OneBlasThread:
    """BLAS held to one thread while any solve of this module runs, in any
    thread of the process: the first one in sets the limit, the last one
    out restores what was there (a limit set and restored per call would,
    with calls overlapping in two threads, restore the other's one)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.users = 0
        self.controller: Any = None
        self.limiter: Any = None

    def __enter__(self) -> None:
        with self.lock:
            if self.users == 0:
                if self.controller is None:  # (once: it finds the BLAS libraries)
                    from threadpoolctl import ThreadpoolController

                    self.controller = ThreadpoolController()
                self.limiter = self.controller.limit(limits=1, user_api="blas")
            self.users += 1

    def __exit__(self, *exc: Any) -> None:
        with self.lock:
            self.users -= 1
            if self.users == 0:
                self.limiter.restore_original_limits()
                self.limiter = None


_one_thread = _OneBlasThread()


def one_blas_thread(fn: _F) -> _F:
    """`fn` run with BLAS (and so LAPACK's banded Cholesky) on one thread.

    A band 40 wide gains nothing from a second thread, and on a machine
    whose cores are busy OpenBLAS's threads wait on each other: a banded
    Cholesky of 40,000 rows took 0.11-0.34 s with two threads on two loaded
    cores against 0.023-0.05 s with one (measured side by side on this
    project's 2-core machine; a many-core idle machine may differ for the
    sparse LU of wide bands). While a solve runs, the process's other BLAS
    calls are held to one thread too."""

    @functools.wraps(fn)
    def run(*args: Any, **kwargs: Any) -> Any:
        with _one_thread:
            return fn(*args, **kwargs)

    return run  # type: ignore[return-value]


@one_blas_thread
def solve(
    S: Scaled,
    warm_start: Any = None,
    tol: float = 1e-9,
    time_limit: float = 30.0,
    cache: dict[Any, Any] | None = None,
) -> Result:
    """The scaled QP S (sparse A, unit weights): the semismooth Newton
    method from the active bounds `warm_start` (-1/0/+1 per cable), or,
    without one, an interior point and then the primal-dual active-set
    finish (:func:`polish`) from the bounds it finds active, the Newton
    method from its multipliers where that does not settle (a long chain's
    free set is far from any guess, and the Newton method from none would
    cross it a few bounds at a time; on a chain of 10,000 bodies the
    Newton method's normal equations stall short of the tolerance, where
    the finish's augmented solves do not)."""
    deadline = time.perf_counter() + time_limit
    normal = Normal(S.A, cache)
    if warm_start is not None:
        res = newton(S, normal, warm_start, None, tol, deadline)
        if res.status != "error":
            return res
    start = interior_point(S, normal, deadline)
    if start is None:
        return newton(S, normal, None, None, tol, deadline)
    guess, z0 = start
    res = polish(S, normal, guess, z0, tol, deadline)
    if res.status == "optimal":
        return res
    res = newton(S, normal, None, z0, tol, deadline)  # from its multipliers
    if res.status == "error":  # from its bounds
        res = newton(S, normal, guess, None, tol, deadline)
    return res


def newton(
    S: Scaled, normal: Normal, guess: Any, z0: Any, tol: float, deadline: float
) -> Result:
    """The semismooth Newton method of :mod:`tiso.kernel`, from the active
    bounds `guess` or from the dual iterate z0."""
    A, At, absA = normal.A, normal.At, normal.absA
    k, s = A.shape
    b, lo, up = S.b, S.lo, S.up
    mu = SHIFT * normal.base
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
    best, since = np.inf, 0
    last_free, last_rel = None, np.inf
    for it in range(first, MAX_STEPS + 1):
        if it > 0:
            last_free = free if it > first else None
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
            since = 0 if rel <= 0.5 * best else since + 1
            best = min(best, rel)
            # done: at rounding; within tol on a free set the last step
            # kept and no longer improving (its equality QP solved to the
            # floor: a warm start's one or two steps); or within tol and
            # not improving for STALL steps
            settled = (
                last_free is not None
                and np.array_equal(free, last_free)
                and not rel <= 0.5 * last_rel
            )
            last_rel = rel
            if rel <= 1e-13 or (rel <= tol and (settled or since >= STALL)):
                return Result("optimal", "sparse", y, -z, it)
            if since >= STALL and rel <= 1e-6:
                # the normal equations' floor, short of the tolerance, on a
                # free set that has stopped changing: the equality QP of that
                # set by its augmented system, whose LU does not square the
                # conditioning
                exact = augmented(normal, free, y, b)
                if exact is not None:
                    ya, za = exact
                    ra = b - A @ ya
                    own_a = np.abs(b) + absA @ np.abs(ya)
                    rel_a = float(
                        np.max(np.abs(ra) / np.maximum(own_a, 1e-300), initial=0.0)
                    )
                    if rel_a <= tol:
                        return Result("optimal", "sparse", ya, -za, it)
            if it == MAX_STEPS or time.perf_counter() > deadline:
                break
        w = free.astype(float)
        solve_ = normal.factor_shifted(w, mu)
        if solve_ is None:
            return Result(
                "error", "sparse", message="the normal matrix could not be factored"
            )
        dz = _refined(solve_, A, At, w, r)
        step = 1.0
        if it > 0 and not _full_step_helps(A, At, absA, b, lo, up, z + dz, rel):
            step = _exact_step(b, dz, g, At @ dz, lo, up)
        z = z + step * dz
    return Result("error", "sparse", y, -z, MAX_STEPS, message="no convergence")


#: The finish takes the normal equations' answer where every row is within
#: this share of `tol` of its own terms (the certificate's snap moves a row
#: by at most a tenth more), else solves the augmented system.
NORMAL_ROWS = 0.5
#: A held set whose rows stay this far off (relative to their own terms)
#: after the exact solve cannot balance the pose: the finish stops.
UNBALANCED = 1e-6
#: Rounds at most of the primal-dual active-set finish.
POLISH_ROUNDS = 50


@one_blas_thread
def polish(
    S: Scaled, normal: Normal, guess: Any, hint: Any, tol: float, deadline: float
) -> Result:
    """The exact answer from the held bounds `guess` (-1/0/+1 per cable):
    the primal-dual active-set method (Hintermueller, Ito and Kunisch
    2002). Each round solves the equality QP of the held set (the free
    cables y_F = A_F^T z with (A_F A_F^T) z = b - A_B y_B, by the normal
    matrix, refined, or by the augmented system where the normal
    equations' rounding leaves rows above :data:`NORMAL_ROWS` of `tol`); then a free
    cable beyond a bound is held and a held one whose multiplier has the
    wrong sign (beyond a tenth of `tol` of its own terms) is freed, unless
    y is within its bounds and other multipliers of the same y have the
    right signs (:func:`signed_multipliers`: then y is the optimum); where
    the rows balance and free cables are beyond a bound, those are held
    first and no cable is freed (the wrong signs may be only the family's:
    on a straight 3D chain of 10,000 bodies freeing them took 20 rounds
    back to the same held set, 10 s, where holding first and one QP for
    the signs take 2 rounds, 1.9 s of a 2.65 s solve; where the rows cannot
    balance with those held, the usual update is taken instead). A
    held set is the answer only where its rows balance to `tol`; met again
    with rows off, the finish stops (and the Newton method goes on). The set
    is held fixed within a round, so rounding in z cannot flip cables in
    and out (what stalls the Newton method on a long chain, whose normal
    matrix is beyond double precision at the tip)."""
    A, At, absA, absAt = normal.A, normal.At, normal.absA, normal.absAt
    b, lo, up = S.b, S.lo, S.up
    g0 = np.sign(np.asarray(guess, float))
    at_lo = (g0 < 0) & np.isfinite(lo)
    at_up = (g0 > 0) & np.isfinite(up) & ~at_lo
    mu = SHIFT * normal.base
    seen: set[bytes] = set()
    usual: tuple[np.ndarray, np.ndarray] | None = None  # (see "hold those first")
    for it in range(1, POLISH_ROUNDS + 1):
        if time.perf_counter() > deadline:
            break
        free = ~(at_lo | at_up)
        yB = np.where(at_lo, lo, np.where(at_up, up, 0.0))
        r = b - A @ yB
        w = free.astype(float)
        solve_ = normal.factor_shifted(w, mu)
        if solve_ is None:
            break
        z = _refined(solve_, A, At, w, r)
        y = yB + w * (At @ z)
        if hint is not None:
            # the multipliers closest to the last ones that balance y_F
            # (not unique where A_F has dependent rows: a shifted solve's
            # are arbitrary along A_F^T's null space, and flip held cables)
            z = _closest(solve_, A, At, w, y, hint)
        error = _row_error(A, absA, b, y)
        if error > NORMAL_ROWS * tol:
            exact = augmented(normal, free, yB, b, hint)
            if exact is not None:
                exact_error = _row_error(A, absA, b, exact[0])
                if exact_error < error:
                    y, z, error = exact[0], exact[1], exact_error
            if error > UNBALANCED and usual is not None:
                # held first, the rows cannot balance: the usual update of
                # the round before instead
                at_lo, at_up, usual = *usual, None
                continue
            if error > UNBALANCED:  # (an infeasible pose: the Newton method's
                break  # Farkas certificate says so)
        usual = None
        hint = z
        nu = At @ z - y  # (P y + A^T lam + nu = 0, lam = -z)
        band = _band(absAt, y, z, tol)
        wrong = _wrong_sign(nu, band, at_lo, at_up)
        balanced = error <= tol  # (else y is not the optimum of any set)
        new_lo = np.where(at_lo, ~wrong, free & (y < lo))
        new_up = np.where(at_up, ~wrong, free & (y > up)) & ~new_lo
        if balanced and wrong.any() and np.any(free & ((y < lo) | (y > up))):
            # hold those first and free none: the wrong signs may be only
            # the family's (the multipliers are not unique), which
            # signed_multipliers repairs once y is within its bounds; where
            # the rows then cannot balance, this usual update is taken
            usual = (new_lo, new_up)
            new_lo = at_lo | (free & (y < lo))
            new_up = (at_up | (free & (y > up))) & ~new_lo
        if np.array_equal(new_lo, at_lo) and np.array_equal(new_up, at_up):
            if balanced:
                return Result("optimal", "sparse", y, -z, it)
            break  # (the same set again: the Newton method goes on)
        if balanced and not np.any(free & (new_lo | new_up)):
            # y is within its bounds: only multipliers have the wrong sign
            signed = signed_multipliers(normal, y, z, free, at_lo, at_up, tol, deadline)
            if signed is not None:
                return Result("optimal", "sparse", y, -signed, it)
        key = np.packbits(new_lo).tobytes() + np.packbits(new_up).tobytes()
        if key in seen:  # cycling
            break
        seen.add(key)
        at_lo, at_up = new_lo, new_up
    return Result("error", "sparse", message="the active-set finish did not settle")


#: Clarabel's tolerances for :func:`signed_multipliers` (its answer is
#: made exact after, and judged by the bands).
SIGN_TOL = 1e-6
#: Rounds at most of :func:`signed_multipliers`' exact projection.
SIGN_ROUNDS = 3


def signed_multipliers(
    normal: Normal, t: FloatArray, z: FloatArray, equal: np.ndarray,
    at_lo: np.ndarray, at_up: np.ndarray, tol: float, deadline: float,
    strict: bool = True,
) -> FloatArray | None:  # fmt: skip
    """Multipliers z' (k,) near z whose nu = A^T z' - t (s,) is zero on the
    cables `equal` and of the right sign on the held ones (nu <= 0 at a
    lower bound, >= 0 at an upper, either at both), each to a tenth of
    `tol` of its own terms (:func:`_band`), or None (with `strict` False,
    the last try instead, for a certificate to judge). (t is the answer y
    for the scaled QP's multipliers, P y for the certificate's.)

    Where A_E has fewer columns than rows such z' form a family, and the
    one closest to z alone (:func:`_closest`) can give held cables the
    wrong sign: on a straight 3D chain of 10,000 bodies, 1,350 of 27,265
    held cables. Freeing them (what the active-set finish did) took 20
    rounds back to the same held set, 10 s. One QP finds a point of the
    family with the right signs: min 1/2 |dz|^2 over A_E^T dz = -nu_E and
    the held cables' signs, by Clarabel (0.9 s there). Its answer, accurate
    to :data:`SIGN_TOL`, is then made exact: the closest z' whose nu is zero
    on `equal` and on the held cables whose constraint Clarabel has active
    (its dual over :data:`HOLD` times its slack), and, up to
    :data:`SIGN_ROUNDS` times, on those still of the wrong sign. z itself
    where it has the right signs already."""
    import clarabel

    A, At, absAt = normal.A, normal.At, normal.absAt
    k = A.shape[0]
    z = np.asarray(z, dtype=float)
    lower = at_lo & ~at_up & ~equal  # (nu <= 0)
    upper = at_up & ~at_lo & ~equal  # (nu >= 0)

    def wrong(z_: FloatArray) -> np.ndarray:
        """The cables off their equation or of the wrong sign."""
        nu_ = At @ z_ - t
        band = _band(absAt, t, z_, tol)
        off: np.ndarray = (equal & ~(np.abs(nu_) <= band)) | _wrong_sign(
            nu_, band, lower, upper
        )
        return off

    if not wrong(z).any():
        return z
    left = deadline - time.perf_counter()
    if not left > 0:
        return None if strict else z
    nu = At @ z - t
    E, L, U = np.flatnonzero(equal), np.flatnonzero(lower), np.flatnonzero(upper)
    M = sp.vstack([At[E], At[L], -At[U]], format="csc")
    q = np.concatenate([-nu[E], -nu[L], nu[U]])
    cones = [clarabel.ZeroConeT(E.size)] if E.size else []
    if L.size + U.size:
        cones.append(clarabel.NonnegativeConeT(L.size + U.size))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.time_limit = left
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = SIGN_TOL
    try:
        sol = clarabel.DefaultSolver(
            sp.eye_array(k, format="csc"), np.zeros(k), M, q, cones, settings
        ).solve()
    except Exception:  # pragma: no cover - defensive: a backend crash
        return None if strict else z
    if str(sol.status) not in ("Solved", "AlmostSolved"):
        return None if strict else z
    found = z + np.asarray(sol.x, dtype=float)
    # exact: nu zero on `equal` and on the held cables at zero
    G = equal.copy()
    dual, slack = np.asarray(sol.z)[E.size :], np.asarray(sol.s)[E.size :]
    G[np.concatenate([L, U])[dual > HOLD * slack]] = True
    for _ in range(SIGN_ROUNDS):
        w = G.astype(float)
        solve_ = normal.factor_shifted(w, SHIFT * normal.base)
        if solve_ is None:
            break
        found = _closest(solve_, A, At, w, t, found)
        off = wrong(found)
        if not off.any():
            return found
        G |= off
    return None if strict else found


def _band(absAt: Any, y: FloatArray, z: FloatArray, tol: float) -> FloatArray:
    """How far each cable's multiplier may be from zero and count as zero:
    a tenth of `tol` of its own terms (|y_i| or |a_i|^T |z|)."""
    band: FloatArray = 0.1 * tol * np.maximum(np.abs(y), absAt @ np.abs(z))
    return band


def _wrong_sign(
    nu: FloatArray, band: FloatArray, at_lo: np.ndarray, at_up: np.ndarray
) -> np.ndarray:
    """The held cables whose multiplier nu has the wrong sign beyond `band`
    (or is not a number). The right sign is nu <= 0 at a lower bound and
    nu >= 0 at an upper one (nu = A^T z - y)."""
    wrong: np.ndarray = (at_lo & ~(nu <= band)) | (at_up & ~(nu >= -band))
    return wrong


def _closest(
    solve_: Any, A: Any, At: Any, w: FloatArray, y: FloatArray, z: FloatArray
) -> FloatArray:
    """The multipliers closest to z with a_i^T z = y_i for the cables of
    weight w = 1: z plus the least-norm step, by the shifted normal matrix
    `solve_` of those cables, refined."""
    out: FloatArray = z + _refined(solve_, A, At, w, A @ (w * (y - At @ z)))
    return out


def _row_error(A: Any, absA: Any, b: FloatArray, y: FloatArray) -> float:
    """The largest row residual of A y = b against the row's own terms."""
    own = np.abs(b) + absA @ np.abs(y)
    r = np.abs(b - A @ y)
    return float(np.max(r / np.maximum(own, 1e-300), initial=0.0))


#: The interior point stops at this residual (the finish takes over).
IPM_TOL = 1e-10
IPM_MAX_STEPS = 80
IPM_STALL = 4


#: A bound whose interior-point multiplier exceeds its gap this many times
#: is taken as active. At the last iterate the bounds that are active have
#: ratios of 1e2-1e16 and the others below 1e0 (a chain of 10,000 bodies;
#: 1,000 quadruped poses with 16 passive cables), but for a few that are
#: nearly active (a gap of 4e-7, a multiplier of 1e-5): held with a ratio
#: of 10, they left that motion's rows 6e-7 off and cost an augmented LU
#: (0.6 s) to find so.
HOLD = 100.0


def interior_point(
    S: Scaled, normal: Normal, deadline: float
) -> tuple[np.ndarray, FloatArray] | None:
    """A start for the Newton method: Mehrotra's predictor-corrector
    interior point on the normal equations A D A^T, stopped at a residual
    of IPM_TOL. Returns the bounds it finds active (-1/0/+1: the
    multiplier exceeds the gap HOLD times) and the dual z = -lambda of its
    last iterate; None if it cannot factor."""
    A, At = normal.A, normal.At
    k, s = A.shape
    b, lb, ub = S.b, S.lo, S.up
    hl, hu = np.isfinite(lb), np.isfinite(ub)
    if np.any(hl & hu & (ub <= lb)):
        return None
    nc = max(int(hl.sum() + hu.sum()), 1)
    lbf, ubf = np.where(hl, lb, 0.0), np.where(hu, ub, 0.0)
    # start: the minimum-norm solution of A x = b pushed inside the box,
    # unit multipliers
    shifted = SHIFT * normal.base  # (relative to A A^T's diagonal)
    solve0 = normal.factor(np.ones(s), shifted)
    x0 = np.zeros(s) if solve0 is None else At @ _refined(solve0, A, At, np.ones(s), b)
    # in units of the answer's size (the largest of x0 and the lower bounds):
    # the start's push inside the box and its unit multipliers are sizes
    size = max(
        float(np.abs(x0).max(initial=0.0)),
        float(np.abs(lb[hl]).max(initial=0.0)),
    )
    size = size if size > 0 and np.isfinite(size) else 1.0
    b, lb, ub, x0 = b / size, lb / size, ub / size, x0 / size
    lbf, ubf = np.where(hl, lb, 0.0), np.where(hu, ub, 0.0)
    theta = np.minimum(1.0, 0.25 * np.where(hl & hu, ub - lb, np.inf))
    x = np.where(hl, np.maximum(x0, lb + theta), x0)
    x = np.where(hu, np.minimum(x, ub - theta), x)
    gl = np.where(hl, x - lbf, 1.0)
    gu = np.where(hu, ubf - x, 1.0)
    zl, zu = hl.astype(float), hu.astype(float)
    lam = np.zeros(k)
    scale_b = 1.0 + float(np.abs(b).max(initial=0.0))
    history: list[float] = []
    # (more rows than cables, as a motion's coupling rows make: A D A^T is
    # singular for every D, shifted from the start rather than factored
    # twice per step)
    shift = shifted if k > s else 0.0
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
        # stalled (the residual not halved in IPM_STALL steps, where the
        # normal matrix runs out of precision): the Newton method goes on
        # from here
        history.append(err)
        if len(history) > IPM_STALL:
            if err > 0.5 * history.pop(0) and err <= 1e-6:
                break
        D = 1.0 / (1.0 + zl / gl + zu / gu)
        # unshifted where it can be: a shift of even 1e-15 of the diagonal's
        # mean left a chain of 10,000 bodies at a primal residual of 1e-6 for
        # 80 steps; the shift is the fallback where the factorisation fails
        solve_ = normal.factor(D, shift)
        if solve_ is None and shift == 0.0:
            # refined against A D A^T itself: the shifted factor's steps
            # alone left a straight 3D chain of 10,000 bodies (8 of its 19
            # steps shifted) at a dual residual of 6e-9, and 4,212 of the
            # bounds it found held with multipliers of the wrong sign: the
            # finish then took over 40 rounds (failing at 30 s); refined,
            # it solves in 12-20 s
            shifted_solve = normal.factor(D, shifted)
            if shifted_solve is not None:
                solve_ = functools.partial(_refined, shifted_solve, A, At, D)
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
    guess = np.where(hl & (zl > HOLD * gl), -1, np.where(hu & (zu > HOLD * gu), 1, 0))
    out: FloatArray = -lam * size
    return guess, out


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


#: The augmented system's shift, relative to the mean of A A^T's diagonal:
#: small enough that refinement against the unshifted system converges in
#: a few steps on a chain of 10,000 bodies, whose A_F has singular values
#: far below any larger shift.
AUGMENTED_SHIFT = 1e-16
#: Refinement steps at most of each augmented solve.
AUGMENTED_REFINE = 12


def augmented(
    normal: Normal, free: np.ndarray, y: FloatArray, b: FloatArray, hint: Any = None
) -> tuple[FloatArray, FloatArray] | None:
    """The equality QP with the cables off `free` held where y has them,
    min 1/2 |y_F|^2 over A_F y_F = r (r = b - A_B y_B), and multipliers z
    with y_F = A_F^T z, the ones closest to `hint` (where A_F has dependent
    rows they are not unique), by sparse LU of the augmented system
    K_delta = [[I, A_F^T], [A_F, -delta I]]: [y_F; -z] from [0; r], and
    z - hint from [y_F - A_F^T hint; 0], each refined against delta = 0
    while the rows' (or the cables') residual falls. Unlike the normal
    matrix it does not square A_F's conditioning.

    delta = 0 first where A_F can have full row rank (no more rows than
    columns and structurally so: SuperLU given a structurally singular
    matrix can write out of bounds); else, or where that LU fails or is
    not exact, delta = :data:`AUGMENTED_SHIFT` of the mean of A A^T's
    diagonal (quasi-definite: no zero pivot where A_F is rank deficient, in
    rows or columns). Returns (y, z) of the better, or None if every LU
    fails."""
    A = normal.A
    k, s = A.shape
    F = np.flatnonzero(free)
    f = F.size
    yB = np.where(free, 0.0, y)
    r = b - A @ yB
    AF = sp.csc_array(A[:, F])
    AFt = sp.csr_array(AF.T)
    absAF, absAFt = abs(AF), abs(AFt)
    K = sp.block_array(
        [[sp.eye_array(f, format="csc"), AF.T], [AF, None]], format="csc"
    )
    corner = sp.diags_array(np.concatenate([np.zeros(f), np.ones(k)]))
    shifts = [AUGMENTED_SHIFT * normal.base]
    if 0 < k <= f and structural_rank(AF) == k:
        shifts.insert(0, 0.0)

    def rows(sol: FloatArray) -> float:  # A_F y_F = r, each row on its own terms
        own = np.abs(r) + absAF @ np.abs(sol[:f])
        gap = np.abs(r - AF @ sol[:f])
        return float(np.max(gap / np.maximum(own, 1e-300), initial=0.0))

    best: tuple[float, FloatArray, FloatArray] | None = None
    for delta in shifts:
        try:
            lu = scipy.sparse.linalg.splu(sp.csc_array(K - delta * corner))
        except RuntimeError:  # singular (delta = 0 only)
            continue

        sol = _refined_lu(lu, K, np.concatenate([np.zeros(f), r]), rows)
        yF, z = sol[:f], -sol[f:]
        if hint is not None:
            z0 = np.asarray(hint, dtype=float)
            e = yF - AFt @ z0

            def balance(
                sol: FloatArray, yF: FloatArray = yF, z0: FloatArray = z0,
                e: FloatArray = e,
            ) -> float:  # fmt: skip
                # A_F^T z = y_F, each cable on its own terms
                own = np.abs(yF) + absAFt @ np.abs(z0 + sol[f:])
                gap = np.abs(e - AFt @ sol[f:])
                return float(np.max(gap / np.maximum(own, 1e-300), initial=0.0))

            z = z0 + _refined_lu(lu, K, np.concatenate([e, np.zeros(k)]), balance)[f:]
        if not (np.all(np.isfinite(yF)) and np.all(np.isfinite(z))):
            continue
        error = rows(np.concatenate([yF, -z]))
        if best is None or error < best[0]:
            best = (error, yF, z)
        if error <= 1e-14:
            break
    if best is None:
        return None
    out = yB.copy()
    out[F] = best[1]
    return out, best[2]


def _refined_lu(lu: Any, K: Any, rhs: FloatArray, error: Any) -> FloatArray:
    """K x = rhs by the LU `lu` (of K or a shifted K), refined against K
    while `error` (what the answer is judged by) halves, up to
    :data:`AUGMENTED_REFINE` times: K's own residual stalls first, at the
    shift's scale."""
    sol = lu.solve(rhs)
    best, last = sol, error(sol)
    for _ in range(AUGMENTED_REFINE):
        if not last > 0:
            break
        sol = sol + lu.solve(rhs - K @ sol)
        now = error(sol)
        if not now < 0.5 * last:
            break
        best, last = sol, now
    out: FloatArray = best
    return out


def _refined(solve_: Any, A: Any, At: Any, w: FloatArray, r: FloatArray) -> FloatArray:
    """x = (A_F A_F^T)^-1 r by the shifted factor `solve_`, refined against
    A_F A_F^T itself while the residual keeps halving (up to REFINE times;
    the iterate of the smallest residual is returned):
    on a long chain the normal matrix is ill conditioned enough that one
    step leaves the rows' residuals above the certificate's tolerance."""
    x = solve_(r)
    best, best_size, last = x, np.inf, np.inf
    for step in range(REFINE + 1):
        res = r - A @ ((At @ x) * w)
        size = float(np.abs(res).max(initial=0.0))
        if size < best_size:  # (a step that made it worse is not kept)
            best, best_size = x, size
        if step == REFINE or not size < 0.5 * last:
            break
        last = size
        x = x + solve_(res)
    out: FloatArray = best
    return out


def _exact_step(
    b: FloatArray, dz: FloatArray, g: FloatArray, h: FloatArray, lo: FloatArray,
    up: FloatArray,
) -> float:  # fmt: skip
    """The step t > 0 that maximises the dual function along dz exactly.

    theta(z + t dz) is concave and piecewise quadratic in t, its slope
    b^T dz - h^T clip(g + t h, lo, up) piecewise linear and falling: the
    slope changes at each cable's kinks, where g_i + t h_i meets a bound.
    Walking the kinks in order finds where the slope reaches zero (an
    Armijo search would stop at the first few kinks, and cross a free set
    of many cables a few at a time). Returns 1 where the maximum lies
    beyond every kink or where the slope is not positive."""
    y0 = np.clip(g, lo, up)
    slope = float(b @ dz - h @ y0)
    if not slope > 0:
        return 1.0
    moving = h != 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        t_lo = np.where(moving, (lo - g) / h, np.inf)
        t_up = np.where(moving, (up - g) / h, np.inf)
    # each kink ahead (t > 0) toggles a cable between free (its h_i^2 in
    # the slope's fall rate) and held: a free cable leaves at its first; a
    # held one enters at its first and, past the other bound, leaves at its
    # second
    free0 = (lo < g) & (g < up)
    with np.errstate(invalid="ignore"):
        first = np.where((t_lo > 0) & ((t_lo <= t_up) | ~(t_up > 0)), t_lo, t_up)
        second = np.where(first == t_lo, t_up, t_lo)
    one = moving & (first > 0) & np.isfinite(first)
    two = one & ~free0 & (second > first) & np.isfinite(second)
    h2 = h * h
    t_k = np.concatenate([first[one], second[two]])
    d_k = np.concatenate([np.where(free0[one], -h2[one], h2[one]), -h2[two]])
    order = np.argsort(t_k, kind="stable")
    t_k, d_k = t_k[order], d_k[order]
    rate = float(np.sum(h[free0] ** 2))  # the slope falls at this rate now
    t_prev = 0.0
    for tb, dr in zip(t_k.tolist(), d_k.tolist(), strict=True):
        if rate > 0 and slope - rate * (tb - t_prev) <= 0:
            return t_prev + slope / rate
        slope -= rate * (tb - t_prev)
        rate += dr
        t_prev = tb
    if rate > 0:
        return t_prev + slope / rate
    return max(t_prev, 1.0)


def _full_step_helps(
    A: Any, At: Any, absA: Any, b: FloatArray, lo: FloatArray, up: FloatArray,
    z: FloatArray, rel: float,
) -> bool:  # fmt: skip
    """Whether the full Newton step lowers the residual (rows against their
    own terms): the active-set method's step, taken whole where it helps
    (the line search on the dual would cross the kinks a few at a time)."""
    y = np.clip(At @ z, lo, up)
    r = b - A @ y
    own = np.abs(b) + absA @ np.abs(y)
    new = float(np.max(np.abs(r) / np.maximum(own, 1e-300), initial=0.0))
    return bool(np.isfinite(new) and new < 0.5 * rel)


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
