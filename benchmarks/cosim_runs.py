"""``make bench`` (second part): the paper run through the FMUs, per coupling.

Prints wall time, steps/s, coupling iterations per step, FMI calls per step
and where the time goes (bearing FMUs, structure FMU, master), next to the
monolithic solver in the same run. Figures from one run only are comparable.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from cosim import cosimulation, monolithic
from cosim.physics.structure import SystemParameters


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--periods", type=int, default=256, help="mesh periods for newton")
    parser.add_argument(
        "--fixed-point-periods", type=int, default=32, help="mesh periods for aitken / iqn-ils"
    )
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    cosimulation.simulate(None, Path(tempfile.mkdtemp()), periods=1)  # build + warm up

    def timed(fn):
        walls, summary = [], None
        for _ in range(args.repeats):
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                summary = fn(Path(tmp))
                walls.append(time.perf_counter() - t0)
        return statistics.median(walls), summary

    wall, s = timed(lambda d: monolithic.simulate(SystemParameters(), d, periods=args.periods))
    print(
        f"monolithic            {s['steps']:6d} steps  median {wall:7.2f} s  "
        f"{s['steps'] / wall:7.0f} steps/s  {s['coupling_iterations_mean']:.2f} Newton it/step"
    )
    reference = wall / s["steps"]
    for coupling, periods in (("newton", args.periods), ("explicit", args.periods),
                              ("iqn-ils", args.fixed_point_periods),
                              ("aitken", args.fixed_point_periods)):  # fmt: skip
        wall, s = timed(
            lambda d, c=coupling, n=periods: cosimulation.simulate(None, d, coupling=c, periods=n)
        )
        print(
            f"cosim {coupling:9s}  {s['steps']:6d} steps  median {wall:7.2f} s  "
            f"{s['steps'] / wall:7.0f} steps/s  {s['coupling_iterations_mean']:5.2f} it/step "
            f"(max {s['coupling_iterations_max']})  {s['fmi_calls_per_step']:5.1f} FMI calls/step  "
            f"bearings {s['time_bearings_s']:.2f} s, structure {s['time_structure_s']:.2f} s, "
            f"master {s['time_master_s']:.2f} s  [{wall / s['steps'] / reference:.1f}x monolithic]"
        )


if __name__ == "__main__":
    main()
