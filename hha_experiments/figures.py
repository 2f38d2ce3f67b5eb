"""The paper's Figures 6-9 and the metrics table, from co-simulations of the FMU.

:func:`run_paper_scenario` co-simulates SMC, SMC-ESO and FSMC-ESO on one scenario
(default: the paper's Section 4); :func:`make_figures` writes

* ``fig6_tracking_errors.png``: e_i = qd_i - q_i of S1..S3, three controllers;
* ``fig7_disturbance_estimate.png``: the true eq. (20) force D_i (FMU output) and the
  ESO's force-equivalent estimate ``-(M0 z3)_i`` for SMC-ESO and FSMC-ESO;
* ``fig8_fuzzy_gains.png``: lambda_i of FSMC-ESO;
* ``fig9_thrusts.png``: thrusts tau_i of M1..M3, three controllers;
* ``metrics.md`` and ``metrics.csv`` (:mod:`hha_experiments.metrics`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hha_ctrl.config import CONTROLLER_NAMES, default_config
from hha_ctrl.controllers import SlidingModeController
from hha_ctrl.fuzzy import FuzzySchedulerConfig
from hha_experiments.cosim import (
    CosimConfig,
    CosimResult,
    StepObserver,
    run_cosimulation,
    simulate,
)
from hha_experiments.metrics import (
    PEAK_AFTER,
    WINDOW,
    JointMetrics,
    estimated_disturbance,
    joint_metrics,
    metrics_csv,
    metrics_markdown,
)

LABELS = {"smc": "SMC", "smc-eso": "SMC-ESO", "fsmc-eso": "FSMC-ESO"}
STYLES = {"smc": ("tab:red", "-"), "smc-eso": ("tab:blue", "-"), "fsmc-eso": ("tab:green", "-")}


@dataclass(frozen=True)
class FigureSet:
    """What :func:`make_figures` wrote."""

    paths: tuple[Path, ...]
    """The PNG, Markdown and CSV files."""
    metrics: tuple[JointMetrics, ...]
    """Per controller and joint."""
    results: dict[str, CosimResult]
    """The runs, by controller name."""


def run_paper_scenario(
    fmu_path: Path,
    config: CosimConfig | None = None,
    observer_factory: Callable[[str], StepObserver | None] | None = None,
    fuzzy: FuzzySchedulerConfig | None = None,
) -> dict[str, CosimResult]:
    """Co-simulate the three controllers with the FMU at ``fmu_path`` on ``config``
    (default: the paper's scenario); ``observer_factory(name)`` may give a progress
    observer per run; ``fuzzy`` replaces FSMC-ESO's scheduler (default: the default
    preset of Fig. 5(c))."""
    cfg = config or CosimConfig()
    results = {}
    for name in CONTROLLER_NAMES:
        observer = observer_factory(name) if observer_factory else None
        if name == "fsmc-eso" and fuzzy is not None:
            law = dataclasses.replace(default_config(name), switching=fuzzy)
            controller = SlidingModeController(law, step=cfg.step)
            results[name] = run_cosimulation(fmu_path, controller, cfg, observer)
        else:
            results[name] = simulate(name, fmu_path, cfg, observer)
    return results


def _figure(title: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(7.5, 8), sharex=True)
    fig.suptitle(title)
    return plt, fig, axes


def _save(plt, fig, axes, path: Path, ylabel: str) -> Path:
    for i, ax in enumerate(axes, start=1):
        ax.grid(True, lw=0.3)
        ax.set_ylabel(ylabel.format(i=i))
        ax.legend(fontsize=7, loc="best")
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def make_figures(out_dir: Path | str, results: dict[str, CosimResult]) -> FigureSet:
    """Write Figs. 6-9 and the metrics table of ``results`` (by controller name, e.g.
    from :func:`run_paper_scenario`) into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [
        _fig6(results, out / "fig6_tracking_errors.png"),
        _fig7(results, out / "fig7_disturbance_estimate.png"),
        _fig8(results, out / "fig8_fuzzy_gains.png"),
        _fig9(results, out / "fig9_thrusts.png"),
    ]
    rows: list[JointMetrics] = []
    for name, r in results.items():
        rows.extend(joint_metrics(r.data, name))
    md = out / "metrics.md"
    md.write_text(metrics_markdown(rows))
    csv = out / "metrics.csv"
    csv.write_text(metrics_csv(rows))
    paths += [md, csv]
    return FigureSet(tuple(paths), tuple(rows), results)


