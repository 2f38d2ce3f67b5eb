"""Items 3 and 4: the plant step and each controller's step in process, no FMU."""

from __future__ import annotations

import time

from hha_ctrl.config import CONTROLLER_NAMES
from hha_ctrl.controllers import make_controller
from hha_experiments.bench.fmu_steps import holding_thrust
from hha_experiments.bench.settings import BenchSettings
from hha_experiments.bench.timing import Timing, repeat
from hha_plant import PAPER_INITIAL_POSITION, rk4_step


def bench_inprocess(cfg: BenchSettings) -> Timing:
    """Item 3: ``rk4_step`` on the same case."""
    tau, p = holding_thrust()
    q, dq = PAPER_INITIAL_POSITION, (0.0, 0.0, 0.0)

    def batch() -> float:
        t0 = time.perf_counter()
        for k in range(cfg.steps):
            rk4_step(k * 1e-3, q, dq, tau, 1e-3, p)
        return (time.perf_counter() - t0) / cfg.steps * 1e6

    return repeat(batch, cfg.repeats)


def bench_controllers(cfg: BenchSettings) -> dict[str, Timing]:
    """Item 4: ``step`` along a fixed state (the ESO's state evolves)."""
    out = {}
    for name in CONTROLLER_NAMES:
        ctrl = make_controller(name)
        ctrl.reset(PAPER_INITIAL_POSITION, (0.0, 0.0, 0.0))

        def batch(ctrl=ctrl) -> float:
            t0 = time.perf_counter()
            for k in range(cfg.steps):
                ctrl.step(k * 1e-3, PAPER_INITIAL_POSITION, (0.0, 0.0, 0.0))  # signals unused
            return (time.perf_counter() - t0) / cfg.steps * 1e6

        out[name] = repeat(batch, cfg.repeats)
    return out
