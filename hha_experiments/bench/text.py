"""The table ``hha bench`` prints from a :class:`~hha_experiments.bench.report.BenchReport`."""

from __future__ import annotations

from hha_ctrl.fuzzy import DEFAULT_READING, DEFAULT_SHAPE
from hha_experiments.bench.report import BenchReport, NativeBench
from hha_experiments.bench.targets import NOT_JUDGED
from hha_experiments.bench_engine import engine_lines


def format_report(r: BenchReport) -> str:
    """The table ``hha bench`` prints (median, then min .. max over repeats)."""
    m = r.machine
    lines = [
        f"machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, numpy {m['numpy']}, "
        f"fmpy {m['fmpy']}, pythonfmu {m['pythonfmu']}",
        f"repeats: {r.settings.repeats}; timings in us: median (min .. max)",
        f"items 2, 5: {r.fmu}",
        f"controller core (items 4-8): {r.controller_core}",
        "",
        f"{'item':<48} {'median (min .. max)':>30}",
        f"{'1 trivial FMU floor (3 in, 9 out), per step':<48} {r.floor_us_per_step.text():>30}",
        f"{'2 HHA FMU alone, per step':<48} {r.fmu_us_per_step.text():>30}",
        f"{'3 plant in process, per step':<48} {r.inprocess_us_per_step.text():>30}",
        f"{'  FMU overhead ratio (2 / 3)':<48} {r.fmu_overhead_ratio:>30.2f}",
    ]
    for name, t in r.controller_us.items():
        lines.append(f"{'4 controller step, ' + name:<48} {t.text():>30}")
    for name, t in r.loop_us_per_step.items():
        label = f"5 full loop via FMU, {name}, per step"
        lines.append(f"{label:<48} {t.text():>30}")
        ratio = t.median / r.floor_us_per_step.median
        lines.append(
            f"{'    real-time factor / x floor':<48} "
            f"{f'{r.real_time_factor[name]:.1f}x RT, {ratio:.1f}x floor':>30}"
        )
    lines += [
        f"{f'6 fuzzy, ours ({DEFAULT_READING}/{DEFAULT_SHAPE}), 3 joints':<48} "
        f"{r.fuzzy_us.text():>30}",
        f"{'    inputs: Python floats, as the loop feeds it':<48}",
        f"{'6 fuzzy, scikit-fuzzy, 3 joints':<48} {r.skfuzzy_us.text():>30}",
        f"{'    speed ratio':<48} {r.skfuzzy_us.median / r.fuzzy_us.median:>29.0f}x",
        f"{'    largest output difference (m/s^2)':<48} {r.fuzzy_max_abs_diff:>30.2e}",
    ]
    for name, err in r.position_error_by_controller_m.items():
        lines.append(f"{'7 position error vs DOP853 (m), ' + name:<48} {err:>30.2e}")
    lines += _native_lines(r.native)
    lines += _sweep_lines(r)
    lines += engine_lines(r.engine)
    lines += ["", "targets (this run; the ratios from item 9: floor and FMU in pairs):"]
    for t in r.targets().values():
        verdict = NOT_JUDGED if not t["judged"] else "met" if t["met"] else "NOT met"
        lines.append(
            f"  {t['what']:<52} {t['value']:8.2f} {t['sense']} {t['limit']:<4} {verdict}"
        )
    for p in r.profiles:
        lines += ["", p.text()]
    return "\n".join(lines)


def _sweep_lines(r: BenchReport) -> list[str]:
    w = r.sweep
    if w is None:
        return ["10 sweep: not run"]
    return [
        f"10 sweep: {w.cases} cases of the paper scenario ({w.completed} completed) on "
        f"{w.workers} workers, {r.sweep_fmu}",
        f"{'10 sweep, cases per second':<48} {w.cases_per_s:>30.2f}",
        f"{'    mean case where it ran (s)':<48} {w.mean_case_s:>30.3f}",
        f"{'    scheduling overhead per case (s)':<48} {w.overhead_per_case_s:>30.3f}",
        f"{'    cluster start (s, not in the rate)':<48} {w.startup_s:>30.1f}",
        f"{'    1-minute load average after it':<48} {w.load_avg:>30.2f}",
    ]


def _native_lines(n: NativeBench | None) -> list[str]:
    if n is None:
        return ["8 native FMUs: not measured (no C compiler)"]
    lines = [
        f"8 native: {n.fmu}",
        f"{'8 native floor (3 in, 9 out), per step':<48} {n.floor_us_per_step.text():>30}",
        f"{'8 HHA_native alone, per step':<48} {n.fmu_us_per_step.text():>30}",
        f"{'8 native floor, one fmi2DoStep (ctypes)':<48} {n.floor_dostep_us.text():>30}",
        f"{'8 HHA_native, one fmi2DoStep (ctypes)':<48} {n.dostep_us.text():>30}",
    ]
    for name, t in n.loop_us_per_step.items():
        lines.append(f"{'8 full loop via HHA_native, ' + name + ', per step':<48} {t.text():>30}")
        lines.append(f"{'    real-time factor':<48} {f'{n.real_time_factor[name]:.1f}x RT':>30}")
    if n.controller_us_per_step is not None:
        lines.append(f"{'8 HHAController_native, one step (fmpy)':<48} "
                     f"{n.controller_us_per_step.text():>30}")  # fmt: skip
    for name, t in n.closed_loop_us_per_step.items():
        lines.append(f"{'8 native SSP loop, ' + name + ', per step':<48} {t.text():>30}")
        lines.append(f"{'    x native floor (paired)':<48} "
                     f"{n.closed_loop_over_floor[name]:>29.2f}x")  # fmt: skip
    return lines
