"""``python -m hha_experiments.bench_engine --quick`` (bench item 11 alone) runs end to end
and writes the keys docs/bench.md names; an unbuilt engine is reported, not raised."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from hha_experiments import bench_engine, engine


def test_item_11_alone_writes_its_keys(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "engine.json"
    assert bench_engine.main(["--quick", "--json", str(out)]) == 0
    assert "11 compiled loop, fsmc-eso, per step" in capsys.readouterr().out
    data = json.loads(out.read_text())
    e, sweep = data["engine"], data["sweep"]
    assert set(e["us_per_step"]) == {"smc", "smc-eso", "fsmc-eso"} and e["dostep_us"] > 0
    for name, us in e["us_per_step"].items():
        assert e["over_dostep"][name] == us / e["dostep_us"]
    assert sweep["engine"] == "compiled" and sweep["cases"] == 30 and sweep["completed"] == 30
    assert sweep["fmu_cases_per_s"] == sweep["fmu_sweep"]["cases_per_s"] > 0
    assert math.isfinite(sweep["cases_per_s"]) and sweep["cases_per_s"] > 0


def test_an_unbuilt_engine_says_how_to_build_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(engine, "ENGINE_LIBRARY", tmp_path / "missing.so")
    monkeypatch.setattr(engine, "_LIBRARY", [])
    problem = engine.engine_problem()
    assert problem is not None and "hha build-core" in problem and "\n" not in problem
    assert engine.default_engine() == "fmu"
    measured = bench_engine.bench_engine(1, 2.0, 0, 4.0)
    assert measured.problem == problem and not measured.us_per_step
    assert bench_engine.engine_lines(measured) == [
        f"11 compiled engine: not measured ({problem})"]  # fmt: skip
