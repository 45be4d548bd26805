"""When the compiled kernels run (:mod:`rmin_pin.core.compiled`), and that it changes no answer.

One impact in a fresh process runs the Python forms (numba never imported); the same
impact with the kernels from the first call (``RMIN_PIN_COMPILED=1``, numba's cached
kernels) and with the Python forms only (``0``) gives the same peak to 1e-12 relative,
for the four configurations, the rule switching to the kernels within the run of the
third (``auto``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from rmin_pin.core import compiled
from rmin_pin.errors import InputError

SRC = Path(__file__).resolve().parents[1] / "src"
RUN = """
import json, sys
from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact
out = []
for config in sys.argv[1:]:
    peak = simulate_impact(ImpactScenario("rmin", config, "head", 1.0)).peak_force
    out.append([config, peak, "numba" in sys.modules])
print(json.dumps(out))
"""


def _peaks(mode: str, *configs: str) -> list:
    env = {**os.environ, "PYTHONPATH": str(SRC), "RMIN_PIN_COMPILED": mode}
    out = subprocess.run([sys.executable, "-c", RUN, *configs], env=env, check=True,
                         capture_output=True, text=True).stdout  # fmt: skip
    return json.loads(out.strip().splitlines()[-1])


def test_python_forms_and_kernels_give_the_same_peaks():
    configs = ("Co", "Cp", "So")
    auto, python, kernels = (_peaks(m, *configs) for m in ("auto", "0", "1"))
    assert [numba for *_, numba in python] == [False] * 3
    assert [numba for *_, numba in kernels] == [True] * 3
    assert auto[0][2] is False  # one impact: numba's start-up never paid
    assert auto[-1][2] is True  # the third: the rule has switched to the kernels
    for a, p, k in zip(auto, python, kernels, strict=True):
        assert a[1] == pytest.approx(k[1], rel=1e-12, abs=0)
        assert p[1] == pytest.approx(k[1], rel=1e-12, abs=0)


def test_the_rule_switches_once_the_python_cost_reaches_the_start_up():
    code = (
        "import sys\n"
        "from rmin_pin.core import compiled as c\n"
        "c.set_mode('auto')\n"
        "calls = [c.use_compiled(c.CONTACT_EXTRA) for _ in range(4000)]\n"
        "first = calls.index(True)\n"  # the calls before it: what the Python forms cost
        "assert abs(first * c.CONTACT_EXTRA - c.START_UP) <= 2 * c.CONTACT_EXTRA, first\n"
        "assert all(calls[first:])\n"
        "assert 'numba' not in sys.modules\n"
        "c.set_mode('off'); assert not c.use_compiled(1.0)\n"
        "c.set_mode('on'); assert c.use_compiled(0.0)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    env.pop("RMIN_PIN_COMPILED", None)
    subprocess.run([sys.executable, "-c", code], env=env, check=True)


def test_a_bad_mode_is_refused(monkeypatch):
    before = compiled.mode()
    with pytest.raises(InputError, match="expected 'on', 'off' or 'auto'"):
        compiled.set_mode("fast")
    monkeypatch.setattr(compiled, "_mode", None)
    monkeypatch.setenv("RMIN_PIN_COMPILED", "yes")
    with pytest.raises(InputError, match="RMIN_PIN_COMPILED='yes'"):
        compiled.mode()
    compiled.set_mode(before)
