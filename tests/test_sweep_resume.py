"""The sweep runner in this process (``hha_experiments.sweep.run``, ``workers=0``) on the
native plant FMU (C: the same FMU under every mutant of the runner): a new table, the
refusal of an existing one, resume, ``--retry-errors``, a table of another FMU, error rows,
the progress calls and the outcome's numbers."""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest

from hha_experiments.cosim import CosimConfig
from hha_experiments.sweep.run import (
    ClusterConfig,
    SweepOutcome,
    SweepRunConfig,
    fmu_digest,
    run_case,
    run_sweep,
)
from hha_experiments.sweep.spec import GridAxis, SweepCase, SweepSpec, expand_cases
from hha_experiments.sweep.table import CaseResult, read_results, write_results

SPEC = SweepSpec(controllers=("smc",), grid=(GridAxis("mass_scale", (0.9, 1.1, 1.2)),),
                 t_end=0.02)  # fmt: skip


def _run(out: Path, fmu: Path, spec: SweepSpec = SPEC, **kwargs) -> SweepOutcome:
    config = SweepRunConfig(out=out, fmu_path=fmu, cluster=ClusterConfig(workers=0), **kwargs)
    return run_sweep(spec, config)


def test_a_new_table_then_resume_and_retry_errors(native_fmu_path: Path, tmp_path: Path) -> None:
    out = tmp_path / "deep" / "sweep.csv"
    seen: list[tuple[str, int, int]] = []
    config = SweepRunConfig(out=out, fmu_path=native_fmu_path, cluster=ClusterConfig(workers=0))
    first = run_sweep(SPEC, config, lambda r, n, total: seen.append((r.case.case_id, n, total)))
    cases = expand_cases(SPEC)
    assert seen == [(c.case_id, n, 3) for n, c in enumerate(cases, start=1)]
    assert (first.cases, first.ran, first.skipped, first.workers) == (3, 3, 0, 0)
    assert first.path == out and [r["status"] for r in first.table.rows] == ["completed"] * 3
    digest = fmu_digest(native_fmu_path.read_bytes())
    assert all(r["fmu_sha256"] == digest for r in first.table.rows)
    assert first.run_seconds > 0 and first.startup_seconds >= 0
    assert 0 < first.case_seconds <= first.run_seconds * 1.5
    assert first.cases_per_second == pytest.approx(3 / first.run_seconds)
    on_disk = read_results(out)
    assert on_disk.columns == first.table.columns
    assert [r["elapsed_s"] for r in on_disk.rows] == [r["elapsed_s"] for r in first.table.rows]
    with pytest.raises(ValueError, match=rf"^{out} exists; pass resume \(--resume\) to "
                       r"continue it$"):  # fmt: skip
        _run(out, native_fmu_path)
    # the middle case recorded as an error, the last lost (an interrupted sweep)
    rows = [dict(first.table.rows[0]), dict(first.table.rows[1], status="error",
                                            message="boom")]  # fmt: skip
    write_results(out, first.table.columns, rows)
    resumed = _run(out, native_fmu_path, resume=True)
    assert (resumed.ran, resumed.skipped) == (1, 2)
    assert [r["status"] for r in resumed.table.rows] == ["completed", "error", "completed"]
    assert resumed.table.rows[0]["elapsed_s"] == first.table.rows[0]["elapsed_s"]  # kept
    retried = _run(out, native_fmu_path, resume=True, retry_errors=True)
    assert (retried.ran, retried.skipped) == (1, 2)
    assert [r["status"] for r in retried.table.rows] == ["completed"] * 3
    assert [r["case_id"] for r in read_results(out).rows] == [c.case_id for c in cases]
    nothing = _run(out, native_fmu_path, resume=True, retry_errors=True)
    assert (nothing.ran, nothing.skipped) == (0, 3) and nothing.cases_per_second == 0.0
    assert math.isnan(nothing.overhead_per_case)


def test_a_resumed_table_keeps_its_other_rows_and_columns(
    native_fmu_path: Path, tmp_path: Path
) -> None:
    out = tmp_path / "sweep.csv"
    other = SweepSpec(controllers=("smc",), grid=(GridAxis("payload_mass", (0.3,)),), t_end=0.02)
    old = _run(out, native_fmu_path, other)
    now = _run(out, native_fmu_path, resume=True)
    assert "payload_mass" in now.table.columns and "mass_scale" in now.table.columns
    ids = [c.case_id for c in expand_cases(SPEC)]
    assert [r["case_id"] for r in now.table.rows] == [*ids, old.table.rows[0]["case_id"]]
    assert now.table.rows[-1]["payload_mass"] == 0.3 and now.cases == 3


