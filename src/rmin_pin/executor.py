"""Where the package's parallel jobs run: one executor for explore, the workspace, the
impact campaign and the studies.

:func:`open_executor` gives an :class:`Executor`, whose
:meth:`~Executor.map_unordered` runs ``fn(task)`` for each task and yields
``(index, result)`` as each one ends (the caller stores each result at once, so a killed
run keeps what it finished and resumes from it). Where the tasks run:

* on a Dask cluster: a :class:`distributed.Client` passed in (``client=``), or the
  cluster at a scheduler address (``scheduler=``, else, with several workers, Dask's
  ``scheduler-address`` setting, i.e. ``DASK_SCHEDULER_ADDRESS``);
* with one worker (and no scheduler argument), in this process, one task after the
  other, even when ``DASK_SCHEDULER_ADDRESS`` is set;
* otherwise on this machine: ``local="cluster"`` (the default of the long jobs: explore,
  the campaign, the studies) a :class:`distributed.LocalCluster` of worker processes on
  127.0.0.1 (:func:`dask_client`); ``local="pool"`` (the default of one workspace map, a
  job shorter than a LocalCluster's start, ~2-5 s) a process pool whose workers die with
  their parent (:func:`orphan_safe_pool`).

Dask is the optional extra ``study``. Without it the local cluster falls back to the
process pool (the same tasks, the same results, no extra needed), and a scheduler
address raises :class:`~rmin_pin.errors.MissingExtraError` naming the extra.

A ``ProcessPoolExecutor`` worker whose parent is killed (``kill -9``) keeps computing
and holds its CPU until its task ends. The pool's workers, at start-up,

* ask Linux to send them ``SIGKILL`` when their parent dies (``prctl(PR_SET_PDEATHSIG)``
  through ctypes), and
* on every system (the portable fallback) run a daemon thread that checks
  ``os.getppid()`` every :data:`WATCH_PERIOD` seconds and exits the worker once the
  parent has changed (the orphan was re-parented).

The workers of a LocalCluster stop with their parent by Dask's own watch.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import importlib.util
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any

from rmin_pin.errors import InputError, extra

__all__ = [
    "WATCH_PERIOD",
    "MAX_PROCESSES",
    "LOCALHOST",
    "check_processes",
    "orphan_safe_pool",
    "has_dask",
    "scheduler_address",
    "dask_client",
    "Executor",
    "open_executor",
    "use_executor",
]

WATCH_PERIOD = 0.5  #: [s] between two checks of the parent by a worker
#: Most worker processes (or Dask workers) a run starts on this machine: four per core.
#: More only queue on the cores and multiply the memory.
MAX_PROCESSES = 4 * (os.cpu_count() or 1)
LOCALHOST = "127.0.0.1"
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def check_processes(processes: object, name: str = "processes") -> int:
    """``processes`` as an int in [1, :data:`MAX_PROCESSES`], or ValueError naming
    ``name`` (no silent fallback: 0 is not "all cores")."""
    if (isinstance(processes, bool) or not isinstance(processes, int)
            or not 1 <= processes <= MAX_PROCESSES):  # fmt: skip
        raise InputError(
            f"{name} must be an integer in [1, {MAX_PROCESSES}] (four per core), "
            f"got {processes!r}"
        )
    return processes


# ----------------------------------------------------------------- process pool
def _watch(parent: int) -> None:
    while True:
        time.sleep(WATCH_PERIOD)
        if os.getppid() != parent:
            os._exit(1)  # the parent is gone: stop at once, nobody reads the result


def _die_with_parent() -> None:
    """Worker initializer: PR_SET_PDEATHSIG on Linux, and the getppid watch thread."""
    parent = os.getppid()
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no libc: the thread does it
            pass
    if os.getppid() != parent:  # pragma: no cover - died before prctl took effect
        os._exit(1)
    threading.Thread(target=_watch, args=(parent,), daemon=True, name="parent-watch").start()


def orphan_safe_pool(processes: int) -> ProcessPoolExecutor:
    """A ``ProcessPoolExecutor`` of ``processes`` workers that die with their parent."""
    return ProcessPoolExecutor(max_workers=check_processes(processes),
                               initializer=_die_with_parent)


# ------------------------------------------------------------------------- Dask
def has_dask() -> bool:
    """Whether Dask's distributed scheduler (the ``study`` extra) is installed."""
    try:
        return importlib.util.find_spec("distributed") is not None
    except (ImportError, ValueError):  # a broken or blocked install counts as missing
        return False


