"""``--scheduler`` as a new user meets it: a mistyped address, a worker without the package, a
cluster of one worker thread.

The clusters here are in-process ``LocalCluster``s (threads, no worker processes): each test
takes a second or two, and what they check does not depend on worker processes.
"""

from __future__ import annotations

import distributed
import pytest
from joblib import Parallel, delayed

from dmpmanifold import _dask_preload, _distributed
from dmpmanifold._distributed import SchedulerError, connect, use_scheduler
from dmpmanifold.cli import main

DATASET = ["dataset", "--flight", "mujoco", "--design", "uniform", "--n", "2", "--seed", "0"]


@pytest.fixture()
def no_client(monkeypatch):
    """A ``distributed.Client`` built here fails the test: the address must be refused before one exists
    (a Client that fails on its address is left half-built; its ``__del__`` waits 10 s at exit and
    prints a traceback after the command's line)."""
    def refuse(*args, **kwargs):
        raise AssertionError(f"distributed.Client{args} was built for a malformed address")

    monkeypatch.setattr(distributed, "Client", refuse)


@pytest.mark.parametrize("address, named", [
    ("http://127.0.0.1:8786", "unknown scheme 'http'"),
    (" tcp://127.0.0.1:8786", "unknown scheme ' tcp'"),
    ("tcp://127.0.0.1", "missing port number"),
    ("tcp://127.0.0.1:99999", "port outside 1-65535"),
    ("tcp://:8786", "no host"),
    ("inproc://x", "no scheduler of this process"),
    ("inproc://192.0.2.2/1/1", "no scheduler of this process"),
    ("tls://127.0.0.1:8786", "TLS certificates"),
])
def test_a_malformed_address_is_refused_by_name_before_any_client(no_client, address, named):
    with pytest.raises(SchedulerError, match="tcp://HOST:8786|TLS certificates") as err:
        connect(address, timeout_s=1.0)
    assert named in str(err.value) and "cannot reach" not in str(err.value)


def test_the_command_refuses_an_http_address_in_one_line_with_exit_2(no_client, tmp_path, capsys):
    out = tmp_path / "d.csv"
    assert main([*DATASET, "--out", str(out), "--scheduler", "http://127.0.0.1:8786"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "unknown scheme 'http'" in err, err
    assert not out.exists()


@pytest.fixture()
def in_process_cluster():
    """One worker of one thread in this process (the shape of one ``dask worker --nthreads 1``)."""
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0") as c:
        yield c


def _unimportable():
    raise ModuleNotFoundError("No module named 'dmpmanifold'")


def test_a_worker_without_the_package_is_named_with_the_install_command(in_process_cluster, monkeypatch):
    # the worker unpickles the preload plugin first: where dmpmanifold is missing, that import fails
    monkeypatch.setattr(_dask_preload.PreloadModules, "__reduce__", lambda self: (_unimportable, ()))
    with pytest.raises(SchedulerError, match=r"cannot load dmpmanifold \(.*No module named 'dmpmanifold'.*\); "
                                             r'install the same version on every worker: pip install -e "\.\[dask\]"'):
        with use_scheduler(in_process_cluster.scheduler_address, timeout_s=10):
            pass


def _on_a_worker() -> bool:
    try:
        distributed.get_worker()
    except ValueError:  # not in a Dask worker: joblib ran it in the calling thread
        return False
    return True


def test_a_cluster_of_one_worker_thread_gets_the_work(in_process_cluster):
    # joblib runs a call it counts one worker for in the caller, one item after another
    with use_scheduler(in_process_cluster.scheduler_address, timeout_s=10):
        assert _distributed.cluster_threads() == 1
        # as the MuJoCo runner calls it, and as the study's units do
        assert Parallel(n_jobs=-1)(delayed(_on_a_worker)() for _ in range(3)) == [True] * 3
        units = Parallel(n_jobs=1, return_as="generator_unordered")(delayed(_on_a_worker)() for _ in range(2))
        assert list(units) == [True, True]
