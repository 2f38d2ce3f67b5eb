"""``hha dashboard``: the live viser dashboard (standard library at import time)."""

from __future__ import annotations

import argparse
import faulthandler
import sys
import time

from hha_cli import args as cli_args
from hha_cli.messages import refuse


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``dashboard`` subcommand to the ``hha`` parser."""
    dash = subparsers.add_parser(
        "dashboard",
        help="live 3D view, traces and gain tuning of the co-simulated arm in the browser",
    )
    dash.add_argument(
        "--host", type=cli_args.nonempty, default="127.0.0.1",
        help="interface to listen on (default 127.0.0.1: this machine only; any other "
        "address is warned about, the dashboard has no authentication: use an SSH tunnel)",
    )  # fmt: skip
    dash.add_argument(
        "--port", type=cli_args.port, default=8080,
        help="TCP port (default 8080); a port in use is refused, not replaced",
    )  # fmt: skip
    cli_args.add_fmu_option(dash)
    dash.add_argument(
        "--duration", type=cli_args.positive_float, default=None, metavar="SECONDS",
        help="stop after this many wall-clock seconds (default: until Ctrl-C)",
    )  # fmt: skip
    cli_args.add_settings_option(
        dash,
        "start from this settings file (TOML, as `hha simulate --settings`; its step "
        "becomes the dashboard's)",
    )
    dash.add_argument(
        "--pareto", type=cli_args.input_dir, default=None, metavar="DIR",
        help="a folder of settings files (hha tune's OUT/pareto) offered in a dropdown that "
        "loads the chosen one into the running simulation",
    )  # fmt: skip
    dash.add_argument("--pixel-ratio", type=cli_args.pixel_ratio, metavar="RATIO",
                      help=PIXEL_RATIO_HELP)  # fmt: skip
    dash.set_defaults(func=_run_dashboard)



def _run_dashboard(args: argparse.Namespace) -> int:
    print("preparing the HHA FMU ...", flush=True)
    from fmu.select import describe_fmu, resolve_fmu

    try:
        fmu_path = resolve_fmu(args.fmu)
    except ValueError as exc:
        return refuse(exc)
    from dashboard.startup import PortBusyError, exposure_warning, fmu_problem

    problem = fmu_problem(fmu_path)
    if problem is not None:
        print(f"error: --fmu: {problem}", file=sys.stderr)
        return 2
    print(f"plant FMU: {describe_fmu(fmu_path)}", flush=True)
    from dashboard.app import Dashboard, DashboardConfig
    from dashboard.settings import DashboardSettings, from_run_settings
    from dashboard.sim_thread import SimulationConfig
    from hha_experiments.settings import RunSettings, load_settings

    run = load_settings(args.settings) if args.settings is not None else RunSettings()
    if run.left_out:
        print(run.left_out_note(), flush=True)
    initial = DashboardSettings(**from_run_settings(run)) if args.settings else DashboardSettings()
    config = DashboardConfig(
        host=args.host, port=args.port, initial=initial,
        simulation=SimulationConfig(fmu_path=fmu_path, step=run.step), pareto_dir=args.pareto,
        pixel_ratio=args.pixel_ratio,
    )  # fmt: skip
    warning = exposure_warning(args.host, args.port)
    if warning is not None:
        print(warning, file=sys.stderr, flush=True)
    try:
        dashboard = Dashboard(config)
    except PortBusyError as exc:
        print(f"error: --port {args.port}: {exc}", file=sys.stderr)
        return 2
    dashboard.start()
    print(f"HHA dashboard running at {dashboard.url} (Ctrl-C to stop)", flush=True)
    try:
        deadline = None if args.duration is None else time.monotonic() + args.duration
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.2)
    finally:
        # a stop that takes longer than this shows where each thread is (on stderr)
        faulthandler.dump_traceback_later(STOP_REPORT_AFTER)
        dashboard.stop()
    return 0


#: Seconds after a stop request (Ctrl-C, SIGTERM) at which a stop still under way prints
#: every thread's stack: a hang says where it is.
STOP_REPORT_AFTER = 20.0

#: ``--pixel-ratio``'s help.
PIXEL_RATIO_HELP = (
    "canvas pixels per CSS pixel of the 3D view, 0.1 to 4, carried by the printed address "
    "(default: the browser's, lowered to 3/4 while frames are slow; a browser without a GPU "
    "switches itself to 0.5, a quarter of the pixels); give 1 for a crisp view in any browser"
)
