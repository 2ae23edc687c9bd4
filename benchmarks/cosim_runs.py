"""``make bench`` (second part): the paper run through the FMUs, per coupling.

Prints wall time, steps/s, coupling iterations per step, FMI calls per step
and where the time goes (bearing FMUs, structure FMU, master), next to the
monolithic solver in the same run. Figures from one run only are comparable.

Then the finite-length bearing: the paper run through FiniteJournalBearing FMUs
(newton, paper_finite.ssp) next to the short-bearing FMU run and the
monolithic runs with either film, interleaved (one of each per round, so a
busy machine slows them alike), medians and ratios.

Then the bearing contract (README "Bring your own bearing FMU"): the paper
case in the hand-written example SSP with bearings that give no tangents —
the project's ShortJournalBearing with its tangents left unconnected (the
same physics and FMI cost per evaluation, so the difference is what building
the Jacobian costs), the example's pythonfmu UserBearing (a user's numpy
quadrature) and the C DDBearing (fmi2GetDirectionalDerivative) — each against
the newton run with the project's tangent outputs; and IQN-ILS with the
columns of q = 0, 2, 4, 8 earlier time steps reused.

First (``--ratios-only``: only this), the figures of issue 24 and issue 19 item 7:
the cost of a run through the FMUs against the monolithic run of the same system,
for the paper case and the double-reduction example, per step (the stepping
wall time each summary gives, ``stepping_wall_time_s``: the loop over the steps
and their recording, without the model build, FMU loading or static state; the
median over interleaved repeats in this process of each FMU run's time over the
monolithic run's right after it)
and for whole ``cosim run`` processes (start-up, FMU loading and the static
state included; paired runs, the median of the pair ratios of user + system
CPU seconds, which a loaded machine disturbs less than wall time; wall too).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cosim import cosimulation, monolithic
from cosim.fmi.build import ensure_built
from cosim.physics.structure import SystemParameters

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
import pack  # noqa: E402  (examples/pack.py)

sys.path.pop(0)


EXAMPLE = Path(__file__).resolve().parents[1] / "examples/double_reduction/double_reduction.toml"


def fmu_ratios(periods: int, repeats: int, process_pairs: int) -> None:
    """Through the FMUs / monolithic, per step and whole process, for the paper case
    and the double-reduction example (Newton coupling, the default tolerance)."""
    from cosim.system_cosim import simulate_system_ssp, system_ssp_path

    ssp = system_ssp_path(EXAMPLE)
    cases = {
        "paper": (
            lambda d: cosimulation.simulate(None, d, periods=periods),
            lambda d: monolithic.simulate(SystemParameters(), d, periods=periods),
            [],
        ),
        "double reduction": (
            lambda d: simulate_system_ssp(ssp, d, periods=periods),
            lambda d: monolithic.simulate_system(EXAMPLE, d, periods=periods),
            [str(EXAMPLE)],
        ),
    }
    cosim = str(Path(sys.executable).with_name("cosim"))
    for label, (fmus, mono, system) in cases.items():
        with tempfile.TemporaryDirectory() as tmp:
            fmus(Path(tmp) / "warm-fmus"), mono(Path(tmp) / "warm-mono")  # builds, caches
            walls: dict[str, list[float]] = {"fmus": [], "mono": []}
            cpus: dict[str, list[float]] = {"fmus": [], "mono": []}
            for k in range(repeats):
                for key, fn in (("fmus", fmus), ("mono", mono)):
                    c0 = time.process_time()  # (the FMUs run in this process)
                    s = fn(Path(tmp) / f"{key}{k}")
                    cpus[key].append(time.process_time() - c0)
                    walls[key].append(s["stepping_wall_time_s"])
                    if key == "fmus":
                        iterations, steps = s["coupling_iterations_mean"], s["steps"]
                        evaluations = s["bearing_evaluations_per_step"]
            cpu, wall = [], []
            for k in range(process_pairs):
                pair = []
                for engine in ("cosim", "monolithic"):
                    out = Path(tmp) / f"run-{engine}{k}"
                    command = [cosim, "run", *system, "--engine", engine,
                               "--periods", str(periods), "--out", str(out)]  # fmt: skip
                    pair.append(_process(command))
                cpu.append(pair[0][0] / pair[1][0])
                wall.append(pair[0][1] / pair[1][1])
        fc, mc = statistics.median(cpus["fmus"]), statistics.median(cpus["mono"])
        fw, mw = statistics.median(walls["fmus"]), statistics.median(walls["mono"])
        # each FMU run against the monolithic run right after it: a machine whose speed
        # drifts (shared cores) moves both alike
        pairs = [f / m for f, m in zip(walls["fmus"], walls["mono"], strict=True)]
        print(
            f"{label:16s} through the FMUs / monolithic: per step {statistics.median(pairs):.2f}x "
            f"(median of {repeats} pairs, {min(pairs):.2f}-{max(pairs):.2f}; "
            f"{fw / steps * 1e6:.0f} / {mw / steps * 1e6:.0f} us a step: the stepping wall "
            f"time each summary gives, stepping_wall_time_s, the loop over the steps with "
            f"their recording), {fc / mc:.2f}x the run's CPU time in this process (set-up "
            f"included); {steps} steps, {iterations:.2f} coupling iterations and "
            f"{evaluations:.2f} bearing evaluations a step. Whole "
            f"process {statistics.median(cpu):.2f}x CPU, {statistics.median(wall):.2f}x wall "
            f"(medians of {process_pairs} paired cosim run processes)"
        )


def _process(command: list[str]) -> tuple[float, float]:
    """(user + system CPU s, wall s) of one child process run to its end."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, env=os.environ.copy())
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, wall


