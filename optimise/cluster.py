"""The Dask distributed client of sweeps, tables and studies (``optimise.chains`` submits to it).

``dask_client(scheduler=None, workers=N)`` starts a ``LocalCluster`` of N single-threaded worker
processes (default: one per core) for the length of the ``with`` block;
``dask_client(scheduler="tcp://HOST:PORT")`` connects to a running scheduler instead (its
workers started by ``dask worker``; docs/distributed.md). A scheduler that does not answer
within ``CONNECT_TIMEOUT`` raises ``ClusterError`` (one line, for the command line).

Ctrl-C: a local cluster's processes are started with SIGINT ignored, so the SIGINT that the
terminal sends to the whole process group reaches the client alone (the workers would otherwise
die mid-task, each printing a traceback). On KeyboardInterrupt out of the block the client
cancels its tasks and a local cluster's worker processes are killed rather than waited for (a
running solve cannot be interrupted, and waiting for it could take a minute); the caller then
ends the process with ``exit_now``.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal

CONNECT_TIMEOUT = 2.0   # s: a scheduler on a LAN answers in milliseconds; Dask retries till then
CLOSE_TIMEOUT = 2.0     # s: closing after the workers were killed


class ClusterError(RuntimeError):
    """No cluster to run on: one line, for the command line."""


def _quiet() -> None:
    # Set before distributed is imported, here and (through the environment) in the worker
    # processes: a cancelled or killed task is expected here, not worth a warning each.
    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "error")
    logging.getLogger("distributed").setLevel(logging.ERROR)


def local_workers() -> int:
    """Default size of the local cluster: the cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:   # not on Linux
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def dask_client(*, scheduler: str | None = None, workers: int | None = None):
    """A ``distributed.Client``: on ``scheduler``'s cluster, or on a new local one of
    ``workers`` processes (default ``local_workers()``)."""
    _quiet()
    from distributed import Client, LocalCluster

    cluster = client = None
    try:
        if scheduler:
            try:
                client = Client(scheduler, timeout=CONNECT_TIMEOUT)
            except Exception as exc:   # OSError, TimeoutError; ValueError for a bad address
                reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                raise ClusterError(f"no Dask scheduler answers at {scheduler} within "
                                   f"{CONNECT_TIMEOUT:g} s ({reason})") from None
        else:
            # Ignored while the cluster starts: its worker processes inherit that, so the
            # group's SIGINT never reaches them. (Blocking instead would keep a Ctrl-C of these
            # seconds pending, but the cluster's threads unblock it and the processes spawned
            # from them do not inherit a block.) So a Ctrl-C while it starts is not seen.
            previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
            try:
                cluster = LocalCluster(n_workers=workers or local_workers(),
                                       threads_per_worker=1, processes=True,
                                       dashboard_address=":0", silence_logs=logging.ERROR)
                client = Client(cluster)
            finally:
                signal.signal(signal.SIGINT, previous)
        yield client
    except KeyboardInterrupt:
        _kill(client, cluster)
        raise
    except BaseException:
        if client is not None:
            with contextlib.suppress(Exception):
                client.cancel(list(client.futures.values()), force=True)
        _close(client, cluster)
        raise
    else:
        _close(client, cluster)


def _close(client, cluster) -> None:
    if client is not None:
        with contextlib.suppress(Exception):
            client.close(timeout=CLOSE_TIMEOUT)
    if cluster is not None:
        with contextlib.suppress(Exception):
            cluster.close(timeout=CLOSE_TIMEOUT)


def _kill(client, cluster) -> None:
    """Stop at once, for a process about to exit (``exit_now``): cancel every task and kill a
    local cluster's worker processes, without waiting for either."""
    if client is not None:
        with contextlib.suppress(Exception):
            client.cancel(list(client.futures.values()), force=True)
    if cluster is None:
        return
    from distributed.core import Status

    for nanny in list(cluster.workers.values()):
        pid = getattr(nanny, "pid", None)
        nanny.status = Status.closing   # else a nanny restarts the worker it sees die
        if pid:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)


def exit_now(status: int) -> None:
    """End the process with ``status`` after a KeyboardInterrupt out of ``dask_client``:
    flush the output and skip the interpreter's shutdown, whose handlers would wait for the
    killed cluster to close."""
    import sys

    sys.stdout.flush()
    sys.stderr.flush()
    # multiprocessing's resource tracker would warn of the killed cluster's semaphores, which
    # the kernel frees with the processes.
    from multiprocessing import resource_tracker

    pid = getattr(resource_tracker._resource_tracker, "_pid", None)
    if pid:
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
    os._exit(status)
