"""``hha bench`` item 11: the compiled closed loop (:mod:`hha_experiments.engine`).

* ``engine.us_per_step.<controller>``: one whole run of the paper scenario (4 s at 1 ms,
  eq. (20) on) as one call of the compiled loop, set-up included (the law's init, the
  plant's coefficients), no rows kept, over its steps, us; the median over repeats.
* ``engine.over_dostep.<controller>``: that over one ``fmi2DoStep`` of ``HHA_native``
  through ctypes measured in the same run (item 8), 1: target at most 1.5 (the whole
  closed loop for little more than the FMI call of the plant alone).
* ``sweep.engine``, ``sweep.cases_per_s``, ``sweep.fmu_cases_per_s``: the sweep of item 10
  (:mod:`hha_experiments.sweep.throughput`) run again on the compiled engine, 2 workers,
  cases batched per task: its rate is ``sweep.cases_per_s`` (target at least 167 cases/s,
  10,000 a minute), item 10's FMU rate beside it as ``sweep.fmu_cases_per_s``.
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass, field

from hha_ctrl.config import default_config
from hha_experiments.cosim import CosimConfig
from hha_experiments.engine import engine_problem, run_compiled
from hha_experiments.sweep.throughput import SweepThroughput, measure_throughput
from hha_vocabulary import CONTROLLER_NAMES

#: (key, what, limit, sense) as bench.TARGETS.
ENGINE_TARGETS: tuple[tuple[str, str, float, str], ...] = (
    *(
        (f"engine_over_dostep.{name}", f"{name} compiled loop per step / one HHA_native "
         "fmi2DoStep", 1.5, "<=")
        for name in CONTROLLER_NAMES
    ),
    ("compiled_sweep_cases_per_s", "paper-scenario sweep, compiled engine, 2 workers, "
     "cases/s", 167.0, ">="),
)  # fmt: skip
#: The settings those targets depend on (bench.TARGET_SETTINGS).
ENGINE_TARGET_SETTINGS: dict[str, tuple[str, ...]] = {
    "engine_over_dostep": ("loop_t_end",),
    "compiled_sweep_cases_per_s": ("engine_sweep_cases", "sweep_t_end"),
}


@dataclass(frozen=True)
class EngineBench:
    """Item 11: the compiled engine."""

    us_per_step: dict[str, float]
    """Per controller: a whole paper-scenario run in one call, us per 1 ms step (median)."""
    spread_us: dict[str, tuple[float, float]]
    """Per controller: (fastest, slowest) repeat, us per step."""
    dostep_us: float
    """One HHA_native fmi2DoStep through ctypes in this run (item 8), us (nan: not run)."""
    sweep: SweepThroughput | None = None
    """The paper-scenario sweep on the compiled engine, or None when it was not run."""
    fmu_sweep: SweepThroughput | None = None
    """Item 10's sweep through the FMU, for ``sweep.fmu_cases_per_s``."""
    problem: str = ""
    """Why nothing was measured (the engine is not built), or empty."""
    targets: dict[str, float] = field(default_factory=dict)
    """The values of :data:`ENGINE_TARGETS` that were measured."""

    def to_json(self) -> dict[str, object]:
        """The ``engine`` block of ``hha bench --json``."""
        return {
            "us_per_step": self.us_per_step, "spread_us": self.spread_us,
            "dostep_us": self.dostep_us,
            "over_dostep": {k: v / self.dostep_us for k, v in self.us_per_step.items()},
            "problem": self.problem,
        }  # fmt: skip

    def sweep_json(self, block: dict[str, object] | None) -> dict[str, object] | None:
        """The ``sweep`` block: the compiled engine's sweep (``engine``, ``cases_per_s``,
        ...), item 10's rate through the FMU as ``fmu_cases_per_s`` and its whole block as
        ``fmu_sweep``; item 10's block as it is when the compiled sweep was not run."""
        if self.sweep is None:
            return block
        fmu_rate = block.get("cases_per_s", math.nan) if block is not None else math.nan
        return {**self.sweep.to_json(), "engine": "compiled", "fmu_cases_per_s": fmu_rate,
                "fmu_sweep": block}  # fmt: skip


def _one_run_us(name: str) -> float:
    scenario = CosimConfig()
    start = time.perf_counter()
    run_compiled(default_config(name), scenario, rows=False)
    return (time.perf_counter() - start) / (scenario.n_steps or 1) * 1e6


