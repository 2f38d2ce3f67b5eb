"""``hha simulate``, ``hha analyze``, ``hha figures`` and ``hha bench``.

Standard library only at import time (``hha --help`` stays fast); the handlers import
what they need. The FMU is chosen here, once, with :func:`fmu.select.resolve_fmu` and
passed down; controller settings become ``NAME=VALUE`` overrides
(:func:`hha_ctrl.config.apply_overrides`).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from hha_cli import args as cli_args
from hha_cli.messages import refuse
from hha_vocabulary import CONTROLLER_NAMES

#: The fuzzy presets for ``--reading`` help texts: typed here, not imported from
#: hha_ctrl.fuzzy (numpy), so that ``hha --help`` stays fast; a test holds it to
#: hha_ctrl.fuzzy.reading_names(), SHAPES and the defaults.
READINGS_HELP = (
    "readings tens, literal, split-m2, split-m50; shapes neighbour, equal; "
    "default split-m2/equal"
)
_DISCRETIZATION_HELP = (
    "how the ESO is discretized: euler (forward Euler, the paper's) or zoh (exact "
    "zero-order hold); default euler"
)
_BENCH_FMU_HELP = (
    "the HHA FMU of items 2 and 5: 'python' (default: build/HHA.fmu, whose keys the JSON "
    "keeps), 'native' or an FMU file; the native FMUs are measured in item 8 anyway"
)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the controller subcommands to the ``hha`` parser."""
    _register_simulate(subparsers)
    _register_others(subparsers)


