"""Send joblib work to a running Dask cluster: ``--scheduler tcp://HOST:PORT``.

The package's parallel parts (the MuJoCo data-set runner, the study's independent units) are
written with joblib. Inside :func:`use_scheduler` they run through joblib's Dask backend
(``joblib.parallel_config(backend="dask")``, the route scikit-learn's documentation gives for a
cluster) on the workers of the scheduler named; outside it they run in local processes as
before. Nothing here schedules work itself: Dask does.

What stays the same on a cluster
    Every unit of work is a pure function of its arguments (seeds included), and joblib
    returns results in submission order, so a cluster run writes the same bytes as a local
    run with the same seed. The caller (e.g. the study's cache) stores each result as it
    arrives, so an interrupted cluster run resumes like a local one.

What goes over the network
    joblib's Dask backend scatters every argument larger than 1 kB that can be weakly
    referenced (arrays, task objects) to the workers *once per call* and passes a reference
    to each task; plain dicts and small values travel with their task.

When the cluster has no worker
    Tasks wait at the scheduler until a worker joins (Dask's design: workers may be restarted
    or added at any time). A run whose cluster has had no worker for
    :data:`NO_WORKER_WARNING_S` says so once, on the ``dmpmanifold.distributed`` logger (on
    stderr unless logging is configured), and again when a worker joins.

Needs the ``dask`` extra: ``pip install "dmpmanifold[dask]"`` (brings ``distributed``).
"""

from __future__ import annotations

import asyncio
import logging
import math
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

from . import __version__
from ._fingerprint import NUMERIC_LIBRARIES, library_versions_text, package_fingerprint
from .errors import DmpManifoldError

__all__ = ["SchedulerError", "connect", "use_scheduler", "cluster_threads", "task_chunks", "check_files_on_workers",
           "package_fingerprint", "CONNECT_TIMEOUT_S", "NO_WORKER_WARNING_S", "EXTRA", "REMOTE_SCHEMES"]

EXTRA = "dask"
"""The optional extra that installs ``distributed``."""

REMOTE_SCHEMES: tuple[str, ...] = ("tcp", "tls", "ws", "wss")
"""Address schemes of ``distributed``'s own network comms, whose addresses are ``HOST:PORT``."""

TLS_SCHEMES: tuple[str, ...] = ("tls", "wss")
"""The schemes of :data:`REMOTE_SCHEMES` that need TLS certificates."""

CONNECT_TIMEOUT_S: float = 5.0
"""How long to wait for the scheduler before giving up [s]: a few seconds, before any work."""

PROBE_TIMEOUT_S: float = 1.0
"""How long the plain TCP connect before Dask's may take per address [s]: a refusal comes back in
milliseconds; a host that is slow to accept is left to Dask's own :data:`CONNECT_TIMEOUT_S`."""

START_SCHEDULER = "start one with `dask scheduler` (it prints its address, tcp://HOST:8786)"
"""How to start a scheduler, in the README's words, for a message that found none."""

NO_WORKER_WARNING_S: float = 30.0
"""How long a run's cluster may have no worker before the run says so [s]: a nanny restarts a
killed worker within a few seconds, so this long means none is coming on its own."""

_WATCH_PERIOD_S: float = 2.0
"""How often the run asks the scheduler for its workers [s] (one small request)."""

_LOG = logging.getLogger("dmpmanifold.distributed")

# the client of the innermost use_scheduler() of this process (None outside)
_ACTIVE: list[Any] = []


class SchedulerError(DmpManifoldError):
    """``distributed`` is missing, or the Dask scheduler cannot be reached or has no workers."""


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise SchedulerError(
            f"--scheduler needs the Dask extra: pip install \"dmpmanifold[{EXTRA}]\" (or pip install distributed)"
        ) from None
    return distributed


