"""Sweeps: spec expansion, case ids, per-case runs, a real 2-process Dask cluster, resume."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hha_ctrl.experiments.sweep import (
    METRIC_COLUMNS,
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

    import hha_ctrl.experiments.sweep.run as sweep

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
            installed = client.run(lambda: sorted(sweep._WORKER_FMUS))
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
            from hha_ctrl.experiments.sweep import spec_from_mapping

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
