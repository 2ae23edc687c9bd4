"""The co-simulation master with in-process components (the FMU runs are in
test_cosimulation.py): every coupling against the monolithic reference."""

import re
from pathlib import Path

import numpy as np
import pytest
from helpers import monolithic_positions
from references import MONOLITHIC_EQUALITY_BOUND

from cosim.errors import InputError
from cosim.master.components import PhysicsStructure, physics_bearings
from cosim.master.convergence import (
    LONG_PERIOD_MAX_STEPS,
    MultiPeriodPredictor,
    PeriodicPredictor,
    Predictor,
    QuadraticConvergence,
    ResidualCriterion,
    ScaledCriterion,
    StagedPredictor,
    UpdateConvergence,
    common_period,
    excitation_predictor,
)
from cosim.master.coupling import COUPLINGS, make_coupling
from cosim.master.master import CoSimulation
from cosim.physics.dynamics import StructureStepper
from cosim.physics.structure import GearShaftModel, SystemParameters


@pytest.fixture(scope="module")
def model():
    return GearShaftModel(SystemParameters())


@pytest.fixture(scope="module")
def reference(model):
    """Monolithic journal positions (4, 2) for the first 160 steps."""
    return monolithic_positions(model, 160, model.params.time_step)


def run_master(model, name, steps, h=None, **options):
    """The master on in-process components: journal positions (steps, 4, 2) at step h
    (default the model's Newmark step) and the master."""
    p = model.params
    h = p.time_step if h is None else h
    master = CoSimulation(
        PhysicsStructure(model), physics_bearings(model), make_coupling(name, **options),
        [b.clearance for b in p.bearings], [p.bearing_speed(b) for b in range(4)],
    )  # fmt: skip
    out = [master.step(k * h, h)[:, :2] for k in range(steps)]
    return np.array(out), master


def error_over_clearance(model, positions, reference):
    clearance = np.array([b.clearance for b in model.params.bearings])[None, :, None]
    n = len(positions)
    return float(np.max(np.abs(positions - reference[:n]) / clearance))


def test_newton_coupling_reproduces_the_monolithic_solver(model, reference):
    positions, master = run_master(model, "newton", 160)
    assert error_over_clearance(model, positions, reference) < MONOLITHIC_EQUALITY_BOUND
    stats = master.stats.as_dict()
    assert stats["coupling_iterations_mean"] <= 3.0
    assert stats["rejected_steps"] == 0
    # The journals did move: the comparison is not trivial.
    assert np.ptp(reference[:, 0, 0]) > 1e-2 * 150e-6


@pytest.mark.parametrize("name", ["iqn-ils", "aitken"])
def test_fixed_point_couplings_converge_to_the_same_answer(model, reference, name):
    """The project's bound for a converged coupling against the monolithic run,
    1e-6·C (the coupling tolerance is 1e-9 per step: 48 steps keep far inside it)."""
    positions, master = run_master(model, name, 48)
    assert error_over_clearance(model, positions, reference) < MONOLITHIC_EQUALITY_BOUND
    assert master.stats.as_dict()["coupling_iterations_mean"] > 2  # they do iterate


def test_explicit_scheme_is_first_order_and_less_accurate_than_newton(model, reference):
    """One pass a step (tangents at the last accepted motion) is a splitting of the
    coupled step: against the monolithic run at the same step its error must fall at
    least as a first-order scheme's when h is halved (1.8 of the ideal 2, as for
    libcosim's Jacobi master; measured 3.9), and it is not converged: far (100×) above
    Newton's. Catches a scheme that iterates after all (error at Newton's), one
    that stays off by a fixed amount (tangents of the wrong point, a lagged force:
    no convergence with h) or one that drifts away (unstable)."""
    h = model.params.time_step
    steps = 160
    errors = []
    for divisor in (1, 2):
        explicit, _ = run_master(model, "explicit", steps * divisor, h / divisor)
        ref = reference if divisor == 1 else monolithic_positions(model, steps * 2, h / 2)
        errors.append(error_over_clearance(model, explicit, ref))
    newton, _ = run_master(model, "newton", steps)
    e_newton = error_over_clearance(model, newton, reference)
    assert errors[1] < errors[0] / 1.8, errors
    assert errors[0] > 100 * e_newton, (errors, e_newton)


