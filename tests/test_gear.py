"""Tests of the spur pair geometry, ISO stiffness and thin-slice mesh (cosim.physics.gear)."""

import math

import numpy as np
import pytest
from helpers import textbook_contact_ratio
from scipy.optimize import brentq

from cosim.errors import InputError
from cosim.physics.gear import (
    MeshModel,
    SpurGearPair,
    ToothDeviations,
    line_of_action,
    mesh_vectors,
)

PAIR = SpurGearPair()


# ----------------------------------------------------------------- geometry
def test_contact_ratio_of_paper_pair_matches_textbook_closed_form():
    ref = textbook_contact_ratio(26, 157, 4e-3, math.radians(20), 0.16, -0.16, 1.0, 0.366)
    assert PAIR.contact_ratio == pytest.approx(ref, rel=1e-12)
    assert PAIR.contact_ratio == pytest.approx(1.7206, abs=1e-4)
    assert PAIR.centre_distance == pytest.approx(0.366, rel=1e-12)
    assert PAIR.base_pitch == pytest.approx(math.pi * 4e-3 * math.cos(math.radians(20)))
    assert PAIR.path_length == pytest.approx(PAIR.contact_ratio * PAIR.base_pitch)
    # endpoints: pinion tip at s_E, gear tip at s_A (distances from T1)
    r_a1, r_b1 = 0.052 + 1.16 * 4e-3, 0.052 * math.cos(math.radians(20))
    assert PAIR.path_end == pytest.approx(math.sqrt(r_a1**2 - r_b1**2))
    assert 0 < PAIR.path_start < PAIR.path_end < PAIR.base_plane_length


def test_operating_pressure_angle_equals_reference_at_reference_centre_distance():
    assert PAIR.operating_pressure_angle == pytest.approx(math.radians(20), abs=1e-12)


def test_operating_pressure_angle_satisfies_involute_relation_for_shifted_centre_distance():
    z1, z2, m, alpha, x1, x2 = 26, 157, 4e-3, math.radians(20), 0.4, 0.1

    def inv(a):
        return math.tan(a) - a

    target = inv(alpha) + 2 * math.tan(alpha) * (x1 + x2) / (z1 + z2)
    aw = brentq(lambda a: inv(a) - target, 0.1, 0.8, xtol=1e-15)
    a = (z1 + z2) * m * math.cos(alpha) / (2 * math.cos(aw))
    pair = SpurGearPair(profile_shift_pinion=x1, profile_shift_gear=x2, centre_distance=a)
    assert pair.operating_pressure_angle == pytest.approx(aw, abs=1e-12)
    assert pair.operating_pressure_angle > alpha
    ref = textbook_contact_ratio(z1, z2, m, alpha, x1, x2, 1.0, a)
    assert pair.contact_ratio == pytest.approx(ref, rel=1e-12)


def test_mesh_period_is_one_pinion_tooth_passing():
    assert PAIR.mesh_period(700.0) == pytest.approx(2 * math.pi / (26 * 700.0))
    assert PAIR.mesh_period(-700.0) == pytest.approx(PAIR.mesh_period(700.0))
    with pytest.raises(InputError, match="pinion_speed"):
        PAIR.mesh_period(0.0)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"module": 0.0}, "module"),
        ({"module": -1e-3}, "module"),
        ({"teeth_pinion": 0}, "teeth_pinion"),
        ({"teeth_gear": 12.5}, "teeth_gear"),
        ({"face_width_gear": 0.0}, "face_width_gear"),
        ({"face_width_pinion": -0.01}, "face_width_pinion"),
        ({"pressure_angle": 20.0}, "pressure_angle"),  # degrees by mistake
        ({"centre_distance": 0.30}, "centre_distance"),
        ({"addendum_coefficient": 1.4, "dedendum_coefficient": 1.0}, "addendum"),
        ({"addendum_coefficient": 0.4}, "contact ratio"),
    ],
)
def test_invalid_pair_parameters_raise_input_error_naming_the_parameter(kwargs, name):
    with pytest.raises(InputError, match=name):
        SpurGearPair(**kwargs)


