"""``run_benchmark``: items 1-11 in the order they run, the progress labels, then the
profiles of what missed its target."""

from __future__ import annotations

import dataclasses
import tempfile
from collections.abc import Callable
from pathlib import Path

from hha_ctrl.config import CONTROLLER_NAMES
from hha_experiments.bench.accuracy import bench_accuracy
from hha_experiments.bench.floor import build_floor_fmu
from hha_experiments.bench.fmu_steps import (
    bench_floor,
    bench_hha_fmu,
    bench_paired_ratio,
    plant_core,
)
from hha_experiments.bench.fuzzy import bench_fuzzy
from hha_experiments.bench.in_process import bench_controllers, bench_inprocess
from hha_experiments.bench.loop import bench_loop
from hha_experiments.bench.machine import controller_core, machine_info
from hha_experiments.bench.native import bench_native
from hha_experiments.bench.report import BenchReport
from hha_experiments.bench.settings import BenchSettings
from hha_experiments.bench_engine import bench_engine
from hha_experiments.profile import Profile, case_profile, loop_profile
from hha_experiments.sweep.throughput import measure_throughput


def run_benchmark(
    fmu_path: Path,
    cfg: BenchSettings | None = None,
    progress: Callable[[str], None] | None = None,
) -> BenchReport:
    """Run items 1-10 with the HHA FMU at ``fmu_path`` (items 2, 5, 9) and the native FMUs
    built here (items 8, 9, 10), then profile what missed its target; ``progress(label)``
    before each."""
    cfg = cfg or BenchSettings()
    say = _InOrder(progress or (lambda _label: None), 11 if cfg.sweep_cases > 0 else 10)
    from fmu.select import describe_fmu

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        say("1/10 trivial FMU floor (pythonfmu, 3 in, 9 out)")
        floor_fmu = build_floor_fmu(work)
        floor = bench_floor(cfg, floor_fmu)
        native = bench_native(cfg, work, say)
        native_path = work / "HHA_native.fmu" if native is not None else None
        say("9/10 the targets' ratios, floor and FMU in pairs")
        paired = {"pythonfmu_over_floor": bench_paired_ratio(floor_fmu, fmu_path, cfg)}
        if native is not None:
            paired["native_over_floor"] = bench_paired_ratio(
                work / "HHA_native_floor.fmu", work / "HHA_native.fmu", cfg)
        say("2/10 HHA FMU alone")
        fmu_t = bench_hha_fmu(fmu_path, cfg)
        say("3/10 plant in process")
        inproc = bench_inprocess(cfg)
        say("4/10 controller steps")
        ctrl = bench_controllers(cfg)
        say("5/10 full loops through the FMU")
        loop, rtf = bench_loop(fmu_path, cfg)
        say("6/10 fuzzy scheduler vs scikit-fuzzy")
        fz, skf, fz_diff = bench_fuzzy(cfg)
        say("7/10 accuracy vs DOP853 reference")
        acc = bench_accuracy(cfg)
        sweep_path = native_path or Path(fmu_path)
        sweep_fmu = describe_fmu(sweep_path, with_path=False)
        sweep = None
        if cfg.sweep_cases > 0:
            say(f"10/10 sweep of the paper scenario on 2 workers ({sweep_fmu})")
            sweep = measure_throughput(sweep_path, cfg.sweep_cases, 2, cfg.sweep_t_end)
        say("11/11 the compiled closed loop, and its sweep on 2 workers")
        dostep = native.dostep_us.median if native is not None else float("nan")
        engine = bench_engine(cfg.repeats, dostep, cfg.engine_sweep_cases, cfg.sweep_t_end,
                              sweep)  # fmt: skip
        report = BenchReport(
            machine=machine_info(), settings=cfg, floor_us_per_step=floor,
            fmu_us_per_step=fmu_t, inprocess_us_per_step=inproc, controller_us=ctrl,
            loop_us_per_step=loop, real_time_factor=rtf, fuzzy_us=fz, skfuzzy_us=skf,
            fuzzy_max_abs_diff=fz_diff, max_position_error_m=max(acc.values()),
            position_error_by_controller_m=acc, fmu=describe_fmu(fmu_path, with_path=False),
            fmu_core=plant_core(fmu_path), native=native, paired_ratios=paired, sweep=sweep,
            sweep_fmu=sweep_fmu, controller_core=controller_core(), engine=engine,
        )  # fmt: skip
        profiles = missed_target_profiles(report, Path(fmu_path), native_path, sweep_path, say)
    return dataclasses.replace(report, profiles=profiles)


class _InOrder:
    """Progress labels counted in the order the parts run: a label ``"N/M what"`` (N the
    item's number in the report) becomes ``"k/total item N: what"``; others pass as
    they are."""

    def __init__(self, say: Callable[[str], None], total: int) -> None:
        self.say, self.total, self.done = say, total, 0

    def __call__(self, label: str) -> None:
        number, sep, what = label.partition(" ")
        item = number.split("/")[0]
        if not (sep and "/" in number and item.isdigit()):
            self.say(label)
            return
        self.done += 1
        self.say(f"{self.done}/{self.total} item {item}: {what}")


def missed_target_profiles(
    report: BenchReport,
    fmu_path: Path,
    native_path: Path | None,
    sweep_path: Path,
    say: Callable[[str], None],
) -> tuple[Profile, ...]:
    """A profile of every loop (per FMU and controller) and of one sweep case whose target
    ``report`` misses: where the time went."""
    missed = {k for k, t in report.targets().items() if t["judged"] and not t["met"]}
    t_end = min(report.settings.profile_t_end, report.settings.loop_t_end)
    out = []
    for name in CONTROLLER_NAMES:
        if {f"loop_over_floor.{name}", f"real_time_factor.{name}"} & missed:
            say(f"profile: {name} loop via the FMU (missed target)")
            out.append(loop_profile(fmu_path, name, t_end))
        if f"native_loop_us.{name}" in missed and native_path is not None:
            say(f"profile: {name} loop via HHA_native (missed target)")
            p = loop_profile(native_path, name, t_end)
            out.append(dataclasses.replace(p, what=p.what + " via HHA_native"))
    if "sweep_cases_per_s" in missed:
        say("profile: one sweep case (missed target)")
        out.append(case_profile(sweep_path, "fsmc-eso", report.settings.sweep_t_end))
    return tuple(out)