def _fig6(runs: dict[str, CosimResult], path: Path) -> Path:
    plt, fig, axes = _figure("Fig. 6: position tracking errors e = qd - q")
    for name, r in runs.items():
        color, ls = STYLES.get(name, ("k", "-"))
        for i, ax in enumerate(axes, start=1):
            ax.plot(r.data["time"], r.data[f"e{i}"] * 1e3, ls, color=color, lw=0.8,
                    label=LABELS.get(name, name))  # fmt: skip
    return _save(plt, fig, axes, path, "e{i} of S{i} (mm)")


def _fig7(runs: dict[str, CosimResult], path: Path) -> Path:
    plt, fig, axes = _figure("Fig. 7: disturbance D (eq. 20) and ESO estimate -M0 z3")
    first = True
    for name in ("smc-eso", "fsmc-eso"):
        if name not in runs:
            continue
        r = runs[name]
        dhat = estimated_disturbance(r.data, None)
        color, _ = STYLES[name]
        for i, ax in enumerate(axes, start=1):
            if first:
                ax.plot(r.data["time"], r.data[f"D{i}"], color="k", lw=1.0,
                        label=f"D{i} true ({LABELS[name]} run)")  # fmt: skip
            ax.plot(r.data["time"], dhat[:, i - 1], "--", color=color, lw=0.8,
                    label=f"-(M0 z3){i}, {LABELS[name]}")  # fmt: skip
        first = False
    return _save(plt, fig, axes, path, "D{i} (N)")


def _fig8(runs: dict[str, CosimResult], path: Path) -> Path:
    plt, fig, axes = _figure("Fig. 8: fuzzy switching gains lambda_i of FSMC-ESO")
    for name in ("fsmc-eso", "smc-eso", "smc"):
        if name not in runs:
            continue
        r = runs[name]
        color, _ = STYLES[name]
        for i, ax in enumerate(axes, start=1):
            ax.plot(r.data["time"], r.data[f"lambda{i}"], color=color, lw=0.9,
                    label=LABELS[name] + (" (fixed)" if name != "fsmc-eso" else ""))  # fmt: skip
    return _save(plt, fig, axes, path, "lambda{i} (m/s^2)")


def _fig9(runs: dict[str, CosimResult], path: Path) -> Path:
    plt, fig, axes = _figure("Fig. 9: input thrusts of M1..M3")
    for name, r in runs.items():
        color, _ = STYLES.get(name, ("k", "-"))
        for i, ax in enumerate(axes, start=1):
            ax.plot(r.data["time"], r.data[f"tau{i}"], color=color, lw=0.5, alpha=0.8,
                    label=LABELS.get(name, name))  # fmt: skip
    return _save(plt, fig, axes, path, "tau{i} of M{i} (N)")


def summary_lines(
    rows: tuple[JointMetrics, ...] | list[JointMetrics], t_end: float = WINDOW[1],
    estimate: bool = True,
) -> list[str]:  # fmt: skip
    """One short line per controller and joint (for the CLI), with only the metrics whose
    windows the run to ``t_end`` (s) covers: the peak error after ``PEAK_AFTER``, the RMS
    error, the chattering index and (``estimate``: the nominal model is the HHA arm's)
    the ESO estimate's error over ``WINDOW`` clipped to the run, which must reach past
    its start."""
    hi = min(WINDOW[1], t_end)
    window = f"({WINDOW[0]:g}-{hi:g}s)"
    out = []
    for m in rows:
        parts = [f"{m.controller:9s} joint {m.joint}:"]
        if t_end > PEAK_AFTER:
            parts.append(f"peak|e|(t>={PEAK_AFTER:g}s) {m.peak_error * 1e3:.3f} mm,")
        if t_end > WINDOW[0]:
            parts.append(f"RMS e{window} {m.rms_error * 1e3:.4f} mm,")
        parts.append(f"overshoot {m.overshoot * 1e3:.3f} mm, settle(1mm) {m.settling_time:.3f} "
                     f"s, peak|tau| {m.peak_thrust:.1f} N")  # fmt: skip
        if t_end > WINDOW[0]:
            parts[-1] += f", chattering {m.chattering:.4g} N/s"
            if estimate and np.isfinite(m.estimate_rms_error):
                parts[-1] += f", ESO est. RMS err{window} {m.estimate_rms_error:.2f} N"
        out.append(" ".join(parts))
    return out