def test_paper_table_as_printed_is_rejected_but_both_coefficients_are_parameters():
    # Table 2 prints addendum 1.4 / dedendum 1.0: each tip would sink below the mating root.
    with pytest.raises(InputError, match="clearance"):
        SpurGearPair(addendum_coefficient=1.4, dedendum_coefficient=1.0)
    pair = SpurGearPair(addendum_coefficient=1.1, dedendum_coefficient=1.25)
    assert pair.contact_ratio > PAIR.contact_ratio


def test_rigid_body_rotation_at_the_speed_ratio_gives_no_mesh_deflection():
    # conjugate action: θ1 = ω1 dt, θ2 = −ω1 z1/z2 dt leaves δ unchanged
    for chi in (0.0, 0.9):
        v0, v1 = mesh_vectors(PAIR, chi)
        x = np.zeros(12)
        x[5] = 1e-3
        x[11] = -1e-3 * 26 / 157
        assert abs(v0 @ x) < 1e-15 and abs(v1 @ x) < 1e-15
        # pinion ahead of the gear compresses the teeth
        x[11] = 0.0
        assert v0 @ x == pytest.approx(PAIR.base_radius_pinion * 1e-3)


def test_contact_point_moves_along_plus_n_at_base_circle_speed():
    n, t1, t2, o2 = line_of_action(PAIR)
    s = 0.5 * (PAIR.path_start + PAIR.path_end)
    m_pt = t1 + s * n
    w1 = 700.0
    v_pinion = np.cross([0, 0, w1], m_pt)
    v_gear = np.cross([0, 0, -w1 * 26 / 157], m_pt - o2)
    assert v_pinion @ n == pytest.approx(PAIR.base_radius_pinion * w1)
    assert v_gear @ n == pytest.approx(PAIR.base_radius_pinion * w1)
    # the gear tip circle passes through A, the pinion tip circle through E
    a_pt, e_pt = t1 + PAIR.path_start * n, t1 + PAIR.path_end * n
    assert np.linalg.norm(a_pt - o2) == pytest.approx(PAIR.tip_radius_gear)
    assert np.linalg.norm(e_pt) == pytest.approx(PAIR.tip_radius_pinion)
    # lines advance along +n with the pinion angle
    model = MeshModel(PAIR)
    p0, p1 = model.contact_points(0.001), model.contact_points(0.0011)
    assert p1.line_s[0] - p0.line_s[0] == pytest.approx(PAIR.base_radius_pinion * 1e-4)


# ---------------------------------------------------------------- stiffness
def test_iso_stiffness_agrees_with_the_standards_method_c_values_for_standard_gears():
    """ISO 6336-1 (Method C) gives c' ≈ 14 N/(mm·µm) for solid spur gears on the
    standard basic rack (h_fP = 1.25 m, x = 0). A re-typed q' formula would only
    restate the code; this published figure catches a wrong coefficient sign, a
    missing 1/q' inversion or a C_M/C_B factor off by more than the method's own
    ~10 %. (Its companion c_γα ≈ 20 holds for ε_α ≈ 1.6: 18.7 at 20/40 teeth here.)"""
    standard = SpurGearPair(
        teeth_pinion=40, teeth_gear=80, profile_shift_pinion=0.0, profile_shift_gear=0.0,
        addendum_coefficient=1.0, dedendum_coefficient=1.25,
    )  # fmt: skip
    assert standard.single_stiffness / 1e9 == pytest.approx(14.0, rel=0.10)
    # The paper's pair: the deeper 1.4 m dedendum (C_B = 0.9) and the 26-tooth pinion
    # lower c' below the standard case; ε_α = 1.72 scales c_γα = c'(0.75 ε_α + 0.25).
    assert 0.85 < PAIR.single_stiffness / standard.single_stiffness < 0.99
    assert PAIR.mesh_stiffness / PAIR.single_stiffness == pytest.approx(
        0.75 * textbook_contact_ratio(26, 157, 4e-3, math.radians(20), 0.16, -0.16, 1.0, 0.366)
        + 0.25,
        rel=1e-12,
    )
    # the mean mesh stiffness acts over the common face (40 mm of the 50/40 mm)
    assert PAIR.mean_mesh_stiffness == pytest.approx(PAIR.mesh_stiffness * 0.040, rel=1e-12)


