"""DAQP (Arnström, Bemporad and Axehill, 2022): an exact dual active-set
method, microseconds on the dense problems of small robots."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import Result, Scaled

__all__ = ["solve"]

#: DAQP's infinity.
BIG = 1e30
_FLAGS = {
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration limit",
    -5: "non-convex",
    -6: "overdetermined initial active set",
}


def solve(S: Scaled, warm_start: Any = None, time_limit: float = 30.0) -> Result:
    """Solve S with DAQP, from the active bounds `warm_start` (-1/0/+1 per
    cable) if given. The rows are passed as equalities even where some are
    dependent (DAQP copes with consistent ones)."""
    import daqp

    A = np.ascontiguousarray(S.A)
    k, n = A.shape
    sense = np.zeros(n + k, dtype=np.int32)
    sense[n:] = 5
    if warm_start is not None:
        ws = np.asarray(warm_start)
        sense[:n][(ws < 0) & np.isfinite(S.lo)] = 3
        sense[:n][(ws > 0) & np.isfinite(S.up)] = 1
    bu = np.concatenate([np.where(np.isfinite(S.up), S.up, BIG), S.b])
    bl = np.concatenate([np.where(np.isfinite(S.lo), S.lo, -BIG), S.b])
    H = np.eye(n) if S.P is None else np.ascontiguousarray(S.P)
    try:
        x, _, flag, info = daqp.solve(
            H, np.zeros(n), A, bu, bl, sense,
            iter_limit=20 * (n + k) + 1000,
            primal_tol=1e-10,
            time_limit=time_limit,
        )  # fmt: skip
    except Exception as err:  # pragma: no cover - defensive: a backend crash
        return Result("error", "daqp", message=f"daqp raised {err!r}")
    iterations = int(info.get("iterations", 0))
    if flag in (1, 2):
        y = np.asarray(x, dtype=float)
        lam = np.asarray(info["lam"], dtype=float)
        if y.shape != (n,) or lam.shape != (n + k,):
            return Result("error", "daqp", message="daqp's answer has a wrong size")
        return Result("optimal", "daqp", y, lam[n:], iterations)
    if flag == -1:
        return Result("infeasible", "daqp", iterations=iterations)
    return Result("error", "daqp", message=_FLAGS.get(flag, f"exit flag {flag}"))


def solve_lanes(
    rows: Any,
    sv: Any,
    b: Any,
    zero: Any,
    lo: Any,
    up: Any,
    guess: Any,
    chain: bool,
    time_limit: float = 30.0,
) -> tuple[Any, Any, Any, Any]:
    """DAQP on many scaled problems of one robot, pose after pose: column
    entries `sv` (s ne, T) in `rows` (s, ne; -1: none), rows' right-hand
    sides b (k, T), rows of rounding noise `zero` (k, T, left out), bounds
    lo, up (s, T). Each pose starts from `guess` (-1/0/+1 per cable) or,
    with `chain`, from the last solved pose's active bounds.

    Returns y (s, T), the rows' multipliers (k, T), which poses DAQP
    solved (T,) and its iterations (T,).
    """
    import daqp

    s, ne = rows.shape
    k, T = b.shape
    A = np.zeros((T, k, s))
    on = rows >= 0
    r_idx = rows[on]
    c_idx = np.broadcast_to(np.arange(s)[:, None], (s, ne))[on]
    A[:, r_idx, c_idx] = np.asarray(sv).reshape(s, ne, T)[on].T
    A[zero.T > 0.5] = 0.0  # (rows of noise: no constraint, see sense)
    y = np.zeros((s, T))
    lam = np.zeros((k, T))
    ok = np.zeros(T, dtype=bool)
    iterations = np.zeros(T)
    bu = np.concatenate([np.where(np.isfinite(up), up, BIG), b]).T.copy()
    bl = np.concatenate([np.where(np.isfinite(lo), lo, -BIG), b]).T.copy()
    H = np.eye(s)
    f = np.zeros(s)
    codes = None if guess is None else np.asarray(guess)
    for t in range(T):
        sense = np.zeros(s + k, dtype=np.int32)
        sense[s:] = np.where(zero[:, t] > 0.5, 0, 5)
        if zero[:, t].any():  # a row of noise: no constraint at all
            bu[t, s:][zero[:, t] > 0.5] = BIG
            bl[t, s:][zero[:, t] > 0.5] = -BIG
        if codes is not None:
            sense[:s][(codes < 0) & np.isfinite(lo[:, t])] = 3
            sense[:s][(codes > 0) & np.isfinite(up[:, t])] = 1
        try:
            x, _, flag, info = daqp.solve(
                H, f, A[t], bu[t], bl[t], sense,
                iter_limit=20 * (s + k) + 1000, primal_tol=1e-10, time_limit=time_limit,
            )  # fmt: skip
        except Exception:  # pragma: no cover - defensive: a backend crash
            continue
        if flag not in (1, 2):
            continue
        x = np.asarray(x, dtype=float)
        mult = np.asarray(info["lam"], dtype=float)
        if x.shape != (s,) or mult.shape != (s + k,):
            continue
        y[:, t], lam[:, t], ok[t] = x, mult[s:], True
        iterations[t] = int(info.get("iterations", 0))
        if chain:
            size = max(float(np.abs(x).max(initial=0.0)), 1.0)
            at_lo = x - lo[:, t] <= 1e-9 * np.maximum(np.abs(lo[:, t]), size)
            at_up = up[:, t] - x <= 1e-9 * np.maximum(np.abs(up[:, t]), size)
            codes = np.where(at_lo, -1, np.where(at_up, 1, 0))
    return y, lam, ok, iterations
