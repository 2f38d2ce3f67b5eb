"""Item 8: the native FMUs (the native floor, ``HHA_native``, the native controller FMU and
the closed loop of the two in an SSP)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from pathlib import Path

from hha_ctrl.config import CONTROLLER_NAMES
from hha_experiments.bench.fmu_steps import (
    INPUTS,
    MAX_HOLD_STEPS,
    OUTPUTS,
    bench_dostep,
    bench_hha_fmu,
    bench_session,
    fmu_steps,
)
from hha_experiments.bench.loop import bench_loop
from hha_experiments.bench.report import NativeBench
from hha_experiments.bench.settings import BenchSettings
from hha_experiments.bench.timing import Timing, repeat, timing_of
from hha_plant import PAPER_INITIAL_POSITION


def bench_native(cfg: BenchSettings, work: Path, say: Callable[[str], None]) -> NativeBench | None:
    """Item 8, or None (reported) when no C compiler is found."""
    from fmu.compiler import CompilerNotFoundError
    from fmu.native import build_native_fmu
    from fmu.select import describe_fmu

    try:
        floor = build_native_fmu(work / "HHA_native_floor.fmu", floor=True)
        native = build_native_fmu(work / "HHA_native.fmu")
    except CompilerNotFoundError as exc:
        say(f"8/9 native FMUs skipped: {exc}")
        return None
    say("8/9 native FMUs: floor, HHA_native, one doStep, full loops")
    loop, rtf = bench_loop(native, cfg)
    say("item 8: the native controller FMU, the closed loop of the two native FMUs (paired)")
    controller, ssp = _native_loop_fmus(work, native)
    closed, ratios = bench_closed_loop(floor, ssp, cfg)
    return NativeBench(
        fmu=describe_fmu(native, with_path=False), floor_us_per_step=bench_hha_fmu(floor, cfg),
        fmu_us_per_step=bench_hha_fmu(native, cfg), floor_dostep_us=bench_dostep(floor, cfg),
        dostep_us=bench_dostep(native, cfg), loop_us_per_step=loop, real_time_factor=rtf,
        controller_us_per_step=bench_controller_fmu(controller, cfg),
        closed_loop_us_per_step=closed, closed_loop_over_floor=ratios,
    )  # fmt: skip


def _native_loop_fmus(work: Path, plant: Path) -> tuple[Path, Path]:
    """HHAController_native and the SSP of it with the native plant ``plant``, built here."""
    from fmu.native_twins import CONTROLLER, build_twin_fmu
    from fmu.ssp import build_ssp

    controller = build_twin_fmu(CONTROLLER, work / "HHAController_native.fmu")
    return controller, build_ssp(work / "native_loop.ssp", "hha", fmus=(controller, plant))


def bench_controller_fmu(path: Path, cfg: BenchSettings) -> Timing:
    """One step of the controller FMU at ``path`` through fmpy: set q, dq, doStep, get
    tau, at the paper's q(0) at rest (FSMC-ESO, its start values), us per step."""
    q_dq = [*PAPER_INITIAL_POSITION, 0.0, 0.0, 0.0]
    names = [f"{p}{j}" for p in ("q", "dq") for j in (1, 2, 3)]

    def batch() -> float:
        with bench_session(path) as slave:
            return fmu_steps(slave, names, q_dq, ["tau1", "tau2", "tau3"], cfg.steps, 1e-3)

    return repeat(batch, cfg.repeats)


def bench_closed_loop(floor: Path, ssp: Path, cfg: BenchSettings
                      ) -> tuple[dict[str, Timing], dict[str, float]]:  # fmt: skip
    """Per controller and repeat: a batch of the native floor (set 3, doStep, get 9), then
    the paper scenario to ``loop_t_end`` on the two native FMUs of ``ssp`` through the SSP
    master, timed from its first step to its last (instantiation and initialization
    excluded), us per step; and the median of the per-repeat ratios loop / floor."""
    from hha_experiments.ssp_master import SspRun, run_ssp

    steps = min(cfg.steps, MAX_HOLD_STEPS)
    timings, ratios = {}, {}
    for name in CONTROLLER_NAMES:
        loop_us, pair = [], []
        for _ in range(cfg.repeats):
            with bench_session(floor) as slave:
                base = fmu_steps(slave, INPUTS, [0.0, 0.0, 0.0], OUTPUTS, steps, 1e-3)
            marks: list[float] = []
            mark = marks.append
            result = run_ssp(ssp, SspRun(controller=name, t_end=cfg.loop_t_end),
                             hook=lambda n, t, mark=mark: mark(time.perf_counter()))  # fmt: skip
            if not result.completed:
                raise RuntimeError(f"benchmark run of {name} did not complete: {result.message}")
            loop_us.append((marks[-1] - marks[0]) / (len(marks) - 1) * 1e6)
            pair.append(loop_us[-1] / base)
        timings[name], ratios[name] = timing_of(loop_us), statistics.median(pair)
    return timings, ratios