def test_mesh_stiffness_is_periodic_at_the_mesh_period():
    model = MeshModel(PAIR)
    period = 2 * math.pi / PAIR.teeth_pinion
    for ang in np.linspace(0.0, period, 17)[:-1] + 1e-4:
        k, n = model.stiffness(ang)
        for shift in (1, 5, -3):
            k2, n2 = model.stiffness(ang + shift * period)
            assert n2 == n and k2 == pytest.approx(k, rel=1e-12)


def test_lines_alternate_between_one_and_two_with_double_contact_fraction_eps_minus_one():
    model = MeshModel(PAIR)
    period = 2 * math.pi / PAIR.teeth_pinion
    n_samples = 20000
    angles = (np.arange(n_samples) + 0.5) * period / n_samples
    lines = np.array([model.stiffness(a)[1] for a in angles])
    assert set(lines) == {1, 2}
    frac = np.mean(lines == 2)
    assert frac == pytest.approx(PAIR.contact_ratio - 1, abs=2.0 / n_samples)


def test_mean_stiffness_over_a_mesh_period_equals_iso_mean_mesh_stiffness():
    model = MeshModel(PAIR, slices=7, phase=1.234e-3)
    period = 2 * math.pi / PAIR.teeth_pinion
    angles = (np.arange(20000) + 0.5) * period / 20000
    k = np.array([model.stiffness(a)[0] for a in angles])
    assert k.mean() == pytest.approx(PAIR.mean_mesh_stiffness, rel=1e-3)
    # One line in single contact, two in double contact, and the mean over a period is
    # (2 − 1)·k1·(ε_α − 1) + k1·1: so k1 = mean/ε_α with the textbook ε_α (not the
    # code's own k0). Catches a per-line stiffness that is not mean/ε_α (e.g. the
    # single stiffness c' used per line) or a double-contact zone counted once.
    eps_alpha = textbook_contact_ratio(26, 157, 4e-3, math.radians(20), 0.16, -0.16, 1.0, 0.366)
    k_single_line = PAIR.mean_mesh_stiffness / eps_alpha
    assert k.min() == pytest.approx(k_single_line, rel=1e-12)
    assert k.max() == pytest.approx(2 * k_single_line, rel=1e-12)


# ----------------------------------------------------------- quasi-static TE
def test_quasi_static_te_of_perfect_pair_is_load_over_stiffness():
    model = MeshModel(PAIR)
    load = 200.0 / PAIR.base_radius_pinion
    angles = np.linspace(0, 2 * 2 * math.pi / 26, 301)
    res = model.quasi_static_transmission_error(load, angles)
    # Without deviations every geometric slice carries load, and the TE is F / k with
    # k one or two lines of mean/ε_α each (textbook ε_α; not the model's own stiffness
    # call): catches a contact search that drops slices or a line counted twice.
    eps_alpha = textbook_contact_ratio(26, 157, 4e-3, math.radians(20), 0.16, -0.16, 1.0, 0.366)
    k_line = PAIR.mean_mesh_stiffness / eps_alpha
    lines = res.lines_in_contact
    assert set(lines) == {1, 2}
    np.testing.assert_allclose(res.transmission_error, load / (lines * k_line), rtol=1e-12)
    np.testing.assert_array_equal(res.active_slices, res.geometric_slices)
    np.testing.assert_allclose(res.stiffness, lines * k_line, rtol=1e-12)


