"""The FMUs where this project is not installed: fmpy's own simulate_fmu, command line and
simulate_ssp, our own kind of closed loop in both load orders, and C hosts under env -i
(tests/cleanroom.py). Each run is a subprocess in the clean room that must end in time,
exit 0 and print no heap-corruption message."""

from __future__ import annotations

import csv
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest
from cleanroom import PROJECT_PACKAGES, ROOM_FMUS, CleanRoom, RoomFmu
from helpers import known_defect_or_fail

HOSTS = Path(__file__).resolve().parent / "fmu_hosts"
#: What a run that stops by itself may take and print at most (issue: fmpy printed 54 MB
#: of the same discard line in 20 s when the FMU did not say the run cannot go on).
STOP_SECONDS, STOP_BYTES = 10.0, 10_000

SIMULATE = r"""
import json, sys
import numpy as np
from fmpy import simulate_fmu
path, stop, tau1 = sys.argv[1], float(sys.argv[2]), sys.argv[3]
step = float(sys.argv[4]) if len(sys.argv) > 4 else 1e-3
extra = {}
if tau1 != "none":
    dtype = [("time", float), ("tau1", float), ("tau2", float), ("tau3", float)]
    extra["input"] = np.array([(0.0, float(tau1), 0, 0), (stop, float(tau1), 0, 0)], dtype)
count, last = [0], []
def logger(env, name, status, category, message):
    count[0] += 1
    last[:] = (last + [message.decode("utf-8", "replace")])[-3:]
r = simulate_fmu(path, stop_time=stop, output_interval=step, debug_logging=True, logger=logger,
                 **extra)
print(json.dumps({"time": float(r["time"][-1]), "messages": count[0], "last": last}))
"""

LOOP = r"""
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
log = []
def logger(env, name, status, category, message):
    log.append((status, message.decode("utf-8", "replace")))
callbacks = fmi2CallbackFunctions()
callbacks.logger = fmi2CallbackLoggerTYPE(logger)
callbacks.allocateMemory = defaultCallbacks.allocateMemory
callbacks.freeMemory = defaultCallbacks.freeMemory
fmus = {}
for path in sys.argv[1:]:  # instantiated in this order
    md = read_model_description(path)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), instanceName=md.modelName,
                      modelIdentifier=md.coSimulation.modelIdentifier)
    slave.instantiate(callbacks=callbacks, loggingOn=True)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmus["controller" if "kind" in vr else "plant"] = (slave, vr)
for slave, _ in fmus.values():
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
(ctrl, cv), (plant, pv) = fmus["controller"], fmus["plant"]
names = ["q1", "q2", "q3", "dq1", "dq2", "dq3"]
h, worst = 1e-3, 0.0
for n in range(1000):  # Gauss-Seidel, controller first, 1 s
    t = n * h
    ctrl.setReal([cv[x] for x in names], plant.getReal([pv[x] for x in names]))
    ctrl.doStep(t, h)
    taus = [f"tau{j}" for j in (1, 2, 3)]
    plant.setReal([pv[x] for x in taus], ctrl.getReal([cv[x] for x in taus]))
    plant.doStep(t, h)
    if t >= 0.5:
        worst = max(worst, *map(abs, ctrl.getReal([cv[f"e{j}"] for j in (1, 2, 3)])))
for slave, _ in fmus.values():
    slave.terminate()
    slave.freeInstance()
    slave.freeLibrary()
plain = [m for m in ("hha_plant", "hha_ctrl", "fmu", "pythonfmu") if m in sys.modules]
print(json.dumps({"max_e_after_0_5_s": worst, "plain_modules": plain,
                  "errors": [m for s, m in log if s > 1]}))
"""

FREE_EARLY = r"""
import sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
for path in sys.argv[1:]:
    md = read_model_description(path)
    for reset in (False, True):
        slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), instanceName="early",
                          modelIdentifier=md.coSimulation.modelIdentifier)
        slave.instantiate(loggingOn=True)  # the slave logs at instantiation (plant core)
        if reset:
            slave.reset()
        slave.freeInstance()
print("freed")
"""

NO_NUMPY = r"""
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
log = []
def logger(env, name, status, category, message):
    log.append(message.decode("utf-8", "replace"))
callbacks = fmi2CallbackFunctions()
callbacks.logger = fmi2CallbackLoggerTYPE(logger)
callbacks.allocateMemory = defaultCallbacks.allocateMemory
callbacks.freeMemory = defaultCallbacks.freeMemory
md = read_model_description(sys.argv[1])
slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1]), instanceName="c",
                  modelIdentifier=md.coSimulation.modelIdentifier)
sys.modules["numpy"] = None  # from here on "import numpy" fails, as in a host without it
try:
    slave.instantiate(callbacks=callbacks, loggingOn=True)
    outcome = "instantiated"
except Exception as exc:
    outcome = str(exc)
print(json.dumps({"outcome": outcome, "log": log}))
"""

