"""``--scheduler tcp://HOST:PORT`` with a wrong port fails at once (Dask retried the refused
connection for its whole 5 s timeout); a slow host keeps Dask's timeout; a malformed address is
refused before any connection."""

from __future__ import annotations

import socket
import time

import distributed  # imported here: its first import (~1 s) is no part of the connect being timed
import pytest

from dmpmanifold import _distributed
from dmpmanifold._distributed import CONNECT_TIMEOUT_S, SchedulerError, connect
from dmpmanifold.cli import main

DATASET = ["dataset", "--flight", "mujoco", "--design", "uniform", "--n", "2", "--seed", "0"]


def _free_port() -> int:
    """A port of this machine that nothing listens on (bound, noted, closed)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture()
def no_dask_connect(monkeypatch):
    """Neither Dask's connect nor a Client may be tried: the refusal must come before them."""
    def refuse(*args, **kwargs):
        raise AssertionError(f"Dask was asked to connect {args}")

    monkeypatch.setattr(distributed, "Client", refuse)
    monkeypatch.setattr(distributed.comm, "connect", refuse)


@pytest.mark.parametrize("host", ["127.0.0.1", "localhost"])
def test_a_port_nothing_listens_on_fails_at_once_naming_the_address_and_how_to_start_one(no_dask_connect, host):
    port = _free_port()
    address = f"tcp://{host}:{port}"
    start = time.monotonic()
    with pytest.raises(SchedulerError) as err:
        connect(address)  # the default 5 s timeout
    elapsed = time.monotonic() - start
    # a generous bound: a refusal on this machine comes back in milliseconds, Dask's retries took 5 s
    assert elapsed < 1.0, f"refused after {elapsed:.2f} s"
    assert str(err.value) == (f"cannot reach the Dask scheduler at {address}: connection refused, nothing listens on "
                              f"port {port} of {host}; start one with `dask scheduler` (it prints its address, "
                              "tcp://HOST:8786), or give the port it printed")


def test_the_command_says_it_in_one_line_with_exit_2_before_any_work(tmp_path, capsys):
    port = _free_port()
    out = tmp_path / "d.csv"
    start = time.monotonic()
    assert main([*DATASET, "--out", str(out), "--scheduler", f"tcp://127.0.0.1:{port}"]) == 2
    assert time.monotonic() - start < CONNECT_TIMEOUT_S  # well before the timeout it used to wait out
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert f"tcp://127.0.0.1:{port}" in err and "connection refused" in err and "`dask scheduler`" in err
    assert not out.exists()


@pytest.fixture()
def tcp_cluster():
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp",
                                  dashboard_address=None) as c:
        yield c


def test_a_slow_host_is_left_to_dasks_own_timeout(tcp_cluster, monkeypatch):
    # the probe's connect timing out (a host slow to accept) is no refusal: Dask's connect, with
    # its whole timeout, still reaches the scheduler
    probed: list[float] = []

    def slow(family, kind, proto, sockaddr, timeout_s):
        probed.append(timeout_s)
        return socket.timeout("timed out")

    monkeypatch.setattr(_distributed, "_tcp_connect", slow)
    address = tcp_cluster.scheduler_address
    assert address.startswith("tcp://")
    client = connect(address, timeout_s=10.0)
    try:
        assert len(client.nthreads()) == 1
    finally:
        client.close()
    assert probed and all(t == _distributed.PROBE_TIMEOUT_S for t in probed)


def test_a_scheduler_that_listens_is_connected_as_before(tcp_cluster):
    client = connect(tcp_cluster.scheduler_address, timeout_s=10.0)
    try:
        assert client.submit(sum, [1, 2], pure=False).result(timeout=10) == 3
    finally:
        client.close()


def test_one_address_of_a_name_accepting_is_enough():
    # localhost as ::1 (refused) and 127.0.0.1 (listening): a scheduler, not a refusal
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        port = server.getsockname()[1]
        rows = [(socket.AF_INET, socket.SOCK_STREAM, 0, "", ("127.0.0.1", _free_port())),
                (socket.AF_INET, socket.SOCK_STREAM, 0, "", ("127.0.0.1", port))]
        assert _distributed._refused(rows, 1.0) is False
        assert _distributed._refused(rows[:1], 1.0) is True


@pytest.mark.parametrize("address, named", [
    ("tcp://127.0.0.1", "missing port number"),
    ("http://127.0.0.1:8786", "unknown scheme 'http'"),
    ("tcp://127.0.0.1:0", "port outside 1-65535"),
    ("tcp://127.0.0.1:65536", "port outside 1-65535"),
    ("127.0.0.1:8786", "got '127.0.0.1:8786'"),
])
def test_a_malformed_address_is_refused_before_any_connection(no_dask_connect, monkeypatch, address, named):
    def no_probe(*args, **kwargs):
        raise AssertionError(f"a connection was tried for {address!r}")

    monkeypatch.setattr(_distributed, "_tcp_connect", no_probe)
    monkeypatch.setattr(_distributed, "_resolve", no_probe)
    with pytest.raises(SchedulerError, match="tcp://HOST:8786") as err:
        connect(address)
    assert named in str(err.value)