def test_linear_tip_relief_designed_for_the_load_lowers_peak_to_peak_te():
    load = 200.0 / PAIR.base_radius_pinion
    base = MeshModel(PAIR)
    c_a = load / (base.k0 * PAIR.face_width)  # single-contact deflection
    length = PAIR.path_length - PAIR.base_pitch  # double-contact zone at each end
    dev = ToothDeviations(
        tip_relief_pinion=c_a,
        tip_relief_length_pinion=length,
        tip_relief_gear=c_a,
        tip_relief_length_gear=length,
    )
    relieved = MeshModel(PAIR, dev)
    angles = np.linspace(0, 2 * math.pi / 26, 400, endpoint=False)
    te0 = base.quasi_static_transmission_error(load, angles).transmission_error
    te1 = relieved.quasi_static_transmission_error(load, angles).transmission_error
    p2p0, p2p1 = np.ptp(te0), np.ptp(te1)
    assert p2p0 == pytest.approx(0.5 * c_a, rel=1e-9)  # F/k vs F/(2k)
    assert p2p1 < 0.05 * p2p0
    # at half the design load the relief overshoots but is still no worse than unmodified
    te_half = relieved.quasi_static_transmission_error(0.5 * load, angles).transmission_error
    te_half0 = base.quasi_static_transmission_error(0.5 * load, angles).transmission_error
    assert np.ptp(te_half) <= np.ptp(te_half0) * (1 + 1e-9)


def test_large_pitch_error_at_light_load_loses_a_line_and_still_carries_the_load():
    ep = np.zeros(26)
    ep[3] = 20e-6  # pinion tooth 3 is 20 µm behind
    model = MeshModel(PAIR, ToothDeviations(pitch_errors_pinion=ep))
    load = 1000.0  # ~2 µm deflection
    period = 2 * math.pi / 26
    angles = np.linspace(0, 8 * period, 1601)
    res = model.quasi_static_transmission_error(load, angles)
    geo_lines = np.array([model.stiffness(a)[1] for a in angles])
    lost = res.lines_in_contact < geo_lines
    assert lost.any()
    assert np.all(res.active_slices[lost] < res.geometric_slices[lost])
    for a, q in zip(angles[lost][::10], res.transmission_error[lost][::10], strict=False):
        pts = model.contact_points(a)
        assert 3 in pts.pinion_tooth
        f = model.forces(pts, q, 0.0)
        assert f.normal_force == pytest.approx(load, rel=1e-12)
        assert f.lines_in_contact == 1
    # The erroneous tooth never touches while a sound tooth is engaged: its 20 µm
    # exceed the ~2 µm deflection, so wherever it shares the zone its slices stay open
    # (δ = q − e ≤ 0). Catches a contact test that lets a receded flank carry load
    # (δ sign flipped, or e added instead of subtracted).
    shared = [i for i, a in enumerate(angles) if geo_lines[i] == 2]
    checked = 0
    for i in shared:
        pts = model.contact_points(angles[i])
        if 3 not in pts.pinion_tooth:
            continue
        on_tooth_3 = pts.pinion_tooth[pts.line] == 3
        delta = res.transmission_error[i] - pts.e
        assert np.all(delta[on_tooth_3] <= 0.0)
        assert np.all(delta[~on_tooth_3] > 0.0)
        assert res.lines_in_contact[i] == 1
        checked += 1
    assert checked > 10


def test_teeth_keep_their_identity_while_their_line_travels():
    model = MeshModel(PAIR)
    period = 2 * math.pi / 26
    p0 = model.contact_points(0.3 * period)
    p1 = model.contact_points(0.35 * period)
    assert p0.n_lines == p1.n_lines
    np.testing.assert_array_equal(p0.pinion_tooth, p1.pinion_tooth)
    p2 = model.contact_points(1.3 * period)  # one line later: the newest line is the next tooth
    assert p2.pinion_tooth[0] == (p0.pinion_tooth[0] + 1) % 26
    assert p2.gear_tooth[0] == (p0.gear_tooth[0] + 1) % 157
    p3 = model.contact_points(26.3 * period)  # one pinion revolution
    assert p3.pinion_tooth[0] == p0.pinion_tooth[0]
    assert p3.gear_tooth[0] == (p0.gear_tooth[0] + 26) % 157


