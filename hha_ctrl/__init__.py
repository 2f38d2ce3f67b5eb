"""The control law of the HHA: trajectory, sliding surface, ESO, fuzzy scheduler, controller
configuration and controllers, linear model and python-control analysis.

It imports only ``hha_plant`` and numerical libraries, never fmpy, ``fmu``, ``dashboard``
or the experiments (the import-linter contract in ``pyproject.toml``). What drives FMUs
(the co-simulation master, metrics, figures, sweeps, the benchmark) is the package
:mod:`hha_experiments`, two layers up.
"""
