"""Spur gear pair: geometry, ISO 6336-1 mesh stiffness, Velex-Maatar thin-slice mesh.

SI units throughout (m, rad, N, N/m); ISO stiffnesses are *stored* in SI
(N/m per metre of face width = N/m²) and quoted in ISO units N/(mm·µm) in the
docs (1 N/(mm·µm) = 1e9 N/m²).

Frame and conventions (DESIGN §3.2, shared with the system assembly)
--------------------------------------------------------------------
x, y transverse, z along both shaft axes. Pinion centre O1 at the origin, gear
centre O2 at the operating centre distance ``a`` along c = (cos χ, sin χ)
(χ = centre-line angle). The pinion turns at +ω1 (from +x towards +y) and
drives; the gear turns at ω2 = −ω1 z1/z2. For χ = 0 the line of action is
n = (sin α_w, cos α_w), tangent to the pinion base circle at
T1 = r_b1 (cos α_w, −sin α_w) and to the gear base circle at
T2 = O2 + r_b2 (−cos α_w, sin α_w); for χ ≠ 0 everything is rotated by χ.
A point of the base plane is M = T1 + s n + z e_z, s measured from T1 along n
and z from the wheels' mid-plane. Contact runs from A (gear tip circle,
s_A = a sin α_w − √(r_a2² − r_b2²)) to E (pinion tip circle,
s_E = √(r_a1² − r_b1²)) at speed r_b1 ω1.

Mesh deflection at M (nodes' small displacements u, rotations θ):
δ = (u1 + θ1×O1M − u2 − θ2×O2M)·n − e(M) = V0·X + z V1·X − e(M), with
X = [pinion node 6 DOF | gear node 6 DOF] and V0, V1 from :func:`mesh_vectors`.
e > 0 means material removed (it reduces δ). Only δ > 0 carries load.

The mesh is cut into thin slices across the common face width; each slice is a
spring w = k0·Δl with k0 = c_γα/ε_α, so that the mesh stiffness averaged over a
mesh period is ISO 6336-1's c_γα·b exactly. Because V(M) = V0 + z V1 does not
depend on s for spur gears, the mesh tangent stiffness is the rank-2 matrix
K_gear = [V0 V1] S [V0 V1]ᵀ with the 2×2 S of :meth:`MeshModel.forces`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from cosim.errors import InputError
from cosim.physics._jit import njit

__all__ = [
    "ContactPoints",
    "MeshForces",
    "MeshModel",
    "QuasiStaticTE",
    "SpurGearPair",
    "ToothDeviations",
    "helical_frame",
    "helical_mesh_vectors",
    "involute",
    "line_of_action",
    "mesh_vectors",
]

#: ISO 6336-1 (method B) coefficients of q' (mm·µm/N) for the single stiffness.
ISO_Q_COEFFICIENTS = (
    0.04723,
    0.15551,
    0.25791,
    -0.00635,
    -0.11654,
    -0.00193,
    -0.24188,
    0.00529,
    0.00182,
)

#: 1 N/(mm·µm) in N/m² (stiffness per unit face width).
N_PER_MM_UM = 1.0e9

#: Deviation (m) given to helical slice points outside the zone of contact: they
#: never touch (and carry w = 0).
OUTSIDE_DEVIATION = 1.0


def involute(alpha):
    """Involute function inv α = tan α − α (α in rad; scalar or array)."""
    return np.tan(alpha) - alpha


def _positive(name, value, unit):
    if not (isinstance(value, (int, float, np.integer, np.floating)) and math.isfinite(value)):
        raise InputError(f"{name} must be a finite number ({unit}), got {value!r}")
    if value <= 0:
        raise InputError(f"{name} must be > 0 {unit}, got {value!r}")


def _non_negative(name, value, unit):
    if not (isinstance(value, (int, float, np.integer, np.floating)) and math.isfinite(value)):
        raise InputError(f"{name} must be a finite number ({unit}), got {value!r}")
    if value < 0:
        raise InputError(f"{name} must be >= 0 {unit}, got {value!r}")


@dataclass(frozen=True)
class SpurGearPair:
    """External spur gear pair (pinion 1 drives gear 2), paper Table 2 by default.

    Parameters
    ----------
    teeth_pinion, teeth_gear : int
        Numbers of teeth z1, z2 (>= 5).
    module : float
        Module m (m).
    pressure_angle : float
        Reference (basic rack) pressure angle α (rad), 0 < α < 45°.
    face_width_pinion, face_width_gear : float
        Face widths (m); the contact uses the common width b = min of the two,
        centred on the wheels' common mid-plane (z = 0).
    profile_shift_pinion, profile_shift_gear : float
        Profile shift coefficients x1, x2 (-).
    addendum_coefficient, dedendum_coefficient : float
        Basic rack addendum h_aP/m and dedendum h_fP/m (-), the same for both
        wheels. Tip radius r_a = r + (h_a* + x) m (no tip shortening), root radius
        r_f = r − (h_f* − x) m. The paper's Table 2 prints addendum 1.4 /
        dedendum 1.0, which makes each tip reach below the mating root; the
        default reads it as addendum 1.0 / dedendum 1.4 (DESIGN §5).
    centre_distance : float or None
        Operating centre distance a (m). Default: (z1+z2) m_t/2 + (x1+x2) m
        (0.366 m for the paper's pair). The operating pressure angle follows
        from cos α_w = (r_b1 + r_b2)/a, so a moved centre distance (shafts
        floating in their bearings) changes α_w, the path of contact and ε_α.

    helix_angle : float
        Reference helix angle β (rad), 0 <= β < 45°; 0 (the default) is a spur
        pair. When β ≠ 0, ``module`` and ``pressure_angle`` are the NORMAL module
        m_n and normal pressure angle α_n; the transverse values are
        m_t = m_n/cos β and tan α_t = tan α_n/cos β, addendum, dedendum and profile
        shifts stay in units of m_n (ISO 21771).
    hand : str
        "right" or "left": the helix hand of the DRIVING wheel (pinion 1); the
        driven wheel of an external pair has the other hand.

    Raises
    ------
    InputError
        Non-positive or non-finite sizes, a centre distance too small for the
        base circles or for the tip/root clearance, interference (path of
        contact beyond the base-circle tangency points) or a transverse contact
        ratio below 1 (helical pairs: a total contact ratio ε_α + ε_β below 1).
    """

    teeth_pinion: int = 26
    teeth_gear: int = 157
    module: float = 4.0e-3
    pressure_angle: float = math.radians(20.0)
    face_width_pinion: float = 0.050
    face_width_gear: float = 0.040
    profile_shift_pinion: float = 0.16
    profile_shift_gear: float = -0.16
    addendum_coefficient: float = 1.0
    dedendum_coefficient: float = 1.4
    centre_distance: float | None = None
    helix_angle: float = 0.0
    hand: str = "right"

    def __post_init__(self):
        for name in ("teeth_pinion", "teeth_gear"):
            z = getattr(self, name)
            if isinstance(z, bool) or not isinstance(z, (int, np.integer)) or z < 5:
                raise InputError(f"{name} must be an integer >= 5, got {z!r}")
            object.__setattr__(self, name, int(z))
        _positive("module", self.module, "m")
        _positive("pressure_angle", self.pressure_angle, "rad")
        if self.pressure_angle >= math.radians(45.0):
            raise InputError(
                f"pressure_angle must be in (0, 0.785) rad (0-45°); it is in radians, "
                f"got {self.pressure_angle!r}"
            )
        _positive("face_width_pinion", self.face_width_pinion, "m")
        _positive("face_width_gear", self.face_width_gear, "m")
        for name in ("profile_shift_pinion", "profile_shift_gear"):
            x = getattr(self, name)
            if not (isinstance(x, (int, float, np.integer, np.floating)) and math.isfinite(x)):
                raise InputError(f"{name} must be a finite number (-), got {x!r}")
            if abs(x) > 2.0:
                raise InputError(f"{name} must be in [-2, 2], got {x!r}")
        _non_negative("helix_angle", self.helix_angle, "rad")
        if self.helix_angle >= math.radians(45.0):
            raise InputError(
                f"helix_angle must be in [0, 0.785) rad (0-45°); it is in radians, "
                f"got {self.helix_angle!r}"
            )
        if self.hand not in ("right", "left"):
            raise InputError(f'hand must be "right" or "left", got {self.hand!r}')
        _positive("addendum_coefficient", self.addendum_coefficient, "(-)")
        _positive("dedendum_coefficient", self.dedendum_coefficient, "(-)")
        if self.centre_distance is None:
            object.__setattr__(self, "centre_distance", self.reference_centre_distance)
        _positive("centre_distance", self.centre_distance, "m")
        self._check_geometry()

    # ------------------------------------------------------------------ checks
    def _check_geometry(self):
        a = self.centre_distance
        rb_sum = self.base_radius_pinion + self.base_radius_gear
        if a <= rb_sum * (1.0 + 1e-12):
            raise InputError(
                f"centre_distance must be > r_b1 + r_b2 = {rb_sum:.6g} m (the base circles "
                f"must not touch), got {a!r} m"
            )
        for wheel, ra, rb in (
            ("pinion", self.tip_radius_pinion, self.base_radius_pinion),
            ("gear", self.tip_radius_gear, self.base_radius_gear),
        ):
            if ra <= rb:
                raise InputError(
                    f"{wheel} tip radius {ra:.6g} m must exceed its base radius {rb:.6g} m "
                    "(increase addendum_coefficient or profile shift)"
                )
        clear_1 = a - self.tip_radius_pinion - self.root_radius_gear
        clear_2 = a - self.tip_radius_gear - self.root_radius_pinion
        if min(clear_1, clear_2) < 0.0:
            raise InputError(
                "tip/root clearance is negative: the tip circle of one wheel reaches below the "
                f"root circle of the other (pinion tip-gear root {clear_1 * 1e3:.4g} mm, gear "
                f"tip-pinion root {clear_2 * 1e3:.4g} mm). Need a >= r_a + r_f of the mating "
                "wheel: reduce addendum_coefficient below dedendum_coefficient (paper Table 2 "
                "reads addendum 1.0, dedendum 1.4, DESIGN §5) or increase centre_distance"
            )
        s_a, s_e, t1t2 = self.path_start, self.path_end, self.base_plane_length
        if s_a <= 0.0 or s_e >= t1t2:
            raise InputError(
                "involute interference: the path of contact [s_A, s_E] = "
                f"[{s_a * 1e3:.4g}, {s_e * 1e3:.4g}] mm must lie inside the base-plane segment "
                f"T1T2 = [0, {t1t2 * 1e3:.4g}] mm; reduce addendum_coefficient or use profile "
                "shift"
            )
        eps = self.contact_ratio
        if self.is_helical:
            if self.total_contact_ratio < 1.0:
                raise InputError(
                    f"total contact ratio eps_alpha + eps_beta must be >= 1 (continuous "
                    f"meshing), got {eps:.4f} + {self.overlap_ratio:.4f}; increase the face "
                    "width, the helix angle or addendum_coefficient"
                )
        elif eps < 1.0:
            raise InputError(
                f"transverse contact ratio must be >= 1 (continuous meshing), got "
                f"{eps:.4f}; increase addendum_coefficient or reduce centre_distance"
            )

    # --------------------------------------------------------------- geometry
    @property
    def gear_ratio(self) -> float:
        """u = z2/z1 (-)."""
        return self.teeth_gear / self.teeth_pinion

    @property
    def reference_centre_distance(self) -> float:
        """(z1+z2) m/2 + (x1+x2) m (m): the default operating centre distance."""
        return (self.teeth_pinion + self.teeth_gear) * self.transverse_module / 2.0 + (
            self.profile_shift_pinion + self.profile_shift_gear
        ) * self.module

    @property
    def is_helical(self) -> bool:
        """True when helix_angle ≠ 0."""
        return self.helix_angle != 0.0

    @property
    def transverse_module(self) -> float:
        """m_t = m_n / cos β (m); exactly ``module`` for a spur pair."""
        if not self.is_helical:
            return self.module
        return self.module / math.cos(self.helix_angle)

    @property
    def transverse_pressure_angle(self) -> float:
        """α_t (rad), tan α_t = tan α_n / cos β; exactly ``pressure_angle`` for spur."""
        if not self.is_helical:
            return self.pressure_angle
        return math.atan(math.tan(self.pressure_angle) / math.cos(self.helix_angle))

    @property
    def base_helix_angle(self) -> float:
        """β_b (rad), tan β_b = tan β cos α_t: the contact lines' inclination on the base plane."""
        if not self.is_helical:
            return 0.0
        return math.atan(math.tan(self.helix_angle) * math.cos(self.transverse_pressure_angle))

    @property
    def overlap_ratio(self) -> float:
        """ε_β = b sin β / (π m_n) = b tan β_b / p_bt (-); 0 for spur."""
        return self.face_width * math.sin(self.helix_angle) / (math.pi * self.module)

    @property
    def total_contact_ratio(self) -> float:
        """ε_γ = ε_α + ε_β (-)."""
        return self.contact_ratio + self.overlap_ratio

    @property
    def helix_sign(self) -> int:
        """+1 for a right-hand driving wheel, −1 for left-hand."""
        return 1 if self.hand == "right" else -1

    @property
    def reference_radius_pinion(self) -> float:
        """r1 = z1 m_t/2 (m)."""
        return self.teeth_pinion * self.transverse_module / 2.0

    @property
    def reference_radius_gear(self) -> float:
        """r2 = z2 m_t/2 (m)."""
        return self.teeth_gear * self.transverse_module / 2.0

    @property
    def base_radius_pinion(self) -> float:
        """r_b1 = r1 cos α_t (m)."""
        return self.reference_radius_pinion * math.cos(self.transverse_pressure_angle)

    @property
    def base_radius_gear(self) -> float:
        """r_b2 = r2 cos α_t (m)."""
        return self.reference_radius_gear * math.cos(self.transverse_pressure_angle)

    @property
    def tip_radius_pinion(self) -> float:
        """r_a1 = r1 + (h_a* + x1) m (m)."""
        return (
            self.reference_radius_pinion
            + (self.addendum_coefficient + self.profile_shift_pinion) * self.module
        )

    @property
    def tip_radius_gear(self) -> float:
        """r_a2 = r2 + (h_a* + x2) m (m)."""
        return (
            self.reference_radius_gear
            + (self.addendum_coefficient + self.profile_shift_gear) * self.module
        )

    @property
    def root_radius_pinion(self) -> float:
        """r_f1 = r1 − (h_f* − x1) m (m)."""
        return (
            self.reference_radius_pinion
            - (self.dedendum_coefficient - self.profile_shift_pinion) * self.module
        )

    @property
    def root_radius_gear(self) -> float:
        """r_f2 = r2 − (h_f* − x2) m (m)."""
        return (
            self.reference_radius_gear
            - (self.dedendum_coefficient - self.profile_shift_gear) * self.module
        )

    @property
    def operating_pressure_angle(self) -> float:
        """α_w (rad) from cos α_w = (r_b1 + r_b2)/a."""
        return math.acos((self.base_radius_pinion + self.base_radius_gear) / self.centre_distance)

    @property
    def base_pitch(self) -> float:
        """p_bt = π m_t cos α_t (m), the transverse spacing of the contact lines on the
        base plane (p_b = π m cos α for spur)."""
        return math.pi * self.transverse_module * math.cos(self.transverse_pressure_angle)

    @property
    def base_plane_length(self) -> float:
        """|T1T2| = a sin α_w (m)."""
        return self.centre_distance * math.sin(self.operating_pressure_angle)

    @property
    def path_start(self) -> float:
        """s_A = a sin α_w − √(r_a2² − r_b2²) (m): start of active profile (gear tip)."""
        return self.base_plane_length - math.sqrt(
            self.tip_radius_gear**2 - self.base_radius_gear**2
        )

    @property
    def path_end(self) -> float:
        """s_E = √(r_a1² − r_b1²) (m): end of active profile (pinion tip)."""
        return math.sqrt(self.tip_radius_pinion**2 - self.base_radius_pinion**2)

    @property
    def path_length(self) -> float:
        """Length of path of contact g_α = s_E − s_A (m)."""
        return self.path_end - self.path_start

    @property
    def contact_ratio(self) -> float:
        """Transverse contact ratio ε_α = g_α / p_b (-)."""
        return self.path_length / self.base_pitch

    @property
    def face_width(self) -> float:
        """Common face width b = min(b1, b2) (m)."""
        return min(self.face_width_pinion, self.face_width_gear)

    def mesh_period(self, pinion_speed: float) -> float:
        """Mesh period T = 2π / (z1 |ω1|) (s) for a pinion speed ω1 (rad/s, ≠ 0)."""
        if not math.isfinite(pinion_speed) or pinion_speed == 0.0:
            raise InputError(
                f"pinion_speed must be a finite non-zero speed (rad/s), got {pinion_speed!r}"
            )
        return 2.0 * math.pi / (self.teeth_pinion * abs(pinion_speed))

    def with_centre_distance(self, centre_distance: float) -> SpurGearPair:
        """The same pair at another operating centre distance (m)."""
        return replace(self, centre_distance=centre_distance)

    # ----------------------------------------------------------- ISO 6336-1
    @property
    def theoretical_single_stiffness(self) -> float:
        """c'_th = 1/q' (N/m²; ISO unit N/(mm·µm) × 1e9), ISO 6336-1 method B.

        q' = C1 + C2/z_n1 + C3/z_n2 + C4 x1 + C5 x1/z_n1 + C6 x2 + C7 x2/z_n2
        + C8 x1² + C9 x2² (mm·µm/N), z_n = z for spur gears and the virtual
        number of teeth z_n = z / (cos²β_b cos β) (≈ z/cos³β) for helical ones.
        """
        c1, c2, c3, c4, c5, c6, c7, c8, c9 = ISO_Q_COEFFICIENTS
        z1, z2 = self.teeth_pinion, self.teeth_gear
        if self.is_helical:
            f = math.cos(self.base_helix_angle) ** 2 * math.cos(self.helix_angle)
            z1, z2 = z1 / f, z2 / f
        x1, x2 = self.profile_shift_pinion, self.profile_shift_gear
        q = (
            c1
            + c2 / z1
            + c3 / z2
            + c4 * x1
            + c5 * x1 / z1
            + c6 * x2
            + c7 * x2 / z2
            + c8 * x1**2
            + c9 * x2**2
        )
        return N_PER_MM_UM / q

    @property
    def basic_rack_factor(self) -> float:
        """C_B = [1 + 0.5(1.2 − h_fP/m)][1 − 0.02(20° − α_Pn)] (-), α_Pn in degrees."""
        return (1.0 + 0.5 * (1.2 - self.dedendum_coefficient)) * (
            1.0 - 0.02 * (20.0 - math.degrees(self.pressure_angle))
        )

    @property
    def single_stiffness(self) -> float:
        """c' = c'_th C_M C_R C_B cos β (N/m²), C_M = 0.8 (solid discs), C_R = 1.

        The ISO load correction for F_t/b < 100 N/mm is not applied; the cos β
        factor (ISO 6336-1 eq. for c') is applied only when β ≠ 0 (spur: exactly
        the former value).
        """
        c = self.theoretical_single_stiffness * 0.8 * 1.0 * self.basic_rack_factor
        if self.is_helical:
            c = c * math.cos(self.helix_angle)
        return c

    @property
    def mesh_stiffness(self) -> float:
        """c_γα = c'(0.75 ε_α + 0.25) (N/m², i.e. N/m per m of face width).

        ISO 6336-1 quotes it in N/(mm·µm); divide by 1e9.
        """
        return self.single_stiffness * (0.75 * self.contact_ratio + 0.25)

    @property
    def mean_mesh_stiffness(self) -> float:
        """c_γα·b (N/m): mean mesh stiffness along the (transverse) line of action.

        For a helical pair this is the transverse stiffness (force along the
        transverse line of action per transverse approach); the stiffness along
        the tooth normal is c_γα·b / cos²β_b."""
        return self.mesh_stiffness * self.face_width


# ---------------------------------------------------------------- kinematics
def line_of_action(pair: SpurGearPair, centre_line_angle: float = 0.0):
    """Base-plane geometry in the global frame.

    Parameters
    ----------
    pair : SpurGearPair
    centre_line_angle : float
        χ (rad): angle of O1O2 from +x.

    Returns
    -------
    n, t1, t2, o2 : ndarray (3,)
        Unit line of action (force of the pinion on the gear), tangency points
        T1, T2 on the pinion and gear base circles, gear centre O2 (m).
    """
    aw = pair.operating_pressure_angle
    ca, sa = math.cos(aw), math.sin(aw)
    cx, sx = math.cos(centre_line_angle), math.sin(centre_line_angle)
    rot = np.array([[cx, -sx, 0.0], [sx, cx, 0.0], [0.0, 0.0, 1.0]])
    n = rot @ np.array([sa, ca, 0.0])
    t1 = rot @ (pair.base_radius_pinion * np.array([ca, -sa, 0.0]))
    o2 = rot @ np.array([pair.centre_distance, 0.0, 0.0])
    t2 = o2 + rot @ (pair.base_radius_gear * np.array([-ca, sa, 0.0]))
    return n, t1, t2, o2


def mesh_vectors(pair: SpurGearPair, centre_line_angle: float = 0.0):
    """Mesh influence vectors V0, V1, each shape (12,) = [pinion node 6 | gear node 6].

    With X = [u1, θ1, u2, θ2] (m, rad), the mesh deflection at axial position z
    (m, from the mid-plane) of any contact line is δ = V0·X + z V1·X − e.
    V0 is in m/m (translations) and m/rad (rotations), V1 in 1/rad and 1/m.

    Parameters
    ----------
    pair : SpurGearPair
    centre_line_angle : float
        χ (rad), angle of O1O2 from +x.
    """
    if pair.is_helical:
        return helical_mesh_vectors(pair, centre_line_angle, 1)
    n, _, _, _ = line_of_action(pair, centre_line_angle)
    ez_x_n = np.array([-n[1], n[0], 0.0])  # e_z × n
    v0 = np.zeros(12)
    v1 = np.zeros(12)
    v0[0:3] = n
    v0[5] = pair.base_radius_pinion  # (T1 × n)_z = r_b1
    v0[6:9] = -n
    v0[11] = pair.base_radius_gear  # −((T1 − O2) × n)_z = r_b2
    v1[3:6] = ez_x_n
    v1[9:12] = -ez_x_n
    return v0, v1


def helical_frame(pair: SpurGearPair, centre_line_angle: float = 0.0, sense: int = 1):
    """The base plane of a (helical or spur) mesh in the global frame.

    sense = +1: the driving wheel turns counter-clockwise seen from +z (the frame
    of :func:`line_of_action`); −1: clockwise, the mirror image about the line of
    centres. ε = sense · (+1 right hand, −1 left hand of the driving wheel) and on
    the base plane a contact line runs s = s_line + ε z tan β_b (a right-hand
    helix wraps the base cylinder counter-clockwise as z grows, and the base plane
    unwinds from it in the sense of rotation).

    Returns
    -------
    n_t, n, d, t1, o2 : ndarray (3,)
        Transverse line of action, tooth normal n = cos β_b n_t − ε sin β_b e_z
        (force of the driving wheel on the driven one), unit contact-line
        direction d = ε sin β_b n_t + cos β_b e_z, tangency point T1, driven
        wheel centre O2 (m).
    eps : int
    """
    aw = pair.operating_pressure_angle
    ca, sa = math.cos(aw), math.sin(aw)
    sg = 1.0 if sense > 0 else -1.0
    cx, sx = math.cos(centre_line_angle), math.sin(centre_line_angle)
    rot = np.array([[cx, -sx, 0.0], [sx, cx, 0.0], [0.0, 0.0, 1.0]])
    n_t = rot @ np.array([sa, sg * ca, 0.0])
    t1 = rot @ (pair.base_radius_pinion * np.array([ca, -sg * sa, 0.0]))
    o2 = rot @ np.array([pair.centre_distance, 0.0, 0.0])
    eps = int(sg) * pair.helix_sign
    bb = pair.base_helix_angle
    cb, sb = math.cos(bb), math.sin(bb)
    ez = np.array([0.0, 0.0, 1.0])
    n = cb * n_t - eps * sb * ez
    d = eps * sb * n_t + cb * ez
    return n_t, n, d, t1, o2, eps


def helical_mesh_vectors(pair: SpurGearPair, centre_line_angle: float = 0.0, sense: int = 1):
    """V0, V1 (12,) of a helical mesh: δ(M) = V0·X + ζ V1·X − e(M).

    The spur rank-2 structure holds with a modified V. A point M of the base
    plane is M0 + ζ d + η n with M0 = T1 + s_ref n_t (s_ref the middle of the
    path of contact), d the contact-line direction and n the tooth normal of
    :func:`helical_frame`. Then O_iM × n = O_iM0 × n + ζ (d × n) (η n × n = 0),
    so V(M) = V0 + ζ V1 with

        V0 = [n, O1M0 × n, −n, −O2M0 × n],  V1 = [0, d × n, 0, −(d × n)],

    and ζ = (M − M0)·d = ε sin β_b (s − s_ref) + cos β_b z is the position
    along the contact line. d × n = e_z × n_t. The translations carry the
    axial component −ε sin β_b of n (axial force), the rotations the torque
    r_b cos β_b and the tilting moments of the axial force. For β = 0 these
    reduce to :func:`mesh_vectors` (z = ζ).
    """
    n_t, n, d, t1, o2, _ = helical_frame(pair, centre_line_angle, sense)
    m0 = t1 + 0.5 * (pair.path_start + pair.path_end) * n_t
    dxn = np.cross(d, n)
    v0, v1 = np.zeros(12), np.zeros(12)
    v0[0:3] = n
    v0[3:6] = np.cross(m0, n)
    v0[6:9] = -n
    v0[9:12] = -np.cross(m0 - o2, n)
    v1[3:6] = dxn
    v1[9:12] = -dxn
    return v0, v1


# ---------------------------------------------------------------- deviations
_RELIEF_SHAPES = ("linear", "parabolic")


@dataclass(frozen=True)
class ToothDeviations:
    """Normal tooth deviations e (m, positive = material removed), all zero by default.

    Parameters
    ----------
    tip_relief_pinion, tip_relief_gear : float
        Tip relief amount C_a at the tip (m).
    tip_relief_length_pinion, tip_relief_length_gear : float
        Extent of the relief measured along the path of contact from the tip (m).
        Pinion relief acts on s ∈ [s_E − L, s_E], gear relief on s ∈ [s_A, s_A + L].
    tip_relief_shape : str
        "linear" (e = C_a ξ) or "parabolic" (e = C_a ξ²), ξ = 0 at the start of
        relief and 1 at the tip.
    crowning : float
        Lead crowning amount C_β (m): e = C_β (2z/b)², maximum at the face edges.
    misalignment : float
        Mesh misalignment slope (rad): e = misalignment · z (positive removes
        material at +z and loads the −z edge).
    pitch_errors_pinion, pitch_errors_gear : array_like or None
        Flank position deviation of each tooth along the line of action (m),
        lengths z1 and z2; tooth i+1 enters the mesh one base pitch after tooth
        i, tooth 0 with the line that enters at r_b1·angle + phase = 0. Both
        wheels' errors of the meshing pair add to e.
    """

    tip_relief_pinion: float = 0.0
    tip_relief_length_pinion: float = 0.0
    tip_relief_gear: float = 0.0
    tip_relief_length_gear: float = 0.0
    tip_relief_shape: str = "linear"
    crowning: float = 0.0
    misalignment: float = 0.0
    pitch_errors_pinion: np.ndarray | None = field(default=None, compare=False)
    pitch_errors_gear: np.ndarray | None = field(default=None, compare=False)

    def __post_init__(self):
        for name in (
            "tip_relief_pinion",
            "tip_relief_length_pinion",
            "tip_relief_gear",
            "tip_relief_length_gear",
            "crowning",
        ):
            _non_negative(name, getattr(self, name), "m")
        if not math.isfinite(self.misalignment):
            raise InputError(f"misalignment must be finite (rad), got {self.misalignment!r}")
        if self.tip_relief_shape not in _RELIEF_SHAPES:
            raise InputError(
                f"tip_relief_shape must be one of {_RELIEF_SHAPES}, got {self.tip_relief_shape!r}"
            )
        for wheel in ("pinion", "gear"):
            if getattr(self, f"tip_relief_{wheel}") > 0 and not (
                getattr(self, f"tip_relief_length_{wheel}") > 0
            ):
                raise InputError(
                    f"tip_relief_length_{wheel} must be > 0 m when tip_relief_{wheel} > 0"
                )
        for name in ("pitch_errors_pinion", "pitch_errors_gear"):
            v = getattr(self, name)
            if v is not None:
                arr = np.array(v, dtype=float).ravel()
                if not np.all(np.isfinite(arr)):
                    raise InputError(f"{name} must be finite (m)")
                arr.setflags(write=False)
                object.__setattr__(self, name, arr)

    @classmethod
    def linear_tip_relief_for(cls, pair: SpurGearPair, torque: float) -> ToothDeviations:
        """Linear tip relief on both wheels designed for a pinion torque (N·m):
        amount = the single-pair deflection F/(k0·b) under F = torque/r_b1, over
        the double-contact length g_α − p_b from each tip (the classic design
        that removes the load step at tooth entry and exit)."""
        load = torque / pair.base_radius_pinion
        amount = load / (MeshModel(pair).k0 * pair.face_width)
        length = pair.path_length - pair.base_pitch
        return cls(amount, length, amount, length)

    def profile(self, pair: SpurGearPair, s):
        """Tip-relief deviation e(s) (m) at base-plane positions s (m from T1)."""
        s = np.asarray(s, dtype=float)
        e = np.zeros_like(s)
        p = 2.0 if self.tip_relief_shape == "parabolic" else 1.0
        if self.tip_relief_pinion > 0:
            xi = (s - (pair.path_end - self.tip_relief_length_pinion)) / (
                self.tip_relief_length_pinion
            )
            e = e + self.tip_relief_pinion * np.clip(xi, 0.0, None) ** p
        if self.tip_relief_gear > 0:
            xi = (pair.path_start + self.tip_relief_length_gear - s) / self.tip_relief_length_gear
            e = e + self.tip_relief_gear * np.clip(xi, 0.0, None) ** p
        return e

    def lead(self, pair: SpurGearPair, z):
        """Lead deviation e(z) (m): crowning + misalignment, z (m) from the mid-plane."""
        z = np.asarray(z, dtype=float)
        b = pair.face_width
        return self.crowning * (2.0 * z / b) ** 2 + self.misalignment * z

    def check(self, pair: SpurGearPair):
        """Raise InputError if the deviations do not fit the pair."""
        g = pair.path_length
        for wheel in ("pinion", "gear"):
            length = getattr(self, f"tip_relief_length_{wheel}")
            if length > g * (1 + 1e-12):
                raise InputError(
                    f"tip_relief_length_{wheel} must be <= the path of contact g_α = "
                    f"{g * 1e3:.4g} mm, got {length * 1e3:.4g} mm"
                )
        for name, z in (
            ("pitch_errors_pinion", pair.teeth_pinion),
            ("pitch_errors_gear", pair.teeth_gear),
        ):
            v = getattr(self, name)
            if v is not None and v.size != z:
                raise InputError(f"{name} must have one value per tooth ({z}), got {v.size}")


# ------------------------------------------------------------------- results
@dataclass(frozen=True)
class ContactPoints:
    """Potential contact points at one rigid-body pinion angle.

    Points are ordered line by line (n_lines × slices, flattened).

    Attributes
    ----------
    z, s, e, w : ndarray (n_lines·slices,)
        Axial position (m) (for a helical mesh: the position ζ along the contact
        line of :func:`helical_mesh_vectors`, the kernel's coordinate; the axial
        positions are in ``axial``), base-plane position from T1 (m), normal
        deviation (m) and slice stiffness k0·Δl (N/m) of every point. Helical
        points outside the zone of contact have w = 0 and e = 1 m (never touch).
    line : ndarray of int (n_lines·slices,)
        Index of the point's line within this set (0 = nearest s_A).
    line_s : ndarray (n_lines,)
        Base-plane position of each line (m).
    pinion_tooth, gear_tooth : ndarray of int (n_lines,)
        Teeth meshing on each line.
    n_lines, slices : int
    """

    z: np.ndarray
    s: np.ndarray
    e: np.ndarray
    w: np.ndarray
    line: np.ndarray
    line_s: np.ndarray
    pinion_tooth: np.ndarray
    gear_tooth: np.ndarray
    n_lines: int
    slices: int
    _wz: np.ndarray = field(repr=False, compare=False)  # stack [w, w z, w z²] (3, N)
    #: helical meshes: axial positions (m) of the points (``z`` holds ζ there)
    axial: np.ndarray | None = field(default=None, repr=False, compare=False)


@dataclass(frozen=True)
class MeshForces:
    """Mesh response for δ = q0 + z q1 − e.

    Attributes
    ----------
    q0_force, q1_force : float
        Generalised forces Q0 = −Σ w δ⁺ (N) and Q1 = −Σ w z δ⁺ (N·m); the
        structure adds V0·Q0 + V1·Q1 to its force vector.
    tangent : ndarray (2, 2)
        S = [[Σw, Σwz], [Σwz, Σwz²]] over active slices (N/m, N, N·m); the mesh
        tangent stiffness is K_gear = [V0 V1] S [V0 V1]ᵀ.
    normal_force : float
        Total normal mesh force Σ w δ⁺ (N) along n (on the gear).
    lines_in_contact : int
        Lines with at least one active slice.
    active_slices : int
    """

    q0_force: float
    q1_force: float
    tangent: np.ndarray
    normal_force: float
    lines_in_contact: int
    active_slices: int


@dataclass(frozen=True)
class QuasiStaticTE:
    """Quasi-static transmission error over a set of pinion angles.

    Attributes
    ----------
    pinion_angles : ndarray (rad)
    transmission_error : ndarray (m)
        q0 along the line of action (the pinion's lead, r_b1 θ1 + r_b2 θ2 for
        rigid bodies on rigid shafts).
    lines_in_contact, active_slices : ndarray of int
    stiffness : ndarray (N/m)
        Tangent mesh stiffness Σ w over active slices.
    geometric_slices : ndarray of int
        Potential contact points (all lines × slices).
    """

    pinion_angles: np.ndarray
    transmission_error: np.ndarray
    lines_in_contact: np.ndarray
    active_slices: np.ndarray
    stiffness: np.ndarray
    geometric_slices: np.ndarray


# ---------------------------------------------------------------- mesh model
@njit
def _slice_forces(z, e, wz, slices, q0, q1):
    """The thin-slice loop (compiled): unilateral slice forces for δ = q0 + z q1 − e.

    Args:
        z, e: (N,) slice positions (m) and deviations (m), line by line with
            ``slices`` points per line; wz: (3, N) rows w, w z, w z² (N/m, N, N·m).
        q0 (m), q1 (m/m): mesh approach and its gradient across the face.

    Returns:
        (Σ w δ⁺ N, Σ w z δ⁺ N·m, Σ w, Σ w z, Σ w z² over active slices,
        active slices, lines with an active slice).
    """
    f0 = 0.0
    f1 = 0.0
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    n_active = 0
    lines = 0
    for start in range(0, z.shape[0], slices):
        line_active = 0
        for i in range(start, start + slices):
            delta = q0 + q1 * z[i] - e[i]
            if delta > 0.0:
                f0 += wz[0, i] * delta
                f1 += wz[1, i] * delta
                s0 += wz[0, i]
                s1 += wz[1, i]
                s2 += wz[2, i]
                line_active += 1
        if line_active:
            n_active += line_active
            lines += 1
    return f0, f1, s0, s1, s2, n_active, lines


@dataclass
class MeshModel:
    """Velex-Maatar thin-slice mesh of a spur pair.

    Parameters
    ----------
    pair : SpurGearPair
    deviations : ToothDeviations
    slices : int
        Slices across the common face width (>= 1); Δl = b/slices, slice
        centres z_j = −b/2 + (j + ½)Δl (m).
    phase : float
        Mesh phase (m along the line of action): the lines sit at
        s_A + mod(r_b1·angle + phase, p_b) + k p_b.

    sense : int
        Helical pairs only: +1 when the driving wheel turns counter-clockwise seen
        from +z, −1 clockwise (the contact lines' inclination on the base plane
        follows sense × hand, :func:`helical_frame`).

    Attributes set on construction: ``k0`` = c_γα/ε_α (N/m²), ``slice_width``
    Δl (m), ``slice_stiffness`` k0·Δl (N/m), ``z_slices`` (m). Build a new model
    rather than mutating a shared one; setting a field recomputes them.

    Helical pairs (``pair.helix_angle`` ≠ 0): the lines are inclined at β_b on
    the base plane, s = s_line + ε z tan β_b; the slices stay Δz = b/slices wide
    in z, so Δl = Δz / cos β_b along the line, and k0 = c_γα / (ε_α cos β_b) per
    unit contact-line length along the tooth normal, so that the mean transverse
    mesh stiffness cos²β_b·k0·L_mean (L_mean = b ε_α / cos β_b) is ISO's c_γα·b.
    """

    pair: SpurGearPair = field(default_factory=SpurGearPair)
    deviations: ToothDeviations = field(default_factory=ToothDeviations)
    slices: int = 20
    phase: float = 0.0
    sense: int = 1

    def __post_init__(self):
        self._setup()

    def __setattr__(self, name, value):
        super().__setattr__(name, value)
        if name in ("pair", "deviations", "slices", "phase", "sense") and "_ready" in self.__dict__:
            self._setup()

    def _setup(self):
        self.__dict__.pop("_ready", None)
        if not isinstance(self.pair, SpurGearPair):
            raise InputError(f"pair must be a SpurGearPair, got {type(self.pair).__name__}")
        if not isinstance(self.deviations, ToothDeviations):
            raise InputError(
                f"deviations must be a ToothDeviations, got {type(self.deviations).__name__}"
            )
        if isinstance(self.slices, bool) or not isinstance(self.slices, (int, np.integer)):
            raise InputError(f"slices must be an integer >= 1, got {self.slices!r}")
        if self.slices < 1:
            raise InputError(f"slices must be an integer >= 1, got {self.slices!r}")
        if not math.isfinite(self.phase):
            raise InputError(f"phase must be finite (m), got {self.phase!r}")
        if self.sense not in (1, -1):
            raise InputError(f"sense must be +1 or -1, got {self.sense!r}")
        self.deviations.check(self.pair)
        p = self.pair
        b = p.face_width
        d = self.__dict__
        d["k0"] = p.mesh_stiffness / p.contact_ratio
        d["slice_width"] = b / self.slices
        d["slice_stiffness"] = d["k0"] * d["slice_width"]
        d["z_slices"] = -0.5 * b + (np.arange(self.slices) + 0.5) * d["slice_width"]
        d["_e_lead"] = self.deviations.lead(p, d["z_slices"])
        d["_max_lines"] = int(math.floor(p.contact_ratio)) + 1
        # per-angle constants of the kinematics, and the point arrays that only
        # depend on the number of lines (shared, read-only)
        d["_kin"] = (p.base_pitch, p.base_radius_pinion, p.path_start, p.path_length)
        dev = self.deviations
        d["_has_profile"] = dev.tip_relief_pinion > 0 or dev.tip_relief_gear > 0
        d["_line_deviations"] = d["_has_profile"] or (
            dev.pitch_errors_pinion is not None or dev.pitch_errors_gear is not None
        )
        d["_line_arrays"] = {}
        d["_lead_arrays"] = {}
        d["_teeth_at"] = None  # the last (first line id, lines) and its teeth arrays
        if p.is_helical:
            self._setup_helical()
        d["_ready"] = True

    def _setup_helical(self):
        p = self.pair
        d = self.__dict__
        bb = p.base_helix_angle
        cb, sb = math.cos(bb), math.sin(bb)
        eps = helical_frame(p, 0.0, self.sense)[5]
        d["k0"] = p.mesh_stiffness / (p.contact_ratio * cb)
        d["slice_stiffness"] = d["k0"] * d["slice_width"] / cb
        spread = p.face_width * math.tan(bb)  # s-extent of one contact line
        d["_helix"] = (cb, sb, eps, eps * math.tan(bb), spread, 0.5 * (p.path_start + p.path_end))
        d["_max_lines"] = int(math.floor((p.path_length + spread) / p.base_pitch)) + 2

    def _helical_points(self, pinion_angle: float) -> ContactPoints:
        """Contact points of a helical mesh (every angle rebuilt: the lines enter the
        zone of contact slice by slice)."""
        pb, rb1, s_a, g_alpha = self._kin
        cb, sb, eps, slope, spread, s_ref = self._helix
        xi = rb1 * pinion_angle + self.phase
        j0 = math.floor(xi / pb)
        d0 = xi - j0 * pb
        k_lo = math.floor((-0.5 * spread - d0) / pb)
        k_hi = math.ceil((g_alpha + 0.5 * spread - d0) / pb)
        k = np.arange(k_lo, k_hi + 1)
        s = (s_a + d0 + k * pb)[:, None] + slope * self.z_slices[None, :]
        inside = (s >= s_a) & (s < s_a + g_alpha)
        keep = inside.any(axis=1)
        s, inside, k = s[keep], inside[keep], k[keep]
        ids = j0 - k
        n_lines, ns = s.shape
        z_ax = np.broadcast_to(self.z_slices, s.shape)
        zeta = (eps * sb * (s - s_ref) + cb * z_ax).ravel()
        w = np.where(inside, self.slice_stiffness, 0.0).ravel()
        dev = self.deviations
        ptooth = np.mod(ids, self.pair.teeth_pinion)
        gtooth = np.mod(ids, self.pair.teeth_gear)
        e = np.broadcast_to(self._e_lead, s.shape).copy()
        if self._has_profile:
            e += dev.profile(self.pair, s)
        if dev.pitch_errors_pinion is not None:
            e += dev.pitch_errors_pinion[ptooth][:, None]
        if dev.pitch_errors_gear is not None:
            e += dev.pitch_errors_gear[gtooth][:, None]
        e = np.where(inside, e, OUTSIDE_DEVIATION).ravel()
        return ContactPoints(
            z=zeta,
            s=s.ravel(),
            e=e,
            w=w,
            line=np.repeat(np.arange(n_lines), ns),
            line_s=s[:, ns // 2] if ns % 2 else s.mean(axis=1),
            pinion_tooth=ptooth,
            gear_tooth=gtooth,
            n_lines=n_lines,
            slices=ns,
            _wz=np.stack((w, w * zeta, w * zeta * zeta)),
            axial=z_ax.ravel().copy(),
        )

    # ---------------------------------------------------------- kinematics
    def _lines(self, pinion_angle):
        """Line positions (m), global line ids (int) for one pinion angle (rad)."""
        j0, s_line = self._line_positions(pinion_angle)
        return np.array(s_line), np.arange(j0, j0 - len(s_line), -1)

    def _line_positions(self, pinion_angle: float) -> tuple[int, list[float]]:
        """(global id of the line nearest s_A, the positions s (m) of the lines inside
        [s_A, s_E)) for one pinion angle (rad); line k's id is that id − k."""
        pb, rb1, s_a, g_alpha = self._kin
        xi = rb1 * pinion_angle + self.phase
        j0 = math.floor(xi / pb)
        d0 = xi - j0 * pb
        if d0 >= pb:  # rounding guard
            d0 -= pb
            j0 += 1
        elif d0 < 0.0:
            d0 += pb
            j0 -= 1
        s_line = []
        for k in range(self._max_lines):  # d grows with k: the lines inside are k < n
            d = d0 + k * pb
            if d < g_alpha:
                s_line.append(s_a + d)
        return j0, s_line

    def _line_teeth(self, j0: int, n_lines: int):
        """(line ids, pinion teeth, gear teeth) of the n_lines lines from id j0 down;
        the last one kept (an angle's neighbours mostly share it), read-only."""
        hit = self._teeth_at
        if hit is not None and hit[0] == j0 and hit[1] == n_lines:
            return hit[2]
        ids = np.arange(j0, j0 - n_lines, -1)
        arrays = (ids, np.mod(ids, self.pair.teeth_pinion), np.mod(ids, self.pair.teeth_gear))
        for a in arrays:
            a.setflags(write=False)
        self.__dict__["_teeth_at"] = (j0, n_lines, arrays)
        return arrays

    def _lead_points(self, n_lines: int) -> np.ndarray:
        """e of n_lines lines with lead deviations only; cached, read-only."""
        e = self._lead_arrays.get(n_lines)
        if e is None:
            e = np.tile(self._e_lead, n_lines)
            e.setflags(write=False)
            self._lead_arrays[n_lines] = e
        return e

    def _point_arrays(self, n_lines: int):
        """(z, w, wz, line) of n_lines full lines; cached, read-only."""
        arrays = self._line_arrays.get(n_lines)
        if arrays is None:
            ns = self.slices
            z = np.tile(self.z_slices, n_lines)
            w = np.full(z.shape, self.slice_stiffness)
            wz = np.stack((w, w * z, w * z * z))
            line = np.repeat(np.arange(n_lines), ns)
            arrays = (z, w, wz, line)
            for a in arrays:
                a.setflags(write=False)
            self._line_arrays[n_lines] = arrays
        return arrays

    def contact_points(self, pinion_angle: float) -> ContactPoints:
        """All potential contact points for the rigid-body pinion angle (rad).

        Lines inside [s_A, s_E) are kept (always at least one since ε_α ≥ 1).
        Helical pairs: the lines with at least one slice inside the zone.
        """
        if self.pair.is_helical:
            return self._helical_points(float(pinion_angle))
        j0, positions = self._line_positions(float(pinion_angle))
        s_line = np.array(positions)
        n_lines = len(positions)
        ns = self.slices
        dev = self.deviations
        _, ptooth, gtooth = self._line_teeth(j0, n_lines)
        z, w, wz, line = self._point_arrays(n_lines)
        if self._line_deviations:
            e_line = dev.profile(self.pair, s_line) if self._has_profile else np.zeros(n_lines)
            if dev.pitch_errors_pinion is not None:
                e_line = e_line + dev.pitch_errors_pinion[ptooth]
            if dev.pitch_errors_gear is not None:
                e_line = e_line + dev.pitch_errors_gear[gtooth]
            e = (e_line[:, None] + self._e_lead[None, :]).ravel()
        else:  # lead only: the same e for every angle with n_lines lines
            e = self._lead_points(n_lines)
        # ContactPoints(z=…, …) without the frozen dataclass's per-field setattr
        # (the same object, a third of this function's time at every instant)
        points = object.__new__(ContactPoints)
        points.__dict__.update(
            z=z, s=s_line.repeat(ns), e=e, w=w, line=line, line_s=s_line,
            pinion_tooth=ptooth, gear_tooth=gtooth, n_lines=n_lines, slices=ns, _wz=wz,
            axial=None,
        )  # fmt: skip
        return points

    # ------------------------------------------------------------- forces
    def forces(self, points: ContactPoints, q0: float, q1: float) -> MeshForces:
        """Unilateral slice forces for δ = q0 + z q1 − e.

        Parameters
        ----------
        points : ContactPoints
            From :meth:`contact_points`.
        q0 : float
            V0·X, mesh approach at z = 0 (m).
        q1 : float
            V1·X, mesh approach slope along z (rad, m/m).
        """
        f0, f1, s0, s1, s2, n_active, lines = _slice_forces(
            points.z, points.e, points._wz, points.slices, float(q0), float(q1)
        )
        return MeshForces(
            q0_force=-f0,
            q1_force=-f1,
            tangent=np.array([[s0, s1], [s1, s2]]),
            normal_force=f0,
            lines_in_contact=lines,
            active_slices=n_active,
        )

    def stiffness(self, pinion_angle: float):
        """Geometric mesh stiffness (N/m) and number of lines at a pinion angle (rad).

        Σ w over all potential contact points (every slice in contact). For a
        helical pair: along the tooth normal (N/m); times cos²β_b for the
        transverse line of action.
        """
        if self.pair.is_helical:
            pts = self._helical_points(float(pinion_angle))
            return float(pts.w.sum()), pts.n_lines
        s_line, _ = self._lines(float(pinion_angle))
        n = s_line.size
        return n * self.slices * self.slice_stiffness, n

    # --------------------------------------------------------- quasi-static
    def quasi_static_transmission_error(self, load: float, pinion_angles) -> QuasiStaticTE:
        """Quasi-static TE on rigid shafts and bodies (q1 = 0).

        For each angle solves Σ w (q0 − e)⁺ = load for q0. The left side is
        continuous, piecewise linear and increasing in q0, so the root is found
        exactly by sorting the deviations (no iteration).

        Parameters
        ----------
        load : float
            Normal mesh force along the line of action (N, >= 0); e.g. C/r_b1
            for a pinion torque C. Zero load returns the first-contact approach
            min(e).
        pinion_angles : array_like
            Rigid-body pinion angles (rad).
        """
        if not math.isfinite(load) or load < 0:
            raise InputError(f"load must be a finite normal force >= 0 N, got {load!r}")
        angles = np.atleast_1d(np.asarray(pinion_angles, dtype=float))
        n = angles.size
        te = np.empty(n)
        lines = np.empty(n, dtype=int)
        act = np.empty(n, dtype=int)
        kt = np.empty(n)
        geo = np.empty(n, dtype=int)
        for i, ang in enumerate(angles):
            pts = self.contact_points(ang)
            order = np.argsort(pts.e)
            e_sorted = pts.e[order]
            w_sorted = pts.w[order]
            cw = np.cumsum(w_sorted)
            cwe = np.cumsum(w_sorted * e_sorted)
            # With the first k+1 points active: f(q) = cw[k] q − cwe[k]; at q = e_sorted[k]
            f_at = cw * e_sorted - cwe  # load reached when q0 = e_k (k active before)
            k = int(np.searchsorted(f_at, load, side="right")) - 1
            k = max(k, 0)
            q = (load + cwe[k]) / cw[k]
            te[i] = q
            res = self.forces(pts, q, 0.0)
            lines[i] = res.lines_in_contact
            act[i] = res.active_slices
            kt[i] = res.tangent[0, 0]
            geo[i] = pts.e.size
        return QuasiStaticTE(
            pinion_angles=angles,
            transmission_error=te,
            lines_in_contact=lines,
            active_slices=act,
            stiffness=kt,
            geometric_slices=geo,
        )
