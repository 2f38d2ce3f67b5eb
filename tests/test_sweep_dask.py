"""The sweep runner's Dask path (``hha_experiments.sweep.run``: ``FmuPlugin`` on a worker,
``dask_client``, the run on a cluster) on an in-process cluster: ``processes=False``, so
the worker is a thread of this process and runs the runner's code as it is here, with
the native plant FMU (C). One worker: the cases of one FMU share a process's instance
(``WORKER_INSTANCES``), which two worker threads would step at once. The multi-process
cluster of the command line is in ``tests/test_sweep.py``."""

from __future__ import annotations

import math
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from distributed.diagnostics.plugin import WorkerPlugin

from hha_experiments.sweep import run as sweep_run
from hha_experiments.sweep.run import ClusterConfig, SweepRunConfig, dask_client, run_sweep
from hha_experiments.sweep.spec import GridAxis, SweepSpec, expand_cases
from hha_experiments.sweep.table import format_cell, read_results

SPEC = SweepSpec(controllers=("smc",), t_end=0.02, grid=(GridAxis("mass_scale", (0.9, 1.1, 1.2)),))
IDS = [c.case_id for c in expand_cases(SPEC)]


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as local:  # fmt: skip
        yield local


def _cells(row: dict[str, Any]) -> dict[str, str]:
    """A row as the table writes it, without the wall time."""
    return {k: format_cell(v) for k, v in row.items() if k != "elapsed_s"}


def _on(cluster: Any, out: Path, fmu: Path) -> SweepRunConfig:
    return SweepRunConfig(out=out, fmu_path=fmu,
                          cluster=ClusterConfig(scheduler=cluster.scheduler_address))  # fmt: skip


def _timed(run: SweepRunConfig, progress: Any = None) -> tuple[sweep_run.SweepOutcome, float]:
    before = time.perf_counter()
    outcome = run_sweep(SPEC, run, progress)
    return outcome, time.perf_counter() - before


def test_a_sweep_on_a_cluster_writes_the_rows_of_a_run_in_this_process(
    cluster: Any, native_fmu_path: Path, tmp_path: Path
) -> None:
    seen: list[tuple[str, int, int]] = []
    run = _on(cluster, tmp_path / "dask.csv", native_fmu_path)
    outcome, wall = _timed(run, lambda r, n, total: seen.append((r.case.case_id, n, total)))
    assert [(n, total) for _, n, total in seen] == [(1, 3), (2, 3), (3, 3)]
    assert sorted(i for i, _, _ in seen) == sorted(IDS)
    assert (outcome.cases, outcome.ran, outcome.skipped, outcome.workers) == (3, 3, 0, 1)
    assert [r["case_id"] for r in outcome.table.rows] == IDS
    here = run_sweep(SPEC, SweepRunConfig(out=tmp_path / "here.csv", fmu_path=native_fmu_path,
                                          cluster=ClusterConfig(workers=0)))  # fmt: skip
    assert [_cells(r) for r in outcome.table.rows] == [_cells(r) for r in here.table.rows]
    assert {r["fmu_sha256"] for r in outcome.table.rows} == {
        sweep_run.fmu_digest(native_fmu_path.read_bytes())
    }
    assert [_cells(r) for r in read_results(run.out).rows] == [
        _cells(r) for r in outcome.table.rows
    ]
    assert outcome.startup_seconds >= 0.0 and outcome.run_seconds > 0.0
    assert outcome.startup_seconds + outcome.run_seconds <= wall
    elapsed = sum(float(r["elapsed_s"]) for r in outcome.table.rows)
    assert outcome.case_seconds == pytest.approx(elapsed) and outcome.case_seconds > 0.0


def _losing(case: Any, digest: str) -> Any:
    """``run_case_on_worker`` but for the case ``LOST``, whose task raises (as a task whose
    worker died, or whose result cannot travel, has no result)."""
    if case.case_id == LOST:
        raise RuntimeError("worker lost")
    return RUN_CASE_ON_WORKER(case, digest)


LOST = IDS[1]
RUN_CASE_ON_WORKER = sweep_run.run_case_on_worker


