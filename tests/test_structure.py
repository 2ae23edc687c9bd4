"""The assembled system: statics, operating geometry, modal damping, forcing."""

import math

import numpy as np
import pytest
from helpers import operating_geometry_by_hand, textbook_contact_ratio, torsional_mode_by_hand

from cosim.physics.bearing import film_force, static_equilibrium
from cosim.physics.newmark import CondensedNewmark
from cosim.physics.shaft import dof
from cosim.physics.structure import GearShaftModel, SystemParameters, interface_tolerance


@pytest.fixture(scope="module")
def model():
    return GearShaftModel(SystemParameters())


def test_static_bearing_reactions_balance_the_mesh_force(model):
    """Film forces at the static journal positions sum, per shaft, to C / r_b1
    along the line of action."""
    p, st = model.params, model.static
    mesh_force = p.torque / st.pair.base_radius_pinion
    aw, chi = st.pair.operating_pressure_angle, st.centre_line_angle
    n = np.array([math.sin(aw + 0.0) * math.cos(chi) - math.cos(aw) * math.sin(chi),
                  math.sin(aw) * math.sin(chi) + math.cos(aw) * math.cos(chi)])  # fmt: skip
    y = model.interface.T @ st.x
    films = []
    for b in range(4):
        q = y[2 + 2 * b : 4 + 2 * b]
        s = film_force(p.bearings[b], q[0], q[1], 0.0, 0.0, p.bearing_speed(b))
        films.append(np.array([s.fx, s.fy]))
    pinion_side = films[0] + films[1]
    gear_side = films[2] + films[3]
    # The pinion is pushed along -n by the gear: its bearings push back along +n.
    assert np.allclose(pinion_side, mesh_force * n, rtol=0, atol=1e-6 * mesh_force)
    assert np.allclose(gear_side, -mesh_force * n, rtol=0, atol=1e-6 * mesh_force)


def test_static_eccentricities_equal_the_bearing_calculator(model):
    """Wheels at mid-span: each journal carries half the mesh force; ε from static_equilibrium."""
    p, st = model.params, model.static
    half = 0.5 * p.torque / st.pair.base_radius_pinion
    y = model.interface.T @ st.x
    for b in range(4):
        ref = static_equilibrium(p.bearings[b], st.loads[b], p.bearing_speed(b))
        assert np.hypot(*st.loads[b]) == pytest.approx(half, rel=1e-12)
        eps = np.hypot(*y[2 + 2 * b : 4 + 2 * b]) / p.bearings[b].clearance
        assert eps == pytest.approx(ref.eps, rel=1e-8)
    # DESIGN §5: with 0.02 Pa·s the paper's bearings run near ε = 0.92.
    assert 0.90 < st.bearing_static[0].eps < 0.94
    assert 0.90 < st.bearing_static[2].eps < 0.94


def test_static_mesh_force_equals_input_torque_over_base_radius(model):
    """Quasi-static: the mesh force is C/r_b1 at every instant, and the transmission
    error is that force over the lines in contact, each of stiffness
    k_line = c_γα·b/ε_α (ε_α: the textbook contact ratio at the operating centre
    distance): F/k_line in single contact, F/(2 k_line) in double contact, double
    contact over a fraction ε_α − 1 of the mesh period. Catches double contact
    counted as 1.5 lines, a stiffness per line off by ε_α, or contact lines active
    over the wrong part of the path."""
    p, pair = model.params, model.static.pair
    n = p.steps_per_mesh_period
    forces, te = model.quasi_static(np.arange(n) * p.time_step)
    expected = p.torque / pair.base_radius_pinion
    assert np.allclose(forces, expected, rtol=1e-9)
    g = p.gear
    eps_alpha = textbook_contact_ratio(g.teeth_pinion, g.teeth_gear, g.module,
                                       g.pressure_angle, g.profile_shift_pinion,
                                       g.profile_shift_gear, g.addendum_coefficient,
                                       pair.centre_distance)  # fmt: skip
    k_line = pair.mean_mesh_stiffness / eps_alpha
    assert te.min() == pytest.approx(expected / (2 * k_line), rel=1e-9)
    assert te.max() == pytest.approx(2 * te.min(), rel=1e-9)
    double = np.isclose(te, te.min(), rtol=1e-9)
    assert np.all(double | np.isclose(te, te.max(), rtol=1e-9))  # no third level
    assert double.mean() == pytest.approx(eps_alpha - 1, abs=1.0 / n)  # sampled every T/n


def test_operating_centre_distance_follows_the_static_shaft_positions(model):
    st = model.static
    p, g = model.layout.pinion_wheel_node, model.layout.gear_wheel_node
    o1 = st.x[[dof(p, 0), dof(p, 1)]]
    o2 = np.array([model.params.gear.centre_distance, 0.0]) + st.x[[dof(g, 0), dof(g, 1)]]
    assert st.pair.centre_distance == pytest.approx(np.hypot(*(o2 - o1)), abs=1e-11)


