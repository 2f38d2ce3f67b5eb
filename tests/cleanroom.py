"""A clean room for the FMU tests that stand for other tools: where this project is not installed.

:func:`make_room` creates (once, then reuses) a separate virtual environment that holds
fmpy and the few packages its simulation code imports (numpy, lxml, attrs, lark,
msgpack; pinned to the versions of the project's environment and installed with
``--no-deps``, so nothing of this project comes along). :class:`CleanRoom` runs a
Python snippet, the ``fmpy`` command line or a C host there in a subprocess with the
working directory outside the repository, no ``PYTHONPATH`` and ``python -I``, so the
project's packages cannot be imported: an FMU must carry all it needs.

:data:`ROOM_FMUS` lists the FMUs the clean-room tests run, by the session fixture that
builds each; add a row for a new FMU (a native controller, a native demo plant) and the
parametrized tests cover it.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path

#: What the room gets: fmpy, numpy and fmpy's run-time imports for simulate_fmu,
#: simulate_ssp and the command line (not its GUI, build or notebook extras).
ROOM_PACKAGES = ("fmpy", "numpy", "lxml", "attrs", "lark", "msgpack")
#: The project's own top-level packages, none of which may import in the room.
PROJECT_PACKAGES = ("hha_plant", "hha_ctrl", "fmu", "dashboard", "hha_cli", "pythonfmu")
#: What a message about heap corruption from glibc or a crash looks like.
CRASH_MARKERS = ("corrupted", "free():", "double free", "Segmentation fault", "Aborted")


@dataclass(frozen=True)
class RoomFmu:
    """One FMU the clean-room tests run."""

    name: str
    """Model identifier (test id)."""
    fixture: str
    """Name of the session fixture that builds it and returns its path."""
    pythonfmu: bool
    """True for a pythonfmu FMU (needs the host's CPython; the C host preloads it)."""
    plant: bool
    """True for an FMU with the plant's interface (tau in, q dq D out)."""
    leaves_stroke_at: float | None = None
    """With zero inputs: the time, s, of the last step before a slip tube leaves its
    stroke (the run stops there); None if the run reaches its stop time."""


#: The FMUs of the clean-room tests.
ROOM_FMUS = (
    RoomFmu("HHA", "hha_fmu_path", pythonfmu=True, plant=True, leaves_stroke_at=0.173),
    RoomFmu("HHAController", "controller_fmu_path", pythonfmu=True, plant=False),
    RoomFmu("MassDamper3", "demo_plant_fmu_path", pythonfmu=True, plant=True),
    RoomFmu("HHA_native", "native_fmu_path", pythonfmu=False, plant=True, leaves_stroke_at=0.173),
    RoomFmu("HHAController_native", "native_controller_fmu_path", pythonfmu=False, plant=False),
    RoomFmu("MassDamper3_native", "native_demo_plant_fmu_path", pythonfmu=False, plant=True),
)


@dataclass(frozen=True)
class Run:
    """One finished subprocess in the room."""

    returncode: int
    """Exit status (negative: killed by that signal)."""
    stdout: str
    """Its standard output."""
    stderr: str
    """Its standard error."""
    seconds: float
    """Wall time, s."""

    @property
    def crashed(self) -> list[str]:
        """The lines of output that report heap corruption or a crash."""
        return [line for line in (self.stdout + self.stderr).splitlines()
                if any(m in line for m in CRASH_MARKERS)]  # fmt: skip

    def json(self) -> object:
        """The last stdout line, parsed as JSON (what a snippet prints as its result)."""
        return json.loads(self.stdout.strip().splitlines()[-1])


@dataclass(frozen=True)
class CleanRoom:
    """A virtual environment with fmpy and numpy but not this project, and a working
    directory outside the repository."""

    venv: Path
    """The environment's directory."""
    workdir: Path
    """Working directory of every run (outside the repository)."""
    setup_seconds: float
    """Wall time it took to create the environment, s (0 when reused)."""

    @property
    def python(self) -> Path:
        """The room's interpreter."""
        return self.venv / "bin" / "python"

    @property
    def site_packages(self) -> Path:
        """The room's site-packages (a PYTHONPATH for C hosts of pythonfmu FMUs)."""
        return next((self.venv / "lib").glob("python3*/site-packages"))

    def env(self) -> dict[str, str]:
        """The environment of a run: a PATH, a HOME, nothing else."""
        return {"PATH": f"{self.venv / 'bin'}:/usr/bin:/bin", "HOME": str(self.workdir),
                "LANG": "C.UTF-8"}  # fmt: skip

    def run(self, args: list[str], timeout: float = 60.0,
            env: dict[str, str] | None = None) -> Run:  # fmt: skip
        """Run ``args`` in the room (``env`` replaces :meth:`env`); a run past
        ``timeout`` s is killed and reported with return code -9."""
        start = time.monotonic()
        try:
            done = subprocess.run(args, cwd=self.workdir, env=self.env() if env is None else env,
                                  capture_output=True, text=True, timeout=timeout)  # fmt: skip
            out, err, code = done.stdout, done.stderr, done.returncode
        except subprocess.TimeoutExpired as exc:
            out, err, code = _text(exc.stdout), _text(exc.stderr) + "\nTIMEOUT", -9
        return Run(code, out, err, time.monotonic() - start)

    def python_snippet(self, code: str, *args: str, timeout: float = 60.0) -> Run:
        """Run the Python ``code`` with ``args`` as ``sys.argv[1:]``, isolated (``-I``:
        no PYTHONPATH, no user site, the script's directory not on sys.path)."""
        return self.run([str(self.python), "-I", "-c", code, *args], timeout=timeout)

    def fmpy(self, *args: str, timeout: float = 60.0) -> Run:
        """fmpy's command line, its own ``fmpy`` script (``fmpy simulate ...``)."""
        return self.run([str(self.venv / "bin" / "fmpy"), *args], timeout=timeout)

    def c_host(self, exe: Path, *args: str, python: bool = False, timeout: float = 60.0,
               pythonpath: bool = False) -> Run:  # fmt: skip
        """Run the C host ``exe`` under ``env -i``: no environment at all, or with
        ``python`` only what a pythonfmu FMU needs from its host (the CPython library
        preloaded, its PYTHONHOME) and with ``pythonpath`` the room's site-packages
        (numpy for the controller FMU)."""
        import sysconfig

        settings = []
        if python:
            lib = Path(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME"))
            settings += [f"LD_PRELOAD={lib}", f"PYTHONHOME={sys.base_prefix}"]
        if pythonpath:
            settings.append(f"PYTHONPATH={self.site_packages}")
        return self.run(["/usr/bin/env", "-i", *settings, str(exe), *args], timeout=timeout,
                        env={})  # fmt: skip


def _text(data: bytes | str | None) -> str:
    if data is None:
        return ""
    return data if isinstance(data, str) else data.decode("utf-8", "replace")


def room_requirements() -> list[str]:
    """The pinned requirements of the room: the project environment's versions."""
    return [f"{name}=={version(name)}" for name in ROOM_PACKAGES]


def make_room(cache: Path, workdir: Path) -> CleanRoom:
    """The clean room in ``cache`` (created when missing or made for other versions;
    a lock makes concurrent sessions wait for one creation), runs in ``workdir``."""
    cache.mkdir(parents=True, exist_ok=True)
    key = json.dumps({"python": sys.version, "requirements": room_requirements()})
    venv, marker = cache / "venv", cache / "venv.json"
    with open(cache / "lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if marker.is_file() and marker.read_text() == key and (venv / "bin" / "python").exists():
            return CleanRoom(venv, workdir, 0.0)
        start = time.monotonic()
        _create(venv)
        marker.write_text(key)
        return CleanRoom(venv, workdir, time.monotonic() - start)


def _create(venv: Path) -> None:
    """A fresh venv without pip, filled by this interpreter's pip (``--python``)."""
    import shutil

    with contextlib.suppress(FileNotFoundError):
        shutil.rmtree(venv)
    base = getattr(sys, "_base_executable", sys.executable)
    subprocess.run([base, "-m", "venv", "--without-pip", str(venv)], check=True,
                   capture_output=True, timeout=120)  # fmt: skip
    done = subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"), "install",
         "--quiet", "--no-deps", "--disable-pip-version-check", *room_requirements()],
        capture_output=True, text=True, timeout=600, env={**os.environ, "PYTHONNOUSERSITE": "1"},
    )  # fmt: skip
    if done.returncode != 0:
        raise RuntimeError(f"cannot create the clean room {venv}: {done.stderr[-2000:]}")
