"""``hha sweep run|report|params``: robustness sweeps on Dask (standard library at import time).

See ``docs/sweeps.md`` for the spec format and examples.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

CONTROLLERS = ("smc", "smc-eso", "fsmc-eso")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``hha sweep`` and its subcommands to the ``hha`` parser."""
    sweep = subparsers.add_parser(
        "sweep",
        help="robustness sweeps / Monte Carlo over plant and controller parameters (Dask)",
        description="Many FMU co-simulations over a grid and/or random samples of plant and "
        "controller parameters, on a local Dask cluster (default) or an existing one.",
    )
    commands = sweep.add_subparsers(dest="sweep_command", metavar="SUBCOMMAND")
    sweep.set_defaults(func=lambda _args: _help(sweep))

    run = commands.add_parser(
        "run", help="run a sweep and write its results table (CSV)",
        description="Cases = controllers x grid points x random samples. Grid: NAME=V1,V2,... "
        "or NAME=START:STOP:NUM. Random: NAME=uniform:LOW:HIGH, NAME=loguniform:LOW:HIGH or "
        "NAME=normal:MEAN:STD. Parameter names: `hha sweep params`.",
    )  # fmt: skip
    run.add_argument("--spec", type=Path, default=None, help="TOML or JSON spec file")
    run.add_argument(
        "--controllers", nargs="+", choices=CONTROLLERS, default=None,
        help="controllers to sweep (default: the spec's, else all three)",
    )  # fmt: skip
    run.add_argument(
        "--grid", action="append", default=[], metavar="NAME=VALUES",
        help="a grid axis (repeatable)",
    )  # fmt: skip
    run.add_argument(
        "--random", action="append", default=[], metavar="NAME=DIST:A:B",
        help="a random axis (repeatable; needs --samples)",
    )  # fmt: skip
    run.add_argument("--samples", type=int, default=None, help="number of random samples")
    run.add_argument("--seed", type=int, default=None, help="seed of the random draws (0)")
    run.add_argument("--t-end", type=float, default=None, help="end time per case, s (4)")
    run.add_argument("--step", type=float, default=None, help="communication step, s (0.001)")
    run.add_argument(
        "--out", type=Path, default=Path("sweep.csv"), help="results table (default sweep.csv)"
    )
    run.add_argument(
        "--resume", action="store_true",
        help="continue an existing table: skip its completed and diverged cases",
    )  # fmt: skip
    run.add_argument(
        "--retry-errors", action="store_true", help="with --resume: rerun cases that errored"
    )
    run.add_argument(
        "--scheduler", default=None, metavar="ADDRESS",
        help="an existing Dask scheduler (e.g. tcp://host:8786) instead of a local cluster",
    )  # fmt: skip
    run.add_argument(
        "--workers", type=int, default=None,
        help="local worker processes (default: one per core; 0 = no Dask, in this process)",
    )  # fmt: skip
    run.add_argument("--fmu", type=Path, default=None, help="FMU file (default: build/HHA.fmu)")
    run.add_argument("--plots", type=Path, default=None, help="write the plots to this directory")
    run.add_argument(
        "--dry-run", action="store_true", help="list the cases still to run and stop"
    )
    run.set_defaults(func=_run)

    report = commands.add_parser("report", help="summary (and plots) of a results table")
    report.add_argument("table", type=Path, help="results table written by `hha sweep run`")
    report.add_argument("--plots", type=Path, default=None, help="write the plots here")
    report.set_defaults(func=_report)

    params = commands.add_parser("params", help="list the parameters a sweep can vary")
    params.set_defaults(func=_params)


def _help(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 2


def _spec(args: argparse.Namespace):
    import dataclasses

    from hha_ctrl.sweep import SweepSpec, load_spec, parse_grid_option, parse_random_option

    base = load_spec(args.spec) if args.spec is not None else SweepSpec()
    changes: dict[str, object] = {
        "grid": base.grid + tuple(parse_grid_option(g) for g in args.grid),
        "random": base.random + tuple(parse_random_option(r) for r in args.random),
    }
    if args.controllers is not None:
        changes["controllers"] = tuple(args.controllers)
    for key in ("samples", "seed", "t_end", "step"):
        value = getattr(args, key)
        if value is not None:
            changes[key] = value
    return dataclasses.replace(base, **changes)


def _run(args: argparse.Namespace) -> int:
    from hha_ctrl.sweep import (
        ClusterConfig,
        ProgressBar,
        SweepRunConfig,
        expand_cases,
        format_summary,
        read_results,
        run_sweep,
        summarize,
    )

    try:
        spec = _spec(args)
        run = SweepRunConfig(
            out=args.out,
            cluster=ClusterConfig(scheduler=args.scheduler, workers=args.workers),
            fmu_path=args.fmu, resume=args.resume, retry_errors=args.retry_errors,
        )  # fmt: skip
        if args.retry_errors and not args.resume:
            raise ValueError("--retry-errors needs --resume")
        if args.dry_run:
            cases = expand_cases(spec)
            done: set[str] = set()
            if args.resume and args.out.exists():
                done = {
                    str(r["case_id"])
                    for r in read_results(args.out).rows
                    if r["status"] != "error" or not args.retry_errors
                }
            todo = [c for c in cases if c.case_id not in done]
            print(f"{len(cases)} cases, {len(cases) - len(todo)} already in {args.out}")
            for c in todo:
                values = " ".join(f"{k}={v:g}" for k, v in c.parameters)
                print(f"{c.case_id} {c.controller:8s} {values}")
            return 0
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    bar = ProgressBar()
    try:
        outcome = run_sweep(spec, run, bar)
    except (ValueError, OSError) as exc:  # bad spec/table; scheduler unreachable (OSError)
        bar.close()
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        bar.close()
        print(
            f"interrupted: finished cases are in {args.out}; rerun with --resume to continue",
            file=sys.stderr,
        )
        return 130
    bar.close()
    where = f"on {outcome.workers} workers" if outcome.workers else "in this process (no Dask)"
    rate = f"{outcome.cases_per_second:.2f} cases/s" if outcome.ran else "nothing to run"
    print(
        f"{outcome.ran} cases run, {outcome.skipped} already done, {where}: "
        f"{outcome.run_seconds:.1f} s ({rate}; startup {outcome.startup_seconds:.1f} s)"
    )
    print(f"wrote {outcome.path}")
    print(format_summary(summarize(outcome.table)), end="")
    if args.plots is not None:
        _write_plots(outcome.table, args.plots)
    return 0


def _report(args: argparse.Namespace) -> int:
    from hha_ctrl.sweep import format_summary, read_results, summarize

    try:
        table = read_results(args.table)
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(format_summary(summarize(table)), end="")
    if args.plots is not None:
        _write_plots(table, args.plots)
    return 0


def _write_plots(table: object, directory: Path) -> None:
    from hha_ctrl.sweep_plots import save_sweep_plots

    for path in save_sweep_plots(table, directory):  # type: ignore[arg-type]
        print(f"wrote {path}")


def _params(_args: argparse.Namespace) -> int:
    from hha_ctrl.sweep import PARAMETERS

    for p in PARAMETERS.values():
        print(f"{p.name:16s} {p.unit:6s} {p.description} [{', '.join(p.controllers)}]")
    return 0
