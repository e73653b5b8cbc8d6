"""What a batch of throws produced: :class:`ThrowResult`, the one record every throw executor returns.

It lives apart from the executors (:mod:`.executors`) and from :func:`~.simulate.simulate_throws`
so that each of them -- the analytic flight models, the engine cell, a user's own executor --
can build one without importing the others.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ...errors import ValidationError
from .columns import ALL_COLUMNS

__all__ = ["NO_REASON", "ThrowResult", "failure_counts", "reason_class"]

NO_REASON: str = "no reason given"
"""The class of a failed throw whose executor said nothing of why (:func:`reason_class`)."""

# (what a reason holds, its short class), first match wins: the words of the package's executors
# (the robot cell's camera and contact release, the engine's flight, the IK's plan)
_REASON_CLASSES: tuple[tuple[str, str], ...] = (
    ("NoBallError", "the camera found no ball"),
    ("MultipleBallsError", "the camera found several balls"),
    ("DetectionError", "the camera could not read the landing"),
    ("RenderingUnavailableError", "the camera could not render"),
    ("did not leave the cup", "the ball did not leave the cup"),
    ("never sat in the cup", "the ball never sat in the cup"),
    ("did not land", "the ball did not land"),
    ("ended before the ball landed", "the ball did not land"),
    ("the arm cannot follow", "the arm cannot follow the throw"),
    ("diverged", "the simulation diverged"),
    ("bad acceleration", "the simulation diverged"),
)


@dataclass(frozen=True)
class ThrowResult:
    """Per-throw outcome of a throw executor (:func:`~.simulate.simulate_throws`), SI units, radians.

    A throw with no outcome (unreachable for the engine, a robot-cell ball that did not leave
    the cup or that the camera did not find, a user executor's failed run) holds NaN in its task
    parameters and landing state, and says why in ``reason``. Its release state is NaN too,
    unless the ball was released (the robot cell's camera missed a ball that had landed).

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
    reason : tuple of str, length n
        Why each throw has no outcome, in the executor's words; ``""`` where it has one (and
        where an executor gave no reason). Omitted (None): ``""`` for every throw.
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
    reason: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        n = len(self)
        if self.reason is None:
            # frozen: the executors that know no reason (the flight models) leave it out
            object.__setattr__(self, "reason", ("",) * n)
            return
        if isinstance(self.reason, str) or not isinstance(self.reason, Sequence) or len(self.reason) != n \
                or not all(isinstance(x, str) for x in self.reason):
            raise ValidationError(f"ThrowResult reason must be {n} string(s), one per throw (\"\" where it has an "
                                  f"outcome), got {self.reason!r}")
        object.__setattr__(self, "reason", tuple(self.reason))

    def failures(self) -> list[tuple[int, str]]:
        """``(index, reason)`` of each throw without an outcome, in order (reason ``""`` if none was given)."""
        return [(int(i), self.reason[i]) for i in np.flatnonzero(~self.ok)]  # type: ignore[index]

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


def reason_class(reason: str) -> str:
    """The short class of a failed throw's reason (``"the camera found no ball"``), to count failures by.

    The package's executors' reasons map to a fixed phrase each; another reason (a user
    executor's) is its own class, up to its first ``": "``; an empty one is :data:`NO_REASON`.
    """
    text = str(reason).strip()
    if not text:
        return NO_REASON
    for key, cls in _REASON_CLASSES:
        if key in text:
            return cls
    return text.split(": ", 1)[0]


def failure_counts(failures: Sequence[tuple[int, str]]) -> dict[str, tuple[int, int, str]]:
    """Failed throws by :func:`reason_class`: ``{class: (count, first index, first full reason)}``.

    Classes in the order of their first throw, so a report reads as the batch ran.
    """
    out: dict[str, tuple[int, int, str]] = {}
    for i, reason in failures:
        cls = reason_class(reason)
        n, first, text = out.get(cls, (0, i, reason))
        out[cls] = (n + 1, first, text)
    return out