def test_an_empty_table_is_a_new_one_and_another_fmus_table_is_refused(
    native_fmu_path: Path, tmp_path: Path
) -> None:
    out = tmp_path / "sweep.csv"
    write_results(out, ["case_id", "status"], [])
    assert _run(out, native_fmu_path).ran == 3  # no rows: nothing to continue
    rows = [dict(r, fmu_sha256="f" * 64) for r in read_results(out).rows]
    write_results(out, read_results(out).columns, rows)
    digest = fmu_digest(native_fmu_path.read_bytes())
    with pytest.raises(ValueError, match=rf"^{out} holds results of another FMU \(sha256 "
                       rf"{'f' * 16}, now {digest[:16]}\); write the new sweep to another "
                       r"table$"):  # fmt: skip
        _run(out, native_fmu_path, resume=True)
    missing = tmp_path / "missing.fmu"
    with pytest.raises(ValueError, match=f"^SweepRunConfig.fmu_path: no FMU file at {missing}$"):
        _run(tmp_path / "new.csv", missing)


def test_a_case_that_fails_is_an_error_row_and_the_sweep_goes_on(
    native_fmu_path: Path, tmp_path: Path
) -> None:
    # w0 = 2500 rad/s at h = 1 ms: the Euler observer is unstable, the controller refuses it
    spec = SweepSpec(controllers=("smc-eso",), grid=(GridAxis("eso_bandwidth", (2500.0, 60.0)),),
                     t_end=0.02)  # fmt: skip
    outcome = _run(tmp_path / "t.csv", native_fmu_path, spec)
    rows = {r["eso_bandwidth"]: r for r in outcome.table.rows}
    assert rows[2500.0]["status"] == "error" and "bandwidth" in rows[2500.0]["message"]
    assert str(rows[2500.0]["message"]).startswith("ValueError: ESO joint 1: bandwidth")
    assert math.isnan(rows[2500.0]["t_reached"]) and math.isnan(rows[2500.0]["rms_error_1"])
    assert rows[60.0]["status"] == "completed" and rows[60.0]["t_reached"] == 0.02


def test_run_case_turns_divergence_and_exceptions_into_rows(
    native_fmu_path: Path, tmp_path: Path
) -> None:
    (case,) = expand_cases(SweepSpec(controllers=("smc",), t_end=0.02))
    ok = run_case(case, native_fmu_path)
    assert ok.status == "completed" and ok.message == "completed" and ok.t_reached == 0.02
    assert ok.metrics is not None and len(ok.metrics) == 3 and ok.elapsed > 0
    assert [m.joint for m in ok.metrics] == [1, 2, 3]
    (far,) = expand_cases(SweepSpec(controllers=("smc",), t_end=0.5,
                                    base=(("mass_scale", 0.05),)))  # fmt: skip
    bad = tmp_path / "bad.fmu"
    bad.write_bytes(b"not an FMU")
    broken = run_case(case, bad)
    assert broken.status == "error" and broken.metrics is None and math.isnan(broken.t_reached)
    assert broken.message.startswith(("BadZipFile: ", "ValueError: ", "Exception: "))
    assert far.case_id != case.case_id


def test_cluster_settings_are_checked() -> None:
    for bad in (-1, 1.5, True, "2"):
        with pytest.raises(ValueError, match=rf"^ClusterConfig.workers must be an integer >= 0, "
                           rf"got {bad!r}$"):  # fmt: skip
            ClusterConfig(workers=bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^ClusterConfig\.scheduler must be an address, got an "
                       r"empty string$"):  # fmt: skip
        ClusterConfig(scheduler=" ")
    assert ClusterConfig(workers=0).workers == 0 and ClusterConfig(scheduler="tcp://h:1").scheduler


def test_an_interrupted_sweep_keeps_every_finished_case_on_disk(
    native_fmu_path: Path, tmp_path: Path
) -> None:
    out = tmp_path / "sweep.csv"
    cases = expand_cases(SPEC)

    def interrupt(result: CaseResult, n: int, total: int) -> None:
        if n == 2:
            raise KeyboardInterrupt

    config = SweepRunConfig(out=out, fmu_path=native_fmu_path, cluster=ClusterConfig(workers=0))
    with pytest.raises(KeyboardInterrupt):
        run_sweep(SPEC, config, interrupt)
    kept = read_results(out)
    assert [r["case_id"] for r in kept.rows] == [c.case_id for c in cases[:2]]
    assert [r["status"] for r in kept.rows] == ["completed"] * 2
    assert all(r["fmu_sha256"] == fmu_digest(native_fmu_path.read_bytes()) for r in kept.rows)
    resumed = _run(out, native_fmu_path, resume=True)
    assert (resumed.ran, resumed.skipped) == (1, 2)
    assert [r["elapsed_s"] for r in resumed.table.rows[:2]] == [r["elapsed_s"] for r in kept.rows]


