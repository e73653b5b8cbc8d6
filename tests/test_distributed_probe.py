"""``--scheduler`` as a new user meets it: a mistyped address, a worker without the package, a
cluster of one worker thread, a scheduler or workers lost during the run.

The clusters here are in-process ``LocalCluster``s (threads, no worker processes): each test
takes a second or two, and what they check does not depend on worker processes.
"""

from __future__ import annotations

import contextlib
import logging
import re
import shutil
import socket
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import distributed
import pytest
from joblib import Parallel, delayed

from dmpmanifold import __version__, _dask_preload, _distributed, _fingerprint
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
    # a URL pasted with its trailing slash: Dask's comms take no path (their int() of '8786/' was the message)
    ("tcp://127.0.0.1:8786/", "with nothing after the port: got 'tcp://127.0.0.1:8786/' (give tcp://127.0.0.1:8786)"),
    ("tcp://[::1]:8786/status", "(give tcp://[::1]:8786)"),
    ("tcp://127.0.0.1:abc", "the port 'abc' is no whole number in 'tcp://127.0.0.1:abc'"),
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


@pytest.mark.parametrize("command, out_name", [(DATASET, "d.csv"),
                                               (["reproduce", "--quick", "--flight", "ballistic", "--no-progress"], "r")])
def test_a_pasted_url_with_a_trailing_slash_is_one_line_naming_the_option_and_the_form(no_client, tmp_path, capsys,
                                                                                       command, out_name):
    out = tmp_path / out_name
    assert main([*command, "--out", str(out), "--scheduler", "tcp://127.0.0.1:18786/"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "--scheduler" in err and "'tcp://127.0.0.1:18786/'" in err and "tcp://HOST:8786" in err, err
    assert "give tcp://127.0.0.1:18786" in err and "invalid literal" not in err, err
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
                                             r'install the same version on every worker: pip install "dmpmanifold\[dask\]=='
                                             + re.escape(__version__) + '"'):
        with use_scheduler(in_process_cluster.scheduler_address, timeout_s=10):
            pass


def test_a_worker_with_other_package_files_is_refused_before_any_work(in_process_cluster, monkeypatch):
    # same version number, other code (an editable install with local changes): its results
    # would not be this version's, and nothing said so
    monkeypatch.setattr(_distributed, "package_fingerprint", lambda: "0" * 64)  # the client's side only
    with pytest.raises(SchedulerError, match=r"a worker of the Dask scheduler at \S+ runs other dmpmanifold code "
                                             r"than this process \(.*the worker's is 0\.1\.0 at .*dmpmanifold, with "
                                             r"other files, or beside other versions of the libraries: numpy \S+, "
                                             r".*pandas [^)]+\); its results would not be this version's"):
        with use_scheduler(in_process_cluster.scheduler_address, timeout_s=10):
            raise AssertionError("the run started")


def test_a_worker_with_other_package_files_joining_later_leaves_instead_of_working(in_process_cluster, monkeypatch):
    # Dask only logs the setup error of a worker that joins after the plugin was registered,
    # and gives it tasks: the plugin closes such a worker
    with use_scheduler(in_process_cluster.scheduler_address, timeout_s=10):
        monkeypatch.setattr(_dask_preload, "package_fingerprint", lambda: "0" * 64)  # the joiner's files differ
        in_process_cluster.scale(2)
        _wait_until(lambda: len(in_process_cluster.workers) == 2)
        _wait_until(lambda: _n_workers(in_process_cluster) == 1 and len(in_process_cluster.scheduler.workers) == 1)
        time.sleep(0.5)
        assert _n_workers(in_process_cluster) == 1
        assert Parallel(n_jobs=-1)(delayed(_on_a_worker)() for _ in range(4)) == [True] * 4


def test_the_fingerprint_follows_the_files(tmp_path, monkeypatch):
    first = _fingerprint.package_fingerprint()
    assert first == _fingerprint.package_fingerprint() and len(first) == 64
    copy = tmp_path / "dmpmanifold"
    shutil.copytree(Path(_fingerprint.__file__).parent, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(_fingerprint, "__file__", str(copy / "_fingerprint.py"))
    assert _fingerprint.package_fingerprint() == first  # where it lies does not matter
    (copy / "_frozen.py").write_text((copy / "_frozen.py").read_text() + "\n# a local change\n")
    assert _fingerprint.package_fingerprint() != first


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


def _n_workers(cluster) -> int:
    return len(cluster.scheduler_info["workers"])


def _wait_until(condition, timeout_s: float = 20.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


def test_a_run_whose_workers_all_left_says_so_and_goes_on_when_one_joins(in_process_cluster, monkeypatch, caplog):
    # the tasks wait at the scheduler for a worker that may come: that wait used to be silent, for ever
    monkeypatch.setattr(_distributed, "NO_WORKER_WARNING_S", 0.5)
    monkeypatch.setattr(_distributed, "_WATCH_PERIOD_S", 0.1)
    address = in_process_cluster.scheduler_address
    with caplog.at_level(logging.WARNING, logger="dmpmanifold.distributed"):
        with use_scheduler(address, timeout_s=10):
            in_process_cluster.scale(0)
            _wait_until(lambda: _n_workers(in_process_cluster) == 0)
            _wait_until(lambda: len(caplog.records) >= 1)
            time.sleep(0.5)  # said once, not at every look
            assert [r.getMessage() for r in caplog.records] == [
                f"the Dask scheduler at {address} has had no worker for 0.5 s; the run waits for one: start "
                f"`dask worker {address}`, or stop with Ctrl-C (reproduce resumes from its cache)"]
            in_process_cluster.scale(1)
            _wait_until(lambda: len(caplog.records) >= 2)
            assert caplog.records[1].getMessage() == f"1 worker(s) joined the Dask scheduler at {address}; the run goes on"
            assert Parallel(n_jobs=-1)(delayed(_on_a_worker)() for _ in range(2)) == [True, True]
    assert not [t for t in threading.enumerate() if t.name == "dmpmanifold-worker-watch"]


def test_a_run_with_its_workers_says_nothing(in_process_cluster, monkeypatch, caplog):
    monkeypatch.setattr(_distributed, "NO_WORKER_WARNING_S", 0.2)
    monkeypatch.setattr(_distributed, "_WATCH_PERIOD_S", 0.05)
    with caplog.at_level(logging.WARNING, logger="dmpmanifold.distributed"):
        with use_scheduler(in_process_cluster.scheduler_address, timeout_s=10):
            assert Parallel(n_jobs=-1)(delayed(_slow)(i) for i in range(2)) == [0, 1]
    assert caplog.records == []


def _slow(i: int) -> int:
    time.sleep(1.0)
    return i


class _Records(logging.Handler):
    def __init__(self) -> None:
        super().__init__()
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


def test_a_scheduler_lost_mid_run_is_one_line_that_says_so():
    client_log = logging.getLogger("distributed.client")
    logged = _Records()
    client_log.addHandler(logged)
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0")
    try:
        with pytest.raises(SchedulerError, match=r"lost the Dask scheduler at inproc://\S+ during the run \(.*"
                                                 r"scheduler-connection-lost.*\); run the same command again"):
            with use_scheduler(cluster.scheduler_address, timeout_s=10):
                threading.Timer(0.5, cluster.close).start()  # the scheduler goes while its tasks run
                Parallel(n_jobs=-1)(delayed(_slow)(i) for i in range(4))
    finally:
        cluster.close()
        client_log.removeHandler(logged)
    # nor a traceback of the client's failed reconnect ahead of that line (distributed logs it to stderr)
    assert not [r for r in logged.records if r.exc_info], [r.getMessage() for r in logged.records]


def test_a_task_that_ended_its_workers_is_named(in_process_cluster):
    # what joblib raises when a task killed every worker it was given (a crash, the memory limit)
    with pytest.raises(SchedulerError, match=r"a task ended the workers it ran on at the Dask scheduler .*"
                                             r"'batch_of__run_chunk_1_calls-0' on 4 workers, the last "
                                             r"tcp://10.0.0.7:4321.*; run the same command again"):
        with use_scheduler(in_process_cluster.scheduler_address, timeout_s=10):
            last = SimpleNamespace(address="tcp://10.0.0.7:4321")  # the scheduler's record of the worker
            raise distributed.KilledWorker("batch_of__run_chunk_1_calls-0", last, 3)


@pytest.fixture()
def not_a_scheduler():
    """A TCP server that accepts and then says ``reply`` (None: nothing) and waits: a dashboard, a proxy."""
    servers: list[socket.socket] = []

    def start(reply: bytes | None) -> str:
        server = socket.create_server(("127.0.0.1", 0))
        servers.append(server)

        def serve() -> None:
            with contextlib.suppress(OSError):
                while True:  # every connection, as a real server: connect() probes the port before Dask's
                    conn, _ = server.accept()
                    servers.append(conn)
                    if reply is not None:
                        conn.sendall(reply)

        threading.Thread(target=serve, daemon=True).start()
        return f"tcp://127.0.0.1:{server.getsockname()[1]}"

    yield start
    for s in servers:
        s.close()


def _connect_within(address: str, seconds: float) -> BaseException | None:
    """What ``connect(address, timeout_s=1)`` raised, failing the test if it is still waiting after ``seconds``."""
    raised: list[BaseException] = []

    def attempt() -> None:
        try:
            connect(address, timeout_s=1.0).close()
        except BaseException as exc:  # noqa: BLE001 (handed to the test)
            raised.append(exc)

    thread = threading.Thread(target=attempt, daemon=True)
    thread.start()
    thread.join(seconds)
    assert not thread.is_alive(), f"connect({address!r}) still waiting after {seconds} s"
    return raised[0] if raised else None


def test_a_server_that_never_answers_is_refused_within_the_timeout(not_a_scheduler):
    # the dashboard's port (8787) given for the scheduler's: it accepts and waits for an HTTP request
    err = _connect_within(not_a_scheduler(None), 15.0)
    assert isinstance(err, SchedulerError) and "does not answer as a Dask scheduler" in str(err), err
    assert "dashboard" in str(err) and "8786" in str(err)


def test_a_server_of_another_protocol_is_named_not_out_of_memory(not_a_scheduler):
    # its first bytes, read as a Dask frame's length, asked for exabytes: a MemoryError
    err = _connect_within(not_a_scheduler(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n"), 15.0)
    assert isinstance(err, SchedulerError) and "is no Dask scheduler" in str(err), err


def test_a_worker_started_before_the_package_changed_is_refused_though_its_files_now_match(in_process_cluster,
                                                                                           tmp_path, monkeypatch):
    # a running worker keeps the code it imported: after an upgrade (or an edit of an editable
    # install) its files on disk were the client's again, the check passed, and it ran the old
    # code. Here this process (the worker) loaded the package, and then its files change.
    copy = tmp_path / "dmpmanifold"
    shutil.copytree(Path(_fingerprint.__file__).parent, copy, ignore=shutil.ignore_patterns("__pycache__"))
    (copy / "_frozen.py").write_text((copy / "_frozen.py").read_text() + "\n# the new version\n")
    monkeypatch.setattr(_fingerprint, "__file__", str(copy / "_fingerprint.py"))  # the files on disk, both sides
    with pytest.raises(SchedulerError, match=r"a worker of the Dask scheduler at \S+ runs other dmpmanifold code "
                                             r"than this process \(the worker's dmpmanifold differs from the client's: "
                                             r"the worker's is \S+ at \S+, loaded before its files changed: restart "
                                             r"the worker\)"):
        with use_scheduler(in_process_cluster.scheduler_address, timeout_s=10):
            raise AssertionError("the run started")
    monkeypatch.undo()  # the files it loaded: the same worker would be taken
    assert _dask_preload.PreloadModules(modules=(), fingerprint=_fingerprint.package_fingerprint()).setup(
        SimpleNamespace()) is None


def test_workers_restarted_after_an_upgrade_are_not_sent_away_by_the_last_versions_plugin():
    # the scheduler keeps the last client's plugin and gives it to every worker that joins: after
    # an upgrade, the workers restarted as told left again at once (the old version's fingerprint),
    # and the command said "no worker after 5 s; start one"
    with distributed.LocalCluster(n_workers=0, threads_per_worker=1, processes=False, dashboard_address=":0") as c:
        with distributed.Client(c.scheduler_address) as old_client:  # the earlier version's run
            old_client.register_plugin(_dask_preload.PreloadModules(modules=(), fingerprint="0" * 64))
        threading.Timer(1.0, c.scale, args=(1,)).start()  # the restarted worker
        with use_scheduler(c.scheduler_address, timeout_s=15) as client:
            assert client.submit(_on_a_worker, pure=False).result(timeout=20) is True
            assert _n_workers(c) == 1


def _free_port() -> int:
    """A port of this machine that nothing listens on (bound, then closed)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_port_nothing_listens_on_is_named_as_refused(tmp_path, capsys):
    # Dask retried the refused connection until its timeout and then said only "Timed out trying to connect"
    port = _free_port()
    err = _connect_within(f"tcp://127.0.0.1:{port}", 15.0)
    assert isinstance(err, SchedulerError), err
    assert str(err) == (f"cannot reach the Dask scheduler at tcp://127.0.0.1:{port}: connection refused, nothing "
                        f"listens on port {port} of 127.0.0.1; start one with `dask scheduler` (it prints its "
                        "address, tcp://HOST:8786), or give the port it printed")
    out = tmp_path / "d.csv"
    assert main([*DATASET, "--out", str(out), "--scheduler", f"tcp://localhost:{port}"]) == 2
    line = capsys.readouterr().err.strip()
    assert len(line.splitlines()) == 1 and f"connection refused, nothing listens on port {port} of localhost" in line
    assert not out.exists()


def test_a_host_name_that_does_not_resolve_is_named_before_any_client(no_client):
    # the .invalid top-level domain never resolves (RFC 6761); Dask said "Timed out", as for a wrong port
    with pytest.raises(SchedulerError) as err:
        connect("tcp://no-such-host.invalid:8786", timeout_s=1.0)
    assert str(err.value).startswith("cannot reach the Dask scheduler at tcp://no-such-host.invalid:8786: the host "
                                     "name 'no-such-host.invalid' does not resolve (")
    assert "Timed out" not in str(err.value)
    # the same words when Dask's connect is what failed first (the name stopped resolving in between)
    assert _distributed._unreachable_cause("tcp://no-such-host.invalid:8786", 1.0).startswith(
        "the host name 'no-such-host.invalid' does not resolve (")


def test_a_port_where_something_listens_adds_no_guess():
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        assert _distributed._unreachable_cause(f"tcp://127.0.0.1:{server.getsockname()[1]}", 1.0) is None
    assert _distributed._unreachable_cause("inproc://192.0.2.2/1/1", 1.0) is None  # no TCP underneath
