"""Timoshenko shaft elements, rigid disks and single-shaft assembly.

ROSS-style layout: each element returns its own mass and stiffness matrices
in SI units; assembly is a separate step (:func:`assemble_shaft`).

Degrees of freedom
------------------
Every node carries 6 DOF, in the local order ``(ux, uy, uz, θx, θy, θz)``
(indices :data:`UX` ... :data:`TZ`); ``z`` is the shaft axis. Translations in
m, rotations in rad. In an assembled shaft the global index of local DOF
``j`` of node ``n`` is ``6 * n + j`` (:func:`dof`).

Sign convention
---------------
θ is a small rotation vector: the displacement of a material point at offset
``r`` from the node on the axis is ``u + θ × r``. A cross-section that stays
plane and normal to the deflected axis (Euler–Bernoulli limit) therefore has

    dux/dz = +θy        duy/dz = −θx

so the two bending planes ``(ux, θy)`` and ``(uy, θx)`` differ by the sign of
the translation–rotation coupling terms. Rigid-body motions built with this
convention (e.g. θx = a at every node with uy = −a·z) produce no elastic
force.

Gyroscopic terms are not modelled (as in the reference paper).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cosim.errors import InputError

__all__ = [
    "UX",
    "UY",
    "UZ",
    "TX",
    "TY",
    "TZ",
    "DOF_PER_NODE",
    "dof",
    "HollowSection",
    "timoshenko_element",
    "rigid_disk",
    "disk_inertias",
    "assemble_shaft",
    "uniform_mesh",
    "rigid_body_modes",
]

#: Local DOF indices within a node.
UX, UY, UZ, TX, TY, TZ = range(6)
DOF_PER_NODE = 6


def dof(node: int, local: int) -> int:
    """Global DOF index of local DOF ``local`` (0..5, see :data:`UX`...) of ``node``."""
    return DOF_PER_NODE * node + local


def _require(ok: bool, message: str) -> None:
    if not ok:
        raise InputError(message)


def _finite(value: float) -> bool:
    return isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value)


@dataclass(frozen=True)
class HollowSection:
    """Hollow circular shaft cross-section and material.

    Args:
        outer_diameter: outer diameter d_o, m (> 0).
        inner_diameter: bore diameter d_i, m (0 <= d_i < d_o; 0 for a solid shaft).
        youngs_modulus: Young's modulus E, Pa (> 0).
        density: mass density ρ, kg/m³ (> 0).
        poisson_ratio: Poisson's ratio ν, dimensionless (-1 < ν < 0.5).

    Raises:
        InputError: a parameter is outside its valid range.
    """

    outer_diameter: float
    inner_diameter: float
    youngs_modulus: float = 2.1e11
    density: float = 7800.0
    poisson_ratio: float = 0.3

    def __post_init__(self) -> None:
        do, di = self.outer_diameter, self.inner_diameter
        _require(
            _finite(do) and do > 0,
            f"outer_diameter must be a finite number > 0 m, got {do!r}",
        )
        _require(
            _finite(di) and 0 <= di < do,
            f"inner_diameter must satisfy 0 <= inner_diameter < outer_diameter "
            f"(= {do!r} m), got {di!r}",
        )
        _require(
            _finite(self.youngs_modulus) and self.youngs_modulus > 0,
            f"youngs_modulus must be a finite number > 0 Pa, got {self.youngs_modulus!r}",
        )
        _require(
            _finite(self.density) and self.density > 0,
            f"density must be a finite number > 0 kg/m^3, got {self.density!r}",
        )
        nu = self.poisson_ratio
        _require(
            _finite(nu) and -1.0 < nu < 0.5,
            f"poisson_ratio must satisfy -1 < poisson_ratio < 0.5, got {nu!r}",
        )

    @property
    def area(self) -> float:
        """Cross-section area A = π(d_o² − d_i²)/4, m²."""
        return math.pi * (self.outer_diameter**2 - self.inner_diameter**2) / 4.0

    @property
    def second_moment(self) -> float:
        """Diametral second moment of area I = π(d_o⁴ − d_i⁴)/64, m⁴."""
        return math.pi * (self.outer_diameter**4 - self.inner_diameter**4) / 64.0

    @property
    def I(self) -> float:  # noqa: E743 - conventional symbol
        """Alias of :attr:`second_moment`, m⁴."""
        return self.second_moment

    @property
    def polar_moment(self) -> float:
        """Polar second moment of area J = 2I = π(d_o⁴ − d_i⁴)/32, m⁴."""
        return 2.0 * self.second_moment

    @property
    def J(self) -> float:
        """Alias of :attr:`polar_moment`, m⁴."""
        return self.polar_moment

    @property
    def shear_modulus(self) -> float:
        """Shear modulus G = E / (2(1 + ν)), Pa."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def G(self) -> float:
        """Alias of :attr:`shear_modulus`, Pa."""
        return self.shear_modulus

    @property
    def shear_coefficient(self) -> float:
        """Timoshenko shear coefficient κ of a hollow circle (Cowper 1966), dimensionless.

        κ = 6(1+ν)(1+m²)² / ((7+6ν)(1+m²)² + (20+12ν)m²), m = d_i/d_o.
        Solid circle: 6(1+ν)/(7+6ν); thin tube (m → 1): 2(1+ν)/(4+3ν).
        """
        nu = self.poisson_ratio
        m2 = (self.inner_diameter / self.outer_diameter) ** 2
        a = (1.0 + m2) ** 2
        return 6.0 * (1.0 + nu) * a / ((7.0 + 6.0 * nu) * a + (20.0 + 12.0 * nu) * m2)

    @property
    def kappa(self) -> float:
        """Alias of :attr:`shear_coefficient`."""
        return self.shear_coefficient

    @property
    def mass_per_length(self) -> float:
        """ρA, kg/m."""
        return self.density * self.area

    def shear_parameter(self, length: float) -> float:
        """Φ = 12EI / (κ G A L²) of an element of the given length (m), dimensionless."""
        return (
            12.0
            * self.youngs_modulus
            * self.second_moment
            / (self.shear_coefficient * self.shear_modulus * self.area * length**2)
        )


