"""Convergence criteria and predictors of the interface iteration."""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from cosim.physics._jit import njit


def velocity_scales(clearances: np.ndarray, speeds: np.ndarray, h: float) -> np.ndarray:
    """C·max(|ω|, 2/h) per bearing (m/s): the velocity scale of the interface tests
    (:meth:`cosim.master.master.CoSimulation.criterion`) and of the master's
    finite-difference velocity steps (:class:`cosim.master.jacobian.FiniteDifferences`).

    Args: radial clearances C (m), shaft speeds ω (rad/s), the step h (s).
    """
    return np.asarray(clearances, dtype=float) * np.maximum(np.abs(speeds), 2.0 / h)


@njit
def _scaled_max(change, scales) -> float:
    """max_i |change_i| / scales_i (compiled; NaN if any is NaN, as numpy's max)."""
    largest = -math.inf
    for i in range(change.size):
        r = abs(change[i]) / scales[i]
        if r > largest or r != r:
            largest = r
            if r != r:
                return r
    return largest


class ScaledCriterion:
    """|Δu_i| ≤ tolerance · scale_i for every interface component.

    Args:
        scales: per-component scale, e.g. the clearance C for positions (m)
            and C·|ω| for velocities (m/s).
        tolerance: relative tolerance (dimensionless).
    """

    def __init__(self, scales: np.ndarray, tolerance: float = 1e-9) -> None:
        self.scales = np.ascontiguousarray(scales, dtype=float).reshape(-1)
        self.tolerance = tolerance

    def measure(self, change: np.ndarray) -> float:
        """max |Δu_i| / scale_i (dimensionless)."""
        change = np.ascontiguousarray(change, dtype=float).reshape(-1)
        if change.size != self.scales.size:
            raise ValueError(f"{change.size} changes for {self.scales.size} scales")
        return _scaled_max(change, self.scales)

    def converged(self, change: np.ndarray) -> bool:
        return self.measure(change) <= self.tolerance


@njit
def _residual_displacements(evals, u, u_out, evals_out, clearances, h, out) -> float:
    """Per bearing, into out (2, 4): row 0 |F_b(u_out) − F_lin,b(u_out)| /
    (‖K_b + (2/h) C_b‖_F · C_b); row 1 that residual force over the force
    change the linearisation predicted, |F_lin,b(u_out) − F_b(u)| (compiled).

    F_lin = F − K Δq − C Δv is the linearised force the structure used, from
    the evaluations (4, 10) at u (4, 4); evals_out are those at u_out. Returns
    the largest of row 0.
    """
    largest = -math.inf
    for b in range(evals.shape[0]):
        dx, dy = u_out[b, 0] - u[b, 0], u_out[b, 1] - u[b, 1]
        dvx, dvy = u_out[b, 2] - u[b, 2], u_out[b, 3] - u[b, 3]
        e = evals[b]
        dfx = -(e[2] * dx + e[3] * dy) - (e[6] * dvx + e[7] * dvy)
        dfy = -(e[4] * dx + e[5] * dy) - (e[8] * dvx + e[9] * dvy)
        g = 2.0 / h
        dyn = math.sqrt(
            (e[2] + g * e[6]) ** 2 + (e[3] + g * e[7]) ** 2
            + (e[4] + g * e[8]) ** 2 + (e[5] + g * e[9]) ** 2
        )  # fmt: skip
        force = math.hypot(evals_out[b, 0] - e[0] - dfx, evals_out[b, 1] - e[1] - dfy)
        out[0, b] = force / (dyn * clearances[b])
        predicted = math.hypot(dfx, dfy)
        out[1, b] = force / predicted if predicted > 0.0 else math.inf
        r = out[0, b]
        if r > largest or r != r:  # (a NaN stays, as in numpy's max)
            largest = r
    return largest


