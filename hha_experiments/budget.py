"""Memory and disk a recorded run needs, estimated before it starts.

A recorded co-simulation keeps one row of :data:`hha_experiments.results.RESULT_DTYPE`
(28 float64, 224 bytes) per communication step, ``t_end / step + 1`` rows. The limits:

* **memory**: a run needs at most :data:`MEMORY_PER_ROW` bytes (896) per row at its peak:
  the recorded array, the column copy that :func:`~hha_experiments.results.write_csv`
  stacks, and the metrics' per-row Python floats of the observer estimate over 1-4 s
  (``tracemalloc`` peak of a recorded SMC-ESO run with its metrics and CSV: 830 bytes per
  row for 4 s, where the estimate's window is most of the run; 455 for 16 s, where the
  array and its copy dominate). Runs held at the same time
  (the three controllers of ``hha figures``, the workers of a sweep) add up. The total
  must stay within :data:`MEMORY_SHARE` of the memory available now (``MemAvailable`` of
  ``/proc/meminfo``, else ``os.sysconf``'s available physical pages).
* **disk**: a CSV row is at most :data:`CSV_BYTES_PER_ROW` bytes (28 numbers of up to 24
  characters, ``%.17g``, and their separators; measured: 516 bytes per row of the run
  above); the file must fit in
  :data:`DISK_SHARE` of the free space of its folder.

:func:`check_run` raises :class:`hha_plant.validators.ParameterError` (``field`` =
``"t_end"``) with a one-line reason naming the option; the command line calls it
before any run.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from hha_experiments.results import RESULT_DTYPE
from hha_plant.validators import ParameterError

MEMORY_PER_ROW = 4 * RESULT_DTYPE.itemsize
"""Peak memory of one recorded row, bytes (the array, the CSV's column copy, the metrics)."""
MEMORY_SHARE = 0.5
"""Share of the available memory that the runs held at once may take."""
CSV_BYTES_PER_ROW = len(RESULT_DTYPE.names or ()) * 25
"""Largest size of one CSV row, bytes."""
DISK_SHARE = 0.9
"""Share of the free disk space that one CSV may take."""


def available_memory() -> int:
    """Memory available to a new process now, bytes (``MemAvailable``, else
    ``os.sysconf``; a very large number where neither is known)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 2**62


def rows_of(t_end: float, step: float) -> int:
    """Rows of a recorded run from 0 to ``t_end`` at ``step`` (s)."""
    return round(t_end / step) + 1


def _gb(n: float) -> str:
    return f"{n / 1e9:.3g} GB"


def check_run(
    t_end: float, step: float, *, runs: int = 1, out: Path | None = None,
    option: str = "--t-end", out_option: str = "--out",
) -> None:  # fmt: skip
    """Refuse (ParameterError) ``runs`` recorded runs to ``t_end`` at ``step`` held at
    once that would not fit in memory, or a CSV at ``out`` that would not fit on disk."""
    rows = rows_of(t_end, step)
    need, have = rows * MEMORY_PER_ROW * runs, available_memory()
    if need > MEMORY_SHARE * have:
        held = f" x {runs} runs held at once" if runs > 1 else ""
        raise ParameterError(
            "t_end",
            f"{option}: a run of {t_end:g} s at a step of {step:g} s records {rows:,} "
            f"rows{held}, about {_gb(need)} of memory, more than {MEMORY_SHARE:.0%} of the "
            f"{_gb(have)} available: shorten the run or lengthen the step",
        )
    if out is None:
        return
    folder = Path(out).absolute().parent
    while not folder.exists():
        folder = folder.parent
    size, free = rows * CSV_BYTES_PER_ROW, shutil.disk_usage(folder).free
    if size > DISK_SHARE * free:
        raise ParameterError(
            "out",
            f"{out_option} {out}: {rows:,} rows take up to {_gb(size)}, more than "
            f"{DISK_SHARE:.0%} of the {_gb(free)} free in {folder}: shorten the run "
            f"({option})",
        )
