"""Shared pytest fixtures."""

from __future__ import annotations

import os
import sys
import zipfile
from pathlib import Path

import pytest

from hha_experiments.fmu_session import INITIALIZED

#: The plant FMUs the shared FMU tests run on: the pythonfmu FMU on its compiled core
#: (the default), the same FMU forced onto its pure-Python core, and the native FMU.
FMU_KINDS = ("pythonfmu-c", "pythonfmu-python", "native")


@pytest.fixture(autouse=True)
def restore_sys_path() -> object:
    """Undo what an in-process pythonfmu FMU leaves on ``sys.path`` (its ``resources``
    folder) after each test: a Dask worker spawned later inherits ``sys.path`` and would
    import the project's packages from such an FMU's copy of them (which carries no
    compiled controller cores) instead of from the project."""
    saved = list(sys.path)
    yield
    sys.path[:] = saved


@pytest.fixture(autouse=True)
def fresh_stroke_checks() -> None:
    """Each test checks its arms' stroke boxes itself: the verdicts that
    ``hha_plant.params.stroke_problem`` keeps per geometry are dropped before the test (a
    verdict made at collection, before a mutation test switches its mutant on, would
    otherwise hide the mutant)."""
    from hha_plant.params import stroke_problem

    stroke_problem.cache_clear()


class HHAInstance:
    """One instance of an FMU (an :class:`~hha_experiments.fmu_session.FmuSession` on an
    extracted directory), with by-name helpers for the tests.

    ``log`` holds ``(status, message)`` of every FMI log call (instantiated with
    ``loggingOn=True``; pythonfmu forwards messages only then).
    """

    def __init__(self, unzip_dir: Path, instance_name: str, kind: str = "pythonfmu-c") -> None:
        from hha_experiments.fmu_session import FmuSession

        self.kind = kind
        saved = os.environ.get("HHA_FMU_CORE")
        os.environ["HHA_FMU_CORE"] = "python" if kind == "pythonfmu-python" else ""
        try:
            self.session = FmuSession(unzip_dir, instance_name=instance_name)
        finally:
            if saved is None:
                del os.environ["HHA_FMU_CORE"]
            else:
                os.environ["HHA_FMU_CORE"] = saved
        self.slave, self.vr, self.log = self.session.slave, self.session.vr, self.session.records
        types = {n: v.type for n, v in self.session.variables.items()}
        self.integers = {n for n, t in types.items() if t == "Integer"}
        self.booleans = {n for n, t in types.items() if t == "Boolean"}
        self.core = None  # plant FMUs: which plant step runs, "c" or "python"
        if "plant_core" in self.vr:
            self.core = self.slave.getString([self.vr["plant_core"]])[0].decode()
            self.log[:] = [e for e in self.log if not e[1].startswith("plant core: ")]

    def set(self, **values: float) -> None:
        """Set variables by name (Real, Integer or Boolean by the variable's type)."""
        for name, value in values.items():
            if name in self.booleans:
                self.slave.setBoolean([self.vr[name]], [bool(value)])
            elif name in self.integers:
                self.slave.setInteger([self.vr[name]], [int(value)])
            else:
                self.slave.setReal([self.vr[name]], [float(value)])

    def get(self, *names: str) -> list[float]:
        """Real values by name."""
        return list(self.slave.getReal([self.vr[n] for n in names]))

    def initialize(self, start_time: float = 0.0, **start_values: float) -> None:
        """setupExperiment, set start values, enter and exit initialization mode."""
        self.slave.setupExperiment(startTime=start_time)
        self.set(**start_values)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()
        self.session.state = INITIALIZED  # so that free() terminates it first

    def step(self, t: float, h: float) -> int:
        """fmi2DoStep; returns the FMI status (0 = OK, 2 = discard, ...)."""
        from fmpy.fmi1 import FMICallException

        try:
            self.slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        except FMICallException as exc:
            return exc.status
        return 0

    def free(self) -> None:
        """fmi2FreeInstance (and unload the library); idempotent."""
        self.session.close()


def _instances(unzip_dir: Path, kind: str = "pythonfmu-c"):
    made: list[HHAInstance] = []

    def make(instance_name: str = "hha") -> HHAInstance:
        instance = HHAInstance(unzip_dir, instance_name, kind)
        made.append(instance)
        return instance

    yield make
    for instance in made:
        instance.free()


#: The FMUs built once per test session into temporary directories: fixture name ->
#: (folder, file name, module, build function, the module's twin spec passed first or None).
SESSION_FMUS: dict[str, tuple[str, str, str, str, str | None]] = {
    "hha_fmu_path": ("fmu", "HHA.fmu", "fmu.build", "build_fmu", None),
    "native_fmu_path": ("native_fmu", "HHA_native.fmu", "fmu.native", "build_native_fmu", None),
    "controller_fmu_path": (
        "fmu", "HHAController.fmu", "fmu.build", "build_controller_fmu", None),
    "demo_plant_fmu_path": ("fmu", "MassDamper3.fmu", "fmu.build", "build_demo_plant_fmu", None),
    "native_controller_fmu_path": (
        "fmu", "HHAController_native.fmu", "fmu.native_twins", "build_twin_fmu", "CONTROLLER"),
    "native_demo_plant_fmu_path": (
        "fmu", "MassDamper3_native.fmu", "fmu.native_twins", "build_twin_fmu", "DEMO_PLANT"),
}  # fmt: skip
#: Extracted once per session (read-only use): fixture name -> the FMU's fixture.
SESSION_DIRS: dict[str, str] = {"hha_fmu_dir": "hha_fmu_path", "native_fmu_dir": "native_fmu_path"}
#: Factories ``make(instance_name) -> HHAInstance`` per session (all freed at the end):
#: fixture name -> the FMU's fixture.
SESSION_INSTANCES: dict[str, str] = {
    "controller_instance": "controller_fmu_path",
    "demo_plant_instance": "demo_plant_fmu_path",
    "native_controller_instance": "native_controller_fmu_path",
    "native_demo_plant_instance": "native_demo_plant_fmu_path",
}


