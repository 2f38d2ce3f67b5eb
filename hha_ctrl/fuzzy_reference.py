"""An independent reference for the fuzzy scheduler, built with scikit-fuzzy.

The input sets of Fig. 5(a), (b) and all 49 cells of Table 1 are typed here from the
paper and its reading notes, not taken from :mod:`hha_ctrl.fuzzy`; only the output sets
(the reading of Fig. 5(c) under test) and the output universe come from the scheduler's
configuration. ``skfuzzy_simulation(config, points)`` builds a
``skfuzzy.control.ControlSystemSimulation`` with centroid defuzzification on
``linspace(min, max, points)`` (the configuration's own sampling by default; a finer one
to check the exact mode). Used by the tests and by the benchmark. Needs scikit-fuzzy (and
networkx).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hha_ctrl.fuzzy import FuzzySchedulerConfig

#: Antecedent universes are sampled this finely; inputs are clipped to their edges.
INPUT_SAMPLES = 61

#: Table 1 of the paper as decoded in the reading notes. Rows: e_i' = NB .. PB (top to
#: bottom); columns: e_i = NB .. PB (left to right).
TABLE_1 = """
       NB   NM  NS  ZO   PS  PM  PB
  NB   M    S   VS  VVS  VS  S   M
  NM   B    M   S   VS   S   M   B
  NS   VB   B   M   S    M   B   VB
  ZO   VVB  VB  B   M    B   VB  VVB
  PS   VB   B   M   S    M   B   VB
  PM   B    M   S   VS   S   M   B
  PB   M    S   VS  VVS  VS  S   M
"""

#: Fig. 5(a): e_i (m), seven triangles NB .. PB, feet at the neighbouring peaks, NB and PB
#: saturating at the universe's ends.
ERROR_SETS = {
    "NB": (-0.03, -0.03, -0.02), "NM": (-0.03, -0.02, -0.01), "NS": (-0.02, -0.01, 0.0),
    "ZO": (-0.01, 0.0, 0.01), "PS": (0.0, 0.01, 0.02), "PM": (0.01, 0.02, 0.03),
    "PB": (0.02, 0.03, 0.03),
}  # fmt: skip
ERROR_UNIVERSE = (-0.03, 0.03)

#: Fig. 5(b): e_i' (m/s), likewise.
RATE_SETS = {
    "NB": (-1.8, -1.8, -1.2), "NM": (-1.8, -1.2, -0.6), "NS": (-1.2, -0.6, 0.0),
    "ZO": (-0.6, 0.0, 0.6), "PS": (0.0, 0.6, 1.2), "PM": (0.6, 1.2, 1.8),
    "PB": (1.2, 1.8, 1.8),
}  # fmt: skip
RATE_UNIVERSE = (-1.8, 1.8)


def table_1() -> dict[tuple[str, str], str]:
    """``{(e' label, e label): output label}`` for the 49 cells of :data:`TABLE_1`."""
    header, *rows = [line.split() for line in TABLE_1.strip().splitlines()]
    return {(row[0], col): cell for row in rows for col, cell in zip(header, row[1:], strict=True)}


#: The fine universe for checking the exact mode samples every (narrowest overlapped set
#: side) / FINE_PER_SIDE, and at least FINE_MIN_POINTS points (see the README).
FINE_PER_SIDE = 1500
FINE_MIN_POINTS = 60001


def fine_points(config: FuzzySchedulerConfig) -> int:
    """Output samples at which scikit-fuzzy's centroid is within 1e-6 relative of the exact one.

    The sampled centroid is wrong only in the sampling cells where the maximum switches
    from one clipped set to another (scikit-fuzzy inserts each set's own cut points, not
    the crossings of two sets): second order in dx / w, w the narrowest side of a set that
    another set overlaps."""
    lo, hi, _ = config.output.universe
    sets = config.output.sets
    sides = [
        (x, y)
        for k, (a, b, c) in enumerate(sets)
        for x, y in ((a, b), (b, c))
        if y > x and any(p < y and x < q for j, (p, _, q) in enumerate(sets) if j != k)
    ]
    narrowest = min((y - x for x, y in sides), default=hi - lo)
    return max(FINE_MIN_POINTS, math.ceil(round(FINE_PER_SIDE * (hi - lo) / narrowest, 6)) + 1)


def skfuzzy_simulation(
    config: FuzzySchedulerConfig | None = None, points: int | None = None, cache: bool = True
) -> Any:
    """A ControlSystemSimulation with inputs ``e`` (m), ``de`` (m/s), output ``lam`` (m/s^2).

    ``points``: samples of the output universe (default: the configuration's).
    ``cache=False`` turns off scikit-fuzzy's memo of earlier inputs (for timing)."""
    import skfuzzy as fz
    from skfuzzy import control as ctrl

    cfg = config or FuzzySchedulerConfig()
    lo, hi, n = cfg.output.universe
    e = ctrl.Antecedent(np.linspace(*ERROR_UNIVERSE, INPUT_SAMPLES), "e")
    r = ctrl.Antecedent(np.linspace(*RATE_UNIVERSE, INPUT_SAMPLES), "de")
    lam = ctrl.Consequent(np.linspace(lo, hi, points or n), "lam", defuzzify_method="centroid")
    for lab, s in ERROR_SETS.items():
        e[lab] = fz.trimf(e.universe, list(s))
    for lab, s in RATE_SETS.items():
        r[lab] = fz.trimf(r.universe, list(s))
    for lab, s in zip(cfg.output.labels, cfg.output.sets, strict=True):
        lam[lab] = fz.trimf(lam.universe, list(s))
    rules = [ctrl.Rule(e[el] & r[rl], lam[out]) for (rl, el), out in table_1().items()]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=cache)


def skfuzzy_evaluate(simulation: Any, e: float, de: float) -> float:
    """lambda (m/s^2) of one joint from a simulation made by :func:`skfuzzy_simulation`."""
    simulation.input["e"] = e
    simulation.input["de"] = de
    simulation.compute()
    return float(simulation.output["lam"])
