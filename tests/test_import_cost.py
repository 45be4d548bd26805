"""What a process imports (issue 27: ``rmin-pin impact`` no slower than a MuJoCo process).

Each check runs in a fresh interpreter (``sys.modules`` of this one holds the whole
suite) and lists the modules a step leaves in ``sys.modules``: ``import rmin_pin`` is a
facade whose names are imported at their first use, the CLI imports only the invoked
command's module, and one ``rmin-pin impact`` imports neither the signal filters of
scipy nor the explorer, the report, the safety maps or the plotting of other figures.
An eager import added back to any of these paths makes the matching test fail.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
#: Heavy packages no start-up path needs (each 0.1-1 s to import).
HEAVY = ("matplotlib", "scipy", "numba", "pandas", "dask", "distributed", "meshcat", "mujoco")


def _modules(code: str) -> set[str]:
    """``sys.modules`` after running ``code`` in a fresh interpreter on this tree."""
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    env.pop("RMIN_PIN_COMPILED", None)  # a user's process (conftest forces the kernels on)
    script = f"{code}\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", script], env=env, check=True,
                         capture_output=True, text=True).stdout  # fmt: skip
    return set(json.loads(out.strip().splitlines()[-1]))


def _present(modules: set[str], names) -> list[str]:
    """The names among ``names`` imported (a package or any of its submodules)."""
    return [n for n in names if any(m == n or m.startswith(n + ".") for m in modules)]


def test_import_rmin_pin_is_a_facade():
    modules = _modules("import rmin_pin")
    assert _present(modules, (*HEAVY, "pinocchio", "numpy", "importlib.metadata")) == []
    assert sorted(m for m in modules if m.startswith("rmin_pin")) == ["rmin_pin"]


def test_public_names_resolve_at_first_use():
    code = (
        "import rmin_pin, importlib\n"
        "import rmin_pin.explore.sweep\n"  # binds the sub-package on the facade
        "bad = [n for n in rmin_pin.__all__ if getattr(rmin_pin, n) is not getattr("
        "importlib.import_module(rmin_pin._EXPORTS[n]), n)]\n"
        "assert set(rmin_pin._EXPORTS) == set(rmin_pin.__all__), 'exports'\n"
        "assert callable(rmin_pin.explore) and rmin_pin.explore.__name__ == 'explore'\n"
        "assert not bad, bad\n"
        "assert isinstance(rmin_pin.__version__, str)\n"
    )
    _modules(code)  # raises (CalledProcessError) if an assertion fails


def test_unknown_name_is_an_attribute_error():
    import rmin_pin

    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        rmin_pin.no_such_name  # noqa: B018


def test_cli_parser_imports_no_heavy_package():
    everything = _modules("import rmin_pin.cli as c; c.build_parser()")
    assert _present(everything, HEAVY) == []
    impact = _modules("import rmin_pin.cli as c; c.build_parser('impact')")
    assert _present(impact, HEAVY) == []
    others = [f"rmin_pin.cli.{m}" for m in ("report", "explore", "workspace", "safety_map")]
    assert _present(impact, (*others, "rmin_pin.report", "rmin_pin.explore")) == []


def test_cli_registers_every_module_under_its_name():
    """``build_parser(command)`` finds a command's module by its name (``-`` for ``_``)."""
    from rmin_pin.cli import build_parser, command_modules

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert sorted(sub.choices) == [m.replace("_", "-") for m in command_modules()]
    only = build_parser("impact-campaign")
    sub = next(a for a in only._actions if a.dest == "command")
    assert list(sub.choices) == ["impact-campaign"]


def test_impact_run_imports_only_its_path(tmp_path):
    code = (
        "from rmin_pin.cli import main\n"
        f"assert main(['impact', '--out', {str(tmp_path / 'out')!r}]) == 0\n"
    )
    modules = _modules(code)
    assert (tmp_path / "out" / "impact.png").is_file()  # the figure is still drawn
    unused = ("scipy.linalg", "scipy.signal", "scipy.optimize", "scipy.integrate", "numba",
              "pandas", "dask", "meshcat", "mujoco", "rmin_pin.explore", "rmin_pin.report",
              "rmin_pin.safety.safety_map", "rmin_pin.cli.report")  # fmt: skip
    # scipy.linalg._flapack is loaded alone (rmin_pin.core.lapack): not the package
    assert _present(modules - {"scipy.linalg._flapack"}, unused) == []
    assert "scipy.linalg._flapack" in modules


def test_lapack_routines_are_scipys_own():
    """The routines loaded without ``scipy.linalg``'s ``__init__`` are the objects
    ``scipy.linalg.lapack`` serves once the package is imported, and scipy works."""
    code = (
        "import sys\n"
        "from rmin_pin.core import lapack\n"
        "mine = [getattr(lapack, r) for r in lapack.ROUTINES]\n"
        "assert 'scipy.linalg' not in sys.modules\n"
        "import numpy as np, scipy.linalg\n"
        "assert all(m is getattr(scipy.linalg.lapack, r) for m, r in zip(mine, lapack.ROUTINES))\n"
        "a = np.array([[4.0, 1.0], [1.0, 3.0]]); b = np.array([1.0, 2.0])\n"
        "x = lapack.dgesv(a, b)[2]\n"
        "assert np.array_equal(x, scipy.linalg.solve(a, b)) or np.allclose(x, [1 / 11, 7 / 11])\n"
        "assert np.allclose(a @ x, b, rtol=1e-14, atol=0)\n"
    )
    _modules(code)
