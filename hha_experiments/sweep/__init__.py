"""Robustness sweeps and Monte Carlo runs: many FMU co-simulations, in parallel on Dask.

A sweep is a :class:`SweepSpec`: one or more controllers, grid axes (every combination
of their values) and random axes (``samples`` draws from a seeded generator), over the
parameters of :data:`PARAMETERS` (plant: payload, mass scale, disturbance gain, initial
state; controller: K, Lambda, k, ESO bandwidth, fuzzy output scale). Cases are the
product controllers x grid points x samples. Each case is one run of
:func:`hha_experiments.cosim.run_cosimulation` followed by
:func:`hha_experiments.metrics.joint_metrics`;
its outcome is one row of the results table (CSV, :data:`FIXED_COLUMNS`, the parameter
columns, then the per-joint metrics ``<metric>_<joint>``).

Choices written down here (the issue is silent on them):

* Case ids are a hash of what the run depends on (controller, effective parameter values
  as ``repr`` floats, t_end, step), never of the case's position in the sweep. A
  parameter that does not apply to a controller (Lambda for ``fsmc-eso``, the ESO
  bandwidth for ``smc``, the fuzzy scale for the two others) is dropped from that
  controller's cases, so cases that would only repeat each other collapse into one, and
  its column is left empty. Resume matches ids, so a sweep can grow (more grid values,
  more samples) and only the new cases run.
* Random draws: sample ``i`` of parameter ``name`` comes from
  ``numpy.random.default_rng([seed, i, crc32(name)])``, so a draw depends only on
  (seed, sample, name): adding samples or parameters leaves earlier draws unchanged,
  and all controllers see the same sampled plants (common random numbers).
* Status of a case: ``completed`` (reached t_end), ``diverged`` (the run stopped early:
  the plant left a stroke, went non-finite or the FMU refused a step; metrics are then
  nan and ``t_reached`` says when) or ``error`` (an exception: e.g. a gain the controller
  rejects for the step, or a lost worker), with the message in ``message``. No case is
  dropped and none stops the sweep. Resume skips ``completed`` and ``diverged`` cases
  (deterministic outcomes) and, with ``retry_errors``, reruns ``error`` ones.
* Engines (``SweepRunConfig.engine``): ``fmu``, each case a co-simulation through the
  FMU as above, or ``compiled``, each case one call of the compiled closed loop
  (:mod:`hha_experiments.engine`: the native FMU's co-simulation bit for bit), cases
  batched per Dask task (:mod:`~hha_experiments.sweep.compiled`); each row records its
  engine, and a table is continued by the engine that began it.
Modules: :mod:`~hha_experiments.sweep.spec` (parameters, axes, spec, cases,
parsing), :mod:`~hha_experiments.sweep.table` (the results table and
:func:`pending_cases`), :mod:`~hha_experiments.sweep.run` (one case, Dask,
:func:`run_sweep`), :mod:`~hha_experiments.sweep.compiled` (the compiled engine's cases
and batches), :mod:`~hha_experiments.sweep.report` (summary),
:mod:`~hha_experiments.sweep.plots`, :mod:`~hha_experiments.sweep.montecarlo` (the Monte
Carlo figure) and :mod:`~hha_cli.commands.sweep`.

* Execution: on a local Dask cluster started for the run, or an existing one by scheduler
  address; how the FMU reaches every worker once is written down in
  :mod:`~hha_experiments.sweep.run`.
* The table on disk is appended to and flushed after every case (an interrupted sweep
  loses at most the running cases) and rewritten at the end, one row per case id (the
  latest), spec order first, then rows of cases the spec no longer names.
"""

from hha_experiments.sweep.report import (
    ControllerSummary,
    format_summary,
    summarize,
    worst_joint,
)
from hha_experiments.sweep.run import (
    ClusterConfig,
    FmuPlugin,
    ProgressCallback,
    SweepOutcome,
    SweepRunConfig,
    fmu_digest,
    run_case,
    run_case_on_worker,
    run_sweep,
)
from hha_experiments.sweep.spec import (
    DISTRIBUTIONS,
    PARAMETERS,
    GridAxis,
    RandomAxis,
    SweepCase,
    SweepParameter,
    SweepSpec,
    case_id,
    controller_config,
    cosim_config,
    expand_cases,
    linspace,
    load_spec,
    parse_grid_option,
    parse_random_option,
    spec_from_mapping,
)
from hha_experiments.sweep.table import (
    FIXED_COLUMNS,
    METRIC_COLUMNS,
    METRIC_FIELDS,
    STATUSES,
    STRING_COLUMNS,
    CaseResult,
    ResultTable,
    pending_cases,
    read_results,
    result_row,
    table_columns,
    write_results,
)

__all__ = [
    "DISTRIBUTIONS", "FIXED_COLUMNS", "METRIC_COLUMNS", "METRIC_FIELDS", "PARAMETERS",
    "STATUSES", "STRING_COLUMNS", "CaseResult", "ClusterConfig", "ControllerSummary",
    "FmuPlugin", "GridAxis", "ProgressCallback", "RandomAxis", "ResultTable", "SweepCase",
    "SweepOutcome", "SweepParameter", "SweepRunConfig", "SweepSpec", "case_id",
    "controller_config", "cosim_config", "expand_cases", "fmu_digest", "format_summary",
    "linspace", "load_spec", "parse_grid_option", "parse_random_option", "pending_cases",
    "read_results", "result_row", "run_case", "run_case_on_worker", "run_sweep",
    "spec_from_mapping", "summarize", "table_columns", "worst_joint", "write_results",
]  # fmt: skip
