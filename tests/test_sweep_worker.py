"""A sweep worker is prepared when the FMU is installed, not by its first case."""

from __future__ import annotations

from pathlib import Path

from helpers import installed_plugin

from hha_experiments.sweep import run as sweep_run
from hha_experiments.sweep.run import run_case_on_worker
from hha_experiments.sweep.spec import SweepSpec, expand_cases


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
        assert result.status == "error" and result.message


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
        assert result.case is case and result.status == "error"
        assert result.message == (
            "RuntimeError: worker lost" if value is failure else "KeyError: 'k'"
        )
