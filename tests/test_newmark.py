"""Newmark integration against exact solutions."""

import numpy as np
import pytest

from cosim.physics.newmark import CondensedNewmark, NewmarkState, integrate_linear

M, K, ZETA = 2.0, 800.0, 0.05
WN = np.sqrt(K / M)
CD = 2 * ZETA * WN * M
F0, OMEGA = 10.0, 13.0


def exact_harmonic(t):
    """x(t) of m x'' + c x' + k x = F0 sin(Ωt), x(0) = x'(0) = 0."""
    z = F0 / (K - M * OMEGA**2 + 1j * CD * OMEGA)
    xp = np.imag(z * np.exp(1j * OMEGA * t))
    xp0, vp0 = np.imag(z), np.imag(1j * OMEGA * z)
    wd = WN * np.sqrt(1 - ZETA**2)
    a = -xp0
    b = (ZETA * WN * a - vp0) / wd
    return xp + np.exp(-ZETA * WN * t) * (a * np.cos(wd * t) + b * np.sin(wd * t))


def run_sdof(dt, t_end=2.0):
    steps = int(round(t_end / dt))
    t, x, _ = integrate_linear(
        np.array([[M]]),
        np.array([[CD]]),
        np.array([[K]]),
        lambda t: np.array([F0 * np.sin(OMEGA * t)]),
        np.zeros(1),
        np.zeros(1),
        dt,
        steps,
    )
    return t, x[:, 0]


def test_damped_harmonic_response_matches_exact_solution():
    t, x = run_sdof(1e-4)
    err = np.max(np.abs(x - exact_harmonic(t)))
    assert err < 1e-5 * np.max(np.abs(x))


def test_newmark_average_acceleration_converges_at_second_order():
    errors = []
    for dt in (4e-3, 2e-3, 1e-3):
        t, x = run_sdof(dt)
        errors.append(np.max(np.abs(x - exact_harmonic(t))))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 2.0) < 0.15), orders


def test_undamped_free_vibration_conserves_energy():
    k = np.array([[K, -K], [-K, 2 * K]])
    m = np.diag([M, 0.5 * M])
    _, x, v = integrate_linear(
        m,
        np.zeros((2, 2)),
        k,
        lambda t: np.zeros(2),
        np.array([1e-3, -2e-3]),
        np.zeros(2),
        7e-3,
        3000,
    )
    energy = 0.5 * np.einsum("ij,jk,ik->i", v, m, v) + 0.5 * np.einsum("ij,jk,ik->i", x, k, x)
    assert np.max(np.abs(energy / energy[0] - 1)) < 1e-12


def test_condensed_newmark_with_nonlinear_interface_matches_full_newton():
    """A 3-DOF chain with a cubic spring on the interface DOF: condensed vs a direct solve."""
    rng = np.random.default_rng(1)
    k = np.array([[2.0, -1, 0], [-1, 2, -1], [0, -1, 1]]) * 1e4
    m = np.diag([1.0, 2.0, 1.5])
    c = 1e-3 * k + 0.5 * m
    u = np.array([[0.0], [0.0], [1.0]])
    k3 = 1e9

    def force(y, ydot, t):
        return -k3 * y**3 - 5.0 * ydot, np.diag(-3 * k3 * y**2), -5.0 * np.eye(1)

    dt = 1e-3
    load = np.array([1.0, 0.0, 0.0])
    nm = CondensedNewmark(
        m, c, k, u, dt, [(load, lambda t: 100 * np.sin(30 * t))], np.array([1e-14])
    )
    state = nm.initial_state(0.0, rng.normal(size=3) * 1e-3, np.zeros(3), force, np.zeros(3))
    ref = state.copy()
    coef = nm.coef
    for _ in range(200):
        state, report = nm.step(state, force)
        # Reference: Newton on the full 3-DOF Newmark equations.
        t = ref.time + dt
        x = ref.x.copy()
        for _ in range(50):
            v = coef.velocity(x, ref.x, ref.v, ref.a)
            a = coef.acceleration(x, ref.x, ref.v, ref.a)
            f, dfy, dfv = force(u.T @ x, u.T @ v, t)
            r = m @ a + c @ v + k @ x - load * 100 * np.sin(30 * t) - u @ f
            j = coef.a0 * m + coef.a1 * c + k - u @ (dfy + coef.a1 * dfv) @ u.T
            dx = np.linalg.solve(j, -r)
            x += dx
            if np.max(np.abs(dx)) < 1e-16:
                break
        ref = NewmarkState(
            t, x, coef.velocity(x, ref.x, ref.v, ref.a), coef.acceleration(x, ref.x, ref.v, ref.a)
        )
        assert report.iterations < 10
    assert np.allclose(state.x, ref.x, rtol=0, atol=1e-12)
    assert np.allclose(state.v, ref.v, rtol=0, atol=1e-9)
    assert abs(state.x[2]) > 1e-5  # the cubic spring was exercised