def _count(text: str) -> int:
    """An argparse type: a whole number >= 1 (a run count or a number of periods)."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number >= 1")
    return value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--periods", type=_count, default=256, help="mesh periods for newton")
    parser.add_argument(
        "--fixed-point-periods", type=_count, default=32, help="mesh periods for aitken / iqn-ils"
    )
    parser.add_argument("--repeats", type=_count, default=5)
    parser.add_argument(
        "--ratio-repeats", type=_count, default=7,
        help="interleaved FMU / monolithic run pairs for the per-step ratios",
    )  # fmt: skip
    parser.add_argument(
        "--process-pairs", type=_count, default=3,
        help="paired whole-process runs for the FMU / monolithic ratios",
    )  # fmt: skip
    parser.add_argument(
        "--ratios-only", action="store_true",
        help="only the FMU / monolithic ratios (paper case, double reduction)",
    )  # fmt: skip
    args = parser.parse_args()
    fmu_ratios(args.periods, args.ratio_repeats, args.process_pairs)
    if args.ratios_only:
        return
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
    tangent_wall = None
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
        if coupling == "newton":
            tangent_wall = wall
    finite_bearings(args)
    bearing_contract(args, timed, tangent_wall)


def finite_bearings(args) -> None:
    """The paper run with finite bearings through the FMUs against the short-bearing
    FMU run and both monolithic runs: interleaved repeats, medians, ratios."""
    cosimulation.simulate(None, Path(tempfile.mkdtemp()), periods=1, bearing="finite")  # warm
    runs = {
        "cosim newton, FiniteJournalBearing": lambda d: cosimulation.simulate(
            None, d, periods=args.periods, bearing="finite"
        ),
        "cosim newton, ShortJournalBearing": lambda d: cosimulation.simulate(
            None, d, periods=args.periods, bearing="nonlinear"
        ),
        "monolithic, finite film": lambda d: monolithic.simulate(
            SystemParameters(), d, bearing="finite", periods=args.periods
        ),
        "monolithic, short film": lambda d: monolithic.simulate(
            SystemParameters(), d, bearing="nonlinear", periods=args.periods
        ),
    }
    walls = {label: [] for label in runs}
    summaries = {}
    for _ in range(args.repeats):
        for label, fn in runs.items():
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                summaries[label] = fn(Path(tmp))
                walls[label].append(time.perf_counter() - t0)
    med = {label: statistics.median(w) for label, w in walls.items()}
    finite, short = "cosim newton, FiniteJournalBearing", "cosim newton, ShortJournalBearing"
    for label in runs:
        s = summaries[label]
        line = f"{label:36s} {s['steps']:6d} steps  median {med[label]:6.2f} s"
        if label.startswith("cosim"):
            line += (
                f"  {s['coupling_iterations_mean']:.2f} it/step (max "
                f"{s['coupling_iterations_max']})  {s['fmi_calls_per_step']:5.1f} FMI calls/step"
                f"  bearings {s['time_bearings_s']:.2f} s, structure "
                f"{s['time_structure_s']:.2f} s, master {s['time_master_s']:.2f} s"
            )
        print(line)
    print(
        f"finite bearing FMUs: {med[finite] / med[short]:.2f}x the short-bearing FMU run, "
        f"{med[finite] / med['monolithic, finite film']:.2f}x the monolithic finite run "
        f"(short: {med[short] / med['monolithic, short film']:.2f}x its monolithic run); "
        f"monolithic finite {med['monolithic, finite film'] / med['monolithic, short film']:.2f}x "
        f"short (medians of {args.repeats}, interleaved)"
    )


def bearing_contract(args, timed, tangent_wall: float) -> None:
    """Newton with bearings that give no tangents, and IQN-ILS with reuse."""
    work = Path(tempfile.mkdtemp())
    systems = [
        ("ShortJournalBearing, tangents unconnected", ensure_built()["ShortJournalBearing"]),
        ("UserBearing (pythonfmu, numpy quadrature)", pack.build_user_bearing(work)),
    ]
    c_fmu = pack.build_c_bearing(work)
    if c_fmu is not None:
        systems.append(("DDBearing (C, directional derivatives)", c_fmu))
    else:
        print("DDBearing skipped: no C compiler")
    for label, fmu in systems:
        ssp = pack.pack_example(work / f"{fmu.stem}.ssp", fmu)
        cosimulation.simulate(ssp, work / "warm", periods=1)  # extraction, JIT caches
        wall, s = timed(lambda d, ssp=ssp: cosimulation.simulate(ssp, d, periods=args.periods))
        print(
            f"newton {label:42s} {s['bearing_jacobian'][0]:24s} median {wall:6.2f} s "
            f"[{wall / tangent_wall:.2f}x the tangent run]  {s['coupling_iterations_mean']:.2f} "
            f"it/step (max {s['coupling_iterations_max']}), "
            f"{s['tangent_refreshes_per_step']:.2f} Jacobian refreshes/step, "
            f"bearings {s['time_bearings_s']:.2f} s, halved steps {s['rejected_steps']}"
        )
    for q in (0, 2, 4, 8):
        wall, s = timed(
            lambda d, q=q: cosimulation.simulate(
                None, d, coupling="iqn-ils", periods=args.fixed_point_periods,
                coupling_options={"reuse": q},
            )
        )  # fmt: skip
        print(
            f"iqn-ils reuse q = {q}  {s['steps']:6d} steps  median {wall:7.2f} s  "
            f"{s['coupling_iterations_mean']:5.2f} it/step (max {s['coupling_iterations_max']}), "
            f"halved steps {s['rejected_steps']}"
        )


if __name__ == "__main__":
    main()
