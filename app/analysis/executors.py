"""Where the jobs of a sweep run: one interface, :class:`concurrent.futures.Executor`.

:func:`open_executor` gives one of three, all used through ``submit`` and futures alone:

* ``workers = 0``: :class:`InlineExecutor`, every job run at once in this process (for
  debugging; Ctrl-C interrupts the job in progress);
* ``workers ≥ 1`` (the default, ``--workers N``): a local
  :class:`~concurrent.futures.ProcessPoolExecutor` of ``N`` worker processes, started by
  ``spawn``, each of which ignores SIGINT, so that Ctrl-C reaches the sweep's loop alone;
* ``dask = "local"`` (``--dask local``): a ``dask.distributed.LocalCluster`` of ``N``
  single-threaded worker processes, or ``dask = "tcp://host:port"`` (``--dask ADDRESS``):
  an existing Dask scheduler; both through ``Client.get_executor(pure=False)``.

Jobs are deterministic functions of their arguments, so a sweep gives the same table bit
for bit on every executor (``tests/test_analysis_sweep.py`` checks it against Dask).
"""

from __future__ import annotations

import contextlib
import re
import signal
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any

from rabbit_pin.exceptions import ClusterError, ParameterError
from rabbit_pin.validation import require_int

#: Most local worker processes.
MAX_WORKERS = 64
#: How long to wait for a Dask scheduler to answer [s].
CONNECT_TIMEOUT = 4.0
#: A Dask scheduler address: ``[scheme://]host:port``.
DASK_ADDRESS = re.compile(
    r"^(?:(?P<scheme>tcp|tls|ws|wss|inproc)://)?(?P<host>\[[0-9a-fA-F:.]+\]|[A-Za-z0-9._-]+)"
    r":(?P<port>\d{1,5})$"
)


class InlineExecutor(Executor):
    """An executor that runs each job in this process as it is submitted."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        """Run ``fn(*args, **kwargs)`` now and return its finished future."""
        future: Future[Any] = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:  # delivered through the future, as by any executor
            future.set_exception(exc)
        return future


def _ignore_sigint() -> None:
    """Worker initialiser: Ctrl-C is the parent's to handle.

    The worker was started with SIGINT blocked (:func:`_started_pool`): ignoring it
    discards one that came while it started, and it is then unblocked (and ignored).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def _started_pool(workers: int) -> ProcessPoolExecutor:
    """A pool whose ``workers`` processes are started now, with SIGINT blocked from birth.

    A terminal's Ctrl-C goes to the whole process group. A worker still starting (importing,
    before its initialiser has run) would die of it with a traceback of its own, and a
    pool with a dead worker can leave the interpreter's exit waiting on it. A blocked
    signal stays blocked across ``fork`` and ``exec``, so the workers are started while
    this thread blocks SIGINT (the pool starts one per submitted job while it has fewer
    than ``workers``: one no-op each starts them all); each discards it in its
    initialiser. Here a Ctrl-C that came meanwhile stays pending (or is taken by another
    thread: Python still raises it in this one), and is raised as ``KeyboardInterrupt``
    once the mask is restored (the pool is then stopped).
    """
    pool = ProcessPoolExecutor(workers, mp_context=get_context("spawn"),
                               initializer=_ignore_sigint)
    try:
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, set())  # the mask, unchanged
        try:
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
            for _ in range(workers):
                pool.submit(int)
        finally:  # restored even when a handler run by the call above raised
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
    except BaseException:
        terminate(pool)
        raise
    return pool


def check_dask_address(address: str) -> str:
    """Return ``address`` if it is ``local`` or ``[scheme://]host:port`` with a valid port.

    Raises
    ------
    ParameterError
        A malformed address.
    """
    if not isinstance(address, str):
        raise ParameterError("dask", address, "must be 'local' or a scheduler address")
    if address == "local":
        return address
    m = DASK_ADDRESS.match(address)
    if m is None or not 1 <= int(m.group("port")) <= 65535:
        raise ParameterError(
            "dask",
            address,
            "must be 'local' or a scheduler address [tcp://]HOST:PORT with a port in 1…65535",
        )
    return address if m.group("scheme") else f"tcp://{address}"


def check_workers(workers: Any) -> int:
    """``workers`` as an ``int`` in ``[0, MAX_WORKERS]``."""
    return require_int(workers, "workers", minimum=0, maximum=MAX_WORKERS)


def terminate(executor: Executor) -> None:
    """Stop ``executor`` without waiting for its running jobs (after Ctrl-C).

    For a process pool: its workers and its call queue are taken before ``shutdown``
    (which drops the pool's references to them), the pending jobs are cancelled, then the
    workers are stopped, the call queue's feeder thread is not waited for at exit (what it
    still holds would never be read: waiting for it hung the exit), and the manager thread
    is given up to 5 s to finish.
    """
    processes = list((getattr(executor, "_processes", None) or {}).values())
    call_queue = getattr(executor, "_call_queue", None)
    manager = getattr(executor, "_executor_manager_thread", None)
    executor.shutdown(wait=False, cancel_futures=True)
    # let the pool's manager thread drop the cancelled jobs first (it clears the flag then):
    # a worker stopped before that makes it fail them again, with a traceback of its own
    deadline = time.monotonic() + 1.0
    while (getattr(executor, "_cancel_pending_futures", False) and manager is not None
           and manager.is_alive() and time.monotonic() < deadline):
        time.sleep(0.002)
    for process in processes:  # the pool's own workers, started by it
        process.terminate()
    if call_queue is not None:
        call_queue.cancel_join_thread()
    # let the manager thread finish its cleanup now: at the interpreter's exit, Python 3.11
    # writes to its wake-up pipe and could meet it half closed ("Bad file descriptor")
    if manager is not None:
        manager.join(timeout=5.0)


@contextlib.contextmanager
def open_executor(workers: int = 1, dask: str | None = None) -> Iterator[Executor]:
    """The executor of a sweep (module docstring), shut down on exit.

    Parameters
    ----------
    workers
        Local worker processes (0: run in this process); with ``dask="local"``, the
        number of Dask workers (at least 1).
    dask
        ``None`` (a local pool), ``"local"`` (a ``LocalCluster``) or a scheduler address.

    Raises
    ------
    ParameterError
        ``workers`` out of ``[0, MAX_WORKERS]`` or a malformed ``dask`` address.
    ClusterError
        No scheduler answered within :data:`CONNECT_TIMEOUT` s, or dask is not installed.
    """
    workers = check_workers(workers)
    if dask is None:
        if workers == 0:
            yield InlineExecutor()
            return
        pool: ProcessPoolExecutor | None = None
        try:
            pool = _started_pool(workers)
            yield pool
        except BaseException:
            if pool is not None:
                terminate(pool)
            raise
        pool.shutdown(wait=True)
        return
    address = check_dask_address(dask)
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ClusterError(
            "--dask needs dask.distributed: pip install 'rabbit-pin[analysis]' (from a clone: "
            "pip install '.[analysis]')"
        ) from None
    with contextlib.ExitStack() as stack:
        if address == "local":
            cluster = LocalCluster(
                n_workers=max(workers, 1), threads_per_worker=1, processes=True,
                dashboard_address=None,
            )
            stack.callback(cluster.close)
            target: Any = cluster
        else:
            target = address
        try:
            client = Client(target, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError) as exc:
            raise ClusterError(
                f"no Dask scheduler at {address} answered within {CONNECT_TIMEOUT:g} s "
                f"({' '.join(str(exc).split())[:120]})"
            ) from None
        stack.callback(client.close)
        yield client.get_executor(pure=False)
