"""Rolling-element bearings: deep-groove ball and cylindrical roller, radial model.

Frame and signs as the journal bearings (DESIGN §3.3, the bearing calculator):
x horizontal, y vertical up, q = (x, y) the journal (inner ring) centre relative
to the bearing (outer ring) centre, F the force on the journal, K = −∂F/∂q,
C = −∂F/∂q̇. The inner ring turns at the shaft speed ω (> 0 from +x towards +y),
the outer ring is fixed.

Element j of Z sits at the angle ψ_j = 2πj/Z + θ_cage (from +x, counter-clockwise);
its radial deflection, with the unit vector e_j = (cos ψ_j, sin ψ_j), is

    δ_j = x cos ψ_j + y sin ψ_j − c_r

where ``clearance`` c_r is the **radial play**: how far the journal moves from
the centred position before an element touches, c_r = P_d/2 with P_d the
diametral clearance of Harris (the "radial internal clearance" of ISO 5753 and
the catalogues is P_d, the total play from one side to the other). Negative
c_r is a preload (interference). With the contact angle α the normal
deformation is δ_j cos α, the normal contact load Q_j = K_n (δ_j cos α)^n
(n = 3/2 ball, 10/9 roller) and its radial part Q_j cos α, so

    F = −Σ_j k_c max(δ_j, 0)^n e_j,     k_c = K_n cos^(n+1) α.

Contact damping (optional, ``contact_damping`` c_d, N·s/m): a viscous force
−c_d δ̇_j e_j on every loaded element (δ_j > 0), with δ̇_j = ẋ cos ψ_j + ẏ sin ψ_j
the approach of the rings along the element's line; the term of the cage's own
motion (ω_cage ∂δ_j/∂ψ_j) is left out, so a journal at rest feels no damping force.
The damping force jumps by c_d δ̇_j when an element enters or leaves the load
zone (a linear viscous model; c_d = 0 by default).

Cage kinematics (pure rolling, inner ring at ω, outer fixed):
ω_cage = ω/2·(1 − γ), γ = d cos α / D_p; the varying-compliance excitation has
the frequency Z·f_cage.

Contact stiffness K_n (N/m^n): given, or from the element geometry (Harris &
Kotzalas, *Rolling Bearing Analysis*):

- ball: Hertz point contact at the inner and the outer raceway (exact Hertz
  theory through the complete elliptic integrals, Hamrock & Dowson's form
  δ = ℱ [9/(2ℰR) (Q/(πkE'))²]^(1/3)), the two contacts in series,
  K_n = [K_i^(−1/n) + K_o^(−1/n)]^(−n); groove conformities f = r_groove/d;
- roller: Palmgren's line contact δ = 3.84e−5 Q^0.9 / l^0.8 (mm, N) per contact,
  i.e. K = 8.06e4 l^(8/9) N/mm^(10/9) = 8.06e10 l^(8/9) N/m^(10/9) (l in m) per
  raceway, two contacts in series: K_n = K / 2^(10/9).

No scipy here (the FMU imports this module; see cosim.fmi.build.FMU_FORBIDDEN_MODULES).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from cosim.errors import ConvergenceError, InputError

#: load–deflection exponents n of Q = K_n δ^n
EXPONENTS = {"ball": 1.5, "roller": 10.0 / 9.0}
#: Harris's load-distribution integral J_r(ε = 0.5) (zero clearance), per kind, for the
#: exponents of :data:`EXPONENTS` (:func:`load_distribution_integral`: 0.22883 at 3/2,
#: 0.24480 at 10/9; Harris's 0.2453 is for 1.1); it only seeds Newton's method
J_R_ZERO_CLEARANCE = {"ball": 0.2288, "roller": 0.2448}
#: Palmgren's roller–raceway constant: Q = 8.06e4 l^(8/9) δ^(10/9) (N, mm)
PALMGREN_ROLLER = 8.06e4


@dataclass(frozen=True)
class RollingBearing:
    """A radial rolling-element bearing (SI units, angles in rad).

    Args:
        kind: "ball" (deep-groove ball, n = 3/2) or "roller" (cylindrical, n = 10/9).
        elements: number Z of rolling elements (>= 3).
        element_diameter: d (m), ball or roller diameter.
        pitch_diameter: D_p (m), > d.
        contact_angle: α (rad), in [0, π/2).
        clearance: radial play c_r = P_d/2 (m); negative = preload.
        contact_stiffness: K_n (N/m^n) of one element (both contacts); 0 = from
            the geometry (:func:`contact_stiffness`).
        contact_damping: c_d (N·s/m) per loaded element, >= 0.
        roller_length: effective roller length l (m), roller only.
        inner_conformity, outer_conformity: groove radius / ball diameter (> 0.5), ball only.
        youngs_modulus, poisson_ratio: Pa and 1, of elements and rings (steel by default).
    """

    kind: str = "ball"
    elements: int = 10
    element_diameter: float = 15.875e-3
    pitch_diameter: float = 97.5e-3
    contact_angle: float = 0.0
    clearance: float = 0.0
    contact_stiffness: float = 0.0
    contact_damping: float = 0.0
    roller_length: float = 0.0
    inner_conformity: float = 0.52
    outer_conformity: float = 0.52
    youngs_modulus: float = 2.08e11
    poisson_ratio: float = 0.3

    def __post_init__(self) -> None:
        def bad(name, value, valid):
            raise InputError(
                f"rolling bearing parameter {name} = {value!r} is invalid: it must be {valid}"
            )

        if self.kind not in EXPONENTS:
            bad("kind", self.kind, "'ball' or 'roller'")
        if int(self.elements) != self.elements or self.elements < 3:
            bad("elements", self.elements, "an integer >= 3")
        for name in ("element_diameter", "pitch_diameter"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                bad(name, v, "> 0 (m)")
        if not self.pitch_diameter > self.element_diameter:
            bad("pitch_diameter", self.pitch_diameter, "larger than element_diameter (m)")
        if not 0.0 <= self.contact_angle < math.pi / 2:
            bad("contact_angle", self.contact_angle, "in [0, pi/2) rad")
        if not math.isfinite(self.clearance) or abs(self.clearance) >= self.element_diameter:
            bad("clearance", self.clearance, "finite, |c_r| < element_diameter (m)")
        if not (math.isfinite(self.contact_stiffness) and self.contact_stiffness >= 0):
            bad("contact_stiffness", self.contact_stiffness, ">= 0 (N/m^n; 0 = from geometry)")
        if not (math.isfinite(self.contact_damping) and self.contact_damping >= 0):
            bad("contact_damping", self.contact_damping, ">= 0 (N s/m)")
        if self.contact_stiffness == 0:
            if self.kind == "roller" and not self.roller_length > 0:
                bad("roller_length", self.roller_length, "> 0 (m) for a roller bearing "
                    "whose contact_stiffness is computed from its geometry")  # fmt: skip
            if self.kind == "ball":
                for name in ("inner_conformity", "outer_conformity"):
                    v = getattr(self, name)
                    if not 0.5 < v < 1.0:
                        bad(name, v, "in (0.5, 1) (groove radius / ball diameter)")
            if not self.youngs_modulus > 0:
                bad("youngs_modulus", self.youngs_modulus, "> 0 (Pa)")
            if not -1.0 < self.poisson_ratio < 0.5:
                bad("poisson_ratio", self.poisson_ratio, "in (-1, 0.5)")

    @property
    def exponent(self) -> float:
        """n of Q = K_n δ^n (3/2 ball, 10/9 roller)."""
        return EXPONENTS[self.kind]

    @property
    def gamma(self) -> float:
        """γ = d cos α / D_p."""
        return self.element_diameter * math.cos(self.contact_angle) / self.pitch_diameter

    @cached_property
    def normal_stiffness(self) -> float:
        """K_n (N/m^n): the given one, or :func:`contact_stiffness` of the geometry
        (computed once per bearing)."""
        return self.contact_stiffness if self.contact_stiffness > 0 else contact_stiffness(self)

    @cached_property
    def radial_stiffness(self) -> float:
        """k_c = K_n cos^(n+1) α (N/m^n): radial force per radial deflection^n of one element."""
        return self.normal_stiffness * math.cos(self.contact_angle) ** (self.exponent + 1.0)

    def cage_speed(self, omega: float) -> float:
        """ω_cage = ω/2 (1 − d cos α / D_p) (rad/s), inner ring at ω (rad/s), outer fixed."""
        return 0.5 * omega * (1.0 - self.gamma)

    def element_pass_frequency(self, omega: float) -> float:
        """The varying-compliance frequency Z·f_cage (Hz) at shaft speed ω (rad/s)."""
        return self.elements * abs(self.cage_speed(omega)) / (2.0 * math.pi)


# --------------------------------------------------------------------------
# contact stiffness from the geometry
# --------------------------------------------------------------------------


def _agm_elliptic(m: float) -> tuple[float, float]:
    """Complete elliptic integrals (K(m), E(m)), parameter m = e² in [0, 1), by the
    arithmetic-geometric mean (exact to rounding)."""
    a, b, c = 1.0, math.sqrt(1.0 - m), math.sqrt(m)
    total, power = 0.5 * c * c, 0.5
    for _ in range(40):  # quadratic convergence: 6 rounds for m < 1 - 1e-12
        if abs(c) <= 1e-15 * a:
            break
        a, b, c = 0.5 * (a + b), math.sqrt(a * b), 0.5 * (a - b)
        power *= 2.0
        total += power * c * c
    k = math.pi / (2.0 * a)
    return k, k * (1.0 - total)


def _ellipticity(ratio: float) -> tuple[float, float, float]:
    """Hertz point contact: (k = a/b, ℱ = K(e), ℰ = E(e)) for the curvature radius
    ratio R_y/R_x >= 1, from (k²ℰ − ℱ)/(ℱ − ℰ) = R_y/R_x, e² = 1 − 1/k² (bisection)."""
    if ratio < 1.0 + 1e-12:
        return 1.0, math.pi / 2, math.pi / 2
    lo, hi = 1.0, max(2.0, 2.0 * ratio)
    for _ in range(200):
        k = 0.5 * (lo + hi)
        kk, ee = _agm_elliptic(1.0 - 1.0 / (k * k))
        if (k * k * ee - kk) / (kk - ee) < ratio:
            lo = k
        else:
            hi = k
        if hi - lo < 1e-14 * k:
            break
    k = 0.5 * (lo + hi)
    kk, ee = _agm_elliptic(1.0 - 1.0 / (k * k))
    return k, kk, ee


def hertz_point_stiffness(rx: float, ry: float, e_prime: float) -> float:
    """Hertz point-contact stiffness K (N/m^1.5), Q = K δ^1.5, of two bodies with the
    effective curvature radii rx, ry (m, > 0) in the two principal planes and
    E' = E/(1 − ν²) (Pa, both bodies of the same material): Hamrock & Dowson's
    δ = ℱ [9/(2ℰR) (Q/(πkE'))²]^(1/3), 1/R = 1/rx + 1/ry, with exact k, ℱ, ℰ."""
    ratio = max(rx, ry) / min(rx, ry)
    k, kk, ee = _ellipticity(ratio)
    r = 1.0 / (1.0 / rx + 1.0 / ry)
    return math.pi * k * e_prime * math.sqrt(2.0 * ee * r / (9.0 * kk**3))


def contact_stiffness(bearing: RollingBearing) -> float:
    """K_n (N/m^n) of one rolling element, inner and outer contacts in series
    (Harris & Kotzalas): Hertz point contacts for a ball, Palmgren's line contact
    for a roller. See the module docstring."""
    n = bearing.exponent
    if bearing.kind == "roller":
        per_contact = PALMGREN_ROLLER * 1e6 * bearing.roller_length ** (8.0 / 9.0)
        return per_contact / 2.0**n
    d, g = bearing.element_diameter, bearing.gamma
    e_prime = bearing.youngs_modulus / (1.0 - bearing.poisson_ratio**2)
    fi, fo = bearing.inner_conformity, bearing.outer_conformity
    k_inner = hertz_point_stiffness(0.5 * d * (1.0 - g), fi * d / (2.0 * fi - 1.0), e_prime)
    k_outer = hertz_point_stiffness(0.5 * d * (1.0 + g), fo * d / (2.0 * fo - 1.0), e_prime)
    return (k_inner ** (-1.0 / n) + k_outer ** (-1.0 / n)) ** (-n)


# --------------------------------------------------------------------------
# force and tangents
# --------------------------------------------------------------------------


class RollingState(NamedTuple):
    """Force on the journal and its tangents at one state (SI units)."""

    fx: float  # N
    fy: float  # N
    K: np.ndarray  # (2, 2) N/m, −∂F/∂q
    C: np.ndarray  # (2, 2) N·s/m, −∂F/∂q̇
    loaded: int  # elements with δ_j > 0
    q_max: float  # N, largest normal contact load max_j K_n (δ_j cos α)^n
    delta_max: float  # m, largest radial element deflection max_j δ_j (may be < 0)


def element_angles(bearing: RollingBearing, cage_angle: float) -> np.ndarray:
    """ψ_j = 2πj/Z + θ_cage (rad), j = 0..Z−1."""
    z = int(bearing.elements)
    return 2.0 * math.pi * np.arange(z) / z + cage_angle


def rolling_force(
    bearing: RollingBearing,
    x: float,
    y: float,
    vx: float = 0.0,
    vy: float = 0.0,
    cage_angle: float = 0.0,
) -> RollingState:
    """Force on the journal, exact tangents and diagnostics.

    Args:
        bearing: the bearing. x, y (m): journal centre relative to the bearing
            centre; vx, vy (m/s): its velocity; cage_angle: θ_cage (rad), the
            angle of element 0 from +x.

    Returns:
        :class:`RollingState`. K = Σ n k_c δ_j^(n−1) e_j e_jᵀ (+ nothing from the
        damping, whose magnitude c_d δ̇_j does not depend on q while δ_j > 0),
        C = Σ c_d e_j e_jᵀ, both over the loaded elements.
    """
    if not math.isfinite(x + y + vx + vy + cage_angle):
        for name, v in (("x", x), ("y", y), ("vx", vx), ("vy", vy), ("cage_angle", cage_angle)):
            if not math.isfinite(v):
                raise InputError(f"rolling bearing input {name} = {v!r} is not finite")
    # a plain loop: a bearing has tens of elements, where numpy's per-call cost dominates
    z = int(bearing.elements)
    n, kc, cd, c_r = (
        bearing.exponent,
        bearing.radial_stiffness,
        bearing.contact_damping,
        bearing.clearance,
    )
    step = 2.0 * math.pi / z
    fx = fy = kxx = kxy = kyy = cxx = cxy = cyy = 0.0
    loaded, d_max = 0, -math.inf
    cos, sin = math.cos, math.sin
    for j in range(z):
        psi = step * j + cage_angle
        c, s = cos(psi), sin(psi)
        d = x * c + y * s - c_r
        if d > d_max:
            d_max = d
        if d <= 0.0:
            continue
        loaded += 1
        dn1 = d ** (n - 1.0)
        mag = kc * dn1 * d
        if cd > 0.0:
            mag += cd * (vx * c + vy * s)
            cxx += c * c
            cxy += c * s
            cyy += s * s
        fx -= mag * c
        fy -= mag * s
        stiff = n * kc * dn1
        kxx += stiff * c * c
        kxy += stiff * c * s
        kyy += stiff * s * s
    q_max = 0.0
    if d_max > 0.0:
        q_max = bearing.normal_stiffness * (d_max * math.cos(bearing.contact_angle)) ** n
    return RollingState(
        fx=fx,
        fy=fy,
        K=np.array([[kxx, kxy], [kxy, kyy]]),
        C=np.array([[cd * cxx, cd * cxy], [cd * cxy, cd * cyy]]),
        loaded=loaded,
        q_max=q_max,
        delta_max=d_max,
    )


def load_distribution_integral(epsilon: float, exponent: float, n_points: int = 20001) -> float:
    """Harris's J_r(ε) = 1/(2π) ∫ [1 − (1 − cos ψ)/(2ε)]^n cos ψ dψ over the load
    zone (ε > 0, the load-zone parameter; 0.5 = zero clearance), by Simpson's rule
    on the load zone |ψ| <= ψ_l, cos ψ_l = 1 − 2ε (ε >= 1: the whole circle)."""
    if not epsilon > 0:
        raise InputError(f"load-zone parameter epsilon = {epsilon!r} must be > 0")
    psi_l = math.pi if epsilon >= 1.0 else math.acos(1.0 - 2.0 * epsilon)
    m = n_points if n_points % 2 else n_points + 1
    psi = np.linspace(-psi_l, psi_l, m)
    f = np.maximum(1.0 - (1.0 - np.cos(psi)) / (2.0 * epsilon), 0.0) ** exponent * np.cos(psi)
    w = np.ones(m)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    return float((psi[1] - psi[0]) / 3.0 * (w @ f)) / (2.0 * math.pi)


class RollingEquilibrium(NamedTuple):
    """Static equilibrium F(q) + W = 0 under the load W on the journal."""

    x0: float  # m
    y0: float  # m
    state: RollingState  # force and tangents there
    iterations: int


def static_equilibrium(
    bearing: RollingBearing,
    load: tuple[float, float],
    cage_angle: float = 0.0,
    tolerance: float = 1e-12,
) -> RollingEquilibrium:
    """The journal position where the bearing carries the load W (N) on the journal
    (F(q) = −W, velocities zero), at the cage angle θ_cage (rad).

    Newton's method on the exact tangent K with step halving on the residual,
    from the many-element estimate |q| = c_r + (|W| / (Z k_c J_r(0.5)))^(1/n) along W.
    ``tolerance`` is relative to |W|. Raises ConvergenceError if it fails.
    """
    wx, wy = float(load[0]), float(load[1])
    w = math.hypot(wx, wy)
    if not math.isfinite(w):
        raise InputError(f"static load {load!r} is not finite")
    if w == 0.0:
        st = rolling_force(bearing, 0.0, 0.0, cage_angle=cage_angle)
        if st.loaded == 0:
            return RollingEquilibrium(0.0, 0.0, st, 0)
    n, kc, z = bearing.exponent, bearing.radial_stiffness, int(bearing.elements)
    reach = bearing.clearance + (w / (z * kc * J_R_ZERO_CLEARANCE[bearing.kind])) ** (1.0 / n)
    q = np.array([wx, wy]) / max(w, 1e-300) * max(reach, 1e-9)
    scale = max(w, 1e-6)

    def residual(point):
        st = rolling_force(bearing, point[0], point[1], cage_angle=cage_angle)
        return st, np.array([st.fx + wx, st.fy + wy])

    st, r = residual(q)
    for it in range(1, 101):
        norm = float(np.hypot(*r))
        if norm <= tolerance * scale:
            return RollingEquilibrium(float(q[0]), float(q[1]), st, it - 1)
        try:
            dq = np.linalg.solve(st.K, r)  # F(q + dq) ≈ F − K dq = −W
        except np.linalg.LinAlgError:
            dq = np.array([wx, wy]) / scale * 1e-7
        t = 1.0
        for _ in range(40):
            st_new, r_new = residual(q + t * dq)
            if float(np.hypot(*r_new)) < norm:
                break
            t *= 0.5
        q, st, r = q + t * dq, st_new, r_new
    raise ConvergenceError(
        f"rolling bearing static equilibrium under the load {load!r} N did not converge "
        f"in 100 Newton iterations (residual {float(np.hypot(*r)):.3g} N)"
    )


__all__ = [
    "EXPONENTS",
    "J_R_ZERO_CLEARANCE",
    "RollingBearing",
    "RollingEquilibrium",
    "RollingState",
    "contact_stiffness",
    "element_angles",
    "hertz_point_stiffness",
    "load_distribution_integral",
    "rolling_force",
    "static_equilibrium",
]
