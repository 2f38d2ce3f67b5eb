"""The HHA FMU in hosts other than fmpy: a C master (no Python in it) and a
standard-library-only Python master in a virtual environment without numpy.

The C master needs what any non-Python FMI tool needs for a pythonfmu FMU (see
fmu/README.md): the CPython shared library loaded globally before the FMU's library
(here ``LD_PRELOAD``) and ``PYTHONHOME`` for the interpreter's standard library. It runs
with a ``PYTHONPATH`` entry whose ``numpy`` package raises ImportError, so an FMU that
imported numpy would fail to instantiate there.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

HOSTS = Path(__file__).resolve().parent / "fmu_hosts"
OUTPUTS = ("q1", "q2", "q3", "dq1", "dq2", "dq3", "D1", "D2", "D3")
TAU = (-16.7, -6.2, 12.6)  # N, about static balance at q(0): stays inside the strokes
STOP, STEP = 1.0, 1e-3  # s


@pytest.fixture(scope="module")
def fmpy_result(hha_module_instance) -> dict[str, float]:
    """Outputs at t = 1 s under constant thrust TAU, through fmpy's FMU2Slave."""
    instance = hha_module_instance("fmpy")
    instance.initialize()
    for n in range(round(STOP / STEP)):
        instance.set(tau1=TAU[0], tau2=TAU[1], tau3=TAU[2])
        assert instance.step(n * STEP, STEP) == 0
    return dict(zip(OUTPUTS, instance.get(*OUTPUTS), strict=True))


@pytest.fixture(scope="module")
def c_host(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The C master, compiled with gcc."""
    gcc = shutil.which("gcc")
    assert gcc is not None, "the C-host test needs gcc on PATH"
    exe = tmp_path_factory.mktemp("c_host") / "fmi2_host"
    subprocess.run(
        [gcc, "-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", "-o", str(exe),
         str(HOSTS / "fmi2_host.c"), "-ldl", "-lm"],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    return exe


def _libpython() -> Path:
    libdir, soname = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    path = Path(libdir or "", soname or "")
    assert path.is_file(), f"this Python has no shared libpython ({path}); it cannot be embedded"
    return path


def _run_c_host(c_host: Path, fmu_dir: Path, tmp_path: Path, *extra: str):
    blocker = tmp_path / "no_numpy" / "numpy"
    blocker.mkdir(parents=True)
    (blocker / "__init__.py").write_text('raise ImportError("numpy is not available here")\n')
    env = {
        "PATH": os.environ.get("PATH", "/usr/bin:/bin"),
        "LD_PRELOAD": str(_libpython()),
        "PYTHONHOME": sys.base_prefix,
        "PYTHONPATH": str(blocker.parent),
        "PYTHONNOUSERSITE": "1",
    }
    args = [str(c_host), str(fmu_dir), str(STOP), str(STEP), *(repr(x) for x in TAU), *extra]
    return subprocess.run(args, env=env, capture_output=True, text=True, timeout=120)


def _results(stdout: str) -> dict[str, float]:
    pairs = (line.removeprefix("RESULT ").split("=", 1) for line in stdout.splitlines()
             if line.startswith("RESULT "))  # fmt: skip
    return {name: float(value) for name, value in pairs}


def test_c_host_matches_fmpy(c_host: Path, hha_fmu_dir: Path, tmp_path: Path, fmpy_result) -> None:
    run = _run_c_host(c_host, hha_fmu_dir, tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    result = _results(run.stdout)
    assert result.pop("time") == STOP
    assert result == fmpy_result  # bit-identical: same Python code on the same numbers
    logs = [line for line in run.stdout.splitlines() if line.startswith("LOG")]
    assert len(logs) == 1 and "plant core: c (" in logs[0]  # the only message: which core


def test_c_host_survives_bad_inputs(c_host: Path, hha_fmu_dir: Path, tmp_path: Path,
                                    fmpy_result) -> None:  # fmt: skip
    run = _run_c_host(c_host, hha_fmu_dir, tmp_path, "--bad-inputs")
    assert run.returncode == 0, run.stdout + run.stderr  # no crash, also at unload/exit
    cases = {line.split()[1]: line for line in run.stdout.splitlines() if line.startswith("CASE")}
    assert set(cases) == {"nan_thrust", "inf_thrust", "zero_step", "negative_step",
                          "leaves_stroke"}  # fmt: skip
    for line in cases.values():
        assert "status=2 lastSuccessfulTime=0 unchanged=1" in line, line
    logs = [line for line in run.stdout.splitlines()
            if line.startswith("LOG") and "plant core:" not in line]  # fmt: skip
    assert len(logs) == 5 and all(line.startswith("LOG status=2 ") for line in logs)
    assert "tau1 = nan N" in logs[0] and "tau1 = inf N" in logs[1]
    assert "communicationStepSize = 0.0 s" in logs[2]
    assert "communicationStepSize = -0.001 s" in logs[3]
    assert "cannot be assembled" in logs[4] or "left the stroke range" in logs[4]
    result = _results(run.stdout)
    result.pop("time")
    assert result == fmpy_result  # the refused steps changed nothing


def test_stdlib_host_runs_the_fmu_without_numpy(hha_fmu_dir: Path, tmp_path: Path,
                                                fmpy_result) -> None:  # fmt: skip
    """A fresh virtual environment (no packages at all) runs the FMU via ctypes."""
    base_python = getattr(sys, "_base_executable", None) or sys.executable
    venv = tmp_path / "venv_without_numpy"
    subprocess.run([base_python, "-m", "venv", "--without-pip", str(venv)], check=True,
                   capture_output=True, timeout=120)  # fmt: skip
    python = venv / "bin" / "python"
    run = subprocess.run(
        [str(python), "-I", str(HOSTS / "stdlib_host.py"), str(hha_fmu_dir), str(STOP),
         str(STEP), *(repr(x) for x in TAU)],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )  # fmt: skip
    assert run.returncode == 0, run.stdout + run.stderr
    report = json.loads(run.stdout)
    assert report["prefix"] == str(venv)
    assert report["numpy_importable"] is False  # the environment has no numpy at all
    assert report["numpy_imported"] is False
    assert Path(report["plant_module"]).is_relative_to(hha_fmu_dir / "resources")
    assert report["plain_hha_plant_imported"] is False  # the FMU's copy has its own name
    assert report["worst_status"] == 0
    assert len(report["messages"]) == 1 and report["messages"][0].startswith("plant core: c (")
    assert math.isclose(report["time"], STOP)
    assert report["outputs"] == fmpy_result