def test_operating_centre_distance_equals_the_hand_calculation_of_journals_and_beams(model):
    """The FE statics against :func:`operating_geometry_by_hand` (journals from the
    bearing calculator, Timoshenko beam deflection, its own fixed point on α_w).
    Catches journal displacements of the wrong sign, a missing shaft deflection
    (≈ 1 µm along the centre line here) or a centre distance taken before the
    shafts moved."""
    p, st = model.params, model.static
    a, chi = operating_geometry_by_hand(p)
    assert st.pair.centre_distance == pytest.approx(a, abs=1e-10)
    assert st.centre_line_angle == pytest.approx(chi, abs=1e-9)
    # The journals sit ~0.14 mm low (pinion) and ~0.08 mm high (gear): a grows by ~66 µm.
    assert st.pair.centre_distance - p.gear.centre_distance > 50e-6


def test_modal_damping_gives_three_percent_on_every_mode_of_the_state_space_system():
    """The damped system's own eigenvalues (state-space form, not the mode shapes the
    damping was built from) must each have ζ = −Re λ / |λ| = 0.03 and |λ| = the
    undamped natural frequency. Catches a damping matrix that is not diagonal in the
    modes (ζ spread), ζ applied to ω² or to f in Hz, or a missing factor 2."""
    small = GearShaftModel(SystemParameters(elements_per_shaft=8))
    M, C, K = small.mass, small.damping, small.linearised_stiffness()
    n = M.shape[0]
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lam = np.linalg.eigvals(a)
    lam = lam[lam.imag > 0]
    assert lam.size == n  # every mode underdamped
    np.testing.assert_allclose(-lam.real / np.abs(lam), 0.03, rtol=1e-5)
    np.testing.assert_allclose(
        np.sort(np.abs(lam)) / (2 * np.pi), small.natural_frequencies, rtol=1e-6
    )


def test_output_coupling_mode_is_the_lowest_and_torsional(model):
    """The soft load coupling (1e4 N·m/rad) against the whole train's inertia from
    the geometry (:func:`torsional_mode_by_hand`; what it leaves out is ~1e-5, the
    bound 1e-3 leaves room for the FE mesh). Catches a wheel's polar inertia of the
    wrong shape (a full disk: 1 % in f), the shafts' or the pinion's inertia left out
    (1.4 %, 1.8 %) or reflected by z2/z1 instead of its square."""
    assert model.natural_frequencies[0] == pytest.approx(
        torsional_mode_by_hand(model.params), rel=1e-3
    )
    assert model.mode_type(0) == "torsion"


def test_unbalance_forcing_is_shaft_plus_wheel_mass_times_e_omega_squared(model):
    p = model.params
    shaft_mass = 7800 * math.pi / 4 * (0.070**2 - 0.030**2) * 0.160
    expected = (shaft_mass + 2.0) * 0.5e-3 * 700.0**2
    terms = model.unbalance_forcing()
    vec, fn = terms[0]
    assert np.max(np.abs(vec)) == pytest.approx(expected, rel=1e-12)
    # The gear shaft turns the other way: its unbalance force rotates clockwise.
    _, gsin = terms[3]
    t = 1e-3
    assert gsin(t) == pytest.approx(math.sin(p.gear_speed * t))
    assert p.gear_speed < 0


def test_modal_coordinates_reproduce_the_physical_newmark_integration():
    """The diagonal modal form is an exact change of coordinates."""
    params = SystemParameters(elements_per_shaft=4)
    m = GearShaftModel(params)
    force = m.interface_forces(m.mesh, m.static.mesh_offset, m.nonlinear_bearings)
    tol = interface_tolerance(params) * 1e-2
    forcing = [(m.static_forcing(m.static.pair), lambda t: 1.0), *m.unbalance_forcing()]
    phys = CondensedNewmark(
        m.mass, m.damping, m.stiffness, m.interface, params.time_step, forcing, tol
    )
    modal = m.modal_form()
    red = CondensedNewmark(
        np.ones_like(modal.stiffness), modal.damping, modal.stiffness, modal.interface,
        params.time_step, [(modal.shapes.T @ v, fn) for v, fn in forcing], tol,
    )  # fmt: skip
    mforce = m.interface_forces(
        m.mesh, m.static.mesh_offset, m.nonlinear_bearings, modal.interface_stiffness
    )
    x0 = m.static.x
    s1 = phys.initial_state(0.0, x0, 0 * x0, force, phys.external_force(0.0))
    eta = modal.to_modal(m.mass, x0)
    s2 = red.initial_state(0.0, eta, 0 * eta, mforce, red.external_force(0.0))
    for _ in range(64):
        s1, r1 = phys.step(s1, force)
        s2, r2 = red.step(s2, mforce)
    assert np.allclose(r1.y[2:], r2.y[2:], rtol=0, atol=1e-8 * 110e-6)
    assert np.allclose(modal.shapes @ s2.x, s1.x, rtol=0, atol=1e-9 * np.max(np.abs(s1.x)))
    assert np.max(np.abs(r1.y[2:] - (m.interface.T @ x0)[2:])) > 1e-7  # it moved


