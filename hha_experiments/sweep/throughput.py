"""How many sweep cases a cluster runs per second, and where the time per case goes.

:func:`measure_throughput` runs a sweep of the paper scenario (the three controllers,
the eq. (20) disturbance gain drawn uniformly in [0.5, 1.5] so that every case is its
own, the paper's 4 s at 1 ms) on a fresh local Dask cluster into a temporary table, and
reports the throughput with the machine's load average beside it (the machine may be
shared: a throughput means little without it). The choice of the disturbance gain as
the varied parameter (the issue asks for "a sweep of the paper scenario") keeps every
case at the paper's gains and initial state; its range keeps every controller
converging, so no case ends early and makes the sweep look faster.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from hha_ctrl.config import CONTROLLER_NAMES
from hha_experiments.sweep.run import ClusterConfig, SweepRunConfig, run_sweep
from hha_experiments.sweep.spec import RandomAxis, SweepSpec
from hha_vocabulary import PAPER_STEP, PAPER_T_END

#: The varied parameter and its range (see the module docstring).
VARIED = RandomAxis("disturbance_gain", "uniform", (0.5, 1.5))


@dataclass(frozen=True)
class SweepThroughput:
    """One measured sweep."""

    cases: int
    """Cases run."""
    workers: int
    """Worker processes (one thread each)."""
    cases_per_s: float
    """Cases over the time from the first submission to the last result, 1/s."""
    run_s: float
    """That time, s."""
    startup_s: float
    """Starting the cluster, installing the FMU on the workers and preparing each (its
    modules imported, its FMU instance made: ``sweep.run.prepare_worker``), s (not in
    the rate)."""
    mean_case_s: float
    """Mean wall time of a case where it ran (construction, co-simulation, metrics), s."""
    overhead_per_case_s: float
    """Scheduling overhead per case (:attr:`SweepOutcome.overhead_per_case`), s."""
    completed: int
    """Cases that reached t_end."""
    load_avg: float
    """The machine's 1-minute load average right after the sweep (nan if unknown)."""

    def to_json(self) -> dict[str, float | int]:
        """The ``sweep`` block of ``hha bench --json``."""
        return {
            "cases_per_s": self.cases_per_s, "workers": self.workers,
            "load_avg": self.load_avg, "cases": self.cases, "completed": self.completed,
            "run_s": self.run_s, "startup_s": self.startup_s,
            "mean_case_s": self.mean_case_s, "overhead_per_case_s": self.overhead_per_case_s,
        }  # fmt: skip


def _load_average() -> float:
    try:
        return os.getloadavg()[0]
    except OSError:
        return math.nan


def measure_throughput(
    fmu_path: Path | None, cases: int = 42, workers: int = 2, t_end: float = PAPER_T_END,
    step: float = PAPER_STEP, engine: str = "fmu",
) -> SweepThroughput:
    """Run ``cases`` cases (rounded up to a multiple of the three controllers) of the
    paper scenario to ``t_end`` s at ``step`` s on a local cluster of ``workers``, on the
    ``engine`` of ``SweepRunConfig`` (``fmu_path`` None with the compiled one)."""
    samples = max(1, math.ceil(cases / len(CONTROLLER_NAMES)))
    spec = SweepSpec(random=(VARIED,), samples=samples, seed=12, t_end=t_end, step=step)
    with tempfile.TemporaryDirectory(prefix="hha_sweep_bench_") as tmp:
        run = SweepRunConfig(out=Path(tmp) / "sweep.csv", fmu_path=fmu_path,
                             cluster=ClusterConfig(workers=workers), engine=engine)  # fmt: skip
        outcome = run_sweep(spec, run)
    done = sum(1 for r in outcome.table.rows if r["status"] == "completed")
    return SweepThroughput(
        cases=outcome.ran, workers=outcome.workers, cases_per_s=outcome.cases_per_second,
        run_s=outcome.run_seconds, startup_s=outcome.startup_seconds,
        mean_case_s=outcome.case_seconds / outcome.ran if outcome.ran else math.nan,
        overhead_per_case_s=outcome.overhead_per_case, completed=done,
        load_avg=_load_average(),
    )  # fmt: skip
