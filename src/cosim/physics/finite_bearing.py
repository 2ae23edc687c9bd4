"""Finite-length journal bearing: the isothermal Reynolds equation on the unwrapped film.

Frame and sign conventions are those of :mod:`cosim.physics.bearing` (DESIGN.md
§3.3, §6): x horizontal, y vertical up, ψ from +x towards +y, q = (x, y) the
journal centre relative to the bearing centre, ω > 0 spins from +x towards
+y, h = C − x cos ψ − y sin ψ, F the film force *on the journal*,
K = −∂F/∂q, C = −∂F/∂q̇.

Equation
--------
With z along the shaft (z = ±L/2 the ends, ambient pressure 0 there),

    (1/R²) ∂ψ(h³ ∂ψ p) + ∂z(h³ ∂z p) = 6μ (ω h_ψ + 2 h_t) = 6μ g,

h_ψ = x sin ψ − y cos ψ, h_t = −ẋ cos ψ − ẏ sin ψ: the Reynolds equation for a
stationary bearing and a journal turning at ω and translating at q̇. Its
short-bearing limit (drop the ψ term) is the project's closed form
p = (3μ/h³)(z² − L²/4) g.

Line-of-centres frame
---------------------
In the frame turned by θ0 = atan2(y, x) (θ = ψ − θ0, h = C(1 − ε cos θ)) the
source is g = a sin θ − b cos θ with (a, b) = R(−θ0)(A, B), A = ωx − 2ẏ,
B = ωy + 2ẋ, i.e. a = e(ω − 2φ̇), b = 2ė. With ζ = 2z/L ∈ [−1, 1],
H = h/C and p = (6μR²/C³) P:

    ∂θ(H³ ∂θ P) + (D/L)² ∂ζ(H³ ∂ζ P) = a sin θ − b cos θ,

and the force is F = k_f Φ with k_f = 6μR³L/C³ and
Φ = −∫₀¹∫₀^{2π} P (cos θ, sin θ) dθ dζ (both halves of the symmetric film).

Cavitation
----------
``"reynolds"`` (default): Swift–Stieber, p ≥ 0 everywhere, the film ruptures
where the full-film pressure would drop below ambient and p = ∂p/∂n = 0 on the
free boundary. Discretely it is the linear complementarity problem
P ≥ 0, M P − f ≥ 0, Pᵀ(M P − f) = 0 (the obstacle problem of the Reynolds
operator), solved exactly by a primal–dual active-set method (Hintermüller,
Ito & Kunisch 2003): each iteration is one banded Cholesky solve on the
current pressurised set; for the M-matrix of this scheme it ends in finitely
many steps with the exact discrete solution (3–5 steps, started from the
solution on the grid with half the nodes).
``"gumbel"``: half-Sommerfeld — the full-film solution with its negative part
left out of the force (what the short bearing does).
``"none"``: full Sommerfeld, sub-ambient pressures kept.
A mass-conserving model (Elrod–Adams / JFO) is *not* offered: its cavitated
film content is transported by the flow, so the force depends on the motion's
history and is no function of (x, y, ẋ, ẏ, ω) — it does not fit the stateless
bearing contract (DESIGN §4) that this module and its table serve.

Where the film starts
---------------------
With ambient pressure only at the ends (``film_start="free"``, a plain bearing
without groove) nothing fixes where the pressurised film begins. Raimondi &
Boyd's full-bearing solution starts it at the maximum film thickness
(``film_start="max_film"``: P = 0 imposed along θ = π, like an ambient groove
following the line of centres). Both are Swift–Stieber; they differ little for
short bearings (L/D = 1/4: < 0.4° in attitude angle) and noticeably for square
ones (L/D = 1, ε = 0.1: 83.8° against 79.4°). As L/D → ∞ the free film fills
up (the side leakage that made it rupture vanishes): its force tends to the
full Sommerfeld one, while the ``max_film`` film tends to the Reynolds-condition
long bearing.

Grooves
-------
Axial oil-feed grooves (:class:`Groove`: centre angle and angular width fixed in
the bearing, supply pressure p_s >= 0, axial length, centred on the mid-plane)
impose p = p_s on the groove, P ≥ 0 with complementarity elsewhere (the LCP
above with Dirichlet nodes). The solver works in the line-of-centres frame, so a
groove at ψ_g sits at θ = ψ_g − θ0 and moves over the grid as the journal moves.
It is cut into the grid rather than snapped to it: nodes whose centre lies in
the groove are Dirichlet nodes; a free node at distance d < its spacing from a
groove edge couples to p_s with the conductance h H³/d (Shortley–Weller) instead
of to its neighbour (a groove narrower than the spacing is a Dirichlet line
between two nodes); the first node beyond a groove's axial end couples to p_s at
its true distance, in proportion to the part of its column's control volume the
groove covers. So the force is continuous as the groove slides over the grid and
converges with it (order 2 for an ambient groove through the ends; 1.4–2.5 for a
supplied groove, whose ends are re-entrant corners of the film; 0.2–0.7 % on the
default grid). A groove with p_s = 0 through the ends is an ambient groove (ROSS's
gap between the ends of a one-land bearing; at θ = π with a vanishing width it is
``film_start="max_film"``); a supplied groove must stop short of the ends (a
full-length groove at p_s > 0 would pour oil straight out of them: unbounded
flow). Grooves break the rotational symmetry the table relies on: a grooved
bearing is solved directly (:mod:`cosim.physics.finite_bearing_table`).
The flows (:func:`finite_film_flow`): the side leakage out of both ends and each
groove's supply, the discrete fluxes of the scheme (they balance exactly for a
full film).

Discretisation
--------------
Finite volumes on a node-centred grid: ``n_theta`` nodes around (periodic),
``n_z`` nodes on the half length 0 ≤ ζ < 1 (symmetry at the mid-plane, P = 0 at
ζ = 1). The nodes around follow θ = ξ − c sin ξ on a uniform ξ grid, a smooth
periodic map that packs them (by 1 − c) at the minimum film θ = 0, where the
pressure peaks sharply at high ε. Face values H³ are exact at the face, the
source and the force weights are integrated exactly over each control volume:
the scheme is second order, the force converges as O(n⁻²) (the free boundary
adds a small irregular part). The default grid (96 × 12) is within about
0.2 % of the converged force at L/D = 0.2 for ε up to 0.98.

Tangents
--------
Exact derivatives of the discrete solution: with the pressurised set frozen,
P_I = M_II⁻¹ f_I, so dP_I = M_II⁻¹ (df_I − dM_II P_I), four back-substitutions
with the factor already at hand. The perturbations are taken in the frame of
the evaluation point (the grid does not turn with them): δH = −(δx' cos θ +
δy' sin θ)/C and δ(a, b) = ω δq' + 2 J δq̇'. C and the radial column of K equal
central differences of :func:`finite_film_force_direct` to 1e-6 (except where
the pressurised set changes between the two evaluations). Across the line of
centres the direct solve turns its grid with the journal, so its differences
carry an O(1/n) re-alignment error (1–2 % on the default grid); the analytic
tangents themselves converge as O(1/n²) (0.2–0.4 % of ‖K‖ on the default grid
against a 384 × 48 solution). At the centre (ε = 0) they stay finite; the
frame is then the source's direction. With grooves the same holds with the
grooves fixed on the evaluation point's grid (their cut faces' H³ differentiated
too); the direct solve at a neighbouring point also moves the groove over its
re-aligned grid, which the tangents do not see (the same O(1/n) re-alignment).

The fast, tabulated evaluation lives in :mod:`cosim.physics.finite_bearing_table`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.linalg import cho_solve_banded, cholesky_banded
from threadpoolctl import ThreadpoolController

from cosim.errors import BearingContactError, ConvergenceError, InputError
from cosim.physics.bearing import (
    FilmState,
    JournalBearing,
    StaticSolution,
    contact_error,
    increasing_root,
    journal_position,
    non_finite_position_error,
    non_finite_state_error,
    static_load_and_speed,
)

if TYPE_CHECKING:  # the table module builds on this one
    from cosim.physics.finite_bearing_table import FiniteBearingTable

__all__ = [
    "CAVITATION_MODELS",
    "DEFAULT_GRID",
    "FILM_STARTS",
    "EPS_STATIC_MAX",
    "FilmFlow",
    "FilmSolution",
    "FrameGroove",
    "Groove",
    "PressureField",
    "SOLVER_VERSION",
    "ReynoldsGrid",
    "check_grooves",
    "finite_film_flow",
    "finite_film_force_direct",
    "finite_pressure_field",
    "finite_static_equilibrium",
    "solve_film",
    "sommerfeld_number",
]

#: cavitation models of :func:`solve_film` (see the module docstring)
CAVITATION_MODELS = ("reynolds", "gumbel", "none")
#: Version of the discretisation and solver; part of the table cache key (bump on change).
SOLVER_VERSION = "1"
#: film-start conditions of :func:`solve_film`
FILM_STARTS = ("free", "max_film")
#: Largest eccentricity ratio the static searches accept (-).
EPS_STATIC_MAX = 0.99
#: active-set iterations before giving up (the method ends in a few)
_MAX_ACTIVE_SET_ITERATIONS = 200


@dataclass(frozen=True)
class ReynoldsGrid:
    """Finite-volume grid of the unwrapped film.

    Attributes:
        n_theta: nodes around the bearing (periodic), even (θ = π is a node), >= 8.
        n_z: nodes over the half length, mid-plane included, end excluded, >= 2.
        cluster: node packing c at the minimum film, θ = ξ − c sin ξ, in [0, 0.9]
            (spacing there ×(1 − c), at the maximum film ×(1 + c)).
    """

    n_theta: int = 96
    n_z: int = 12
    cluster: float = 0.6

    def __post_init__(self) -> None:
        if not (isinstance(self.n_theta, int) and self.n_theta >= 8 and self.n_theta % 2 == 0):
            raise InputError(f"grid n_theta must be an even integer >= 8, got {self.n_theta!r}")
        if not (isinstance(self.n_z, int) and self.n_z >= 2):
            raise InputError(f"grid n_z must be an integer >= 2, got {self.n_z!r}")
        if not (isinstance(self.cluster, (int, float)) and 0.0 <= self.cluster <= 0.9):
            raise InputError(f"grid cluster must be in [0, 0.9], got {self.cluster!r}")

    def refined(self, factor: int) -> ReynoldsGrid:
        """The same grid with ``factor`` times the nodes in each direction."""
        return ReynoldsGrid(self.n_theta * factor, self.n_z * factor, self.cluster)


#: grid used by the direct solve and the table unless told otherwise
DEFAULT_GRID = ReynoldsGrid()


class _Discretisation:
    """Geometry, sparse matrix pattern and banded storage of the scheme for one grid and L/D.

    Unknowns are numbered k = pos(i)·n_z + j with the "folded" order of the
    angles around, pos = 0, 1, n−1, 2, n−2, …: periodic neighbours are then at
    most two positions apart, so M is banded (half-bandwidth 2·n_z) and the
    periodic film is solved by a banded Cholesky factorisation (LAPACK pbtrf,
    through scipy) with no wrap-around fill. With more axial nodes than half
    the nodes around, the angle runs fastest instead (half-bandwidth n_theta).
    """

    def __init__(self, grid: ReynoldsGrid, l_over_d: float) -> None:
        n, m = grid.n_theta, grid.n_z
        c = grid.cluster
        self.grid = grid
        self.shape = (n, m)
        self.size = size = n * m
        dxi = 2.0 * math.pi / n
        xi = dxi * np.arange(n)
        self.theta = xi - c * np.sin(xi)
        xf = xi + 0.5 * dxi  # face i+1/2 between node i and i+1
        self.theta_face = xf - c * np.sin(xf)
        faces = np.concatenate(([self.theta_face[-1] - 2.0 * math.pi], self.theta_face))
        lo, hi = faces[:-1], faces[1:]  # control volume of node i
        self.cv_width = hi - lo
        self.cv_lo = lo  # control volume of node i: [cv_lo[i], cv_lo[i] + cv_width[i]]
        gap = np.roll(self.theta, -1) - self.theta
        gap[-1] += 2.0 * math.pi  # node n-1 to node 0 across the seam
        self.gap = gap
        dz = 1.0 / m
        self.zeta = dz * np.arange(m)
        cv_height = np.full(m, dz)
        cv_height[0] = 0.5 * dz  # mid-plane symmetry: half a volume
        self.cv_height = cv_height
        lam2 = (1.0 / l_over_d) ** 2
        order = [0]
        for k in range(1, n // 2 + 1):
            order.append(k)
            if n - k > k:
                order.append(n - k)
        pos = np.empty(n, dtype=np.int64)
        pos[np.array(order)] = np.arange(n)
        if 2 * m <= n:  # z fastest: half-bandwidth 2 m
            idx = pos[:, None] * m + np.arange(m)[None, :]  # unknown of node (i, j)
        else:  # theta fastest (long bearings, many axial nodes): half-bandwidth n
            idx = pos[:, None] + n * np.arange(m)[None, :]
        self.index = idx
        # theta fluxes through face i+1/2 (i -> i+1, periodic)
        a_t = idx.ravel()
        b_t = np.roll(idx, -1, axis=0).ravel()
        w_t = (np.repeat(1.0 / gap, m) * np.tile(cv_height, n)).ravel()
        face_t = np.repeat(np.arange(n), m)
        # zeta fluxes through face j+1/2 (j -> j+1; j = m-1 -> the end, P = 0)
        a_z = idx[:, :-1].ravel()
        b_z = idx[:, 1:].ravel()
        w_z = lam2 * np.repeat(self.cv_width, m - 1) / dz
        node_z = np.repeat(np.arange(n), m - 1)
        end = idx[:, -1]
        w_end = lam2 * self.cv_width / dz
        # M = sum over faces of w H^3 (e_a - e_b)(e_a - e_b)^T; end faces w H^3 e_a e_a^T
        rows = np.concatenate((a_t, b_t, a_t, b_t, a_z, b_z, a_z, b_z, end))
        cols = np.concatenate((a_t, b_t, b_t, a_t, a_z, b_z, b_z, a_z, end))
        self._w = np.concatenate((w_t, w_t, -w_t, -w_t, w_z, w_z, -w_z, -w_z, w_end))
        # the H^3 each entry uses: faces 0..n-1, then nodes n..2n-1
        node_z = n + node_z
        self._h_index = np.concatenate(
            (face_t, face_t, face_t, face_t, node_z, node_z, node_z, node_z, n + np.arange(n))
        )
        csr = sp.csr_matrix((np.ones(rows.size), (rows, cols)), shape=(size, size))
        csr.sum_duplicates()
        csr.sort_indices()
        # slot of every entry in the canonical CSR data array (keys sorted row-major)
        slot_rows = np.repeat(np.arange(size), np.diff(csr.indptr))
        self._slot = np.searchsorted(slot_rows * size + csr.indices, rows * size + cols)
        self._indices = csr.indices.copy()
        self._indptr = csr.indptr.copy()
        # lower banded storage ab[r - c, c] = M[r, c] of the slots with r >= c
        self.bandwidth = u = int(np.max(slot_rows - csr.indices))
        low = slot_rows >= csr.indices
        self._band_slots = np.flatnonzero(low)
        self._band_rows = slot_rows[low]
        self._band_cols = csr.indices[low]
        self._band_flat = (self._band_rows - self._band_cols) * size + self._band_cols
        self._band_shape = (u + 1, size)
        # per-volume integrals of cos, sin: the force weights, and the source's pieces
        self.w_end = w_end  # conductance of the end faces (node H^3 times this)
        self.w_cos = self.flat(np.outer(np.sin(hi) - np.sin(lo), cv_height))
        self.w_sin = self.flat(np.outer(np.cos(lo) - np.cos(hi), cv_height))
        self._cs = np.concatenate((np.cos(self.theta_face), np.cos(self.theta)))
        self._sn = np.concatenate((np.sin(self.theta_face), np.sin(self.theta)))

    def flat(self, values: np.ndarray) -> np.ndarray:
        """Node values (n_theta, n_z) as a vector in unknown order."""
        values = np.asarray(values)
        out = np.empty(self.size, dtype=values.dtype)
        out[self.index.ravel()] = values.ravel()
        return out

    def grid_values(self, vector: np.ndarray) -> np.ndarray:
        """A vector in unknown order as node values (n_theta, n_z)."""
        return vector[self.index]

    def face_slots(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Slots in the CSR data of the entries (a, a), (b, b), (a, b), (b, a) of the
        θ face k = i·n_z + j between node (i, j) = a and node (i + 1, j) = b."""
        k = self.size
        return (
            self._slot[:k],
            self._slot[k : 2 * k],
            self._slot[2 * k : 3 * k],
            self._slot[3 * k : 4 * k],
        )

    def face_slots_z(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The same for the axial face k = i·(n_z − 1) + j between node (i, j) and (i, j + 1)."""
        k0 = 4 * self.size
        k = self.shape[0] * (self.shape[1] - 1)
        return tuple(self._slot[k0 + r * k : k0 + (r + 1) * k] for r in range(4))

    def matrix(self, h3: np.ndarray, extra=None) -> sp.csr_matrix:
        """M for the H³ values at the faces then the nodes (length 2·n_theta), plus
        ``extra`` = (slots, values) added to its stored entries (the groove cuts)."""
        data = np.bincount(
            self._slot, weights=self._w * h3[self._h_index], minlength=self._indices.size
        )
        if extra is not None:
            data = data + np.bincount(extra[0], weights=extra[1], minlength=data.size)
        return sp.csr_matrix((data, self._indices, self._indptr), shape=(self.size, self.size))

    def factor(self, matrix: sp.csr_matrix, free: np.ndarray) -> np.ndarray:
        """Banded Cholesky factor of M restricted to ``free`` (identity-like elsewhere).

        Rows and columns of the other nodes keep only their diagonal, so their
        solution is zero for a zero right-hand side and the band is unchanged.
        """
        values = matrix.data[self._band_slots]
        keep = (free[self._band_rows] & free[self._band_cols]) | (
            self._band_rows == self._band_cols
        )
        ab = np.zeros(self._band_shape)
        ab.ravel()[self._band_flat] = np.where(keep, values, 0.0)
        return cholesky_banded(ab, lower=True, check_finite=False)

    def solve(self, factor: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        return cho_solve_banded((factor, True), rhs, check_finite=False)

    def film(self, ex: float, ey: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """H³ and its derivatives along ex, ey (faces then nodes), H = 1 − ex cos − ey sin."""
        h = 1.0 - ex * self._cs - ey * self._sn
        h2 = h * h
        return h2 * h, -3.0 * h2 * self._cs, -3.0 * h2 * self._sn

    def source(self, a: float, b: float) -> np.ndarray:
        """f = −∫(a sin θ − b cos θ) over each control volume (so that M P = f)."""
        return -(a * self.w_sin - b * self.w_cos)


@lru_cache(maxsize=1)
def _blas_controller() -> ThreadpoolController:
    return ThreadpoolController()


def _single_threaded():
    """BLAS limited to one thread: the banded factorisations are small, and BLAS
    threads only contend for the cores (measured 0.1–4 s instead of 5–30 ms for
    one factorisation on the loaded 2-core machine)."""
    return _blas_controller().limit(limits=1, user_api="blas")


@lru_cache(maxsize=16)
def _discretisation(grid: ReynoldsGrid, l_over_d: float) -> _Discretisation:
    return _Discretisation(grid, l_over_d)


# --------------------------------------------------------------------------
# axial grooves: Dirichlet strips cut into the grid
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class Groove:
    """An axial oil-feed groove, fixed in the bearing (module docstring, "Grooves").

    Attributes:
        angle: angle of the groove's centre, rad, from +x towards +y (bearing frame).
        width: angular width, rad, in (0, π].
        pressure: supply (gauge) pressure, Pa, finite and >= 0.
        length: axial length of the groove over the bearing length, in (0, 1];
            default 1 (through the ends) for an ambient groove (pressure 0) and
            0.8 for a pressurised one, which must stop short of the ends (< 1).
    """

    angle: float
    width: float = math.radians(20.0)
    pressure: float = 0.0
    length: float | None = None

    def __post_init__(self) -> None:
        def number(v):
            return isinstance(v, (int, float)) and math.isfinite(v)

        if not number(self.angle):
            raise InputError(f"groove angle must be a finite number (rad), got {self.angle!r}")
        if not (number(self.width) and 0.0 < self.width <= math.pi):
            raise InputError(
                f"groove width must be in (0, pi] rad, i.e. (0, 180] deg, got {self.width!r}"
            )
        if not (number(self.pressure) and self.pressure >= 0.0):
            raise InputError(
                f"groove supply pressure must be a finite number >= 0 (Pa, gauge), "
                f"got {self.pressure!r}"
            )
        length = self.length
        if length is None:
            length = 1.0 if self.pressure == 0.0 else DEFAULT_SUPPLIED_LENGTH
        if not (number(length) and 0.0 < length <= 1.0):
            raise InputError(
                f"groove length (over the bearing length) must be in (0, 1], got {length!r}"
            )
        if self.pressure > 0.0 and length == 1.0:
            raise InputError(
                f"a groove supplied at {self.pressure:g} Pa cannot run through the bearing "
                "ends (length 1): the oil would pour straight out of them (an unbounded "
                f"flow); give a length < 1 (default {DEFAULT_SUPPLIED_LENGTH:g})"
            )
        object.__setattr__(self, "angle", float(self.angle))
        object.__setattr__(self, "width", float(self.width))
        object.__setattr__(self, "pressure", float(self.pressure))
        object.__setattr__(self, "length", float(length))


#: default axial length (over L) of a pressurised groove
DEFAULT_SUPPLIED_LENGTH = 0.8


def check_grooves(grooves: Sequence[Groove]) -> tuple[Groove, ...]:
    """The grooves as a tuple, checked: Groove instances that do not overlap."""
    out = tuple(grooves)
    for g in out:
        if not isinstance(g, Groove):
            raise InputError(f"grooves must be Groove instances, got {g!r}")
    for i, g in enumerate(out):
        for h in out[i + 1 :]:
            apart = abs(math.remainder(g.angle - h.angle, 2.0 * math.pi))
            if apart < 0.5 * (g.width + h.width):
                raise InputError(
                    f"grooves at {math.degrees(g.angle):g} deg (width "
                    f"{math.degrees(g.width):g} deg) and {math.degrees(h.angle):g} deg "
                    f"(width {math.degrees(h.width):g} deg) overlap"
                )
    return out


class FrameGroove(NamedTuple):
    """A groove as :func:`solve_film` sees it (line-of-centres frame, dimensionless).

    Attributes:
        theta: centre angle from the line of centres, rad.
        width: angular width, rad, in (0, π].
        pressure: supply pressure P_s = p_s / (6μR²/C³), in the unit of the source (a, b).
        length: axial length over the bearing length, in (0, 1].
    """

    theta: float
    width: float
    pressure: float
    length: float


#: a node closer than this (rad) to a groove edge counts as inside the groove
_EDGE_SNAP = 1e-9


class _GrooveLayout:
    """The grooves cut into one grid at one journal position (line-of-centres frame).

    Nodes whose centre lies in a groove (within its angular width, and axially
    ζ_j ≤ its length) are Dirichlet nodes, P = P_s. The θ faces between a free node
    and a groove edge are cut (Shortley–Weller): the free node at distance d from the
    edge couples to P_s with the conductance h_j H³(θ_m)/d, θ_m on the way to the
    edge, instead of to its neighbour (this equals the plain face at d = the node
    spacing, so the solution is continuous as the groove slides over the grid; a
    groove narrower than the node spacing is a Dirichlet line between two nodes).
    """

    def __init__(self, disc: _Discretisation, grooves: Sequence[FrameGroove], eps: float):
        n, m = disc.shape
        theta, gap = disc.theta, disc.gap
        two_pi = 2.0 * math.pi
        fixed = np.zeros((n, m), dtype=bool)
        p_fixed = np.zeros((n, m))
        # cut distances (inf: none) and supply pressures, per theta face (i, j)
        d_a = np.full((n, m), np.inf)
        d_b = np.full((n, m), np.inf)
        ps_a = np.zeros((n, m))
        ps_b = np.zeros((n, m))
        self.members = []  # per groove: its Dirichlet nodes, (n, m) bool
        inside_cols = []
        for g in grooves:
            rows = disc.zeta <= g.length + 1e-12
            off = np.abs(np.remainder(theta - g.theta + math.pi, two_pi) - math.pi)
            inside = off <= 0.5 * g.width + _EDGE_SNAP
            inside_cols.append(inside)
            member = np.outer(inside, rows)
            self.members.append(member)
            fixed |= member
            p_fixed[member] = g.pressure
        gid_a = np.full((n, m), -1)
        gid_b = np.full((n, m), -1)
        for gi, (g, inside) in enumerate(zip(grooves, inside_cols, strict=True)):
            rows = disc.zeta <= g.length + 1e-12
            lo, hi = g.theta - 0.5 * g.width, g.theta + 0.5 * g.width
            # node i (outside) to the groove's lower edge ahead of it; node i+1 back to its upper
            df = np.remainder(lo - theta, two_pi)
            db = np.remainder(np.roll(theta, -1) - hi, two_pi)
            nxt = np.roll(inside, -1)
            cut_a = ~inside & (df < gap + 2.0 * _EDGE_SNAP)
            cut_b = ~nxt & (db < gap + 2.0 * _EDGE_SNAP)
            df = np.minimum(df, gap)
            db = np.minimum(db, gap)
            for cut, dist, d_arr, ps_arr, gid in (
                (cut_a, df, d_a, ps_a, gid_a),
                (cut_b, db, d_b, ps_b, gid_b),
            ):
                sel = np.outer(cut, rows)
                dd = np.broadcast_to(dist[:, None], (n, m))
                closer = sel & (dd < d_arr)
                d_arr[closer] = dd[closer]
                ps_arr[closer] = g.pressure
                gid[closer] = gi
        fixed_next = np.roll(fixed, -1, axis=0)
        # a cut only for a free node (another groove's node is fixed anyway)
        d_a[fixed] = np.inf
        d_b[fixed_next] = np.inf
        affected = np.isfinite(d_a) | np.isfinite(d_b) | fixed | fixed_next
        k = np.flatnonzero(affected.ravel())  # theta face k = i*m + j
        i, j = np.divmod(k, m)
        h = disc.cv_height[j]
        s_aa, s_bb, s_ab, s_ba = disc.face_slots()
        # face weight of the plain scheme and its H^3 (at the face), as the matrix has them
        w_face = h / gap[i]
        face_angle = disc.theta_face[i]
        da, db_ = d_a.ravel()[k], d_b.ravel()[k]
        has_a, has_b = np.isfinite(da), np.isfinite(db_)
        da = np.where(has_a, da, 1.0)
        db_ = np.where(has_b, db_, 1.0)
        # the point where the cut face's H^3 is taken: the plain face at d = spacing
        th_a = theta[i] + da * (face_angle - theta[i]) / gap[i]
        th_b = theta[i] + gap[i] - db_ * (theta[i] + gap[i] - face_angle) / gap[i]
        free_a = ~fixed.ravel()[k]
        free_b = ~fixed_next.ravel()[k]
        a_node = disc.index.ravel()[k]
        b_node = disc.index[(i + 1) % n, j]

        def h3_kinds(angle):
            c, sn = np.cos(angle), np.sin(angle)
            hh = 1.0 - eps * c
            return np.stack((hh**3, -3.0 * hh * hh * c, -3.0 * hh * hh * sn))

        face3 = h3_kinds(face_angle)  # (3, nk): H^3 and its ex, ey derivatives
        cut3_a = h3_kinds(th_a) * np.where(has_a, h / da, 0.0)
        cut3_b = h3_kinds(th_b) * np.where(has_b, h / db_, 0.0)
        plain = face3 * w_face
        slots = [s_aa[k][free_a], s_bb[k][free_b], s_ab[k], s_ba[k]]
        coefs = [(cut3_a - plain)[:, free_a], (cut3_b - plain)[:, free_b], plain, plain]
        # axial cuts: the first node beyond a groove's end, at d = ζ_{J+1} − length from
        # it, couples to P_s with conductance (dz/d)·plain instead of to the node below
        # it, in proportion φ to the part of its column's control volume that the
        # groove covers (the rest keeps the plain face, to P_s if the node below is a
        # groove node): φ varies continuously as the groove slides over the grid.
        z_aa, z_bb, z_ab, z_ba = disc.face_slots_z()
        dz = 1.0 / m
        zc_node, zc_cond, zc_gid, zc_ps = [], [], [], []
        for gi, g in enumerate(grooves):
            last = int(np.count_nonzero(disc.zeta <= g.length + 1e-12)) - 1
            if last >= m - 1:
                continue
            u = np.remainder(theta - g.theta + math.pi, two_pi) - math.pi
            lo_v = u + (disc.cv_lo - theta)
            hi_v = lo_v + disc.cv_width
            cover = np.clip(np.minimum(hi_v, 0.5 * g.width) - np.maximum(lo_v, -0.5 * g.width),
                            0.0, None) / disc.cv_width  # fmt: skip
            own = self.members[gi][:, last]
            other = fixed[:, last] & ~own  # a neighbouring groove's column: its own cut
            cols = np.flatnonzero((cover > 0.0) & ~other & ~fixed[:, last + 1])
            if cols.size == 0:
                continue
            ph = cover[cols]
            d = disc.zeta[last + 1] - g.length
            kz = cols * (m - 1) + last  # face between (i, last) and (i, last + 1)
            node3 = h3_kinds(theta[cols])  # axial faces take the node's H^3
            plain_z = node3 * disc.w_end[cols]
            a_fixed = fixed[cols, last]
            # conductance of node (i, last + 1) to P_s, and the part of the plain face
            # that is taken off its coupling to node (i, last)
            to_supply = plain_z * (dz / d) * ph + plain_z * (1.0 - ph) * a_fixed
            removed = np.where(a_fixed, 1.0, ph) * plain_z
            slots += [z_bb[kz], z_ab[kz], z_ba[kz], z_aa[kz][~a_fixed]]
            coefs += [to_supply - removed, removed, removed, -removed[:, ~a_fixed]]
            zc_node.append(disc.index[cols, last + 1])
            zc_cond.append(to_supply)
            zc_gid.append(np.full(cols.size, gi))
            zc_ps.append(np.full(cols.size, g.pressure))
        self.slots = np.concatenate(slots)
        self.coef = np.concatenate(coefs, axis=1)
        rhs = np.zeros((3, disc.size))
        if zc_node:
            z_node = np.concatenate(zc_node)
            z_cond = np.concatenate(zc_cond, axis=1)
            z_gid = np.concatenate(zc_gid)
            z_ps = np.concatenate(zc_ps)
            for kind in range(3):
                rhs[kind] += np.bincount(z_node, weights=z_cond[kind] * z_ps,
                                         minlength=disc.size)  # fmt: skip
        else:
            z_node = np.zeros(0, dtype=np.int64)
            z_cond = np.zeros((3, 0))
            z_gid = np.zeros(0, dtype=np.int64)
            z_ps = np.zeros(0)
        for kind in range(3):
            rhs[kind] += np.bincount(
                a_node, weights=cut3_a[kind] * ps_a.ravel()[k], minlength=disc.size
            )
            rhs[kind] += np.bincount(
                b_node, weights=cut3_b[kind] * ps_b.ravel()[k], minlength=disc.size
            )
        self.rhs = rhs
        self.fixed = disc.flat(fixed)
        self.p_fixed = disc.flat(p_fixed)
        self._fixed_grid = fixed
        self._n_grooves = len(grooves)
        # for the flows: the cut conductances, their node, groove and supply pressure
        self._cuts = (
            (a_node, cut3_a[0], gid_a.ravel()[k], ps_a.ravel()[k]),
            (b_node, cut3_b[0], gid_b.ravel()[k], ps_b.ravel()[k]),
            (z_node, z_cond[0], z_gid, z_ps),
        )

    def extra(self, kind: int):
        """(slots, values) of the cut faces for H³ (kind 0) or its ε_x, ε_y derivative (1, 2)."""
        return self.slots, self.coef[kind]

    def supply(self, disc: _Discretisation, h3_nodes, p, f) -> tuple[float, ...]:
        """Flow out of each groove into the film and the ends (dimensionless, one half).

        Poiseuille flow through its cut faces (around and at its axial end) and its
        end faces, plus the Couette divergence over its own control volumes; for a
        full film (no cavitation) the grooves' flows add up to the side flow exactly.
        """
        out = np.zeros(self._n_grooves)
        for node, cond, gid, ps in self._cuts:
            use = gid >= 0
            np.add.at(out, gid[use], cond[use] * (ps[use] - p[node[use]]))
        pg = disc.grid_values(p)
        fg = disc.grid_values(f)
        wz = disc.w_end * h3_nodes  # end conductance per column
        for gi, member in enumerate(self.members):
            out[gi] += np.sum((wz * pg[:, -1])[member[:, -1]])
            out[gi] -= np.sum(fg[member])
        return tuple(float(v) for v in out)


# --------------------------------------------------------------------------
# the discrete film: complementarity solve and its exact derivatives
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class FilmSolution:
    """Discrete film solution in the line-of-centres frame (dimensionless geometry).

    The journal sits at (ε, 0) of this frame, H = 1 − ε cos θ, and the source is
    a sin θ − b cos θ; P carries the unit of (a, b) (m/s when they are the
    physical e(ω − 2φ̇), 2ė), and p = (6μR²/C³) P.

    Attributes:
        pressure: P at the nodes, shape (n_theta, n_z): θ = ``theta``, ζ = ``zeta``
            (mid-plane first; the end ζ = 1, where P = 0, is not stored).
        theta: node angles from the line of centres, rad, shape (n_theta,).
        zeta: node positions 2z/L, shape (n_z,).
        force: Φ = −∫₀¹∫ P (cos θ, sin θ) dθ dζ in this frame, shape (2,);
            the film force is (6μR³L/C³) Φ.
        jacobian: dΦ/d(ε_x, ε_y, a, b), shape (2, 4): ε_x, ε_y the journal
            position over C in this frame (at (ε, 0)), zeros if not asked for.
        pressurised: the nodes where P > 0 is allowed (the final active-set
            complement), flat boolean array in the solver's unknown order; a
            warm start for a nearby solve on the same grid.
        pressurised_grid: the same as node values, shape (n_theta, n_z).
        iterations: active-set iterations taken.
        side_flow: flow out of the ends of one half of the film (z > 0), in the
            dimensionless unit of the scheme (see :func:`finite_film_flow`).
        groove_flow: flow out of each groove into the film (same unit), one per groove.
    """

    pressure: np.ndarray
    theta: np.ndarray
    zeta: np.ndarray
    force: np.ndarray
    jacobian: np.ndarray
    pressurised: np.ndarray
    pressurised_grid: np.ndarray
    iterations: int
    side_flow: float = 0.0
    groove_flow: tuple[float, ...] = ()


def _complementarity(disc: _Discretisation, matrix, f: np.ndarray, free: np.ndarray, allowed):
    """P ≥ 0, M P − f ≥ 0, Pᵀ(M P − f) = 0 by the primal–dual active-set method.

    Starting from the guess ``free`` (nodes where P > 0 is allowed), each
    iteration solves M P = f on the free set with P = 0 elsewhere, then frees
    the nodes whose multiplier M P − f is negative and fixes those where P < 0;
    nodes outside ``allowed`` stay at P = 0 (a Dirichlet line).
    Returns (P, factor on the final free set, free set, iterations).
    """
    for it in range(1, _MAX_ACTIVE_SET_ITERATIONS + 1):
        factor = disc.factor(matrix, free)
        p = disc.solve(factor, np.where(free, f, 0.0))
        w = matrix @ p - f
        new = np.where(free, p >= 0.0, w < 0.0) & allowed
        if np.array_equal(new, free):
            return np.where(free, p, 0.0), factor, free, it
        free = new
    raise ConvergenceError(
        f"the Reynolds complementarity solve did not settle in {_MAX_ACTIVE_SET_ITERATIONS} "
        "active-set iterations"
    )


def _coarse_start(disc, eps, a, b, l_over_d, film_start, grooves=()) -> np.ndarray:
    """Initial free set: the solution on the grid with half the nodes, dilated.

    The active-set method moves the free boundary by about one node per
    iteration, so a start from the coarse solution (recursively) saves most
    iterations on fine grids.
    """
    grid = disc.grid
    n, m = grid.n_theta, grid.n_z
    f = disc.source(a, b)
    if n % 4 or m % 2 or n < 48 or m < 4:
        return np.ones(disc.size, dtype=bool) if grooves else f > 0.0
    coarse = _solve_film(
        eps, a, b, l_over_d, ReynoldsGrid(n // 2, m // 2, grid.cluster), "reynolds",
        film_start, False, None, grooves,
    )  # fmt: skip
    cf = coarse.pressurised_grid
    fine = np.zeros((n, m), dtype=bool)
    fine[0::2, 0::2] = cf
    # a fine node between coarse nodes is free if any coarse neighbour is
    fine[1::2, 0::2] = cf | np.roll(cf, -1, axis=0)
    fine[:, 1:-1:2] = fine[:, 0:-2:2] | fine[:, 2::2]
    fine[:, -1] = fine[:, -2]
    return disc.flat(fine)


def solve_film(
    eps: float,
    a: float,
    b: float,
    l_over_d: float,
    grid: ReynoldsGrid = DEFAULT_GRID,
    cavitation: str = "reynolds",
    *,
    film_start: str = "free",
    tangents: bool = True,
    warm_start: np.ndarray | None = None,
    grooves: Sequence[FrameGroove] = (),
) -> FilmSolution:
    """Solve the discrete Reynolds equation in the line-of-centres frame.

    Args:
        eps: eccentricity ratio in [0, 1), -.
        a, b: source g = a sin θ − b cos θ (any unit, P carries it; physically
            a = e(ω − 2φ̇), b = 2ė in m/s).
        l_over_d: length over diameter L/D, > 0.
        grid: the finite-volume grid.
        cavitation: one of :data:`CAVITATION_MODELS`.
        film_start: ``"free"`` (default: no condition inside the film) or
            ``"max_film"``: P = 0 imposed along the line of maximum film
            thickness θ = π, where Raimondi & Boyd (1958) start their 360° film
            (an ambient axial groove that follows the line of centres).
        tangents: also compute ``jacobian`` (four back-substitutions).
        warm_start: ``pressurised`` of a nearby solution (fewer active-set steps).
        grooves: axial grooves in this frame (:class:`FrameGroove`: centre from the
            line of centres, width, dimensionless supply pressure, axial length);
            P = P_s on them, complementarity elsewhere (module docstring, "Grooves").

    Returns:
        :class:`FilmSolution`.

    Raises:
        InputError: a parameter out of range.
        ConvergenceError: the active-set method did not settle (not seen).
    """
    if cavitation not in CAVITATION_MODELS:
        raise InputError(f"cavitation must be one of {CAVITATION_MODELS}, got {cavitation!r}")
    if film_start not in FILM_STARTS:
        raise InputError(f"film_start must be one of {FILM_STARTS}, got {film_start!r}")
    if not 0.0 <= eps < 1.0:
        raise InputError(f"eccentricity ratio must be in [0, 1), got {eps!r}")
    if not (math.isfinite(l_over_d) and l_over_d > 0.0):
        raise InputError(f"L/D must be a finite number > 0, got {l_over_d!r}")
    grooves = tuple(FrameGroove(*(float(v) for v in g)) for g in grooves)
    for g in grooves:
        if not (all(math.isfinite(v) for v in g) and 0.0 < g.width <= math.pi
                and g.pressure >= 0.0 and 0.0 < g.length <= 1.0):  # fmt: skip
            raise InputError(f"bad groove {g!r}: width in (0, pi], pressure >= 0, length (0, 1]")
    with _single_threaded():
        return _solve_film(eps, a, b, float(l_over_d), grid, cavitation, film_start, tangents,
                           warm_start, grooves)  # fmt: skip


def _solve_film(eps, a, b, l_over_d, grid, cavitation, film_start, tangents, warm_start,
                grooves=()):  # fmt: skip
    disc = _discretisation(grid, l_over_d)
    h3, dh3_x, dh3_y = disc.film(eps, 0.0)
    layout = _GrooveLayout(disc, grooves, eps) if grooves else None
    extra = (lambda kind: layout.extra(kind)) if layout is not None else (lambda kind: None)
    matrix = disc.matrix(h3, extra(0))
    f = disc.source(a, b)
    allowed = np.ones(disc.size, dtype=bool)
    if film_start == "max_film":
        allowed[disc.index[grid.n_theta // 2]] = False  # theta = pi is a node (n even)
    if layout is not None:
        # P = Q + P_fixed: the groove nodes' pressure and the cut faces' supply on the right
        allowed &= ~layout.fixed
        p_fixed = layout.p_fixed
        f_eff = f - matrix @ p_fixed + layout.rhs[0]
    else:
        p_fixed = None
        f_eff = f
    if cavitation == "reynolds":
        if warm_start is not None:
            guess = np.asarray(warm_start, dtype=bool)
        else:
            guess = _coarse_start(disc, eps, a, b, l_over_d, film_start, grooves)
        q, factor, free, iterations = _complementarity(disc, matrix, f_eff, guess & allowed,
                                                       allowed)  # fmt: skip
        counted = free
    else:
        free = allowed
        factor = disc.factor(matrix, free)
        q = disc.solve(factor, np.where(free, f_eff, 0.0))
        iterations = 1
        counted = (q > 0.0) if cavitation == "gumbel" else free
    if layout is not None:
        p = q + p_fixed
        counted = counted | layout.fixed
    else:
        p = q
    weights = np.stack((disc.w_cos, disc.w_sin))
    force = -(weights[:, counted] @ p[counted])
    jac = np.zeros((2, 4))
    if tangents:
        rhs = np.empty((disc.size, 4))
        rhs[:, 0] = -(disc.matrix(dh3_x, extra(1)) @ p)
        rhs[:, 1] = -(disc.matrix(dh3_y, extra(2)) @ p)
        if layout is not None:
            rhs[:, 0] += layout.rhs[1]
            rhs[:, 1] += layout.rhs[2]
        rhs[:, 2] = disc.source(1.0, 0.0)
        rhs[:, 3] = disc.source(0.0, 1.0)
        rhs[~free] = 0.0
        dp = disc.solve(factor, rhs)
        jac = -(weights[:, counted] @ dp[counted])
    # flows (dimensionless, one half of the film): out of the end faces, out of each groove
    # the end flux: through the last face, plus the source of the strip between it and
    # the end (half a cell, in no control volume) where the film is pressurised
    last = disc.index[:, -1]
    wet = counted[last]
    side = float(np.sum((disc.w_end * h3[disc.grid.n_theta :] * p[last] + 0.5 * f[last])[wet]))
    p_grid = disc.grid_values(p)
    supply = ()
    if layout is not None:
        supply = layout.supply(disc, h3[disc.grid.n_theta :], p, f)
    return FilmSolution(
        p_grid, disc.theta, disc.zeta, force, jac, free,
        disc.grid_values(free), iterations, side, supply,
    )  # fmt: skip


# --------------------------------------------------------------------------
# dimensional evaluation: force, tangents, diagnostics
# --------------------------------------------------------------------------

#: directions over which the tangents are averaged when the film has no source
_DEGENERATE_DIRECTIONS = 8


def _state(bearing: JournalBearing, x, y, vx, vy, omega):
    """Checked floats and eps; raises the short bearing's errors."""
    try:
        x, y, vx, vy, omega = (float(v) for v in (x, y, vx, vy, omega))
    except (TypeError, ValueError):
        raise InputError(
            "journal state must be numbers: x, y (m), vx, vy (m/s), omega (rad/s)"
        ) from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise non_finite_position_error(x, y)
    if not (math.isfinite(vx) and math.isfinite(vy) and math.isfinite(omega)):
        raise non_finite_state_error(vx, vy, omega)
    eps = math.hypot(x, y) / bearing.clearance
    if not eps < 1.0:
        raise contact_error(eps, bearing.clearance, "finite")
    return x, y, vx, vy, omega, eps


def _source_frame(x, y, vx, vy, omega):
    """(cos θ0, sin θ0, a, b): the line of centres (along the source at the centre)
    and the film source (a, b) = R(−θ0)(A, B) in its frame (module docstring)."""
    big_a = omega * x - 2.0 * vy
    big_b = omega * y + 2.0 * vx
    e = math.hypot(x, y)
    if e > 0.0:
        c0, s0 = x / e, y / e
    else:
        g = math.hypot(big_a, big_b)
        c0, s0 = (big_a / g, big_b / g) if g > 0.0 else (1.0, 0.0)
    return c0, s0, big_a * c0 + big_b * s0, big_b * c0 - big_a * s0


def film_scales(bearing: JournalBearing) -> tuple[float, float]:
    """(k_f N·s/m, p_scale Pa·s): the force and pressure scales 6μR³L/C³ and 6μR²/C³
    (F = k_f Φ, p = p_scale P; module docstring)."""
    r = bearing.radius
    c = bearing.clearance
    mu = bearing.viscosity
    return 6.0 * mu * r**3 * bearing.length / c**3, 6.0 * mu * r * r / c**3


def _frame_grooves(bearing: JournalBearing, grooves, c0: float, s0: float):
    """The bearing's grooves seen from the line of centres at angle atan2(s0, c0)."""
    grooves = check_grooves(grooves)
    if not grooves:
        return ()
    theta0 = math.atan2(s0, c0)
    p_scale = film_scales(bearing)[1]
    return tuple(
        FrameGroove(
            math.remainder(g.angle - theta0, 2.0 * math.pi), g.width, g.pressure / p_scale, g.length
        )  # fmt: skip
        for g in grooves
    )


def _supplied(grooves) -> bool:
    return any(g.pressure > 0.0 for g in grooves)


def finite_film_force_direct(
    bearing: JournalBearing,
    x: float,
    y: float,
    vx: float,
    vy: float,
    omega: float,
    *,
    grid: ReynoldsGrid = DEFAULT_GRID,
    cavitation: str = "reynolds",
    film_start: str = "free",
    grooves: Sequence[Groove] = (),
) -> FilmState:
    """Finite-bearing film force, tangents and diagnostics by a direct Reynolds solve.

    The reference evaluation (a few ms): one complementarity solve of the
    discrete Reynolds equation on ``grid`` in the line-of-centres frame, with
    the exact derivatives of the discrete solution (module docstring).

    Args:
        bearing: geometry (D, L, C, m) and viscosity (Pa·s).
        x, y: journal centre relative to the bearing centre, m.
        vx, vy: journal centre velocity, m/s.
        omega: shaft speed, rad/s (> 0 spins from +x towards +y; 0 = pure squeeze).
        grid: the finite-volume grid.
        cavitation: ``"reynolds"`` (Swift–Stieber), ``"gumbel"`` or ``"none"``.
        film_start: ``"free"`` or ``"max_film"`` (see :func:`solve_film`).
        grooves: axial oil-feed grooves fixed in the bearing (:class:`Groove`; angles
            in the bearing frame); p = p_supply on them (module docstring, "Grooves").

    Returns:
        :class:`~cosim.physics.bearing.FilmState`: force (N), K (N/m),
        C (N·s/m), eps (-), h_min = C(1 − ε) (m), p_max (Pa, the largest
        nodal pressure). With no film source at all (ωq − 2Jq̇ = 0: the
        journal at rest in the centre, or whirling at exactly ω/2) the force
        is zero and not differentiable; the tangents returned are then their
        mean over 8 source directions (for the short bearing the same rule
        gives its "half the full-film integrals").

    Raises:
        BearingContactError: eps = |q|/C >= 1.
        InputError: non-finite state or a bad option.
    """
    x, y, vx, vy, omega, eps = _state(bearing, x, y, vx, vy, omega)
    clearance = bearing.clearance
    c0, s0, a, b = _source_frame(x, y, vx, vy, omega)
    rot = np.array([[c0, -s0], [s0, c0]])
    l_over_d = bearing.length / bearing.diameter
    k_f, p_scale = film_scales(bearing)
    frame = _frame_grooves(bearing, grooves, c0, s0)
    if a == 0.0 and b == 0.0 and cavitation != "none" and not _supplied(frame):
        force = np.zeros(2)
        jac = np.zeros((2, 4))
        p_max = 0.0
        for k in range(_DEGENERATE_DIRECTIONS):
            beta = 2.0 * math.pi * k / _DEGENERATE_DIRECTIONS
            sol = solve_film(
                eps, math.cos(beta), math.sin(beta), l_over_d, grid, cavitation,
                film_start=film_start, grooves=frame,
            )  # fmt: skip
            jac[:, 2:] += sol.jacobian[:, 2:] / _DEGENERATE_DIRECTIONS
    else:
        sol = solve_film(eps, a, b, l_over_d, grid, cavitation, film_start=film_start,
                         grooves=frame)  # fmt: skip
        force = sol.force
        jac = sol.jacobian
        p_max = max(float(np.max(sol.pressure)), 0.0)
    # local frame: d(a, b)/dq' = omega I, d(a, b)/dq̇' = 2 J (J = [[0, -1], [1, 0]])
    d_pos = jac[:, :2] / clearance + omega * jac[:, 2:]
    d_vel = 2.0 * np.column_stack((jac[:, 3], -jac[:, 2]))
    f_xy = k_f * (rot @ force)
    k_xy = -k_f * (rot @ d_pos @ rot.T)
    c_xy = -k_f * (rot @ d_vel @ rot.T)
    return FilmState(
        float(f_xy[0]), float(f_xy[1]),
        float(k_xy[0, 0]), float(k_xy[0, 1]), float(k_xy[1, 0]), float(k_xy[1, 1]),
        float(c_xy[0, 0]), float(c_xy[0, 1]), float(c_xy[1, 0]), float(c_xy[1, 1]),
        eps, clearance * (1.0 - eps), p_scale * p_max,
    )  # fmt: skip


class PressureField(NamedTuple):
    """Film pressure on the grid, for plotting.

    Attributes:
        psi: angles around the bearing from +x towards +y, rad, ascending in
            [0, 2π), shape (n_theta,).
        z: axial positions from −L/2 to L/2, m, shape (2·n_z + 1,) (the ends
            included, where p = 0).
        p: pressure p(z_i, ψ_j), Pa, shape (2·n_z + 1, n_theta); with
            cavitation ``"none"`` it can be negative (gauge pressure).
    """

    psi: np.ndarray
    z: np.ndarray
    p: np.ndarray


def finite_pressure_field(
    bearing: JournalBearing,
    x: float,
    y: float,
    vx: float,
    vy: float,
    omega: float,
    *,
    grid: ReynoldsGrid = DEFAULT_GRID,
    cavitation: str = "reynolds",
    film_start: str = "free",
    grooves: Sequence[Groove] = (),
) -> PressureField:
    """Pressure p(ψ, z) of the direct solve on its grid (Pa), for plots.

    Args and errors as :func:`finite_film_force_direct`.
    """
    x, y, vx, vy, omega, eps = _state(bearing, x, y, vx, vy, omega)
    c0, s0, a, b = _source_frame(x, y, vx, vy, omega)
    sol = solve_film(
        eps, a, b, bearing.length / bearing.diameter, grid, cavitation,
        film_start=film_start, tangents=False, grooves=_frame_grooves(bearing, grooves, c0, s0),
    )  # fmt: skip
    psi = np.mod(sol.theta + math.atan2(s0, c0), 2.0 * math.pi)
    order = np.argsort(psi)
    half = sol.pressure[order].T  # (n_z, n_theta), mid-plane first
    p_half = np.vstack((half, np.zeros((1, half.shape[1]))))  # the end, p = 0
    p = np.vstack((p_half[:0:-1], p_half))  # mirror about the mid-plane
    zeta = np.concatenate((sol.zeta, [1.0]))
    z = 0.5 * bearing.length * np.concatenate((-zeta[:0:-1], zeta))
    return PressureField(psi[order], z, film_scales(bearing)[1] * p)


class FilmFlow(NamedTuple):
    """Oil flows of the finite film (m³/s).

    Attributes:
        side: out of both bearing ends (the side leakage), m³/s.
        grooves: out of each groove into the film and the ends, m³/s (negative: into
            the groove), one per groove in the order given.
    """

    side: float
    grooves: tuple[float, ...]


def finite_film_flow(
    bearing: JournalBearing,
    x: float,
    y: float,
    vx: float,
    vy: float,
    omega: float,
    *,
    grid: ReynoldsGrid = DEFAULT_GRID,
    cavitation: str = "reynolds",
    film_start: str = "free",
    grooves: Sequence[Groove] = (),
) -> FilmFlow:
    """Side leakage and groove supply flows of the direct solve, m³/s.

    The discrete fluxes of the scheme: Q = −∮ h³/(12μ) ∂p/∂z R dψ at both ends
    (= (RL/2)·Σ w_end H³ P), and for each groove the Poiseuille flow out of it
    plus the Couette divergence over its own cells. With a full film
    (``cavitation="none"``) the grooves' flows add up to the side flow exactly;
    with Swift–Stieber the film ruptures without conserving mass, so they do not.
    The short-bearing limit of the side flow is ε C ω R L (steady journal).
    Args and errors as :func:`finite_film_force_direct`.
    """
    x, y, vx, vy, omega, eps = _state(bearing, x, y, vx, vy, omega)
    c0, s0, a, b = _source_frame(x, y, vx, vy, omega)
    sol = solve_film(
        eps, a, b, bearing.length / bearing.diameter, grid, cavitation,
        film_start=film_start, tangents=False, grooves=_frame_grooves(bearing, grooves, c0, s0),
    )  # fmt: skip
    scale = 0.5 * bearing.radius * bearing.length  # R L / 4 per half film, two halves
    return FilmFlow(scale * sol.side_flow, tuple(scale * q for q in sol.groove_flow))


def sommerfeld_number(
    l_over_d: float,
    eps: float,
    *,
    grid: ReynoldsGrid = DEFAULT_GRID,
    cavitation: str = "reynolds",
    film_start: str = "free",
) -> tuple[float, float]:
    """Raimondi–Boyd Sommerfeld number and attitude angle of the static film.

    S = (R/C)² μN/P with N the speed in rev/s and P = W/(L·D) the load per
    projected area; for the dimensionless force Φ of :func:`solve_film`
    (a = ωεC) this is S = 1/(6π ε |Φ|/(εa)) — independent of the bearing's size.

    Args:
        l_over_d: L/D, > 0. eps: eccentricity ratio in (0, 1), -.
        grid, cavitation, film_start: as :func:`solve_film`.

    Returns:
        (S, φ): Sommerfeld number (-) and attitude angle from the load line to
        the line of centres, rad, in (0, π) for a turning journal.
    """
    if not 0.0 < eps < 1.0:
        raise InputError(f"eccentricity ratio must be in (0, 1), got {eps!r}")
    sol = solve_film(eps, eps, 0.0, l_over_d, grid, cavitation, film_start=film_start,
                     tangents=False)  # fmt: skip
    fr, ft = sol.force
    return 1.0 / (6.0 * math.pi * math.hypot(fr, ft)), math.atan2(ft, -fr)


def finite_static_equilibrium(
    bearing: JournalBearing,
    load: Sequence[float],
    omega: float,
    *,
    model: str = "table",
    table: FiniteBearingTable | None = None,
    grid: ReynoldsGrid = DEFAULT_GRID,
    film_start: str = "free",
    eps_max: float | None = None,
    grooves: Sequence[Groove] = (),
    start: tuple[float, float] | None = None,
) -> StaticSolution:
    """Static position and 8 linear coefficients of a finite bearing under a constant load.

    Like :func:`cosim.physics.bearing.static_equilibrium`: the eccentricity
    ratio solves |F(ε)| = |load| on the static film force, which grows
    monotonically with ε (dichotomy to machine precision on the table, Brent's
    method to 1e-13 on the direct solve), the journal centre is turned from the load
    line by the attitude angle of that film, in the sense of rotation; K and
    C are the tangents of the chosen film model there, whose force equals −load.

    Args:
        bearing: the bearing.
        load: external static load (Wx, Wy) on the journal, N, any direction.
        omega: shaft speed, rad/s, either sign.
        model: ``"table"`` (default: :func:`~cosim.physics.finite_bearing_table.finite_film_force`,
            the model a time integration uses, so that it starts in its own
            equilibrium) or ``"direct"`` (:func:`finite_film_force_direct` on ``grid``).
        table: the table for ``model="table"`` (default: the cached default table
            for the bearing's L/D).
        grid, film_start: the grid and film-start condition for ``model="direct"``
            (a table has its own).
        eps_max: largest accepted eccentricity ratio, -; default
            :data:`EPS_STATIC_MAX`, or just below the table's range.
        grooves: axial grooves fixed in the bearing (:class:`Groove`): the film is then
            no longer rotation invariant, the search is a 2-D Newton iteration on
            F(x, y) = −load with the exact tangents of the direct solve (``model`` must
            be ``"direct"``; started from the ungrooved equilibrium on a coarse grid).
        start: grooved only: the Newton iteration's start (x, y), m, instead (e.g. the
            equilibrium under a nearby load); the solution is the same to its tolerance.

    Returns:
        :class:`~cosim.physics.bearing.StaticSolution` (eps, attitude angle from
        the load line, counter-clockwise positive — the sign of omega —, x0, y0,
        K, C, the load, omega and the full FilmState).

    Raises:
        InputError: non-finite load or speed, zero speed with a non-zero load,
            an unknown model.
        BearingContactError: the load needs eps >= eps_max.
    """
    grooves = check_grooves(grooves)
    if grooves:
        if model != "direct":
            raise InputError(
                "a grooved finite bearing has no table (the grooves break the rotational "
                "symmetry the table relies on): use model='direct'"
            )
        return _grooved_static_equilibrium(
            bearing, load, omega, grid, film_start,
            EPS_STATIC_MAX if eps_max is None else eps_max, grooves, start,
        )  # fmt: skip
    if model == "table":
        from cosim.physics.finite_bearing_table import finite_bearing_table, finite_film_force

        tab = (
            table if table is not None else finite_bearing_table(bearing.length / bearing.diameter)
        )
        top = (1.0 - 1e-12) * tab.eps_max
        eps_max = min(EPS_STATIC_MAX, top) if eps_max is None else min(eps_max, top)

        def evaluate(b, x, y, vx, vy, om):
            return finite_film_force(b, x, y, vx, vy, om, table=tab)

    elif model == "direct":
        eps_max = EPS_STATIC_MAX if eps_max is None else eps_max

        def evaluate(b, x, y, vx, vy, om):
            return finite_film_force_direct(b, x, y, vx, vy, om, grid=grid, film_start=film_start)

    else:
        raise InputError(f"model must be 'table' or 'direct', got {model!r}")
    wx, wy, omega, w = static_load_and_speed(load, omega, "journal bearing")
    sense = 1.0 if omega >= 0.0 else -1.0
    clearance = bearing.clearance
    if w == 0.0:
        film = evaluate(bearing, 0.0, 0.0, 0.0, 0.0, omega)
        phi = sense * 0.5 * math.pi
        return StaticSolution(0.0, phi, 0.0, 0.0, film.K, film.C, (wx, wy), omega, film)

    def capacity(eps: float) -> float:
        return math.hypot(*evaluate(bearing, eps * clearance, 0.0, 0.0, 0.0, omega).force)

    top = capacity(eps_max)
    if w >= top:
        raise BearingContactError(
            f"the bearing cannot carry a load of {w:.6g} N at {omega:.6g} rad/s: it would "
            f"need an eccentricity ratio above {eps_max:.6g} (capacity at eps = {eps_max:.6g}: "
            f"{top:.6g} N; clearance {clearance:.6g} m)"
        )
    if model == "table":
        # Dichotomy, as the paper's and the short bearing's search: a few µs per table
        # evaluation, and no scipy.optimize, whose _uarray module crashes C hosts of the
        # FMUs at exit (cosim.fmi.build.FMU_FORBIDDEN_MODULES): the structure and the
        # finite bearing FMU search the table's equilibrium at initialisation.
        eps = increasing_root(capacity, w, eps_max)
    else:
        # Brent: a direct solve costs ms (the calculator's --direct, outside the FMUs)
        from scipy.optimize import brentq

        eps = brentq(lambda e: capacity(e) - w, 0.0, eps_max, xtol=1e-13, rtol=1e-13)
    fx, fy = evaluate(bearing, eps * clearance, 0.0, 0.0, 0.0, omega).force
    # film force at angle alpha with the journal on +x; the load must point the other way
    phi = math.remainder(-math.atan2(fy, fx) - math.pi, 2.0 * math.pi)
    x0, y0 = journal_position(eps, phi, (wx, wy), clearance)
    film = evaluate(bearing, x0, y0, 0.0, 0.0, omega)
    return StaticSolution(eps, phi, x0, y0, film.K, film.C, (wx, wy), omega, film)


#: Newton iterations of the grooved static search before giving up
_STATIC_NEWTON_ITERATIONS = 60


def _grooved_static_equilibrium(bearing, load, omega, grid, film_start, eps_max, grooves,
                                start=None):  # fmt: skip
    """F(q) = −W by a damped Newton iteration with K = −∂F/∂q of the direct solve,
    from ``start`` (x, y) m when given (e.g. the equilibrium under a nearby load)."""
    wx, wy, omega, w = static_load_and_speed(load, omega, "journal bearing")
    clearance = bearing.clearance
    w_vec = np.array([wx, wy])

    def evaluate(q):
        return finite_film_force_direct(bearing, q[0], q[1], 0.0, 0.0, omega, grid=grid,
                                        film_start=film_start, grooves=grooves)  # fmt: skip

    def residual(film):
        return np.array([film.fx, film.fy]) + w_vec

    if start is not None and w > 0.0 and math.hypot(*start) < eps_max * clearance:
        q = np.array([float(start[0]), float(start[1])])
    elif w > 0.0:
        # start: the ungrooved equilibrium on a coarse grid, by dichotomy (no
        # scipy.optimize: the FMU searches this at initialisation, see FMU_FORBIDDEN_MODULES)
        coarse = ReynoldsGrid(max(8, grid.n_theta // 2 // 2 * 2), max(2, grid.n_z // 2),
                              grid.cluster)  # fmt: skip

        def capacity(e):
            f = finite_film_force_direct(bearing, e * clearance, 0.0, 0.0, 0.0, omega,
                                         grid=coarse, film_start=film_start)  # fmt: skip
            return math.hypot(f.fx, f.fy)

        e0 = increasing_root(capacity, w, eps_max) if w < capacity(eps_max) else 0.9 * eps_max
        f0 = finite_film_force_direct(bearing, e0 * clearance, 0.0, 0.0, 0.0, omega,
                                      grid=coarse, film_start=film_start)  # fmt: skip
        phi0 = math.remainder(-math.atan2(f0.fy, f0.fx) - math.pi, 2.0 * math.pi)
        q = np.array(journal_position(e0, phi0, (wx, wy), clearance))
    else:
        q = np.zeros(2)
    film = evaluate(q)
    r = residual(film)
    scale = max(w, 1e-300)
    tol = 1e-10 * max(w, float(np.hypot(film.fx, film.fy)), 1e-300)
    for _ in range(_STATIC_NEWTON_ITERATIONS):
        if np.hypot(*r) <= tol:
            break
        step = np.linalg.solve(np.asarray(film.K, dtype=float), r)  # K dq = F + W
        t = 1.0
        while True:
            trial = q + t * step
            if np.hypot(*trial) < eps_max * clearance:
                f_new = evaluate(trial)
                r_new = residual(f_new)
                if np.hypot(*r_new) < np.hypot(*r) or t < 1e-3:
                    break
            t *= 0.5
            if t < 1e-6:
                raise BearingContactError(
                    f"the grooved bearing cannot carry a load of {w:.6g} N at {omega:.6g} "
                    f"rad/s within eps < {eps_max:.6g} (clearance {clearance:.6g} m)"
                )
        q, film, r = trial, f_new, r_new
    else:
        raise ConvergenceError(
            f"the grooved static search did not converge in {_STATIC_NEWTON_ITERATIONS} "
            f"Newton steps (residual {np.hypot(*r) / scale:.3g} of the load)"
        )
    eps = float(np.hypot(*q)) / clearance
    if w > 0.0:
        phi = math.remainder(math.atan2(q[1], q[0]) - math.atan2(wy, wx), 2.0 * math.pi)
    else:
        phi = math.copysign(0.5 * math.pi, omega) if omega else 0.5 * math.pi
    return StaticSolution(eps, phi, float(q[0]), float(q[1]), film.K, film.C, (wx, wy), omega,
                          film)  # fmt: skip
