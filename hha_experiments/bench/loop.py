"""Item 5 (and the native loops of item 8): the paper's scenario co-simulated through an
FMU, lifecycle included, per controller."""

from __future__ import annotations

import time
from pathlib import Path

from hha_ctrl.config import CONTROLLER_NAMES
from hha_experiments.bench.settings import BenchSettings
from hha_experiments.bench.timing import Timing, repeat
from hha_experiments.cosim import CosimConfig, simulate


def bench_loop(path: Path, cfg: BenchSettings) -> tuple[dict[str, Timing], dict[str, float]]:
    """Item 5: ``simulate`` through the FMU at ``path`` (lifecycle included)."""
    steps = round(cfg.loop_t_end / 1e-3)
    timings, rtf = {}, {}
    for name in CONTROLLER_NAMES:

        def batch(name: str = name) -> float:
            t0 = time.perf_counter()
            result = simulate(name, path, CosimConfig(t_end=cfg.loop_t_end))
            if not result.completed:
                raise RuntimeError(f"benchmark run of {name} did not complete: {result.message}")
            return (time.perf_counter() - t0) / steps * 1e6

        timings[name] = repeat(batch, cfg.repeats)
        rtf[name] = 1e3 / timings[name].median
    return timings, rtf