def connect(address: str, timeout_s: float | None = None) -> Any:
    """A ``distributed.Client`` connected to the scheduler at ``address``.

    Parameters
    ----------
    address : str
        The scheduler's address as ``dask scheduler`` prints it, e.g. ``tcp://10.0.0.5:8786``.
    timeout_s : float, optional
        Seconds to wait for the connection and for at least one worker (default
        :data:`CONNECT_TIMEOUT_S`).

    Raises
    ------
    SchedulerError
        ``distributed`` is not installed, the address is malformed, nothing answers there
        within ``timeout_s``, the scheduler has no worker, or a worker cannot load this package.
    """
    distributed = _import_distributed()
    timeout_s = CONNECT_TIMEOUT_S if timeout_s is None else float(timeout_s)
    _check_address(address)
    _check_reachable(address, timeout_s)
    _check_handshake(address, timeout_s)
    try:
        client = distributed.Client(address, timeout=f"{timeout_s}s", set_as_default=False)
    except Exception as exc:  # noqa: BLE001 (a comm backend's own failure, e.g. ucx's TypeError, is named too)
        raise SchedulerError(f"cannot reach the Dask scheduler at {address} within {timeout_s:g} s "
                             f"({_first_line(exc)})") from None
    # the scheduler keeps the plugin of the last client and gives it to every worker that joins:
    # an earlier version's made workers of this version leave as they joined (after an
    # upgrade, restarting the workers as told left "no worker"); this one replaces it first
    _register_plugin(client, address)
    try:
        client.wait_for_workers(1, timeout=timeout_s)
    except (TimeoutError, OSError):
        client.close()
        raise SchedulerError(
            f"the Dask scheduler at {address} has no worker after {timeout_s:g} s; start one with "
            f"`dask worker {address}`"
        ) from None
    _register_plugin(client, address)  # again, for the refusal of a worker that is here now, by name
    return client


def _register_plugin(client: Any, address: str) -> None:
    """Register :class:`~dmpmanifold._dask_preload.PreloadModules` with this package's fingerprint;
    a worker that refuses it (other code) or cannot load it stops the command, by name."""
    # PyTorch imported on every worker (and every one that joins later) before any task: two
    # threads of a worker importing it at once killed the worker (dmpmanifold._dask_preload);
    # and the worker's package compared with this one's, whose results must be the same bytes
    from ._dask_preload import OTHER_CODE, PreloadModules

    try:
        client.register_plugin(PreloadModules(fingerprint=package_fingerprint()))
    except Exception as exc:  # noqa: BLE001 (the worker's error comes back as a bare Exception with its text)
        client.close()
        if OTHER_CODE in str(exc):
            # the fingerprint covers the libraries that decide the numbers too: the worker may
            # hold the same files beside another NumPy, so this side's versions are named
            raise SchedulerError(
                f"a worker of the Dask scheduler at {address} runs other dmpmanifold code than this process "
                f"({_first_line(exc)}); its results would not be this version's: install the same version on every "
                f"worker, beside the same {', '.join(NUMERIC_LIBRARIES)} as here ({library_versions_text()})") from None
        # the plugin is the first thing a worker unpickles of this package: a worker without it fails here
        raise SchedulerError(
            f"a worker of the Dask scheduler at {address} cannot load dmpmanifold ({_first_line(exc)}); install "
            f"the same version on every worker: pip install \"dmpmanifold[{EXTRA}]=={__version__}\"") from None


def _check_handshake(address: str, timeout_s: float) -> None:
    """Open and close one comm to ``address`` as ``distributed.Client`` does, within ``timeout_s`` (+1 s).

    ``distributed.comm.connect`` waits for the peer's handshake with no timeout: a server that
    accepts and never answers (the dashboard's port, 8787, given for the scheduler's) made the
    Client wait forever; one that answers another protocol made it allocate what the answer's
    first bytes said (an HTTP proxy's: 3 EiB), a MemoryError the command called "out of memory".
    Run in a thread of its own, so that a caller inside an event loop (a notebook) can call it.
    """
    from concurrent.futures import ThreadPoolExecutor

    from distributed.comm import connect as open_comm

    async def handshake() -> None:
        comm = await asyncio.wait_for(open_comm(address, timeout=timeout_s), timeout_s + 1.0)
        await comm.close()

    with ThreadPoolExecutor(1, thread_name_prefix="dmpmanifold-handshake") as pool:
        try:
            pool.submit(asyncio.run, handshake()).result()
        except asyncio.TimeoutError:  # connected, and no answer
            raise SchedulerError(f"the server at {address} does not answer as a Dask scheduler within "
                                 f"{timeout_s + 1.0:g} s (is it the dashboard's port? give the scheduler's "
                                 "address as `dask scheduler` prints it, port 8786 by default)") from None
        except OSError as exc:  # nothing listens there, or the connection failed
            cause = _unreachable_cause(address, timeout_s)
            raise SchedulerError(f"cannot reach the Dask scheduler at {address} within {timeout_s:g} s"
                                 + (f": {cause}" if cause else f" ({_first_line(exc)})")) from None
        except Exception as exc:  # noqa: BLE001 (what another protocol's bytes, read as Dask's, raise)
            raise SchedulerError(f"the server at {address} is no Dask scheduler: its answer is no Dask message "
                                 f"({type(exc).__name__}: {_first_line(exc)})") from None


