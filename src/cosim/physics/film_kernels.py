"""Film kernels bound to one bearing that answer a status instead of raising (hot paths).

A bearing FMU evaluates the same bearing millions of times at new journal states
and only needs the exception (and its message) when something is wrong.
:func:`film_status_function` (short bearing) and :func:`finite_film_status_function`
(finite bearing, from its table) bind the bearing once and return

``kernel(x, y, vx, vy, omega) -> (status, fx, fy, kxx, kxy, kyx, kyy, cxx, cxy, cyx, cyy,
eps, h_min, p_max)``

x, y (m), vx, vy (m/s), omega (rad/s); after the status, the FilmState fields in
order (N, N/m, N·s/m, -, m, Pa). ``status == 0``: the fields are the same numbers,
to the bit, as :func:`cosim.physics.bearing.film_values_function` (``peak_pressure``
False: p_max is NaN) and :func:`cosim.physics.finite_bearing_table.finite_film_values`
give. Any other status: the state is outside the model (or not finite) and the
fields are not meaningful; ask those functions for the error they raise.

No formulae here: the kernels are the compiled closed form and table evaluation of
those modules. With numba, the kernel calls the compiled code's entry point for
the argument types the dispatcher would pick (plain floats for the state), which
saves the dispatcher's per-call type matching (about 0.3 µs of a 1 µs call).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

from cosim.physics._jit import HAVE_NUMBA, njit
from cosim.physics.bearing import JournalBearing, _film_core

__all__ = ["film_status_function", "finite_film_status_function"]


@njit
def _film_status_core(radius, length, clearance, mu, x, y, vx, vy, omega):
    """:func:`cosim.physics.bearing._film_core` without the peak pressure, its
    fields after the status in FilmState order (cyx = cxy)."""
    r = _film_core(radius, length, clearance, mu, x, y, vx, vy, omega, False)
    return (r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], r[8], r[9], r[10], r[11], r[12])


def _bound(kernel, *bound) -> Callable[..., tuple]:
    """``kernel`` with its leading arguments ``bound``, called with five floats after
    them; the compiled entry point of that signature when numba compiled ``kernel``."""
    fn = kernel
    if HAVE_NUMBA:
        try:
            state = kernel.typeof_pyval(0.0)
            fn = kernel.compile(tuple(kernel.typeof_pyval(a) for a in bound) + (state,) * 5)
        except AttributeError:  # pragma: no cover - numba's NUMBA_DISABLE_JIT: a plain function
            fn = kernel
    return partial(fn, *bound)


def film_status_function(bearing: JournalBearing) -> Callable[..., tuple]:
    """``kernel(x, y, vx, vy, omega)`` of the short bearing ``bearing`` (module
    docstring): (status, FilmState fields), p_max NaN; status 0 = valid."""
    return _bound(
        _film_status_core,
        bearing.diameter * 0.5, bearing.length, bearing.clearance, bearing.viscosity,
    )  # fmt: skip


def finite_film_status_function(bearing: JournalBearing, table) -> Callable[..., tuple]:
    """``kernel(x, y, vx, vy, omega)`` of the finite bearing ``bearing`` evaluated from
    ``table`` (a :class:`~cosim.physics.finite_bearing_table.FiniteBearingTable` of its
    L/D; InputError otherwise): (status, FilmState fields); status 0 = valid."""
    # (imported here: the short bearing's FMU does not need the table module)
    from cosim.physics.finite_bearing_table import _table_core, _table_for, film_scales

    tab = _table_for(bearing, table)
    k_f, p_scale = film_scales(bearing)
    return _bound(_table_core, tab.data, tab.s_max, tab.eps_max, bearing.clearance, k_f, p_scale)
