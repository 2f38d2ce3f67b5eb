"""The sweep's worker side in this process: a worker is prepared when the FMU is installed,
not by its first case; the FMU file under its digest, the reused instance and when it is
replaced, and the error rows of a task without a result."""

from __future__ import annotations

import hashlib
import math
import os
from pathlib import Path

import pytest
from helpers import WorkerDirectory, installed_plugin

from hha_experiments.sweep import run as sweep_run
from hha_experiments.sweep.run import run_case_on_worker
from hha_experiments.sweep.spec import GridAxis, SweepCase, SweepSpec, expand_cases


def test_installing_the_fmu_prepares_the_instance_the_cases_use(
    native_fmu_path: Path, tmp_path: Path
) -> None:
    with installed_plugin(native_fmu_path.read_bytes(), tmp_path) as plugin:
        instance = sweep_run.WORKER_INSTANCES[plugin.digest]  # before any case
        assert instance.usable and instance.runs == 0
        (case,) = expand_cases(SweepSpec(controllers=("smc",), t_end=0.05))
        assert run_case_on_worker(case, plugin.digest).status == "completed"
        assert sweep_run.WORKER_INSTANCES[plugin.digest] is instance and instance.runs == 1
    assert plugin.digest not in sweep_run.WORKER_INSTANCES


def test_an_fmu_that_cannot_be_instantiated_is_reported_by_each_case(tmp_path: Path) -> None:
    # installing does not fail: the cases say why
    with installed_plugin(b"not an FMU", tmp_path) as plugin:
        assert plugin.digest not in sweep_run.WORKER_INSTANCES
        (case,) = expand_cases(SweepSpec(controllers=("smc",), t_end=0.05))
        result = run_case_on_worker(case, plugin.digest)
        assert (result.case, result.status, result.metrics) == (case, "error", None)
        assert result.message == "BadZipFile: File is not a zip file"
        assert math.isnan(result.t_reached) and result.elapsed == 0.0


def test_a_task_without_a_result_becomes_an_error_row() -> None:
    """What Dask yields for a task that raised (type, exception, traceback), or a bare
    exception, becomes the case's error result with the exception's message."""
    from hha_experiments.sweep.run import lost_case_result

    (case,) = expand_cases(SweepSpec(controllers=("smc",), t_end=0.05))
    try:
        raise RuntimeError("worker lost")
    except RuntimeError as exc:
        failure = (type(exc), exc, exc.__traceback__)
    for value in (failure, KeyError("k")):
        result = lost_case_result(case, value)
        assert result.case is case and result.status == "error" and result.metrics is None
        assert math.isnan(result.t_reached) and math.isnan(result.elapsed)  # nothing measured
        assert result.message == (
            "RuntimeError: worker lost" if value is failure else "KeyError: 'k'"
        )


def test_the_plugin_writes_the_fmu_once_under_its_digest(
    native_fmu_path: Path, tmp_path: Path
) -> None:
    content = native_fmu_path.read_bytes()
    digest = hashlib.sha256(content).hexdigest()
    worker = WorkerDirectory(tmp_path)
    with installed_plugin(content, tmp_path) as plugin:
        assert (plugin.digest, plugin.name) == (digest, f"hha-fmu-{digest[:16]}")
        path = tmp_path / "hha-fmu" / f"{digest}.fmu"
        assert sweep_run.WORKER_FMUS[digest] == path and path.read_bytes() == content
        kept = path.stat()
        plugin.setup(worker)  # set up again (a worker that restarts): the file is kept
        assert (path.stat().st_ino, path.stat().st_mtime_ns) == (kept.st_ino, kept.st_mtime_ns)
        path.write_bytes(b"damaged")
        plugin.setup(worker)  # a damaged file is written again
        assert path.read_bytes() == content
        assert [p.name for p in path.parent.iterdir() if p.is_file()] == [path.name]
        instance = sweep_run.WORKER_INSTANCES[digest]
    assert digest not in sweep_run.WORKER_FMUS and digest not in sweep_run.WORKER_INSTANCES
    assert not instance.usable  # freed by the teardown
    plugin.teardown(worker)  # again: nothing left to free


def test_a_case_for_an_fmu_that_is_not_installed_says_so() -> None:
    (case,) = expand_cases(SweepSpec(controllers=("smc",), t_end=0.05))
    result = run_case_on_worker(case, "0123456789abcdef" * 4)
    assert (result.case, result.status, result.metrics) == (case, "error", None)
    assert result.elapsed == 0.0
    assert result.message == "RuntimeError: FMU 0123456789abcdef is not installed on this worker"
    assert math.isnan(result.t_reached)


def test_a_worker_replaces_an_instance_that_cannot_run_again(
    native_fmu_path: Path, tmp_path: Path
) -> None:
    (case,) = expand_cases(SweepSpec(controllers=("smc",), t_end=0.05))
    with installed_plugin(native_fmu_path.read_bytes(), tmp_path) as plugin:
        first = sweep_run.WORKER_INSTANCES[plugin.digest]
        first.close()  # as a failed fmi2Reset leaves it
        assert run_case_on_worker(case, plugin.digest).status == "completed"
        second = sweep_run.WORKER_INSTANCES[plugin.digest]
        assert second is not first and second.usable and second.runs == 1
        assert second.unzip_dir.parent == tmp_path / "hha-fmu"
        assert second.unzip_dir.name.startswith(f"{plugin.digest}-{os.getpid()}-")


def test_a_case_that_fails_after_using_the_fmu_leaves_a_new_instance_for_the_next(
    native_fmu_path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import hha_experiments.metrics as metrics

    def case(**values: float) -> SweepCase:
        grid = tuple(GridAxis(k, (v,)) for k, v in values.items())
        (c,) = expand_cases(SweepSpec(controllers=("smc-eso",), grid=grid, t_end=0.05))
        return c

    with installed_plugin(native_fmu_path.read_bytes(), tmp_path) as plugin:
        first = sweep_run.WORKER_INSTANCES[plugin.digest]
        # refused by the controller before the FMU is used: the instance stays
        refused = run_case_on_worker(case(eso_bandwidth=2500.0), plugin.digest)
        assert refused.status == "error" and sweep_run.WORKER_INSTANCES[plugin.digest] is first
        # an exception after the FMU ran (here in the metrics): its state is not trusted
        with monkeypatch.context() as patch:
            patch.setattr(metrics, "joint_metrics", _failing_metrics)
            failed = run_case_on_worker(case(), plugin.digest)
        assert (failed.status, failed.message) == ("error", "RuntimeError: metrics failed")
        assert plugin.digest not in sweep_run.WORKER_INSTANCES and not first.usable
        assert run_case_on_worker(case(), plugin.digest).status == "completed"
        assert sweep_run.WORKER_INSTANCES[plugin.digest] is not first


def _failing_metrics(*_args: object) -> None:
    raise RuntimeError("metrics failed")