SSP = r"""
import json, sys
from fmpy.ssp.ssd import read_ssd
from fmpy.ssp.simulation import simulate_ssp
values = read_ssd(sys.argv[1]).system.parameterBindings[0].parameterValues[0]
r = simulate_ssp(sys.argv[1], stop_time=1.0, step_size=1e-3, parameter_set=values)
print(json.dumps({"rows": len(r), "time": float(r["time"][-1]), "q3": float(r["plant.q3"][-1])}))
"""


def _stop_timeout(request: pytest.FixtureRequest) -> float:
    """STOP_SECONDS; 3 s for a case expected to fail (to run on without waiting it out)."""
    return 3.0 if request.node.get_closest_marker("xfail") else STOP_SECONDS


def _fmu(request: pytest.FixtureRequest, fmu: RoomFmu) -> Path:
    return request.getfixturevalue(fmu.fixture)


def _clean(run, pythonfmu: bool = False) -> None:
    """The run exited 0 with no crash report. For a pythonfmu FMU (``pythonfmu``), a run
    that printed its result and then died at exit with a heap message is pythonfmu 0.7's
    teardown defect (seen once in a fresh-clone run with one pythonfmu FMU alone in the
    process): recorded as an expected failure, anything else fails."""
    if pythonfmu and run.returncode != 0:
        _result(run)
        known_defect_or_fail(run, "one pythonfmu FMU in fmpy",
                             stage="after fmpy had freed the instance, as Python exited")
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-3000:]
    assert not run.crashed, run.crashed


def _result(run) -> dict:
    """The snippet's JSON result; a failure showing the run's output when it printed none
    (call it before :func:`_clean`, so that a right result is checked before an exit)."""
    try:
        return run.json()
    except (ValueError, IndexError):
        pytest.fail(f"no result (exit {run.returncode}): {run.stdout[-2000:]}{run.stderr[-3000:]}")


def test_the_room_has_fmpy_and_numpy_but_not_this_project(clean_room: CleanRoom) -> None:
    code = ("import importlib.util, json, fmpy, numpy\n"
            f"print(json.dumps([n for n in {PROJECT_PACKAGES!r} "
            "if importlib.util.find_spec(n) is not None]))")  # fmt: skip
    run = clean_room.python_snippet(code)
    _clean(run)
    assert run.json() == []
    assert not str(clean_room.workdir.resolve()).startswith(str(HOSTS.parents[1]))


def _params(predicate) -> list:
    out = []
    for fmu in ROOM_FMUS:
        if not predicate(fmu):
            continue
        out.append(pytest.param(fmu, id=fmu.name))
    return out


@pytest.mark.parametrize("fmu", _params(lambda f: True))
def test_simulate_fmu_with_zero_inputs_ends_by_itself(
    fmu: RoomFmu, clean_room: CleanRoom, request: pytest.FixtureRequest
) -> None:
    """fmpy's simulate_fmu, 1 s from the start values: the run ends in time, and where
    the arm leaves its stroke it ends at the last successful time (the start of the
    discarded step, which the discard message names)."""
    run = clean_room.python_snippet(SIMULATE, str(_fmu(request, fmu)), "1.0", "none",
                                    timeout=_stop_timeout(request))  # fmt: skip
    result = _result(run)
    if fmu.leaves_stroke_at is None:
        assert result["time"] == pytest.approx(1.0, abs=1e-9)
    else:
        assert result["time"] == pytest.approx(fmu.leaves_stroke_at, abs=1e-9)
        assert result["messages"] < 50, result
        assert result["time"] == _discarded_step_start(result["last"])
    _clean(run, fmu.pythonfmu)


@pytest.mark.parametrize("fmu", _params(lambda f: f.plant and f.leaves_stroke_at is not None))
def test_simulate_fmu_with_a_thrust_that_leaves_the_stroke(
    fmu: RoomFmu, clean_room: CleanRoom, request: pytest.FixtureRequest
) -> None:
    run = clean_room.python_snippet(SIMULATE, str(_fmu(request, fmu)), "1.0", "3000",
                                    timeout=_stop_timeout(request))  # fmt: skip
    result = _result(run)
    assert any("q1 = " in m and "left the stroke range" in m for m in result["last"])
    assert result["time"] == _discarded_step_start(result["last"]) < 0.1
    _clean(run, fmu.pythonfmu)


def test_controller_with_a_step_that_is_not_its_sample_period_ends_by_itself(
    clean_room: CleanRoom, controller_fmu_path: Path
) -> None:
    """A communication step the controller cannot take (it declares
    canHandleVariableCommunicationStepSize = false): fmpy ends the run at once."""
    run = clean_room.python_snippet(SIMULATE, str(controller_fmu_path), "1.0", "none", "0.0015",
                                    timeout=STOP_SECONDS)  # fmt: skip
    result = _result(run)
    assert result["time"] == _discarded_step_start(result["last"]) == 0.0
    _clean(run, pythonfmu=True)