class _RenamedOption(argparse.Action):
    """An option's old spelling: refused with one line that names the new one."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: object, option_string: str | None = None) -> None:  # fmt: skip
        parser.error(f"{option_string} is now {self.const} (the settings' eso_bandwidth1..3)")


def _add_eso_options(parser: argparse.ArgumentParser) -> None:
    """``--eso-bandwidth W1 W2 W3`` and ``--eso-discretization`` (simulate, analyze); the
    old ``--eso-bandwidths`` is refused with the new name."""
    parser.add_argument(
        "--eso-bandwidth", type=cli_args.positive_float, nargs=3, metavar=("W1", "W2", "W3"),
        default=None, help="ESO bandwidth w0 per joint, rad/s (default: the paper's 80 60 60)",
    )  # fmt: skip
    parser.add_argument(
        "--eso-bandwidths", action=_RenamedOption, nargs="*", type=cli_args.nonempty,
        const="--eso-bandwidth", default=argparse.SUPPRESS, help=argparse.SUPPRESS,
    )  # fmt: skip
    parser.add_argument("--eso-discretization", choices=("euler", "zoh"), default="euler",
                        help=_DISCRETIZATION_HELP)  # fmt: skip


def _register_simulate(subparsers: argparse._SubParsersAction) -> None:
    sim = subparsers.add_parser(
        "simulate", help="co-simulate a controller with the HHA FMU and print metrics"
    )
    sim.add_argument(
        "--controller", choices=CONTROLLER_NAMES, default=None,
        help="controller (default fsmc-eso; with --ssp: the SSP's kind)",
    )  # fmt: skip
    sim.add_argument("--t-end", type=cli_args.positive_float, default=None, metavar="T",
                     help="end time, s (default 4; with --ssp: the SSP's stop time)")  # fmt: skip
    sim.add_argument("--step", type=cli_args.positive_float, default=None, metavar="H",
                     help="communication step, s (default 0.001; with --ssp: the "
                     "controller's sample_period)")  # fmt: skip
    sim.add_argument(
        "--ssp", type=cli_args.input_file, default=None, metavar="PATH",
        help="run this SSP (hha build-ssp) instead: Gauss-Seidel, controller FMU first, "
        "then the plant FMU",
    )  # fmt: skip
    sim.add_argument("--out", type=cli_args.output_file, default=None, metavar="CSV",
                     help="write the run as CSV here")  # fmt: skip
    cli_args.add_fmu_option(sim)
    _add_eso_options(sim)
    cli_args.add_settings_option(
        sim,
        "a settings file (TOML; keys: controller, reading, t_end, step and the names of "
        "`hha sweep params`), e.g. saved by the dashboard",
    )
    sim.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE", dest="set_values",
        type=cli_args.nonempty,
        help="one setting (the settings file's names; repeatable; after --settings and the "
        "other options)",
    )  # fmt: skip
    cli_args.add_reading_option(
        sim,
        f"fuzzy preset of Fig. 5(c) for fsmc-eso ({READINGS_HELP})",
    )
    sim.add_argument(
        "--engine", choices=("fmu", "compiled"), default="fmu",
        help="fmu (default): co-simulate through the plant FMU; compiled: the same loop as "
        "one C call (hha build-core), bit for bit the native FMU's rows, for quick runs",
    )  # fmt: skip
    sim.set_defaults(func=_run_simulate)


def _register_others(subparsers: argparse._SubParsersAction) -> None:

    ana = subparsers.add_parser(
        "analyze", help="linear analysis of the ESO and the sampled loop (python-control)"
    )
    ana.add_argument("--controller", choices=CONTROLLER_NAMES, default="fsmc-eso",
                     help="controller to analyse (default fsmc-eso)")  # fmt: skip
    ana.add_argument("--step", type=cli_args.positive_float, default=0.001, metavar="H",
                     help="controller step, s (default 0.001)")  # fmt: skip
    _add_eso_options(ana)
    ana.add_argument("--out", type=cli_args.output_dir, default=None, metavar="DIR",
                     help="directory for Bode/pole PNGs")  # fmt: skip
    ana.set_defaults(func=_run_analyze)

    _register_figures(subparsers)

    bench = subparsers.add_parser(
        "bench",
        help="time the FMU floor, the plant, controllers, full loops and the fuzzy scheduler; "
        "check accuracy against a DOP853 reference",
    )
    bench.add_argument("--quick", action="store_true", help="short runs (CI: keeps it alive)")
    bench.add_argument(
        "--json", type=cli_args.output_file, default=None, metavar="PATH",
        help="also write the figures as JSON",
    )
    cli_args.add_fmu_option(bench, default="python", help=_BENCH_FMU_HELP)
    bench.set_defaults(func=_run_bench)


def _register_figures(subparsers: argparse._SubParsersAction) -> None:
    fig = subparsers.add_parser(
        "figures", help="the paper's Figs. 6-9 and the metrics table from FMU co-simulations"
    )
    fig.add_argument("--out", type=cli_args.output_dir, default=Path("figures"), metavar="DIR",
                     help="output directory (default figures)")  # fmt: skip
    fig.add_argument("--t-end", type=cli_args.positive_float, default=4.0, metavar="T",
                     help="end time of each run, s (default 4, the paper's)")  # fmt: skip
    fig.add_argument("--step", type=cli_args.positive_float, default=0.001, metavar="H",
                     help="communication = controller step, s (default 0.001)")  # fmt: skip
    cli_args.add_fmu_option(fig)
    cli_args.add_reading_option(
        fig,
        "FSMC-ESO's fuzzy preset of Fig. 5(c) (default: hha_ctrl.fuzzy's default, "
        "split-m2/equal; hha claims scores them all)",
    )
    fig.set_defaults(func=_run_figures)


def _overrides(args: argparse.Namespace) -> dict[str, object]:
    """The controller options as ``NAME=VALUE`` overrides (hha_ctrl.config.OVERRIDES)."""
    overrides: dict[str, object] = {}
    if args.eso_discretization != "euler":
        overrides["eso_discretization"] = args.eso_discretization
    if args.eso_bandwidth is not None:
        overrides.update({f"eso_bandwidth{j}": w for j, w in enumerate(args.eso_bandwidth, 1)})
    return overrides


def _config(args: argparse.Namespace):
    from hha_ctrl.config import apply_overrides, default_config

    return apply_overrides(default_config(args.controller), _overrides(args))


def _simulate_settings(args: argparse.Namespace):
    """The run's settings: the file, then the options, then the ``--set`` pairs."""
    from hha_experiments.settings import load_settings, merged_settings, parse_set_option

    base = load_settings(args.settings) if args.settings is not None else None
    pairs: list[tuple[str, object]] = [
        (key, value)
        for key, value in (("controller", args.controller), ("t_end", args.t_end),
                           ("step", args.step), ("reading", args.reading))
        if value is not None
    ]  # fmt: skip
    if args.eso_bandwidth is not None:
        pairs += [(f"eso_bandwidth{j}", w) for j, w in enumerate(args.eso_bandwidth, 1)]
    pairs += [parse_set_option(text) for text in args.set_values]
    return merged_settings(base, pairs)


