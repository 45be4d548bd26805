"""A process pool whose workers stop when the process that started them dies.

A ``ProcessPoolExecutor`` worker whose parent is killed (``kill -9``) keeps computing
and holds its CPU until its task ends. Here each worker, at start-up,

* asks Linux to send it ``SIGKILL`` when its parent dies (``prctl(PR_SET_PDEATHSIG)``
  through ctypes), and
* on every system (the portable fallback) runs a daemon thread that checks
  ``os.getppid()`` every :data:`WATCH_PERIOD` seconds and exits the worker once the
  parent has changed (the orphan was re-parented).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor

from rmin_pin.errors import InputError

__all__ = ["WATCH_PERIOD", "MAX_PROCESSES", "check_processes", "orphan_safe_pool"]

WATCH_PERIOD = 0.5  #: [s] between two checks of the parent by a worker
#: Most worker processes (or Dask workers) a run starts on this machine: four per core.
#: More only queue on the cores and multiply the memory.
MAX_PROCESSES = 4 * (os.cpu_count() or 1)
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