def test_iqn_ils_needs_fewer_iterations_than_aitken(model):
    _, iqn = run_master(model, "iqn-ils", 32)
    _, aitken = run_master(model, "aitken", 32)
    assert iqn.stats.iterations < aitken.stats.iterations


def test_iqn_ils_reusing_earlier_steps_needs_fewer_iterations_and_keeps_the_answer(
    model, reference
):
    """IQN-ILS(q): the columns of the q previous steps start each step with a
    Jacobian estimate (paper case through the FMUs: 10.4 -> 7.2 iterations a
    step for q = 0 -> 2). A reuse that fed stale columns without filtering
    them diverged; one that ignored them would not save iterations."""
    fresh, m0 = run_master(model, "iqn-ils", 48, reuse=0)
    reused, m2 = run_master(model, "iqn-ils", 48, reuse=2)
    assert m2.stats.iterations < 0.9 * m0.stats.iterations
    assert error_over_clearance(model, reused, reference) < 1e-6  # the project's bound
    assert m2.stats.rejected_steps == 0


def test_iqn_ils_reuse_relies_on_the_qr2_filter(model):
    """Without filtering (1e-12), the columns reused from earlier steps are
    nearly dependent and the least squares blows the iterate up: the steps
    fail even after halving. The QR2 filter (default) is what makes reuse work.
    (An input error from an option's validator would not be a step failure.)"""
    from cosim.stepping import StepFailed

    with pytest.raises(StepFailed, match=r"step from t = \S+ s failed after 4 step halvings"):
        run_master(model, "iqn-ils", 48, reuse=2, filter_tolerance=1e-12)


def test_unknown_coupling_is_rejected_with_the_valid_names():
    with pytest.raises(InputError, match="newton"):
        make_coupling("gauss-seidel")


def test_every_coupling_is_offered_by_the_cli_and_documented():
    """Every registered coupling is in the documented `cosim run` usage line (the user
    guide's "Running a system"; the README no longer lists options), and each
    name there is accepted by `cosim run --coupling NAME` and builds that coupling:
    catches a coupling users cannot find (undocumented) or cannot select (the CLI's
    choices written out apart from the registry)."""
    from cosim.cli import build_parser

    guide = Path(__file__).resolve().parents[1] / "docs" / "guide" / "running-systems.md"
    usage = re.search(r"\[--coupling \{([^}]*)\}\]", guide.read_text())
    assert usage and sorted(usage.group(1).split(",")) == sorted(COUPLINGS)
    for name in usage.group(1).split(","):
        args = build_parser().parse_args(["run", "--out", "unused", "--coupling", name])
        assert args.coupling == name and make_coupling(args.coupling).name == name


def test_scaled_criterion_measures_relative_to_the_scales():
    crit = ScaledCriterion(np.array([1e-4, 1e-2]), tolerance=1e-6)
    assert crit.measure(np.array([1e-10, 0.0])) == pytest.approx(1e-6)
    assert crit.converged(np.array([5e-11, 5e-9]))
    assert not crit.converged(np.array([0.0, 2e-8]))


def test_predictor_extrapolates_polynomials_exactly_to_its_order():
    pred = Predictor(order=2)
    pred.reset(np.array([0.0]))
    for k in (1, 2):
        pred.accept(np.array([float(k * k)]), 1.0)
    assert pred.predict(1.0)[0] == pytest.approx(9.0)  # quadratic: exact
    lin = Predictor(order=1)
    lin.reset(np.array([1.0]))
    lin.accept(np.array([3.0]), 0.5)
    assert lin.predict(0.5)[0] == pytest.approx(5.0)
    assert lin.predict(0.25)[0] == pytest.approx(3.0)  # step change: hold the last value


def _evaluation(force, stiffness, damping):
    return np.array([*force, *np.ravel(stiffness), *np.ravel(damping)])


