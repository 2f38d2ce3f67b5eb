"""Sweeps on the compiled engine (hha_experiments/sweep/compiled.py): the FMU engine's
outcomes case by case (status, t_reached, message, metrics within 1e-12), in this process
and in batches on a real 2-process Dask cluster; the engine in every row; resume, error
rows and divergence rows as the FMU engine has them; the command line's choice."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
from helpers import skip_under_python_core

from hha_experiments.sweep import (
    METRIC_COLUMNS,
    ClusterConfig,
    GridAxis,
    RandomAxis,
    SweepRunConfig,
    SweepSpec,
    expand_cases,
    read_results,
    run_case,
    run_sweep,
)
from hha_experiments.sweep.compiled import batch_size, run_case_compiled

pytestmark = skip_under_python_core("the compiled cores are not built in this run")

#: Completed, diverged (a 3 kg payload leaves a stroke) and error cases (K = 3000 1/s makes
#: the sampled loop unstable at 1 ms: the controller refuses it) for every controller.
SPEC = SweepSpec(
    grid=(GridAxis("payload_mass", (0.0, 3.0)), GridAxis("K", (30.0, 3000.0))),
    random=(RandomAxis("disturbance_gain", "uniform", (0.5, 1.5)),),
    samples=1, seed=5, t_end=1.2,
)  # fmt: skip


@pytest.fixture(scope="module")
def native_fmu() -> Path:
    from fmu.native import ensure_native_fmu

    return ensure_native_fmu()


def _radius_free(message: str) -> str:
    """The law's stability check prints its spectral radius to the 4th decimal, which may
    differ from numpy's there (tests/test_ctrl_law_c.py)."""
    return re.sub(r"spectral radius \d+\.\d{4}", "spectral radius R", message)


def _assert_same_outcome(got: dict, ref: dict) -> None:
    assert got["status"] == ref["status"], (got["message"], ref["message"])
    assert got["engine"] == "compiled" and ref["engine"] == "fmu"
    expected = ref["message"].replace("the FMU refused", "the plant refused")
    assert _radius_free(str(got["message"])) == _radius_free(str(expected))
    for name in ("t_reached", *METRIC_COLUMNS):
        a, b = float(got[name]), float(ref[name])
        assert (math.isnan(a) and math.isnan(b)) or abs(a - b) <= 1e-12 * abs(b), (name, a, b)


def test_the_compiled_cases_have_the_fmu_cases_outcomes(native_fmu: Path, tmp_path: Path) -> None:
    ref_out, got_out = tmp_path / "fmu.csv", tmp_path / "compiled.csv"
    here = ClusterConfig(workers=0)
    run_sweep(SPEC, SweepRunConfig(ref_out, native_fmu, here), None)
    outcome = run_sweep(SPEC, SweepRunConfig(got_out, None, here, engine="compiled"), None)
    assert outcome.ran == 12 and outcome.workers == 0
    ref = {r["case_id"]: r for r in read_results(ref_out).rows}
    got = {r["case_id"]: r for r in read_results(got_out).rows}
    assert set(got) == set(ref)
    for case_id, row in got.items():
        _assert_same_outcome(row, ref[case_id])
    assert {r["status"] for r in got.values()} == {"completed", "diverged", "error"}
    # resume: nothing reruns; the FMU engine may not continue the compiled engine's table
    again = run_sweep(SPEC, SweepRunConfig(got_out, None, here, resume=True, engine="compiled"))
    assert again.ran == 0 and again.skipped == 12
    with pytest.raises(ValueError, match="holds results of the compiled engine; continue it "
                       "with --engine compiled"):  # fmt: skip
        run_sweep(SPEC, SweepRunConfig(got_out, native_fmu, here, resume=True))
    with pytest.raises(ValueError, match="holds results of the fmu engine"):
        run_sweep(SPEC, SweepRunConfig(ref_out, None, here, resume=True, engine="compiled"))


def test_batches_on_two_dask_workers_give_the_in_process_rows(tmp_path: Path) -> None:
    spec = SweepSpec(
        controllers=("smc-eso", "fsmc-eso"),
        random=(RandomAxis("payload_mass", "uniform", (0.0, 3.0)),),
        samples=5, seed=2, t_end=0.6,
    )  # fmt: skip
    seen: list[tuple[int, int]] = []
    run = SweepRunConfig(tmp_path / "t.csv", None, ClusterConfig(workers=2), engine="compiled",
                         batch=3)  # fmt: skip
    outcome = run_sweep(spec, run, lambda result, done, total: seen.append((done, total)))
    assert outcome.workers == 2 and outcome.ran == 10
    assert seen == [(n, 10) for n in range(1, 11)]  # every case recorded, batch by batch
    rows = {r["case_id"]: r for r in read_results(tmp_path / "t.csv").rows}
    for case in expand_cases(spec):
        here = run_case_compiled(case)
        row = rows[case.case_id]
        assert (row["status"], row["message"], row["engine"]) == (
            here.status, here.message, "compiled")  # fmt: skip
        if here.metrics is not None:
            assert row["peak_error_2"] == here.metrics[1].peak_error  # exact: same code


def test_a_case_of_the_compiled_engine_matches_run_case(native_fmu: Path) -> None:
    case = expand_cases(SPEC)[0]
    ref, got = run_case(case, native_fmu), run_case_compiled(case)
    assert (got.status, got.t_reached, got.engine) == (ref.status, ref.t_reached, "compiled")


def test_batch_size_spreads_the_cases_over_the_workers() -> None:
    assert batch_size(10_000, 2) == 64
    assert batch_size(160, 2) == 10
    assert batch_size(3, 2) == 1
    assert batch_size(10_000, 2, batch=5) == 5
    with pytest.raises(ValueError, match="batch must be an integer >= 1"):
        SweepRunConfig(Path("x.csv"), None, engine="compiled", batch=0)
    with pytest.raises(ValueError, match="engine must be fmu or compiled"):
        SweepRunConfig(Path("x.csv"), None, engine="fast")


def test_the_command_line_defaults_to_the_compiled_engine(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from hha_cli import main

    out = tmp_path / "s.csv"
    argv = ["sweep", "run", "--controllers", "smc", "--grid", "K=25,35", "--t-end", "0.3",
            "--workers", "0", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    assert "engine: compiled" in capsys.readouterr().out
    assert {r["engine"] for r in read_results(out).rows} == {"compiled"}
    # resumed, the table's engine goes on (an FMU table stays on the FMU engine)
    assert main([*argv, "--resume"]) == 0
    assert {r["engine"] for r in read_results(out).rows} == {"compiled"}
    fmu_out = tmp_path / "f.csv"
    fmu_argv = [*argv[:-1], str(fmu_out)]
    assert main([*fmu_argv, "--engine", "fmu"]) == 0
    assert main([*fmu_argv, "--resume"]) == 0  # default compiled would refuse this table
    assert {r["engine"] for r in read_results(fmu_out).rows} == {"fmu"}
    assert len(read_results(fmu_out).rows) == 2
    capsys.readouterr()
    assert main([*argv, "--engine", "fmu", "--batch", "4"]) == 2
    assert "--batch is for --engine compiled" in capsys.readouterr().err
    assert main([*argv, "--engine", "compiled", "--fmu", "native"]) == 2
    assert "--fmu cannot be combined with --engine compiled" in capsys.readouterr().err
