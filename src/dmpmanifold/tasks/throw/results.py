"""What a batch of throws produced: :class:`ThrowResult`, the one record every throw executor returns.

It lives apart from the executors (:mod:`.executors`) and from :func:`~.simulate.simulate_throws`
so that each of them -- the analytic flight models, the engine cell, a user's own executor --
can build one without importing the others.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .columns import ALL_COLUMNS

__all__ = ["ThrowResult"]


@dataclass(frozen=True)
class ThrowResult:
    """Per-throw outcome of a throw executor (:func:`~.simulate.simulate_throws`), SI units, radians.

    A throw with no outcome (unreachable for the engine, or a user executor's failed run) holds
    NaN in its task parameters and landing state.

    Attributes
    ----------
    R, beta, h : ndarray, shape (n,)
        Meta parameters: endpoint radius [m], azimuth [rad], height [m].
    r, alpha : ndarray, shape (n,)
        Task parameters: landing radius from the base axis [m] and azimuth [rad].
    release_time : ndarray, shape (n,)
        Time of the release from the start of the motion [s].
    release_position, release_velocity : ndarray, shape (n, 3)
        Ball state at release [m], [m/s] (after Eq. 6 for attenuated models).
    landing_position : ndarray, shape (n, 3)
        Ball centre at landing [m].
    flight_time : ndarray, shape (n,)
        Time from release to landing [s].
    flight : str
        The flight model used (the executor's name).
    """

    R: np.ndarray
    beta: np.ndarray
    h: np.ndarray
    r: np.ndarray
    alpha: np.ndarray
    release_time: np.ndarray
    release_position: np.ndarray
    release_velocity: np.ndarray
    landing_position: np.ndarray
    flight_time: np.ndarray
    flight: str

    def __len__(self) -> int:
        return int(self.r.shape[0])

    @property
    def ok(self) -> np.ndarray:
        """Whether each throw has an outcome (finite landing radius and azimuth); shape (n,)."""
        return np.isfinite(self.r) & np.isfinite(self.alpha)

    def to_frame(self) -> pd.DataFrame:
        """The data-set table: one row per throw, units in the column names, angles in degrees."""
        p, v, q = self.release_position, self.release_velocity, self.landing_position
        cols = [
            self.R, np.rad2deg(self.beta), self.h, self.r, np.rad2deg(self.alpha), self.release_time,
            p[:, 0], p[:, 1], p[:, 2], v[:, 0], v[:, 1], v[:, 2], np.linalg.norm(v, axis=1),
            q[:, 0], q[:, 1], q[:, 2],
        ]
        return pd.DataFrame(dict(zip(ALL_COLUMNS, cols)))
