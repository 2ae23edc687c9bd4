"""``cosim paper``: the paper's Figs. 4–12 and a report (DESIGN §6)."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "paper",
        help="reproduce the paper's figures 4-12 and write report.md",
        description="Run the paper's sweeps (speeds 100-1200 rad/s every 10, torques "
        "100/200/300 N·m, unbalances 0/0.5/1 mm, linear and non-linear bearings, 256 mesh "
        "periods) on Dask and write OUT/fig*.png and OUT/report.md. Resumable: running it "
        "again reuses the points already in OUT/sweep.csv.",
    )
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument(
        "--quick",
        action="store_true",
        help="coarse version: every 100 rad/s, 160 mesh periods (a few minutes)",
    )
    p.add_argument(
        "--engine",
        choices=("cosim", "monolithic"),
        default="monolithic",
        help="engine of the sweep (default monolithic: through the FMUs each run takes about "
        "3x longer, 1.8 s against 0.5 s at the paper's point on this machine; the reference "
        "point is always cross-checked through the FMUs)",
    )
    p.add_argument("--workers", type=int, default=2, help="local Dask worker processes")
    p.add_argument("--scheduler", help="address of an existing Dask scheduler")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cosim.analysis.paper import PaperPlan, run_paper
    from cosim.cli.sweep import install_sigterm_handler

    plan = PaperPlan.quick(args.engine) if args.quick else PaperPlan(engine=args.engine)
    install_sigterm_handler()
    report = run_paper(
        args.out, plan, workers=args.workers, scheduler=args.scheduler,
        progress=not args.no_progress,
    )  # fmt: skip
    print(f"paper ({plan.label}): report in {report}")
    return 0
