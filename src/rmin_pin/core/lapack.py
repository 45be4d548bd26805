"""The LAPACK routines of scipy the solvers call, imported on first use.

``scipy.linalg`` costs about 0.25 s to import; the solvers need four of its LAPACK
wrappers. ``lapack.dgesv`` resolves them the first time and is a plain module
attribute afterwards (no cost per call).
"""

from __future__ import annotations

#: The routines served (resolved from scipy.linalg.lapack on first access).
ROUTINES = ("dgesv", "dposv", "dgesdd", "dgetrf")


def __getattr__(name: str):
    if name in ROUTINES:
        from scipy.linalg import lapack

        routine = getattr(lapack, name)
        globals()[name] = routine
        return routine
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
