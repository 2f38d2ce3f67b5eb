"""Sweeps: spec expansion, case ids, per-case runs, a real 2-process Dask cluster, resume."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from helpers import installed_plugin
from hypothesis import given, settings
from hypothesis import strategies as st

from hha_experiments.sweep import (
    METRIC_COLUMNS,
    METRIC_FIELDS,
    PARAMETERS,
    ClusterConfig,
    GridAxis,
    RandomAxis,
    SweepRunConfig,
    SweepSpec,
    controller_config,
    expand_cases,
    format_summary,
    load_spec,
    parse_grid_option,
    parse_random_option,
    read_results,
    result_row,
    run_case,
    run_case_on_worker,
    run_sweep,
    summarize,
    write_results,
)

T_END = 1.2  # s: just past the 1 s start of the RMS / chattering window
DIVERGING_PAYLOAD = 3.0  # kg: every controller leaves a stroke within 0.4 s (measured)


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


def _assert_rows_equal(got: dict, expected: dict) -> None:
    keys = (set(got) | set(expected)) - {"elapsed_s"}
    differing = {
        k: (got.get(k), expected.get(k)) for k in keys if not _same(got.get(k), expected.get(k))
    }
    assert not differing, differing


def test_cluster_gives_the_in_process_results_and_reports_divergence(
    hha_fmu_path: Path, tmp_path: Path
) -> None:
    spec = SweepSpec(
        controllers=("smc", "fsmc-eso"),
        grid=(GridAxis("payload_mass", (0.0, DIVERGING_PAYLOAD)),),
        random=(RandomAxis("disturbance_gain", "uniform", (0.5, 1.5)),),
        samples=1, seed=3, t_end=T_END,
    )  # fmt: skip
    out = tmp_path / "sweep.csv"
    seen: list[tuple[int, int]] = []
    outcome = run_sweep(
        spec,
        SweepRunConfig(out=out, cluster=ClusterConfig(workers=2), fmu_path=hha_fmu_path),
        lambda result, done, total: seen.append((done, total)),
    )
    assert outcome.workers == 2 and outcome.ran == 4 and outcome.skipped == 0
    assert seen == [(1, 4), (2, 4), (3, 4), (4, 4)]
    on_disk = {r["case_id"]: r for r in read_results(out).rows}
    digest = next(iter(on_disk.values()))["fmu_sha256"]
    for case in expand_cases(spec):
        expected = result_row(run_case(case, hha_fmu_path), str(digest))
        _assert_rows_equal(on_disk[case.case_id], expected)  # CSV round trip is exact
        row = on_disk[case.case_id]
        if case.values["payload_mass"] == DIVERGING_PAYLOAD:
            assert row["status"] == "diverged" and row["message"].startswith("diverged")
            assert row["t_reached"] < 0.5 and all(math.isnan(row[c]) for c in METRIC_COLUMNS)
        else:
            assert row["status"] == "completed" and row["t_reached"] == pytest.approx(T_END)
            assert 0 < row["rms_error_1"] < 1e-2 and row["chattering_1"] > 0
    by_controller = {s.controller: s for s in summarize(read_results(out))}
    assert by_controller["smc"].diverged == 1 and by_controller["fsmc-eso"].completed == 1
    again = run_sweep(
        spec, SweepRunConfig(out=out, fmu_path=hha_fmu_path, resume=True), None
    )
    assert again.ran == 0 and again.skipped == 4 and again.workers == 0  # no cluster started


def test_existing_scheduler_and_workers_that_join_later_get_the_fmu(
    hha_fmu_path: Path, tmp_path: Path
) -> None:
    from distributed import Client, LocalCluster

    import hha_experiments.sweep.run as sweep

    spec = SweepSpec(controllers=("smc",), grid=(GridAxis("K", (25.0, 35.0)),), t_end=0.1)
    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        run = SweepRunConfig(
            out=tmp_path / "e.csv", cluster=ClusterConfig(scheduler=cluster.scheduler_address),
            fmu_path=hha_fmu_path,
        )  # fmt: skip
        outcome = run_sweep(spec, run, None)
        assert outcome.workers == 1 and [r["status"] for r in outcome.table.rows] == [
            "completed", "completed",
        ]  # fmt: skip
        with Client(cluster) as client:
            cluster.scale(2)
            client.wait_for_workers(2, timeout=60)
            installed = client.run(lambda: sorted(sweep.WORKER_FMUS))
    digest = outcome.table.rows[0]["fmu_sha256"]
    assert len(installed) == 2 and all(v == [digest] for v in installed.values())


def test_failing_case_is_recorded_and_the_sweep_goes_on(hha_fmu_path: Path, tmp_path: Path) -> None:
    # w0 = 2500 rad/s at h = 1 ms: the Euler observer is unstable, the controller refuses it
    spec = SweepSpec(
        controllers=("smc-eso",), grid=(GridAxis("eso_bandwidth", (2500.0, 60.0)),), t_end=0.2
    )
    outcome = run_sweep(
        spec, SweepRunConfig(out=tmp_path / "t.csv", cluster=ClusterConfig(workers=0),
                             fmu_path=hha_fmu_path), None,
    )  # fmt: skip
    rows = {r["eso_bandwidth"]: r for r in outcome.table.rows}
    assert rows[2500.0]["status"] == "error" and "bandwidth" in rows[2500.0]["message"]
    assert rows[60.0]["status"] == "completed"
    assert "1 errors" in format_summary(summarize(outcome.table))


def test_resume_runs_only_missing_cases(hha_fmu_path: Path, tmp_path: Path) -> None:
    out = tmp_path / "r.csv"
    local = ClusterConfig(workers=0)
    small = SweepSpec(controllers=("smc",), grid=(GridAxis("mass_scale", (0.9, 1.1)),), t_end=0.1)
    first = run_sweep(small, SweepRunConfig(out=out, cluster=local, fmu_path=hha_fmu_path), None)
    with pytest.raises(ValueError, match="exists"):
        run_sweep(small, SweepRunConfig(out=out, cluster=local, fmu_path=hha_fmu_path), None)
    # an interrupted sweep: the table lost its last case
    write_results(out, first.table.columns, first.table.rows[:1])
    bigger = SweepSpec(
        controllers=("smc",), grid=(GridAxis("mass_scale", (0.9, 1.1, 1.2)),), t_end=0.1
    )
    ran: list[str] = []
    resumed = run_sweep(
        bigger, SweepRunConfig(out=out, cluster=local, fmu_path=hha_fmu_path, resume=True),
        lambda result, done, total: ran.append(result.case.case_id),
    )  # fmt: skip
    cases = expand_cases(bigger)
    assert ran == [cases[1].case_id, cases[2].case_id]
    assert resumed.skipped == 1 and [r["case_id"] for r in resumed.table.rows] == [
        c.case_id for c in cases
    ]
    assert resumed.table.rows[0]["elapsed_s"] == first.table.rows[0]["elapsed_s"]  # not rerun
    assert len(read_results(out).rows) == 3


def test_case_ids_are_stable_and_inapplicable_parameters_collapse() -> None:
    a = SweepSpec(
        controllers=("smc", "fsmc-eso"),
        grid=(GridAxis("Lambda", (5.0, 10.0, 20.0)), GridAxis("K", (20.0, 30.0))),
    )
    b = SweepSpec(
        controllers=("fsmc-eso", "smc"),
        grid=(GridAxis("K", (30.0, 20.0)), GridAxis("Lambda", (20.0, 10.0, 5.0))),
    )
    ids_a = {c.case_id: c for c in expand_cases(a)}
    assert set(ids_a) == {c.case_id for c in expand_cases(b)}
    by_controller = [c.controller for c in ids_a.values()]
    assert by_controller.count("smc") == 6 and by_controller.count("fsmc-eso") == 2
    assert all("Lambda" not in c.values for c in ids_a.values() if c.controller == "fsmc-eso")


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.integers(1, 5), extra=st.integers(1, 5))
def test_more_samples_keep_the_earlier_draws(seed: int, n: int, extra: int) -> None:
    axis = RandomAxis("payload_mass", "uniform", (0.0, 2.0))
    other = RandomAxis("q1_0", "normal", (0.22, 0.005))
    few = expand_cases(SweepSpec(controllers=("smc",), random=(axis,), samples=n, seed=seed))
    more = expand_cases(
        SweepSpec(controllers=("smc",), random=(axis, other), samples=n + extra, seed=seed)
    )
    assert [c.values["payload_mass"] for c in few] == [
        c.values["payload_mass"] for c in more[:n]
    ]
    assert all(0.0 <= c.values["payload_mass"] < 2.0 for c in more)
    both = expand_cases(
        SweepSpec(controllers=("smc", "fsmc-eso"), random=(axis,), samples=n, seed=seed)
    )
    draws = {c.controller: [d.values["payload_mass"] for d in both if d.controller == c.controller]
             for c in both}  # fmt: skip
    assert draws["smc"] == draws["fsmc-eso"]  # common random numbers across controllers


def test_spec_file_and_command_line_forms(tmp_path: Path) -> None:
    toml = tmp_path / "s.toml"
    toml.write_text(
        'controllers = ["smc-eso"]\nt_end = 2.0\nsamples = 4\nseed = 7\n'
        "[grid]\npayload_mass = { start = 0.0, stop = 1.0, num = 3 }\nK = [20, 30]\n"
        '[random]\ndisturbance_gain = { distribution = "loguniform", low = 0.1, high = 10 }\n'
    )
    spec = load_spec(toml)
    assert spec.grid[0] == parse_grid_option("payload_mass=0:1:3")
    assert spec.grid[0].values == (0.0, 0.5, 1.0) and spec.grid[1].values == (20.0, 30.0)
    assert spec.random[0] == parse_random_option("disturbance_gain=loguniform:0.1:10")
    assert len(expand_cases(spec)) == 3 * 2 * 4
    for bad, match in (
        ({"grid": {"mass": [1.0]}}, "unknown parameter 'mass'"),
        ({"grid": {"K": [30.0], "K1": [20.0]}}, "both given"),
        ({"random": {"k": {"distribution": "uniform", "low": 5, "high": 1}}}, "low < high"),
        ({"random": {"k": {"distribution": "uniform", "low": 1, "high": 5}}}, "samples"),
        ({"grid": {"K": [30.0]}, "colour": 1}, "unknown key"),
    ):
        with pytest.raises(ValueError, match=match):
            from hha_experiments.sweep import spec_from_mapping

            spec_from_mapping(bad)


def test_controller_parameters_reach_the_configuration() -> None:
    from hha_ctrl.fuzzy import FuzzyScheduler

    cfg = controller_config(
        "fsmc-eso", {"K": 25.0, "k2": 7.0, "eso_bandwidth1": 50.0, "fuzzy_scale": 2.0}
    )
    assert cfg.surface_gain == (25.0, 25.0, 25.0) and cfg.reaching_gain == (5.0, 7.0, 5.0)
    assert cfg.observer.gains[0] == (150.0, 7500.0, 125000.0)
    assert cfg.observer.gains[1] == controller_config("fsmc-eso", {}).observer.gains[1]
    base = FuzzyScheduler(controller_config("fsmc-eso", {}).fuzzy)
    scaled = FuzzyScheduler(cfg.fuzzy)
    for e, de in ((0.0, 0.0), (0.012, -0.3), (-0.025, 1.1), (0.05, 2.5)):
        lam, lam2 = base.evaluate((e,) * 3, (de,) * 3), scaled.evaluate((e,) * 3, (de,) * 3)
        np.testing.assert_allclose(lam2, 2.0 * np.asarray(lam), rtol=1e-12)
    assert controller_config("smc", {"Lambda3": 9.0}).fixed_gain == (16.0, 21.0, 9.0)


def test_cli_dry_run_run_and_report(hha_fmu_path: Path, tmp_path: Path, capsys) -> None:
    from hha_cli import main

    out, plots = tmp_path / "c.csv", tmp_path / "plots"
    common = ["--controllers", "smc", "smc-eso", "--grid", "disturbance_gain=0,1",
              "--t-end", "1.1", "--out", str(out), "--fmu", str(hha_fmu_path)]  # fmt: skip
    assert main(["sweep", "run", *common, "--dry-run"]) == 0
    assert capsys.readouterr().out.startswith("4 cases, 0 already in")
    assert main(["sweep", "run", *common, "--workers", "0", "--plots", str(plots)]) == 0
    text = capsys.readouterr().out
    assert "4 cases run" in text and "smc-eso: 2 cases, 2 completed" in text
    assert (plots / "sweep_rms_error_vs_disturbance_gain.png").stat().st_size > 10_000
    assert main(["sweep", "report", str(out)]) == 0
    assert main(["sweep", "run", *common, "--grid", "mass=1"]) == 2
    assert "error:" in capsys.readouterr().err


# ------------------------------------------------------------- FMU reuse on a worker

SHORT = 0.3  # s: long enough for the thrust peaks and the early errors to differ


def _case(controller: str, t_end: float = SHORT, **values: float):
    grid = tuple(GridAxis(k, (v,)) for k, v in values.items())
    (case,) = expand_cases(SweepSpec(controllers=(controller,), grid=grid, t_end=t_end))
    return case


def test_a_worker_reuses_one_instance_and_each_case_matches_a_fresh_run(
    hha_fmu_path: Path, tmp_path: Path
) -> None:
    from hha_experiments.sweep import run as sweep_run

    with installed_plugin(hha_fmu_path.read_bytes(), tmp_path) as plugin:
        # a diverging case, one with every plant setting changed, then the defaults again:
        # the reset must leave nothing of the earlier cases behind
        cases = [
            _case("smc", payload_mass=DIVERGING_PAYLOAD, t_end=0.6),
            _case("smc-eso", payload_mass=0.4, mass_scale=1.1, disturbance_gain=0.5, q1_0=0.23),
            _case("smc-eso"),
            _case("fsmc-eso", dq2_0=0.02),
        ]
        reused = [run_case_on_worker(c, plugin.digest) for c in cases]
        instance = sweep_run.WORKER_INSTANCES[plugin.digest]
        assert instance.runs == len(cases) and instance.usable
    assert plugin.digest not in sweep_run.WORKER_INSTANCES
    assert [r.status for r in reused] == ["diverged", "completed", "completed", "completed"]
    for case, got in zip(cases, reused, strict=True):
        fresh = run_case(case, hha_fmu_path)  # its own extraction and instance
        row_a, row_b = result_row(got, "x"), result_row(fresh, "x")
        row_a.pop("elapsed_s"), row_b.pop("elapsed_s")
        _assert_rows_equal(row_a, row_b)


def test_the_outcome_measures_the_scheduling_overhead(hha_fmu_path: Path, tmp_path: Path) -> None:
    spec = SweepSpec(controllers=("smc",), grid=(GridAxis("payload_mass", (0.0, 0.2)),),
                     t_end=SHORT)  # fmt: skip
    outcome = run_sweep(spec, SweepRunConfig(out=tmp_path / "t.csv", fmu_path=hha_fmu_path,
                                             cluster=ClusterConfig(workers=0)))  # fmt: skip
    elapsed = sum(float(r["elapsed_s"]) for r in outcome.table.rows)
    assert outcome.case_seconds == pytest.approx(elapsed)
    assert 0.0 < outcome.case_seconds <= outcome.run_seconds
    assert outcome.overhead_per_case == pytest.approx(
        (outcome.run_seconds - elapsed) / 2, abs=1e-9
    )


# ------------------------------------------------------ every parameter reaches the run

#: A changed value for every parameter of the registry (defaults: the paper's).
CHANGED_VALUES = {
    "payload_mass": 0.3, "mass_scale": 1.2, "disturbance_gain": 0.4,
    "q1_0": 0.23, "q2_0": 0.16, "q3_0": 0.11, "dq1_0": 0.02, "dq2_0": -0.02, "dq3_0": 0.02,
    "K": 40.0, "K1": 40.0, "K2": 40.0, "K3": 40.0,
    "Lambda": 9.0, "Lambda1": 9.0, "Lambda2": 9.0, "Lambda3": 9.0,
    "k": 8.0, "k1": 8.0, "k2": 8.0, "k3": 8.0,
    "eso_bandwidth": 100.0, "eso_bandwidth1": 100.0, "eso_bandwidth2": 100.0,
    "eso_bandwidth3": 100.0, "fuzzy_scale": 1.3, "boundary_layer": 0.05,
}  # fmt: skip


def test_every_registry_parameter_has_a_changed_value() -> None:
    assert set(CHANGED_VALUES) == set(PARAMETERS)


def _metrics(result) -> np.ndarray:
    assert result.status == "completed", result.message
    return np.array([[getattr(m, f) for f in METRIC_FIELDS] for m in result.metrics])


@pytest.fixture(scope="module")
def shared_instance(hha_fmu_path: Path):
    from hha_experiments.fmu_session import FmuSession

    instance = FmuSession(hha_fmu_path)
    yield instance
    instance.close()


@pytest.fixture(scope="module")
def paper_metrics(hha_fmu_path: Path, shared_instance) -> dict[str, np.ndarray]:
    return {c: _metrics(run_case(_case(c), hha_fmu_path, shared_instance))
            for c in ("smc", "smc-eso", "fsmc-eso")}  # fmt: skip


@pytest.mark.parametrize("name", sorted(PARAMETERS))
def test_every_sweep_parameter_changes_the_result_of_a_case(
    name: str, hha_fmu_path: Path, shared_instance, paper_metrics
) -> None:
    controller = PARAMETERS[name].controllers[0]
    case = _case(controller, **{name: CHANGED_VALUES[name]})
    assert case.values == {name: CHANGED_VALUES[name]}  # kept in the case
    changed = _metrics(run_case(case, hha_fmu_path, shared_instance))
    base = paper_metrics[controller]
    both = np.isfinite(changed) & np.isfinite(base)
    assert both.any() and np.any(changed[both] != base[both]), f"{name} changed nothing"


# ------------------------------------------------------------ the summary's worst case

def _table(rms: list[tuple[float, float, float]], statuses: list[str]):
    rows = []
    for n, (values, status) in enumerate(zip(rms, statuses, strict=True)):
        row: dict[str, str | float] = {"case_id": f"c{n}", "controller": "smc", "status": status,
                                       "payload_mass": float(n)}  # fmt: skip
        for m in METRIC_FIELDS:
            for j in (1, 2, 3):
                row[f"{m}_{j}"] = values[j - 1] if status == "completed" else math.nan
        rows.append(row)
    from hha_experiments.sweep import ResultTable, table_columns

    return ResultTable(table_columns(["payload_mass"]), tuple(rows))


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.tuples(*[st.floats(0.0, 1.0) | st.just(math.nan)] * 3),
            st.sampled_from(["completed", "completed", "diverged", "error"]),
        ),
        min_size=1,
        max_size=12,
    )
)
def test_the_summarys_worst_case_is_the_worst_row(rows) -> None:
    table = _table([r[0] for r in rows], [r[1] for r in rows])
    (summary,) = summarize(table)
    # independent: each completed row's largest finite joint RMS error, by hand
    row_worst = {
        f"c{n}": max(finite)
        for n, (values, status) in enumerate(rows)
        if status == "completed" and (finite := [v for v in values if not math.isnan(v)])
    }
    if not row_worst:
        assert summary.worst_case_id == "" and math.isnan(summary.worst_rms_error)
        return
    worst = max(row_worst.values())
    assert summary.worst_rms_error == worst
    assert row_worst[summary.worst_case_id] == worst
    assert dict(summary.worst_parameters)["payload_mass"] == float(summary.worst_case_id[1:])


@pytest.mark.parametrize("runs", [0, 1])
def test_an_instance_closes_cleanly_unused_or_after_a_run(hha_fmu_path: Path, runs: int) -> None:
    # in a child process: a crash in fmi2FreeInstance would take the test run with it
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from hha_ctrl.controllers import make_controller\n"
        "from hha_experiments.cosim import CoSimulation, CosimConfig\n"
        "from hha_experiments.fmu_session import FmuSession\n"
        "fmu = sys.argv[1]\n"
        "instance = FmuSession(fmu)\n"
        f"for _ in range({runs}):\n"
        "    with CoSimulation(fmu, make_controller('smc'), CosimConfig(t_end=0.01),\n"
        "                      session=instance) as sim:\n"
        "        sim.run()\n"
        "instance.close()\n"
        "print('closed')\n"
    )
    done = subprocess.run([sys.executable, "-c", code, str(hha_fmu_path)],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0 and done.stdout.strip() == "closed", done.stderr[-2000:]