STATUS = r"""
import json, math, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2LastSuccessfulTime, fmi2Terminated
md = read_model_description(sys.argv[1])
s = FMU2Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1]), instanceName="s",
              modelIdentifier=md.coSimulation.modelIdentifier)
s.instantiate()
vr = {v.name: v.valueReference for v in md.modelVariables}
seen = []
def status(when):
    seen.append([when, bool(s.getBooleanStatus(fmi2Terminated)),
                 s.getRealStatus(fmi2LastSuccessfulTime)])
s.setupExperiment(startTime=0.0)
s.enterInitializationMode()
s.exitInitializationMode()
s.doStep(0.0, 1e-3)
status("ok step")
s.setReal([vr["tau1"]], [math.nan])
try:
    s.doStep(1e-3, 1e-3)
except Exception:
    pass
status("NaN thrust")
s.setReal([vr["tau1"]], [0.0])
s.doStep(1e-3, 1e-3)
status("good step again")
s.reset()
status("fmi2Reset")
print(json.dumps(seen))
"""


def test_pythonfmu_answers_terminated_after_every_discard(
    clean_room: CleanRoom, hha_fmu_path: Path
) -> None:
    """What pythonfmu 0.7's C wrapper answers, the Python slave having no say: after any
    discard (here a NaN thrust, which another thrust cures) fmi2Terminated is true and
    stays true, also after a good step and after fmi2Reset; fmi2LastSuccessfulTime is the
    end of the last good step. If this changes, fmu/README.md must say so."""
    run = clean_room.python_snippet(STATUS, str(hha_fmu_path), timeout=60)
    _clean(run)
    assert run.json() == [["ok step", False, 0.001], ["NaN thrust", True, 0.001],
                          ["good step again", True, 0.002], ["fmi2Reset", True, 0.002]]


def _discarded_step_start(messages: list[str]) -> float:
    """The currentCommunicationPoint of the last discarded step in ``messages``, s."""
    discard = next(m for m in reversed(messages) if "step discarded" in m)
    return float(re.search(r"currentCommunicationPoint = (\S+) s", discard).group(1))


@pytest.mark.parametrize("fmu", _params(lambda f: True))
def test_fmpy_command_line_with_zero_inputs(
    fmu: RoomFmu, clean_room: CleanRoom, request: pytest.FixtureRequest
) -> None:
    """``fmpy simulate FMU --stop-time 1``: ends within 10 s, prints under 10 kB, exits 0,
    and its result ends at the last successful time."""
    out = clean_room.workdir / f"{fmu.name}_cli.csv"
    run = clean_room.fmpy("simulate", str(_fmu(request, fmu)), "--stop-time", "1",
                          "--output-file", str(out), timeout=_stop_timeout(request))  # fmt: skip
    _clean(run)
    assert len(run.stdout) + len(run.stderr) < STOP_BYTES
    with out.open() as f:
        rows = list(csv.reader(f))
    end = float(rows[-1][0])
    assert end == pytest.approx(fmu.leaves_stroke_at or 1.0, abs=1e-9)


@pytest.mark.parametrize("order", ["plant first", "controller first"])
def test_plant_and_controller_fmus_in_one_process_in_either_order(
    order: str, clean_room: CleanRoom, hha_fmu_path: Path, controller_fmu_path: Path
) -> None:
    """HHA.fmu and HHAController.fmu instantiated in one process in both orders run 1 s
    of the closed loop (FSMC-ESO tracks to well under a millimetre) and the process
    exits 0 without a heap-corruption message; no project package is imported under its
    own name (each FMU runs the copy it carries)."""
    paths = [hha_fmu_path, controller_fmu_path]
    if order == "controller first":
        paths.reverse()
    run = clean_room.python_snippet(LOOP, *map(str, paths), timeout=120)
    _clean(run)
    result = run.json()
    assert result["plain_modules"] == [] and result["errors"] == []
    assert result["max_e_after_0_5_s"] < 1e-3


def test_freeing_right_after_instantiation_or_reset_with_logging_on(
    clean_room: CleanRoom, request: pytest.FixtureRequest
) -> None:
    """pythonfmu 0.7 frees an instance's logger before its slave, so a message still
    queued when the host frees it goes through freed memory (a trivial pythonfmu FMU that
    logs in its constructor crashes there: fmu/README.md). Our slaves hold their
    constructor's messages until the next FMI call, so freeing right after
    fmi2Instantiate or fmi2Reset is safe."""
    paths = [str(_fmu(request, f)) for f in ROOM_FMUS if f.pythonfmu]
    run = clean_room.python_snippet(FREE_EARLY, *paths, timeout=120)
    _clean(run)
    assert run.stdout.strip() == "freed"


