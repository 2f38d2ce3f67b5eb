"""The control law of the HHA: trajectory, sliding surface, ESO, fuzzy scheduler, controller
configuration and controllers, linear model and python-control analysis.

These root modules import only ``hha_plant`` and numerical libraries, never fmpy, ``fmu``,
``dashboard`` or the experiments. What drives FMUs (the co-simulation master, metrics,
figures, sweeps, the benchmark) is the subpackage :mod:`hha_ctrl.experiments`, one layer up.
"""
