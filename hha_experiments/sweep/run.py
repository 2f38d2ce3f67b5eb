"""Running a sweep: each case one co-simulation, on Dask or in this process.

Execution: :class:`distributed.LocalCluster` with one worker process per core and
``threads_per_worker=1`` (a pythonfmu FMU runs Python code: threads would only share
one GIL), started for the run and closed after it; or an existing cluster by scheduler
address. The FMU is read once on the client and sent to every worker once, inside a
:class:`FmuPlugin` (a ``WorkerPlugin``; the scheduler also hands it to workers that
join later). The plugin writes the bytes to the worker's local directory under their
SHA-256 and each task only carries that hash. Building on the workers instead would
need pythonfmu there and could produce a different FMU; scattering the bytes as data
would not reach workers that join later without a transfer per worker on first use.
Workers need ``hha-cosim`` installed (the code, not the FMU, is theirs). The caller
gives the FMU file (``SweepRunConfig.fmu_path``); nothing here builds one.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import importlib
import math
import os
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

from hha_experiments.fmu_session import FmuSession
from hha_experiments.sweep.spec import (
    PARAMETERS,
    SweepCase,
    SweepSpec,
    controller_config,
    cosim_config,
    expand_cases,
)
from hha_experiments.sweep.table import (
    CaseResult,
    ResultTable,
    format_cell,
    pending_cases,
    read_results,
    result_row,
    table_columns,
    write_results,
)


def run_case(case: SweepCase, fmu_path: Path, instance: FmuSession | None = None) -> CaseResult:
    """Co-simulate one case with the FMU at ``fmu_path`` and compute its metrics.

    instance: an :class:`~hha_experiments.fmu_session.FmuSession` of that FMU to use
    (initialized for this case, reset after it), or None to extract and instantiate the
    FMU for this case alone. Never raises for a bad case: exceptions become
    ``status = "error"``.
    """
    start = time.perf_counter()
    try:
        from hha_ctrl.controllers import SlidingModeController
        from hha_experiments.cosim import CoSimulation
        from hha_experiments.metrics import joint_metrics

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            config = cosim_config(case)
            controller = SlidingModeController(
                controller_config(case.controller, case.values, case.reading), step=case.step
            )
            with CoSimulation(Path(fmu_path), controller, config, session=instance) as sim:
                result = sim.run()
        notes = "; ".join(f"{w.category.__name__}: {w.message}" for w in caught)
        message = result.message + (f" [{notes}]" if notes else "")
        t_reached = float(result.data["time"][-1]) if len(result.data) else math.nan
        if result.completed:
            metrics = joint_metrics(result.data, case.controller)
            return CaseResult(
                case, "completed", message, t_reached, metrics, time.perf_counter() - start
            )
        return CaseResult(case, "diverged", message, t_reached, None, time.perf_counter() - start)
    except Exception as exc:
        return CaseResult(
            case, "error", f"{type(exc).__name__}: {exc}", math.nan, None,
            time.perf_counter() - start,
        )  # fmt: skip


# --------------------------------------------------------------------------- FMU on workers

#: FMU files written by :class:`FmuPlugin` in this (worker) process: SHA-256 -> path.
WORKER_FMUS: dict[str, Path] = {}
#: The one instance of each FMU that this (worker) process reuses: SHA-256 -> instance.
WORKER_INSTANCES: dict[str, FmuSession] = {}


def fmu_digest(content: bytes) -> str:
    """SHA-256 of an FMU's bytes, hex."""
    return hashlib.sha256(content).hexdigest()


class FmuPlugin(WorkerPlugin):
    """Worker plugin that writes the FMU's bytes once into each worker's local directory.

    Registered with ``Client.register_plugin``; it is sent to every worker once (and by
    the scheduler to workers that join later). Tasks name the FMU by its SHA-256 only.
    """

    def __init__(self, content: bytes) -> None:
        """content: the FMU file's bytes."""
        self.content = content
        self.digest = fmu_digest(content)
        self.name = f"hha-fmu-{self.digest[:16]}"

    def setup(self, worker: Any) -> None:
        """Write ``<local_directory>/hha-fmu/<sha256>.fmu`` (atomically) if missing, then
        prepare the worker for its cases (:func:`prepare_worker`)."""
        directory = Path(worker.local_directory) / "hha-fmu"
        directory.mkdir(exist_ok=True)  # (the worker's local directory exists)
        path = directory / f"{self.digest}.fmu"
        if not path.is_file() or fmu_digest(path.read_bytes()) != self.digest:
            tmp = directory / f".{self.digest}.{os.getpid()}.tmp"
            tmp.write_bytes(self.content)
            os.replace(tmp, path)
        WORKER_FMUS[self.digest] = path
        prepare_worker(self.digest, path)

    def teardown(self, worker: Any) -> None:
        """Free this FMU's instance and forget the path (the worker's local directory is
        removed with the worker)."""
        WORKER_FMUS.pop(self.digest, None)
        instance = WORKER_INSTANCES.pop(self.digest, None)
        if instance is not None:
            instance.close()


