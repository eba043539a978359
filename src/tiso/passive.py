r"""Passive cables: one rest length for a whole motion.

A passive cable (a turnbuckle, set once) has one rest length :math:`u_i`
for every pose of a motion, so that its force density is fixed by the
pose, :math:`q_i(t) = \kappa_i (1 - u_i / \ell_i(t))`. The motion is then
one QP, in the actuated cables' force densities at every pose and the
passive cables' rest lengths together:

.. math::

    \min \sum_t \tfrac12 q_t^\top R_t q_t \quad\text{s.t.}\quad
    A_t q_t = p_t,\ \text{every bound of every cable at every pose},

with :math:`q_{t,i}` affine in :math:`u_i` for a passive cable. Every
bound of a passive cable is then a bound on its rest length (the
tightest over the poses), and the QP has equality rows plus simple
bounds, like one pose's, only larger: it is built from the poses' own
formulation (:func:`tiso.kernel.formulate` on lanes, the one formulation),
shifted and scaled to unit weights and solved by the sparse backend
(:mod:`tiso.solvers.sparse`), Clarabel where that gives no answer.

The answer is certified by the one certificate, pose by pose
(:func:`tiso.kernel.certify`, each passive cable held at its force
density), and the coupling on top: each passive cable's own bounds at
every pose, and its stationarity, the sum over the poses of its bound
multipliers (:func:`coupling_stationarity`), against that cable's own
terms. An infeasible motion is explained by the one diagnosis
(:func:`tiso.diagnosis.diagnose`) of the coupled QP, its cables named with
their poses.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import kernel as K
from ._typing import FloatArray, IntArray
from .diagnosis import Diagnosis, diagnose, motor_limits
from .engine import entry_rows
from .exceptions import ModelError, listed, require_stiffness
from .plan import Plan, row_slice, work_space
from .solvers import Result, Scaled, active_guess

__all__ = ["Motion", "MotionAnswer", "formulate_motion", "solve_motion"]


@dataclass
class Motion:
    """A motion's poses formulated on lanes by the kernel, scaled: the
    work space (rows of shape (size, T)) and what the coupled QP is built
    from."""

    plan: Plan
    W: tuple[Any, ...]
    out: FloatArray  # (width, T)
    live: np.ndarray  # (T,) bool
    kept: IntArray  # (k,) the plan's kept rows
    rows: IntArray  # (s, ne) each column entry's position among `kept`, -1 none

    @property
    def num_poses(self) -> int:
        """T."""
        return int(self.out.shape[1])


def formulate_motion(plan: Plan, X: FloatArray, ext: FloatArray | None) -> Motion:
    """The kernel's formulation and scaling of every pose of X (T, n, d),
    extra forces `ext` ((n, d), (T, n, d) or None), on lanes."""
    T = X.shape[0]
    nd = plan.robot.num_nodes * plan.robot.dimension
    s, m = plan.num_cables, plan.num_rows
    SI, SF = plan.SI, plan.SF
    W = work_space(plan, T, dense=False)
    WS, WE, WM, WN, WMM, WR, WB = W
    if ext is None:
        el: Any = []
    elif ext.ndim == 2:
        el = ext.reshape(nd).tolist()
    else:
        el = ext.reshape(T, nd).T
    out = np.zeros((K.output_width(s, m), T))
    with np.errstate(all="ignore"):
        status, unique = K.formulate(SI, SF, X.reshape(T, nd).T, el, WS, WE, WM, WN, WR)
        out[row_slice(s, m, K.OUT_ELL)] = WS[K.ELL]
        out[plan.scalars_at + K.UNIQUE] = unique
        live = np.asarray(K.prepare(SI, status, WS, WE, WM, out), dtype=bool)
    kept = np.asarray(SI[K.KEPT][: int(SI[K.SIZES][K.MQ_])], dtype=np.int64)
    return Motion(plan, W, out, live, kept, entry_rows(SI, kept))


@dataclass
class Coupled:
    """The coupled QP of a motion in the kernel's scaled units (S, its
    size sigma divided out), and how its rows and columns map back.

    Columns: every cable's y (= q / dcol) at pose 0, then at pose 1, ...
    (column t s + i). Rows: each pose's kept equilibrium rows (but those of
    rounding noise), then per passive cable i and pose t < T - 1 the
    coupling row u_t,i = u_t+1,i, its rest length the same at both poses,
    u = l - y / g (g = kappa / (dcol l)), times the mean of g.
    """

    S: Scaled
    passive: IntArray
    alpha: FloatArray  # (p, T): y of a passive cable at rest length 0
    g: FloatArray  # (p, T): -dy/du
    lengths: FloatArray  # (p, T)
    pose_rows: IntArray  # (r,) the rows of S that are pose rows ...
    row_pose: IntArray  # (r,) ... their pose
    row_of: IntArray  # (r,) ... and their position among the motion's kept rows


def coupled_qp(motion: Motion, passive: IntArray) -> Coupled:
    """The coupled QP of `motion` with the cables `passive` (indices)
    holding one rest length each."""
    import scipy.sparse as sp  # (here: `import tiso` does not need it)

    plan = motion.plan
    WS, WE, WM = motion.W[0], motion.W[1], motion.W[2]
    s, T = plan.num_cables, motion.num_poses
    ne = motion.rows.shape[1]
    k = motion.kept.size
    passive = np.asarray(passive, dtype=np.int64)
    p = passive.size
    sv = np.asarray(WE[K.SV][: s * ne]).reshape(s, ne, T)
    bs = np.asarray(WM[K.BS][motion.kept])  # (k, T)
    noise = np.asarray(WM[K.ZERO][motion.kept]) >= 0.5  # (k, T)
    los, ups = np.asarray(WS[K.LOS][:s]), np.asarray(WS[K.UPS][:s])
    dcol, ell = np.asarray(WS[K.DCOL][:s]), np.asarray(WS[K.ELL][:s])
    kappa = plan.stiffness[passive]
    alpha = kappa[:, None] / dcol[passive]  # y = alpha - g u
    g = alpha / ell[passive]
    # rows pose by pose, each pose's coupling rows after its own (so that
    # the normal matrix is a narrow band in this order): the equilibrium
    # row r of pose t at t (k + p) + r, the coupling row of passive cable j
    # between poses t and t + 1 at t (k + p) + k + j
    R = motion.rows
    on = np.broadcast_to((R >= 0)[:, :, None], (s, ne, T))
    t_ = np.arange(T)[None, None, :]
    step = k + p
    rows = np.broadcast_to(t_ * step + R[:, :, None], (s, ne, T))[on]
    cols = np.broadcast_to(t_ * s + np.arange(s)[:, None, None], (s, ne, T))[on]
    vals = sv[on]
    b_all = np.zeros(T * step)
    b_all.reshape(T, step)[:, :k] = bs.T
    used = np.zeros((T, step), dtype=bool)
    used[:, :k] = ~noise.T
    # coupling rows: (y_t / g_t - y_t+1 / g_t+1) gm = (l_t - l_t+1) gm
    gm = np.mean(g, axis=1)
    tt = np.arange(T - 1)[None, :]
    i_ = passive[:, None]
    c = (tt * step + k + np.arange(p)[:, None]).ravel()
    rows_c = np.concatenate([c, c])
    cols_c = np.concatenate(
        [np.broadcast_to(tt * s + i_, (p, T - 1)).ravel(),
         np.broadcast_to((tt + 1) * s + i_, (p, T - 1)).ravel()]
    )  # fmt: skip
    vals_c = np.concatenate(
        [(gm[:, None] / g[:, :-1]).ravel(), (-gm[:, None] / g[:, 1:]).ravel()]
    )
    b_all[c] = (gm[:, None] * (ell[passive][:, :-1] - ell[passive][:, 1:])).ravel()
    used.reshape(T * step)[c] = True
    keep = np.flatnonzero(used.reshape(T * step))
    position = np.full(T * step, -1, dtype=np.int64)
    position[keep] = np.arange(keep.size)
    rows, cols = np.concatenate([rows, rows_c]), np.concatenate([cols, cols_c])
    vals = np.concatenate([vals, vals_c])
    rows = position[rows]
    live = rows >= 0
    n_rows = keep.size
    A = sp.csc_array((vals[live], (rows[live], cols[live])), shape=(n_rows, T * s))
    b = b_all[keep]
    lo, up = los.T.reshape(T * s), ups.T.reshape(T * s)
    sigma = max(
        float(np.abs(b).max(initial=0.0)),
        float(np.abs(lo[np.isfinite(lo)]).max(initial=0.0)),
    )
    sigma = sigma if sigma > 0 and np.isfinite(sigma) else 1.0
    S = Scaled(
        A=A, b=b / sigma, lo=lo / sigma, up=up / sigma, P=None,
        kept=np.arange(n_rows), sigma=sigma,
    )  # fmt: skip
    is_pose = keep % step < k
    return Coupled(
        S, passive, alpha, g, ell[passive].copy(), np.flatnonzero(is_pose),
        keep[is_pose] // step, keep[is_pose] % step,
    )  # fmt: skip


@dataclass
class MotionAnswer:
    """The outcome of a motion with passive cables.

    status: "optimal" (every pose's row certified, and the coupling), or
    "infeasible" / "solver_error" for the motion as a whole, with
    `message`. rows (T, width) are the poses' kernel output rows (status OK
    where certified); rest_lengths (p,) the passive cables' one rest
    length each (m, NaN unless optimal).
    """

    status: str
    rows: FloatArray
    rest_lengths: FloatArray
    solver: str = ""
    message: str = ""
    kind: str = ""
    cables: list[str] = field(default_factory=list)
    poses: list[int] = field(default_factory=list)
    iterations: int = 0
    explain: Any = None  # () -> MotionAnswer: the explanation, when first asked

    def explained(self) -> MotionAnswer:
        """This answer with its message, kind, cables and poses filled in
        (the diagnosis of an infeasible motion runs here, once)."""
        if self.explain is not None:
            done = self.explain()
            self.message, self.kind = done.message, done.kind
            self.cables, self.poses = done.cables, done.poses
            self.explain = None
        return self


def check_passive_stiffness(robot: Any, passive: Any) -> None:
    """StiffnessError where a passive cable (indices `passive`) has no
    stiffness: its one rest length holds each pose through its stretch."""
    require_stiffness(
        "a passive cable", robot.cable_names, robot.stiffness, among=passive
    )


def solve_motion(
    plan: Plan,
    X: FloatArray,
    ext: FloatArray | None,
    passive: IntArray,
    *,
    tol: float,
    time_limit: float,
) -> MotionAnswer:
    """The motion X (T, n, d) with the cables `passive` (indices) holding
    one rest length each, solved as one QP and certified (see the module
    docstring); infeasible motions explained by the diagnosis."""
    if not plan.diagonal:
        raise ModelError(
            'passive cables need a diagonal objective ("energy", "2-norm" or'
            " weights of shape (s,)), not a full weight matrix"
        )
    check_passive_stiffness(plan.robot, passive)
    motion = formulate_motion(plan, X, ext)
    o = plan.scalars_at
    nan = np.full(passive.size, np.nan)
    if not motion.live.all():  # (each such pose says why on its own)
        bad = np.flatnonzero(~motion.live).tolist()
        return MotionAnswer(
            "invalid", motion.out.T.copy(), nan, poses=bad,
            message=f"pose(s) {listed(bad)} cannot be formulated",
        )  # fmt: skip
    C = coupled_qp(motion, passive)
    deadline = time.perf_counter() + time_limit
    notes: list[str] = []
    claimed = diagnosed = False
    for name in _order(C):
        left = max(deadline - time.perf_counter(), 1.0)
        res = _backend(name, C, tol, left)
        if res.status == "optimal":
            answer = certify_motion(motion, C, res, tol)
            if answer is not None:
                return answer
            notes.append(f"{res.solver}: answer failed verification")
        elif res.status == "infeasible":
            claimed = True
            if res.extra.get("proven"):
                # detected (the Newton method's Farkas certificate):
                # explained when first read
                return _detected(motion, C, nan, time_limit)
            notes.append(f"{res.solver}: reported infeasible")
        else:
            notes.append(f"{res.solver}: {res.message or res.status}")
        if not diagnosed:  # (the first backend failed: is there an answer?)
            diagnosed = True
            found = diagnose(
                C.S, _column_scale(motion), _by_column(motion, K.ELL), time_limit
            )
            if found is not None and found.significant:
                return _infeasible(motion, C, found, nan)
    rows = motion.out.T.copy()
    rows[:, o + K.STATUS] = float(K.UNSOLVED)
    if claimed:
        notes.append("the diagnosis LP found every bound met to rounding")
    return MotionAnswer(
        "solver_error", rows, nan, message="no solver gave a certified answer for"
        f" the motion with {passive.size} passive cables ({'; '.join(notes)})",
    )  # fmt: skip


#: Coupled QPs of up to this many columns (poses times cables) go to
#: Clarabel first (then the exact finish): on 20 quadruped poses it
#: answers in 0.09 s where the sparse interior point takes 2.5 s to give
#: up on an infeasible one; larger ones go to the sparse backend first
#: (Clarabel needed 200 iterations, 15 s, on 1,000 poses).
CLARABEL_FIRST_COLUMNS = 4000


def _order(C: Coupled) -> list[str]:
    if C.S.num_cables <= CLARABEL_FIRST_COLUMNS:
        return ["clarabel", "sparse"]
    return ["sparse", "clarabel"]


def _backend(name: str, C: Coupled, tol: float, time_limit: float) -> Result:
    """A backend's answer to the coupled QP: the sparse backend, or
    Clarabel made exact by the sparse backend's finish from the bounds it
    is at."""
    from .solvers import clarabel_, sparse  # (scipy.sparse.linalg: when first solved)

    if name == "sparse":
        return sparse.solve(C.S, None, tol, time_limit)
    first = clarabel_.solve(C.S, time_limit)
    if first.status != "optimal" or first.y is None:
        return first
    # (the primal-dual active-set finish: at most POLISH_ROUNDS rounds, where
    # the Newton method from the guess could run to the time limit on a
    # motion Clarabel calls solved that has no answer)
    guess = active_guess(first.y, C.S.lo, C.S.up)
    deadline = time.perf_counter() + time_limit
    exact = sparse.polish(C.S, sparse.Normal(C.S.A), guess, None, tol, deadline)
    exact.solver = "clarabel"
    return exact


def _detected(
    motion: Motion, C: Coupled, nan: FloatArray, time_limit: float
) -> MotionAnswer:
    """An infeasible motion, its explanation (the diagnosis) computed when
    first asked for."""
    rows = motion.out.T.copy()
    rows[:, motion.plan.scalars_at + K.STATUS] = float(K.INFEASIBLE)

    def explain() -> MotionAnswer:
        found = diagnose(
            C.S, _column_scale(motion), _by_column(motion, K.ELL), time_limit
        )
        if found is None:  # (the LP met every bound: no explanation found)
            found = Diagnosis("bounds", significant=False)
        return _infeasible(motion, C, found, nan)

    return MotionAnswer("infeasible", rows, nan, explain=explain)


def _column_scale(motion: Motion) -> FloatArray:
    s = motion.plan.num_cables
    out: FloatArray = np.asarray(motion.W[0][K.DCOL][:s]).T.reshape(-1).copy()
    return out


def _by_column(motion: Motion, field: int) -> FloatArray:
    """A per-cable row of the poses' work (s lanes of T poses: the cables'
    lengths K.ELL, their upper bounds' sources K.SRC) as one value per
    column of the coupled QP, pose after pose (column t s + i)."""
    s = motion.plan.num_cables
    out: FloatArray = np.asarray(motion.W[0][field][:s]).T.reshape(-1).copy()
    return out


def certify_motion(
    motion: Motion, C: Coupled, res: Result, tol: float
) -> MotionAnswer | None:
    """The certified answer of the coupled QP from a backend's (y, lam),
    or None where it does not pass.

    Each passive cable gets one rest length (the mean of the poses' own,
    which the coupling rows hold equal to `tol`, put on a bound where the
    answer is at it); every pose is then judged by the kernel's
    certificate with its passive cables held at their force densities, and
    the coupling by :func:`coupling_stationarity`."""
    assert res.y is not None and res.lam is not None
    plan, S = motion.plan, C.S
    WS, WE, WM = motion.W[0], motion.W[1], motion.W[2]
    T, s, m = motion.num_poses, plan.num_cables, plan.num_rows
    P = C.passive
    y = (S.sigma * res.y).reshape(T, s).T.copy()  # (s, T), the kernel's y
    los, ups = np.array(WS[K.LOS][:s]), np.array(WS[K.UPS][:s])
    # one rest length per passive cable, within the bounds of every pose
    u_t = C.lengths - y[P] / C.g
    with np.errstate(invalid="ignore", divide="ignore"):
        u_lo = np.max((C.alpha - ups[P]) / C.g, axis=1)  # (q <= upper)
        u_hi = np.min((C.alpha - los[P]) / C.g, axis=1)  # (q >= lower)
    u = np.clip(np.mean(u_t, axis=1), u_lo, u_hi)
    # at a bound where a pose's answer is: the kernel's rule (its snap), to
    # the nearer bound where both are that close (then it is at both)
    at = np.zeros((P.size, 2), dtype=bool)  # (at its lower, its upper bound)
    for j in range(P.size):
        near = []
        for side, bound in enumerate((u_lo[j], u_hi[j])):
            if np.isfinite(bound):
                gap = np.abs(C.g[j] * (u_t[j] - bound))
                size = np.maximum(np.abs(y[P[j]]), np.abs(C.alpha[j] - C.g[j] * bound))
                if np.any(gap <= max(0.1 * tol, K.ROUNDING) * size):
                    near.append((float(np.min(gap / np.maximum(size, 1e-300))), bound))
                    at[j, side] = True
        if near:
            u[j] = min(near)[1]
    y[P] = C.alpha - C.g * u[:, None]
    # each passive cable within its own bounds at every pose, to the
    # kernel's rounding (where the bounds cross, no rest length is)
    size = np.maximum(np.abs(y[P]), np.maximum(_finite(los[P]), _finite(ups[P])))
    worst = np.maximum(los[P] - y[P], y[P] - ups[P]) / np.maximum(size, 1e-300)
    if np.any(worst > K.ROUNDING):
        return None
    lam = np.zeros((m, T))
    lam[motion.kept[C.row_of], C.row_pose] = S.sigma * res.lam[C.pose_rows]
    WS[K.Y][:s] = y
    WM[K.ZT][:] = lam
    held_lo, held_up = los[P].copy(), ups[P].copy()
    WS[K.LOS][P] = y[P]
    WS[K.UPS][P] = y[P]
    out = motion.out
    steps = np.full(T, float(res.iterations))
    ok = np.full(T, K.OK)
    with np.errstate(all="ignore"):
        K.certify_answer(
            plan.SI, plan.SF, motion.live, ok, steps, tol, WS[K.Y], WS, WE, WM, out
        )
    WS[K.LOS][P], WS[K.UPS][P] = held_lo, held_up
    o = plan.scalars_at
    if not np.all(out[o + K.STATUS] == K.OK):
        return None
    nu = np.asarray(WS[K.NU][:s])[P]  # -(y + A^T lam): the held cables' own
    at_lo = at[:, 0] | (np.isfinite(u_lo) & (u <= u_lo))
    at_up = at[:, 1] | (np.isfinite(u_hi) & (u >= u_hi))
    if coupling_stationarity(C.g, y[P], nu, at_lo, at_up) > tol:
        return None
    rows = out.T.copy()
    u_at = row_slice(s, plan.num_rows, K.OUT_U).start
    rows[:, u_at + P] = u[None, :]  # (exactly one rest length)
    return MotionAnswer(
        "optimal", rows, u, solver=res.solver, iterations=res.iterations
    )


def _finite(v: FloatArray) -> FloatArray:
    out: FloatArray = np.abs(np.where(np.isfinite(v), v, 0.0))
    return out


def coupling_stationarity(
    g: FloatArray,
    y: FloatArray,
    nu: FloatArray,
    at_lo: np.ndarray,
    at_up: np.ndarray,
) -> float:
    r"""The coupling's stationarity: largest over the passive cables of the
    wrong part of mu_i = -sum_t g_t,i nu_t,i, the multiplier of the rest
    length's own bounds (nu_t,i the cable's multiplier at pose t where it
    is held at its force density: -(y + A^T lam)), against the cable's own
    terms sum_t g_t,i (|y| + |A^T lam|). mu must be <= 0 where the rest
    length is at its lower bound (`at_lo`, shape (p,)), >= 0 at its upper
    (`at_up`), may be anything at both (a range narrower than the
    rounding), and 0 between."""
    mu = -np.sum(g * nu, axis=1)
    scale = np.sum(g * (np.abs(y) + np.abs(nu + y)), axis=1)
    wrong = np.where(
        at_lo & at_up,
        0.0,
        np.where(
            at_lo,
            np.maximum(mu, 0.0),
            np.where(at_up, np.maximum(-mu, 0.0), np.abs(mu)),
        ),
    )
    return float(np.max(wrong / np.maximum(scale, 1e-300), initial=0.0))


def _infeasible(
    motion: Motion, C: Coupled, found: Diagnosis, nan: FloatArray
) -> MotionAnswer:
    """The motion's InfeasibleError message from the diagnosis of its
    coupled QP: the kind, and the (pose, cable) pairs of one smallest
    relaxation with their amounts in N."""
    plan = motion.plan
    names = plan.robot.cable_names
    s, o = plan.num_cables, plan.scalars_at
    rows = motion.out.T.copy()
    rows[:, o + K.STATUS] = float(K.INFEASIBLE)
    passive = [names[i] for i in C.passive]
    head = (
        f"the motion cannot be held with {len(passive)} passive cable(s)"
        f" ({listed(passive)}), each at one rest length for all"
        f" {motion.num_poses} poses"
    )
    advice = (
        " Actuate more cables (`tiso choose-actuated`, in Python"
        " tiso.choose_actuated, suggests a set), relax"
        " those bounds, or change the motion."
    )
    if found.kind == "equilibrium":
        advice = (
            " No bound is involved: these passive cables cannot all keep one rest"
            " length through the motion (they fix forces that the actuated cables"
            " cannot balance). Actuate some of them (`tiso choose-actuated`, in"
            " Python tiso.choose_actuated, suggests a set), or change the motion."
        )
        pose_rows = set(C.pose_rows.tolist())
        at = sorted({int(C.row_pose[np.searchsorted(C.pose_rows, r)])
                     for r in found.indices.tolist() if r in pose_rows})  # fmt: skip
        where = (  # (all poses: the sentence says so)
            f" (the loads unbalanced at pose(s) {listed(at)})"
            if at and len(at) < motion.num_poses
            else ""
        )
        msg = (
            f"{head}: no cable forces, of any sign, balance the loads with the"
            f" passive cables' rest lengths the same at every pose{where}." + advice
        )
        return MotionAnswer(
            "infeasible", rows, nan, message=msg, kind="equilibrium", poses=at
        )
    lengths = _by_column(motion, K.ELL)
    worst: dict[str, tuple[float, int, list[int]]] = {}  # cable: (N, pose, poses)
    for col, amount in zip(
        found.indices.tolist(), found.amounts.tolist(), strict=False
    ):
        t, i = divmod(int(col), s)
        newtons = amount * lengths[col]
        most, most_at, seen = worst.get(names[i], (0.0, t, []))
        seen.append(t)
        worst[names[i]] = (
            (newtons, t, seen) if newtons > most else (most, most_at, seen)
        )
    cables = list(worst)  # (largest first, as the diagnosis lists them)
    poses = sorted({t for _, _, seen in worst.values() for t in seen})
    pairs = [
        f"{name!r} by up to {most:.3g} N (pose {at}"
        + (f"; {len(where)} poses in all)" if len(where) > 1 else ")")
        for name, (most, at, where) in worst.items()
    ]
    shown = listed(pairs)
    motors = ""
    if found.kind == "min_force_density":
        what = "below their minimum force density, or push"
    else:
        # each cable's upper bound at every pose where it must go beyond it:
        # the minimum rest length or the tension limit (K.cable_bounds'
        # source); its motor is named where the tension limit is one of them
        index = {name: i for i, name in enumerate(names)}
        sources = _by_column(motion, K.SRC)
        source = {
            c: {int(sources[t * s + index[c]]) for t in worst[c][2]} for c in cables
        }
        limit = {1: "the minimum rest length", 2: "the tension limit"}
        kinds = set().union(*source.values())
        what = "beyond their upper limit (" + (
            limit[kinds.pop()] if len(kinds) == 1 and kinds <= {1, 2}
            else "minimum rest length or tension limit"
        ) + ")"  # fmt: skip
        at_tension = [index[c] for c in cables if 2 in source[c]]
        motors = motor_limits(plan.robot, at_tension, plan.max_tension)
    msg = (
        f"{head}: cable(s) {listed(cables)} would have to go {what}"
        f" (one smallest relaxation, counted in tension: {shown})." + motors + advice
    )
    return MotionAnswer(
        "infeasible",
        rows,
        nan,
        message=msg,
        kind=found.kind,
        cables=cables,
        poses=poses,
    )
