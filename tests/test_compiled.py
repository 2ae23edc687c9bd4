"""The compiled hot path: the same numbers as the plain-Python source and as
the generic callback path, the same errors."""

import math

import numpy as np
import pytest
from helpers import assert_same_steps, compiled_steps, plain_python_steps, step_error_messages

from cosim.errors import BearingContactError, ConvergenceError, InputError
from cosim.physics._jit import HAVE_NUMBA
from cosim.physics.bearing import JournalBearing, _film_core, film_force
from cosim.physics.dynamics import BearingLinearisation, StructureStepper
from cosim.physics.gear import MeshModel, _slice_forces
from cosim.physics.newmark import _newton_iteration, _solve_dense
from cosim.physics.structure import FilmBearings, GearShaftModel, SystemParameters

BEARING = JournalBearing(0.070, 0.014, 150e-6, 0.02)


@pytest.fixture(scope="module")
def model():
    return GearShaftModel(SystemParameters())


def same(a, b) -> bool:
    """Bitwise equal, NaN equal to NaN."""
    return np.array_equal(np.asarray(a, float), np.asarray(b, float), equal_nan=True)


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed: nothing to compare")
def test_compiled_film_kernel_is_bitwise_the_python_source():
    rng = np.random.default_rng(7)
    for _ in range(300):
        c = float(rng.uniform(40e-6, 250e-6))  # x**3 can differ by an ulp: any clearance
        x, y = rng.uniform(-0.7, 0.7, 2) * c
        vx, vy = rng.normal(size=2) * 2e-3
        omega = float(rng.choice([700.0, -115.9, 0.0]))
        args = (BEARING.radius, BEARING.length, c, BEARING.viscosity, x, y, vx, vy, omega)
        for peak in (True, False):
            assert same(_film_core(*args, peak), _film_core.py_func(*args, peak))


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed: nothing to compare")
def test_compiled_slice_loop_and_newton_correction_are_bitwise_the_python_source():
    mesh = MeshModel()
    pts = mesh.contact_points(0.013)
    for q0, q1 in ((4e-6, 1e-5), (-1e-6, 2e-4), (2e-6, -3e-4), (-1.0, 0.0)):
        args = (pts.z, pts.e, pts._wz, pts.slices, q0, q1)
        assert _slice_forces(*args) == _slice_forces.py_func(*args)
    rng = np.random.default_rng(3)
    m = 10
    y, f, y_free, tol = rng.normal(size=m), rng.normal(size=m), rng.normal(size=m), np.full(m, 1e-3)
    dfdy, dfdv, flex = (
        rng.normal(size=(m, m)),
        rng.normal(size=(m, m)),
        0.1 * rng.normal(size=(m, m)),
    )
    for previous in (np.inf, 1e3):
        args = (y, f, dfdy, dfdv, y_free, flex, 0.7, tol, previous)
        a, b = _newton_iteration(*args), _newton_iteration.py_func(*args)
        assert all(same(u, v) for u, v in zip(a, b, strict=True))


def test_dense_solve_matches_lapack_and_reports_singular_matrices():
    rng = np.random.default_rng(5)
    a = rng.normal(size=(10, 10)) + 3 * np.eye(10)
    b = rng.normal(size=10)
    x, ok = _solve_dense(a, b)
    assert ok
    assert np.allclose(x, np.linalg.solve(a, b), rtol=1e-12, atol=0)
    a[:, 4] = 0.0
    assert not _solve_dense(a, b)[1]


def test_film_force_keeps_its_errors():
    with pytest.raises(BearingContactError, match=r"eps = 1\.2 >= 1"):
        film_force(BEARING, 1.2 * BEARING.clearance, 0.0, 0.0, 0.0, 700.0)
    with pytest.raises(InputError, match="journal position must be finite, got x = nan"):
        film_force(BEARING, math.nan, 0.0, 0.0, 0.0, 700.0)
    with pytest.raises(InputError, match=r"journal state must be finite.*vx = inf"):
        film_force(BEARING, 1e-5, 0.0, math.inf, 0.0, 700.0)
    bearings = FilmBearings([BEARING] * 4, [700.0] * 4)
    q = np.zeros((4, 2))
    q[2, 0] = 2 * BEARING.clearance
    with pytest.raises(BearingContactError, match=r"eps = 2 >= 1"):
        bearings.evaluate(q, np.zeros((4, 2)), 0.0)


def run_both(model, bearings, steps, **integrator):
    """States after ``steps`` steps through the compiled kernel and the callback."""
    out = []
    for use_kernel in (True, False):
        stepper = StructureStepper(model)
        for name, value in integrator.items():
            setattr(stepper.integrator, name, value)
        stepper.use_kernel = use_kernel
        stepper.start(bearings)
        outputs = [stepper.step(bearings) for _ in range(steps)]
        out.append((stepper.state, outputs))
    return out


def assert_same_run(model, bearings, steps):
    compiled, callback = run_both(model, bearings, steps)
    assert np.max(np.abs(callback[0].x)) > 0
    assert_same_steps(compiled, callback)


def test_compiled_structure_step_equals_the_callback_path_film_bearings(model):
    assert_same_run(model, model.nonlinear_bearings, 96)


def test_compiled_structure_step_equals_the_callback_path_linear_bearings(model):
    assert_same_run(model, model.linear_bearings, 96)


def test_compiled_structure_step_equals_the_callback_path_linearised_inputs(model):
    lin = model.linear_bearings
    rng = np.random.default_rng(11)
    inputs = BearingLinearisation(
        force=lin.f0 * (1 + 0.01 * rng.normal(size=(4, 2))),
        stiffness=lin.k,
        damping=lin.c,
        position=lin.q0 + 1e-6 * rng.normal(size=(4, 2)),
        velocity=1e-4 * rng.normal(size=(4, 2)),
    )
    assert_same_run(model, inputs, 64)


def test_compiled_structure_step_raises_what_the_callback_path_raises(model):
    p = model.params
    tight = [JournalBearing(b.diameter, b.length, 2e-5, b.viscosity) for b in p.bearings]
    bearings = FilmBearings(tight, [p.bearing_speed(b) for b in range(4)])
    messages = step_error_messages(model, bearings, BearingContactError)
    assert messages[0] == messages[1]
    messages = []
    for use_kernel in (True, False):
        stepper = StructureStepper(model)
        stepper.integrator.max_iterations = 1
        stepper.use_kernel = use_kernel
        stepper.start(model.nonlinear_bearings)
        with pytest.raises(ConvergenceError) as err:
            stepper.step(model.nonlinear_bearings)
        messages.append(str(err.value))
    assert messages[0] == messages[1]
    assert "after 1 iterations" in messages[0]


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed: nothing to compare")
def test_plain_python_fallback_gives_the_same_steps(model):
    plain = plain_python_steps(steps=8, timeout=600)
    assert plain["numba"] is False
    out = compiled_steps(model, 8)
    assert out.iterations == plain["it"]
    assert np.allclose(out.position, plain["x"], rtol=1e-12, atol=0)
