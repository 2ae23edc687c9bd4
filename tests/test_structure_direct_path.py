"""The structure slaves' direct path for the master's calls (setReal of every bearing
input in order, doStep of one Newmark step without drive inputs, getReal of the
journal block) gives the general path's numbers to the bit: the general path runs
here with the inputs set and read in another order and the drive inputs set to the
operating point (sub-step targets, the same physics), and as one communication step
of two Newmark steps. The slaves run in this process with the tests' cosim."""

from __future__ import annotations

import importlib.util
import math
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples" / "double_reduction" / "double_reduction.toml"
SCRIPTS = {"paper": "cosim_structure_fmu.py", "system": "cosim_system_structure_fmu.py"}


def _slave(kind: str, folder: Path):
    """(slave, its bearing inputs in the master's order, the master's output read)."""
    before = list(sys.path)
    spec = importlib.util.spec_from_file_location(
        f"{kind}_direct_path", REPO / "fmus" / SCRIPTS[kind]
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert sys.path == before
    if kind == "paper":
        slave = module.GearShaftStructure(instance_name="t", resources=str(folder))
    else:
        shutil.copy(EXAMPLE, folder / "system.toml")
        slave = module.SystemStructure(instance_name="t", resources=str(folder))
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    ins = sorted(slave.ports.array_indices, key=slave.ports.array_indices.get)
    return slave, ins, slave._journals


def _refs(slave, *names: str) -> list[int]:
    by_name = {v.name: v.value_reference for v in slave.vars.values()}
    return [by_name[n] for n in names]


def _reals(slave) -> list[int]:
    return sorted(slave.ports.real_getters)


@pytest.mark.parametrize("kind", ["paper", "system"])
def test_the_masters_direct_calls_step_as_the_general_path_to_the_bit(kind, tmp_path):
    """Coupling iterations (save, set, step, read, restore, set again …): the direct
    path and the general one agree on every Real to the bit; a restored state stepped
    again with the first iteration's inputs repeats its outputs; a serialised state
    restores as the state itself."""
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    fast, ins, journals = _slave(kind, tmp_path / "a")
    general, _, _ = _slave(kind, tmp_path / "b")
    drive = _refs(general, "speed_in", "torque_in")
    general.set_real(drive, general.get_real(_refs(general, "speed", "torque")))
    dt = fast._started().dt
    v0 = np.array(fast.get_real(ins))
    rng = np.random.default_rng(7)
    t = 0.0
    for k in range(6):
        saved = fast._get_fmu_state(), general._get_fmu_state()
        if k == 3:
            saved = tuple(s._fmu_state_from_bytes(s._fmu_state_to_bytes(x))
                          for s, x in zip((fast, general), saved, strict=True))  # fmt: skip
        inputs = [(v0 * (1 + 1e-3 * rng.standard_normal(v0.size))).tolist() for _ in range(2)]
        first = None
        for it, values in enumerate([*inputs, inputs[0]]):
            if it:
                fast._set_fmu_state(saved[0])
                general._set_fmu_state(saved[1])
            fast.set_real(ins, values)
            general.set_real(ins[::-1], values[::-1])
            assert fast.do_step(t, dt) and general.do_step(t, dt)
            out = fast.get_real(journals)
            assert out == general.get_real(journals[::-1])[::-1]
            assert fast.get_real(_reals(fast)) == general.get_real(_reals(general))
            if it == 0:
                first = out
        assert out == first  # (the first iteration's inputs again)
        t += dt
    assert fast.get_real(ins) == general.get_real(ins) == values


@pytest.mark.parametrize("kind", ["paper", "system"])
def test_one_communication_step_of_two_newmark_steps_is_two_single_steps(kind, tmp_path):
    """doStep(2 dt) takes the general path's two sub-steps on the same inputs: the same
    state to the bit as two direct doStep(dt)."""
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    single, ins, journals = _slave(kind, tmp_path / "a")
    double, _, _ = _slave(kind, tmp_path / "b")
    dt = single._started().dt
    values = (np.array(single.get_real(ins)) * 1.001).tolist()
    single.set_real(ins, values)
    double.set_real(ins, values)
    assert single.do_step(0.0, dt) and single.do_step(dt, dt)
    assert double.do_step(0.0, 2 * dt)
    assert single.get_real(journals) == double.get_real(journals)
    assert single.get_real(_reals(single)) == double.get_real(_reals(double))


def test_value_packer_gives_numpys_conversion_and_leaves_anything_else_to_numpy():
    """The packed array equals numpy's conversion bit for bit (signed zero, NaN, inf,
    subnormals, ints, numpy scalars); a value the packing refuses goes through numpy's
    conversion; another count is refused, never broadcast."""
    from cosim.fmi.system import ValuePacker

    pack = ValuePacker(6)
    values = [-0.0, math.nan, -math.inf, 5e-324, 3, np.float32(0.1)]
    assert pack(values).tobytes() == np.array(values, dtype=float).tobytes()
    assert list(pack([1.0] * 5 + ["2.5"])) == [1.0] * 5 + [2.5]  # (numpy's conversion)
    for other in ([1.0] * 5, [1.0] * 7, [1.0], 3.0):
        with pytest.raises(ValueError, match="for 6 inputs"):
            pack(other)
