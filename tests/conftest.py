"""Shared fixtures: robots are cheap to load, one per test module."""

from __future__ import annotations

import os

import numpy as np
import pytest

import rmin_pin

# the compiled kernels from the first call (rmin_pin.core.compiled): the tests that hold a
# kernel against its Python form compare the two, whatever ran before them
os.environ.setdefault("RMIN_PIN_COMPILED", "1")

QA_REF = np.array([-2.2532, -0.8884])  # [rad], the reference motor angles of the issues


@pytest.fixture(scope="module", params=["rmin", "rmin_plus", "fivebar"])
def robot(request):
    return rmin_pin.load(request.param)


@pytest.fixture(scope="module")
def rmin():
    return rmin_pin.load("rmin")


@pytest.fixture(scope="module")
def fivebar():
    return rmin_pin.load("fivebar")


@pytest.fixture
def lock_held_elsewhere():
    """``with lock_held_elsewhere(folder) as pid:`` another process holds the lock of
    ``folder`` (:func:`rmin_pin.files.directory_lock`) for the block."""
    import contextlib
    import os
    import subprocess
    import sys

    code = (
        "import sys\nfrom rmin_pin.files import directory_lock\n"
        "with directory_lock(sys.argv[1]):\n    print('held', flush=True)\n"
        "    sys.stdin.read()\n"
    )

    @contextlib.contextmanager
    def hold(folder):
        proc = subprocess.Popen(
            [sys.executable, "-c", code, str(folder)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            env=os.environ | {"PYTHONPATH": os.pathsep.join(sys.path)},
        )
        try:
            assert proc.stdout is not None and proc.stdout.readline().strip() == b"held"
            yield proc.pid
        finally:
            assert proc.stdin is not None
            proc.stdin.close()
            proc.wait(timeout=30)

    return hold