def test_residual_criterion_reads_a_force_residual_as_the_displacement_it_stands_for():
    """|δF| / (‖K + (2/h) C‖_F · C): K = 1e8 N/m, C = 2e4 N·s/m, h = 1e-5 s, so
    the dynamic stiffness is √2·(1e8 + 4e9) N/m per axis pair (diagonal K, C)."""
    h, clearance = 1e-5, 150e-6
    k, c = np.diag([1e8, 1e8]), np.diag([2e4, 2e4])
    evals = np.tile(_evaluation([10.0, -2000.0], k, c), (4, 1))
    u = np.zeros((4, 4))
    u_out = np.zeros((4, 4))
    u_out[:, 0] = 1e-7  # the structure moved x by 0.1 µm ...
    evals_out = np.tile(_evaluation([10.0 - 1e8 * 1e-7, -2000.0], k, c), (4, 1))
    criterion = ResidualCriterion(np.full(4, clearance))
    # ... and the film force followed the linearisation exactly: no residual
    assert criterion.residual(evals, u, u_out, evals_out, h) == pytest.approx(0.0, abs=1e-18)
    evals_out[2, 1] += 5.0  # a 5 N mismatch in bearing 3
    expected = 5.0 / (np.sqrt(2) * (1e8 + 2 / h * 2e4) * clearance)
    assert criterion.residual(evals, u, u_out, evals_out, h) == pytest.approx(expected, rel=1e-12)


def test_quadratic_convergence_predicts_only_from_enough_well_resolved_observations():
    quad = QuadraticConvergence(tolerance=1e-9, safety=0.1, memory=8)
    assert not quad.next_below(1e-9)  # nothing observed yet
    for _ in range(8):
        quad.observe(1e-6, 1e-9)  # M = 1e3
        quad.observe(1e-12, 1e-13)  # below 10 tolerances: rounding, not recorded
    # M r² <= 0.1 · 1e-9 holds for r <= 3.16e-7
    assert quad.next_below(3.0e-7) and not quad.next_below(3.3e-7)
    quad.observe(1e-6, 1e-8)  # a worse contraction (M = 1e4) tightens it to r <= 1e-7
    assert quad.next_below(0.99e-7) and not quad.next_below(1.01e-7)
    for _ in range(8):
        quad.observe(1e-6, 1e-9)  # ... until it leaves the memory
    assert quad.next_below(3.0e-7)


def test_quadratic_convergence_predicts_from_the_largest_ratio_in_its_memory():
    """The kept largest ratio is max() of the last ``memory`` ones after any sequence
    (a larger one arriving, the largest leaving, ties), so the prediction is the one
    a fresh max() would give; a NaN ratio allows no prediction until it has left."""
    rng = np.random.default_rng(3)
    tol, memory = 1e-9, 8
    quad = QuadraticConvergence(tolerance=tol, safety=0.1, memory=memory)
    ratios = []
    for k in range(400):
        m = float(rng.choice([1e2, 1e3, 1e4])) * (1.0 if k % 7 else rng.uniform(0.5, 2.0))
        quad.observe(1e-6, m * 1e-12)  # M = m
        ratios.append(m)
        largest = max(ratios[-memory:])
        edge = np.sqrt(0.1 * tol / largest)  # M r² = 0.1 tol
        if len(ratios) >= 4:  # (four observations before any prediction)
            assert quad.next_below(edge * 0.999) and not quad.next_below(edge * 1.001)
    quad.observe(1e-6, float("nan"))
    for _ in range(memory - 1):
        assert not quad.next_below(1e-12)
        quad.observe(1e-6, 1e-9)
    assert not quad.next_below(1e-12)
    quad.observe(1e-6, 1e-9)  # the NaN has left
    assert quad.next_below(1e-12)
    with pytest.raises(ValueError, match="memory = 0"):
        QuadraticConvergence(tolerance=tol, memory=0)


def test_periodic_predictor_is_exact_for_a_periodic_motion_with_polynomial_drift():
    """u(k) = p(k) + drift(k), p of period T. With one period of history the
    predictor is exact for a linear drift, with two for a quadratic one; a
    quadratic extrapolation through the last steps is not (p has kinks)."""
    period = 32
    rng = np.random.default_rng(5)
    shape = rng.normal(size=(period, 16))  # any periodic motion, kinks included

    def u(k, c=0.0):
        return shape[k % period] + 0.3 + 0.01 * k + c * k * k

    def predictors(n, c):
        periodic, quadratic = PeriodicPredictor(period), Predictor(order=2)
        for pred in (periodic, quadratic):
            pred.reset(u(0, c))
            for k in range(1, n + 1):
                pred.accept(u(k, c), 1e-5)
        return periodic, quadratic

    n = period + 5  # one period of history: linear drift
    periodic, quadratic = predictors(n, 0.0)
    assert np.allclose(periodic.predict(1e-5), u(n + 1), rtol=0, atol=1e-12)
    assert np.max(np.abs(quadratic.predict(1e-5) - u(n + 1))) > 0.1
    n = 3 * period  # two periods: quadratic drift
    periodic, _ = predictors(n, 1e-4)
    assert np.allclose(periodic.predict(1e-5), u(n + 1, 1e-4), rtol=0, atol=1e-11)
    # a step change restarts the history: the quadratic fallback
    assert np.array_equal(periodic.predict(0.5e-5), u(n, 1e-4))


