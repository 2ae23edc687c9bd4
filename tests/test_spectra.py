"""cosim.analysis.spectra: the one amplitude-at-a-frequency of the report sections and
the waterfall, against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.analysis.spectra import amplitude_spectrum, hann_leakage, line_amplitude

N, DT, T0 = 1024, 1e-4, 0.37  # record: N samples, step (s), start time (s)
T = T0 + DT * np.arange(N)
BIN = 1.0 / (N * DT)  # Hz


def tone(amplitude: float, bins: float, phase: float = 0.0) -> np.ndarray:
    return amplitude * np.cos(2 * np.pi * bins * BIN * T + phase)


def test_a_pure_tone_on_a_bin_reads_its_amplitude_and_phase_exactly():
    """A cos(2π f t + φ), f on bin 40: X = A e^{iφ} (φ the phase at t = 0, not at the
    record's start), to rounding; a column twice as large reads twice as much."""
    x = tone(3.0, 40, 0.4)
    assert line_amplitude(T, x, 40 * BIN) == pytest.approx(3.0 * np.exp(0.4j), abs=1e-12)
    both = line_amplitude(T, np.column_stack([x, -2 * x]), 40 * BIN)
    assert both == pytest.approx([3.0 * np.exp(0.4j), -6.0 * np.exp(0.4j)], abs=1e-12)


def test_a_dc_offset_and_a_tone_on_another_bin_add_nothing():
    """The window-weighted mean is removed and the periodic Hann kernel is zero two
    bins or more away: 2000 + 100 cos on bin 43 next to 3 cos on bin 40."""
    x = 2000.0 + tone(3.0, 40, 0.4) + tone(100.0, 43, 1.1)
    assert line_amplitude(T, x, 40 * BIN) == pytest.approx(3.0 * np.exp(0.4j), abs=1e-10)


def test_a_tone_off_the_bins_leaks_the_hann_kernels_closed_form():
    """A 100× larger tone 6.5 bins away (half a bin off the grid, the worst case) adds
    B |sin(πΔ) / (πΔ (1 − Δ²))| = 0.1187 (its −f image, 73.5 bins away, and the finite
    record change that by < 1 %): the stated bound, met and not beaten by much."""
    x = tone(3.0, 40, 0.4) + tone(300.0, 33.5, 1.1)
    leak = abs(line_amplitude(T, x, 40 * BIN) - 3.0 * np.exp(0.4j))
    bound = 300.0 * (hann_leakage(6.5) + hann_leakage(73.5))
    assert hann_leakage(6.5) == pytest.approx(1 / (math.pi * 6.5 * (6.5**2 - 1)), rel=1e-12)
    assert 0.99 * bound < leak <= 1.01 * bound


def test_the_amplitude_spectrum_is_the_line_amplitude_of_every_bin():
    """amplitude_spectrum (the waterfall's) is |line_amplitude| at each bin m / (N Δt)."""
    x = 5.0 + tone(3.0, 40, 0.4) + tone(1.0, 90.25)
    spectrum = amplitude_spectrum(np.vstack([x, 2 * x]))
    lines = [abs(line_amplitude(T - T0, x, m * BIN)) for m in range(N // 2 + 1)]
    assert spectrum[0] == pytest.approx(lines, abs=1e-9)
    assert spectrum[1] == pytest.approx(2 * np.asarray(lines), abs=1e-9)
    assert spectrum[0, 40] == pytest.approx(3.0, abs=1e-3) and spectrum[0, 0] < 1e-9
