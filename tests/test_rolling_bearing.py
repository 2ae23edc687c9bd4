"""cosim.physics.rolling_bearing against closed forms (Hertz, Palmgren, Stribeck,
Harris's load-distribution integral, cage kinematics) and finite differences."""

import math
from dataclasses import replace

import numpy as np
import pytest

from cosim.errors import InputError
from cosim.physics.rolling_bearing import (
    EXPONENTS,
    J_R_ZERO_CLEARANCE,
    RollingBearing,
    contact_stiffness,
    hertz_point_stiffness,
    load_distribution_integral,
    rolling_force,
    static_equilibrium,
)

BALL = RollingBearing(kind="ball", elements=10, element_diameter=15.875e-3, pitch_diameter=97.5e-3)
ROLLER = RollingBearing(
    kind="roller", elements=14, element_diameter=14e-3, pitch_diameter=97.5e-3, roller_length=14e-3
)


def _gamma_integral(n: float) -> float:
    """J_r(0.5) = 1/(2π) ∫_{−π/2}^{π/2} cos^(n+1) ψ dψ = √π Γ(n/2 + 1) / (2π Γ(n/2 + 3/2))."""
    return math.sqrt(math.pi) * math.gamma(n / 2 + 1) / math.gamma(n / 2 + 1.5) / (2 * math.pi)


def test_sphere_on_flat_stiffness_is_hertz_closed_form():
    # k = 1: Q = (4/3) E* sqrt(R) δ^1.5, E* = E'/2, a sphere of radius R on a flat
    e_prime, r = 2.3e11, 0.01
    # a sphere on a flat: the effective radii in both principal planes equal R
    k = hertz_point_stiffness(r, r, e_prime)
    assert k == pytest.approx(4.0 / 3.0 * (e_prime / 2) * math.sqrt(r), rel=1e-12)


@pytest.mark.parametrize("ratio", [3.0, 12.0, 40.0])
def test_point_contact_agrees_with_hamrock_brewe_approximations(ratio):
    # Hamrock & Brewe (1983): k = 1.0339 α^0.636, ℱ = 1.5277 + 0.6023 ln α, ℰ = 1.0003 + 0.5968/α,
    # accurate to about 3 %; a wrong power or factor 2 would be far off
    rx, e_prime = 5e-3, 2.286e11
    ry = ratio * rx
    k, kk, ee = 1.0339 * ratio**0.636, 1.5277 + 0.6023 * math.log(ratio), 1.0003 + 0.5968 / ratio
    r = 1 / (1 / rx + 1 / ry)
    approx = math.pi * k * e_prime * math.sqrt(2 * ee * r / (9 * kk**3))
    assert hertz_point_stiffness(rx, ry, e_prime) == pytest.approx(approx, rel=0.03)


def test_roller_stiffness_is_palmgren_line_contact_in_series():
    # Palmgren per contact: δ = 3.84e-5 Q^0.9 / l^0.8 (δ mm, Q N, l mm); two contacts in series
    q = 3000.0
    l_mm = ROLLER.roller_length * 1e3
    delta_mm = 2 * 3.84e-5 * q**0.9 / l_mm**0.8
    kn = contact_stiffness(ROLLER)
    assert kn * (delta_mm * 1e-3) ** (10 / 9) == pytest.approx(q, rel=2e-3)


def test_ball_stiffness_series_of_inner_and_outer_contacts():
    # one load Q: the deflections of the two Hertz contacts add
    b, q = BALL, 2500.0
    d, g, ep = b.element_diameter, b.gamma, b.youngs_modulus / (1 - b.poisson_ratio**2)
    ki = hertz_point_stiffness(d * (1 - g) / 2, 0.52 * d / 0.04, ep)
    ko = hertz_point_stiffness(d * (1 + g) / 2, 0.52 * d / 0.04, ep)
    delta = (q / ki) ** (2 / 3) + (q / ko) ** (2 / 3)
    assert b.normal_stiffness * delta**1.5 == pytest.approx(q, rel=1e-12)
    # Harris's steel formula: δ = 2.79e-4 δ* Q^(2/3) Σρ^(1/3) (mm, N) gives the
    # same order: K_n of a 5/8" ball about 1e10 N/m^1.5 (not 1e9, not 1e11)
    assert 5e9 < b.normal_stiffness < 3e10


def test_load_distribution_integral_zero_clearance_values():
    # exact Gamma-function values; Harris tabulates 0.2288 (ball) and 0.2453 (line
    # contact, but with the exponent 1.1: 10/9 gives 0.2448)
    assert load_distribution_integral(0.5, 1.5) == pytest.approx(_gamma_integral(1.5), rel=1e-9)
    assert load_distribution_integral(0.5, 1.5) == pytest.approx(0.2288, abs=5e-5)
    assert load_distribution_integral(0.5, 1.1) == pytest.approx(0.2453, abs=5e-5)
    assert load_distribution_integral(0.5, 10 / 9) == pytest.approx(
        _gamma_integral(10 / 9), rel=1e-9
    )
    # the static solver's seed is the integral at each kind's own exponent
    for kind, n in EXPONENTS.items():
        assert J_R_ZERO_CLEARANCE[kind] == pytest.approx(load_distribution_integral(0.5, n),
                                                         abs=5e-5), kind  # fmt: skip


