"""SIGTERM and SIGINT stop ``hha dashboard`` and ``hha sweep run`` (within 5 s on an idle
machine; the tests allow a minute for a loaded one), leaving no
descendant process (the analysis worker, multiprocessing's resource tracker, Dask's
workers and nanny) and nothing leaked; the sweep's table keeps whole rows and --resume
continues it.

Each command runs as a subprocess in its own session; its descendants are collected with
psutil while it runs (after they exist), then the signal goes to the command's process
only, as systemd, docker or CI send it.
"""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import psutil
import pytest

from hha_experiments.sweep import read_results

#: The command as a terminal starts it in the foreground: SIGINT raises KeyboardInterrupt
#: even where this test runs with SIGINT ignored (a background job of a shell, where the
#: interpreter would otherwise inherit SIG_IGN and Ctrl-C would not reach the command).
HHA = [sys.executable, "-c", "import signal, sys, hha_cli; "
       "signal.signal(signal.SIGINT, signal.default_int_handler); sys.exit(hha_cli.main())"]
#: What a stop takes on an otherwise idle machine (printed); the assertion allows DEADLINE,
#: since another job on the same cores can slow every process of the command many times
#: over: a command that does not stop at all still fails, a slow machine does not.
STOP_WITHIN = 5.0  # s
DEADLINE = 60.0  # s
#: Cases of the interrupted sweep.
CASES = 60


def _start(args: list[str], log: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [*HHA, *args], stdout=log.open("w"), stderr=subprocess.STDOUT,
        start_new_session=True, env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )  # fmt: skip


def _wait_for(check: Callable[[], bool], timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if check():
            return
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def _rows(table: Path) -> int:
    try:
        return len(read_results(table).rows)
    except (OSError, ValueError, KeyError):  # not there yet, or a row being written
        return 0


def _descendants(proc: subprocess.Popen) -> list[psutil.Process]:
    return psutil.Process(proc.pid).children(recursive=True)


def _stop_and_check(proc: subprocess.Popen, sig: signal.Signals, log: Path) -> float:
    """Send ``sig``, return the seconds until the command exited; assert nothing survives."""
    children = _descendants(proc)
    start = time.monotonic()
    proc.send_signal(sig)
    try:
        proc.wait(timeout=DEADLINE)
    except subprocess.TimeoutExpired:
        time.sleep(1.0)  # the command's own stack dump of a stop that hangs (after 20 s)
        raise AssertionError(
            f"no stop within {DEADLINE:g} s of {sig.name}; its output:\n"
            + log.read_text(errors="replace")
        ) from None
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    elapsed = time.monotonic() - start
    _, alive = psutil.wait_procs(children, timeout=max(1.0, DEADLINE - elapsed))
    survivors = [p for p in alive if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
    for p in survivors:
        p.kill()
    text = log.read_text(errors="replace")
    assert not survivors, f"{len(survivors)} descendant(s) left: {survivors}\n{text}"
    assert elapsed <= DEADLINE, f"stopped after {elapsed:.1f} s\n{text}"
    if elapsed > STOP_WITHIN:
        print(f"slow stop: {elapsed:.1f} s (over {STOP_WITHIN} s; load {os.getloadavg()[0]:.1f})")
    assert "leaked" not in text and "Traceback" not in text, text
    return elapsed


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_dashboard_stops_with_every_child(
    sig: signal.Signals, hha_fmu_path: Path, tmp_path: Path
) -> None:
    log = tmp_path / "dashboard.log"
    proc = _start(["dashboard", "--port", "0", "--fmu", str(hha_fmu_path)], log)
    try:
        _wait_for(lambda: "running at" in log.read_text(), 60, "the dashboard to start")
        # the analysis worker (spawned) and the resource tracker: the processes to clean up
        _wait_for(lambda: len(_descendants(proc)) >= 2, 60, "the analysis worker")
    except BaseException:
        os.killpg(proc.pid, signal.SIGKILL)
        raise
    elapsed = _stop_and_check(proc, sig, log)
    print(f"dashboard stopped by {sig.name} in {elapsed:.2f} s, no descendant left")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_sweep_stops_with_its_cluster_and_resumes(
    sig: signal.Signals, hha_fmu_path: Path, tmp_path: Path
) -> None:
    out = tmp_path / "sweep.csv"
    log = tmp_path / "sweep.log"
    # 60 cases: enough that the stop lands before the last one on a fast machine (with 12,
    # all of them were once done before a loaded machine delivered the signal)
    args = ["sweep", "run", "--controllers", "smc", "--grid", f"payload_mass=0:0.5:{CASES}",
            "--t-end", "0.3", "--workers", "1", "--fmu", str(hha_fmu_path),
            "--out", str(out)]  # fmt: skip
    proc = _start(args, log)
    try:
        _wait_for(lambda: _rows(out) >= 1, 90, "a first row")
    except BaseException:
        os.killpg(proc.pid, signal.SIGKILL)
        raise
    elapsed = _stop_and_check(proc, sig, log)
    with out.open(newline="") as f:
        rows = list(csv.reader(f))
    assert all(len(row) == len(rows[0]) for row in rows[1:]), "a partial row"
    done = len(read_results(out).rows)
    assert 1 <= done < CASES
    resumed = subprocess.run(
        [*HHA, *args, "--resume", "--dry-run"], capture_output=True, text=True, timeout=120
    )
    assert resumed.returncode == 0, resumed.stderr
    assert f"{CASES} cases, {done} already in" in resumed.stdout
    print(f"sweep stopped by {sig.name} in {elapsed:.2f} s with {done} whole rows")
