"""Meta parameters -> task parameters for one throw or a million: ``simulate_throws``.

:func:`simulate_throws` checks the throws' meta parameters and hands them to a throw
*executor* (:mod:`.executors`): an analytic flight model (:class:`~.executors.FlightExecutor`),
the MuJoCo cell (:class:`~.executors.MujocoThrowCell`) or a user's own
:class:`~.executors.ThrowExecutor`. A flight name (``"drag"``, ``"mujoco"``) is resolved once by
:func:`~.executors.executor_for`; this module knows no executor by name.
"""

from __future__ import annotations

import numpy as np

from ...data.designs import check_seed
from .executors import ThrowExecutor, resolve_executor
from .results import ThrowResult
from .throw import ThrowingTask

__all__ = ["ThrowResult", "simulate_throws"]


def simulate_throws(
    R: np.ndarray,
    beta: np.ndarray,
    h: np.ndarray,
    flight: str = "ballistic",
    task: ThrowingTask | None = None,
    enforce_box: bool = True,
    n_jobs: int = 1,
    *,
    executor: ThrowExecutor | None = None,
    seed: int | None = None,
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
        Name of the executor (:func:`~.executors.executor_for`): a flight model of
        :mod:`dmpmanifold.tasks.throw.flight`, or ``"mujoco"``, the whole throw on the
        physics-engine HP6 (:mod:`dmpmanifold.tasks.throw.engine`; ~0.2 s per throw).
        Ignored when ``executor`` is given (another name beside it is refused).
    task : ThrowingTask, optional
        The task (typical throw and fixed meta parameters); the default task if omitted.
    enforce_box : bool
        Refuse meta parameters outside the task's box (default). False simulates them: the
        motion model is defined there, but the arm check over the box no longer vouches for it.
    n_jobs : int
        Worker processes for ``"mujoco"`` (joblib); the other models are vectorised. With
        ``executor``, set it on the executor instead.
    executor : ThrowExecutor, optional
        What throws the balls, instead of ``flight``.
    seed : int, optional
        Seed of the executor's random draws (the engine's release jitter); None: the
        executor's own default.

    Returns
    -------
    ThrowResult
        ``flight`` is the executor's name.

    Raises
    ------
    ValidationError
        Unknown flight name, a ``task`` that is not a ThrowingTask, malformed meta parameters,
        a ``seed`` that is not a non-negative integer.
    OutOfRangeError
        A meta parameter lies outside the task's meta-parameter box.
    """
    if seed is not None:  # a negative seed would fail deep in the executor's default_rng([seed, i])
        seed = check_seed(seed)
    executor = resolve_executor(flight, executor, n_jobs=n_jobs)
    return executor.throws(R, beta, h, task, enforce_box=enforce_box, seed=seed)
