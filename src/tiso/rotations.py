r"""Rotations and body poses.

A 2D pose is :math:`(x, y, \gamma)` and a 3D pose is
:math:`(x, y, z, \varphi_x, \varphi_y, \varphi_z)`, with the original tiso's
convention

.. math:: R = R_z(\varphi_z) R_y(\varphi_y) R_x(\varphi_x),

so that the rotation about x is applied first. A node's world coordinates are
:math:`R a + t` for its local coordinates :math:`a`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ._typing import FloatArray
from .kernel import rotation_zyx


def matrix_from_angle(gamma: float) -> FloatArray:
    """Counter-clockwise 2D rotation matrix, shape (2, 2), for an angle in rad."""
    c, s = np.cos(gamma), np.sin(gamma)
    return np.array([[c, -s], [s, c]])


def matrix_from_euler_zyx(angles: ArrayLike) -> FloatArray:
    """Rotation matrix R = Rz(phi_z) Ry(phi_y) Rx(phi_x), shape (3, 3).

    Parameters
    ----------
    angles : array-like, shape (3,)
        (phi_x, phi_y, phi_z) in rad.
    """
    a = np.asarray(angles, dtype=float)
    if a.shape != (3,):
        raise ValueError(f"`angles` must have shape (3,), got {a.shape}")
    fx, fy, fz = a.tolist()
    return np.array(rotation_zyx(fx, fy, fz)).reshape(3, 3)


def matrices_from_euler_zyx(angles: ArrayLike) -> FloatArray:
    """Rotation matrices R = Rz Ry Rx for many angle triples, shape (..., 3, 3).

    The entries are the pose kernel's own (:func:`tiso.kernel.rotation_zyx`),
    on arrays: one formula of R for every route.

    Parameters
    ----------
    angles : array-like, shape (..., 3)
        (phi_x, phi_y, phi_z) in rad.
    """
    a = np.asarray(angles, dtype=float)
    R = np.empty((*a.shape[:-1], 9))
    for k, entry in enumerate(rotation_zyx(a[..., 0], a[..., 1], a[..., 2])):
        R[..., k] = entry
    return R.reshape(*a.shape[:-1], 3, 3)


def euler_zyx_from_matrix(R: ArrayLike) -> FloatArray:
    """Angles (phi_x, phi_y, phi_z) in rad with R = Rz Ry Rx, shape (3,).

    At gimbal lock (phi_y = +-pi/2) phi_x is set to 0.
    """
    R = np.asarray(R, dtype=float)
    sy = float(np.clip(-R[2, 0], -1.0, 1.0))
    fy = np.arcsin(sy)
    if abs(sy) < 1.0 - 1e-12:
        fx = np.arctan2(R[2, 1], R[2, 2])
        fz = np.arctan2(R[1, 0], R[0, 0])
    else:
        fx = 0.0
        fz = np.arctan2(-R[0, 1], R[1, 1])
    return np.array([fx, fy, fz])


def pose_from_transform(T: ArrayLike) -> FloatArray:
    """Pose vector from a homogeneous transform of shape (3, 3) or (4, 4).

    Returns (x, y, gamma) in 2D or (x, y, z, phi_x, phi_y, phi_z) in 3D.
    """
    T = np.asarray(T, dtype=float)
    d = T.shape[0] - 1
    if d == 2:
        return np.array([T[0, 2], T[1, 2], np.arctan2(T[1, 0], T[0, 0])])
    return np.concatenate([T[:3, 3], euler_zyx_from_matrix(T[:3, :3])])


def poses_from_transforms(transforms: ArrayLike) -> FloatArray:
    """Pose vectors (k, 3|6) of homogeneous transforms (k, d + 1, d + 1)."""
    Ts = np.asarray(transforms, dtype=float)
    return np.array([pose_from_transform(T) for T in Ts]).reshape(
        len(Ts), 3 if Ts.shape[-1] == 3 else 6
    )


def transform_from_pose(pose: ArrayLike) -> FloatArray:
    """Homogeneous transform, shape (d + 1, d + 1), from a pose vector."""
    pose = np.asarray(pose, dtype=float)
    if pose.shape == (3,):
        T = np.eye(3)
        T[:2, :2] = matrix_from_angle(pose[2])
        T[:2, 2] = pose[:2]
        return T
    if pose.shape == (6,):
        T = np.eye(4)
        T[:3, :3] = matrix_from_euler_zyx(pose[3:])
        T[:3, 3] = pose[:3]
        return T
    raise ValueError(f"a pose has 3 (2D) or 6 (3D) entries, got shape {pose.shape}")


def transforms_from_poses(poses: ArrayLike) -> FloatArray:
    """Homogeneous transforms for many pose vectors, shape (..., d + 1, d + 1).

    Parameters
    ----------
    poses : array-like, shape (..., 3) in 2D or (..., 6) in 3D
    """
    p = np.asarray(poses, dtype=float)
    d = 2 if p.shape[-1] == 3 else 3
    T = np.zeros((*p.shape[:-1], d + 1, d + 1))
    if d == 2:
        c, s = np.cos(p[..., 2]), np.sin(p[..., 2])
        T[..., 0, 0], T[..., 0, 1], T[..., 1, 0], T[..., 1, 1] = c, -s, s, c
    else:
        T[..., :3, :3] = matrices_from_euler_zyx(p[..., 3:])
    T[..., :d, d] = p[..., :d]
    T[..., d, d] = 1.0
    return T


def check_rotation_matrix(R: FloatArray, name: str = "`rotation`") -> None:
    """Raise ValueError unless R is orthonormal with determinant +1."""
    d = R.shape[0]
    if not np.allclose(R.T @ R, np.eye(d), atol=1e-9) or np.linalg.det(R) < 0:
        raise ValueError(
            f"{name} is not a rotation matrix (orthonormal, det +1): {R.tolist()}"
        )
