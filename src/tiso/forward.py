r"""Forward statics: where the bodies come to rest, given the cables' rest lengths.

Inverse statics gives force densities for a pose; this module checks the
answer the other way round. Given every cable's rest length :math:`u` and
stiffness :math:`\kappa`, the loads and the pinned nodes, it finds the pose
of the free bodies that minimises the total potential energy

.. math::

    E = \sum_i \tfrac12 \kappa_i \max(0, \ell_i - u_i)^2 - \sum_j p_j^\top x_j,

where :math:`\ell_i` is the length of cable i (a cable pulls only when longer
than its rest length) and :math:`p_j` the constant external force on node j
(gravity, the robot's loads, extra forces). The minimisation runs over the
poses of the bodies that are not anchored, from a starting pose, with
scipy's trust-region Newton methods (``trust-exact``; ``trust-constr`` when
pinned nodes add constraints) and analytic gradients and Hessians.

Coordinates
    A 2D body moves by (x, y, gamma). A 3D body moves by a translation and a
    rotation vector w applied on top of a reference orientation
    (:math:`R = \exp([w]_\times) R_0`, re-centred after each run of the
    optimiser), so there is no gimbal lock: the examples' vertebrae sit at
    exactly the Euler singularity phi_y = pi/2. Rotations are measured as arc
    lengths at the robot's `length_scale` (m), so the stiffness matrix is in
    N/m throughout. Motions that move no node (the spin of a one-node body,
    a bar about its own axis) are left out.

Pinned nodes
    Stay where `start_pose` puts them. A fixed pin is a point the body may
    turn about (a hinge in 2D, a ball joint in 3D); a frictionless pin may
    slide on the support plane through that point, normal to gravity. On
    frictionless pins the whole robot may slide and turn on the plane for no
    energy; that motion is held fixed (its multipliers are zero at an
    equilibrium, and a pose that would need them, i.e. friction, is reported
    as not held). A pin whose reaction would have to pull the robot down
    lifts off: also reported, not held.

Stability
    The reduced stiffness matrix is the Hessian of the Lagrangian on the
    motions the pins allow. The pose is a stable minimum when its smallest
    eigenvalue is positive; a zero eigenvalue is a mechanism, a negative one
    an unstable equilibrium (the robot would fall from there).

Examples
--------
Rest lengths from inverse statics bring the robot back to its pose:

>>> import tiso
>>> ex = tiso.load_example("spine2d-hardware")
>>> sol = tiso.solve_inverse_statics(ex.robot, ex.poses[0], **ex.options)
>>> fwd = tiso.solve_forward_statics(ex.robot, sol.rest_lengths, ex.poses[0],
...                                  target_pose=ex.poses[0])
>>> fwd.held(), fwd.stable
(True, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._typing import FloatArray, IntArray
from .exceptions import ModelError, listed, require_stiffness
from .model import Robot
from .rotations import poses_from_transforms
from .statics import gravity_loads

__all__ = [
    "ForwardSolution",
    "check_rest_lengths",
    "check_stiffness",
    "pose_errors",
    "solve_forward_statics",
]


@dataclass(frozen=True, eq=False, repr=False)
class ForwardSolution:
    """The equilibrium pose found by :func:`solve_forward_statics`.

    Attributes
    ----------
    pose : ndarray, shape (num_bodies, 3|6)
        Final body poses, (x, y, gamma) or (x, y, z, phi_x, phi_y, phi_z) with
        R = Rz Ry Rx as for :meth:`Robot.check_poses`, in m and rad (anchored
        bodies included, where they were).
    transforms : ndarray, shape (num_bodies, d + 1, d + 1)
        The same as homogeneous transforms (exact where Euler angles are not).
    node_coordinates : ndarray, shape (n, d)
        In m.
    cable_lengths, rest_lengths, stiffness, tensions : ndarray, shape (s,)
        In m, m, N/m and N (zero for slack cables).
    cable_names : tuple of str
    slack_cables : tuple of str
        Cables at or below their rest length (no tension).
    energy : float
        Total potential energy in J (the work of the constant loads relative to
        the world origin included).
    gradient_norm : float
        Largest generalised force left unbalanced, in N (rotations as forces at
        `length_scale`), after the pins' reactions.
    stiffness_matrix : ndarray, shape (k, k)
        The reduced stiffness matrix (Hessian of the Lagrangian) in N/m, on an
        orthonormal basis `motion_basis` of the k motions the pins allow.
    motion_basis : ndarray, shape (num_free_bodies * (3|6), k)
        Columns are the allowed motions in the free coordinates: per free body
        (dx, dy, L dgamma) or (dx, dy, dz, L wx, L wy, L wz), L = `length_scale`.
    stiffness_eigenvalues : ndarray, shape (k,)
        Eigenvalues of `stiffness_matrix`, ascending, in N/m.
    stable : bool
        Whether every eigenvalue is positive (a strict local minimum).
    reactions : ndarray, shape (v, d)
        Forces of the supports on the pinned nodes, in N, in pin order.
    friction : float
        Tangential force, in N, that frictionless pins would need (0 at an
        equilibrium they can hold).
    translation_error, rotation_error : ndarray, shape (num_bodies,)
        Distance of each body's origin from `target_pose` in m, and the angle
        of the rotation between them in rad; NaN without a target.
    problems : tuple of str
        Why the pose is not held, apart from the errors to the target (empty
        when it is).
    converged : bool
    iterations : int
        Optimiser iterations, all runs together.
    length_scale : float
        L in m.
    message : str
        One line.
    """

    pose: FloatArray
    transforms: FloatArray
    node_coordinates: FloatArray
    cable_lengths: FloatArray
    rest_lengths: FloatArray
    stiffness: FloatArray
    tensions: FloatArray
    cable_names: tuple[str, ...]
    slack_cables: tuple[str, ...]
    energy: float
    gradient_norm: float
    stiffness_matrix: FloatArray
    motion_basis: FloatArray
    stiffness_eigenvalues: FloatArray
    stable: bool
    reactions: FloatArray
    friction: float
    translation_error: FloatArray
    rotation_error: FloatArray
    problems: tuple[str, ...]
    converged: bool
    iterations: int
    length_scale: float
    message: str

    def held(self, translation_tol: float = 1e-6, rotation_tol: float = 1e-6) -> bool:
        """Whether the robot rests, stably, at the target pose.

        True when the optimiser converged to a stable minimum with no
        problem (lift-off, friction, negative rest length) and, if a target
        was given, every body within the tolerances of it.

        Parameters
        ----------
        translation_tol : float, optional
            In m (default 1e-6).
        rotation_tol : float, optional
            In rad (default 1e-6).
        """
        if not (self.converged and self.stable and not self.problems):
            return False
        t, r = self.translation_error, self.rotation_error
        if np.isnan(t).any() or np.isnan(r).any():
            return True
        return bool(
            float(t.max(initial=0.0)) <= translation_tol
            and float(r.max(initial=0.0)) <= rotation_tol
        )

    @property
    def min_eigenvalue(self) -> float:
        """Smallest eigenvalue of the reduced stiffness matrix in N/m (inf if none)."""
        return float(self.stiffness_eigenvalues.min(initial=np.inf))

    def __repr__(self) -> str:
        return (
            f"ForwardSolution(held={self.held()}, stable={self.stable},"
            f" max translation error {1e3 * np.nanmax(self.translation_error, initial=0.0):.3g} mm,"
            f" slack {list(self.slack_cables)}, {self.message!r})"
        )


# ------------------------------------------------------------------ rotations
def _series_table(terms: int = 14) -> FloatArray:
    """The series of alpha = sum_k (-1)^k s^k / (2k + 1)!, beta = sum_k
    (-1)^k s^k / (2k + 2)! and their first two derivatives in s, as the
    coefficients (6, terms) of s^0, s^1, ... (rows in the order of
    :func:`_exp_coefficients`: alpha, beta, alpha', alpha'', beta',
    beta'')."""
    odd = [float(math.factorial(2 * k + 1)) for k in range(terms)]
    even = [float(math.factorial(2 * k + 2)) for k in range(terms)]
    table = np.zeros((6, terms))
    for row, (order, den) in enumerate(
        [(0, odd), (0, even), (1, odd), (2, odd), (1, even), (2, even)]
    ):
        for k in range(order, terms):  # d^order/ds^order of s^k / den[k]
            table[row, k - order] = (-1) ** k * math.perm(k, order) / den[k]
    return table


_SERIES = _series_table()
_POWERS = np.arange(float(_SERIES.shape[1]))


def _exp_coefficients(s: FloatArray) -> FloatArray:
    """alpha, beta, alpha', alpha'', beta', beta'' in s = theta^2 (alpha =
    sin theta / theta, beta = (1 - cos theta) / s, derivatives in s), for
    each s of an array (k,): shape (6, k). Below s = 1 by their series,
    where the closed forms cancel."""
    s = np.asarray(s, dtype=float).reshape(-1)
    out = np.empty((6, s.size))
    small = s < 1.0
    if small.any():
        out[:] = _SERIES @ np.where(small, s, 0.0) ** _POWERS[:, None]
    if not small.all():
        x = np.where(small, 1.0, s)
        t = np.sqrt(x)
        sn, cs = np.sin(t), np.cos(t)
        closed = (
            sn / t,
            (1.0 - cs) / x,
            (t * cs - sn) / (2.0 * t**3),
            (3.0 * sn - 3.0 * t * cs - x * sn) / (4.0 * t**5),
            (t * sn - 2.0 * (1.0 - cs)) / (2.0 * x**2),
            (x * cs - 5.0 * t * sn + 8.0 - 8.0 * cs) / (4.0 * x**3),
        )
        for row, value in enumerate(closed):
            out[row] = np.where(small, out[row], value)
    return out


def _cross(w: FloatArray, B: FloatArray) -> FloatArray:
    """w x b for every row (w (3,) or one row per row of B (m, 3)); the
    same as np.cross, in less than half its time on these small arrays."""
    w0, w1, w2 = w[..., 0], w[..., 1], w[..., 2]
    b0, b1, b2 = B[:, 0], B[:, 1], B[:, 2]
    return np.stack([w1 * b2 - w2 * b1, w2 * b0 - w0 * b2, w0 * b1 - w1 * b0], axis=1)


_I3 = np.eye(3)


def _rotate(
    w: FloatArray, B: FloatArray, order: int = 2
) -> tuple[FloatArray, FloatArray | None, FloatArray | None]:
    """The move exp([w]x) b - b of every row b of B, with the first and
    second derivatives of f = exp([w]x) b in w up to `order` (0: none).

    `w` is one rotation vector (3,) for every row, or one per row (m, 3).
    Returns the move f - b (m, 3), computed without cancellation (alpha w x
    b + beta ((w . b) w - |w|^2 b)), df (m, 3, 3) with df[:, i, a] = d f_i /
    d w_a, and d2f (m, 3, 3, 3) with d2f[:, i, a, c] = d2 f_i / d w_a d w_c
    (None below their order).
    """
    W = np.broadcast_to(w, B.shape)
    s = np.einsum("mi,mi->m", W, W)
    al, be, a1, a2, b1, b2 = (v[:, None] for v in _exp_coefficients(s))
    wxb = _cross(W, B)  # (m, 3)
    wb = np.einsum("mi,mi->m", B, W)[:, None]  # (m, 1)
    # f - b = (cos - 1) b + alpha w x b + beta (w . b) w, cos - 1 = -beta s
    moved = al * wxb + be * (wb * W - s[:, None] * B)
    if order == 0:
        return moved, None, None
    # M[:, i, a] = d (w x b)_i / d w_a = -[b]x
    M = np.zeros((B.shape[0], 3, 3))
    M[:, 0, 1], M[:, 0, 2] = B[:, 2], -B[:, 1]
    M[:, 1, 0], M[:, 1, 2] = -B[:, 2], B[:, 0]
    M[:, 2, 0], M[:, 2, 1] = B[:, 1], -B[:, 0]
    u = -al / 2.0 * B + a1 * wxb + b1 * wb * W
    # N[:, i, a] = d (beta-free part) = b_a w_i + (w . b) delta_ia
    N = W[:, :, None] * B[:, None, :] + wb[:, :, None] * _I3[None]
    df = 2.0 * W[:, None, :] * u[:, :, None] + al[:, :, None] * M + be[:, :, None] * N
    if order == 1:
        return moved, df, None
    v = -a1 / 2.0 * B + a2 * wxb + b2 * wb * W
    P = a1[:, :, None] * M + b1[:, :, None] * N  # (m, i, a)
    d2f = (
        2.0 * _I3[None, None, :, :] * u[:, :, None, None]
        + 4.0 * (W[:, :, None] * W[:, None, :])[:, None] * v[:, :, None, None]
        + 2.0 * W[:, None, :, None] * P[:, :, None, :]
        + 2.0 * W[:, None, None, :] * P[:, :, :, None]
        + be[:, :, None, None]
        * (
            B[:, None, :, None] * _I3[None, :, None, :]
            + B[:, None, None, :] * _I3[None, :, :, None]
        )
    )
    return moved, df, d2f


def _rot2(w: FloatArray, B: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The 2D counterpart of :func:`_rotate` (an angle per row, shape (m,)):
    the move R b - b without cancellation ((cos w - 1) b + sin w J b, cos w
    - 1 = -2 sin^2(w/2)) and the derivatives of R b, shapes (m, 2), (m, 2,
    1), (m, 2, 1, 1)."""
    c, s = np.cos(w), np.sin(w)
    f = np.column_stack([c * B[:, 0] - s * B[:, 1], s * B[:, 0] + c * B[:, 1]])
    df = np.column_stack([-f[:, 1], f[:, 0]])[:, :, None]
    perp = np.column_stack([-B[:, 1], B[:, 0]])
    moved = -2.0 * np.sin(w / 2)[:, None] ** 2 * B + s[:, None] * perp
    return moved, df, -f[:, :, None, None]


