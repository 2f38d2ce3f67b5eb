"""Plots of a sweep's results table (:mod:`hha_experiments.sweep`): one panel per controller.

* :func:`plot_metric_vs_parameter`: the worst joint's RMS error (or chattering index)
  of every completed case against one swept parameter; where the parameter takes few
  values (a grid axis) the median over the other parameters is drawn as a line and
  the min..max as a band. Diverged and failed cases are red crosses along the top edge,
  so a region of failures is visible, not a gap.
* :func:`plot_heatmap`: the worst case (max over the other parameters and the joints)
  over two grid parameters; cells where a case diverged or failed are hatched and say
  how many.

Metrics (definitions in :mod:`hha_experiments.metrics`) need runs longer than 1 s (their window
starts at 1 s). Figures are ``matplotlib.figure.Figure`` objects (no pyplot state);
:func:`save_sweep_plots` writes the standard set.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from hha_experiments.sweep.report import worst_joint
from hha_experiments.sweep.spec import PARAMETERS
from hha_experiments.sweep.table import ResultTable


@dataclass(frozen=True)
class MetricStyle:
    """How a metric is shown."""

    label: str
    """Axis label with unit."""
    scale: float
    """Factor from the table's SI unit to the label's unit."""


METRIC_STYLES: dict[str, MetricStyle] = {
    "rms_error": MetricStyle("RMS error 1 s..end, worst joint (mm)", 1e3),
    "chattering": MetricStyle("chattering TV(tau)/s, worst joint (N/s)", 1.0),
    "peak_error": MetricStyle("peak |e| t >= 0.2 s, worst joint (mm)", 1e3),
    "peak_thrust": MetricStyle("peak |tau|, worst joint (N)", 1.0),
}
#: At most this many distinct values make a parameter a grid axis (median line, heatmap).
GRID_LIKE_MAX_VALUES = 12


def controllers_in(table: ResultTable) -> tuple[str, ...]:
    """Controllers of the table, in CONTROLLER_NAMES order."""
    from hha_ctrl.config import CONTROLLER_NAMES

    present = {str(r["controller"]) for r in table.rows}
    return tuple(c for c in CONTROLLER_NAMES if c in present) + tuple(
        sorted(present - set(CONTROLLER_NAMES))
    )


def varying_parameters(table: ResultTable) -> tuple[str, ...]:
    """Parameter columns with more than one distinct value."""
    out = []
    for name in table.parameter_names:
        values = table.column(name)
        if len(np.unique(values[np.isfinite(values)])) > 1:
            out.append(name)
    return tuple(out)


def is_grid_like(table: ResultTable, parameter: str) -> bool:
    """True if ``parameter`` takes at most GRID_LIKE_MAX_VALUES distinct values."""
    values = table.column(parameter)
    return 1 < len(np.unique(values[np.isfinite(values)])) <= GRID_LIKE_MAX_VALUES


def _style(metric: str) -> MetricStyle:
    if metric not in METRIC_STYLES:
        raise ValueError(f"metric must be one of {tuple(METRIC_STYLES)}, got {metric!r}")
    return METRIC_STYLES[metric]


def _parameter_label(parameter: str) -> str:
    p = PARAMETERS[parameter]
    return f"{parameter} ({p.unit})"


def plot_metric_vs_parameter(table: ResultTable, metric: str, parameter: str) -> Figure:
    """Worst-joint ``metric`` against ``parameter``, one panel per controller."""
    style = _style(metric)
    if parameter not in table.parameter_names:
        raise ValueError(f"{parameter!r} is not a parameter column of the table")
    controllers = controllers_in(table)
    fig = Figure(figsize=(4.2 * len(controllers), 3.6), layout="constrained")
    axes = fig.subplots(1, len(controllers), sharey=True, squeeze=False)[0]
    grid_like = is_grid_like(table, parameter)
    for ax, controller in zip(axes, controllers, strict=True):
        rows = table.select(controller=controller)
        x = table.column(parameter, rows)
        y = worst_joint(table, metric, rows) * style.scale
        status = table.column("status", rows)
        ax.set_title(controller)
        ax.set_xlabel(_parameter_label(parameter))
        ax.grid(True, alpha=0.3)
        if not np.isfinite(x).any():
            ax.text(0.5, 0.5, "not applicable", ha="center", va="center", transform=ax.transAxes)
            continue
        ok = (status == "completed") & np.isfinite(x) & np.isfinite(y) & (y > 0)
        ax.plot(x[ok], y[ok], "o", ms=3.5, alpha=0.6, color="C0", label="completed")
        if grid_like and ok.any():
            levels = np.unique(x[ok])
            med = [np.median(y[ok & (x == v)]) for v in levels]
            lo = [np.min(y[ok & (x == v)]) for v in levels]
            hi = [np.max(y[ok & (x == v)]) for v in levels]
            ax.plot(levels, med, "-", color="C0", lw=1.5, label="median")
            ax.fill_between(levels, lo, hi, color="C0", alpha=0.15, label="min..max")
        bad = (status != "completed") & np.isfinite(x)
        if bad.any():
            ax.plot(
                x[bad], np.full(bad.sum(), 0.97), "x", color="C3", ms=6,
                transform=ax.get_xaxis_transform(), label=f"diverged/error ({bad.sum()})",
            )  # fmt: skip
        if ok.any():
            ax.set_yscale("log")
        ax.legend(fontsize=7, loc="lower right")
    axes[0].set_ylabel(style.label)
    fig.suptitle(f"{metric} vs {parameter} ({len(table.rows)} cases)")
    return fig


def _heatmap_cells(
    table: ResultTable, metric: str, x_parameter: str, y_parameter: str,
    xs: np.ndarray, ys: np.ndarray, controller: str, scale: float,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(worst value per cell, failed cases per cell) of one controller, ys x xs."""
    rows = table.select(controller=controller)
    x, y = table.column(x_parameter, rows), table.column(y_parameter, rows)
    value = worst_joint(table, metric, rows) * scale
    status = table.column("status", rows)
    grid = np.full((len(ys), len(xs)), np.nan)
    failed = np.zeros((len(ys), len(xs)), dtype=int)
    for i, yv in enumerate(ys):
        for j, xv in enumerate(xs):
            here = (x == xv) & (y == yv)
            good = here & (status == "completed") & np.isfinite(value)
            if good.any():
                grid[i, j] = np.max(value[good])
            failed[i, j] = int((here & (status != "completed")).sum())
    return grid, failed


