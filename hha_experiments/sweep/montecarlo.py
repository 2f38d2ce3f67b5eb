"""The one picture of a Monte Carlo sweep (random axes): how good, and where it breaks.

:func:`plot_monte_carlo` draws, from a results table:

* the distribution of the worst-joint RMS error of the completed cases, per controller, as
  an empirical CDF on a log axis (the fraction of plants tracked better than x mm), with
  each controller's diverged fraction in its label;
* which slip tube, at which end, the diverged cases left (:func:`stroke_exits`, from the
  plant's words in ``message``), per controller;
* for each ESO controller, where in the two parameters that matter most (the payload and
  the disturbance gain, when both vary) its cases leave their strokes, marked by tube,
  over the completed cases in grey.

:func:`save_monte_carlo_plot` writes it as ``monte_carlo.png``; ``hha sweep run|report
--plots`` does for a table with random axes of those parameters.
"""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from hha_experiments.sweep.plots import controllers_in
from hha_experiments.sweep.report import worst_joint
from hha_experiments.sweep.table import ResultTable

#: The plant's words for a tube that left its stroke (hha_plant/integrator.py, the FMU).
_EXIT = re.compile(
    r"q(\d) = (-?[\d.]+) m left the stroke range \[([-\d.e+]+), ([-\d.e+]+)\] m of slip tube"
)
#: The two parameters of the where-it-breaks panels (x, y).
PLANE = ("payload_mass", "disturbance_gain")
_TUBE_COLOURS = {"S1": "C0", "S2": "C1", "S3": "C2", "other": "C7"}


def stroke_exit(message: str) -> tuple[str, str] | None:
    """(tube ``S1``..``S3``, ``low`` or ``high``) that a diverged case's message names, or
    None when the message names none (a state that is not finite, a linkage that cannot be
    assembled)."""
    m = _EXIT.search(message)
    if m is None:
        return None
    q, lo, hi = float(m.group(2)), float(m.group(3)), float(m.group(4))
    return f"S{m.group(1)}", "low" if q < 0.5 * (lo + hi) else "high"


def stroke_exits(table: ResultTable, controller: str) -> Counter[str]:
    """How many diverged cases of ``controller`` left each stroke end (``S1 low``, ...;
    ``other`` for a divergence that names no stroke)."""
    out: Counter[str] = Counter()
    for row in table.select(controller=controller, status="diverged"):
        found = stroke_exit(str(row["message"]))
        out[" ".join(found) if found else "other"] += 1
    return out


def _ecdf(ax: object, table: ResultTable) -> None:
    for k, controller in enumerate(controllers_in(table)):
        rows = table.select(controller=controller)
        y = worst_joint(table, "rms_error", rows) * 1e3
        done = np.sort(y[np.isfinite(y) & (y > 0)])
        diverged = sum(1 for r in rows if r["status"] == "diverged")
        share = 100 * diverged / max(len(rows), 1)
        label = f"{controller} ({len(done)} completed, {share:.1f}% diverged)"
        if len(done):
            ax.step(done, np.arange(1, len(done) + 1) / len(rows), where="post", color=f"C{k}",
                    label=label)  # fmt: skip
    ax.set_xscale("log")
    ax.set_xlabel("worst-joint RMS error 1..4 s (mm)")
    ax.set_ylabel("fraction of all cases")
    ax.set_title("distribution of the worst-joint error (completed cases)")
    ax.grid(True, which="both", alpha=0.3)
    if ax.get_lines():
        ax.legend(fontsize=7, loc="upper left")
    else:
        ax.text(0.5, 0.5, "no completed case with an error\n(runs end before 1 s?)",
                ha="center", va="center", transform=ax.transAxes)  # fmt: skip


def _exit_bars(ax: object, table: ResultTable) -> None:
    controllers = controllers_in(table)
    ends = sorted({e for c in controllers for e in stroke_exits(table, c)})
    width = 0.8 / max(len(controllers), 1)
    for k, controller in enumerate(controllers):
        counts = stroke_exits(table, controller)
        ax.bar(np.arange(len(ends)) + k * width, [counts[e] for e in ends], width,
               color=f"C{k}", label=controller)  # fmt: skip
    ax.set_xticks(np.arange(len(ends)) + 0.4 - width / 2, ends)
    ax.set_ylabel("diverged cases")
    ax.set_title("which stroke end the diverged cases left")
    ax.legend(fontsize=7)
    ax.grid(True, axis="y", alpha=0.3)


def _where(ax: object, table: ResultTable, controller: str) -> None:
    x_name, y_name = PLANE
    rows = table.select(controller=controller)
    x, y = table.column(x_name, rows), table.column(y_name, rows)
    status = table.column("status", rows)
    ok = status == "completed"
    ax.plot(x[ok], y[ok], ".", ms=2, color="0.8", label=f"completed ({ok.sum()})")
    tubes = np.array([(stroke_exit(str(r["message"])) or ("other",))[0] for r in rows])
    for tube, colour in _TUBE_COLOURS.items():
        mask = (status == "diverged") & (tubes == tube)
        if mask.any():
            ax.plot(x[mask], y[mask], "x", ms=4, color=colour, label=f"left {tube} ({mask.sum()})")
    ax.set_xlabel("payload (kg)")
    ax.set_ylabel("disturbance gain (1)")
    ax.set_title(f"{controller}: where it leaves its strokes")
    ax.legend(fontsize=7, loc="upper right")


def plot_monte_carlo(table: ResultTable) -> Figure:
    """The Monte Carlo figure (module docstring) of ``table``."""
    eso = [c for c in controllers_in(table) if c.endswith("-eso")]
    fig = Figure(figsize=(12, 8.4), layout="constrained")
    axes = fig.subplots(2, 2)
    _ecdf(axes[0][0], table)
    _exit_bars(axes[0][1], table)
    for ax, controller in zip(axes[1], eso, strict=False):
        _where(ax, table, controller)
    for ax in axes[1][len(eso) :]:
        ax.set_visible(False)
    fig.suptitle(f"Monte Carlo: {len(table.rows)} cases")
    return fig


def save_monte_carlo_plot(table: ResultTable, directory: Path | str) -> Path | None:
    """Write ``monte_carlo.png`` when ``table`` varies both :data:`PLANE` parameters; its
    path, else None."""
    if not set(PLANE) <= set(table.parameter_names):
        return None
    path = Path(directory) / "monte_carlo.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    plot_monte_carlo(table).savefig(path, dpi=110)
    return path