def test_a_table_of_the_other_engine_is_refused_and_one_without_the_column_is_the_fmus(
    native_fmu_path: Path, tmp_path: Path
) -> None:
    out = tmp_path / "sweep.csv"
    first = _run(out, native_fmu_path)
    rows = [dict(r, engine="compiled") for r in first.table.rows]
    write_results(out, first.table.columns, rows)
    with pytest.raises(ValueError, match=rf"^{out} holds results of the compiled engine; "
                       r"continue it with --engine compiled or write this sweep to another "
                       r"table$"):  # fmt: skip
        _run(out, native_fmu_path, resume=True)
    columns = [c for c in first.table.columns if c != "engine"]  # a table of before the engines
    write_results(out, columns, [{k: v for k, v in r.items() if k != "engine"}
                                 for r in first.table.rows[:2]])  # fmt: skip
    resumed = _run(out, native_fmu_path, resume=True)
    assert (resumed.ran, resumed.skipped) == (1, 2)


def test_a_run_without_an_fmu_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"^SweepRunConfig.fmu_path: no FMU file at None$"):
        run_sweep(SPEC, SweepRunConfig(out=tmp_path / "t.csv", fmu_path=None))
    assert not (tmp_path / "t.csv").exists()


def test_run_settings_are_checked() -> None:
    with pytest.raises(ValueError, match=r"^SweepRunConfig.engine must be fmu or compiled, got "
                       r"'native'$"):  # fmt: skip
        SweepRunConfig(out=Path("t.csv"), fmu_path=None, engine="native")
    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(ValueError, match=rf"^SweepRunConfig.batch must be an integer >= 1, "
                           rf"got {bad!r}$"):  # fmt: skip
            SweepRunConfig(out=Path("t.csv"), fmu_path=None, batch=bad)  # type: ignore[arg-type]
    ok = SweepRunConfig(out=Path("t.csv"), fmu_path=None, engine="compiled", batch=1)
    assert (ok.engine, ok.batch, ok.resume, ok.retry_errors) == ("compiled", 1, False, False)
    assert SweepRunConfig(out=Path("t.csv"), fmu_path=None).cluster == ClusterConfig()


def _outcome(ran: int, workers: int, run_seconds: float, case_seconds: float) -> SweepOutcome:
    from hha_experiments.sweep.table import ResultTable

    return SweepOutcome(table=ResultTable((), ()), path=Path("t.csv"), cases=ran, ran=ran,
                        skipped=0, workers=workers, startup_seconds=0.0,
                        run_seconds=run_seconds, case_seconds=case_seconds)  # fmt: skip


def test_the_outcomes_rates() -> None:
    assert _outcome(4, 0, 2.0, 1.0).cases_per_second == 2.0
    assert math.isnan(_outcome(4, 0, 0.0, 1.0).cases_per_second)  # nothing measured
    assert _outcome(4, 0, 2.0, 1.0).overhead_per_case == 0.25  # (2 s x 1 - 1 s) / 4
    assert _outcome(4, 3, 2.0, 1.0).overhead_per_case == 1.25  # (2 s x 3 - 1 s) / 4
    assert math.isnan(_outcome(4, 3, 2.0, math.nan).overhead_per_case)
    assert math.isnan(_outcome(0, 3, 2.0, 0.0).overhead_per_case)


def test_the_outcomes_times_are_within_the_calls_wall_time(
    native_fmu_path: Path, tmp_path: Path
) -> None:
    out = tmp_path / "sweep.csv"
    before = time.perf_counter()
    outcome = _run(out, native_fmu_path)
    wall = time.perf_counter() - before
    assert outcome.startup_seconds >= 0.0 and outcome.run_seconds > 0.0
    assert outcome.startup_seconds + outcome.run_seconds <= wall
    elapsed = sum(float(r["elapsed_s"]) for r in outcome.table.rows)
    assert outcome.case_seconds == pytest.approx(elapsed) and 0.0 < elapsed <= wall
    nothing = _run(out, native_fmu_path, resume=True)
    assert nothing.startup_seconds == 0.0 and nothing.case_seconds == 0.0


