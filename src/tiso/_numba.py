"""The compiled route: :mod:`tiso.kernel` compiled by numba.

Nothing here is a second copy of the kernel: numba compiles the kernel's
own functions (:func:`numba.extending.register_jitable`), with the lane
primitives given their scalar meaning (:func:`numba.extending.overload`).
The compiled code is cached on disk by numba (``cache=True``), keyed by
the contents of ``tiso/kernel.py`` alone (numba's index holds a hash of
the file, not the options), so the options live there too
(:data:`tiso.kernel.COMPILE_OPTIONS`), and an edit there compiles
afresh; the first use after that says so on stderr, once, if it takes
more than a second.

Importing this module imports numba (about 0.3 s); :mod:`tiso.engine`
imports it only for jobs that take the compiled route.
"""

from __future__ import annotations

import math
import threading
from typing import Any

import numba
import numpy as np
from numba.extending import overload, register_jitable

from . import kernel as K
from ._notice import said_if_slow
from ._typing import FloatArray

__all__ = ["solve_poses"]


def _scalar_primitives():  # type: ignore[no-untyped-def]
    """Give the lane primitives their meaning on scalars (numba matches an
    overload's parameters to the implementation's, annotations included,
    so neither carries any)."""

    @overload(K.where)
    def _where(c, a, b):  # type: ignore[no-untyped-def]
        return lambda c, a, b: a if c else b

    @overload(K.maximum)
    def _maximum(a, b):  # type: ignore[no-untyped-def]
        def impl(a, b):  # type: ignore[no-untyped-def]
            if a != a or b != b:
                return math.nan
            return a if a > b else b

        return impl

    @overload(K.minimum)
    def _minimum(a, b):  # type: ignore[no-untyped-def]
        def impl(a, b):  # type: ignore[no-untyped-def]
            if a != a or b != b:
                return math.nan
            return a if a < b else b

        return impl

    @overload(K.sqrt)
    def _sqrt(x):  # type: ignore[no-untyped-def]
        return lambda x: math.sqrt(x) if x >= 0.0 else math.nan

    @overload(K.isfinite)
    def _isfinite(x):  # type: ignore[no-untyped-def]
        return lambda x: math.isfinite(x)

    @overload(K.negate)
    def _negate(c):  # type: ignore[no-untyped-def]
        return lambda c: not c

    @overload(K.every)
    def _every(c):  # type: ignore[no-untyped-def]
        return lambda c: c

    @overload(K.some)
    def _some(c):  # type: ignore[no-untyped-def]
        return lambda c: c

    @overload(K.cos)
    def _cos(x):  # type: ignore[no-untyped-def]
        return lambda x: math.cos(x)

    @overload(K.sin)
    def _sin(x):  # type: ignore[no-untyped-def]
        return lambda x: math.sin(x)


_scalar_primitives()  # type: ignore[no-untyped-call]
for _f in K.FUNCTIONS:
    register_jitable(_f)

_solve_poses = numba.njit(**K.COMPILE_OPTIONS)(K.solve_poses)
_READY = False
_LOCK = threading.Lock()


def _compile_once(args: tuple[Any, ...]) -> None:
    """The first call in a process loads the compiled kernel (or compiles
    it: once per install); a note goes to stderr if that takes over 1 s."""
    global _READY
    with _LOCK:
        if _READY:
            return
        with said_if_slow(
            "preparing the pose kernel (compiled once per install, about a"
            " minute at most; loaded from numba's cache after that)",
            "pose kernel ready",
        ):
            _solve_poses(*args)
        _READY = True


def ready(plan: Any) -> None:
    """Load (or compile, once per install) the compiled kernel, by a call
    without poses."""
    if not _READY:
        nd = plan.robot.num_nodes * plan.robot.dimension
        solve_poses(plan, np.zeros((0, nd)), None, None, 1e-9, 1, True)


def solve_poses(
    plan: Any,
    Xs: FloatArray,
    ext: FloatArray | None,
    guess: Any,
    tol: float,
    max_steps: int,
    chain: bool,
    from_poses: bool = False,
) -> FloatArray:
    """Output rows (T, width) of poses Xs: node coordinates (T, n d), or
    pose vectors (T, nb p) with `from_poses`, compiled."""
    T = Xs.shape[0]
    F, B = _work(plan)
    outs = np.empty((T, plan.output_width))
    g = (
        np.zeros(plan.num_cables)
        if guess is None
        else np.array(guess, dtype=np.float64)
    )
    try:
        _call(
            plan,
            K.SOLVE,
            Xs,
            ext,
            g,
            tol,
            max_steps,
            chain,
            from_poses,
            True,
            F,
            B,
            outs,
        )
    finally:
        plan.scratch.append((F, B))  # (list append and pop are atomic)
    return outs


