"""``hha sweep run|report|params``: robustness sweeps on Dask (standard library at import time).

See ``docs/sweeps.md`` for the spec format and examples.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TextIO

from hha_cli import args as cli_args
from hha_cli.commands.simulate import READINGS_HELP
from hha_cli.messages import refuse
from hha_vocabulary import CONTROLLER_NAMES

_ENGINE_HELP = (
    "compiled: each case one call of the compiled closed loop (hha build-core; the native "
    "FMU's rows bit for bit, cases batched per Dask task); fmu: each case a co-simulation "
    "through the FMU; default: with --resume the table's, else compiled when it is built "
    "and --fmu is not given, else fmu"
)
_BATCH_HELP = (
    "compiled engine: cases per Dask task (default: about 8 tasks per worker, at most 64 "
    "cases each)"
)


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

    _register_run(commands)
    report = commands.add_parser("report", help="summary (and plots) of a results table")
    report.add_argument("table", type=cli_args.input_file, metavar="TABLE",
                        help="results table written by `hha sweep run`")  # fmt: skip
    report.add_argument("--plots", type=cli_args.output_dir, default=None, metavar="DIR",
                        help="write the plots here")  # fmt: skip
    report.set_defaults(func=_report)

    params = commands.add_parser("params", help="list the parameters a sweep can vary")
    params.set_defaults(func=_params)


def _register_run(commands: argparse._SubParsersAction) -> None:
    run = commands.add_parser(
        "run", help="run a sweep and write its results table (CSV)",
        description="Cases = controllers x grid points x random samples. Grid: NAME=V1,V2,... "
        "or NAME=START:STOP:NUM. Random: NAME=uniform:LOW:HIGH, NAME=loguniform:LOW:HIGH or "
        "NAME=normal:MEAN:STD. Parameter names: `hha sweep params`.",
    )  # fmt: skip
    run.add_argument("--spec", type=cli_args.input_file, default=None, metavar="FILE",
                     help="TOML or JSON spec file (example: docs/examples/sweep.toml)")  # fmt: skip
    cli_args.add_settings_option(
        run,
        "a settings file (as for `hha simulate --settings`): the base case that the grid "
        "and random axes vary; its controller, reading, t_end and step unless given otherwise",
    )
    cli_args.add_reading_option(
        run,
        f"fuzzy preset of Fig. 5(c) for the fsmc-eso cases ({READINGS_HELP})",
    )
    run.add_argument(
        "--controllers", nargs="+", choices=CONTROLLER_NAMES, default=None, metavar="NAME",
        help=f"controllers to sweep, of {', '.join(CONTROLLER_NAMES)} (default: the spec's, else "
        "all three)",
    )  # fmt: skip
    run.add_argument(
        "--grid", action="append", default=[], metavar="NAME=VALUES", type=cli_args.nonempty,
        help="a grid axis (repeatable)",
    )  # fmt: skip
    run.add_argument(
        "--random", action="append", default=[], metavar="NAME=DIST:A:B", type=cli_args.nonempty,
        help="a random axis (repeatable; needs --samples)",
    )  # fmt: skip
    run.add_argument(
        "--samples", type=cli_args.nonnegative_int, default=None, metavar="N",
        help="number of random samples",
    )
    run.add_argument(
        "--seed", type=cli_args.nonnegative_int, default=None, metavar="N",
        help="seed of the random draws (0)",
    )
    _add_run_options(run)
    run.set_defaults(func=_run)


def _add_run_options(run: argparse.ArgumentParser) -> None:
    """The case, output and cluster options of ``hha sweep run``."""
    run.add_argument("--t-end", type=cli_args.positive_float, default=None, metavar="T",
                     help="end time per case, s (4)")  # fmt: skip
    run.add_argument(
        "--step", type=cli_args.positive_float, default=None, metavar="H",
        help="communication step, s (0.001)",
    )
    run.add_argument(
        "--out", type=cli_args.output_file, default=Path("sweep.csv"), metavar="CSV",
        help="results table (default sweep.csv)",
    )
    run.add_argument(
        "--resume", action="store_true",
        help="continue an existing table: skip its completed and diverged cases",
    )  # fmt: skip
    run.add_argument(
        "--retry-errors", action="store_true", help="with --resume: rerun cases that errored"
    )
    run.add_argument(
        "--scheduler", type=cli_args.nonempty, default=None, metavar="ADDRESS",
        help="an existing Dask scheduler (e.g. tcp://host:8786) instead of a local cluster",
    )  # fmt: skip
    run.add_argument(
        "--workers", type=cli_args.nonnegative_int, default=None, metavar="N",
        help="local worker processes (default: one per core; 0 = no Dask, in this process)",
    )  # fmt: skip
    cli_args.add_fmu_option(
        run, help=cli_args.FMU_HELP + "; the file is shipped to the Dask workers"
    )
    run.add_argument("--engine", choices=("compiled", "fmu"), default=None, help=_ENGINE_HELP)
    run.add_argument("--batch", type=cli_args.positive_int, default=None, metavar="N",
                     help=_BATCH_HELP)  # fmt: skip
    run.add_argument(
        "--plots", type=cli_args.output_dir, default=None, metavar="DIR",
        help="write the plots to this directory",
    )
    run.add_argument(
        "--dry-run", action="store_true", help="list the cases still to run and stop"
    )


def _help(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 2


def _spec(args: argparse.Namespace):
    import dataclasses

    from hha_experiments.sweep.spec import (
        SweepSpec,
        load_spec,
        parse_grid_option,
        parse_random_option,
    )

    base = load_spec(args.spec) if args.spec is not None else SweepSpec()
    changes: dict[str, object] = {
        "grid": base.grid + tuple(parse_grid_option(g) for g in args.grid),
        "random": base.random + tuple(parse_random_option(r) for r in args.random),
    }
    if args.settings is not None:
        changes.update(_settings_changes(args.settings))
    if args.controllers is not None:
        changes["controllers"] = tuple(args.controllers)
    for key in ("samples", "seed", "t_end", "step", "reading"):
        value = getattr(args, key)
        if value is not None:
            changes[key] = value
    return dataclasses.replace(base, **changes)


def _settings_changes(path: Path) -> dict[str, object]:
    """The spec fields a settings file sets: its values as the base case, its controller,
    reading, t_end and step."""
    from hha_experiments.settings import load_settings

    settings = load_settings(path)
    left_out = dict(settings.left_out)  # the file's keys for other controllers
    reading = left_out.pop("reading", settings.reading)
    changes: dict[str, object] = {
        "base": settings.values + tuple(left_out.items()),
        "controllers": (settings.controller,), "t_end": settings.t_end, "step": settings.step,
    }  # fmt: skip
    if reading:
        changes["reading"] = reading
    return changes


def _check_sweep(args: argparse.Namespace, spec: object) -> None:
    """Refuse a sweep whose cases, one per worker at a time, would not fit in memory;
    print the settings each controller leaves out (one line per controller)."""
    import os

    from hha_experiments.budget import check_run
    from hha_experiments.sweep.spec import left_out_note

    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    option = "--t-end" if args.t_end is not None else "t_end"
    check_run(spec.t_end, spec.step, runs=max(1, workers) if args.scheduler is None else 1,
              option=option)  # type: ignore[attr-defined]  # fmt: skip
    for controller, keys in spec.left_out().items():  # type: ignore[attr-defined]
        print(left_out_note(keys, controller, "sweep"), flush=True)


def _dry_run(args: argparse.Namespace, spec: object) -> int:
    from hha_experiments.sweep.spec import expand_cases
    from hha_experiments.sweep.table import pending_cases, read_results

    cases = expand_cases(spec)  # type: ignore[arg-type]
    rows = read_results(args.out).rows if args.resume and args.out.exists() else ()
    todo = pending_cases(cases, rows, args.retry_errors)
    print(f"{len(cases)} cases, {len(cases) - len(todo)} already in {args.out}")
    for c in todo:
        values = " ".join(f"{k}={v:g}" for k, v in c.parameters)
        print(f"{c.case_id} {c.controller:8s} {values}")
    return 0


class SweepProgress:
    """The command line's progress bar, counting diverged and failed cases.

    The rate counts the cases finished after the first one over the time since it
    finished (the first includes the workers' start), shown once that time is at least
    ``RATE_AFTER`` s: no rate from a single case or a split second.
    """

    RATE_AFTER = 1.0
    """Least time after the first finished case before a rate is shown, s."""

    def __init__(self, stream: TextIO | None = None) -> None:
        self.bar = None
        self.stream = stream
        self.first: tuple[int, float] | None = None
        self.counts = {"completed": 0, "diverged": 0, "error": 0}

    def __call__(self, result: object, done: int, total: int) -> None:
        from hha_experiments.progress import ProgressBar

        if self.bar is None:
            self.bar = ProgressBar("sweep", total, delay=0.0, stream=self.stream)
        self.counts[result.status] += 1  # type: ignore[attr-defined]
        now = time.monotonic()
        if self.first is None:
            self.first = (done, now)
        note = (
            f" {done}/{total} cases, {self.counts['diverged']} diverged, "
            f"{self.counts['error']} errors"
        )
        since = now - self.first[1]
        if since >= self.RATE_AFTER and done > self.first[0]:
            note += f", {(done - self.first[0]) / since:.2f} cases/s"
        self.bar.update(done, note)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _run(args: argparse.Namespace) -> int:
    from fmu.select import describe_fmu, resolve_fmu
    from hha_experiments.sweep.run import ClusterConfig, SweepRunConfig

    try:
        if args.retry_errors and not args.resume:
            raise ValueError("--retry-errors needs --resume")
        spec = _spec(args)
        _check_sweep(args, spec)
        if args.dry_run:
            return _dry_run(args, spec)
        engine = _engine(args)
        run = SweepRunConfig(
            out=args.out, fmu_path=resolve_fmu(args.fmu) if engine == "fmu" else None,
            cluster=ClusterConfig(scheduler=args.scheduler, workers=args.workers),
            resume=args.resume, retry_errors=args.retry_errors, engine=engine,
            batch=args.batch,
        )  # fmt: skip
    except (ValueError, OSError) as exc:
        return refuse(exc)
    if run.fmu_path is None:
        print("engine: compiled (hha_experiments/c/hha_loop.c: the plant and the law in C)")
    else:
        print(f"plant FMU: {describe_fmu(run.fmu_path)}", flush=True)
    return _run_sweep(args, spec, run)


def _table_engine(args: argparse.Namespace) -> str | None:
    """With --resume, the engine of the table's rows (``fmu`` for rows from before the
    column), so that a resumed sweep goes on as it began; else None."""
    from hha_experiments.sweep.table import read_results

    if not (args.resume and args.out.exists()):
        return None
    engines = {str(r.get("engine") or "fmu") for r in read_results(args.out).rows}
    return engines.pop() if len(engines) == 1 else None


def _engine(args: argparse.Namespace) -> str:
    """The engine of ``hha sweep run``: --engine, else (with --resume) the table's, else
    compiled when it is built and no --fmu is given, else fmu (ValueError for a
    combination that cannot run)."""
    from hha_experiments.engine import engine_problem

    if args.engine == "compiled" and args.fmu is not None:
        raise ValueError("--fmu cannot be combined with --engine compiled (it runs no FMU)")
    problem = engine_problem()
    if args.engine == "compiled" and problem is not None:
        raise ValueError(f"--engine compiled: {problem}")
    engine = args.engine or _table_engine(args) or (
        "compiled" if problem is None and args.fmu is None else "fmu")  # fmt: skip
    if args.batch is not None and engine == "fmu":
        raise ValueError("--batch is for --engine compiled (the FMU engine runs a case per task)")
    return engine


def _run_sweep(args: argparse.Namespace, spec: object, run: object) -> int:
    from hha_experiments.sweep.report import format_summary, summarize
    from hha_experiments.sweep.run import run_sweep

    bar = SweepProgress()
    try:
        outcome = run_sweep(spec, run, bar)  # type: ignore[arg-type]
    except (ValueError, OSError) as exc:  # bad spec/table; scheduler unreachable (OSError)
        bar.close()
        return refuse(exc)
    except KeyboardInterrupt:
        bar.close()
        print(
            f"interrupted: finished cases are in {args.out}; rerun with --resume to continue",
            file=sys.stderr,
        )
        return 130
    bar.close()
    where = f"on {outcome.workers} workers" if outcome.workers else "in this process (no Dask)"
    rate = "nothing to run"
    if outcome.ran:
        rate = (
            f"{outcome.cases_per_second:.2f} cases/s, scheduling overhead "
            f"{1e3 * outcome.overhead_per_case:.0f} ms per case"
        )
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
    from hha_experiments.sweep.report import format_summary, summarize
    from hha_experiments.sweep.table import read_results

    try:
        table = read_results(args.table)
    except (ValueError, OSError) as exc:
        return refuse(exc)
    print(format_summary(summarize(table)), end="")
    if args.plots is not None:
        _write_plots(table, args.plots)
    return 0


def _write_plots(table: object, directory: Path) -> None:
    from hha_experiments.sweep.montecarlo import save_monte_carlo_plot
    from hha_experiments.sweep.plots import save_sweep_plots

    for path in save_sweep_plots(table, directory):  # type: ignore[arg-type]
        print(f"wrote {path}")
    monte_carlo = save_monte_carlo_plot(table, directory)  # type: ignore[arg-type]
    if monte_carlo is not None:
        print(f"wrote {monte_carlo}")


def _params(_args: argparse.Namespace) -> int:
    from hha_ctrl.config import preset_names
    from hha_experiments.sweep.spec import PARAMETERS

    print(f"{'name':16s} {'unit':6s} {'range':16s} description [controllers]")
    for p in PARAMETERS.values():
        print(
            f"{p.name:16s} {p.unit:6s} {p.range_text:16s} {p.description} "
            f"[{', '.join(p.controllers)}]"
        )
    print(
        "settings files also take: controller (smc, smc-eso, fsmc-eso), reading "
        f"(fsmc-eso: READING[/SHAPE], {', '.join(preset_names())}), t_end (s, > 0), "
        "step (s, > 0)"
    )
    return 0
