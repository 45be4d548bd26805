"""``import rmin_pin`` stays light: the heavy libraries load where they are used."""

from __future__ import annotations

import subprocess
import sys

HEAVY = ("scipy", "yourdfpy", "trimesh", "matplotlib", "meshcat", "pandas", "dask", "sympy",
         "optuna", "mujoco", "yaml")


def test_import_rmin_pin_loads_no_heavy_library():
    code = (
        "import sys, rmin_pin\n"
        f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "", f"import rmin_pin loads {out}"


def test_lazy_lapack_is_scipys():
    from scipy.linalg import lapack as scipy_lapack

    from rmin_pin.core import lapack

    assert lapack.dgesv is scipy_lapack.dgesv and lapack.dposv is scipy_lapack.dposv
