"""The compiled Newmark step of a system file's model (M meshes, mixed bearings).

:func:`_system_step` is :func:`cosim.physics.dynamics._structure_step` for M
meshes and bearings of several kinds at once: the same predictor, Newton
correction, convergence test and update kernels (:mod:`cosim.physics.newmark`)
around :func:`_system_force`, which evaluates exactly what the force callback of
:meth:`SystemModel.interface_forces <cosim.physics.system.model.SystemModel.interface_forces>`
evaluates — the slice loop of each mesh, the short and finite film kernels and
the affine bearings on their own index sets, and :func:`_system_interface` — so
both give the same numbers.
"""

from __future__ import annotations

import numpy as np

from cosim.physics._jit import njit
from cosim.physics.bearing import _FILM_OK
from cosim.physics.gear import _slice_forces
from cosim.physics.newmark import (
    MAX_BACKTRACKS,
    _diagonal_update,
    _kept_free_response,
    _newton_iteration,
    _predict,
    _rate,
)
from cosim.physics.structure import (
    _affine_bearings,
    _film_force_arrays,
    _finite_film_force_arrays,
)

# status of _system_step (as dynamics._structure_step)
STEP_OK = 0
STEP_BEARING = 1
STEP_SINGULAR = 2
STEP_NOT_CONVERGED = 3


@njit
def _system_interface(y, mesh_terms, fb, kb, cb, shift, has_shift):
    """f, ∂f/∂y, ∂f/∂ẏ of M meshes (mesh_terms (M, 5)) and N bearings (compiled).

    The layout of :class:`~cosim.physics.assembly.InterfaceMap`; for M = 1 the
    operations of :func:`cosim.physics.structure._assemble_interface` in its order.
    """
    n = y.shape[0]
    f = np.empty(n)
    dfdy = shift.copy() if has_shift else np.zeros((n, n))
    dfdv = np.zeros((n, n))
    nm = mesh_terms.shape[0]
    for m in range(nm):
        r = 2 * m
        f[r] = -mesh_terms[m, 0]
        f[r + 1] = -mesh_terms[m, 1]
        dfdy[r, r] -= mesh_terms[m, 2]
        dfdy[r, r + 1] -= mesh_terms[m, 3]
        dfdy[r + 1, r] -= mesh_terms[m, 3]
        dfdy[r + 1, r + 1] -= mesh_terms[m, 4]
    for b in range(fb.shape[0]):
        r = 2 * nm + 2 * b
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
def _scatter(idx, fg, kg, cg, fb, kb, cb):
    for i in range(idx.shape[0]):
        b = idx[i]
        for r in range(2):
            fb[b, r] = fg[i, r]
            for s in range(2):
                kb[b, r, s] = kg[i, r, s]
                cb[b, r, s] = cg[i, r, s]


@njit
def _system_force(
    y, ydot, mz, me, mwz, mstart, mslices, offsets, shift, has_shift,
    film_idx, film, fin_idx, finite, tables, ranges, which,
    aff_idx, f0, k, c, q0, v0,
):  # fmt: skip
    """Interface force of the callback for known bearing kinds (compiled).

    Meshes: the contact points of mesh m are mz, me, mwz[:, mstart[m]:mstart[m+1]]
    with mslices[m] slices; its approach is y[2m] − offsets[m]. Bearings: the film
    ones at film_idx (film parameters), the finite ones at fin_idx (table arrays),
    the affine ones at aff_idx (F0, K, C, q0, v0).

    Returns (f, ∂f/∂y, ∂f/∂ẏ, mesh forces (M,) N, film status, failing bearing).
    """
    nm = offsets.shape[0]
    terms = np.empty((nm, 5))
    for m in range(nm):
        a = mstart[m]
        b = mstart[m + 1]
        r = _slice_forces(
            mz[a:b], me[a:b], np.ascontiguousarray(mwz[:, a:b]), mslices[m],
            y[2 * m] - offsets[m], y[2 * m + 1],
        )  # fmt: skip
        terms[m, 0] = r[0]
        terms[m, 1] = r[1]
        terms[m, 2] = r[2]
        terms[m, 3] = r[3]
        terms[m, 4] = r[4]
    nb = (y.shape[0] - 2 * nm) // 2
    q = y[2 * nm :].copy().reshape((nb, 2))
    qdot = ydot[2 * nm :].copy().reshape((nb, 2))
    fb = np.zeros((nb, 2))
    kb = np.zeros((nb, 2, 2))
    cb = np.zeros((nb, 2, 2))
    status = _FILM_OK
    bad = -1
    if film_idx.shape[0] > 0:
        fg, kg, cg, st, b = _film_force_arrays(film, q[film_idx], qdot[film_idx])
        _scatter(film_idx, fg, kg, cg, fb, kb, cb)
        if st != _FILM_OK:
            status = st
            bad = film_idx[b]
    if fin_idx.shape[0] > 0 and status == _FILM_OK:
        fg, kg, cg, st, b = _finite_film_force_arrays(
            finite, tables, ranges, which, q[fin_idx], qdot[fin_idx]
        )
        _scatter(fin_idx, fg, kg, cg, fb, kb, cb)
        if st != _FILM_OK:
            status = st
            bad = fin_idx[b]
    if aff_idx.shape[0] > 0:
        fg, kg, cg = _affine_bearings(f0, k, c, q0, v0, q[aff_idx], qdot[aff_idx])
        _scatter(aff_idx, fg, kg, cg, fb, kb, cb)
    f, dfdy, dfdv = _system_interface(y, terms, fb, kb, cb, shift, has_shift)
    return f, dfdy, dfdv, terms[:, 0].copy(), status, bad


