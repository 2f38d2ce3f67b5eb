"""The ``hha`` command line: the top of the layer order, importing every package downward.

Layers, lowest first: ``hha_plant`` < ``hha_ctrl`` (the control law, its root modules)
< ``fmu`` < ``hha_ctrl.experiments`` < ``dashboard`` < ``hha_cli``. Each package that
has commands keeps them next to its code in a ``commands`` module with
``register(subparsers)``; this module imports those modules explicitly (no import by
string) and adds their subcommands. The ``commands`` modules import only the standard
library at import time and load the heavy modules in their handlers, so ``hha --help``
stays fast.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import dashboard.commands
import fmu.commands
import hha_ctrl.experiments.claims_commands
import hha_ctrl.experiments.commands
import hha_ctrl.experiments.sweep.commands
import hha_plant.commands

#: The command modules, in the order their subcommands appear in ``hha --help``.
COMMAND_MODULES = (
    hha_plant.commands,
    hha_ctrl.experiments.commands,
    hha_ctrl.experiments.claims_commands,
    fmu.commands,
    hha_ctrl.experiments.sweep.commands,
    dashboard.commands,
)


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="hha",
        description="Co-simulation of the 3-DOF serial-parallel hybrid humanoid arm (HHA).",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMAND_MODULES:
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``hha`` console script; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
