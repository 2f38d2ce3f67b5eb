"""``hha build-fmu``: package the plant as the FMI 2.0 co-simulation FMU ``HHA.fmu``."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the FMU's subcommand to the ``hha`` parser."""
    parser = subparsers.add_parser(
        "build-fmu",
        help="build the plant FMU (FMI 2.0 co-simulation, model identifier HHA)",
        description="Build HHA.fmu from fmu/hha_slave.py and hha_plant with pythonfmu "
        "(always rebuilds; commands that need the FMU build it only when it is stale).",
    )
    parser.add_argument(
        "-o", "--output", type=Path, default=None, metavar="PATH",
        help="FMU file to write, must end in .fmu (default: build/HHA.fmu in the project)",
    )  # fmt: skip
    parser.set_defaults(func=_run_build_fmu)


def _run_build_fmu(args: argparse.Namespace) -> int:
    import time

    from fmu.build import build_fmu, default_fmu_path

    dest = default_fmu_path() if args.output is None else args.output
    if dest.suffix != ".fmu":
        print(f"hha build-fmu: -o/--output must end in .fmu, got {str(dest)!r}")
        return 2
    print(f"building {dest} ...", flush=True)
    start = time.perf_counter()
    path = build_fmu(dest)
    size_kb = path.stat().st_size / 1024
    print(f"wrote {path} ({size_kb:.0f} kB) in {time.perf_counter() - start:.1f} s")
    return 0
