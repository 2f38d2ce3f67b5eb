"""One tuning study: Optuna's ask/tell over batches of sweep cases, stored in a file.

Choices (the issue is silent on them):

* **Batches.** Trials are asked ``batch`` at a time, run together on the cluster, and
  told as they finish; the next batch is asked when the whole batch is told. The sampler
  so sees the same finished trials whatever the number of workers, and a seeded study
  gives the same trials on 1, 2 or 20 workers (the batch size, not the cluster, is part
  of the study's definition).
* **Seeds.** Before each ask the sampler is made anew with the seed
  ``SeedSequence([seed, trial number])``: trial n's draw depends on the seed, its number
  and the trials finished before its batch, never on what ran in this process before.
  That is what lets an interrupted study resume to the same trials: the trials of the
  batch that was cut off are stored as RUNNING with their parameters; a resumed run
  first runs them again (same parameters, same case) and tells them, then goes on asking.
  Growing a finished study (a larger ``--trials``) gives the trials of one long run when
  the earlier total was a multiple of the batch size (otherwise the last short batch was
  asked with fewer finished trials than a long run's would be).
* **Feasibility** is Optuna's constraints (values <= 0 feasible), set on each trial with
  ``Trial.set_constraint`` (Optuna 5's form of ``constraints_func``, which it deprecates)
  and kept as the user attribute ``constraints`` too (:func:`constraint_values`):
  ``ran_to_end`` (1 diverged or error, 0 completed) and ``settled_within_1s`` (the worst
  joint's settling time to 1 mm - 1 s; an unsettled joint counts as settling at the
  run's end + 1 s). Both samplers (TPE, NSGA-II) rank an infeasible trial behind every
  feasible one and ``study.best_trials`` (the Pareto set) holds feasible trials only.
  Objectives are never penalized: a run without metrics (diverged, error) has ``inf``
  objectives, which the constraints rank behind every feasible trial.
* **Storage.** ``--study`` is an Optuna storage file: ``.db``/``.sqlite`` an SQLite
  database, any other name a journal file (``JournalFileBackend``, plain appends). One
  file may hold the studies of several controllers (named ``hha-tune-<controller>``).
  The study's definition (controller, objectives, parameters and ranges, the base
  settings, sampler, seed, batch, the FMU's SHA-256) is stored with it; opening it with
  another definition is an error, so a resumed study never mixes two searches.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hha_experiments.settings import RunSettings
from hha_experiments.sweep.run import ClusterConfig
from hha_experiments.sweep.spec import PARAMETERS, PLANT_PARAMETERS, SweepCase, case_id
from hha_experiments.sweep.table import METRIC_FIELDS, CaseResult
from hha_experiments.tune.runner import CaseRunner
from hha_experiments.tune.space import (
    SEARCH_RANGES,
    group_of,
    objective_values,
)

SETTLE_WITHIN = 1.0
"""s: a feasible trial stays inside the settling band (1 mm,
:data:`hha_experiments.metrics.SETTLING_BAND`) from this time on, every
joint (the paper's "errors within about 1 s", the claims scorecard's convergence rule)."""
SAMPLERS: tuple[str, ...] = ("tpe", "nsga2")
CONSTRAINTS: tuple[str, ...] = ("ran_to_end", "settled_within_1s")
"""Names of the constraints, in the order of :func:`constraint_values`."""


@dataclass(frozen=True)
class TuneConfig:
    """What one study searches and how."""

    controller: str
    """smc, smc-eso or fsmc-eso."""
    parameters: tuple[str, ...]
    """Search dimensions (names of the registry, see :func:`space.expand_parameters`)."""
    objectives: tuple[str, ...]
    """Objective names (:data:`space.OBJECTIVES`), all minimized."""
    base: RunSettings
    """The plant, initial state, reading, t_end, step and any fixed gains; the trials set
    the parameters on top of it; the reference run is it without its gains."""
    seed: int = 0
    """Seed of the sampler (integer >= 0)."""
    batch: int = 8
    """Trials asked and run together (>= 1)."""
    sampler: str = "tpe"
    """``tpe`` (Optuna's TPESampler; random for the first 2 batches) or ``nsga2``
    (NSGAIISampler, population = batch)."""

    def __post_init__(self) -> None:
        if self.base.controller != self.controller:
            raise ValueError(
                f"--settings: the file is for {self.base.controller}, not {self.controller}"
            )
        if not self.base.t_end > SETTLE_WITHIN:
            raise ValueError(
                f"t_end must be > {SETTLE_WITHIN:g} s (feasible = settled within "
                f"{SETTLE_WITHIN:g} s), got {self.base.t_end:g}"
            )
        for name, value in (("seed", self.seed), ("batch", self.batch)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"--{name} must be an integer >= 0, got {value!r}")
        if self.batch < 1:
            raise ValueError("--batch must be >= 1")
        if self.sampler not in SAMPLERS:
            raise ValueError(f"--sampler must be one of {', '.join(SAMPLERS)}")

    @property
    def study_name(self) -> str:
        """The study's name in the storage file."""
        return f"hha-tune-{self.controller}"

    def definition(self, fmu_sha256: str) -> dict[str, Any]:
        """What the study is (stored with it; JSON-ready)."""
        return {
            "controller": self.controller, "parameters": list(self.parameters),
            "ranges": {n: _range(n) for n in self.parameters},
            "objectives": list(self.objectives), "base": self.base.mapping(),
            "seed": self.seed, "batch": self.batch, "sampler": self.sampler,
            "fmu_sha256": fmu_sha256,
        }  # fmt: skip

    def values(self, params: Mapping[str, float]) -> dict[str, float]:
        """A trial's parameter values: the base settings' with ``params`` on top."""
        return self.base.parameters | {k: float(v) for k, v in params.items()}

    def case(self, values: Mapping[str, float]) -> SweepCase:
        """The sweep case of these parameter values on the base settings."""
        b = self.base
        applying = {k: v for k, v in values.items() if self.controller in PARAMETERS[k].controllers}
        cid = case_id(self.controller, applying, b.t_end, b.step, b.reading)
        return SweepCase(cid, self.controller, tuple(sorted(applying.items())), b.t_end, b.step,
                         b.reading)  # fmt: skip

    def settings(self, values: Mapping[str, float]) -> RunSettings:
        """The run's settings file for these values (what ``hha simulate --settings`` runs)."""
        return self.base.replace({k: float(v) for k, v in values.items()})

    def paper_values(self) -> dict[str, float]:
        """The base settings without any controller gain: the paper's gains on its plant."""
        return {k: v for k, v in self.base.parameters.items() if k in _PLANT_NAMES}


_PLANT_NAMES = frozenset(p.name for p in PLANT_PARAMETERS)


def _range(name: str) -> dict[str, Any]:
    r = SEARCH_RANGES[group_of(name)]
    return {"low": r.low, "high": r.high, "log": r.log, "unit": PARAMETERS[name].unit}


def distributions(config: TuneConfig) -> dict[str, Any]:
    """Optuna distributions of the search dimensions."""
    from optuna.distributions import FloatDistribution

    return {
        n: FloatDistribution(SEARCH_RANGES[group_of(n)].low, SEARCH_RANGES[group_of(n)].high,
                             log=SEARCH_RANGES[group_of(n)].log)
        for n in config.parameters
    }  # fmt: skip


# --------------------------------------------------------------------------- one run's record


def metrics_record(result: CaseResult) -> dict[str, list[float]] | None:
    """Metric field -> the three joints' values (SI), None without metrics."""
    if result.metrics is None:
        return None
    return {f: [float(getattr(m, f)) for m in result.metrics] for f in METRIC_FIELDS}


def constraint_values(status: str, metrics: Mapping[str, Sequence[float]] | None,
                      t_end: float) -> list[float]:  # fmt: skip
    """Optuna constraints of a run (<= 0: satisfied): [ran to the end, settled within
    :data:`SETTLE_WITHIN`]; see the module docstring."""
    if status != "completed" or metrics is None:
        return [1.0, t_end + 1.0 - SETTLE_WITHIN]
    settle = [s if math.isfinite(s) else t_end + 1.0 for s in metrics["settling_time"]]
    return [0.0, max(settle) - SETTLE_WITHIN]


def run_record(result: CaseResult, config: TuneConfig,
               reference: Mapping[str, Sequence[float]] | None) -> dict[str, Any]:  # fmt: skip
    """What a trial stores (its user attributes): case id, status, message, metrics,
    constraints, feasibility and (with a reference) the objective values."""
    metrics = metrics_record(result)
    constraints = constraint_values(result.status, metrics, config.base.t_end)
    record: dict[str, Any] = {
        "case_id": result.case.case_id, "status": result.status, "message": result.message,
        "metrics": metrics, "constraints": constraints,
        "feasible": all(c <= 0 for c in constraints),
    }  # fmt: skip
    if reference is not None:
        record["values"] = _objectives(config, metrics, reference)
    return record


def _objectives(config: TuneConfig, metrics: Mapping[str, Sequence[float]] | None,
                reference: Mapping[str, Sequence[float]]) -> list[float]:  # fmt: skip
    if metrics is None:
        return [math.inf] * len(config.objectives)
    return list(objective_values(config.objectives, metrics, reference))


# --------------------------------------------------------------------------- the study


def trial_seed(seed: int, number: int) -> int:
    """The sampler's seed before asking trial ``number`` (see the module docstring)."""
    return int(np.random.SeedSequence([seed, number]).generate_state(1)[0])


def make_sampler(config: TuneConfig, number: int) -> Any:
    """The sampler that asks trial ``number``."""
    import optuna

    seed = trial_seed(config.seed, number)
    if config.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(population_size=max(config.batch, 2), seed=seed)
    return optuna.samplers.TPESampler(seed=seed, n_startup_trials=2 * config.batch)


def storage_of(path: Path) -> Any:
    """The Optuna storage of a study file (see the module docstring)."""
    import optuna
    from optuna.storages.journal import JournalFileBackend, JournalStorage

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix in (".db", ".sqlite", ".sqlite3"):
        return optuna.storages.RDBStorage(f"sqlite:///{path.absolute()}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return JournalStorage(JournalFileBackend(str(path)))


def open_study(config: TuneConfig, path: Path, fmu_sha256: str) -> Any:
    """Create or load the study of ``config`` in the file ``path``; ValueError when the
    stored study has another definition."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(
        storage=storage_of(path), study_name=config.study_name, load_if_exists=True,
        directions=["minimize"] * len(config.objectives), sampler=make_sampler(config, 0),
    )  # fmt: skip
    wanted = config.definition(fmu_sha256)
    stored = study.user_attrs.get("definition")
    if stored is None:
        study.set_user_attr("definition", wanted)
    elif stored != wanted:
        diff = sorted(k for k in wanted if stored.get(k) != wanted[k])
        raise ValueError(
            f"--study {path}: its {config.study_name} study differs in {', '.join(diff)}; "
            "give another --study file (or the study's own options)"
        )
    return study


Progress = Callable[["TuneState"], None]


@dataclass
class TuneState:
    """The running study, as the progress callback sees it."""

    config: TuneConfig
    """What is searched."""
    total: int
    """Trials the study will hold."""
    done: int = 0
    """Trials finished (told), this run and before."""
    ran: int = 0
    """Trials run by this call."""
    infeasible: int = 0
    """Finished trials that are infeasible."""
    best: list[float] = field(default_factory=list)
    """Per objective, the smallest value of a feasible trial so far (inf: none)."""
    started: float = field(default_factory=time.perf_counter)
    """perf_counter() at the start, s."""

    def record(self, record: Mapping[str, Any], new: bool = True) -> None:
        """Count one finished trial."""
        self.done += 1
        self.ran += int(new)
        if not record["feasible"]:
            self.infeasible += 1
        elif self.best:
            self.best = [min(b, v) for b, v in zip(self.best, record["values"], strict=True)]
        else:
            self.best = list(record["values"])


@dataclass(frozen=True)
class TuneOutcome:
    """What :func:`run_tune` did."""

    study: Any
    """The Optuna study (every trial, with its user attributes)."""
    reference: dict[str, Any]
    """The paper's gains on the base plant: its run record (objectives all 1 when it is
    feasible)."""
    default: dict[str, Any]
    """The base settings as given: its run record and values (the reference when the
    settings set no gain)."""
    ran: int
    """Trials run by this call."""
    workers: int
    """Worker processes (0: this process)."""
    startup_seconds: float
    """Cluster start-up, s."""
    run_seconds: float
    """This call's time from the reference runs to the last result, s."""
    search_seconds: float
    """The same summed over every call that ran trials of this study (stored with it), s."""


def _reference(study: Any, config: TuneConfig, runner: CaseRunner) -> tuple[dict, dict]:
    """The reference and default runs: stored with the study, run when missing."""
    if "reference" not in study.user_attrs:
        runs: dict[int, CaseResult] = {}
        cases = [config.case(config.paper_values()), config.case(config.base.parameters)]
        runner.run(cases, [f"hha-tune-{config.controller}-reference-{n}" for n in (0, 1)],
                   lambda n, r: runs.__setitem__(n, r))  # fmt: skip
        ref = run_record(runs[0], config, None)
        if ref["metrics"] is None:
            raise ValueError(
                f"the reference run (the paper's gains on the base settings) did not "
                f"complete: {ref['message']}"
            )
        ref["values"] = _objectives(config, ref["metrics"], ref["metrics"])
        default = run_record(runs[1], config, ref["metrics"])
        default["parameters"] = config.base.parameters
        study.set_user_attr("reference", ref)
        study.set_user_attr("default", default)
    return study.user_attrs["reference"], study.user_attrs["default"]


def _tell(study: Any, trial: Any, record: dict[str, Any]) -> None:
    import optuna

    for key in ("case_id", "status", "message", "metrics", "constraints", "feasible"):
        trial.set_user_attr(key, record[key])
    for key, value in zip(CONSTRAINTS, record["constraints"], strict=True):
        trial.set_constraint(key, value)
    study.tell(trial, record["values"], state=optuna.trial.TrialState.COMPLETE)


def _run_batch(study: Any, trials: Sequence[Any], config: TuneConfig, runner: CaseRunner,
               reference: Mapping[str, Sequence[float]], state: TuneState,
               progress: Progress | None) -> None:  # fmt: skip
    """Run the cases of ``trials`` and tell each as it finishes."""
    cases = [config.case(config.values(t.params)) for t in trials]

    def done(n: int, result: CaseResult) -> None:
        record = run_record(result, config, reference)
        _tell(study, trials[n], record)
        state.record(record)
        if progress is not None:
            progress(state)

    runner.run(cases, [f"hha-tune-{config.controller}-{t.number}" for t in trials], done)


def _unfinished(study: Any) -> list[Any]:
    """The trials left RUNNING by an interrupted run, as Trial objects to tell."""
    import optuna

    running = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,))
    return [optuna.trial.Trial(study, t._trial_id) for t in running]


