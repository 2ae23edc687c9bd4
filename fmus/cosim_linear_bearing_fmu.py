"""LinearJournalBearing: the 8-coefficient linear journal bearing as an FMI 2.0 CS FMU.

Same ports as ShortJournalBearing. At exitInitializationMode it solves the
static equilibrium of the short bearing under the load (static_load_x,
static_load_y) at the input omega (:func:`cosim.physics.bearing.static_equilibrium`)
and freezes it: F = F0 − K (q − q0) − C q̇ with F0 = −load and the constant
K, C of that equilibrium (evaluated by
:class:`cosim.physics.dynamics.BearingLinearisation`). Later changes of omega
are ignored. Diagnostics: eps and h_min follow the input position, attitude
angle the linear force; p_max is the static film's (the linear model has no
pressure field). Inputs x, y never set start at the static position. Ports,
input handling and FMU state: :class:`cosim.fmi.bearing_slave.BearingSlave`.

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

import numpy as np  # noqa: E402
from pythonfmu.enums import Fmi2Status  # noqa: E402

from cosim.errors import CosimError  # noqa: E402
from cosim.fmi.bearing_slave import BearingSlave  # noqa: E402
from cosim.fmi.ports import bearing_output_values, non_finite_inputs  # noqa: E402
from cosim.physics.bearing import JournalBearing, static_equilibrium  # noqa: E402
from cosim.physics.dynamics import BearingLinearisation  # noqa: E402
from cosim.physics.structure import evaluate_affine  # noqa: E402

release(__file__, _ADDED)

# step-mode dependencies of the outputs that are not echoes
_DEPENDS = {
    "Fx": (("x", "y", "vx", "vy"), "fixed"),
    "Fy": (("x", "y", "vx", "vy"), "fixed"),
    "eps": (("x", "y"), "dependent"),
    "h_min": (("x", "y"), "dependent"),
    "attitude_angle": (("x", "y", "vx", "vy"), "dependent"),
}
_CONSTANT = " (constant, at the static equilibrium)"


class LinearJournalBearing(BearingSlave):
    """Linear 8-coefficient bearing about the short bearing's static equilibrium, SI units."""

    description = (
        "Linear journal bearing: F = F0 - K (q - q0) - C dq/dt with the 8 constant "
        "coefficients of the short bearing at its static equilibrium under "
        "(static_load_x, static_load_y) and the initial omega. Stateless, direct "
        "feedthrough; same ports as ShortJournalBearing."
    )
    PARAMETERS = tuple(
        (f"static_load_{axis}", float, "N", f"static load on the journal, {axis} (F0 = -load)",
         start)
        for axis, start in (("x", 0.0), ("y", -2047.0))
    )  # fmt: skip
    NOTES = {
        "omega": "; read at initialisation only (sets the static equilibrium)",
        **{n: _CONSTANT for n in ("Kxx", "Kxy", "Kyx", "Kyy", "Cxx", "Cxy", "Cyx", "Cyy")},
        "p_max": _CONSTANT,
    }

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self._lin = None  # (bearing, StaticSolution, BearingLinearisation)
        self._frozen = False
        # (the _lin they belong to, its kernel_form arrays, K and C as a tuple)
        self._affine = (None, None, ())

    def _dependency(self, name):
        return _DEPENDS.get(name, ((), ""))

    def _parameters_changed(self) -> None:
        if not self._frozen:
            self._lin = self._out = None

    def _omega_changed(self) -> None:
        if not self._frozen:
            self._lin = None

    # -- physics calls -----------------------------------------------------

    def _linearisation(self):
        if self._lin is None:
            p = self._par
            bearing = JournalBearing(p["diameter"], p["length"], p["clearance"], p["viscosity"])
            load = (p["static_load_x"], p["static_load_y"])
            st = static_equilibrium(bearing, load, self._in["omega"])
            model = BearingLinearisation(
                force=-np.array([load], dtype=float),
                stiffness=np.asarray(st.K, dtype=float)[None],
                damping=np.asarray(st.C, dtype=float)[None],
                position=np.array([[st.x0, st.y0]]),
                velocity=np.zeros((1, 2)),
            )
            self._lin = (bearing, st, model)
        return self._lin

    def _static_solution(self):
        return self._linearisation()[1]

    def _prepare(self) -> None:
        self._linearisation()

    def _evaluate(self) -> list[float]:
        try:
            lin = self._linearisation()
            x, y = self._input("x"), self._input("y")
        except CosimError as err:
            self.log(f"{self.instance_name}: {err}", Fmi2Status.error)
            raise
        bearing, st, model = lin
        vx, vy = self._in["vx"], self._in["vy"]
        finite = math.isfinite
        if not (finite(x) and finite(y) and finite(vx) and finite(vy)):  # (then the message)
            bad = non_finite_inputs(self.instance_name, x=x, y=y, vx=vx, vy=vy)
            if bad:
                return self._nan_outputs(bad, bearing, x, y, vx, vy)
        if self._affine[0] is not lin:  # what model.evaluate converts on every call
            k, c = model.stiffness[0], model.damping[0]
            tangents = (*k.ravel().tolist(), *c.ravel().tolist())
            self._affine = (lin, model.kernel_form()[1], tangents)
        _, arrays, tangents = self._affine
        f = evaluate_affine(arrays, np.array([[x, y]]), np.array([[vx, vy]]))[0][0]
        eps = math.hypot(x, y) / bearing.clearance
        film = (
            float(f[0]), float(f[1]), *tangents,
            eps, bearing.clearance * (1.0 - eps), float(st.film.p_max),
        )  # fmt: skip
        self._out = bearing_output_values(film, x, y, vx, vy)
        return self._out

    def exit_initialization_mode(self) -> None:
        super().exit_initialization_mode()
        self._frozen = True  # parameters and omega no longer change the linearisation

    # -- FMU state ----------------------------------------------------------

    def _get_fmu_state(self) -> dict:
        return {**super()._get_fmu_state(), "lin": self._lin, "frozen": self._frozen}

    def _set_fmu_state(self, state: dict) -> None:
        self._par, self._in = dict(state["par"]), dict(state["in"])
        self._lin, self._frozen = state["lin"], state["frozen"]
        self._out = None