class ResidualCriterion:
    """Newton's test: the bearing-force residual, read as a displacement.

    After a structure step with the bearings linearised at u, the residual
    F(u_out) − F_lin(u_out) is the force the structure did not see. Within
    one Newmark step a force δF at a journal moves it by at most
    δF / ‖K + (2/h) C‖ — the bearing's own dynamic stiffness; the shaft only
    stiffens the node further — so the test is that displacement against
    tolerance · C (and hence the velocity, v = 2Δq/h − v_n, against
    tolerance · 2C/h, as :meth:`CoSimulation.criterion`); the caller compares
    :meth:`residual` with its tolerance.

    Args:
        clearances: radial clearance per bearing (m).
    """

    def __init__(self, clearances: np.ndarray) -> None:
        self.clearances = np.ascontiguousarray(clearances, dtype=float)
        #: per bearing, after :meth:`residual`: row 0 the residual / C, row 1
        #: the linearisation's relative error (residual force / predicted change)
        self.per_bearing = np.zeros((2, len(self.clearances)))

    def residual(self, evals, u, u_out, evals_out, h: float) -> float:
        """The displacement the residual stands for, / C (dimensionless, max over bearings).

        Args: evaluations (4, 10) at u and at u_out (4, 4), the step h (s).
        Also fills :attr:`per_bearing`.
        """
        return _residual_displacements(
            evals, u, u_out, evals_out, self.clearances, h, self.per_bearing
        )