def _host_port(address: str) -> tuple[str, int] | None:
    """``(host, port)`` of a checked address of :data:`REMOTE_SCHEMES` (TCP underneath); None for another scheme."""
    from distributed.comm.addressing import parse_address, parse_host_port

    scheme, location = parse_address(address, strict=True)
    if scheme not in REMOTE_SCHEMES:
        return None
    host, port = parse_host_port(location)
    return host, int(port)


def _resolve(host: str, port: int, timeout_s: float) -> list[tuple] | OSError | None:
    """``socket.getaddrinfo`` of ``host``: its addresses, its error, or None if it has not answered in ``timeout_s``.

    In a daemon thread: a resolver that hangs must neither hold the command past its timeout nor its exit.
    """
    import socket

    found: list[Any] = []

    def lookup() -> None:
        try:
            found.append(socket.getaddrinfo(host, port, type=socket.SOCK_STREAM))
        except OSError as exc:  # socket.gaierror: the name does not resolve
            found.append(exc)

    thread = threading.Thread(target=lookup, name="dmpmanifold-resolve", daemon=True)
    thread.start()
    thread.join(timeout_s)
    return found[0] if found else None


def _check_reachable(address: str, timeout_s: float) -> None:
    """Refuse at once a scheduler host name that does not resolve, or a port nothing listens on.

    Dask retried both until its timeout (5 s by default) and then said only "Timed out trying
    to connect". Asking the resolver sends nothing to the scheduler; a plain TCP connect
    (:func:`_refused`, :data:`PROBE_TIMEOUT_S` at most per address) tells a refusal in
    milliseconds. A host that is slow to accept, or another network error, is left to Dask's
    connect with its whole timeout, as before. The price: a scheduler's log shows one line at
    INFO level for the probe ("Connection from ... closed before handshake completed").
    """
    target = _host_port(address)
    if target is None:
        return
    host, port = target
    found = _resolve(host, port, timeout_s)
    if isinstance(found, OSError):
        raise SchedulerError(f"cannot reach the Dask scheduler at {address}: {_not_resolving(host, found)}")
    if found and _refused(found, min(timeout_s, PROBE_TIMEOUT_S)):
        raise SchedulerError(f"cannot reach the Dask scheduler at {address}: {_refusal(host, port)}")


def _refusal(host: str, port: int) -> str:
    """The cause of a refused connection, and what to do, for one line."""
    return f"connection refused, nothing listens on port {port} of {host}; {START_SCHEDULER}, or give the port it printed"


def _tcp_connect(family: int, kind: int, proto: int, sockaddr: Any, timeout_s: float) -> OSError | None:
    """One plain TCP connect to ``sockaddr``, closed at once: None if it was accepted, else its error."""
    import socket

    with socket.socket(family, kind, proto) as sock:
        sock.settimeout(timeout_s)
        try:
            sock.connect(sockaddr)
        except OSError as exc:  # socket.timeout (an OSError) included
            return exc
    return None


def _refused(found: list[tuple], timeout_s: float) -> bool:
    """Whether every address of ``found`` (``getaddrinfo``'s rows) refuses a TCP connection.

    False as soon as one accepts (``localhost`` as ``::1`` refused and ``127.0.0.1`` listening is
    a scheduler), and when one does not answer within ``timeout_s`` or fails otherwise: those
    are Dask's to retry within its own timeout.
    """
    for family, kind, proto, _, sockaddr in found:
        if not isinstance(_tcp_connect(family, kind, proto, sockaddr, timeout_s), ConnectionRefusedError):
            return False
    return True


def _not_resolving(host: str, exc: OSError) -> str:
    return f"the host name {host!r} does not resolve ({exc.strerror or _first_line(exc)}); check its spelling"