#: A directory of native FMUs built beforehand (``scripts/mutation.sh`` sets it: each mutant
#: runs the tests in a fresh session, and the C does not change between mutants).
PREBUILT_FMUS = "HHA_PREBUILT_FMUS"


def _prebuilt(file_name: str) -> Path | None:
    """``$HHA_PREBUILT_FMUS/<file_name>`` if that variable is set (the file must exist)."""
    directory = os.environ.get(PREBUILT_FMUS)
    if not directory:
        return None
    path = Path(directory) / file_name
    if not path.is_file():
        raise FileNotFoundError(f"{PREBUILT_FMUS}={directory} holds no {file_name}")
    return path


def _session_fmu(name: str) -> object:
    folder, file_name, module, function, spec = SESSION_FMUS[name]

    def build(tmp_path_factory: pytest.TempPathFactory) -> Path:
        from importlib import import_module

        prebuilt = _prebuilt(file_name) if name.startswith("native_") else None
        if prebuilt is not None:  # the native FMUs only: C, the same under every mutant
            return prebuilt
        imported = import_module(module)
        target = tmp_path_factory.mktemp(folder) / file_name
        args = (getattr(imported, spec), target) if spec else (target,)
        return getattr(imported, function)(*args)

    build.__doc__ = f"{file_name}, built once per test session."
    return pytest.fixture(scope="session", name=name)(build)


def _session_dir(name: str) -> object:
    def extract(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Path:
        return _extracted(request.getfixturevalue(SESSION_DIRS[name]), tmp_path_factory)

    extract.__doc__ = f"The session's {SESSION_DIRS[name]} extracted (read-only use)."
    return pytest.fixture(scope="session", name=name)(extract)


def _session_instances(name: str) -> object:
    def factory(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
        path = request.getfixturevalue(SESSION_INSTANCES[name])
        yield from _instances(_extracted(path, tmp_path_factory))

    factory.__doc__ = f"Factory ``make(instance_name) -> HHAInstance`` of {name}'s FMU."
    return pytest.fixture(scope="session", name=name)(factory)


for _name in SESSION_FMUS:
    globals()[_name] = _session_fmu(_name)
for _name in SESSION_DIRS:
    globals()[_name] = _session_dir(_name)
for _name in SESSION_INSTANCES:
    globals()[_name] = _session_instances(_name)


def _extracted(path: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The FMU at ``path`` extracted into a new temporary directory."""
    directory = tmp_path_factory.mktemp(f"{path.stem}_extracted")
    with zipfile.ZipFile(path) as zf:
        zf.extractall(directory)
    return directory


def _fmu_dir(request: pytest.FixtureRequest) -> Path:
    name = "native_fmu_dir" if request.param == "native" else "hha_fmu_dir"
    return request.getfixturevalue(name)


@pytest.fixture(params=FMU_KINDS)
def hha_instance(request: pytest.FixtureRequest):
    """Factory ``make(instance_name="hha") -> HHAInstance`` on each FMU of ``FMU_KINDS``
    (the test runs once per kind); all are freed at teardown."""
    yield from _instances(_fmu_dir(request), request.param)


@pytest.fixture(scope="module", params=FMU_KINDS)
def any_module_instance(request: pytest.FixtureRequest):
    """Like ``hha_instance``, but the instances live for the whole test module."""
    yield from _instances(_fmu_dir(request), request.param)


@pytest.fixture(scope="module")
def hha_module_instance(hha_fmu_dir: Path):
    """Like ``hha_instance``, but the instances live for the whole test module."""
    yield from _instances(hha_fmu_dir)


@pytest.fixture(scope="session", autouse=True)
def compiled_cores() -> list[Path]:
    """The controllers' compiled cores and the compiled closed loop (``hha build-core``),
    built when missing or stale, so the tests do not depend on setup having run; not built
    under ``HHA_CTRL_CORE=python`` (the Python reference is asked for). Clears the loaders'
    caches after a build."""
    from fmu.compiler import build_package_cores
    from hha_ctrl import native
    from hha_experiments.engine import engine_sources
    from hha_plant import compiled

    if os.environ.get(native.CORE_ENVIRONMENT_VARIABLE, "").strip().lower() == "python":
        return []
    built = build_package_cores(extra=[engine_sources()])
    if any(rebuilt for _, rebuilt in built):
        compiled.load_library.cache_clear()
    return [library for library, _ in built]


_ROOM_TIMES: list[float] = []


@pytest.fixture(scope="session")
def clean_room(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    """A virtual environment with fmpy and numpy but not this project (tests/cleanroom.py),
    made once and kept in pytest's cache directory between sessions."""
    from cleanroom import make_room

    cache = getattr(request.config, "cache", None)  # None under -p no:cacheprovider
    folder = cache.mkdir("cleanroom") if cache is not None else tmp_path_factory.mktemp("room")
    room = make_room(Path(folder), tmp_path_factory.mktemp("room_work"))
    _ROOM_TIMES.append(room.setup_seconds)
    return room


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    """Say how long the clean room took to make (0 s: reused from the cache)."""
    for seconds in _ROOM_TIMES:
        terminalreporter.write_line(f"clean room: set up in {seconds:.1f} s")
