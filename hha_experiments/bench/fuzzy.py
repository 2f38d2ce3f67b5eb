"""Item 6: the fuzzy scheduler against scikit-fuzzy, fed what the loop feeds it."""

from __future__ import annotations

import time

import numpy as np

from hha_experiments.bench.settings import BenchSettings
from hha_experiments.bench.timing import Timing, repeat


def fuzzy_inputs(points: np.ndarray) -> list[tuple[tuple[float, float, float], ...]]:
    """Rows ``(e1, e2, e3, e1', e2', e3')`` of ``points`` as the ``(e, e')`` pairs of
    Python floats that the controller hands the scheduler in the loop.

    The co-simulation master reads q, q' from a ctypes ``fmi2Real`` array (indexing it
    gives Python floats) and the controller's errors are differences of Python floats,
    so ``FuzzyScheduler.evaluate`` sees tuples of ``float``. Rows of a numpy array would
    give ``numpy.float64`` scalars instead, whose arithmetic costs about twice as much
    and would time something the loop never runs.
    """
    return [((r[0], r[1], r[2]), (r[3], r[4], r[5])) for r in points.tolist()]


def bench_fuzzy(cfg: BenchSettings) -> tuple[Timing, Timing, float]:
    """Item 6: our scheduler on tuples of Python floats (:func:`fuzzy_inputs`, what the
    loop feeds it), each call on another random point (no two calls of a batch share
    an input: nothing can be memoized), against scikit-fuzzy."""
    import warnings

    from hha_ctrl.fuzzy import FuzzyScheduler
    from hha_ctrl.fuzzy_reference import fine_points, skfuzzy_evaluate, skfuzzy_simulation

    ours = FuzzyScheduler()
    ref = skfuzzy_simulation(ours.config, cache=False)
    fine = skfuzzy_simulation(ours.config, fine_points(ours.config), cache=False)
    rng = np.random.default_rng(0)
    e_lo, e_hi = ours.config.error.universe
    r_lo, r_hi = ours.config.rate.universe
    points = np.column_stack([rng.uniform(e_lo, e_hi, (cfg.fuzzy_points, 3)),
                              rng.uniform(r_lo, r_hi, (cfg.fuzzy_points, 3))])  # fmt: skip
    inputs = fuzzy_inputs(points)
    n_ours = min(cfg.fuzzy_evaluations, len(inputs))  # distinct inputs within a batch
    start = [0]

    def ours_batch() -> float:
        batch = [inputs[(start[0] + k) % len(inputs)] for k in range(n_ours)]
        start[0] += n_ours
        evaluate = ours.evaluate
        t0 = time.perf_counter()
        for e, de in batch:
            evaluate(e, de)
        return (time.perf_counter() - t0) / n_ours * 1e6

    n_ref = max(3, cfg.fuzzy_evaluations // 10)
    offset = [0]

    def ref_batch() -> float:
        t0 = time.perf_counter()
        for k in range(n_ref):
            e, de = inputs[(offset[0] + k) % len(inputs)]
            for j in range(3):
                skfuzzy_evaluate(ref, e[j], de[j])
        offset[0] += n_ref
        return (time.perf_counter() - t0) / n_ref * 1e6

    diff = 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # scikit-fuzzy's own numpy use
        skf = repeat(ref_batch, cfg.repeats)
        for e, de in inputs[: cfg.fuzzy_check_points]:
            mine = ours.evaluate(e, de)
            for j in range(3):
                diff = max(diff, abs(mine[j] - skfuzzy_evaluate(fine, e[j], de[j])))
    return repeat(ours_batch, cfg.repeats), skf, diff
