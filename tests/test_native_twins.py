"""The native FMUs on the one FMI 2.0 layer fmu/c/fmi2_slave.c: the generated headers, the
native demo plant against its pythonfmu twin, the FMU state's refusal of malformed bytes,
and FMUs that stop by themselves when the run cannot go on (fmpy's command line and
``simulate_fmu``, each in a subprocess with a timeout)."""

from __future__ import annotations

import csv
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
