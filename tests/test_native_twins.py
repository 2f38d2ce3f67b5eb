"""The native FMUs on the one FMI 2.0 layer fmu/c/fmi2_slave.c: the generated headers, the
native demo plant against its pythonfmu twin, the FMU state's refusal of malformed bytes,
and FMUs that stop by themselves when the run cannot go on (fmpy's command line and
``simulate_fmu``, each in a subprocess with a timeout)."""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

OUTPUTS = ("q1", "q2", "q3", "dq1", "dq2", "dq3", "D1", "D2", "D3")


def test_generated_headers_match_the_python_tables() -> None:
    from fmu.native import generated_headers

    for path, text in generated_headers().items():
        assert path.read_text() == text, f"{path.name}: run python -m fmu.native"


def test_native_demo_plant_validates_and_has_the_python_interface(
    native_demo_plant_fmu_path: Path, demo_plant_fmu_path: Path
) -> None:
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(native_demo_plant_fmu_path)) == []
    native, python = (read_model_description(str(p))
                      for p in (native_demo_plant_fmu_path, demo_plant_fmu_path))  # fmt: skip

    def table(md) -> list[tuple]:
        return [(v.name, v.valueReference, v.type, v.causality, v.variability, v.initial,
                 v.unit, v.start, v.min, v.max, v.description)
                for v in md.modelVariables]  # fmt: skip

    assert table(native) == table(python)
    assert [u.name for u in native.unitDefinitions] == [u.name for u in python.unitDefinitions]
    cs = native.coSimulation
    assert cs.modelIdentifier == "MassDamper3_native" and not cs.needsExecutionTool
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert native.description == python.description


def _thrust(t: float) -> tuple[float, float, float]:
    return (25.0 + 10.0 * np.sin(7 * t), 10.0 - 30.0 * t, 12.0 + 5.0 * np.cos(3 * t))


def _run(make, n: int, h: float = 1e-3, **start: float) -> np.ndarray:
    instance = make("md")
    instance.initialize(**start)
    rows = [instance.get(*OUTPUTS)]
    for k in range(n):
        tau = _thrust(k * h)
        instance.set(tau1=tau[0], tau2=tau[1], tau3=tau[2])
        assert instance.step(k * h, h) == 0
        rows.append(instance.get(*OUTPUTS))
    return np.array(rows)


@pytest.mark.parametrize("start", [{}, {"damping2": 0.0, "load3": -4.0, "mass1": 0.3}])
def test_native_demo_plant_is_bit_identical(native_demo_plant_instance, demo_plant_instance,
                                            start) -> None:  # fmt: skip
    assert np.array_equal(_run(native_demo_plant_instance, 500, **start),
                          _run(demo_plant_instance, 500, **start))  # fmt: skip


def test_native_demo_plant_refuses_as_the_python_one(native_demo_plant_instance,
                                                     demo_plant_instance) -> None:  # fmt: skip
    messages = []
    for make in (native_demo_plant_instance, demo_plant_instance):
        instance = make("bad")
        instance.initialize(mass2=-1.0)
        assert instance.step(0.0, 1e-3) == 2
        ok = make("nan")
        ok.initialize()
        ok.set(tau2=float("nan"))
        assert ok.step(0.0, 1e-3) == 2
        messages.append([m for _, m in instance.log + ok.log])
    assert messages[0] == messages[1]
    assert any("mass2 = -1.0 kg is not allowed: it must be a finite number > 0" in m
               for m in messages[0])  # fmt: skip


@pytest.mark.parametrize("fixture", ["native_fmu_dir", "native_demo_plant_fmu_path"])
def test_malformed_state_bytes_are_refused(request, fixture, tmp_path: Path) -> None:
    """Truncated, extended, wrong-version and random byte strings: fmi2Error with a message,
    the instance unchanged; a real state round-trips bit for bit."""
    import zipfile

    from conftest import HHAInstance
    from fmpy.fmi1 import FMICallException

    path = Path(request.getfixturevalue(fixture))
    if path.is_file():
        with zipfile.ZipFile(path) as zf:
            zf.extractall(tmp_path)
        path = tmp_path
    instance = HHAInstance(path, "state", "native")
    try:
        instance.initialize()
        instance.set(tau1=20.0, tau2=5.0, tau3=15.0)
        assert instance.step(0.0, 1e-3) == 0
        slave = instance.slave
        good = slave.serializeFMUstate(slave.getFMUstate())
        version = bytearray(good)
        version[good.index(b"/") + 1] ^= 0x7F  # the version in the format tag
        rng = np.random.default_rng(1)
        bad = [good[:-1], good[:10], b"", good + b"\0", bytes(version),
               bytes(rng.integers(0, 256, len(good), dtype=np.uint8))]  # fmt: skip
        before = instance.get(*OUTPUTS)
        for data in bad:
            instance.log.clear()
            with pytest.raises(FMICallException):
                slave.deSerializeFMUstate(data)
            assert any("cannot decode the serialized state" in m for s, m in instance.log if s == 3)
        assert instance.get(*OUTPUTS) == before
        state = slave.deSerializeFMUstate(good)
        assert slave.serializeFMUstate(state) == good
    finally:
        instance.free()


