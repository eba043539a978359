"""Helpers that several test modules share (imported as ``helpers``: pytest
puts this folder on sys.path)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import tiso
from tiso import diagnosis, solve


def rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    """Largest difference relative to the largest entry of the reference b."""
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def resample(poses: np.ndarray, T: int) -> np.ndarray:
    """T poses interpolated linearly along a trajectory's pose vectors."""
    s = np.linspace(0, len(poses) - 1, T)
    i = np.minimum(s.astype(int), len(poses) - 2)
    w = (s - i)[:, None, None]
    out: np.ndarray = (1 - w) * poses[i] + w * poses[i + 1]
    return out


class Reports:
    """Spy on the diagnosis as solve_pose calls it: every report given."""

    def __init__(self, mp: pytest.MonkeyPatch) -> None:
        self.found: list[diagnosis.Diagnosis | None] = []
        real = solve.diagnose

        def spy(*args: Any, **kwargs: Any) -> Any:
            got = real(*args, **kwargs)
            self.found.append(got)
            return got

        mp.setattr(solve, "diagnose", spy)

    @property
    def last(self) -> diagnosis.Diagnosis:
        assert self.found and self.found[-1] is not None
        return self.found[-1]


def soft_and_stiff_particle() -> tiso.Robot:
    """A 1 kg point mass hung from two anchored nodes by a soft and a stiff
    cable: one equilibrium only (6.937 N in each cable at the origin)."""
    frame = tiso.Body("frame", {"a": (-1.0, 1.0), "b": (1.0, 1.0)}, anchored=True)
    ball = tiso.Body.point("ball", (0.0, 0.0), mass=1.0)
    return tiso.Robot(
        [frame, ball],
        [
            tiso.Cable("a", "frame.a", "ball.p", stiffness=1e3),
            tiso.Cable("b", "frame.b", "ball.p", stiffness=1e5),
        ],
    )
