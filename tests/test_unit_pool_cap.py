"""The study's unit pool is never larger than the number of units left to run: a rerun with one
unit missing and ``--jobs 4`` started four worker processes (each importing ~860 modules) for it.

Pins the decision, not a timing: joblib's ``Parallel`` (as the unit runner names it) is replaced
by a recorder that runs the units in this process, as tests/test_worker_cap.py does for the throws.
"""

import os

import joblib
import pytest

from dmpmanifold.study import units
from dmpmanifold.study.cache import StepCache


@pytest.fixture
def pools(monkeypatch):
    """The ``n_jobs`` of every pool started, and the units each ran."""
    started = []

    class Recorder:
        def __init__(self, n_jobs=None, **kwargs):
            started.append({"n_jobs": n_jobs, "units": 0})

        def __call__(self, calls):
            for f, args, kwargs in calls:
                started[-1]["units"] += 1
                yield f(*args, **kwargs)

    monkeypatch.setattr(units, "Parallel", Recorder)
    # jobs=-1: more cores than units, on any machine (the count joblib's loky backend reads)
    monkeypatch.setattr(joblib._parallel_backends, "cpu_count", lambda *a, **k: 16)
    return started


def _square(scale, x):
    return {"value": scale * x * x}


def _run(cache, items, jobs, **kwargs):
    keys = {(x,): f"k{x}" for x in items}
    return units.run_units(cache, "sq", keys, _square, (3,), jobs, "squares", False, **kwargs)


@pytest.mark.parametrize("n_units, jobs, expected", [(2, 4, 2), (2, -1, 2), (3, 2, 2), (5, 100, 5), (20, -1, 16),
                                                     (20, -2, 15), (1, 4, 1), (1, -1, 1), (3, 1, 1)])
def test_the_pool_has_at_most_one_worker_per_pending_unit(tmp_path, pools, n_units, jobs, expected):
    out = _run(StepCache(tmp_path), range(n_units), jobs)
    assert pools == [{"n_jobs": expected, "units": n_units}]
    assert out == {(x,): {"value": 3 * x * x} for x in range(n_units)}


def test_a_rerun_sizes_the_pool_by_the_units_left_not_all_units(tmp_path, pools):
    cache = StepCache(tmp_path)
    first = _run(cache, range(3), 4)
    cache.path("sq", "k1").unlink()  # one unit lost (an interrupted run): the rerun computes it alone
    again = _run(cache, range(3), 4)
    assert pools == [{"n_jobs": 3, "units": 3}, {"n_jobs": 1, "units": 1}]
    assert again == first
    assert _run(cache, range(3), 4) == first and len(pools) == 2  # all cached: no pool at all


def _where(_):
    return {"pid": os.getpid()}


def test_one_pending_unit_runs_in_this_process_with_the_real_joblib(tmp_path):
    # joblib runs n_jobs=1 in the calling process: no worker started for the one unit
    keys = {("only",): "k"}
    out = units.run_units(StepCache(tmp_path), "where", keys, _where, (), 4, "where", False)
    assert out == {("only",): {"pid": os.getpid()}}