def formulate(
    plan: Any, X: FloatArray, ext: FloatArray | None, from_poses: bool = False
) -> tuple[tuple[Any, ...], FloatArray, tuple[FloatArray, Any]]:
    """One pose (node coordinates X, shape (n, d), or with `from_poses` its
    pose vectors, nb p) formulated and scaled, compiled, for a backend of
    its own (no dense QP's work space): the work rows (node coordinates in
    WN[XN]), the output row (lengths, status, unique) and the flat buffers
    (for :func:`certify`)."""
    F, B = K.flat_buffers(plan.arrays[0], False)
    outs = np.zeros((1, plan.output_width))
    _call(plan, K.FORMULATE, X.reshape(1, -1), ext, np.zeros(plan.num_cables), 1e-9, 0, True, from_poses, False, F, B, outs)  # fmt: skip
    return K.flat_work(plan.arrays[0], F, B, False), outs[0], (F, B)


def node_coordinates(plan: Any, poses: FloatArray) -> FloatArray:
    """Node coordinates (T, n d) of pose vectors (T, nb p), compiled."""
    T, nd = poses.shape[0], plan.robot.num_nodes * plan.robot.dimension
    outs = np.empty((T, nd))
    _call(plan, K.COORDINATES, poses, None, np.zeros(plan.num_cables), 1e-9, 0, True, True, False, _NO_WORK, _NO_FLAGS, outs)  # fmt: skip
    return outs


def certify(plan: Any, flat: tuple[FloatArray, Any], row: FloatArray, tol: float, unit: bool) -> None:  # fmt: skip
    """Certify and write (into `row`) the answer left in the flat work
    space of :func:`formulate` (P y in WS[YT] unless `unit` weights)."""
    F, B = flat
    outs = row.reshape(1, -1)
    _call(plan, K.CERTIFY, _NO_POSE, None, np.zeros(plan.num_cables), tol, 0, True, unit, False, F, B, outs)  # fmt: skip


def prepare(plan: Any, flat: tuple[FloatArray, Any], row: FloatArray) -> None:
    """Scale the problem put into the flat work space (of no dense QP) as
    :func:`formulate` leaves one, compiled; its status (OK, or NOT_FINITE)
    into `row`, whose status so far it reads."""
    F, B = flat
    outs = row.reshape(1, -1)
    _call(plan, K.PREPARE, _NO_POSE, None, np.zeros(plan.num_cables), 1e-9, 0, True, False, False, F, B, outs)  # fmt: skip


def _call(
    plan: Any, mode: int, Xs: FloatArray, ext: FloatArray | None, g: FloatArray,
    tol: float, max_steps: int, chain: bool, from_poses: bool, dense: bool,
    F: FloatArray, B: Any, outs: FloatArray,
) -> None:  # fmt: skip
    SI, SF = plan.arrays
    if ext is None:
        E = _NO_LOADS
    else:
        E = np.ascontiguousarray(ext.reshape(-1 if ext.ndim == 3 else 1, ext.shape[-2] * ext.shape[-1]), dtype=np.float64)  # fmt: skip
    if not (Xs.dtype == np.float64 and Xs.flags.c_contiguous):
        Xs = np.ascontiguousarray(Xs, dtype=np.float64)
    # numba compiles the kernel once per signature, and an array's
    # read-only flag is part of it: inputs go in read-only (as a view, so
    # the caller's array is untouched), whatever the caller passed
    if Xs.flags.writeable:
        Xs = Xs.view()
        Xs.setflags(write=False)
    if E.flags.writeable:
        E = E.view()
        E.setflags(write=False)
    args = (mode, SI, SF, Xs, E, g, float(tol), int(max_steps), chain, from_poses, dense, F, B, outs)  # fmt: skip
    if not _READY:
        _compile_once(args)
    else:
        _solve_poses(*args)


_NO_LOADS = np.zeros((1, 0))
_NO_LOADS.setflags(write=False)
_NO_POSE = _NO_LOADS  # (the modes that read no pose)
_NO_WORK, _NO_FLAGS = np.zeros(1), np.zeros(1, dtype=np.bool_)


def _work(plan: Any) -> tuple[FloatArray, Any]:
    """A work space of the plan's size, from the plan's spares (one per
    thread at a time) or new."""
    try:
        work: tuple[FloatArray, Any] = plan.scratch.pop()
        return work
    except IndexError:
        return K.flat_buffers(plan.arrays[0])
