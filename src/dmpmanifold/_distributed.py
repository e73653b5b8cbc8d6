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

Needs the ``dask`` extra: ``pip install -e ".[dask]"`` (brings ``distributed``).
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from typing import Any, Iterator

from .errors import DmpManifoldError

__all__ = ["SchedulerError", "connect", "use_scheduler", "cluster_threads", "task_chunks",
           "CONNECT_TIMEOUT_S", "EXTRA"]

EXTRA = "dask"
"""The optional extra that installs ``distributed``."""

CONNECT_TIMEOUT_S: float = 5.0
"""How long to wait for the scheduler before giving up [s]: a few seconds, before any work."""

# the client of the innermost use_scheduler() of this process (None outside)
_ACTIVE: list[Any] = []


class SchedulerError(DmpManifoldError):
    """``distributed`` is missing, or the Dask scheduler cannot be reached or has no workers."""


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise SchedulerError(
            f"--scheduler needs the Dask extra: pip install -e \".[{EXTRA}]\" (or pip install distributed)"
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
        within ``timeout_s``, or the scheduler has no worker.
    """
    distributed = _import_distributed()
    timeout_s = CONNECT_TIMEOUT_S if timeout_s is None else float(timeout_s)
    if not isinstance(address, str) or "://" not in address or not address.split("://", 1)[1]:
        raise SchedulerError(f"--scheduler must be a Dask scheduler address such as tcp://HOST:8786, got {address!r}")
    try:
        client = distributed.Client(address, timeout=f"{timeout_s}s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise SchedulerError(f"cannot reach the Dask scheduler at {address} within {timeout_s:g} s ({reason})") from None
    try:
        client.wait_for_workers(1, timeout=timeout_s)
    except (TimeoutError, OSError):
        client.close()
        raise SchedulerError(
            f"the Dask scheduler at {address} has no worker after {timeout_s:g} s; start one with "
            f"`dask worker {address}`"
        ) from None
    # PyTorch imported on every worker (and every one that joins later) before any task: two
    # threads of a worker importing it at once killed the worker (dmpmanifold._dask_preload)
    from ._dask_preload import PreloadModules

    client.register_plugin(PreloadModules())
    return client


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

    try:
        wait = CONNECT_TIMEOUT_S if timeout_s is None else float(timeout_s)
        with parallel_config(backend="dask", client=client, wait_for_workers_timeout=wait):
            _ACTIVE.append(client)
            try:
                yield client
            finally:
                _ACTIVE.pop()
    finally:
        client.close()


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
