"""ShortJournalBearing: the nonlinear short journal bearing as an FMI 2.0 co-simulation FMU.

Stateless, direct feedthrough: the outputs are the film force, its exact
tangents and diagnostics of :func:`cosim.physics.bearing.film_force` at the
current inputs, evaluated once per input set (one getReal of many outputs
reads one cached list). The peak pressure, a 1-D search, is computed only
when p_max is read.
Inputs x, y that the importer never sets follow the static equilibrium of
``static_load`` (along −y) at the current omega, so a bare ``fmpy simulate``
shows the bearing at rest in its equilibrium. Ports, input handling, NaN
answers and FMU state: :class:`cosim.fmi.bearing_slave.FilmBearingSlave`.

The FMU bundles the ``cosim`` package in its resources and imports that copy.
"""

import math
import sys
from pathlib import Path

# The slave's folder (the FMU's resources) holds the bootstrap and the bundled cosim.
sys.path.insert(0, str(Path(__file__).resolve().parent))
from cosim_fmu_bootstrap import release, use_bundled  # noqa: E402

sys.path.pop(0)
_ADDED = use_bundled(__file__)

from cosim.fmi.bearing_slave import FilmBearingSlave  # noqa: E402
from cosim.physics.bearing import (  # noqa: E402
    film_force,
    film_values_function,
    static_equilibrium,
)
from cosim.physics.film_kernels import film_status_function  # noqa: E402

release(__file__, _ADDED)


class ShortJournalBearing(FilmBearingSlave):
    """Short-bearing (Ocvirk, Gümbel conditions) film force and tangents, SI units."""

    description = (
        "Nonlinear short hydrodynamic journal bearing (Ocvirk, Guembel conditions): film "
        "force on the journal, exact stiffness/damping tangents and diagnostics at the "
        "input journal state. Stateless, direct feedthrough. Frame: x horizontal, y up, "
        "omega > 0 from +x towards +y."
    )

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self._p_max = (None, math.nan)  # (the outputs it belongs to, peak pressure)
        self._film_of = (None, None)  # (the bearing, its film_values_function)

    def _film(self, x, y, vx, vy, omega):
        bearing = self._journal_bearing()
        if self._film_of[0] is not bearing:  # (a new bearing after a parameter change)
            self._film_of = (bearing, film_values_function(bearing))
        return self._film_of[1](x, y, vx, vy, omega)

    def _film_kernel(self):
        return film_status_function(self._journal_bearing())

    def _static_equilibrium(self, load, omega):
        return static_equilibrium(self._journal_bearing(), load, omega)

    def _own_getter(self, name):
        return self._peak_pressure if name == "p_max" else None

    def _peak_pressure(self) -> float:
        """p_max, a 1-D search, computed only when read (once per set of outputs)."""
        out = self._outputs()
        if self._p_max[0] is not out:
            if math.isnan(out[0]):  # outside the film model
                p_max = math.nan
            else:
                film = film_force(self._journal_bearing(), *self._state())
                p_max = float(film.p_max)
            self._p_max = (out, p_max)
        return self._p_max[1]
