"""``make bench`` (composite part): the composite FMU GearTransmission against ``cosim run``.

Whole processes, interleaved (one of each per round, so a busy machine slows
them alike), medians of the CPU time (user + system of the finished child):

- cost: ``fmpy simulate`` of the composite of the paper's archive at a
  communication step of 4Δt against ``cosim run --coupling newton`` on the
  same archive, the same mesh periods;
- start-up in a fresh extraction folder (fmpy extracts anew at every launch)
  after the first launch: ``fmpy simulate`` of one Newmark step, the composite
  against the structure FMU alone;
- the same cost pair for the composite of the double-reduction system file
  (``--system-periods`` of its fastest mesh) against ``cosim run`` on its SSP.

docs/guide/composite-fmu.md quotes farm-bench's figures of the same pairs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from cosim.composite import open_system, system_time_step
from cosim.fmi.build import ensure_built
from cosim.fmi.composite_build import build_composite
from cosim.io.ssp_pack import paper_system_path
from cosim.physics.structure import SystemParameters
from cosim.system_cosim import system_ssp_path

BIN = Path(sys.executable).parent
REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples" / "double_reduction" / "double_reduction.toml"


def cpu_seconds(command: list[str]) -> float:
    """User + system CPU seconds of one run of ``command`` (checked)."""
    before = os.times()
    subprocess.run(command, check=True, capture_output=True)
    after = os.times()
    return (after.children_user - before.children_user) + (
        after.children_system - before.children_system
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--periods", type=int, default=32, help="mesh periods (default 32)")
    parser.add_argument("--rounds", type=int, default=5, help="rounds (default 5)")
    parser.add_argument("--system-periods", type=int, default=8,
                        help="mesh periods of the double-reduction system (default 8)")  # fmt: skip
    args = parser.parse_args()
    h = SystemParameters().time_step
    steps = args.periods * SystemParameters().steps_per_mesh_period
    ssp = paper_system_path()
    structure = ensure_built()["GearShaftStructure"]
    file_ssp = system_ssp_path(EXAMPLE)
    with tempfile.TemporaryDirectory() as tmp:
        composite = build_composite(ssp, Path(tmp) / "composite").path
        file_composite = build_composite(file_ssp, Path(tmp) / "file_composite").path
        file_h = system_time_step(open_system(file_ssp))
        file_steps = args.system_periods * 32  # (the example's steps_per_mesh_period)

        def fmpy(fmu: Path, stop: float, interval: float) -> list[str]:
            return [str(BIN / "fmpy"), "simulate", str(fmu), "--stop-time", repr(stop),
                    "--output-interval", repr(interval), "--output-file",
                    str(Path(tmp) / "out.csv")]  # fmt: skip

        runs = {
            "composite": fmpy(composite, steps * h, 4 * h),
            "cosim run": [str(BIN / "cosim"), "run", str(ssp), "--coupling", "newton",
                          "--periods", str(args.periods), "--out", str(Path(tmp) / "run")],
            "composite start": fmpy(composite, h, h),
            "structure start": fmpy(structure, h, h),
            "file composite": fmpy(file_composite, file_steps * file_h, 4 * file_h),
            "file cosim run": [str(BIN / "cosim"), "run", str(file_ssp), "--coupling", "newton",
                               "--periods", str(args.system_periods), "--out",
                               str(Path(tmp) / "file_run")],
        }  # fmt: skip
        for command in runs.values():  # the first launch (numba's cache) is not counted
            cpu_seconds(command)
        times = {name: [] for name in runs}
        for _ in range(args.rounds):
            for name, command in runs.items():
                times[name].append(cpu_seconds(command))
    med = {name: statistics.median(t) for name, t in times.items()}
    print(
        f"composite FMU, {args.periods} mesh periods (fmpy simulate, H = 4 dt) vs cosim run "
        f"--coupling newton: CPU {med['composite']:.2f} s vs {med['cosim run']:.2f} s, ratio "
        f"{med['composite'] / med['cosim run']:.2f} (medians of {args.rounds})"
    )
    print(
        f"start-up to one step, fresh extraction folder: composite {med['composite start']:.2f} s "
        f"CPU vs GearShaftStructure alone {med['structure start']:.2f} s, ratio "
        f"{med['composite start'] / med['structure start']:.2f}"
    )
    print(
        f"composite FMU of the double-reduction system file, {args.system_periods} mesh "
        f"periods (H = 4 dt) vs cosim run --coupling newton on its SSP: CPU "
        f"{med['file composite']:.2f} s vs {med['file cosim run']:.2f} s, ratio "
        f"{med['file composite'] / med['file cosim run']:.2f}"
    )


if __name__ == "__main__":
    main()
