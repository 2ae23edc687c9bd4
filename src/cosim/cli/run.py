"""``cosim run``: one run of the paper's system (DESIGN §6)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="simulate the gear-shaft-bearing system",
        description="Simulate the paper's system and write results.csv and summary.json.",
    )
    p.add_argument("system", nargs="?", default=None, help="SSP system file (default: the paper's)")
    p.add_argument("--engine", choices=("cosim", "monolithic"), default="cosim")
    p.add_argument(
        "--bearing",
        choices=("nonlinear", "linear"),
        default=None,
        help="bearing model; swaps every bearing FMU of SYSTEM (default: the SSP's own; "
        "nonlinear for the paper's system)",
    )
    p.add_argument("--speed", type=float, help="pinion speed, rad/s (default 700 or the SSP's)")
    p.add_argument("--torque", type=float, help="input torque, N·m (default 200 or the SSP's)")
    p.add_argument(
        "--unbalance", type=float, help="mass eccentricity m·e, m (default 0.5e-3 or the SSP's)"
    )
    p.add_argument("--periods", type=int, default=256, help="mesh periods (32 steps each)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument(
        "--coupling", choices=("newton", "aitken", "iqn-ils", "explicit"), default="newton"
    )
    p.add_argument(
        "--tolerance", type=float, default=1e-9, help="relative interface tolerance (cosim)"
    )
    p.add_argument("--plot", action="store_true", help="also write PNG plots in the output folder")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from cosim import cosimulation, monolithic
    from cosim.physics.structure import SystemParameters

    overrides = {
        k: v
        for k, v in (("speed", args.speed), ("torque", args.torque), ("unbalance", args.unbalance))
        if v is not None
    }
    if args.engine == "cosim":
        summary = cosimulation.simulate(
            args.system, args.out, coupling=args.coupling, periods=args.periods,
            bearing=args.bearing, tolerance=args.tolerance, **overrides,
        )  # fmt: skip
        params = None
    else:
        if args.system is not None:
            params, bearing = cosimulation.monolithic_setup(args.system, args.bearing)
        else:
            params, bearing = SystemParameters(), args.bearing or "nonlinear"
        params = replace(params, **overrides)
        summary = monolithic.simulate(params, args.out, bearing=bearing, periods=args.periods)
    if args.plot:
        from cosim.analysis.run_plots import plot_run

        if params is None:
            params = SystemParameters(**overrides)
        plot_run(args.out, params)
    if args.json:
        json.dump(summary, sys.stdout, indent=2)
        print()
    else:
        r = summary["dynamic_factor"]
        print(
            f"{summary['engine']} / {summary['bearing']}: {summary['steps']} steps in "
            f"{summary['wall_time_s']:.2f} s, R = {r:.4f}, "
            f"eps_max = {max(summary['eps_max']):.4f}, coupling iterations/step "
            f"{summary['coupling_iterations_mean']:.2f}; results in {args.out}"
        )
    return 0
