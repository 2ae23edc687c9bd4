"""The paper's gear–shaft–bearing system: parameters, assembly, statics, damping.

Global frame: x, y transverse (y vertical up), z along both shaft axes. The
pinion shaft axis passes through the origin, the gear shaft axis through
(a, 0) at the nominal centre distance a. Both shafts run from z = 0 (input
end of the pinion shaft, bearing 1; bearing 3 on the gear shaft) to z = L
(bearings 2 and 4; the gear shaft's output end, where the load is taken).

DOF numbering: pinion shaft nodes first, then gear shaft nodes; 6 DOF per node
(ux, uy, uz, θx, θy, θz), global index 6·node + local. Translations are
measured from the bearing centres (the nominal axes), so a bearing node's
(ux, uy) is the journal position q of DESIGN §3.3.

The bearings are *external* forces (paper eq. 11): the assembled stiffness
holds shafts, wheels, the output load coupling and the axial stops only. The
non-linear parts — the gear mesh and the four bearings — act through ten
interface coordinates y = Uᵀx:

    y[0] = V0·x   mesh approach along the line of action (m)
    y[1] = V1·x   mesh approach gradient across the face width (m/m)
    y[2 + 2b], y[3 + 2b] = (ux, uy) of bearing b's node (m), b = 0..3

and the generalised interface forces f (N; N·m/m for f[1]) enter as U f.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np
import scipy.linalg
from threadpoolctl import threadpool_limits

from cosim.errors import BearingContactError, ConvergenceError, InputError
from cosim.limits import MAX_SPEED
from cosim.physics._jit import njit
from cosim.physics.assembly import (
    DiscElement,
    GroundSpring,
    InterfaceMap,
    ShaftElement,
    assemble,
)
from cosim.physics.bearing import (
    _FILM_OK,
    JournalBearing,
    StaticSolution,
    _film_bearings,
    film_force,
    static_equilibrium,
)
from cosim.physics.damping import damped_modes, mean_mesh_tangent, modal_damping
from cosim.physics.finite_bearing import finite_static_equilibrium
from cosim.physics.finite_bearing_table import (
    FiniteBearingTable,
    _finite_film_bearings,
    finite_bearing_table,
    finite_film_force,
    kernel_arrays,
)
from cosim.physics.gear import MeshModel, SpurGearPair, ToothDeviations, _slice_forces, mesh_vectors
from cosim.physics.shaft import (
    DEFAULT_ELEMENTS,
    HollowSection,
    disk_inertias,
    dof,
    uniform_mesh,
)

N_BEARINGS = 4
N_INTERFACE = 2 + 2 * N_BEARINGS
GRAVITY = 9.81  # m/s²


#: kinds of :meth:`kernel_form` a compiled step knows
BEARINGS_FILM = 0
BEARINGS_AFFINE = 1
BEARINGS_FINITE = 2

#: film models of :attr:`SystemParameters.film_model`
FILM_MODELS = ("short", "finite")


class BearingModel(Protocol):
    """Forces of the four bearings on their journals.

    ``evaluate(q (4, 2) m, qdot (4, 2) m/s, t s) -> (F (4, 2) N, K (4, 2, 2)
    N/m, C (4, 2, 2) N·s/m)`` with K = −∂F/∂q, C = −∂F/∂q̇.

    A model may also have ``kernel_form() -> (kind, arrays)`` describing
    *exactly* what ``evaluate`` computes as data for a compiled step: kind
    :data:`BEARINGS_FILM` with the (4, 5) film parameters of
    :func:`film_arrays`, :data:`BEARINGS_AFFINE` with the arrays of
    :func:`affine_arrays`, or :data:`BEARINGS_FINITE` with the arrays of
    :func:`cosim.physics.finite_bearing_table.kernel_arrays`. Without it the
    step calls ``evaluate``.
    """

    def evaluate(self, q: np.ndarray, qdot: np.ndarray, t: float) -> tuple: ...


def _floats(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


@njit
def _affine_bearings(f0, k, c, q0, v0, q, qdot):
    """F = F0 − K (q − q0) − C (q̇ − v0) per bearing (compiled); returns (F, K, C).

    Shapes: f0, q0, v0, q, qdot (nb, 2); k, c (nb, 2, 2). K and C are
    returned as given (constant tangents).
    """
    f = np.empty(f0.shape)
    for b in range(f0.shape[0]):
        dx = q[b, 0] - q0[b, 0]
        dy = q[b, 1] - q0[b, 1]
        dvx = qdot[b, 0] - v0[b, 0]
        dvy = qdot[b, 1] - v0[b, 1]
        for i in range(2):
            f[b, i] = (
                f0[b, i]
                - (k[b, i, 0] * dx + k[b, i, 1] * dy)
                - (c[b, i, 0] * dvx + c[b, i, 1] * dvy)
            )
    return f, k, c


def affine_arrays(force, stiffness, damping, position, velocity) -> tuple[np.ndarray, ...]:
    """The data of an affine bearing model F = F0 − K (q − q0) − C (q̇ − v0).

    Args: F0 (nb, 2) N, K (nb, 2, 2) N/m, C (nb, 2, 2) N·s/m, q0 (nb, 2) m,
    v0 (nb, 2) m/s. Returns C-contiguous float arrays in that order.
    """
    # (numpy's own conversion: a compiled call per array cost more than the
    # co-simulation's structure step spends around its kernel)
    arrays = (force, stiffness, damping, position, velocity)
    return tuple(np.ascontiguousarray(a, dtype=float) for a in arrays)


def evaluate_affine(arrays, q, qdot):
    """(F, K, C) of an affine bearing model (see :func:`affine_arrays`) at q, q̇ (nb, 2)."""
    return _affine_bearings(*arrays, _floats(q), _floats(qdot))


@njit
def _affine_at_rows(f0, k, c, q0, v0, motion, rows, out):
    n = rows.size
    q, qdot = np.empty((n, 2)), np.empty((n, 2))
    for i in range(n):
        q[i, 0], q[i, 1] = motion[rows[i], 0], motion[rows[i], 1]
        qdot[i, 0], qdot[i, 1] = motion[rows[i], 2], motion[rows[i], 3]
    f = _affine_bearings(f0, k, c, q0, v0, q, qdot)[0]
    for i in range(n):
        out[rows[i], 0], out[rows[i], 1] = f[i, 0], f[i, 1]


def affine_forces_at(arrays, motion: np.ndarray, rows: np.ndarray, out: np.ndarray) -> None:
    """Write into ``out[rows]`` ((N, 2) N) the forces of an affine bearing model
    (:func:`affine_arrays`, one bearing per row index) at the journal motion
    ``motion[rows]`` = (x, y, vx, vy) m, m/s (``motion`` a C-contiguous (N, 4) float
    array, ``rows`` int)."""
    _affine_at_rows(*arrays, motion, rows, out)


def film_arrays(bearings, speeds) -> np.ndarray:
    """(nb, 5) rows (radius m, length m, clearance m, viscosity Pa·s, speed rad/s)."""
    return np.array(
        [
            [b.diameter * 0.5, b.length, b.clearance, b.viscosity, float(w)]
            for b, w in zip(bearings, speeds, strict=True)
        ],
        dtype=float,
    )


@njit
def _film_rows(out):
    """(F (nb, 2), K (nb, 2, 2), C (nb, 2, 2)) of the (nb, 10) rows Fx, Fy, Kxx … Kyy,
    Cxx … Cyy that the compiled film models fill."""
    nb = out.shape[0]
    f = out[:, :2].copy()
    k = out[:, 2:6].copy().reshape((nb, 2, 2))
    c = out[:, 6:].copy().reshape((nb, 2, 2))
    return f, k, c


@njit
def _film_force_arrays(params, q, qdot):
    """(F (nb, 2), K (nb, 2, 2), C (nb, 2, 2), status, failing bearing) of the film model."""
    out = np.empty((params.shape[0], 10))
    status, b = _film_bearings(params, q, qdot, out)
    f, k, c = _film_rows(out)
    return f, k, c, status, b


def _raise_bearing_failure(b: int, film: Callable[[], object], model: str) -> None:
    """Raise the error of the Python film model for bearing b (0-based) whose compiled
    evaluation failed: ``film()`` evaluates it; its BearingContactError is raised as
    "bearing b+1: …" with ``.bearing = b`` (0-based, for the callers' messages)."""
    try:
        film()
    except BearingContactError as err:
        failure = BearingContactError(f"bearing {b + 1}: {err}")
        failure.bearing = b
        raise failure from None
    raise AssertionError(f"bearing {b}: the compiled film force failed, {model} did not")


class FilmBearings:
    """The non-linear short-bearing film force of each bearing (DESIGN §3.3).

    Args:
        bearings: the four bearings; speeds: their shaft speeds (rad/s).
    """

    def __init__(self, bearings, speeds) -> None:
        self.bearings, self.speeds = tuple(bearings), tuple(float(w) for w in speeds)
        self._params = None
        self._params_of = (None, None)

    def film_parameters(self) -> np.ndarray:
        """(nb, 5) float array: radius, length, clearance, viscosity, speed per bearing."""
        if self._params_of[0] is not self.bearings or self._params_of[1] is not self.speeds:
            self._params = film_arrays(self.bearings, self.speeds)
            self._params_of = (self.bearings, self.speeds)
        return self._params

    def kernel_form(self):
        """(BEARINGS_FILM, film parameters) for a compiled step."""
        return BEARINGS_FILM, self.film_parameters()

    def evaluate(self, q, qdot, t):
        q, qdot = _floats(q), _floats(qdot)
        f, k, c, status, b = _film_force_arrays(self.film_parameters(), q, qdot)
        if status != _FILM_OK:
            self.raise_failure(b, q, qdot)
        return f, k, c

    def raise_failure(self, b: int, q: np.ndarray, qdot: np.ndarray) -> None:
        """Raise the error of :func:`film_force` for bearing b at its q, q̇ (4, 2)."""
        (x, y), (vx, vy) = q[b].tolist(), qdot[b].tolist()
        bearing, speed = self.bearings[b], self.speeds[b]
        _raise_bearing_failure(
            b, lambda: film_force(bearing, x, y, vx, vy, speed, peak_pressure=False), "film_force"
        )

    def static_equilibrium(self, b: int, load) -> StaticSolution:
        """Static equilibrium of bearing b (0-based) under ``load`` (Wx, Wy) N."""
        return static_equilibrium(self.bearings[b], load, self.speeds[b])


@njit
def _finite_film_force_arrays(params, data, ranges, which, q, qdot):
    """(F (nb, 2), K (nb, 2, 2), C (nb, 2, 2), status, failing bearing) of the finite film."""
    out = np.empty((params.shape[0], 10))
    status, b = _finite_film_bearings(params, data, ranges, which, q, qdot, out)
    f, k, c = _film_rows(out)
    return f, k, c, status, b


class FiniteFilmBearings:
    """The non-linear finite-length film force of each bearing: the Reynolds
    equation with Swift–Stieber cavitation, from its precomputed table
    (:func:`~cosim.physics.finite_bearing_table.finite_film_force`).

    Args:
        bearings: the four bearings; speeds: their shaft speeds (rad/s);
        tables: the table of each bearing (default: the cached default table
            of its L/D, built on first use — seconds).
    """

    def __init__(self, bearings, speeds, tables=None) -> None:
        self.bearings, self.speeds = tuple(bearings), tuple(float(w) for w in speeds)
        if tables is None:
            tables = [finite_bearing_table(b.length / b.diameter) for b in self.bearings]
        self.tables: tuple[FiniteBearingTable, ...] = tuple(tables)
        self._arrays = kernel_arrays(self.bearings, self.speeds, self.tables)

    def kernel_form(self):
        """(BEARINGS_FINITE, table arrays) for a compiled step."""
        return BEARINGS_FINITE, self._arrays

    def evaluate(self, q, qdot, t):
        q, qdot = _floats(q), _floats(qdot)
        f, k, c, status, b = _finite_film_force_arrays(*self._arrays, q, qdot)
        if status != _FILM_OK:
            self.raise_failure(b, q, qdot)
        return f, k, c

    def raise_failure(self, b: int, q: np.ndarray, qdot: np.ndarray) -> None:
        """Raise the error of :func:`finite_film_force` for bearing b at its q, q̇ (4, 2)."""
        (x, y), (vx, vy) = q[b].tolist(), qdot[b].tolist()
        bearing, speed, table = self.bearings[b], self.speeds[b], self.tables[b]
        _raise_bearing_failure(
            b, lambda: finite_film_force(bearing, x, y, vx, vy, speed, table), "the table"
        )

    def static_equilibrium(self, b: int, load) -> StaticSolution:
        """Static equilibrium of bearing b (0-based) under ``load`` (Wx, Wy) N, on its table."""
        return finite_static_equilibrium(
            self.bearings[b], load, self.speeds[b], table=self.tables[b]
        )


class LinearBearings:
    """8 constant coefficients about each bearing's static equilibrium (DESIGN §3.4):
    F = F0 − K (q − q0) − C q̇, with F0 = −(static load).

    Args:
        loads: static journal loads (4, 2), N; statics: their StaticSolutions.
    """

    def __init__(self, loads: np.ndarray, statics) -> None:
        self.f0 = -np.asarray(loads, float)
        self.q0 = np.array([[s.x0, s.y0] for s in statics])
        self.k = np.array([np.asarray(s.K) for s in statics])
        self.c = np.array([np.asarray(s.C) for s in statics])

    def kernel_form(self):
        """(BEARINGS_AFFINE, affine arrays) for a compiled step (v0 = 0)."""
        return BEARINGS_AFFINE, affine_arrays(
            self.f0, self.k, self.c, self.q0, np.zeros_like(self.q0)
        )

    def evaluate(self, q, qdot, t):
        return evaluate_affine(self.kernel_form()[1], q, qdot)


@njit
def _assemble_interface(y, mesh_terms, fb, kb, cb, shift, has_shift):
    """Interface force f (10,) and tangents ∂f/∂y, ∂f/∂ẏ (10, 10) (compiled).

    Args:
        y: interface coordinates (10,); mesh_terms: the result of the slice
            loop (:func:`cosim.physics.gear._slice_forces`): Σwδ⁺, Σwzδ⁺,
            Σw, Σwz, Σwz²; fb, kb, cb: bearing forces (4, 2) and tangents
            (4, 2, 2); shift: L (10, 10), added as L y to f and L to ∂f/∂y
            when has_shift.
    """
    f0, f1, s0, s1, s2 = mesh_terms[0], mesh_terms[1], mesh_terms[2], mesh_terms[3], mesh_terms[4]
    n = y.shape[0]
    f = np.empty(n)
    dfdy = shift.copy() if has_shift else np.zeros((n, n))
    dfdv = np.zeros((n, n))
    f[0] = -f0
    f[1] = -f1
    dfdy[0, 0] -= s0
    dfdy[0, 1] -= s1
    dfdy[1, 0] -= s1
    dfdy[1, 1] -= s2
    for b in range(fb.shape[0]):
        r = 2 + 2 * b
        for i in range(2):
            f[r + i] = fb[b, i]
            for j in range(2):
                dfdy[r + i, r + j] -= kb[b, i, j]
                dfdv[r + i, r + j] = -cb[b, i, j]
    if has_shift:
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += shift[i, j] * y[j]
            f[i] += acc
    return f, dfdy, dfdv


@njit
def _structure_force(
    y, ydot, z, e, wz, slices, mesh_offset, shift, has_shift, kind, film, f0, k, c, q0, v0,
    finite, tables, ranges, which,
):  # fmt: skip
    """The interface force of :meth:`GearShaftModel.interface_forces` for a
    known bearing kind, compiled: the same kernels the callback calls.

    ``film`` is the data of kind BEARINGS_FILM, ``f0 … v0`` of BEARINGS_AFFINE,
    ``finite … which`` of BEARINGS_FINITE; the others are ignored.

    Returns (f, ∂f/∂y, ∂f/∂ẏ, mesh normal force N, film status, failing bearing).
    """
    mesh_terms = _slice_forces(z, e, wz, slices, y[0] - mesh_offset, y[1])
    nb = (y.shape[0] - 2) // 2
    q = y[2:].copy().reshape((nb, 2))
    qdot = ydot[2:].copy().reshape((nb, 2))
    if kind == BEARINGS_FILM:
        fb, kb, cb, status, b = _film_force_arrays(film, q, qdot)
    elif kind == BEARINGS_FINITE:
        fb, kb, cb, status, b = _finite_film_force_arrays(finite, tables, ranges, which, q, qdot)
    else:
        fb, kb, cb = _affine_bearings(f0, k, c, q0, v0, q, qdot)
        status, b = _FILM_OK, -1
    f, dfdy, dfdv = _assemble_interface(y, mesh_terms, fb, kb, cb, shift, has_shift)
    return f, dfdy, dfdv, mesh_terms[0], status, b


@dataclass(frozen=True)
class ShaftSpec:
    """One shaft: hollow circular section, wheel and bearing stations.

    Args:
        outer_diameter, inner_diameter, length: m.
        wheel_position: axial station of the wheel, as a fraction of length.
        bearing_positions: stations of the two bearings, fractions of length.
        youngs_modulus: Pa. density: kg/m³.
    """

    outer_diameter: float
    inner_diameter: float = 0.030
    length: float = 0.160
    wheel_position: float = 0.5
    bearing_positions: tuple[float, float] = (0.0, 1.0)
    youngs_modulus: float = 2.1e11
    density: float = 7800.0

    def section(self) -> HollowSection:
        return HollowSection(
            self.outer_diameter, self.inner_diameter, self.youngs_modulus, self.density
        )

    @property
    def mass(self) -> float:
        """Shaft mass (kg)."""
        return self.section().area * self.density * self.length


#: Oil viscosity of the paper's bearings (Pa·s). The paper gives none; README
#: "Model assumptions" says how this value was chosen.
DEFAULT_VISCOSITY = 0.02


def _paper_bearings(viscosity: float = DEFAULT_VISCOSITY) -> tuple[JournalBearing, ...]:
    pinion = JournalBearing(diameter=0.070, length=0.014, clearance=150e-6, viscosity=viscosity)
    gear = JournalBearing(diameter=0.090, length=0.018, clearance=110e-6, viscosity=viscosity)
    return (pinion, pinion, gear, gear)


def with_viscosity(params: SystemParameters, viscosity: float) -> SystemParameters:
    """A copy of params with every bearing's oil viscosity set to ``viscosity`` (Pa·s)."""
    return params.with_(bearings=tuple(replace(b, viscosity=viscosity) for b in params.bearings))


@dataclass(frozen=True)
class SystemParameters:
    """Everything that defines a run of the paper's system (Tables 2–4, §3).

    Units: SI. ``speed`` is the pinion speed (rad/s), ``torque`` the input
    torque (N·m), ``unbalance`` the mass-centre eccentricity m_i e of paper
    eq. (12) (m), applied at each wheel node with the shaft + wheel mass.
    ``output_coupling_stiffness`` (N·m/rad) ties the gear shaft's output end
    to ground torsionally: it removes the rigid-body rotation and carries no
    static torque, because the constant load torque C·z2/z1 balances the
    input. ``axial_stiffness`` (N/m) is an axial stop at bearings 1 and 3
    (spur gears and the bearings carry no axial load; it only removes the
    axial rigid-body modes).

    ``film_model`` is the bearings' film theory, for the static state, the
    operating geometry, the modal-damping basis, the linear coefficients and
    the non-linear film force alike: ``"short"`` (default; the paper's
    short-bearing closed form, :mod:`cosim.physics.bearing`) or ``"finite"``
    (Reynolds equation with Swift–Stieber cavitation from the cached table of
    each bearing's L/D, :mod:`cosim.physics.finite_bearing_table`).
    """

    gear: SpurGearPair = field(default_factory=SpurGearPair)
    deviations: ToothDeviations = field(default_factory=ToothDeviations)
    pinion_shaft: ShaftSpec = field(default_factory=lambda: ShaftSpec(outer_diameter=0.070))
    gear_shaft: ShaftSpec = field(default_factory=lambda: ShaftSpec(outer_diameter=0.090))
    pinion_mass: float = 2.0
    gear_mass: float = 74.0
    bearings: tuple[JournalBearing, ...] = field(default_factory=_paper_bearings)
    speed: float = 700.0
    torque: float = 200.0
    unbalance: float = 0.5e-3
    damping_ratio: float = 0.03
    gravity: bool = False
    output_coupling_stiffness: float = 1.0e4
    axial_stiffness: float = 1.0e8
    elements_per_shaft: int = DEFAULT_ELEMENTS
    slices: int = 20
    steps_per_mesh_period: int = 32
    film_model: str = "short"

    def __post_init__(self) -> None:
        checks = [
            ("speed", self.speed, 0 < self.speed <= MAX_SPEED, f"in (0, {MAX_SPEED:g}] rad/s"),
            ("torque", self.torque, self.torque > 0, "> 0 N·m"),
            ("unbalance", self.unbalance, self.unbalance >= 0, ">= 0 m"),
            ("damping_ratio", self.damping_ratio, 0 <= self.damping_ratio < 1, "in [0, 1)"),
            ("pinion_mass", self.pinion_mass, self.pinion_mass > 0, "> 0 kg"),
            ("gear_mass", self.gear_mass, self.gear_mass > 0, "> 0 kg"),
            ("elements_per_shaft", self.elements_per_shaft, self.elements_per_shaft >= 2, ">= 2"),
            ("steps_per_mesh_period", self.steps_per_mesh_period,
             self.steps_per_mesh_period >= 2, ">= 2 (time step below the mesh period)"),
            ("output_coupling_stiffness", self.output_coupling_stiffness,
             self.output_coupling_stiffness > 0, "> 0 N·m/rad"),
            ("axial_stiffness", self.axial_stiffness, self.axial_stiffness > 0, "> 0 N/m"),
        ]  # fmt: skip
        for name, value, ok, valid in checks:
            if not (ok and math.isfinite(value)):
                raise InputError(f"parameter {name} = {value!r} is out of range: must be {valid}")
        if len(self.bearings) != N_BEARINGS:
            raise InputError(f"bearings: need {N_BEARINGS} bearings, got {len(self.bearings)}")
        if self.film_model not in FILM_MODELS:
            raise InputError(
                f"parameter film_model = {self.film_model!r} is unknown: choose one of "
                f"{', '.join(FILM_MODELS)}"
            )

    @property
    def gear_speed(self) -> float:
        """Gear shaft speed (rad/s), negative: it turns the other way."""
        return -self.speed * self.gear.teeth_pinion / self.gear.teeth_gear

    @property
    def mesh_period(self) -> float:
        """Mesh period (s) at the pinion speed."""
        return 2 * math.pi / (self.speed * self.gear.teeth_pinion)

    @property
    def time_step(self) -> float:
        """Newmark time step (s): the mesh period / steps_per_mesh_period."""
        return self.mesh_period / self.steps_per_mesh_period

    def bearing_speed(self, b: int) -> float:
        """Shaft speed seen by bearing b (0-based; rad/s)."""
        return self.speed if b < 2 else self.gear_speed

    def with_(self, **changes) -> SystemParameters:
        """A copy with some parameters changed."""
        return replace(self, **changes)


def interface_tolerance(params: SystemParameters) -> np.ndarray:
    """Newton tolerances on the interface coordinates (m, m/m): 1e-10·C on
    the journals, 1e-13 m on the mesh approach (≈ 3e-8 of its static value)."""
    tol = np.empty(N_INTERFACE)
    tol[0] = 1e-13
    tol[1] = 1e-13 / params.gear.face_width
    for b in range(N_BEARINGS):
        tol[2 + 2 * b : 4 + 2 * b] = 1e-10 * params.bearings[b].clearance
    return tol


@dataclass(frozen=True)
class Layout:
    """Node positions and the DOF indices the rest of the code needs."""

    pinion_nodes: np.ndarray  # z of the pinion shaft nodes (m)
    gear_nodes: np.ndarray
    pinion_wheel_node: int
    gear_wheel_node: int
    bearing_nodes: tuple[int, int, int, int]
    input_node: int  # pinion shaft, z = 0
    output_node: int  # gear shaft, z = L

    @property
    def n_dof(self) -> int:
        return 6 * (len(self.pinion_nodes) + len(self.gear_nodes))


def _node_index(nodes: np.ndarray, z: float) -> int:
    i = int(np.argmin(np.abs(nodes - z)))
    assert abs(nodes[i] - z) < 1e-9, "station not on a node"
    return i


def build_layout(params: SystemParameters) -> Layout:
    """Mesh both shafts with nodes at the wheel and bearing stations."""
    nodes = []
    stations = []
    for spec in (params.pinion_shaft, params.gear_shaft):
        wheel = spec.wheel_position * spec.length
        bearings = [p * spec.length for p in spec.bearing_positions]
        z = uniform_mesh(spec.length, params.elements_per_shaft, [wheel, *bearings])
        nodes.append(z)
        stations.append((wheel, bearings))
    n1 = len(nodes[0])
    (w1, (b1, b2)), (w2, (b3, b4)) = stations
    return Layout(
        pinion_nodes=nodes[0],
        gear_nodes=nodes[1],
        pinion_wheel_node=_node_index(nodes[0], w1),
        gear_wheel_node=n1 + _node_index(nodes[1], w2),
        bearing_nodes=(
            _node_index(nodes[0], b1),
            _node_index(nodes[0], b2),
            n1 + _node_index(nodes[1], b3),
            n1 + _node_index(nodes[1], b4),
        ),
        input_node=0,
        output_node=n1 + len(nodes[1]) - 1,
    )


def structure_elements(params: SystemParameters, layout: Layout) -> list:
    """The elements of the paper's structure (:mod:`cosim.physics.assembly`): each
    shaft's Timoshenko elements and its wheel, the output coupling, the axial stops."""
    elements = []
    first = 0
    g = params.gear
    wheels = (
        (params.pinion_shaft, layout.pinion_nodes, params.pinion_mass,
         g.reference_radius_pinion, g.face_width_pinion, layout.pinion_wheel_node),
        (params.gear_shaft, layout.gear_nodes, params.gear_mass,
         g.reference_radius_gear, g.face_width_gear, layout.gear_wheel_node),
    )  # fmt: skip
    for spec, nodes, wheel_mass, radius, width, wheel_node in wheels:
        section = spec.section()
        for e in range(len(nodes) - 1):
            length = float(nodes[e + 1] - nodes[e])
            elements.append(ShaftElement((first + e, first + e + 1), section, length))
        polar, diametral = disk_inertias(wheel_mass, radius, spec.outer_diameter / 2, width)
        elements.append(DiscElement((wheel_node,), wheel_mass, polar, diametral))
        first += len(nodes)
    elements.append(GroundSpring((layout.output_node,), 5, params.output_coupling_stiffness))
    for b in (0, 2):
        elements.append(GroundSpring((layout.bearing_nodes[b],), 2, params.axial_stiffness))
    return elements


def assemble_structure(params: SystemParameters, layout: Layout) -> tuple[np.ndarray, np.ndarray]:
    """Mass and stiffness (kg…, N/m…) of shafts, wheels, output coupling and axial stops:
    the general assembly (:func:`cosim.physics.assembly.assemble`) of
    :func:`structure_elements`."""
    return assemble(layout.n_dof // 6, structure_elements(params, layout))


def bearing_loads(params: SystemParameters, pair: SpurGearPair, chi: float) -> np.ndarray:
    """Static loads on the four journals (N, shape (4, 2)), by the lever rule.

    Each shaft rests on two bearings, so the reactions are statically
    determinate: the mesh force C/r_b1 along the line of action (and, with
    gravity, the weights) is shared by the lever rule. The load *on the
    journal* is the force the shaft exerts on the bearing.
    """
    _, v0_unit = _line_of_action(pair, chi)
    mesh = params.torque / pair.base_radius_pinion
    loads = np.zeros((N_BEARINGS, 2))
    shafts = (
        (params.pinion_shaft, -mesh * v0_unit, params.pinion_mass, (0, 1)),
        (params.gear_shaft, mesh * v0_unit, params.gear_mass, (2, 3)),
    )
    for spec, wheel_force, wheel_mass, (ba, bb) in shafts:
        za, zb = (p * spec.length for p in spec.bearing_positions)
        forces = [(spec.wheel_position * spec.length, wheel_force)]
        if params.gravity:
            forces.append((spec.wheel_position * spec.length, np.array([0, -GRAVITY * wheel_mass])))
            forces.append((spec.length / 2, np.array([0, -GRAVITY * spec.mass])))
        for z, force in forces:
            loads[ba] += force * (zb - z) / (zb - za)
            loads[bb] += force * (z - za) / (zb - za)
    return loads


#: what :func:`l_over_d_variant` may change to keep the static eccentricities
VARIANT_ADJUSTS = ("viscosity", "clearance")


def l_over_d_variant(
    params: SystemParameters, l_over_d: float = 0.5, adjust: str = "viscosity"
) -> SystemParameters:
    """The system with bearings of another L/D in the same load-capacity class.

    Every bearing keeps its diameter and gets the length L = l_over_d·D; its
    viscosity (default) or its radial clearance is then scaled so that, under
    the *finite* film model, it carries its static load at the eccentricity
    ratio it has in ``params`` (the paper's bearings: ε ≈ 0.93 at 700 rad/s,
    200 N·m). At a fixed ε the film force scales as μ/C² (F = k_f·G·Φ̃, with
    k_f = 6μR³L/C³ and G ∝ ωεC), so one table evaluation per bearing gives the
    factor exactly. Adjusting the viscosity keeps the clearance, hence the
    displacement scale and the bearing stiffness scale W/C: only the length
    and the oil change. The match holds at the operating point of ``params``
    (speed, torque); other speeds and torques move both systems alike but not
    equally.

    Args:
        params: the base system (its film_model is kept in the variant).
        l_over_d: the new L/D of every bearing, > 0 (the table is built on first
            use, seconds).
        adjust: ``"viscosity"`` or ``"clearance"``.

    Returns:
        the new :class:`SystemParameters`.

    Raises:
        InputError: bad l_over_d or adjust. BearingContactError: a base bearing
            cannot carry its load within the table (ε ≥ 0.99).
    """
    if adjust not in VARIANT_ADJUSTS:
        raise InputError(f"adjust = {adjust!r} is unknown: choose one of {VARIANT_ADJUSTS}")
    if not (isinstance(l_over_d, (int, float)) and math.isfinite(l_over_d) and l_over_d > 0):
        raise InputError(f"l_over_d = {l_over_d!r} is out of range: must be a finite number > 0")
    # |load| by the lever rule does not depend on the operating geometry's small
    # rotation of the line of action (without gravity), so the nominal one serves
    loads = bearing_loads(params, params.gear, 0.0)
    bearings = []
    for b, base in enumerate(params.bearings):
        omega = params.bearing_speed(b)
        w = float(np.hypot(*loads[b]))
        new = replace(base, length=l_over_d * base.diameter)
        if w == 0.0:
            bearings.append(new)
            continue
        eps = finite_static_equilibrium(base, loads[b], omega).eps
        capacity = float(
            np.hypot(*finite_film_force(new, eps * base.clearance, 0, 0, 0, omega).force)
        )
        if adjust == "viscosity":
            new = replace(new, viscosity=base.viscosity * w / capacity)
        else:
            new = replace(new, clearance=base.clearance * math.sqrt(capacity / w))
        bearings.append(new)
    return params.with_(bearings=tuple(bearings))


def _line_of_action(pair: SpurGearPair, chi: float) -> tuple[float, np.ndarray]:
    """(α_w, n): the operating pressure angle and the unit line-of-action vector (x, y)."""
    aw = pair.operating_pressure_angle
    n = np.array([math.sin(aw), math.cos(aw)])
    rot = np.array([[math.cos(chi), -math.sin(chi)], [math.sin(chi), math.cos(chi)]])
    return aw, rot @ n


@dataclass(frozen=True)
class ModalForm:
    """Diagonal modal form of the structure (see :meth:`GearShaftModel.modal_form`).

    Attributes:
        shapes: Φ, mass-normalised mode shapes (n × n).
        stiffness: ω² (rad²/s²); damping: 2ζω (1/s); unit modal masses.
        interface: ΦᵀU (n × 10).
        interface_stiffness: L (10 × 10) to add back to the interface force.
    """

    shapes: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    interface: np.ndarray
    interface_stiffness: np.ndarray

    def to_modal(self, mass: np.ndarray, x: np.ndarray) -> np.ndarray:
        """η = Φᵀ M x."""
        return self.shapes.T @ (mass @ x)


@dataclass
class StaticState:
    """Static equilibrium of the whole system (paper §1-2-1).

    Attributes:
        pair: the gear pair at the operating centre distance.
        centre_line_angle: angle of the operating line of centres (rad).
        x: static DOF vector (m, rad).
        loads: static journal loads (N, (4, 2)); bearing_static: the bearing
            equilibria (eps, attitude angle, position, K, C) for those loads.
        mesh_offset: V0·x of the rigid operating placement (m); the mesh
            approach is y[0] − mesh_offset.
    """

    pair: SpurGearPair
    centre_line_angle: float
    x: np.ndarray
    loads: np.ndarray
    bearing_static: list
    mesh_offset: float


class _CondensedStatics:
    """Static solves K x = F + U f(y) condensed onto the interface.

    With K_lin = K + U L Uᵀ factored once: x = K_lin⁻¹F + K_lin⁻¹U (f + L y),
    so Newton runs on the ten interface coordinates only.
    """

    def __init__(
        self,
        k_lin: np.ndarray,
        u: np.ndarray,
        lin: np.ndarray,
        forcing: np.ndarray,
        tolerance: np.ndarray,
    ):
        self.tolerance = tolerance
        sol = scipy.linalg.lu_solve(scipy.linalg.lu_factor(k_lin), np.column_stack([forcing, u]))
        self.x_load, self.gain = sol[:, 0], sol[:, 1:]
        self.y_load = u.T @ self.x_load
        self.flex = u.T @ self.gain
        self.lin = lin

    def solve(self, force, t: float, y: np.ndarray) -> np.ndarray:
        """The static DOF vector x (m, rad) for the interface force callback ``force``."""
        zero = np.zeros(len(y))
        eye = np.eye(len(y))
        for _ in range(50):
            f, dfdy, _ = force(y, zero, t)
            residual = y - self.y_load - self.flex @ (f + self.lin @ y)
            dy = np.linalg.solve(eye - self.flex @ (dfdy + self.lin), -residual)
            y = y + dy
            if np.all(np.abs(dy) <= self.tolerance):
                f, _, _ = force(y, zero, t)
                return self.x_load + self.gain @ (f + self.lin @ y)
        raise ConvergenceError(f"static equilibrium of the structure did not converge (t = {t} s)")


class GearShaftModel:
    """The assembled system, ready for static, modal and time-domain analysis.

    Build it as ``GearShaftModel(params)``; the static state, the operating
    geometry, the modal damping and the interface vectors are then fixed.
    """

    def __init__(self, params: SystemParameters) -> None:
        # The matrices are a few hundred wide: BLAS threads only contend for
        # the cores (measured 1.9 s vs 0.19 s for a build on a loaded 2-core
        # machine), so the build runs single-threaded.
        with threadpool_limits(limits=1, user_api="blas"):
            self._build(params)

    def _build(self, params: SystemParameters) -> None:
        self.params = params
        self.layout = build_layout(params)
        self.mass, self.stiffness = assemble_structure(params, self.layout)
        n = self.layout.n_dof
        self.bearing_dofs = np.array(
            [[dof(node, 0), dof(node, 1)] for node in self.layout.bearing_nodes]
        )
        self._forcing_static = np.zeros(n)
        self._forcing_static[dof(self.layout.input_node, 5)] = params.torque
        if params.gravity:
            gy = np.zeros(n)
            gy[1::6] = 1.0
            self._forcing_static += -GRAVITY * (self.mass @ gy)
        self.static = self._solve_operating_geometry()
        self.mesh = MeshModel(self.static.pair, params.deviations, slices=params.slices)
        self.interface = self._interface_matrix(self.static.pair, self.static.centre_line_angle)
        self.damping, self.natural_frequencies, self.modes = self._modal_damping()

    # -- assembly pieces -------------------------------------------------------

    def _interface_matrix(self, pair: SpurGearPair, chi: float) -> np.ndarray:
        """U of the general interface map (one mesh, four bearings)."""
        mesh = (self.layout.pinion_wheel_node, self.layout.gear_wheel_node,
                *mesh_vectors(pair, chi))  # fmt: skip
        return InterfaceMap(1, N_BEARINGS).matrix(
            self.layout.n_dof, [mesh], self.layout.bearing_nodes
        )

    def static_forcing(self, pair: SpurGearPair) -> np.ndarray:
        """Constant external loads (N, N·m): input torque, balancing load torque, gravity."""
        f = self._forcing_static.copy()
        f[dof(self.layout.output_node, 5)] = (
            self.params.torque * pair.base_radius_gear / pair.base_radius_pinion
        )
        return f

    def torque_forcing(self, pair: SpurGearPair) -> np.ndarray:
        """The change of :meth:`static_forcing` per N·m of input torque (1/m, 1):
        the input torque and its balancing load torque (a drive's torque input)."""
        f = np.zeros(self.layout.n_dof)
        f[dof(self.layout.input_node, 5)] = 1.0
        f[dof(self.layout.output_node, 5)] = pair.base_radius_gear / pair.base_radius_pinion
        return f

    def unbalance_forcing(self) -> list[tuple[np.ndarray, Callable[[float], float]]]:
        """Rotating unbalance forces M·e·Ω² (paper eq. 12) at the wheel nodes."""
        p = self.params
        terms = []
        for node, spec, wheel_mass, speed in (
            (self.layout.pinion_wheel_node, p.pinion_shaft, p.pinion_mass, p.speed),
            (self.layout.gear_wheel_node, p.gear_shaft, p.gear_mass, p.gear_speed),
        ):
            amplitude = (spec.mass + wheel_mass) * p.unbalance * speed**2
            ex, ey = np.zeros(self.layout.n_dof), np.zeros(self.layout.n_dof)
            ex[dof(node, 0)] = amplitude
            ey[dof(node, 1)] = amplitude
            terms.append((ex, lambda t, w=speed: math.cos(w * t)))
            terms.append((ey, lambda t, w=speed: math.sin(w * t)))
        return terms

    # -- statics ---------------------------------------------------------------

    def _solve_operating_geometry(self) -> StaticState:
        """Iterate: bearing static positions → operating centre distance → mesh geometry."""
        p = self.params
        pair = p.gear
        a_nominal = pair.centre_distance
        chi = 0.0
        x = np.zeros(self.layout.n_dof)
        offset = 0.0
        for _ in range(20):
            loads = bearing_loads(p, pair, chi)
            statics = self.bearing_statics(loads)
            u = self._interface_matrix(pair, chi)
            mesh = MeshModel(pair, p.deviations, slices=p.slices)
            solver = self._static_solver(u, mesh, statics, self.static_forcing(pair))
            x = self._static_solve(solver, mesh, offset, 0.0, statics, self.nonlinear_bearings)
            pw, gw = self.layout.pinion_wheel_node, self.layout.gear_wheel_node
            o1 = x[[dof(pw, 0), dof(pw, 1)]]
            o2 = np.array([a_nominal, 0.0]) + x[[dof(gw, 0), dof(gw, 1)]]
            d = o2 - o1
            a_new, chi_new = float(np.hypot(*d)), float(math.atan2(d[1], d[0]))
            x_ref = np.zeros(self.layout.n_dof)
            x_ref[[dof(pw, 0), dof(pw, 1)]] = o1
            x_ref[[dof(gw, 0), dof(gw, 1)]] = x[[dof(gw, 0), dof(gw, 1)]]
            done = abs(a_new - pair.centre_distance) < 1e-12 and abs(chi_new - chi) < 1e-12
            pair = pair.with_centre_distance(a_new)
            chi = chi_new
            offset = float(mesh_vectors(pair, chi)[0] @ self._wheel_vector(x_ref))
            if done:
                break
        else:  # pragma: no cover - the geometry converges in a few passes
            raise ConvergenceError("operating centre distance did not converge")
        return StaticState(pair, chi, x, loads, statics, offset)

    def _wheel_vector(self, x: np.ndarray) -> np.ndarray:
        pw, gw = self.layout.pinion_wheel_node, self.layout.gear_wheel_node
        return np.concatenate([x[6 * pw : 6 * pw + 6], x[6 * gw : 6 * gw + 6]])

    def bearing_statics(self, loads: np.ndarray) -> list:
        """Static equilibria (StaticSolution) of the four bearings under ``loads``
        (4, 2) N, with the film model of the parameters (that of
        :attr:`nonlinear_bearings`)."""
        film = self.nonlinear_bearings
        return [film.static_equilibrium(b, loads[b]) for b in range(N_BEARINGS)]

    @property
    def nonlinear_bearings(self) -> FilmBearings | FiniteFilmBearings:
        """Bearing model: the non-linear film force and its tangents — the
        short-bearing closed form, or the finite bearing's table
        (``params.film_model``). Made once (the finite one stacks its tables)."""
        if self.__dict__.get("_nonlinear_bearings") is None:
            p = self.params
            speeds = [p.bearing_speed(b) for b in range(N_BEARINGS)]
            film = FiniteFilmBearings if p.film_model == "finite" else FilmBearings
            self._nonlinear_bearings = film(p.bearings, speeds)
        return self._nonlinear_bearings

    @property
    def linear_bearings(self) -> LinearBearings:
        """Bearing model: 8 constant coefficients about the static equilibrium."""
        return LinearBearings(self.static.loads, self.static.bearing_static)

    def interface_forces(
        self,
        mesh: MeshModel,
        mesh_offset: float,
        bearings: BearingModel,
        shift: np.ndarray | None = None,
    ):
        """The interface force callback f(y, ẏ, t) for :class:`CondensedNewmark`.

        Mesh contact points are located from rigid-body kinematics (pinion
        angle = speed·t + the ``drive`` dict's "phase") once per time instant and
        reused across iterations
        and calls. ``shift`` (10 × 10) adds L·y to the force and L to its
        tangent (the modal form's linearised interface stiffness). The
        returned callable records the last total mesh force (N) in its
        ``last`` dict; ``points_at(t)`` gives its (cached) contact points, and
        ``shift``, ``has_shift``, ``mesh_offset`` what it was built with, for
        a compiled step that evaluates the same force (:mod:`dynamics`).
        """
        speed = self.params.speed
        cache: dict = {"t": None, "points": None}
        last: dict = {}
        # a drive's phase φ (rad): the pinion angle is speed·t + φ (cosim.physics.drive)
        drive: dict = {"phase": 0.0}
        has_shift = shift is not None
        shift = np.zeros((N_INTERFACE, N_INTERFACE)) if shift is None else _floats(shift)

        def points_at(t: float):
            """The mesh contact points at time t (s), cached per instant."""
            key = (t, drive["phase"])
            if cache["t"] != key:
                cache["t"], cache["points"] = key, mesh.contact_points(speed * t + drive["phase"])
            return cache["points"]

        def force(y: np.ndarray, ydot: np.ndarray, t: float):
            y, ydot = _floats(y), _floats(ydot)
            pts = points_at(t)
            mesh_terms = _slice_forces(pts.z, pts.e, pts._wz, pts.slices, y[0] - mesh_offset, y[1])
            fb, kb, cb = bearings.evaluate(
                y[2:].reshape(N_BEARINGS, 2), ydot[2:].reshape(N_BEARINGS, 2), t
            )
            f, dfdy, dfdv = _assemble_interface(
                y, mesh_terms, _floats(fb), _floats(kb), _floats(cb), shift, has_shift
            )
            last["mesh_force"] = mesh_terms[0]
            return f, dfdy, dfdv

        force.last = last  # type: ignore[attr-defined]
        force.drive = drive  # type: ignore[attr-defined]
        force.points_at = points_at  # type: ignore[attr-defined]
        force.shift = shift  # type: ignore[attr-defined]
        force.has_shift = has_shift  # type: ignore[attr-defined]
        force.mesh_offset = mesh_offset  # type: ignore[attr-defined]
        return force

    def _static_solver(self, u, mesh, statics, forcing) -> _CondensedStatics:
        lin = self.linear_interface_stiffness(mesh, statics)
        tol = interface_tolerance(self.params)
        return _CondensedStatics(self.stiffness + u @ lin @ u.T, u, lin, forcing, tol)

    def _static_solve(
        self, solver, mesh, mesh_offset, t, statics, bearings, y_start=None
    ) -> np.ndarray:
        """Static equilibrium K x = F + U f(Uᵀx, 0, t), solved on the interface.

        Newton on the ten interface coordinates, started from the bearing
        static positions and the mean mesh approach (or ``y_start``).
        """
        if y_start is None:
            p = self.params
            y_start = np.zeros(N_INTERFACE)
            approach = p.torque / p.gear.base_radius_pinion / p.gear.mean_mesh_stiffness
            y_start[0] = mesh_offset + approach
            for b, st in enumerate(statics):
                y_start[2 + 2 * b : 4 + 2 * b] = (st.x0, st.y0)
        force = self.interface_forces(mesh, mesh_offset, bearings)
        return solver.solve(force, t, y_start)

    def static_under(self, bearings: BearingModel, y_start: np.ndarray | None = None) -> np.ndarray:
        """Static DOF vector x (m, rad) at t = 0 with the bearing model ``bearings``.

        The structure's own operating geometry (centre distance, line of
        centres, mesh placement) is kept; only the journal supports change —
        e.g. a :class:`~cosim.physics.dynamics.BearingLinearisation` from
        bearing FMUs, so a master can find the coupled static equilibrium.

        Args:
            bearings: bearing model evaluated at rest (q̇ = 0).
            y_start: Newton start on the interface (default: Uᵀ x_static).
        """
        st = self.static
        y0 = self.interface.T @ st.x if y_start is None else y_start
        return self._static_solve(
            self._operating_statics(), self.mesh, st.mesh_offset, 0.0, st.bearing_static,
            bearings, y0,
        )  # fmt: skip

    def _operating_statics(self) -> _CondensedStatics:
        """The static solver of the operating geometry (factored once, then kept)."""
        if self.__dict__.get("_statics_solver") is None:
            st = self.static
            self._statics_solver = self._static_solver(
                self.interface, self.mesh, st.bearing_static, self.static_forcing(st.pair)
            )
        return self._statics_solver

    def quasi_static(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Quasi-static mesh force (N) and transmission error (m) at the given instants.

        Same model, no inertia: static equilibrium at each rigid-body pinion
        angle (used for the dynamic tooth load factor R).
        """
        st = self.static
        force = self.interface_forces(self.mesh, st.mesh_offset, self.nonlinear_bearings)
        solver = self._operating_statics()
        out_f, out_te = np.zeros(len(times)), np.zeros(len(times))
        y = self.interface.T @ st.x
        for i, t in enumerate(times):
            x = self._static_solve(
                solver, self.mesh, st.mesh_offset, float(t), st.bearing_static,
                self.nonlinear_bearings, y,
            )  # fmt: skip
            y = self.interface.T @ x
            force(y, np.zeros(N_INTERFACE), float(t))
            out_f[i] = force.last["mesh_force"]
            out_te[i] = y[0] - st.mesh_offset
        return out_f, out_te

    def quasi_static_mesh_force_max(self) -> float:
        """Max quasi-static mesh force (N) over one mesh period, sampled at the
        time steps: the reference of the dynamic tooth load factor R."""
        if not hasattr(self, "_qs_max"):
            p = self.params
            forces, _ = self.quasi_static(np.arange(p.steps_per_mesh_period) * p.time_step)
            self._qs_max = float(forces.max())
        return self._qs_max

    # -- modal damping ---------------------------------------------------------

    def linear_interface_stiffness(self, mesh=None, statics=None) -> np.ndarray:
        """L (10 × 10): mean mesh stiffness and symmetric static bearing stiffness
        on the interface coordinates (N/m…), so that K_lin = K + U L Uᵀ.

        Args:
            mesh, statics: the mesh model and bearing equilibria (default: the model's).
        """
        mesh = self.mesh if mesh is None else mesh
        statics = self.static.bearing_static if statics is None else statics
        lin = np.zeros((N_INTERFACE, N_INTERFACE))
        lin[:2, :2] = mean_mesh_tangent(mesh, self.params.steps_per_mesh_period)
        for b, st in enumerate(statics):
            kb = np.asarray(st.K)
            lin[2 + 2 * b : 4 + 2 * b, 2 + 2 * b : 4 + 2 * b] = 0.5 * (kb + kb.T)
        return lin

    def linearised_stiffness(self) -> np.ndarray:
        """K_lin = K + U L Uᵀ: the structure on its linearised bearings and mean mesh (N/m…)."""
        return (
            self.stiffness + self.interface @ self.linear_interface_stiffness() @ self.interface.T
        )

    def linearised_system(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M, C, K of the structure on its 8-coefficient bearings and the mean mesh.

        Unlike :meth:`linearised_stiffness` (the symmetric part of the bearing
        stiffness, on which the modes and the modal damping are built), the
        bearings enter with their full, asymmetric K and their damping C at the
        static equilibrium: the system whose free motion a linear-bearing run
        integrates (kg…, N·s/m…, N/m…).
        """
        k_if = np.zeros((N_INTERFACE, N_INTERFACE))
        c_if = np.zeros((N_INTERFACE, N_INTERFACE))
        k_if[:2, :2] = self.linear_interface_stiffness()[:2, :2]
        for b, st in enumerate(self.static.bearing_static):
            k_if[2 + 2 * b : 4 + 2 * b, 2 + 2 * b : 4 + 2 * b] = st.K
            c_if[2 + 2 * b : 4 + 2 * b, 2 + 2 * b : 4 + 2 * b] = st.C
        u = self.interface
        return self.mass, self.damping + u @ c_if @ u.T, self.stiffness + u @ k_if @ u.T

    def damped_modes(self) -> tuple[np.ndarray, np.ndarray]:
        """Damped natural frequencies (Hz) and damping ratios of :meth:`linearised_system`.

        The eigenvalues λ of the state-space form, computed on the full modal
        basis (an exact change of coordinates): f = Im λ / 2π, ζ = −Re λ / |λ|,
        the underdamped ones sorted by frequency. A negative ζ is an unstable
        mode (oil whirl); overdamped (real) eigenvalues are left out.
        """
        _, c, k = self.linearised_system()
        return damped_modes(c, k, self.modes)

    def _modal_damping(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """C = M Φ diag(2ζω) Φᵀ M on the modes of the linearised system (N·s/m…).

        Returns (C, natural frequencies in Hz, mass-normalised mode shapes Φ).
        """
        return modal_damping(self.linearised_stiffness(), self.mass, self.params.damping_ratio)

    def modal_form(self) -> ModalForm:
        """The equations of motion in the modal coordinates η (x = Φ η).

        ΦᵀMΦ = I, ΦᵀCΦ = diag(2ζω), ΦᵀK_linΦ = diag(ω²): the linear part is
        diagonal and the interface stays low-rank, so a Newmark step costs
        O(n·m). The linearised interface stiffness L that K_lin contains is
        given back through the interface force (f + L y). With every mode kept
        this is an exact change of coordinates of the physical equations.
        """
        omega = 2 * math.pi * self.natural_frequencies
        return ModalForm(
            shapes=self.modes,
            stiffness=omega**2,
            damping=2 * self.params.damping_ratio * omega,
            interface=self.modes.T @ self.interface,
            interface_stiffness=self.linear_interface_stiffness(),
        )

    # -- facts -----------------------------------------------------------------

    def mode_energy_shares(self, k: int) -> dict[str, float]:
        """Strain energy of mode k split into mesh, bearings, shaft bending,
        torsion and axial parts (fractions summing to 1)."""
        shape = self.modes[:, k]
        y = self.interface.T @ shape
        lin = self.linear_interface_stiffness()
        parts = {"mesh": y[:2] @ lin[:2, :2] @ y[:2], "bearings": y[2:] @ lin[2:, 2:] @ y[2:]}
        for name, locals_ in (("bending", (0, 1, 3, 4)), ("torsion", (5,)), ("axial", (2,))):
            idx = np.concatenate([np.arange(j, self.layout.n_dof, 6) for j in locals_])
            parts[name] = shape[idx] @ self.stiffness[np.ix_(idx, idx)] @ shape[idx]
        total = sum(parts.values())
        return {name: float(v / total) for name, v in parts.items()}

    def mode_type(self, k: int) -> str:
        """The dominant strain-energy part of mode k: mesh, bearings, bending, torsion or axial."""
        shares = self.mode_energy_shares(k)
        return max(shares, key=shares.get)
