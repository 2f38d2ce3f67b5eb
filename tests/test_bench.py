"""``hha bench --quick`` runs end to end (so the benchmark cannot rot); no timing is asserted."""

from __future__ import annotations

import json
import math
from pathlib import Path

from hha_cli import main

CONTROLLERS = {"smc", "smc-eso", "fsmc-eso"}


def _check_native_loops(native: dict, printed: str) -> None:
    """Issue #20: the native controller FMU and the closed loop of the two native FMUs."""
    assert math.isfinite(native["controller_us_per_step"]) and native["controller_us_per_step"] > 0
    for key in ("closed_loop_us_per_step", "closed_loop_over_floor"):
        assert set(native[key]) == CONTROLLERS, key
        assert all(math.isfinite(v) and v > 0 for v in native[key].values()), key
    assert "native SSP loop, fsmc-eso" in printed


def test_bench_quick_writes_every_documented_figure(tmp_path: Path, capsys) -> None:
    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--json", str(out)]) == 0
    captured = capsys.readouterr()
    printed = captured.out
    # progress counted in the order the parts run (issue #22: it read 1/10, 8/9, 9/10, 2/10)
    counters = [line.split()[1] for line in captured.err.splitlines()
                if line.startswith("[bench] ") and "/" in line.split()[1]]  # fmt: skip
    assert counters == [f"{k}/11" for k in range(1, 12)], captured.err
    # a quick run judges only what it measures as the full run does; the rest says so
    assert "NOT met" not in [line for line in printed.splitlines() if "cases/s" in line][-1]
    assert "quick: not judged" in printed
    assert "trivial FMU floor (3 in, 9 out)" in printed and "machine:" in printed
    assert "native floor (3 in, 9 out)" in printed and "targets" in printed
    data = json.loads(out.read_text())
    for key in ("floor_us_per_step", "fmu_us_per_step", "inprocess_us_per_step", "fuzzy_us",
                "skfuzzy_us"):  # fmt: skip
        assert math.isfinite(data[key]) and data[key] > 0, key
    for key in ("controller_us", "loop_us_per_step", "real_time_factor"):
        assert set(data[key]) == CONTROLLERS, key
        assert all(math.isfinite(v) and v > 0 for v in data[key].values()), key
    # results, not timings: scikit-fuzzy's outputs on the fine universe, the plant's accuracy
    assert data["fuzzy_max_abs_diff"] <= 1e-4
    assert set(data["position_error_by_controller_m"]) == CONTROLLERS
    assert 0 <= data["max_position_error_m"] <= 1e-6
    for field in ("cpu", "cores", "python", "numpy"):
        assert data["machine"][field]
    # issue #11: the native FMUs, the core the pythonfmu FMU ran, the three targets
    assert data["fmu_core"] == "c" and data["fmu"].startswith("HHA (pythonfmu, plant core c)")
    native = data["native"]
    for key in ("floor_us_per_step", "fmu_us_per_step", "dostep_us", "floor_dostep_us"):
        assert math.isfinite(native[key]) and native[key] > 0, key
    for key in ("loop_us_per_step", "real_time_factor"):
        assert set(native[key]) == CONTROLLERS, key
    _check_native_loops(native, printed)
    per_loop = {f"{k}.{c}" for k in ("loop_over_floor", "real_time_factor", "native_loop_us",
                                     "closed_loop_over_floor") for c in CONTROLLERS}  # fmt: skip
    per_loop |= {f"engine_over_dostep.{c}" for c in CONTROLLERS}
    assert set(data["targets"]) == {"pythonfmu_over_floor", "native_over_floor",
                                    "native_dostep_us", "sweep_cases_per_s",
                                    "compiled_sweep_cases_per_s", *per_loop}  # fmt: skip
    for target in data["targets"].values():
        value, limit = target["value"], target["limit"]
        assert target["met"] == (value <= limit if target["sense"] == "<=" else value >= limit)
    _check_sweeps_and_engine(data, native)
    # every missed loop or sweep target comes with a profile whose parts add up to its run
    profiled = {"loop_over_floor", "real_time_factor", "native_loop_us", "sweep_cases_per_s"}
    missed = [k for k, t in data["targets"].items()
              if t["judged"] and not t["met"] and k.split(".")[0] in profiled]  # fmt: skip
    sweeps = {"sweep_cases_per_s", "compiled_sweep_cases_per_s"}
    assert not any(data["targets"][k]["judged"] for k in sweeps)
    assert all(t["judged"] for k, t in data["targets"].items() if k not in sweeps)
    assert bool(data["profiles"]) == bool(missed)
    for profile in data["profiles"]:
        assert sum(profile["parts_s"].values()) <= profile["total_s"] * 1.001
        assert sum(profile["parts_s"].values()) >= profile["total_s"] * 0.9
    assert ("where the time went" in printed) == bool(data["profiles"])


