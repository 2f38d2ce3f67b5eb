"""Where the trials of a tuning run: the Dask cluster of the sweeps, or this process.

A :class:`CaseRunner` is opened once per ``hha tune`` (one LocalCluster or one connection
to ``--scheduler`` for every batch, the FMU installed on the workers once, by
:func:`hha_experiments.sweep.run.dask_client`) and runs one batch of sweep cases at a
time, each through :func:`hha_experiments.sweep.run.run_case` (on a worker:
``run_case_on_worker``), calling back as each case finishes.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from hha_experiments.fmu_session import FmuSession
from hha_experiments.sweep.run import (
    ClusterConfig,
    dask_client,
    fmu_digest,
    run_case,
    run_case_on_worker,
)
from hha_experiments.sweep.spec import SweepCase
from hha_experiments.sweep.table import CaseResult

Done = Callable[[int, CaseResult], None]
"""Called with (index of the case in its batch, its result) as each case finishes."""


class CaseRunner:
    """Runs batches of sweep cases on Dask (``workers`` > 0 or a scheduler) or here."""

    def __init__(self, fmu_path: Path, cluster: ClusterConfig) -> None:
        """fmu_path: the plant FMU; cluster: as for a sweep (workers 0: this process)."""
        self.fmu_path = Path(fmu_path)
        if not self.fmu_path.is_file():
            raise ValueError(f"no FMU file at {self.fmu_path}")
        self.content = self.fmu_path.read_bytes()
        self.digest = fmu_digest(self.content)
        self.cluster = cluster
        self.workers = 0
        self.startup_seconds = 0.0
        self._stack = contextlib.ExitStack()
        self._client: Any = None
        self._instance: FmuSession | None = None

    @property
    def local(self) -> bool:
        """True when the cases run in this process."""
        return self.cluster.workers == 0 and self.cluster.scheduler is None

    def __enter__(self) -> CaseRunner:
        start = time.perf_counter()
        try:
            if self.local:
                self._instance = self._stack.enter_context(
                    contextlib.closing(FmuSession(self.fmu_path))
                )
            else:
                self._client, _, self.workers = self._stack.enter_context(
                    dask_client(self.cluster, self.content)
                )
        except BaseException:
            self._stack.close()
            raise
        self.startup_seconds = time.perf_counter() - start
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()

    def run(self, cases: Sequence[SweepCase], keys: Sequence[str], done: Done) -> None:
        """Run ``cases`` (task keys ``keys``, unique), calling ``done`` as each finishes."""
        if self.local:
            for n, case in enumerate(cases):
                done(n, self._run_here(case))
            return
        from distributed import as_completed

        futures = self._client.map(
            run_case_on_worker, list(cases), digest=self.digest, pure=False, key=list(keys)
        )
        index = {fut.key: n for n, fut in enumerate(futures)}
        try:
            for fut, value in as_completed(futures, with_results=True, raise_errors=False):
                n = index[fut.key]
                done(n, value if isinstance(value, CaseResult) else _lost(cases[n], value))
                fut.release()
        finally:
            self._client.cancel(futures)

    def _run_here(self, case: SweepCase) -> CaseResult:
        assert self._instance is not None
        if not self._instance.usable:
            self._instance.close()
            self._instance = self._stack.enter_context(
                contextlib.closing(FmuSession(self.fmu_path))
            )
        return run_case(case, self.fmu_path, self._instance)


def _lost(case: SweepCase, failure: object) -> CaseResult:
    exc = failure[1] if isinstance(failure, tuple) and len(failure) == 3 else failure
    return CaseResult(case, "error", f"{type(exc).__name__}: {exc}", math.nan, None, math.nan)