def _exp3(w: FloatArray) -> FloatArray:
    moved, _, _ = _rotate(w, _I3, order=0)
    return (_I3 + moved).T  # column j is exp(w) e_j


def pose_errors(
    transforms: FloatArray, target: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Errors of body transforms against target transforms.

    Parameters
    ----------
    transforms, target : ndarray, shape (num_bodies, d + 1, d + 1)

    Returns
    -------
    translation : ndarray, shape (num_bodies,)
        Distance between the body origins in m.
    rotation : ndarray, shape (num_bodies,)
        Angle of the rotation from the target orientation to the body's, in rad.
    components : ndarray, shape (num_bodies, 3|6)
        Signed errors: (dx, dy, dgamma) in 2D, (dx, dy, dz) and the rotation
        vector of R R_target^T in 3D; m and rad.
    """
    d = transforms.shape[1] - 1
    dt = transforms[:, :d, d] - target[:, :d, d]
    R, Rt = transforms[:, :d, :d], target[:, :d, :d]
    diff = np.linalg.norm((R - Rt).reshape(len(R), -1), axis=1)
    angle = 2.0 * np.arcsin(np.clip(diff / (2.0 * math.sqrt(2.0)), 0.0, 1.0))
    rel = R @ np.swapaxes(Rt, 1, 2)
    if d == 2:
        rot = np.arctan2(rel[:, 1, 0], rel[:, 0, 0])[:, None]
    else:
        from scipy.spatial.transform import Rotation

        rot = Rotation.from_matrix(rel).as_rotvec()
    return np.linalg.norm(dt, axis=1), angle, np.hstack([dt, rot])


# ------------------------------------------------------------------ the model
#: relative distance from its rest length below which a cable is at it
BOUNDARY = 1e-9


class _Energy:
    """Potential energy of the robot and its derivatives in the free coordinates.

    The coordinates z are increments on reference transforms, per moving
    body (dx, dy, L dgamma) or (dt, L w), L the length scale.
    """

    def __init__(
        self,
        robot: Robot,
        u: FloatArray,
        kappa: FloatArray,
        loads: FloatArray,
        transforms: FloatArray,
        length_scale: float,
    ) -> None:
        self.robot = robot
        self.d = d = robot.dimension
        self.p = 3 if d == 2 else 6
        self.r = 1 if d == 2 else 3
        self.u, self.kappa, self.loads = u, kappa, loads
        self.L = length_scale
        self.moving = robot.free_bodies
        self.nz = self.moving.size * self.p
        slot = np.full(robot.num_bodies, -1)
        slot[self.moving] = np.arange(self.moving.size)
        self.slot_of_node = slot[robot.body_of_node]  # -1: anchored
        self.moving_nodes = np.flatnonzero(self.slot_of_node >= 0)
        self.local = np.concatenate([b.local_coordinates for b in robot.bodies])
        self.set_reference(transforms)

    def set_reference(self, transforms: FloatArray) -> None:
        self.T0 = transforms.copy()
        d = self.d
        body = self.robot.body_of_node
        R0 = transforms[body, :d, :d]
        self.offsets = np.einsum("nij,nj->ni", R0, self.local)  # R0 a, world frame
        self.X0 = self.offsets + transforms[body, :d, d]

    def transforms_at(self, z: FloatArray) -> FloatArray:
        d, p = self.d, self.p
        T = self.T0.copy()
        for slot, k in enumerate(self.moving):
            zk = z[slot * p : (slot + 1) * p]
            T[k, :d, d] += zk[:d]
            w = zk[d:] / self.L
            Rw = (
                np.array(
                    [
                        [math.cos(w[0]), -math.sin(w[0])],
                        [math.sin(w[0]), math.cos(w[0])],
                    ]
                )
                if d == 2
                else _exp3(w)
            )
            T[k, :d, :d] = Rw @ T[k, :d, :d]
        return T

    def kinematics(
        self, z: FloatArray, order: int = 2
    ) -> tuple[FloatArray, FloatArray | None, FloatArray | None, FloatArray]:
        """Node coordinates X (n, d), dX/dz of the moving nodes (m, d, p)
        and d2X/dz2 (m, d, p, p) up to `order` (None above it), each in its
        own body's p coordinates, and the displacements X - X0 (n, d),
        computed without cancellation."""
        d, p = self.d, self.p
        dX = np.zeros_like(self.X0)
        nodes = self.moving_nodes
        slots = self.slot_of_node[nodes]
        Z = z.reshape(-1, p)[slots]  # each moving node's body's coordinates
        w = Z[:, d:] / self.L
        B = self.offsets[nodes]
        df: FloatArray | None
        d2f: FloatArray | None
        if d == 2:
            moved, df, d2f = _rot2(w[:, 0], B)
        else:
            moved, df, d2f = _rotate(w, B, order=order)
        dX[nodes] = moved + Z[:, :d]
        J = H = None
        if order >= 1 and df is not None:
            J = np.zeros((nodes.size, d, p))
            J[:, :, :d] = np.eye(d)[None]
            J[:, :, d:] = df / self.L
        if order >= 2 and d2f is not None:
            H = np.zeros((nodes.size, d, p, p))
            H[:, :, d:, d:] = d2f / self.L**2
        return self.X0 + dX, J, H, dX

    def _cable_terms(
        self, X: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        j, k = self.robot.cable_nodes[:, 0], self.robot.cable_nodes[:, 1]
        delta = X[j] - X[k]
        ell = np.linalg.norm(delta, axis=1)
        stretch = np.maximum(ell - self.u, 0.0)
        T = self.kappa * stretch
        e = delta / np.where(ell > 0, ell, 1.0)[:, None]
        return ell, stretch, T, e

    def value(self, z: FloatArray) -> float:
        """Energy relative to the reference (z = 0), without cancellation."""
        X, _, _, dX = self.kinematics(z, order=0)
        return self._relative_energy(X, dX)

    def _relative_energy(self, X: FloatArray, dX: FloatArray) -> float:
        j, k = self.robot.cable_nodes[:, 0], self.robot.cable_nodes[:, 1]
        delta0 = self.X0[j] - self.X0[k]
        change = dX[j] - dX[k]
        ell0 = np.linalg.norm(delta0, axis=1)
        ell = np.linalg.norm(delta0 + change, axis=1)
        # l - l0 = (delta - delta0) . (delta + delta0) / (l + l0)
        dl = np.einsum("sd,sd->s", change, 2.0 * delta0 + change) / np.where(
            ell + ell0 > 0, ell + ell0, 1.0
        )
        s0, s1 = ell0 - self.u, ell - self.u
        both = (s0 > 0) & (s1 > 0)
        cable = np.where(
            both,
            0.5 * self.kappa * dl * (s0 + s1),
            0.5 * self.kappa * (np.maximum(s1, 0.0) ** 2 - np.maximum(s0, 0.0) ** 2),
        )
        nodes = self.moving_nodes
        return float(np.sum(cable) - np.sum(self.loads[nodes] * dX[nodes]))

    def absolute_energy(self) -> float:
        X = self.X0
        _, stretch, _, _ = self._cable_terms(X)
        nodes = self.moving_nodes
        return float(
            0.5 * np.sum(self.kappa * stretch**2) - np.sum(self.loads[nodes] * X[nodes])
        )

    def node_gradient(
        self, X: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        ell, stretch, T, e = self._cable_terms(X)
        G = -self.loads.copy()
        j, k = self.robot.cable_nodes[:, 0], self.robot.cable_nodes[:, 1]
        np.add.at(G, j, T[:, None] * e)
        np.add.at(G, k, -T[:, None] * e)
        return G, ell, stretch, T, e

    def motion_space(self, J: FloatArray) -> FloatArray:
        """Orthonormal basis (nz, r) of the motions that move some node.

        Block diagonal: each body's own row space of dX/dz.
        """
        p = self.p
        slots = self.slot_of_node[self.moving_nodes]
        blocks = [
            _row_space(J[slots == slot].reshape(-1, p))
            for slot in range(self.moving.size)
        ]
        V = np.zeros((self.nz, sum(b.shape[1] for b in blocks)))
        col = 0
        for slot, b in enumerate(blocks):
            V[slot * p : (slot + 1) * p, col : col + b.shape[1]] = b
            col += b.shape[1]
        return V

    def _global_jacobian(self, J: FloatArray) -> FloatArray:
        """dX/dz for all nodes, shape (n, d, nz) (zero for anchored nodes)."""
        n, d, p = self.robot.num_nodes, self.d, self.p
        out = np.zeros((n, d, self.nz))
        nodes = self.moving_nodes
        slots = self.slot_of_node[nodes]
        for i, (node, slot) in enumerate(zip(nodes, slots, strict=True)):
            out[node, :, slot * p : (slot + 1) * p] = J[i]
        return out

    def derivatives(
        self, z: FloatArray, hessian: bool = True, boundary_taut: bool = False
    ) -> tuple[float, FloatArray, FloatArray | None, FloatArray]:
        """Energy, gradient (nz,), Hessian (nz, nz) and node coordinates.

        The Hessian of a cable exactly at its rest length is one-sided; it is
        taken from the slack side unless `boundary_taut`.
        """
        X, J, H2, dX = self.kinematics(z, order=2 if hessian else 1)
        assert J is not None
        G, ell, stretch, T, e = self.node_gradient(X)
        nodes = self.moving_nodes
        energy = self._relative_energy(X, dX)
        Jg = self._global_jacobian(J)  # (n, d, nz)
        g = np.einsum("nd,ndz->z", G, Jg)
        if not hessian:
            return energy, g, None, X
        j, k = self.robot.cable_nodes[:, 0], self.robot.cable_nodes[:, 1]
        D = Jg[j] - Jg[k]  # (s, d, nz)
        taut = stretch > 0
        if boundary_taut:
            taut |= np.abs(ell - self.u) <= BOUNDARY * np.maximum(ell, self.u)
        Id = np.eye(self.d)
        ee = e[:, :, None] * e[:, None, :]
        geo = np.where(taut, T / np.where(ell > 0, ell, 1.0), 0.0)
        Kc = (np.where(taut, self.kappa, 0.0))[:, None, None] * ee + geo[
            :, None, None
        ] * (Id[None] - ee)
        KD = np.einsum("sde,sey->sdy", Kc, D)
        Hz = D.reshape(-1, self.nz).T @ KD.reshape(-1, self.nz)
        assert H2 is not None
        p = self.p
        slots = self.slot_of_node[nodes]
        for slot in range(self.moving.size):
            sel = np.flatnonzero(slots == slot)
            block = np.einsum("nd,ndab->ab", G[nodes[sel]], H2[sel])
            Hz[slot * p : (slot + 1) * p, slot * p : (slot + 1) * p] += block
        return energy, g, 0.5 * (Hz + Hz.T), X


class _Pins:
    """The pinned nodes' constraints c(z) = 0, linear in the node coordinates.

    Each row is n . (x_node - x_ref) for one pinned node (d rows for a fixed
    pin, the vertical one for a frictionless pin), then, for frictionless
    pins, the gauge rows that hold the robot's free sliding and turning on the
    support plane.
    """

    def __init__(
        self, robot: Robot, X_ref: FloatArray, frictionless: bool, up: FloatArray
    ) -> None:
        d = robot.dimension
        self.pins = robot.pinned_nodes
        self.X_ref = X_ref[self.pins].copy()
        rows: list[tuple[list[int], list[FloatArray]]] = []  # (pins, normals)
        self.num_support = 0
        if frictionless:
            for i in range(self.pins.size):
                rows.append(([i], [up]))
            self.num_support = len(rows)
            # horizontal directions and, in 3D, the turn about `up`
            basis = np.linalg.svd(up[None, :])[2][1:]  # (d - 1, d) orthonormal
            for h in basis:
                rows.append((list(range(self.pins.size)), [h] * self.pins.size))
            if d == 3:
                c0 = self.X_ref.mean(axis=0)
                turn = [np.cross(up, x - c0) for x in self.X_ref]
                if max(float(np.linalg.norm(t)) for t in turn) > 0:
                    rows.append((list(range(self.pins.size)), turn))
        else:
            for i in range(self.pins.size):
                for a in range(d):
                    rows.append(([i], [np.eye(d)[a]]))
            self.num_support = len(rows)
        self.rows = rows

    @property
    def count(self) -> int:
        return len(self.rows)

    def values(self, X: FloatArray) -> FloatArray:
        dX = X[self.pins] - self.X_ref
        return np.array(
            [
                sum(float(n @ dX[i]) for i, n in zip(ids, ns, strict=True))
                for ids, ns in self.rows
            ]
        )

    def node_normals(self) -> FloatArray:
        """dc/dX at the pinned nodes, shape (rows, v, d)."""
        out = np.zeros((self.count, self.pins.size, self.X_ref.shape[1]))
        for r, (ids, ns) in enumerate(self.rows):
            for i, n in zip(ids, ns, strict=True):
                out[r, i] += n
        return out


#: Why a solve's rest length comes out <= 0, and the way out (said where
#: one is written and where one is refused).
TOO_SOFT = (
    "a tension more than stiffness x length, too much for so soft a"
    ' cable; bound it with a minimum rest length (min_rest_length = "1 cm"'
    " on the cable or in [solve]), or give a stiffer cable"
)


def check_rest_lengths(
    robot: Robot, rest_lengths: Any, *, positive: bool = False
) -> FloatArray:
    """Rest lengths in m, shape (s,), finite (and > 0 with `positive`).

    Raises
    ------
    ModelError
        Naming the cables at fault; a NaN (a cable without stiffness has no
        rest length) gets a hint.
    """
    s = robot.num_cables
    try:
        u = np.asarray(rest_lengths, dtype=float)
    except (TypeError, ValueError) as err:
        raise ModelError(
            f"`rest_lengths` must be numbers, got {type(rest_lengths).__name__}"
        ) from err
    if u.shape != (s,):
        raise ModelError(
            f"`rest_lengths` must have shape ({s},) (one per cable), got {u.shape}"
        )
    bad = np.flatnonzero(~np.isfinite(u) | ((u <= 0) if positive else False))
    if bad.size:
        names = listed((f"{robot.cable_names[i]!r} ({u[i]:.4g})" for i in bad), 5)
        hint = (
            " (NaN: that cable has no stiffness, so no rest length; give the robot"
            " stiffnesses, or pass `stiffness=` and rest lengths computed with it)"
            if np.isnan(u[bad]).any()
            else f" (a rest length <= 0: e.g. {TOO_SOFT})"
            if positive and np.any(u[bad] <= 0)
            else ""
        )
        want = "finite and > 0" if positive else "finite"
        raise ModelError(f"`rest_lengths` must be {want}, got {names}{hint}")
    return u


def check_stiffness(
    robot: Robot, stiffness: Any, needs: str = "forward statics"
) -> FloatArray:
    """Stiffness per cable in N/m: the robot's, with `stiffness` filling the gaps.

    Parameters
    ----------
    robot : Robot
    stiffness : float or array-like, shape (s,), or None
        A scalar fills the cables that have none; an array replaces the
        robot's (NaN entries keep the robot's).
    needs : str, optional
        What needs the stiffness, for the message.

    Raises
    ------
    ModelError
        If a cable ends up without a positive finite stiffness.
    """
    s = robot.num_cables
    kappa = np.array(robot.stiffness, dtype=float)
    if stiffness is not None:
        try:
            k = np.asarray(stiffness, dtype=float)
        except (TypeError, ValueError) as err:
            raise ModelError(f"`stiffness` must be numbers, got {stiffness!r}") from err
        if k.ndim == 0:
            kappa = np.where(np.isnan(kappa), float(k), kappa)
        elif k.shape == (s,):
            kappa = np.where(np.isnan(k), kappa, k)
        else:
            raise ModelError(
                f"`stiffness` must be a number or have shape ({s},), got {k.shape}"
            )
    require_stiffness(needs, robot.cable_names, kappa, how="pass `stiffness=` in N/m")
    bad = np.flatnonzero(~(np.isfinite(kappa) & (kappa > 0)))
    if bad.size:
        raise ModelError(
            "`stiffness` must be finite and > 0, got"
            f" {listed((f'{v:.4g}' for v in kappa[bad]), 6)} for cable(s) "
            + listed(repr(robot.cable_names[i]) for i in bad)
        )
    return kappa


def _length_scale(robot: Robot) -> float:
    """RMS distance of the free bodies' nodes from their body origins (m)."""
    free = [robot.bodies[k] for k in robot.free_bodies]
    if not free:
        return 1.0
    a = np.concatenate([b.local_coordinates for b in free])
    L = float(np.sqrt(np.mean(np.sum(a**2, axis=1))))
    if L > 0:
        return L
    X = np.concatenate([b.local_coordinates for b in robot.bodies])
    span = float(np.ptp(X, axis=0).max(initial=0.0))
    return span if span > 0 else 1.0


