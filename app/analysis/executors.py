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
    """Worker initialiser: Ctrl-C is the parent's to handle."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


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
    """Stop ``executor`` without waiting for its running jobs (after Ctrl-C)."""
    executor.shutdown(wait=False, cancel_futures=True)
    processes = getattr(executor, "_processes", None) or {}
    for process in list(processes.values()):  # the pool's own workers, started by it
        process.terminate()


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
        pool = ProcessPoolExecutor(workers, mp_context=get_context("spawn"),
                                   initializer=_ignore_sigint)
        try:
            yield pool
        except BaseException:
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
