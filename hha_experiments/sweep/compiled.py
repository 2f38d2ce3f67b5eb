"""Sweep cases on the compiled engine (``hha sweep run --engine compiled``).

Each case is one call of the compiled closed loop (:func:`hha_experiments.engine.run_compiled`,
the native FMU's co-simulation bit for bit) with the metrics accumulated in C and no rows
kept. On Dask the cases travel in batches, one task per batch (:func:`batch_size`), so the
scheduler's cost per task (about 9 ms) is spread over many cases; results are recorded
case by case as each batch returns. No FMU is shipped: the workers need hha-cosim with its
compiled cores built (``hha build-core``); a worker without them answers every case with
an error row that says so, as a worker that cannot instantiate the FMU does.

Outcomes are those of the FMU engine: ``completed`` with the metrics, ``diverged`` with
the plant's words for the refused step (the co-simulation quotes the same words from the
FMU's log), ``error`` for what the controller or the scenario refuses (the law's own
checks: its messages are the Python's, a spectral radius may differ in its 4th decimal).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

from hha_experiments.sweep.run import ClusterConfig, dask_client
from hha_experiments.sweep.spec import SweepCase, controller_config, cosim_config
from hha_experiments.sweep.table import CaseResult

#: Most cases in one Dask task (a task of 64 cases takes about a second).
MAX_BATCH = 64
#: Tasks per worker that :func:`batch_size` aims at, so the last ones finish together.
TASKS_PER_WORKER = 8


def compiled_digest() -> str:
    """SHA-256 of the compiled engine's C sources (what its rows were computed with);
    ValueError when the engine is not built here."""
    from hha_experiments.engine import ENGINE_C_FILES, INCLUDE_DIRS, engine_problem
    from hha_plant.compiled import build_inputs, sources_digest

    problem = engine_problem()
    if problem is not None:
        raise ValueError(f"--engine compiled: {problem}")
    return sources_digest(build_inputs(ENGINE_C_FILES, INCLUDE_DIRS))


def run_case_compiled(case: SweepCase) -> CaseResult:
    """One case on the compiled engine; never raises (exceptions become ``error``)."""
    from hha_experiments.engine import run_compiled

    start = time.perf_counter()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            run = run_compiled(
                controller_config(case.controller, case.values, case.reading),
                cosim_config(case), step=case.step, rows=False, with_metrics=True,
                fuzzy_scale=case.values.get("fuzzy_scale", 1.0),
            )  # fmt: skip
        notes = "; ".join(f"{w.category.__name__}: {w.message}" for w in caught)
        message = run.result.message + (f" [{notes}]" if notes else "")
        status = "completed" if run.result.completed else "diverged"
        return CaseResult(
            case, status, message, run.t_reached, run.metrics, time.perf_counter() - start,
            engine="compiled",
        )  # fmt: skip
    except Exception as exc:
        return _error(case, exc, time.perf_counter() - start)


def _error(case: SweepCase, exc: object, elapsed: float) -> CaseResult:
    return CaseResult(
        case, "error", f"{type(exc).__name__}: {exc}", math.nan, None, elapsed,
        engine="compiled",
    )  # fmt: skip


def run_batch(cases: Sequence[SweepCase]) -> list[CaseResult]:
    """The cases of one Dask task, in order."""
    return [run_case_compiled(c) for c in cases]


def batch_size(cases: int, workers: int, batch: int | None = None) -> int:
    """Cases per task: ``batch`` if given, else about :data:`TASKS_PER_WORKER` tasks per
    worker, between 1 and :data:`MAX_BATCH` cases each."""
    if batch is not None:
        return batch
    return max(1, min(MAX_BATCH, math.ceil(cases / (max(workers, 1) * TASKS_PER_WORKER))))


class EnginePlugin(WorkerPlugin):
    """Loads the compiled engine and the modules of a case once per worker, when it joins
    (part of the sweep's start-up, not of its first batch)."""

    name = "hha-compiled-engine"

    def setup(self, worker: Any) -> None:
        """Import and load; a failure is left to the cases, which report it."""
        from hha_experiments.engine import engine_problem

        engine_problem()


Record = Callable[[CaseResult, int], None]


def run_compiled_cases(
    todo: Sequence[SweepCase], cluster: ClusterConfig, batch: int | None, record: Record
) -> tuple[int, float]:
    """Run ``todo`` on the compiled engine, in this process (``workers = 0``) or in batches
    on Dask, calling ``record(result, cases done)`` per case; (workers, start time)."""
    if cluster.workers == 0 and cluster.scheduler is None:
        start = time.perf_counter()
        for n, case in enumerate(todo, start=1):
            record(run_case_compiled(case), n)
        return 0, start
    from distributed import as_completed

    with dask_client(cluster, None, EnginePlugin()) as (client, _digest, workers):
        start = time.perf_counter()
        size = batch_size(len(todo), workers, batch)
        batches = [list(todo[i : i + size]) for i in range(0, len(todo), size)]
        futures = client.map(
            run_batch, batches, pure=False,
            key=[f"hha-batch-{b[0].case_id}-{len(b)}" for b in batches],
        )  # fmt: skip
        batch_of = {f.key: b for f, b in zip(futures, batches, strict=True)}
        done = 0
        try:  # each batch as it finishes (Dask's failure: an error row per case)
            for fut, value in as_completed(futures, with_results=True, raise_errors=False):
                done = _record_batch(batch_of[fut.key], value, done, record)
                fut.release()
        finally:
            client.cancel(futures)
    return workers, start


def _record_batch(cases: list[SweepCase], value: object, done: int, record: Record) -> int:
    """Record the results of one batch (``value``: its list, or Dask's failure); the
    count of cases done after it."""
    results = value if isinstance(value, list) else [_lost(c, value) for c in cases]
    for result in results:
        done += 1
        record(result, done)
    return done


def _lost(case: SweepCase, failure: object) -> CaseResult:
    """The error row of a case whose batch did not come back (lost worker, ...):
    ``failure`` is Dask's (type, exception, traceback) or the exception."""
    exc = failure[1] if isinstance(failure, tuple) and len(failure) == 3 else failure
    return _error(case, exc, math.nan)