def _draw_failed(ax: object, failed: np.ndarray) -> None:
    for i, j in zip(*np.nonzero(failed), strict=True):
        ax.add_patch(_hatch(j, i))  # type: ignore[attr-defined]
        ax.text(j, i, f"{failed[i, j]} failed", ha="center", va="center", fontsize=7,  # type: ignore[attr-defined]
                color="C3")  # fmt: skip


def plot_heatmap(table: ResultTable, metric: str, x_parameter: str, y_parameter: str) -> Figure:
    """Worst case of ``metric`` over two parameters, one panel per controller."""
    style = _style(metric)
    for p in (x_parameter, y_parameter):
        if p not in table.parameter_names:
            raise ValueError(f"{p!r} is not a parameter column of the table")
    xs_all, ys_all = table.column(x_parameter), table.column(y_parameter)
    xs = np.unique(xs_all[np.isfinite(xs_all)])
    ys = np.unique(ys_all[np.isfinite(ys_all)])
    controllers = controllers_in(table)
    cells = {
        c: _heatmap_cells(table, metric, x_parameter, y_parameter, xs, ys, c, style.scale)
        for c in controllers
    }
    finite = np.concatenate([g[np.isfinite(g) & (g > 0)] for g, _ in cells.values()])
    norm = LogNorm(finite.min(), finite.max()) if len(finite) else None
    fig = Figure(figsize=(4.2 * len(controllers) + 1.0, 3.8), layout="constrained")
    axes = fig.subplots(1, len(controllers), squeeze=False)[0]
    image = None
    for ax, controller in zip(axes, controllers, strict=True):
        grid, failed = cells[controller]
        image = ax.imshow(grid, origin="lower", aspect="auto", norm=norm, cmap="viridis")
        _draw_failed(ax, failed)
        ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs], fontsize=7)
        ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys], fontsize=7)
        ax.set_xlabel(_parameter_label(x_parameter))
        ax.set_title(controller)
    axes[0].set_ylabel(_parameter_label(y_parameter))
    if image is not None and norm is not None:
        fig.colorbar(image, ax=list(axes), label=f"max {style.label}")
    fig.suptitle(f"worst-case {metric} over {x_parameter} x {y_parameter}")
    return fig


def _hatch(j: int, i: int):
    from matplotlib.patches import Rectangle

    return Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="///", edgecolor="C3", lw=0)


def save_sweep_plots(
    table: ResultTable,
    directory: Path | str,
    metrics: tuple[str, ...] = ("rms_error", "chattering"),
) -> list[Path]:
    """Write ``sweep_<metric>_vs_<parameter>.png`` for every varying parameter and, with
    two or more grid-like parameters, ``sweep_<metric>_heatmap_<x>_<y>.png`` for the first
    two; returns the paths."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    varying = varying_parameters(table)
    grid_like = [p for p in varying if is_grid_like(table, p)]
    paths = []
    for metric in metrics:
        for parameter in varying:
            path = directory / f"sweep_{metric}_vs_{parameter}.png"
            plot_metric_vs_parameter(table, metric, parameter).savefig(path, dpi=110)
            paths.append(path)
        if len(grid_like) >= 2:
            x, y = grid_like[0], grid_like[1]
            path = directory / f"sweep_{metric}_heatmap_{x}_{y}.png"
            plot_heatmap(table, metric, x, y).savefig(path, dpi=110)
            paths.append(path)
    return paths
