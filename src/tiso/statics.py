r"""The paper's matrices, external loads and the pinned-node pre-solve.

Two routes build the equilibrium constraint :math:`A_b q_s = p_b`:

* :func:`statics_matrices` forms every matrix of the paper (sec. III) and
  multiplies them literally, :math:`A_f = K W_f A H`,
  :math:`A_m = K W_f B A H` (2D: :math:`\tilde K W B A H`). It is for
  inspection and for teaching.
* :func:`balance_matrix` assembles the same rows directly from the cable
  vectors, in O(s) work, optionally taking each body's moment balance about a
  point of that body (row-equivalent to the paper's moment about the world
  origin, and far better conditioned on long chains). The solver uses this.

Sign convention (the paper's): for member i between nodes j < k,
``C[i, j] = +1`` and ``C[i, k] = -1``. ``p`` is the external force acting on
the nodes, stacked by axis, and a positive force density is tension.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._typing import FloatArray
from .exceptions import InfeasibleError, ModelError, ReactionsNotUniqueWarning
from .model import Robot

__all__ = [
    "StaticsMatrices",
    "balance_matrix",
    "bar_removal_matrix",
    "compounding_matrix",
    "connectivity_matrix",
    "equilibrium_matrix",
    "external_loads",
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
    P = external_loads(robot, X)[0]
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


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise cross product; in 2D the scalar z-component, shape (k, 1)."""
    if a.shape[1] == 2:
        return (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])[:, None]
    return np.column_stack(
        [
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        ]
    )


