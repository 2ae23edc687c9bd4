"""A system description → the assembled model: statics, damping, stepping (issue 19).

:class:`SystemModel` builds the elements of a :class:`SystemDescription`
(Timoshenko elements per shaft section, discs, torsional couplings and axial
stops as ground springs) with :func:`cosim.physics.assembly.assemble`, places
one thin-slice :class:`~cosim.physics.gear.MeshModel` per mesh on its own line
of action, and solves the operating geometry and the static state for N
bearings and M meshes as :class:`~cosim.physics.structure.GearShaftModel`
does for the paper's one case (the same kernels: the mesh slice loop, the
film models, the condensed static Newton, the modal damping).

Frames and DOFs: shafts in file order, nodes in z order, 6 DOF per node,
translations measured from each shaft's nominal axis (its ``position``).
Interface y = Uᵀx: 2 per mesh (approach V0·x m, gradient V1·x m/m), then 2
per bearing (the journal's ux, uy, m; minus its pedestal's x, y when the bearing
sits on a ``[[mounts]]`` pedestal) — :class:`~cosim.physics.assembly.InterfaceMap`.
Each mount adds two DOFs (pedestal x, y) after the nodes' ones (issue 20).

Sense of rotation: the driving shaft turns counter-clockwise seen from +z
(speed > 0); every external mesh reverses it. A mesh whose driving wheel
turns clockwise has the mirror-image line of action (see
:func:`oriented_mesh_vectors`).
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from cosim.errors import BearingContactError, ConvergenceError, InputError
from cosim.physics.assembly import (
    DiscElement,
    GroundSpring,
    InterfaceMap,
    PedestalElement,
    ShaftElement,
    add_pedestals,
    assemble,
)
from cosim.physics.bearing import JournalBearing
from cosim.physics.damping import damped_modes, mean_mesh_tangent, modal_damping
from cosim.physics.drive import (
    Drive,
    bearings_at_speeds,
    cages_at_phase,
    shaft_unbalance_weights,
)
from cosim.physics.gear import (
    MeshModel,
    SpurGearPair,
    ToothDeviations,
    _slice_forces,
    helical_mesh_vectors,
    mesh_vectors,
)
from cosim.physics.newmark import (
    NOTHING_KEPT,
    CondensedNewmark,
    NewmarkState,
    StepReport,
    _vector,
)
from cosim.physics.shaft import HollowSection, disk_inertias, dof, uniform_mesh
from cosim.physics.structure import (
    GRAVITY,
    FilmBearings,
    FiniteFilmBearings,
    ModalForm,
    _CondensedStatics,
    affine_arrays,
    evaluate_affine,
)
from cosim.physics.system.description import SystemDescription, _pair_kwargs, gear_chain
from cosim.physics.system.kernel import (
    STEP_BEARING,
    STEP_NOT_CONVERGED,
    STEP_SINGULAR,
    _system_interface,
    _system_step,
)


@dataclass(frozen=True)
class RatedSpurGearPair(SpurGearPair):
    """A spur pair whose mesh stiffness may be given instead of ISO 6336's.

    ``stiffness_kind``: "iso6336" (the parent's), "single" (c' given, N/m per m
    of face width; c_γα = c'(0.75 ε_α + 0.25) as ISO) or "mean" (c_γα·b given, N/m).
    """

    stiffness_kind: str = "iso6336"
    stiffness_value: float = 0.0

    @property
    def single_stiffness(self) -> float:
        if self.stiffness_kind == "single":
            return self.stiffness_value
        return super().single_stiffness

    @property
    def mesh_stiffness(self) -> float:
        if self.stiffness_kind == "mean":
            return self.stiffness_value / self.face_width
        return super().mesh_stiffness


def oriented_mesh_vectors(pair: SpurGearPair, chi: float, sense: int):
    """V0, V1 (12,) of a mesh whose driving wheel turns with ``sense`` (+1 CCW, −1 CW).

    sense = +1 is :func:`cosim.physics.gear.mesh_vectors`. For −1 the base
    plane is the mirror image about the line of centres: n = R(χ)(sin α_w,
    −cos α_w), and the torsional terms change sign (T1 × n = −r_b1 e_z).
    A helical pair: :func:`cosim.physics.gear.helical_mesh_vectors`.
    """
    if pair.is_helical:
        return helical_mesh_vectors(pair, chi, sense)
    if sense > 0:
        return mesh_vectors(pair, chi)
    aw = pair.operating_pressure_angle
    c, s = math.cos(chi), math.sin(chi)
    local = np.array([math.sin(aw), -math.cos(aw)])
    n = np.array([c * local[0] - s * local[1], s * local[0] + c * local[1], 0.0])
    ez_x_n = np.array([-n[1], n[0], 0.0])
    v0, v1 = np.zeros(12), np.zeros(12)
    v0[0:3] = n
    v0[5] = -pair.base_radius_pinion
    v0[6:9] = -n
    v0[11] = -pair.base_radius_gear
    v1[3:6] = ez_x_n
    v1[9:12] = -ez_x_n
    return v0, v1


@dataclass(frozen=True)
class SpringStatic:
    """Static state of a spring bearing: position (m) under its load, K (N/m), C (N s/m)."""

    x0: float
    y0: float
    K: np.ndarray
    C: np.ndarray


@dataclass(frozen=True)
class RollingStatic:
    """Static state of a rolling-element bearing at t = 0 (its cage angle then):
    position (m) under its load, the contact tangents K (N/m), C (N s/m) there."""

    x0: float
    y0: float
    K: np.ndarray
    C: np.ndarray


class RollingBearings:
    """The contact forces of rolling-element bearings (issue 23): each bearing's
    :func:`cosim.physics.rolling_bearing.rolling_force` at the cage angle
    θ_cage(t) = θ_0 + ω_cage t, ω_cage = ω/2 (1 − d cos α / D_p) at its shaft's
    constant speed ω — what the RollingElementBearing FMU's state is after doStep
    to t at that speed (the same function computes both).

    Args:
        bearings: the :class:`~cosim.physics.rolling_bearing.RollingBearing` of each;
        speeds: shaft speeds (rad/s, signed); cage_angles: θ_0 (rad) at t = 0.
    """

    def __init__(self, bearings, speeds, cage_angles) -> None:
        self.bearings = tuple(bearings)
        self.start = tuple(float(a) for a in cage_angles)
        self.cage_speeds = tuple(b.cage_speed(float(w)) for b, w in
                                 zip(self.bearings, speeds, strict=True))  # fmt: skip
        #: a run-up's angle gained over the nominal rotation (rad of the driving shaft,
        #: cosim.physics.drive's phase φ) and each cage's share of it, ω_cage0/ω0
        self.phase, self.phase_gain = 0.0, (0.0,) * len(self.bearings)

    def cage_angle(self, b: int, t: float) -> float:
        """θ_cage (rad) of bearing b at time t (s): θ_0 + ω_cage t, plus in a run-up
        the cage's share of the drive's phase, ∫(ω_cage − ω_cage0) dt = (ω_cage0/ω0) φ
        (the cage speed is proportional to the driving shaft's)."""
        return self.start[b] + self.cage_speeds[b] * t + self.phase_gain[b] * self.phase

    def at_drive(self, phase: float, speed0: float) -> RollingBearings:
        """A copy whose cages follow a drive that gained ``phase`` (rad) over its
        nominal speed ``speed0`` (rad/s)."""
        new = copy.copy(self)
        new.phase = float(phase)
        new.phase_gain = tuple(w / speed0 for w in self.cage_speeds)
        return new

    def evaluate(self, q, qdot, t):
        from cosim.physics.rolling_bearing import rolling_force

        n = len(self.bearings)
        f, k, c = np.empty((n, 2)), np.empty((n, 2, 2)), np.empty((n, 2, 2))
        q, qdot = np.asarray(q, float), np.asarray(qdot, float)
        for b, bearing in enumerate(self.bearings):
            st = rolling_force(bearing, float(q[b, 0]), float(q[b, 1]), float(qdot[b, 0]),
                               float(qdot[b, 1]), self.cage_angle(b, float(t)))  # fmt: skip
            f[b] = (st.fx, st.fy)
            k[b], c[b] = st.K, st.C
        return f, k, c

    def static_equilibrium(self, b: int, load) -> RollingStatic:
        """Bearing b's journal position under ``load`` (Wx, Wy) N at t = 0."""
        from cosim.physics.rolling_bearing import static_equilibrium

        eq = static_equilibrium(self.bearings[b], load, cage_angle=self.start[b])
        return RollingStatic(eq.x0, eq.y0, eq.state.K, eq.state.C)


class GroovedFilmBearings:
    """The finite-length film of grooved bearings (issue 23): a direct Reynolds
    solve per evaluation with the bearing's axial grooves
    (:func:`cosim.physics.finite_bearing.finite_film_force_direct`, default grid,
    film start free), as the FiniteJournalBearing FMU with groove parameters."""

    def __init__(self, bearings, speeds, grooves) -> None:
        self.bearings, self.speeds = tuple(bearings), tuple(float(w) for w in speeds)
        self.grooves = tuple(tuple(g) for g in grooves)
        self._last: dict = {}  # bearing -> its last static solution (a warm start)

    def evaluate(self, q, qdot, t):
        from cosim.physics.finite_bearing import finite_film_force_direct

        n = len(self.bearings)
        f, k, c = np.empty((n, 2)), np.empty((n, 2, 2)), np.empty((n, 2, 2))
        q, qdot = np.asarray(q, float), np.asarray(qdot, float)
        for b, bearing in enumerate(self.bearings):
            try:
                st = finite_film_force_direct(
                    bearing, float(q[b, 0]), float(q[b, 1]), float(qdot[b, 0]),
                    float(qdot[b, 1]), self.speeds[b], grooves=self.grooves[b],
                )  # fmt: skip
            except BearingContactError as err:
                err.bearing = b
                raise
            f[b] = (st.fx, st.fy)
            k[b] = ((st.kxx, st.kxy), (st.kyx, st.kyy))
            c[b] = ((st.cxx, st.cxy), (st.cyx, st.cyy))
        return f, k, c

    def static_equilibrium(self, b: int, load):
        from cosim.physics.finite_bearing import finite_static_equilibrium

        last = self._last.get(b)  # the operating-geometry passes move the load a little
        start = None if last is None else (last.x0, last.y0)
        sol = finite_static_equilibrium(self.bearings[b], load, self.speeds[b], model="direct",
                                        grooves=self.grooves[b], start=start)  # fmt: skip
        self._last[b] = sol
        return sol


class MixedBearings:
    """The forces of N bearings of several models, evaluated by model group.

    Args:
        groups: (indices, model) pairs; each model has ``evaluate(q, qdot, t)`` on
            its own bearings (FilmBearings, FiniteFilmBearings, or affine arrays).
        names: the bearing names, for error messages.
    """

    def __init__(self, n: int, groups, names) -> None:
        self.n, self.names = n, list(names)
        self.groups = []
        for idx, model in groups:
            idx = np.asarray(idx)
            contiguous = np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx)))
            self.groups.append((slice(idx[0], idx[0] + len(idx)) if contiguous else idx, model))

    def kernel_form(self):
        """The arrays of :func:`~cosim.physics.system.kernel._system_force` for these
        bearings: (film_idx, film, fin_idx, *finite, aff_idx, *affine), or None when a
        group is of a kind the compiled step does not know."""
        if self.__dict__.get("_kernel") is None:
            nb = self.n
            none = np.zeros(0, dtype=np.int64)
            film, film_idx = np.zeros((0, 5)), none
            finite = (np.zeros((0, 4)), np.zeros((1, 3, 4, 2, 2)), np.zeros((1, 2)), none)
            fin_idx = none
            affine = affine_arrays(np.zeros((0, 2)), np.zeros((0, 2, 2)), np.zeros((0, 2, 2)),
                                   np.zeros((0, 2)), np.zeros((0, 2)))  # fmt: skip
            aff_idx = none
            for idx, model in self.groups:
                where = np.arange(nb, dtype=np.int64)[idx]
                if isinstance(model, FilmBearings):
                    film, film_idx = model.film_parameters(), where
                elif isinstance(model, FiniteFilmBearings):
                    finite, fin_idx = model.kernel_form()[1], where
                elif isinstance(model, _Affine):
                    affine, aff_idx = model.arrays, where
                else:
                    return None
            self._kernel = (film_idx, film, fin_idx, *finite, aff_idx, *affine)
        return self._kernel

    def evaluate(self, q, qdot, t):
        whole = self.groups[0][0] if len(self.groups) == 1 else None
        if isinstance(whole, slice) and whole == slice(0, self.n):
            return self._evaluate(self.groups[0], q, qdot, t)
        f = np.empty((self.n, 2))
        k = np.empty((self.n, 2, 2))
        c = np.empty((self.n, 2, 2))
        for group in self.groups:
            idx = group[0]
            f[idx], k[idx], c[idx] = self._evaluate(group, q[idx], qdot[idx], t)
        return f, k, c

    def _evaluate(self, group, q, qdot, t):
        idx, model = group
        try:
            return model.evaluate(q, qdot, t)
        except BearingContactError as err:
            first = idx.start if isinstance(idx, slice) else None
            local = getattr(err, "bearing", 0)
            b = first + local if first is not None else int(idx[local])
            reason = re.sub(r"^bearing \d+: ", "", str(err))  # the group's own numbering
            failure = BearingContactError(f"bearing {self.names[b]!r}: {reason}")
            failure.bearing = int(b)
            raise failure from None


