"""Clarabel (Goulart and Chen, 2024): an interior-point method, the
fallback when the active-set backends give no certified answer. Its
answer lies inside the bounds, within its tolerance of the active ones;
the caller makes it exact by an active-set finish from the bounds it
identifies (:func:`tiso.solvers.active_guess`)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from . import Result, Scaled

__all__ = ["solve"]


def solve(S: Scaled, time_limit: float = 30.0) -> Result:
    """Solve S with Clarabel (sparse matrices, tight tolerances)."""
    import clarabel

    k, n = S.A.shape
    lo = np.flatnonzero(np.isfinite(S.lo))
    up = np.flatnonzero(np.isfinite(S.up))
    eye = sp.eye(n, format="csr")
    A = sp.vstack([sp.csr_array(S.A), -eye[lo], eye[up]], format="csc")
    bvec = np.concatenate([S.b, -S.lo[lo], S.up[up]])
    P = sp.triu(sp.eye(n) if S.P is None else sp.csc_array(S.P), format="csc")
    cones = []
    if k:
        cones.append(clarabel.ZeroConeT(k))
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
    except Exception as err:  # pragma: no cover - defensive: a backend crash
        return Result("error", "clarabel", message=f"clarabel raised {err!r}")
    status = str(sol.status)
    iterations = int(sol.iterations)
    if status in ("Solved", "AlmostSolved"):
        y = np.asarray(sol.x, dtype=float)
        z = np.asarray(sol.z, dtype=float)
        return Result("optimal", "clarabel", y, z[:k], iterations)
    if "PrimalInfeasible" in status:
        return Result("infeasible", "clarabel", iterations=iterations)
    return Result("error", "clarabel", message=f"status {status}")
