"""The throws' worker pool is never larger than the number of throws: a worker per throw at
most, none started for nothing (``dataset --flight mujoco --n 2 --jobs 4`` starts two).

Pins the decision, not a timing: joblib's ``Parallel`` is replaced by a recorder that runs the
chunks in this process, and the chunk worker by a stub, so no MuJoCo model is built."""

import joblib
import numpy as np
import pytest

from dmpmanifold.tasks.throw.cell import sim as cell_sim
from dmpmanifold.tasks.throw.engine import sim as engine_sim


@pytest.fixture
def pools(monkeypatch):
    """The ``n_jobs`` of every pool started, and the chunks (throw indices) each ran."""
    started = []

    class Recorder:
        def __init__(self, n_jobs=None, **kwargs):
            started.append({"n_jobs": n_jobs, "chunks": []})

        def __call__(self, calls):
            out = []
            for f, args, kwargs in calls:
                started[-1]["chunks"].append([int(i) for i in args[4]])
                out.append(f(*args, **kwargs))
            return out

    monkeypatch.setattr(joblib, "Parallel", Recorder)
    monkeypatch.setattr(joblib, "cpu_count", lambda *a, **k: 16)  # n_jobs=-1: more CPUs than throws, on any machine
    return started


def _stub(task, R, beta, h, index, options):
    return [f"stub {int(i)}" for i in index]  # a reason string: the throw "failed", in order


SIMULATORS = {
    "engine": (engine_sim, lambda R, b, h, n_jobs: engine_sim.simulate_engine_throws(
        R, b, h, n_jobs=n_jobs, on_unreachable="nan")),
    "cell": (cell_sim, lambda R, b, h, n_jobs: cell_sim.simulate_cell_throws(
        R, b, h, n_jobs=n_jobs, camera=False, on_unreachable="nan")),
}


@pytest.mark.parametrize("which", list(SIMULATORS))
@pytest.mark.parametrize("n, n_jobs, expected", [(2, 4, 2), (2, -1, 2), (3, 2, 2), (5, 100, 5)])
def test_the_pool_has_at_most_one_worker_per_throw(monkeypatch, pools, which, n, n_jobs, expected):
    module, simulate = SIMULATORS[which]
    monkeypatch.setattr(module, "_run_chunk", _stub)
    R, beta, h = np.full(n, 0.6), np.linspace(-0.1, 0.1, n), np.full(n, 0.9)
    res = simulate(R, beta, h, n_jobs)
    assert len(pools) == 1 and pools[0]["n_jobs"] == expected
    chunks = pools[0]["chunks"]
    assert len(chunks) == expected and all(chunks)  # no worker without a throw
    assert sorted(i for c in chunks for i in c) == list(range(n))
    assert res.reason == tuple(f"stub {i}" for i in range(n))  # every throw once, in order


@pytest.mark.parametrize("which", list(SIMULATORS))
def test_one_throw_or_one_job_starts_no_pool(monkeypatch, pools, which):
    module, simulate = SIMULATORS[which]
    monkeypatch.setattr(module, "_run_chunk", _stub)
    simulate([0.6], [0.0], [0.9], 4)
    simulate([0.6, 0.6], [0.0, 0.1], [0.9, 0.9], 1)
    assert pools == []
