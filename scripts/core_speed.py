"""The closed loops' time per step with the controllers' compiled cores and with their Python
reference (``HHA_CTRL_CORE=c`` / ``python``), through both plant FMUs: the README's table;
``--parts``: one call of each hot part instead (the nominal model, the fuzzy scheduler for
three joints, a whole controller step), best of 5 repeats.

Each figure is ``simulate(name, fmu, CosimConfig(t_end))`` (FMU setup and teardown
included) divided by its rows, best of ``--repeats``, over ``--rounds`` rounds that
alternate the two cores, so both see the same machine load (printed per round). The
Python core is the code the compiled one replaced, unchanged, so its rows are "before".

    .venv/bin/python scripts/core_speed.py [--rounds 3] [--repeats 3] [--t-end 4] [--parts]
"""

from __future__ import annotations

import argparse
import os
import random
import time
import timeit

from fmu.select import resolve_fmu
from hha_ctrl.config import CONTROLLER_NAMES
from hha_ctrl.controllers import make_controller
from hha_ctrl.native import CORE_ENVIRONMENT_VARIABLE
from hha_experiments.cosim import CosimConfig, simulate

CORES = ("python", "c")
FMUS = ("native", "python")


def loop_us(fmu: str, name: str, t_end: float, repeats: int) -> float:
    """Best wall time per step of ``repeats`` runs, us."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        result = simulate(name, fmu, CosimConfig(t_end=t_end))
        best = min(best, (time.perf_counter() - start) / len(result.data))
    return best * 1e6


def part_us(core: str) -> dict[str, float]:
    """us per call of each hot part with ``core``: best of 5 repeats of 20,000 calls."""
    from hha_ctrl.fuzzy import FuzzyScheduler
    from hha_ctrl.nominal import nominal_core
    from hha_plant import ArmParams

    os.environ[CORE_ENVIRONMENT_VARIABLE] = core
    thrust, _ = nominal_core(ArmParams())
    scheduler = FuzzyScheduler()
    rng = random.Random(1)
    e = tuple(rng.uniform(-0.02, 0.02) for _ in range(3))
    de = tuple(rng.uniform(-1.0, 1.0) for _ in range(3))
    q, dq, a = (0.22, 0.17, 0.10), (0.1, -0.2, 0.3), (1.0, 2.0, -3.0)
    out = {
        "nominal model": lambda: thrust(q, dq, a),
        "fuzzy scheduler, 3 joints": lambda: scheduler.evaluate(e, de),
    }
    for name in CONTROLLER_NAMES:
        controller = make_controller(name)
        controller.reset(q, (0.0, 0.0, 0.0))
        clock = iter(range(10**9))
        out[f"controller step, {name}"] = lambda c=controller, k=clock: c.step(
            next(k) * 1e-3, q, (0.0, 0.0, 0.0))  # fmt: skip
    n = 20_000
    return {k: min(timeit.repeat(f, number=n, repeat=5)) / n * 1e6 for k, f in out.items()}


def print_parts() -> None:
    """The ``--parts`` table: Python reference against the compiled core, us per call."""
    print(f"load average {os.getloadavg()[0]:.2f}")
    python, c = part_us("python"), part_us("c")
    print("\n| part, us per call | `HHA_CTRL_CORE=python` | `HHA_CTRL_CORE=c` |\n|---|---|---|")
    for key in python:
        print(f"| {key} | {python[key]:.2f} | {c[key]:.2f} |")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--t-end", type=float, default=4.0)
    parser.add_argument("--parts", action="store_true", help="time the hot parts instead")
    args = parser.parse_args()
    if args.parts:
        print_parts()
        return
    paths = {kind: str(resolve_fmu(kind)) for kind in FMUS}
    best: dict[tuple[str, str, str], float] = {}
    for round_ in range(1, args.rounds + 1):
        print(f"round {round_}: load average {os.getloadavg()[0]:.2f}", flush=True)
        for core in CORES:
            os.environ[CORE_ENVIRONMENT_VARIABLE] = core
            assert make_controller("fsmc-eso").core == core, f"core {core} is not available"
            for kind in FMUS:
                for name in CONTROLLER_NAMES:
                    us = loop_us(paths[kind], name, args.t_end, args.repeats)
                    key = (kind, core, name)
                    best[key] = min(best.get(key, us), us)
    print(f"load average at the end {os.getloadavg()[0]:.2f}\n")
    print("| loop, us per step (x real time) | " + " | ".join(CONTROLLER_NAMES) + " |")
    print("|---|" + "---|" * len(CONTROLLER_NAMES))
    label = {"native": "`HHA_native`", "python": "`HHA.fmu`"}
    for kind in FMUS:
        for core in CORES:
            cells = [best[(kind, core, n)] for n in CONTROLLER_NAMES]
            text = " | ".join(f"{us:.1f} ({1e3 / us:.1f}x)" for us in cells)
            print(f"| through {label[kind]}, `HHA_CTRL_CORE={core}` | {text} |")


if __name__ == "__main__":
    main()
