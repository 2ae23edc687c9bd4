"""Cost of the double-reduction example through its FMUs against its monolithic run
(issue 19 item 7: through its FMUs <= 3x its own monolithic run).

    python benchmarks/system_fmu_cost.py [--periods 64] [--repeat 3] [--system FILE]

Runs, in one process after a warm-up run of each (numba compiled, tables loaded,
FMUs extracted), the example's co-simulation through its SSP (Newton coupling,
``cosim run FILE.toml --engine cosim``) and its monolithic run, and prints the
median wall time of the steps (each summary's ``wall_time_s``: the model build and
FMU instantiation excluded) and their ratio. For the whole process, start-up
included: ``farm-bench --vs`` on the two ``cosim run`` commands (docs/guide/system-fmus.md).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

from cosim.monolithic import simulate_system
from cosim.system_cosim import simulate_system_ssp, system_ssp_path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples/double_reduction/double_reduction.toml"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--periods", type=int, default=64)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--system", type=Path, default=EXAMPLE, help="another system file")
    args = parser.parse_args()
    ssp = system_ssp_path(args.system)
    times: dict[str, list[float]] = {"fmus (newton)": [], "monolithic": []}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat + 1):
            co = simulate_system_ssp(ssp, Path(tmp) / "co", periods=args.periods)
            mono = simulate_system(args.system, Path(tmp) / "mono", periods=args.periods)
            if k:
                times["fmus (newton)"].append(co["wall_time_s"])
                times["monolithic"].append(mono["wall_time_s"])
    steps = co["steps"]
    medians = {name: statistics.median(t) for name, t in times.items()}
    for name, t in medians.items():
        print(f"{name:16s} {t:7.3f} s for {steps} steps, {t / steps * 1e6:8.1f} us/step")
    print(
        f"ratio fmus / monolithic: {medians['fmus (newton)'] / medians['monolithic']:.2f}"
        f" (coupling iterations/step {co['coupling_iterations_mean']:.2f})"
    )


if __name__ == "__main__":
    main()