def bench_engine(
    repeats: int, dostep_us: float, sweep_cases: int, sweep_t_end: float,
    fmu_sweep: SweepThroughput | None = None,
) -> EngineBench:  # fmt: skip
    """Item 11 with ``repeats`` runs per controller and, when ``sweep_cases`` > 0, a sweep
    of that many cases of ``sweep_t_end`` s on 2 workers; ``dostep_us`` from item 8."""
    problem = engine_problem()
    if problem is not None:
        return EngineBench({}, {}, dostep_us, None, fmu_sweep, problem)
    us, spread = {}, {}
    for name in CONTROLLER_NAMES:
        _one_run_us(name)  # warm: the library, the presets, the first allocation
        samples = [_one_run_us(name) for _ in range(repeats)]
        us[name], spread[name] = statistics.median(samples), (min(samples), max(samples))
    sweep = None
    if sweep_cases > 0:
        sweep = measure_throughput(None, sweep_cases, 2, sweep_t_end, engine="compiled")
    targets = {f"engine_over_dostep.{k}": v / dostep_us for k, v in us.items()
               if math.isfinite(dostep_us)}  # fmt: skip
    if sweep is not None:
        targets["compiled_sweep_cases_per_s"] = sweep.cases_per_s
    return EngineBench(us, spread, dostep_us, sweep, fmu_sweep, "", targets)


def engine_lines(e: EngineBench | None) -> list[str]:
    """Item 11's lines of the report."""
    if e is None or e.problem:
        return [f"11 compiled engine: not measured ({e.problem if e else 'not run'})"]
    lines = []
    for name, us in e.us_per_step.items():
        low, high = e.spread_us[name]
        text = f"{us:9.2f}  ({low:.2f} .. {high:.2f})"
        lines.append(f"{'11 compiled loop, ' + name + ', per step':<48} {text:>30}")
        lines.append(f"{'    x one HHA_native fmi2DoStep':<48} {us / e.dostep_us:>29.2f}x")
    if e.sweep is not None:
        w = e.sweep
        fmu = e.fmu_sweep.cases_per_s if e.fmu_sweep is not None else math.nan
        lines += [
            f"{'11 sweep, compiled engine, cases per second':<48} {w.cases_per_s:>30.2f}",
            f"{'    the FMU engine (item 10), cases per second':<48} {fmu:>30.2f}",
            f"{'    cases, workers, mean case where it ran (s)':<48} "
            f"{f'{w.cases}, {w.workers}, {w.mean_case_s:.4f}':>30}",
            f"{'    1-minute load average after it':<48} {w.load_avg:>30.2f}",
        ]
    return lines


def main(argv: list[str] | None = None) -> int:
    """``python -m hha_experiments.bench_engine [--quick] [--json PATH]``: item 11 alone,
    with what it is compared with (one ``HHA_native`` ``fmi2DoStep`` through ctypes and
    item 10's sweep through ``HHA_native``) measured in the same run."""
    import argparse
    import json
    import os
    from pathlib import Path

    from fmu.native import ensure_native_fmu
    from hha_experiments.bench import BenchSettings, bench_dostep

    parser = argparse.ArgumentParser(prog="python -m hha_experiments.bench_engine")
    parser.add_argument("--quick", action="store_true", help="short runs, as hha bench --quick")
    parser.add_argument("--json", type=Path, default=None, metavar="PATH", help="write JSON")
    args = parser.parse_args(argv)
    cfg = BenchSettings.quick() if args.quick else BenchSettings()
    native = ensure_native_fmu()
    dostep = bench_dostep(native, cfg).median
    fmu_sweep = measure_throughput(native, cfg.sweep_cases, 2, cfg.sweep_t_end)
    e = bench_engine(cfg.repeats, dostep, cfg.engine_sweep_cases, cfg.sweep_t_end, fmu_sweep)
    print("\n".join(engine_lines(e)))
    print(f"1-minute load average at the end: {os.getloadavg()[0]:.2f}")
    if args.json is not None:
        block = {"engine": e.to_json(), "sweep": e.sweep_json(fmu_sweep.to_json())}
        args.json.write_text(json.dumps(block, indent=2) + "\n", encoding="utf-8")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
