"""The native FMUs against hostile callers (fmu/README.md, "Deviations from FMI 2.0" and
"Hostile callers"): random FMI call sequences from Hypothesis's state machine
(``tests/fmi_state_machine.py``, run in a subprocess so that a crash or a hang fails the
test instead of killing pytest), the same sequences and the C hosts' closed loop against
the build with AddressSanitizer and UndefinedBehaviorSanitizer, and the closed loop under
valgrind's memcheck."""

from __future__ import annotations

import ctypes
import json
import os
import shutil
import subprocess
import sys
import zipfile
from collections import Counter
from pathlib import Path

import pytest

from fmu.compiler import SANITIZE_FLAGS

HERE = Path(__file__).resolve().parent
HOSTS = HERE / "fmu_hosts"
MACHINE = HERE / "fmi_state_machine.py"
#: Sequences per FMU in the default run (three FMUs: 2,040 in all); rules per sequence (at most).
SEQUENCES, STEPS = 680, 20
#: Sequences per FMU against the sanitized build.
SANITIZED_SEQUENCES = 200
#: Every FMI 2.0 Co-Simulation function a sequence may call.
FMI_FUNCTIONS = {
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2Instantiate", "fmi2FreeInstance",
    "fmi2SetDebugLogging", "fmi2SetupExperiment",
    "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset",
    "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal",
    "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate",
    "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate", "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives", "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus",
    "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus", "fmi2GetStringStatus",
}  # fmt: skip
#: The sanitizers' settings: stop at the first report of either.
SANITIZER_ENV = {"UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1",
                 "ASAN_OPTIONS": "detect_leaks=1:halt_on_error=1"}  # fmt: skip


def _extract(fmu: Path, into: Path) -> Path:
    folder = into / fmu.stem
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    return folder


@pytest.fixture(scope="module")
def native_dirs(native_fmu_path: Path, native_controller_fmu_path: Path,
                native_demo_plant_fmu_path: Path, tmp_path_factory) -> dict[str, Path]:  # fmt: skip
    """The three native FMUs, extracted: plant, controller, demo plant."""
    into = tmp_path_factory.mktemp("hostile")
    paths = (native_fmu_path, native_controller_fmu_path, native_demo_plant_fmu_path)
    return {p.stem: _extract(p, into) for p in paths}


@pytest.fixture(scope="module")
def sanitized_dirs(tmp_path_factory) -> dict[str, Path]:
    """The three native FMUs built with ``sanitize=True``, extracted."""
    from fmu.native import build_native_fmu
    from fmu.native_twins import CONTROLLER, DEMO_PLANT, build_twin_fmu

    into = tmp_path_factory.mktemp("sanitized")
    built = [build_native_fmu(into / "HHA_native.fmu", sanitize=True),
             build_twin_fmu(CONTROLLER, into / "HHAController_native.fmu", sanitize=True),
             build_twin_fmu(DEMO_PLANT, into / "MassDamper3_native.fmu", sanitize=True)]
    return {p.stem: _extract(p, into / "x") for p in built}


def _run_machine(dirs: dict[str, Path], sequences: int, env: dict[str, str] | None = None,
                 timeout: float = 600) -> list[dict]:  # fmt: skip
    """The state machine over every FMU in a subprocess: its summaries (fails on a crash, a
    hang, a failed expectation or a sanitizer report)."""
    args = [sys.executable, str(MACHINE), *map(str, dirs.values()), "--sequences",
            str(sequences), "--steps", str(STEPS), "--hang-after", str(timeout - 60)]
    run = subprocess.run(args, capture_output=True, text=True, timeout=timeout,
                         env={**os.environ, **(env or {})})  # fmt: skip
    assert run.returncode == 0, f"exit {run.returncode}\n{run.stdout[-3000:]}\n{run.stderr[-6000:]}"
    assert "runtime error" not in run.stderr and "Sanitizer" not in run.stderr, run.stderr[-6000:]
    summaries = [json.loads(line.removeprefix("SUMMARY ")) for line in run.stdout.splitlines()
                 if line.startswith("SUMMARY ")]  # fmt: skip
    assert [s["fmu"] for s in summaries] == list(dirs)
    for s in summaries:
        print(f"{s['fmu']}: {s['sequences']} sequences, {sum(s['calls'].values())} calls, "
              f"{len(s['calls'])} functions, {s['seconds']} s")
    return summaries


def _covered(summaries: list[dict], dirs: dict[str, Path], sequences: int,
             env: dict[str, str] | None = None) -> None:  # fmt: skip
    """Every FMI function called on every FMU. The sequences are random (not seeded): an
    FMU that a run left a function uncalled on gets one more run of as many sequences
    (which must pass as well), and the two runs' calls together must cover them all."""
    for s in summaries:
        missing = FMI_FUNCTIONS - set(s["calls"])
        if missing:
            again = _run_machine({s["fmu"]: dirs[s["fmu"]]}, sequences, env)[0]
            missing -= set(again["calls"])
        assert not missing, f"{s['fmu']}: never called {sorted(missing)} in two runs"


