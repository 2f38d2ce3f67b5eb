"""The HHA FMU as a file: build, reproducibility, rebuild rule and modelDescription.xml."""

from __future__ import annotations

import ast
import os
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

from fmu.build import build_fmu, ensure_fmu, rewrite_imports, runtime_modules, source_files
from fmu.hha_slave import VARIABLES

EXPECTED = {
    # name: (causality, variability, unit)
    **{f"tau{j}": ("input", "continuous", "N") for j in (1, 2, 3)},
    **{f"q{j}": ("output", "continuous", "m") for j in (1, 2, 3)},
    **{f"dq{j}": ("output", "continuous", "m/s") for j in (1, 2, 3)},
    **{f"D{j}": ("output", "continuous", "N") for j in (1, 2, 3)},
    **{f"q{j}_0": ("parameter", "fixed", "m") for j in (1, 2, 3)},
    **{f"dq{j}_0": ("parameter", "fixed", "m/s") for j in (1, 2, 3)},
    "payload_mass": ("parameter", "tunable", "kg"),
    "mass_scale": ("parameter", "tunable", "1"),
    "disturbance_gain": ("parameter", "tunable", "1"),
    "substeps": ("parameter", "fixed", None),
    "plant_core": ("calculatedParameter", "fixed", None),
}


@pytest.fixture(scope="module")
def model_description(hha_fmu_path: Path):
    from fmpy import read_model_description

    return read_model_description(str(hha_fmu_path))


def test_validate_fmu_reports_nothing(hha_fmu_path: Path) -> None:
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(hha_fmu_path)) == []


def test_variables_causality_variability_units(model_description) -> None:
    md = model_description
    found = {v.name: (v.causality, v.variability, v.unit) for v in md.modelVariables}
    assert found == EXPECTED
    for v in md.modelVariables:
        assert v.description, v.name
        if v.unit is not None:
            assert f"{v.unit}" in v.description, (v.name, v.description)
    assert [v.name for v in md.modelVariables] == [v.name for v in VARIABLES]
    assert [v.valueReference for v in md.modelVariables] == list(range(len(VARIABLES)))


def test_start_values_are_the_paper_defaults(model_description) -> None:
    start = {v.name: v.start for v in model_description.modelVariables}
    assert (start["q1_0"], start["q2_0"], start["q3_0"]) == ("0.22", "0.17", "0.1")
    assert (start["dq1_0"], start["dq2_0"], start["dq3_0"]) == ("0.0", "0.0", "0.0")
    assert start["disturbance_gain"] == "1.0"
    assert start["mass_scale"] == "1.0"
    assert start["substeps"] == "1"
    assert all(start[f"tau{j}"] == "0.0" for j in (1, 2, 3))
    assert all(start[n] is None for n in EXPECTED if EXPECTED[n][0] == "output")


def test_unit_definitions_give_si_base_units(model_description) -> None:
    units = {u.name: u.baseUnit for u in model_description.unitDefinitions}
    assert set(units) == {"m", "m/s", "N", "kg", "1"}
    assert (units["N"].kg, units["N"].m, units["N"].s) == (1, 1, -2)
    assert (units["m/s"].m, units["m/s"].s) == (1, -1)
    assert units["kg"].kg == 1 and units["m"].m == 1
    assert all(getattr(units["1"], k) == 0 for k in ("kg", "m", "s", "A", "K", "mol", "cd"))


def test_model_structure(model_description) -> None:
    md = model_description
    outputs = {u.variable.name: u.dependencies for u in md.outputs}
    assert outputs == {n: [] for n in EXPECTED if EXPECTED[n][0] == "output"}
    initial = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.initialUnknowns}
    assert initial["q2"] == ["q2_0"]
    assert initial["dq3"] == ["dq3_0"]
    assert initial["D1"] == ["disturbance_gain", "dq1_0", "q1_0"]
    assert initial["plant_core"] == []
    assert set(initial) == set(outputs) | {"plant_core"}