def test_a_cases_warnings_are_in_its_message(
    native_fmu_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import warnings

    from hha_experiments.sweep import run as sweep_run

    original = sweep_run.cosim_config

    def warning(case: SweepCase) -> CosimConfig:
        warnings.warn("first", UserWarning, stacklevel=1)
        warnings.warn("second", RuntimeWarning, stacklevel=1)
        return original(case)

    monkeypatch.setattr(sweep_run, "cosim_config", warning)
    (case,) = expand_cases(SweepSpec(controllers=("smc",), t_end=0.02))
    result = run_case(case, native_fmu_path)
    assert result.status == "completed"
    assert result.message == "completed [UserWarning: first; RuntimeWarning: second]"


def test_a_diverging_case_and_the_wall_time_of_each_outcome(
    native_fmu_path: Path, tmp_path: Path
) -> None:
    (far,) = expand_cases(SweepSpec(controllers=("smc",), t_end=0.6,
                                    base=(("payload_mass", 3.0),)))  # fmt: skip
    (refused,) = expand_cases(SweepSpec(controllers=("smc-eso",), t_end=0.02,
                                        base=(("eso_bandwidth", 2500.0),)))  # fmt: skip
    before = time.perf_counter()
    diverged = run_case(far, native_fmu_path)
    error = run_case(refused, native_fmu_path)
    wall = time.perf_counter() - before
    assert (diverged.case, diverged.status) == (far, "diverged")
    assert diverged.message.startswith("diverged")
    assert 0.0 < diverged.t_reached < 0.5 and diverged.metrics is None
    assert error.status == "error" and error.metrics is None
    assert diverged.elapsed > 0.0 and error.elapsed > 0.0
    assert diverged.elapsed + error.elapsed <= wall


def test_a_sweep_in_this_process_replaces_an_instance_whose_reset_failed(
    native_fmu_path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from hha_experiments.fmu_session import FmuSession

    original = FmuSession.reset
    resets: list[FmuSession] = []

    def failing_once(session: FmuSession) -> None:
        resets.append(session)
        if len(resets) == 1:
            session.close()  # what a failed fmi2Reset leaves: an unusable session
            return
        original(session)

    monkeypatch.setattr(FmuSession, "reset", failing_once)
    outcome = _run(tmp_path / "t.csv", native_fmu_path)
    assert [r["status"] for r in outcome.table.rows] == ["completed"] * 3
    assert len(resets) == 3 and resets[1] is not resets[0] and resets[2] is resets[1]


def test_the_compiled_engine_in_this_process_writes_its_own_rows(tmp_path: Path) -> None:
    from hha_experiments.sweep.compiled import compiled_digest

    out = tmp_path / "two" / "levels" / "sweep.csv"  # directories made as needed
    seen: list[tuple[int, int]] = []
    config = SweepRunConfig(out=out, fmu_path=None, cluster=ClusterConfig(workers=0),
                            engine="compiled", batch=2)  # fmt: skip
    outcome = run_sweep(SPEC, config, lambda r, n, total: seen.append((n, total)))
    assert seen == [(1, 3), (2, 3), (3, 3)]
    assert (outcome.cases, outcome.ran, outcome.skipped, outcome.workers) == (3, 3, 0, 0)
    assert [r["case_id"] for r in outcome.table.rows] == [c.case_id for c in expand_cases(SPEC)]
    assert {(r["status"], r["engine"]) for r in outcome.table.rows} == {("completed", "compiled")}
    assert {r["fmu_sha256"] for r in outcome.table.rows} == {compiled_digest()}
    assert [r["case_id"] for r in read_results(out).rows] == [
        r["case_id"] for r in outcome.table.rows
    ]


def test_a_table_of_two_other_fmus_names_both(native_fmu_path: Path, tmp_path: Path) -> None:
    out = tmp_path / "sweep.csv"
    first = _run(out, native_fmu_path)
    rows = [dict(r, fmu_sha256=d * 64) for r, d in zip(first.table.rows, "abb", strict=True)]
    write_results(out, first.table.columns, rows)
    digest = fmu_digest(native_fmu_path.read_bytes())
    with pytest.raises(ValueError, match=rf"^{out} holds results of another FMU \(sha256 "
                       rf"{'a' * 16}, {'b' * 16}, now {digest[:16]}\); "):  # fmt: skip
        _run(out, native_fmu_path, resume=True)


def test_a_cases_step_and_reading_reach_its_controller(native_fmu_path: Path) -> None:
    spec = {"controllers": ("fsmc-eso",), "t_end": 0.04, "step": 2e-3}
    (tens,) = expand_cases(SweepSpec(**spec, reading="tens"))  # type: ignore[arg-type]
    (default,) = expand_cases(SweepSpec(**spec))  # type: ignore[arg-type]
    ran, base = run_case(tens, native_fmu_path), run_case(default, native_fmu_path)
    assert (ran.status, ran.t_reached) == ("completed", 0.04)  # the law at the 2 ms step
    assert [m.controller for m in ran.metrics] == ["fsmc-eso"] * 3
    assert ran.metrics[0].peak_thrust != base.metrics[0].peak_thrust  # the reading's gains