def _check_sweeps_and_engine(data: dict, native: dict) -> None:
    """Issue #12: the sweep on two workers, with the load average beside it; issue #24: on
    the compiled engine (sweep.cases_per_s), the FMU's rate beside it, and the engine's
    per-step time per controller."""
    sweep = data["sweep"]
    assert sweep["engine"] == "compiled" and sweep["fmu_cases_per_s"] > 0
    assert sweep["workers"] == 2 and sweep["cases"] == 30 and sweep["completed"] == 30
    for block in (sweep, sweep["fmu_sweep"]):
        assert math.isfinite(block["cases_per_s"]) and block["cases_per_s"] > 0
        assert math.isfinite(block["load_avg"]) and block["load_avg"] >= 0
        assert block["mean_case_s"] > 0 and math.isfinite(block["overhead_per_case_s"])
    assert sweep["fmu_sweep"]["cases"] == 3
    assert sweep["fmu_cases_per_s"] == sweep["fmu_sweep"]["cases_per_s"]
    engine = data["engine"]
    assert set(engine["us_per_step"]) == CONTROLLERS and not engine["problem"]
    for name, us in engine["us_per_step"].items():
        assert 0 < us < native["loop_us_per_step"][name], name  # no FMI: faster than via it
        assert engine["over_dostep"][name] == us / native["dostep_us"]


def test_bench_fuzzy_times_python_floats_on_distinct_points(monkeypatch) -> None:
    """Item 6 feeds the scheduler what the loop feeds it (tuples of Python floats, not
    numpy scalars, whose arithmetic is about twice as slow), a new point per call."""
    import numpy as np

    from hha_ctrl.fuzzy import FuzzyScheduler
    from hha_experiments.bench import BenchSettings, bench_fuzzy, fuzzy_inputs

    seen: list[tuple[tuple[float, ...], tuple[float, ...]]] = []
    original = FuzzyScheduler.evaluate

    def spy(self, e, de):
        seen.append((e, de))
        return original(self, e, de)

    monkeypatch.setattr(FuzzyScheduler, "evaluate", spy)
    cfg = BenchSettings(repeats=2, fuzzy_evaluations=40, fuzzy_points=100, fuzzy_check_points=2)
    ours, _skf, diff = bench_fuzzy(cfg)
    assert ours.median > 0 and diff <= 1e-4
    assert len(seen) == 2 + 80  # the checked points, then the two timed batches
    timed = seen[2:]
    assert all(type(x) is float for e, de in timed for x in (*e, *de))
    assert all(type(e) is tuple and len(e) == len(de) == 3 for e, de in timed)
    assert len(set(timed)) == len(timed)  # no input twice: nothing to memoize
    # the pairs are the rows of the array, value for value
    points = np.arange(12.0).reshape(2, 6) / 7
    assert fuzzy_inputs(points) == [
        (tuple(points[0, :3]), tuple(points[0, 3:])),
        (tuple(points[1, :3]), tuple(points[1, 3:])),
    ]


def test_a_quick_bench_measures_its_judged_targets_as_the_full_run() -> None:
    """Its loops are as long as the full run's (a 0.2 s loop counted its set-up into the
    per-step time: 177 us/step against 21.6), fewer repeats only."""
    from hha_experiments.bench import TARGETS, BenchSettings

    quick, full = BenchSettings.quick(), BenchSettings()
    assert quick.loop_t_end == full.loop_t_end and quick.repeats < full.repeats
    judged = {key for key, *_ in TARGETS if quick.judges(key)}
    assert judged == {key for key, *_ in TARGETS} - {"sweep_cases_per_s",
                                                     "compiled_sweep_cases_per_s"}
    assert all(full.judges(key) for key, *_ in TARGETS)