def worker_instance(digest: str, path: Path) -> FmuSession:
    """This process's instance of the FMU ``digest`` (at ``path``): extracted next to the
    file and instantiated on first use, then reused by every case; a new one when the last
    reset failed."""
    instance = WORKER_INSTANCES.get(digest)
    if instance is not None and instance.usable:
        return instance
    if instance is not None:
        instance.close()
    directory = path.parent / f"{digest}-{os.getpid()}-{time.monotonic_ns()}"
    directory.mkdir()  # (next to the FMU file)
    WORKER_INSTANCES[digest] = instance = FmuSession(path, directory)
    return instance


def prepare_worker(digest: str, path: Path) -> None:
    """What every case needs, done once when the FMU is installed (part of the sweep's
    start-up, not of its first case): the modules a case imports and this process's
    FMU instance (:func:`worker_instance`). A failure here is left to the cases, which
    try again and report it."""
    for module in ("hha_ctrl.controllers", "hha_experiments.metrics"):
        importlib.import_module(module)
    with contextlib.suppress(Exception):
        worker_instance(digest, path)


def run_case_on_worker(case: SweepCase, digest: str) -> CaseResult:
    """:func:`run_case` with the FMU that :class:`FmuPlugin` placed on this worker."""
    path = WORKER_FMUS.get(digest)
    if path is None:
        return CaseResult(
            case, "error", f"RuntimeError: FMU {digest[:16]} is not installed on this worker",
            math.nan, None, 0.0,
        )  # fmt: skip
    try:
        instance = worker_instance(digest, path)
    except Exception as exc:  # the FMU cannot be instantiated here: every case says so
        return CaseResult(
            case, "error", f"{type(exc).__name__}: {exc}", math.nan, None, 0.0,
        )  # fmt: skip
    runs = instance.runs
    result = run_case(case, path, instance)
    if result.status == "error" and instance.runs != runs:
        # an exception while the FMU was in use: do not trust its state
        WORKER_INSTANCES.pop(digest, None)
        instance.close()
    return result





@dataclass(frozen=True)
class ClusterConfig:
    """Where the cases run."""

    scheduler: str | None = None
    """Address of an existing Dask scheduler (e.g. ``tcp://host:8786``); None = start a
    LocalCluster for the run."""
    workers: int | None = None
    """Worker processes of the LocalCluster (one thread each); None = one per core;
    0 = no Dask, cases one after another in this process. Ignored with ``scheduler``."""

    def __post_init__(self) -> None:
        w = self.workers
        if w is not None and (isinstance(w, bool) or not isinstance(w, int) or w < 0):
            raise ValueError(f"ClusterConfig.workers must be an integer >= 0, got {w!r}")
        if self.scheduler is not None and not self.scheduler.strip():
            raise ValueError("ClusterConfig.scheduler must be an address, got an empty string")


@dataclass(frozen=True)
class SweepRunConfig:
    """How a sweep runs and where its table goes."""

    out: Path
    """Results table (CSV)."""
    fmu_path: Path | None
    """The FMU file (the command line finds it with ``fmu.select.resolve_fmu``); unused
    (None allowed) with the compiled engine."""
    cluster: ClusterConfig = field(default_factory=ClusterConfig)
    """Local cluster or an existing scheduler."""
    resume: bool = False
    """Continue an existing table: skip its completed and diverged cases. Without it an
    existing ``out`` is an error."""
    retry_errors: bool = False
    """With resume: run again the cases recorded with status ``error``."""
    engine: str = "fmu"
    """``fmu``: each case a co-simulation through the FMU; ``compiled``: each case one call
    of the compiled loop (:mod:`hha_experiments.engine`, the native FMU's rows bit for bit),
    cases batched per Dask task (:mod:`hha_experiments.sweep.compiled`)."""
    batch: int | None = None
    """Compiled engine: cases per Dask task (>= 1); None = enough tasks for every worker
    to get several, at most 64 cases each."""

    def __post_init__(self) -> None:
        if self.engine not in ("fmu", "compiled"):
            raise ValueError(f"SweepRunConfig.engine must be fmu or compiled, got {self.engine!r}")
        b = self.batch
        if b is not None and (isinstance(b, bool) or not isinstance(b, int) or b < 1):
            raise ValueError(f"SweepRunConfig.batch must be an integer >= 1, got {b!r}")