class _Affine:
    """F = F0 − K (q − q0) − C q̇ for a group of bearings (spring or linear film)."""

    def __init__(self, f0, k, c, q0) -> None:
        self.arrays = affine_arrays(f0, k, c, q0, np.zeros_like(np.asarray(q0, float)))

    def evaluate(self, q, qdot, t):
        return evaluate_affine(self.arrays, q, qdot)


@dataclass
class MeshPlacement:
    """A mesh in the assembled model: wheel nodes, the driving wheel's sense and speed."""

    name: str
    nodes: tuple[int, int]
    sense: int
    speed: float  # rad/s, |driving wheel speed|
    pair: SpurGearPair  # nominal (file) pair
    deviations: ToothDeviations
    slices: int
    torque: float  # N m on the driving wheel
    lumped: float | None = None  # N/m: the linearised mesh is exactly this point spring


@dataclass
class SystemStatic:
    """Static equilibrium: operating pairs, line-of-centres angles (rad), x (m, rad),
    bearing loads (N, (N, 2)), bearing equilibria, mesh offsets (m)."""

    pairs: list
    angles: list
    x: np.ndarray
    loads: np.ndarray
    bearing_static: list
    offsets: list


class SystemModel:
    """The assembled system of a :class:`SystemDescription`.

    Args:
        system: the validated file. film: override every film bearing's theory
            ("short" or "finite"), e.g. ``cosim run --bearing finite``.
    """

    def __init__(self, system: SystemDescription, film: str | None = None) -> None:
        with threadpool_limits(limits=1, user_api="blas"):
            self._build(system, film)

    # -- layout and assembly ---------------------------------------------------

    def _build(self, system: SystemDescription, film: str | None) -> None:
        self.system = system
        self.film = film
        self.bearing_names = [b.name for b in system.bearings]
        self.mesh_names = [m.name for m in system.meshes]
        self._layout()
        self._speeds()
        self._check_unbalances()
        mass, stiffness = assemble(self.n_nodes, self._elements())
        pedestals = self._pedestals()
        self.mass, self.stiffness, self.mount_damping = add_pedestals(mass, stiffness, pedestals)
        self.map = InterfaceMap(len(system.meshes), len(system.bearings))
        self._forcing_static = np.zeros(self.n_dof)
        self._forcing_static[dof(self.drive_node, 5)] = system.drive.torque
        if system.solver.gravity:
            self._forcing_static += -GRAVITY * (self.mass @ self._gravity_direction())
        self.static = self._solve_operating_geometry()
        self.meshes = [self._mesh_model(p, pair) for p, pair in
                       zip(self.placements, self.static.pairs, strict=True)]  # fmt: skip
        self.interface = self._interface_matrix(self.static.pairs, self.static.angles)
        self.damping, self.natural_frequencies, self.modes = self._modal_damping()

    def _layout(self) -> None:
        s = self.system
        self.shaft_nodes, self.node_shaft, z_all = [], [], []
        for k, shaft in enumerate(s.shafts):
            stations = [w.z for w in s.wheels if w.shaft == shaft.name]
            stations += [b.z for b in s.bearings if b.shaft == shaft.name]
            stations += [c.z for c in s.couplings if c.shaft == shaft.name]
            for t in (s.drive, s.load):
                if t.shaft == shaft.name:
                    stations.append(t.z)
            nodes, sections, z0 = [shaft.z_start], [], shaft.z_start
            for sec in shaft.sections:
                inside = [z - z0 for z in stations if z0 <= z <= z0 + sec.length]
                local = uniform_mesh(sec.length, sec.elements, inside)
                nodes.extend((z0 + local[1:]).tolist())
                sections.extend([sec] * (len(local) - 1))
                z0 += sec.length
            first = len(z_all)
            self.shaft_nodes.append((first, np.array(nodes), sections, shaft))
            z_all.extend(nodes)
            self.node_shaft.extend([k] * len(nodes))
        self.node_z = np.array(z_all)
        self.n_nodes = len(z_all)
        #: mounts (issue 20): two DOFs (x, y) each, after the nodes' 6 per node
        self.mount_names = [m.name for m in s.mounts]
        self.mount_dofs = [(6 * self.n_nodes + 2 * k, 6 * self.n_nodes + 2 * k + 1)
                           for k in range(len(s.mounts))]  # fmt: skip
        self.n_dof = 6 * self.n_nodes + 2 * len(s.mounts)
        index = {name: k for k, name in enumerate(self.mount_names)}
        #: per bearing: its pedestal's (x, y) DOFs, or None on rigid ground
        self.bearing_pedestal = [None if b.mount is None else self.mount_dofs[index[b.mount]]
                                 for b in s.bearings]  # fmt: skip
        self.wheel_nodes = {w.name: self.node_at(w.shaft, w.z) for w in s.wheels}
        self.bearing_nodes = [self.node_at(b.shaft, b.z) for b in s.bearings]
        self.drive_node = self.node_at(s.drive.shaft, s.drive.z)
        self.load_node = self.node_at(s.load.shaft, s.load.z)

    def _gravity_direction(self) -> np.ndarray:
        """1 on every uy and every pedestal's y (gravity along −y)."""
        gy = np.zeros(self.n_dof)
        gy[1 : 6 * self.n_nodes : 6] = 1.0
        for _, dy in self.mount_dofs:
            gy[dy] = 1.0
        return gy

    def _pedestals(self) -> list[PedestalElement]:
        return [PedestalElement(d, m.mass, m.stiffness, m.damping)
                for m, d in zip(self.system.mounts, self.mount_dofs, strict=True)]  # fmt: skip

    def mount_motion(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each pedestal's (x, y) displacement (m) and velocity (m/s), shape (mounts, 2),
        of the physical DOF vectors x, v."""
        rows = np.array(self.mount_dofs, dtype=np.int64).reshape(-1, 2)
        return x[rows], v[rows]

    def node_at(self, shaft: str, z: float) -> int:
        """The global node of a station z (m) on a shaft."""
        first, nodes, _, _ = self.shaft_nodes[self.system.shaft_index(shaft)]
        i = int(np.argmin(np.abs(nodes - z)))
        if abs(nodes[i] - z) > 1e-9 * max(1.0, abs(z)):  # pragma: no cover - stations are nodes
            raise AssertionError(f"station {z} on shaft {shaft} is not a node")
        return first + i

    def _speeds(self) -> None:
        """Shaft speeds (rad/s, signed) and the meshes' torques along the gear chain."""
        s = self.system
        by_wheel = {w.name: w for w in s.wheels}
        self.shaft_speed = {s.drive.shaft: s.drive.speed}
        torque = s.drive.torque
        self.placements = []
        for mesh in gear_chain(s.meshes, by_wheel, s.drive.shaft):
            w1, w2 = (by_wheel[w] for w in mesh.wheels)
            pair = self._pair(mesh)
            omega = self.shaft_speed[w1.shaft]
            self.shaft_speed[w2.shaft] = -omega * pair.teeth_pinion / pair.teeth_gear
            dev = ToothDeviations(mesh.tip_relief, mesh.tip_relief_length, mesh.tip_relief,
                                  mesh.tip_relief_length)  # fmt: skip
            self.placements.append(MeshPlacement(
                mesh.name, (self.wheel_nodes[w1.name], self.wheel_nodes[w2.name]),
                1 if omega > 0 else -1, abs(omega), pair, dev, mesh.slices, torque,
                mesh.stiffness.value if mesh.stiffness.kind == "lumped" else None,
            ))  # fmt: skip
            torque = torque * pair.base_radius_gear / pair.base_radius_pinion
        # placements follow the file's mesh order (interface columns, results)
        order = {m: i for i, m in enumerate(self.mesh_names)}
        self.placements.sort(key=lambda p: order[p.name])
        self.load_torque = torque
        load_sense = 1 if self.shaft_speed[s.load.shaft] > 0 else -1
        self.load_torque_signed = -load_sense * torque

    @staticmethod
    def _pair(mesh) -> SpurGearPair:
        kw = _pair_kwargs(mesh)
        if mesh.stiffness.kind == "iso6336":
            return SpurGearPair(**kw)
        kind = "mean" if mesh.stiffness.kind == "lumped" else mesh.stiffness.kind  # 1 slice
        return RatedSpurGearPair(**kw, stiffness_kind=kind,
                                 stiffness_value=mesh.stiffness.value)  # fmt: skip

    def _check_unbalances(self) -> None:
        """Each wheel's m·e (kg m) over its mass is a mass-centre eccentricity that
        must be within the limit at its shaft's speed (cosim.limits.check_unbalance,
        as the paper's --unbalance): an absurd one (e.g. 1e308 kg m) is refused here,
        naming the wheel, instead of failing the first step."""
        from cosim import limits

        s = self.system
        for w in s.wheels:
            if w.unbalance:
                mass = self.wheel_data(w.name)[0]
                limits.check_unbalance(
                    w.unbalance / mass, self.shaft_speed[w.shaft],
                    option=f"{s.path or s.name}: [[wheels]] {w.name}: unbalance "
                    f"{w.unbalance!r} kg m on its {mass:.4g} kg: eccentricity",
                )  # fmt: skip

    def _sections(self, shaft, sec) -> HollowSection:
        m = shaft.material
        return HollowSection(sec.outer_diameter, sec.inner_diameter, m.youngs_modulus,
                             m.density, m.poisson_ratio)  # fmt: skip

    def wheel_data(self, name: str) -> tuple[float, float, float]:
        """(mass kg, polar, diametral inertia kg m²) of a wheel: given, or from its gear."""
        s = self.system
        w = s.wheel(name)
        shaft = s.shaft(w.shaft)
        bore = shaft.section_at(w.z).outer_diameter / 2
        gear = None
        for mesh in s.meshes:
            if name in mesh.wheels:
                i = mesh.wheels.index(name)
                module = mesh.module  # the transverse module (m) for a helical mesh
                if mesh.helix_angle:
                    module = module / math.cos(mesh.helix_angle)
                gear = (module * mesh.teeth[i] / 2, mesh.face_widths[i])
        mass = w.mass
        if gear is None:
            return mass, w.polar_inertia or 0.0, w.diametral_inertia or 0.0
        radius, width = gear
        if mass is None:
            mass = shaft.material.density * math.pi * (radius**2 - bore**2) * width
        polar, diametral = disk_inertias(mass, radius, bore, width)
        polar = polar if w.polar_inertia is None else w.polar_inertia
        diametral = diametral if w.diametral_inertia is None else w.diametral_inertia
        return mass, polar, diametral

    def _elements(self) -> list:
        s = self.system
        elements = []
        for _k, (first, nodes, sections, shaft) in enumerate(self.shaft_nodes):
            for e, sec in enumerate(sections):
                elements.append(ShaftElement((first + e, first + e + 1),
                                             self._sections(shaft, sec),
                                             float(nodes[e + 1] - nodes[e])))  # fmt: skip
            for w in s.wheels:
                if w.shaft == shaft.name:
                    elements.append(
                        DiscElement((self.wheel_nodes[w.name],), *self.wheel_data(w.name))
                    )
        for c in s.couplings:
            elements.append(GroundSpring((self.node_at(c.shaft, c.z),), 5, c.torsional_stiffness))
        for b, node in zip(s.bearings, self.bearing_nodes, strict=True):
            if b.axial_stiffness is not None:
                elements.append(GroundSpring((node,), 2, b.axial_stiffness))
        return elements

    # -- speeds, time step, forcing -------------------------------------------

    def mesh_period(self, m: int) -> float:
        p = self.placements[m]
        return 2 * math.pi / (p.speed * p.pair.teeth_pinion)

    @property
    def time_step(self) -> float:
        """Newmark step (s): the fastest mesh's period / steps_per_mesh_period (without
        meshes: one revolution of the driving shaft / steps_per_mesh_period)."""
        periods = [self.mesh_period(m) for m in range(len(self.placements))]
        fastest = min(periods) if periods else 2 * math.pi / self.system.drive.speed
        return fastest / self.system.solver.steps_per_mesh_period

    @property
    def steps_per_mesh_period(self) -> int:
        return self.system.solver.steps_per_mesh_period

    def bearing_speed(self, b: int) -> float:
        return self.shaft_speed[self.system.bearings[b].shaft]

    def static_forcing(self) -> np.ndarray:
        """Input torque, the balancing load torque (input × ratio) and gravity (N, N m)."""
        f = self._forcing_static.copy()
        f[dof(self.load_node, 5)] += self.load_torque_signed
        return f

    def torque_forcing(self) -> np.ndarray:
        """The change of :meth:`static_forcing` per N m of input torque (a drive's
        torque input: the input torque and its balancing load torque)."""
        f = np.zeros(self.n_dof)
        f[dof(self.drive_node, 5)] = 1.0
        f[dof(self.load_node, 5)] += self.load_torque_signed / self.system.drive.torque
        return f

    def unbalance_shafts(self) -> list[tuple[float, float]]:
        """(shaft speed rad/s, unbalance phase rad) of each term pair of
        :meth:`unbalance_forcing`, in its order (for a drive's weights)."""
        return [(self.shaft_speed[w.shaft], w.unbalance_phase)
                for w in self.system.wheels if w.unbalance != 0.0]  # fmt: skip

    def unbalance_forcing(self) -> list[tuple[np.ndarray, Callable[[float], float]]]:
        """m·e·Ω² rotating at each shaft's speed, at each wheel with an unbalance."""
        terms = []
        for w in self.system.wheels:
            if w.unbalance == 0.0:
                continue
            speed = self.shaft_speed[w.shaft]
            amplitude = w.unbalance * speed**2
            node = self.wheel_nodes[w.name]
            ex, ey = np.zeros(self.n_dof), np.zeros(self.n_dof)
            ex[dof(node, 0)] = amplitude
            ey[dof(node, 1)] = amplitude
            ph = w.unbalance_phase
            terms.append((ex, lambda t, w=speed, ph=ph: math.cos(w * t + ph)))
            terms.append((ey, lambda t, w=speed, ph=ph: math.sin(w * t + ph)))
        return terms

    # -- bearings --------------------------------------------------------------

    def _film_of(self, b) -> str:
        if self.film is not None:
            return self.film
        return b.film if b.model == "linear" else b.model

    def _journal(self, b) -> JournalBearing:
        return JournalBearing(diameter=b.diameter, length=b.length, clearance=b.clearance,
                              viscosity=b.viscosity)  # fmt: skip

    def _film_groups(self, linear_all: bool = False) -> dict:
        """{"short": [...], "finite": [...], "grooved": [...]} bearing indices with a
        non-linear film ("grooved": finite films with grooves, solved directly)."""
        groups = {"short": [], "finite": [], "grooved": []}
        for i, b in enumerate(self.system.bearings):
            if b.model in ("short", "finite") and not linear_all:
                groups[self._film_kind(b)].append(i)
        return groups

    def _film_kind(self, b) -> str:
        """ "short", "finite" or "grooved" (a finite film with grooves) of a film bearing."""
        kind = self._film_of(b)
        if b.grooves:
            if kind != "finite":
                raise InputError(
                    f"{self.system.path or self.system.name}: bearing {b.name!r} has grooves, "
                    f"which the {kind} film does not model: run it with its finite film"
                )
            return "grooved"
        return kind

    def _film_group(self, kind: str, idx) -> object:
        """The force model of the film bearings ``idx`` of one kind."""
        bearings = [self.system.bearings[i] for i in idx]
        journals = [self._journal(b) for b in bearings]
        speeds = [self.bearing_speed(i) for i in idx]
        if kind == "grooved":
            return GroovedFilmBearings(journals, speeds, [b.grooves for b in bearings])
        return (FiniteFilmBearings if kind == "finite" else FilmBearings)(journals, speeds)

    def rolling_indices(self) -> list[int]:
        """The ball and roller bearings (issue 23)."""
        return [i for i, b in enumerate(self.system.bearings) if b.rolling is not None]

    def rolling_group(self, idx=None) -> RollingBearings:
        """The rolling-element bearings ``idx`` (default all) as one force model."""
        idx = self.rolling_indices() if idx is None else idx
        s = self.system
        return RollingBearings([s.bearings[i].rolling for i in idx],
                               [self.bearing_speed(i) for i in idx],
                               [s.bearings[i].cage_angle for i in idx])  # fmt: skip

    @property
    def _film_models(self) -> dict:
        if self.__dict__.get("_films") is None:
            films = {}
            for i, b in enumerate(self.system.bearings):
                if b.model == "spring":
                    continue
                if b.rolling is not None:
                    films[i] = self.rolling_group([i])
                    continue
                films[i] = self._film_group(self._film_kind(b), [i])
            self._films = films
        return self._films

    def bearing_statics(self, loads: np.ndarray) -> list:
        """The equilibrium of each bearing under its load (N, (N, 2))."""
        out = []
        for i, b in enumerate(self.system.bearings):
            if b.model == "spring":
                k = np.array(b.stiffness)
                q = np.linalg.solve(k, loads[i])
                out.append(SpringStatic(float(q[0]), float(q[1]), k, np.array(b.damping)))
            else:
                out.append(self._film_models[i].static_equilibrium(0, loads[i]))
        return out

    def bearing_length_scale(self, b: int) -> float:
        """The length (m) that scales a bearing's convergence tests: a film bearing's
        clearance; a rolling bearing's radial play or its static deflection, whichever
        is larger (its play may be 0 or a preload); a spring's static deflection."""
        spec = self.system.bearings[b]
        if spec.model in ("short", "finite", "linear"):
            return float(spec.clearance)
        st = self.static.bearing_static[b]
        play = abs(spec.clearance) if spec.rolling is not None else 0.0
        return max(play, math.hypot(st.x0, st.y0), 1e-9)

    def bearing_model(self, linear: bool = False, statics=None, loads=None) -> MixedBearings:
        """The bearings: film forces (short/finite), and affine forces for the spring
        bearings, the ``linear`` ones (and every film bearing when ``linear``)."""
        statics = self.static.bearing_static if statics is None else statics
        loads = self.static.loads if loads is None else loads
        groups = []
        films = self._film_groups(linear_all=linear)
        for kind, idx in films.items():
            if idx:
                groups.append((np.array(idx), self._film_group(kind, idx)))
        rolling = self.rolling_indices()  # never linearised: a contact, not a film
        if rolling:
            groups.append((np.array(rolling), self.rolling_group(rolling)))
        affine = [i for i in range(len(self.system.bearings)) if i not in rolling
                  and not any(i in v for v in films.values())]  # fmt: skip
        if affine:
            f0, k, c, q0 = [], [], [], []
            for i in affine:
                st, b = statics[i], self.system.bearings[i]
                if b.model == "spring":
                    f0.append((0.0, 0.0))
                    q0.append((0.0, 0.0))
                else:
                    f0.append(-np.asarray(loads[i], float))
                    q0.append((st.x0, st.y0))
                k.append(np.asarray(st.K))
                c.append(np.asarray(st.C))
            groups.append((np.array(affine), _Affine(np.array(f0, float), np.array(k), np.array(c),
                                                     np.array(q0, float))))  # fmt: skip
        return MixedBearings(len(self.system.bearings), groups, self.bearing_names)

    @property
    def nonlinear_bearings(self) -> MixedBearings:
        """The bearings as the file gives them (film force for short/finite)."""
        if self.__dict__.get("_nonlinear") is None:
            self._nonlinear = self.bearing_model(False, *self._start_statics)
        return self._nonlinear

    @property
    def linear_bearings(self) -> MixedBearings:
        """Every film bearing on its 8 coefficients about the static state."""
        return self.bearing_model(True)

    # -- statics ---------------------------------------------------------------

    def _mesh_model(self, placement: MeshPlacement, pair) -> MeshModel:
        return MeshModel(pair, placement.deviations, slices=placement.slices,
                         sense=placement.sense if pair.is_helical else 1)  # fmt: skip

    def _interface_matrix(self, pairs, angles) -> np.ndarray:
        meshes = []
        for p, pair, chi in zip(self.placements, pairs, angles, strict=True):
            v0, v1 = oriented_mesh_vectors(pair, chi, p.sense)
            meshes.append((*p.nodes, v0, v1))
        return self.map.matrix(self.n_dof, meshes, self.bearing_nodes, self.bearing_pedestal)

    def _line_of_action(self, p: MeshPlacement, pair, chi) -> np.ndarray:
        """The unit line of action n (x, y) of a mesh: the force of the driving wheel
        on the driven one."""
        return oriented_mesh_vectors(pair, chi, p.sense)[0][:2]

    def bearing_loads(self, pairs, angles) -> np.ndarray:
        """Static journal loads (N, (N, 2)): mesh forces T/r_b along each line of action
        (and gravity) on each shaft, shared by the lever rule (two bearings) or by the
        shaft as a beam on rigid point supports (more bearings)."""
        s = self.system
        loads = np.zeros((len(s.bearings), 2))
        for k, (first, nodes, _sections, shaft) in enumerate(self.shaft_nodes):
            forces = []
            for p, pair, chi in zip(self.placements, pairs, angles, strict=True):
                n = self._line_of_action(p, pair, chi)
                mesh = p.torque / pair.base_radius_pinion
                if pair.is_helical:  # n has the transverse part cos β_b n_t
                    mesh = mesh / math.cos(pair.base_helix_angle)
                for side, node in zip((-1.0, 1.0), p.nodes, strict=True):
                    if self.node_shaft[node] == k:
                        forces.append((node, side * mesh * n))
            if s.solver.gravity:  # the consistent nodal loads of the weights (with moments)
                weight = -GRAVITY * (self.mass @ self._gravity_direction())
                for node in range(first, first + len(nodes)):
                    forces.append((node, weight[[6 * node, 6 * node + 1, 6 * node + 3,
                                                 6 * node + 4]]))  # fmt: skip
            idx = [i for i, b in enumerate(s.bearings) if b.shaft == shaft.name]
            if len(idx) == 2 and not s.solver.gravity:
                (ba, bb) = idx
                za, zb = s.bearings[ba].z, s.bearings[bb].z
                for node, force in forces:
                    z = self.node_z[node]
                    loads[ba] += force * (zb - z) / (zb - za)
                    loads[bb] += force * (z - za) / (zb - za)
            else:
                loads[idx] = self._beam_reactions(k, idx, forces)
        return loads

    def _beam_reactions(self, k: int, idx: list[int], forces) -> np.ndarray:
        """Loads (N) on the given bearings of shaft k as rigid point supports in x and y."""
        first, nodes, _, _ = self.shaft_nodes[k]
        n = len(nodes)
        dofs = np.array([6 * (first + i) + j for i in range(n) for j in (0, 1, 3, 4)])
        kb = self.stiffness[np.ix_(dofs, dofs)]
        f = np.zeros(len(dofs))
        for node, force in forces:  # (Fx, Fy) or (Fx, Fy, Mx, My)
            r = 4 * (node - first)
            f[r : r + len(force)] += force
        fixed = sorted({4 * (self.bearing_nodes[i] - first) + j for i in idx for j in (0, 1)})
        free = [i for i in range(len(dofs)) if i not in fixed]
        x = np.zeros(len(dofs))
        x[free] = np.linalg.solve(kb[np.ix_(free, free)], f[free])
        reaction = kb[fixed] @ x - f[fixed]  # force of the supports on the shaft
        out = np.zeros((len(idx), 2))
        for j, i in enumerate(idx):
            r = 4 * (self.bearing_nodes[i] - first)
            out[j] = -reaction[[fixed.index(r), fixed.index(r + 1)]]
        return out

    def interface_tolerance(self) -> np.ndarray:
        """Newton tolerances: 1e-13 m (and /face width) on the meshes, 1e-10·C on film
        journals, 1e-13 m on spring and rolling-element bearings."""
        tol = np.empty(self.map.size)
        for m, p in enumerate(self.placements):
            c = self.map.mesh_columns(m)
            tol[c.start] = 1e-13
            tol[c.start + 1] = 1e-13 / p.pair.face_width
        for b, br in enumerate(self.system.bearings):
            tol[self.map.bearing_columns(b)] = (
                1e-13 if br.model == "spring" or br.rolling is not None else 1e-10 * br.clearance
            )
        return tol

    def linear_interface_stiffness(self, meshes=None, statics=None) -> np.ndarray:
        """L: each mesh's mean slice stiffness over its mesh period and the symmetric
        static bearing stiffnesses, on the interface coordinates."""
        meshes = self.meshes if meshes is None else meshes
        statics = self.static.bearing_static if statics is None else statics
        lin = np.zeros((self.map.size, self.map.size))
        for m, mesh in enumerate(meshes):
            c = self.map.mesh_columns(m)
            lin[c, c] = mean_mesh_tangent(mesh, self.steps_per_mesh_period)
            if self.placements[m].lumped is not None:  # exactly k, no tilt stiffness
                lin[c, c] = np.array([[self.placements[m].lumped, 0.0], [0.0, 0.0]])
        for b, st in enumerate(statics):
            kb = np.asarray(st.K)
            c = self.map.bearing_columns(b)
            lin[c, c] = 0.5 * (kb + kb.T)
        return lin

    def interface_forces(self, meshes, offsets, bearings, shift=None):
        """The interface force callback f(y, ẏ, t) (see GearShaftModel.interface_forces);
        ``force.last["mesh_force"]`` holds the total normal force of each mesh (N)."""
        speeds = [p.speed for p in self.placements]
        speed0 = self.system.drive.speed
        cache: dict = {"t": None, "points": None}
        last: dict = {}
        drive: dict = {"phase": 0.0}  # a drive's phase φ (rad), cosim.physics.drive
        has_shift = shift is not None
        n = self.map.size
        shift = np.zeros((n, n)) if shift is None else np.ascontiguousarray(shift, float)
        offsets = np.asarray(offsets, float)
        nb = len(self.system.bearings)
        rows = self.map.bearing_block

        def points_at(t):
            key = (t, drive["phase"])
            if cache["t"] != key:
                cache["t"] = key
                phase = drive["phase"]
                cache["points"] = [
                    m.contact_points(w * t + (w / speed0) * phase)
                    for m, w in zip(meshes, speeds, strict=True)
                ]
            return cache["points"]

        def force(y, ydot, t):
            y, ydot = np.ascontiguousarray(y, float), np.ascontiguousarray(ydot, float)
            terms = np.empty((len(meshes), 5))
            for m, pts in enumerate(points_at(t)):
                terms[m] = _slice_forces(pts.z, pts.e, pts._wz, pts.slices,
                                         y[2 * m] - offsets[m], y[2 * m + 1])[:5]  # fmt: skip
            fb, kb, cb = bearings.evaluate(y[rows].reshape(nb, 2), ydot[rows].reshape(nb, 2), t)
            f, dfdy, dfdv = _system_interface(
                y, terms, np.ascontiguousarray(fb, float), np.ascontiguousarray(kb, float),
                np.ascontiguousarray(cb, float), shift, has_shift,
            )  # fmt: skip
            last["mesh_force"] = terms[:, 0].copy()
            return f, dfdy, dfdv

        force.last = last  # type: ignore[attr-defined]
        force.drive = drive  # type: ignore[attr-defined]
        force.points_at = points_at  # type: ignore[attr-defined]
        force.shift = shift  # type: ignore[attr-defined]
        force.has_shift = has_shift  # type: ignore[attr-defined]
        force.offsets = offsets  # type: ignore[attr-defined]
        return force

    def _static_solver(self, u, meshes, statics) -> _CondensedStatics:
        lin = self.linear_interface_stiffness(meshes, statics)
        return _CondensedStatics(self.stiffness + u @ lin @ u.T, u, lin, self.static_forcing(),
                                 self.interface_tolerance())  # fmt: skip

    def _y_start(self, offsets, statics) -> np.ndarray:
        y = np.zeros(self.map.size)
        for m, p in enumerate(self.placements):
            approach = p.torque / p.pair.base_radius_pinion / p.pair.mean_mesh_stiffness
            y[2 * m] = offsets[m] + approach
        for b, st in enumerate(statics):
            y[self.map.bearing_columns(b)] = (st.x0, st.y0)
        return y

    def _wheel_shift(self, p: MeshPlacement, x: np.ndarray) -> np.ndarray:
        """The 12-vector of the wheels' rigid placement (ux, uy of both wheel nodes)."""
        ref = np.zeros(12)
        for j, node in enumerate(p.nodes):
            ref[6 * j : 6 * j + 2] = x[[dof(node, 0), dof(node, 1)]]
        return ref

    def _solve_operating_geometry(self) -> SystemStatic:
        """Iterate: bearing static positions → operating centre distances → mesh geometry.

        The bearings' static loads start from the lever rule (the paper's way, exact
        when a shaft's wheels sit symmetrically); when the solved bearing forces
        differ from them by more than 1e-8 (the mesh's face-width couple moves the
        load centre when the wheels tilt), the next passes use the solved forces, so
        the bearing equilibria (linear coefficients, modal basis) are those of the
        static state.
        """
        s = self.system
        pairs = [p.pair for p in self.placements]
        mesh_by_name = {m.name: m for m in s.meshes}
        angles = [mesh_by_name[p.name].angle for p in self.placements]
        offsets = [0.0] * len(pairs)
        positions = {sh.name: np.array(sh.position) for sh in s.shafts}
        solved = None
        for _ in range(40):
            loads = self.bearing_loads(pairs, angles) if solved is None else solved
            statics = self.bearing_statics(loads)
            self._start_statics = (statics, loads)
            self.__dict__.pop("_nonlinear", None)
            u = self._interface_matrix(pairs, angles)
            meshes = [
                self._mesh_model(p, pair) for p, pair in zip(self.placements, pairs, strict=True)
            ]
            solver = self._static_solver(u, meshes, statics)
            force = self.interface_forces(meshes, offsets, self.nonlinear_bearings)
            x = solver.solve(force, 0.0, self._y_start(offsets, statics))
            y = u.T @ x
            f, _, _ = force(y, np.zeros_like(y), 0.0)
            forces = -f[self.map.bearing_block].reshape(-1, 2)  # loads on the journals
            scale = max(float(np.abs(loads).max()), 1e-300)
            done = float(np.abs(forces - loads).max()) <= 1e-8 * scale
            if not done or solved is not None:
                solved = forces
            new_pairs, new_angles, new_offsets = [], [], []
            for p, pair, chi in zip(self.placements, pairs, angles, strict=True):
                o1, o2 = (positions[s.shafts[self.node_shaft[n]].name]
                          + x[[dof(n, 0), dof(n, 1)]] for n in p.nodes)  # fmt: skip
                d = o2 - o1
                a_new, chi_new = float(np.hypot(*d)), float(math.atan2(d[1], d[0]))
                done = (
                    done
                    and abs(a_new - pair.centre_distance) < 1e-12
                    and abs(chi_new - chi) < 1e-12
                )
                pair = pair.with_centre_distance(a_new)
                new_pairs.append(pair)
                new_angles.append(chi_new)
                v0 = oriented_mesh_vectors(pair, chi_new, p.sense)[0]
                new_offsets.append(float(v0 @ self._wheel_shift(p, x)))
            pairs, angles, offsets = new_pairs, new_angles, new_offsets
            if done:
                break
        else:  # pragma: no cover - the geometry converges in a few passes
            raise ConvergenceError("operating centre distances and bearing loads did not converge")
        return SystemStatic(pairs, angles, x, loads, statics, offsets)

    def _operating_statics(self) -> _CondensedStatics:
        if self.__dict__.get("_statics_solver") is None:
            self._statics_solver = self._static_solver(self.interface, self.meshes,
                                                       self.static.bearing_static)  # fmt: skip
        return self._statics_solver

    def quasi_static(self, times) -> tuple[np.ndarray, np.ndarray]:
        """Quasi-static mesh forces (N) and TEs (m), shape (len(times), M)."""
        st = self.static
        bearings = self.nonlinear_bearings
        force = self.interface_forces(self.meshes, st.offsets, bearings)
        solver = self._operating_statics()
        nm = len(self.meshes)
        out_f, out_te = np.zeros((len(times), nm)), np.zeros((len(times), nm))
        y = self.interface.T @ st.x
        for i, t in enumerate(times):
            x = solver.solve(force, float(t), y)
            y = self.interface.T @ x
            force(y, np.zeros_like(y), float(t))
            out_f[i] = force.last["mesh_force"]
            out_te[i] = y[0 : 2 * nm : 2] - np.asarray(st.offsets)
        return out_f, out_te

    def quasi_static_mesh_force_max(self) -> np.ndarray:
        """Max quasi-static force of each mesh (N) over the slowest mesh's period."""
        if not hasattr(self, "_qs_max"):
            slowest = max(self.mesh_period(m) for m in range(len(self.placements)))
            steps = int(round(slowest / self.time_step))
            forces, _ = self.quasi_static(np.arange(steps) * self.time_step)
            self._qs_max = forces.max(axis=0)
        return self._qs_max

    # -- modes and damping ---------------------------------------------------

    def linearised_stiffness(self) -> np.ndarray:
        u = self.interface
        return self.stiffness + u @ self.linear_interface_stiffness() @ u.T

    def _modal_damping(self):
        """C = modal damping (ζ on every mode of the linearised structure, pedestals
        included) + the mounts' dashpots to ground (physical, added)."""
        what = f"{self.system.path or self.system.name}: the linearised structure"
        damping, freqs, modes = modal_damping(
            self.linearised_stiffness(), self.mass, self.system.solver.damping_ratio, what
        )
        return damping + self.mount_damping, freqs, modes

    def linearised_system(self):
        """M, C, K on the bearings' full K, C at the static state and the mean meshes."""
        n = self.map.size
        k_if, c_if = np.zeros((n, n)), np.zeros((n, n))
        lin = self.linear_interface_stiffness()
        for m in range(len(self.meshes)):
            c = self.map.mesh_columns(m)
            k_if[c, c] = lin[c, c]
        for b, st in enumerate(self.static.bearing_static):
            c = self.map.bearing_columns(b)
            k_if[c, c] = st.K
            c_if[c, c] = st.C
        u = self.interface
        return self.mass, self.damping + u @ c_if @ u.T, self.stiffness + u @ k_if @ u.T

    def damped_modes(self):
        """Damped frequencies (Hz) and ratios of :meth:`linearised_system` (as GearShaftModel)."""
        _, c, k = self.linearised_system()
        return damped_modes(c, k, self.modes)

    def modal_form(self) -> ModalForm:
        """The modal form; with mount dashpots, ``damping`` is the full matrix
        diag(2ζω) + Φᵀ C_mount Φ (1/s) instead of the diagonal 2ζω."""
        omega = 2 * math.pi * self.natural_frequencies
        damping = 2 * self.system.solver.damping_ratio * omega
        if np.any(self.mount_damping):
            damping = np.diag(damping) + self.modes.T @ self.mount_damping @ self.modes
        return ModalForm(
            shapes=self.modes,
            stiffness=omega**2,
            damping=damping,
            interface=self.modes.T @ self.interface,
            interface_stiffness=self.linear_interface_stiffness(),
        )


@dataclass
class SystemOutputs:
    """One step's outputs: time (s); journal position, velocity, force per bearing
    ((N, 2) m, m/s, N); mesh force (N) and TE (m) per mesh; Newton iterations."""

    time: float
    position: np.ndarray
    velocity: np.ndarray
    bearing_force: np.ndarray
    mesh_force: np.ndarray
    transmission_error: np.ndarray
    iterations: int
    extra: dict = field(default_factory=dict)
    #: each mount's pedestal displacement (m) and velocity (m/s), (mounts, 2)
    mount_position: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    mount_velocity: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    #: the driving shaft's speed (rad/s)
    drive_speed: float = math.nan


class SystemStepper:
    """Newmark–Newton stepping of a :class:`SystemModel` from its static state, in
    modal coordinates, through the interface-force callback (CondensedNewmark)."""

    def __init__(self, model: SystemModel) -> None:
        self.model = model
        self.dt = model.time_step
        self.modal = model.modal_form()
        self._forcing = [(model.static_forcing(), lambda t: 1.0), *model.unbalance_forcing()]
        # a drive's torque change (N m) from the operating point's (cosim.physics.drive)
        self._forcing.append((model.torque_forcing(), lambda t: 0.0))
        d = model.system.drive
        self.drive = Drive(d.speed, d.torque, 1.0, d.speed)  # (its ratio is unused here)
        self.drive_state = self.drive.initial()
        self._unbalance_shafts = model.unbalance_shafts()
        self._at_speed: tuple = (None, None, None)
        self._integrators = {}
        k_modal = self.modal.stiffness
        full = np.ndim(self.modal.damping) == 2  # mount dashpots couple the modes
        m_modal = np.eye(len(k_modal)) if full else np.ones_like(k_modal)
        k_modal = np.diag(k_modal) if full else k_modal
        self._make = lambda dt: CondensedNewmark(
            m_modal, self.modal.damping, k_modal,
            self.modal.interface, dt, [(self.modal.shapes.T @ v, fn) for v, fn in self._forcing],
            model.interface_tolerance(),
        )  # fmt: skip
        self._bearings = None
        st = model.static
        self._force = model.interface_forces(model.meshes, st.offsets, self,
                                             self.modal.interface_stiffness)  # fmt: skip
        self._plain = model.interface_forces(model.meshes, st.offsets, self)
        #: run steps with known bearing kinds as one compiled kernel (else through
        #: the force callback: the same numbers, slower)
        self.use_kernel = True
        #: keep a step's free response for a re-step of the same instant from the same
        #: state (a co-simulation master's Newton iterations; the same numbers)
        self.keep_free_response = False
        self._slices = None
        self._mesh_at = (None, None, None)  # (points, their arrays' parts, the arrays)
        nm = len(model.mesh_names)
        no_mounts = None if model.mount_names else np.zeros((0, 2))
        if no_mounts is not None:
            no_mounts.setflags(write=False)  # (shared by every step's outputs)
        self._layout = (model.map.bearing_block, len(model.bearing_names), nm,
                        np.asarray(model.static.offsets, float), no_mounts)  # fmt: skip
        self.state = None
        self.outputs = None

    def evaluate(self, q, qdot, t):
        return self._bearings.evaluate(q, qdot, t)

    def integrator(self, dt: float):
        if dt not in self._integrators:
            self._integrators[dt] = self._make(dt)
        return self._integrators[dt]

    def start(self, bearings) -> SystemOutputs:
        m = self.model
        self._bearings = bearings
        self.drive_state = self.drive.initial()
        self._force.drive["phase"] = 0.0
        x0 = m.static.x
        eta0 = self.modal.to_modal(m.mass, x0)
        integ = self.integrator(self.dt)
        self.state = integ.initial_state(0.0, eta0, np.zeros_like(eta0), self._force,
                                         integ.external_force(0.0))  # fmt: skip
        y = m.interface.T @ x0
        f, _, _ = self._plain(y, np.zeros_like(y), 0.0)
        self.outputs = self._outputs(y, np.zeros_like(y), f, self._plain.last["mesh_force"], 0)
        return self.outputs

    def step(
        self,
        bearings,
        dt: float | None = None,
        speed: float | None = None,
        torque: float | None = None,
    ) -> SystemOutputs:
        """Advance one step of dt (s); ``speed`` (rad/s) and ``torque`` (N m): the driving
        shaft's speed and the input torque at the end of the step (default: as they are;
        see :meth:`cosim.physics.dynamics.StructureStepper.step`)."""
        dt = self.dt if dt is None else dt
        integrator = self.integrator(dt)
        drive = self.drive.step(self.drive_state, dt, speed, torque)
        weights = None
        if self.drive.moves(drive):
            t = self.state.time + dt
            w0 = self.drive.speed0
            weights = np.array([
                1.0, *shaft_unbalance_weights(t, drive, w0, self._unbalance_shafts),
                drive.torque - self.drive.torque0,
            ])  # fmt: skip
            weights.flags.writeable = False  # (as forcing_weights': one compiled signature)
            if self._at_speed[0] is not bearings or self._at_speed[1] != drive.speed:
                scale = drive.speed / w0
                speeds = [self.model.bearing_speed(i) * scale
                          for i in range(len(self.model.bearing_names))]  # fmt: skip
                self._at_speed = (bearings, drive.speed, bearings_at_speeds(bearings, speeds))
            bearings = self._at_speed[2]
            # a rolling bearing's cage angle follows the drive's phase at every step
            bearings = cages_at_phase(bearings, drive.phase, w0)
        self._force.drive["phase"] = drive.phase
        self._bearings = bearings
        form = getattr(bearings, "kernel_form", None) if self.use_kernel else None
        arrays = form() if form is not None else None
        if arrays is not None and integrator.diagonal:
            self.state, rep = self._kernel_step(integrator, bearings, arrays, weights)
        else:
            self.state, rep = integrator.step(self.state, self._force, weights=weights)
        self.drive_state = drive
        f = rep.f - np.dot(self.modal.interface_stiffness, rep.y)  # (small: not matmul's path)
        self.outputs = self._outputs(rep.y, rep.ydot, f, self._force.last["mesh_force"],
                                     rep.iterations)  # fmt: skip
        return self.outputs

    def _kernel_step(self, integrator, bearings, arrays, weights=None):
        """integrator.step(state, self._force) as one compiled kernel (same numbers)."""
        state = self.state
        coef, s_mass, s_damp, forcing, u, gain, flex, tol, max_it = integrator.diagonal_operands()
        t = state.time + integrator.coef.dt
        mesh = self._mesh_arrays(t)
        force = self._force
        r = _system_step(
            _vector(state.x), _vector(state.v), _vector(state.a), t, coef, s_mass, s_damp,
            forcing, integrator.forcing_weights(t) if weights is None else weights, u, gain,
            flex, tol, max_it, *mesh, force.shift, force.has_shift, *arrays,
            *(integrator.kept_free_response() if self.keep_free_response else NOTHING_KEPT),
        )  # fmt: skip
        status, b, iterations, size, mesh_force, y, ydot, f, x_new, v_new, a_new, y_new = r
        force.last["mesh_force"] = mesh_force
        if status == STEP_BEARING:
            rows = self.model.map.bearing_block
            nb = len(self.model.bearing_names)
            bearings.evaluate(y[rows].reshape(nb, 2), ydot[rows].reshape(nb, 2), t)
            raise AssertionError(f"bearing {b}: the compiled step failed, evaluate did not")
        if status == STEP_SINGULAR:
            raise np.linalg.LinAlgError("Singular matrix")
        if status == STEP_NOT_CONVERGED:
            raise integrator.convergence_error(t, size, b >= 0, b)
        return NewmarkState(t, x_new, v_new, a_new), StepReport(iterations, y_new, ydot, f)

    def _mesh_arrays(self, t: float):
        """(z, e, wz, start, slices, offsets) of every mesh's contact points at t.

        Kept for the last instant's points (a co-simulation master re-steps an
        instant) and for the same point arrays (a spur mesh with lead deviations only
        shares them between the angles with as many lines)."""
        points = self._force.points_at(t)
        last, parts, arrays = self._mesh_at
        if points is last:
            return arrays
        now = [a for p in points for a in (p.z, p.e, p._wz)]
        if parts is not None and all(a is b for a, b in zip(now, parts, strict=True)):
            self._mesh_at = (points, parts, arrays)
            return arrays
        if self._slices is None:
            self._slices = np.array([p.slices for p in points], dtype=np.int64)
        start = np.zeros(len(points) + 1, dtype=np.int64)
        for m, p in enumerate(points):
            start[m + 1] = start[m] + p.z.shape[0]
        if len(points) == 1:  # the arrays as they are (contiguous)
            (p,) = points
            arrays = (p.z, p.e, p._wz, start, self._slices, self._force.offsets)
        else:
            arrays = (
                np.concatenate([p.z for p in points]),
                np.concatenate([p.e for p in points]),
                np.concatenate([p._wz for p in points], axis=1),
                start,
                self._slices,
                self._force.offsets,
            )
        self._mesh_at = (points, now, arrays)
        return arrays

    def _outputs(self, y, ydot, f, mesh_force, iterations) -> SystemOutputs:
        rows, nb, nm, offsets, no_mounts = self._layout
        state = self.state
        if no_mounts is None:
            phi = self.modal.shapes
            mx, mv = self.model.mount_motion(phi @ state.x, phi @ state.v)
        else:
            mx = mv = no_mounts
        return SystemOutputs(
            state.time,
            y[rows].reshape(nb, 2),
            ydot[rows].reshape(nb, 2),
            f[rows].reshape(nb, 2),
            np.array(mesh_force, float),
            y[0 : 2 * nm : 2] - offsets,
            iterations,
            {},
            mx,
            mv,
            self.drive_state.speed,
        )

    def get_state(self):
        return self.state.copy(), self.outputs, self.drive_state

    def set_state(self, saved) -> None:
        state, outputs, drive = saved
        self.state, self.outputs, self.drive_state = state.copy(), outputs, drive


def from_file(path, film: str | None = None) -> SystemModel:
    """The model of a system file (see :func:`~cosim.physics.system.load_system`)."""
    from cosim.physics.system.description import load_system

    return SystemModel(load_system(path), film=film)


__all__ = ["SystemModel", "SystemStepper", "from_file", "oriented_mesh_vectors"]
