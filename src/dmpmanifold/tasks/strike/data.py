"""Simulated strike data sets: a design over the meta box, each strike through the forward model.

The table has one row per strike and the columns ``tau_s, psi_deg, d_m, phi_deg`` (the meta
parameters, then the task parameters, in the units their names say), ready for
``TaskMap(StrikeTask(), ...).fit(table)``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import pandas as pd

from ..._validation import positive_int
from ...core.executor import Executor, execute_table
from ...data.designs import MAX_DESIGN_ROWS, make_meta_design
from ...errors import ValidationError
from .task import StrikeTask

__all__ = ["DESIGNS", "strike_design", "simulate_strike_dataset"]

DESIGNS: tuple[str, ...] = ("factorial", "uniform")

#: largest design accepted (as the throw's data sets: 10^6 strikes)
MAX_STRIKES = MAX_DESIGN_ROWS


def _levels(q: int | tuple[int, int]) -> tuple[int, int]:
    if isinstance(q, (tuple, list)):
        if len(q) != 2:
            raise ValidationError(f"q must be an integer or a pair (q_tau, q_psi), got {q!r}")
        return positive_int(q[0], "q[0] (tau_s)", minimum=2, maximum=1000), positive_int(q[1], "q[1] (psi_deg)", minimum=2, maximum=1000)
    k = positive_int(q, "q", minimum=2, maximum=1000)
    return k, k


def strike_design(task: StrikeTask, design: Literal["factorial", "uniform"] = "factorial", *, q: int | tuple[int, int] = 5,
                  n: int | None = None, seed: int = 0) -> np.ndarray:
    """Meta parameters of a design over the task's meta box, in table units (tau_s, psi_deg).

    ``"factorial"``: ``q`` equally spaced values per axis (or ``(q_tau, q_psi)``), box edges
    included, ``q^2`` (``q_tau q_psi``) rows, tau slowest. ``"uniform"``: ``n`` rows drawn independently and uniformly in the box by
    ``numpy.random.default_rng(seed)``.

    Returns
    -------
    ndarray, shape (q^2, 2) or (n, 2)
    """
    if not isinstance(task, StrikeTask):
        raise ValidationError(f"task must be a StrikeTask, got {type(task).__name__}")
    levels = _levels(q) if design == "factorial" else q  # names the axis of a bad level count
    return make_meta_design(task.meta_space.low, task.meta_space.high, design, q=levels, n=n, seed=seed)


def simulate_strike_dataset(design: Literal["factorial", "uniform"] = "factorial", *, q: int | tuple[int, int] = 5,
                            n: int | None = None, seed: int = 0, task: StrikeTask | None = None,
                            executor: Executor | None = None) -> pd.DataFrame:
    """Simulate strikes over a design: ``tau_s, psi_deg`` -> the rest point's ``d_m, phi_deg``.

    Each row is one strike through :meth:`StrikeTask.outcomes` (the DMP's contact velocity
    ``Rz(psi) v_c tau_typ / tau``, then impact and Coulomb slide).

    Parameters
    ----------
    design : {"factorial", "uniform"}
    q : int or (int, int)
        Values per axis of the factorial design (``q^2`` strikes), or ``(q_tau, q_psi)``.
    n : int
        Strikes of the uniform design.
    seed : int
        Seed of the uniform design.
    task : StrikeTask, optional
        Default ``StrikeTask()``.
    executor : Executor, optional
        What runs the strikes. Default: the task's analytic physics, batched. Another
        executor (the MuJoCo cell, :class:`~dmpmanifold.tasks.strike.cell.MujocoStrikeCell`,
        or a robot's driver) runs each row with ``seed``; strikes without an outcome are
        dropped and counted in ``df.attrs["n_failed"]``.

    Returns
    -------
    DataFrame
        Columns ``tau_s, psi_deg, d_m, phi_deg``.

    Raises
    ------
    ValidationError
        Bad ``design``, ``q``, ``n`` or ``seed``; a strike that leaves the table.
    """
    task = StrikeTask() if task is None else task
    meta = strike_design(task, design, q=q, n=n, seed=seed)  # (n, 2) table units
    if executor is not None:
        return execute_table(task, meta, executor, seed=seed)
    out = task.outcomes(task.meta_space.to_si(meta))  # (n, 2) SI
    if not np.all(np.isfinite(out)):
        i = int(np.flatnonzero(~np.all(np.isfinite(out), axis=1))[0])
        raise ValidationError(f"strike {i} (tau_s={meta[i, 0]:g}, psi_deg={meta[i, 1]:g}) leaves the table")
    task_units = task.task_space.from_si(out)  # (n, 2): d_m, phi_deg
    return pd.DataFrame({"tau_s": meta[:, 0], "psi_deg": meta[:, 1],
                         "d_m": task_units[:, 0], "phi_deg": task_units[:, 1]})