def _check_budget(
    args: argparse.Namespace, t_end: float, step: float, runs: int = 1, csv: bool = True
) -> None:
    """Refuse (ValueError naming the option) ``runs`` runs held at once that would not fit
    in memory or, with ``csv`` and ``--out``, a CSV that would not fit on disk
    (:func:`hha_experiments.budget.check_run`)."""
    from hha_experiments.budget import check_run

    option = "--t-end" if getattr(args, "t_end", None) is not None else "t_end"
    out = args.out if csv else None
    check_run(t_end, step, runs=runs, out=out, option=option)


def _run_simulate(args: argparse.Namespace) -> int:
    if args.ssp is not None:
        return _run_simulate_ssp(args)
    from fmu.select import describe_fmu, resolve_fmu
    from hha_ctrl.config import apply_overrides
    from hha_ctrl.controllers import SlidingModeController
    from hha_ctrl.native import describe_cores
    from hha_experiments.cosim import run_cosimulation
    from hha_experiments.progress import ProgressBar

    try:
        settings = _simulate_settings(args)
        args.controller, args.step = settings.controller, settings.step
        cosim = settings.cosim_config()
        _check_budget(args, settings.t_end, settings.step)
        config = settings.controller_config()
        if args.eso_discretization != "euler":
            config = apply_overrides(config, {"eso_discretization": args.eso_discretization})
        controller = SlidingModeController(config, step=args.step)
        if args.engine == "compiled":
            return _simulate_compiled(args, settings, controller, cosim)
        fmu_path = resolve_fmu(args.fmu)
    except ValueError as exc:
        return refuse(exc)
    if settings.left_out:
        print(settings.left_out_note(), flush=True)
    print(f"plant FMU: {describe_fmu(fmu_path)}", flush=True)
    print(f"controller core: {describe_cores(controller.cores)}", flush=True)
    bar = ProgressBar(args.controller, cosim.n_steps or 0)
    try:
        result = run_cosimulation(fmu_path, controller, cosim, observer=bar)
    finally:
        bar.close()
    return _report_run(result, args.controller, args.controller, args.out)


def _simulate_compiled(args: argparse.Namespace, settings: Any, controller: Any, cosim: Any) -> int:
    """``hha simulate --engine compiled``: the run as one call of the compiled loop
    (hha_experiments.engine); ValueError (refused by the caller) when it cannot run it."""
    import time

    from hha_experiments.engine import engine_problem, run_controller

    problem = engine_problem()
    if problem is not None:
        raise ValueError(f"--engine compiled: {problem}")
    if args.fmu is not None:
        raise ValueError("--fmu cannot be combined with --engine compiled (it runs no FMU)")
    if settings.left_out:
        print(settings.left_out_note(), flush=True)
    print("engine: compiled (hha_experiments/c/hha_loop.c: the plant and the law in C)")
    start = time.perf_counter()
    result = run_controller(
        controller, cosim, fuzzy_scale=float(settings.parameters.get("fuzzy_scale", 1.0))
    ).result
    print(f"ran {cosim.n_steps} steps in {time.perf_counter() - start:.3f} s", flush=True)
    return _report_run(result, args.controller, args.controller, args.out)


def _run_simulate_ssp(args: argparse.Namespace) -> int:
    from hha_experiments.progress import ProgressBar
    from hha_experiments.ssp_master import SspRun, run_ssp

    unsupported = [flag for flag, value in (("--fmu", args.fmu), ("--eso-bandwidth",
                   args.eso_bandwidth), ("--settings", args.settings), ("--reading",
                   args.reading)) if value is not None]  # fmt: skip
    if args.set_values:
        unsupported.append("--set")
    if args.eso_discretization != "euler":
        unsupported.append("--eso-discretization")
    if args.engine != "fmu":
        unsupported.append("--engine")
    if unsupported:
        print(f"error: {', '.join(unsupported)} cannot be combined with --ssp (set the "
              "parameters in the SSP)", file=sys.stderr)  # fmt: skip
        return 2
    try:
        run = SspRun(controller=args.controller, t_end=args.t_end, step=args.step)
        _check_budget(args, args.t_end or 4.0, args.step or 0.001)
        steps = round((args.t_end or 4.0) / (args.step or 0.001))
        bar = ProgressBar(args.controller or "ssp", steps)
        try:
            result = run_ssp(args.ssp, run, hook=bar)
        finally:
            bar.close()
    except ValueError as exc:
        return refuse(exc)
    label = f"{result.controller} ({args.ssp})"
    return _report_run(result, label, result.controller, args.out, _nominal_is_the_arm(args.ssp))


