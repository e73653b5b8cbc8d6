"""Build a task/meta data set: a design over the meta box, thrown by a throw executor.

The design (:mod:`.designs`) says which endpoints to throw; the executor (:mod:`.executors`,
named by a flight name or given as an object) throws them. The executor's name is the
``flight`` of the table's metadata, so a data set says what produced it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from ... import __version__
from ...data.designs import check_seed
from ...errors import ValidationError
from .designs import ROBOT_TEST_SEED, make_design
from .executors import ThrowExecutor, resolve_executor
from .results import failure_counts
from .simulate import simulate_throws
from .throw import ThrowingTask, check_task

__all__ = ["simulate_dataset"]

# the metadata fields simulate_dataset writes itself (an executor's own record may not reuse them)
_OWN_METADATA: tuple[str, ...] = ("flight", "design", "q", "n", "seed", "package_version", "task", "n_failed",
                                  "failed_reasons")


def simulate_dataset(
    design: str,
    flight: str = "ballistic",
    *,
    q: int | None = None,
    n: int | None = None,
    seed: int | None = None,
    task: ThrowingTask | None = None,
    n_jobs: int = 1,
    executor: ThrowExecutor | None = None,
) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Throw the endpoints of a design; returns ``(table, metadata)`` ready for ``write_table``.

    Parameters
    ----------
    design : str
        A design of :mod:`.designs` (``"factorial"``, ``"uniform"``, ``"robot"``, ``"robot_test"``).
    flight : str
        Name of the executor (:func:`~.executors.executor_for`); ignored when ``executor`` is given.
    q, n, seed
        The design's size and seed (``seed`` draws the design's endpoints, not the executor's
        noise: that is the executor's own seed, e.g. ``executor_for("cell", seed=...)``).
    task : ThrowingTask, optional
        The task; the default task if omitted.
    n_jobs : int
        Worker processes for ``"mujoco"``; with ``executor``, set them on the executor.
    executor : ThrowExecutor, optional
        What throws the balls, instead of ``flight``.

    Returns
    -------
    table : DataFrame
        One row per throw with an outcome (:data:`~.columns.ALL_COLUMNS`); throws without
        one (NaN landing) are dropped and counted in ``table.attrs["n_failed"]``;
        ``table.attrs["failures"]`` holds them by reason class (:func:`~.results.reason_class`):
        ``{class: {"count", "first_throw" (its index in the design), "first_R_m",
        "first_beta_deg", "first_h_m", "first_reason" (its full reason)}}``, absent when none failed.
    metadata : dict
        ``flight`` (the executor's name), the design and its size, ``n`` (rows of the table),
        the package version and the task; the executor's own record
        (:meth:`~.executors.ThrowExecutor.dataset_metadata`: ``cell_seed`` for the robot
        cell); when some throws had no outcome, ``n_failed`` and ``failed_reasons``
        (``{reason class: count}``, e.g. ``{"the camera found no ball": 9}``).

    Raises
    ------
    ValidationError
        An unknown design or flight, a bad ``q`` or ``n``, a ``seed`` that is not a
        non-negative integer, or an executor whose ``dataset_metadata()`` is no dict or
        reuses a field of the data set's own.
    """
    if seed is not None:  # else NumPy's SeedSequence errors, which name no argument
        seed = check_seed(seed)
    executor = resolve_executor(flight, executor, n_jobs=n_jobs)
    # asked before any throw: a user's executor must not overwrite what the data set records of
    # itself, and finding that out after minutes of throws would waste them
    extra = executor.dataset_metadata()
    if not isinstance(extra, dict) or set(extra) & set(_OWN_METADATA):
        raise ValidationError(f"{type(executor).__name__}.dataset_metadata() must return a dict whose keys are not "
                              f"the data set's own ({', '.join(_OWN_METADATA)}), got {extra!r}")
    task = check_task(task)
    R, beta, h = make_design(design, q=q, n=n, seed=seed, box=task.config.box)
    if design == "robot_test" and seed is None:
        seed = ROBOT_TEST_SEED  # recorded as drawn, not as null
    res = simulate_throws(R, beta, h, task=task, executor=executor)
    df = res.to_frame()
    ok = np.asarray(res.ok, dtype=bool)  # (n,)
    n_failed = int((~ok).sum())
    if n_failed:
        df = df[ok].reset_index(drop=True)
    meta: dict[str, Any] = {
        "flight": executor.name,
        "design": design,
        "q": q,
        "n": int(len(df)),
        "seed": seed,
        "package_version": __version__,
        "task": task.config.to_dict(),
    }
    meta.update(extra)  # what else made these throws (the robot cell's noise seed)
    if n_failed:
        # only then: the metadata of complete data sets stays as it always was (and their
        # attrs, which pyarrow writes into a Parquet file's schema)
        failures = failure_counts(res.failures())
        meta["n_failed"] = n_failed
        meta["failed_reasons"] = {cls: count for cls, (count, _, _) in failures.items()}
        df.attrs["failures"] = {
            cls: {"count": count, "first_throw": first, "first_R_m": float(R[first]),
                  "first_beta_deg": float(np.rad2deg(beta[first])), "first_h_m": float(h[first]), "first_reason": why}
            for cls, (count, first, why) in failures.items()
        }
    df.attrs["n_failed"] = n_failed
    df.attrs["executor"] = executor.name
    return df, meta