def test_header_default_experiment_and_capabilities(model_description) -> None:
    md = model_description
    assert md.coSimulation.modelIdentifier == "HHA"
    assert md.author and md.license == "MIT" and "humanoid arm" in md.description
    de = md.defaultExperiment
    assert (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (0.0, 4.0, 0.001)
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.needsExecutionTool  # it needs a CPython interpreter: see fmu/README.md
    assert not cs.canBeInstantiatedOnlyOncePerProcess
    assert md.guid.startswith("{") and md.guid.endswith("}")


def test_stroke_limits_are_min_max(model_description) -> None:
    from hha_plant import ArmParams

    lo_hi = {v.name: (v.min, v.max) for v in model_description.modelVariables}
    for j, (lo, hi) in enumerate(ArmParams().stroke_ranges, start=1):
        assert lo_hi[f"q{j}"] == lo_hi[f"q{j}_0"] == (str(lo), str(hi))


def test_fmu_carries_the_plant_and_slave_sources(hha_fmu_path: Path) -> None:
    """The slave and every project module its imports reach, under the FMU's own names
    (``fmu.build.private_names``), the imports of them rewritten and nothing else."""
    root = Path(__file__).resolve().parents[1]
    runtime = runtime_modules(root / "fmu" / "hha_slave.py")
    assert {"__init__.py", "integrator.py", "dynamics.py", "params.py", "native_core.py"} <= {
        f.name for f in runtime["hha_plant"]}  # fmt: skip
    assert {f.name for f in runtime["fmu"]} == {"__init__.py", "table_slave.py"}
    tops = {*runtime, "pythonfmu"}
    assert tops == {"fmu", "hha_plant", "hha_vocabulary", "pythonfmu"}
    with zipfile.ZipFile(hha_fmu_path) as zf:
        names = set(zf.namelist())
        module = zf.read("resources/slavemodule.txt").decode()
        package = f"{module}_modules"
        assert module.startswith("hha_slave_")
        for pkg, files in runtime.items():
            for source in files:
                carried = zf.read(f"resources/{package}/{pkg}/{source.name}")
                assert carried == rewrite_imports(source.read_bytes(), tops, package)
        slave = (root / "fmu" / "hha_slave.py").read_bytes()
        assert zf.read(f"resources/{module}.py") == rewrite_imports(slave, tops, package)
    bundled = {n.split("/")[-1] for n in names if n.startswith(f"resources/{package}/hha_plant/")}
    assert bundled == {f.name for f in runtime["hha_plant"]}
    assert "commands.py" not in bundled  # the CLI module is not runtime code
    assert not any(n.startswith(("resources/hha_plant/", "resources/pythonfmu/")) for n in names)
    assert f"resources/{package}/pythonfmu/fmi2slave.py" in names
    assert "binaries/linux64/HHA.so" in names
    assert not any("__pycache__" in n for n in names)


def test_fmu_runtime_code_imports_only_the_standard_library(hha_fmu_path: Path) -> None:
    """Every import statement (also inside functions) of the slave and the bundled code
    names a standard-library module or the FMU's own package of modules (the plant,
    the slave base and pythonfmu: stdlib-only)."""
    with zipfile.ZipFile(hha_fmu_path) as zf:
        package = zf.read("resources/slavemodule.txt").decode() + "_modules"
        allowed = set(sys.stdlib_module_names) | {"__future__", package}
        sources = [n for n in zf.namelist() if n.startswith("resources/") and n.endswith(".py")]
        for name in sources:
            for node in ast.walk(ast.parse(zf.read(name))):
                if isinstance(node, ast.Import):
                    tops = [a.name.split(".")[0] for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0:
                    tops = [(node.module or "").split(".")[0]]
                else:
                    continue
                assert set(tops) <= allowed, (name, tops)


def test_rewrite_imports_touches_only_imports_of_the_bundled_packages() -> None:
    source = (b"from __future__ import annotations\nimport json\nfrom fmu.table_slave import (\n"
              b"    TableSlave,\n)\nfrom . import x\ntext = 'from fmu import y'\n"
              b"def f():\n    from hha_plant import rk4_step\n")  # fmt: skip
    out = rewrite_imports(source, {"fmu", "hha_plant"}, "p_modules")
    assert out == source.replace(b"from fmu.table", b"from p_modules.fmu.table").replace(
        b"from hha_plant", b"from p_modules.hha_plant")  # fmt: skip
    with pytest.raises(ValueError, match="import hha_plant"):
        rewrite_imports(b"import hha_plant.params\n", {"hha_plant"}, "p_modules")


def test_build_is_reproducible(tmp_path: Path, hha_fmu_path: Path) -> None:
    again = build_fmu(tmp_path / "again" / "HHA.fmu")
    assert again.read_bytes() == hha_fmu_path.read_bytes()
    root = ET.fromstring(zipfile.ZipFile(again).read("modelDescription.xml"))
    assert "generationDateAndTime" not in root.attrib


def test_build_rejects_a_path_without_fmu_suffix(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"\.fmu"):
        build_fmu(tmp_path / "HHA.zip")


def test_ensure_fmu_builds_only_when_missing_or_stale(tmp_path: Path) -> None:
    path = tmp_path / "out" / "HHA.fmu"
    assert ensure_fmu(path) == path and path.is_file()
    stamp = path.stat().st_mtime_ns
    assert ensure_fmu(path) == path
    assert path.stat().st_mtime_ns == stamp  # up to date: not rebuilt
    oldest_source = min(f.stat().st_mtime for f in source_files())
    os.utime(path, (oldest_source - 10, oldest_source - 10))
    ensure_fmu(path)
    assert path.stat().st_mtime >= max(f.stat().st_mtime for f in source_files())


def test_sources_cover_slave_builder_and_plant() -> None:
    names = {(f.parent.name, f.name) for f in source_files()}
    assert {("fmu", "hha_slave.py"), ("fmu", "build.py"), ("hha_plant", "integrator.py")} <= names
