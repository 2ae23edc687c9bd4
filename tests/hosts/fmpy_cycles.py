"""A Python FMI host (fmpy): ``python fmpy_cycles.py FMU STEP CYCLES STEPS``.

The same cycles as fmi2_cycles.c in one process: instantiate, initialise,
STEPS doSteps, read every real output, get / set / free an FMU state around one
more step, read them again (finite, and equal to the values before that step:
the state was restored), terminate, free. Exit 0 when all went well; a heap
corrupted by the FMU's library shows at exit (glibc aborts, status 134).
"""

import math
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def main(path: str, step: float, cycles: int, steps: int) -> int:
    md = read_model_description(path)
    outputs = [
        v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"
    ]
    folder = extract(path)
    for cycle in range(cycles):
        fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=folder,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=f"cycle{cycle}",
        )
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        t = 0.0
        for _ in range(steps):
            fmu.doStep(t, step)
            t += step
        before = fmu.getReal(outputs)
        state = fmu.getFMUstate()
        fmu.doStep(t, step)
        fmu.setFMUstate(state)
        fmu.freeFMUstate(state)
        values = fmu.getReal(outputs)
        if not all(math.isfinite(v) for v in values):
            print(f"cycle {cycle}: non-finite outputs", file=sys.stderr)
            return 1
        if values != before:
            print(f"cycle {cycle}: outputs after fmi2SetFMUstate differ from before the step "
                  "it undid", file=sys.stderr)  # fmt: skip
            return 1
        fmu.terminate()
        fmu.freeInstance()
    print(f"{cycles} cycles of {steps} steps: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])))
