"""Test helper: small user tasks built on the generic core, shared by several test files."""

from __future__ import annotations

import numpy as np

from dmpmanifold.core.spaces import ParameterSpace
from dmpmanifold.core.task import Task, Typical


class WarpedReach(Task):
    """A 2-D reach: meta (gx_m, gy_m) is the goal, the outcome (x_m, y_m) a mild warp of it.

    ``gx_range_m``: the goal's x range [m]; y is in [0, 1] m. The outcome reaches 0.1 m beyond
    the goal's range in both (the warp's ``0.05 g^2`` terms).
    """

    name = "toy_warped_reach"

    def __init__(self, gx_range_m: tuple[float, float] = (0.0, 1.0)) -> None:
        lo, hi = gx_range_m
        self.meta_space = ParameterSpace({"gx_m": (lo, hi), "gy_m": (0.0, 1.0)})
        self.task_space = ParameterSpace({"x_m": (lo, hi + 0.1), "y_m": (0.0, 1.1)})
        t = np.linspace(0.0, 1.0, 101)
        s = 3 * t**2 - 2 * t**3
        self.typical = Typical(t, np.column_stack([0.5 * s, 0.2 + 0.6 * s]), ("x_m", "y_m"))

    def landmarks(self, meta_si):
        return np.zeros(2), np.asarray(meta_si, float)

    def forward(self, meta_si):
        g = np.asarray(meta_si, float)
        return np.array([g[0] + 0.05 * g[1] ** 2, g[1] + 0.05 * g[0]])
