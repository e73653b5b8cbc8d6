"""``--scheduler tcp://HOST:PORT``: the same data and study results on a Dask cluster as locally.

The cluster is a ``distributed.LocalCluster`` started here (two worker processes, one thread
each, on this machine); the commands reach it only through its address, as a remote one.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import distributed  # in the test extra: a machine set up with the README's command has it
import pytest

from dmpmanifold import _distributed
from dmpmanifold._distributed import SchedulerError, task_chunks, use_scheduler
from dmpmanifold.cli import main

DIFF_TOOL = Path(__file__).resolve().parent.parent / "tools" / "diff_results.py"
# a small study: one flight, one size, one kernel count (refused here before any work)
STUDY = ["reproduce", "--quick", "--flight", "ballistic", "--sizes", "2", "--kernels", "2", "--no-progress"]
# the study run three times here, as a settings file (`--config`), smaller still: every step and
# every kind of unit of the study (kernel counts; sizes with kernel map, network grid and
# baselines; Table I's three sources; the throw box; the library), 10 units, on small sets. Table I's robot throws on a
# kinematic model: on the MuJoCo engine (the default) its three units were 20 of a run's 34 s, and
# the engine on the cluster is the data-set test's (above). `--quick` (in the command) keeps the
# throw box's and the library's quick grids; this file has no [quick] table of its own.
STUDY_TOML = """\
seed = 0
flights = ["ballistic"]
test_n = 40
[complexity]
n = 100
lle_neighbors = 12
[kernels]
k = [2]
train_q = 3
[sizes]
q = [2]
n_kernels = { ballistic = 3 }
baselines = ["knn", "linear"]
[dnn]
hidden_layers = [3]
neurons = [10, 32]
learning_rates = [0.01]
max_epochs = 150
patience = 10
[table1]
robot_flight = "attenuated_drag"
n_kernels = 2
sim_q = 3
robot_test_seed = 12
"""


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as c:
        yield c


def _diff(a: Path, b: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(DIFF_TOOL), str(a / "results.json"), str(b / "results.json")],
                          capture_output=True, text=True)


def _has_torch() -> bool:
    return "torch" in sys.modules


def test_every_worker_imports_pytorch_before_its_first_task():
    # a worker unpickling a task while its running task imported torch met the partly
    # initialised module and died ("partially initialized module 'torch' has no attribute 'jit'")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as c:
        with distributed.Client(c.scheduler_address) as probe:
            assert not any(probe.run(_has_torch).values())  # a fresh worker has not
        with use_scheduler(c.scheduler_address) as client:
            assert all(client.run(_has_torch).values())
            c.scale(2)  # and one that joins later
            client.wait_for_workers(2, timeout=60)
            ran = client.run(_has_torch)
            assert len(ran) == 2 and all(ran.values()), ran


def test_mujoco_dataset_on_the_cluster_is_byte_identical_to_a_local_one(cluster, tmp_path):
    common = ["dataset", "--flight", "mujoco", "--design", "uniform", "--n", "6", "--seed", "3"]
    assert main([*common, "--out", str(tmp_path / "local.csv")]) == 0
    assert main([*common, "--out", str(tmp_path / "cluster.csv"), "--scheduler", cluster.scheduler_address]) == 0
    local = (tmp_path / "local.csv").read_bytes()
    assert local.count(b"\n") == 6 + 2  # metadata line, header, 6 throws: the throws really ran
    assert (tmp_path / "cluster.csv").read_bytes() == local


def test_the_cluster_ran_the_throws_in_tasks_of_several_throws(cluster):
    from dmpmanifold.tasks.throw.engine.sim import simulate_engine_throws

    with use_scheduler(cluster.scheduler_address) as client:
        assert _distributed.cluster_threads() == 2
        with distributed.get_task_stream(client) as stream:
            batch = simulate_engine_throws([0.55, 0.6, 0.65, 0.68], [0.1, -0.2, 0.3, 0.0], [0.7, 0.9, 1.1, 0.8])
    assert _distributed.cluster_threads() == 0  # the cluster is left behind with the block
    assert batch.ok.all() and len(batch) == 4
    workers = set(cluster.scheduler_info["workers"])
    ran = [t for t in stream.data if t["worker"] in workers]
    assert len(ran) == 2  # 4 throws on 2 worker threads: 2 tasks of 2 throws, not 4 of one


def test_task_chunks_cover_every_item_once_and_keep_tasks_long():
    for n, workers, cap in ((1, 2, 32), (6, 2, 32), (100, 2, 32), (1000, 64, 32), (7, 10, 3)):
        chunks = task_chunks(n, workers, cap)
        flat = [i for c in chunks for i in c]
        assert flat == list(range(n))
        assert max(len(c) for c in chunks) <= cap
        assert len(chunks) >= min(n, workers)  # every worker gets a task when there are enough items
        assert max(len(c) for c in chunks) - min(len(c) for c in chunks) <= 1  # no straggler task
    assert task_chunks(0, 2, 32) == []


def _start(*args: str) -> subprocess.Popen:
    """``dmpmanifold ARGS`` in its own process, as a user runs it (this process's caches, filled
    by earlier tests without BLAS pinned to one thread, must not stand in for a fresh run's)."""
    return subprocess.Popen([str(Path(sys.executable).parent / "dmpmanifold"), *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _finish(p: subprocess.Popen) -> None:
    """Wait for a command of :func:`_start`; it must succeed."""
    try:
        _, err = p.communicate(timeout=600)
    finally:
        if p.poll() is None:  # timed out, or the test stopped here: the command goes too
            p.kill()
            p.communicate()
    assert p.returncode == 0, err[-2000:]


def _on_the_cluster(cluster, *args: str) -> int:
    """``dmpmanifold ARGS`` (a study with ``--scheduler``) to its end; returns how many study units
    the cluster's workers ran meanwhile (joblib's Dask tasks ``batch_of__indexed_N_calls-...``)."""
    with distributed.Client(cluster.scheduler_address) as client, distributed.get_task_stream(client) as stream:
        _finish(_start(*args))
    workers = set(cluster.scheduler_info["workers"])
    calls = [re.match(r"batch_of__indexed_(\d+)_calls-", str(t["key"])) for t in stream.data if t["worker"] in workers]
    return sum(int(m.group(1)) for m in calls if m)


@pytest.mark.slow
def test_reproduce_on_the_cluster_gives_the_local_results_and_resumes_from_the_cache(cluster, tmp_path):
    local, remote = tmp_path / "local", tmp_path / "cluster"
    config = tmp_path / "study.toml"
    config.write_text(STUDY_TOML)
    study = ["reproduce", "--quick", "--config", str(config), "--no-progress"]
    # the local reference runs alongside the cluster runs, on one core: --jobs 1 computes its
    # units in its own process, with the numbers of local workers (run_study pins BLAS to one
    # thread for that) and without starting a pool of them
    reference = _start(*study, "--jobs", "1", "--out", str(local))
    try:
        ran = _on_the_cluster(cluster, *study, "--out", str(remote), "--scheduler", cluster.scheduler_address)
        first = tmp_path / "first"
        first.mkdir()
        shutil.copy2(remote / "results.json", first / "results.json")
        n_units = json.loads((first / "results.json").read_text())["cache"]["misses"]
        assert n_units == 10
        assert ran == n_units, ran  # the units were the cluster's work

        # an interrupted cluster run: the units of the kernel and size steps never finished (their
        # cache files are gone)
        lost = [p for p in (remote / "cache").iterdir() if p.name.startswith(("kernels-", "sizes-"))]
        assert len(lost) == 5
        for p in lost:
            p.unlink()
        ran = _on_the_cluster(cluster, *study, "--out", str(remote), "--scheduler", cluster.scheduler_address)
        cache = json.loads((remote / "results.json").read_text())["cache"]
        assert cache == {"hits": n_units - len(lost), "misses": len(lost)}
        assert ran == len(lost), ran  # only the lost ones, and on the cluster
    except BaseException:
        reference.kill()
        reference.communicate()
        raise
    _finish(reference)
    for cluster_run in (first, remote):  # the whole run, and the resumed one
        diff = _diff(local, cluster_run)
        assert diff.returncode == 0, diff.stdout[-2000:]


def test_an_unreachable_scheduler_fails_fast_with_exit_2_before_any_work(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(_distributed, "CONNECT_TIMEOUT_S", 1.0)
    out = tmp_path / "d.csv"
    code = main(["dataset", "--flight", "mujoco", "--design", "uniform", "--n", "4", "--seed", "0",
                 "--out", str(out), "--scheduler", "tcp://127.0.0.1:9"])
    err = capsys.readouterr().err
    assert code == 2
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()
    code = main([*STUDY, "--out", str(tmp_path / "r"), "--scheduler", "tcp://127.0.0.1:9"])
    assert code == 2 and not (tmp_path / "r" / "cache").exists()


def test_a_malformed_address_or_a_flight_without_work_to_send_is_refused(tmp_path, capsys):
    assert main(["dataset", "--flight", "mujoco", "--design", "uniform", "--n", "4", "--seed", "0",
                 "--out", str(tmp_path / "d.csv"), "--scheduler", "localhost"]) == 2
    assert "tcp://HOST:8786" in capsys.readouterr().err
    assert main(["dataset", "--design", "uniform", "--n", "4", "--seed", "0",
                 "--out", str(tmp_path / "d.csv"), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert "needs --flight mujoco" in capsys.readouterr().err


def test_without_distributed_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(SchedulerError, match=r'pip install "dmpmanifold\[dask\]"'):
        with use_scheduler("tcp://127.0.0.1:9"):
            pass


def _cwd() -> str:
    import os

    return os.getcwd()


def test_a_measured_set_the_workers_would_read_as_another_file_is_refused_before_any_work(cluster, tmp_path, capsys,
                                                                                         monkeypatch):
    # Table I's units read --robot-test on the workers, at the path as given: a relative one in
    # the worker's folder. A worker there found another file of that name and its numbers
    # filled the report (and the cache, under this file's digest), or found none.
    import os

    from dmpmanifold.tasks.throw.study import run as study_run

    here, there = tmp_path / "here", tmp_path / "there"
    here.mkdir()
    there.mkdir()
    for folder, seed in ((here, "3"), (there, "4")):
        assert main(["dataset", "--flight", "ballistic", "--design", "uniform", "--n", "12", "--seed", seed,
                     "--member", "single", "--out", str(folder / "robot_test.csv")]) == 0
    capsys.readouterr()

    def started(*args, **kwargs):
        raise AssertionError("the study started")

    monkeypatch.setattr(study_run, "run_study", started)
    monkeypatch.chdir(here)
    address = cluster.scheduler_address
    with distributed.Client(address) as client:
        before = set(client.run(_cwd).values())
        client.run(os.chdir, str(there))
        try:
            command = [*STUDY, "--out", "r", "--robot-test", "robot_test.csv", "--scheduler", address]
            assert main(command) == 2
            err = capsys.readouterr().err.strip()
            assert len(err.splitlines()) == 1
            assert ("--robot-test robot_test.csv: the study reads it on the workers, and worker tcp://" in err
                    and f"of the Dask scheduler at {address} holds another file there, a relative path being read in "
                    "the worker's folder; give a path where every worker sees this same file" in err), err
            (there / "robot_test.csv").unlink()
            assert main(command) == 2
            assert "has no such file" in capsys.readouterr().err
            assert not (here / "r" / "cache").exists()
            # the same file at its absolute path: nothing to refuse
            with use_scheduler(address) as checked:
                _distributed.check_files_on_workers(checked, address, {"--robot-test": str(here / "robot_test.csv"),
                                                                       "--robot-train": None})
        finally:
            for cwd in before:
                client.run(os.chdir, cwd)
