"""The QP backends: each turns a scaled problem into an answer, and none
of them judges it.

Every backend solves the scaled QP of one pose,

.. math::

    \\min_y \\tfrac12 y^\\top P y \\quad\\text{s.t.}\\quad A y = b,\\quad
    l \\le y \\le u,

(:class:`Scaled`; P the identity unless the objective has a full weight
matrix) and returns a :class:`Result`: y, the multipliers of the rows, a
status. The one certificate (:func:`tiso.kernel.certify`) decides whether
an answer stands, and the one diagnosis (:mod:`tiso.diagnosis`) explains
an infeasible pose; the caller (:mod:`tiso.solve`) tries the backends in
turn:

* the pose kernel's own semismooth Newton method (:mod:`tiso.kernel`), on
  the compiled route;
* :mod:`~tiso.solvers.daqp_`: DAQP, a dual active-set method (exact,
  microseconds on small problems), the first choice on the numpy routes;
* :mod:`~tiso.solvers.clarabel_`: Clarabel, an interior-point method,
  whose answer the kernel's Newton method then makes exact;
* :mod:`~tiso.solvers.sparse`: the semismooth Newton method on sparse
  matrices, for robots of many cables.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._typing import FloatArray, IntArray

__all__ = ["Result", "Scaled"]


@dataclass
class Scaled:
    """A pose's scaled QP (the kernel's scaling), on its kept rows.

    Attributes
    ----------
    A : ndarray, shape (k, s), or scipy.sparse.csc_array
    b : ndarray, shape (k,)
    lo, up : ndarray, shape (s,)
        Bounds (up may hold inf).
    P : ndarray, shape (s, s), or None
        The scaled weight D R D (unit diagonal), None for the identity.
    kept : ndarray of int, shape (k,)
        Which equilibrium rows these are.
    sigma : float
        The size divided out of b, lo and up (y and the multipliers are
        sigma times a backend's).
    """

    A: Any
    b: FloatArray
    lo: FloatArray
    up: FloatArray
    P: FloatArray | None
    kept: IntArray
    sigma: float = 1.0

    @property
    def num_cables(self) -> int:
        """s."""
        return int(self.lo.size)


@dataclass
class Result:
    """A backend's answer in the scaled space (not yet certified).

    status is "optimal", "infeasible" (the backend's claim, for the
    diagnosis to confirm) or "error"; y has shape (s,) and lam (the
    multipliers of A y = b, with P y + A^T lam + nu = 0) shape (k,).
    """

    status: str
    solver: str
    y: FloatArray | None = None
    lam: FloatArray | None = None
    iterations: int = 0
    message: str = ""
    extra: dict[str, Any] = field(default_factory=dict)


def active_guess(
    y: FloatArray, lo: FloatArray, up: FloatArray, tol: float = 1e-6
) -> np.ndarray:
    """-1 / 0 / +1 per cable: the bounds y is at (to `tol`, relative to the
    bound and to y's size), as a guess for an exact active-set finish."""
    size = max(float(np.abs(y).max(initial=0.0)), 1.0)
    at_lo = np.isfinite(lo) & (y - lo <= tol * np.maximum(np.abs(lo), size))
    at_up = np.isfinite(up) & (up - y <= tol * np.maximum(np.abs(up), size))
    out: np.ndarray = np.where(at_lo, -1, np.where(at_up, 1, 0)).astype(np.int64)
    return out