def scheduler_address(scheduler: str | None = None) -> str | None:
    """``scheduler``, else Dask's ``scheduler-address`` setting (``DASK_SCHEDULER_ADDRESS``)."""
    if scheduler:
        return scheduler
    with extra("study"):
        import dask

    return dask.config.get("scheduler-address", None) or None


@contextlib.contextmanager
def dask_client(
    scheduler: str | None = None,
    *,
    n_workers: int | None = None,
    security=None,
    silence_logs: int = logging.WARNING,
) -> Iterator:
    """A Dask client, closed (with its local cluster) on exit.

    * with a scheduler address (argument, or Dask's ``scheduler-address`` setting, i.e.
      the environment variable ``DASK_SCHEDULER_ADDRESS``), a client of that cluster,
      with Dask's security settings (TLS: ``tls://`` addresses and the
      ``distributed.comm.tls`` configuration, or an explicit
      :class:`distributed.Security`);
    * without one, a :class:`distributed.LocalCluster` of worker *processes* (one thread
      each) whose scheduler, workers, nannies and dashboard listen on 127.0.0.1 only.

    Parameters
    ----------
    scheduler : str, optional
        ``tcp://HOST:8786`` or ``tls://HOST:8786``; default Dask's
        ``scheduler-address`` setting, else a local cluster.
    n_workers : int, optional
        Workers of the local cluster (default: the number of cores).
    security : distributed.Security, optional
        TLS settings; default those of Dask's configuration.
    silence_logs : int
        Log level of the local cluster's processes.
    """
    with extra("study"):
        from distributed import Client, LocalCluster

    address = scheduler_address(scheduler)
    if address:
        kw = {} if security is None else {"security": security}
        client = Client(address, **kw)
        try:
            yield client
        finally:
            client.close()
        return
    if n_workers is None:
        n_workers = os.cpu_count() or 1
    check_processes(n_workers, "n_workers")  # 0 or -2 is no "all cores", nor a hang
    cluster = LocalCluster(
        n_workers=n_workers,
        threads_per_worker=1,
        processes=True,
        host=LOCALHOST,
        dashboard_address=f"{LOCALHOST}:0",
        worker_dashboard_address=f"{LOCALHOST}:0",
        silence_logs=silence_logs,
        **({} if security is None else {"security": security}),
    )
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


# --------------------------------------------------------------------- executor
class Executor:
    """Tasks in this process (``kind == "serial"``), on a process pool (``"pool"``) or
    on a Dask client (``"dask"``); made by :func:`open_executor`.

    Attributes
    ----------
    kind : {"serial", "pool", "dask"}
    workers : int
        Workers it runs on (for a Dask client, those connected when it was opened).
    backend : ProcessPoolExecutor or distributed.Client or None
    """

    def __init__(self, kind: str, workers: int, backend: Any = None) -> None:
        if kind not in ("serial", "pool", "dask"):
            raise InputError(f"executor kind must be serial, pool or dask, got {kind!r}")
        self.kind, self.workers, self.backend = kind, workers, backend

    def __repr__(self) -> str:
        return f"Executor({self.kind!r}, workers={self.workers})"

    def map_unordered(
        self,
        fn: Callable[[Any], Any],
        tasks: Sequence[Any],
        keys: Sequence[str] | None = None,
    ) -> Iterator[tuple[int, Any]]:
        """``(i, fn(tasks[i]))`` for every task, as each one ends (in order when serial).

        ``fn`` and the tasks must pickle (a module-level function; data, never a live
        robot). ``keys`` name the Dask tasks (one per task). The first exception of a
        task is raised here; the tasks not yet finished are then cancelled, as they are
        when the caller stops iterating.
        """
        if self.kind == "serial":
            for i, task in enumerate(tasks):
                yield i, fn(task)
        elif self.kind == "pool":
            yield from self._pool(fn, tasks)
        else:
            yield from self._dask(fn, tasks, keys)

    def _pool(self, fn, tasks) -> Iterator[tuple[int, Any]]:
        futures = {self.backend.submit(fn, t): i for i, t in enumerate(tasks)}
        pending = set(futures)
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in sorted(done, key=futures.__getitem__):
                    yield futures[fut], fut.result()
        finally:
            for fut in pending:
                fut.cancel()

    def _dask(self, fn, tasks, keys) -> Iterator[tuple[int, Any]]:
        with extra("study"):
            from distributed import as_completed

        client = self.backend
        kw: list[dict] = [{} for _ in tasks] if keys is None else [{"key": k} for k in keys]
        futures = [client.submit(fn, t, pure=False, **k) for t, k in zip(tasks, kw, strict=True)]
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            for fut in as_completed(futures):
                yield index[fut.key], fut.result()
        finally:
            client.cancel([f for f in futures if not f.done()])


