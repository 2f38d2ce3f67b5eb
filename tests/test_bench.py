"""``hha bench --quick`` runs end to end (so the benchmark cannot rot); no timing is asserted."""

from __future__ import annotations

import json
import math
from pathlib import Path

from hha_cli import main

CONTROLLERS = {"smc", "smc-eso", "fsmc-eso"}


def test_bench_quick_writes_every_documented_figure(tmp_path: Path, capsys) -> None:
    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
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
    assert set(data["targets"]) == {"pythonfmu_over_floor", "native_over_floor",
                                    "native_dostep_us"}  # fmt: skip
    for target in data["targets"].values():
        assert target["met"] == (target["value"] <= target["limit"])
