"""``hha tune``: gains found by a multi-objective search (Optuna) over sweep cases on Dask.

Standard library only at import time; the handler imports the study
(:mod:`hha_experiments.tune`).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from hha_cli import args as cli_args
from hha_vocabulary import CONTROLLER_NAMES

_CONTROLLERS = CONTROLLER_NAMES


def _names(text: str) -> list[str]:
    """A comma-separated list (blanks around the names dropped)."""
    return [n.strip() for n in text.split(",") if n.strip()]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``hha tune`` to the ``hha`` parser."""
    p = subparsers.add_parser(
        "tune", help="multi-objective gain search (Optuna) over co-simulations on Dask: the "
        "Pareto set as CSV, picture and settings files",
    )  # fmt: skip
    p.add_argument("--controller", required=True, choices=(*_CONTROLLERS, "all"),
                   help="the controller to tune; all: the three with the same rules and a "
                   "comparison (comparison.md/.json)")  # fmt: skip
    p.add_argument("--trials", required=True, type=cli_args.positive_int, metavar="N",
                   help="trials the study holds when done (a larger N extends a study)")
    p.add_argument("--objectives", type=cli_args.nonempty, default="rms,chattering,overshoot",
                   metavar="LIST", help="comma-separated, of rms, chattering, overshoot, "
                   "peak_thrust (default rms,chattering,overshoot)")  # fmt: skip
    p.add_argument("--params", type=cli_args.nonempty, default=None, metavar="LIST",
                   help="comma-separated gains: K, Lambda, k, eso_bandwidth (each per joint; "
                   "or K1.. for one joint), fuzzy_scale, boundary_layer (default: every gain "
                   "of the controller but the boundary layer)")  # fmt: skip
    cli_args.add_settings_option(p, "the base case (TOML as for hha simulate): plant, initial "
                                 "state, reading, t_end, step and fixed gains")  # fmt: skip
    p.add_argument("--scheduler", type=cli_args.nonempty, default=None, metavar="ADDRESS",
                   help="an existing Dask scheduler (default: a local cluster)")
    p.add_argument("--workers", type=cli_args.nonnegative_int, default=None, metavar="N",
                   help="local cluster workers (default one per core; 0: no Dask)")
    p.add_argument("--batch", type=cli_args.positive_int, default=8, metavar="N",
                   help="trials asked and run together (default 8; part of the study)")
    p.add_argument("--sampler", choices=("tpe", "nsga2"), default="tpe",
                   help="Optuna sampler (default tpe)")
    p.add_argument("--study", type=cli_args.output_file, default=None, metavar="PATH",
                   help="the study file (.db/.sqlite: SQLite, else an Optuna journal; "
                   "default OUT/study.log); an existing study resumes")  # fmt: skip
    p.add_argument("--seed", type=cli_args.nonnegative_int, default=0, metavar="S",
                   help="sampler seed (default 0)")
    p.add_argument("--out", type=cli_args.output_dir, default=Path("tune-out"), metavar="DIR",
                   help="output folder (default tune-out)")
    cli_args.add_fmu_option(p)
    p.set_defaults(func=_run_tune)


def _base(args: argparse.Namespace, controller: str) -> Any:
    """The base settings: the file (its controller defaults to ``controller``) or none."""
    import tomllib

    from hha_experiments.settings import RunSettings, settings_from_mapping

    if args.settings is None:
        return RunSettings(controller=controller)
    try:
        data = tomllib.loads(args.settings.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"--settings {args.settings}: not a valid TOML file ({exc})") from None
    data.setdefault("controller", controller)
    if args.controller == "all":
        data["controller"] = controller
        if controller != "fsmc-eso":
            data.pop("reading", None)
    return settings_from_mapping(data, f"--settings {args.settings}")


def configs(args: argparse.Namespace) -> list[Any]:
    """The study definitions of the command line (one per controller), all checked
    before anything runs."""
    from hha_experiments.tune.space import (
        default_parameters,
        expand_parameters,
        parse_objectives,
    )
    from hha_experiments.tune.study import TuneConfig

    objectives = parse_objectives(_names(args.objectives))
    names = _CONTROLLERS if args.controller == "all" else (args.controller,)
    out = []
    for c in names:
        params = _names(args.params) if args.params is not None else default_parameters(c)
        if args.controller == "all" and args.params is not None:
            params = [p for p in params if _applies(p, c)]
        out.append(TuneConfig(c, expand_parameters(params, c), objectives, _base(args, c),
                              seed=args.seed, batch=args.batch, sampler=args.sampler))
    return out


def _applies(name: str, controller: str) -> bool:
    from hha_experiments.sweep.spec import PARAMETERS

    return name in PARAMETERS and controller in PARAMETERS[name].controllers


