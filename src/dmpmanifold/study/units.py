"""A study's units of work through its cache: hits read back, misses run in workers and stored.

Both studies (the throw's ``reproduce`` and the generic task study) run their steps as
independent units keyed by the settings they depend on. :func:`run_units` reads the cached
ones, runs the rest through joblib (local processes, or a Dask cluster inside
:func:`dmpmanifold._distributed.use_scheduler`) and stores each result *as it finishes*, so an
interrupted run keeps every finished unit, not only those ahead of the longest one still
running. Results are keyed by item: the order they arrive in changes nothing.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

import joblib
from joblib import Parallel, delayed
from tqdm.auto import tqdm

from .._interrupt import raise_if_interrupted
from .cache import StepCache


def _indexed(k: int, call: Callable[..., Any], *args: Any) -> tuple[int, Any]:
    """``(k, call(*args))``: which unit a result finishing out of order is.

    The network module (PyTorch, ~190 MB of memory) is loaded before every unit, not by the
    first network unit: loky measures a worker's memory after its first unit and replaces a
    worker that grows 300 MB beyond that, warning of a memory leak. A worker whose first unit
    was a kernel map grew past it in every full throw study (PyTorch, then a 1,000-tuple GP),
    was replaced, and its successor loaded everything again. Loaded once per process, it costs
    nothing after the first unit.
    """
    from ..estimators import dnn  # noqa: F401 (loaded for its memory, see above)

    return k, call(*args)


def run_units(cache: StepCache, name: str, keys: Mapping[tuple, str], call: Callable[..., Any], leading: tuple,
              jobs: int, desc: str, progress: bool) -> dict[tuple, Any]:
    """``call(*leading, *item)`` for every item of ``keys`` not in ``cache`` yet; all results by item.

    Parameters
    ----------
    cache : StepCache
    name : str
        The step's name in the cache.
    keys : mapping of tuple to str
        Each item and its cache key, in the order the units are started.
    call, leading
        What a unit runs: ``call(*leading, *item)`` (picklable, for the workers).
    jobs : int
        joblib workers at most (-1: every core, -2: all but one, as joblib counts); never more
        than the units not cached yet, and one of them runs in this process.
    desc, progress
        The progress bar's label, and whether it is shown.
    """
    results: dict[tuple, Any] = {}
    todo = []
    for item, key in keys.items():
        hit = cache.get(name, key)
        if hit is not None:
            results[item] = hit
        else:
            todo.append((item, key))
    # closed on the way out too: an interrupt otherwise left the bar mid-line, the command's
    # 'interrupted' written after it on that line and the bar drawn again below it
    with tqdm(total=len(keys), initial=len(keys) - len(todo), desc=desc, disable=not progress, leave=True) as bar:
        if todo:
            # a worker per missing unit at most, as the throw pools do (tasks/throw/engine/sim.py): a
            # rerun with one unit left and --jobs 4 started four worker processes of ~860 modules each.
            # joblib runs n_jobs=1 in this process, which gives a unit's numbers as a worker does
            # (one BLAS and one torch thread wherever it runs: --jobs 1 relies on that already); on a
            # cluster n_jobs changes nothing (Dask's backend counts the cluster's threads)
            n_jobs = min(len(todo), joblib.effective_n_jobs(int(jobs)))  # joblib's count (-1: every core; 0 refused)
            runner = Parallel(n_jobs=n_jobs, return_as="generator_unordered")
            for k, out in runner(delayed(_indexed)(k, call, *leading, *item) for k, (item, _) in enumerate(todo)):
                item, key = todo[k]
                cache.put(name, key, out)
                results[item] = out
                bar.update(1)
                raise_if_interrupted()  # a Ctrl-C swallowed in a __del__ stops here (dmpmanifold._interrupt)
    return results