@dataclass(frozen=True)
class SweepOutcome:
    """What :func:`run_sweep` did."""

    table: ResultTable
    """The final table (every recorded case)."""
    path: Path
    """Where it was written."""
    cases: int
    """Cases in the spec."""
    ran: int
    """Cases run now."""
    skipped: int
    """Cases found finished in the existing table."""
    workers: int
    """Worker processes used (0 = in this process)."""
    startup_seconds: float
    """Time to start (or connect to) the cluster and install the FMU (which prepares
    each worker, :func:`prepare_worker`), s."""
    run_seconds: float
    """Time from the first submission to the last result, s."""
    case_seconds: float = math.nan
    """Sum over the cases run of their own wall time where they ran (``elapsed_s``: the
    controller's construction, the co-simulation, the metrics), s."""

    @property
    def cases_per_second(self) -> float:
        """Throughput of this run (``ran / run_seconds``), 1/s."""
        return self.ran / self.run_seconds if self.run_seconds > 0 else math.nan

    @property
    def overhead_per_case(self) -> float:
        """Scheduling overhead per case, s: the busy time the workers had
        (``run_seconds`` x workers, 1 in this process) less the time the cases took
        themselves, over the cases run. It holds Dask's scheduling, the transfer of each
        case and its result, the client writing the table, and idle workers at the end
        (nan when nothing ran)."""
        if not self.ran or not math.isfinite(self.case_seconds):
            return math.nan
        return (self.run_seconds * max(self.workers, 1) - self.case_seconds) / self.ran


ProgressCallback = Callable[[CaseResult, int, int], None]
"""Called after each case with (result, cases done, cases to do)."""



def _existing_rows(
    out: Path, resume: bool, digest: str, engine: str
) -> tuple[tuple[str, ...], tuple[dict[str, str | float], ...]]:
    """The columns and rows of the table ``out`` that a resumed sweep continues (none for a
    new table); refuses a table with rows without ``resume``, one of the other ``engine``
    (rows without the column are the FMU's) and one of another FMU."""
    if not out.exists():
        return (), ()
    table = read_results(out)
    if table.rows and not resume:
        raise ValueError(f"{out} exists; pass resume (--resume) to continue it")
    engines = sorted({str(r.get("engine") or "fmu") for r in table.rows} - {engine})
    if engines:
        raise ValueError(
            f"{out} holds results of the {engines[0]} engine; continue it with --engine "
            f"{engines[0]} or write this sweep to another table"
        )
    other = sorted({str(r.get("fmu_sha256")) for r in table.rows} - {digest})
    if other:
        raise ValueError(
            f"{out} holds results of another FMU (sha256 {', '.join(o[:16] for o in other)}, "
            f"now {digest[:16]}); write the new sweep to another table"
        )
    return table.columns, table.rows


def _what_runs(run: SweepRunConfig) -> tuple[Path | None, bytes, str]:
    """(FMU file, its bytes, the SHA-256 the table records) of ``run``: the compiled engine
    has no FMU (None, empty) and records its C sources' digest."""
    if run.engine == "compiled":
        from hha_experiments.sweep.compiled import compiled_digest

        return None, b"", compiled_digest()
    if run.fmu_path is None or not Path(run.fmu_path).is_file():
        raise ValueError(f"SweepRunConfig.fmu_path: no FMU file at {run.fmu_path}")
    fmu_path = Path(run.fmu_path)
    content = fmu_path.read_bytes()
    return fmu_path, content, fmu_digest(content)