@pytest.mark.parametrize("z", [9, 10, 12, 15, 20])
def test_stribeck_max_element_load_at_zero_clearance(z):
    # Q_max = 4.37 F_r / Z (Stribeck, zero clearance, an element on the load line);
    # with clearance Stribeck's 5/Z is the usual design value (not tested: it is a rule)
    b = RollingBearing(elements=z, element_diameter=15.875e-3, pitch_diameter=97.5e-3)
    load = 5000.0
    eq = static_equilibrium(b, (0.0, -load), cage_angle=-math.pi / 2)
    assert eq.state.q_max * z / load == pytest.approx(4.37, rel=0.006)


def test_stribeck_constant_is_the_inverse_integral_for_many_elements():
    b = RollingBearing(elements=400, element_diameter=15.875e-3, pitch_diameter=97.5e-3)
    load = 5000.0
    eq = static_equilibrium(b, (0.0, -load), cage_angle=0.3)
    assert eq.state.q_max * 400 / load == pytest.approx(1 / _gamma_integral(1.5), rel=1e-3)


@pytest.mark.parametrize("bearing", [BALL, ROLLER], ids=["ball", "roller"])
@pytest.mark.parametrize("clearance_ratio", [0.0, 0.4, -0.5])
def test_harris_radial_load_deflection_relation(bearing, clearance_ratio):
    # F_r = Z K_n J_r(ε) δ_n^n cos α with δ_n = δ_max cos α the largest normal deflection,
    # ε = (1 − c_r/δ_r)/2; the discrete sum tends to it as Z grows (here Z = 720)
    alpha = math.radians(10.0)
    many = RollingBearing(
        kind=bearing.kind, elements=720, element_diameter=bearing.element_diameter,
        pitch_diameter=bearing.pitch_diameter, contact_angle=alpha,
        roller_length=bearing.roller_length, clearance=clearance_ratio * 20e-6,
    )  # fmt: skip
    delta_r = 20e-6
    st = rolling_force(many, 0.0, -delta_r, cage_angle=0.001)
    eps = 0.5 * (1 - many.clearance / delta_r)
    n = many.exponent
    d_n = (delta_r - many.clearance) * math.cos(alpha)
    j_r = load_distribution_integral(eps, n)
    expected = 720 * many.normal_stiffness * j_r * d_n**n * math.cos(alpha)
    assert st.fy == pytest.approx(expected, rel=2e-3)
    assert abs(st.fx) < 1e-3 * st.fy


@pytest.mark.parametrize("bearing", [BALL, ROLLER], ids=["ball", "roller"])
def test_tangents_match_finite_differences(bearing):
    b = replace(bearing, clearance=5e-6, contact_damping=300.0)
    x, y, vx, vy, th = 4e-6, -22e-6, 1e-3, -2e-3, 0.37
    st = rolling_force(b, x, y, vx, vy, th)
    assert st.loaded >= 3
    h, hv = 1e-11, 1e-7
    for j, (dx, dy) in enumerate(((h, 0), (0, h))):
        fp = rolling_force(b, x + dx, y + dy, vx, vy, th)
        fm = rolling_force(b, x - dx, y - dy, vx, vy, th)
        col = -np.array([fp.fx - fm.fx, fp.fy - fm.fy]) / (2 * h)
        np.testing.assert_allclose(st.K[:, j], col, rtol=1e-5, atol=1e-6 * abs(st.K).max())
    for j, (dx, dy) in enumerate(((hv, 0), (0, hv))):
        fp = rolling_force(b, x, y, vx + dx, vy + dy, th)
        fm = rolling_force(b, x, y, vx - dx, vy - dy, th)
        col = -np.array([fp.fx - fm.fx, fp.fy - fm.fy]) / (2 * hv)
        np.testing.assert_allclose(st.C[:, j], col, rtol=1e-7, atol=1e-9 * abs(st.C).max())


def test_force_pushes_the_journal_back_and_damping_opposes_motion():
    st = rolling_force(BALL, 0.0, -10e-6)
    assert st.fy > 0 and st.loaded > 0
    b = replace(BALL, contact_damping=1000.0)
    assert rolling_force(b, 0.0, -10e-6, 0.0, -0.01).fy > st.fy
    # inside the clearance: no element loaded, no force
    gap = replace(BALL, clearance=15e-6)
    free = rolling_force(gap, 3e-6, -10e-6)
    assert (free.fx, free.fy, free.loaded) == (0.0, 0.0, 0)


