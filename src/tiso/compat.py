"""A port path for MATLAB users: the original's rbISO_2d and rbISO_3d.

Same arguments (node coordinates, loads stacked per axis, C with cables
first, s, b), same defaults and the same return values ``(f, q, lengths,
Ab, pb)``, with ``Ab`` and ``pb`` the paper's matrices (moments about the
world origin). Unlike the original, these:

* validate every argument (the original checks only the first optional one),
* raise :class:`tiso.InfeasibleError` instead of printing a warning and
  returning whatever quadprog left,
* check the residual both ways (the original only flags A_b q - p_b > 1e-10),
* handle a rank-deficient A_b (the normal case without anchors).

Rest-length rows are used only when both `kappa` and `u_min` are given, as
in the original.

Examples
--------
The paper's two-vertebra spine, lifted by its left vertebra's anchor:

>>> import numpy as np
>>> from tiso import compat
>>> ex = __import__("tiso").load_example("spine2d-single")
>>> X = ex.robot.node_coordinates(ex.poses[0])
>>> C = __import__("tiso").statics_matrices(ex.robot, ex.poses[0]).C
>>> w = np.r_[np.zeros(4), np.ones(4)]
>>> py = np.full(8, -0.12375 * 9.81)
>>> f, q, ell, Ab, pb = compat.rbiso_2d(X[:, 0], X[:, 1], np.zeros(8), py, C, 4, 1,
...                                     w=w, q_min=0.5)
>>> Ab.shape, bool(np.allclose(Ab @ q, pb))
((3, 4), True)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._typing import FloatArray
from .exceptions import ModelError
from .kernel import cable_bounds
from .plan import UPPER_SOURCES, check_limits, objective_weights, per_cable
from .problem import StaticsProblem
from .solve import solve_problem
from .statics import bar_removal_matrix, paper_matrices

__all__ = ["rbiso_2d", "rbiso_3d"]

Result = tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]


def _vector(value: Any, name: str, n: int) -> FloatArray:
    try:  # (n x 1 and 1 x n as MATLAB gives them: a vector)
        arr = np.atleast_1d(np.asarray(_squeezed(value), dtype=float))
    except (TypeError, ValueError) as err:
        raise ModelError(f"`{name}` must be numbers, got {value!r}") from err
    if arr.shape != (n,):
        raise ModelError(f"`{name}` must have shape ({n},), got {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise ModelError(f"`{name}` must be finite (no NaN or inf)")
    return arr


def _squeezed(value: Any) -> Any:
    """A MATLAB value as the checks take it: a 1 x 1 matrix as its number,
    an n x 1 or 1 x n one as a vector (what ``scipy.io.loadmat`` gives
    without ``squeeze_me``); anything else as it is."""
    if isinstance(value, list | tuple | np.ndarray):
        try:
            arr = np.asarray(value)
        except ValueError:  # (ragged: the checks say so)
            return value
        if arr.shape == (1, 1):
            v = arr[0, 0]
            return v.item() if isinstance(v, np.generic) else v
        if arr.ndim == 2 and 1 in arr.shape:
            return arr.reshape(-1)
    return value


def _integer(value: Any, name: str, low: int, high: int | None = None) -> int:
    if (
        isinstance(value, bool)
        or not isinstance(value, int | np.integer | float)
        or int(value) != value
    ):
        raise ModelError(f"`{name}` must be an integer, got {value!r}")
    v = int(value)
    if v < low or (high is not None and v > high):
        rng = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ModelError(f"`{name}` must be {rng}, got {v}")
    return v


def _members(C: FloatArray) -> Any:
    """Whether each row of C is a member: one +1 and one -1, else 0."""
    return (
        (np.sum(C == 1, axis=1) == 1)
        & (np.sum(C == -1, axis=1) == 1)
        & (np.sum(C != 0, axis=1) == 2)
    )


def _connectivity(C: Any, nodes: int) -> FloatArray:
    """`C` checked: members x nodes (`nodes`, the coordinates' length, names
    a transposed C), each row one +1 and one -1."""
    if hasattr(C, "toarray"):  # (a scipy.sparse matrix, as MATLAB keeps C)
        C = C.toarray()
    try:
        C = np.asarray(C, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ModelError(f"`C` must be a numeric matrix, got {C!r}") from err
    if C.ndim != 2 or C.size == 0:
        raise ModelError(
            f"`C` must be a 2-D matrix (members x nodes), got shape {C.shape}"
        )
    if C.shape[0] == nodes != C.shape[1] and _members(C.T).all():  # (C.T would do)
        raise ModelError(
            f"`C` must be members x nodes, one column per node ({nodes}, the length"
            f" of the coordinates), got shape {C.shape}: transposed? pass C.T"
        )
    ok = _members(C)
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        pairs = (
            C.shape[1] == 2
            and np.all(C >= 0)
            and np.any(C > 1)
            and np.all(C == np.round(C))
        )  # (node numbers, as a list of members' ends)
        hint = (
            ": this looks like pairs of node numbers; C is the connectivity matrix"
            " (members x nodes), +1 at one end's column and -1 at the other's"
            if pairs
            else ""
        )
        raise ModelError(
            f"`C` row {i + 1} must have exactly one +1 and one -1 (a member between two nodes),"
            f" got {C[i].tolist()}{hint}"
        )
    out: FloatArray = C
    return out


def _common(
    coords: list[ArrayLike],
    loads: list[ArrayLike],
    C: Any,
    s: Any,
    b: Any,
    w: Any,
    R: Any,
    q_min: Any,
    kappa: Any,
    u_min: Any,
    eta: Any,
) -> Result:
    d = len(coords)
    C = _connectivity(C, int(np.size(coords[0])))
    m, n = C.shape
    names = "xyz"
    X = np.column_stack([_vector(c, names[a], n) for a, c in enumerate(coords)])
    P = np.column_stack([_vector(p, f"p{names[a]}", n) for a, p in enumerate(loads)])
    # (MATLAB's matrices, as scipy.io.loadmat gives them: 1 x 1, n x 1)
    # (eta stays a vector: _vector takes n x 1 and 1 x n, a 1 x 1 for b = 1)
    s, b, q_min, kappa, u_min = map(_squeezed, (s, b, q_min, kappa, u_min))
    s = _integer(s, "s", 1, m)
    b = _integer(b, "b", 1)
    w = np.ones(n) if w is None else _vector(w, "w", n)
    if not np.all((w == 0) | (w == 1)):
        raise ModelError(
            f"`w` must hold only 0 (anchor) and 1, got {np.unique(w).tolist()}"
        )
    h = int(w.sum())
    if eta is None:
        if h % b:
            raise ModelError(
                f"the {h} kept nodes (nnz(w)) do not split into b = {b} equal bodies; pass"
                " `eta` (3D) or check `w` and `b`"
            )
        eta_v = np.full(b, h // b)
    else:
        eta_v = _vector(eta, "eta", b)
        if np.any(eta_v < 1) or np.any(eta_v != np.round(eta_v)):
            raise ModelError(f"`eta` must hold positive integers, got {eta_v.tolist()}")
        if eta_v.sum() != h:
            raise ModelError(
                f"`eta` must add up to the {h} kept nodes (nnz(w)), got sum {int(eta_v.sum())}"
            )
        eta_v = eta_v.astype(int)
    # lengths and bounds
    H = bar_removal_matrix(s, m - s)
    ell = np.linalg.norm(H.T @ C @ X, axis=1)
    if np.any(ell <= 0):
        i = int(np.flatnonzero(ell <= 0)[0])
        raise ModelError(f"cable {i + 1} has zero length: its end nodes coincide")
    try:
        q_min = float(q_min) if np.ndim(q_min) == 0 else q_min
    except (TypeError, ValueError):
        pass
    if not isinstance(q_min, float) or not np.isfinite(q_min) or q_min < 0:
        raise ModelError(f"`q_min` must be a finite scalar >= 0, got {q_min!r}")
    k_arr = np.full(s, np.nan)
    if kappa is not None:
        k_arr = per_cable(kappa, s, "kappa", default=np.nan)
        if not np.all(np.isfinite(k_arr)) or np.any(k_arr <= 0):
            raise ModelError(
                f"`kappa` must be finite and > 0, got {np.asarray(kappa).tolist()}"
            )
    u_arr = np.full(s, np.nan)
    if kappa is not None and u_min is not None:
        u_arr = per_cable(u_min, s, "u_min", default=np.nan)
        if np.any(u_arr < 0):
            raise ModelError(f"`u_min` must be >= 0, got {np.asarray(u_min).tolist()}")
    cable_names = tuple(f"cable {i + 1}" for i in range(s))
    c_arr, f_arr = np.full(s, q_min), np.full(s, np.inf)
    check_limits(c_arr, u_arr, f_arr, k_arr, cable_names)
    with np.errstate(invalid="ignore"):
        lower, upper, src = cable_bounds(ell, k_arr, c_arr, u_arr, f_arr)
    lower, upper = np.array(lower, dtype=float), np.asarray(upper, dtype=float)
    source = tuple(UPPER_SOURCES[int(k)] for k in np.asarray(src).tolist())
    if R is None:
        weights: Any = np.ones(s)
    else:
        try:
            Rm = np.asarray(R, dtype=float)
        except (TypeError, ValueError) as err:
            raise ModelError(f"`R` must be a numeric matrix, got {R!r}") from err
        if Rm.shape != (s, s):
            raise ModelError(f"`R` must have shape ({s}, {s}), got {Rm.shape}")
        _, weights = objective_weights(Rm, k_arr, cable_names, name="R")
    # the paper's matrices
    M = paper_matrices(C, X, P, w, eta_v, s)
    A_f, A_m, p_f, p_m = M.A_f, M.A_m, M.p_f, M.p_m
    zero = np.flatnonzero(~np.any(A_f != 0, axis=0))
    if zero.size:
        raise ModelError(
            f"cable(s) {(zero + 1).tolist()} reach no balanced body: every column of A_f is"
            " zero there; check `w` and `b`"
        )
    Ab, pb = M.A_b, M.p_b
    # row-equivalent: moments about a point of each body (better conditioned)
    pts = (M.K_tilde @ (M.W @ X)) / eta_v[:, None]
    A_c, p_c = _shift_moments(A_f, A_m, p_f, p_m, pts)
    labels = tuple(
        [f"force F{names[a]} on body {k + 1}" for a in range(d) for k in range(b)]
        + [
            f"moment {'M' if d == 2 else 'M' + names[a]} on body {k + 1}"
            for a in range(1 if d == 2 else 3)
            for k in range(b)
        ]
    )
    problem = StaticsProblem(
        A_b=A_c,
        p_b=p_c,
        weights=weights,
        lower=lower,
        upper=upper,
        upper_source=source,
        lengths=ell,
        stiffness=k_arr,
        min_force_density=lower,
        min_rest_length=u_arr,
        max_tension=np.full(s, np.inf),
        cable_names=cable_names,
        row_labels=labels,
        objective="weights" if R is not None else "2-norm",
        coordinates=X,
        loads=P,
        moment_points=pts,
    )
    sol = solve_problem(problem)
    return sol.tensions, sol.force_densities, ell, Ab, pb


def _shift_moments(
    A_f: FloatArray, A_m: FloatArray, p_f: FloatArray, p_m: FloatArray, pts: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Moments about `pts` (b, d) instead of the origin: M_c = M_0 - c x F."""
    b, d = pts.shape
    F = A_f.reshape(d, b, -1)
    f = p_f.reshape(d, b)
    if d == 2:
        A_c = A_m - (pts[:, 0, None] * F[1] - pts[:, 1, None] * F[0])
        p_c = p_m - (pts[:, 0] * f[1] - pts[:, 1] * f[0])
    else:
        Mm = A_m.reshape(3, b, -1)
        mm = p_m.reshape(3, b)
        cx, cy, cz = (pts[:, a, None] for a in range(3))
        A_c = np.vstack(
            [
                Mm[0] - (cy * F[2] - cz * F[1]),
                Mm[1] - (cz * F[0] - cx * F[2]),
                Mm[2] - (cx * F[1] - cy * F[0]),
            ]
        )
        cx1, cy1, cz1 = pts[:, 0], pts[:, 1], pts[:, 2]
        p_c = np.concatenate(
            [
                mm[0] - (cy1 * f[2] - cz1 * f[1]),
                mm[1] - (cz1 * f[0] - cx1 * f[2]),
                mm[2] - (cx1 * f[1] - cy1 * f[0]),
            ]
        )
    return np.vstack([A_f, A_c]), np.concatenate([p_f, p_c])