class TuneProgress:
    """The bar (a terminal) or one plain line per batch (otherwise), with the best value
    of each objective among the feasible trials so far."""

    def __init__(self, controller: str, total: int, batch: int) -> None:
        from hha_experiments.progress import ProgressBar

        self.bar = ProgressBar(controller, total, delay=0.0) if sys.stderr.isatty() else None
        self.controller, self.total, self.batch = controller, total, batch

    def __call__(self, state: Any) -> None:
        pairs = zip(state.config.objectives, state.best, strict=False)
        best = ", ".join(f"{o} {b:.3g}" for o, b in pairs) or "none feasible"
        note = f" {state.done}/{self.total}, {state.infeasible} infeasible; best: {best}"
        if self.bar is not None:
            self.bar.update(state.done, note)
        elif state.ran % self.batch == 0 or state.done >= self.total:
            elapsed = time.perf_counter() - state.started
            print(f"{self.controller}: trial{note} ({elapsed:.1f} s)", file=sys.stderr,
                  flush=True)  # fmt: skip

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _tune_one(config: Any, args: argparse.Namespace, fmu_path: Path, out: Path
              ) -> tuple[dict, list]:  # fmt: skip
    from hha_experiments.sweep.run import ClusterConfig
    from hha_experiments.tune.study import run_tune

    study = args.study or (args.out / "study.log")
    progress = TuneProgress(config.controller, args.trials, config.batch)
    start = time.perf_counter()
    try:
        outcome = run_tune(config, args.trials, study, fmu_path,
                           ClusterConfig(args.scheduler, args.workers), progress)  # fmt: skip
    finally:
        progress.close()
    return _write_outputs(config, outcome, out, time.perf_counter() - start)


def _write_outputs(config: Any, outcome: Any, out: Path, wall: float) -> tuple[dict, list]:
    from hha_experiments.tune import pareto
    from hha_experiments.tune.plots import plot_pareto

    points = pareto.trial_points(outcome, config)
    summary = pareto.summary(outcome, config, points, wall)
    best = summary["compromise"]
    written = [
        pareto.write_table(points, config, out / "trials.csv"),
        pareto.write_table([p for p in points if p["pareto"]], config, out / "pareto.csv"),
        plot_pareto(points, config.objectives,
                    f"hha tune --controller {config.controller}: {len(points)} trials, "
                    f"{summary['feasible']} feasible, {len(summary['pareto'])} on the Pareto "
                    "set (objectives: worst joint / the paper's gains)", out / "pareto.png",
                    best, outcome.default if outcome.default["parameters"] else None),
        pareto.write_summary(summary, out / "summary.json"),
    ]  # fmt: skip
    written += pareto.write_settings(points, config, out / "pareto")
    (out / "paper.toml").write_text(config.settings(config.paper_values()).to_toml())
    print(f"{config.controller}: {len(points)} trials ({outcome.ran} run now on "
          f"{outcome.workers or 'no'} workers, {wall:.1f} s), {summary['feasible']} feasible, "
          f"{len(summary['pareto'])} on the Pareto set")  # fmt: skip
    if best is not None:
        values = ", ".join(f"{o} {v:.3g}" for o, v in zip(config.objectives, best["values"],
                                                          strict=True))  # fmt: skip
        print(f"  best compromise: trial {best['trial']} ({values}; ratios to the paper's "
              f"gains), settings {out / 'pareto' / pareto.settings_name(best)}")  # fmt: skip
    print(f"  wrote {', '.join(str(p) for p in written[:4])} and {len(written) - 4} "
          f"settings files in {out / 'pareto'}")  # fmt: skip
    return summary, points


def _run_tune(args: argparse.Namespace) -> int:
    from fmu.select import describe_fmu, resolve_fmu

    studies = configs(args)  # every input checked before a cluster starts
    fmu_path = resolve_fmu(args.fmu)
    print(f"plant FMU: {describe_fmu(fmu_path)}", flush=True)
    start = time.perf_counter()
    summaries, points = {}, {}
    for config in studies:
        out = args.out / config.controller if args.controller == "all" else args.out
        summaries[config.controller], points[config.controller] = _tune_one(
            config, args, fmu_path, out
        )
    if args.controller == "all":
        reading = studies[-1].base.reading or _default_preset()
        _compare(args, summaries, points, reading, time.perf_counter() - start)
    return 0


def _default_preset() -> str:
    from hha_ctrl.fuzzy import DEFAULT_READING, DEFAULT_SHAPE

    return f"{DEFAULT_READING}/{DEFAULT_SHAPE}"


def _compare(args: argparse.Namespace, summaries: dict, points: dict, preset: str,
             wall: float) -> None:  # fmt: skip
    from hha_experiments.tune.compare import comparison_markdown, headline, operating_points
    from hha_experiments.tune.pareto import write_summary
    from hha_experiments.tune.plots import plot_comparison

    answer = headline(summaries, points["fsmc-eso"])
    marks = {n: {k: (v or {}).get("metrics") for k, v in operating_points(s).items()}
             for n, s in summaries.items()}  # fmt: skip
    plot_comparison(points, marks, args.out / "comparison.png")
    search = sum(s["search_seconds"] for s in summaries.values())
    data = {"answer": answer, "preset": preset, "trials_per_controller": args.trials,
            "command": " ".join(["hha", *sys.argv[1:]]) if sys.argv[1:2] == ["tune"] else "",
            "search_seconds": search, "call_seconds": wall,
            "summaries": {n: {k: s[k] for k in ("trials", "feasible", "reference",
                                                "compromise", "search_seconds")}
                          for n, s in summaries.items()}}  # fmt: skip
    write_summary(data, args.out / "comparison.json")
    each = ", ".join(f"{n} {s['search_seconds']:.0f} s" for n, s in summaries.items())
    text = (f"{args.trials} trials per controller, reading {preset}; the searches took "
            f"{search:.0f} s of wall time in all ({each}).\n\n"
            + comparison_markdown(summaries, answer))  # fmt: skip
    (args.out / "comparison.md").write_text(text)
    print(text, end="")
    print(f"wrote {args.out / 'comparison.json'}, {args.out / 'comparison.md'}, "
          f"{args.out / 'comparison.png'} ({wall:.1f} s in all)")
