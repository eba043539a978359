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

import functools
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._typing import FloatArray, IntArray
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
    """Cross product over the last axis; in 2D the z-component, shape (..., 1)."""
    if a.shape[-1] == 2:
        out2: FloatArray = a[..., :1] * b[..., 1:] - a[..., 1:] * b[..., :1]
        return out2
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    np.subtract(a1 * b2, a2 * b1, out=out[..., 0])
    np.subtract(a2 * b0, a0 * b2, out=out[..., 1])
    np.subtract(a0 * b1, a1 * b0, out=out[..., 2])
    return out


@dataclass(frozen=True)
class _BalancePattern:
    """Where each cable end's force and moment go in A_b (pose independent).

    For each end (j with sign +1, k with sign -1) of the cables whose node
    lies on a balanced body: the cables, their nodes, the bodies' row in the
    body list and the flat row index of every force / moment component.
    """

    num_rows: int
    ends: tuple[tuple[IntArray, IntArray, IntArray, IntArray, float], ...]
    kept_nodes: IntArray  # nodes of balanced bodies, grouped by body
    starts: IntArray  # first position of each balanced body in kept_nodes
    node_body: IntArray  # body row of each kept node


@functools.lru_cache(maxsize=64)  # robots are immutable and hash by identity
def _balance_pattern(robot: Robot) -> _BalancePattern:
    d = robot.dimension
    free = robot.free_bodies
    b = free.size
    nm = 1 if d == 2 else 3
    row_of_body = np.full(robot.num_bodies, -1)
    row_of_body[free] = np.arange(b)
    body = row_of_body[robot.body_of_node]  # -1 for anchored nodes
    cols = np.arange(robot.num_cables)
    ends = []
    for end, sign in ((0, 1.0), (1, -1.0)):
        nodes = robot.cable_nodes[:, end]
        keep = body[nodes] >= 0
        bk = body[nodes[keep]]
        # rows: force axis a -> a*b + body; moment component c -> d*b + c*b + body
        rows = np.concatenate(
            [a * b + bk[:, None] for a in range(d)]
            + [d * b + c * b + bk[:, None] for c in range(nm)],
            axis=1,
        )
        ends.append((cols[keep], nodes[keep], bk, rows, sign))
    kept_nodes = np.flatnonzero(body >= 0)  # nodes are stored body by body
    node_body = body[kept_nodes]
    starts = np.searchsorted(node_body, np.arange(b))
    return _BalancePattern((d + nm) * b, tuple(ends), kept_nodes, starts, node_body)


def _sum_per_body(pattern: _BalancePattern, values: FloatArray) -> FloatArray:
    """Sum (..., kept nodes, k) per balanced body: shape (..., b, k)."""
    if not pattern.starts.size:
        return np.zeros((*values.shape[:-2], 0, values.shape[-1]))
    out: FloatArray = np.add.reduceat(values, pattern.starts, axis=-2)
    return out