def test_gravity_adds_the_shaft_and_wheel_weights_to_the_bearing_reactions():
    """gravity=True: the film forces at the static journal positions balance the mesh
    force and the weights of shafts and wheels, (shaft + wheel mass)·g per shaft
    (lever rule, wheels mid-span: each bearing takes half). Catches weights applied
    upwards, to one shaft only, or left out of the static state."""
    params = SystemParameters(gravity=True, elements_per_shaft=8)
    grav = GearShaftModel(params)
    p, st = grav.params, grav.static
    aw, chi = st.pair.operating_pressure_angle, st.centre_line_angle
    n = np.array([math.sin(aw - chi), math.cos(aw - chi)])
    mesh_force = p.torque / st.pair.base_radius_pinion
    y = grav.interface.T @ st.x
    films = [
        np.array(film_force(p.bearings[b], *y[2 + 2 * b : 4 + 2 * b], 0.0, 0.0,
                            p.bearing_speed(b)).force)
        for b in range(4)
    ]  # fmt: skip
    g = 9.81
    for shaft, wheel, pair, sense in (
        (p.pinion_shaft, p.pinion_mass, (0, 1), -1.0),
        (p.gear_shaft, p.gear_mass, (2, 3), 1.0),
    ):
        weight = (shaft.mass + wheel) * g
        total = films[pair[0]] + films[pair[1]]
        # films on the journals = −(mesh force on the wheel + weight)
        expected = -(sense * mesh_force * n + np.array([0.0, -weight]))
        np.testing.assert_allclose(total, expected, atol=1e-6 * mesh_force)
        np.testing.assert_allclose(films[pair[0]], films[pair[1]], rtol=1e-9)
    # and a short run on them goes (gravity was never run before)
    from cosim.physics.dynamics import StructureStepper

    stepper = StructureStepper(grav)
    stepper.start(grav.nonlinear_bearings)
    for _ in range(64):
        out = stepper.step(grav.nonlinear_bearings)
    assert np.all(np.isfinite(out.position))


def test_linearised_stiffness_equals_finite_differences_of_the_interface_forces(model):
    """K_lin = K + U L Uᵀ: L's bearing blocks are the symmetric part of −∂F/∂q of the
    film forces at the static positions, and its mesh block the mesh-period mean of
    −∂F_mesh/∂(q0, q1), both by central differences of the interface force callback
    here. Catches L with the wrong sign (K_lin would be softer than the shafts), the
    skew part left in, or the mesh block taken at one instant."""
    force = model.interface_forces(model.mesh, model.static.mesh_offset, model.nonlinear_bearings)
    y0 = model.interface.T @ model.static.x
    lin = model.linear_interface_stiffness()
    p = model.params
    times = np.arange(p.steps_per_mesh_period) * p.time_step
    jac = np.zeros((10, 10))
    steps = np.array([1e-9, 1e-9] + [1e-8] * 8)
    for t in times:
        for j in range(10):
            dy = np.zeros(10)
            dy[j] = steps[j]
            f_plus, _, _ = force(y0 + dy, np.zeros(10), t)
            f_minus, _, _ = force(y0 - dy, np.zeros(10), t)
            jac[:, j] -= (f_plus - f_minus) / (2 * steps[j]) / len(times)
    mesh = jac[:2, :2]
    np.testing.assert_allclose(lin[:2, :2], mesh, rtol=1e-5, atol=1e-6 * abs(mesh[0, 0]))
    for b in range(4):
        block = jac[2 + 2 * b : 4 + 2 * b, 2 + 2 * b : 4 + 2 * b]
        sym = 0.5 * (block + block.T)
        np.testing.assert_allclose(lin[2 + 2 * b : 4 + 2 * b, 2 + 2 * b : 4 + 2 * b], sym,
                                   rtol=1e-5, atol=1e-6 * np.abs(sym).max())  # fmt: skip
    k_lin = model.linearised_stiffness()
    u = model.interface
    np.testing.assert_allclose(k_lin - model.stiffness, u @ lin @ u.T, atol=1e-6 * lin.max())


def test_axial_modes_equal_each_shaft_on_its_axial_stop(model):
    """Spur gears and plain bearings carry no axial load: each shaft moves axially on
    its stop (1e8 N/m at bearings 1 and 3) alone, a rigid mass (shaft + wheel) on
    that spring in series with the shaft's axial stiffness from the stop to the
    wheel, EA/(L/2). Independent of the FE assembly; catches a stop on the wrong DOF,
    a wheel mass missing from the axial inertia, or axial motion coupled through the
    mesh."""
    p = model.params
    found = [f for k, f in enumerate(model.natural_frequencies) if model.mode_type(k) == "axial"]
    expected = []
    for shaft, wheel in ((p.pinion_shaft, p.pinion_mass), (p.gear_shaft, p.gear_mass)):
        sec = shaft.section()
        k_shaft = sec.youngs_modulus * sec.area / (0.5 * shaft.length)
        k = 1.0 / (1.0 / p.axial_stiffness + 1.0 / k_shaft)
        expected.append(math.sqrt(k / (shaft.mass + wheel)) / (2 * math.pi))
    np.testing.assert_allclose(sorted(found)[:2], sorted(expected), rtol=5e-3)
