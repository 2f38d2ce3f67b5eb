"""Where one sweep case's time goes, part by part, without a profiler.

Runs cases of the paper scenario (the sweep of ``hha bench`` item 10: the three
controllers, the eq. (20) disturbance gain drawn in [0.5, 1.5]) one after another on one
reused FMU instance, as a sweep worker does, and times each part of a case with the
process's CPU time (so that other jobs on a shared machine do not inflate it): the
controller's construction, the FMU's initialization, the co-simulation steps, the
terminate-and-reset, the metrics and the table row. Then each whole case through
``run_case`` (what a worker times as ``elapsed_s``). Prints the mean per part over the
cases and the mean case per controller, ms, and the machine's load average.

    .venv/bin/python scripts/sweep_case_split.py [--fmu native|python|PATH] [--samples 4]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

PARTS = ("construction", "initialization", "steps", "terminate and reset", "metrics", "row")


def split(fmu: Path, samples: int) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """(part -> CPU s per case, controller -> CPU s of a whole ``run_case``)."""
    from hha_ctrl.controllers import SlidingModeController
    from hha_experiments.cosim import CoSimulation
    from hha_experiments.fmu_session import FmuSession
    from hha_experiments.metrics import joint_metrics
    from hha_experiments.sweep.run import run_case
    from hha_experiments.sweep.spec import (
        SweepSpec,
        controller_config,
        cosim_config,
        expand_cases,
    )
    from hha_experiments.sweep.table import result_row
    from hha_experiments.sweep.throughput import VARIED

    cases = expand_cases(SweepSpec(random=(VARIED,), samples=samples, seed=12))
    parts: dict[str, list[float]] = {p: [] for p in PARTS}
    whole: dict[str, list[float]] = {}
    clock = time.process_time
    instance = FmuSession(fmu)
    try:
        run_case(cases[0], fmu, instance)  # imports and first-call costs out of the way
        for case in cases:
            t = [clock()]
            config = cosim_config(case)
            cfg = controller_config(case.controller, case.values, case.reading)
            controller = SlidingModeController(cfg, step=case.step)
            t.append(clock())
            sim = CoSimulation(fmu, controller, config, session=instance).__enter__()
            t.append(clock())
            result = sim.run()
            t.append(clock())
            sim.close()
            t.append(clock())
            joint_metrics(result.data, case.controller)
            t.append(clock())
            outcome = run_case(case, fmu, instance)
            t.append(clock())
            result_row(outcome, "0" * 64)
            t.append(clock())
            for name, a, b in zip(PARTS, t[:5] + t[6:7], t[1:6] + t[7:8], strict=True):
                parts[name].append(b - a)
            whole.setdefault(case.controller, []).append(t[6] - t[5])
    finally:
        instance.close()
    return parts, whole


def main() -> None:
    from fmu.select import resolve_fmu

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu", default="native", help="native, python or an FMU file")
    parser.add_argument("--samples", type=int, default=4, help="cases per controller")
    args = parser.parse_args()
    fmu = resolve_fmu(args.fmu)
    parts, whole = split(fmu, args.samples)
    n = len(parts["steps"])
    print(f"{n} cases of the paper scenario via {fmu.name}, CPU time per case (ms):")
    for name, values in parts.items():
        print(f"  {name:<22} {1e3 * statistics.mean(values):8.2f}")
    cases = [v for values in whole.values() for v in values]
    print(f"  {'whole case (run_case)':<22} {1e3 * statistics.mean(cases):8.2f}")
    for name, values in whole.items():
        print(f"    {name:<20} {1e3 * statistics.mean(values):8.2f}")
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