class QuadraticConvergence:
    """Predicts Newton's next residual from r_k+1 ≈ M r_k² to skip a confirming evaluation.

    Keeps the largest M seen over the last ``memory`` observations (only
    residuals well above the tolerance, where the ratio is not just rounding); a
    NaN ratio allows no prediction until it has left those observations.
    ``next_below(r)`` says whether M r² is below ``safety`` · tolerance: the
    structure step that applies the correction then converges without a
    bearing evaluation to confirm it — as the monolithic Newton stops.

    Args:
        tolerance: the criterion's tolerance; safety: margin (< 1).
        memory: observations kept.
    """

    def __init__(self, tolerance: float, safety: float = 0.1, memory: int = 32) -> None:
        if memory < 1:
            raise ValueError(f"memory = {memory} must be >= 1 observation")
        self.tolerance, self.safety = tolerance, safety
        self._ratios: deque[float] = deque(maxlen=memory)
        self._minimum = max(4, memory // 4)  # observations before predicting
        self._largest: float | None = None  # max(self._ratios); None: to find again
        self._unknown = 0  # observations until a NaN ratio has left the memory

    def _remember(self, ratio: float) -> None:
        """Keep a ratio (the oldest goes once ``memory`` are kept)."""
        ratios = self._ratios
        if len(ratios) == ratios.maxlen and ratios[0] == self._largest:
            self._largest = None  # the largest leaves: found again when asked
        ratios.append(ratio)
        self._unknown = max(self._unknown - 1, 0)
        if ratio != ratio:  # a NaN: no prediction while it is remembered
            self._unknown = ratios.maxlen
        elif self._largest is not None and ratio > self._largest:
            self._largest = ratio

    def observe(self, residual: float, next_residual: float) -> None:
        if residual > 10.0 * self.tolerance:
            self._remember(next_residual / residual**2)

    def next_below(self, residual: float) -> bool:
        return residual <= 1e3 * self.tolerance and self._predicted_below(residual)

    def _predicted_below(self, x: float) -> bool:
        """Enough observations, and M x² below safety · tolerance (a NaN x: False)."""
        if len(self._ratios) < self._minimum or self._unknown:
            return False
        if self._largest is None:  # (once per observation that changes it, not per call)
            self._largest = max(self._ratios)
        return self._largest * x**2 <= self.safety * self.tolerance


class UpdateConvergence(QuadraticConvergence):
    """Predicts the residual after a step's first Newton update from the update itself,
    r ≈ M d², to skip the evaluation that would confirm it.

    The structure, given the bearings' exact tangents at the predicted motion, answers
    with the Newton update; the bearing force there misses its linearisation by about
    ½ F'' d² — a residual quadratic in the update d (measured as the interface
    criterion measures a change: positions / C, velocities / (C max(|ω|, 2/h))).
    Keeps the largest ratio r / d² seen over the last ``memory`` confirmed steps;
    ``below(d)`` says whether that ratio times d² is below ``safety`` · tolerance.
    After ``confirm_every`` − 1 steps accepted so, the next is confirmed whatever the
    prediction (the ratios stay fresh). With the excitation-period predictor the paper
    case skips 43 % of its confirming evaluations over 256 periods (most of them once
    its start-up transient has died out); the largest residual of a skipped step,
    each re-evaluated afterwards, was 0.06 of the tolerance.

    Args:
        tolerance: the criterion's tolerance; safety: margin (< 1); memory: ratios
            kept; confirm_every: at least every this many steps one is confirmed.
    """

    def __init__(
        self, tolerance: float, safety: float = 0.1, memory: int = 32, confirm_every: int = 8
    ) -> None:
        super().__init__(tolerance, safety, memory)
        self.confirm_every = confirm_every
        self._skipped = 0  # steps accepted unconfirmed since the last confirmed one

    def observe(self, update: float, residual: float) -> None:
        """A confirmed first update (d) and the residual (r) measured after it."""
        self._skipped = 0
        # (residuals near rounding, 1e-6 of the tolerance, say nothing of the curvature)
        if update > 0.0 and residual > 1e-6 * self.tolerance:
            self._remember(residual / update**2)

    def below(self, update: float) -> bool:
        """Whether the residual after the update d is predicted below safety · tolerance
        (and this step may go unconfirmed); counts the step as skipped if so."""
        if self._skipped >= self.confirm_every - 1 or not self._predicted_below(update):
            return False
        self._skipped += 1
        return True


class Predictor:
    """Extrapolates the interface motion to the end of the next step.

    ``order`` 0 repeats the last value; 1 and 2 extrapolate the history of
    accepted steps linearly or quadratically (equal steps assumed; after a
    step change the history restarts).
    """

    keep = 3  # accepted steps remembered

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
        if len(self._history) > self.keep:
            del self._history[0]

    def predict(self, dt: float) -> np.ndarray:
        h = self._history
        if self._dt is not None and dt != self._dt or len(h) == 1 or self.order == 0:
            return h[-1].copy()
        if len(h) == 2 or self.order == 1:
            return 2 * h[-1] - h[-2]
        return 3 * h[-1] - 3 * h[-2] + h[-3]


class PeriodicPredictor(Predictor):
    """Extrapolation that knows the excitation period (T steps, the mesh period).

    With two periods of history, u(n+1) ≈ 2 u(n+1−T) − u(n+1−2T) + 2 s(n) −
    s(n−1), s(k) = u(k) − 2 u(k−T) + u(k−2T): the motion of the last two
    periods extrapolated to this one, plus a linear extrapolation of how that
    guess was off. Exact for a periodic motion with a drift quadratic in
    time; with one period of history, u(n+1−T) + 2 r(n) − r(n−1), r(k) = u(k)
    − u(k−T), exact for a linear drift. Tooth-contact changes kink the
    journal motion twice per mesh period, where a polynomial through the last
    steps is worst; this predictor carries the kinks over from the earlier
    periods (paper case: 1.70 instead of 2.17 Newton iterations a step).
    With less than T + 2 steps of history at the current step size it is the
    quadratic :class:`Predictor`.

    Args:
        period_steps: the excitation period in steps (>= 2).
    """

    def __init__(self, period_steps: int) -> None:
        super().__init__(order=2)
        if period_steps < 2:
            raise ValueError(f"period_steps = {period_steps} must be >= 2")
        self.period = int(period_steps)
        self.keep = 2 * self.period + 2

    def predict(self, dt: float) -> np.ndarray:
        h, t = self._history, self.period
        if (self._dt is not None and dt != self._dt) or len(h) < t + 2:
            return super().predict(dt)
        if len(h) < 2 * t + 2:
            return h[-t] + 2 * (h[-1] - h[-1 - t]) - (h[-2] - h[-2 - t])
        return _two_periods(h[-1], h[-2], h[-t], h[-1 - t], h[-2 - t],
                            h[-2 * t], h[-1 - 2 * t], h[-2 - 2 * t])  # fmt: skip


@njit
def _two_periods(u_1, u_2, p_0, p_1, p_2, q_0, q_1, q_2):
    """2 p_0 − q_0 + 2 s_n − s_m, s_n = u_1 − 2 p_1 + q_1, s_m = u_2 − 2 p_2 + q_2:
    u_1, u_2 the last two steps, p_k = u(n + 1 − k − T), q_k = u(n + 1 − k − 2T)
    (compiled: one call instead of a dozen array temporaries; the same operations in
    the same order, the same numbers)."""
    out = np.empty_like(u_1)
    for i in range(u_1.size):
        s_n = u_1[i] - 2 * p_1[i] + q_1[i]
        s_m = u_2[i] - 2 * p_2[i] + q_2[i]
        out[i] = 2 * p_0[i] - q_0[i] + 2 * s_n - s_m
    return out


@njit
def _ring_combination(ring, last, lags, coef):
    """sum_i coef_i ring[(last - lags_i) mod rows] (compiled: one call instead of a
    fancy index and a product of small arrays)."""
    size, n = ring.shape
    out = np.zeros(n)
    for i in range(lags.size):
        row = (last - lags[i]) % size
        c = coef[i]
        for j in range(n):
            out[j] += c * ring[row, j]
    return out


class MultiPeriodPredictor(Predictor):
    """Extrapolation for a motion excited with several periods, e.g. the meshes of a
    multi-stage gearbox (periods in steps, any real values >= 1).

    The difference operator D_T u(k) = u(k) − u(k − T) (u at a fractional k − T
    interpolated linearly between its neighbouring steps) removes a component of
    period T. With w = D_T1 D_T2 … u, the prediction takes w to be linear in time,
    w(n+1) = 2 w(n) − w(n−1), and solves for u(n+1): one fixed combination of the
    stored steps. Exact for a sum of components of integer periods T_m and a linear
    drift; for stage periods that are not whole steps (the double-reduction example:
    32 and 102.1 steps) the interpolation error remains, and the prediction error is
    about half the quadratic extrapolation's (over 128 periods 2.63 instead of 2.75
    coupling iterations a step). With too little history at the current step size
    it is the quadratic :class:`Predictor`.

    Args:
        periods: the excitation periods in steps (each >= 1).
    """

    def __init__(self, periods) -> None:
        super().__init__(order=2)
        periods = [float(p) for p in periods]
        if not periods or not all(p >= 1.0 for p in periods):
            raise ValueError(f"periods = {periods} must be >= 1 step each")
        taps = {0: 1.0}  # w(k) = sum of weight * u(k - offset)
        for period in periods:
            whole, frac = int(math.floor(period)), period - math.floor(period)
            shifted = dict(taps)
            for offset, weight in taps.items():
                for lag, share in ((whole, 1.0 - frac), (whole + 1, frac)):
                    if share != 0.0:
                        shifted[offset + lag] = shifted.get(offset + lag, 0.0) - weight * share
            taps = shifted
        # u(n+1) = 2 w(n) - w(n-1) - (the taps of w(n+1) at offsets > 0): the
        # coefficient of u(n - k) is 2 a_k - a_(k-1) - a_(k+1)
        depth = max(taps) + 1
        coef = np.zeros(depth + 1)
        for offset, weight in taps.items():
            coef[offset] += 2.0 * weight
            coef[offset + 1] -= weight
            if offset > 0:
                coef[offset - 1] -= weight
        self._lags = np.flatnonzero(coef)
        self._coef = coef[self._lags]
        self._size = depth + 1  # steps kept: u(n - depth) … u(n)
        self._ring: np.ndarray | None = None
        self._count = 0  # steps in the ring at the current step size
        self._last = -1  # row of u(n)

    def reset(self, u: np.ndarray) -> None:
        super().reset(u)
        self._ring = np.zeros((self._size, u.size))
        self._ring[0] = u
        self._count, self._last = 1, 0

    def accept(self, u: np.ndarray, dt: float) -> None:
        changed = self._dt is not None and dt != self._dt
        super().accept(u, dt)
        if self._ring is None or changed:  # the history restarts with the step size
            self._ring = np.zeros((self._size, u.size))
            self._count, self._last = 0, -1
            if changed:
                self._last, self._count = 0, 1
                self._ring[0] = self._history[-2]
        self._last = (self._last + 1) % self._size
        self._ring[self._last] = u
        self._count = min(self._count + 1, self._size)

    def ready(self, dt: float) -> bool:
        """Whether the history at step size dt (s) is long enough for the prediction."""
        return (self._dt is None or dt == self._dt) and self._count >= self._size

    def predict(self, dt: float) -> np.ndarray:
        if not self.ready(dt):
            return super().predict(dt)
        return _ring_combination(self._ring, self._last, self._lags, self._coef)


#: the longest common excitation period (steps) a predictor keeps history for:
#: 8192 steps of the interface (24 values for six bearings: 1.6 MB)
LONG_PERIOD_MAX_STEPS = 8192


def common_period(periods, max_steps: float = LONG_PERIOD_MAX_STEPS) -> float | None:
    """The shortest whole multiple of the first period that is a whole multiple of
    every period too (within 1e-6 of a period), if it is at most ``max_steps``; else None.

    Args: periods in steps (the first: the fastest mesh's, a whole number of steps).
    """
    first = float(periods[0])
    n = 1
    while n * first <= max_steps:
        lag = n * first
        if all(abs(lag / p - round(lag / p)) <= 1e-6 for p in periods):
            return lag
        n += 1
    return None


class StagedPredictor(Predictor):
    """The first of several predictors whose history is complete predicts.

    A long-period extrapolation (:class:`MultiPeriodPredictor` over a common period
    of the excitation) needs that period's history first; until then the next
    stage predicts. Every stage sees every accepted step.

    Args:
        stages: MultiPeriodPredictors, longest history first; then the last stage,
            any :class:`Predictor`, which predicts when none is ready.
    """

    def __init__(self, *stages: Predictor) -> None:
        super().__init__(order=2)
        self.stages = stages

    def reset(self, u: np.ndarray) -> None:
        for stage in self.stages:
            stage.reset(u)

    def accept(self, u: np.ndarray, dt: float) -> None:
        for stage in self.stages:
            stage.accept(u, dt)

    def predict(self, dt: float) -> np.ndarray:
        for stage in self.stages[:-1]:
            if stage.ready(dt):
                return stage.predict(dt)
        return self.stages[-1].predict(dt)


def excitation_predictor(
    mesh_periods, revolution: float | None = None, constant_speed: bool = True
) -> Predictor:
    """The interface predictor for a gear train.

    The journal motion repeats with each mesh's period, and it is modulated by the
    shafts' revolutions (unbalance) and, with several meshes, by their combination
    tones (m f_1 + n f_2), which no product of single-period differences removes.
    The mesh harmonics, their combination tones and the driving shaft's sidebands
    repeat with a common period of the meshes and the driving shaft's revolution (the
    paper's pinion revolution, 26 mesh periods; an unbalance on a slower shaft is
    left to the extrapolation of the drift, 3e-8 of its amplitude there); with several meshes
    whose common period with the driving shaft is too long, a common period of the
    meshes (the double reduction: the intermediate shaft's revolution, 67 periods of
    the fastest mesh). Once that period's history is kept, the prediction removes it
    and the fastest mesh's period (:class:`MultiPeriodPredictor` on [P, T]); before,
    :class:`PeriodicPredictor` (one mesh) or :class:`MultiPeriodPredictor` on the
    mesh periods. At steady state that guess is so close that a Newton step on the
    bearings' tangents mostly lands within tolerance: the paper case takes 1.08
    coupling iterations a step there (1.36 over 256 periods, 1.70 with the mesh
    period only), the double reduction 1.69 over 256 periods instead of 2.63.

    Args:
        mesh_periods: each mesh's period in steps (the fastest: a whole number).
        revolution: the driving shaft's revolution in steps (None: not used).
        constant_speed: False on a speed profile, whose periods change with the
            speed: then only the mesh-period predictor.
    """
    mesh_periods = sorted(float(p) for p in mesh_periods)
    fastest = mesh_periods[0]
    if len(mesh_periods) == 1:
        base: Predictor = PeriodicPredictor(round(fastest))
    else:
        base = MultiPeriodPredictor(mesh_periods)
    if not constant_speed:
        return base
    lag = None
    if revolution is not None:
        lag = common_period([*mesh_periods, revolution])
    if lag is None and len(mesh_periods) > 1:
        lag = common_period(mesh_periods)
    if lag is None or lag <= max(mesh_periods):
        return base
    return StagedPredictor(MultiPeriodPredictor([lag, fastest]), base)