def test_static_equilibrium_carries_the_load():
    b = replace(BALL, clearance=12e-6)
    load = (300.0, -2047.0)
    eq = static_equilibrium(b, load, cage_angle=0.2)
    st = rolling_force(b, eq.x0, eq.y0, cage_angle=0.2)
    assert (st.fx, st.fy) == pytest.approx((-load[0], -load[1]), rel=1e-10, abs=1e-8)
    assert math.hypot(eq.x0, eq.y0) > b.clearance  # the journal crossed its play
    assert eq.iterations < 30


def test_preloaded_centred_bearing_is_isotropic():
    # all elements loaded by δ0 = −c_r: Σ e eᵀ = Z/2 I for Z >= 3 (equally spaced angles)
    b = replace(BALL, clearance=-3e-6)
    st = rolling_force(b, 0.0, 0.0, cage_angle=0.4)
    k = 1.5 * b.radial_stiffness * 3e-6**0.5 * b.elements / 2
    np.testing.assert_allclose(st.K, k * np.eye(2), rtol=1e-12, atol=1e-6 * k)
    assert (st.fx, st.fy) == pytest.approx((0.0, 0.0), abs=1e-9 * k * 3e-6)


def test_loaded_stiffness_tends_to_the_continuous_limit_as_elements_grow():
    # load along −y, zero clearance: K_yy → Z n k_c δ^(n−1) J_r(0.5)-type integrals,
    # K_xy → 0, and the cage-angle ripple vanishes as Z grows
    delta = 15e-6
    errors = []
    for z in (8, 32, 128, 512):
        b = RollingBearing(elements=z, element_diameter=15.875e-3, pitch_diameter=97.5e-3)
        n, kc = b.exponent, b.radial_stiffness
        psi = np.linspace(-math.pi / 2, math.pi / 2, 20001)
        w = np.cos(psi) ** (n - 1) / (2 * math.pi) * (psi[1] - psi[0])
        kyy = z * n * kc * delta ** (n - 1) * float(np.sum(w * np.cos(psi) ** 2))
        kxx = z * n * kc * delta ** (n - 1) * float(np.sum(w * np.sin(psi) ** 2))
        assert kyy / kxx == pytest.approx(n, rel=1e-6)  # by parts: ∫cos^(n+1) = n ∫cos^(n-1) sin²
        worst = 0.0
        for th in np.linspace(0, 2 * math.pi / z, 7):
            st = rolling_force(b, 0.0, -delta, cage_angle=th)
            worst = max(
                worst, abs(st.K[1, 1] / kyy - 1), abs(st.K[0, 0] / kxx - 1),
                abs(st.K[0, 1]) / kyy,
            )  # fmt: skip
        errors.append(worst)
    assert errors[0] > errors[1] > errors[2] > errors[3]
    assert errors[3] < 2e-3


def test_cage_speed_and_element_pass_frequency():
    omega = 700.0
    b = replace(BALL, contact_angle=math.radians(15))
    g = b.element_diameter * math.cos(math.radians(15)) / b.pitch_diameter
    assert b.cage_speed(omega) == pytest.approx(omega / 2 * (1 - g), rel=1e-14)
    assert b.cage_speed(-omega) == -b.cage_speed(omega)  # the gear shaft turns the other way


@pytest.mark.parametrize("bearing", [BALL, ROLLER], ids=["ball", "roller"])
def test_varying_compliance_frequency_in_the_force_spectrum(bearing):
    # the journal held where it carries a constant load at θ = 0; the cage turns at
    # ω_cage: the force varies at Z f_cage. FFT peak within one bin.
    omega, load = 700.0, (0.0, -3000.0)
    eq = static_equilibrium(bearing, load)
    f_pass = bearing.element_pass_frequency(omega)
    n_samples = 1024
    duration = 20.3 / f_pass
    t = np.arange(n_samples) * duration / n_samples
    theta = bearing.cage_speed(omega) * t
    fy = np.array([rolling_force(bearing, eq.x0, eq.y0, cage_angle=a).fy for a in theta])
    spec = np.abs(np.fft.rfft((fy - fy.mean()) * np.hanning(n_samples)))
    freqs = np.fft.rfftfreq(n_samples, duration / n_samples)
    assert abs(freqs[np.argmax(spec)] - f_pass) <= freqs[1]
    # and the journal under the constant load moves at the same frequency
    ys = np.array([static_equilibrium(bearing, load, cage_angle=a).y0 for a in theta[::4]])
    spec = np.abs(np.fft.rfft((ys - ys.mean()) * np.hanning(ys.size)))
    freqs = np.fft.rfftfreq(ys.size, 4 * duration / n_samples)
    assert abs(freqs[np.argmax(spec)] - f_pass) <= freqs[1]


@pytest.mark.parametrize(
    "field, value",
    [("kind", "needle"), ("elements", 2), ("pitch_diameter", 0.01), ("contact_angle", 2.0),
     ("contact_damping", -1.0)],
)  # fmt: skip
def test_invalid_parameters_are_named(field, value):
    with pytest.raises(InputError, match=field):
        replace(BALL, **{field: value})
