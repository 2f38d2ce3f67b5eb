"""``hha bench [--quick] [--json PATH]``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``hha bench``."""
    parser = subparsers.add_parser(
        "bench",
        help="time the FMU floor, the plant, controllers, full loops and the fuzzy scheduler; "
        "check accuracy against a DOP853 reference",
    )
    parser.add_argument("--quick", action="store_true", help="short runs (CI: keeps it alive)")
    parser.add_argument("--json", type=Path, default=None, help="also write the figures as JSON")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from hha_ctrl.bench import BenchSettings, format_report, run_benchmark, write_json

    settings = BenchSettings.quick() if args.quick else BenchSettings()
    report = run_benchmark(settings, progress=lambda label: print(f"[bench] {label}",
                                                                  file=sys.stderr, flush=True))
    print(format_report(report))
    if args.json is not None:
        print(f"wrote {write_json(report, args.json)}")
    return 0