def test_periodic_predictor_needs_a_period_and_two_steps_of_history():
    pred = PeriodicPredictor(4)
    pred.reset(np.zeros(2))
    for k in range(1, 5):  # 5 values: one short of T + 2
        pred.accept(np.full(2, float(k * k)), 1.0)
    assert np.allclose(pred.predict(1.0), 25.0)  # quadratic extrapolation of k²
    with pytest.raises(ValueError, match="period_steps"):
        PeriodicPredictor(1)


def test_multi_period_predictor_is_exact_for_two_whole_periods_with_a_linear_drift():
    """u(k) = p1(k) + p2(k) + linear drift, periods 32 and 45 steps (kinks included):
    D_32 D_45 u is constant, so the prediction is exact; the periodic predictor of
    the faster period alone and the quadratic extrapolation are not."""
    rng = np.random.default_rng(11)
    p1, p2 = rng.normal(size=(32, 8)), rng.normal(size=(45, 8))

    def u(k):
        return p1[k % 32] + p2[k % 45] + 0.3 - 0.02 * k

    preds = (MultiPeriodPredictor([32, 45]), PeriodicPredictor(32), Predictor(order=2))
    n = 32 + 45 + 3  # the history the two-period prediction needs (32 + 45 + 2 steps)
    for pred in preds:
        pred.reset(u(0))
        for k in range(1, n + 1):
            pred.accept(u(k), 1e-5)
    multi, single, quadratic = (pred.predict(1e-5) for pred in preds)
    assert np.allclose(multi, u(n + 1), rtol=0, atol=1e-12)
    assert np.max(np.abs(single - u(n + 1))) > 0.1
    assert np.max(np.abs(quadratic - u(n + 1))) > 0.1


def test_multi_period_predictor_interpolates_a_period_of_no_whole_number_of_steps():
    """A smooth motion of period 102.1 steps plus one of 32 steps: the 32-step part
    is removed exactly; the linear interpolation of the fractional shift leaves a
    smooth error that the linear extrapolation of the differences all but cancels
    (1e-6 here, 3.5e-3 for the quadratic extrapolation). Before the history is long
    enough it is that extrapolation."""
    t1, t2 = 32, 32 * 67 / 21

    def u(k):
        return np.array([np.sin(2 * np.pi * k / t1), np.cos(2 * np.pi * k / t2) + 0.1 * k])

    multi, quadratic = MultiPeriodPredictor([t1, t2]), Predictor(order=2)
    for pred in (multi, quadratic):
        pred.reset(u(0))
    for k in range(1, 300):
        for pred in (multi, quadratic):
            pred.accept(u(k), 1.0)
        if k == 100:  # too little history: the quadratic extrapolation, exactly
            assert np.array_equal(multi.predict(1.0), quadratic.predict(1.0))
    error = np.max(np.abs(multi.predict(1.0) - u(300)))
    assert error < 2e-3 * np.max(np.abs(quadratic.predict(1.0) - u(300)))
    # a step change restarts the history: the quadratic fallback
    assert np.array_equal(multi.predict(0.5), u(299))
    with pytest.raises(ValueError, match="periods"):
        MultiPeriodPredictor([0.5])


def test_common_period_is_the_least_common_multiple_of_rational_periods():
    """Closed forms: the double reduction's stages (32 and 32·67/21 steps) repeat
    together after 67 · 32 = 21 · (32·67/21) = 2144 steps; the paper's mesh and
    pinion revolution (26 teeth) after 832; 32 and 45.5 after lcm(64, 91)/2 = 2912.
    Beyond the history limit (the double reduction with its 23-tooth input shaft:
    23 · 67 · 32 = 49312 steps): None."""
    assert common_period([32.0, 32 * 67 / 21]) == pytest.approx(2144.0, abs=1e-9)
    assert common_period([32.0, 26 * 32.0]) == 832.0
    assert common_period([32.0, 45.5]) == pytest.approx(2912.0, abs=1e-9)
    assert 23 * 67 * 32 > LONG_PERIOD_MAX_STEPS
    assert common_period([32.0, 32 * 67 / 21, 23 * 32.0]) is None
    assert common_period([32.0, 32 * 67 / 21, 23 * 32.0], max_steps=50000) == pytest.approx(49312)


