"""Whole-system dynamics against independent calculations: the energy balance of a
run, and the forced response of the linearised system against its frequency-domain
solution."""

import math

import numpy as np
import pytest

from cosim.physics.dynamics import StructureStepper
from cosim.physics.shaft import dof
from cosim.physics.structure import GearShaftModel, SystemParameters


def _paper_loads(params: SystemParameters, model: GearShaftModel, t: float) -> np.ndarray:
    """External loads at t from the paper's definitions, written here (not the model's
    forcing vectors): input torque C on the pinion shaft's input node, the balancing
    load torque C·r_b2/r_b1 on the gear shaft's output node, and the unbalance
    forces (shaft + wheel mass)·e·Ω² (eq. 12) turning with each shaft (N, N·m)."""
    lay, pair = model.layout, model.static.pair
    f = np.zeros(lay.n_dof)
    f[dof(lay.input_node, 5)] = params.torque
    f[dof(lay.output_node, 5)] = params.torque * pair.base_radius_gear / pair.base_radius_pinion
    for node, shaft, wheel, speed in (
        (lay.pinion_wheel_node, params.pinion_shaft, params.pinion_mass, params.speed),
        (lay.gear_wheel_node, params.gear_shaft, params.gear_mass, params.gear_speed),
    ):
        amplitude = (shaft.mass + wheel) * params.unbalance * speed**2
        f[dof(node, 0)] += amplitude * math.cos(speed * t)
        f[dof(node, 1)] += amplitude * math.sin(speed * t)
    return f


def test_energy_balance_of_a_run_closes_to_the_newton_tolerance():
    """Over one pinion revolution at the paper's point (non-linear films):
    Δ(kinetic + shaft strain energy) = work of torques and unbalance + work of the
    mesh + work of the films − energy dissipated by modal damping.

    Newmark's average acceleration satisfies this identity exactly in its
    trapezoidal form (Δx = h(v_n + v_n+1)/2), so it closes to the Newton
    tolerance. Every term is computed here from the recorded motion: loads from
    the paper's definitions, interface forces re-evaluated at the recorded state,
    damping from C. Catches an unbalance turning the wrong way or with the wrong
    mass (4 % of the balance), a damping matrix other than the one integrated (a
    factor 2: 26 %), bearing forces other than those the motion felt, or outputs
    that are not the integrated state.
    """
    params = SystemParameters(elements_per_shaft=8)
    model = GearShaftModel(params)
    stepper = StructureStepper(model)
    bearings = model.nonlinear_bearings
    stepper.start(bearings)
    force = model.interface_forces(model.mesh, model.static.mesh_offset, bearings)
    phi, u = model.modes, model.interface

    def snapshot():
        s = stepper.state
        x, v = phi @ s.x, phi @ s.v  # modal → physical
        f, _, _ = force(u.T @ x, u.T @ v, s.time)
        return s.time, x, v, u.T @ x, f.copy()

    record = [snapshot()]
    for _ in range(params.steps_per_mesh_period * params.gear.teeth_pinion):
        stepper.step(bearings)
        record.append(snapshot())
    work_loads = work_mesh = work_films = dissipated = 0.0
    for (t0, x0, v0, y0, f0), (t1, x1, v1, y1, f1) in zip(record[:-1], record[1:], strict=True):
        dx, dy = x1 - x0, y1 - y0
        work_loads += dx @ (_paper_loads(params, model, t0) + _paper_loads(params, model, t1)) / 2
        work_mesh += dy[:2] @ (f0[:2] + f1[:2]) / 2
        work_films += dy[2:] @ (f0[2:] + f1[2:]) / 2
        dissipated += dx @ model.damping @ (v0 + v1) / 2
    (_, xa, va, _, _), (_, xb, vb, _, _) = record[0], record[-1]
    m, k = model.mass, model.stiffness
    kinetic = 0.5 * vb @ m @ vb - 0.5 * va @ m @ va
    strain = 0.5 * xb @ k @ xb - 0.5 * xa @ k @ xa
    balance = kinetic + strain - (work_loads + work_mesh + work_films - dissipated)
    scale = max(abs(work_loads), abs(work_mesh), abs(work_films), dissipated)
    assert abs(balance) < 1e-8 * scale
    # the films take energy out of the shaft motion; modal damping too
    assert work_films < 0 and dissipated > 0


