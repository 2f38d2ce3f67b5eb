"""``hha simulate``, ``hha analyze`` and ``hha figures`` (standard library at import time)."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

CONTROLLERS = ("smc", "smc-eso", "fsmc-eso")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the controller subcommands to the ``hha`` parser."""
    sim = subparsers.add_parser(
        "simulate", help="co-simulate a controller with the HHA FMU and print metrics"
    )
    sim.add_argument(
        "--controller", choices=CONTROLLERS, default=None,
        help="controller (default fsmc-eso; with --ssp: the SSP's kind)",
    )  # fmt: skip
    sim.add_argument("--t-end", type=float, default=None,
                     help="end time, s (default 4; with --ssp: the SSP's stop time)")  # fmt: skip
    sim.add_argument("--step", type=float, default=None,
                     help="communication step, s (default 0.001; with --ssp: the "
                     "controller's sample_period)")  # fmt: skip
    sim.add_argument(
        "--ssp", type=Path, default=None, metavar="PATH",
        help="run this SSP (hha build-ssp) instead: Gauss-Seidel, controller FMU first, "
        "then the plant FMU",
    )  # fmt: skip
    sim.add_argument("--out", type=Path, default=None, help="write the run as CSV here")
    sim.add_argument("--fmu", type=Path, default=None, help="FMU file (default: build/HHA.fmu)")
    sim.add_argument(
        "--eso-bandwidths", type=float, nargs=3, metavar=("W1", "W2", "W3"), default=None,
        help="ESO bandwidths w0 per joint, rad/s (default: the paper's 80 60 60)",
    )  # fmt: skip
    sim.add_argument("--eso-discretization", choices=("euler", "zoh"), default="euler")
    sim.set_defaults(func=_run_simulate)

    ana = subparsers.add_parser(
        "analyze", help="linear analysis of the ESO and the sampled loop (python-control)"
    )
    ana.add_argument("--controller", choices=CONTROLLERS, default="fsmc-eso")
    ana.add_argument("--step", type=float, default=0.001, help="controller step, s")
    ana.add_argument(
        "--eso-bandwidths", type=float, nargs=3, metavar=("W1", "W2", "W3"), default=None
    )
    ana.add_argument("--eso-discretization", choices=("euler", "zoh"), default="euler")
    ana.add_argument("--out", type=Path, default=None, help="directory for Bode/pole PNGs")
    ana.set_defaults(func=_run_analyze)

    fig = subparsers.add_parser(
        "figures", help="the paper's Figs. 6-9 and the metrics table from FMU co-simulations"
    )
    fig.add_argument("--out", type=Path, default=Path("figures"), help="output directory")
    fig.add_argument("--t-end", type=float, default=4.0)
    fig.add_argument("--step", type=float, default=0.001)
    fig.add_argument("--fmu", type=Path, default=None)
    fig.set_defaults(func=_run_figures)


def _config(args: argparse.Namespace):
    from hha_ctrl.controllers import default_config
    from hha_ctrl.eso import EsoConfig

    cfg = default_config(args.controller)
    if getattr(cfg, "observer", None) is not None and (
        args.eso_bandwidths is not None or args.eso_discretization != "euler"
    ):
        import dataclasses

        bw = args.eso_bandwidths
        observer = (
            EsoConfig.from_bandwidths(tuple(bw), args.eso_discretization)
            if bw is not None
            else dataclasses.replace(cfg.observer, discretization=args.eso_discretization)
        )
        cfg = dataclasses.replace(cfg, observer=observer)
    elif args.eso_bandwidths is not None:
        raise ValueError(f"--eso-bandwidths: the {args.controller} controller has no observer")
    return cfg