@njit
def _system_step(
    x, v, a, t, coef, solve_mass, solve_damping, forcing, weights, u, gain, flex, tolerance,
    max_iterations, mz, me, mwz, mstart, mslices, offsets, shift, has_shift,
    film_idx, film, fin_idx, finite, tables, ranges, which, aff_idx, f0, k, c, q0, v0,
    key, kept_x, kept_p,
):  # fmt: skip
    """One condensed Newmark step of a system (compiled): the loop of
    :func:`cosim.physics.dynamics._structure_step` around :func:`_system_force`
    (key, kept_x, kept_p: its kept free response, as there).

    Returns (status, failing bearing, iterations, last correction in tolerances,
    mesh forces, y, ẏ, f, x_new, v_new, a_new, Uᵀx_new).
    """
    x_free, p = _kept_free_response(
        x, v, a, coef, solve_mass, solve_damping, forcing, weights, u, key, kept_x, kept_p
    )
    y_free = p[0].copy()
    y_n = p[1].copy()
    yd_n = p[2].copy()
    ya_n = p[3].copy()
    a1, a4, a5 = coef[2], coef[5], coef[6]
    y = _predict(y_n, yd_n, ya_n, coef[0])
    valid = y_n.copy()
    wall = -1
    iteration = 0
    backtracks = 0
    previous = np.inf
    size = np.nan
    mesh_force = np.zeros(offsets.shape[0])
    while True:
        iteration += 1
        ydot = _rate(y, y_n, yd_n, ya_n, a1, a4, a5)
        f, dfdy, dfdv, mesh_force, status, b = _system_force(
            y, ydot, mz, me, mwz, mstart, mslices, offsets, shift, has_shift,
            film_idx, film, fin_idx, finite, tables, ranges, which, aff_idx, f0, k, c, q0, v0,
        )  # fmt: skip
        if status != _FILM_OK:
            wall = b
            backtracks += 1
            if backtracks > MAX_BACKTRACKS:
                return STEP_BEARING, b, iteration, np.nan, mesh_force, y, ydot, f, x, v, a, y
            y = valid + 0.5 * (y - valid)
            previous = np.inf
            continue
        valid = y.copy()
        y_next, f, size, done, ok = _newton_iteration(
            y, f, dfdy, dfdv, y_free, flex, a1, tolerance, previous
        )
        if not ok:
            return STEP_SINGULAR, -1, iteration, np.nan, mesh_force, y, ydot, f, x, v, a, y
        y = y_next
        previous = size
        if done:
            break
        if iteration >= max_iterations:
            return STEP_NOT_CONVERGED, wall, iteration, size, mesh_force, y, ydot, f, x, v, a, y
    ydot = _rate(y, y_n, yd_n, ya_n, a1, a4, a5)
    x_new, v_new, a_new, y_new = _diagonal_update(x_free, gain, f, x, v, a, coef, u)
    return STEP_OK, -1, iteration, size, mesh_force, y, ydot, f, x_new, v_new, a_new, y_new
