"""``cosim build``: build the FMUs (bearing, linear bearing, structure) into build/fmus."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``cosim build [--out DIR] [--no-validate]``."""
    from cosim.fmi.build import add_arguments

    p = sub.add_parser(
        "build",
        help="build the FMUs (ShortJournalBearing, LinearJournalBearing, GearShaftStructure)",
        description="Build the three FMI 2.0 co-simulation FMUs with pythonfmu, each "
        "bundling the cosim package, fix their modelDescription.xml (units, output "
        "dependencies, InitialUnknowns) and check them with fmpy validate.",
    )
    add_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build all FMUs; returns the exit status."""
    from cosim.fmi.build import run as build_run

    return build_run(args)