def test_random_fmi_call_sequences(native_dirs: dict[str, Path]) -> None:
    """At least 2,000 random sequences over the three native FMUs, every FMI 2.0
    Co-Simulation function called in each, no failure (the state machine asserts the
    status, the mode and every value after each call)."""
    summaries = _run_machine(native_dirs, SEQUENCES)
    assert sum(s["sequences"] for s in summaries) >= 2000
    _covered(summaries, native_dirs, SEQUENCES)
    total = Counter()
    for s in summaries:
        total.update(s["calls"])
    assert total["fmi2DoStep"] >= 2000 and total["fmi2DeSerializeFMUstate"] >= 1000, total


def _libasan() -> str:
    gcc = shutil.which("gcc")
    assert gcc is not None, "the sanitizer tests need gcc on PATH"
    path = subprocess.run([gcc, "-print-file-name=libasan.so"], capture_output=True, text=True,
                          check=True).stdout.strip()  # fmt: skip
    assert Path(path).is_file(), f"gcc has no libasan.so ({path}): install libasan"
    return path


def test_random_sequences_under_the_sanitizers(sanitized_dirs: dict[str, Path]) -> None:
    """The state machine against the ASan + UBSan build: no report. Python is loaded with
    libasan preloaded and without leak detection (CPython's own allocations at exit would
    be reported; the closed loop below checks leaks)."""
    env = {**SANITIZER_ENV, "LD_PRELOAD": _libasan(),
           "ASAN_OPTIONS": "detect_leaks=0:halt_on_error=1"}  # fmt: skip
    summaries = _run_machine(sanitized_dirs, SANITIZED_SEQUENCES, env)
    _covered(summaries, sanitized_dirs, SANITIZED_SEQUENCES, env)


def _host(source: str, out: Path, sanitize: bool = False) -> Path:
    gcc = shutil.which("gcc")
    assert gcc is not None, "the C-host tests need gcc on PATH"
    exe = out / (Path(source).stem + ("_sanitized" if sanitize else ""))
    subprocess.run([gcc, "-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror",
                    *(SANITIZE_FLAGS if sanitize else ()), "-o", str(exe), str(HOSTS / source),
                    "-ldl", "-lm"], check=True, capture_output=True)  # fmt: skip
    return exe


def _loop(exe: Path, dirs: dict[str, Path], kind: int, prefix: tuple[str, ...] = (),
          env: dict[str, str] | None = None) -> subprocess.CompletedProcess:  # fmt: skip
    """The paper scenario (4 s at 1 ms) through the C closed-loop master; under a tool
    (``prefix``) or with ``env``, each FMU's state is also got, serialized, deserialized,
    set back and freed halfway (``--roundtrip``: the rows stay the same)."""
    roundtrip = ("--roundtrip",) if prefix or env else ()
    args = [*prefix, str(exe), str(dirs["HHAController_native"]), str(dirs["HHA_native"]),
            "4.0", "0.001", *roundtrip, f"kind={kind}"]
    return subprocess.run(args, capture_output=True, text=True, timeout=600,
                          env={**os.environ, **(env or {})})  # fmt: skip


def _rows(run: subprocess.CompletedProcess) -> list[str]:
    return [line for line in run.stdout.splitlines() if line.startswith("ROW ")]


@pytest.mark.parametrize("kind", [1, 2, 3])
def test_closed_loop_under_the_sanitizers(sanitized_dirs: dict[str, Path],
                                          native_dirs: dict[str, Path], tmp_path: Path,
                                          kind: int) -> None:  # fmt: skip
    """tests/fmu_hosts/fmi2_loop.c and both native FMUs, all built with ASan + UBSan (leak
    detection on): the paper scenario of each controller, with an FMU state round trip
    halfway, without a report, and the same rows as the build without sanitizers (and
    without the round trip), bit for bit."""
    run = _loop(_host("fmi2_loop.c", tmp_path, sanitize=True), sanitized_dirs, kind,
                env=SANITIZER_ENV)  # fmt: skip
    assert run.returncode == 0 and "FREED" in run.stdout, run.stdout[-2000:] + run.stderr[-6000:]
    assert "Sanitizer" not in run.stderr and "runtime error" not in run.stderr, run.stderr
    plain = _loop(_host("fmi2_loop.c", tmp_path), native_dirs, kind)
    assert plain.returncode == 0 and len(_rows(run)) == 4001
    assert _rows(run) == _rows(plain)