def _row_space(J: FloatArray, tol: float = 1e-10) -> FloatArray:
    """Orthonormal basis (nz, r) of the motions that move some node."""
    if J.size == 0:
        return np.zeros((J.shape[1], 0))
    _, sv, Vt = np.linalg.svd(J, full_matrices=False)
    rank = int(np.sum(sv > tol * max(float(sv.max(initial=0.0)), 1e-300)))
    return np.asarray(Vt[:rank].T)


def _null_space(A: FloatArray, n: int, tol: float = 1e-10) -> FloatArray:
    if A.shape[0] == 0:
        return np.eye(n)
    _, sv, Vt = np.linalg.svd(A, full_matrices=True)
    rank = int(np.sum(sv > tol * max(float(sv.max(initial=0.0)), 1e-300)))
    return np.asarray(Vt[rank:].T)


def _independent_rows(A: FloatArray, tol: float = 1e-9) -> IntArray:
    """Indices of a maximal set of linearly independent rows of A."""
    if A.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    import scipy.linalg

    _, R, piv = scipy.linalg.qr(A.T, pivoting=True, mode="economic")
    diag = np.abs(np.diag(R))
    rank = int(np.sum(diag > tol * max(float(diag.max(initial=0.0)), 1e-300)))
    return np.sort(piv[:rank]).astype(np.int64)