def _linearised_system(model: GearShaftModel):
    """M, C, K (physical DOFs) of the structure on its 8-coefficient bearings and the
    mean mesh stiffness: the full (asymmetric) bearing K and C, not the symmetric part
    the modes are built on."""
    u = model.interface
    k_if = np.zeros((10, 10))
    c_if = np.zeros((10, 10))
    k_if[:2, :2] = model.linear_interface_stiffness()[:2, :2]
    for b, st in enumerate(model.static.bearing_static):
        k_if[2 + 2 * b : 4 + 2 * b, 2 + 2 * b : 4 + 2 * b] = st.K
        c_if[2 + 2 * b : 4 + 2 * b, 2 + 2 * b : 4 + 2 * b] = st.C
    return model.mass, model.damping + u @ c_if @ u.T, model.stiffness + u @ k_if @ u.T


class _DrivenLinearBearings:
    """The model's linear bearings plus a harmonic force F0 sin(2πft) on journal 1 along x."""

    def __init__(self, linear, frequency: float, amplitude: float) -> None:
        self.linear, self.omega, self.amplitude = linear, 2 * math.pi * frequency, amplitude

    def evaluate(self, q, qdot, t):
        f, k, c = self.linear.evaluate(q, qdot, t)
        f = np.array(f, dtype=float)
        f[0, 0] += self.amplitude * math.sin(self.omega * t)
        return f, k, c


@pytest.fixture(scope="module")
def linear_model():
    return GearShaftModel(SystemParameters(unbalance=0.0))


def test_forced_response_of_a_linear_bearing_run_equals_the_frequency_domain_receptance(
    linear_model,
):
    """A harmonic force on journal 1 of a linear-bearing run: the steady-state
    amplitude and phase of the journal's x and y motion, from the Newmark time integration,
    equal |H(f)|·F0 and arg H(f) of the receptance H = [K − ω²M + iωC]⁻¹ solved in
    the frequency domain — at the damped resonance of the pinion journals (233 Hz:
    the films' damping and cross-coupling move the undamped 261/281 Hz `cosim
    model` bearing modes there) and an octave either side. Catches a transposed or
    sign-flipped bearing stiffness (cross-coupled terms are of the direct ones'
    size), damping counted twice, a wrong mass, or a Newmark velocity/acceleration
    update error; the integrator's own period error is (ωh)²/12 < 1e-4 here."""
    model = linear_model
    m, c, k = _linearised_system(model)
    u = model.interface[:, 2]  # journal 1, x: the force and the direct response
    v = model.interface[:, 3]  # journal 1, y: the cross response (it sees Kyx, not Kxy)
    h = model.params.time_step
    amplitude = 200.0  # N: ~17 µm at the peak, the teeth stay in contact
    fs = np.linspace(150.0, 350.0, 201)
    receptance = np.array(
        [u @ np.linalg.solve(k - (2 * np.pi * f) ** 2 * m + 2j * np.pi * f * c, u) for f in fs]
    )
    peak = fs[int(np.argmax(np.abs(receptance)))]
    assert fs[0] < peak < fs[-1]  # a resonance inside the band, not its edge
    amplitudes = {}
    for frequency in (peak / 2, peak, 2 * peak):
        stepper = StructureStepper(model)
        driven = _DrivenLinearBearings(model.linear_bearings, frequency, amplitude)
        stepper.start(driven)
        period = 1.0 / frequency
        times, motion = [], []
        for _ in range(int(round(16 * period / h))):
            out = stepper.step(driven)
            times.append(out.time)
            motion.append(out.position[0])
        times, motion = np.array(times), np.array(motion)
        late = times >= times[-1] - 8 * period  # the transient (ζ ≈ 0.4) has died out
        w = 2 * math.pi * frequency
        basis = np.column_stack([np.sin(w * times[late]), np.cos(w * times[late])])
        basis = np.column_stack([basis, np.ones(late.sum())])
        response = np.linalg.solve(k - w**2 * m + 1j * w * c, u)
        for axis, direction in enumerate((u, v)):
            s, co, _ = np.linalg.lstsq(basis, motion[late, axis], rcond=None)[0]
            h_f = direction @ response
            where = (frequency, "xy"[axis])
            assert math.hypot(s, co) == pytest.approx(abs(h_f) * amplitude, rel=0.01), where
            assert math.atan2(co, s) == pytest.approx(np.angle(h_f), abs=0.01), where
            if axis == 0:
                amplitudes[frequency] = math.hypot(s, co)
    # the resonance: the response at the peak exceeds the response an octave either side
    assert amplitudes[peak] > max(amplitudes[peak / 2], amplitudes[2 * peak])