def test_bad_inputs_under_the_sanitizers(sanitized_dirs: dict[str, Path], tmp_path: Path) -> None:
    """tests/fmu_hosts/fmi2_host.c's bad inputs (NaN and infinite thrust, zero and negative
    step, a stroke left) on the sanitized plant: discarded, no report."""
    exe = _host("fmi2_host.c", tmp_path, sanitize=True)
    run = subprocess.run([str(exe), str(sanitized_dirs["HHA_native"]), "0.1", "0.001", "0", "0",
                          "0", "--bad-inputs"], capture_output=True, text=True, timeout=300,
                         env={**os.environ, **SANITIZER_ENV})  # fmt: skip
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-6000:]
    assert "Sanitizer" not in run.stderr and "runtime error" not in run.stderr, run.stderr
    assert sum(line.startswith("CASE") for line in run.stdout.splitlines()) == 5


def test_closed_loop_under_valgrind(native_dirs: dict[str, Path], tmp_path: Path) -> None:
    """valgrind's memcheck over the C closed-loop master running both native FMUs through
    the paper scenario (FSMC-ESO), with an FMU state round trip halfway: 0 errors, no block
    definitely or indirectly lost, the rows of the run without valgrind."""
    valgrind = shutil.which("valgrind")
    assert valgrind is not None, "install valgrind (scripts/setup.sh --test does)"
    prefix = (valgrind, "--tool=memcheck", "--error-exitcode=99", "--leak-check=full",
              "--errors-for-leak-kinds=definite,indirect", "--track-origins=yes", "-q")
    exe = _host("fmi2_loop.c", tmp_path)
    run = _loop(exe, native_dirs, 3, prefix)
    assert run.returncode == 0, run.stderr[-6000:]
    assert "ERROR SUMMARY" not in run.stderr or "ERROR SUMMARY: 0 errors" in run.stderr
    assert len(_rows(run)) == 4001 and "FREED" in run.stdout
    assert _rows(run) == _rows(_loop(exe, native_dirs, 3))


def _boundaries(vrs: list[int], n: int) -> list[int]:
    """The first and last value reference of a type, one below and one above each, one
    past the table and the largest."""
    edges = {vrs[0] - 1, vrs[0], vrs[0] + 1, vrs[-1] - 1, vrs[-1], vrs[-1] + 1} if vrs else set()
    return sorted(e for e in edges | {n, 2**32 - 1} if e >= 0)


def _access(fmi, c: int, type_: str, vr: int, value: float) -> tuple[int, float, int]:
    """fmi2Get<type_> and fmi2Set<type_> of one value reference: (get status, value got,
    set status)."""
    from fmi_state_machine import CTYPES, fmi_values

    array, out = (ctypes.c_uint * 1)(vr), (CTYPES[type_] * 1)()
    got = fmi(f"fmi2Get{type_}", c, array, 1, out)
    return got, out[0], fmi(f"fmi2Set{type_}", c, array, 1, fmi_values(type_, [value]))


@pytest.mark.parametrize("name", ["HHA_native", "HHAController_native", "MassDamper3_native"])
def test_value_reference_boundaries(native_dirs: dict[str, Path], name: str) -> None:
    """Per type, at the first and last value reference of that type, one below and above
    each, one past the table and 2**32 - 1: a valid one reads and (when settable) sets the
    value; any other gives fmi2Warning, the message naming it, NaN / 0 / "" and an
    unchanged state."""
    from fmi_state_machine import TYPES, Fmi, read_spec

    fmi = Fmi(read_spec(native_dirs[name]))
    spec, checked = fmi.spec, 0
    c = fmi.instantiate("edges", spec.guid)
    try:
        for type_ in TYPES:
            vrs = spec.of_type(type_)
            for vr in _boundaries(vrs, len(spec.variables)):
                fmi.log.clear()
                before = fmi.state_bytes(c)
                value = {"Real": 0.125, "Integer": 2, "Boolean": 1, "String": 0}[type_]
                got, out, put = _access(fmi, c, type_, vr, value)
                checked += 1
                if vr not in vrs:
                    article = "an" if type_ == "Integer" else "a"
                    text = f"valueReference {vr} is not {article} {type_} variable"
                    assert (got, put) == (1, 1), (type_, vr, got, put)
                    assert sum(text in m for _, _, m in fmi.log) == 2, (text, fmi.log)
                    assert out != out if type_ == "Real" else out in (0, b""), (vr, out)
                    assert fmi.state_bytes(c) == before
                    continue
                assert got == 0, (type_, vr, got)
                settable = type_ != "String" and spec.variables[vr].kind != "output"
                assert put == (0 if settable else 1), (spec.variables[vr].name, put)
                if settable:
                    assert _access(fmi, c, type_, vr, value)[1] == value
                else:
                    assert fmi.state_bytes(c) == before
    finally:
        fmi("fmi2FreeInstance", c)
    assert checked >= 12