def test_heavy_crowning_at_light_load_unloads_the_face_edges():
    model = MeshModel(PAIR, ToothDeviations(crowning=20e-6), slices=40)
    load = 1000.0
    angles = np.linspace(0, 2 * math.pi / 26, 50)
    res = model.quasi_static_transmission_error(load, angles)
    assert np.all(res.active_slices < res.geometric_slices)
    for a, q in zip(angles, res.transmission_error, strict=True):
        pts = model.contact_points(a)
        f = model.forces(pts, q, 0.0)
        assert f.normal_force == pytest.approx(load, rel=1e-12)
        delta = q - pts.e
        assert np.all(delta[np.abs(pts.z) > 0.019] <= 0.0)  # edges out of contact


# -------------------------------------------------------------------- forces
def test_generalised_forces_are_consistent_with_the_tangent():
    dev = ToothDeviations(crowning=10e-6, misalignment=1e-4)
    model = MeshModel(PAIR, dev, slices=25)
    pts = model.contact_points(0.02)
    q = np.array([6e-6, 2e-4])
    f = model.forces(pts, *q)
    assert 0 < f.active_slices < pts.e.size
    delta = q[0] + q[1] * pts.z - pts.e
    h = 1e-4 * np.min(np.abs(delta))  # no slice switches within ±h
    for j in range(2):
        dq = np.zeros(2)
        dq[j] = h if j == 0 else h / 0.02
        fp, fm = model.forces(pts, *(q + dq)), model.forces(pts, *(q - dq))
        dQ = np.array([fp.q0_force - fm.q0_force, fp.q1_force - fm.q1_force]) / (2 * dq[j])
        np.testing.assert_allclose(dQ, -f.tangent[:, j], rtol=1e-6)
    active = delta > 0
    assert f.normal_force == pytest.approx(np.sum(pts.w[active] * delta[active]))
    assert f.q0_force == pytest.approx(-f.normal_force)
    assert f.q1_force == pytest.approx(-np.sum(pts.w[active] * pts.z[active] * delta[active]))


def test_no_force_when_the_teeth_separate():
    model = MeshModel(PAIR)
    pts = model.contact_points(0.05)
    for q0, q1 in ((-1e-6, 0.0), (0.0, 0.0), (-1e-6, 1e-5)):
        f = model.forces(pts, q0, q1)
        assert f.normal_force == 0.0 and f.q0_force == 0.0 and f.q1_force == 0.0
        assert f.lines_in_contact == 0 and f.active_slices == 0
        np.testing.assert_array_equal(f.tangent, np.zeros((2, 2)))


@pytest.mark.parametrize("chi", [0.0, 0.7, -2.1])
def test_mesh_vectors_match_direct_evaluation_of_the_deflection(chi):
    rng = np.random.default_rng(42)
    aw = PAIR.operating_pressure_angle
    rb1, rb2, a = PAIR.base_radius_pinion, PAIR.base_radius_gear, PAIR.centre_distance
    rot = np.array(
        [[math.cos(chi), -math.sin(chi), 0], [math.sin(chi), math.cos(chi), 0], [0, 0, 1]]
    )
    n = rot @ [math.sin(aw), math.cos(aw), 0]
    t1 = rot @ [rb1 * math.cos(aw), -rb1 * math.sin(aw), 0]
    o2 = rot @ [a, 0, 0]
    t2 = o2 + rot @ [-rb2 * math.cos(aw), rb2 * math.sin(aw), 0]
    assert np.allclose(t2 - t1, a * math.sin(aw) * n)
    v0, v1 = mesh_vectors(PAIR, chi)
    for _ in range(5):
        x = rng.normal(size=12) * np.array([1e-5] * 3 + [1e-4] * 3 + [1e-5] * 3 + [1e-4] * 3)
        u1, th1, u2, th2 = x[0:3], x[3:6], x[6:9], x[9:12]
        for s in rng.uniform(0.0, a * math.sin(aw), 3):
            for z in rng.uniform(-0.02, 0.02, 3):
                m_pt = t1 + s * n + np.array([0, 0, z])
                direct = (u1 + np.cross(th1, m_pt) - u2 - np.cross(th2, m_pt - o2)) @ n
                assert v0 @ x + z * (v1 @ x) == pytest.approx(direct, rel=1e-10, abs=1e-18)