def _report_run(
    result: Any, label: str, controller: str, out: Path | None, arm: bool = True
) -> int:
    """Write the run's CSV (when asked), print its outcome and metrics (the ESO estimate's
    error only when the nominal model is the HHA ``arm``); the exit status."""
    from hha_experiments.figures import summary_lines
    from hha_experiments.metrics import joint_metrics

    if out is not None:
        print(f"wrote {result.to_csv(out)}")
    print(f"{label}: {result.message} ({len(result.data)} rows)")
    if len(result.data) >= 2:
        t_end = float(result.data["time"][-1])
        for line in summary_lines(joint_metrics(result.data, controller), t_end, arm):
            print(line)
    return 0 if result.completed else 1


def _nominal_is_the_arm(ssp: Path) -> bool:
    """Whether the SSP's controller models the HHA arm (its ``nominal_model`` is not 2,
    the demo plant's mass-damper-load joints)."""
    from fmpy.ssp.ssd import read_ssd

    from hha_experiments.ssp_master import ssd_parameters

    values = ssd_parameters(read_ssd(str(ssp)))
    return all(int(v) != 2 for k, v in values.items() if k.endswith(".nominal_model"))


def _run_analyze(args: argparse.Namespace) -> int:
    import warnings

    from hha_ctrl.analysis import analyze, format_report, plot_bode, plot_poles
    from hha_ctrl.controllers import validate_step

    try:
        if not (math.isfinite(args.step) and args.step > 0):
            raise ValueError(f"--step must be a finite number > 0 s, got {args.step}")
        cfg = _config(args)
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            try:
                validate_step(cfg, args.step)
            except ValueError as exc:
                print(f"warning: {exc}", file=sys.stderr)
        results = analyze(cfg, args.step)
    except ValueError as exc:
        return refuse(exc)
    print(format_report(results, args.controller), end="")
    if args.out is not None:
        print(f"wrote {plot_bode(results, args.out / f'{args.controller}_eso_bode.png')}")
        print(f"wrote {plot_poles(results, args.out / f'{args.controller}_poles.png')}")
    return 0


def _run_figures(args: argparse.Namespace) -> int:
    from fmu.select import describe_fmu, resolve_fmu
    from hha_ctrl.fuzzy import FuzzySchedulerConfig, parse_preset
    from hha_experiments.cosim import CosimConfig
    from hha_experiments.figures import make_figures, run_paper_scenario
    from hha_experiments.progress import ProgressBar

    try:
        cosim = CosimConfig(t_end=args.t_end, step=args.step)
        _check_budget(args, args.t_end, args.step, runs=3, csv=False)  # three runs kept
        fuzzy = None if args.reading is None else FuzzySchedulerConfig.from_reading(
            *parse_preset(args.reading))  # fmt: skip
        fmu_path = resolve_fmu(args.fmu)
    except ValueError as exc:
        return refuse(exc)
    print(f"plant FMU: {describe_fmu(fmu_path)}", flush=True)
    bars: list[ProgressBar] = []

    def factory(name: str) -> ProgressBar:
        if bars:
            bars[-1].close()
        bars.append(ProgressBar(name, cosim.n_steps or 0))
        return bars[-1]

    try:
        runs = run_paper_scenario(fmu_path, cosim, factory, fuzzy)
    finally:
        if bars:
            bars[-1].close()
    for name, r in runs.items():
        if not r.completed:
            print(f"{name}: {r.message}", file=sys.stderr)
    figs = make_figures(args.out, runs)
    for p in figs.paths:
        print(f"wrote {p}")
    return 0


def _run_bench(args: argparse.Namespace) -> int:
    from fmu.select import resolve_fmu
    from hha_experiments.bench import BenchSettings, format_report, run_benchmark, write_json

    try:
        fmu_path = resolve_fmu(args.fmu)
    except ValueError as exc:
        return refuse(exc)
    settings = BenchSettings.quick() if args.quick else BenchSettings()

    def say(label: str) -> None:
        print(f"[bench] {label}", file=sys.stderr, flush=True)

    report = run_benchmark(fmu_path, settings, progress=say)
    print(format_report(report))
    if args.json is not None:
        print(f"wrote {write_json(report, args.json)}")
    return 0
