"""The fixed-step classical Runge-Kutta scheme of order 4 (RK4), used by every simulation.

For ``y' = f(t, y, *args)`` and a step ``h``::

    k1 = f(t, y),  k2 = f(t + h/2, y + h/2 k1),  k3 = f(t + h/2, y + h/2 k2),
    k4 = f(t + h, y + h k3),  y(t + h) = y + h/6 (k1 + 2 k2 + 2 k3 + k4)

* :func:`rk4_step`: one step (optionally reusing a ``k1`` already evaluated);
* :func:`rk4_steps`: ``n`` equal steps with the same extra arguments (a zero-order
  hold of a sampled controller, :func:`rmin_pin.control.tracking.track`);
* :func:`rk4_grid`: a whole time grid, with a callback after the evaluation at each
  sample (the free simulation records the model's terms there,
  :func:`rmin_pin.dynamics.simulate.simulate`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["rk4_grid", "rk4_step", "rk4_steps"]

Derivative = Callable[..., np.ndarray]


def rk4_step(
    f: Derivative, t: float, y: np.ndarray, h: float, *args, k1: np.ndarray | None = None
) -> np.ndarray:
    """One classical RK4 step of ``y' = f(t, y, *args)`` from ``(t, y)`` with step ``h``.

    Parameters
    ----------
    f : callable
        ``f(t, y, *args) -> y'``.
    t, y, h : float, numpy.ndarray, float
        Time [s], state and step [s].
    *args
        Passed to ``f`` at every stage.
    k1 : numpy.ndarray, optional
        ``f(t, y, *args)`` if already evaluated.
    """
    if k1 is None:
        k1 = f(t, y, *args)
    hh = 0.5 * h
    k2 = f(t + hh, y + hh * k1, *args)
    k3 = f(t + hh, y + hh * k2, *args)
    k4 = f(t + h, y + h * k3, *args)
    return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def rk4_steps(f: Derivative, t: float, y: np.ndarray, h: float, n: int, *args) -> np.ndarray:
    """``n`` RK4 steps of size ``h`` from ``(t, y)``: the state at ``t + n h``."""
    for j in range(n):
        y = rk4_step(f, t + j * h, y, h, *args)
    return y


def rk4_grid(
    f: Derivative,
    t: np.ndarray,
    y0: np.ndarray,
    on_sample: Callable[[int], None] | None = None,
    progress: bool = False,
) -> np.ndarray:
    """RK4 over the increasing time grid ``t`` (steps ``t[i+1] - t[i]``).

    ``f`` is evaluated at every sample ``(t[i], y[i])`` (the ``k1`` of the step from
    it; at the last sample on its own) and ``on_sample(i)`` is called right after that
    evaluation, so that the caller can record what ``f`` computed there.

    Parameters
    ----------
    f : callable
        ``f(t, y) -> y'``.
    t : numpy.ndarray, shape (N,)
        Sample times [s].
    y0 : numpy.ndarray
        State at ``t[0]``.
    on_sample : callable, optional
        ``on_sample(i)`` after the evaluation of ``f`` at sample ``i``.
    progress : bool
        Show a tqdm progress bar on stderr.

    Returns
    -------
    numpy.ndarray, shape (N, y0.size)
        The states at the samples.
    """
    from tqdm import tqdm

    n = t.size
    Y = np.empty((n, y0.size))
    y = y0.copy()
    with tqdm(total=n - 1, desc="rk4", unit="step", disable=not progress, mininterval=0.5) as bar:
        for i in range(n - 1):
            ti = float(t[i])
            Y[i] = y
            k1 = f(ti, y)
            if on_sample is not None:
                on_sample(i)
            y = rk4_step(f, ti, y, float(t[i + 1]) - ti, k1=k1)
            if progress and (i + 1) % 500 == 0:
                bar.update(500)
        bar.update((n - 1) - bar.n)
    Y[n - 1] = y
    f(float(t[-1]), y)
    if on_sample is not None:
        on_sample(n - 1)
    return Y