def _fmpy(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    fmpy = str(Path(sys.executable).with_name("fmpy"))  # the console script, as a user runs it
    return subprocess.run([fmpy, *args],
                          capture_output=True, timeout=timeout)  # fmt: skip


def test_fmpy_command_line_stops_at_the_stroke(native_fmu_path: Path, tmp_path: Path) -> None:
    """``fmpy simulate HHA_native.fmu --stop-time 1`` with zero thrust: the arm leaves the
    S3 stroke at 0.174 s; the FMU reports fmi2Terminated, so fmpy ends by itself (the
    subprocess timeout is a hang guard, not a speed check), prints under 10 kB, exits 0 and
    its result ends at the last successful time."""
    out = tmp_path / "result.csv"
    run = _fmpy("simulate", str(native_fmu_path), "--stop-time", "1", "--output-file", str(out))
    printed = run.stdout + run.stderr
    assert run.returncode == 0, printed[-2000:]
    assert len(printed) < 10_000 and printed.count(b"DISCARD") == 1
    assert b"left the stroke range" in printed
    with out.open() as f:
        times = [float(row[0]) for row in csv.reader(f) if row and not row[0].startswith("t")]
    assert times[-1] == pytest.approx(0.173, abs=1e-12) and times[-2] == times[-1]


def test_simulate_fmu_stops_on_a_thrust_that_leaves_a_stroke(native_fmu_path: Path) -> None:
    script = (
        "import sys; from fmpy import simulate_fmu\n"
        "r = simulate_fmu(sys.argv[1], start_values={'tau3': 300.0}, stop_time=1.0,\n"
        "                 output_interval=1e-3, output=['q3'])\n"
        "print(repr(float(r['time'][-1])), repr(float(r['q3'][-1])))\n"
    )  # fmt: skip
    run = subprocess.run([sys.executable, "-c", script, str(native_fmu_path)],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    assert len(run.stdout) + len(run.stderr) < 10_000
    t_end, q3 = map(float, run.stdout.split()[-2:])
    assert 0.0 < t_end < 1.0 and q3 <= 0.14


def test_terminated_status_after_a_final_discard_only(native_fmu_dir: Path) -> None:
    """A non-finite thrust is a plain discard (fmi2Terminated false, a retry may succeed);
    a stroke left is final (true), until fmi2Reset."""
    from conftest import HHAInstance

    terminated, last_successful = 3, 2  # fmi2StatusKind
    instance = HHAInstance(native_fmu_dir, "final", "native")
    try:
        instance.initialize()
        instance.set(tau1=float("nan"))
        assert instance.step(0.0, 1e-3) == 2
        assert not instance.slave.getBooleanStatus(terminated)
        instance.set(tau1=0.0, tau2=0.0, tau3=300.0)
        t, h = 0.0, 1e-3
        while instance.step(t, h) == 0:
            t += h
        assert instance.slave.getBooleanStatus(terminated)
        assert instance.slave.getRealStatus(last_successful) == t
        instance.slave.reset()
        assert not instance.slave.getBooleanStatus(terminated)
    finally:
        instance.free()


# ------------------------------------------------------------------ the native controller

CASES = [("smc", {}), ("smc-eso", {}),
         *(("fsmc-eso", {"fuzzy_reading": r, "fuzzy_shape": s})
           for r in (1, 2, 3, 4) for s in (1, 2))]  # fmt: skip


def test_native_controller_validates_and_has_the_python_interface(
    native_controller_fmu_path: Path, controller_fmu_path: Path
) -> None:
    import zipfile

    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(native_controller_fmu_path)) == []
    assert validate_fmu(str(controller_fmu_path)) == []
    native, python = (read_model_description(str(p))
                      for p in (native_controller_fmu_path, controller_fmu_path))  # fmt: skip
    assert _table(native) == _table(python)
    cs = native.coSimulation
    assert cs.modelIdentifier == "HHAController_native" and not cs.needsExecutionTool
    assert not cs.canHandleVariableCommunicationStepSize and cs.canSerializeFMUstate
    with zipfile.ZipFile(native_controller_fmu_path) as zf:
        names = set(zf.namelist())
    assert {"sources/hha_controller.c", "sources/hha_controller_fmu.c", "sources/fmi2_slave.c",
            "binaries/linux64/HHAController_native.so"} <= names  # fmt: skip
    assert not any(n.startswith("resources/") for n in names)


def _table(md) -> list[tuple]:
    return [(v.name, v.valueReference, v.type, v.causality, v.variability, v.initial, v.unit,
             v.start, v.min, v.max, v.description) for v in md.modelVariables]  # fmt: skip


@pytest.fixture(scope="module")
def native_ssp(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``hha build-ssp`` with its defaults: the two native FMUs."""
    import zipfile

    from hha_cli import main

    out = tmp_path_factory.mktemp("ssp") / "native.ssp"
    assert main(["build-ssp", "-o", str(out)]) == 0
    with zipfile.ZipFile(out) as zf:
        assert {"resources/HHAController_native.fmu", "resources/HHA_native.fmu"} <= set(
            zf.namelist())  # fmt: skip
    return out


@pytest.mark.parametrize(("name", "preset"), CASES, ids=[f"{n}-{p}" for n, p in CASES])
def test_native_ssp_equals_the_python_controller(native_ssp: Path, native_fmu_path: Path,
                                                 name: str, preset: dict) -> None:  # fmt: skip
    """The paper scenario (4 s at 1 ms) through the SSP master on the two native FMUs gives
    the rows of the co-simulation master running the Python controller that the pythonfmu
    controller FMU builds from the same parameters (the plant: HHA_native), bit for bit:
    the C law mirrors the Python operation for operation."""
    from fmu.controller_slave import KINDS, VARIABLES, build_controller
    from hha_experiments.cosim import CosimConfig, run_cosimulation
    from hha_experiments.ssp_master import SspRun, run_ssp

    values = {v.name: v.start for v in VARIABLES if v.kind == "fixed"}
    values.update(preset, kind=KINDS.index(name) + 1)
    controller, _ = build_controller(values)
    reference = run_cosimulation(native_fmu_path, controller, CosimConfig())
    params = {f"controller.{k}": v for k, v in preset.items()}
    result = run_ssp(native_ssp, SspRun(controller=name, parameters=params))
    assert result.completed and reference.completed and len(result.data) == 4001
    for column in reference.data.dtype.names:
        if name == "smc" and column.startswith("z3"):  # no observer: the FMUs output 0
            assert not result.data[column].any() and np.isnan(reference.data[column]).all()
            continue
        assert np.array_equal(result.data[column], reference.data[column]), column


@pytest.mark.parametrize("kind", [1, 2, 3])
def test_c_host_runs_the_native_closed_loop_with_an_empty_environment(
    native_controller_fmu_path: Path, native_fmu_path: Path, tmp_path: Path, kind: int
) -> None:
    """tests/fmu_hosts/fmi2_loop.c under ``env -i`` (no PATH, no Python) runs the two native
    FMUs 4 s and gives the Python master's q, tau, lambda bit for bit."""
    import shutil
    import zipfile

    from hha_experiments.cosim import CosimConfig, simulate

    gcc = shutil.which("gcc")
    assert gcc is not None, "the C-host test needs gcc on PATH"
    exe = tmp_path / "fmi2_loop"
    source = Path(__file__).resolve().parent / "fmu_hosts" / "fmi2_loop.c"
    subprocess.run([gcc, "-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", "-o", str(exe),
                    str(source), "-ldl", "-lm"], check=True, capture_output=True)  # fmt: skip
    dirs = []
    for fmu in (native_controller_fmu_path, native_fmu_path):
        dirs.append(tmp_path / fmu.stem)
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(dirs[-1])
    run = subprocess.run(["env", "-i", str(exe), str(dirs[0]), str(dirs[1]), "4.0", "0.001",
                          f"kind={kind}"], capture_output=True, text=True, timeout=120)  # fmt: skip
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr
    rows = np.array([[float(x) for x in line.split()[1:]] for line in run.stdout.splitlines()
                     if line.startswith("ROW ")])  # fmt: skip
    name = ("smc", "smc-eso", "fsmc-eso")[kind - 1]
    ref = simulate(name, native_fmu_path, CosimConfig()).data
    names = ["time", "q1", "q2", "q3", "tau1", "tau2", "tau3", "lambda1", "lambda2", "lambda3"]
    assert rows.shape == (4001, 10)
    assert np.array_equal(rows, np.column_stack([ref[n] for n in names]))


def test_native_controller_state_reset_and_refusals(native_controller_instance,
                                                    controller_instance) -> None:  # fmt: skip
    """Serialize mid-run and restore into a second instance: the same outputs as the run
    itself; the Python controller's messages for a bad parameter, a non-finite input and a
    step that is no whole multiple of sample_period; fmi2Reset makes it usable again."""
    h, q, dq = 1e-3, (0.23, 0.16, 0.11), (0.01, -0.02, 0.0)
    outputs = [f"{p}{j}" for p in ("tau", "S", "z3", "lambda", "e", "qref") for j in (1, 2, 3)]
    runs = []
    for make in (native_controller_instance, controller_instance):
        a, b = make("a"), make("b")
        a.initialize()
        b.initialize()
        a.set(**{f"q{j}": q[j - 1] for j in (1, 2, 3)}, **{f"dq{j}": dq[j - 1] for j in (1, 2, 3)})
        for n in range(20):
            assert a.step(n * h, h) == 0
        state = a.slave.serializeFMUstate(a.slave.getFMUstate())
        b.slave.setFMUstate(b.slave.deSerializeFMUstate(state))
        for n in range(20, 30):
            assert a.step(n * h, h) == 0 and b.step(n * h, h) == 0
        assert a.get(*outputs) == b.get(*outputs)
        a.log.clear()
        a.set(dq2=math.nan)
        assert a.step(30 * h, h) == 2
        a.set(dq2=0.0)
        assert a.step(30 * h, 1.5 * h) == 2
        a.slave.reset()
        a.initialize(surface_gain2=-1.0)
        assert a.step(0.0, h) == 2
        runs.append((a.get(*outputs), [m for s, m in a.log if s >= 2]))
    assert runs[0] == runs[1]
    assert any("is not a whole multiple of sample_period" in m for m in runs[0][1])


def test_hha_simulate_ssp_on_the_native_ssp_equals_simulate_fmu_native(
    native_ssp: Path, tmp_path: Path
) -> None:
    """``hha simulate --ssp`` (both native FMUs) against ``hha simulate --fmu native``
    (the Python controller in process): the written q agree to 1e-12 m (bit for bit)."""
    from hha_cli import main
    from hha_experiments.results import read_csv

    a, b = tmp_path / "ssp.csv", tmp_path / "fmu.csv"
    assert main(["simulate", "--ssp", str(native_ssp), "--out", str(a)]) == 0
    assert main(["simulate", "--fmu", "native", "--out", str(b)]) == 0
    ssp, fmu = read_csv(a), read_csv(b)
    assert len(ssp) == len(fmu) == 4001
    for column in ("q1", "q2", "q3", "tau1", "tau2", "tau3"):
        assert np.max(np.abs(ssp[column] - fmu[column])) <= 1e-12, column


@pytest.mark.parametrize("fixture", ["native_controller_fmu_path", "native_demo_plant_fmu_path"])
def test_fmpy_command_line_runs_the_native_twins(request, fixture: str, tmp_path: Path) -> None:
    """``fmpy simulate`` with its defaults (zero inputs, output interval 8 ms: 8 controller
    samples per step) runs each to its default stop time of 4 s, quietly."""
    out = tmp_path / "result.csv"
    run = _fmpy("simulate", str(request.getfixturevalue(fixture)), "--output-file", str(out))
    printed = run.stdout + run.stderr
    assert run.returncode == 0 and len(printed) < 10_000, printed[-2000:]
    with out.open() as f:
        times = [float(row[0]) for row in csv.reader(f) if row and not row[0].startswith("t")]
    assert times[-1] == pytest.approx(4.0, abs=1e-9)