def test_invalid_mesh_and_deviation_parameters_raise_input_error():
    with pytest.raises(InputError, match="slices"):
        MeshModel(PAIR, slices=0)
    with pytest.raises(InputError, match="tip_relief_shape"):
        ToothDeviations(tip_relief_shape="cubic")
    with pytest.raises(InputError, match="tip_relief_length_pinion"):
        MeshModel(PAIR, ToothDeviations(tip_relief_pinion=1e-5, tip_relief_length_pinion=1.0))
    with pytest.raises(InputError, match="pitch_errors_gear"):
        MeshModel(PAIR, ToothDeviations(pitch_errors_gear=np.zeros(26)))
    with pytest.raises(InputError, match="crowning"):
        ToothDeviations(crowning=-1e-6)
    with pytest.raises(InputError, match="load"):
        MeshModel(PAIR).quasi_static_transmission_error(-1.0, [0.0])


def test_parabolic_tip_relief_is_maximal_at_each_wheels_tip():
    dev = ToothDeviations(
        tip_relief_pinion=10e-6,
        tip_relief_length_pinion=4e-3,
        tip_relief_gear=6e-6,
        tip_relief_length_gear=2e-3,
        tip_relief_shape="parabolic",
    )
    s_a, s_e = PAIR.path_start, PAIR.path_end
    e = dev.profile(PAIR, np.array([s_a, s_a + 1e-3, s_a + 2e-3, s_e - 4e-3, s_e - 2e-3, s_e]))
    np.testing.assert_allclose(e, [6e-6, 1.5e-6, 0, 0, 2.5e-6, 10e-6], atol=1e-18)


def test_contact_points_in_any_order_of_angles_sit_one_base_pitch_apart_with_their_teeth():
    """Angles visited in a random order and twice in a row (the teeth kept for the last
    first line must not leak to another): line k sits at s_A + d_k, d_k = (ξ mod p_b) +
    k p_b < g_α with ξ = r_b1 θ, meshes teeth (⌊ξ/p_b⌋ − k) mod z, and carries its
    slices at s_k; the arrays shared between angles are read-only."""
    model = MeshModel(PAIR, slices=4)
    pb, rb1 = PAIR.base_pitch, PAIR.base_radius_pinion
    angles = np.random.default_rng(3).uniform(-0.5, 3.0, 300)
    first = model.contact_points(angles[0])
    first_teeth = first.pinion_tooth.copy()
    for theta in np.concatenate([angles, np.repeat(angles[:30], 2)]):
        pts = model.contact_points(theta)
        xi = rb1 * theta
        j0 = math.floor(xi / pb)
        d = (xi - j0 * pb) + pb * np.arange(3)
        n = int(np.sum(d < PAIR.path_length))
        assert pts.n_lines == n and n in (1, 2)
        np.testing.assert_allclose(pts.line_s, PAIR.path_start + d[:n], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(pts.pinion_tooth, (j0 - np.arange(n)) % 26)
        np.testing.assert_array_equal(pts.gear_tooth, (j0 - np.arange(n)) % 157)
        np.testing.assert_array_equal(pts.s, np.repeat(pts.line_s, 4))
        assert not pts.pinion_tooth.flags.writeable and not pts.z.flags.writeable
    np.testing.assert_array_equal(first.pinion_tooth, first_teeth)