def _unreachable_cause(address: str, timeout_s: float) -> str | None:
    """Why Dask could not connect to ``address``, found with the standard library; None when that finds nothing.

    Dask retries a failed connection until its timeout and then gives no cause. A plain TCP
    connect says it at once: refused (nothing listens there, now; :func:`_check_reachable`
    refuses that before Dask tries), or no answer, or the network's own error.
    """
    import socket

    target = _host_port(address)
    if target is None:
        return None
    host, port = target
    found = _resolve(host, port, timeout_s)
    if found is None:
        return f"the host name {host!r} does not resolve within {timeout_s:g} s"
    if isinstance(found, OSError):
        return _not_resolving(host, found)
    errors: list[OSError] = []
    for family, kind, proto, _, sockaddr in found:
        exc = _tcp_connect(family, kind, proto, sockaddr, min(timeout_s, 2.0))
        if exc is None:
            return None  # something listens: Dask's own words say the rest
        errors.append(exc)
    if errors and all(isinstance(e, ConnectionRefusedError) for e in errors):
        return _refusal(host, port)
    if any(isinstance(e, socket.timeout) for e in errors):
        return (f"{host} accepts no connection on port {port} within {min(timeout_s, 2.0):g} s (is the machine "
                "up, and does a firewall let the port through?)")
    other = next((e for e in errors if not isinstance(e, ConnectionRefusedError)), None)
    return f"{host} port {port}: {other.strerror or _first_line(other)}" if other is not None else None


def _first_line(exc: BaseException) -> str:
    """An exception's first line of text (its type's name when it has none), for a one-line message."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _check_address(address: Any) -> None:
    """Refuse an address ``distributed.Client`` could not connect to, naming what is wrong.

    Checked here, before any ``Client`` exists: one that fails while parsing its address is left
    half-built, and its ``__del__`` waited 10 s at exit and printed a TimeoutError traceback
    after the command's own line.
    """
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.comm.registry import get_backend

    example = "a Dask scheduler address such as tcp://HOST:8786"
    if not isinstance(address, str) or "://" not in address:
        raise SchedulerError(f"--scheduler must be {example}, got {address!r}")
    scheme, location = parse_address(address, strict=True)
    if scheme not in REMOTE_SCHEMES:
        try:
            get_backend(scheme)  # a scheme a plug-in registers (an entry point) is taken as it is
        except ValueError:
            raise SchedulerError(f"--scheduler must be {example}: unknown scheme {scheme!r} in {address!r} "
                                 f"(use {', '.join(s + '://' for s in REMOTE_SCHEMES)})") from None
        if scheme == "inproc" and not _in_this_process(location):
            # an in-process cluster's address: only the process that started it can reach it
            raise SchedulerError(f"--scheduler must be {example}: {address!r} is no scheduler of this process")
        return
    if "/" in location:
        # a URL pasted with its trailing slash (or a path): Dask's comms take none, and their
        # int() of "8786/" was the whole message
        bare = location.split("/", 1)[0]
        try:
            parse_host_port(bare)
            give = f" (give {scheme}://{bare})"
        except ValueError:
            give = ""
        raise SchedulerError(f"--scheduler must be {example}, with nothing after the port: got {address!r}{give}")
    try:
        host, port = parse_host_port(location)
    except ValueError as exc:
        port_text = location.rpartition(":")[2]
        why = (f"the port {port_text!r} is no whole number" if "invalid literal for int()" in str(exc)
               else _first_line(exc))
        raise SchedulerError(f"--scheduler must be {example}: {why} in {address!r}") from None
    if not host or not 0 < int(port) < 65536:
        raise SchedulerError(f"--scheduler must be {example}: {address!r} has no host or a port outside 1-65535")
    if scheme in TLS_SCHEMES and _client_tls_context() is None:
        # a Client without one fails inside its comm, after the constructor's point of no return (see above)
        raise SchedulerError(f"--scheduler {address} needs the client's TLS certificates in Dask's configuration "
                             "(distributed.comm.tls.ca-file, .client.cert, .client.key)")


def _in_this_process(location: str) -> bool:
    """Whether ``inproc://location`` is a listener (an in-process cluster's scheduler) of this process."""
    from distributed.comm.inproc import global_manager

    try:
        return global_manager.get_listener_for(location) is not None
    except ValueError:  # malformed, or another process's (its pid)
        return False


