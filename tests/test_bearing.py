"""Short journal bearing: closed form vs quadrature, exact tangents, statics, symmetries."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from helpers import B1, OMEGA, rel, rot  # the paper's bearing 1 at 700 rad/s
from references import (
    HALF_FREQUENCY_WHIRL,
    LUND_STABILITY_THRESHOLD,
    THRESHOLD_TOLERANCE,
    WHIRL_RATIO_TOLERANCE,
    ocvirk_attitude_tangent,
    whirl_threshold,
)
from scipy.optimize import brentq

from cosim.errors import BearingContactError, InputError
from cosim.physics.bearing import (
    EPS_STATIC_MAX,
    JournalBearing,
    attitude_angle,
    film_force,
    film_force_quadrature,
    linear_coefficients_load_frame,
    ocvirk_load,
    pressure_field,
    static_equilibrium,
)


def state_grid():
    """(x, y, vx, vy, omega) over eccentricities up to 0.98, both senses, pure squeeze."""
    c = B1.clearance
    states = []
    for eps, ang, (vx, vy), om in itertools.product(
        (0.0, 0.05, 0.4, 0.8, 0.98),
        (0.3, 2.2, -1.9),
        ((0.0, 0.0), (0.02, -0.01), (-0.05, 0.03)),
        (OMEGA, -OMEGA, 0.0, 123.0),
    ):
        if (om == 0.0 or eps == 0.0) and vx == vy == 0.0:
            continue  # no film action at all (g = 0): checked separately
        if eps == 0.0 and ang != 0.3:
            continue
        states.append((eps * c * math.cos(ang), eps * c * math.sin(ang), vx, vy, om))
    return states


STATES = state_grid()


@pytest.mark.parametrize("state", STATES)
def test_closed_form_matches_quadrature_force_tangents_and_peak(state):
    cf = film_force(B1, *state)
    qd = film_force_quadrature(B1, *state)
    assert rel(cf.force, qd.force) < 1e-8
    assert rel(cf.K, qd.K) < 1e-8
    assert rel(cf.C, qd.C) < 1e-8
    assert cf.p_max == pytest.approx(qd.p_max, rel=1e-8)
    assert cf.eps == pytest.approx(qd.eps, rel=1e-14)
    assert cf.h_min == pytest.approx(B1.clearance * (1.0 - cf.eps), rel=1e-12)


@pytest.mark.parametrize("state", STATES[::7])
def test_tangents_equal_central_finite_differences_of_the_force(state):
    cf = film_force(B1, *state)
    hq = 1e-6 * B1.clearance
    hv = 1e-6 * max(abs(state[4]) * B1.clearance, 0.01)
    k_fd = np.empty((2, 2))
    c_fd = np.empty((2, 2))
    for j in range(2):
        for idx, h, out in ((j, hq, k_fd), (j + 2, hv, c_fd)):
            sp = list(state)
            sm = list(state)
            sp[idx] += h
            sm[idx] -= h
            fp = film_force(B1, *sp).force
            fm = film_force(B1, *sm).force
            out[:, j] = -(fp - fm) / (2.0 * h)
    assert rel(cf.K, k_fd) < 1e-6
    assert rel(cf.C, c_fd) < 1e-6


def test_peak_pressure_matches_dense_pressure_field():
    x, y, vx, vy = 0.5e-4, -1.1e-4, 0.01, -0.02
    psi = np.linspace(0.0, 2.0 * math.pi, 200001)
    field = pressure_field(B1, x, y, vx, vy, OMEGA, psi, np.array([0.0, 0.003]))
    cf = film_force(B1, x, y, vx, vy, OMEGA)
    assert cf.p_max == pytest.approx(field[0].max(), rel=1e-7)
    assert cf.p_max >= field.max()


def test_force_integrates_the_pressure_field():
    x, y, vx, vy = 0.3e-4, -0.9e-4, -0.01, 0.015
    psi = np.linspace(0.0, 2.0 * math.pi, 4001)[:-1]
    z = np.polynomial.legendre.leggauss(4)
    zz = 0.5 * B1.length * z[0]
    p = pressure_field(B1, x, y, vx, vy, OMEGA, psi, zz)
    pz = (p * (0.5 * B1.length * z[1])[:, None]).sum(axis=0)  # exact in z (quadratic)
    dpsi = psi[1] - psi[0]
    f = -B1.radius * dpsi * np.array([(pz * np.cos(psi)).sum(), (pz * np.sin(psi)).sum()])
    assert rel(film_force(B1, x, y, vx, vy, OMEGA).force, f) < 1e-4  # kinked integrand


def test_zero_state_gives_zero_force_and_finite_tangents():
    for om in (OMEGA, -OMEGA, 0.0):
        s = film_force(B1, 0.0, 0.0, 0.0, 0.0, om)
        assert s.fx == 0.0 and s.fy == 0.0 and s.p_max == 0.0 and s.eps == 0.0
        assert np.all(np.isfinite(s.K)) and np.all(np.isfinite(s.C))
        k = B1.force_scale
        # mean of the two half-turns: C = k*pi*I, K = k*omega*pi/2*[[0,1],[-1,0]]
        np.testing.assert_allclose(s.C, k * math.pi * np.eye(2), rtol=1e-14)
        kref = 0.5 * k * om * math.pi * np.array([[0.0, 1.0], [-1.0, 0.0]])
        np.testing.assert_allclose(s.K, kref, rtol=1e-14, atol=1e-12 * k * OMEGA)


def test_centred_tangents_are_the_small_eccentricity_limit_of_the_static_ones():
    centre = film_force(B1, 0.0, 0.0, 0.0, 0.0, OMEGA)
    for direction in (0.0, 1.0, -2.5):
        load = 1e-6 * np.array([math.cos(direction), math.sin(direction)])
        st = static_equilibrium(B1, load, OMEGA)
        assert rel(st.K, centre.K) < 1e-5
        assert rel(st.C, centre.C) < 1e-5


def test_pure_squeeze_film_opposes_the_approach_velocity():
    # journal at rest in the centre, moving towards +x: the film pushes back (-x)
    s = film_force(B1, 0.0, 0.0, 0.1, 0.0, 0.0)
    assert s.fx < 0.0 and abs(s.fy) < 1e-12 * abs(s.fx)
    # g = -2 v cos(psi), active on |psi| < pi/2: Fx = -(mu R L^3 / 2C^3) 2v pi/2 = -k pi v
    np.testing.assert_allclose(s.fx, -B1.force_scale * math.pi * 0.1, rtol=1e-13)


def test_array_inputs_broadcast_over_the_scalar_kernel():
    xs = np.linspace(-1e-4, 1e-4, 5)
    out = film_force(B1, xs[:, None], -0.5e-4, np.array([0.0, 0.01, -0.02]), 0.0, OMEGA)
    assert out.fx.shape == (5, 3)
    assert out.K.shape == (5, 3, 2, 2)
    assert out.force.shape == (5, 3, 2)
    one = film_force(B1, float(xs[2]), -0.5e-4, 0.01, 0.0, OMEGA)
    assert out.fx[2, 1] == one.fx
    np.testing.assert_array_equal(out.C[2, 1], one.C)
    q = film_force_quadrature(B1, xs, -0.5e-4, 0.0, 0.0, OMEGA)
    assert q.fy.shape == (5,)


def test_scalar_result_is_made_of_python_floats():
    s = film_force(B1, 1e-5, -1.2e-5, 0.0, 0.0, OMEGA)
    assert all(type(v) is float for v in s)


# --------------------------------------------------------------------------
# statics
# --------------------------------------------------------------------------


def test_paper_bearing_1_runs_at_eps_about_0_92():
    st = static_equilibrium(B1, (0.0, -2047.0), OMEGA)
    assert st.eps == pytest.approx(0.92, abs=0.01)
    assert st.y0 < 0.0 and st.x0 > 0.0  # below the centre, displaced in the sense of rotation


@pytest.mark.parametrize("eps", [0.01, 0.1, 0.3, 0.5, 0.7, 0.9, 0.95, 0.99])
def test_film_force_recovers_ocvirk_load_and_attitude_angle(eps):
    # journal displaced along -y' in a frame rotated arbitrarily, omega > 0 and < 0
    for om in (OMEGA, -OMEGA):
        for frame in (0.0, 0.7, -2.0):
            e = eps * B1.clearance
            pos = rot(frame) @ np.array([0.0, -e])
            s = film_force(B1, pos[0], pos[1], 0.0, 0.0, om)
            w = ocvirk_load(B1, eps, om)
            assert np.linalg.norm(s.force) == pytest.approx(w, rel=1e-10)
            # angle from the load line (= -F) to the journal centre
            load_dir = -s.force / np.linalg.norm(s.force)
            cross = load_dir[0] * pos[1] - load_dir[1] * pos[0]
            dot = load_dir @ pos
            phi = math.atan2(cross, dot)
            assert math.tan(abs(phi)) == pytest.approx(ocvirk_attitude_tangent(eps), rel=1e-10)
            assert math.copysign(1.0, phi) == math.copysign(1.0, om)  # sense of rotation


@pytest.mark.parametrize(
    "load", [(0.0, -2047.0), (1500.0, 0.0), (-300.0, 800.0), (0.0, 55.0), (-1e3, -1e3)]
)
@pytest.mark.parametrize("omega", [OMEGA, -OMEGA, 150.0])
def test_equilibrium_film_force_balances_the_applied_load(load, omega):
    st = static_equilibrium(B1, load, omega)
    f = film_force(B1, st.x0, st.y0, 0.0, 0.0, omega)
    assert rel(f.force, -np.asarray(load)) < 1e-9
    # the journal sits off the load line by the textbook attitude angle, in the sense of rotation
    eps = math.hypot(st.x0, st.y0) / B1.clearance
    phi = math.atan2(st.y0, st.x0) - math.atan2(load[1], load[0])
    phi = (phi + math.pi) % (2 * math.pi) - math.pi
    assert abs(phi) == pytest.approx(
        math.atan(math.pi * math.sqrt(1 - eps**2) / (4 * eps)), rel=1e-9
    )
    assert math.copysign(1.0, phi) == math.copysign(1.0, omega)


@pytest.mark.parametrize("eps", [0.05, 0.2, 0.5, 0.8, 0.92, 0.98])
def test_linear_coefficients_equal_textbook_closed_forms_in_load_frame(eps):
    w = ocvirk_load(B1, eps, OMEGA)
    st = static_equilibrium(B1, (0.0, -w), OMEGA)
    assert st.eps == pytest.approx(eps, rel=1e-12)
    a, b = linear_coefficients_load_frame(eps)
    np.testing.assert_allclose(st.K * B1.clearance / w, a, rtol=1e-9)
    np.testing.assert_allclose(st.C * B1.clearance * OMEGA / w, b, rtol=1e-9)


@pytest.mark.parametrize("angle", [0.4, 1.9, -2.8])
def test_rotating_load_and_frame_together_rotates_the_coefficients(angle):
    base = static_equilibrium(B1, (0.0, -1200.0), OMEGA)
    r = rot(angle)
    turned = static_equilibrium(B1, r @ np.array([0.0, -1200.0]), OMEGA)
    np.testing.assert_allclose(turned.eps, base.eps, rtol=1e-14)
    np.testing.assert_allclose([turned.x0, turned.y0], r @ [base.x0, base.y0], rtol=1e-12)
    np.testing.assert_allclose(turned.K, r @ base.K @ r.T, rtol=1e-9, atol=1e-9 * 3e8)
    np.testing.assert_allclose(turned.C, r @ base.C @ r.T, rtol=1e-9, atol=1e-9 * 3e5)


def test_dynamic_state_rotation_covariance():
    x, y, vx, vy = 0.6e-4, -0.8e-4, 0.02, 0.03
    s = film_force(B1, x, y, vx, vy, -OMEGA)
    r = rot(1.234)
    q = r @ [x, y]
    v = r @ [vx, vy]
    t = film_force(B1, q[0], q[1], v[0], v[1], -OMEGA)
    assert rel(t.force, r @ s.force) < 1e-12
    assert rel(t.K, r @ s.K @ r.T) < 1e-12
    assert rel(t.C, r @ s.C @ r.T) < 1e-12
    assert t.p_max == pytest.approx(s.p_max, rel=1e-12)


def test_reversing_speed_mirrors_the_static_solution():
    # mirror about the load line (y axis): x -> -x
    m = np.diag([-1.0, 1.0])
    fwd = static_equilibrium(B1, (0.0, -1500.0), OMEGA)
    rev = static_equilibrium(B1, (0.0, -1500.0), -OMEGA)
    assert rev.eps == fwd.eps
    assert rev.attitude_angle == pytest.approx(-fwd.attitude_angle, rel=1e-15)
    assert rev.x0 == pytest.approx(-fwd.x0, rel=1e-13)
    assert rev.y0 == pytest.approx(fwd.y0, rel=1e-13)
    np.testing.assert_allclose(rev.K, m @ fwd.K @ m, rtol=1e-10, atol=1e-3)
    np.testing.assert_allclose(rev.C, m @ fwd.C @ m, rtol=1e-10, atol=1e-6)


def test_reversing_speed_mirrors_a_dynamic_state():
    m = np.diag([-1.0, 1.0])
    s = film_force(B1, 0.4e-4, -0.9e-4, 0.01, 0.02, OMEGA)
    t = film_force(B1, -0.4e-4, -0.9e-4, -0.01, 0.02, -OMEGA)
    assert rel(t.force, m @ s.force) < 1e-13
    assert rel(t.K, m @ s.K @ m) < 1e-12
    assert rel(t.C, m @ s.C @ m) < 1e-12


def test_zero_load_sits_in_the_centre():
    st = static_equilibrium(B1, (0.0, 0.0), OMEGA)
    assert st.eps == 0.0 and st.x0 == 0.0 and st.y0 == 0.0
    assert st.attitude_angle == pytest.approx(math.pi / 2)


def test_load_capacity_grows_with_eccentricity():
    eps = np.linspace(0.0, 0.99, 200)
    w = [ocvirk_load(B1, e, OMEGA) for e in eps]
    assert np.all(np.diff(w) > 0)


# --------------------------------------------------------------------------
# contact and invalid inputs
# --------------------------------------------------------------------------


@pytest.mark.parametrize("eps", [1.0, 1.0 + 1e-12, 1.5])
def test_journal_at_the_wall_raises_contact_error(eps):
    with pytest.raises(BearingContactError, match="eps"):
        film_force(B1, 0.0, -eps * B1.clearance, 0.0, 0.0, OMEGA)
    with pytest.raises(BearingContactError):
        film_force_quadrature(B1, 0.0, -eps * B1.clearance, 0.0, 0.0, OMEGA)


def test_eccentricity_close_to_one_stays_finite():
    s = film_force(B1, 0.0, -(1.0 - 1e-12) * B1.clearance, 0.01, 0.0, OMEGA)
    assert all(math.isfinite(v) for v in s)


def test_too_large_load_raises_contact_error():
    w_lim = ocvirk_load(B1, EPS_STATIC_MAX, OMEGA)
    st = static_equilibrium(B1, (0.0, -0.999 * w_lim), OMEGA)
    assert st.eps < EPS_STATIC_MAX
    with pytest.raises(BearingContactError, match="cannot carry"):
        static_equilibrium(B1, (0.0, -1.001 * w_lim), OMEGA)


def test_zero_speed_with_load_is_an_input_error():
    with pytest.raises(InputError, match="speed"):
        static_equilibrium(B1, (0.0, -100.0), 0.0)


@pytest.mark.parametrize("field", ["diameter", "length", "clearance", "viscosity"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf"), "abc"])
def test_invalid_bearing_parameters_raise_input_error_naming_them(field, value):
    kwargs = {"diameter": 0.07, "length": 0.014, "clearance": 150e-6, "viscosity": 0.02}
    kwargs[field] = value
    with pytest.raises(InputError, match=field):
        JournalBearing(**kwargs)


def test_non_finite_state_raises_input_error():
    with pytest.raises(InputError):
        film_force(B1, float("nan"), 0.0, 0.0, 0.0, OMEGA)
    with pytest.raises(InputError):
        film_force(B1, 1e-5, 0.0, float("inf"), 0.0, OMEGA)
    with pytest.raises(InputError):
        film_force(B1, 1e-5, 0.0, 0.0, 0.0, float("nan"))
    with pytest.raises(InputError):
        static_equilibrium(B1, (float("nan"), 1.0), OMEGA)


def test_out_of_range_eccentricity_in_helpers_raises_input_error():
    for fn in (lambda: ocvirk_load(B1, 1.0, OMEGA), lambda: attitude_angle(-0.1)):
        with pytest.raises(InputError):
            fn()
    with pytest.raises(InputError):
        linear_coefficients_load_frame(0.0)


@pytest.mark.parametrize("eps", [0.9, 0.95, 0.98])
def test_peak_pressure_when_the_film_is_active_on_the_thick_side_only(eps):
    # journal near the wall moving away from it (pure squeeze): the active arc is
    # the thick half, the pressure has two maxima near the arc ends
    x, vx, vy = eps * B1.clearance, -0.05, 0.003
    psi = np.linspace(0.0, 2.0 * math.pi, 400001)
    p0 = pressure_field(B1, x, 0.0, vx, vy, 0.0, psi, np.array([0.0]))[0]
    peaks = np.nonzero((p0[1:-1] > p0[:-2]) & (p0[1:-1] >= p0[2:]))[0]
    assert len(peaks) == 2
    s = film_force(B1, x, 0.0, vx, vy, 0.0)
    assert s.p_max == pytest.approx(p0.max(), rel=1e-8)
    assert s.p_max == pytest.approx(film_force_quadrature(B1, x, 0.0, vx, vy, 0.0).p_max, rel=1e-9)


def test_skipping_the_peak_pressure_leaves_force_and_tangents_unchanged():
    from cosim.physics.bearing import JournalBearing, film_force

    bearing = JournalBearing(0.070, 0.014, 150e-6, 0.02)
    full = film_force(bearing, 3e-5, -1.2e-4, 2e-3, -1e-3, 700.0)
    fast = film_force(bearing, 3e-5, -1.2e-4, 2e-3, -1e-3, 700.0, peak_pressure=False)
    assert fast[:12] == full[:12]
    assert math.isnan(fast.p_max) and full.p_max > 0


@pytest.mark.parametrize("eps", [0.2, 0.5, 0.8, 0.95])
def test_static_peak_pressure_and_film_thickness_equal_the_closed_forms(eps):
    """Static short bearing: the mid-plane pressure (3μωL²ε/4C²)·sin φ/(1 − ε cos φ)³
    peaks where 2ε cos²φ + cos φ − 3ε = 0, i.e. cos φ_m = (√(1 + 24ε²) − 1)/(4ε)
    (Hamrock, Fundamentals of Fluid Film Lubrication, short-bearing theory), and
    h_min = C(1 − ε). Independent of the code's 1-D peak search and of its
    quadrature; catches a peak taken off the mid-plane (z ≠ 0), a missing 3 or L²/4,
    or a pressure evaluated on the divergent side."""
    load = ocvirk_load(B1, eps, OMEGA)
    s = static_equilibrium(B1, (0.0, -load), OMEGA)
    film = film_force(B1, s.x0, s.y0, 0.0, 0.0, OMEGA)
    cos_m = (math.sqrt(1.0 + 24.0 * eps * eps) - 1.0) / (4.0 * eps)
    sin_m = math.sqrt(1.0 - cos_m * cos_m)
    length, c, mu = B1.length, B1.clearance, B1.viscosity
    p_max = 3.0 * mu * OMEGA * length**2 * eps / (4.0 * c * c) * sin_m / (1.0 - eps * cos_m) ** 3
    assert film.p_max == pytest.approx(p_max, rel=1e-9)
    assert film.h_min == pytest.approx(c * (1.0 - eps), rel=1e-12)


def test_exact_tangents_give_the_textbook_half_frequency_whirl_and_the_0756_threshold():
    """A rigid rotor on short (π-film) bearings whirls at half the shaft speed at light
    load and is stable at any speed above ε0 ≈ 0.756 (Lund; Childs, Turbomachinery
    Rotordynamics §3; Friswell et al. §5.5). Evaluated with the code's own exact
    tangents at its static equilibrium (not the textbook coefficient formulas):
    catches a damping matrix off by a factor, a cross-coupled stiffness of the
    wrong sign (the rotor would be stable at every ε) or tangents taken at the
    wrong point."""

    def omega2_ratio(eps: float) -> float:
        load = ocvirk_load(B1, eps, OMEGA)
        s = static_equilibrium(B1, (0.0, -load), OMEGA)
        omega2, _ = whirl_threshold(np.asarray(s.K), np.asarray(s.C))
        return omega2 / OMEGA**2  # (whirl frequency / shaft speed)²

    ratio = math.sqrt(omega2_ratio(0.02))
    assert ratio == pytest.approx(HALF_FREQUENCY_WHIRL, abs=WHIRL_RATIO_TOLERANCE)
    threshold = brentq(omega2_ratio, 0.6, 0.9, xtol=1e-6)
    assert threshold == pytest.approx(LUND_STABILITY_THRESHOLD, abs=THRESHOLD_TOLERANCE)
    assert omega2_ratio(0.8) < 0 < omega2_ratio(0.7)


def test_film_values_function_is_film_force_with_the_geometry_bound():
    """The FMU's bound evaluation equals film_force field for field (a radius taken for
    the diameter would double the force), and follows its bearing's errors."""
    from cosim.errors import BearingContactError
    from cosim.physics.bearing import film_values_function

    bearing = JournalBearing(diameter=0.07, length=0.014, clearance=150e-6, viscosity=0.02)
    values = film_values_function(bearing)
    rng = np.random.default_rng(3)
    for _ in range(20):
        eps, angle = rng.uniform(0.05, 0.9), rng.uniform(0, 2 * np.pi)
        x, y = 150e-6 * eps * np.cos(angle), 150e-6 * eps * np.sin(angle)
        vx, vy = rng.normal(0, 0.02, 2)
        film = film_force(bearing, x, y, vx, vy, 700.0)
        got = values(x, y, vx, vy, 700.0)
        fields = ("fx", "fy", "kxx", "kxy", "kyx", "kyy", "cxx", "cxy", "cyx", "cyy", "eps")
        assert got[:11] == pytest.approx([getattr(film, f) for f in fields], rel=1e-14)
    with pytest.raises(BearingContactError):
        values(150e-6, 1e-7, 0.0, 0.0, 700.0)
