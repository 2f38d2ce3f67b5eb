"""``hha geometry``: draw the mechanism from the kinematics code."""

from __future__ import annotations

import argparse
from pathlib import Path

from hha_cli import args as cli_args


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the plant's subcommands to the ``hha`` parser."""
    parser = subparsers.add_parser(
        "geometry", help="draw the arm's geometry (named points) at given slip-tube positions"
    )
    parser.add_argument(
        "--out", type=cli_args.output_file, default=Path("hha_geometry.png"), metavar="PNG",
        help="image file to write (default: hha_geometry.png in the current folder)",
    )  # fmt: skip
    parser.add_argument(
        "--q", type=cli_args.stroke_position, nargs=3, metavar=("Q1", "Q2", "Q3"), default=None,
        help="slip-tube positions, m (default: the paper's desired pose at t = 0)",
    )  # fmt: skip
    parser.set_defaults(func=_run_geometry)


def _run_geometry(args: argparse.Namespace) -> int:
    from hha_plant.figures import draw_geometry

    path = draw_geometry(args.out, tuple(args.q) if args.q else None)
    print(f"wrote {path}")
    return 0