def _bending_plane(
    section: HollowSection, length: float, shear: bool, rotary_inertia: bool
) -> tuple[np.ndarray, np.ndarray]:
    """4×4 mass and stiffness of one bending plane, DOF (w1, ψ1, w2, ψ2), dw/dz ≈ +ψ.

    Friswell, Penny, Garvey & Lees, *Dynamics of Rotating Machines* (2010),
    §5.4.2 (equivalently Przemieniecki 1968): translational mass M_t, rotary
    inertia M_r and stiffness K of the Timoshenko element with shear
    parameter Φ.
    """
    L = length
    E, I = section.youngs_modulus, section.second_moment
    rho, A = section.density, section.area
    phi = section.shear_parameter(L) if shear else 0.0
    d = (1.0 + phi) ** 2

    k = (E * I / ((1.0 + phi) * L**3)) * np.array(
        [
            [12.0, 6.0 * L, -12.0, 6.0 * L],
            [6.0 * L, (4.0 + phi) * L**2, -6.0 * L, (2.0 - phi) * L**2],
            [-12.0, -6.0 * L, 12.0, -6.0 * L],
            [6.0 * L, (2.0 - phi) * L**2, -6.0 * L, (4.0 + phi) * L**2],
        ]
    )

    m1 = 312.0 + 588.0 * phi + 280.0 * phi**2
    m2 = (44.0 + 77.0 * phi + 35.0 * phi**2) * L
    m3 = 108.0 + 252.0 * phi + 140.0 * phi**2
    m4 = (26.0 + 63.0 * phi + 35.0 * phi**2) * L
    m5 = (8.0 + 14.0 * phi + 7.0 * phi**2) * L**2
    m6 = (6.0 + 14.0 * phi + 7.0 * phi**2) * L**2
    mt = (rho * A * L / (840.0 * d)) * np.array(
        [
            [m1, m2, m3, -m4],
            [m2, m5, m4, -m6],
            [m3, m4, m1, -m2],
            [-m4, -m6, -m2, m5],
        ]
    )

    m = mt
    if rotary_inertia:
        m7 = 36.0
        m8 = (3.0 - 15.0 * phi) * L
        m9 = (4.0 + 5.0 * phi + 10.0 * phi**2) * L**2
        m10 = (1.0 + 5.0 * phi - 5.0 * phi**2) * L**2
        mr = (rho * I / (30.0 * L * d)) * np.array(
            [
                [m7, m8, -m7, m8],
                [m8, m9, -m8, -m10],
                [-m7, -m8, m7, -m8],
                [m8, -m10, -m8, m9],
            ]
        )
        m = mt + mr
    return m, k