def _client_tls_context() -> Any:
    """The SSL context a ``distributed.Client`` would use (from Dask's configuration); None without one."""
    from distributed.security import Security

    return Security().get_connection_args("client").get("ssl_context")


@contextmanager
def use_scheduler(address: str | None, timeout_s: float | None = None) -> Iterator[Any]:
    """Run the joblib work inside the block on the Dask cluster at ``address`` (None: locally).

    Connects first (so an unreachable scheduler fails before any work), then sets joblib's
    backend to Dask for this thread; on leaving, the backend and the connection are released.

    Yields
    ------
    distributed.Client or None
    """
    if address is None:
        yield None
        return
    client = connect(address, timeout_s)
    from joblib import parallel_config

    quiet = _NoConnectionTracebacks()
    logging.getLogger("distributed.client").addFilter(quiet)
    watch = _WorkerWatch(client, address)
    try:
        wait = CONNECT_TIMEOUT_S if timeout_s is None else float(timeout_s)
        with parallel_config(backend=_cluster_backend(client, wait)):
            _ACTIVE.append(client)
            try:
                yield client
            except _lost_errors() as exc:
                raise SchedulerError(_lost_message(address, exc)) from None
            finally:
                _ACTIVE.pop()
    finally:
        watch.stop()
        client.close()
        logging.getLogger("distributed.client").removeFilter(quiet)


class _WorkerWatch:
    """Says when the cluster has had no worker for :data:`NO_WORKER_WARNING_S`, and when one joins again.

    Without it a run whose workers had all died waited at the scheduler without a word, for ever:
    the tasks are queued for a worker that may still come, which is right on an elastic cluster
    but looks like a hang. A daemon thread asks the scheduler every :data:`_WATCH_PERIOD_S`; it
    ends when the block does or when the scheduler cannot be asked (the run's error says why).
    """

    def __init__(self, client: Any, address: str) -> None:
        self._client, self._address = client, address
        self._stopped = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="dmpmanifold-worker-watch", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stopped.set()
        self._thread.join(timeout=_WATCH_PERIOD_S + CONNECT_TIMEOUT_S)

    def _watch(self) -> None:
        none_since: float | None = None
        warned = False
        while not self._stopped.wait(_WATCH_PERIOD_S):
            try:
                n_workers = len(self._client.nthreads())
            except Exception:  # noqa: BLE001 (the scheduler lost or the client closing: the run's own error says so)
                return
            if n_workers:
                if warned:
                    _LOG.warning("%d worker(s) joined the Dask scheduler at %s; the run goes on", n_workers,
                                 self._address)
                none_since, warned = None, False
                continue
            none_since = time.monotonic() if none_since is None else none_since
            if not warned and time.monotonic() - none_since >= NO_WORKER_WARNING_S:
                _LOG.warning("the Dask scheduler at %s has had no worker for %g s; the run waits for one: start "
                             "`dask worker %s`, or stop with Ctrl-C (reproduce resumes from its cache)",
                             self._address, NO_WORKER_WARNING_S, self._address)
                warned = True


class _NoConnectionTracebacks(logging.Filter):
    """Drops the client's error logs that carry a lost connection's traceback (its reconnect
    failing: a CommClosedError, then a CancelledError): the run then ends in the one line of
    :func:`_lost_message`, which the 30-line log printed ahead of it said no more clearly."""

    def filter(self, record: logging.LogRecord) -> bool:
        exc = record.exc_info[1] if record.exc_info else None
        return not (record.levelno >= logging.ERROR and isinstance(exc, (asyncio.CancelledError, OSError)))


def _lost_errors() -> tuple[type[BaseException], ...]:
    """What joblib raises from a Dask task the cluster could not finish: the scheduler went away
    (the task cancelled, the comm closed), or the task ended every worker it was given."""
    from distributed import KilledWorker
    from distributed.client import FutureCancelledError
    from distributed.comm.core import CommClosedError

    return FutureCancelledError, CommClosedError, KilledWorker


