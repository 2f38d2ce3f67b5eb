"""The native plant FMU HHA_native (issue #11): its interface, FMI validation, a C host
with an empty environment, a rebuild from its own sources, and building without a C
compiler. Its FMI behaviour (bit-identical results, rollback, reset, independent
instances, bad input) is tested with the pythonfmu FMU's in test_fmu_cosim.py and
test_fmu_bad_input.py, which run on every FMU of ``conftest.FMU_KINDS``."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
HOSTS = ROOT / "tests" / "fmu_hosts"
TAU = (-16.7, -6.2, 12.6)  # N, about static balance at q(0)
OUTPUTS = ("q1", "q2", "q3", "dq1", "dq2", "dq3", "D1", "D2", "D3")


def test_model_header_is_generated_from_the_variable_table() -> None:
    from fmu.native import MODEL_HEADER, model_header

    assert MODEL_HEADER.read_text() == model_header(), "run: python -m fmu.native"


def test_validate_fmu_reports_nothing(native_fmu_path: Path) -> None:
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(native_fmu_path)) == []


def _variables(md) -> list[tuple]:
    return [(v.name, v.valueReference, v.type, v.causality, v.variability, v.initial, v.unit,
             v.start, v.min, v.max, v.description) for v in md.modelVariables]  # fmt: skip


def test_same_interface_as_the_pythonfmu_fmu(native_fmu_path: Path, hha_fmu_path: Path) -> None:
    from fmpy import read_model_description

    native, python = (read_model_description(str(p)) for p in (native_fmu_path, hha_fmu_path))
    assert _variables(native) == _variables(python)
    assert [(u.name, str(u.baseUnit)) for u in native.unitDefinitions] == [
        (u.name, str(u.baseUnit)) for u in python.unitDefinitions]  # fmt: skip
    for kind in ("outputs", "initialUnknowns"):
        assert [(u.variable.name, [d.name for d in u.dependencies or []])
                for u in getattr(native, kind)] == [(u.variable.name, [d.name for d in
                u.dependencies or []]) for u in getattr(python, kind)]  # fmt: skip
    experiment = [(e.startTime, e.stopTime, e.stepSize)
                  for e in (native.defaultExperiment, python.defaultExperiment)]  # fmt: skip
    assert experiment[0] == experiment[1]
    cs, py_cs = native.coSimulation, python.coSimulation
    assert (cs.modelIdentifier, py_cs.modelIdentifier) == ("HHA_native", "HHA")
    assert not cs.needsExecutionTool and py_cs.needsExecutionTool
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert not cs.canBeInstantiatedOnlyOncePerProcess
    assert native.description == python.description and native.license == "MIT"


def test_fmu_carries_its_c_sources(native_fmu_path: Path) -> None:
    from fmpy import read_model_description

    md = read_model_description(str(native_fmu_path))
    listed = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert listed == ["hha_dynamics.c", "hha_step.c", "hha_fmi2.c", "fmi2_slave.c"]
    with zipfile.ZipFile(native_fmu_path) as zf:
        names = set(zf.namelist())
        for name in ("hha_dynamics.c", "hha_dynamics.h", "hha_step.c", "hha_step.h"):
            assert zf.read(f"sources/{name}") == (ROOT / "hha_plant" / "c" / name).read_bytes()
        for name in ("hha_fmi2.c", "hha_model.h", "fmi2_slave.c", "fmi2_slave.h"):
            assert zf.read(f"sources/{name}") == (ROOT / "fmu" / "c" / name).read_bytes()
    assert "binaries/linux64/HHA_native.so" in names
    assert not any(n.startswith("resources/") for n in names)  # nothing interpreted


def test_build_is_reproducible(native_fmu_path: Path, tmp_path: Path) -> None:
    from fmu.native import build_native_fmu

    again = build_native_fmu(tmp_path / "HHA_native.fmu")
    assert again.read_bytes() == native_fmu_path.read_bytes()


def _fmpy_run(fmu: Path, n_steps: int = 1000, h: float = 1e-3) -> np.ndarray:
    from fmpy import simulate_fmu

    result = simulate_fmu(str(fmu), start_values=dict(zip(("tau1", "tau2", "tau3"), TAU,
                          strict=True)), stop_time=n_steps * h, output_interval=h,
                          output=list(OUTPUTS))  # fmt: skip
    return np.array([result[n] for n in OUTPUTS])


@pytest.fixture(scope="module")
def c_host(tmp_path_factory: pytest.TempPathFactory) -> Path:
    gcc = shutil.which("gcc")
    assert gcc is not None, "the C-host test needs gcc on PATH"
    exe = tmp_path_factory.mktemp("c_host") / "fmi2_host"
    subprocess.run([gcc, "-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", "-o", str(exe),
                    str(HOSTS / "fmi2_host.c"), "-ldl", "-lm"], check=True)  # fmt: skip
    return exe


def _host_results(stdout: str) -> dict[str, float]:
    pairs = (line.removeprefix("RESULT ").split("=", 1) for line in stdout.splitlines()
             if line.startswith("RESULT "))  # fmt: skip
    return {name: float(value) for name, value in pairs}


def test_c_host_runs_it_with_an_empty_environment(c_host: Path, native_fmu_dir: Path,
                                                  hha_fmu_path: Path) -> None:  # fmt: skip
    """``env -i``: no PATH, no Python, no LD_PRELOAD. The outputs after 1 s equal those of
    the pythonfmu FMU run by fmpy, bit for bit; the bad inputs are discarded, unchanged."""
    args = ["env", "-i", str(c_host), str(native_fmu_dir), "1.0", "0.001", *map(repr, TAU)]
    run = subprocess.run(args, capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stdout + run.stderr
    result = _host_results(run.stdout)
    assert result.pop("time") == 1.0
    expected = _fmpy_run(hha_fmu_path)[:, -1]
    assert [result[n] for n in OUTPUTS] == list(expected)
    bad = subprocess.run([*args, "--bad-inputs"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 0, bad.stdout + bad.stderr
    cases = [line for line in bad.stdout.splitlines() if line.startswith("CASE")]
    assert len(cases) == 5
    assert all("status=2 lastSuccessfulTime=0 unchanged=1" in line for line in cases), cases
    logs = [line for line in bad.stdout.splitlines() if line.startswith("LOG status=2")]
    assert "tau1 = nan N is not a finite number" in logs[0]
    assert "communicationStepSize = -0.001 s must be a finite number > 0" in logs[3]


def test_fmpy_rebuilds_the_binary_from_its_sources(native_fmu_dir: Path, tmp_path: Path,
                                                   monkeypatch) -> None:  # fmt: skip
    """fmpy's build helper (CMake over fmpy's c-code) compiles sources/ into a new binary,
    which gives the same outputs as the shipped one, bit for bit."""
    from fmpy.build import build_platform_binary

    monkeypatch.setenv("PATH", f"{Path(sys.executable).parent}:{os.environ['PATH']}")
    assert shutil.which("cmake"), "fmpy's build helper needs cmake (the test extra has it)"
    rebuilt = tmp_path / "rebuilt"
    shutil.copytree(native_fmu_dir, rebuilt)
    binary = rebuilt / "binaries" / "linux64" / "HHA_native.so"
    binary.unlink()
    (tmp_path / "cmake").mkdir()
    build_platform_binary(rebuilt, build_dir=tmp_path / "cmake")
    assert binary.is_file()
    assert binary.read_bytes() != (native_fmu_dir / "binaries/linux64/HHA_native.so").read_bytes()
    np.testing.assert_array_equal(_fmpy_run(rebuilt, 500), _fmpy_run(native_fmu_dir, 500))


def test_both_fmus_side_by_side_in_one_process(native_fmu_dir: Path, hha_fmu_dir: Path) -> None:
    from conftest import HHAInstance

    native, python = HHAInstance(native_fmu_dir, "n"), HHAInstance(hha_fmu_dir, "p")
    try:
        assert (native.core, python.core) == ("c", "c")
        for instance in (native, python):
            instance.initialize()
        for n in range(200):
            for instance in (native, python):
                instance.set(tau1=TAU[0] + n * 0.05, tau2=TAU[1], tau3=TAU[2])
                assert instance.step(n * 1e-3, 1e-3) == 0
        assert native.get(*OUTPUTS) == python.get(*OUTPUTS)
    finally:
        native.free()
        python.free()


def test_without_a_compiler(tmp_path: Path, monkeypatch, capsys) -> None:
    """No C compiler: the native FMU is refused with one line naming what to install; the
    pythonfmu FMU is built with a warning and runs the pure-Python plant."""
    from conftest import HHAInstance

    from fmu.build import CoreWarning, build_fmu
    from fmu.compiler import CompilerNotFoundError
    from fmu.native import build_native_fmu
    from hha_cli import main

    monkeypatch.setenv("PATH", str(tmp_path))  # no gcc, cc or clang there
    monkeypatch.delenv("CC", raising=False)
    with pytest.raises(CompilerNotFoundError, match="install gcc"):
        build_native_fmu(tmp_path / "HHA_native.fmu")
    assert main(["build-fmu", "--native", "-o", str(tmp_path / "N.fmu")]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[-1].startswith("hha build-fmu: no C compiler found") and "install gcc" in out[-1]
    with pytest.warns(CoreWarning, match="pure-Python plant"):
        path = build_fmu(tmp_path / "HHA.fmu")
    with zipfile.ZipFile(path) as zf:
        assert not any(n.startswith("resources/binaries/") for n in zf.namelist())
        zf.extractall(tmp_path / "x")
    instance = HHAInstance(tmp_path / "x", "no_core")
    try:
        assert instance.core == "python"
        instance.initialize()
        assert instance.step(0.0, 1e-3) == 0
    finally:
        instance.free()
