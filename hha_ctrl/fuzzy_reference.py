"""The fuzzy scheduler's reference: the same system built with scikit-fuzzy.

``skfuzzy_simulation(config)`` builds a ``skfuzzy.control.ControlSystemSimulation`` from
the same membership functions, rule table and centroid defuzzification on the same
discretized output universe as :class:`hha_ctrl.fuzzy.FuzzyScheduler`. Used by the tests
(to 1e-9) and by the benchmark (speed). Needs scikit-fuzzy (and networkx).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hha_ctrl.fuzzy import FuzzySchedulerConfig

#: Antecedent universes are sampled this finely; inputs are clipped to their edges.
INPUT_SAMPLES = 61


def skfuzzy_simulation(config: FuzzySchedulerConfig | None = None, cache: bool = True) -> Any:
    """A ControlSystemSimulation with inputs ``e`` (m), ``de`` (m/s), output ``lam`` (m/s^2).

    ``cache=False`` turns off scikit-fuzzy's memo of earlier inputs (for timing)."""
    import skfuzzy as fz
    from skfuzzy import control as ctrl

    cfg = config or FuzzySchedulerConfig()
    e = ctrl.Antecedent(np.linspace(*cfg.error.universe, INPUT_SAMPLES), "e")
    r = ctrl.Antecedent(np.linspace(*cfg.rate.universe, INPUT_SAMPLES), "de")
    lam = ctrl.Consequent(cfg.output.grid, "lam", defuzzify_method="centroid")
    for lab, s in zip(cfg.error.labels, cfg.error.sets, strict=True):
        e[lab] = fz.trimf(e.universe, list(s))
    for lab, s in zip(cfg.rate.labels, cfg.rate.sets, strict=True):
        r[lab] = fz.trimf(r.universe, list(s))
    for lab, s in zip(cfg.output.labels, cfg.output.sets, strict=True):
        lam[lab] = fz.trimf(lam.universe, list(s))
    rules = [
        ctrl.Rule(e[el] & r[rl], lam[cfg.rules[i][j]])
        for i, rl in enumerate(cfg.rate.labels)
        for j, el in enumerate(cfg.error.labels)
    ]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=cache)


def skfuzzy_evaluate(simulation: Any, e: float, de: float) -> float:
    """lambda (m/s^2) of one joint from a simulation made by :func:`skfuzzy_simulation`."""
    simulation.input["e"] = e
    simulation.input["de"] = de
    simulation.compute()
    return float(simulation.output["lam"])