# ------------------------------------------------------------------ solve
def solve_forward_statics(
    robot: Robot,
    rest_lengths: ArrayLike,
    start_pose: Any,
    *,
    stiffness: float | ArrayLike | None = None,
    external_forces: ArrayLike | None = None,
    target_pose: Any = None,
    frictionless: bool | None = None,
    pinned_positions: ArrayLike | None = None,
    tol: float = 1e-10,
    max_iterations: int = 500,
) -> ForwardSolution:
    """Find the equilibrium pose of the free bodies for given rest lengths.

    Minimises the potential energy (module docstring) over the poses of the
    bodies that are not anchored, starting from `start_pose`, and reports
    where the robot comes to rest, whether that is a stable minimum, which
    cables went slack and, with a `target_pose`, how far each body is from
    it.

    Parameters
    ----------
    robot : Robot
    rest_lengths : array-like, shape (s,)
        Rest length u of every cable in m.
    start_pose : array-like or mapping
        Where the search starts, one pose per body (see
        :meth:`Robot.check_poses`); anchored bodies stay where it puts them.
    stiffness : float or array-like, shape (s,), optional
        kappa in N/m for cables without their own (a scalar), or per cable
        (NaN keeps the cable's own); see :func:`check_stiffness`.
    external_forces : array-like, shape (n, d), optional
        Extra constant forces on the nodes in N (added to gravity and the
        robot's loads).
    target_pose : array-like or mapping, optional
        The pose the robot should hold; the errors are measured to it.
    frictionless : bool, optional
        Override the robot's `frictionless` for the pinned nodes (default:
        the robot's).
    pinned_positions : array-like, shape (v, d), optional
        Where the pinned nodes are held, in m, in the robot's pin order
        (default: where `target_pose` puts them, or `start_pose` without a
        target).
    tol : float, optional
        Convergence tolerance on the unbalanced generalised force, relative
        to the size of the forces (default 1e-10).
    max_iterations : int, optional
        Iteration limit of each optimiser run (default 500).

    Returns
    -------
    ForwardSolution
        Never raises for a pose that is not held: its `problems`, `stable`
        and `message` say why.

    Raises
    ------
    ModelError
        For a malformed argument, or a cable without stiffness.
    """
    from scipy import optimize

    from .problem import check_external_forces

    u = check_rest_lengths(robot, rest_lengths)
    kappa = check_stiffness(robot, stiffness)
    n, d = robot.num_nodes, robot.dimension
    extra = check_external_forces(external_forces, [(n, d)], robot)
    if not (isinstance(tol, int | float) and 0 < tol < 1):
        raise ModelError(f"`tol` must be a number in (0, 1), got {tol!r}")
    if not isinstance(max_iterations, int) or max_iterations < 1:
        raise ModelError(
            f"`max_iterations` must be a positive integer, got {max_iterations!r}"
        )
    T_start = robot.check_poses(start_pose, name="start_pose")
    T_target = (
        None if target_pose is None else robot.check_poses(target_pose, "target_pose")
    )
    loads = gravity_loads(robot) + robot.load_vectors
    if extra is not None:
        loads = loads + extra
    L = _length_scale(robot)
    model = _Energy(robot, u, kappa, loads, T_start, L)
    X_start = model.X0.copy()
    fric = robot.frictionless if frictionless is None else bool(frictionless)
    g_vec = robot.gravity_vector
    up = -g_vec / np.linalg.norm(g_vec) if np.any(g_vec) else None
    pins = None
    if robot.pinned_nodes.size:
        if fric and up is None:
            raise ModelError("frictionless pinned nodes need gravity to define 'up'")
        if pinned_positions is not None:
            try:
                where = np.asarray(pinned_positions, dtype=float)
            except (TypeError, ValueError) as err:
                raise ModelError("`pinned_positions` must be numbers") from err
            v = robot.pinned_nodes.size
            if where.shape != (v, d) or not np.all(np.isfinite(where)):
                raise ModelError(
                    f"`pinned_positions` must be finite with shape ({v}, {d}),"
                    f" got {where.shape}"
                )
            X_pins = X_start.copy()
            X_pins[robot.pinned_nodes] = where
        elif T_target is not None:
            X_pins = robot._coordinates_from_transforms(T_target)
        else:
            X_pins = X_start
        pins = _Pins(robot, X_pins, fric, up if up is not None else np.zeros(d))

    # force scale for the tolerances: loads and the tensions at the start
    _, _, T0, _ = model._cable_terms(X_start)
    force_scale = max(
        float(np.abs(loads[model.moving_nodes]).sum()) + float(T0.sum()), 1e-12
    )
    gtol = tol * force_scale
    iterations = 0
    notes: list[str] = []

    def reduced(V: FloatArray) -> tuple[Any, Any, Any]:
        def fun(y: FloatArray) -> float:
            return model.value(V @ y)

        def jac(y: FloatArray) -> FloatArray:
            _, g, _, _ = model.derivatives(V @ y, hessian=False)
            out: FloatArray = V.T @ g
            return out

        def hess(y: FloatArray) -> FloatArray:
            _, _, H, _ = model.derivatives(V @ y)
            assert H is not None
            out: FloatArray = V.T @ H @ V
            return out

        return fun, jac, hess

    def pin_functions(V: FloatArray, rows: IntArray) -> Any:
        assert pins is not None
        normals = pins.node_normals()[rows]  # (c, v, d)
        pin_rows = np.searchsorted(model.moving_nodes, robot.pinned_nodes)

        def cfun(y: FloatArray) -> FloatArray:
            X, *_ = model.kinematics(V @ y, order=0)
            out: FloatArray = pins.values(X)[rows]
            return out

        def cjac(y: FloatArray) -> FloatArray:
            _, J, *_ = model.kinematics(V @ y, order=1)
            assert J is not None
            Jg = model._global_jacobian(J)[robot.pinned_nodes]  # (v, d, nz)
            out: FloatArray = np.einsum("cvd,vdz->cz", normals, Jg) @ V
            return out

        def chess(y: FloatArray, lam: FloatArray) -> FloatArray:
            _, _, H2, _ = model.kinematics(V @ y)
            assert H2 is not None
            Hz = np.zeros((model.nz, model.nz))
            p = model.p
            weights = np.einsum("c,cvd->vd", lam, normals)
            for i, node in enumerate(robot.pinned_nodes):
                slot = model.slot_of_node[node]
                if slot < 0:
                    continue
                block = np.einsum("d,dab->ab", weights[i], H2[pin_rows[i]])
                Hz[slot * p : (slot + 1) * p, slot * p : (slot + 1) * p] += block
            out: FloatArray = V.T @ Hz @ V
            return out

        return cfun, cjac, chess

    def analyse() -> tuple[
        FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, float, float
    ]:
        """At the reference: basis V, gradient, Hessian of the Lagrangian,
        constraint Jacobian, multipliers, projected gradient, violation."""
        z0 = np.zeros(model.nz)
        _, J, *_ = model.kinematics(z0, order=1)
        assert J is not None
        V = model.motion_space(J)
        _, g, H, X = model.derivatives(z0)
        assert H is not None
        gy, Hy = V.T @ g, V.T @ H @ V
        if pins is None or pins.count == 0:
            empty = np.zeros((0, V.shape[1]))
            return (
                V,
                gy,
                Hy,
                empty,
                np.zeros(0),
                float(np.abs(gy).max(initial=0.0)),
                0.0,
            )
        all_rows = np.arange(pins.count)
        _, cjac, chess = pin_functions(V, all_rows)
        y0 = np.zeros(V.shape[1])
        Jc = cjac(y0)
        lam, *_ = np.linalg.lstsq(Jc.T, gy, rcond=None)
        HL = Hy - chess(y0, lam)
        proj = float(np.abs(gy - Jc.T @ lam).max(initial=0.0))
        violation = float(np.abs(pins.values(X)).max(initial=0.0))
        return V, gy, HL, Jc, lam, proj, violation

    converged = False
    for _ in range(6):
        V, gy, HL, Jc, lam, proj, violation = analyse()
        if proj <= gtol and violation <= tol * L:
            converged = True
            break
        if V.shape[1] == 0:
            break
        fun, jac, hess = reduced(V)
        y0 = np.zeros(V.shape[1])
        if pins is None or pins.count == 0:
            res = optimize.minimize(
                fun,
                y0,
                jac=jac,
                hess=hess,
                method="trust-exact",
                options={"gtol": gtol, "maxiter": max_iterations},
            )
        else:
            keep = _independent_rows(Jc)
            cfun, cjac, chess = pin_functions(V, keep)
            con = optimize.NonlinearConstraint(cfun, 0.0, 0.0, jac=cjac, hess=chess)
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = optimize.minimize(
                    fun,
                    y0,
                    jac=jac,
                    hess=hess,
                    method="trust-constr",
                    constraints=[con],
                    options={
                        "gtol": gtol,
                        "xtol": 1e-15 * L,
                        "maxiter": max_iterations,
                    },
                )
        iterations += int(getattr(res, "nit", 0))
        y = np.asarray(res.x, dtype=float)
        if not np.all(np.isfinite(y)):
            notes.append(f"the optimiser failed: {res.message}")
            break
        model.set_reference(model.transforms_at(V @ y))
        if not np.any(y):  # no progress: another run would do the same
            V, gy, HL, Jc, lam, proj, violation = analyse()
            converged = proj <= gtol * 10 and violation <= tol * L * 10
            if not converged:
                notes.append(f"the optimiser stopped: {res.message}")
            break
    else:
        V, gy, HL, Jc, lam, proj, violation = analyse()
        converged = proj <= gtol * 10 and violation <= tol * L * 10

    # ------------------------------------------------------------- report
    T_final = model.T0
    X = model.X0
    G, ell, stretch, tensions, _ = model.node_gradient(X)
    energy = model.absolute_energy()
    Z = _null_space(Jc, V.shape[1])
    K = Z.T @ HL @ Z
    K = 0.5 * (K + K.T)
    eig: FloatArray = (
        np.asarray(np.linalg.eigvalsh(K), dtype=float) if K.size else np.zeros(0)
    )
    scale = max(float(np.abs(eig).max(initial=0.0)), 1e-300)
    stable = bool(eig.size == 0 or eig[0] > 1e-9 * scale)
    problems: list[str] = []
    boundary = np.flatnonzero(np.abs(ell - u) <= BOUNDARY * np.maximum(ell, u))
    marginal = False
    if not stable and boundary.size:
        # cables exactly at their rest length: stiff one way, slack the other
        z0 = np.zeros(model.nz)
        _, _, H_t, _ = model.derivatives(z0, boundary_taut=True)
        _, _, H_s, _ = model.derivatives(z0)
        assert H_t is not None and H_s is not None
        Kt = Z.T @ (HL + V.T @ (H_t - H_s) @ V) @ Z
        eig_t = np.linalg.eigvalsh(0.5 * (Kt + Kt.T))
        marginal = bool(
            eig_t[0] > 1e-9 * max(float(np.abs(eig_t).max(initial=0.0)), 1e-300)
        )
    names = robot.cable_names
    slack = tuple(
        names[i] for i in np.flatnonzero(ell - u <= BOUNDARY * np.maximum(ell, u))
    )
    negative = [names[i] for i in np.flatnonzero(u <= 0)]
    if negative:
        problems.append(f"cable(s) {listed(negative, 5)} would need a rest length ≤ 0")
    reactions = np.zeros((robot.pinned_nodes.size, d))
    friction = 0.0
    if pins is not None and pins.count:
        normals = pins.node_normals()  # (rows, v, d)
        support = slice(0, pins.num_support)
        reactions = np.einsum("c,cvd->vd", lam[support], normals[support])
        gauge = np.einsum(
            "c,cvd->vd", lam[pins.num_support :], normals[pins.num_support :]
        )
        friction = float(np.linalg.norm(gauge.sum(axis=0)))
        if fric and float(np.abs(gauge).max(initial=0.0)) > 1e-7 * force_scale:
            problems.append(
                f"the pose needs friction at the pinned nodes ({friction:.3g} N"
                " sideways), which frictionless pins cannot give"
            )
        if up is not None:
            normal = reactions @ up
            lift = np.flatnonzero(normal < -1e-9 * force_scale)
            if lift.size:
                who = ", ".join(robot.node_names[robot.pinned_nodes[i]] for i in lift)
                problems.append(
                    f"pinned node(s) {who} would have to pull the robot down"
                    f" ({normal[lift].min():.3g} N): they lift off"
                )
            if not fric:
                tangential = np.linalg.norm(reactions - normal[:, None] * up, axis=1)
                pushing = normal > 1e-9 * force_scale
                if tangential.max(initial=0.0) > 1e-9 * force_scale and pushing.any():
                    mu = float((tangential[pushing] / normal[pushing]).max())
                    notes.append(
                        f"the fixed pins carry sideways forces (a friction coefficient"
                        f" of {mu:.3g} or more is needed)"
                    )
    if not converged:
        problems.append(
            f"not converged (unbalanced force {proj:.3g} N after {iterations} iterations)"
        )
    if marginal:
        who = listed((robot.cable_names[i] for i in boundary), 5)
        problems.append(
            f"marginal: a strict minimum only while cable(s) {who}, exactly at their"
            f" rest length, stay taut (smallest stiffness with them slack {eig[0]:.3g}"
            " N/m)"
        )
    elif not stable:
        kind = (
            "unstable: the stiffness matrix has a negative eigenvalue"
            if eig[0] < -1e-9 * scale
            else "not a strict minimum: the stiffness matrix has a zero eigenvalue (a mechanism)"
        )
        problems.append(f"{kind} ({eig[0]:.3g} N/m)")

    nb = robot.num_bodies
    if T_target is not None:
        # a body whose nodes all sit at one point has no orientation of its
        # own: take the target's (the nodes do not move)
        for k in model.moving:
            a = robot.bodies[k].local_coordinates
            if np.ptp(a, axis=0).max(initial=0.0) == 0.0:
                Rt = T_target[k, :d, :d]
                T_final[k, :d, d] = X[robot.node_starts[k]] - Rt @ a[0]
                T_final[k, :d, :d] = Rt
        t_err, r_err, _ = pose_errors(T_final, T_target)
    else:
        t_err = r_err = np.full(nb, np.nan)
    poses = poses_from_transforms(T_final)
    parts = []
    if problems:
        parts.append("; ".join(problems))
    else:
        parts.append(
            f"stable equilibrium (smallest stiffness {eig[0]:.3g} N/m)"
            if eig.size
            else "equilibrium"
        )
    if T_target is not None:
        parts.append(
            f"{float(t_err.max(initial=0.0)):.3g} m and"
            f" {float(np.rad2deg(r_err.max(initial=0.0))):.3g} deg from the target"
        )
    if slack:
        parts.append(f"slack: {', '.join(slack)}")
    parts += notes
    return ForwardSolution(
        pose=poses,
        transforms=T_final.copy(),
        node_coordinates=X.copy(),
        cable_lengths=ell,
        rest_lengths=u,
        stiffness=kappa,
        tensions=tensions,
        cable_names=names,
        slack_cables=slack,
        energy=energy,
        gradient_norm=proj,
        stiffness_matrix=K,
        motion_basis=V @ Z,
        stiffness_eigenvalues=eig,
        stable=stable,
        reactions=reactions,
        friction=friction,
        translation_error=t_err,
        rotation_error=r_err,
        problems=tuple(problems),
        converged=converged,
        iterations=iterations,
        length_scale=L,
        message="; ".join(parts),
    )
