"""FiniteJournalBearing: the finite-length journal bearing as an FMI 2.0 co-simulation FMU.

The isothermal Reynolds equation over the bearing's finite length with
Swift–Stieber cavitation (:mod:`cosim.physics.finite_bearing`), evaluated
from its dimensionless table per L/D with the exact tangents of the
interpolant (:func:`cosim.physics.finite_bearing_table.finite_film_force`):
the same ports as ShortJournalBearing, stateless, direct feedthrough, one
evaluation per input set (a getReal of many outputs reads one cached list).
Inputs x, y that the importer never sets follow the static equilibrium of
``static_load`` (along −y) at the current omega, so a bare ``fmpy simulate``
shows the bearing at rest in its equilibrium. A journal at ε ≥ ``eps_max``
(beyond the table) or at the wall answers NaN forces with an error message.
Ports, input handling, NaN answers and FMU state:
:class:`cosim.fmi.bearing_slave.FilmBearingSlave`.

Tables. The build ships the default tables (grid 96 × 12, 33 ε × 64
directions, eps_max 0.99, film_start free) for L/D = 0.2 (the paper's
bearings) and 0.5 (``l_over_d_variant``) in ``resources/finite_bearing``.
Other L/D or options are looked up in ``$COSIM_CACHE/finite_bearing`` and,
failing that, built at initialisation (seconds), with a warning: building
imports scipy.interpolate, whose ``_uarray`` module is freed twice when the
embedded interpreter is finalised, and a C host (the FMU Compliance Checker,
Simulink, Dymola) may then crash at its exit. A Python host (fmpy,
OMSimulator's Python API, libcosimpy) is not affected.

Grooves. ``grooves`` = 1..4 axial oil-feed grooves (parameters groove1_* ..
groove4_*: angle and width in rad, supply pressure in Pa, axial length over L;
:class:`cosim.physics.finite_bearing.Groove`). A grooved bearing has no table
(the grooves break the rotational symmetry the table relies on): every
evaluation is a direct Reynolds solve on the grid grid_theta x grid_z with its
exact tangents (5-20 ms instead of a few µs), and the static equilibrium of
``static_load`` is a Newton search on it. No scipy.interpolate is needed then.

The FMU bundles the ``cosim`` package in its resources and imports that copy.
"""

import sys
from pathlib import Path

# The slave's folder (the FMU's resources) holds the bootstrap and the bundled cosim.
sys.path.insert(0, str(Path(__file__).resolve().parent))
from cosim_fmu_bootstrap import release, use_bundled  # noqa: E402

sys.path.pop(0)
_ADDED = use_bundled(__file__)

from pythonfmu.enums import Fmi2Status  # noqa: E402

from cosim.errors import InputError  # noqa: E402
from cosim.fmi.bearing_slave import STATIC_LOAD, FilmBearingSlave  # noqa: E402
from cosim.fmi.ports import (  # noqa: E402
    FILM_START_CODES,
    FINITE_TABLE_OPTIONS,
    GROOVE_PARAMETERS,
    MAX_GROOVES,
    TABLE_FOLDER,
)
from cosim.physics.film_kernels import finite_film_status_function  # noqa: E402
from cosim.physics.finite_bearing import (  # noqa: E402
    Groove,
    ReynoldsGrid,
    check_grooves,
    finite_film_force_direct,
    finite_static_equilibrium,
)
from cosim.physics.finite_bearing_table import (  # noqa: E402
    add_table_folder,
    find_table,
    finite_bearing_table,
    finite_film_values,
)

release(__file__, _ADDED)