def balance_matrix(
    robot: Robot,
    X: FloatArray,
    P: FloatArray,
    *,
    moment_points: FloatArray | None = None,
    sparse: bool = False,
) -> tuple[Any, FloatArray]:
    r"""Assemble :math:`A_b` and :math:`p_b` directly from the cable vectors.

    Row order is the paper's: every balanced body's force along x, then y,
    (then z), then the moments (2D: one per body; 3D: all Mx, all My, all Mz).
    Work and memory grow with the number of cables (O(s) nonzeros).

    Parameters
    ----------
    robot : Robot
    X : ndarray, shape (n, d) or (T, n, d)
        Node coordinates in m, of one pose or of T poses.
    P : ndarray, shape (n, d) or (T, n, d)
        External force on every node in N.
    moment_points : ndarray, shape (b, d) or (T, b, d), optional
        The point of each balanced body about which its moments are taken;
        default the world origin (the paper's choice).
    sparse : bool, optional
        Return A_b as a ``scipy.sparse.csr_array`` (one pose only).

    Returns
    -------
    A_b : ndarray, shape ([T,] 3b or 6b, s), or csr_array
    p_b : ndarray, shape ([T,] 3b or 6b)
    """
    X = np.asarray(X, dtype=float)
    P = np.asarray(P, dtype=float)
    single = X.ndim == 2
    if single:
        X, P = X[None], P[None]
        if moment_points is not None:
            moment_points = moment_points[None]
    T, s = X.shape[0], robot.num_cables
    pat = _balance_pattern(robot)
    b = pat.starts.size
    c = np.zeros((T, b, X.shape[2])) if moment_points is None else moment_points
    j, k = robot.cable_nodes[:, 0], robot.cable_nodes[:, 1]
    delta = X[:, j] - X[:, k]  # (T, s, d): node j gets +delta, node k -delta
    blocks = []
    for cols, nodes, bk, rows, sign in pat.ends:
        f = sign * delta[:, cols]
        m = _cross(X[:, nodes] - c[:, bk], f)
        blocks.append((rows, cols, np.concatenate([f, m], axis=2)))
    Xk, Pk = X[:, pat.kept_nodes], P[:, pat.kept_nodes]
    p_f = _sum_per_body(pat, Pk)  # (T, b, d)
    p_m = _sum_per_body(pat, _cross(Xk - c[:, pat.node_body], Pk))
    p_b = np.concatenate(
        [p_f.transpose(0, 2, 1).reshape(T, -1), p_m.transpose(0, 2, 1).reshape(T, -1)],
        axis=1,
    )
    if sparse:
        if not single:
            raise ValueError("a sparse A_b is built for one pose at a time")
        import scipy.sparse as sp

        rows = np.concatenate([r.ravel() for r, _, _ in blocks])
        cols = np.concatenate([np.repeat(cl, r.shape[1]) for r, cl, _ in blocks])
        vals = np.concatenate([v[0].ravel() for _, _, v in blocks])
        A = sp.csr_array(sp.coo_array((vals, (rows, cols)), shape=(pat.num_rows, s)))
        return A, p_b[0]
    # a cable joins two different bodies, so no two entries share a place
    idx = np.concatenate([(r * s + cl[:, None]).ravel() for r, cl, _ in blocks])
    vals = np.concatenate([v.reshape(T, -1) for _, _, v in blocks], axis=1)
    size = pat.num_rows * s
    flat = np.zeros(T * size)
    flat[(np.arange(T)[:, None] * size + idx[None, :]).ravel()] = vals.ravel()
    A_b = flat.reshape(T, pat.num_rows, s)
    return (A_b[0], p_b[0]) if single else (A_b, p_b)


def body_points(robot: Robot, X: FloatArray) -> FloatArray:
    """A point on each balanced body (the mean of its nodes), shape ([T,] b, d)."""
    pat = _balance_pattern(robot)
    sums = _sum_per_body(pat, X[..., pat.kept_nodes, :])
    out: FloatArray = sums / robot.eta[:, None]
    return out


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


