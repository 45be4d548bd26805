"""Non-dominated designs of a design study (all objectives minimised)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["non_dominated", "split_distal"]


def non_dominated(values: np.ndarray) -> np.ndarray:
    """Mask of the rows of ``values`` (n, k) that no other row dominates.

    Row a dominates row b if a <= b in every objective and a < b in one. Rows with a
    NaN are never on the front (and dominate nothing).
    """
    v = np.asarray(values, dtype=float)
    if v.ndim != 2:
        raise ValueError(f"values must be (n, k), got shape {v.shape}")
    ok = np.all(np.isfinite(v), axis=1)
    front = ok.copy()
    for i in np.nonzero(ok)[0]:
        others = v[ok]
        dominated = np.all(others <= v[i], axis=1) & np.any(others < v[i], axis=1)
        front[i] = not np.any(dominated)
    return front


def split_distal(frame, columns: Sequence[str] = ("design.distal_1.length",
                                                  "design.distal_2.length")):
    """``distal.split`` = l_i2 / (l_i2 + l_i3) of each row of a results table (NaN for
    designs without a passive joint)."""
    a, b = (frame[c].astype(float) if c in frame else np.nan for c in columns)
    return a / (a + b)
