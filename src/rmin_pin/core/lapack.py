"""The LAPACK routines of scipy the solvers call, imported on first use.

The solvers need four of scipy's LAPACK wrappers. ``lapack.dgesv`` resolves them the
first time and is a plain module attribute afterwards (no cost per call).

They are the routines of scipy's Fortran wrapper module ``scipy.linalg._flapack`` (what
``scipy.linalg.lapack.dgesv`` is), loaded by itself under its own name when the package
``scipy.linalg`` is not imported yet: the package's ``__init__`` costs ~0.25 s (its array
API layer walks numpy, importing ``numpy.f2py`` and ``numpy.testing``), which one
``rmin-pin impact`` would pay for four routines (issue 27). A later ``import scipy.linalg``
finds the module in ``sys.modules`` and uses it: the very same routine objects
(``tests/test_import_cost.py``). If that load fails, the ordinary import.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from pathlib import Path
from types import ModuleType

#: The routines served (resolved from scipy.linalg.lapack on first access).
ROUTINES = ("dgesv", "dposv", "dgesdd", "dgetrf")
_FLAPACK = "scipy.linalg._flapack"


def _wrappers() -> ModuleType:
    """scipy's Fortran LAPACK wrappers: ``scipy.linalg._flapack`` (loaded alone when the
    package ``scipy.linalg`` is not imported), else ``scipy.linalg.lapack``."""
    if "scipy.linalg" in sys.modules:
        from scipy.linalg import lapack

        return lapack
    if _FLAPACK in sys.modules:
        return sys.modules[_FLAPACK]
    try:
        import scipy  # its own set-up first (the bundled BLAS/LAPACK libraries)

        folder = Path(scipy.__file__).parent / "linalg"
        path = next(p for s in importlib.machinery.EXTENSION_SUFFIXES
                    if (p := folder / f"_flapack{s}").is_file())  # fmt: skip
        spec = importlib.util.spec_from_file_location(_FLAPACK, path)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[_FLAPACK] = module
        spec.loader.exec_module(module)
        if not all(hasattr(module, name) for name in ROUTINES):
            raise ImportError(f"{path}: not all of {ROUTINES}")
        return module
    except (ImportError, OSError, StopIteration, AssertionError):  # another scipy layout
        sys.modules.pop(_FLAPACK, None)
        from scipy.linalg import lapack

        return lapack


def __getattr__(name: str):
    if name in ROUTINES:
        wrappers = _wrappers()
        globals().update({r: getattr(wrappers, r) for r in ROUTINES})  # all four at once
        return globals()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