@contextlib.contextmanager
def open_executor(
    workers: int | None = None,
    *,
    scheduler: str | None = None,
    client=None,
    local: str = "cluster",
    security=None,
    name: str = "processes",
) -> Iterator[Executor]:
    """The :class:`Executor` of a job (module notes), closed on exit if opened here.

    Parameters
    ----------
    workers : int, optional
        Local workers, in [1, :data:`MAX_PROCESSES`] (default: the cores); 1 runs the
        tasks in this process. Ignored with a client or a scheduler address.
    scheduler : str, optional
        Address of a Dask scheduler; default Dask's ``scheduler-address`` setting
        (``DASK_SCHEDULER_ADDRESS``) when Dask is installed.
    client : distributed.Client, optional
        An open client: the tasks run on it (it stays open).
    local : {"cluster", "pool"}
        Several local workers as a Dask LocalCluster (falls back to the pool without
        the ``study`` extra) or as a process pool.
    security : distributed.Security, optional
        TLS settings of a Dask cluster.
    name : str
        Name of the worker count in error messages (e.g. ``"--processes"``).

    Raises
    ------
    ValueError
        A bad worker count or ``local``.
    rmin_pin.errors.MissingExtraError
        A scheduler address (argument or ``DASK_SCHEDULER_ADDRESS``) without Dask.
    """
    if local not in ("cluster", "pool"):
        raise InputError(f"local must be 'cluster' or 'pool', got {local!r}")
    if client is not None:
        yield Executor("dask", len(client.scheduler_info().get("workers", {})) or 1, client)
        return
    workers = check_processes(os.cpu_count() or 1 if workers is None else workers, name)
    dask = has_dask()
    if not scheduler and workers == 1:
        yield Executor("serial", 1)
        return
    address = scheduler or (
        scheduler_address() if dask else os.environ.get("DASK_SCHEDULER_ADDRESS")
    )
    if address:
        with dask_client(address, security=security) as c:  # MissingExtraError without Dask
            yield Executor("dask", len(c.scheduler_info().get("workers", {})) or 1, c)
    elif local == "cluster" and dask:
        with dask_client(None, n_workers=workers, security=security) as c:
            yield Executor("dask", workers, c)
    else:
        with orphan_safe_pool(workers) as pool:
            yield Executor("pool", workers, pool)


@contextlib.contextmanager
def use_executor(
    executor: Executor | None,
    workers: int,
    tasks: int,
    *,
    local: str = "cluster",
    name: str = "processes",
) -> Iterator[Executor]:
    """``executor`` if one is given (it stays open), else one opened by
    :func:`open_executor` for ``workers`` and closed on exit; in this process when
    there is at most one task (no cluster started for nothing)."""
    if executor is not None:
        yield executor
        return
    check_processes(workers, name)
    with open_executor(workers if tasks > 1 else 1, local=local, name=name) as ex:
        yield ex
