"""What a finished study yields: its trial table, the Pareto set, the best compromise and
each Pareto point's settings file.

A *point* is one JSON-ready dict per trial: number, feasibility, status, objective values,
parameter values, per-joint metrics and the settings of the run. The Pareto set is
Optuna's ``study.best_trials`` (feasible, non-dominated). The *best compromise* is the
Pareto point whose worst objective is smallest: every objective is a ratio to the paper's
gains (:mod:`hha_experiments.tune.space`), so it is the point that improves on the paper's
gains most evenly (a tie goes to the lower trial number).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hha_experiments.sweep.table import METRIC_FIELDS
from hha_experiments.tune.study import CONSTRAINTS, TuneConfig, TuneOutcome


def trial_points(outcome: TuneOutcome, config: TuneConfig) -> list[dict[str, Any]]:
    """Every finished trial as a point, in trial order."""
    import optuna

    pareto = {t.number for t in outcome.study.best_trials}
    out = []
    for t in outcome.study.get_trials(states=(optuna.trial.TrialState.COMPLETE,)):
        values = config.values(t.params)
        out.append({
            "trial": t.number, "pareto": t.number in pareto, "feasible": t.user_attrs["feasible"],
            "status": t.user_attrs["status"], "message": t.user_attrs["message"],
            "values": list(t.values), "parameters": {n: t.params[n] for n in config.parameters},
            "constraints": list(t.user_attrs["constraints"]), "metrics": t.user_attrs["metrics"],
            "case_id": t.user_attrs["case_id"], "settings": config.settings(values).mapping(),
        })  # fmt: skip
    return out


def compromise(points: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    """The best compromise of the Pareto points (see the module docstring), None if none."""
    pareto = [p for p in points if p["pareto"]]
    if not pareto:
        return None
    return min(pareto, key=lambda p: (max(p["values"]), p["trial"]))


def _columns(config: TuneConfig) -> list[str]:
    metric_cols = [f"{f}_{j}" for f in METRIC_FIELDS for j in (1, 2, 3)]
    return ["trial", "pareto", "feasible", "status", *config.objectives, *CONSTRAINTS,
            *config.parameters, *metric_cols, "case_id", "settings_file", "message"]  # fmt: skip


def _cell(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return repr(value)
    return "" if value is None else str(value)


def write_table(points: Sequence[dict[str, Any]], config: TuneConfig, path: Path) -> Path:
    """The points as CSV (floats as ``repr``: they read back exactly; objectives are
    ratios to the paper's gains, metrics in SI units, per joint ``<metric>_<joint>``)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    columns = _columns(config)
    with path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(columns)
        for p in points:
            row: dict[str, Any] = {k: p[k] for k in ("trial", "pareto", "feasible", "status",
                                                     "case_id", "message")}  # fmt: skip
            row |= dict(zip(config.objectives, p["values"], strict=True))
            row |= dict(zip(CONSTRAINTS, p["constraints"], strict=True))
            row |= p["parameters"]
            for field_name in METRIC_FIELDS:
                for j in (1, 2, 3):
                    m = p["metrics"]
                    row[f"{field_name}_{j}"] = m[field_name][j - 1] if m else None
            row["settings_file"] = settings_name(p) if p["pareto"] else ""
            writer.writerow([_cell(row.get(c)) for c in columns])
    return path


def settings_name(point: dict[str, Any]) -> str:
    """The file name of a point's settings: ``trial-0042.toml``."""
    return f"trial-{point['trial']:04d}.toml"


def write_settings(points: Sequence[dict[str, Any]], config: TuneConfig, folder: Path
                   ) -> list[Path]:  # fmt: skip
    """Each Pareto point's settings as a TOML file in ``folder`` (old trial files there
    are removed first: the folder holds the current Pareto set alone)."""
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("trial-*.toml"):
        old.unlink()
    out = []
    for p in points:
        if not p["pareto"]:
            continue
        settings = config.settings(config.values(p["parameters"]))
        head = (f"# hha tune: {config.controller} trial {p['trial']} (Pareto); "
                + ", ".join(f"{o} {v:.4g}" for o, v in zip(config.objectives, p["values"],
                                                             strict=True))
                + " (ratios to the paper's gains, worst joint)\n")  # fmt: skip
        path = folder / settings_name(p)
        path.write_text(head + settings.to_toml(), encoding="utf-8")
        out.append(path)
    return out


def summary(outcome: TuneOutcome, config: TuneConfig, points: Sequence[dict[str, Any]],
            wall_seconds: float) -> dict[str, Any]:  # fmt: skip
    """The study as one JSON-ready dict: definition, reference, default, counts, the
    Pareto points, the best compromise, times."""
    return {
        "definition": config.definition(outcome.study.user_attrs["definition"]["fmu_sha256"]),
        "objectives_are": "worst joint's metric / the paper's gains' metric on the same joint",
        "trials": len(points), "feasible": sum(p["feasible"] for p in points),
        "reference": outcome.reference, "default": outcome.default,
        "pareto": [p for p in points if p["pareto"]],
        "compromise": compromise(points),
        "ran": outcome.ran, "workers": outcome.workers,
        "run_seconds": outcome.run_seconds, "search_seconds": outcome.search_seconds,
        "wall_seconds": wall_seconds,
    }  # fmt: skip


def write_summary(data: dict[str, Any], path: Path) -> Path:
    """The summary as JSON (no nan/inf: they become null)."""
    path.write_text(json.dumps(_jsonable(data), indent=1, allow_nan=False) + "\n")
    return path


def _jsonable(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return value