class FiniteJournalBearing(FilmBearingSlave):
    """Finite-length (Reynolds, Swift–Stieber) film force and tangents, SI units."""

    description = (
        "Nonlinear finite-length hydrodynamic journal bearing: isothermal Reynolds equation "
        "with Swift-Stieber cavitation, from a dimensionless table per L/D (tables for L/D "
        "0.2 and 0.5 shipped; others built at initialisation). Film force on the journal, "
        "exact tangents of the table, diagnostics at the input journal state. Stateless, "
        "direct feedthrough; same ports as ShortJournalBearing. Optional axial oil-feed "
        "grooves (parameters grooves, groove1_* ..): then solved directly (ms per "
        "evaluation). Frame: x horizontal, y up, omega > 0 from +x towards +y."
    )
    PARAMETERS = (STATIC_LOAD, *FINITE_TABLE_OPTIONS, *GROOVE_PARAMETERS)

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        if self.resources:  # the tables this FMU ships (per instance: its own extraction)
            add_table_folder(Path(self.resources) / TABLE_FOLDER)
        self._tab = None
        self._groove_list = None

    def _film(self, x, y, vx, vy, omega):
        grooves = self._grooves()
        if grooves:
            return tuple(
                finite_film_force_direct(
                    self._journal_bearing(), x, y, vx, vy, omega, grid=self._grid(),
                    film_start=self._film_start(), grooves=grooves,
                )
            )  # fmt: skip
        return finite_film_values(self._journal_bearing(), x, y, vx, vy, omega, self._table())

    def _film_kernel(self):
        if self._grooves():  # a direct solve per evaluation: the kernel would gain nothing
            return False
        return finite_film_status_function(self._journal_bearing(), self._table())

    def _static_equilibrium(self, load, omega):
        grooves = self._grooves()
        if grooves:
            return finite_static_equilibrium(
                self._journal_bearing(), load, omega, model="direct", grid=self._grid(),
                film_start=self._film_start(), grooves=grooves,
            )  # fmt: skip
        return finite_static_equilibrium(self._journal_bearing(), load, omega, table=self._table())

    def _prepare(self) -> None:
        # check the grooves, or find (or build, logged) the table, here rather than at
        # the first evaluation
        if not self._grooves():
            self._table()

    def _parameters_changed(self) -> None:
        super()._parameters_changed()
        self._tab = None
        self._groove_list = None

    def _film_start(self) -> str:
        code = self._par["film_start"]
        if code not in range(len(FILM_START_CODES)):
            raise InputError(
                f"parameter film_start = {code!r} is unknown: 0 = free (the film starts "
                "where it will), 1 = max_film (at the maximum film)"
            )
        return FILM_START_CODES[code]

    def _grid(self) -> ReynoldsGrid:
        return ReynoldsGrid(self._par["grid_theta"], self._par["grid_z"])

    def _grooves(self) -> tuple[Groove, ...]:
        """The grooves of parameters grooves, groove1_* .. (checked; InputError)."""
        if self._groove_list is None:
            p = self._par
            count = p["grooves"]
            if count not in range(MAX_GROOVES + 1):
                raise InputError(
                    f"parameter grooves = {count!r} is out of range: 0 (a plain bearing) to "
                    f"{MAX_GROOVES} (groove1_* .. groove{MAX_GROOVES}_*)"
                )
            out = []
            for k in range(1, count + 1):
                length = p[f"groove{k}_length"]
                try:
                    out.append(
                        Groove(p[f"groove{k}_angle"], p[f"groove{k}_width"],
                               p[f"groove{k}_pressure"], length if length != 0.0 else None)
                    )  # fmt: skip
                except InputError as err:
                    raise InputError(
                        f"parameters groove{k}_angle, groove{k}_width, groove{k}_pressure, "
                        f"groove{k}_length: {err}"
                    ) from None
            self._groove_list = check_grooves(out)
        return self._groove_list

    def _table(self):
        """The table of the bearing's L/D and options: shipped, cached, or built (logged)."""
        if self._tab is None:
            p = self._par
            film_start = self._film_start()
            bearing = self._journal_bearing()
            l_over_d = bearing.length / bearing.diameter
            options = dict(
                grid=ReynoldsGrid(p["grid_theta"], p["grid_z"]),
                eps_max=p["eps_max"],
                film_start=film_start,
            )
            table = find_table(l_over_d, **options)
            if table is None:
                self.log(
                    f"{self.instance_name}: no prebuilt finite-bearing table for L/D = "
                    f"{l_over_d:.6g}, eps_max = {p['eps_max']:g}, film_start = "
                    f"{options['film_start']}, grid {p['grid_theta']} x {p['grid_z']} (the FMU "
                    "ships L/D 0.2 and 0.5 with eps_max 0.99, film_start free, grid 96 x 12): "
                    "building it now (seconds; cached in $COSIM_CACHE/finite_bearing). "
                    "Building imports scipy.interpolate, whose _uarray module a C host "
                    "(FMU Compliance Checker, Simulink, Dymola) may not survive at its exit",
                    Fmi2Status.warning,
                )
                table = finite_bearing_table(l_over_d, **options)
            self._tab = table
        return self._tab