def _combination_tones(t1: float, t2: float, k: int) -> np.ndarray:
    """Two meshes' periodic motions, their product (the combination tones m f1 + n f2
    a coupled, non-linear train makes) and a linear drift, at step k."""
    p1 = np.array([np.sin(2 * np.pi * k / t1), abs(np.sin(np.pi * k / t1))])  # kinks too
    p2 = np.array([np.cos(2 * np.pi * k / t2), np.cos(4 * np.pi * k / t2) ** 3])
    return p1 + p2 + 0.5 * p1 * p2[::-1] + 1e-3 * k


def test_excitation_predictor_removes_the_combination_tones_of_two_meshes():
    """With the common period of the two meshes kept (2144 + 32 + 2 steps of history)
    the prediction of a motion with combination tones is exact; the multi-period
    extrapolation of the mesh periods, which removes each mesh's own harmonics only,
    is off by a tenth of the amplitude. Before that history it is that extrapolation,
    exactly."""
    t1, t2 = 32.0, 32 * 67 / 21
    staged, multi = excitation_predictor([t2, t1]), MultiPeriodPredictor([t1, t2])
    assert isinstance(staged, StagedPredictor)
    n = 2144 + 32 + 2  # values of history the long prediction needs: u(0) … u(n - 1)
    for pred in (staged, multi):
        pred.reset(_combination_tones(t1, t2, 0))
    for k in range(1, n + 1):
        for pred in (staged, multi):
            pred.accept(_combination_tones(t1, t2, k), 1e-5)
        if k == n - 2:  # the history holds k + 1 = n - 1 values: one short
            assert np.array_equal(staged.predict(1e-5), multi.predict(1e-5))
        if k == n - 1:  # n values: the long prediction, exact
            assert np.allclose(staged.predict(1e-5), _combination_tones(t1, t2, n), atol=1e-12)
    exact = _combination_tones(t1, t2, n + 1)
    assert np.allclose(staged.predict(1e-5), exact, rtol=0, atol=1e-12)
    assert np.max(np.abs(multi.predict(1e-5) - exact)) > 1e-2


def test_excitation_predictor_of_one_mesh_removes_the_driving_shafts_revolution():
    """One mesh (32 steps) modulated by the driving shaft's revolution (26 mesh
    periods, an unbalance's sidebands): exact after 832 + 32 + 2 steps, where the
    periodic predictor of the mesh period is not; without a revolution, or with one
    of no common period within the limit, it is that periodic predictor."""

    def u(k):
        mesh = np.array([np.sin(2 * np.pi * k / 32), abs(np.cos(np.pi * k / 32))])
        return mesh * (1 + 0.3 * np.sin(2 * np.pi * k / 832)) + 2e-3 * k

    staged, periodic = excitation_predictor([32.0], 832.0), PeriodicPredictor(32)
    for pred in (staged, periodic):
        pred.reset(u(0))
    n = 832 + 32 + 2
    for k in range(1, n + 1):
        for pred in (staged, periodic):
            pred.accept(u(k), 1.0)
    assert np.allclose(staged.predict(1.0), u(n + 1), rtol=0, atol=1e-12)
    assert np.max(np.abs(periodic.predict(1.0) - u(n + 1))) > 1e-5  # (4e-5: the slow
    # modulation is nearly a quadratic drift over two mesh periods)
    assert type(excitation_predictor([32.0])) is PeriodicPredictor
    assert type(excitation_predictor([32.0], 832.5 + 1 / 3)) is PeriodicPredictor
    # a run-up's periods change with the speed: the mesh-period predictors only
    assert type(excitation_predictor([32.0], 832.0, constant_speed=False)) is PeriodicPredictor
    assert type(excitation_predictor([32.0, 32 * 67 / 21], constant_speed=False)) is (
        MultiPeriodPredictor
    )


