"""``hha claims``: the scorecard of the paper's claims per reading of Fig. 5(c).

Standard library only at import time; the handler imports the study.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from hha_cli import args as cli_args
from hha_cli.messages import refuse


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``hha claims`` to the ``hha`` parser."""
    p = subparsers.add_parser(
        "claims",
        help="score the paper's claims for each reading of Fig. 5(c) (scorecard, sampling "
        "study, boundary-layer column)",
    )
    p.add_argument("--reading", type=cli_args.nonempty, default="all", metavar="NAME|all",
                   help="a reading (both shapes), READING/SHAPE, or all (default)")  # fmt: skip
    p.add_argument("--step", type=cli_args.positive_float, nargs="+", default=[0.001], metavar="H",
                   help="communication = controller steps, s; the scorecard is scored at the "
                   "first, the sampling study covers all (default 0.001; the study: "
                   "0.001 0.0005 0.0002 0.0001)")  # fmt: skip
    p.add_argument("--boundary-layer", type=cli_args.nonnegative_float, default=None, metavar="PHI",
                   help="phi of the boundary-layer column, m/s (default 0.03 = K x 1 mm; "
                   "0: no column)")  # fmt: skip
    p.add_argument("--jobs", type=cli_args.positive_int, default=2, metavar="N",
                   help="worker processes (default 2)")  # fmt: skip
    cli_args.add_fmu_option(p)
    p.add_argument("--json", type=cli_args.output_file, default=None, metavar="PATH",
                   help="write the scorecard as JSON")  # fmt: skip
    p.add_argument("--markdown", type=cli_args.output_file, default=None, metavar="PATH",
                   help="write the scorecard and sampling tables as Markdown")  # fmt: skip
    p.add_argument("--readme", type=cli_args.input_file, default=None, metavar="PATH",
                   help="replace the scorecard block of this README with the tables")  # fmt: skip
    p.add_argument("--figures", type=cli_args.output_dir, default=None, metavar="DIR",
                   help="write claims_gains.png (needs runs) and claims_sampling.png "
                   "here")  # fmt: skip
    p.add_argument("--tuned", type=cli_args.input_file, default=None, metavar="PATH",
                   help="add the tuned-gains column from hha tune --controller all's "
                   "comparison.json (e.g. docs/tune/comparison.json)")  # fmt: skip
    p.add_argument("--from-json", type=cli_args.input_file, default=None, metavar="PATH",
                   help="do not run: make the tables (and the sampling figure) from this "
                   "JSON")  # fmt: skip
    p.set_defaults(func=_run_claims)


def _settings(args: argparse.Namespace):
    from hha_experiments.claims import BOUNDARY_LAYER, StudySettings, select_presets

    phi = BOUNDARY_LAYER if args.boundary_layer is None else args.boundary_layer
    return StudySettings(presets=select_presets(args.reading), steps=tuple(args.step),
                         boundary_layer=phi, jobs=args.jobs)  # fmt: skip


def _load_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"cannot read {path}: {exc}") from exc


def _load(path: Path) -> dict[str, Any]:
    try:
        study = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"cannot read the scorecard JSON {path}: {exc}") from exc
    if not isinstance(study, dict) or "readings" not in study or "default" not in study:
        raise ValueError(f"{path} is not a scorecard JSON (no 'default' and 'readings')")
    return study


def _run(args: argparse.Namespace) -> tuple[dict[str, Any], dict[str, Any]]:
    from fmu.select import default_choice, resolve_fmu
    from hha_experiments.budget import check_run
    from hha_experiments.claims import run_study
    from hha_experiments.progress import ProgressBar

    settings = _settings(args)
    check_run(4.0, min(settings.steps), runs=settings.jobs, option="--step")
    fmu_path = resolve_fmu(args.fmu)
    bar = ProgressBar("claims", len(settings.specs()), delay=0.0)
    def progress(done: int, _total: int, label: str) -> None:
        bar.update(done, f" {label:<32s}")

    try:
        return run_study(fmu_path, settings, args.fmu or default_choice(), progress=progress)
    finally:
        bar.close()


def _summary(study: dict[str, Any]) -> list[str]:
    lines = []
    for r in study["readings"]:
        verdicts = ", ".join(f"{k} {'yes' if c['holds'] else 'no'}" for k, c in r["claims"].items())
        lines.append(f"{r['preset']:20s} {r['held']}/{len(r['claims'])} held: {verdicts}")
    lines.append(f"default: {study['default']} ({study['default_rule']})")
    return lines


def _write(args: argparse.Namespace, study: dict[str, Any], series: dict[str, Any]) -> None:
    from hha_experiments.claims_report import (
        plot_gains,
        plot_sampling,
        readme_block,
        replace_block,
    )

    if args.json is not None:
        args.json.write_text(json.dumps(study, indent=1, allow_nan=False) + "\n")
        print(f"wrote {args.json}")
    if args.markdown is not None:
        args.markdown.write_text(readme_block(study) + "\n")
        print(f"wrote {args.markdown}")
    if args.readme is not None:
        args.readme.write_text(replace_block(args.readme.read_text(), readme_block(study)))
        print(f"wrote {args.readme}")
    if args.figures is not None:
        args.figures.mkdir(parents=True, exist_ok=True)
        if series:
            print(f"wrote {plot_gains(series, study, args.figures / 'claims_gains.png')}")
        if len(study["sampling"]["steps"]) > 1:
            print(f"wrote {plot_sampling(study, args.figures / 'claims_sampling.png')}")


def _run_options(args: argparse.Namespace) -> list[str]:
    """The run options given with --from-json (which does not run)."""
    given = [("--reading", args.reading != "all"), ("--step", args.step != [0.001]),
             ("--boundary-layer", args.boundary_layer is not None), ("--jobs", args.jobs != 2),
             ("--fmu", args.fmu is not None)]  # fmt: skip
    return [name for name, on in given if on]


def _run_claims(args: argparse.Namespace) -> int:
    try:
        if args.from_json is not None and _run_options(args):
            raise ValueError(f"--from-json does not run, so {', '.join(_run_options(args))} "
                             "would be ignored: drop them or drop --from-json")  # fmt: skip
        if args.from_json is not None:
            study, series = _load(args.from_json), {}
        else:
            study, series = _run(args)
        if args.tuned is not None:
            from hha_experiments.claims import tuned_entry

            study["tuned"] = tuned_entry(_load_json(args.tuned), str(args.tuned))
        for line in _summary(study):
            print(line)
        _write(args, study, series)
    except (ValueError, OSError) as exc:
        return refuse(exc)
    return 0
