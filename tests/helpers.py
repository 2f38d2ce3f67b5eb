"""Helpers several test modules share: the command line's leaf parsers, the project's
scripts loaded as modules, waiting on a condition, a running dashboard simulation, a
Dask worker's plugin, the skip of the compiled cores' tests under the Python core and a
child interpreter under the C locale."""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from hha_vocabulary import CTRL_CORE_VARIABLE

ROOT = Path(__file__).resolve().parent.parent


def leaf_parsers(
    parser: argparse.ArgumentParser, words: tuple[str, ...] = ()
) -> Iterator[tuple[tuple[str, ...], argparse.ArgumentParser]]:
    """Every subcommand's parser below ``parser`` with the words that reach it, e.g.
    ``(("sweep", "run"), parser)``."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs and words:
        yield words, parser
    for action in subs:
        for name, sub in action.choices.items():
            yield from leaf_parsers(sub, (*words, name))


def load_script(name: str) -> ModuleType:
    """``scripts/<name>.py`` imported as a module (the scripts are not a package)."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def wait_until(condition: Callable[[], bool], timeout: float = 30.0) -> None:
    """Poll ``condition`` until it holds; an AssertionError after ``timeout`` s (generous:
    the machines the tests run on are loaded)."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError("condition not met in time")
        time.sleep(0.01)


@contextmanager
def running_simulation(fmu_path: Path, rows: int) -> Iterator[tuple[Any, Any]]:
    """A dashboard ``(SettingsStore, SimulationThread)`` running the smc-eso as fast as it
    can (1 ms steps, 10 s of history) through the FMU at ``fmu_path``, once it has at least
    ``rows`` rows; stopped (and checked to be) at the end."""
    from dashboard.settings import DashboardSettings, RunState, SettingsStore
    from dashboard.sim_thread import SimulationConfig, SimulationThread

    store = SettingsStore(DashboardSettings(controller="smc-eso", speed=math.inf))
    thread = SimulationThread(
        store, SimulationConfig(step=1e-3, history=10.0, apply_interval=0.05, fmu_path=fmu_path)
    )
    thread.start()
    try:
        wait_until(lambda: store.status().state is RunState.RUNNING and thread.history.count > rows)
        yield store, thread
    finally:
        thread.stop()
    assert not thread.is_alive()


class WorkerDirectory:
    """What ``FmuPlugin.setup`` needs of a Dask worker: its local directory."""

    def __init__(self, directory: Path) -> None:
        self.local_directory = str(directory)


@contextmanager
def installed_plugin(fmu_bytes: bytes, directory: Path) -> Iterator[Any]:
    """A sweep ``FmuPlugin`` of ``fmu_bytes`` set up on a worker whose local directory is
    ``directory``, torn down at the end (also when the body fails)."""
    from hha_experiments.sweep.run import FmuPlugin

    plugin = FmuPlugin(fmu_bytes)
    plugin.setup(WorkerDirectory(directory))
    try:
        yield plugin
    finally:
        plugin.teardown(WorkerDirectory(directory))


def skip_under_python_core(reason: str) -> pytest.MarkDecorator:
    """A ``pytestmark`` that skips a module of tests of the compiled cores when the run asks
    for the Python reference alone (``HHA_CTRL_CORE=python``, e.g. the mutation tests):
    ``tests/conftest.py`` builds no compiled core then, so there is none to hold."""
    asked = os.environ.get(CTRL_CORE_VARIABLE, "").strip().lower()
    return pytest.mark.skipif(asked == "python", reason=f"HHA_CTRL_CORE=python: {reason}")


HEAP_MESSAGES = ("corrupted double-linked list", "free(): corrupted", "double free",
                 "corrupted size vs. prev_size", "malloc(): ")  # fmt: skip


def known_defect_or_fail(run, what: str, stage: str | None = None) -> None:
    """Record a crash after the run's last step as pythonfmu's known teardown defect (an
    expected failure with its signal and message), anything else as a failure. ``stage``:
    when it died (default: read from a ``FREED`` line of a C host's output)."""
    lines = run.stdout.splitlines()
    died = run.returncode in (-signal.SIGABRT, -signal.SIGSEGV, 134, 139)
    message = next((m for m in HEAP_MESSAGES if m in run.stderr), None)
    if not (died and (message is not None or run.returncode in (-signal.SIGSEGV, 139))):
        pytest.fail(f"exit {run.returncode}: {run.stderr[-2000:]}")
    if stage is None:
        stage = "after freeing the instances" if "FREED" in lines else "while freeing them"
    pytest.xfail(f"{what}: the run is right, then the process died {stage} (exit "
                 f"{run.returncode}, {message or 'segmentation fault'}): pythonfmu 0.7's "
                 "teardown defect, PythonFMU #228; the native FMUs have none")


#: The C locale without UTF-8 mode or locale coercion: the locale's encoding is ASCII.
C_LOCALE = {"LC_ALL": "C", "LANG": "C", "PYTHONUTF8": "0", "PYTHONCOERCECLOCALE": "0"}


def run_in_c_locale(code: str, *args: str) -> list[str]:
    """The lines ``python -c code args...`` prints in a child interpreter under
    :data:`C_LOCALE` (for the checks that a file is UTF-8 whatever the locale); the child
    must succeed."""
    out = subprocess.run([sys.executable, "-c", code, *args], env=os.environ | C_LOCALE,
                         text=True, capture_output=True, timeout=120, check=False)  # fmt: skip
    assert out.returncode == 0, out.stderr
    return out.stdout.splitlines()