def balance_matrix(
    robot: Robot,
    X: FloatArray,
    P: FloatArray,
    *,
    moment_points: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    r"""Assemble :math:`A_b` and :math:`p_b` directly from the cable vectors.

    Row order is the paper's: every balanced body's force along x, then y,
    (then z), then the moments (2D: one per body; 3D: all Mx, all My, all Mz).

    Parameters
    ----------
    robot : Robot
    X : ndarray, shape (n, d)
        Node coordinates in m.
    P : ndarray, shape (n, d)
        External force on every node in N.
    moment_points : ndarray, shape (b, d), optional
        The point of each balanced body about which its moments are taken;
        default the world origin (the paper's choice).

    Returns
    -------
    A_b : ndarray, shape (3b or 6b, s)
    p_b : ndarray, shape (3b or 6b,)
    """
    d = robot.dimension
    free = robot.free_bodies
    b = free.size
    row_of_body = np.full(robot.num_bodies, -1)
    row_of_body[free] = np.arange(b)
    body = row_of_body[robot.body_of_node]  # -1 for anchored nodes
    c = np.zeros((b, d)) if moment_points is None else moment_points
    j, k = robot.cable_nodes[:, 0], robot.cable_nodes[:, 1]
    delta = X[j] - X[k]  # (s, d): the node-j column of A is +delta, node k -delta
    s = delta.shape[0]
    nm = 1 if d == 2 else 3
    A_f = np.zeros((d, b, s))
    A_m = np.zeros((nm, b, s))
    cols = np.arange(s)
    for ends, sign in ((j, 1.0), (k, -1.0)):
        bj = body[ends]
        keep = bj >= 0
        bk, ck = bj[keep], cols[keep]
        f = sign * delta[keep]
        A_f[:, bk, ck] += f.T
        A_m[:, bk, ck] += _cross(X[ends[keep]] - c[bk], f).T
    kept = body >= 0
    p_f = np.zeros((d, b))
    p_m = np.zeros((nm, b))
    np.add.at(p_f.T, body[kept], P[kept])
    np.add.at(p_m.T, body[kept], _cross(X[kept] - c[body[kept]], P[kept]))
    A_b = np.vstack([A_f.reshape(d * b, s), A_m.reshape(nm * b, s)])
    return A_b, np.concatenate([p_f.reshape(-1), p_m.reshape(-1)])


def body_points(robot: Robot, X: FloatArray) -> FloatArray:
    """A point on each balanced body (the mean of its nodes), shape (b, d)."""
    row = np.full(robot.num_bodies, -1)
    row[robot.free_bodies] = np.arange(robot.free_bodies.size)
    body = row[robot.body_of_node]
    kept = body >= 0
    sums = np.zeros((robot.free_bodies.size, X.shape[1]))
    np.add.at(sums, body[kept], X[kept])
    return sums / robot.eta[:, None]


def gravity_loads(robot: Robot) -> FloatArray:
    """Gravity m_j g on every node in N, shape (n, d)."""
    return robot.node_masses[:, None] * robot.gravity_vector[None, :]


def external_loads(
    robot: Robot, X: FloatArray, extra: FloatArray | None = None
) -> tuple[FloatArray, bool | None]:
    """All external forces on the nodes in N: gravity, the robot's loads,
    `extra` (shape (n, d), already checked) and the pre-solved reactions at
    pinned nodes.

    Returns
    -------
    P : ndarray, shape (n, d)
    reactions_unique : bool or None
        Whether the pinned reactions were unique; None without pinned nodes.
    """
    P = gravity_loads(robot) + robot.load_vectors
    if extra is not None:
        P = P + extra
    if not robot.pinned_nodes.size:
        return P, None
    R, unique = pinned_reactions(robot, X, P)
    return P + R, unique


def pinned_reactions(
    robot: Robot, X: FloatArray, P_ext: FloatArray
) -> tuple[FloatArray, bool]:
    r"""Reaction forces at the pinned nodes that balance the whole robot.

    Solves :math:`G r = b` (paper eqn. for pre-solving at pinned joints): the
    reactions plus the external loads `P_ext` have zero total force and zero
    total moment. With ``robot.frictionless`` each reaction acts only against
    gravity; ``robot.equal_reactions`` makes groups of reactions equal. When
    the reactions are not unique the minimum-norm solution is used and a
    :class:`ReactionsNotUniqueWarning` says so.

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
    d = robot.dimension
    pins = robot.pinned_nodes
    v = pins.size
    # moments about the pins' centre: the same equations, well conditioned far
    # from the world origin
    centre = X[pins].mean(axis=0)
    Xv = X[pins] - centre
    if robot.frictionless:
        g = robot.gravity_vector
        if not np.any(g):
            raise ModelError("frictionless pinned nodes need gravity to define 'up'")
        up = -g / np.linalg.norm(g)
        basis = up[None, :]  # each reaction is rho_k * up
    else:
        basis = np.eye(d)
    nb = basis.shape[0]
    # unknowns rho (v, nb); reaction r_k = rho_k @ basis
    Gf = np.zeros((d, v * nb))
    Gm = np.zeros((1 if d == 2 else 3, v * nb))
    for k in range(v):
        for a in range(nb):
            col = k * nb + a
            Gf[:, col] = basis[a]
            Gm[:, col] = _cross(Xv[k : k + 1], basis[a : a + 1])[0]
    rhs = np.concatenate([-P_ext.sum(axis=0), -_cross(X - centre, P_ext).sum(axis=0)])
    rows = [Gf, Gm]
    rhs_rows = [rhs]
    pos = {int(p): i for i, p in enumerate(pins)}
    for group in robot.reaction_groups:
        first = pos[group[0]]
        for other in group[1:]:
            E = np.zeros((nb, v * nb))
            E[:, first * nb : (first + 1) * nb] = np.eye(nb)
            E[:, pos[other] * nb : (pos[other] + 1) * nb] = -np.eye(nb)
            rows.append(E)
            rhs_rows.append(np.zeros(nb))
    G = np.vstack(rows)
    rhs_all = np.concatenate(rhs_rows)
    rho, _, rank, _ = np.linalg.lstsq(G, rhs_all, rcond=None)
    residual = G @ rho - rhs_all
    scale = max(
        float(np.abs(rhs_all).max(initial=0.0)),
        float(np.abs(G).max() * np.abs(rho).max(initial=0.0)),
        1e-300,
    )
    if np.abs(residual).max(initial=0.0) > 1e-9 * scale:
        names = ", ".join(robot.node_names[p] for p in pins)
        remedies = ["pin more nodes", "spread them out"]
        if robot.frictionless:
            remedies.append("allow friction")
        if robot.reaction_groups:
            remedies.append("drop or change equal_reactions")
        raise InfeasibleError(
            f"the pinned nodes ({names}) cannot balance the loads: no reactions"
            f"{' against gravity' if robot.frictionless else ''}"
            f"{' with the equal_reactions groups' if robot.reaction_groups else ''} give zero"
            f" total force and moment (residual {np.abs(residual).max():.3g});"
            f" {', '.join(remedies[:-1])} or {remedies[-1]}",
            kind="reactions",
        )
    unique = rank == G.shape[1]
    if not unique:
        warnings.warn(
            f"the reactions at the {v} pinned nodes are not unique ({rank} independent"
            f" equations for {G.shape[1]} unknowns); the minimum-norm reactions are used."
            " Add equal_reactions or frictionless to make them unique.",
            ReactionsNotUniqueWarning,
            stacklevel=3,
        )
    R = np.zeros_like(P_ext)
    R[pins] = rho.reshape(v, nb) @ basis
    return R, bool(unique)