def reaction_system(
    robot: Robot, X: FloatArray, P_ext: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The linear system G rho = rhs of the pinned reactions, for T poses.

    The reaction at pinned node k is ``rho_k @ basis``; the rows say that
    reactions and loads have zero total force and zero total moment (about
    the pins' centre: the same equations, well conditioned far from the
    origin), then that the equal_reactions groups are equal.

    Parameters
    ----------
    X, P_ext : ndarray, shape (T, n, d)
        Node coordinates in m and external loads in N.

    Returns
    -------
    G : ndarray, shape (T, rows, v * k)
    rhs : ndarray, shape (T, rows)
    basis : ndarray, shape (k, d)
        Directions of each reaction (k = 1 frictionless, else d).
    """
    T = X.shape[0]
    pins = robot.pinned_nodes
    basis, Gf, tiled, E = _reaction_pattern(robot)
    centre = X[:, pins].mean(axis=1, keepdims=True)  # (T, 1, d)
    Xv = X[:, pins] - centre
    nb = basis.shape[0]
    # column k * nb + a: reaction direction basis[a] at pin k
    Gm = _cross(np.repeat(Xv, nb, axis=1), tiled[None]).transpose(0, 2, 1)
    rhs = np.concatenate(
        [-P_ext.sum(axis=1), -_cross(X - centre, P_ext).sum(axis=1)], axis=1
    )
    rows = [np.broadcast_to(Gf, (T, *Gf.shape)), Gm]
    if E is not None:
        rows.append(np.broadcast_to(E, (T, *E.shape)))
        rhs = np.concatenate([rhs, np.zeros((T, E.shape[0]))], axis=1)
    return np.concatenate(rows, axis=1), rhs, basis


@functools.lru_cache(maxsize=64)
def _reaction_pattern(
    robot: Robot,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]:
    """Pose-independent parts of the reaction system: the reaction directions
    (k, d), the force rows (d, v k), each column's direction (v k, d) and the
    equal_reactions rows (or None)."""
    d = robot.dimension
    pins = robot.pinned_nodes
    v = pins.size
    if robot.frictionless:
        g = robot.gravity_vector
        if not np.any(g):
            raise ModelError("frictionless pinned nodes need gravity to define 'up'")
        basis = (-g / np.linalg.norm(g))[None, :]  # each reaction is rho_k * up
    else:
        basis = np.eye(d)
    nb = basis.shape[0]
    Gf = np.tile(basis.T, (1, v))
    tiled = np.tile(basis, (v, 1))
    pos = {int(p): i for i, p in enumerate(pins)}
    equal = []
    for group in robot.reaction_groups:
        first = pos[group[0]]
        for other in group[1:]:
            E = np.zeros((nb, v * nb))
            E[:, first * nb : (first + 1) * nb] = np.eye(nb)
            E[:, pos[other] * nb : (pos[other] + 1) * nb] = -np.eye(nb)
            equal.append(E)
    return basis, Gf, tiled, np.vstack(equal) if equal else None


def reactions(
    robot: Robot, X: FloatArray, P: FloatArray
) -> tuple[FloatArray, np.ndarray, np.ndarray, FloatArray]:
    """Minimum-norm reactions at the pinned nodes of T poses (see pinned_reactions).

    Parameters
    ----------
    X, P : ndarray, shape (T, n, d)
        Node coordinates in m and external loads in N.

    Returns
    -------
    R : ndarray, shape (T, n, d)
        Reactions in N, zero at nodes that are not pinned.
    ok : ndarray of bool, shape (T,)
        Whether they balance the loads.
    unique : ndarray of bool, shape (T,)
    residual : ndarray, shape (T,)
        Largest residual of the balance, N or N m.
    """
    G, rhs, basis = reaction_system(robot, X, P)
    k, u = G.shape[1:]
    rho = None
    # well-conditioned full-rank systems by their normal equations (one small
    # Cholesky per pose); anything else by SVD, as lstsq would
    wide = k < u
    N = G @ G.transpose(0, 2, 1) if wide else G.transpose(0, 2, 1) @ G
    try:
        L = np.linalg.cholesky(N)
    except np.linalg.LinAlgError:
        L = None
    if L is not None:
        diag = np.abs(np.diagonal(L, axis1=1, axis2=2))
        if (diag.min(axis=1) > 1e-3 * diag.max(axis=1)).all():
            if wide:  # minimum norm: rho = G^T (G G^T)^-1 rhs
                z = np.linalg.solve(N, rhs[..., None])[..., 0]
                rho = np.einsum("tki,tk->ti", G, z)
            else:  # the unique least-squares solution
                rho = np.linalg.solve(N, np.einsum("tki,tk->ti", G, rhs)[..., None])
                rho = rho[..., 0]
            unique = np.full(len(X), not wide)
    if rho is None:
        U, S, Vt = np.linalg.svd(G, full_matrices=False)
        # the rank lstsq would use: singular values above eps * max(shape) * largest
        cut = np.finfo(float).eps * max(k, u) * S[:, :1]
        inv = np.where(S > cut, 1.0 / np.where(S > cut, S, 1.0), 0.0)
        rho = np.einsum("tji,tj,tkj,tk->ti", Vt, inv, U, rhs)
        unique = (S > cut).sum(axis=1) == u
    residual = np.einsum("tki,ti->tk", G, rho) - rhs
    size = np.maximum(
        np.maximum(
            np.abs(rhs).max(axis=1),
            np.abs(G).max(axis=(1, 2)) * np.abs(rho).max(axis=1),
        ),
        1e-300,
    )
    worst = np.abs(residual).max(axis=1)
    pins = robot.pinned_nodes
    R = np.zeros_like(P)
    R[:, pins] = rho.reshape(len(X), pins.size, basis.shape[0]) @ basis
    return R, worst <= 1e-9 * size, unique, worst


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
    R, ok, unique, residual = reactions(robot, X[None], P_ext[None])
    pins = robot.pinned_nodes
    v = pins.size
    if not ok[0]:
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
            f" total force and moment (residual {residual[0]:.3g});"
            f" {', '.join(remedies[:-1])} or {remedies[-1]}",
            kind="reactions",
        )
    if not unique[0]:
        G = reaction_system(robot, X[None], P_ext[None])[0][0]
        rank = int(np.linalg.matrix_rank(G))
        warnings.warn(
            f"the reactions at the {v} pinned nodes are not unique ({rank} independent"
            f" equations for {G.shape[1]} unknowns); the minimum-norm reactions are used."
            " Add equal_reactions or frictionless to make them unique.",
            ReactionsNotUniqueWarning,
            stacklevel=3,
        )
    return R[0], bool(unique[0])