def test_integrate_linear_rejects_non_positive_step():
    from cosim.errors import CosimError

    with pytest.raises(CosimError):
        integrate_linear(np.eye(1), np.eye(1), np.eye(1), lambda t: np.zeros(1), [0], [0], 0.0, 10)


@pytest.mark.parametrize("omega_h", [0.5, 2.0, 10.0, 1000.0])
def test_large_steps_stay_stable_with_the_trapezoidal_rule_frequency(omega_h):
    """Average acceleration is unconditionally stable and non-dissipative: for any ωh
    the free oscillation keeps its amplitude exactly and turns by the closed-form
    angle 2·atan(ωh/2) per step (the trapezoidal rule's amplification matrix has
    unit modulus). Catches a β/γ other than 1/4, 1/2 (dissipation or growth at large
    ωh) and a wrong velocity update (wrong phase per step)."""
    m, k = 1.5, 600.0
    omega = np.sqrt(k / m)
    dt = omega_h / omega
    nm = CondensedNewmark(
        np.array([m]), np.array([0.0]), np.array([k]), np.ones((1, 1)), dt, [], np.array([1e-15])
    )  # fmt: skip

    def no_force(y, ydot, t):
        return np.zeros(1), np.zeros((1, 1)), np.zeros((1, 1))

    state = nm.initial_state(0.0, np.array([1e-3]), np.zeros(1), no_force, np.zeros(1))
    angles, amplitudes = [], []
    for _ in range(200):
        state, _ = nm.step(state, no_force)
        z = state.x[0] + 1j * state.v[0] / omega  # rotates by the discrete angle
        amplitudes.append(abs(z))
        angles.append(np.angle(z))
    np.testing.assert_allclose(amplitudes, 1e-3, rtol=1e-10)
    turn = -np.angle(np.exp(1j * np.diff(angles)))  # clockwise in (x, v/ω)
    np.testing.assert_allclose(turn, 2 * np.arctan(omega_h / 2), rtol=1e-8)


@pytest.mark.parametrize("diagonal", [True, False], ids=["modal", "full"])
def test_a_singular_newton_matrix_raises_linalg_error(diagonal):
    """An interface tangent that cancels the step's dynamic stiffness exactly
    (dF/dy = k + a0 m + a1 c, here 4 N/m at m = 1 kg, dt = 1 s) leaves no Newton
    step: the integrator must say so (LinAlgError) rather than divide by zero."""
    m, c, k = (np.array([1.0]), np.array([0.0]), np.array([0.0]))
    if not diagonal:
        m, c, k = (np.diag(a) for a in (m, c, k))
    nm = CondensedNewmark(m, c, k, np.ones((1, 1)), 1.0, [], np.array([1e-12]))

    def cancelling(y, ydot, t):
        return 4.0 * y + 1.0, np.array([[4.0]]), np.zeros((1, 1))

    state = NewmarkState(0.0, np.zeros(1), np.zeros(1), np.zeros(1))
    with pytest.raises(np.linalg.LinAlgError, match="Singular"):
        nm.step(state, cancelling)