def run_sweep(
    spec: SweepSpec, run: SweepRunConfig, progress: ProgressCallback | None = None
) -> SweepOutcome:
    """Run every case of ``spec`` not yet in the table ``run.out`` and write the table.

    Raises ValueError for an existing table with rows without ``resume``, a table computed with a
    different FMU or engine, a missing FMU file or an unbuilt compiled engine. Cases never
    raise (see :func:`run_case`); a KeyboardInterrupt stops the sweep with every finished
    case on disk.
    """
    out = Path(run.out)
    fmu_path, content, digest = _what_runs(run)
    cases = expand_cases(spec)
    old_columns, existing = _existing_rows(out, run.resume, digest, run.engine)
    todo = pending_cases(cases, existing, run.retry_errors)
    columns = table_columns(
        {*spec.parameter_names, *(c for c in old_columns if c in PARAMETERS)}
    )
    results: dict[str, dict[str, str | float]] = {str(r["case_id"]): dict(r) for r in existing}
    case_seconds = [0.0]
    out.parent.mkdir(parents=True, exist_ok=True)
    write_results(out, columns, results.values())  # header (and any new column) up front
    startup = time.perf_counter()
    workers = 0
    run_start = startup
    with out.open("a", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)

        def record(result: CaseResult, n_done: int) -> None:
            row = result_row(result, digest)
            results[result.case.case_id] = row
            case_seconds[0] += result.elapsed if math.isfinite(result.elapsed) else 0.0
            writer.writerow([format_cell(row.get(c)) for c in columns])
            f.flush()
            if progress is not None:
                progress(result, n_done, len(todo))

        if todo and fmu_path is None:
            from hha_experiments.sweep.compiled import run_compiled_cases

            workers, run_start = run_compiled_cases(todo, run.cluster, run.batch, record)
        elif todo and run.cluster.workers == 0 and run.cluster.scheduler is None:
            run_start = time.perf_counter()
            _run_here(todo, fmu_path, record)
        elif todo:
            workers, run_start = _run_on_dask(todo, content, run.cluster, record)
    run_seconds = time.perf_counter() - run_start
    startup_seconds = run_start - startup
    order = [c.case_id for c in cases]
    ordered = [results[i] for i in order if i in results]
    ordered += [r for i, r in results.items() if i not in set(order)]
    write_results(out, columns, ordered)
    return SweepOutcome(
        table=ResultTable(columns, tuple(ordered)), path=out, cases=len(cases), ran=len(todo),
        skipped=len(cases) - len(todo), workers=workers, startup_seconds=startup_seconds,
        run_seconds=run_seconds, case_seconds=case_seconds[0],
    )  # fmt: skip



def _run_here(
    todo: Sequence[SweepCase], fmu_path: Path, record: Callable[[CaseResult, int], None]
) -> None:
    """Run ``todo`` one after another in this process on one reused FMU instance."""
    instance = FmuSession(fmu_path)
    try:
        for n, case in enumerate(todo, start=1):
            if not instance.usable:
                instance.close()
                instance = FmuSession(fmu_path)
            record(run_case(case, fmu_path, instance), n)
    finally:
        instance.close()


def lost_case_result(case: SweepCase, failure: object) -> CaseResult:
    """The error result of a task that did not return one (lost worker, unpicklable
    result, ...): ``failure`` is Dask's (type, exception, traceback) or the exception."""
    exc = failure[1] if isinstance(failure, tuple) and len(failure) == 3 else failure
    return CaseResult(
        case, "error", f"{type(exc).__name__}: {exc}", math.nan, None, math.nan,
    )  # fmt: skip


@contextlib.contextmanager
def dask_client(
    cluster_config: ClusterConfig, content: bytes | None, plugin: WorkerPlugin | None = None
) -> Iterator[tuple[Any, str, int]]:
    """A Dask client with the FMU ``content`` installed on its workers (:class:`FmuPlugin`;
    ``plugin`` instead when content is None, e.g. the compiled engine's): yields (client,
    the FMU's SHA-256 or "", workers). Starts a LocalCluster (closed on exit) unless
    ``cluster_config.scheduler`` names one."""
    from distributed import Client, LocalCluster

    with contextlib.ExitStack() as stack:
        if cluster_config.scheduler is not None:
            client = stack.enter_context(Client(cluster_config.scheduler))
        else:
            n = cluster_config.workers or os.cpu_count() or 1
            cluster = stack.enter_context(
                LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None
                )
            )
            client = stack.enter_context(Client(cluster))
        fmu = FmuPlugin(content) if content is not None else None
        if fmu is not None or plugin is not None:
            client.register_plugin(fmu or plugin)
        workers = len(client.scheduler_info(n_workers=-1)["workers"])
        yield client, fmu.digest if fmu is not None else "", workers


def _run_on_dask(
    todo: Sequence[SweepCase],
    content: bytes,
    cluster_config: ClusterConfig,
    record: Callable[[CaseResult, int], None],
) -> tuple[int, float]:
    """Run ``todo`` on Dask, calling ``record`` as results arrive; (workers, start time)."""
    from distributed import as_completed

    with dask_client(cluster_config, content) as (client, digest, workers):
        start = time.perf_counter()
        case_of = {f"hha-case-{c.case_id}": c for c in todo}  # the task keys
        futures = client.map(
            run_case_on_worker, list(todo), digest=digest, pure=False, key=list(case_of)
        )
        n_done = 0
        try:
            # results gathered by the client's event loop as they finish (not one
            # blocking round trip per case from this thread)
            for fut, value in as_completed(futures, with_results=True, raise_errors=False):
                result = (
                    value if isinstance(value, CaseResult)
                    else lost_case_result(case_of[fut.key], value)
                )  # fmt: skip
                n_done += 1
                record(result, n_done)
                fut.release()
        finally:
            client.cancel(futures)
    return workers, start