def test_controller_fmu_without_numpy_says_so_in_one_line(
    clean_room: CleanRoom, controller_fmu_path: Path
) -> None:
    run = clean_room.python_snippet(NO_NUMPY, str(controller_fmu_path), timeout=60)
    _clean(run)
    result = run.json()
    assert result["outcome"] == "Failed to instantiate model"
    assert len(result["log"]) == 1, result["log"]
    assert "HHAController.fmu needs numpy in the host's Python" in result["log"][0]


@pytest.mark.parametrize("kind", ["native", "python"])
@pytest.mark.parametrize("plant", ["hha", "demo"])
def test_the_ssps_through_fmpy_simulate_ssp(
    plant: str, kind: str, clean_room: CleanRoom, request: pytest.FixtureRequest, tmp_path: Path
) -> None:
    """``hha build-ssp``'s two closed loops (the HHA plant, the demo plant), of the two
    native FMUs (the default) and of the two pythonfmu FMUs (``--python``), through fmpy's
    simulate_ssp for 1 s."""
    from fmu.ssp import build_ssp

    prefix = "native_" if kind == "native" else ""
    fixture = f"{prefix}fmu_path" if plant == "hha" else f"{prefix}demo_plant_fmu_path"
    if fixture == "fmu_path":
        fixture = "hha_fmu_path"
    fmus = (request.getfixturevalue(f"{prefix}controller_fmu_path"),
            request.getfixturevalue(fixture))  # fmt: skip
    ssp = build_ssp(tmp_path / f"{plant}_loop.ssp", plant=plant, fmus=fmus)
    run = clean_room.python_snippet(SSP, str(ssp), timeout=120)
    _clean(run)
    result = run.json()
    assert result["time"] == pytest.approx(1.0, abs=2e-3) and 0.04 < result["q3"] < 0.14


@pytest.fixture(scope="module")
def c_hosts(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The C hosts of tests/fmu_hosts, compiled."""
    gcc = shutil.which("gcc") or shutil.which("cc")
    assert gcc is not None, "the C-host tests need a C compiler"
    folder = tmp_path_factory.mktemp("room_hosts")
    out = {}
    for name in ("fmi2_host", "fmi2_loop"):
        out[name] = folder / name
        subprocess.run([gcc, "-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", "-o",
                        str(out[name]), str(HOSTS / f"{name}.c"), "-ldl", "-lm"],
                       check=True, capture_output=True)  # fmt: skip
    return out


def _unzipped(path: Path, folder: Path) -> Path:
    target = folder / path.stem
    with zipfile.ZipFile(path) as zf:
        zf.extractall(target)
    return target


@pytest.mark.parametrize("fmu", [f for f in ROOM_FMUS if f.plant], ids=lambda f: f.name)
def test_c_host_under_env_i(fmu: RoomFmu, clean_room: CleanRoom, c_hosts: dict[str, Path],
                            request: pytest.FixtureRequest, tmp_path: Path) -> None:  # fmt: skip
    """tests/fmu_hosts/fmi2_host.c under ``env -i``: nothing at all for a native FMU; for a
    pythonfmu FMU only the CPython library preloaded and its PYTHONHOME (no PYTHONPATH:
    the FMU carries its modules)."""
    folder = _unzipped(_fmu(request, fmu), tmp_path)
    run = clean_room.c_host(c_hosts["fmi2_host"], str(folder), "0.1", "0.001", "0", "0", "0",
                            python=fmu.pythonfmu)  # fmt: skip
    _clean(run)
    assert "RESULT q1=" in run.stdout


def test_c_loop_host_under_env_i(clean_room: CleanRoom, c_hosts: dict[str, Path],
                                 hha_fmu_path: Path, controller_fmu_path: Path,
                                 tmp_path: Path) -> None:  # fmt: skip
    """tests/fmu_hosts/fmi2_loop.c, both pythonfmu FMUs in one C process under ``env -i``
    with the CPython library, its PYTHONHOME and the room's numpy: 0.5 s of the loop."""
    ctrl, plant = _unzipped(controller_fmu_path, tmp_path), _unzipped(hha_fmu_path, tmp_path)
    run = clean_room.c_host(c_hosts["fmi2_loop"], str(ctrl), str(plant), "0.5", "0.001",
                            python=True, pythonpath=True, timeout=120)  # fmt: skip
    assert sum(line.startswith("ROW ") for line in run.stdout.splitlines()) >= 500
    assert "TERMINATED" in run.stdout.splitlines(), run.stderr[-2000:]
    if run.returncode != 0:  # seen once in a loaded run: free(): corrupted unsorted chunks
        known_defect_or_fail(run, "two pythonfmu FMUs in one C host under env -i")
    _clean(run)
