"""Amplitudes of sampled signals at given frequencies (single-sided, periodic Hann window).

One definition for every report figure "the amplitude at frequency f" (the paper
report's rolling-bearing and helical sections, the waterfall's slices):

    X(f) = 2 Σ w_k (x_k − x̄) e^{−i 2π f t_k} / Σ w_k,   x̄ = Σ w_k x_k / Σ w_k,

w the periodic Hann window w_k = ½ (1 − cos(2π k / n)), k = 0 … n−1. A tone
A cos(2π f t + φ) whose frequency sits on a bin of the record (f = m / (n Δt),
m ≥ 2, uniform samples) gives X = A e^{iφ} exactly (t as given, so φ is the phase
at t = 0); a constant and a tone on another bin m' with |m' − m| ≥ 2 give
nothing; a tone of amplitude B off the bins, Δ bins from f (|Δ| > 1), leaks at
most B |sin(πΔ) / (πΔ (1 − Δ²))| (plus the same of its −f image).

numpy only. Units: t in s, f in Hz, X in the unit of x.
"""

from __future__ import annotations

import numpy as np


def periodic_hann(n: int) -> np.ndarray:
    """w_k = ½ (1 − cos(2π k / n)), k = 0 … n−1 (the periodic Hann window)."""
    return 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n)


def hann_leakage(offset: float) -> float:
    """|X| / B of a tone of amplitude B that is ``offset`` bins from the analysed
    frequency (the continuous periodic-Hann kernel |sin(πΔ) / (πΔ (1 − Δ²))|; 1 at 0,
    ½ at ±1)."""
    d = abs(float(offset))
    if d == 0.0:
        return 1.0
    if abs(d - 1.0) < 1e-12:
        return 0.5
    return abs(np.sin(np.pi * d) / (np.pi * d * (1.0 - d * d)))


def line_amplitude(t: np.ndarray, x: np.ndarray, f: float) -> np.ndarray:
    """Complex amplitude X at ``f`` (Hz) of samples ``x`` at times ``t`` (s), see the
    module docstring: x ≈ x̄ + Re(X e^{i 2π f t}) + …; |X| is the amplitude.
    ``x`` may be (n,) or (n, k) (one X per column); window-weighted mean removed."""
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    w = periodic_hann(len(t))
    x = x - np.tensordot(w, x, axes=(0, 0)) / w.sum()
    e = np.exp(-2j * np.pi * f * t)
    return 2.0 * np.tensordot(w * e, x, axes=(0, 0)) / w.sum()


def amplitude_spectrum(x: np.ndarray) -> np.ndarray:
    """Single-sided amplitude spectrum 2 |rfft(w (x − x̄))| / Σw along the last axis
    (each row a record, periodic Hann window, window-weighted mean removed): the
    :func:`line_amplitude` of every bin m / (n Δt), m = 0 … n/2, at t_0 = 0."""
    x = np.asarray(x, float)
    w = periodic_hann(x.shape[-1])
    x = x - (x @ w)[..., None] / w.sum()
    return 2 * np.abs(np.fft.rfft(x * w, axis=-1)) / w.sum()


__all__ = ["amplitude_spectrum", "hann_leakage", "line_amplitude", "periodic_hann"]