def _lost_message(address: str, exc: BaseException) -> str:
    """One line for an error of :func:`_lost_errors`; what finished stays (a study's cache), so rerunning resumes."""
    from distributed import KilledWorker

    if isinstance(exc, KilledWorker):  # its own text is five sentences; the facts fit in one
        last = getattr(exc.last_worker, "address", exc.last_worker)
        what = (f"a task ended the workers it ran on at the Dask scheduler at {address} ({exc.task!r} on "
                f"{exc.allowed_failures + 1} workers, the last {last}: see the workers' logs)")
    else:
        what = f"lost the Dask scheduler at {address} during the run ({_first_line(exc)})"
    return f"{what}; run the same command again (reproduce resumes from its cache, dataset starts over)"


def _cluster_backend(client: Any, wait_s: float) -> Any:
    """joblib's Dask backend on ``client``, that sends the work to the cluster even with one worker thread.

    joblib runs a call whose backend counts one worker in this process, one item after another
    (``Parallel.__call__``: ``n_jobs == 1``), and the Dask backend counts the cluster's threads:
    on a cluster of one single-threaded worker every throw and unit ran here, none on the cluster.
    Counting at least two makes joblib dispatch; Dask queues the tasks for the one thread.
    """
    from joblib._dask import DaskDistributedBackend  # joblib's own class behind backend="dask"

    class ClusterBackend(DaskDistributedBackend):
        def effective_n_jobs(self, n_jobs: int) -> int:
            return max(2, int(super().effective_n_jobs(n_jobs)))

    return ClusterBackend(client=client, wait_for_workers_timeout=wait_s)


def _file_digest(path: str) -> str | None:
    """SHA-256 of the bytes of ``path`` as this process (a worker, on :meth:`Client.run`) reads it; None without one."""
    import hashlib

    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:  # no such file there, a folder, no permission: the worker would not read this one
        return None


def check_files_on_workers(client: Any, address: str, files: dict[str, str | None]) -> None:
    """Refuse, before any work, a data file that the cluster's workers would read as other bytes than this process.

    A unit that reads a file named in the settings (the study's measured robot sets) reads it
    on the worker that runs it, at the path as given: a relative path is read in the worker's
    folder. There it found no file (an error naming a file the user has), or another file of
    that name, whose numbers then filled the report and the cache under this file's digest.

    Parameters
    ----------
    client : distributed.Client
        The client of :func:`use_scheduler`.
    address : str
        The scheduler's address, for the message.
    files : dict
        The option (e.g. ``--robot-test``) and the path it names; None entries are skipped.

    Raises
    ------
    SchedulerError
        A worker has no file at a path, or other bytes there.
    """
    for flag, path in files.items():
        if path is None:
            continue
        here = _file_digest(str(path))
        seen = client.run(_file_digest, str(path))
        bad = sorted(w for w, digest in seen.items() if digest != here)
        if not bad:
            continue
        has = "has no such file" if seen[bad[0]] is None else "holds another file there"
        others = f" (and {len(bad) - 1} more worker(s))" if len(bad) > 1 else ""
        where = "" if Path(path).is_absolute() else ", a relative path being read in the worker's folder"
        raise SchedulerError(
            f"{flag} {path}: the study reads it on the workers, and worker {bad[0]}{others} of the Dask scheduler "
            f"at {address} {has}{where}; give a path where every worker sees this same file (a shared file "
            "system), or run without --scheduler")


def cluster_threads() -> int:
    """Worker threads of the cluster of the active :func:`use_scheduler`; 0 outside one.

    A library function that splits its own work (e.g. the MuJoCo data-set runner) asks this
    to size its tasks for the cluster instead of for the local cores.
    """
    if not _ACTIVE:
        return 0
    return int(sum(_ACTIVE[-1].nthreads().values()))


def task_chunks(n_items: int, n_workers: int, per_task_max: int) -> list[range]:
    """Contiguous index ranges of near-equal length: at most ``per_task_max`` items each, and
    at least one per worker when there are enough items.

    ``k = max(min(n_items, n_workers), ceil(n_items / per_task_max))`` ranges: a task then
    lasts long enough that Dask's per-task overhead (~1 ms) is negligible, every worker gets
    work, and a slow worker delays the end by one task at most.
    """
    n, cap = int(n_items), max(1, int(per_task_max))
    if n <= 0:
        return []
    k = max(min(n, max(1, int(n_workers))), math.ceil(n / cap))
    bounds = [(n * j) // k for j in range(k + 1)]  # sizes floor(n/k) or ceil(n/k) <= cap
    return [range(bounds[j], bounds[j + 1]) for j in range(k)]