def test_diagonal_operands_of_a_full_system_is_a_clear_error():
    from cosim.errors import CosimError

    nm = CondensedNewmark(np.eye(2), np.zeros((2, 2)), np.eye(2), np.ones((2, 1)), 0.1, [],
                          np.array([1e-9]))  # fmt: skip
    with pytest.raises(CosimError, match="not diagonal"):
        nm.diagonal_operands()
    assert not nm.diagonal


def _free_operands(rng, n=12, m=3, k=2):
    """A diagonal system's operands for the free-response kernels (any numbers)."""
    coef = np.array([1e-4, 4e8, 2e4, 4e4, 1.0, 1.0, 0.0])
    return (
        rng.normal(size=n), rng.normal(size=n), rng.normal(size=n), coef,
        rng.uniform(0.1, 1, n), rng.uniform(0.1, 1, n), rng.normal(size=(n, k)),
        rng.normal(size=k), rng.normal(size=(n, m)),
    )  # fmt: skip


def test_kept_free_response_is_the_fresh_one_and_never_a_stale_one():
    """The free response kept for a re-step (a master's Newton iterations) is the fresh
    computation's, bit for bit; any other state or forcing weight — a velocity changed
    in its last place, a zero of the other sign — gets a fresh one, not the kept."""
    from cosim.physics.newmark import _diagonal_free_response, _kept_free_response

    rng = np.random.default_rng(7)
    x, v, a, coef, sm, sd, forcing, weights, u = _free_operands(rng)
    n, m, k = x.size, u.shape[1], weights.size
    kept = (np.zeros(1 + coef.size + 3 * n + k), np.zeros(n), np.zeros((4, m)))

    def both(x, v, a, weights):
        fresh = _diagonal_free_response(x, v, a, coef, sm, sd, forcing, weights, u)
        got = _kept_free_response(x, v, a, coef, sm, sd, forcing, weights, u, *kept)
        for f, g in zip(fresh, got, strict=True):
            assert np.array_equal(f.view(np.int64), g.view(np.int64))
        return got

    first = both(x, v, a, weights)
    again = both(x.copy(), v.copy(), a.copy(), weights.copy())  # the same values: kept
    assert again[0] is not first[0]  # (the kept buffers, not the first call's arrays)
    assert np.shares_memory(again[0], kept[1])
    v2 = v.copy()
    v2[3] = np.nextafter(v2[3], np.inf)  # one ulp
    assert not np.shares_memory(both(x, v2, a, weights)[0], kept[1])
    a2 = a.copy()
    a2[5] = np.nextafter(a2[5], -np.inf)
    assert not np.shares_memory(both(x, v2, a2, weights)[0], kept[1])
    assert np.shares_memory(both(x, v2, a2, weights)[0], kept[1])  # (and now kept)
    w2 = weights.copy()
    w2[1] += 1.0
    both(x, v2, a, w2)
    # another step size (another integrator's constants), the same state and weights
    coef2 = coef * np.array([0.5, 4.0, 2.0, 2.0, 1.0, 1.0, 1.0])  # (dt/2: a0, a1, a2)
    fresh = _diagonal_free_response(x, v2, a, coef2, sm, sd, forcing, w2, u)
    got = _kept_free_response(x, v2, a, coef2, sm, sd, forcing, w2, u, *kept)
    for f, g in zip(fresh, got, strict=True):
        assert np.array_equal(f, g)
    assert not np.array_equal(fresh[0], both(x, v2, a, w2)[0])  # (the step size matters)
    z = np.zeros_like(x)
    both(z, z, z, w2)
    both(-z, z, z, w2)  # -0.0: a state of its own
    assert kept[0][1 + coef.size :].view(np.int64)[0] == np.array(-0.0).view(np.int64)
    # nothing kept with empty buffers (a solver that steps each instant once)
    from cosim.physics.newmark import NOTHING_KEPT

    out = _kept_free_response(x, v, a, coef, sm, sd, forcing, weights, u, *NOTHING_KEPT)
    assert np.array_equal(out[0], first[0]) and NOTHING_KEPT[0].size == 0
