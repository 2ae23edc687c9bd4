"""The whole paper sweep with finite bearings against the short-bearing one (issue 15).

The non-linear points of ``cosim paper``'s Figs. 4–12 set (111 speeds × the three
torques at m·e = 0.5 mm and the three unbalances at 200 N·m, 256 mesh periods,
monolithic engine: 555 runs) run twice on a fresh local Dask cluster each, one
sweep after the other: with the short bearing (sweep bearing ``nonlinear``) and
with the finite-length bearing (``finite``). Prints both wall times, their
ratio (the issue's goal: at most 3), the median run time of each and the 1-min
load average sampled during each sweep, and writes them to
``OUT/finite_sweep_timing.json``.

Both sweeps write into ``OUT/sweep.csv`` with the paper's traces and kept
reference runs, so ``cosim paper --finite --out OUT`` afterwards reuses them
and runs only the rest. OUT must not hold these points already (their runs
would be skipped, not timed). Not part of ``make bench`` (about 7 min on 2
cores); ``benchmarks/run.py`` times a sample of these points instead.

    python benchmarks/finite_sweep.py --out out/paper-finite [--workers 2] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import threading
import time
from pathlib import Path

from cosim.analysis.paper import PaperPlan
from cosim.sweep import SweepFile, load_sweep, run_sweep


class LoadSampler:
    """The 1-min load average every ``every`` seconds while running (a thread)."""

    def __init__(self, every: float = 5.0) -> None:
        self.every, self.values = every, [os.getloadavg()[0]]
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(self.every):
            self.values.append(os.getloadavg()[0])

    def __enter__(self) -> LoadSampler:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        self.values.append(os.getloadavg()[0])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="sweep folder (new)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="cosim paper --quick's points")
    args = parser.parse_args()
    plan = PaperPlan.quick(film_l_over_d=(0.2,)) if args.quick else PaperPlan(film_l_over_d=(0.2,))
    sets = {model: plan.film_points(0.2, model) for model in ("nonlinear", "finite")}
    done = SweepFile(args.out / "sweep.csv").done
    present = [p for pts in sets.values() for p in pts if p.key() in done]
    if present:
        print(f"{args.out}: {len(present)} of these points are already in sweep.csv; "
              "time them in a new folder", file=sys.stderr)  # fmt: skip
        return 2
    result: dict = {"workers": args.workers, "plan": plan.label, "cpus": os.cpu_count()}
    for model, points in sets.items():  # short first, then finite, one after the other
        with LoadSampler() as load:
            t0 = time.perf_counter()
            outcome = run_sweep(points, args.out, workers=args.workers, keep_results=plan.keep,
                                traces=plan.trace)  # fmt: skip
            wall = time.perf_counter() - t0
        rows = load_sweep(args.out / "sweep.csv", keys={p.key() for p in points})
        runs = [r["wall_time_s"] for r in rows]
        result[model] = {
            "points": outcome.total, "ran": outcome.ran, "failed": outcome.failed,
            "wall_s": wall, "run_median_s": statistics.median(runs), "run_sum_s": sum(runs),
            "load_start": load.values[0], "load_median": statistics.median(load.values),
            "load_max": max(load.values), "load_end": load.values[-1],
        }  # fmt: skip
        r = result[model]
        print(f"{model:9s}: {r['points']} points ({r['failed']} failed) in {wall:.1f} s "
              f"({wall / 60:.2f} min); median run {r['run_median_s']:.3f} s; 1-min load "
              f"{r['load_start']:.2f} at the start, median {r['load_median']:.2f}, "
              f"max {r['load_max']:.2f}")  # fmt: skip
    result["ratio"] = result["finite"]["wall_s"] / result["nonlinear"]["wall_s"]
    result["run_median_ratio"] = (
        result["finite"]["run_median_s"] / result["nonlinear"]["run_median_s"]
    )
    print(f"finite / short sweep wall time: {result['ratio']:.2f} (median run "
          f"{result['run_median_ratio']:.2f}); goal <= 3")  # fmt: skip
    path = args.out / "finite_sweep_timing.json"
    path.write_text(json.dumps(result, indent=2) + "\n")
    print(f"written {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
