"""The sensor filter without scipy.signal (issue 27) against scipy.signal itself."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.signal import butter, sosfiltfilt

from rmin_pin.impact.contact.sensor_filter import SENSOR_SOS, butterworth_sos, zero_phase_filter


@pytest.mark.parametrize("order", [2, 4, 6])
@pytest.mark.parametrize(("cutoff", "rate"), [(1000.0, 7000.0), (50.0, 1000.0), (3000.0, 7000.0)])
def test_even_order_sections_are_scipys(order, cutoff, rate):
    np.testing.assert_allclose(
        butterworth_sos(order, cutoff, rate), butter(order, cutoff, fs=rate, output="sos"),
        rtol=0, atol=1e-14,
    )  # fmt: skip


def test_the_paper_filter_is_scipys_fourth_order_1khz_at_7khz():
    np.testing.assert_allclose(
        SENSOR_SOS, butter(4, 1000.0, fs=7000.0, output="sos"), rtol=0, atol=1e-15
    )


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
def test_zero_phase_filter_is_sosfiltfilt(order):
    """Any order (odd ones pair their zeros differently from scipy: same filter)."""
    x = np.random.default_rng(order).normal(size=400).cumsum() + 5.0
    sos = butterworth_sos(order, 1000.0, 7000.0)
    ref = sosfiltfilt(butter(order, 1000.0, fs=7000.0, output="sos"), x)
    np.testing.assert_allclose(zero_phase_filter(sos, x), ref, rtol=0, atol=1e-11)


def test_bad_filters_and_short_signals_are_refused():
    with pytest.raises(ValueError, match="cutoff"):
        butterworth_sos(4, 4000.0, 7000.0)
    with pytest.raises(ValueError, match="more than 15 samples"):
        zero_phase_filter(SENSOR_SOS, np.ones(15))


def test_an_impact_process_does_not_import_scipy_signal():
    code = (
        "import sys\n"
        "from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact\n"
        "r = simulate_impact(ImpactScenario('rmin', 'Cp', 'head', 1.0))\n"
        "assert r.peak_force > 0\n"
        "print('scipy.signal' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
