"""Why a pose has no valid tensions: the one diagnosis of an infeasible QP.

A pose is *detected* infeasible cheaply: conflicting bounds are seen at
once, and a dual iterate of the kernel's Newton method is a Farkas
certificate for most others (:func:`tiso.kernel.farkas`). This module
*explains* it, by one linear program, solved by HiGHS through
:func:`scipy.optimize.linprog`, dense or sparse alike: with t >= 0 the
relaxation of each cable's bound (weighted by the cable's length, so that
relaxations count in newtons),

* LP1: min sum_i c_i t_i over A x = b, x + t >= l (the upper bounds left
  out): can the minimum force densities be met at all?
* LP2: min sum_i c_i t_i over A x = b, l <= x <= u + t: which upper
  bounds (a minimum rest length or a tension limit) must give way?

The amount of each relaxation is how far the LP's point x crosses the
bound (HiGHS meets x - t <= u only to its feasibility tolerance, so t can
hide a small one), and the LPs are solved to HiGHS's tightest tolerances
(1e-10; at its default, 1e-7, a relaxation of 1e-8 could move into another
cable's lower bound, unseen). A relaxation counts where it is more than the bounds'
rounding (the certificate's: :data:`tiso.kernel.ROUNDING` of the cable's
size, see :func:`significant`), however small next to `tol`: whether a
pose infeasible by so little is solved after all, its answer met to `tol`
on every row, is the certificate's to judge (:func:`tiso.solve.decided`
certifies the answer at the relaxation, or raises). The cables are those
of one smallest relaxation; an LP with no solution at all means that no
cable forces, of any sign, balance the loads. The explanation is computed
when first asked for (:class:`tiso.InfeasibleError` computes its message
lazily), so that a trajectory or a map with many infeasible poses costs
detection only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._typing import FloatArray, IntArray
from .kernel import ROUNDING
from .solvers import Scaled

__all__ = ["Diagnosis", "diagnose", "motor_limits", "significant"]

KINDS = ("equilibrium", "bounds_conflict", "min_force_density", "bounds")
#: HiGHS's feasibility tolerances for the LPs (its tightest; the scaled
#: problem's terms are of order 1).
LP_TOL = 1e-10


@dataclass
class Diagnosis:
    """What cannot be met: the kind (see :data:`KINDS`), the cables (for
    "equilibrium": the rows, worst first) and the relaxation of each in
    N/m (one smallest set; empty for the other kinds).

    `significant` is False where the relaxations are within the bounds'
    rounding (:func:`significant`): the LP met every bound to rounding, so
    that this is no proof of infeasibility, only the largest relaxations.
    """

    kind: str
    indices: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    amounts: FloatArray = field(default_factory=lambda: np.zeros(0))
    significant: bool = True


def diagnose(
    S: Scaled, d: FloatArray, lengths: FloatArray, time_limit: float = 30.0
) -> Diagnosis | None:
    """Explain the scaled problem S (y = q / (d sigma)): the kind, and the
    cables of one smallest relaxation with their amounts; None where the
    LPs' point meets every bound. Relaxations within the bounds' rounding
    come marked not significant: the certificate's bounds are met, and
    they stand only as the explanation of a pose a Farkas certificate
    proved infeasible."""
    conflict = np.flatnonzero(S.lo > S.up)
    if conflict.size:
        return Diagnosis("bounds_conflict", conflict.astype(np.int64))
    relax = lengths * d
    c = (
        relax / relax.max()
        if np.all(np.isfinite(relax)) and relax.max() > 0
        else np.ones_like(d)
    )
    n = S.num_cables
    status1, z1 = _relaxation(S, False, c, time_limit)
    if status1 == 2:
        rows = _unbalanced_rows(S)
        if rows.size:  # (LP1 is feasible wherever A x = b is: x free, t large)
            return Diagnosis("equilibrium", rows)
    tiny = None
    if status1 == 0 and z1 is not None:
        r = _crossed(S, False, z1[:n])
        idx = significant(z1[:n], r, S.lo, S.up)
        if idx.size:
            return Diagnosis("min_force_density", idx, r[idx] * d[idx] * S.sigma)
        tiny = ("min_force_density", r)
    status2, z2 = _relaxation(S, True, c, time_limit)
    if status2 == 2 and status1 != 0:  # (else LP1 met every lower bound, LP2's are met)
        rows = _unbalanced_rows(S)
        if rows.size:
            return Diagnosis("equilibrium", rows)
    if status2 == 0 and z2 is not None:
        r = _crossed(S, True, z2[:n])
        idx = significant(z2[:n], r, S.lo, S.up)
        if idx.size:
            return Diagnosis("bounds", idx, r[idx] * d[idx] * S.sigma)
        if np.isfinite(S.up).any():
            tiny = ("bounds", r)
    if tiny is not None:  # within rounding: the largest relaxations
        kind, r = tiny
        idx = largest_first(r, np.flatnonzero(r > 0))
        if idx.size:
            amounts = r[idx] * d[idx] * S.sigma
            return Diagnosis(kind, idx, amounts, significant=False)
    return None


def significant(
    x: FloatArray, r: FloatArray, lo: FloatArray, up: FloatArray
) -> IntArray:
    """The relaxations r of x's bounds (lo, up) that are more than the
    bounds' rounding, largest first (ties to 9 digits in cable order).

    The rule is the certificate's (:func:`tiso.kernel.certify`: a cable
    within :data:`~tiso.kernel.ROUNDING` of its size of a bound is at it):
    r_i counts above ROUNDING times the cable's size, the largest of |x_i|
    and its finite bounds, with a floor at 1e-3 of the largest |x| (as the
    kernel's active-bound labels have) so that a cable near zero is not
    named for the LP's rounding. One more is the LP's own noise and is not
    named: a crossing within the rounding of the largest one (the LP's point
    carries the rounding of its relaxations, which are among its unknowns)
    and within the LPs' tolerance (:data:`LP_TOL`) of its cable's size (or
    its cable near zero, below the floor).
    (Beside crossings of 0.037, one of 1.5e-14, 1.8e-12 of its cable, was
    named on one route and not on another.) Whether a pose infeasible by
    more is solved after all, to `tol` on every row, is the certificate's
    to judge.
    """
    size = np.maximum(np.abs(x), np.abs(np.where(np.isfinite(lo), lo, 0.0)))
    size = np.maximum(size, np.abs(np.where(np.isfinite(up), up, 0.0)))
    floor = 1e-3 * float(np.abs(x).max(initial=0.0))
    near_zero = size <= floor  # (a cable near zero: its own size says nothing)
    noise = (r <= ROUNDING * r.max(initial=0.0)) & ((r <= LP_TOL * size) | near_zero)
    counts = (r > ROUNDING * np.maximum(size, floor)) & ~noise
    return largest_first(r, np.flatnonzero(counts))


def largest_first(v: FloatArray, idx: IntArray) -> IntArray:
    """The indices `idx` by v, largest first; ties (to 9 digits) in index order."""
    if idx.size == 0:
        return idx.astype(np.int64)
    key = np.round(v[idx] / v[idx].max(), 9)
    out: IntArray = idx[np.lexsort((idx, -key))].astype(np.int64)
    return out


def _crossed(S: Scaled, upper: bool, x: FloatArray) -> FloatArray:
    """How far the LP's point x crosses each bound that its LP relaxes (the
    upper bounds in LP2, the lower in LP1), 0 where it does not: read from
    x itself, not from t, which HiGHS meets only to its feasibility
    tolerance, so that a smaller relaxation can hide in x."""
    with np.errstate(invalid="ignore"):
        gap = x - S.up if upper else S.lo - x
    out: FloatArray = np.where(np.isfinite(gap) & (gap > 0), gap, 0.0)
    return out


def _relaxation(
    S: Scaled, upper: bool, c: FloatArray, time_limit: float
) -> tuple[int, FloatArray | None]:
    """(status, z) of LP1 (`upper` False) or LP2: status as linprog's (0
    optimal, z = (x, t); 2 infeasible; others: z None)."""
    import scipy.optimize
    import scipy.sparse as sp

    n = S.num_cables
    k = S.A.shape[0]
    eye = sp.eye(n, format="csr")
    A_eq = sp.hstack([sp.csr_array(S.A), sp.csr_array((k, n))], format="csr")
    cost = np.concatenate([np.zeros(n), c])
    if not upper:  # x + t >= lb
        A_ub = sp.hstack([-eye, -eye], format="csr")
        b_ub = -np.where(np.isfinite(S.lo), S.lo, -1e30)
        bounds = [(None, None)] * n + [(0, None)] * n
    else:  # x - t <= ub, x >= lb
        A_ub = sp.hstack([eye, -eye], format="csr")
        b_ub = np.where(np.isfinite(S.up), S.up, 1e30)
        bounds = [(lo if np.isfinite(lo) else None, None) for lo in S.lo] + [
            (0, None)
        ] * n
    options: dict[str, Any] = {
        "time_limit": time_limit,
        "primal_feasibility_tolerance": LP_TOL,
        "dual_feasibility_tolerance": LP_TOL,
    }
    for presolve in (True, False):
        # HiGHS's presolve can end in "unknown" (scipy's status 4) where the
        # equilibrium rows are dependent but consistent (a bar's moment about
        # its own axis, in 3D); without presolve it solves them
        res: Any = scipy.optimize.linprog(
            cost,
            A_ub=A_ub,
            b_ub=b_ub,
            A_eq=A_eq,
            b_eq=S.b,
            bounds=bounds,
            method="highs",
            options={**options, "presolve": presolve},
        )
        if res.status not in (3, 4):  # (unbounded or unknown: impossible here)
            break
    if res.status == 0:
        return 0, np.asarray(res.x, dtype=float)
    return int(res.status), None


def _unbalanced_rows(S: Scaled) -> IntArray:
    """The rows (equilibrium row numbers) of A y = b that no y satisfies,
    worst first, ties (to 9 digits) in row order: where the least-squares
    solution leaves a residual. (The least-squares solvers, lsqr sparse and
    lstsq dense, differ in their last bits: rows off by the same amount
    would otherwise come in either order.)"""
    import scipy.sparse as sp

    if sp.issparse(S.A):
        import scipy.sparse.linalg

        y = scipy.sparse.linalg.lsqr(S.A, S.b, atol=1e-14, btol=1e-14)[0]
    else:
        y = np.linalg.lstsq(S.A, S.b, rcond=None)[0]
    r = np.abs(S.A @ y - S.b)
    size = max(float(np.abs(S.b).max(initial=0.0)), 1e-300)
    bad = np.flatnonzero(r > 1e-9 * size)
    bad = bad[np.argsort(S.kept[bad], kind="stable")]  # (in row order)
    out: IntArray = S.kept[bad[largest_first(r[bad], np.arange(bad.size))]]
    return out.astype(np.int64)


def motor_limits(robot: Any, cables: Any, max_tension: FloatArray) -> str:
    """Which of `cables` (indices) have their motor's torque limit, tau gear
    / r, as their tension limit (`max_tension`, N, as resolved), with the
    numbers, in a sentence for a message; empty where none has."""
    groups: dict[str, list[str]] = {}  # (cables whose motors are alike: once)
    for i in list(cables)[:6]:
        cable = robot.cables[i]
        motor = cable.actuator
        if motor is None or motor.max_torque is None:
            continue
        if motor.tension_limit > max_tension[i]:  # (its own limit is lower)
            continue
        limit = (
            f"max_torque {motor.max_torque:.4g} N m x gear ratio"
            f" {motor.gear_ratio:.4g} / spool radius {motor.spool_radius:.4g} m"
            f" = {motor.tension_limit:.4g} N"
        )
        groups.setdefault(limit, []).append(repr(cable.name))
    if not groups:
        return ""
    parts = [
        f"{', '.join(names)}: {'each ' if len(names) > 1 else ''}{limit}"
        for limit, names in groups.items()
    ]
    return f" The tension limit is the motor's torque limit for {'; '.join(parts)}."
