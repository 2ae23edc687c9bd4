"""The structure slaves' Python per FMI call, the master's calls, in one process.

    python benchmarks/structure_fmu_calls.py [--slave paper|system] [--root CHECKOUT]

Calls the Python slave of GearShaftStructure (``paper``) or of the double-reduction
example's SystemStructure (``system``) directly, as pythonfmu's wrapper would, after
ten steps: fmi2SetReal of every bearing input in the master's order, fmi2GetReal of
the journal motion, mesh forces and TEs on new step outputs, fmi2GetFMUstate (and
its release), fmi2SetFMUstate, and fmi2DoStep of one Newmark step with the physics
step replaced by a no-op (so: the slave's own overhead; the Newmark step itself is
``StructureStepper.step``, shared with the monolithic engine). Prints µs per call,
the minimum of 9 batches. ``--root``: time the slave scripts and ``cosim`` of
another checkout (alternate runs of two checkouts: this machine's noise is ±20 %).
The FMI boundary (ctypes, pythonfmu's C++ wrapper) adds a few µs per call on top.
"""

from __future__ import annotations

import argparse
import copy
import shutil
import sys
import tempfile
import timeit
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _slave(root: Path, kind: str, folder: Path):
    """(slave, its bearing inputs in the master's order, the master's output read)."""
    sys.path[:0] = [str(root / "src"), str(root / "fmus")]
    if kind == "paper":
        import cosim_structure_fmu as module

        slave = module.GearShaftStructure(instance_name="s", resources=str(folder))
        names = [f"b{b}_{f}" for b in range(1, 5) for f in ("x", "y", "vx", "vy")]
        names += ["mesh_force", "transmission_error"]
    else:
        import cosim_system_structure_fmu as module

        from cosim.fmi.system_file import mesh_output_names, read_system

        example = root / "examples" / "double_reduction" / "double_reduction.toml"
        shutil.copy(example, folder / "system.toml")
        slave = module.SystemStructure(instance_name="s", resources=str(folder))
        system = read_system(example.read_text())
        names = [f"{b.name}_{f}" for b in system.bearings for f in ("x", "y", "vx", "vy")]
        names += [n for force, te, _ in mesh_output_names(system) for n in (force, te)]
    refs = {v.name: v.value_reference for v in slave.vars.values()}
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    inputs = sorted(slave.ports.array_indices, key=slave.ports.array_indices.get)
    return slave, inputs, [refs[n] for n in names]


def measure(root: Path, kind: str) -> dict[str, float]:
    """µs per call of each of the master's calls (see the module docstring)."""
    with tempfile.TemporaryDirectory() as tmp:
        slave, inputs, outputs = _slave(root, kind, Path(tmp))
    values = slave.get_real(inputs)
    stepper = slave._started()
    dt = stepper.dt
    for k in range(10):
        slave.set_real(inputs, values)
        slave.do_step(k * dt, dt)
    t0, saved = stepper.state.time, slave._get_fmu_state()
    first, second = stepper.outputs, copy.copy(stepper.outputs)

    def us(fn, calls: int = 1, number: int = 5000) -> float:
        return min(timeit.repeat(fn, number=number, repeat=9)) / number / calls * 1e6

    def fresh_reads():  # (new outputs at each read, as after each doStep)
        stepper.outputs = first
        slave.get_real(outputs)
        stepper.outputs = second
        slave.get_real(outputs)

    out = {
        "fmi2SetReal (inputs)": us(lambda: slave.set_real(inputs, values)),
        "fmi2GetReal (outputs)": us(fresh_reads, calls=2),
        "fmi2GetFMUstate + free": us(slave._get_fmu_state),
        "fmi2SetFMUstate": us(lambda: slave._set_fmu_state(saved)),
    }
    slave._set_fmu_state(saved)
    stepper.step = lambda bearings, dt=None, speed=None, torque=None: stepper.outputs
    both = us(lambda: (slave.set_real(inputs, values), slave.do_step(t0, dt)))
    out["fmi2DoStep without the Newmark step"] = both - out["fmi2SetReal (inputs)"]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--slave", choices=("paper", "system"), default="paper")
    parser.add_argument("--root", type=Path, default=REPO, help="checkout to time")
    args = parser.parse_args()
    for name, value in measure(args.root.resolve(), args.slave).items():
        print(f"{name:40s} {value:6.2f} us")


if __name__ == "__main__":
    main()
