"""What a solve returns: the certified answer of one pose, and of a trajectory."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ._typing import FloatArray
from .exceptions import ModelError
from .problem import StaticsProblem

__all__ = ["STATUSES", "StaticsSolution", "TrajectorySolution"]

#: The status of a trajectory's pose.
STATUSES = ("optimal", "infeasible", "invalid", "solver_error")


@dataclass(frozen=True, eq=False, repr=False)
class StaticsSolution:
    """Optimal cable force densities for one pose, checked before return.

    Attributes
    ----------
    problem : StaticsProblem
    force_densities : ndarray, shape (s,)
        q in N/m.
    tensions : ndarray, shape (s,)
        F = l q in N.
    cable_lengths : ndarray, shape (s,)
        l in m.
    rest_lengths : ndarray, shape (s,)
        u = l - F / kappa in m; NaN where a cable has no stiffness.
    active_bounds : tuple of str, length s
        "min_force_density", "min_rest_length", "max_tension" or "".
    equilibrium_residual : float
        max |A_b q - p_b| in N (or N m).
    relative_residual : float
        The same, relative to the size of the terms.
    eq_multipliers, bound_multipliers : ndarray
        KKT multipliers (bound multipliers < 0 at a lower, > 0 at an upper bound).
    checks : dict
        The certificate: relative equality residual, bound violation and
        stationarity, each below the tolerance.
    status, message, solver : str
    iterations : int
    solve_time, build_time : float
        Seconds.
    """

    problem: StaticsProblem
    force_densities: FloatArray
    tensions: FloatArray
    cable_lengths: FloatArray
    rest_lengths: FloatArray
    active_bounds: tuple[str, ...]
    equilibrium_residual: float
    relative_residual: float
    eq_multipliers: FloatArray
    bound_multipliers: FloatArray
    checks: dict[str, float] = field(default_factory=dict)
    status: str = "optimal"
    message: str = "optimal solution found and verified"
    solver: str = ""
    iterations: int = 0
    solve_time: float = 0.0
    build_time: float = 0.0

    @property
    def cable_names(self) -> tuple[str, ...]:
        """Cable names in result order."""
        return self.problem.cable_names

    @property
    def success(self) -> bool:
        """Always True: a solution is only returned when verified."""
        return self.status == "optimal"

    def __repr__(self) -> str:
        bound = sum(1 for a in self.active_bounds if a)
        return (
            f"StaticsSolution(status={self.status!r}, {self.force_densities.size} cables,"
            f" largest tension {float(np.max(self.tensions)):.4g} N, {bound} at a bound,"
            f" residual {self.equilibrium_residual:.2g}, solver={self.solver!r},"
            f" {self.solve_time * 1e3:.2f} ms)"
        )

    @property
    def objective_value(self) -> float:
        """1/2 q^T R q."""
        R, q = self.problem.weights, self.force_densities
        return float(0.5 * (q @ (R * q) if R.ndim == 1 else q @ R @ q))


@dataclass(frozen=True, eq=False, repr=False)
class TrajectorySolution:
    """Results of every pose of a trajectory, stacked on a leading time axis.

    Rows of poses that failed are NaN.

    Attributes
    ----------
    cable_names : tuple of str, length s
    force_densities, tensions, cable_lengths, rest_lengths : ndarray, shape (T, s)
        In N/m, N, m, m. Rest lengths are NaN where a cable has no stiffness.
        Cable lengths are filled in for every valid pose, failed or not.
    node_coordinates : ndarray, shape (T, n, d)
        In m.
    status : tuple of str, length T
        "optimal", "infeasible", "invalid" (the pose itself is unusable, e.g.
        a zero-length cable) or "solver_error".
    messages : tuple of str, length T
    active_bounds : tuple of tuple of str, shape (T, s)
    equilibrium_residuals : ndarray, shape (T,)
        max |A_b q - p_b| per pose in N or N m (NaN where failed).
    solutions : sequence of StaticsSolution or None, length T
        None where a pose failed; the solutions of poses solved in a batch
        are assembled when first looked at.
    solve_time : float
        Seconds spent solving the poses (after the setup).
    setup_time : float
        Seconds spent before the first pose: checking the inputs, the
        plan, and on the compiled route loading (or, once per install,
        compiling) the kernel.
    times : ndarray, shape (T,), or None
        The time of each pose in s, increasing (a timed trajectory), or None.
    passive : tuple of str
        The passive cables (one rest length for the whole motion, solved
        with the actuated cables' inputs as one problem); empty if none.
    """

    cable_names: tuple[str, ...]
    force_densities: FloatArray
    tensions: FloatArray
    cable_lengths: FloatArray
    rest_lengths: FloatArray
    node_coordinates: FloatArray
    status: tuple[str, ...]
    messages: tuple[str, ...]
    active_bounds: tuple[tuple[str, ...], ...]
    equilibrium_residuals: FloatArray
    solutions: Sequence[StaticsSolution | None]
    solve_time: float
    setup_time: float = 0.0
    times: FloatArray | None = None
    passive: tuple[str, ...] = ()

    @property
    def num_poses(self) -> int:
        """T."""
        return len(self.status)

    def __repr__(self) -> str:
        counts = {s: self.status.count(s) for s in STATUSES if s in self.status}
        return (
            f"TrajectorySolution({self.num_poses} pose{'s' if self.num_poses != 1 else ''},"
            f" {len(self.cable_names)} cables,"
            f" status {counts}, {self.solve_time * 1e3:.1f} ms)"
        )

    @property
    def failed(self) -> list[int]:
        """Indices of the poses that were not solved."""
        return [t for t, s in enumerate(self.status) if s != "optimal"]

    @property
    def success(self) -> bool:
        """Whether every pose was solved."""
        return not self.failed

    def retractions(self, calibration_lengths: ArrayLike) -> FloatArray:
        """Motor retraction of every cable relative to a calibration pose, in m.

        The retraction is ``l0 - u``: how much shorter than its length at the
        calibration pose (where it was attached slack, rest length = length)
        the cable's rest length must be. Positive means retracted. This is the
        original tiso's ``stretchOptAdj = F/kappa + len0 - l`` (there in cm).

        Parameters
        ----------
        calibration_lengths : array-like, shape (s,)
            Cable lengths at the calibration pose, in m.

        Returns
        -------
        ndarray, shape (T, s)
        """
        if calibration_lengths is None:  # (an Example's, without a calibration pose)
            raise ModelError(
                "`calibration_lengths` is None: retractions (and motor commands)"
                " are measured from a calibration pose, and this motion has none;"
                " give it one ([motion] calibration = ... in a robot file, or"
                " Example(calibration_pose=...)), whose cable lengths are then"
                " Example.calibration_lengths"
            )
        try:
            l0 = np.asarray(calibration_lengths, dtype=float)
        except (TypeError, ValueError) as err:
            raise ModelError(
                f"`calibration_lengths` must be numbers, got {calibration_lengths!r}"
            ) from err
        if l0.shape == (len(self.cable_names),) and not np.all(np.isfinite(l0)):
            raise ModelError(f"`calibration_lengths` must be finite, got {l0.tolist()}")
        if l0.shape != (len(self.cable_names),):
            raise ModelError(
                f"`calibration_lengths` must have shape ({len(self.cable_names)},), got {l0.shape}"
            )
        out: FloatArray = l0[None, :] - self.rest_lengths
        return out
