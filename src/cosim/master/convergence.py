"""Convergence criteria and predictors of the interface iteration."""

from __future__ import annotations

import numpy as np


class ScaledCriterion:
    """|Δu_i| ≤ tolerance · scale_i for every interface component.

    Args:
        scales: per-component scale, e.g. the clearance C for positions (m)
            and C·|ω| for velocities (m/s).
        tolerance: relative tolerance (dimensionless).
    """

    def __init__(self, scales: np.ndarray, tolerance: float = 1e-9) -> None:
        self.scales = np.asarray(scales, dtype=float)
        self.tolerance = tolerance

    def measure(self, change: np.ndarray) -> float:
        """max |Δu_i| / scale_i (dimensionless)."""
        return float(np.max(np.abs(change) / self.scales))

    def converged(self, change: np.ndarray) -> bool:
        return self.measure(change) <= self.tolerance


class Predictor:
    """Extrapolates the interface motion to the end of the next step.

    ``order`` 0 repeats the last value; 1 and 2 extrapolate the history of
    accepted steps linearly or quadratically (equal steps assumed; after a
    step change the history restarts).
    """

    def __init__(self, order: int = 2) -> None:
        self.order = order
        self._history: list[np.ndarray] = []
        self._dt: float | None = None

    def reset(self, u: np.ndarray) -> None:
        self._history = [u.copy()]

    def accept(self, u: np.ndarray, dt: float) -> None:
        """Record the accepted interface motion of a step of length dt (s)."""
        if self._dt is not None and dt != self._dt:
            self._history = self._history[-1:]
        self._dt = dt
        self._history.append(u.copy())
        self._history = self._history[-3:]

    def predict(self, dt: float) -> np.ndarray:
        h = self._history
        if self._dt is not None and dt != self._dt or len(h) == 1 or self.order == 0:
            return h[-1].copy()
        if len(h) == 2 or self.order == 1:
            return 2 * h[-1] - h[-2]
        return 3 * h[-1] - 3 * h[-2] + h[-3]