class ProgressBar:
    """A plain stderr progress bar that appears once a run has taken more than ``delay`` s."""

    def __init__(self, label: str, total_steps: int, delay: float = 1.0) -> None:
        self.label, self.total, self.delay = label, max(total_steps, 1), delay
        self.start = time.monotonic()
        self.shown = False
        self.last = 0.0

    def __call__(self, record: object) -> None:
        n = record.n + 1  # type: ignore[attr-defined]
        now = time.monotonic()
        elapsed = now - self.start
        if elapsed < self.delay or (now - self.last < 0.2 and n < self.total):
            return None
        self.shown, self.last = True, now
        frac = min(n / self.total, 1.0)
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\r{self.label:9s} [{bar:<30s}] {100 * frac:5.1f}% {elapsed:5.1f} s")
        sys.stderr.flush()
        return None

    def close(self) -> None:
        """End the bar's line if it was shown."""
        if self.shown:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _run_simulate(args: argparse.Namespace) -> int:
    if args.ssp is not None:
        return _run_simulate_ssp(args)
    args.controller = args.controller or "fsmc-eso"
    args.t_end = 4.0 if args.t_end is None else args.t_end
    args.step = 0.001 if args.step is None else args.step
    from hha_ctrl.controllers import SlidingModeController
    from hha_ctrl.cosim import CosimConfig, run_cosimulation
    from hha_ctrl.figures import summary_lines
    from hha_ctrl.metrics import joint_metrics

    try:
        cosim = CosimConfig(t_end=args.t_end, step=args.step, fmu_path=args.fmu)
        controller = SlidingModeController(_config(args), step=args.step)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    bar = ProgressBar(args.controller, cosim.n_steps or 0)
    try:
        result = run_cosimulation(controller, cosim, hook=bar)
    finally:
        bar.close()
    if args.out is not None:
        print(f"wrote {result.to_csv(args.out)}")
    print(f"{args.controller}: {result.message} ({len(result.data)} rows)")
    if len(result.data) >= 2:
        for line in summary_lines(joint_metrics(result.data, args.controller)):
            print(line)
    return 0 if result.completed else 1


def _run_simulate_ssp(args: argparse.Namespace) -> int:
    from hha_ctrl.figures import summary_lines
    from hha_ctrl.metrics import joint_metrics
    from hha_ctrl.ssp_master import SspRun, run_ssp

    unsupported = [flag for flag, value in (("--fmu", args.fmu), ("--eso-bandwidths",
                   args.eso_bandwidths)) if value is not None]  # fmt: skip
    if args.eso_discretization != "euler":
        unsupported.append("--eso-discretization")
    if unsupported:
        print(f"error: {', '.join(unsupported)} cannot be combined with --ssp (set the "
              "parameters in the SSP)", file=sys.stderr)  # fmt: skip
        return 2
    try:
        run = SspRun(controller=args.controller, t_end=args.t_end, step=args.step)
        steps = round((args.t_end or 4.0) / (args.step or 0.001))
        bar = ProgressBar(args.controller or "ssp", steps)
        try:
            result = run_ssp(args.ssp, run, hook=bar)
        finally:
            bar.close()
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.out is not None:
        print(f"wrote {result.to_csv(args.out)}")
    print(f"{result.controller} ({args.ssp}): {result.message} ({len(result.data)} rows)")
    if len(result.data) >= 2:
        for line in summary_lines(joint_metrics(result.data, result.controller)):
            print(line)
    return 0 if result.completed else 1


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
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(format_report(results, args.controller), end="")
    if args.out is not None:
        print(f"wrote {plot_bode(results, args.out / f'{args.controller}_eso_bode.png')}")
        print(f"wrote {plot_poles(results, args.out / f'{args.controller}_poles.png')}")
    return 0


def _run_figures(args: argparse.Namespace) -> int:
    from hha_ctrl.cosim import CosimConfig
    from hha_ctrl.figures import make_figures, run_paper_scenario

    try:
        cosim = CosimConfig(t_end=args.t_end, step=args.step, fmu_path=args.fmu)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    bars: list[ProgressBar] = []

    def factory(name: str) -> ProgressBar:
        if bars:
            bars[-1].close()
        bars.append(ProgressBar(name, cosim.n_steps or 0))
        return bars[-1]

    try:
        runs = run_paper_scenario(cosim, factory)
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
