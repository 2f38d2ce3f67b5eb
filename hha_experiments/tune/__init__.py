"""``hha tune``: a controller's gains by a multi-objective search (Optuna) whose every trial
is one sweep case (:func:`hha_experiments.sweep.run.run_case`) on Dask.

Modules: :mod:`~hha_experiments.tune.space` (the parameters with their search ranges, the
objectives), :mod:`~hha_experiments.tune.study` (the study: batched ask/tell, seeds,
constraints, storage, resume), :mod:`~hha_experiments.tune.runner` (the cluster),
:mod:`~hha_experiments.tune.pareto` (trial table, Pareto set, best compromise, settings
files), :mod:`~hha_experiments.tune.plots` (the picture) and
:mod:`~hha_experiments.tune.compare` (the three-controller study of the paper's headline).
The rules and the study's answer: ``docs/tune.md``.
"""
