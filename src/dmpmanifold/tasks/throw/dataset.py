"""Build a task/meta data set: a design over the meta box, simulated by a flight model."""

from __future__ import annotations

from typing import Any

import pandas as pd

from ... import __version__
from .designs import make_design


def simulate_dataset(
    design: str,
    flight: str = "ballistic",
    *,
    q: int | None = None,
    n: int | None = None,
    seed: int | None = None,
    task=None,
    n_jobs: int = 1,
) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Simulate the throws of a design; returns ``(table, metadata)`` ready for ``write_table``."""
    from .simulate import simulate_throws
    from .throw import default_task

    task = task or default_task()
    R, beta, h = make_design(design, q=q, n=n, seed=seed, box=task.config.box)
    res = simulate_throws(R, beta, h, flight=flight, task=task, n_jobs=n_jobs)
    meta = {
        "flight": flight,
        "design": design,
        "q": q,
        "n": int(len(res)),
        "seed": seed,
        "package_version": __version__,
        "task": task.config.to_dict(),
    }
    return res.to_frame(), meta
