"""Meta parameters -> task parameters for one throw or a million: ``simulate_throws``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .columns import ALL_COLUMNS
from ...errors import ValidationError
from .flight import ENGINE_FLIGHT, THROW_MODELS, check_flight, land, release_velocity
from .throw import ThrowingTask, check_meta, default_task, endpoint_position


@dataclass(frozen=True)
class ThrowResult:
    """Per-throw outcome of :func:`simulate_throws` (SI units, radians).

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
        The flight model used.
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

    def to_frame(self) -> pd.DataFrame:
        """The data-set table: one row per throw, units in the column names, angles in degrees."""
        p, v, q = self.release_position, self.release_velocity, self.landing_position
        cols = [
            self.R, np.rad2deg(self.beta), self.h, self.r, np.rad2deg(self.alpha), self.release_time,
            p[:, 0], p[:, 1], p[:, 2], v[:, 0], v[:, 1], v[:, 2], np.linalg.norm(v, axis=1),
            q[:, 0], q[:, 1], q[:, 2],
        ]
        return pd.DataFrame(dict(zip(ALL_COLUMNS, cols)))


def simulate_throws(
    R: np.ndarray,
    beta: np.ndarray,
    h: np.ndarray,
    flight: str = "ballistic",
    task: ThrowingTask | None = None,
    enforce_box: bool = True,
    n_jobs: int = 1,
) -> ThrowResult:
    """Throw a batch of balls: endpoint meta parameters -> landing task parameters.

    Parameters
    ----------
    R : array_like, shape (n,)
        Endpoint radius from the base axis [m].
    beta : array_like, shape (n,)
        Endpoint azimuth [rad] (0 = straight ahead, +x; positive counter-clockwise from above).
    h : array_like, shape (n,)
        Endpoint height above the floor [m].
    flight : {"ballistic", "attenuated", "drag", "attenuated_drag", "mujoco"}
        Flight model (see :mod:`dmpmanifold.tasks.throw.flight`); ``"mujoco"`` runs the whole throw on
        the physics-engine HP6 (:mod:`dmpmanifold.tasks.throw.engine`; ~0.2 s per throw).
    task : ThrowingTask, optional
        The task (typical throw and fixed meta parameters); the default task if omitted.
    enforce_box : bool
        Refuse meta parameters outside the task's box (default). False simulates them: the
        motion model is defined there, but the arm check over the box no longer vouches for it.
    n_jobs : int
        Worker processes for ``"mujoco"`` (joblib); the other models are vectorised.

    Returns
    -------
    ThrowResult

    Raises
    ------
    OutOfRangeError
        A meta parameter lies outside the task's meta-parameter box.
    """
    check_flight(flight, THROW_MODELS)
    if task is not None and not isinstance(task, ThrowingTask):
        raise ValidationError(f"task must be a ThrowingTask or None, got {type(task).__name__}")
    task = task or default_task()
    R, beta, h = check_meta(R, beta, h, task.config.box if enforce_box else None)
    if flight == ENGINE_FLIGHT:
        from .engine.sim import simulate_engine_throws

        return simulate_engine_throws(R, beta, h, task=task, n_jobs=n_jobs, enforce_box=enforce_box).to_throw_result()
    rel = task.release_from_transforms(task.transforms_to(endpoint_position(R, beta, h)))
    v = release_velocity(flight, rel.velocity_mps, R, beta, task.R_max_m)
    landing = land(flight, rel.position_m, v)
    q = landing.position_m
    return ThrowResult(
        R=R, beta=beta, h=h,
        r=np.hypot(q[:, 0], q[:, 1]), alpha=np.arctan2(q[:, 1], q[:, 0]),
        release_time=rel.time_s, release_position=rel.position_m, release_velocity=v,
        landing_position=q, flight_time=landing.time_s, flight=flight,
    )
