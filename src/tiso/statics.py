r"""The paper's matrices, gravity and the pinned-node pre-solve.

:func:`statics_matrices` forms every matrix of the paper (sec. III) and
multiplies them literally, :math:`A_f = K W_f A H`,
:math:`A_m = K W_f B A H` (2D: :math:`\tilde K W B A H`): for inspection and
for teaching. The solver assembles the same rows directly from the cable
vectors, in O(s) work, with each body's moments about a point of that body
(row-equivalent to the paper's moment about the world origin, and far
better conditioned on long chains): :func:`tiso.kernel.formulate`, which
:func:`tiso.build_inverse_statics` shows as a :class:`~tiso.StaticsProblem`.

Sign convention (the paper's): for member i between nodes j < k,
``C[i, j] = +1`` and ``C[i, k] = -1``. ``p`` is the external force acting on
the nodes, stacked by axis, and a positive force density is tension.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import kernel as K
from ._typing import FloatArray
from .model import Robot
from .plan import plan_for, work_space
from .problem import reactions_error, warn_not_unique

__all__ = [
    "StaticsMatrices",
    "bar_removal_matrix",
    "compounding_matrix",
    "connectivity_matrix",
    "equilibrium_matrix",
    "gravity_loads",
    "moment_arm_matrix",
    "paper_matrices",
    "pinned_reactions",
    "selection_matrix",
    "statics_matrices",
]


def connectivity_matrix(robot: Robot) -> FloatArray:
    """C, shape (m, n): cables first, then bars, +1 at the lower node index."""
    pairs = np.vstack([robot.cable_nodes, robot.bar_nodes])
    C = np.zeros((pairs.shape[0], robot.num_nodes))
    rows = np.arange(pairs.shape[0])
    C[rows, pairs.min(axis=1)] = 1.0
    C[rows, pairs.max(axis=1)] = -1.0
    return C


def bar_removal_matrix(s: int, r: int) -> FloatArray:
    """H = [I_s; 0_(r x s)], shape (s + r, s)."""
    return np.vstack([np.eye(s), np.zeros((r, s))])


def selection_matrix(w: ArrayLike) -> FloatArray:
    """W, the rows of I_n where w is 1, shape (h, n) (anchor removal)."""
    w = np.asarray(w, dtype=bool)
    W: FloatArray = np.eye(w.size)[w]
    return W


def compounding_matrix(eta: ArrayLike, d: int) -> tuple[FloatArray, FloatArray]:
    """K_tilde (b x sum eta, block rows of ones) and K = I_d kron K_tilde."""
    eta = np.asarray(eta, dtype=int)
    K_tilde = np.zeros((eta.size, int(eta.sum())))
    start = 0
    for k, e in enumerate(eta):
        K_tilde[k, start : start + e] = 1.0
        start += e
    K = np.kron(np.eye(d), K_tilde).astype(np.float64)
    return K_tilde, K


def equilibrium_matrix(C: FloatArray, X: FloatArray) -> FloatArray:
    """A = [C^T diag(C x); C^T diag(C y); (C^T diag(C z))], shape (d n, m).

    Parameters
    ----------
    C : ndarray, shape (m, n)
    X : ndarray, shape (n, d)
        Node coordinates in m.
    """
    return np.vstack([C.T * (C @ X[:, a]) for a in range(X.shape[1])])


def moment_arm_matrix(X: FloatArray) -> FloatArray:
    """B: 2D [-diag(y), diag(x)], shape (n, 2n); 3D the skew blocks, (3n, 3n).

    For a force vector F stacked by axis, ``B @ F`` is each node's moment
    r x F about the world origin.
    """
    n, d = X.shape
    D = [np.diag(X[:, a]) for a in range(d)]
    if d == 2:
        return np.hstack([-D[1], D[0]])
    Z = np.zeros((n, n))
    x, y, z = D
    return np.block([[Z, -z, y], [z, Z, -x], [-y, x, Z]])


@dataclass(frozen=True)
class StaticsMatrices:
    """Every matrix of the paper for one pose (moments about the world origin).

    Attributes
    ----------
    C : ndarray, shape (m, n)
    H : ndarray, shape (m, s)
    W : ndarray, shape (h, n)
    K_tilde : ndarray, shape (b, h)
    K : ndarray, shape (d b, d h)
    B : ndarray, shape (n, 2n) in 2D or (3n, 3n) in 3D
    A : ndarray, shape (d n, m)
    A_f, A_m : ndarray, shapes (d b, s) and (b or 3b, s)
    A_b : ndarray, shape (3b or 6b, s)
    p : ndarray, shape (d n,)
        External loads stacked by axis, in N (gravity, loads, reactions).
    p_f, p_m, p_b : ndarray
    coordinates : ndarray, shape (n, d), in m
    lengths : ndarray, shape (s,), in m
    """

    C: FloatArray
    H: FloatArray
    W: FloatArray
    K_tilde: FloatArray
    K: FloatArray
    B: FloatArray
    A: FloatArray
    A_f: FloatArray
    A_m: FloatArray
    A_b: FloatArray
    p: FloatArray
    p_f: FloatArray
    p_m: FloatArray
    p_b: FloatArray
    coordinates: FloatArray
    lengths: FloatArray


def statics_matrices(robot: Robot, pose: Any) -> StaticsMatrices:
    """Form the paper's matrices for one pose, by the paper's own products.

    Examples
    --------
    >>> import tiso
    >>> ex = tiso.load_example("spine2d-single")
    >>> M = tiso.statics_matrices(ex.robot, ex.poses[0])
    >>> M.C.shape, M.A_b.shape, int(np.linalg.matrix_rank(M.A_b))
    ((10, 8), (6, 4), 3)
    """
    X = robot.node_coordinates(pose)
    P = gravity_loads(robot) + robot.load_vectors
    if robot.pinned_nodes.size:
        P = P + pinned_reactions(robot, X, P)[0]
    return paper_matrices(
        connectivity_matrix(robot), X, P, robot.free_nodes, robot.eta, robot.num_cables
    )


def paper_matrices(
    C: FloatArray, X: FloatArray, P: FloatArray, w: ArrayLike, eta: ArrayLike, s: int
) -> StaticsMatrices:
    """The paper's matrices from plain arrays, by the paper's own products.

    Parameters
    ----------
    C : ndarray, shape (m, n)
        Connectivity, cables first.
    X : ndarray, shape (n, d)
        Node coordinates in m.
    P : ndarray, shape (n, d)
        External nodal forces in N.
    w : array-like of 0/1, shape (n,)
        0 for anchor nodes.
    eta : array-like of int, shape (b,)
        Nodes per balanced body (the kept nodes, in order).
    s : int
        Number of cables.
    """
    d = X.shape[1]
    H = bar_removal_matrix(s, C.shape[0] - s)
    W = selection_matrix(w)
    K_tilde, K = compounding_matrix(eta, d)
    W_f = np.kron(np.eye(d), W)
    A = equilibrium_matrix(C, X)
    B = moment_arm_matrix(X)
    p = P.T.reshape(-1)
    A_f = K @ W_f @ A @ H
    p_f = K @ W_f @ p
    if d == 2:
        A_m = K_tilde @ W @ B @ A @ H
        p_m = K_tilde @ W @ B @ p
    else:
        A_m = K @ W_f @ B @ A @ H
        p_m = K @ W_f @ B @ p
    lengths = np.linalg.norm(
        np.column_stack([H.T @ C @ X[:, a] for a in range(d)]), axis=1
    )
    return StaticsMatrices(
        C=C,
        H=H,
        W=W,
        K_tilde=K_tilde,
        K=K,
        B=B,
        A=A,
        A_f=A_f,
        A_m=A_m,
        A_b=np.vstack([A_f, A_m]),
        p=p,
        p_f=p_f,
        p_m=p_m,
        p_b=np.concatenate([p_f, p_m]),
        coordinates=X,
        lengths=lengths,
    )


def gravity_loads(robot: Robot) -> FloatArray:
    """Gravity m_j g on every node in N, shape (n, d)."""
    return robot.node_masses[:, None] * robot.gravity_vector[None, :]


def pinned_reactions(
    robot: Robot, X: FloatArray, P_ext: FloatArray
) -> tuple[FloatArray, bool]:
    r"""Reaction forces at the pinned nodes that balance the whole robot.

    Solves :math:`G r = b` (paper eqn. for pre-solving at pinned joints): the
    reactions plus the external loads `P_ext` have zero total force and zero
    total moment. With ``robot.frictionless`` each reaction acts only against
    gravity; ``robot.equal_reactions`` makes groups of reactions equal. When
    the reactions are not unique the minimum-norm solution is used and a
    :class:`ReactionsNotUniqueWarning` says so. This is the computation every
    solve makes (:func:`tiso.kernel.pinned_reactions`).

    Returns
    -------
    R : ndarray, shape (n, d)
        Reactions in N, zero at nodes that are not pinned.
    unique : bool

    Raises
    ------
    InfeasibleError
        If no reactions at the pinned nodes can balance the loads (kind
        ``"reactions"``).
    """
    X = np.asarray(X, dtype=float)
    P = np.asarray(P_ext, dtype=float)
    if not robot.pinned_nodes.size:
        return np.zeros_like(P), True
    plan = plan_for(robot, objective="2-norm")
    W = work_space(plan, None)
    loads = [float(v) for v in P.ravel()]
    balanced, unique = K.pinned_reactions(
        plan.SI, plan.SF, [float(v) for v in X.ravel()], loads, W[5]
    )
    if not balanced:
        raise reactions_error(robot, X)
    if unique != 1.0:
        warn_not_unique(plan, W, stacklevel=3)
    R: FloatArray = np.asarray(loads).reshape(P.shape) - P
    return R, bool(unique == 1.0)