def rbiso_2d(
    x: ArrayLike,
    y: ArrayLike,
    px: ArrayLike,
    py: ArrayLike,
    C: ArrayLike,
    s: int,
    b: int,
    *,
    w: ArrayLike | None = None,
    R: ArrayLike | None = None,
    q_min: float = 0.0,
    kappa: float | ArrayLike | None = None,
    u_min: float | ArrayLike | None = None,
) -> Result:
    """Planar inverse statics, as the original rbISO_2d.

    Parameters
    ----------
    x, y : array-like, shape (n,)
        Node coordinates in m.
    px, py : array-like, shape (n,)
        External forces on the nodes in N.
    C : array-like, shape (m, n)
        Connectivity, the first s rows cables, the rest bars.
    s : int
        Number of cables.
    b : int
        Number of bodies kept in the balance (after anchor removal).
    w : array-like of 0/1, shape (n,), optional
        0 marks an anchor node (default: all ones).
    R : array-like, shape (s, s), optional
        Objective weight (default identity).
    q_min : float, optional
        Minimum force density in N/m (default 0).
    kappa : float or array-like, shape (s,), optional
        Stiffness in N/m.
    u_min : float, optional
        Minimum rest length in m; used only together with `kappa`.

    Returns
    -------
    f : ndarray, shape (s,)
        Cable tensions in N.
    q : ndarray, shape (s,)
        Force densities in N/m.
    lengths : ndarray, shape (s,)
        Cable lengths in m.
    Ab : ndarray, shape (3b, s)
    pb : ndarray, shape (3b,)

    Raises
    ------
    InfeasibleError
        Where the original's quadprog would report infeasibility.
    ModelError
        For malformed arguments.
    """
    return _common([x, y], [px, py], C, s, b, w, R, q_min, kappa, u_min, None)


def rbiso_3d(
    x: ArrayLike,
    y: ArrayLike,
    z: ArrayLike,
    px: ArrayLike,
    py: ArrayLike,
    pz: ArrayLike,
    C: ArrayLike,
    s: int,
    b: int,
    *,
    w: ArrayLike | None = None,
    R: ArrayLike | None = None,
    q_min: float = 0.0,
    kappa: float | ArrayLike | None = None,
    u_min: float | ArrayLike | None = None,
    eta: ArrayLike | None = None,
) -> Result:
    """Spatial inverse statics, as the original rbISO_3d.

    Parameters are those of :func:`rbiso_2d` plus `z`, `pz` and

    eta : array-like of int, shape (b,), optional
        Nodes per kept body (default: nnz(w) / b each).

    Returns
    -------
    f, q, lengths : ndarray, shape (s,)
    Ab : ndarray, shape (6b, s)
    pb : ndarray, shape (6b,)
    """
    return _common([x, y, z], [px, py, pz], C, s, b, w, R, q_min, kappa, u_min, eta)
