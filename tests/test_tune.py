"""``hha tune``: a study end to end on a local cluster, resume, the Pareto settings run
again, infeasible trials, bad input. Short runs (t_end 1.2-1.5 s): the metrics windows
clip to the run and feasibility (settled within 1 s) still has room."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from hha_cli import main
from hha_experiments.settings import RunSettings
from hha_experiments.sweep.run import ClusterConfig
from hha_experiments.sweep.table import METRIC_FIELDS
from hha_experiments.tune.space import TUNABLE, expand_parameters, objective_values
from hha_experiments.tune.study import TuneConfig, constraint_values, run_tune


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def sixteen(tmp_path_factory) -> tuple[Path, int]:
    """A 16-trial SMC-ESO study on a local cluster of 2 workers, through the command line."""
    folder = tmp_path_factory.mktemp("tune")
    (folder / "short.toml").write_text("t_end = 1.2\n")
    argv = ["tune", "--controller", "smc-eso", "--trials", "16", "--batch", "8",
            "--workers", "2", "--seed", "3", "--settings", str(folder / "short.toml"),
            "--out", str(folder / "out")]  # fmt: skip
    return folder / "out", main(argv)


def test_a_sixteen_trial_study_end_to_end_on_a_local_cluster(sixteen):
    out, code = sixteen
    assert code == 0
    trials = _rows(out / "trials.csv")
    assert [int(r["trial"]) for r in trials] == list(range(16))
    pareto = _rows(out / "pareto.csv")
    assert pareto and all(r["pareto"] == "true" and r["feasible"] == "true" for r in pareto)
    assert sorted(p.name for p in (out / "pareto").glob("*.toml")) == sorted(
        r["settings_file"] for r in pareto
    )
    assert (out / "pareto.png").stat().st_size > 20_000
    summary = json.loads((out / "summary.json").read_text())
    assert summary["trials"] == 16 and summary["workers"] == 2
    assert summary["reference"]["values"] == [1.0, 1.0, 1.0]  # the paper's gains
    assert summary["compromise"]["trial"] in {int(r["trial"]) for r in pareto}
    # the objectives are the worst joint's ratio to the reference, from the stored metrics
    ref = summary["reference"]["metrics"]
    for r in pareto:
        metrics = {f: [float(r[f"{f}_{j}"]) for j in (1, 2, 3)] for f in METRIC_FIELDS}
        got = objective_values(("rms", "chattering", "overshoot"), metrics, ref)
        assert list(got) == [float(r[o]) for o in ("rms", "chattering", "overshoot")]


def test_infeasible_trials_are_recorded_as_infeasible(sixteen):
    import optuna

    from hha_experiments.tune.study import storage_of

    out, _ = sixteen
    study = optuna.load_study(study_name="hha-tune-smc-eso", storage=storage_of(out / "study.log"))
    infeasible = [t for t in study.trials if not t.user_attrs["feasible"]]
    assert infeasible, "seed 3's first random batch has infeasible trials"
    best = {t.number for t in study.best_trials}
    for t in infeasible:
        assert any(v > 0 for v in t.constraints.values())  # Optuna's own constraints
        assert list(t.constraints.values()) == t.user_attrs["constraints"]
        assert t.number not in best
    rows = {int(r["trial"]): r for r in _rows(out / "trials.csv")}
    assert all(rows[t.number]["feasible"] == "false" for t in infeasible)


def test_constraints_of_runs_that_diverge_or_do_not_settle():
    settled = {"settling_time": [0.2, 0.9, 1.0]}
    assert constraint_values("completed", settled, 4.0) == [0.0, 0.0]
    late = {"settling_time": [0.2, 1.25, math.nan]}
    assert constraint_values("completed", late, 4.0) == [0.0, 4.0]  # nan: end + 1 s
    assert constraint_values("diverged", None, 4.0) == [1.0, 4.0]
    assert constraint_values("error", None, 2.0) == [1.0, 2.0]


def test_a_pareto_settings_file_reproduces_the_trials_metrics_exactly(sixteen, tmp_path):
    from hha_experiments.metrics import joint_metrics
    from hha_experiments.results import read_csv

    out, _ = sixteen
    row = _rows(out / "pareto.csv")[0]
    settings = out / "pareto" / row["settings_file"]
    run = tmp_path / "run.csv"
    assert main(["simulate", "--settings", str(settings), "--out", str(run)]) == 0
    metrics = joint_metrics(read_csv(run), "smc-eso")
    for f in METRIC_FIELDS:
        for m in metrics:
            assert getattr(m, f) == float(row[f"{f}_{m.joint}"]), (f, m.joint)


def _config(controller: str = "smc") -> TuneConfig:
    return TuneConfig(controller, expand_parameters(("K", "Lambda"), controller),
                      ("rms", "chattering"), RunSettings(controller=controller, t_end=1.2),
                      seed=5, batch=4)  # fmt: skip


def _trials(study) -> list[tuple]:
    return [(t.number, t.params, t.values, t.user_attrs["constraints"]) for t in study.trials]


def test_an_interrupted_study_resumes_to_the_same_trials(tmp_path):
    from fmu.select import resolve_fmu

    fmu, here = resolve_fmu(None), ClusterConfig(workers=0)
    through = run_tune(_config(), 12, tmp_path / "a.log", fmu, here)  # batch 3: TPE

    class CutError(Exception):
        pass

    def cut(state) -> None:
        if state.done == 6:  # in the middle of the second batch (4 + 2 of 4)
            raise CutError

    with pytest.raises(CutError):
        run_tune(_config(), 12, tmp_path / "b.db", fmu, here, progress=cut)
    # the 2 left running, then the third batch, asked by TPE from the 8 finished trials
    resumed = run_tune(_config(), 12, tmp_path / "b.db", fmu, here)
    assert resumed.ran == 6 and len(resumed.study.trials) == 12
    assert _trials(resumed.study) == _trials(through.study)


def test_a_study_of_another_definition_is_refused(tmp_path, capsys):
    from fmu.select import resolve_fmu

    run_tune(_config(), 1, tmp_path / "s.log", resolve_fmu(None), ClusterConfig(workers=0))
    other = TuneConfig("smc", expand_parameters(("K",), "smc"), ("rms",),
                       RunSettings(controller="smc", t_end=1.2), seed=5, batch=4)  # fmt: skip
    with pytest.raises(ValueError, match="differs in objectives, parameters, ranges"):
        run_tune(other, 2, tmp_path / "s.log", resolve_fmu(None), ClusterConfig(workers=0))


def test_progress_lines_carry_the_best_values_so_far(capsys):
    """Not a terminal (pytest's stderr): one plain line per batch, with the best value of
    each objective among the feasible trials."""
    from hha_cli.commands.tune import TuneProgress
    from hha_experiments.tune.study import TuneState

    progress, state = TuneProgress("smc", 4, batch=2), TuneState(_config(), 4)
    for record in ({"feasible": True, "values": [0.5, 2.0]},
                   {"feasible": False, "values": [math.inf, math.inf]},
                   {"feasible": True, "values": [0.7, 1.5]},
                   {"feasible": True, "values": [0.6, 1.9]}):  # fmt: skip
        state.record(record)
        progress(state)
    lines = capsys.readouterr().err.splitlines()
    assert [line.split(" (")[0] for line in lines] == [
        "smc: trial 2/4, 1 infeasible; best: rms 0.5, chattering 2",
        "smc: trial 4/4, 1 infeasible; best: rms 0.5, chattering 1.5",
    ]


def _refused(argv: list[str], capsys) -> str:
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and err.strip().count("\n") == 0 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--objectives", "rms,jerk"], "--objectives: unknown objective 'jerk'"),
        (["--objectives", "rms,rms"], "--objectives: repeated"),
        (["--params", "K,gamma"], "--params: unknown parameter 'gamma'"),
        (["--params", "Lambda"], "--params: Lambda does not apply to the fsmc-eso controller"),
        (["--params", "K,K2"], "--params: K2 given twice"),
        (["--trials", "0"], "argument --trials: must be >= 1"),
        (["--controller", "pid"], "argument --controller: invalid choice"),
        (["--seed", "-3"], "argument --seed: must be >= 0"),
    ],
)
def test_bad_input_is_one_line_with_status_2(extra, words, capsys):
    argv = ["tune", "--controller", "fsmc-eso", "--trials", "4", *extra]
    assert words in _refused(argv, capsys)


def test_unwritable_output_and_a_short_run_are_refused(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    base = ["tune", "--controller", "smc", "--trials", "4"]
    assert "cannot write" in _refused([*base, "--out", str(tmp_path / "file" / "o")], capsys)
    assert "cannot write" in _refused([*base, "--study", str(tmp_path / "file" / "s.db")],
                                      capsys)  # fmt: skip
    (tmp_path / "short.toml").write_text("t_end = 1.0\n")
    err = _refused([*base, "--settings", str(tmp_path / "short.toml")], capsys)
    assert "t_end must be > 1 s" in err
    (tmp_path / "eso.toml").write_text('controller = "smc-eso"\n')
    err = _refused([*base, "--settings", str(tmp_path / "eso.toml")], capsys)
    assert "the file is for smc-eso, not smc" in err


# --- the committed study -------------------------------------------------------------------

STUDY = Path(__file__).resolve().parent.parent / "docs" / "tune"
CONTROLLERS = ("smc", "smc-eso", "fsmc-eso")


def _points(folder: Path) -> list[dict]:
    """The trials of a committed trials.csv as the headline reads them."""
    out = []
    for r in _rows(folder / "trials.csv"):
        metrics = {f: [float(r[f"{f}_{j}"]) if r[f"{f}_{j}"] else math.nan for j in (1, 2, 3)]
                   for f in METRIC_FIELDS}  # fmt: skip
        params = {k: float(v) for k, v in r.items() if k in TUNABLE and v}
        out.append({"trial": int(r["trial"]), "feasible": r["feasible"] == "true",
                    "metrics": metrics, "parameters": params})  # fmt: skip
    return out


def test_the_committed_answer_is_the_one_its_trials_give():
    """docs/tune/comparison.json's answer is :func:`headline` of the committed trial tables
    and summaries, its table is :func:`comparison_markdown` of them, and the scorecard's
    tuned-gains column is :func:`tuned_entry` of it."""
    from hha_experiments.claims import tuned_entry
    from hha_experiments.tune.compare import comparison_markdown, headline

    comparison = json.loads((STUDY / "comparison.json").read_text())
    summaries = {c: json.loads((STUDY / c / "summary.json").read_text()) for c in CONTROLLERS}
    assert all(s["trials"] == comparison["trials_per_controller"] for s in summaries.values())
    answer = headline(summaries, _points(STUDY / "fsmc-eso"))
    assert json.loads(json.dumps(answer)) == comparison["answer"]
    text = (STUDY / "comparison.md").read_text()
    assert text.endswith(comparison_markdown(summaries, answer))
    claims = json.loads((STUDY.parent.parent / "hha_ctrl" / "results" / "claims.json").read_text())
    assert claims["tuned"] == tuned_entry(comparison, "docs/tune/comparison.json")


def test_the_scorecard_without_tuned_gains_is_unchanged():
    from hha_experiments.claims_report import TUNED_HEAD, scorecard_markdown

    claims = json.loads((STUDY.parent.parent / "hha_ctrl" / "results" / "claims.json").read_text())
    with_column = scorecard_markdown(claims)
    claims.pop("tuned")
    without = scorecard_markdown(claims)
    assert TUNED_HEAD in with_column and TUNED_HEAD not in without
    for a, b in zip(without.splitlines(), with_column.splitlines(), strict=True):
        assert b.startswith(a[:-1])  # the same row, one cell more
