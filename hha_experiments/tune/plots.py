"""The picture of a study: its objectives scattered pairwise (one panel for two objectives,
the lower triangle of a grid for more), feasible trials grey, the Pareto set blue, the best
compromise ringed, the paper's gains (1, 1, ...) a red star and the default (the base
settings, when they set gains) a black diamond. Axes are logarithmic: the objectives are
ratios to the paper's gains."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any


def _finite(values: Sequence[float | None]) -> bool:
    return all(v is not None and math.isfinite(v) and v > 0 for v in values)


def _panel(ax: Any, i: int, j: int, points: Sequence[dict[str, Any]], marks: dict[str, Any]
           ) -> None:  # fmt: skip
    feasible = [p for p in points if p["feasible"] and not p["pareto"] and _finite(p["values"])]
    pareto = [p for p in points if p["pareto"]]
    ax.scatter([p["values"][i] for p in feasible], [p["values"][j] for p in feasible], s=9,
               c="0.65", label="feasible trials")  # fmt: skip
    ax.scatter([p["values"][i] for p in pareto], [p["values"][j] for p in pareto], s=16,
               c="tab:blue", label="Pareto set")  # fmt: skip
    best = marks.get("compromise")
    if best is not None:
        ax.scatter([best["values"][i]], [best["values"][j]], s=120, facecolors="none",
                   edgecolors="tab:blue", lw=1.4, label="best compromise")  # fmt: skip
    ax.scatter([1.0], [1.0], marker="*", s=160, c="tab:red", label="paper's gains", zorder=5)
    default = marks.get("default")
    if default is not None and _finite(default["values"]):
        ax.scatter([default["values"][i]], [default["values"][j]], marker="D", s=50, c="k",
                   label="default (--settings)", zorder=5)  # fmt: skip
    _log_axes(ax)


def _log_axes(ax: Any) -> None:
    """Log axes with ticks at 1, 2, 5 x 10^n labelled as plain numbers, minor ones bare."""
    from matplotlib import ticker

    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_formatter(ticker.NullFormatter())
    ax.grid(True, which="both", lw=0.3)


def plot_pareto(points: Sequence[dict[str, Any]], objectives: Sequence[str], title: str,
                path: Path, compromise: dict[str, Any] | None = None,
                default: dict[str, Any] | None = None) -> Path:  # fmt: skip
    """Write the picture to ``path`` (PNG); see the module docstring."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k = len(objectives)
    marks = {"compromise": compromise, "default": default}
    if k == 1:
        fig, ax = plt.subplots(figsize=(6, 4))
        ok = [p for p in points if p["feasible"]]
        ax.scatter([p["trial"] for p in ok], [p["values"][0] for p in ok], s=10,
                   c=["tab:blue" if p["pareto"] else "0.65" for p in ok])  # fmt: skip
        ax.axhline(1.0, color="tab:red", lw=1, label="paper's gains")
        ax.set_yscale("log")
        ax.set_xlabel("trial")
        ax.set_ylabel(f"{objectives[0]} / paper's")
        ax.legend(fontsize=8)
    else:
        n = k - 1
        fig, axes = plt.subplots(n, n, figsize=(3.6 * n + 1.2, 3.4 * n + 0.8), squeeze=False)
        for row in range(n):
            for col in range(n):
                ax = axes[row, col]
                if col > row:
                    ax.axis("off")
                    continue
                _panel(ax, col, row + 1, points, marks)
                if row == n - 1:
                    ax.set_xlabel(f"{objectives[col]} / paper's (worst joint)")
                if col == 0:
                    ax.set_ylabel(f"{objectives[row + 1]} / paper's (worst joint)")
        handles, labels = axes[0, 0].get_legend_handles_labels()
        if n > 1:
            axes[0, n - 1].legend(handles, labels, loc="center", fontsize=8)
        else:
            axes[0, 0].legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


_COLORS = {"smc": "tab:orange", "smc-eso": "tab:green", "fsmc-eso": "tab:blue"}


def plot_comparison(points: dict[str, Sequence[dict[str, Any]]],
                    marks: dict[str, dict[str, Any]], path: Path) -> Path:  # fmt: skip
    """The headline's plane, per joint: chattering index against overshoot (SI, log) of
    every feasible trial of each controller, its paper gains (star) and its best compromise
    (ringed). ``marks``: controller -> {"paper": metrics, "compromise": metrics or None}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.6))
    for j, ax in enumerate(axes):
        for name, pts in points.items():
            ok = [p["metrics"] for p in pts if p["feasible"]]
            color = _COLORS.get(name, "0.5")
            ax.scatter([m["overshoot"][j] * 1e3 for m in ok], [m["chattering"][j] for m in ok],
                       s=8, c=color, alpha=0.45, label=f"{name} trials")  # fmt: skip
            paper, best = marks[name]["paper"], marks[name]["compromise"]
            ax.scatter([paper["overshoot"][j] * 1e3], [paper["chattering"][j]], marker="*",
                       s=180, c=color, edgecolors="k", lw=0.6, label=f"{name} paper gains",
                       zorder=5)  # fmt: skip
            if best is not None:
                ax.scatter([best["overshoot"][j] * 1e3], [best["chattering"][j]], s=130,
                           facecolors="none", edgecolors=color, lw=2,
                           label=f"{name} best compromise", zorder=5)  # fmt: skip
        _log_axes(ax)
        ax.set_title(f"joint {j + 1}")
        ax.set_xlabel("overshoot (mm)")
        if j == 0:
            ax.set_ylabel("chattering TV(tau)/s (N/s)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=8)
    fig.suptitle("Feasible trials of the three tuned controllers (lower left is better on "
                 "both): the headline needs an FSMC-ESO point below and left of the others' "
                 "mark on every joint", fontsize=9)  # fmt: skip
    fig.tight_layout(rect=(0, 0.14, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
