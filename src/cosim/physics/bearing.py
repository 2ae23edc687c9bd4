"""Short hydrodynamic journal bearing (Ocvirk / short-bearing theory, Gümbel conditions).

Frame and sign conventions (DESIGN.md §3.3, §6)
-----------------------------------------------
* x horizontal, y vertical up, z along the shaft; ψ is the angle around the
  bearing measured from +x towards +y.
* q = (x, y) is the journal centre relative to the bearing centre (m),
  q̇ = (vx, vy) its velocity (m/s); ω (rad/s) is the shaft speed, positive when
  the journal spins from +x towards +y. ω < 0 and ω = 0 (pure squeeze) are valid.
* The film force F = (Fx, Fy) (N) is the force of the oil film *on the journal*.
* K_ij = −∂F_i/∂q_j (N/m) and C_ij = −∂F_i/∂q̇_j (N·s/m), so that near a state
  F ≈ F0 − K Δq − C Δq̇.

Model
-----
Film thickness h = C − x cos ψ − y sin ψ; with g(ψ) = ω h_ψ + 2 h_t
= A sin ψ − B cos ψ, A = ωx − 2ẏ, B = ωy + 2ẋ, the short-bearing pressure is
p(ψ, z) = (3μ/h³)(z² − L²/4) g and only p > 0 is integrated (Gümbel). The
active arc {g < 0} is exactly half a turn. Integrating over z:

    F = −(μ R L³ / 2) ∫_{g<0} (−g) / h³ (cos ψ, sin ψ) dψ.

:func:`film_force` evaluates it in closed form: in the eccentricity frame
(θ = ψ − θ0, h = C(1 − ε cos θ)) the substitution of the "true anomaly" ν,
1 − ε cos θ = (1 − ε²)/(1 + ε cos ν), dθ = √(1 − ε²)/(1 + ε cos ν) dν, turns
every integrand sin^l θ cos^m θ /(1 − ε cos θ)^n with l + m = n − 1 into a
trigonometric polynomial in ν, integrated exactly between the arc ends. The
result has no 1/ε cancellation near the centre and is exact up to ε → 1.
The tangents are differentiated under the integral (the integrand vanishes at
the moving arc ends), so they are exact, not finite differences:

    C = μ R L³ ∫_{g<0} n nᵀ / h³ dψ,
    K = (μ R L³ / 2) ∫_{g<0} [ω n tᵀ / h³ + 3 (−g) n nᵀ / h⁴] dψ,

with n = (cos ψ, sin ψ), t = (−sin ψ, cos ψ).

Degenerate state: when g ≡ 0 (A = B = 0, e.g. q̇ = 0 at the bearing centre,
or a journal whirling at exactly ω/2) the force is zero and not differentiable
(the arc direction is undefined); the tangents returned are then the average
of the two half-turns, i.e. half the full-film integrals. At the centre this is
also the limit ε → 0 of the static coefficients for any load direction.

:func:`film_force_quadrature` evaluates the same integrals by composite
Gauss–Legendre quadrature (numpy); it is the independent check of the closed
form. :func:`static_equilibrium` solves the static position under a load of any
direction by dichotomy on the Ocvirk load capacity, as the paper does.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from cosim.errors import BearingContactError, InputError
from cosim.physics._jit import njit

__all__ = [
    "EPS_STATIC_MAX",
    "FilmState",
    "JournalBearing",
    "StaticSolution",
    "attitude_angle",
    "film_force",
    "film_force_quadrature",
    "linear_coefficients_load_frame",
    "ocvirk_load",
    "pressure_field",
    "static_equilibrium",
]

#: Largest eccentricity ratio :func:`static_equilibrium` accepts (-).
EPS_STATIC_MAX = 0.999

_PI = math.pi
_TWO_PI = 2.0 * math.pi
# status codes of the compiled closed form (_film_core)
_FILM_OK = 0
_FILM_BAD_POSITION = 1  # x or y not finite
_FILM_CONTACT = 2  # eps >= 1
_FILM_BAD_STATE = 3  # velocity or speed not finite
_FILM_NOT_FINITE = 4  # non-finite result (too close to the wall)
#: interior samples of the active arc used to bracket the pressure peak
_P_SAMPLES = 6


@dataclass(frozen=True)
class JournalBearing:
    """Plain cylindrical journal bearing, short-bearing theory.

    Attributes:
        diameter: journal (bore) diameter D, m; > 0.
        length: axial length L, m; > 0.
        clearance: radial clearance C, m; > 0.
        viscosity: dynamic viscosity μ of the oil, Pa·s; > 0.
    """

    diameter: float
    length: float
    clearance: float
    viscosity: float

    def __post_init__(self) -> None:
        units = {"diameter": "m", "length": "m", "clearance": "m, radial", "viscosity": "Pa·s"}
        for name, unit in units.items():
            value = getattr(self, name)
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise InputError(
                    f"bearing {name} must be a number in {unit}, got {value!r}"
                ) from None
            if not (math.isfinite(number) and number > 0.0):
                raise InputError(
                    f"bearing {name} = {value!r} is out of range: it must be a finite "
                    f"number > 0 ({unit})"
                )
            object.__setattr__(self, name, number)

    @property
    def radius(self) -> float:
        """Journal radius R = D/2, m."""
        return 0.5 * self.diameter

    @property
    def force_scale(self) -> float:
        """k = μ R L³ / (2 C³), N·s/m (film force = k × dimensionless integral × m/s)."""
        return self.viscosity * self.radius * self.length**3 / (2.0 * self.clearance**3)


class FilmState(NamedTuple):
    """Film force, exact tangents and diagnostics at one journal state.

    Fields are Python floats for a scalar state, or numpy arrays with the
    broadcast shape of the inputs for an array of states.

    Attributes:
        fx, fy: film force on the journal, N.
        kxx, kxy, kyx, kyy: stiffness K_ij = −∂F_i/∂q_j, N/m.
        cxx, cxy, cyx, cyy: damping C_ij = −∂F_i/∂q̇_j, N·s/m.
        eps: eccentricity ratio |q|/C, -.
        h_min: minimum film thickness C(1 − ε), m.
        p_max: peak film pressure (at z = 0), Pa.
    """

    fx: float
    fy: float
    kxx: float
    kxy: float
    kyx: float
    kyy: float
    cxx: float
    cxy: float
    cyx: float
    cyy: float
    eps: float
    h_min: float
    p_max: float

    @property
    def force(self) -> np.ndarray:
        """Film force (Fx, Fy), N, shape (..., 2)."""
        return np.stack(np.broadcast_arrays(self.fx, self.fy), axis=-1).astype(float)

    @property
    def K(self) -> np.ndarray:  # noqa: N802 - the textbook name
        """Stiffness matrix [[Kxx, Kxy], [Kyx, Kyy]], N/m, shape (..., 2, 2)."""
        return _mat(self.kxx, self.kxy, self.kyx, self.kyy)

    @property
    def C(self) -> np.ndarray:  # noqa: N802 - the textbook name
        """Damping matrix [[Cxx, Cxy], [Cyx, Cyy]], N·s/m, shape (..., 2, 2)."""
        return _mat(self.cxx, self.cxy, self.cyx, self.cyy)


def _mat(a11, a12, a21, a22) -> np.ndarray:
    rows = np.broadcast_arrays(a11, a12, a21, a22)
    out = np.stack(rows, axis=-1).astype(float)
    return out.reshape(out.shape[:-1] + (2, 2))


# --------------------------------------------------------------------------
# closed form: the hot path
# --------------------------------------------------------------------------


def contact_error(eps: float, clearance: float, model: str) -> BearingContactError:
    """The error raised when the journal reaches the wall (eps >= 1; clearance m) of the
    ``model`` film ("short" or "finite")."""
    return BearingContactError(
        f"journal touches the bearing wall: eccentricity ratio eps = {eps:.6g} >= 1 "
        f"(journal displacement {eps * clearance:.6g} m for a radial clearance of "
        f"{clearance:.6g} m); the {model}-bearing film model needs eps < 1"
    )


def non_finite_position_error(x: float, y: float) -> InputError:
    """The error raised for a journal position (m) that is not finite."""
    return InputError(f"journal position must be finite, got x = {x!r}, y = {y!r} (m)")


def non_finite_state_error(vx: float, vy: float, omega: float) -> InputError:
    """The error raised for journal velocities (m/s) or a speed (rad/s) not finite."""
    return InputError(
        f"journal state must be finite, got vx = {vx!r}, vy = {vy!r} (m/s), "
        f"omega = {omega!r} (rad/s)"
    )


@njit
def _norm(x, y):
    """√(x² + y²): the same bits compiled and in Python (math.hypot is not: numba
    calls the C library's, CPython has its own, and they differ in the last bit
    now and then); math.hypot where the squares overflow or underflow, or for
    NaN and infinite inputs."""
    r = math.sqrt(x * x + y * y)
    if r != r or r == math.inf or (r < 1e-150 and (x != 0.0 or y != 0.0)):
        return math.hypot(x, y)
    return r


@njit
def _film_failure(status, eps):
    nan = math.nan
    return (status, nan, nan, nan, nan, nan, nan, nan, nan, nan, eps, nan, nan)


@njit
def _film_core(radius, length, clearance, mu, x, y, vx, vy, omega, peak_pressure):
    """Closed-form film force and tangents for one state (floats only; compiled).

    Returns (status, fx, fy, kxx, kxy, kyx, kyy, cxx, cxy, cyy, eps, h_min,
    p_max); K is not symmetric, C is (cyx = cxy). status is _FILM_OK or one
    of the _FILM_* failure codes, which :func:`_film_error` turns into the
    user error; the numbers are then NaN except eps.
    """
    e = _norm(x, y)
    eps = e / clearance
    if not eps < 1.0:
        if eps != eps:
            return _film_failure(_FILM_BAD_POSITION, eps)
        return _film_failure(_FILM_CONTACT, eps)
    if e > 0.0:
        c0 = x / e
        s0 = y / e
    else:
        c0 = 1.0
        s0 = 0.0
    big_a = omega * x - 2.0 * vy
    big_b = omega * y + 2.0 * vx
    # g = a sin(theta) - b cos(theta) in the eccentricity frame (theta = psi - theta0)
    a = big_a * c0 + big_b * s0
    b = big_b * c0 - big_a * s0
    gmag = _norm(a, b)
    if not math.isfinite(gmag):
        return _film_failure(_FILM_BAD_STATE, eps)
    r2 = (1.0 - eps) * (1.0 + eps)
    r = math.sqrt(r2)
    e2 = eps * eps
    if gmag > 0.0:
        # active arc theta in (theta1, theta1 + pi), -g = G sin(theta - theta1);
        # end point (cos, sin) = (a, b)/G, start point its opposite.
        ca = a / gmag
        sa = b / gmag
        d1 = 1.0 + eps * ca
        d2 = 1.0 - eps * ca
        c1 = (-ca - eps) / d1
        s1 = -r * sa / d1
        c2 = (ca - eps) / d2
        s2 = r * sa / d2
        dnu = math.atan2(s2 * c1 - c2 * s1, c1 * c2 + s1 * s2)
        if dnu < 0.0:
            dnu += _TWO_PI
        t_c = s2 - s1
        t_s = c1 - c2
        dsc = s2 * c2 - s1 * c1
        t_cc = 0.5 * (dnu + dsc)
        t_ss = 0.5 * (dnu - dsc)
        t_sc = 0.5 * (s2 * s2 - s1 * s1)
        t_ssc = (s2 * s2 * s2 - s1 * s1 * s1) / 3.0
        t_scc = (c1 * c1 * c1 - c2 * c2 * c2) / 3.0
        t_ccc = t_c - t_ssc
        t_sss = t_s - t_scc
    else:
        # g == 0: mean of the two half-turns (half the full-circle integrals)
        dnu = _PI
        t_c = t_s = t_sc = t_ssc = t_scc = t_ccc = t_sss = 0.0
        t_cc = t_ss = 0.5 * _PI
    # I_n^{lm} = integral over the arc of sin^l cos^m / (1 - eps cos)^n d(theta)
    f3 = 1.0 / (r2 * r2 * r)
    f4 = f3 / r2
    i3cc = f3 * (t_cc + 2.0 * eps * t_c + e2 * dnu)
    i3sc = f3 * r * (t_sc + eps * t_s)
    i3ss = f3 * r2 * t_ss
    i4ccc = f4 * (t_ccc + 3.0 * eps * t_cc + 3.0 * e2 * t_c + e2 * eps * dnu)
    i4scc = f4 * r * (t_scc + 2.0 * eps * t_sc + e2 * t_s)
    i4ssc = f4 * r2 * (t_ssc + eps * t_ss)
    i4sss = f4 * r2 * r * t_sss

    k = mu * radius * length * length * length / (2.0 * clearance * clearance * clearance)
    # local frame (e_r along q, e_t = e_r rotated by +90 deg)
    fr = -k * (b * i3cc - a * i3sc)
    ft = -k * (b * i3sc - a * i3ss)
    k2 = 2.0 * k
    crr = k2 * i3cc
    crt = k2 * i3sc
    ctt = k2 * i3ss
    kw = k * omega
    k3 = 3.0 * k / clearance
    q_rt = k3 * (b * i4scc - a * i4ssc)
    krr = -kw * i3sc + k3 * (b * i4ccc - a * i4scc)
    krt = kw * i3cc + q_rt
    ktr = -kw * i3ss + q_rt
    ktt = kw * i3sc + k3 * (b * i4ssc - a * i4sss)

    # rotate to (x, y): v = R v_loc, M = R M_loc R^T
    fx = c0 * fr - s0 * ft
    fy = s0 * fr + c0 * ft
    u11 = c0 * krr - s0 * ktr
    u12 = c0 * krt - s0 * ktt
    u21 = s0 * krr + c0 * ktr
    u22 = s0 * krt + c0 * ktt
    kxx = u11 * c0 - u12 * s0
    kxy = u11 * s0 + u12 * c0
    kyx = u21 * c0 - u22 * s0
    kyy = u21 * s0 + u22 * c0
    cc = c0 * c0
    ss = s0 * s0
    cs = c0 * s0
    cxx = crr * cc - 2.0 * crt * cs + ctt * ss
    cxy = (crr - ctt) * cs + crt * (cc - ss)
    cyy = crr * ss + 2.0 * crt * cs + ctt * cc

    if not peak_pressure:
        p_max = math.nan  # not asked for: the hot path skips the 1-D search
    elif gmag > 0.0:
        p_max = _peak_pressure(eps, r, -ca, -sa, c1, s1, dnu)
        p_max *= (
            0.75 * mu * length * length * gmag / (clearance * clearance * clearance * r2 * r2 * r2)
        )
    else:
        p_max = 0.0

    check = fx + fy + kxx + kxy + kyx + kyy + cxx + cxy + cyy
    if peak_pressure:
        check += p_max
    if not math.isfinite(check):
        return _film_failure(_FILM_NOT_FINITE, eps)
    return (_FILM_OK, fx, fy, kxx, kxy, kyx, kyy, cxx, cxy, cyy, eps, clearance - e, p_max)


def _film_error(status: int, eps: float, clearance: float, x, y, vx, vy, omega) -> Exception:
    """The user error for a failure code of :func:`_film_core` (messages as always)."""
    if status == _FILM_BAD_POSITION:
        return non_finite_position_error(x, y)
    if status == _FILM_CONTACT:
        return contact_error(eps, clearance, "short")
    if status == _FILM_BAD_STATE:
        return non_finite_state_error(vx, vy, omega)
    return BearingContactError(
        f"film force is not finite at eps = {eps:.17g} (radial clearance {clearance:.6g} m); "
        "the journal is too close to the bearing wall"
    )


def film_values(
    bearing: JournalBearing,
    x: float,
    y: float,
    vx: float,
    vy: float,
    omega: float,
    peak_pressure: bool = False,
) -> tuple[float, ...]:
    """:func:`film_force` for Python floats, as a plain tuple in FilmState order
    (fx, fy, kxx, kxy, kyx, kyy, cxx, cxy, cyx, cyy, eps, h_min, p_max):
    for hot paths (an FMU's evaluation), without the type dispatch.

    Raises what :func:`film_force` raises.
    """
    return _values(
        bearing.diameter * 0.5, bearing.length, bearing.clearance, bearing.viscosity,
        x, y, vx, vy, omega, peak_pressure,
    )  # fmt: skip


def film_values_function(bearing: JournalBearing):
    """``values(x, y, vx, vy, omega, peak_pressure=False)``: :func:`film_values` of
    ``bearing`` with its geometry bound once (an FMU evaluates one bearing many times).

    Args: x, y (m), vx, vy (m/s), omega (rad/s). Returns the FilmState tuple
    (N, N/m, N·s/m, -, m, Pa); raises what :func:`film_force` raises.
    """
    radius, length = bearing.diameter * 0.5, bearing.length
    clearance, mu = bearing.clearance, bearing.viscosity

    def values(x, y, vx, vy, omega, peak_pressure=False):
        return _values(radius, length, clearance, mu, x, y, vx, vy, omega, peak_pressure)

    return values


def _values(radius, length, clearance, mu, x, y, vx, vy, omega, peak_pressure):
    """The FilmState fields of :func:`_film_core`, or its error raised."""
    r = _film_core(radius, length, clearance, mu, x, y, vx, vy, omega, peak_pressure)
    if r[0] != _FILM_OK:
        raise _film_error(r[0], r[10], clearance, x, y, vx, vy, omega)
    _, fx, fy, kxx, kxy, kyx, kyy, cxx, cxy, cyy, eps, h_min, p_max = r
    return fx, fy, kxx, kxy, kyx, kyy, cxx, cxy, cxy, cyy, eps, h_min, p_max


def _kernel(
    radius: float,
    length: float,
    clearance: float,
    mu: float,
    x: float,
    y: float,
    vx: float,
    vy: float,
    omega: float,
    peak_pressure: bool = True,
) -> FilmState:
    """Closed-form film force and tangents for one state (floats only).

    Raises:
        BearingContactError: eps >= 1 or a non-finite result near the wall.
        InputError: non-finite state.
    """
    return FilmState(*_values(radius, length, clearance, mu, x, y, vx, vy, omega, peak_pressure))


@njit
def _film_bearings(params, q, qdot, out):
    """Film force and tangents of several bearings at once (compiled).

    Args:
        params: (nb, 5) rows (radius m, length m, clearance m, viscosity Pa·s,
            speed rad/s). q, qdot: (nb, 2) journal positions (m) and
            velocities (m/s). out: (nb, 10) filled with Fx, Fy, Kxx, Kxy,
            Kyx, Kyy, Cxx, Cxy, Cyx, Cyy per bearing (N, N/m, N·s/m).

    Returns:
        (status, b): _FILM_OK and -1, or the failure code of the first
        failing bearing b (its row of ``out`` is then undefined).
    """
    for b in range(params.shape[0]):
        r = _film_core(
            params[b, 0], params[b, 1], params[b, 2], params[b, 3],
            q[b, 0], q[b, 1], qdot[b, 0], qdot[b, 1], params[b, 4], False,
        )  # fmt: skip
        if r[0] != _FILM_OK:
            return r[0], b
        out[b, 0] = r[1]
        out[b, 1] = r[2]
        out[b, 2] = r[3]
        out[b, 3] = r[4]
        out[b, 4] = r[5]
        out[b, 5] = r[6]
        out[b, 6] = r[7]
        out[b, 7] = r[8]
        out[b, 8] = r[8]
        out[b, 9] = r[9]
    return _FILM_OK, -1


@njit
def _peak_pressure(eps, r, ct1, st1, c1, s1, dnu):
    """max over the active arc of P(ν) = (1 + ε cos ν)² (α sin ν − γ cos ν − γ ε).

    P is sin(θ − θ1)/(1 − ε cos θ)³ × (1 − ε²)³ written in the ν variable;
    (ct1, st1) = (cos θ1, sin θ1) is the arc start, (c1, s1) = (cos ν1, sin ν1),
    dnu the arc length in ν. P can have two maxima on the arc (film active on
    the thick side at high ε), so the arc is sampled, then every sampled local
    maximum is refined by safeguarded Newton on P' = (1 + ε cos ν) Q(ν).
    """
    alpha = r * ct1
    gamma = st1
    ge = gamma * eps
    n = _P_SAMPLES
    step = dnu / n
    cd = math.cos(step)
    sd = math.sin(step)
    c = c1
    s = s1
    vals = [0.0] * (n + 1)
    for i in range(1, n):
        c, s = c * cd - s * sd, s * cd + c * sd
        w = 1.0 + eps * c
        vals[i] = w * w * (alpha * s - gamma * c - ge)
    nu1 = math.atan2(s1, c1)
    ea = eps * alpha
    eg = eps * gamma
    e2g = 2.0 * eps * ge + gamma
    b1 = (2.0 * eps * eps + 1.0) * gamma
    best = 0.0
    tol = 1e-4 * step
    for k in range(1, n):
        vm = vals[k - 1]
        v0 = vals[k]
        vp = vals[k + 1]
        if v0 < vm or v0 < vp:
            continue
        if v0 > best:
            best = v0
        lo = (k - 1) * step
        hi = (k + 1) * step
        curv = vm - 2.0 * v0 + vp
        t = k * step
        if curv < 0.0:
            t += 0.5 * step * (vm - vp) / curv
        dt = 0.0  # set (and only read) when dq < 0
        for _ in range(60):
            nu = nu1 + t
            c = math.cos(nu)
            s = math.sin(nu)
            q = (ea * (c * c - 2.0 * s * s) + 3.0 * eg * s * c) + e2g * s + alpha * c
            dq = -6.0 * ea * s * c + 3.0 * eg * (c * c - s * s) + b1 * c - alpha * s
            if dq < 0.0:
                dt = -q / dq
                if -tol < dt < tol:
                    # quadratic convergence: t + dt is within O(dt^2) of the peak
                    # abscissa, so P(t + dt) is within O(dt^4) ~ 1e-16 of the peak
                    # (lengths relative to the sample step, the scale of P)
                    nu = nu1 + t + dt
                    c = math.cos(nu)
                    s = math.sin(nu)
                    break
            if q > 0.0:
                lo = t
            else:
                hi = t
            if dq < 0.0 and lo < t + dt < hi:
                t += dt
            else:
                t = 0.5 * (lo + hi)
            if hi - lo < 1e-9 * tol:
                nu = nu1 + t
                c = math.cos(nu)
                s = math.sin(nu)
                break
        w = 1.0 + eps * c
        val = w * w * (alpha * s - gamma * c - ge)
        if val > best:
            best = val
    return best


_SCALAR_TYPES = (float, int, np.float64)  # exact types (bool excluded)


def _is_scalar(v: object) -> bool:
    return type(v) in _SCALAR_TYPES or (
        isinstance(v, (float, int, np.floating, np.integer)) and not isinstance(v, (bool, np.bool_))
    )


def film_force(
    bearing: JournalBearing,
    x: float | np.ndarray,
    y: float | np.ndarray,
    vx: float | np.ndarray,
    vy: float | np.ndarray,
    omega: float | np.ndarray,
    *,
    peak_pressure: bool = True,
) -> FilmState:
    """Closed-form short-bearing film force on the journal, exact tangents, diagnostics.

    Args:
        bearing: the bearing geometry and oil.
        x, y: journal centre relative to the bearing centre, m.
        vx, vy: journal centre velocity, m/s.
        omega: shaft speed, rad/s (> 0 spins from +x towards +y; 0 = pure squeeze).
        peak_pressure: compute p_max (a 1-D search, about half the cost of a
            call); with False, p_max is NaN — for time-stepping hot paths.

    Scalars (Python or numpy floats) take the fast path (a few µs); numpy
    arrays broadcast together and return a :class:`FilmState` of arrays.

    Returns:
        :class:`FilmState` — force (N), K (N/m), C (N·s/m), eps (-), h_min (m),
        p_max (Pa).

    Raises:
        BearingContactError: eps = |q|/C >= 1 (the journal touches the wall).
        InputError: non-finite state.
    """
    if all(map(_is_scalar, (x, y, vx, vy, omega))):
        return _kernel(
            bearing.diameter * 0.5,
            bearing.length,
            bearing.clearance,
            bearing.viscosity,
            float(x),
            float(y),
            float(vx),
            float(vy),
            float(omega),
            peak_pressure,
        )
    return _vectorised(_kernel, bearing, x, y, vx, vy, omega)


def _vectorised(fn, bearing: JournalBearing, *args) -> FilmState:
    arrays = np.broadcast_arrays(*[np.asarray(a, dtype=float) for a in args])
    shape = arrays[0].shape
    out = np.empty((len(FilmState._fields),) + shape)
    consts = (bearing.diameter * 0.5, bearing.length, bearing.clearance, bearing.viscosity)
    for idx in np.ndindex(shape):
        out[(slice(None),) + idx] = fn(*consts, *(float(a[idx]) for a in arrays))
    if shape == ():
        return FilmState(*(float(v) for v in out))
    return FilmState(*out)


# --------------------------------------------------------------------------
# independent quadrature
# --------------------------------------------------------------------------


def film_force_quadrature(
    bearing: JournalBearing,
    x: float | np.ndarray,
    y: float | np.ndarray,
    vx: float | np.ndarray,
    vy: float | np.ndarray,
    omega: float | np.ndarray,
    n: int = 24,
    panels: int = 48,
) -> FilmState:
    """Same quantities as :func:`film_force`, by composite Gauss–Legendre quadrature.

    The active arc {g(ψ) < 0} is located from g = A sin ψ − B cos ψ and split
    into ``panels`` equal panels of ``n`` Gauss points each; the integrands of
    F, K and C (DESIGN §3.3) are evaluated directly in ψ, in the (x, y) frame.
    The peak pressure is found by dense sampling then bounded Brent
    refinement. This is the independent check of the closed form (numpy, slow).

    Args:
        bearing: the bearing.
        x, y: journal centre, m. vx, vy: its velocity, m/s.
        omega: shaft speed, rad/s.
        n: Gauss points per panel. panels: number of panels over the half-turn.

    Returns:
        :class:`FilmState` (N, N/m, N·s/m, -, m, Pa).
    """
    if n < 1 or panels < 1:
        raise InputError(f"quadrature needs n >= 1 and panels >= 1, got n={n}, panels={panels}")

    def scalar(radius, length, clearance, mu, *state):
        return _quadrature_scalar(radius, length, clearance, mu, *state, n=n, panels=panels)

    args = (x, y, vx, vy, omega)
    if all(_is_scalar(a) for a in args):
        return scalar(
            bearing.diameter * 0.5,
            bearing.length,
            bearing.clearance,
            bearing.viscosity,
            *(float(a) for a in args),
        )
    return _vectorised(scalar, bearing, *args)


def _quadrature_scalar(radius, length, clearance, mu, x, y, vx, vy, omega, *, n, panels):
    from scipy.optimize import minimize_scalar

    e = math.hypot(x, y)
    eps = e / clearance
    if not eps < 1.0:
        if eps != eps:
            raise non_finite_position_error(x, y)
        raise contact_error(eps, clearance, "short")
    big_a = omega * x - 2.0 * vy
    big_b = omega * y + 2.0 * vx
    if not math.isfinite(big_a + big_b):
        raise InputError("journal state must be finite")
    gnorm = math.hypot(big_a, big_b)
    if gnorm > 0.0:
        # g = G sin(psi - beta), negative on (beta + pi, beta + 2 pi)
        start = math.atan2(big_b, big_a) + _PI
        edges = start + _PI * np.arange(panels + 1) / panels
        weight = 1.0
    else:
        edges = _TWO_PI * np.arange(2 * panels + 1) / (2 * panels)
        weight = 0.5
    xg, wg = np.polynomial.legendre.leggauss(n)
    half = 0.5 * (edges[1:] - edges[:-1])
    mid = 0.5 * (edges[1:] + edges[:-1])
    psi = (mid[:, None] + half[:, None] * xg[None, :]).ravel()
    w = (half[:, None] * wg[None, :]).ravel() * weight
    cp = np.cos(psi)
    sp = np.sin(psi)
    h = clearance - x * cp - y * sp
    neg_g = np.maximum(-(big_a * sp - big_b * cp), 0.0)
    kp = 0.5 * mu * radius * length**3
    nvec = np.stack([cp, sp])
    tvec = np.stack([-sp, cp])
    fvec = -kp * (nvec * (w * neg_g / h**3)).sum(axis=1)
    cmat = 2.0 * kp * np.einsum("ik,jk,k->ij", nvec, nvec, w / h**3)
    kmat = kp * (
        omega * np.einsum("ik,jk,k->ij", nvec, tvec, w / h**3)
        + 3.0 * np.einsum("ik,jk,k->ij", nvec, nvec, w * neg_g / h**4)
    )
    if gnorm > 0.0:

        def pressure(p):
            hh = clearance - x * math.cos(p) - y * math.sin(p)
            gg = big_a * math.sin(p) - big_b * math.cos(p)
            return 0.75 * mu * length**2 * max(-gg, 0.0) / hh**3

        grid = start + _PI * np.linspace(0.0, 1.0, 2001)
        hg = clearance - x * np.cos(grid) - y * np.sin(grid)
        pg = 0.75 * mu * length**2 * np.maximum(-(big_a * np.sin(grid) - big_b * np.cos(grid)), 0)
        pg = pg / hg**3
        i = int(np.argmax(pg))
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
        res = minimize_scalar(
            lambda p: -pressure(p), bounds=(lo, hi), method="bounded", options={"xatol": 1e-12}
        )
        p_max = max(float(pg[i]), -float(res.fun))
    else:
        p_max = 0.0
    return FilmState(
        float(fvec[0]),
        float(fvec[1]),
        float(kmat[0, 0]),
        float(kmat[0, 1]),
        float(kmat[1, 0]),
        float(kmat[1, 1]),
        float(cmat[0, 0]),
        float(cmat[0, 1]),
        float(cmat[1, 0]),
        float(cmat[1, 1]),
        eps,
        clearance - e,
        p_max,
    )


def pressure_field(
    bearing: JournalBearing,
    x: float,
    y: float,
    vx: float,
    vy: float,
    omega: float,
    psi: np.ndarray,
    z: np.ndarray,
) -> np.ndarray:
    """Film pressure p(ψ, z) with Gümbel conditions (negative values set to 0), Pa.

    Args:
        bearing: the bearing. x, y: journal centre, m. vx, vy: velocity, m/s.
        omega: shaft speed, rad/s.
        psi: angles around the bearing, rad, shape (m,).
        z: axial positions in [−L/2, L/2], m, shape (k,).

    Returns:
        array of shape (k, m): pressure at (z_i, ψ_j), Pa.
    """
    psi = np.asarray(psi, dtype=float)
    z = np.asarray(z, dtype=float)
    eps = math.hypot(x, y) / bearing.clearance
    if not eps < 1.0:
        raise contact_error(eps, bearing.clearance, "short")
    h = bearing.clearance - x * np.cos(psi) - y * np.sin(psi)
    g = (omega * x - 2.0 * vy) * np.sin(psi) - (omega * y + 2.0 * vx) * np.cos(psi)
    p = 3.0 * bearing.viscosity / h**3 * (z[:, None] ** 2 - 0.25 * bearing.length**2) * g
    return np.maximum(p, 0.0)


# --------------------------------------------------------------------------
# static equilibrium and textbook coefficients
# --------------------------------------------------------------------------


def _ocvirk_shape(eps: float) -> float:
    r2 = (1.0 - eps) * (1.0 + eps)
    return eps / (r2 * r2) * math.sqrt(16.0 * eps * eps + _PI * _PI * r2)


def ocvirk_load(bearing: JournalBearing, eps: float, omega: float) -> float:
    """Ocvirk static load capacity W = μ|ω|RL³/(4C²)·ε/(1−ε²)²·√(16ε² + π²(1−ε²)), N.

    Args:
        bearing: the bearing. eps: eccentricity ratio in [0, 1), -.
        omega: shaft speed, rad/s (its sign does not matter).
    """
    if not 0.0 <= eps < 1.0:
        raise InputError(f"eccentricity ratio must be in [0, 1), got {eps!r}")
    b = bearing
    scale = b.viscosity * abs(omega) * b.radius * b.length**3 / (4.0 * b.clearance**2)
    return scale * _ocvirk_shape(eps)


def attitude_angle(eps: float) -> float:
    """Short-bearing static attitude angle φ, tan φ = π√(1−ε²)/(4ε), rad in (0, π/2].

    Args:
        eps: eccentricity ratio in [0, 1), -.
    """
    if not 0.0 <= eps < 1.0:
        raise InputError(f"eccentricity ratio must be in [0, 1), got {eps!r}")
    return math.atan2(_PI * math.sqrt((1.0 - eps) * (1.0 + eps)), 4.0 * eps)


@dataclass(frozen=True)
class StaticSolution:
    """Static equilibrium of the journal under a constant load.

    Attributes:
        eps: eccentricity ratio, -.
        attitude_angle: angle from the load line to the journal centre, rad,
            counter-clockwise positive (so it has the sign of omega;
            |attitude_angle| = atan(π√(1−ε²)/(4ε))).
        x0, y0: journal centre relative to the bearing centre, m.
        K: stiffness [[Kxx, Kxy], [Kyx, Kyy]] there, N/m.
        C: damping [[Cxx, Cxy], [Cyx, Cyy]] there, N·s/m.
        load: the applied load (Wx, Wy) on the journal, N.
        omega: shaft speed, rad/s.
        film: the full :class:`FilmState` at (x0, y0, 0, 0); its force is −load.
    """

    eps: float
    attitude_angle: float
    x0: float
    y0: float
    K: np.ndarray
    C: np.ndarray
    load: tuple[float, float]
    omega: float
    film: FilmState


def static_equilibrium(
    bearing: JournalBearing,
    load: Sequence[float],
    omega: float,
    eps_max: float = EPS_STATIC_MAX,
) -> StaticSolution:
    """Static position and 8 linear coefficients under a constant external load.

    The eccentricity ratio solves W(ε) = |load| (Ocvirk load capacity, see
    :func:`ocvirk_load`) by dichotomy; the journal centre lies at ε·C from the
    bearing centre, rotated from the load direction by the attitude angle in
    the sense of rotation. K and C are the exact tangents of :func:`film_force`
    there, whose force equals −load.

    Args:
        bearing: the bearing.
        load: external static load (Wx, Wy) acting on the journal, N, any direction.
        omega: shaft speed, rad/s, either sign.
        eps_max: largest accepted eccentricity ratio, -.

    Raises:
        InputError: non-finite load or speed, zero speed with a non-zero load.
        BearingContactError: the load needs eps >= eps_max.
    """
    wx, wy, omega, w = static_load_and_speed(load, omega, "short bearing")
    sense = 1.0 if omega >= 0.0 else -1.0
    if w == 0.0:
        phi = sense * 0.5 * _PI
        film = film_force(bearing, 0.0, 0.0, 0.0, 0.0, omega)
        return StaticSolution(0.0, phi, 0.0, 0.0, film.K, film.C, (wx, wy), omega, film)
    b = bearing
    scale = b.viscosity * abs(omega) * b.radius * b.length**3 / (4.0 * b.clearance**2)
    target = w / scale
    if target >= _ocvirk_shape(eps_max):
        raise BearingContactError(
            f"the bearing cannot carry a load of {w:.6g} N at {omega:.6g} rad/s: it would "
            f"need an eccentricity ratio above {eps_max} (capacity at eps = {eps_max}: "
            f"{scale * _ocvirk_shape(eps_max):.6g} N; clearance {b.clearance:.6g} m)"
        )
    eps = increasing_root(_ocvirk_shape, target, eps_max)
    phi = sense * attitude_angle(eps)
    x0, y0 = journal_position(eps, phi, (wx, wy), b.clearance)
    film = film_force(b, x0, y0, 0.0, 0.0, omega)
    return StaticSolution(eps, phi, x0, y0, film.K, film.C, (wx, wy), omega, film)


def static_load_and_speed(
    load: Sequence[float], omega: float, what: str
) -> tuple[float, float, float, float]:
    """The checked arguments of a static-equilibrium search: (Wx, Wy) N, omega rad/s, |W| N.

    Args:
        load: external static load (Wx, Wy) on the journal, N.
        omega: shaft speed, rad/s.
        what: the bearing model, for the message on a load without speed.

    Raises:
        InputError: a load that is not a pair of finite numbers, a non-finite
            speed, or a non-zero load at zero speed (no film carries it).
    """
    try:
        wx, wy = (float(v) for v in load)
    except (TypeError, ValueError):
        raise InputError(f"load must be a pair (Wx, Wy) of numbers in N, got {load!r}") from None
    omega = float(omega)
    if not (math.isfinite(wx) and math.isfinite(wy)):
        raise InputError(f"load must be finite, got ({wx!r}, {wy!r}) N")
    if not math.isfinite(omega):
        raise InputError(f"shaft speed must be finite, got {omega!r} rad/s")
    w = math.hypot(wx, wy)
    if w != 0.0 and omega == 0.0:
        raise InputError(
            f"a non-zero static load ({w:.6g} N) needs a non-zero shaft speed: a "
            f"non-rotating {what} carries no static load"
        )
    return wx, wy, omega, w


def increasing_root(f, target: float, hi: float) -> float:
    """ε in [0, hi] with f(ε) = target for an increasing f, by dichotomy to machine
    precision (halving until the midpoint is an end; at most 200 halvings): the end
    whose f is the closer to target. No scipy.optimize: its _uarray module crashes C
    hosts of the FMUs at exit (cosim.fmi.build.FMU_FORBIDDEN_MODULES).

    Args:
        f: the increasing function of ε; target: its value sought, f(0) <= target < f(hi).
    """
    lo = 0.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if f(mid) < target:
            lo = mid
        else:
            hi = mid
    return lo if abs(f(lo) - target) <= abs(f(hi) - target) else hi


def journal_position(
    eps: float, phi: float, load: tuple[float, float], clearance: float
) -> tuple[float, float]:
    """(x0, y0), m: the journal centre at ε·C from the bearing centre, turned from the
    load direction (Wx, Wy) by the attitude angle phi (rad, counter-clockwise)."""
    angle = math.atan2(load[1], load[0]) + phi
    return eps * clearance * math.cos(angle), eps * clearance * math.sin(angle)


def linear_coefficients_load_frame(eps: float) -> tuple[np.ndarray, np.ndarray]:
    """Textbook short-bearing (π-film) coefficients, non-dimensional, load frame.

    Friswell et al., *Dynamics of Rotating Machines* (2010) §5.5 (also Childs;
    Frêne et al.). Frame: the static load acts on the journal along −y and the
    journal spins from +x towards +y (ω > 0); then K = (W/C)·a and
    C = (W/(C ω))·b with W the load (N), C the radial clearance (m).

    Args:
        eps: static eccentricity ratio in (0, 1), -.

    Returns:
        (a, b): 2×2 arrays [[a_xx, a_xy], [a_yx, a_yy]] and [[b_xx, ...]], -.
    """
    if not 0.0 < eps < 1.0:
        raise InputError(f"eccentricity ratio must be in (0, 1), got {eps!r}")
    e2 = eps * eps
    r2 = 1.0 - e2
    r = math.sqrt(r2)
    pi2 = _PI * _PI
    h0 = 1.0 / (pi2 * r2 + 16.0 * e2) ** 1.5
    a_uu = h0 * 4.0 * (pi2 * (2.0 - e2) + 16.0 * e2)
    a_uv = h0 * _PI * (pi2 * r2 * r2 - 16.0 * e2 * e2) / (eps * r)
    a_vu = -h0 * _PI * (pi2 * r2 * (1.0 + 2.0 * e2) + 32.0 * e2 * (1.0 + e2)) / (eps * r)
    a_vv = h0 * 4.0 * (pi2 * (1.0 + 2.0 * e2) + 32.0 * e2 * (1.0 + e2) / r2)
    b_uu = h0 * 2.0 * _PI * r * (pi2 * (1.0 + 2.0 * e2) - 16.0 * e2) / eps
    b_uv = -h0 * 8.0 * (pi2 * (1.0 + 2.0 * e2) - 16.0 * e2)
    b_vv = h0 * 2.0 * _PI * (pi2 * r2 * r2 + 48.0 * e2) / (eps * r)
    a = np.array([[a_uu, a_uv], [a_vu, a_vv]])
    bm = np.array([[b_uu, b_uv], [b_uv, b_vv]])
    return a, bm
