"""The IFMD sensor's low-pass filter (Sec. 5.1.2) without ``scipy.signal``.

The paper filters the force with a fourth-order Butterworth low-pass at 1 kHz on data
acquired at 7 kHz. Importing ``scipy.signal`` costs about a second per process, more
than a whole impact run, for two biquads; this module computes them in closed form and
applies them forward and backward as ``scipy.signal.sosfiltfilt`` does (odd extension
of ``3 (2 n_sections + 1)`` samples at each end, each pass started from the steady
state of its first sample). A test checks the coefficients against
``scipy.signal.butter(..., output="sos")`` and the filtered signal against
``sosfiltfilt``.

**Coefficients** (e.g. Oppenheim & Schafer, *Discrete-Time Signal Processing*, 3rd ed.
2010, Sec. 7.2-7.3): the analog prototype of order ``N`` has the poles
``p_k = W exp(i pi (2k + N + 1) / (2N))`` (``k = 0..N-1``, left half plane) with the
pre-warped cutoff ``W = 2 f_s tan(pi f_c / f_s)``; the bilinear transform
``s = 2 f_s (z - 1) / (z + 1)`` maps each conjugate pair to the biquad

    H(z) = W^2 (1 + z^-1)^2 / (a0 + a1 z^-1 + a2 z^-2),
    a0 = K^2 - 2 Re(p) K + W^2,  a1 = 2 (W^2 - K^2),  a2 = K^2 + 2 Re(p) K + W^2

(``K = 2 f_s``, normalised by ``a0``) and a real pole (odd ``N``) to a first-order
section; the gain (1 at DC) is carried by the first section, as scipy does.
"""

from __future__ import annotations

import math

import numpy as np

from rmin_pin.errors import InputError

__all__ = ["butterworth_sos", "zero_phase_filter", "SENSOR_SOS"]


def butterworth_sos(order: int, cutoff: float, rate: float) -> np.ndarray:
    """Second-order sections (n, 6) ``[b0 b1 b2 1 a1 a2]`` of a digital Butterworth low-pass.

    Parameters
    ----------
    order : int
        Filter order ``N`` >= 1.
    cutoff : float
        -3 dB frequency [Hz], below the Nyquist frequency ``rate / 2``.
    rate : float
        Sampling rate [Hz].
    """
    if order < 1 or not 0.0 < cutoff < 0.5 * rate:
        raise InputError(
            f"Butterworth filter needs order >= 1 and 0 < cutoff < rate / 2, got order "
            f"{order}, cutoff {cutoff} Hz, rate {rate} Hz"
        )
    k2 = 2.0 * rate
    w = k2 * math.tan(math.pi * cutoff / rate)
    gain = 1.0
    dens = []
    for k in range(order // 2):  # the conjugate pairs
        re = w * math.cos(math.pi * (2 * k + order + 1) / (2 * order))  # Re(p) < 0
        a0 = k2 * k2 - 2.0 * re * k2 + w * w
        dens.append(((w * w - k2 * k2) * 2.0 / a0, (k2 * k2 + 2.0 * re * k2 + w * w) / a0))
        gain *= w * w / a0
    dens.reverse()  # as scipy: the poles nearest |z| = 1 in the last section
    rows = [[1.0, 2.0, 1.0, 1.0, a1, a2] for a1, a2 in dens]
    if order % 2:  # the real pole -w, first
        a0 = k2 + w
        rows.insert(0, [1.0, 1.0, 0.0, 1.0, (w - k2) / a0, 0.0])
        gain *= w / a0
    rows[0][:3] = [gain * b for b in rows[0][:3]]  # the whole gain (1 at DC) in the first
    return np.array(rows)


def _sosfilt(sos: np.ndarray, x: list[float], x0: float) -> list[float]:
    """Cascade of direct-form-II-transposed sections, each at its steady state for ``x0``."""
    out = x
    scale = x0
    for b0, b1, b2, _, a1, a2 in sos.tolist():
        gain = (b0 + b1 + b2) / (1.0 + a1 + a2)
        y_ss = gain * scale  # the section's output at rest under a constant input
        z0, z1 = y_ss - b0 * scale, b2 * scale - a2 * y_ss
        res: list[float] = []
        append = res.append
        for xv in out:
            y = b0 * xv + z0
            z0 = b1 * xv - a1 * y + z1
            z1 = b2 * xv - a2 * y
            append(y)
        out = res
        scale = y_ss
    return out


def zero_phase_filter(sos: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Forward-backward filtering of ``x`` by ``sos`` (``scipy.signal.sosfiltfilt``, odd padding).

    ``x`` must have more than ``3 (2 n_sections + 1)`` samples (less the zero
    coefficients, as scipy counts them).
    """
    x = np.asarray(x, dtype=float)
    ntaps = 2 * len(sos) + 1 - min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    edge = 3 * ntaps
    if x.size <= edge:
        raise InputError(f"zero_phase_filter needs more than {edge} samples, got {x.size}")
    ext = np.concatenate([2.0 * x[0] - x[edge:0:-1], x, 2.0 * x[-1] - x[-2 : -(edge + 2) : -1]])
    y = _sosfilt(sos, ext.tolist(), float(ext[0]))
    y.reverse()
    y = _sosfilt(sos, y, y[0])
    y.reverse()
    return np.array(y[edge:-edge])


#: The paper's sensor filter: fourth order, 1 kHz, data at 7 kHz (Sec. 5.1.2).
SENSOR_SOS = butterworth_sos(4, 1000.0, 7000.0)
