"""``cosim build``: build the four FMUs (structure, short, linear and finite bearing) into
build/fmus."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``cosim build [--out DIR] [--no-validate]``."""
    from cosim.fmi.build import add_arguments

    p = sub.add_parser(
        "build",
        help="build the FMUs (GearShaftStructure, ShortJournalBearing, LinearJournalBearing, "
        "FiniteJournalBearing)",
        description="Build the four FMI 2.0 co-simulation FMUs (GearShaftStructure, "
        "ShortJournalBearing, LinearJournalBearing, FiniteJournalBearing) with pythonfmu, each "
        "bundling the cosim package, fix their modelDescription.xml (units, output "
        "dependencies, InitialUnknowns), patch their linux64 wrapper against pythonfmu 0.7's "
        "crash at exit and check them with fmpy validate. The SSP archives of the paper's "
        "system are packed by 'python -m cosim.io.ssp_pack' (or 'make fmus').",
    )
    add_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build all FMUs; returns the exit status."""
    from cosim.fmi.build import run as build_run

    return build_run(args)
