"""Tests of the fixed-step RK4 scheme (rmin_pin.dynamics.integrators) against exact solutions."""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from rmin_pin.dynamics.integrators import rk4_grid, rk4_step, rk4_steps

# damped oscillator y' = A y: exact flow expm(A t)
A = np.array([[0.0, 1.0], [-4.0, -0.3]])
Y0 = np.array([1.0, -0.5])


def linear(t, y):
    return A @ y


def test_step_is_fourth_order():
    """Global error over [0, 1] falls as h^4 (ratio 16 when h is halved)."""
    exact = expm(A) @ Y0
    errors = []
    for n in (20, 40, 80):
        y = rk4_steps(linear, 0.0, Y0, 1.0 / n, n)
        errors.append(np.abs(y - exact).max())
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    np.testing.assert_allclose(ratios, 16.0, rtol=0.05)
    assert errors[-1] < 1e-7


def test_given_k1_is_used_as_the_first_stage():
    t, h = 0.3, 0.05
    plain = rk4_step(linear, t, Y0, h)
    np.testing.assert_array_equal(rk4_step(linear, t, Y0, h, k1=linear(t, Y0)), plain)
    assert not np.array_equal(rk4_step(linear, t, Y0, h, k1=np.zeros(2)), plain)


def test_time_and_extra_arguments_reach_every_stage():
    """y' = a cos(t) from t0: y(t0 + T) = y0 + a (sin(t0 + T) - sin(t0))."""
    a, t0, h, n = 2.5, 0.7, 0.01, 50

    def f(t, y, amplitude):
        return np.array([amplitude * np.cos(t)])

    y = rk4_steps(f, t0, np.zeros(1), h, n, a)
    np.testing.assert_allclose(y, a * (np.sin(t0 + n * h) - np.sin(t0)), atol=1e-11)


def test_grid_samples_and_callback():
    """A non-uniform grid: states at the samples follow the exact flow, and the callback
    comes right after the evaluation at each sample, in order."""
    t = np.concatenate([np.linspace(0.0, 0.5, 51), 0.5 + np.cumsum(np.full(25, 0.02))])
    seen: list[tuple[int, float]] = []
    last = {}

    def f(ti, y):
        last["t"] = ti
        return A @ y

    Y = rk4_grid(f, t, Y0, on_sample=lambda i: seen.append((i, last["t"])))
    assert [i for i, _ in seen] == list(range(t.size))
    np.testing.assert_array_equal([ti for _, ti in seen], t)
    np.testing.assert_array_equal(Y[0], Y0)
    exact = np.array([expm(A * ti) @ Y0 for ti in t])
    np.testing.assert_allclose(Y, exact, atol=1e-7)
