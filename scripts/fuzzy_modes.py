"""Exact against discretized fuzzy centroid: speed, the paper scenario, accuracy.

    .venv/bin/python scripts/fuzzy_modes.py [--accuracy N]

Prints (1) us per three-joint evaluation for every reading preset and both
defuzzifications, (2) the FSMC-ESO paper scenario (4 s, 1 ms, through the FMU) run with
each (and its metrics): max |dq| (m) and max |d lambda| (m/s^2), and the scheduler alone on the
discretized run's inputs, (3) with ``--accuracy N``: the worst relative difference of the
exact mode from scikit-fuzzy on the fine universe over N random points per preset.
``--convergence`` prints only the sampled centroid's worst error against the exact one at
60,001 (and, for the split readings, 120,001 and 200,001) samples.
"""

from __future__ import annotations

import argparse
import random
import time
import warnings

import numpy as np

from fmu.select import resolve_fmu
from hha_ctrl.config import ControllerConfig, default_config
from hha_ctrl.controllers import make_controller
from hha_ctrl.eso import EsoConfig
from hha_ctrl.fuzzy import SHAPES, FuzzyScheduler, FuzzySchedulerConfig, reading_names
from hha_experiments.cosim import CosimConfig, run_cosimulation
from hha_experiments.metrics import joint_metrics, metrics_markdown


def _random_points(rng: random.Random, n: int) -> list[tuple[list[float], list[float]]]:
    """``n`` random (e, e') points of three joints on the universes of Fig. 5(a), (b)."""
    return [
        ([rng.uniform(-0.03, 0.03) for _ in range(3)], [rng.uniform(-1.8, 1.8) for _ in range(3)])
        for _ in range(n)
    ]


def speed(repeats: int = 5, n: int = 3000) -> None:
    pts = _random_points(random.Random(0), n)
    for reading in reading_names():
        for shape in SHAPES:
            row = []
            for mode in ("exact", "discretized"):
                sched = FuzzyScheduler(FuzzySchedulerConfig.from_reading(reading, shape, mode))
                best = float("inf")
                for _ in range(repeats):
                    t0 = time.perf_counter()
                    for e, de in pts:
                        sched.evaluate(e, de)
                    best = min(best, (time.perf_counter() - t0) / n * 1e6)
                row.append(f"{mode} {best:7.1f} us")
            print(f"{reading:>10}/{shape:<9}  " + "   ".join(row), flush=True)


def paper_scenario() -> None:
    runs = {}
    fmu_path = resolve_fmu("python")
    for mode in ("discretized", "exact"):
        cfg = ControllerConfig(
            switching=FuzzySchedulerConfig(defuzzification=mode), observer=EsoConfig()
        )
        t0 = time.perf_counter()
        controller = make_controller("fsmc-eso", config=cfg)
        result = run_cosimulation(fmu_path, controller, CosimConfig())
        print(f"paper scenario, {mode}: {time.perf_counter() - t0:.2f} s wall", flush=True)
        runs[mode] = result.data
        print(metrics_markdown(list(joint_metrics(result.data, "fsmc-eso"))), flush=True)
    d, x = runs["discretized"], runs["exact"]
    dq = max(float(np.max(np.abs(x[f"q{i}"] - d[f"q{i}"]))) for i in (1, 2, 3))
    dlam = max(float(np.max(np.abs(x[f"lambda{i}"] - d[f"lambda{i}"]))) for i in (1, 2, 3))
    print(f"exact vs discretized, closed loop: max |dq| = {dq:.3g} m, max |dlambda| = {dlam:.3g}")
    exact = FuzzyScheduler(FuzzySchedulerConfig(defuzzification="exact"))
    k = default_config("fsmc-eso").surface_gain
    worst = 0.0
    for row in d:
        e = [row[f"e{i}"] for i in (1, 2, 3)]
        de = [row[f"S{i}"] - k[i - 1] * row[f"e{i}"] for i in (1, 2, 3)]
        lam = exact.evaluate(e, de)
        worst = max(worst, *(abs(lam[i] - row[f"lambda{i + 1}"]) for i in range(3)))
    print(f"exact vs discretized, scheduler alone on the same inputs: max |dlambda| = {worst:.3g}")


def accuracy(n: int) -> None:
    from hha_ctrl.fuzzy_reference import fine_points, skfuzzy_evaluate, skfuzzy_simulation

    rng = random.Random(1)
    warnings.simplefilter("ignore", DeprecationWarning)
    for reading in reading_names():
        for shape in SHAPES:
            cfg = FuzzySchedulerConfig.from_reading(reading, shape)
            own = FuzzySchedulerConfig.from_reading(reading, shape, "discretized")
            fine, sampled = skfuzzy_simulation(cfg, fine_points(cfg)), skfuzzy_simulation(own)
            exact, discretized = FuzzyScheduler(cfg), FuzzyScheduler(own)
            worst_exact = worst_discretized = 0.0
            for _ in range(n):
                e, de = rng.uniform(-0.035, 0.035), rng.uniform(-2.0, 2.0)
                ref = skfuzzy_evaluate(fine, e, de)
                worst_exact = max(worst_exact, abs(exact.evaluate((e,), (de,))[0] / ref - 1.0))
                ref = skfuzzy_evaluate(sampled, e, de)
                ours = discretized.evaluate((e,), (de,))[0]
                worst_discretized = max(worst_discretized, abs(ours / ref - 1.0))
            print(
                f"{reading:>10}/{shape:<9} worst rel: exact vs scikit-fuzzy on "
                f"{fine_points(cfg)} points {worst_exact:.2e}, discretized vs scikit-fuzzy on "
                f"{own.output.universe[2]} points {worst_discretized:.2e}",
                flush=True,
            )


def convergence(samples: tuple[int, ...] = (60001, 120001, 200001), n: int = 300) -> None:
    """Worst relative error of the sampled centroid (the discretized mode, which equals
    scikit-fuzzy's to 1e-12) against the exact one, per preset and sample count."""
    import dataclasses

    pts = _random_points(random.Random(5), n)
    for reading in reading_names():
        for shape in SHAPES:
            cfg = FuzzySchedulerConfig.from_reading(reading, shape)
            exact = FuzzyScheduler(cfg)
            lo, hi, _ = cfg.output.universe
            row = []
            for points in samples if reading.startswith("split") else samples[:1]:
                out = dataclasses.replace(cfg.output, universe=(lo, hi, points))
                sampled = FuzzyScheduler(
                    dataclasses.replace(cfg, output=out, defuzzification="discretized")
                )
                worst = max(
                    abs(a / b - 1.0)
                    for e, de in pts
                    for a, b in zip(exact.evaluate(e, de), sampled.evaluate(e, de), strict=True)
                )
                row.append(f"{points}: {worst:.2e}")
            print(f"{reading:>10}/{shape:<9} " + "   ".join(row), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--accuracy", type=int, default=0, metavar="N")
    parser.add_argument("--convergence", action="store_true")
    args = parser.parse_args()
    if args.convergence:
        convergence()
        return
    speed()
    paper_scenario()
    if args.accuracy:
        accuracy(args.accuracy)


if __name__ == "__main__":
    main()