def test_a_task_without_a_result_is_an_error_row_and_the_sweep_goes_on(
    cluster: Any, native_fmu_path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(sweep_run, "run_case_on_worker", _losing)
    outcome, _ = _timed(_on(cluster, tmp_path / "lost.csv", native_fmu_path))
    rows = {r["case_id"]: r for r in outcome.table.rows}
    assert (rows[LOST]["status"], rows[LOST]["message"]) == ("error", "RuntimeError: worker lost")
    assert math.isnan(rows[LOST]["elapsed_s"]) and math.isnan(rows[LOST]["t_reached"])
    assert [rows[i]["status"] for i in (IDS[0], IDS[2])] == ["completed", "completed"]
    finished = float(rows[IDS[0]]["elapsed_s"]) + float(rows[IDS[2]]["elapsed_s"])
    assert outcome.case_seconds == pytest.approx(finished)  # the lost case adds nothing
    assert outcome.ran == 3


class _Recorder(WorkerPlugin):
    """A plugin that records where it was set up."""

    def __init__(self, name: str) -> None:
        self.name = name

    def setup(self, worker: Any) -> None:
        SET_UP.append((self.name, worker.address))


SET_UP: list[tuple[str, str]] = []


def _plugins(client: Any) -> set[str]:
    (names,) = client.run(lambda dask_worker: sorted(dask_worker.plugins)).values()
    return set(names)


def test_the_client_installs_the_fmu_or_else_the_plugin_given(
    cluster: Any, native_fmu_path: Path
) -> None:
    address = ClusterConfig(scheduler=cluster.scheduler_address)
    (worker,) = cluster.scheduler_info["workers"]
    with dask_client(address, None) as (client, digest, workers):
        before = _plugins(client)
        assert (digest, workers) == ("", 1)
    with dask_client(address, None, _Recorder("hha-test-a")) as (client, digest, workers):
        assert (digest, workers) == ("", 1) and _plugins(client) - before == {"hha-test-a"}
    assert [("hha-test-a", worker)] == SET_UP
    content = native_fmu_path.read_bytes()
    sweep_run.WORKER_FMUS.pop(sweep_run.fmu_digest(content), None)  # (an earlier test installed it)
    with dask_client(address, content, _Recorder("hha-test-b")) as (client, digest, workers):
        assert (digest, workers) == (sweep_run.fmu_digest(content), 1)
        names = _plugins(client)
        (local,) = client.run(lambda dask_worker: dask_worker.local_directory).values()
    assert f"hha-fmu-{digest[:16]}" in names and "hha-test-b" not in names  # the FMU's only
    path = sweep_run.WORKER_FMUS[digest]
    assert path == Path(local) / "hha-fmu" / f"{digest}.fmu" and path.read_bytes() == content


def test_a_run_without_a_scheduler_starts_a_cluster_of_single_threaded_processes(
    native_fmu_path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The cluster's arguments are recorded and it is started in process (processes=False
    here), so that the run's code is this process's."""
    import distributed

    started: list[dict[str, Any]] = []
    clusters: list[Any] = []

    class InProcess(distributed.LocalCluster):  # type: ignore[misc]
        def __init__(self, **kwargs: Any) -> None:
            started.append(kwargs)
            super().__init__(**{**kwargs, "processes": False})
            clusters.append(self)

    monkeypatch.setattr(distributed, "LocalCluster", InProcess)
    run = SweepRunConfig(out=tmp_path / "own.csv", fmu_path=native_fmu_path,
                         cluster=ClusterConfig(workers=1))  # fmt: skip
    outcome = run_sweep(SPEC, run)
    assert started == [{"n_workers": 1, "threads_per_worker": 1, "processes": True,
                        "dashboard_address": None}]  # fmt: skip
    assert outcome.workers == 1 and {r["status"] for r in outcome.table.rows} == {"completed"}
    assert clusters[0].status.name == "closed"  # closed after the run
    for cores, expected in ((3, 3), (None, 1)):  # one worker per core (1 if unknown)
        monkeypatch.setattr(os, "cpu_count", lambda cores=cores: cores)
        with dask_client(ClusterConfig(), None) as (_client, digest, workers):
            assert (digest, workers) == ("", expected)
        assert started[-1]["n_workers"] == expected and clusters[-1].status.name == "closed"
