"""``cosim run``: one run of the paper's system (DESIGN §6)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cosim.errors import InputError


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="simulate the gear-shaft-bearing system",
        description="Simulate the paper's system and write results.csv and summary.json.",
    )
    p.add_argument("system", nargs="?", default=None, help="SSP system file (default: the paper's)")
    p.add_argument("--engine", choices=("cosim", "monolithic"), default="cosim")
    p.add_argument("--bearing", choices=("nonlinear", "linear"), default="nonlinear")
    p.add_argument("--speed", type=float, default=700.0, help="pinion speed, rad/s")
    p.add_argument("--torque", type=float, default=200.0, help="input torque, N·m")
    p.add_argument("--unbalance", type=float, default=0.5e-3, help="mass eccentricity m·e, m")
    p.add_argument("--periods", type=int, default=256, help="mesh periods (32 steps each)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--coupling", choices=("newton", "aitken", "iqn-ils"), default="newton")
    p.add_argument("--plot", action="store_true", help="also write PNG plots in the output folder")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cosim import monolithic
    from cosim.physics.structure import SystemParameters

    params = SystemParameters(speed=args.speed, torque=args.torque, unbalance=args.unbalance)
    if args.engine == "cosim":
        raise InputError(
            "engine 'cosim' (FMU co-simulation) is not available yet; use --engine monolithic"
        )
    if args.system is not None:
        raise InputError(
            f"{args.system}: reading a system from SSP is not available yet for the "
            "monolithic engine; omit SYSTEM to run the paper's system"
        )
    summary = monolithic.simulate(params, args.out, bearing=args.bearing, periods=args.periods)
    if args.plot:
        from cosim.analysis.run_plots import plot_run

        plot_run(args.out, params)
    if args.json:
        json.dump(summary, sys.stdout, indent=2)
        print()
    else:
        print(
            f"{summary['engine']} / {summary['bearing']}: {summary['steps']} steps in "
            f"{summary['wall_time_s']:.2f} s, R = {summary['dynamic_factor']:.4f}, "
            f"eps_max = {max(summary['eps_max']):.4f}; results in {args.out}"
        )
    return 0
