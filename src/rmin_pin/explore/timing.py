"""Wall times of a design evaluation's metrics: the ``time.<metric>_s`` columns of a
study's table."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

__all__ = ["metric_timer"]


def metric_timer(times: dict) -> Callable[..., Any]:
    """``timed(metric, fn, *args)``: ``fn(*args)``, its wall time stored in ``times`` as
    ``time.<metric>_s`` [s]."""

    def timed(metric: str, fn, *args):
        t0 = time.perf_counter()
        value = fn(*args)
        times[f"time.{metric}_s"] = time.perf_counter() - t0
        return value

    return timed
