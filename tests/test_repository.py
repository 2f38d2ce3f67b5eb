"""What the repository holds: no run outputs at its root."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _git(*args: str) -> str:
    try:
        done = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=60)
    except FileNotFoundError:
        pytest.skip("git is not installed")
    if done.returncode != 0:
        pytest.skip(f"not a git checkout: {done.stderr.strip()}")
    return done.stdout


def test_no_run_output_is_tracked_at_the_root() -> None:
    tracked = [line for line in _git("ls-files").splitlines() if "/" not in line]
    assert not [f for f in tracked if f.endswith((".csv", ".fmu", ".ssp"))], tracked


def test_sweep_outputs_at_the_root_are_ignored() -> None:
    """``hha sweep run`` writes ``sweep.csv`` in the folder it runs in by default."""
    assert _git("check-ignore", "sweep.csv", "mc.csv").split() == ["sweep.csv", "mc.csv"]