def test_aitken_keeps_converging_without_halving_steps_over_a_thousand_steps(model):
    """With ω allowed to go negative, Aitken stalled near the tolerance on the
    paper's case and the master halved 13 of 1024 steps (a different Newmark
    discretisation each, ~4e-4 C off the monolithic run); kept positive: none."""
    steps = 1024
    stepper = StructureStepper(model)
    stepper.start(model.nonlinear_bearings)
    reference = np.array([stepper.step(model.nonlinear_bearings).position for _ in range(steps)])
    p = model.params
    master = CoSimulation(
        PhysicsStructure(model), physics_bearings(model), make_coupling("aitken"),
        [b.clearance for b in p.bearings], [p.bearing_speed(b) for b in range(4)],
        predictor=PeriodicPredictor(p.steps_per_mesh_period),
    )  # fmt: skip
    positions = np.array([master.step(k * p.time_step, p.time_step)[:, :2] for k in range(steps)])
    assert master.stats.rejected_steps == 0
    assert error_over_clearance(model, positions, reference) < 1e-6


def test_aitken_relaxation_bounds_are_checked():
    with pytest.raises(InputError, match="relaxation bounds"):
        make_coupling("aitken", min_relaxation=0.0)


def test_a_step_retried_after_a_bearing_failure_starts_from_the_same_time(model):
    """A bearing that cannot answer after a structure step (NaN even at the
    cut-back iterates) makes the master halve the step: the retry must restart
    the structure from t, not from where the failed try left it."""
    p = model.params
    h = p.time_step
    bearings = physics_bearings(model)

    class Poisoned:
        name = "poisoned"

        def __init__(self, inner):
            self.inner, self.poison = inner, 0

        def evaluate(self, u):
            if self.poison > 0:
                self.poison -= 1
                return np.full(10, np.nan)
            return self.inner.evaluate(u)

    class Trigger(PhysicsStructure):
        armed = True

        def do_step(self, t, step):
            super().do_step(t, step)
            if self.armed and t >= 20 * h:  # after this structure step: no answer
                self.armed = False
                bearings[0].poison = 31  # the evaluation and its 30 cuts

    bearings[0] = Poisoned(bearings[0])
    structure = Trigger(model)
    master = CoSimulation(
        structure, bearings, make_coupling("newton"),
        [b.clearance for b in p.bearings], [p.bearing_speed(b) for b in range(4)],
    )  # fmt: skip
    for k in range(24):
        halved_before = master.stats.rejected_steps
        master.step(k * h, h)
        assert structure.stepper.state.time == pytest.approx((k + 1) * h, rel=1e-12)
        if master.stats.rejected_steps > halved_before:
            # the predictor's history holds the two half steps, spaced h/2
            assert master.predictor._dt == h / 2
    assert master.stats.rejected_steps == 1 and not structure.armed


def test_update_convergence_predicts_the_residual_quadratic_in_the_update():
    """r = M d² observed (M = 50): an update whose predicted residual M d² is below a
    tenth of the tolerance goes unconfirmed, one above does not; never more than seven
    steps in a row, and not before eight observations."""
    tol = 1e-9
    conv = UpdateConvergence(tol)
    for _ in range(7):
        conv.observe(1e-5, 50 * 1e-10)
    small = np.sqrt(0.1 * tol / 50) * 0.99  # M d² just below 0.1 tol
    assert not conv.below(small)  # seven observations: not yet
    conv.observe(1e-5, 50 * 1e-10)
    assert [conv.below(small) for _ in range(8)] == [True] * 7 + [False]
    conv.observe(small, 50 * small**2)  # the confirmed step
    assert conv.below(small)
    assert not conv.below(small * 1.02)  # M d² just above 0.1 tol
    assert not conv.below(float("nan"))  # (a non-finite update is never accepted)
    # a larger curvature seen once governs the memory
    conv.observe(1e-5, 500 * 1e-10)
    assert not conv.below(small)
    # residuals at rounding level are not observations
    fresh = UpdateConvergence(tol)
    for _ in range(8):
        fresh.observe(1e-5, 1e-16)
    assert not fresh.below(1e-12)


def test_scaled_criterion_measures_the_largest_scaled_change_and_refuses_other_sizes():
    crit = ScaledCriterion(np.array([1.0, 2.0, 4.0]))
    assert crit.measure(np.array([0.5, -3.0, 1.0])) == 1.5
    assert np.isnan(crit.measure(np.array([0.5, np.nan, 1.0])))
    with pytest.raises(ValueError, match="3 scales"):
        crit.measure(np.zeros(4))
