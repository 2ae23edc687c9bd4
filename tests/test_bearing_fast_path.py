"""The bearing slaves' fast path: the co-simulation master's one setReal of x, y, vx, vy
and one getReal of the ten forces and tangents (BearingSlave.set_real/get_real, the
film kernels of cosim.physics.film_kernels) answer, to the bit, what the general path
(cosim.fmi.ports.set_real/get_real and _evaluate) answers, with the same log messages,
and leave every other output, the static default of unset x, y, parameter and omega
changes and the FMU state as the general path does.

Each check drives two in-process instances of a slave with the same calls: one through
its methods (the fast path when the value references are the master's lists), one
through the general functions of cosim.fmi.ports."""

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.fmi import ports
from cosim.fmi.ports import BEARING_OUTPUT_NAMES

REPO = Path(__file__).resolve().parents[1]
MOTION = ["x", "y", "vx", "vy"]
FORCES = list(BEARING_OUTPUT_NAMES[:10])
SLAVES = {
    "ShortJournalBearing": "cosim_bearing_fmu.py",
    "FiniteJournalBearing": "cosim_finite_bearing_fmu.py",
    "LinearJournalBearing": "cosim_linear_bearing_fmu.py",
}
_classes: dict[str, type] = {}


def slave_class(name: str) -> type:
    """The slave class of fmus/<script>, imported with the tests' cosim (sys.path kept)."""
    if name not in _classes:
        before = list(sys.path)
        script = REPO / "fmus" / SLAVES[name]
        spec = importlib.util.spec_from_file_location(f"fast_path_{script.stem}", script)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        assert sys.path == before
        _classes[name] = getattr(module, name)
    return _classes[name]


class Pair:
    """Two instances of one slave: ``fast`` called through its methods, ``general``
    through cosim.fmi.ports' functions (the path every other access pattern takes)."""

    def __init__(self, name: str) -> None:
        cls = slave_class(name)
        self.fast, self.general = (
            cls(instance_name="b", resources=str(REPO / "fmus")) for _ in range(2)
        )
        refs = {v.name: v.value_reference for v in self.fast.vars.values()}
        self.refs = refs
        self.motion = [refs[n] for n in MOTION]
        self.forces = [refs[n] for n in FORCES]
        self.outputs = [refs[n] for n in BEARING_OUTPUT_NAMES]
        for slave in (self.fast, self.general):
            slave.enter_initialization_mode()
            slave.exit_initialization_mode()

    def set(self, names_or_refs, values) -> None:
        refs = [self.refs[n] if isinstance(n, str) else n for n in names_or_refs]
        self.fast.set_real(list(refs), values)
        ports.set_real(self.general, list(refs), values)

    def get(self, refs) -> list[float]:
        a = self.fast.get_real(list(refs))
        b = ports.get_real(self.general, list(refs))
        assert a.__class__ is list and b.__class__ is list
        assert same(a, b), (a, b)
        return a

    def evaluate(self, values) -> list[float]:
        """The master's evaluation; then the same log messages on both."""
        self.set(self.motion, values)
        forces = self.get(self.forces)
        assert messages(self.fast) == messages(self.general)
        return forces


def same(a, b) -> bool:
    """Bitwise equal values of the same types, NaN equal to NaN."""
    return [v.__class__ for v in a] == [v.__class__ for v in b] and np.array_equal(
        np.asarray(a, float).view(np.int64), np.asarray(b, float).view(np.int64)
    )


def messages(slave) -> list[tuple]:
    return [(m.status, m.msg) for m in slave.log_queue]


def random_motion(rng, clearance: float) -> list[float]:
    r, a = clearance * rng.uniform(0.0, 0.85), rng.uniform(-math.pi, math.pi)
    return [r * math.cos(a), r * math.sin(a), *(rng.normal(size=2) * 2e-3).tolist()]


@pytest.mark.parametrize("name", list(SLAVES))
def test_master_evaluation_equals_the_general_path_to_the_bit(name):
    """Random journal states read in the master's pattern, then the other outputs
    (eps, attitude_angle, h_min, p_max, the echoes) or the forces again; edge cases
    on the way: a NaN, an infinite and a huge input, a journal at the wall, numpy
    scalars and ints, a new omega and a new clearance."""
    rng = np.random.default_rng(5)
    pair = Pair(name)
    c = 150e-6
    specials = {
        4: [math.nan, 0.0, 0.0, 0.0],
        5: [1e-5, -5e-5, math.inf, 0.0],
        6: [1e308, 1e308, 0.0, 0.0],  # (their sum overflows)
        7: [0.0, -1.2 * c, 0.0, 0.0],  # beyond the clearance
        8: list(np.array([1e-5, -6e-5, 1e-4, 2e-4])),  # numpy float64 items
        9: [0, -7e-5, 0, 0],
    }
    for k in range(40):
        if k == 15:
            pair.set(["omega"], [-350.0])
        if k == 25:
            pair.set(["clearance"], [120e-6])
            c = 120e-6
        pair.evaluate(specials.get(k) or random_motion(rng, c))
        if k % 3 == 0:
            pair.get(pair.outputs)
        elif k % 3 == 1:
            pair.get(pair.forces)
            pair.get([pair.refs[n] for n in ("p_max", "eps", "Fx", "x_eval", "attitude_angle")])
    assert any("not finite" in m for _, m in messages(pair.fast))


@pytest.mark.parametrize("name", ["ShortJournalBearing", "FiniteJournalBearing"])
def test_unset_position_and_saved_state_act_the_same_on_the_fast_path(name):
    """x, y never set: the forces at the static equilibrium; a saved FMU state
    restored after other evaluations gives the same outputs again."""
    pair = Pair(name)
    at_rest = pair.get(pair.forces)  # x, y unset
    assert abs(at_rest[1] - 2047.0) < 1e-6 * 2047.0  # it carries the static load
    pair.set(["vx"], [1e-3])
    moved = pair.get(pair.forces)
    pair.get(pair.outputs)
    saved = [s._get_fmu_state() for s in (pair.fast, pair.general)]
    first = pair.evaluate([2e-5, -6e-5, 1e-4, 0.0])
    pair.evaluate([-3e-5, -5e-5, 0.0, 1e-4])
    for slave, state in zip((pair.fast, pair.general), saved, strict=True):
        slave._set_fmu_state(ports.state_from_bytes(ports.state_to_bytes(state)))
    assert same(pair.get(pair.forces), moved)
    assert same(pair.evaluate([2e-5, -6e-5, 1e-4, 0.0]), first)
    pair.get(pair.outputs)


def test_fast_path_takes_only_the_masters_lists():
    """Another order, a subset or a tuple of the same references take the general
    path and give the same numbers."""
    pair = Pair("ShortJournalBearing")
    pair.evaluate([1e-5, -5e-5, 1e-4, 2e-4])
    forces = pair.get(pair.forces)
    assert same(pair.get(pair.forces[::-1]), forces[::-1])
    assert same(pair.fast.get_real(tuple(pair.forces)), forces)
    pair.set(pair.motion[::-1], [2e-4, 1e-4, -5e-5, 1e-5])
    assert same(pair.get(pair.forces), forces)
    pair.set(pair.motion[:2], [1e-5, -5.5e-5])
    assert not same(pair.get(pair.forces), forces)