def _ask(study: Any, config: TuneConfig, count: int) -> list[Any]:
    dists = distributions(config)
    out = []
    for _ in range(count):
        study.sampler = make_sampler(config, len(study.get_trials(deepcopy=False)))
        out.append(study.ask(dists))
    return out


def _counted(study: Any, config: TuneConfig, total: int) -> TuneState:
    import optuna

    state = TuneState(config, total)
    for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)):
        state.record({"feasible": t.user_attrs["feasible"], "values": t.values}, new=False)
    return state


def run_tune(config: TuneConfig, trials: int, study_path: Path, fmu_path: Path,
             cluster: ClusterConfig = ClusterConfig(),  # noqa: B008
             progress: Progress | None = None,
             stop: Callable[[TuneState], bool] | None = None) -> TuneOutcome:  # fmt: skip
    """Grow the study in ``study_path`` to ``trials`` finished trials (resuming any left
    running) and return it. ``stop(state)``, asked after each batch, ends the run early
    (the tests' interruption); a KeyboardInterrupt keeps every told trial on disk."""
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ValueError(f"--trials must be an integer >= 1, got {trials!r}")
    with CaseRunner(fmu_path, cluster) as runner:
        study = open_study(config, study_path, runner.digest)
        start = time.perf_counter()
        reference, default = _reference(study, config, runner)
        state = _counted(study, config, trials)
        pending = _unfinished(study)
        while pending or len(study.get_trials(deepcopy=False)) < trials:
            if not pending:
                have = len(study.get_trials(deepcopy=False))
                pending = _ask(study, config, min(config.batch, trials - have))
            _run_batch(study, pending, config, runner, reference["metrics"], state, progress)
            pending = []
            if stop is not None and stop(state):
                break
        seconds = time.perf_counter() - start
        total = float(study.user_attrs.get("search_seconds", 0.0))
        if state.ran:
            total += seconds
            study.set_user_attr("search_seconds", total)
        return TuneOutcome(study, reference, default, state.ran, runner.workers,
                           runner.startup_seconds, seconds, total)  # fmt: skip