def timoshenko_element(
    section: HollowSection,
    length: float,
    *,
    shear: bool = True,
    rotary_inertia: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Consistent mass and stiffness of a two-node, 12-DOF Timoshenko shaft element.

    Local DOF order ``[node 1: ux, uy, uz, θx, θy, θz, node 2: ux, ..., θz]``;
    z along the element from node 1 to node 2. Sign convention of the module
    docstring (dux/dz = +θy, duy/dz = −θx). Bending in the planes (ux, θy)
    and (uy, θx) with shear deformation and rotary inertia, torsion
    (stiffness GJ/L, consistent polar mass ρJL), axial (EA/L, consistent
    mass ρAL). No gyroscopic terms.

    Args:
        section: cross-section and material.
        length: element length L, m (> 0).
        shear: include shear deformation (Φ = 12EI/(κGAL²)); False gives the
            Euler–Bernoulli stiffness. Keyword only.
        rotary_inertia: include the rotary inertia ρI of the bending planes.
            Keyword only.

    Returns:
        ``(M, K)``: 12×12 symmetric arrays. M in kg (translation rows/columns)
        kg·m (coupling) and kg·m² (rotation); K in N/m, N/rad, N·m/rad.

    Raises:
        InputError: length not a finite positive number.
    """
    _require(
        _finite(length) and length > 0,
        f"element length must be a finite number > 0 m, got {length!r}",
    )
    L = float(length)
    mb, kb = _bending_plane(section, L, shear, rotary_inertia)

    M = np.zeros((12, 12))
    K = np.zeros((12, 12))

    # Plane (ux, θy): dux/dz = +θy, the 4x4 plane matrices apply directly.
    idx_xz = [UX, TY, 6 + UX, 6 + TY]
    # Plane (uy, θx): duy/dz = −θx, i.e. ψ = −θx: flip the rotation signs.
    idx_yz = [UY, TX, 6 + UY, 6 + TX]
    flip = np.array([1.0, -1.0, 1.0, -1.0])
    tyz = np.outer(flip, flip)
    M[np.ix_(idx_xz, idx_xz)] += mb
    K[np.ix_(idx_xz, idx_xz)] += kb
    M[np.ix_(idx_yz, idx_yz)] += mb * tyz
    K[np.ix_(idx_yz, idx_yz)] += kb * tyz

    two_node_k = np.array([[1.0, -1.0], [-1.0, 1.0]])
    two_node_m = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
    E, G = section.youngs_modulus, section.shear_modulus
    rho, A, J = section.density, section.area, section.polar_moment

    ax = [UZ, 6 + UZ]
    K[np.ix_(ax, ax)] += E * A / L * two_node_k
    M[np.ix_(ax, ax)] += rho * A * L * two_node_m

    tor = [TZ, 6 + TZ]
    K[np.ix_(tor, tor)] += G * J / L * two_node_k
    M[np.ix_(tor, tor)] += rho * J * L * two_node_m
    return M, K


def rigid_disk(mass: float, polar_inertia: float, diametral_inertia: float) -> np.ndarray:
    """6×6 nodal mass matrix of a rigid disk centred on its node.

    DOF order (ux, uy, uz, θx, θy, θz): ``diag(m, m, m, Id, Id, Ip)``.

    Args:
        mass: disk mass m, kg (>= 0).
        polar_inertia: moment of inertia Ip about the shaft axis z, kg·m² (>= 0).
        diametral_inertia: moment of inertia Id about a diameter (x or y), kg·m² (>= 0).

    Returns:
        6×6 array (kg, kg·m²).

    Raises:
        InputError: a negative or non-finite value.
    """
    for name, value, unit in (
        ("mass", mass, "kg"),
        ("polar_inertia", polar_inertia, "kg*m^2"),
        ("diametral_inertia", diametral_inertia, "kg*m^2"),
    ):
        _require(
            _finite(value) and value >= 0,
            f"{name} must be a finite number >= 0 {unit}, got {value!r}",
        )
    return np.diag([mass, mass, mass, diametral_inertia, diametral_inertia, polar_inertia]).astype(
        float
    )


def disk_inertias(
    mass: float, outer_radius: float, inner_radius: float, width: float
) -> tuple[float, float]:
    """Polar and diametral moments of inertia of a uniform annular disk.

    Ip = m (Ro² + Ri²)/2,  Id = m (Ro² + Ri²)/4 + m w²/12 (about a diameter
    through the centre of mass).

    Args:
        mass: disk mass m, kg (>= 0).
        outer_radius: outer radius Ro, m (> 0).
        inner_radius: bore radius Ri, m (0 <= Ri < Ro).
        width: axial width w, m (>= 0).

    Returns:
        ``(polar, diametral)`` in kg·m².

    Raises:
        InputError: a parameter outside its range.
    """
    _require(_finite(mass) and mass >= 0, f"mass must be a finite number >= 0 kg, got {mass!r}")
    _require(
        _finite(outer_radius) and outer_radius > 0,
        f"outer_radius must be a finite number > 0 m, got {outer_radius!r}",
    )
    _require(
        _finite(inner_radius) and 0 <= inner_radius < outer_radius,
        f"inner_radius must satisfy 0 <= inner_radius < outer_radius (= {outer_radius!r} m), "
        f"got {inner_radius!r}",
    )
    _require(_finite(width) and width >= 0, f"width must be a finite number >= 0 m, got {width!r}")
    r2 = outer_radius**2 + inner_radius**2
    polar = mass * r2 / 2.0
    diametral = mass * r2 / 4.0 + mass * width**2 / 12.0
    return polar, diametral


def _check_nodes(node_z: Sequence[float] | np.ndarray) -> np.ndarray:
    z = np.asarray(node_z, dtype=float)
    _require(
        z.ndim == 1 and z.size >= 2,
        f"node_z must be a 1-D sequence of >= 2 positions (m), got shape {z.shape}",
    )
    _require(bool(np.all(np.isfinite(z))), "node_z must contain finite positions (m)")
    _require(bool(np.all(np.diff(z) > 0)), "node_z must be strictly increasing (m)")
    return z


def assemble_shaft(
    node_z: Sequence[float] | np.ndarray,
    sections: HollowSection | Sequence[HollowSection],
    *,
    shear: bool = True,
    rotary_inertia: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Assemble one free–free shaft from Timoshenko elements.

    Args:
        node_z: node positions along the axis, m, strictly increasing (N >= 2 nodes).
        sections: one :class:`HollowSection` per element (N − 1 of them), or a
            single section used for every element.
        shear, rotary_inertia: passed to :func:`timoshenko_element`. Keyword only.

    Returns:
        ``(M, K)``: 6N×6N symmetric arrays (units as in :func:`timoshenko_element`);
        global DOF index ``6 * node + local`` (:func:`dof`). No boundary
        conditions, disks or bearings are applied.

    Raises:
        InputError: bad node positions or wrong number of sections.
    """
    z = _check_nodes(node_z)
    n_el = z.size - 1
    if isinstance(sections, HollowSection):
        secs: list[HollowSection] = [sections] * n_el
    else:
        secs = list(sections)
        _require(
            len(secs) == n_el,
            f"sections must hold one HollowSection per element ({n_el}), got {len(secs)}",
        )
        _require(
            all(isinstance(s, HollowSection) for s in secs),
            "sections must be HollowSection instances",
        )
    ndof = DOF_PER_NODE * z.size
    M = np.zeros((ndof, ndof))
    K = np.zeros((ndof, ndof))
    for e, sec in enumerate(secs):
        me, ke = timoshenko_element(
            sec, float(z[e + 1] - z[e]), shear=shear, rotary_inertia=rotary_inertia
        )
        sl = slice(DOF_PER_NODE * e, DOF_PER_NODE * (e + 2))
        M[sl, sl] += me
        K[sl, sl] += ke
    return M, K


# Default elements per shaft: the paper's shafts are stubby (L/d ≈ 2), so
# shear dominates each element and the first three bending frequencies need
# 32 elements to be within 0.5 % (8 give 0.2 / 1.6 / 4.5 %).
DEFAULT_ELEMENTS = 32


def uniform_mesh(
    length: float, elements: int = DEFAULT_ELEMENTS, extra_nodes: Sequence[float] = ()
) -> np.ndarray:
    """Node positions of a nearly uniform mesh that contains given stations.

    The stations (0, ``length`` and every ``extra_nodes`` entry, e.g. bearing
    and wheel positions) split the shaft into segments; each segment is cut
    into ``ceil(segment / (length / elements))`` equal elements. With no
    extra stations (or stations lying on the uniform grid) the mesh is exactly
    ``elements`` equal elements; otherwise it has slightly more, never fewer,
    and no element longer than ``length / elements``. Stations closer than
    1e-9·length are merged.

    Args:
        length: shaft length, m (> 0); nodes run from z = 0 to z = length.
        elements: target number of elements (>= 1).
        extra_nodes: stations that must be nodes, m, each in [0, length].

    Returns:
        1-D float array of strictly increasing node positions, m.

    Raises:
        InputError: bad length, element count or a station outside the shaft.
    """
    _require(
        _finite(length) and length > 0, f"length must be a finite number > 0 m, got {length!r}"
    )
    _require(
        isinstance(elements, (int, np.integer)) and elements >= 1,
        f"elements must be an integer >= 1, got {elements!r}",
    )
    tol = 1e-9 * length
    stations = [0.0, float(length)]
    for s in extra_nodes:
        _require(
            _finite(s) and -tol <= s <= length + tol,
            f"extra_nodes entries must lie in [0, length = {length!r}] m, got {s!r}",
        )
        stations.append(min(max(float(s), 0.0), float(length)))
    stations.sort()
    merged = [stations[0]]
    for s in stations[1:]:
        if s - merged[-1] > tol:
            merged.append(s)
    merged[0], merged[-1] = 0.0, float(length)

    h = length / elements
    nodes = [merged[0]]
    for a, b in zip(merged[:-1], merged[1:], strict=True):
        n = max(1, math.ceil((b - a) / h - 1e-9))
        nodes.extend(np.linspace(a, b, n + 1)[1:].tolist())
    return np.asarray(nodes, dtype=float)


def rigid_body_modes(node_z: Sequence[float] | np.ndarray, z_ref: float = 0.0) -> np.ndarray:
    """The six rigid-body motion vectors of a shaft, columns (ux, uy, uz, θx, θy, θz).

    Column j is a unit rigid translation (j < 3) or unit rigid rotation (rad,
    j >= 3) about the point (0, 0, z_ref), following ``u + θ × r``:
    θx = 1 gives uy = −(z − z_ref); θy = 1 gives ux = +(z − z_ref).

    Args:
        node_z: node positions, m.
        z_ref: axial position of the rotation centre, m.

    Returns:
        6N×6 array (m or rad per unit amplitude).
    """
    z = _check_nodes(node_z)
    R = np.zeros((DOF_PER_NODE * z.size, 6))
    for n, zn in enumerate(z):
        b = DOF_PER_NODE * n
        for j in range(6):
            R[b + j, j] = 1.0
        R[b + UY, TX] = -(zn - z_ref)
        R[b + UX, TY] = +(zn - z_ref)
    return R