def test_damped_modes_are_the_eigenvalues_of_the_independently_assembled_system(linear_model):
    """GearShaftModel.damped_modes (on the modal basis) against the state-space
    eigenvalues of the M, C, K assembled in this file: catches the symmetric bearing
    stiffness used where the full one belongs, or C left out."""
    m, c, k = _linearised_system(linear_model)
    n = m.shape[0]
    state = np.block(
        [[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(m, k), -np.linalg.solve(m, c)]]
    )
    lam = np.linalg.eigvals(state)
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(lam.imag)][:12]
    freq, zeta = linear_model.damped_modes()
    np.testing.assert_allclose(freq[:12], lam.imag / (2 * np.pi), rtol=1e-6)
    np.testing.assert_allclose(zeta[:12], -lam.real / np.abs(lam), rtol=1e-5, atol=1e-8)
    # the films damp the journal modes far beyond the 3 % modal damping
    assert zeta[:12].max() > 0.3 and zeta[:12].min() == pytest.approx(0.03, rel=1e-3)


def test_a_field_major_linearisation_steps_as_the_same_bearing_inputs_given_apart():
    """The structure FMU's inputs viewed in field-major order step the structure to the
    bit as the same forces, tangents and evaluation point given as separate arrays (a
    field read from the wrong slice would move the journals); anything but 56
    contiguous floats is refused."""
    from cosim.physics.dynamics import BearingLinearisation, field_major_linearisation

    model = GearShaftModel(SystemParameters())
    rng = np.random.default_rng(8)
    f, k, c = (
        rng.normal(0, 500, (4, 2)),
        rng.normal(0, 1e7, (4, 2, 2)),
        rng.normal(0, 1e3, (4, 2, 2)),
    )
    q, v = rng.normal(0, 1e-5, (4, 2)), rng.normal(0, 1e-3, (4, 2))
    k += 1e8 * np.eye(2)  # (stiff enough to keep the journals near the centre)
    c += 1e4 * np.eye(2)
    values = np.concatenate([a.ravel() for a in (f, k, c, q, v)])
    outputs = []
    for lin in (
        BearingLinearisation(force=f, stiffness=k, damping=c, position=q, velocity=v),
        field_major_linearisation(values.copy(), 4),
    ):
        stepper = StructureStepper(model)
        stepper.start(model.linear_bearings)
        for _ in range(3):
            out = stepper.step(lin)
        outputs.append(np.concatenate([out.position.ravel(), out.velocity.ravel()]))
    assert np.array_equal(outputs[0], outputs[1])
    assert np.max(np.abs(outputs[0])) > 0  # (the step moved)
    with pytest.raises(ValueError, match="56 contiguous"):
        field_major_linearisation(values.astype(np.float32), 4)


def test_a_restep_from_a_restored_state_keeps_nothing_stale():
    """A master's Newton iterations: step, restore, step again with other bearing
    inputs. With the free response kept, each re-step gives bit for bit what a stepper
    that keeps nothing gives; a kept response of another instant or state would not
    (the unbalance turns between steps, the state moves)."""
    from cosim.physics.dynamics import BearingLinearisation

    model = GearShaftModel(SystemParameters(elements_per_shaft=8))
    rng = np.random.default_rng(11)

    def lin():  # a stiff linearisation near the centre, other on each try
        return BearingLinearisation(
            force=rng.normal(0, 50, (4, 2)),
            stiffness=1e8 * np.eye(2) + rng.normal(0, 1e6, (4, 2, 2)),
            damping=1e4 * np.eye(2) + rng.normal(0, 1e2, (4, 2, 2)),
            position=rng.normal(0, 1e-6, (4, 2)),
            velocity=rng.normal(0, 1e-4, (4, 2)),
        )

    inputs = [[lin() for _ in range(3)] for _ in range(4)]
    runs = []
    for keep in (True, False):
        stepper = StructureStepper(model)
        stepper.keep_free_response = keep
        stepper.start(model.linear_bearings)
        outputs = []
        for step_inputs in inputs:  # four instants, three tries each, the last kept
            start = stepper.get_state()
            for i, bearings in enumerate(step_inputs):
                if i:
                    stepper.set_state(start)
                out = stepper.step(bearings)
                outputs.append(np.concatenate([out.position.ravel(), out.velocity.ravel()]))
        runs.append(np.array(outputs))
    assert np.array_equal(runs[0].view(np.int64), runs[1].view(np.int64))
    assert np.ptp(runs[0][:, 0]) > 0  # (the tries and the steps differ)
